"""ROS map_server maps: a YAML file naming an image (PGM/PNG) plus resolution, origin and thresholds.

Reading follows map_server's rules: the pixel's colour average ``v`` in [0, 255] gives an
occupancy probability ``p = (255 - v) / 255`` (``v / 255`` when ``negate``); cells with
``p > occupied_thresh`` are occupied, ``p < free_thresh`` free, the rest unknown (``trinary``,
the default) or kept as a scaled value (``scale``); ``raw`` takes ``v`` as the value itself.
The image's top row is the far (max-y) edge; ``origin`` is the pose of the lower-left pixel.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import yaml

from ..errors import DomainError
from ..grid import GridGeometry
from . import atomic

UNKNOWN = -1
FREE = 0
OCCUPIED = 100


@dataclass(frozen=True, eq=False)
class RosMap:
    """A map_server map as read: the grid and an int8 occupancy (-1 unknown, 0..100), row 0 at min y."""

    grid: GridGeometry
    occupancy: np.ndarray
    mode: str
    negate: bool
    occupied_thresh: float
    free_thresh: float
    image_path: Path


def load_image_gray(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(gray levels 0-255 as floats, the alpha channel or None) of an image of any mode Pillow
    reads (16-bit images scaled to 0-255); an unreadable image raises a one-line error."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im.load()
            alpha = None
            if im.mode in ("RGBA", "LA") or (im.mode == "P" and "transparency" in im.info):
                rgba = np.asarray(im.convert("RGBA"))
                alpha = rgba[..., 3]
                gray = rgba[..., :3].astype(float).mean(axis=-1)
            elif im.mode in ("RGB", "P", "CMYK", "YCbCr"):
                gray = np.asarray(im.convert("RGB")).astype(float).mean(axis=-1)
            elif im.mode == "1":
                gray = np.asarray(im.convert("L")).astype(float)
            elif im.mode in ("I;16", "I;16B", "I"):
                arr = np.asarray(im).astype(float)
                gray = arr * (255.0 / max(arr.max(), 1.0))
            else:
                gray = np.asarray(im.convert("L")).astype(float)
    except (OSError, UnidentifiedImageError) as exc:
        raise DomainError(f"image {str(path)!r}: cannot read it as an image ({exc})") from None
    return gray, alpha


def read_ros_map(yaml_path: str | Path) -> RosMap:
    """Read a map_server YAML and its image into a :class:`RosMap`.

    Raises :class:`DomainError` naming the YAML key for missing or impossible values; a rotated
    origin (yaw != 0) is refused because domains are axis-aligned.
    """
    yaml_path = Path(yaml_path)
    try:
        meta = yaml.safe_load(yaml_path.read_text())
    except OSError as exc:
        raise DomainError(f"ROS map {str(yaml_path)!r}: cannot read it ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise DomainError(f"ROS map {str(yaml_path)!r}: not valid YAML{where} ({problem})") from None
    except UnicodeDecodeError:
        raise DomainError(f"ROS map {str(yaml_path)!r}: not text; expected a map_server YAML file") from None
    if not isinstance(meta, dict):
        raise DomainError(f"ROS map {str(yaml_path)!r}: expected a mapping of map_server keys")

    def get(key, kind, default=None):
        if key not in meta:
            if default is None:
                raise DomainError(f"ROS map {yaml_path.name}: key {key!r} is missing")
            return default
        v = meta[key]
        try:
            return kind(v)
        except (TypeError, ValueError):
            raise DomainError(f"ROS map {yaml_path.name}: {key} = {v!r} is not a valid {kind.__name__}") from None

    image = get("image", str)
    resolution = get("resolution", float)
    origin = meta.get("origin")
    if not (isinstance(origin, list) and len(origin) == 3 and all(isinstance(t, (int, float)) for t in origin)):
        raise DomainError(f"ROS map {yaml_path.name}: origin = {origin!r}, expected [x, y, yaw]")
    negate = bool(get("negate", int, 0))
    occ_th = get("occupied_thresh", float)
    free_th = get("free_thresh", float)
    mode = get("mode", str, "trinary")
    if not resolution > 0:
        raise DomainError(f"ROS map {yaml_path.name}: resolution = {resolution!r}, expected > 0 m/pixel")
    if abs(origin[2]) > 1e-12:
        raise DomainError(f"ROS map {yaml_path.name}: origin yaw = {origin[2]!r}, expected 0 (rotated maps unsupported)")
    if not 0.0 <= free_th <= occ_th <= 1.0:
        raise DomainError(
            f"ROS map {yaml_path.name}: free_thresh = {free_th}, occupied_thresh = {occ_th}, "
            "expected 0 <= free_thresh <= occupied_thresh <= 1"
        )
    if mode not in ("trinary", "scale", "raw"):
        raise DomainError(f"ROS map {yaml_path.name}: mode = {mode!r}, expected trinary, scale or raw")
    img_path = Path(image)
    if not img_path.is_absolute():
        img_path = yaml_path.parent / img_path
    gray, alpha = load_image_gray(img_path)
    gray = np.flipud(gray)  # top image row = far edge -> row 0 = min y
    alpha = None if alpha is None else np.flipud(alpha)

    if mode == "raw":
        occ = np.clip(np.rint(gray), -1, 100).astype(np.int8)
        occ[gray > 100] = UNKNOWN
    else:
        p = gray / 255.0 if negate else (255.0 - gray) / 255.0
        occ = np.full(gray.shape, UNKNOWN, dtype=np.int8)
        occ[p > occ_th] = OCCUPIED
        occ[p < free_th] = FREE
        if mode == "scale":
            mid = (p >= free_th) & (p <= occ_th)
            occ[mid] = np.rint(99.0 * (p[mid] - free_th) / max(occ_th - free_th, 1e-12)).astype(np.int8)
        if alpha is not None:
            occ[alpha == 0] = UNKNOWN
    ny, nx = occ.shape
    grid = GridGeometry(origin_m=(float(origin[0]), float(origin[1])), cell_m=(resolution, resolution), shape=(ny, nx))
    return RosMap(grid=grid, occupancy=occ, mode=mode, negate=negate, occupied_thresh=occ_th,
                  free_thresh=free_th, image_path=img_path)


def read_ros_map_domain(yaml_path: str | Path, *, unknown: Literal["occupied", "free"] = "occupied"):
    """A :class:`~swarmmap.domains.domain.Domain` from a map_server map; unknown cells count as ``unknown``.

    In ``scale`` mode, cells between the thresholds count as unknown.
    """
    from ..domains.domain import from_bitmap

    m = read_ros_map(yaml_path)
    occ = m.occupancy
    if m.mode == "raw":
        occupied = occ >= 65
        uncertain = occ == UNKNOWN
    else:
        occupied = occ == OCCUPIED
        uncertain = (occ != OCCUPIED) & (occ != FREE)
    if unknown == "occupied":
        occupied = occupied | uncertain
    return from_bitmap(m.grid, occupied, name=Path(yaml_path).stem, description=f"ROS map {Path(yaml_path).name}")


def write_ros_map(yaml_path: str | Path, grid: GridGeometry, occupancy: np.ndarray, *,
                  occupied_thresh: float = 0.65, free_thresh: float = 0.196) -> tuple[Path, Path]:
    """Write a trinary map_server map (YAML + binary PGM beside it), atomically.

    Parameters
    ----------
    occupancy : int array (ny, nx), row 0 at min y: -1 unknown, 0 free, 100 occupied (values
        in between are written as greys with map_server's scale).
    Square cells only (map_server has one resolution).
    """
    from PIL import Image

    yaml_path = Path(yaml_path)
    dx, dy = grid.cell_m
    if not np.isclose(dx, dy, rtol=1e-9):
        raise DomainError(f"ROS maps need square cells, got cell_m = {grid.cell_m}")
    occ = np.asarray(occupancy)
    if occ.shape != grid.shape:
        raise DomainError(f"occupancy shape {occ.shape} does not match grid shape {grid.shape}")
    p = np.clip(occ, 0, 100) / 100.0
    pix = np.rint(255.0 * (1.0 - p)).astype(np.uint8)
    pix[occ == FREE] = 254
    pix[occ >= OCCUPIED] = 0
    pix[occ < 0] = 205
    pgm = yaml_path.with_suffix(".pgm")
    img = Image.fromarray(np.flipud(pix), mode="L")
    atomic.write_atomic(pgm, lambda t: img.save(t, format="PPM"))
    meta = {
        "image": pgm.name, "mode": "trinary", "resolution": float(dx),
        "origin": [float(grid.origin_m[0]), float(grid.origin_m[1]), 0.0],
        "negate": 0, "occupied_thresh": occupied_thresh, "free_thresh": free_thresh,
    }
    atomic.write_text(yaml_path, yaml.safe_dump(meta, sort_keys=False))
    return yaml_path, pgm
