"""Obstacle segmentation (thesis Algorithm 2, section 5.4.2).

Cells with p_f < alpha_opt are obstacle cells; they are labelled into obstacles with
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


def segment_obstacles(p_free: np.ndarray, threshold: float) -> Segmentation:
    """Label the obstacle cells ``p_free < threshold`` (Algorithm 2)."""
    occ = np.asarray(p_free) < threshold
    labels, n = ndimage.label(occ, structure=FOUR)
    inner = ndimage.binary_erosion(occ, structure=FOUR, border_value=1)
    boundary = occ & ~inner
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    interior = tuple(int(k) for k in range(1, n + 1) if k not in set(edge.tolist()))
    return Segmentation(labels=labels, boundary=boundary, n=int(n), interior=interior)
