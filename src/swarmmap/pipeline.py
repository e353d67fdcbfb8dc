"""Orchestration: a scenario through its stages into a run directory.

Every stage computes in its own module and returns a frozen result (:func:`swarmmap.sim.simulate`,
:func:`swarmmap.maps.stage.make_maps`, :func:`swarmmap.pde.experiment.map_feature`,
:func:`swarmmap.field.experiment.estimate_field`); :mod:`swarmmap.io.runfiles` writes the artefacts
and :mod:`swarmmap.viz.figures` draws the figures. The functions here only call them in order and
assemble ``summary.json``. The CLI stays thin: it parses, loads the scenario and calls these.
"""
from __future__ import annotations

import math
import platform
import time
from pathlib import Path

import numpy as np

from . import __version__
from .config import scenario_keys
from .grid import GridGeometry
from .io import rundir, runfiles
from .domains.sources import build_domain
from .io.rundir import RunWriter
from .progress import ProgressFn
from .budget import check_fits
from .scenario import ExploreScenario, FieldScenario, PdeScenario, Scenario

FIELD_KEYS = {"radius": "field.radius", "spec": "field.accessible_nodes", "k": "field.k", "path": "field.csv",
              "columns": "field.columns", "positions": "field.region", "process_std": "field.process_std"}
"""The :class:`~swarmmap.errors.ParameterError` names of the field stage and the scenario keys behind them."""


def _figures(writer: RunWriter, figures: dict) -> None:
    """Save each figure and let it go (emptying ``figures``): rendered canvases of big maps add up."""
    for name in list(figures):
        fig = figures.pop(name)
        writer.figure(name, fig)
        fig.clear()


def _header(scenario, *, python: bool = True) -> dict:
    """The first keys of a run's ``summary.json``."""
    head = {"swarmmap": __version__, "python": platform.python_version(), "scenario": scenario.name,
            "seed": scenario.seed}
    if not python:
        del head["python"]
    return head


def run_scenario(scenario: Scenario, writer: RunWriter, *, simulate: bool = True, animate: bool = False,
                 map_: bool = False, progress: ProgressFn | None = None) -> dict:
    """Run ``scenario``, write its artefacts, figures, ``summary.json`` and ``report.html``.

    Stages: the domain (figure, true topology), then with ``simulate`` the swarm
    (``poses.parquet``, streamed as it is recorded, trajectory and error figures, and with
    ``animate`` ``figures/swarm.gif``),
    then with ``map_`` the maps of :func:`map_log`. Returns the summary dict (also written as
    ``summary.json``).
    """
    from . import viz
    from .sim import simulate as run_swarm

    t0 = time.perf_counter()
    domain = build_domain(scenario.domain)
    if simulate:
        check_fits(scenario, domain=domain, out_dir=writer.root)
    toml_text = runfiles.write_scenario(writer, scenario)
    truth = domain.topology()
    writer.figure("domain.png", viz.domain_figure(domain))
    summary = _header(scenario)
    summary.update(domain={"name": domain.name, "origin_m": list(domain.origin_m), "size_m": list(domain.size_m),
                           "transmitters": len(domain.transmitters)},
                   truth={"betti0": truth.betti0, "betti1": truth.betti1})
    if simulate:
        (sim_seed,) = np.random.SeedSequence(scenario.seed).spawn(1)
        with scenario_keys({"transmitters": "domain.transmitters"}):
            sim = run_swarm(domain, scenario.swarm, scenario.localization, rng=np.random.default_rng(sim_seed),
                            progress=progress, poses_path=writer.path(rundir.POSES))
        _figures(writer, viz.simulation_figures(sim.log, domain,
                                                show_transmitters=scenario.localization.model == "rssi"))
        if animate:
            anim = viz.animate_swarm(sim.log, domain)[1]
            writer.animation("swarm.gif", lambda t: viz.save_gif(anim, t))
        summary["simulation"] = sim.summary()
        if map_:
            summary.update(map_log(sim.log, scenario, domain, writer, progress=progress, truth_topology=truth))
    summary["elapsed_s"] = round(time.perf_counter() - t0, 3)
    rundir.finish_run(writer, summary, title=f"swarmmap run: {scenario.name}", scenario_toml=toml_text)
    return summary


def map_log(log, scenario: Scenario, domain, writer: RunWriter, *, progress: ProgressFn | None = None,
            truth_topology=None, with_truth: bool = True) -> dict:
    """The maps of a PoseLog (:func:`~swarmmap.maps.stage.make_maps`) on the scenario's domain: writes
    ``evidence.npz``, ``roadmap.graphml``, ``map.yaml`` + ``map.pgm`` and the figures; returns the
    summary sections (evidence, truth, topology, segmentation, roadmap, metric, rips).
    ``with_truth`` False (an imported log): the domain is only the map's extent, no truth is
    compared."""
    from . import viz
    from .maps.stage import make_maps
    from .maps.testbed import visited_topology

    cfg = scenario.mapping
    if progress is not None:
        progress("map", 0.0)
    grid = GridGeometry.covering(domain.origin_m, domain.size_m, cfg.resolution_m)
    rips_rng = np.random.default_rng(np.random.SeedSequence(scenario.seed).spawn(2)[1])
    maps = make_maps(log, grid, cfg, localization_model=scenario.localization.model,
                     truth=domain.rasterize(grid) if with_truth else None,
                     truth_topology=(truth_topology or domain.topology()) if with_truth else None, rng=rips_rng)
    runfiles.write_maps(writer, maps)
    _figures(writer, viz.map_figures(maps))
    out = maps.summary()
    if with_truth and log.has_truth:  # what the robots' data can at best show (the count's ceiling)
        step = scenario.swarm.speed_mps * scenario.swarm.record_every_s
        seen = visited_topology(log, maps.truth, grid, step_m=step)
        out["truth"]["visited"] = {"betti0": seen.betti0, "betti1": seen.betti1}
    if progress is not None:
        progress("map", 1.0)
    return out


def remap_run(run_dir, scenario: Scenario, writer: RunWriter, *, progress: ProgressFn | None = None) -> dict:
    """``swarmmap map``: the maps of a run's PoseLog into ``writer`` (a copy of the run or a new one),
    its summary's map sections replaced."""
    log = runfiles.open_poses(run_dir)
    domain = build_domain(scenario.domain)
    summary = rundir.read_summary(run_dir)
    for key in ("evidence", "topology", "segmentation", "roadmap", "metric", "rips", "truth"):
        summary.pop(key, None)
    imported = "import" in summary
    summary.update(map_log(log, scenario, domain, writer, progress=progress, with_truth=not imported))
    if imported:
        summary["truth"] = None
    toml_text = runfiles.write_scenario(writer, scenario)
    if not (writer.root / rundir.POSES).is_file():  # a new run directory, not the run updated in place
        runfiles.write_poses(writer, log)
    rundir.finish_run(writer, summary, title=f"swarmmap run: {scenario.name}", scenario_toml=toml_text)
    return summary


def field_run(sc: FieldScenario, writer: RunWriter, *, progress: ProgressFn | None = None) -> dict:
    """Chapter 8 (:func:`~swarmmap.field.experiment.estimate_field`) into a run directory: ``field.npz``,
    figures, ``summary.json`` and ``report.html``."""
    from . import viz
    from .field.experiment import estimate_field

    check_fits(sc, out_dir=writer.root)
    toml_text = runfiles.write_scenario(writer, sc)
    with scenario_keys(FIELD_KEYS):
        result = estimate_field(sc.field, seed=sc.seed, progress=progress)
    summary = {**_header(sc, python=False), **result.summary()}
    runfiles.write_field(writer, result)
    _figures(writer, viz.field_figures(result))
    rundir.finish_run(writer, summary, title=f"swarmmap field: {sc.name}", scenario_toml=toml_text)
    return summary


def field_analysis_run(writer: RunWriter, *, duration_s: float = 50.0) -> dict:
    """Figs. 8.5-8.6 into a run directory: the Gramian trace and its bounds against the sensor ratio
    for chain and grid networks of 100 and 400 nodes, and the Laplacian energy against N."""
    from . import viz
    from .field.experiment import energy_curves, gramian_curves

    curves = gramian_curves(duration_s=duration_s)
    energy = energy_curves()
    _figures(writer, viz.field_analysis_figures(curves, energy))
    summary = {"swarmmap": __version__, "duration_s": duration_s,
               "gramian": {k: v.tolist() for k, v in curves.items()}, "energy": energy,
               "bounds_hold": bool(all(np.all((c[:, 2] <= c[:, 1] + 1e-9) & (c[:, 1] <= c[:, 3] + 1e-9))
                                       for c in curves.values())),
               "grid_energy_smaller": bool(all(g[1] < c[1] for g, c in zip(energy["grid"], energy["chain"])
                                               if g[0] > 1))}
    rundir.finish_run(writer, summary, title="swarmmap field analysis (Figs. 8.5-8.6)")
    return summary


def pde_run(sc: PdeScenario, writer: RunWriter, *, progress: ProgressFn | None = None) -> dict:
    """Chapter 3 (:func:`~swarmmap.pde.experiment.map_feature`) into a run directory: ``K.npz``, the
    figures, ``summary.json`` and ``report.html``."""
    from . import viz
    from .pde.experiment import map_feature

    domain = build_domain(sc.domain)
    check_fits(sc, domain=domain, out_dir=writer.root)
    toml_text = runfiles.write_scenario(writer, sc)
    with scenario_keys("pde"):
        result = map_feature(domain, sc.pde, seed=sc.seed, progress=progress)
    summary = {**_header(sc, python=False), **result.summary()}
    runfiles.write_feature(writer, result)
    _figures(writer, viz.feature_figures(result))
    rundir.finish_run(writer, summary, title=f"swarmmap pde: {sc.name}", scenario_toml=toml_text)
    return summary


def explore_run(sc: ExploreScenario, writer: RunWriter, *, animate: bool = False,
                progress: ProgressFn | None = None) -> dict:
    """Chapter 7 (:func:`~swarmmap.explore.run.explore`) into a run directory: ``metrics.parquet``,
    ``maps.npz``, ``map.yaml`` + ``map.pgm``, the figures, ``summary.json`` and ``report.html``. The
    threshold of the maps is that of the section-7.5.2 cubical filtration (values on vertices) of
    robot 0's P, counted by the default rule. ``animate``: also ``figures/explore.gif``, the swarm
    beside robot 0's map."""
    from .maps import topology
    from . import viz
    from .explore.run import explore

    domain = build_domain(sc.domain)
    check_fits(sc, domain=domain, out_dir=writer.root)
    toml_text = runfiles.write_scenario(writer, sc)
    truth = domain.topology()
    result = explore(domain, exploration=sc.exploration, lidar=sc.lidar, occupancy=sc.occupancy,
                     communication=sc.communication, rng=np.random.default_rng(sc.seed),
                     frames=60 if animate else 0, progress=progress)
    p, obs = result.maps[0].occupancy()
    pers = topology.occupancy_persistence(p, obs)
    count = topology.count_features(pers)
    threshold = count.delta_opt  # cells with P above it are occupied
    true_occ = domain.rasterize(result.maps[0].grid)
    misclassified = float(np.mean((p[obs] >= threshold) != true_occ[obs])) if obs.any() else float("nan")
    reached = np.flatnonzero(result.coverage_union >= 0.9)
    every = np.unique(np.linspace(0, len(result.times_s) - 1, 61).round().astype(int))  # Figs. 7.8-7.9's curves
    summary = {**_header(sc, python=False),
               "explore": {"strategy": sc.exploration.strategy, "robots": sc.exploration.robots,
                           "duration_s": sc.exploration.duration_s,
                           "coverage_final": float(result.coverage[-1].mean()),
                           "coverage_union_final": float(result.coverage_union[-1]),
                           "entropy_final_bits": float(result.entropy_bits[-1].mean()),
                           "time_to_90pct_coverage_s": float(result.times_s[reached[0]]) if reached.size else None,
                           "consensus_spread": float(1.0 - result.consensus_spread().min()),
                           "exchanges": result.exchanges, "misclassified": misclassified, "threshold": threshold,
                           "fixed_threshold": result.threshold,
                           "misclassified_fixed_threshold": float(np.nanmean(result.misclassified[-1])),
                           "betti0": count.betti0, "betti1": count.betti1,
                           "series": {"t_s": result.times_s[every].tolist(),
                                      "coverage": result.coverage[every].mean(axis=1).tolist(),
                                      "coverage_union": result.coverage_union[every].tolist(),
                                      "entropy_bits": result.entropy_bits[every].mean(axis=1).tolist()}},
               "truth": {"betti0": truth.betti0, "betti1": truth.betti1}}
    runfiles.write_exploration(writer, result, threshold=threshold)
    _figures(writer, viz.exploration_figures(result, domain, pers))
    if animate:
        anim = viz.animate_exploration(result, domain)[1]
        writer.animation("explore.gif", lambda t: viz.save_gif(anim, t))
    rundir.finish_run(writer, summary, title=f"swarmmap explore: {sc.name}", scenario_toml=toml_text)
    return summary


def import_run(source, writer: RunWriter, *, format: str = "auto", topics=None, columns=None,
               sigma_m: float | None = None) -> dict:
    """``swarmmap import``: a real robot log (ROS bag, CARMEN, CSV) to ``poses.parquet``,
    ``scans.parquet`` (where it has laser scans), ``summary.json`` {import}, a trajectory figure and
    the report."""
    from . import viz
    from .io.logs import detect_format, read_log, summarise

    t0 = time.perf_counter()
    if (format if format != "auto" else detect_format(source)) == "rosbag":  # streamed: flat in memory
        imported = runfiles.write_bag_import(writer, source, topics=topics, sigma_m=sigma_m)
    else:
        imported = read_log(source, format=format, topics=topics, columns=columns, sigma_m=sigma_m)
        runfiles.write_import(writer, imported)
    summary = {"swarmmap": __version__, "import": summarise(imported), "truth": None}
    fig, ax = viz.new_figure(size_in=(6.0, 6.0))
    viz.plot_imported(imported.log, imported.scans, ax=ax, title=f"{summary['import']['format']}: "
                      f"{summary['import']['samples']} poses, {summary['import']['scans']} scans")
    writer.figure("trajectories.png", fig)
    summary["elapsed_s"] = round(time.perf_counter() - t0, 3)
    rundir.finish_run(writer, summary, title=f"swarmmap import: {summary['import']['source']}")
    return summary


def occupancy_run(run_dir, writer: RunWriter, *, config, range_cap_m: float | None = None, progress=None) -> dict:
    """``swarmmap map occupancy DIR`` on an imported run: its laser scans into one
    occupancy grid (:func:`swarmmap.explore.occupancy.map_scans`), written as ``map.yaml`` + ``map.pgm``
    (observed cells at or above the model's fixed threshold occupied, unobserved unknown), a
    figure and ``summary.json`` {import, occupancy}."""
    from .maps import metric
    from . import viz
    from .io.rosmap import write_ros_map
    from .explore.occupancy import map_scans

    t0 = time.perf_counter()
    scans = runfiles.read_scans(run_dir)
    m = map_scans(scans, config=config, range_cap_m=range_cap_m, progress=progress)
    p, obs = m.occupancy()
    occupied = obs & (p >= config.fixed_threshold)
    write_ros_map(writer.path(rundir.ROS_MAP), m.grid, metric.occupancy_for_ros(occupied, observed=obs))
    fig, ax = viz.new_figure(size_in=(7.0, 6.0))
    viz.plot_occupancy(p, obs, m.grid, ax=ax, title=f"occupancy ({config.model}, {config.resolution_m:g} m cells)")
    writer.figure("occupancy.png", fig)
    ny, nx = m.grid.shape
    seconds = time.perf_counter() - t0
    summary = {**rundir.read_summary(run_dir),
               "occupancy": {"model": config.model, "resolution_m": config.resolution_m, "width": nx, "height": ny,
                             "origin_m": list(m.grid.origin_m), "occupied_cells": int(occupied.sum()),
                             "free_cells": int((obs & ~occupied).sum()), "unknown_cells": int((~obs).sum()),
                             "threshold": config.fixed_threshold, "range_cap_m": range_cap_m,
                             "scans_per_s": len(scans) / seconds, "seconds": round(seconds, 3)}}
    rundir.finish_run(writer, summary, title=f"swarmmap map occupancy: {run_dir}")
    return summary


def imported_scenario(run_dir, *, methods=None, resolution_m: float | None = None, margin_m: float = 1.0) -> Scenario:
    """The scenario ``swarmmap map`` gives an imported run (no scenario.toml): the domain is the box
    of its poses and scans (``import.bbox_m``) with ``margin_m`` round it, without obstacles (the
    truth is unknown); cells of ``resolution_m`` or, by default, the coarser of 0.02 m and 1/500 of the
    box's longer side (so that a 100 m log still maps in seconds)."""
    from dataclasses import replace

    from .errors import RunDirError
    from .domains.sources import DomainConfig

    info = rundir.read_summary(run_dir).get("import")
    if info is None:
        raise RunDirError(f"run directory {str(run_dir)!r}: no scenario.toml and no import summary; expected a run "
                          "of `swarmmap simulate`/`run` or of `swarmmap import`")
    x0, x1, y0, y1 = info["bbox_m"]
    size = (x1 - x0 + 2 * margin_m, y1 - y0 + 2 * margin_m)
    base = Scenario(name=f"import: {Path(info['source']).name}")
    cell = resolution_m or max(0.02, max(size) / 500.0)
    size = tuple(math.ceil(v / cell) * cell for v in size)  # whole cells: square ones for the ROS map
    mapping = replace(base.mapping, resolution_m=cell, **({"methods": tuple(methods)} if methods else {}))
    return replace(base, domain=DomainConfig(size_m=size, origin_m=(x0 - margin_m, y0 - margin_m)), mapping=mapping)
