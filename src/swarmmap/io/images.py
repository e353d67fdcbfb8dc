"""Image domains (Stage convention): dark pixels are obstacles, the top row is the far edge."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DomainError
from ..grid import GridGeometry
from .rosmap import load_image_gray


def read_image_domain(path: str | Path, *, size_m=None, resolution_m=None, origin_m=(0.0, 0.0),
                      threshold: float = 128.0):
    """A domain from a PNG/PGM floor plan.

    Parameters
    ----------
    size_m : (width, height) in metres the image spans (non-square pixels allowed), or
    resolution_m : pixel size in metres (square pixels). Give exactly one.
    origin_m : world position of the image's lower-left corner.
    threshold : grey level (0-255) below which a pixel is an obstacle; transparent pixels are free.
    """
    from ..domains.domain import from_bitmap

    path = Path(path)
    if (size_m is None) == (resolution_m is None):
        raise DomainError(f"image {path.name}: give exactly one of size_m or resolution_m")
    gray, alpha = load_image_gray(path)
    occupied = np.flipud(gray < threshold)
    if alpha is not None:
        occupied &= np.flipud(alpha > 0)
    ny, nx = occupied.shape
    if size_m is not None:
        w, h = float(size_m[0]), float(size_m[1])
        if not (w > 0 and h > 0):
            raise DomainError(f"image {path.name}: size_m = {list(size_m)!r}, expected two positive lengths")
        cell = (w / nx, h / ny)
    else:
        if not resolution_m > 0:
            raise DomainError(f"image {path.name}: resolution_m = {resolution_m!r}, expected > 0")
        cell = (float(resolution_m), float(resolution_m))
    grid = GridGeometry(origin_m=tuple(origin_m), cell_m=cell, shape=(ny, nx))
    return from_bitmap(grid, occupied, name=path.stem, description=f"image {path.name}")
