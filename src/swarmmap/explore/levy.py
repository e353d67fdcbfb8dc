"""The Lévy strategies of :func:`swarmmap.explore.run.explore` (thesis sections 7.3 and 7.5):
``levy``, each step a uniform heading and a length l = l_min u^(-1/(alpha-1)) (eq. 7.2), capped at
``levy_max_m`` (with alpha = 1.5 the lengths have an infinite mean), walked at constant speed and
ended early where the next move would enter an obstacle or leave the domain; and ``mi-levy``, the
same steps in the heading of the most information (eqs. 7.5-7.9,
:mod:`swarmmap.explore.information`). Both follow :class:`swarmmap.explore.strategy.Strategy`."""
from __future__ import annotations

import functools

import numpy as np

from .config import ExplorationConfig
from .lidar import LidarConfig
from .occupancy import OccupancyConfig, OccupancyMap


def levy_steps(n: int, *, alpha: float, l_min: float, l_max: float, rng: np.random.Generator) -> np.ndarray:
    """``n`` Lévy step lengths (eq. 7.2): l = l_min u^(-1/(alpha - 1)), u uniform in (0, 1], capped at
    ``l_max`` (m). Below the cap they follow the Pareto law P(L > l) = (l_min / l)^(alpha - 1)."""
    u = 1.0 - rng.random(n)  # in (0, 1]
    return np.minimum(l_min * u ** (-1.0 / (alpha - 1.0)), l_max)


@functools.lru_cache(maxsize=16)
def _fan(n: int, span_rad: float) -> np.ndarray:
    """``n`` angles evenly over ``span_rad`` centred on 0 (rad), both ends included, or over the
    whole turn without its end where the span is a full turn (kept: mi_heading asks for the same
    ones at every step)."""
    if span_rad >= 2 * np.pi - 1e-9:
        fan = np.linspace(-np.pi, np.pi, n, endpoint=False)
    else:
        fan = np.linspace(-0.5 * span_rad, 0.5 * span_rad, n)
    fan.flags.writeable = False
    return fan


def mi_heading(m: OccupancyMap, xy, theta: float, length: float, ex: ExplorationConfig, lidar: LidarConfig,
                rng: np.random.Generator, *, blocked: bool, free_below: float) -> float:
    """The heading of a new Lévy step of ``length`` m by eq. 7.5 with 7.9 (:func:`swarmmap.explore.information.heading_scores`)
    on the robot's own map, among ``mi_headings`` evenly spaced candidates with a random offset; after
    a ``blocked`` step (the robot met an obstacle its map may not show yet) not within 45 degrees of
    ``theta``; a uniform heading where no candidate scores. The segment stops at the first cell not
    known free (P >= ``free_below``)."""
    from .information import heading_scores

    reach = min(length, ex.mi_poses * ex.mi_spacing_m) + lidar.range_max_m + 2 * max(m.grid.cell_m)
    dx, dy = m.grid.cell_m
    iy0 = int(np.floor((xy[1] - reach - m.grid.origin_m[1]) / dy))
    ix0 = int(np.floor((xy[0] - reach - m.grid.origin_m[0]) / dx))
    grid, p, _ = m.window(iy0, ix0, int(np.ceil(2 * reach / dy)) + 1, int(np.ceil(2 * reach / dx)) + 1)
    headings = rng.uniform(0, 2 * np.pi / ex.mi_headings) + _fan(ex.mi_headings, 2 * np.pi)
    beams = _fan(ex.mi_beams, lidar.span_rad)
    scores = heading_scores(p, grid, (xy[0], xy[1], theta), headings, length_m=length,
                            range_max=lidar.range_max_m, sigma=max(lidar.range_std_m, 1e-3), beam_angles=beams,
                            poses=ex.mi_poses, spacing_m=ex.mi_spacing_m, min_bits=ex.mi_min_bits,
                            speed_mps=ex.speed_mps, blocked_p=free_below)
    if blocked:
        scores[np.abs(np.angle(np.exp(1j * (headings - theta)))) < np.pi / 4] = -1.0
    if not np.any(scores > 0):
        return float(rng.uniform(-np.pi, np.pi))  # nothing to learn nearby: a plain Lévy heading
    return float(headings[int(np.argmax(scores))])


class LevyWalk:
    """``levy``: what each robot has left of its step (m); a robot whose step ended, or was blocked,
    draws a uniform heading and a new length."""

    def __init__(self, first_steps: np.ndarray, *, exploration: ExplorationConfig, **_):
        self.ex = exploration
        self.left = first_steps

    def steer(self, k: int, maps, xy, heading, step):
        return heading, step

    def movable(self) -> np.ndarray:
        return self.left > 0

    def moved(self, maps, xy, tried, ok, step, heading, rng: np.random.Generator) -> None:
        self.left = np.where(ok, self.left - step, 0.0)
        ended = self.left <= 0
        if ended.any():
            self.new_steps(np.flatnonzero(ended), maps, xy, ok, heading, rng)

    def new_steps(self, idx, maps, xy, ok, heading, rng: np.random.Generator) -> None:
        """New steps for the robots ``idx``: headings (in place) and lengths."""
        ex = self.ex
        heading[idx] = rng.uniform(-np.pi, np.pi, len(idx))
        self.left[idx] = levy_steps(len(idx), alpha=ex.levy_alpha, l_min=ex.levy_min_m, l_max=ex.levy_max_m, rng=rng)


class InformationLevy(LevyWalk):
    """``mi-levy``: the new step's length first (the segment of eq. 7.9 needs it), then its heading
    by :func:`mi_heading` on the robot's own map. A robot whose last three steps each ended blocked
    near where they began is held by information it cannot reach (a pocket seen through a crack):
    its next heading is a plain Lévy one."""

    def __init__(self, first_steps: np.ndarray, *, exploration: ExplorationConfig, lidar: LidarConfig,
                 occupancy: OccupancyConfig, xy: np.ndarray, **_):
        super().__init__(first_steps, exploration=exploration)
        self.lidar, self.free_below = lidar, occupancy.free_below
        self.step_start, self.stalls = xy.copy(), np.zeros(len(xy), int)

    def new_steps(self, idx, maps, xy, ok, heading, rng: np.random.Generator) -> None:
        ex = self.ex
        self.left[idx] = levy_steps(len(idx), alpha=ex.levy_alpha, l_min=ex.levy_min_m, l_max=ex.levy_max_m, rng=rng)
        short = np.hypot(*(xy[idx] - self.step_start[idx]).T) < ex.levy_min_m
        self.stalls[idx] = np.where(short & ~ok[idx], self.stalls[idx] + 1, 0)
        for i in idx:
            if self.stalls[i] >= 3:
                heading[i], self.stalls[i] = rng.uniform(-np.pi, np.pi), 0
            else:
                heading[i] = mi_heading(maps[i], xy[i], heading[i], self.left[i], ex, self.lidar, rng,
                                        blocked=not ok[i], free_below=self.free_below)
        self.step_start[idx] = xy[idx]
