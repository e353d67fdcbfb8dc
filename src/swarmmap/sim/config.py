"""``[swarm]`` and ``[localization]``: the simulator's options (thesis chapters 4-6)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..config import cell, count, nonneg, option, positive, probability, speed, std

LocalizationModel = Literal["odometry", "odometry+boundary-fix", "rssi", "exact"]


@dataclass(frozen=True)
class SwarmConfig:
    """``[swarm]``: the robots, their correlated random walk (eq. 4.1 / 5.1) and what they record.

    Defaults are the thesis's chapter-5 values (section 5.7): v = 0.2 m/s, p_th = 0.2 per step,
    sensing radius 0.06 m. The actuation noise W is Brownian: covariance
    ``motion_noise_var_m2_per_s * dt * I`` per step. The thesis's "diagonal 0.1" (its simulations
    work in cm, and state no time step) is read as 0.1 cm^2 per second of motion, so that the
    noise does not depend on the step chosen here.
    """

    robots: int = option(50, check=positive, doc="number of robots N")
    duration_s: float = option(160.0, check=positive, doc="simulated time T, seconds")
    dt_s: float = option(0.2, check=positive, doc="time step, s (the Pheeno EKF rate, section 4.7)")
    speed_mps: float = option(0.2, check=speed, doc="constant speed v, m/s")
    turn_probability: float = option(0.2, check=probability, doc="p_th: chance per step of a new uniform heading")
    motion_noise_var_m2_per_s: float = option(
        1e-5, check=lambda v: None if 0 <= v <= 1.0 else "a variance rate from 0 to 1 m^2/s (a metre of drift a second)",
        doc="variance rate of W per axis, m^2/s")
    sensing_radius_m: float = option(0.06, check=nonneg, doc="robot-robot avoidance radius r, m")
    obstacle_clearance_m: float = option(0.0, check=nonneg, doc="keep this far from obstacles, m")
    avoidance: Literal["random", "reflect"] = option(
        "random", doc="random free heading (4.6) | specular reflection (4.7)")
    max_retries: int = option(16, check=count, doc="headings tried after a blocked move before waiting")
    start: Literal["boundary", "wall", "uniform", "given"] = option(
        "boundary", doc="initial placement: within start_band_m of the free space's outer walls | of one wall | "
        "anywhere | start_positions_m")
    start_band_m: float = option(0.1, check=positive, doc="width of the start band along the walls, m")
    start_wall: Literal["left", "right", "bottom", "top"] = option("left", doc="the wall of start = 'wall'")
    start_positions_m: tuple[tuple[float, float], ...] = option(tuple, doc="start = 'given': one [x, y] per robot")
    record_every_s: float = option(0.4, check=positive,
                                   doc="interval between recorded samples, s (a multiple of dt_s)")
    loss_fraction: float = option(0.0, check=probability, doc="fraction of robots that stop at a random time")
    collision_resolution_m: float | None = option(None, check=cell,
                                                  doc="collision-map cell, m (default sensing radius / 4)")
    random_stream: Literal["numpy", "counter"] = option(
        "numpy", doc="numpy: the steps' draws from the run's NumPy generator in sequence (the results of "
        "swarmmap before the counter stream) | counter: each robot's draws hashed from (step, robot, draw), "
        "so that they are made in parallel (docs/simulator.md)")

    @property
    def motion_noise_std_m(self) -> float:
        """Standard deviation of W per axis per step, m."""
        return (self.motion_noise_var_m2_per_s * self.dt_s) ** 0.5

    @property
    def steps(self) -> int:
        """Number of time steps of a run."""
        return max(1, int(round(self.duration_s / self.dt_s)))

    @property
    def records(self) -> int:
        """Number of recorded frames of a run (t = 0 included)."""
        every = max(1, int(round(self.record_every_s / self.dt_s)))
        return 1 + self.steps // every + (1 if self.steps % every else 0)


@dataclass(frozen=True)
class LocalizationConfig:
    """``[localization]``: how each robot estimates its position (thesis sections 4.7, 6.1).

    The Pheeno values P = diag(0.2, 0.2, 0.1), Q = diag(2, 2, 4), R = diag(0.1, 5, 0.4) are in
    the robots' own units; the SI defaults here make the Type II position sigma grow to a few
    centimetres after 160 s (``swarmmap simulate demo`` prints it).
    """

    model: LocalizationModel = option(
        "odometry", doc="odometry (Type II) | odometry+boundary-fix (Type I) | rssi | exact")
    initial_std_m: float = option(0.01, check=std, doc="P0 position std, m")
    initial_heading_std_rad: float = option(0.02, check=std, doc="P0 heading std, rad")
    encoder_distance_std_m: float = option(0.001, check=std, doc="encoder distance noise per step, m")
    encoder_heading_std_rad: float = option(0.01, check=std, doc="encoder heading-change noise per step, rad")
    compass_std_rad: float = option(0.05, check=std, doc="compass noise, rad")
    heading_process_std_rad: float = option(0.001, check=std, doc="heading process noise per step, rad")
    fix_distance_m: float = option(0.1, check=positive, doc="Type I: fixes within this distance of the boundary, m")
    fix_std_m: float = option(0.01, check=std, doc="Type I: std of the absolute fix, m")
    rssi_std: float = option(0.002, check=std, doc="RSSI noise N_S (signal units)")
    rssi_filter_std: float | None = option(None, check=std,
                                           doc="the N_S the filter assumes (default rssi_std; Fig. 6.15 mismatches them)")
    rssi_alpha: float = option(2.0, check=positive, doc="path-loss exponent alpha of eq. 6.2")
    velocity_std_mps: float = option(0.01, check=std, doc="velocity measurement noise N_V, m/s")
    velocity_process_std_mps: float = option(0.15, check=std, doc="std of W_v per step, m/s")
    exact_std_m: float = option(0.005, check=std, doc="exact: the fixed position std, m")
