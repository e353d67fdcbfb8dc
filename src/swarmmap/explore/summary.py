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


def exploration_summary(result: Exploration, assessment: Assessment, exploration: ExplorationConfig) -> dict:
    """The ``explore`` section of ``summary.json``: the strategy, the final coverage (per robot and
    of the swarm) and entropy, the time to 90 % union coverage (s, None if never), the consensus
    spread, the map's count and misclassified fraction, and 61 points of the curves of Figs. 7.8-7.9."""
    reached = np.flatnonzero(result.coverage_union >= 0.9)
    every = np.unique(np.linspace(0, len(result.times_s) - 1, 61).round().astype(int))
    return {"strategy": exploration.strategy, "robots": exploration.robots, "duration_s": exploration.duration_s,
            "coverage_final": float(result.coverage[-1].mean()),
            "coverage_union_final": float(result.coverage_union[-1]),
            "entropy_final_bits": float(result.entropy_bits[-1].mean()),
            "time_to_90pct_coverage_s": float(result.times_s[reached[0]]) if reached.size else None,
            "consensus_spread": float(1.0 - result.consensus_spread().min()),
            "exchanges": result.exchanges, "misclassified": assessment.misclassified,
            "threshold": assessment.threshold, "fixed_threshold": result.threshold,
            "misclassified_fixed_threshold": float(np.nanmean(result.misclassified[-1])),
            "betti0": assessment.betti0, "betti1": assessment.betti1,
            "series": {"t_s": result.times_s[every].tolist(),
                       "coverage": result.coverage[every].mean(axis=1).tolist(),
                       "coverage_union": result.coverage_union[every].tolist(),
                       "entropy_bits": result.entropy_bits[every].mean(axis=1).tolist()}}
