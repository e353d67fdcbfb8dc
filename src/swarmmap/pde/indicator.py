"""The indicator map of a relaxed estimate (what the thesis's K in [0, 1] stands for): of the level
sets of the estimate and of the iterates that fit the data to its noise, the one with the shortest
boundary (:func:`perimeter`); and the IoU against the truth."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .model import ADRModel


@dataclass(frozen=True, eq=False)
class Indicator:
    """The indicator map chosen from a relaxed estimate: cells (n, n) where the candidate ``source``
    (None: the final estimate; j: row j of the candidates) is >= ``threshold``, its objective and
    boundary length (m), and the objective of the final estimate's level set at every threshold tried."""

    K: np.ndarray
    threshold: float
    objective: float
    objective_by_threshold: dict[float, float]
    perimeter_m: float
    source: int | None = None


INDICATOR_LEVELS = tuple(round(0.05 * j, 2) for j in range(1, 20))


PerimeterMetric = Literal["axis", "crofton"]


def perimeter(B: np.ndarray, *, h: float, metric: PerimeterMetric = "axis") -> float:
    """The length, m, of the boundary between the True and False cells of B (cell size ``h``, m).
    The domain's walls are not boundary.

    ``metric="axis"``: the cell edges, h (N_0 + N_90), N_d the neighbour pairs along direction d that
    differ: the L1 (anisotropic total-variation) length, exact for axis-parallel edges and sqrt 2 too
    long on a diagonal. Every monotone staircase between two corners has the same length, so the
    corners of a map cost nothing either way. ``metric="crofton"``: the Cauchy-Crofton formula over
    the four grid directions, pi / 8 h (N_0 + N_90 + (N_45 + N_135) / sqrt 2), which errs by -5.4 % to
    +2.2 % on a square at 0-45 degrees and by 0.2 % on a disc (400 x 400 cells; tested to 6 %) and
    so rounds corners off. (scikit-image's perimeter_crofton computes the same; a few lines here
    spare the dependency.)"""
    B = np.asarray(B, bool)
    axis = (B[1:] != B[:-1]).sum() + (B[:, 1:] != B[:, :-1]).sum()
    if metric == "axis":
        return float(h * axis)
    diagonal = (B[1:, 1:] != B[:-1, :-1]).sum() + (B[1:, :-1] != B[:-1, 1:]).sum()
    return float(np.pi / 8 * h * (axis + diagonal / np.sqrt(2)))


def candidate_maps(K: np.ndarray, candidates: np.ndarray | None = None, *, h: float,
                   levels: Sequence[float] = INDICATOR_LEVELS,
                   metric: PerimeterMetric = "axis") -> dict[bytes, tuple[float, int | None, float]]:
    """The distinct non-empty level sets {C >= tau}, tau in ``levels``, of K and of every candidate
    (m, n, n): ``numpy.packbits`` of the map -> (its :func:`perimeter`, m, for cell size ``h`` and
    ``metric``; None for K or the candidate's index; the first tau that gives it)."""
    maps: dict[bytes, tuple[float, int | None, float]] = {}
    stack = [np.asarray(K)] if candidates is None else [np.asarray(K), *np.asarray(candidates)]
    for j, C in enumerate(stack):
        for t in levels:
            B = C >= t
            key = np.packbits(B).tobytes()
            if key not in maps and B.any():
                maps[key] = (perimeter(B, h=h, metric=metric), None if j == 0 else j - 1, float(t))
    return maps


def indicator_map(model: ADRModel, K: np.ndarray, used, *, regularization: float, levels: Sequence[float] = INDICATOR_LEVELS,
                  candidates: np.ndarray | None = None, noise: float | None = None,
                  tolerance: float = 1.5, metric: PerimeterMetric = "axis") -> Indicator:
    """The indicator map of the feature: a level set {K >= tau}, tau in ``levels``, chosen by the data.

    Without ``noise``: the level set of the final estimate K with the lowest objective J (eq. 3.10)
    on the deployments ``used``. With ``noise`` = delta^2 (:func:`noise_objective`): of the level sets
    of K and of every candidate (m, n, n) (the optimiser's iterates, :attr:`Inversion.iterates`),
    those with J <= ``tolerance`` delta^2 fit the data to its noise, and the one with the shortest
    boundary (:func:`perimeter` by ``metric``; the lowest J among equals) is kept; if none does, the
    level set of K with the lowest J.

    The thesis's K is an indicator, K(x) in {0, 1} (section 3.4); the inversion relaxes it to
    [K_min, K_max]. Where the swarms reach a feature widely spread, the data fix how many robots it
    absorbs but hardly how sharp it is, so the relaxed optimum can be a soft patch in the right
    place with K below 0.5 everywhere, which the fixed threshold 0.5 misses entirely. And binary
    maps fit the noise too: many level sets fit the data to within the tolerance, over a wide range of
    IoU, so the data alone cannot choose among them, and the shortest boundary (the perimeter prior of
    shape reconstruction) keeps the compact one. Each map costs one forward solve per deployment; the
    candidates are tried shortest boundary first, each given up once its partial J exceeds the bound
    (or the best J of its length). By cell edges (``metric="axis"``) a cut corner is no shorter, so
    the data decide the corners; Crofton's length rounds them off (docs/notes/chapter3.md, "Why the
    indicator map needs a prior").
    """
    K = np.asarray(K)
    h = model.h
    reg_term = 0.5 * regularization * h ** 2

    def J_within(B, bound):
        """J of the indicator B, or inf once a partial sum exceeds ``bound``."""
        J = reg_term * float(B.sum())
        for i in used:
            J += model.objective(B, use=[i])
            if J > bound:
                return np.inf
        return J

    solved: dict[bytes, float] = {}  # levels above max K (and between close values) give the same map
    by = {}
    for t in levels:
        B = K >= t
        key = np.packbits(B).tobytes()
        if key not in solved:
            solved[key] = J_within(B, np.inf)
        by[float(t)] = solved[key]
    tau = min(by, key=by.get)
    fallback = Indicator(K=K >= tau, threshold=tau, objective=by[tau], objective_by_threshold=by,
                         perimeter_m=perimeter(K >= tau, h=h, metric=metric))
    if noise is None:
        return fallback
    bound = tolerance * noise
    by_length: dict[float, list] = {}  # equal lengths up to round-off
    for key, (length, j, t) in candidate_maps(K, candidates, levels=levels, h=h, metric=metric).items():
        by_length.setdefault(round(length, 9), []).append((key, length, j, t))
    for rounded in sorted(by_length):
        best = None  # (J, length, j, t, B) of the best fit of this length so far
        for key, length, j, t in by_length[rounded]:
            B = (K if j is None else candidates[j]) >= t
            cap = bound if best is None else best[0]
            J = solved[key] if key in solved else J_within(B, cap)
            if J <= cap and (best is None or J < best[0]):
                best = (J, length, j, t, B)
        if best is not None:
            J, length, j, t, B = best
            return Indicator(K=B, threshold=t, objective=J, objective_by_threshold=by, perimeter_m=length, source=j)
    return fallback


def iou(K: np.ndarray, truth: np.ndarray, *, threshold: float = 0.5) -> float:
    """Intersection over union of K >= threshold with the true feature cells."""
    a = np.asarray(K) >= threshold
    b = np.asarray(truth, bool)
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0
