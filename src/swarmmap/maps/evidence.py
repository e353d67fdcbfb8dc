"""Free-space probability grids from PoseLogs (thesis eqs. 4.2-4.3, 5.2 and 6.3).

For every recorded sample (mu, Sigma) the probability p_ijk that the robot occupied cell i is the
integral of N(mu, Sigma) over the cell (eq. 4.2): exact products of normal CDF differences when
Sigma is diagonal, the bivariate normal rectangle probability (Genz's BVNU, after Drezner and
Wesolowsky) when it is correlated. Only cells within ``window_sigma`` standard deviations of mu
are evaluated; outside, p < 1e-9. The integrals are folded into a score per cell:

* ``"sum"`` (eq. 4.3 / 5.2): s_i = sum log(1 / (1 - p_ijk)), linearly rescaled by its maximum to
  [0, C] (``scale_c``, default 5: 1 - e^-5 = 0.993) and p_f = 1 - exp(-s^C);
* ``"visits"``: s_i = sum p_ijk, the expected number of samples in the cell, rescaled and turned
  into p_f as ``"sum"``. The two agree where a sample spreads over many cells (p small), but
  eq. 5.2 weighs a sample by how sharply it is localised (up to log(1e16) = 36.8 for one that
  fills a cell), so where sigma varies across the domain (Type I odometry: fixed at the walls,
  drifting in the middle) the well-localised band reads as freer than the rest, and a large open
  domain's interior reads as an obstacle enclosed by that band. Each sample adds exactly its own
  mass here, whatever its sigma;
* ``"mean-above-rho"`` (eq. 6.3): s_i = mean of log(1 / (1 - p)) over P_i = {p_ijk > rho},
  p_f = 1 - exp(-s), then the 3 x 3 moving average of section 6.2.1 (``filter_size``);
* ``"mean-above-rho-relative"``: eq. 6.3 on each sample's integrals divided by its largest one
  (capped at 1 - 1e-3). Eq. 6.3 assumes a sigma smaller than a cell; with a wider one no cell holds
  rho of a sample, eq. 6.3 discards every sample and p_f is small everywhere, while relative to
  the peak the score keeps the cells a sample covers (the thesis's Fig. 6.8 at 0.05 m cells).

The loops are numba kernels (:mod:`swarmmap.maps.cells`: one sample's window at a time, cut to
the cells that can change the score, the CDF evaluated once per cell corner and shared by the
four cells around it; ``method="fast"`` integrates wide correlated samples by the midpoint rule);
``tests/test_evidence.py`` checks them against high-precision quadrature, scipy, uncut windows
and the exact path.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import ndimage

from ..errors import ParameterError
from ..grid import GridGeometry
from ..poselog import PoseLog
from .cells import FAST_CELLS, GL_N, GL_W, GL_X, accumulate_blocks

BLOCK_CELLS = 1 << 23
"""Grids of at most this many cells are summed in two blocks of samples (one per core of a
2-core machine; 16 bytes a cell more); larger ones in one, to bound the memory."""


@dataclass(frozen=True, eq=False)
class EvidenceGrid:
    """Result of :func:`free_probability`: p_f (ny, nx) in [0, 1] on ``grid``, the raw scores and counts.

    ``count`` is |P_i|, the number of samples with p_ijk > rho per cell; ``integrals`` the number
    of cell integrals evaluated.
    """

    grid: GridGeometry
    p_free: np.ndarray
    score: np.ndarray
    count: np.ndarray
    integrals: int


def free_probability(log: PoseLog, grid: GridGeometry, *,
                     score: Literal["sum", "visits", "mean-above-rho", "mean-above-rho-relative"] = "sum",
                     rho: float = 0.05, scale_c: float = 5.0, filter_size: int | None = None,
                     window_sigma: float = 6.0, method: Literal["fast", "exact"] = "fast") -> EvidenceGrid:
    """The probability p_f that each cell of ``grid`` is free, from a PoseLog.

    Parameters
    ----------
    log : the samples (a validated PoseLog or a :class:`~swarmmap.poselog.PoseLogFile`, read chunk
        by chunk); only ``x, y, cxx, cxy, cyy`` are used.
    score : ``"sum"`` (eq. 4.3 / 5.2), ``"visits"`` (the expected samples per cell), ``"mean-above-rho"``
        (eq. 6.3) or ``"mean-above-rho-relative"`` (eq. 6.3 relative to each sample's largest cell
        integral; see the module docstring).
    rho : the tolerance of eq. 6.3 (thesis: 0.05).
    scale_c : C of the linear rescale of the ``sum`` and ``visits`` scores to [0, C] (1 - e^-C close to one).
    filter_size : side of the moving-average filter; default 3 for the eq. 6.3 scores
        (section 6.2.1), none (1) for ``sum`` and ``visits``.
    window_sigma : cells within this many standard deviations of the mean are integrated.
    method : ``"exact"`` integrates every cell by normal CDFs (eq. 4.2); ``"fast"`` (default) does
        so too, except for correlated samples whose smallest standard deviation spans at least
        ``FAST_CELLS`` cells, where the midpoint rule with its curvature term is within 2e-5 of each
        integral relative to it (:mod:`swarmmap.maps.cells`); the two agree to 1e-3 in p_f on the
        thesis's Fig. 6.8 and on random logs (``tests/test_evidence.py``).
    """
    if score not in ("sum", "visits", "mean-above-rho", "mean-above-rho-relative"):
        raise ParameterError("score", score, "'sum', 'visits', 'mean-above-rho' or 'mean-above-rho-relative'")
    if method not in ("fast", "exact"):
        raise ParameterError("evidence", method, "'fast' or 'exact'")
    ny, nx = grid.shape
    blocks = 2 if ny * nx <= BLOCK_CELLS else 1
    scores = np.zeros((blocks, ny, nx))
    counts = np.zeros((blocks, ny, nx), np.int64)
    mode = {"sum": 0, "mean-above-rho": 1, "mean-above-rho-relative": 2, "visits": 3}[score]
    n = offset = 0
    for c in log.chunks(columns=("x", "y", "cxx", "cxy", "cyy")):  # the same sums, in the same order, as at once
        n += accumulate_blocks(np.ascontiguousarray(c.means), np.ascontiguousarray(c.covariances), grid.origin_m[0],
                               grid.origin_m[1], grid.cell_m[0], grid.cell_m[1], nx, ny, window_sigma, rho, mode,
                               scores, counts, GL_X, GL_W, GL_N, FAST_CELLS if method == "fast" else 0.0, offset)
        offset += len(c)
    s = scores[0] if blocks == 1 else scores[0] + scores[1]
    count = counts[0] if blocks == 1 else counts[0] + counts[1]
    if score in ("sum", "visits"):
        top = s.max()
        sc = s * (scale_c / top) if top > 0 else s
        p = -np.expm1(-sc)
        size = filter_size or 1
    else:
        with np.errstate(invalid="ignore", divide="ignore"):
            mean_score = np.where(count > 0, s / np.maximum(count, 1), 0.0)
        p = -np.expm1(-mean_score)
        size = 3 if filter_size is None else filter_size
    if size > 1:
        p = ndimage.uniform_filter(p, size=size, mode="nearest")
    return EvidenceGrid(grid=grid, p_free=np.clip(p, 0.0, 1.0), score=s, count=count, integrals=int(n))
