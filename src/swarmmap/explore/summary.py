"""What an exploration reports (thesis section 7.5.2, Figs. 7.8-7.9): robot 0's map counted by
the cubical filtration of its P, its cells misclassified against the true domain at that
threshold, the coverage reached and when, and the curves of the figures."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..maps import topology
from .config import ExplorationConfig
from .run import Exploration


@dataclass(frozen=True, eq=False)
class Assessment:
    """Robot 0's map of an :class:`~swarmmap.explore.run.Exploration`: the persistence of its P
    (values on vertices), the counted Betti numbers, the threshold (cells with P above it are
    occupied) and the fraction of its observed cells misclassified against the truth."""

    persistence: topology.Persistence
    betti0: int
    betti1: int
    threshold: float
    misclassified: float


def assess(result: Exploration, domain) -> Assessment:
    """Count robot 0's map by the default rule and compare it with ``domain`` at that threshold."""
    p, obs = result.maps[0].occupancy()
    pers = topology.occupancy_persistence(p, obs)
    count = topology.count_features(pers)
    threshold = count.delta_opt
    true_occ = domain.rasterize(result.maps[0].grid)
    misclassified = float(np.mean((p[obs] >= threshold) != true_occ[obs])) if obs.any() else float("nan")
    return Assessment(pers, count.betti0, count.betti1, threshold, misclassified)


def map_accuracy(occupied: np.ndarray, observed: np.ndarray, truth: np.ndarray) -> dict:
    """A map's accuracy against the true occupancy over its observed cells (all (ny, nx) bool):
    balanced accuracy, the mean of the occupied and the free cells' recall (NaN where the observed
    area holds none of one), and the IoU of the occupied cells."""
    pred, true = occupied[observed], truth[observed]
    recalls = [np.mean(pred[true]) if true.any() else np.nan, np.mean(~pred[~true]) if (~true).any() else np.nan]
    union = (pred | true).sum()
    return {"balanced_accuracy": float(np.mean(recalls)),
            "iou_occupied": float((pred & true).sum() / union) if union else float("nan")}


def union_map(result: Exploration, occupancies=None) -> tuple[np.ndarray, np.ndarray]:
    """The swarm's map: (P, the mean over the robots that observed each cell (0.5 where none did);
    observed by any robot), both (ny, nx). ``occupancies``: every map's ``occupancy()``, where the
    caller has them."""
    occupancies = occupancies if occupancies is not None else [m.occupancy() for m in result.maps]
    ps, obs = (np.array(v) for v in zip(*occupancies))
    seen = obs.sum(axis=0)
    return np.where(seen > 0, (ps * obs).sum(axis=0) / np.maximum(seen, 1), 0.5), seen > 0


def _first(times_s: np.ndarray, reached: np.ndarray) -> float | None:
    at = np.flatnonzero(reached)
    return float(times_s[at[0]]) if at.size else None


def exploration_summary(result: Exploration, assessment: Assessment, exploration: ExplorationConfig,
                        domain=None) -> dict:
    """The ``explore`` section of ``summary.json``: the strategy, the final coverage (per robot and
    of the swarm, and its spread between robots: max less min) and entropy, the times to 90 % and
    99 % union coverage (s, None if never), each robot's path length (mean and max, m), the overlap
    of the robots' own observations (:mod:`swarmmap.explore.overlap`), the bytes
    exchanged (in total and per robot per second; :func:`~swarmmap.explore.run.exchange_bytes`),
    the consensus spread, the map's count and misclassified fraction, with ``domain`` the accuracy
    of each robot's map (mean) and of the union's against the truth at the fixed threshold
    (:func:`map_accuracy`), and 61 points of the curves of Figs. 7.8-7.9."""
    every = np.unique(np.linspace(0, len(result.times_s) - 1, 61).round().astype(int))
    final = result.coverage[-1]
    out = {"strategy": exploration.strategy, "robots": exploration.robots, "duration_s": exploration.duration_s,
           "coverage_final": float(final.mean()), "coverage_spread": float(final.max() - final.min()),
           "coverage_union_final": float(result.coverage_union[-1]),
           "entropy_final_bits": float(result.entropy_bits[-1].mean()),
           "time_to_90pct_coverage_s": _first(result.times_s, result.coverage_union >= 0.9),
           "time_to_99pct_coverage_s": _first(result.times_s, result.coverage_union >= 0.99),
           "path_m_mean": float(result.path_m[-1].mean()), "path_m_max": float(result.path_m[-1].max()),
           "overlap": float(result.overlap[-1]),
           "bytes_exchanged": int(result.bytes_exchanged[-1]),
           "bytes_per_robot_s": float(result.bytes_exchanged[-1] / exploration.robots / max(result.times_s[-1], 1e-9)),
           "bytes_encoding": "per exchange 12 B per tile listed (key, content id), then each differing tile from "
                             "both robots: key 4 B, float32 log-odds, observed mask 1 bit per cell",
           "consensus_spread": float(1.0 - result.consensus_spread().min()),
           "exchanges": result.exchanges, "misclassified": assessment.misclassified,
           "threshold": assessment.threshold, "fixed_threshold": result.threshold,
           "misclassified_fixed_threshold": float(np.nanmean(result.misclassified[-1])),
           "betti0": assessment.betti0, "betti1": assessment.betti1,
           "series": {"t_s": result.times_s[every].tolist(),
                      "coverage": result.coverage[every].mean(axis=1).tolist(),
                      "coverage_union": result.coverage_union[every].tolist(),
                      "entropy_bits": result.entropy_bits[every].mean(axis=1).tolist()}}
    if domain is not None:
        truth = domain.rasterize(result.maps[0].grid)
        occupancies = [m.occupancy() for m in result.maps]  # each map's dense arrays, built once
        robots = [map_accuracy(p >= result.threshold, o, truth) for p, o in occupancies]
        p, o = union_map(result, occupancies)
        out["map_accuracy"] = {"threshold": result.threshold,
                               "robots_mean": {k: float(np.nanmean([r[k] for r in robots])) for k in robots[0]},
                               "union": map_accuracy(p >= result.threshold, o, truth)}
    return out
