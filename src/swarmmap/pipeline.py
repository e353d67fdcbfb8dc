"""A scenario through every pipeline stage that exists, into a run directory.

The CLI stays thin: it parses, loads the scenario and calls :func:`run_scenario`.
"""
from __future__ import annotations

import platform
import time

import numpy as np

from . import __version__
from .io.report import render_report
from .io.rundir import RunWriter
from .poselog import PoseLog, write_parquet
from .progress import ProgressFn
from .scenario import Scenario, build_domain, scenario_to_toml


def run_scenario(scenario: Scenario, writer: RunWriter, *, simulate: bool = True, animate: bool = False,
                 map_: bool = False, progress: ProgressFn | None = None) -> dict:
    """Run ``scenario``, write its artefacts, figures, ``summary.json`` and ``report.html``.

    Stages: the domain (figure, true topology), then with ``simulate`` the swarm
    (``poses.parquet``, trajectory and error figures, and with ``animate`` ``figures/swarm.gif``),
    then with ``map_`` the maps of :func:`map_stage`.
    Returns the summary dict (also written as ``summary.json``).
    """
    from . import viz

    t0 = time.perf_counter()
    toml_text = scenario_to_toml(scenario)
    writer.text("scenario.toml", toml_text)

    domain = build_domain(scenario.domain)
    truth = domain.topology()
    fig, ax = viz.new_figure()
    viz.plot_domain(domain, ax=ax)
    writer.figure("domain.png", fig)

    summary = {
        "swarmmap": __version__,
        "python": platform.python_version(),
        "scenario": scenario.name,
        "seed": scenario.seed,
        "domain": {
            "name": domain.name,
            "origin_m": list(domain.origin_m),
            "size_m": list(domain.size_m),
            "transmitters": len(domain.transmitters),
        },
        "truth": {"betti0": truth.components, "betti1": truth.holes},
    }
    if simulate:
        log, summary["simulation"] = simulate_stage(scenario, domain, writer, animate=animate, progress=progress)
        if map_:
            summary.update(map_stage(log, scenario, domain, writer, progress=progress, truth_topology=truth))
    summary["elapsed_s"] = round(time.perf_counter() - t0, 3)
    finish_run(writer, summary, title=f"swarmmap run: {scenario.name}", scenario_toml=toml_text)
    return summary


def simulate_stage(scenario: Scenario, domain, writer: RunWriter, *, animate: bool = False,
                   progress: ProgressFn | None = None) -> tuple[PoseLog, dict]:
    """Simulate the swarm, write ``poses.parquet`` and its figures; return the log and its summary section."""
    from . import viz
    from .sim import simulate

    seq = np.random.SeedSequence(scenario.seed)
    (sim_seed,) = seq.spawn(1)
    t0 = time.perf_counter()
    log, state = simulate(domain, scenario.swarm, scenario.localization, rng=np.random.default_rng(sim_seed),
                          progress=progress)
    wall = time.perf_counter() - t0
    write_parquet(writer.path("poses.parquet"), log)
    fig, ax = viz.new_figure()
    viz.plot_trajectories(log, domain, ax=ax)
    writer.figure("trajectories.png", fig)
    fig, ax = viz.new_figure(size_in=(6.0, 3.5))
    viz.plot_error_growth(log, ax=ax)
    writer.figure("localization_error.png", fig)
    if animate:
        from matplotlib.animation import PillowWriter

        fig, anim = viz.animate_swarm(log, domain)
        writer.file("figures/swarm.gif", lambda t: anim.save(t, writer=PillowWriter(fps=8), dpi=60))
        if "figures/swarm.gif" not in writer.figures:
            writer.figures.append("figures/swarm.gif")
    return log, simulation_summary(log, wall_s=wall, robots=scenario.swarm.robots, dt_s=scenario.swarm.dt_s)


def simulation_summary(log: PoseLog, *, wall_s: float, robots: int, dt_s: float) -> dict:
    """The numbers of a simulated PoseLog: errors (m), NEES, final sigma (m), throughput."""
    err = np.linalg.norm(log.errors(), axis=1)
    t_end = float(log["t"].max())
    last = log["t"] == t_end
    sigma = np.sqrt(0.5 * (log["cxx"] + log["cyy"]))
    return {
        "robots": robots,
        "samples": len(log),
        "duration_s": t_end,
        "mean_error_m": float(err.mean()),
        "max_error_m": float(err.max()),
        "mean_nees": float(log.nees().mean()),
        "final_mean_sigma_m": float(sigma[last].mean()),
        "wall_s": round(wall_s, 3),
        "robot_steps_per_s": float(robots * round(t_end / dt_s) / max(wall_s, 1e-9)),
    }


def finish_run(writer: RunWriter, summary: dict, *, title: str, scenario_toml: str | None = None) -> None:
    """Write ``summary.json`` and ``report.html`` (which shows every figure written so far)."""
    writer.json("summary.json", summary)
    writer.text("report.html", render_report(summary, writer.figures, title=title, scenario_toml=scenario_toml))


def map_stage(log: PoseLog, scenario: Scenario, domain, writer: RunWriter, *, methods=None,
              progress: ProgressFn | None = None, truth_topology=None) -> dict:
    """Evidence grid, persistence threshold, segmentation, roadmap and metric map of a PoseLog.

    Writes ``evidence.npz``, ``roadmap.graphml``, ``map.yaml`` + ``map.pgm`` and the figures;
    ``truth_topology`` is the domain's :meth:`~swarmmap.domain.Domain.topology` when already known.
    Returns the summary sections (evidence, topology, rips, segmentation, roadmap, metric, truth).
    """
    import networkx as nx

    from . import evidence, metric, roadmap, segment, topology, viz
    from .grid import GridGeometry
    from .io.rosmap import write_ros_map

    cfg = scenario.mapping
    methods = tuple(methods or cfg.methods)
    report = progress or (lambda task, frac: None)
    grid = GridGeometry.covering(domain.origin_m, domain.size_m, cfg.resolution_m)
    score = cfg.score if cfg.score != "auto" else ("mean-above-rho" if scenario.localization.model == "rssi" else "sum")
    report("map", 0.0)
    t0 = time.perf_counter()
    ev = evidence.free_probability(log, grid, score=score, rho=cfg.rho, scale_c=cfg.scale_c,
                                   filter_size=cfg.filter_size, window_sigma=cfg.window_sigma)
    t_ev = time.perf_counter() - t0
    report("map", 0.4)
    out: dict = {"evidence": {"score": score, "cells": list(grid.shape), "resolution_m": min(grid.cell_m),
                              "integrals": ev.integrals, "seconds": round(t_ev, 3)}}
    fig, ax = viz.new_figure(size_in=(5.6, 5.0))
    viz.plot_free_probability(ev.p_free, grid, ax=ax)
    writer.figure("free_probability.png", fig)

    pers = topology.grid_persistence(ev.p_free, delta_range=cfg.delta_range)
    threshold = pers.alpha_opt
    seg = segment.segment_obstacles(ev.p_free, threshold)
    occupied = seg.labels > 0
    truth = domain.rasterize(grid)
    true_topo = truth_topology or domain.topology()
    out["truth"] = {"betti0": true_topo.components, "betti1": true_topo.holes}
    report("map", 0.6)
    if "topological" in methods:
        out["topology"] = pers.to_dict()
        fig, ax = viz.new_figure(size_in=(6.0, 4.0))
        viz.plot_barcode(pers, ax=ax, title=f"barcode: b0 = {pers.betti(0)}, b1 = {pers.betti(1)}")
        writer.figure("barcode.png", fig)
        out["segmentation"] = {"obstacles": seg.obstacles, "components": seg.n,
                               "agrees_with_h1": seg.obstacles == pers.betti(1)}
        fig, ax = viz.new_figure()
        viz.plot_segmentation(seg, grid, ax=ax)
        writer.figure("segmentation.png", fig)
        vd = roadmap.agvd(~occupied, seg.labels, grid)
        graph = roadmap.roadmap_graph(vd, prune_m=cfg.prune_m)
        writer.file("roadmap.graphml", lambda t: nx.write_graphml(graph, t))
        out["roadmap"] = {"nodes": graph.number_of_nodes(), "edges": graph.number_of_edges(),
                          "length_m": float(sum(d["length_m"] for _, _, d in graph.edges(data=True)))}
        fig, ax = viz.new_figure()
        viz.plot_agvd(vd, graph, occupied, grid, ax=ax)
        writer.figure("agvd.png", fig)
        extra = {"agvd": vd.cells, "labels": seg.labels, "clearance_m": vd.clearance_m}
    else:
        extra = {}
    report("map", 0.8)
    if "metric" in methods:
        sig = np.sqrt(np.linalg.eigvalsh(log.covariances)[:, 1])
        covered = ev.count > 0
        n_pi = int(np.median(ev.count[covered])) if covered.any() else 0
        out["metric"] = {"threshold": threshold, "mae": metric.misclassification(occupied, truth),
                         "bound_6_27": metric.bound_6_27(float(sig.max()), min(grid.cell_m), n_pi),
                         "sigma_max_m": float(sig.max()), "median_P_i": n_pi}
        axes = viz.plot_metric_map(occupied, grid, truth=truth, threshold=threshold)
        writer.figure("metric_map.png", axes[0].figure)
        write_ros_map(writer.path("map.yaml"), grid, metric.occupancy_for_ros(occupied))
    if "rips" in methods:
        rp, marks, delta = topology.rips_persistence(
            ev.p_free, grid, samples=cfg.rips_samples, threshold=cfg.rips_threshold, landmarks=cfg.rips_landmarks,
            complex_=cfg.rips_complex, rng=np.random.default_rng(np.random.SeedSequence(scenario.seed).spawn(2)[1]))
        out["rips"] = {"betti0": rp.betti(0), "betti1": rp.betti(1), "covering_radius_m": delta,
                       "complex": cfg.rips_complex}
        fig, ax = viz.new_figure(size_in=(6.0, 4.0))
        viz.plot_barcode(rp, ax=ax, title=f"{cfg.rips_complex} barcode on {len(marks)} landmarks", xlabel="scale (m)")
        writer.figure("rips_barcode.png", fig)
    arrays = {"p_free": ev.p_free, "score": ev.score, "count": ev.count, "occupied": occupied,
              "origin_m": np.array(grid.origin_m), "cell_m": np.array(grid.cell_m), **extra}
    writer.file("evidence.npz", lambda t: np.savez_compressed(t, **arrays))
    report("map", 1.0)
    return out


def field_stage(sc, writer: RunWriter, *, progress: ProgressFn | None = None) -> dict:
    """Chapter 8 on a :class:`~swarmmap.scenario.FieldScenario`: simulate the network, reconstruct
    the initial field, compare with the interpolation baseline, and the Gramian trace with its
    bounds. Writes ``field.npz``, figures, ``summary.json`` and ``report.html``."""
    from . import field as fd
    from . import viz

    report = progress or (lambda task, frac: None)
    cfg = sc.field
    toml_text = scenario_to_toml(sc)
    writer.text("scenario.toml", toml_text)
    net_seed, noise_seed = np.random.SeedSequence(sc.seed).spawn(2)
    net = fd.build_network(cfg, rng=np.random.default_rng(net_seed))
    acc = fd.accessible_nodes(net, list(cfg.accessible_nodes) if cfg.accessible == "list" else cfg.accessible,
                              cfg.k, side=cfg.accessible_side)
    x_true = fd.field_values(cfg, net.positions)
    dyn = fd.Dynamics(net, acc, fd.Sampling.uniform(cfg.duration_s, cfg.rate_hz))
    y_hat = dyn.simulate(x_true, process_std=cfg.process_std, measurement_std=cfg.measurement_std,
                         rng=np.random.default_rng(noise_seed))
    report("field", 0.2)
    t0 = time.perf_counter()
    rec = fd.reconstruct(dyn, y_hat, lam=cfg.regularization, solver=cfg.solver, tol=cfg.tol, max_iter=cfg.max_iter)
    wall = time.perf_counter() - t0
    report("field", 0.8)
    base = fd.baseline_interpolation(net.positions, acc, y_hat[0])
    spread = float(np.linalg.norm(x_true - x_true.mean())) or 1.0
    summary = {
        "swarmmap": __version__, "scenario": sc.name, "seed": sc.seed, "network": net.kind,
        "n_nodes": net.n, "accessible": int(len(acc)),
        "rmse": float(np.sqrt(np.mean((rec.x0 - x_true) ** 2))),
        "relative_error": float(np.linalg.norm(rec.x0 - x_true)) / spread,
        "baseline_relative_error": float(np.linalg.norm(base - x_true)) / spread,
        "iterations": rec.iterations, "solver": cfg.solver, "final_residual": float(rec.residuals[-1]),
        "objective_initial": rec.objective_initial, "objective_final": rec.objective_final,
        "reconstruction_s": round(wall, 3),
    }
    if dyn.basis is not None:
        lo, hi = fd.trace_bounds(dyn.basis.lam, len(acc), cfg.duration_s)
        summary.update(gramian_trace=fd.gramian_trace(dyn.basis, acc, cfg.duration_s), bound_lower=lo, bound_upper=hi,
                       laplacian_energy=fd.laplacian_energy(dyn.basis.lam))
    writer.file("field.npz", lambda t: np.savez_compressed(t, positions=net.positions, accessible=acc, x_true=x_true,
                                                           x_estimate=rec.x0, x_baseline=base, y_hat=y_hat))
    axes = viz.plot_field_reconstruction(net.positions, x_true, rec.x0, acc, region=cfg.region)
    writer.figure("field.png", axes[0].figure)
    fig, ax = viz.new_figure(size_in=(5.5, 3.5))
    viz.plot_residuals(rec.residuals, ax=ax, title=f"{cfg.solver}: relative residual")
    writer.figure("residuals.png", fig)
    report("field", 1.0)
    finish_run(writer, summary, title=f"swarmmap field: {sc.name}", scenario_toml=toml_text)
    return summary


def field_analysis(writer: RunWriter, *, sizes=(100, 400), duration_s: float = 50.0,
                   energy_sides=tuple(range(3, 21))) -> dict:
    """Figs. 8.5-8.6: Gramian trace and bounds against the sensor ratio for chain and grid networks
    of two sizes, and the first-order Laplacian energy against N."""
    from . import field as fd
    from . import viz

    curves = {}
    for n in sizes:
        side = int(round(np.sqrt(n)))
        for kind, make in (("chain", fd.chain_network), ("grid", fd.grid_network)):
            basis = fd.spectral_basis(make(side))
            rows = []
            for k in sorted({max(1, int(round(f * side * side))) for f in np.linspace(0.05, 0.5, 10)}):
                acc = np.arange(k)
                lo, hi = fd.trace_bounds(basis.lam, k, duration_s)
                rows.append([k / (side * side), fd.gramian_trace(basis, acc, duration_s), lo, hi])
            curves[f"{kind}-{side * side}"] = np.array(rows)
    energy = {kind: [[s * s, fd.laplacian_energy(fd.spectral_basis(make(s)).lam)] for s in energy_sides]
              for kind, make in (("chain", fd.chain_network), ("grid", fd.grid_network))}
    fig = viz.plot_gramian_curves(curves)
    writer.figure("gramian_trace.png", fig)
    fig, ax = viz.new_figure(size_in=(5.5, 3.8))
    viz.plot_energy(energy, ax=ax)
    writer.figure("laplacian_energy.png", fig)
    summary = {"swarmmap": __version__, "duration_s": duration_s,
               "gramian": {k: v.tolist() for k, v in curves.items()}, "energy": energy,
               "bounds_hold": bool(all(np.all((c[:, 2] <= c[:, 1] + 1e-9) & (c[:, 1] <= c[:, 3] + 1e-9))
                                       for c in curves.values())),
               "grid_energy_smaller": bool(all(g[1] < c[1] for g, c in zip(energy["grid"], energy["chain"]) if g[0] > 1))}
    finish_run(writer, summary, title="swarmmap field analysis (Figs. 8.5-8.6)")
    return summary


def _feature_sensor(domain, cfg, size: float):
    """The robots' sensing test for the microscopic model: points (m, 2) -> bool, True where a robot
    at that point senses the feature (inside it, or within ``sensing_range_m``)."""
    from scipy import ndimage

    from .grid import GridGeometry
    from .pde.micro import raster_sensor

    if cfg.sensing == "exact" and cfg.sensing_range_m == 0.0:
        return lambda p: ~domain.is_free(p)
    # a raster: the thesis's micro grid, or ~1 mm cells of a 1 m domain, where scipy's exact EDT gives the
    # distance to the feature for every kind of domain (polygons, circles, bitmaps)
    cells = cfg.micro_grid if cfg.sensing == "micro-grid" else 1024
    feature = domain.rasterize(GridGeometry.covering((0, 0), (size, size), size / cells))
    if cfg.sensing_range_m > 0.0:
        feature = ndimage.distance_transform_edt(~feature, sampling=size / cells) <= cfg.sensing_range_m
    return raster_sensor(feature, size)


def _pde_model(sc, *, progress=None):
    """The ADR model of a PdeScenario with every deployment's data simulated by the microscopic
    model (one child seed per deployment), the true feature on the macro grid, and the domain."""
    from .grid import GridGeometry
    from .pde.micro import simulate_encounters
    from .pde.model import ADRModel, Deployment, Grid2

    cfg = sc.pde
    domain = build_domain(sc.domain)
    size = domain.size_m[0]
    senses = _feature_sensor(domain, cfg, size)
    truth = domain.rasterize(GridGeometry.covering((0, 0), (size, size), size / cfg.macro_grid))
    rate = cfg.rate_per_s or 1.0 / cfg.micro_dt_s
    deps = []
    for i, (d, seed) in enumerate(zip(cfg.deployments, np.random.SeedSequence(sc.seed).spawn(len(cfg.deployments)))):
        a = np.deg2rad(d.heading_deg)
        vel = (cfg.speed_mps * float(np.cos(a)), cfg.speed_mps * float(np.sin(a)))
        t, g, _ = simulate_encounters(senses, start_m=d.start_m, velocity_mps=vel, sigma0_m=cfg.sigma0_m,
                                      robots=cfg.robots, diffusion=cfg.diffusion_m2_per_s, duration_s=cfg.duration_s,
                                      dt_s=cfg.micro_dt_s, rate=rate, size_m=size, rng=np.random.default_rng(seed))
        deps.append(Deployment(tuple(d.start_m), vel, cfg.sigma0_m, t, g, robots=cfg.robots))
        if progress is not None:
            progress("deployments", (i + 1) / len(cfg.deployments))
    model = ADRModel(Grid2(cfg.macro_grid, size), deps, diffusion=cfg.diffusion_m2_per_s, rate=rate,
                     duration_s=cfg.duration_s)
    return model, truth, domain


def _pde_inversion(model, cfg):
    """:func:`~swarmmap.pde.invert.invert` with the options of a :class:`~swarmmap.scenario.PdeConfig`."""
    from .pde.invert import invert

    return invert(model, method=cfg.optimizer, reg=cfg.regularization, max_iter=cfg.max_iter,
                  min_transitions=cfg.min_transitions, workers=cfg.workers, tube_loss_quantile=cfg.tube_loss_quantile,
                  starts=cfg.initial_guesses, discrepancy=cfg.discrepancy or None)


def _pde_indicator(model, inv, cfg, noise: float):
    """:func:`~swarmmap.pde.invert.indicator_map` of an inversion with a PdeConfig's options
    (``noise``: delta^2 of the deployments used)."""
    from .pde.invert import indicator_map

    return indicator_map(model, inv.K, inv.used, reg=cfg.regularization, candidates=inv.iterates,
                         noise=noise if cfg.indicator_tolerance else None, tolerance=cfg.indicator_tolerance,
                         metric=cfg.indicator_perimeter)


def pde_stage(sc, writer: RunWriter, *, progress: ProgressFn | None = None) -> dict:
    """Chapter 3 on a :class:`~swarmmap.scenario.PdeScenario`: simulate every deployment's robots
    (microscopic model), invert the ADR model for K, score it against the feature. Writes ``K.npz``,
    the figures, ``summary.json`` and ``report.html``."""
    from . import viz
    from .pde.invert import iou, noise_objective

    report = progress or (lambda task, frac: None)
    cfg = sc.pde
    toml_text = scenario_to_toml(sc)
    writer.text("scenario.toml", toml_text)
    model, truth, domain = _pde_model(sc, progress=report)
    size = domain.size_m[0]
    deps = model.deps
    t0 = time.perf_counter()
    inv = _pde_inversion(model, cfg)
    noise = noise_objective(model, inv.used)
    ind = _pde_indicator(model, inv, cfg, noise)
    wall = time.perf_counter() - t0
    report("inversion", 1.0)
    summary = {
        "swarmmap": __version__, "scenario": sc.name, "seed": sc.seed, "feature": domain.name,
        "objective_initial": float(inv.history[0]), "objective_final": float(inv.history[-1]),
        # the misfit of the right answer: a final objective below it means the data do not single out the feature
        "objective_truth": model.objective(truth, use=inv.used, reg=cfg.regularization),
        # what fitting the robots' binomial noise exactly would leave; the run stops at discrepancy x this
        "objective_noise": noise, "discrepancy": cfg.discrepancy,
        "iterations": inv.iterations, "pde_solves": inv.pde_solves, "iou": iou(inv.K, truth),
        "deployments_used": len(inv.used), "deployments": len(deps), "optimizer": cfg.optimizer,
        "start": inv.start, "objective_by_start": inv.objective_by_start,
        # the feature as an indicator: the shortest-boundary level set (of K or an iterate) that fits the data to
        # indicator_tolerance x its noise; without one, the level set of K that fits best
        "indicator_threshold": ind.threshold, "indicator_source": "final" if ind.source is None else ind.source,
        "indicator_objective": ind.objective, "indicator_perimeter_m": ind.perimeter_m,
        "indicator_iou": iou(ind.K, truth),
        "pde_steps": model.steps, "inversion_s": round(wall, 2),
    }
    writer.file("K.npz", lambda t: np.savez_compressed(t, K=inv.K, indicator=ind.K, truth=truth, history=inv.history,
                                                       used=np.array(inv.used), size_m=size))
    starts = np.array([d.start_m for d in deps])
    vels = np.array([d.velocity_mps for d in deps])
    axes = viz.plot_feature_estimate(inv.K, truth, size, starts, vels * cfg.duration_s / 4, used=inv.used,
                                     indicator=ind.K, threshold=ind.threshold if ind.source is None else None)
    writer.figure("feature.png", axes[0].figure)
    fig, ax = viz.new_figure(size_in=(5.5, 3.5))
    viz.plot_residuals(inv.history / inv.history[0], ax=ax, title="objective / initial objective")
    ax.set_ylabel("J / J0")
    writer.figure("objective.png", fig)
    i = inv.used[0]
    G, _ = model.forward(inv.K.ravel(), i)
    fig, ax = viz.new_figure(size_in=(5.5, 3.5))
    viz.plot_active_fraction(model.times, G, deps[i].times, deps[i].g, ax=ax, title=f"deployment {i}")
    writer.figure("active_fraction.png", fig)
    finish_run(writer, summary, title=f"swarmmap pde: {sc.name}", scenario_toml=toml_text)
    return summary
