"""Random domains with known topology: a test bed nobody tuned for.

The thesis's own domains are few and their obstacles large against the localization error; a
counting rule tuned on them may fail on the first domain a user draws. :func:`random_domain`
draws square domains with 0-n obstacles of several kinds (rotated rectangles, triangles, regular
polygons, discs, non-convex L-shapes and thin walls), each of a given thickness (the diameter of
its largest inscribed disc: how deep its interior lies from the free space), kept
apart from each other and from the outer walls by at least a given gap. Each obstacle lies inside
its bounding disc and the discs are separated by the gap, so by construction every obstacle is one
hole of the free space: :attr:`RandomDomain.betti1` is the number of obstacles, independently of
any map (the tests check it against :meth:`swarmmap.domains.domain.Domain.topology`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import catalogue, domain as dm
from ..errors import ParameterError

ObstacleKind = Literal["rectangle", "triangle", "polygon", "disc", "l-shape", "wall"]
OBSTACLE_KINDS: tuple[str, ...] = ("rectangle", "triangle", "polygon", "disc", "l-shape", "wall")


@dataclass(frozen=True, eq=False)
class RandomDomain:
    """A drawn domain, its obstacles' kinds and thicknesses (m), and its true Betti numbers."""

    domain: dm.Domain
    kinds: tuple[str, ...]
    widths_m: tuple[float, ...]

    @property
    def betti0(self) -> int:
        return 1

    @property
    def betti1(self) -> int:
        return len(self.kinds)


def _rotate(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return points @ np.array([[c, -s], [s, c]]).T


def _shape(kind: str, width: float, rng: np.random.Generator) -> tuple[np.ndarray | None, float]:
    """One obstacle centred at the origin whose largest inscribed disc has diameter ``width`` (its
    thickness): (polygon vertices or None for a disc, the radius of its bounding disc)."""
    if kind == "disc":
        return None, width / 2
    if kind == "rectangle":
        a, b = width / 2, width * rng.uniform(1.0, 2.0) / 2
        pts = np.array([[-b, -a], [b, -a], [b, a], [-b, a]])
    elif kind == "wall":  # long and thin: thickness width, length 4-8 times that
        a, b = width / 2, width * rng.uniform(4.0, 8.0) / 2
        pts = np.array([[-b, -a], [b, -a], [b, a], [-b, a]])
    elif kind == "triangle":  # equilateral: the inscribed disc's radius is half the circumradius
        r = width
        pts = r * np.array([[np.cos(t), np.sin(t)] for t in np.pi / 2 + np.arange(3) * 2 * np.pi / 3])
    elif kind == "polygon":  # a regular k-gon, thickness = twice the inradius
        k = int(rng.integers(5, 9))
        r = width / 2 / np.cos(np.pi / k)
        pts = r * np.array([[np.cos(t), np.sin(t)] for t in np.arange(k) * 2 * np.pi / k])
    elif kind == "l-shape":
        # arms of thickness t, 2-3 t long; the corner's inscribed disc has radius sqrt 2 t / (1 + sqrt 2)
        t = width * (1.0 + np.sqrt(2.0)) / (2.0 * np.sqrt(2.0))
        arm = t * rng.uniform(2.0, 3.0)
        pts = np.array([[0, 0], [arm, 0], [arm, t], [t, t], [t, arm], [0, arm]], float)
        pts -= pts.mean(axis=0)
    else:
        raise ParameterError("kinds", kind, "one of " + ", ".join(OBSTACLE_KINDS))
    pts = _rotate(pts, rng.uniform(0, 2 * np.pi))
    return pts, float(np.linalg.norm(pts, axis=1).max())


def random_domain(rng: np.random.Generator | int | None = None, *, obstacles: int | tuple[int, int] = (1, 5),
                  size_m: float = 2.0, width_m: tuple[float, float] = (0.2, 0.45), gap_m: float = 0.25,
                  wall_gap_m: float | None = None, kinds=OBSTACLE_KINDS, max_tries: int = 2000) -> RandomDomain:
    """A square domain of side ``size_m`` with random obstacles of known topology.

    Parameters
    ----------
    rng : the stream (or seed) every choice is drawn from.
    obstacles : the number of obstacles, or an inclusive range to draw it from.
    width_m : the range the obstacles' thickness (inscribed-disc diameter) is drawn from, m.
    gap_m : the least free distance between two obstacles' bounding discs, m.
    wall_gap_m : the least free distance to the outer walls, m (default ``gap_m``; smaller puts
        obstacles near the walls).
    kinds : the obstacle kinds to draw from (:data:`OBSTACLE_KINDS`).
    max_tries : placements tried before giving up with fewer obstacles than drawn.

    Returns
    -------
    RandomDomain with the domain (the thesis's two RSSI transmitters below it) and the obstacles
    actually placed.
    """
    rng = np.random.default_rng(rng)
    lo_w, hi_w = width_m
    if not 0 < lo_w <= hi_w:
        raise ParameterError("width_m", list(width_m), "0 < min <= max, metres")
    if gap_m <= 0:
        raise ParameterError("gap_m", gap_m, "a positive gap in metres (a zero gap could join two obstacles)")
    wall_gap = gap_m if wall_gap_m is None else wall_gap_m
    if wall_gap <= 0:
        raise ParameterError("wall_gap_m", wall_gap_m, "a positive gap in metres (an obstacle on a wall is no hole)")
    n = int(rng.integers(obstacles[0], obstacles[1] + 1)) if isinstance(obstacles, tuple) else int(obstacles)
    polys, discs, placed_kinds, widths, placed = [], [], [], [], []
    for _ in range(max_tries):
        if len(placed) == n:
            break
        kind = str(rng.choice(list(kinds)))
        width = float(rng.uniform(lo_w, hi_w))
        pts, radius = _shape(kind, width, rng)
        margin = wall_gap + radius
        if size_m - 2 * margin <= 0:
            continue
        centre = rng.uniform(margin, size_m - margin, 2)
        if any(np.linalg.norm(centre - c) < radius + r + gap_m for c, r in placed):
            continue
        placed.append((centre, radius))
        placed_kinds.append(kind)
        widths.append(width)
        if pts is None:
            discs.append((float(centre[0]), float(centre[1]), radius))
        else:
            polys.append((pts + centre).tolist())
    d = dm.from_shapes((size_m, size_m), obstacles=polys, circles=discs, name="random",
                       description=f"{len(placed)} random obstacles", transmitters=catalogue.thesis_transmitters(size_m))
    return RandomDomain(domain=d, kinds=tuple(placed_kinds), widths_m=tuple(widths))
