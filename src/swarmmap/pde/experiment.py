"""A chapter-3 experiment end to end: simulate every deployment's robots, invert, choose the indicator.

:func:`map_feature` is the stage behind ``swarmmap pde``: the microscopic model (section 3.3) gives
each deployment's fraction of active robots g_i(t) on the scenario's domain (its obstacle is the
feature), :func:`~swarmmap.pde.invert.invert` estimates K and
:func:`~swarmmap.pde.indicator.indicator_map` turns it into the indicator map. It computes only and
returns a frozen :class:`FeatureMap`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import ndimage

from ..grid import GridGeometry
from .config import PdeConfig
from .indicator import Indicator, indicator_map, iou
from .invert import Inversion, invert, noise_objective
from .micro import raster_sensor, simulate_encounters
from .model import ADRModel, Deployment, square_grid

EDT_CELLS = 1024
"""Cells per side of the raster on which the sensing range is measured (about 1 mm on a 1 m domain)."""


def feature_sensor(domain, config: PdeConfig) -> Callable[[np.ndarray], np.ndarray]:
    """The robots' sensing test for the microscopic model: points (m, 2) in metres -> bool (m,),
    True where a robot at that point senses the feature (inside it, or within ``sensing_range_m``).

    With ``sensing = "exact"`` and no range, the domain's own geometry; otherwise a raster: the
    thesis's micro grid, or :data:`EDT_CELLS` cells per side where scipy's exact Euclidean distance
    transform gives the distance to the feature for every kind of domain (polygons, circles, bitmaps).
    """
    if config.sensing == "exact" and config.sensing_range_m == 0.0:
        return lambda p: ~domain.is_free(p)
    size = domain.size_m[0]
    cells = config.micro_grid if config.sensing == "micro-grid" else EDT_CELLS
    feature = domain.rasterize(GridGeometry.covering((0, 0), (size, size), size / cells))
    if config.sensing_range_m > 0.0:
        feature = ndimage.distance_transform_edt(~feature, sampling=size / cells) <= config.sensing_range_m
    return raster_sensor(feature, size)


def read_active_fraction(path: str, *, duration_s: float, where: str = "data") -> tuple[np.ndarray, np.ndarray]:
    """A deployment's measured active fraction g(t): a CSV with columns ``t_s`` (s, increasing,
    from 0 to at least ``duration_s``) and ``g`` (in [0, 1]). Refuses a bad file naming ``where``,
    the row and what is expected."""
    import pyarrow as pa

    from ..errors import LogFormatError
    from ..io.tables import read_csv

    try:
        table = read_csv(path)
    except (OSError, pa.ArrowException) as exc:
        raise LogFormatError(f"{where} = {path!r}: cannot read it as CSV ({str(exc).splitlines()[0]})") from None
    for c in ("t_s", "g"):
        if c not in table.column_names:
            raise LogFormatError(f"{where} = {path!r}: no column {c!r}; expected columns t_s, g (it has "
                                 + ", ".join(table.column_names) + ")")
    try:
        t, g = (np.asarray(table.column(c).to_numpy(zero_copy_only=False), float) for c in ("t_s", "g"))
    except (ValueError, TypeError, pa.ArrowException):
        raise LogFormatError(f"{where} = {path!r}: t_s and g must be numbers") from None
    bad = np.flatnonzero(~np.isfinite(t) | ~np.isfinite(g) | (g < 0) | (g > 1))
    if bad.size:
        k = int(bad[0])
        raise LogFormatError(f"{where} = {path!r}: row {k} (t_s = {t[k]}, g = {g[k]}): expected finite t_s and g in [0, 1]")
    if t.size < 2 or np.any(np.diff(t) <= 0) or t[0] > 0 or t[-1] < duration_s:
        raise LogFormatError(f"{where} = {path!r}: t_s from {t[0] if t.size else None} to {t[-1] if t.size else None}: "
                             f"expected increasing times from 0 to at least pde.duration_s = {duration_s:g}")
    return t, g


def build_model(domain, config: PdeConfig, *, seed: int | np.random.SeedSequence = 0,
                progress=None) -> tuple[ADRModel, np.ndarray]:
    """The ADR model of the deployments with every deployment's data simulated by the microscopic
    model (one child of ``seed`` per deployment) or, where a deployment names ``data``, measured
    (:func:`read_active_fraction`), and the true feature (n, n) on the macro grid."""
    size = domain.size_m[0]
    senses = feature_sensor(domain, config)
    grid = square_grid(config.macro_grid, size)
    truth = domain.rasterize(grid)
    rate = config.rate_per_s or 1.0 / config.micro_dt_s
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    deps = []
    for i, (d, child) in enumerate(zip(config.deployments, seq.spawn(len(config.deployments)))):
        a = np.deg2rad(d.heading_deg)
        vel = (config.speed_mps * float(np.cos(a)), config.speed_mps * float(np.sin(a)))
        if d.data is not None:  # measured: the robots were real
            t, g = read_active_fraction(d.data, duration_s=config.duration_s, where=f"pde.deployments[{i}].data")
        else:
            t, g, _ = simulate_encounters(senses, start_m=d.start_m, velocity_mps=vel, sigma0_m=config.sigma0_m,
                                          robots=config.robots, diffusion_m2_per_s=config.diffusion_m2_per_s,
                                          duration_s=config.duration_s, dt_s=config.micro_dt_s, rate_per_s=rate,
                                          size_m=size, rng=np.random.default_rng(child))
        deps.append(Deployment(tuple(d.start_m), vel, config.sigma0_m, t, g, robots=config.robots))
        if progress is not None:
            progress("deployments", (i + 1) / len(config.deployments))
    model = ADRModel(grid, deps, diffusion_m2_per_s=config.diffusion_m2_per_s, rate_per_s=rate,
                     duration_s=config.duration_s)
    return model, truth


def run_inversion(model: ADRModel, config: PdeConfig) -> Inversion:
    """:func:`~swarmmap.pde.invert.invert` with the options of a :class:`PdeConfig`."""
    return invert(model, method=config.optimizer, regularization=config.regularization, max_iter=config.max_iter,
                  min_transitions=config.min_transitions, tube_loss_quantile=config.tube_loss_quantile,
                  starts=config.initial_guesses,
                  discrepancy=config.discrepancy or None)


def choose_indicator(model: ADRModel, inv: Inversion, config: PdeConfig, noise: float) -> Indicator:
    """:func:`~swarmmap.pde.indicator.indicator_map` of an inversion with a :class:`PdeConfig`'s options
    (``noise``: delta^2 of the deployments used)."""
    return indicator_map(model, inv.K, inv.used, regularization=config.regularization, candidates=inv.iterates,
                         noise=noise if config.indicator_tolerance else None, tolerance=config.indicator_tolerance,
                         metric=config.indicator_perimeter)


@dataclass(frozen=True, eq=False)
class FeatureMap:
    """Result of :func:`map_feature`: the model with its data, the true feature (n, n), the
    inversion, the noise level delta^2, the indicator map, the domain's side (m) and the time of
    inversion and indicator search (s)."""

    model: ADRModel
    truth: np.ndarray
    inversion: Inversion
    noise: float
    indicator: Indicator
    size_m: float
    feature: str
    config: PdeConfig
    inversion_s: float

    def summary(self) -> dict:
        """The numbers of ``summary.json`` (docs/outputs.md)."""
        inv, ind, cfg, model = self.inversion, self.indicator, self.config, self.model
        return {
            "feature": self.feature,
            "objective_initial": float(inv.history[0]), "objective_final": float(inv.history[-1]),
            # the misfit of the right answer: a final objective below it means the data do not single out the feature
            "objective_truth": model.objective(self.truth, use=inv.used, regularization=cfg.regularization),
            # what fitting the robots' binomial noise exactly would leave; the run stops at discrepancy x this
            "objective_noise": self.noise, "discrepancy": cfg.discrepancy,
            "iterations": inv.iterations, "pde_solves": inv.pde_solves, "iou": iou(inv.K, self.truth),
            "deployments_used": len(inv.used), "deployments": len(model.deps), "optimizer": cfg.optimizer,
            "start": inv.start, "objective_by_start": inv.objective_by_start,
            # the feature as an indicator: the shortest-boundary level set (of K or an iterate) that fits the data to
            # indicator_tolerance x its noise; without one, the level set of K that fits best
            "indicator_threshold": ind.threshold, "indicator_source": "final" if ind.source is None else ind.source,
            "indicator_objective": ind.objective, "indicator_perimeter_m": ind.perimeter_m,
            "indicator_iou": iou(ind.K, self.truth),
            "pde_steps": model.steps, "inversion_s": round(self.inversion_s, 2),
        }


def map_feature(domain, config: PdeConfig, *, seed: int = 0, progress=None) -> FeatureMap:
    """Chapter 3 on ``domain`` (its obstacle is the feature): simulate every deployment's robots,
    invert the ADR model for K, choose the indicator map."""
    model, truth = build_model(domain, config, seed=seed, progress=progress)
    t0 = time.perf_counter()
    inv = run_inversion(model, config)
    noise = noise_objective(model, inv.used)
    ind = choose_indicator(model, inv, config, noise)
    wall = time.perf_counter() - t0
    if progress is not None:
        progress("inversion", 1.0)
    return FeatureMap(model=model, truth=truth, inversion=inv, noise=noise, indicator=ind, size_m=domain.size_m[0],
                      feature=domain.name, config=config, inversion_s=wall)
