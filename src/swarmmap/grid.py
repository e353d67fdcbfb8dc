"""Regular 2-D grids in metres: the geometry shared by every grid artefact.

Convention: an array over a grid has shape ``(ny, nx)`` and is indexed ``[iy, ix]``;
row 0 is the *lowest* y (the origin side), column 0 the lowest x. Cell ``(iy, ix)`` covers
``[x0 + ix*dx, x0 + (ix+1)*dx) x [y0 + iy*dy, y0 + (iy+1)*dy)``; the far edges of the last
row and column belong to the grid (a point exactly on the upper boundary maps to the last cell).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .errors import DomainError, ParameterError


@dataclass(frozen=True)
class GridGeometry:
    """Origin, cell size and shape of a regular grid.

    Parameters
    ----------
    origin_m : (x0, y0), lower-left corner of cell (0, 0), metres.
    cell_m : (dx, dy), cell width and height, metres (non-square cells allowed).
    shape : (ny, nx), number of rows and columns.
    """

    origin_m: tuple[float, float]
    cell_m: tuple[float, float]
    shape: tuple[int, int]

    def __post_init__(self) -> None:
        dx, dy = self.cell_m
        ny, nx = self.shape
        if not (np.isfinite(dx) and np.isfinite(dy) and dx > 0 and dy > 0):
            raise DomainError(f"grid cell_m = {self.cell_m!r}: expected two positive sizes in metres")
        if ny < 1 or nx < 1:
            raise DomainError(f"grid shape = {self.shape!r}: expected at least one row and column")
        object.__setattr__(self, "origin_m", (float(self.origin_m[0]), float(self.origin_m[1])))
        object.__setattr__(self, "cell_m", (float(dx), float(dy)))
        object.__setattr__(self, "shape", (int(ny), int(nx)))

    @classmethod
    def covering(cls, origin_m, size_m, resolution_m: float) -> "GridGeometry":
        """The grid of square cells of ``resolution_m`` that covers a ``size_m`` rectangle.

        The number of cells is ``round(size / resolution)`` per axis (at least 1), and the cell
        size is adjusted so the grid spans the rectangle exactly.
        """
        w, h = float(size_m[0]), float(size_m[1])
        if not resolution_m > 0:
            raise DomainError(f"resolution_m = {resolution_m!r}: expected a positive cell size in metres")
        nx = max(1, int(round(w / resolution_m)))
        ny = max(1, int(round(h / resolution_m)))
        return cls(origin_m=tuple(origin_m), cell_m=(w / nx, h / ny), shape=(ny, nx))

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the grid in metres."""
        return (self.shape[1] * self.cell_m[0], self.shape[0] * self.cell_m[1])

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) in metres, matplotlib ``extent`` order."""
        x0, y0 = self.origin_m
        w, h = self.size_m
        return (x0, x0 + w, y0, y0 + h)

    def x_centres(self) -> np.ndarray:
        """Cell-centre x coordinates, shape (nx,), metres."""
        return self.origin_m[0] + (np.arange(self.shape[1]) + 0.5) * self.cell_m[0]

    def y_centres(self) -> np.ndarray:
        """Cell-centre y coordinates, shape (ny,), metres."""
        return self.origin_m[1] + (np.arange(self.shape[0]) + 0.5) * self.cell_m[1]

    def centres(self) -> np.ndarray:
        """Cell centres as an array of shape (ny, nx, 2): ``[..., 0]`` = x, ``[..., 1]`` = y."""
        xx, yy = np.meshgrid(self.x_centres(), self.y_centres())
        return np.stack([xx, yy], axis=-1)

    def x_edges(self) -> np.ndarray:
        """Cell-edge x coordinates, shape (nx + 1,)."""
        return self.origin_m[0] + np.arange(self.shape[1] + 1) * self.cell_m[0]

    def y_edges(self) -> np.ndarray:
        """Cell-edge y coordinates, shape (ny + 1,)."""
        return self.origin_m[1] + np.arange(self.shape[0] + 1) * self.cell_m[1]

    def to_index(
        self, points_m, *, outside: Literal["raise", "mask"] = "raise"
    ) -> tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Map world points to cell indices.

        Parameters
        ----------
        points_m : array (..., 2) of (x, y) in metres.
        outside : ``"raise"`` raises :class:`DomainError` if any point is outside the grid;
            ``"mask"`` returns ``(iy, ix, inside)`` with indices clipped and a boolean mask.

        Returns
        -------
        (iy, ix) integer arrays of shape (...), or (iy, ix, inside) with ``outside="mask"``.
        """
        p = np.asarray(points_m, dtype=float)
        if p.shape[-1] != 2:
            raise DomainError(f"points shape = {p.shape}: expected (..., 2)")
        fx = (p[..., 0] - self.origin_m[0]) / self.cell_m[0]
        fy = (p[..., 1] - self.origin_m[1]) / self.cell_m[1]
        ny, nx = self.shape
        inside = (fx >= 0) & (fx <= nx) & (fy >= 0) & (fy <= ny)
        ix = np.clip(np.floor(np.nan_to_num(fx, nan=-1.0)), 0, nx - 1).astype(np.intp)
        iy = np.clip(np.floor(np.nan_to_num(fy, nan=-1.0)), 0, ny - 1).astype(np.intp)
        if outside == "mask":
            return iy, ix, inside
        if outside != "raise":
            raise ParameterError("outside", outside, "'raise' or 'mask'")
        if not np.all(inside):
            bad = p[~inside].reshape(-1, 2)[0]
            xmin, xmax, ymin, ymax = self.bounds_m
            raise DomainError(
                f"point ({bad[0]:g}, {bad[1]:g}) m is outside the grid "
                f"[{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] m"
            )
        return iy, ix

    def to_world(self, iy, ix) -> np.ndarray:
        """Centres of cells ``(iy, ix)`` as an array (..., 2) in metres; raises if out of range."""
        iy = np.asarray(iy)
        ix = np.asarray(ix)
        ny, nx = self.shape
        if np.any((iy < 0) | (iy >= ny) | (ix < 0) | (ix >= nx)):
            raise DomainError(f"cell index outside 0..{ny - 1} x 0..{nx - 1}")
        x = self.origin_m[0] + (ix + 0.5) * self.cell_m[0]
        y = self.origin_m[1] + (iy + 0.5) * self.cell_m[1]
        return np.stack([x, y], axis=-1).astype(float)

    def to_dict(self) -> dict:
        """Plain-JSON form."""
        return {"origin_m": list(self.origin_m), "cell_m": list(self.cell_m), "shape": list(self.shape)}
