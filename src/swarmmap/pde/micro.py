"""Microscopic model (thesis section 3.3): robots on the Langevin step 3.2 that stop at the feature.

X(t + dt) = X(t) + sqrt(2 D dt) Z + v dt, specular reflection at the walls of [0, size]^2. An
active robot that senses the feature at the end of a step switches to passive with probability
min(1, k dt) (reaction 3.1; k = 1/dt by default, so it always stops) and records the time. The
output g(t) is the fraction still active.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np


def _reflect(x: np.ndarray, size: float) -> np.ndarray:
    x = np.abs(x)  # reflect at 0
    x = np.where(x > size, 2 * size - x, x)  # reflect at size
    return np.clip(x, 0.0, size)


def raster_sensor(feature: np.ndarray, size_m: float) -> Callable[[np.ndarray], np.ndarray]:
    """The sensing test of a bool raster ``feature`` (n, n) over [0, size_m]^2, row 0 at the lowest y."""
    feature = np.asarray(feature, bool)
    n = feature.shape[0]

    def senses(p: np.ndarray) -> np.ndarray:
        cell = np.minimum((p / (size_m / n)).astype(int), n - 1)
        return feature[cell[:, 1], cell[:, 0]]

    return senses


def simulate_encounters(feature: np.ndarray | Callable[[np.ndarray], np.ndarray], *, start_m, velocity_mps,
                        sigma0_m: float, robots: int, diffusion_m2_per_s: float, duration_s: float, dt_s: float,
                        rate_per_s: float | None = None, size_m: float = 1.0,
                        rng: np.random.Generator | int | None = None, keep_positions: bool = False):
    """Simulate one deployment. ``feature`` is the robots' sensing test, points (m, 2) in metres ->
    bool (m,), or a bool raster for :func:`raster_sensor`. Returns (times (steps+1,), g (steps+1,),
    passive_times (robots,), and, with ``keep_positions``, the final positions of the active robots)."""
    rng = np.random.default_rng(rng)
    senses = feature if callable(feature) else raster_sensor(feature, size_m)
    k = (1.0 / dt_s) if rate_per_s is None else rate_per_s
    p_stop = min(1.0, k * dt_s)
    steps = int(round(duration_s / dt_s))
    pos = _reflect(np.asarray(start_m, float) + sigma0_m * rng.standard_normal((robots, 2)), size_m)
    active = np.ones(robots, bool)
    stopped_at = np.full(robots, np.inf)
    g = np.empty(steps + 1)
    g[0] = 1.0
    v = np.asarray(velocity_mps, float)
    sd = np.sqrt(2.0 * diffusion_m2_per_s * dt_s)
    for s in range(1, steps + 1):
        idx = np.flatnonzero(active)
        p = pos[idx] + v * dt_s + sd * rng.standard_normal((idx.size, 2))
        p = _reflect(p, size_m)
        pos[idx] = p
        hit = senses(p) & (rng.random(idx.size) < p_stop)
        active[idx[hit]] = False
        stopped_at[idx[hit]] = s * dt_s
        g[s] = active.mean()
    times = np.arange(steps + 1) * dt_s
    if keep_positions:
        return times, g, stopped_at, pos[active]
    return times, g, stopped_at
