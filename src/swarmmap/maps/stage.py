"""Maps from a PoseLog (thesis chapters 4-6): the ``[mapping]`` options and the stage that makes them.

:func:`make_maps` runs the chain evidence grid (eqs. 4.2-4.3, 5.2, 6.3) -> persistence of the
section-5.4.1 filtration -> threshold alpha_opt -> obstacle segmentation (Algorithm 2, grown to
the steepest edge where the evidence is blurred over cells) ->
AGVD roadmap (Algorithm 3) and metric map (chapter 6), and optionally the chapter-4 Rips
barcode; it computes only and returns a frozen :class:`MapResult`. Writing its files is
:mod:`swarmmap.io.runfiles`'s, drawing it :mod:`swarmmap.viz`'s.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np

from ..config import at_most, cell, nonneg, open_probability, option, positive, probability
from ..errors import LogFormatError
from ..grid import GridGeometry
from ..poselog import PoseLog

if TYPE_CHECKING:  # the stages are imported when make_maps runs; their types name the fields here
    import networkx as nx

    from ..domains.domain import Topology
    from .evidence import EvidenceGrid
    from .roadmap import AGVD
    from .segment import Segmentation
    from .topology import FeatureCount, Persistence
from .cloud import RipsConstruction
from .topology import CountRule

MapMethod = Literal["topological", "metric", "rips"]
MAP_METHODS: tuple[str, ...] = get_args(MapMethod)
"""Every map :func:`make_maps` can make, in the order it makes them."""

EvidenceScore = Literal["auto", "sum", "visits", "mean-above-rho", "mean-above-rho-relative"]
ObstacleExtent = Literal["auto", "threshold", "steepest"]


@dataclass(frozen=True)
class MappingConfig:
    """``[mapping]``: the evidence grid and the maps made from it (chapters 4-6)."""

    resolution_m: float = option(0.02, check=cell, doc="grid cell size, metres")
    score: EvidenceScore = option(
        "auto", doc="eq. 4.3/5.2 sum | visits (the expected samples per cell, whatever their sigma) | eq. 6.3 mean above "
        "rho | eq. 6.3 relative to each sample's largest cell integral | auto (for rssi eq. 6.3, relative where the "
        "median sigma exceeds a cell; for odometry+boundary-fix visits; else sum)")
    rho: float = option(0.05, check=probability, doc="tolerance rho of eq. 6.3")
    scale_c: float = option(5.0, check=positive, doc="C of the sum and visits scores' rescale to [0, C]")
    filter_size: int | None = option(None, check=at_most(999), doc="moving-average side (default 3 for eq. 6.3, else 1)")
    evidence: Literal["fast", "exact"] = option(
        "fast", doc="cell integrals: exact normal CDFs for every sample | fast: the same, except the midpoint rule with "
        "its curvature term for correlated samples whose sigma spans at least 4 cells (p_f within 1e-3 of exact)")
    window_sigma: float = option(6.0, check=lambda v: None if 0 < v <= 50 else "a number of sigma in (0, 50]",
                                 doc="cells within this many sigma are integrated")
    delta_range: tuple[float, float] = option((0.1, 0.9), doc="filtration range of delta = 1 - alpha")
    count_rule: CountRule = option(
        "noise", doc="features counted: arrows and bars longer than the map's noise explains and than "
        "count_min_persistence | arrows and bars longer than count_min_persistence | arrows (the thesis's rule) | "
        "above the largest gap")
    count_min_persistence: float = option(0.35, check=probability, doc="the least persistence of a counted bar")
    count_significance: float = option(
        0.01, check=open_probability, doc="noise rule: the chance that the longest noise bar is counted")
    extent: ObstacleExtent = option(
        "auto", doc="how far the obstacles alpha_opt finds extend: to alpha_opt (the thesis) | to the level of "
        "the steepest p_f edge (hysteresis) | auto (steepest where the median sigma exceeds a cell, else threshold)")
    methods: tuple[MapMethod, ...] = option(("topological", "metric"), doc="maps to make: topological, metric, rips")
    rips_construction: RipsConstruction = option(
        "alpha-opt", doc="the rips method's barcode: alpha-opt (Algorithm 1's cloud at the grid barcode's alpha_opt, "
        "a rips_complex filtration up to 3 Delta, its arrows counted) | thesis (the same at rips_threshold) | p_f "
        "(landmarks of uniform samples, their Delaunay triangulation filtered by 1 - p_f over delta_range, counted "
        "by count_rule)")
    rips_samples: int = option(16000, check=at_most(10_000_000), doc="Algorithm 1 samples")
    rips_threshold: float = option(0.2, check=probability, doc="thesis: Algorithm 1's rejection threshold on p_f")
    rips_landmarks: int | None = option(
        None, check=lambda v: None if v is None else at_most(5_000)(v),
        doc="max-min landmarks (default: 1000, the thesis's; for p_f one per 3 grid cells, 1000 to 5000)")
    rips_complex: Literal["rips", "alpha"] = option("rips", doc="thesis, alpha-opt: Rips (the thesis's) or alpha complex")
    prune_m: float = option(0.1, check=nonneg, doc="roadmap spurs shorter than this are pruned, m")
    prune_clearance_m: float = option(
        0.04, check=nonneg, doc="roadmap spurs ending nearer than this to an obstacle are pruned, m")
    max_outside_fraction: float = option(
        0.25, check=probability, doc="refuse a PoseLog with more of its estimated positions outside the domain "
        "than this (drifting odometry puts a few % outside near the walls)")


def resolve_score(score: EvidenceScore, localization_model: str | None, *, sigma_m: float = 0.0,
                  cell_m: float = 1.0) -> str:
    """``"auto"``: for RSSI localization (chapter 6) eq. 6.3's mean above rho, relative to each
    sample's largest cell integral where the median position sigma ``sigma_m`` exceeds the cell
    ``cell_m`` (then eq. 6.3 as printed discards the samples: the thesis's 20 m Fig. 6.8 maps right
    only on 0.2 m cells, the relative score on 0.05-0.2 m cells; docs/notes/counting.md); for Type I
    odometry, whose boundary fixes make sigma small at the walls and large in the middle,
    ``"visits"`` (eq. 5.2 weighs the sharp samples more, and a large open domain's interior then
    reads as one obstacle; docs/notes/counting.md, "Open domains"); else eq. 5.2's sum."""
    if score != "auto":
        return score
    if localization_model == "odometry+boundary-fix":
        return "visits"
    if localization_model != "rssi":
        return "sum"
    return "mean-above-rho-relative" if sigma_m > cell_m else "mean-above-rho"


def streamed_median(pieces, *, hold: int = 1 << 20) -> float:
    """``np.median`` of the values that the arrays of ``pieces()`` hold together, exactly, holding
    at most ``hold`` of them at once: the two middle ranks are narrowed down by histograms over
    repeated passes (``pieces`` is called once per pass). A quantile sketch (t-digest) would need one
    pass but is approximate; the median decides the score and the warnings, so it must equal the
    in-memory one."""
    n, lo, hi = 0, math.inf, -math.inf
    for a in pieces():
        if a.size:
            n, lo, hi = n + a.size, min(lo, float(a.min())), max(hi, float(a.max()))
    if n == 0:
        return math.nan
    if n <= hold:
        return float(np.median(np.concatenate(list(pieces()))))
    return 0.5 * (_kth_smallest(pieces, (n - 1) // 2, lo, hi, hold) + _kth_smallest(pieces, n // 2, lo, hi, hold))


def _kth_smallest(pieces, k: int, lo: float, hi: float, hold: int) -> float:
    below = 0  # values known to lie below [lo, hi]; the k-th smallest lies inside it
    while True:
        if lo == hi:  # every value left is this one (a fixed sigma, say): nothing to collect
            return lo
        counts = np.zeros(1024, np.int64)
        edges = np.linspace(lo, hi, 1025)
        for a in pieces():
            a = a[(a >= lo) & (a <= hi)]
            counts += np.histogram(a, bins=edges)[0]
        if counts.sum() <= hold:
            vals = np.sort(np.concatenate([a[(a >= lo) & (a <= hi)] for a in pieces()]))
            return float(vals[k - below])
        c = np.cumsum(counts)
        j = int(np.searchsorted(c, k - below, side="right"))
        below += int(c[j - 1]) if j else 0
        lo, hi = float(edges[j]), float(np.nextafter(edges[j + 1], -math.inf)) if j < 1023 else hi


def median_sigma(log) -> float:
    """The median position sigma of a PoseLog's samples (in memory or a file), m."""
    return streamed_median(lambda: (np.sqrt(0.5 * (c["cxx"] + c["cyy"])) for c in log.chunks(columns=("cxx", "cyy"))))


def discarded_samples(sigma: float, grid: GridGeometry, rho: float) -> str | None:
    """A warning when eq. 6.3 as printed will discard most samples: a median sample (sigma m) would
    have its largest cell integral, were it centred in a cell, below twice ``rho`` (off-centre
    samples have less)."""
    cell = min(grid.cell_m)
    peak = math.erf(cell / (2.0 * math.sqrt(2.0) * sigma)) ** 2 if sigma > 0 else 1.0
    if peak >= 2.0 * rho:
        return None
    return (f"mapping.score = 'mean-above-rho' with {cell:g} m cells and sigma {sigma:.3g} m: a sample's largest "
            f"cell integral is {peak:.3g}, below rho = {rho:g}, so eq. 6.3 discards the samples; expected "
            f"score = 'mean-above-rho-relative' (or 'auto') or cells of at least {2.0 * sigma:.3g} m")


@dataclass(frozen=True, eq=False)
class MapResult:
    """Every map :func:`make_maps` made from one PoseLog.

    ``evidence`` (:class:`~swarmmap.maps.evidence.EvidenceGrid`), ``persistence`` (the section-5.4.1
    barcode), ``count`` (its features under the config's rule, :class:`~swarmmap.maps.topology.FeatureCount`),
    ``segmentation`` at the count's threshold grown to ``extent`` (``[mapping] extent``),
    ``occupied`` (ny, nx) bool; with ``topological``
    the ``agvd`` and its ``roadmap`` graph; with ``metric`` the ``metric`` numbers; with ``rips``
    the ``rips`` barcode (:mod:`swarmmap.maps.cloud`), its count ``rips_count``, its ``landmarks``
    (k, 2) m and their covering radius ``rips_delta_m``; ``warnings`` what no user should miss;
    ``truth`` the true occupancy raster when known.
    """

    grid: GridGeometry
    config: MappingConfig
    score: str
    evidence: EvidenceGrid
    evidence_s: float
    persistence: Persistence
    count: FeatureCount
    segmentation: Segmentation
    extent: float
    occupied: np.ndarray
    truth: np.ndarray | None = None
    truth_topology: Topology | None = None
    agvd: AGVD | None = None
    roadmap: nx.Graph | None = None
    metric: dict | None = None
    rips: Persistence | None = None
    rips_count: FeatureCount | None = None
    landmarks: np.ndarray | None = None
    rips_delta_m: float | None = None
    warnings: tuple[str, ...] = ()

    @property
    def threshold(self) -> float:
        """alpha_opt: cells with p_f below it are obstacle cells."""
        return self.count.alpha_opt

    def summary(self) -> dict:
        """The sections of ``summary.json`` (docs/outputs.md)."""
        grid, ev, count, seg = self.grid, self.evidence, self.count, self.segmentation
        out: dict = {"evidence": {"score": self.score, "cells": list(grid.shape), "resolution_m": min(grid.cell_m),
                                  "integrals": ev.integrals, "method": self.config.evidence,
                                  "seconds": round(self.evidence_s, 3)}}
        if self.truth_topology is not None:
            out["truth"] = {"betti0": self.truth_topology.betti0, "betti1": self.truth_topology.betti1}
        if self.roadmap is not None:
            out["topology"] = {**count.to_dict(), "alpha_extent": self.extent}
            if self.truth_topology is not None:  # the success of Figs. 6.9e-6.11e
                out["topology"]["correct"] = (count.betti0, count.betti1) == (self.truth_topology.betti0,
                                                                            self.truth_topology.betti1)
            out["segmentation"] = {"obstacles": seg.obstacles, "components": seg.n,
                                   "agrees_with_h1": seg.obstacles == count.betti1}
            g = self.roadmap
            out["roadmap"] = {"nodes": g.number_of_nodes(), "edges": g.number_of_edges(),
                              "length_m": float(sum(d["length_m"] for _, _, d in g.edges(data=True)))}
        if self.metric is not None:
            out["metric"] = dict(self.metric)
        if self.warnings:
            out["warnings"] = list(self.warnings)
        if self.rips is not None:
            rc = self.rips_count
            out["rips"] = {"construction": self.config.rips_construction, "betti0": rc.betti0, "betti1": rc.betti1,
                           "rule": rc.rule, "margin": rc.margin, "landmarks": len(self.landmarks),
                           "covering_radius_m": self.rips_delta_m}
            if self.config.rips_construction != "p_f":
                out["rips"]["complex"] = self.config.rips_complex
            if self.truth_topology is not None:
                out["rips"]["correct"] = (rc.betti0, rc.betti1) == (self.truth_topology.betti0,
                                                                   self.truth_topology.betti1)
        return out


def check_log_in_grid(log: PoseLog, grid: GridGeometry, *, max_outside_fraction: float) -> None:
    """Refuse an empty PoseLog, or one with more than ``max_outside_fraction`` of its estimated
    positions outside ``grid`` (a log in another frame, or shifted, maps into nonsense)."""
    if len(log) == 0:
        raise LogFormatError("the pose log has no rows; expected at least one sample")
    n_out = 0
    for c in log.chunks(columns=("x", "y")):
        n_out += int(np.count_nonzero(~grid.to_index(c.means, outside="mask")[2]))
    if n_out > max_outside_fraction * len(log):
        xmin, xmax, ymin, ymax = grid.bounds_m
        raise LogFormatError(
            f"the pose log has {n_out} of its {len(log)} samples ({n_out / len(log):.0%}) outside the domain "
            f"[{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] m; expected at most {max_outside_fraction:.0%} "
            "(mapping.max_outside_fraction; is the log in the domain's frame, its localization drifting?)")


def dotted_evidence(log: PoseLog, grid: GridGeometry, sigma: float) -> str | None:
    """A warning when the eq. 5.2 sum score on ``grid`` will be dots, not a map (``sigma``: the log's
    median position sigma, m): consecutive samples of
    a robot lie further apart than two cells and than a sample's +-2 sigma footprint, so free cells
    between them get no evidence and read as obstacles (Type I odometry, 0.08 m between samples and
    sigma about 0.01 m, counts no run right on 0.02 m cells and every run on 0.05 m cells; Type II,
    sigma about 0.04 m, maps well on 0.02 m cells: docs/notes/counting.md)."""
    steps = _robot_steps(log)
    if steps is None:
        return None
    spacing = streamed_median(steps)
    cell = max(grid.cell_m)
    if cell < spacing / 2 and 4 * sigma < spacing:
        return (f"mapping.resolution_m = {cell:g}: samples lie {spacing:.3g} m apart along a robot's path with sigma "
                f"{sigma:.3g} m, so the sum score leaves free cells between them empty; expected cells of at least "
                f"{spacing / 2:.3g} m (or more frequent samples, swarm.record_every_s)")
    return None


class _OutOfOrder(Exception):
    pass


def _robot_steps(log):
    """``pieces`` for :func:`streamed_median`: the distances between consecutive samples of each
    robot in time order, chunk by chunk, a chunk's first sample of a robot joined to the robot's
    last one before it; None when no robot has two samples. Where a robot's samples do not come in
    time order across chunks (a log sorted otherwise), the whole log's robot, t, x, y are sorted
    at once instead."""
    cols = ("robot", "t", "x", "y")

    def steps(chunks):
        prev = {k: np.empty(0, np.int64 if k == "robot" else float) for k in cols}
        for c in chunks():
            robot, t, x, y = (np.concatenate([prev[k], c[k]]) for k in cols)
            held = np.arange(robot.size) < prev["robot"].size
            o = np.lexsort((~held, t, robot))  # by robot, then time; a held sample first among ties
            robot, t, x, y, held = robot[o], t[o], x[o], y[o], held[o]
            same = robot[1:] == robot[:-1]
            if np.any(held[1:] & same):  # a robot's sample earlier than one of a previous chunk
                raise _OutOfOrder
            dx, dy = np.diff(x), np.diff(y)
            yield np.sqrt(dx * dx + dy * dy)[same]
            last = np.append(~same, True)
            prev = {"robot": robot[last], "t": t[last], "x": x[last], "y": y[last]}

    def chunks():
        return log.chunks(columns=cols)

    try:
        n = sum(a.size for a in steps(chunks))
    except _OutOfOrder:
        whole = PoseLog({k: np.concatenate([c[k] for c in log.chunks(columns=cols)]) for k in cols})

        def chunks():
            return iter([whole])

        n = sum(a.size for a in steps(chunks))
    return (lambda: steps(chunks)) if n else None


def make_maps(log: PoseLog, grid: GridGeometry, config: MappingConfig, *, localization_model: str | None = None,
              truth: np.ndarray | None = None, truth_topology=None,
              rng: np.random.Generator | int | None = None) -> MapResult:
    """Every map of ``config.methods`` from ``log`` on ``grid``.

    Parameters
    ----------
    log : the samples (a validated PoseLog, or a :class:`~swarmmap.poselog.PoseLogFile`, read chunk
        by chunk); estimated means and covariances are used.
    grid : the map's grid, usually ``GridGeometry.covering(domain.origin_m, domain.size_m, resolution_m)``.
    config : the ``[mapping]`` options.
    localization_model : decides ``score = "auto"`` (:func:`resolve_score`).
    truth : (ny, nx) bool true occupancy on ``grid``, for the metric map's error (MAE).
    truth_topology : the domain's :class:`~swarmmap.domains.domain.Topology`, reported beside the barcode.
    rng : the stream of the Rips point cloud (Algorithm 1).

    Examples
    --------
    Thesis section 5.7 (the demo): 50 robots with odometry for 160 s count the two obstacles.

    >>> from swarmmap import GridGeometry
    >>> from swarmmap.domains import builtin
    >>> from swarmmap.maps.stage import MappingConfig, make_maps
    >>> from swarmmap.sim import LocalizationConfig, SwarmConfig, simulate
    >>> d = builtin("two-obstacles")
    >>> sim = simulate(d, SwarmConfig(robots=50, duration_s=160.0), LocalizationConfig(), rng=7)
    >>> grid = GridGeometry.covering(d.origin_m, d.size_m, 0.02)
    >>> maps = make_maps(sim.log, grid, MappingConfig(), truth=d.rasterize(grid))
    >>> maps.persistence.betti(1), maps.segmentation.obstacles, d.topology().betti1
    (2, 2, 2)
    """
    from . import cloud, evidence, metric, roadmap, segment, topology

    if not log.has_covariance:
        raise LogFormatError("the pose log has no covariance (cxx, cxy, cyy), which the evidence maps need: import "
                             "the log again with --sigma-m S (the position std, m); `swarmmap map occupancy` maps "
                             "its laser scans without one")
    check_log_in_grid(log, grid, max_outside_fraction=config.max_outside_fraction)
    sigma = median_sigma(log)
    score = resolve_score(config.score, localization_model, sigma_m=sigma, cell_m=max(grid.cell_m))
    warning = (dotted_evidence(log, grid, sigma) if score in ("sum", "visits") else
               discarded_samples(sigma, grid, config.rho) if score == "mean-above-rho" else None)
    t0 = time.perf_counter()
    ev = evidence.free_probability(log, grid, score=score, rho=config.rho, scale_c=config.scale_c,
                                   filter_size=config.filter_size, window_sigma=config.window_sigma,
                                   method=config.evidence)
    t_ev = time.perf_counter() - t0
    pers = topology.grid_persistence(ev.p_free, delta_range=config.delta_range)
    count = topology.count_features(pers, rule=config.count_rule, min_persistence=config.count_min_persistence,
                                    significance=config.count_significance)
    steep = config.extent == "steepest" or (config.extent == "auto" and sigma > max(grid.cell_m))
    extent = segment.steepest_extent(ev.p_free, count.alpha_opt, count.alpha_born) if steep else count.alpha_opt
    seg = segment.segment_obstacles(ev.p_free, count.alpha_opt, extent=extent)
    occupied = seg.labels > 0
    vd = graph = met = rp = marks = delta = None
    if "topological" in config.methods:
        vd = roadmap.agvd(~occupied, seg.labels, grid)
        graph = roadmap.roadmap_graph(vd, prune_m=config.prune_m, prune_clearance_m=config.prune_clearance_m)
    if "metric" in config.methods:
        sig_max = math.sqrt(max(float(np.linalg.eigvalsh(c.covariances)[:, 1].max())
                                for c in log.chunks(columns=("cxx", "cxy", "cyy"))))
        covered = ev.count > 0
        n_pi = int(np.median(ev.count[covered])) if covered.any() else 0
        met = {"threshold": count.alpha_opt, "extent_threshold": extent}
        if truth is not None:
            met["mae"] = metric.misclassification(occupied, truth)
        met.update(bound_6_27=metric.bound_6_27(sig_max, min(grid.cell_m), n_pi), sigma_max_m=sig_max,
                   median_P_i=n_pi)
    warnings = [warning] if warning else []
    rcount = None
    if "rips" in config.methods:
        rp, rcount, marks, delta, more = cloud.cloud_count(ev.p_free, grid, config, grid_count=count,
                                                           segmentation=seg, rng=rng)
        warnings += more
    return MapResult(grid=grid, config=config, score=score, evidence=ev, evidence_s=t_ev, persistence=pers,
                     count=count, segmentation=seg, extent=extent, occupied=occupied, truth=truth, truth_topology=truth_topology,
                     agvd=vd, roadmap=graph, metric=met, rips=rp, rips_count=rcount, landmarks=marks,
                     rips_delta_m=delta, warnings=tuple(warnings))
