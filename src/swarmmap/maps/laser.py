"""Occupancy grids of real laser logs: every scan of an imported log's Scans table
(:mod:`swarmmap.io.scans`) into one :class:`~swarmmap.explore.occupancy.OccupancyMap`, with the
inverse sensor models of chapter 7 (``swarmmap map occupancy``)."""
from __future__ import annotations

import math

import numpy as np

from ..explore.occupancy import OccupancyConfig, OccupancyMap, update
from ..grid import GridGeometry


def map_scans(scans, *, config: OccupancyConfig, margin_m: float = 1.0, range_cap_m: float | None = None,
              progress=None) -> OccupancyMap:
    """One occupancy map of every row of a Scans table (:mod:`swarmmap.io.scans`; an imported log's
    laser scans), over the box of the scan poses and the hit points with ``margin_m`` round it.

    A beam at or above its scan's ``range_max`` (or +inf) is a no-return (a miss, not a hit); a
    NaN, -inf or non-positive range is left out (REP 117's invalid readings). ``range_cap_m``
    shortens every beam to at most that range and treats those it cuts as no-returns (a SICK's
    81.83 m no-return reading then clears only the first ``range_cap_m``)."""
    hx, hy = [scans["x"]], [scans["y"]]
    for k in range(len(scans)):
        r = scans.ranges[k]
        hit = (r < scans["range_max"][k]) & (r > 0) & np.isfinite(r)
        if range_cap_m is not None:
            hit &= r < range_cap_m
        a = scans["theta"][k] + scans.angles(k)[hit]
        hx.append(scans["x"][k] + r[hit] * np.cos(a))
        hy.append(scans["y"][k] + r[hit] * np.sin(a))
    x, y = np.concatenate(hx), np.concatenate(hy)
    lo = (float(x.min()) - margin_m, float(y.min()) - margin_m)
    res = config.resolution_m  # whole cells, so that they stay square (a ROS map has one resolution)
    size = tuple(math.ceil((float(v.max()) - o + margin_m) / res) * res for v, o in ((x, lo[0]), (y, lo[1])))
    m = OccupancyMap(GridGeometry.covering(lo, size, config.resolution_m), config)
    for k in range(len(scans)):
        rmax = float(scans["range_max"][k]) if range_cap_m is None else min(float(scans["range_max"][k]), range_cap_m)
        r = scans.ranges[k]
        keep = (r > 0) & ~np.isnan(r)  # REP 117: +inf is a no-return; NaN, -inf and 0 carry nothing
        update(m, (scans["x"][k], scans["y"][k], scans["theta"][k]), scans.angles(k)[keep],
               np.minimum(r[keep], rmax), range_max=rmax)
        if progress is not None and k % 50 == 0:
            progress("occupancy", (k + 1) / len(scans))
    return m
