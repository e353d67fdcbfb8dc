"""The ``[exploration]``, ``[communication]`` and ``[occupancy]`` options of chapter 7 (the
``[lidar]`` ones are declared beside their module; :mod:`swarmmap.explore.occupancy` gives
``OccupancyConfig`` too)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..config import at_most, cell, nonneg, option, positive, positive_speed, probability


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


@dataclass(frozen=True)
class OccupancyConfig:
    """``[occupancy]``: the robots' maps and their inverse sensor model (section 7.4.1)."""

    model: Literal["thesis", "log-odds"] = option("thesis", doc="Algorithm 4 in -ln P | log-odds with clamping")
    resolution_m: float = option(0.05, check=cell, doc="map cell size, m")
    tile_cells: int = option(64, check=at_most(4096), doc="cells per side of a tile (allocated on first touch)")
    p_free: float = option(0.4, check=probability, doc="thesis: l at the sensor (s = 0), p_f of eqs. 7.11-7.12")
    p_far: float = option(0.95, check=probability, doc="thesis: l at s_max, p_a of eqs. 7.11-7.12")
    p_hit: float = option(1.0, check=probability, doc="thesis: l at a beam's end, p_hit of eq. 7.11")
    l_occ: float = option(0.85, doc="log-odds: added where a beam ends, logit(0.7)")
    l_free: float = option(-0.4, doc="log-odds: added where a beam passes, logit(0.4)")
    l_min: float = option(-2.0, doc="log-odds: clamp below, logit(0.12)")
    l_max: float = option(3.5, doc="log-odds: clamp above, logit(0.97)")
    threshold: float | None = option(
        None, check=probability, doc="P at or above which an observed cell counts as occupied in the metrics over "
        "time (default 0.8 for the thesis's model, section 7.5.2's pixel 204 of 255; 0.5 for log-odds)")

    def consistency(self):
        """The log-odds model's clamps and steps: l_min <= 0 <= l_max, l_min < l_max, l_free < 0 < l_occ."""
        if not self.l_min < self.l_max:
            return "l_min", self.l_min, f"a clamp below l_max = {self.l_max}"
        if not self.l_min <= 0.0 <= self.l_max:
            return ("l_min", self.l_min, "a clamp <= 0") if self.l_min > 0 else ("l_max", self.l_max, "a clamp >= 0")
        if not self.l_free < 0.0:
            return "l_free", self.l_free, "a negative log-odds step (a pass makes a cell freer)"
        if not self.l_occ > 0.0:
            return "l_occ", self.l_occ, "a positive log-odds step (a hit makes a cell more occupied)"
        return None

    @property
    def free_below(self) -> float:
        """P below which an observed cell is known free, for driving on the map: (1 + p_far) / 2 for the
        thesis's model (one free reading leaves P at most p_far, hits keep it at 1), 0.5 for log-odds."""
        return 0.5 * (1.0 + self.p_far) if self.model == "thesis" else 0.5

    @property
    def fixed_threshold(self) -> float:
        """``threshold``, or the model's default."""
        return self.threshold if self.threshold is not None else (0.8 if self.model == "thesis" else 0.5)
