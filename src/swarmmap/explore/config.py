"""The ``[exploration]`` and ``[communication]`` options of chapter 7 (the ``[lidar]`` and
``[occupancy]`` ones are declared beside their modules)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..config import at_most, nonneg, option, positive, positive_speed


def _levy_alpha(v):
    return None if v > 1.0 else "an exponent alpha > 1"


@dataclass(frozen=True)
class ExplorationConfig:
    """``[exploration]``: the swarm and its walk (section 7.3; the thesis's speeds are at most 0.4 m/s)."""

    strategy: Literal["levy", "mi-levy", "frontier", "frontier-nearest", "frontier-coordinated",
                      "frontier-cost"] = option(
        "levy", doc="how robots choose headings: uniform Lévy walks (eq. 7.2) | Lévy steps in the direction of "
        "the most information (eqs. 7.5-7.9) | to the nearest frontier of the robot's map (Yamauchi's baseline; "
        "frontier is its earlier name) | the same | Burgard's coordinated frontiers, knowing the goals of the "
        "robots in broadcast range | explore_lite's frontier cost")
    robots: int = option(5, check=positive, doc="number of robots")
    duration_s: float = option(120.0, check=positive, doc="exploration time, s")
    dt_s: float = option(0.2, check=positive, doc="time step, s")
    speed_mps: float = option(0.4, check=positive_speed, doc="speed, m/s (the thesis's maximum 0.4)")
    levy_alpha: float = option(1.5, check=_levy_alpha, doc="Lévy exponent alpha of eq. 7.2 (thesis 1.5)")
    levy_min_m: float = option(0.2, check=positive, doc="least step length l_min, m")
    levy_max_m: float = option(10.0, check=positive, doc="step lengths are capped here, m")
    record_every_s: float = option(1.0, check=positive, doc="interval between recorded metrics, s")
    mi_headings: int = option(16, check=at_most(10_000), doc="mi-levy: candidate headings per step (evenly, random offset)")
    mi_beams: int = option(12, check=at_most(10_000), doc="mi-levy: beams per pose in eq. 7.9 (evenly over the lidar's span)")
    mi_poses: int = option(3, check=at_most(10_000), doc="mi-levy: poses along the segment in eq. 7.9")
    mi_spacing_m: float = option(0.5, check=positive, doc="mi-levy: distance between those poses, m")
    mi_min_bits: float = option(0.05, check=nonneg, doc="mi-levy: beams with less information are left out of 7.9")
    frontier_beta: float = option(1.0, check=nonneg, doc="frontier-coordinated: weight beta of the path length "
                                  "(in lidar ranges) against the utility, 1 at a frontier no other robot heads near")
    frontier_distance_weight: float = option(0.3, check=nonneg, doc="frontier-cost: cost per m of path, 1/m "
                                             "(explore_lite's potential_scale 3 at 0.1 m cells)")
    frontier_size_weight: float = option(1.0, check=nonneg, doc="frontier-cost: gain per m of frontier, 1/m "
                                         "(explore_lite's gain_scale 1)")
    frontier_heading_weight: float = option(0.0, check=nonneg, doc="frontier-cost: cost per rad of turn "
                                            "(explore_lite's orientation_scale 0)")

    def consistency(self):
        """A step shorter than the cap; a run and a record interval of at least one time step."""
        if not self.levy_min_m < self.levy_max_m:
            return "levy_min_m", self.levy_min_m, f"a least step below levy_max_m = {self.levy_max_m}"
        for key in ("duration_s", "record_every_s"):
            if getattr(self, key) < self.dt_s:
                return key, getattr(self, key), f"at least one step (dt_s = {self.dt_s})"
        return None


@dataclass(frozen=True)
class CommunicationConfig:
    """``[communication]``: map sharing between robots in range (section 7.4.2)."""

    broadcast_range_m: float = option(2.0, check=nonneg, doc="robots closer than b_r exchange maps, m")
    exchange_every_s: float = option(1.0, check=positive, doc="interval between exchanges, s")
