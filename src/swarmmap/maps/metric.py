"""Metric maps (thesis chapter 6): threshold p_f, score against the truth, bound 6.27, ROS export."""
from __future__ import annotations

import math

import numpy as np


def misclassification(occupied: np.ndarray, truth: np.ndarray) -> float:
    """The thesis's map error: the fraction of cells whose free/occupied class is wrong."""
    return float(np.mean(np.asarray(occupied, bool) != np.asarray(truth, bool)))


def bound_6_27(sigma_max_m: float, cell_m: float, n_samples: int) -> float:
    """Lower bound on p_f of a covered free cell (Theorem 6, inequality 6.27), as printed.

    p_f > 1 - (1 - (1 - exp(-s^2 / (2 sigma_max^2)))^2)^(1 / |P_i|), with s the half-width of a
    cell (eq. 6.19 integrates over [-s, s]^2) and |P_i| the number of samples kept for the cell.
    """
    if n_samples < 1 or sigma_max_m <= 0:
        return float("nan")
    s = 0.5 * cell_m
    q = (1.0 - math.exp(-(s * s) / (2.0 * sigma_max_m ** 2))) ** 2
    return 1.0 - (1.0 - q) ** (1.0 / n_samples)


def occupancy_for_ros(occupied: np.ndarray, *, observed: np.ndarray | None = None) -> np.ndarray:
    """int8 occupancy for :func:`swarmmap.io.rosmap.write_ros_map`: 100 occupied, 0 free, -1 unobserved."""
    occ = np.where(occupied, 100, 0).astype(np.int8)
    if observed is not None:
        occ[~observed] = -1
    return occ

