"""Persistent homology of free-space maps (thesis sections 4.5, 5.4.1, 6.2.2, 7.5.2), with GUDHI.

* :func:`grid_persistence`: the filtration of section 5.4.1. Cell centres with p_f >= 1 - delta
  are vertices, joined to their 8 neighbours, every triangle filled; delta sweeps
  ``delta_range`` (default [0.1, 0.9]). Computed as the sublevel filtration of f = 1 - p_f on a
  GUDHI cubical complex whose top cells are the grid cells (T-construction): a cell's closed
  square enters at f, so diagonal neighbours meet at a corner. The union of closed squares and
  the 8-neighbour clique complex have the same nerve, hence the same persistence;
  :func:`flag_persistence` builds the clique complex explicitly (a SimplexTree) and the tests
  check the two agree.
* :func:`cubical_persistence` with ``construction="V"``: values on vertices (section 7.5.2).
* The chapter-4 point-cloud barcodes are in :mod:`swarmmap.maps.cloud`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import ParameterError

EMPTY = np.zeros((0, 2))


@dataclass(frozen=True, eq=False)
class Persistence:
    """Barcodes per homology dimension, (n, 2) arrays of [birth, death] (death = inf for arrows),
    over the filtration range ``range_`` = (lo, hi)."""

    intervals: dict[int, np.ndarray]
    range_: tuple[float, float]

    def bars(self, dim: int) -> np.ndarray:
        return self.intervals.get(dim, EMPTY)

    def arrows(self, dim: int) -> np.ndarray:
        """Bars still alive at the end of the range."""
        b = self.bars(dim)
        return b[~np.isfinite(b[:, 1])]

    def betti(self, dim: int) -> int:
        """Number of arrows in dimension ``dim`` (the thesis's count of components / obstacles)."""
        return int(len(self.arrows(dim)))

    @property
    def delta_opt(self) -> float:
        """The largest death among the non-arrow bars of every dimension (range start if none)."""
        deaths = [b[np.isfinite(b[:, 1]), 1] for b in self.intervals.values()]
        deaths = np.concatenate(deaths) if deaths else np.zeros(0)
        return float(deaths.max()) if deaths.size else float(self.range_[0])

    @property
    def alpha_opt(self) -> float:
        """The free/obstacle threshold alpha_opt = 1 - delta_opt (section 5.4.1)."""
        return 1.0 - self.delta_opt

    def to_dict(self) -> dict:
        return {"betti0": self.betti(0), "betti1": self.betti(1), "delta_opt": self.delta_opt,
                "alpha_opt": self.alpha_opt}


CountRule = Literal["noise", "persistence", "arrows", "gap"]
COUNT_RULES: tuple[str, ...] = ("noise", "persistence", "arrows", "gap")
NOISE_MIN_BARS = 50
"""The noise rule estimates the noise from the barcode only when it has at least this many bars."""


@dataclass(frozen=True, eq=False)
class FeatureCount:
    """How many components (``betti0``) and obstacles (``betti1``) a barcode shows under ``rule``.

    ``counted[dim]`` marks the bars of :meth:`Persistence.bars` counted as features; ``delta_opt`` is
    the threshold of section 5.4.1 under the rule (the largest death of an uncounted bar, kept below
    every counted bar's death) and ``alpha_opt = 1 - delta_opt`` the free/obstacle threshold of the
    segmentation, the roadmap and the metric map; ``delta_born`` (<= ``delta_opt``) the latest birth
    of a counted hole, so at any level from it to ``delta_opt`` every counted obstacle is enclosed by
    free cells (how far :func:`swarmmap.maps.segment.steepest_extent` may grow them); ``margin`` is the decision's margin in H1: the persistence of the weakest counted bar
    minus that of the strongest uncounted one (the range's width stands in for a missing side), so
    a small margin is a close call.
    """

    rule: str
    betti0: int
    betti1: int
    counted: dict[int, np.ndarray]
    delta_opt: float
    margin: float
    delta_born: float

    @property
    def alpha_opt(self) -> float:
        return 1.0 - self.delta_opt

    @property
    def alpha_born(self) -> float:
        return 1.0 - self.delta_born

    def to_dict(self) -> dict:
        return {"betti0": self.betti0, "betti1": self.betti1, "delta_opt": self.delta_opt, "alpha_opt": self.alpha_opt,
                "rule": self.rule, "margin": self.margin}


def bar_persistence(persistence: "Persistence", dim: int) -> np.ndarray:
    """Death minus birth of every bar of ``dim``, an arrow's death taken at the range's end."""
    b = persistence.bars(dim)
    return np.where(np.isfinite(b[:, 1]), b[:, 1], persistence.range_[1]) - b[:, 0]


def noise_persistence(p: np.ndarray, *, significance: float = 0.01) -> float:
    """The persistence that the longest noise bar of a barcode exceeds with probability ``significance``.

    The persistences ``p`` of a map's bars are mostly noise (hundreds of small holes and components
    in the free space) with a few long bars of real features. Their tail is modelled as exponential,
    its scale taken from the median and the 90 % quantile, beta = (Q90 - Q50) / ln 5, which a few
    real bars (under 10 % of them) do not move; the largest of n such bars exceeds
    Q50 + beta ln(n / (2 significance)) with probability about ``significance``. With fewer than
    :data:`NOISE_MIN_BARS` bars the noise is not estimated and 0 is returned.
    """
    p = np.asarray(p, float)
    p = p[p > 0]
    if p.size < NOISE_MIN_BARS:
        return 0.0
    q50, q90 = np.quantile(p, [0.5, 0.9])
    beta = float(q90 - q50) / np.log(5.0)
    return float(q50 + beta * np.log(0.5 * p.size / significance))


def arrow_floor(p: np.ndarray) -> float:
    """The least persistence of an arrow the noise rule counts: the 90 % quantile of the bars'
    persistences ``p`` (0 with fewer than :data:`NOISE_MIN_BARS` bars). An arrow born nearer the
    range's end than a typical noise bar is long cannot be told from a noise bar the end cut off
    (coarse maps have real holes born late, a speck of free cells in unexplored ground too)."""
    p = np.asarray(p, float)
    p = p[p > 0]
    return float(np.quantile(p, 0.9)) if p.size >= NOISE_MIN_BARS else 0.0


def count_features(persistence: "Persistence", *, rule: CountRule = "noise", min_persistence: float = 0.35,
                   significance: float = 0.01) -> FeatureCount:
    """Count the features of a barcode (thesis section 5.4.1 and beyond).

    ``rule``:

    * ``"arrows"``: the thesis's rule, the bars alive at the end of the range. It needs every
      obstacle to hold a cell with p_f below 1 - the range's end (0.1 by default); drifting
      estimates put samples inside small obstacles and their bars die just before.
    * ``"noise"`` (default): the arrows longer than a typical noise bar (:func:`arrow_floor`), and
      every bar longer than both ``min_persistence`` and what the map's own noise explains (:func:`noise_persistence` at ``significance``): a
      significance threshold from the barcode itself, so that it follows the localization's noise
      (a Type II map's noise bars persist over up to about 0.3 of the range, a coarse Type I map's
      over 0.5).
    * ``"persistence"``: the arrows, and every bar that persists over at least ``min_persistence``
      of the filtration (an obstacle whose interior is that much less free than the ring around it).
      ``min_persistence`` = 0.35 and ``significance`` = 0.01 were chosen on tuning beds of random
      domains and are measured on others (docs/notes/counting.md, "Counting rules").
    * ``"gap"``: the bars above the largest gap in the sorted persistences (a common TDA
      heuristic with no parameter; it always counts at least one bar).
    """
    lo, hi = persistence.range_
    counted, margins = {}, {}
    for dim in (0, 1):
        b = persistence.bars(dim)
        p = bar_persistence(persistence, dim)
        arrow = ~np.isfinite(b[:, 1])
        if rule == "arrows":
            keep = arrow
        elif rule == "persistence":
            keep = arrow | (p >= min_persistence)
        elif rule == "noise":
            keep = (arrow & (p > arrow_floor(p))) | (p >= max(min_persistence,
                                                               noise_persistence(p, significance=significance)))
        elif rule == "gap":
            keep = np.zeros(len(p), bool)
            if len(p):
                order = np.argsort(-p, kind="stable")
                steps = -np.diff(np.append(p[order], 0.0))
                keep[order[: int(np.argmax(steps)) + 1]] = True
        else:
            raise ParameterError("rule", rule, "one of " + ", ".join(COUNT_RULES))
        counted[dim] = keep
        width = hi - lo
        margins[dim] = (p[keep].min() if keep.any() else width) - (p[~keep].max() if (~keep).any() else 0.0)
    deaths = np.concatenate([persistence.bars(d)[~counted[d], 1] for d in (0, 1)])
    deaths = deaths[np.isfinite(deaths)]  # an uncounted arrow never dies
    delta = float(deaths.max()) if deaths.size else float(lo)
    kept_deaths = np.concatenate([persistence.bars(d)[counted[d], 1] for d in (0, 1)])
    kept_deaths = kept_deaths[np.isfinite(kept_deaths)]
    if kept_deaths.size and delta >= kept_deaths.min():
        delta = float(np.nextafter(kept_deaths.min(), -np.inf))  # the counted holes must still be open
    delta = max(delta, float(lo))
    births = persistence.bars(1)[counted[1], 0]
    return FeatureCount(rule=rule, betti0=int(counted[0].sum()), betti1=int(counted[1].sum()), counted=counted,
                        delta_opt=delta, margin=float(margins[1]),
                        delta_born=min(delta, float(births.max())) if births.size else delta)


def clip_to_range(pairs: dict[int, np.ndarray], lo: float, hi: float) -> dict[int, np.ndarray]:
    """Each dimension's (birth, death) pairs within [lo, hi]: births from lo, deaths after hi as
    arrows (inf), bars born after hi or of no length dropped."""
    out = {}
    for dim, b in pairs.items():
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        b = b[b[:, 0] <= hi]
        birth = np.maximum(b[:, 0], lo)
        death = np.where(b[:, 1] > hi, np.inf, b[:, 1])
        keep = death > birth
        out[dim] = np.column_stack([birth[keep], death[keep]])
    return out


def range_values(p_free: np.ndarray, delta_range) -> tuple[np.ndarray, float, float]:
    """(f = 1 - p_f raised to lo, and 2 (never entering) above hi; lo; hi) for ``delta_range``."""
    lo, hi = (float(v) for v in delta_range)
    if not 0.0 <= lo < hi <= 1.0:
        raise ParameterError("delta_range", list(delta_range), "[lo, hi] with 0 <= lo < hi <= 1")
    f = 1.0 - np.asarray(p_free, dtype=float)
    f = np.where(f > hi, 2.0, np.maximum(f, lo))  # cells never entering the range stay out
    return f, lo, hi


def _top_cell_pairs(values: np.ndarray, *, public: bool = False) -> list[np.ndarray]:
    """H0 and H1 of the T-construction by GUDHI's 2-D fast path (``Persistence_on_rectangle``).

    Its public door, ``gudhi.sklearn``'s ``CubicalPersistence``, imports scikit-learn, a second
    at start-up, so grids of at least 3 x 3 call the compiled function that class calls (the
    class handles thinner grids itself); the door is the fallback should GUDHI move it, and
    ``public=True`` takes it (a test checks both give the same pairs)."""
    if not public and min(values.shape) >= 3:
        try:
            from gudhi._pers_cub_low_dim_ext import _persistence_on_rectangle_from_top_cells
        except ImportError:
            pass
        else:
            return _persistence_on_rectangle_from_top_cells(values, 0.0)
    from gudhi.sklearn.cubical_persistence import CubicalPersistence

    cp = CubicalPersistence(homology_dimensions=[0, 1], input_type="top_dimensional_cells", n_jobs=1)
    return cp.fit_transform([values])[0]


def cubical_pairs(values: np.ndarray, *, construction: Literal["V", "T"]) -> dict[int, np.ndarray]:
    """Sublevel-set persistence pairs (birth, death; death inf for an essential class) in
    dimensions 0 and 1 of a 2-D array on a cubical complex: the T-construction (values on the
    pixels, 8-connected: the section-5.4.1 filtration) or the V-construction (values on the
    vertices, 4-connected: section 7.5.2).

    Both run GUDHI's 2-D fast path for top-dimensional cells. The V-construction gets there by
    the duality of Bleile et al. (arXiv:2102.11397, GUDHI issue 1384): the V-diagram of ``f`` in
    dimension k is the T-diagram of ``-f``, framed by a border at ``-inf``, in dimension 1 - k,
    each pair (b, d) read as (-d, -b); the frame's own essential class is dropped. Tests check
    both against GUDHI's general cubical complex on grids with ties."""
    v = np.ascontiguousarray(values, dtype=np.float64)
    if v.ndim != 2:
        raise ParameterError("values", f"an array of shape {v.shape}", "a 2-D grid")
    if construction == "T":
        h0, h1 = _top_cell_pairs(v)
        return {0: np.asarray(h0, float).reshape(-1, 2), 1: np.asarray(h1, float).reshape(-1, 2)}
    framed = np.empty((v.shape[0] + 2, v.shape[1] + 2))
    framed[[0, -1], :] = framed[:, [0, -1]] = -np.inf
    np.negative(v, out=framed[1:-1, 1:-1])
    t0, t1 = (np.asarray(d, float).reshape(-1, 2) for d in _top_cell_pairs(framed))
    t0 = t0[np.isfinite(t0[:, 0])]  # the frame's component, born at -inf
    return {0: -t1[:, ::-1], 1: -t0[:, ::-1]}


def grid_persistence(p_free: np.ndarray, *, delta_range=(0.1, 0.9)) -> Persistence:
    """H0 and H1 barcodes of the section-5.4.1 filtration of a p_f grid (ny, nx).

    Implements the filtration delta = 1 - alpha of section 5.4.1 (8-connectivity: the cubical
    T-construction, :func:`cubical_pairs`).

    Examples
    --------
    A p_f grid of a 2 m domain with two blurred obstacles has one component and two holes:

    >>> import numpy as np
    >>> from scipy import ndimage
    >>> from swarmmap.maps.topology import grid_persistence
    >>> p = np.ones((50, 50))
    >>> p[10:20, 10:20] = p[30:40, 28:42] = 0.0
    >>> pers = grid_persistence(ndimage.gaussian_filter(p, 1.5))
    >>> pers.betti(0), pers.betti(1)
    (1, 2)
    """
    f, lo, hi = range_values(p_free, delta_range)
    return Persistence(clip_to_range(cubical_pairs(f, construction="T"), lo, hi), (lo, hi))


def cubical_persistence(values: np.ndarray, *, construction: Literal["V", "T"] = "V",
                        value_range=(0.1, 0.9)) -> Persistence:
    """Sublevel persistence of ``values`` on a cubical complex (section 7.5.2 uses the V-construction:
    values on vertices, a square present when its four corners are)."""
    lo, hi = (float(v) for v in value_range)
    v = np.asarray(values, dtype=float)
    v = np.where(v > hi, 2.0, np.maximum(v, lo))
    return Persistence(clip_to_range(cubical_pairs(v, construction=construction), lo, hi), (lo, hi))


def occupancy_persistence(p_occupied: np.ndarray, observed: np.ndarray) -> Persistence:
    """The section-7.5.2 barcode of an occupancy map: sublevel persistence of P on the cubical
    V-construction over [0, 1], unobserved cells at P = 1 (they enter last, as obstacles)."""
    return cubical_persistence(np.where(observed, p_occupied, 1.0), construction="V", value_range=(0.0, 1.0))


def flag_persistence(p_free: np.ndarray, *, delta_range=(0.1, 0.9)) -> Persistence:
    """The section-5.4.1 complex built literally: vertices at cell centres, 8-neighbour edges and
    every triangle, lower-star values f = 1 - p_f, in a GUDHI SimplexTree. Slower reference of
    :func:`grid_persistence`."""
    import gudhi

    f, lo, hi = range_values(p_free, delta_range)
    ny, nx = f.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    st = gudhi.SimplexTree()
    st.insert_batch(idx.reshape(1, -1), f.ravel())
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    fv = f.ravel()
    edges = np.concatenate([np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()]),
                            np.stack([idx[:-1, :].ravel(), idx[1:, :].ravel()]),
                            np.stack([a, d]), np.stack([b, c])], axis=1)
    st.insert_batch(edges, fv[edges].max(axis=0))
    tris = np.concatenate([np.stack(t) for t in ((a, b, c), (a, b, d), (a, c, d), (b, c, d))], axis=1)
    st.insert_batch(tris, fv[tris].max(axis=0))
    st.compute_persistence(homology_coeff_field=2, min_persistence=0.0, persistence_dim_max=False)
    pairs = {dd: st.persistence_intervals_in_dimension(dd) for dd in (0, 1)}
    return Persistence(clip_to_range(pairs, lo, hi), (lo, hi))
