"""Obstacle segmentation (thesis Algorithm 2, section 5.4.2).

Cells with p_f < alpha_opt are obstacle cells (grown by hysteresis to where their evidence fades,
:func:`segment_obstacles`); they are labelled into obstacles with
4-connectivity (the complement of the 8-connected free space of the filtration), each with its
boundary cells (obstacle cells with fewer than four obstacle neighbours). scipy.ndimage labels
all components at once, which is what the algorithm's repeated breadth-first searches do.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

FOUR = ndimage.generate_binary_structure(2, 1)


@dataclass(frozen=True, eq=False)
class Segmentation:
    """``labels`` (ny, nx) int: 0 free, k = 1..n the obstacle k; ``boundary`` (ny, nx) bool;
    ``interior`` the labels of obstacles not touching the domain boundary (the H1 holes)."""

    labels: np.ndarray
    boundary: np.ndarray
    n: int
    interior: tuple[int, ...]

    @property
    def obstacles(self) -> int:
        """Number of obstacles off the domain boundary (comparable with the H1 arrows)."""
        return len(self.interior)


def segment_obstacles(p_free: np.ndarray, threshold: float, *, extent: float | None = None) -> Segmentation:
    """Label the obstacle cells ``p_free < threshold`` (Algorithm 2).

    With ``extent`` (>= ``threshold``) the obstacles are the 4-connected components of
    ``p_free < extent`` that hold a cell below ``threshold`` (hysteresis, as in Canny's edge
    detector): each obstacle the threshold finds reaches out to where its evidence fades, and
    noise blobs below ``extent`` that reach no such cell are dropped (:func:`steepest_extent`).

    Examples
    --------
    >>> import numpy as np
    >>> from scipy import ndimage
    >>> from swarmmap.maps.segment import segment_obstacles
    >>> p = np.ones((50, 50))
    >>> p[10:20, 10:20] = p[30:40, 28:42] = 0.0
    >>> seg = segment_obstacles(ndimage.gaussian_filter(p, 1.5), 0.5)
    >>> seg.obstacles, sorted(np.unique(seg.labels).tolist())
    (2, [0, 1, 2])
    """
    p_free = np.asarray(p_free)
    occ = p_free < (threshold if extent is None else max(extent, threshold))
    labels, n = ndimage.label(occ, structure=FOUR)
    if extent is not None and extent > threshold:
        core = np.unique(labels[p_free < threshold])
        keep = np.zeros(n + 1, np.int64)
        keep[core[core > 0]] = np.arange(1, np.count_nonzero(core > 0) + 1)
        labels, n = keep[labels], int(np.count_nonzero(core > 0))
        occ = labels > 0
    inner = ndimage.binary_erosion(occ, structure=FOUR, border_value=1)
    boundary = occ & ~inner
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    interior = tuple(int(k) for k in range(1, n + 1) if k not in set(edge.tolist()))
    return Segmentation(labels=labels, boundary=boundary, n=int(n), interior=interior)


def steepest_extent(p_free: np.ndarray, threshold: float, upper: float, *, levels: int = 16) -> float:
    """The extent in [``threshold``, ``upper``) whose obstacles' boundary cells have the steepest mean
    gradient of p_f (``levels`` evenly spaced candidates, hysteresis of :func:`segment_obstacles`).

    alpha_opt sits just above the last noise bar's death; where a late-dying noise hole sets it, it
    cuts a blurred obstacle's edge near its foot and leaves the obstacle thinner than it is. A step
    edge blurred by a Gaussian has its steepest slope at the step, so the level set through the
    steepest slopes is the obstacles' edge. Only meaningful where the blur spans cells (sigma above
    a cell): on sharper maps every level's edge is one cell wide. ``upper`` is
    :attr:`swarmmap.maps.topology.FeatureCount.alpha_born`, below which every counted hole stays closed.
    """
    if upper <= threshold:
        return threshold
    gy, gx = np.gradient(np.asarray(p_free, float))
    slope = np.hypot(gx, gy)
    best, arg = -1.0, threshold
    for level in np.linspace(threshold, upper, levels + 1)[:-1]:
        seg = segment_obstacles(p_free, threshold, extent=level)
        edge = seg.boundary & (seg.labels > 0)
        mean = float(slope[edge].mean()) if edge.any() else 0.0
        if mean > best:
            best, arg = mean, float(level)
    return arg
