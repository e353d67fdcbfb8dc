"""Scalar fields sampled at the node positions: Gaussian bumps and gridded CSV data."""
from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import ParameterError


def gaussian_bumps(positions: np.ndarray, bumps) -> np.ndarray:
    """Sum of amplitude * exp(-|x - c|^2 / (2 width^2)) over bumps [cx, cy, width, amplitude]."""
    p = np.asarray(positions, float)
    out = np.zeros(len(p))
    for cx, cy, w, a in bumps:
        out += a * np.exp(-((p[:, 0] - cx) ** 2 + (p[:, 1] - cy) ** 2) / (2.0 * w * w))
    return out


def read_gridded_csv(path: str | Path, columns) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A regular grid from a CSV with x, y and value columns: (xs, ys, values (ny, nx) with NaN where
    a cell is absent or its value is empty)."""
    from ..io.tables import read_csv

    path = Path(path)
    try:
        table = read_csv(path)
    except (OSError, ValueError) as exc:
        raise ParameterError("path", str(path), f"a readable CSV file ({exc})") from None
    for c in columns:
        if c not in table.column_names:
            raise ParameterError("columns", list(columns), f"columns of {path.name}; {c!r} is not one of "
                                 f"{', '.join(table.column_names)}")
    x, y, v = (table.column(c).to_numpy(zero_copy_only=False).astype(float) for c in columns)
    xs, ix = np.unique(x, return_inverse=True)
    ys, iy = np.unique(y, return_inverse=True)
    grid = np.full((len(ys), len(xs)), np.nan)
    grid[iy, ix] = v
    return xs, ys, grid


def sample_gridded(xs, ys, values, positions, *, missing: Literal["error", "nearest"] = "error") -> np.ndarray:
    """Bilinear interpolation of a gridded field at the nodes.

    A node whose surrounding cells include a missing value (land, an empty value) is refused with
    ``missing = "error"`` (naming the node), or takes the nearest valid cell's value with "nearest".
    """
    from scipy.interpolate import RegularGridInterpolator
    from scipy.spatial import cKDTree

    p = np.asarray(positions, float)
    interp = RegularGridInterpolator((ys, xs), values, method="linear", bounds_error=False, fill_value=np.nan)
    out = interp(np.column_stack([p[:, 1], p[:, 0]]))
    bad = ~np.isfinite(out)
    if bad.any():
        if missing == "error":
            k = int(np.flatnonzero(bad)[0])
            raise ParameterError("positions", None, f"node {k} at ({p[k, 0]:g}, {p[k, 1]:g}) falls on missing data "
                                 f"(land or an empty value), {int(bad.sum())} nodes in all; expected every node over "
                                 "data, or missing = 'nearest'")
        yy, xx = np.meshgrid(ys, xs, indexing="ij")
        ok = np.isfinite(values)
        tree = cKDTree(np.column_stack([xx[ok], yy[ok]]))
        _, j = tree.query(p[bad])
        out[bad] = values[ok][j]
    return out
