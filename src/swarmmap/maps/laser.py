"""Occupancy grids of real laser logs: every scan of an imported log's Scans table
(:mod:`swarmmap.io.scans`) into one grid (``swarmmap map occupancy``).

Three models (``LaserConfig.model``):

* ``"counting"`` (the default): per cell the scans whose beams ended in it (hits) and those whose
  beams only passed through it (passes); P(occupied) = hits / (hits + passes), the reflection
  probability of offline mapping from corrected poses (Thrun, Burgard and Fox, Probabilistic
  Robotics, 9.2's counting model; gmapping's and Hector's map output), occupied at or above 0.25
  (gmapping's ``occ_thresh``);
* ``"log-odds"`` and ``"thesis"``: chapter 7's inverse sensor models
  (:mod:`swarmmap.explore.occupancy`).

Each scan counts once per cell, a hit winning over a pass, so that beams grazing a wall along its
length do not erase it within the scan that hits it head-on. A beam at or above its scan's
``range_max`` (or +inf) is a no-return (REP 117): no obstacle, and free space only up to the
usable range (``max_usable_range_m``; by default the 99th percentile of the log's hit ranges, the
distance the scanner reliably returns, as gmapping's ``maxUrange`` is set below ``maxRange``).
Hits beyond the usable range are cut there and become no-returns, as gmapping's ``maxUrange`` cuts
every beam (``range_cap_m``). By default (``no_returns = "bounded"``) a no-return clears no farther
than the nearest hits on either side of it in its scan: a beam through a window or a doorway
clears up to the frame, not the space outside, and a dropout on a dark surface does not erase the
furniture behind it. Cells no beam reached stay unknown.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from ..config import cell, option, positive, probability
from ..explore.occupancy import OccupancyConfig, OccupancyMap, census, scan_window, update
from ..grid import GridGeometry


def _optional_positive(v):
    return None if v is None else positive(v)


@dataclass(frozen=True)
class LaserConfig:
    """How ``swarmmap map occupancy`` maps a log's laser scans."""

    model: Literal["counting", "log-odds", "thesis"] = option(
        "counting", doc="hits / (hits + passes) per cell | chapter 7's log-odds | chapter 7's Algorithm 4")
    resolution_m: float = option(0.1, check=cell, doc="cell size, m")
    threshold: float | None = option(
        None, check=probability, doc="P at or above which an observed cell is occupied (default 0.25 for counting, "
        "gmapping's occ_thresh; 0.5 for log-odds; 0.8 for the thesis's model)")
    max_usable_range_m: float | None = option(
        None, check=_optional_positive, doc="no-returns clear free space up to this range, m (default: the 99th "
        "percentile of the log's hit ranges)")
    range_cap_m: float | None = option(
        None, check=_optional_positive, doc="hits beyond this range are cut there and count as no-returns, m "
        "(default: the usable range)")
    no_returns: Literal["bounded", "usable", "ignore"] = option(
        "bounded", doc="a no-return clears up to the usable range, but no farther than the nearest hits on either "
        "side of it in its scan | up to the usable range | not at all (costmap_2d's inf_is_valid: false)")
    margin_m: float = option(1.0, check=positive, doc="the grid covers the scan poses and hits with this margin, m")

    def occupancy(self) -> OccupancyConfig:
        """The chapter-7 map configuration of the log-odds and thesis models."""
        return OccupancyConfig(model="thesis" if self.model == "thesis" else "log-odds",
                               resolution_m=self.resolution_m, threshold=self.threshold)

    @property
    def fixed_threshold(self) -> float:
        """``threshold``, or the model's default."""
        if self.threshold is not None:
            return self.threshold
        return 0.25 if self.model == "counting" else self.occupancy().fixed_threshold


@dataclass(frozen=True, eq=False)
class LaserMap:
    """A laser log's map: P(occupied) (ny, nx) on ``grid`` where ``observed``; for the counting
    model its hit and pass counts too; the usable range the no-returns cleared to and the range
    longer hits were cut at, m."""

    grid: GridGeometry
    p_occupied: np.ndarray
    observed: np.ndarray
    usable_range_m: float
    range_cap_m: float
    hits: np.ndarray | None = None
    passes: np.ndarray | None = None

    def occupancy(self) -> tuple[np.ndarray, np.ndarray]:
        """(P of occupancy (ny, nx), observed), as :meth:`OccupancyMap.occupancy`."""
        return self.p_occupied, self.observed

    def census(self, threshold: float) -> tuple[np.ndarray, dict]:
        """(the occupied cells: observed with P >= ``threshold``, and the map's counts), as
        :meth:`OccupancyMap.census`."""
        return census(self.grid, self.p_occupied, self.observed, threshold)


def _beams(scans, k: int, cap: float | None):
    """Scan k's usable beams: (angles, ranges, hit mask, the range a hit must stay below); REP
    117's invalid readings (NaN, -inf, non-positive) left out, ranges at or above ``range_max``
    (or ``cap``) no-returns."""
    r = scans.ranges[k]
    keep = (r > 0) & ~np.isnan(r)
    r = r[keep]
    top = float(scans["range_max"][k]) if cap is None else min(float(scans["range_max"][k]), cap)
    return scans.angles(k)[keep], r, r < top, top


def usable_range(scans, *, range_cap_m: float | None = None, beams=None) -> float:
    """The default ``max_usable_range_m``: the 99th percentile of the log's hit ranges (m; those
    below ``range_cap_m``), at most its scanner's ``range_max``; the scanner's range where the log
    has no hit. ``beams``: every scan's :func:`_beams` at ``range_cap_m``, where the caller has them."""
    beams = beams if beams is not None else [_beams(scans, k, range_cap_m) for k in range(len(scans))]
    hits = np.concatenate([r[h] for _, r, h, _ in beams]) if beams else np.zeros(0)
    top = float(np.max(scans["range_max"])) if len(scans) else 1.0
    return float(min(np.quantile(hits, 0.99), top)) if hits.size else top


def no_return_reach(ranges: np.ndarray, hit: np.ndarray, usable_m: float, rule: str = "bounded") -> np.ndarray:
    """How far (m) each no-return of one scan (``~hit``; beams in angle order) clears free space:
    ``usable_m``; for ``"bounded"`` no farther than the nearer of the nearest hits on either side
    of it in the scan (where the scan has one); 0 for ``"ignore"``."""
    if rule == "ignore":
        return np.zeros(len(ranges))
    reach = np.full(len(ranges), float(usable_m))
    if rule == "bounded" and hit.any():
        idx = np.arange(len(ranges))
        left = np.maximum.accumulate(np.where(hit, idx, -1))  # the nearest hit at or before each beam
        right = np.minimum.accumulate(np.where(hit, idx, len(ranges))[::-1])[::-1]  # at or after it
        r = np.append(ranges, np.inf)  # index len(ranges) (no hit to the right): unbounded
        reach = np.minimum(reach, np.minimum(np.where(left >= 0, r[left], np.inf), r[right]))
    return reach


@njit(cache=True)
def _count_window(hits, passes, win, iy0, ix0, y_lo, y_hi, x_lo, x_hi):
    """Add one scan's window (1 a hit, 0.5 a pass, -1 untouched) to the counts over its touched box."""
    for iy in range(y_lo, y_hi):
        for ix in range(x_lo, x_hi):
            v = win[iy - iy0, ix - ix0]
            if v == 1.0:
                hits[iy, ix] += 1
            elif v == 0.5:
                passes[iy, ix] += 1


def map_scans(scans, *, config: LaserConfig = LaserConfig(), progress=None) -> LaserMap:
    """One occupancy map of every row of a Scans table (:mod:`swarmmap.io.scans`; an imported log's
    laser scans), over the box of the scan poses and the beams' ends (hits, and no-returns at the
    usable range) with ``config.margin_m`` round it.

    A beam at or above its scan's ``range_max`` (or +inf) is a no-return: it clears free space up to
    the usable range (by default no farther than the hits beside it) and marks no obstacle. A NaN,
    -inf or non-positive range is left out (REP 117's invalid readings). ``config.range_cap_m`` (by
    default the usable range) cuts longer hits there and treats them as no-returns;
    ``config.no_returns`` says how far a no-return clears (:func:`no_return_reach`)."""
    read = [_beams(scans, k, config.range_cap_m) for k in range(len(scans))]  # each scan's, read once
    usable = config.max_usable_range_m
    if usable is None:
        usable = usable_range(scans, beams=read)
    cap = config.range_cap_m if config.range_cap_m is not None else usable
    beams = []  # (angles, where each beam ends (m), its limit (m)) per scan
    for a, r, _, top in read:
        top = min(top, cap)  # without a configured cap, hits stop at the usable range
        hit = r < top
        reach = no_return_reach(r, hit, usable, config.no_returns)
        keep = hit | (reach > 0)
        # a hit keeps its range (below the scan's top); a no-return reaches its reach, where it ends
        # without a hit
        beams.append((a[keep], np.where(hit, r, reach)[keep], np.where(hit, top, reach)[keep]))
    hx, hy = [scans["x"]], [scans["y"]]
    for k, (a, ends, _) in enumerate(beams):  # the box holds every beam's end
        a = scans["theta"][k] + a
        hx.append(scans["x"][k] + ends * np.cos(a))
        hy.append(scans["y"][k] + ends * np.sin(a))
    x, y = np.concatenate(hx), np.concatenate(hy)
    lo = (float(x.min()) - config.margin_m, float(y.min()) - config.margin_m)
    res = config.resolution_m  # whole cells, so that they stay square (a ROS map has one resolution)
    size = tuple(math.ceil((float(v.max()) - o + config.margin_m) / res) * res for v, o in ((x, lo[0]), (y, lo[1])))
    grid = GridGeometry.covering(lo, size, res)
    counting = config.model == "counting"
    occ_cfg = config.occupancy()
    m = None if counting else OccupancyMap(grid, occ_cfg)
    hits = np.zeros(grid.shape, np.int32) if counting else None
    passes = np.zeros(grid.shape, np.int32) if counting else None
    for k, (a, ranges, limits) in enumerate(beams):
        pose = (scans["x"][k], scans["y"][k], scans["theta"][k])
        if counting:
            win, iy0, ix0, box = scan_window(grid, pose, a, ranges, limits, config=occ_cfg)
            _count_window(hits, passes, win, iy0, ix0, *box)
        else:
            update(m, pose, a, ranges, range_max=limits)
        if progress is not None and k % 50 == 0:
            progress("occupancy", (k + 1) / len(scans))
    if counting:
        seen = (hits + passes) > 0
        p = np.where(seen, hits / np.maximum(hits + passes, 1), 0.5)
        return LaserMap(grid, p, seen, usable, cap, hits, passes)
    p, seen = m.occupancy()
    return LaserMap(grid, p, seen, usable, cap)
