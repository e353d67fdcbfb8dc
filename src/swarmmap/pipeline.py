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
        writer.panels.update(viz.simulation_panels(sim.log, domain))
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
    from .maps.truth import visited_topology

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
    writer.panels.update(viz.map_panels(maps, domain if with_truth else None))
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


def _stage_run(sc, writer: RunWriter, command: str, compute, *, write, figures, summary=lambda r: r.summary(),
               after=None, domain=None, panels=None) -> dict:
    """The one runner of the pde, field and explore stages: the size check, ``scenario.toml``, the
    stage's result (``compute()``), its artefacts (``write(result)``), its figures
    (``figures(result)``, then ``after(result)``), ``summary.json`` (the header and
    ``summary(result)``) and ``report.html``. Returns the summary."""
    check_fits(sc, domain=domain, out_dir=writer.root)
    toml_text = runfiles.write_scenario(writer, sc)
    result = compute()
    out = {**_header(sc, python=False), **summary(result)}
    write(result)
    _figures(writer, figures(result))
    if panels is not None:
        writer.panels.update(panels(result))
    if after is not None:
        after(result)
    rundir.finish_run(writer, out, title=f"swarmmap {command}: {sc.name}", scenario_toml=toml_text)
    return out


def field_run(sc: FieldScenario, writer: RunWriter, *, progress: ProgressFn | None = None) -> dict:
    """Chapter 8 (:func:`~swarmmap.field.experiment.estimate_field`) into a run directory: ``field.npz``,
    figures, ``summary.json`` and ``report.html``."""
    from . import viz
    from .field.experiment import estimate_field

    def compute():
        with scenario_keys(FIELD_KEYS):
            return estimate_field(sc.field, seed=sc.seed, progress=progress)

    return _stage_run(sc, writer, "field", compute, write=lambda r: runfiles.write_field(writer, r),
                      figures=viz.field_figures, panels=viz.field_panels)


def field_analysis_run(writer: RunWriter, *, duration_s: float = 50.0) -> dict:
    """Figs. 8.5-8.6 into a run directory (:func:`~swarmmap.field.experiment.analyse_fields`)."""
    from . import viz
    from .field.experiment import analyse_fields

    analysis = analyse_fields(duration_s=duration_s)
    _figures(writer, viz.field_analysis_figures(analysis.gramian, analysis.energy))
    summary = {"swarmmap": __version__, **analysis.summary()}
    rundir.finish_run(writer, summary, title="swarmmap field analysis (Figs. 8.5-8.6)")
    return summary


def pde_run(sc: PdeScenario, writer: RunWriter, *, progress: ProgressFn | None = None) -> dict:
    """Chapter 3 (:func:`~swarmmap.pde.experiment.map_feature`) into a run directory: ``K.npz``, the
    figures, ``summary.json`` and ``report.html``."""
    from . import viz
    from .pde.experiment import map_feature

    domain = build_domain(sc.domain)

    def compute():
        with scenario_keys("pde"):
            return map_feature(domain, sc.pde, seed=sc.seed, progress=progress)

    return _stage_run(sc, writer, "pde", compute, write=lambda r: runfiles.write_feature(writer, r),
                      figures=viz.feature_figures, panels=viz.feature_panels, domain=domain)


def explore_run(sc: ExploreScenario, writer: RunWriter, *, animate: bool = False,
                progress: ProgressFn | None = None) -> dict:
    """Chapter 7 (:func:`~swarmmap.explore.run.explore`, assessed by
    :func:`~swarmmap.explore.summary.assess`) into a run directory: ``metrics.parquet``,
    ``maps.npz``, ``map.yaml`` + ``map.pgm``, the figures, ``summary.json`` and ``report.html``.
    ``animate``: also ``figures/explore.gif``, the swarm beside robot 0's map."""
    from . import viz
    from .explore.run import explore
    from .explore.summary import assess, exploration_summary

    domain = build_domain(sc.domain)
    truth = domain.topology()

    def compute():
        result = explore(domain, exploration=sc.exploration, lidar=sc.lidar, occupancy=sc.occupancy,
                         communication=sc.communication, rng=np.random.default_rng(sc.seed),
                         frames=60 if animate else 30, progress=progress)  # 30: the report's time slider
        return result, assess(result, domain)

    def animation(r):
        anim = viz.animate_exploration(r[0], domain)[1]
        writer.animation("explore.gif", lambda tmp: viz.save_gif(anim, tmp))

    return _stage_run(sc, writer, "explore", compute, domain=domain,
                      summary=lambda r: {"explore": exploration_summary(*r, sc.exploration, domain=domain),
                                         "truth": {"betti0": truth.betti0, "betti1": truth.betti1}},
                      write=lambda r: runfiles.write_exploration(writer, r[0], threshold=r[1].threshold, lidar=sc.lidar),
                      figures=lambda r: viz.exploration_figures(r[0], domain, r[1].persistence),
                      panels=lambda r: viz.exploration_panels(r[0], domain, lidar=sc.lidar),
                      after=animation if animate else None)


def plan_run(run_dir, writer: RunWriter, *, start, goal, clearance_m: float | None = None,
             mode: str = "shortest") -> dict:
    """``swarmmap plan``: a route on the roadmap of a mapped run (:class:`~swarmmap.maps.plan.RoutePlanner`)
    into ``writer`` (the run updated in one step): ``route.geojson``, ``figures/route.png``, the
    summary's ``route`` section and the report. ``clearance_m`` None: twice the robots' final
    localization sigma (the summary's ``simulation.final_mean_sigma_m``), 0 where the run has none."""
    from . import viz
    from .maps.plan import RoutePlanner

    saved = runfiles.read_maps(run_dir, need_roadmap=True)
    summary = rundir.read_summary(run_dir)
    if clearance_m is None:
        sigma = summary.get("simulation", {}).get("final_mean_sigma_m")
        clearance_m = 2.0 * sigma if sigma is not None else 0.0
        source = f"twice the final sigma {sigma:.3f} m" if sigma is not None else "no localization sigma in the run"
    else:
        source = "given"
    planner = RoutePlanner.build(saved.clearance_m, saved.agvd_cells, saved.grid)
    route = planner.plan(start, goal, clearance_m=clearance_m, mode=mode)
    runfiles.write_route(writer, route.geojson())
    writer.figure("route.png", viz.route_figure(saved, route, route.corridor(saved.grid)))
    writer.panels["route"] = viz.map_layers_panel(saved.grid, saved.p_free, occupied=saved.occupied,
                                                  threshold=summary.get("metric", {}).get("threshold"),
                                                  agvd_cells=saved.agvd_cells, roadmap=saved.roadmap,
                                                  route=route.points)
    summary["route"] = {"start_m": [float(v) for v in start], "goal_m": [float(v) for v in goal], "mode": route.mode,
                        "length_m": route.length_m, "min_clearance_m": route.min_clearance_m,
                        "clearance_requested_m": route.clearance_requested_m, "clearance_source": source}
    scenario = Path(run_dir) / rundir.SCENARIO
    rundir.finish_run(writer, summary, title=f"swarmmap run: {summary.get('scenario', Path(run_dir).name)}",
                      scenario_toml=scenario.read_text() if scenario.is_file() else None)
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
    writer.panels.update(viz.import_panels(imported.log, imported.scans))
    summary["elapsed_s"] = round(time.perf_counter() - t0, 3)
    rundir.finish_run(writer, summary, title=f"swarmmap import: {summary['import']['source']}")
    return summary


def occupancy_run(run_dir, writer: RunWriter, *, config, progress=None) -> dict:
    """``swarmmap map occupancy DIR`` on an imported run: its laser scans into one occupancy grid
    (:func:`swarmmap.maps.laser.map_scans` with ``config``, a :class:`~swarmmap.maps.laser.LaserConfig`),
    written as ``map.yaml`` + ``map.pgm`` (observed cells at or above the model's threshold occupied,
    unobserved unknown), a figure and ``summary.json`` {import, occupancy}."""
    from .maps import metric
    from . import viz
    from .io.rosmap import write_ros_map
    from .maps.laser import map_scans

    t0 = time.perf_counter()
    scans = runfiles.read_scans(run_dir)
    m = map_scans(scans, config=config, progress=progress)
    p, obs = m.occupancy()
    occupied, counts = m.census(config.fixed_threshold)
    write_ros_map(writer.path(rundir.ROS_MAP), m.grid, metric.occupancy_for_ros(occupied, observed=obs))
    fig, ax = viz.new_figure(size_in=(7.0, 6.0))
    viz.plot_occupancy(p, obs, m.grid, ax=ax, threshold=config.fixed_threshold,
                       title=f"occupancy ({config.model}, {config.resolution_m:g} m cells; unknown grey)")
    writer.figure("occupancy.png", fig)
    writer.panels["occupancy"] = viz.occupancy_panel(p, obs, m.grid, threshold=config.fixed_threshold,
                                                     log=runfiles.read_poses(run_dir))
    seconds = time.perf_counter() - t0
    summary = {**rundir.read_summary(run_dir),
               "occupancy": {"model": config.model, "resolution_m": config.resolution_m, **counts,
                             "threshold": config.fixed_threshold, "range_cap_m": m.range_cap_m,
                             "max_usable_range_m": m.usable_range_m, "no_returns": config.no_returns,
                             "scans_per_s": len(scans) / seconds,
                             "seconds": round(seconds, 3)}}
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
