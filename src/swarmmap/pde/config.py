"""``[pde]``: mapping a feature from robots' encounter times (thesis chapter 3, section 3.7 defaults)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..config import at_most, nonneg, option, positive, positive_speed, probability

PdeOptimizer = Literal["l-bfgs-b", "projected-gradient"]
PdeStart = Literal["tube", "empty"]
PdePerimeter = Literal["axis", "crofton"]


@dataclass(frozen=True)
class DeploymentConfig:
    """One swarm deployment of chapter 3: a start point and a constant heading."""

    start_m: tuple[float, float] = option(doc="swarm centre at t = 0, metres")
    heading_deg: float = option(doc="constant heading, degrees from +x (counter-clockwise)")
    data: str | None = option(None, doc="a CSV of the measured active fraction g_i(t), columns t_s and g "
                              "(relative to the scenario's folder), instead of simulating the robots")


@dataclass(frozen=True)
class PdeConfig:
    """``[pde]``: mapping a feature from encounter times (thesis chapter 3, section 3.7 defaults)."""

    robots: int = option(1000, check=positive, doc="robots per deployment")
    speed_mps: float = option(0.012, check=positive_speed, doc="swarm speed, m/s")
    diffusion_m2_per_s: float = option(5e-4, check=positive, doc="D of eq. 3.2-3.3, m^2/s")
    duration_s: float = option(80.0, check=positive, doc="T, s")
    micro_dt_s: float = option(1.0, check=positive, doc="time step of the microscopic model, s")
    rate_per_s: float | None = option(None, check=positive, doc="k of eq. 3.1 (default 1 / micro_dt_s)")
    micro_grid: int = option(26, check=positive, doc="cells per side of the micro grid (sensing = 'micro-grid')")
    sensing: Literal["exact", "micro-grid"] = option(
        "exact", doc="robots sense the true feature | its rasterisation on the micro grid (the thesis's simulator)")
    sensing_range_m: float = option(0.0, check=nonneg, doc="robots stop within this distance of the feature, m")
    macro_grid: int = option(51, check=positive, doc="cells per side of the PDE grid")
    sigma0_m: float = option(0.05, check=positive, doc="std of the initial Gaussian swarm, m")
    deployments: tuple[DeploymentConfig, ...] = option(tuple, doc="the deployments")
    regularization: float = option(1e-2, check=nonneg, doc="lambda of eq. 3.10")
    optimizer: PdeOptimizer = option("l-bfgs-b", doc="L-BFGS-B (scipy) | projected gradient (the thesis's)")
    max_iter: int = option(400, check=at_most(100_000), doc="optimiser iteration cap")
    discrepancy: float = option(
        0.0, check=nonneg, doc="stop once J <= this x the data's noise level (a discrepancy principle; 0: run to "
        "convergence)")
    indicator_tolerance: float = option(
        1.5, check=nonneg, doc="the indicator map is the shortest-boundary level set, of the estimate or an iterate, "
        "with J <= this x the noise level (0: the level set of the estimate with the lowest J)")
    indicator_perimeter: PdePerimeter = option(
        "axis", doc="boundary length of the indicator's prior: cell edges (L1; corners cost nothing) | Cauchy-Crofton "
        "(rounds corners)")
    min_transitions: float = option(0.02, check=probability, doc="drop deployments where fewer robots stop")
    tube_loss_quantile: float = option(
        0.99, check=probability, doc="initial tubes end when this fraction of the losses happened (1: whole path)")
    initial_guesses: tuple[PdeStart, ...] = option(
        ("tube", "empty"), check=lambda v: None if v else "at least one of 'tube', 'empty'",
        doc="the optimiser runs from each (tube of section 3.6 | K = 0) in turn and keeps the lowest objective (with "
            "discrepancy: the first to reach the noise level)")
