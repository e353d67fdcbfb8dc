"""The ``swarmmap`` command line. Thin: parse, load the scenario, call the library, write the run.

Exit codes: 0 success; 2 bad input (one line on stderr, nothing written); 1 internal failure.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import get_args

import click

from .errors import ParameterError, RunDirError, SwarmmapError
from .errors import renamed_parameters as _flags
from .maps.stage import MAP_METHODS
from .pde.config import PdeOptimizer

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


class Ctx:
    def __init__(self, quiet: bool):
        self.quiet = quiet


def _echo(ctx: Ctx, msg: str) -> None:
    if not ctx.quiet:
        click.echo(msg)


def _set_quiet(click_ctx, _param, value):
    if value:
        click_ctx.find_object(Ctx).quiet = True


def quiet_option(f):
    """``-q/--quiet`` on a subcommand: the same as before the subcommand's name."""
    return click.option("-q", "--quiet", is_flag=True, expose_value=False, callback=_set_quiet,
                        help="Print nothing but errors; no progress bars.")(f)


def _command(group, *args, **kwargs):
    """``group.command`` with the shared context settings and ``-q/--quiet``."""
    def wrap(f):
        return group.command(*args, context_settings=CONTEXT, **kwargs)(quiet_option(f))
    return wrap


@click.group(context_settings=CONTEXT)
@click.option("-q", "--quiet", is_flag=True, help="Print nothing but errors; no progress bars.")
@click.option("--threads", type=click.IntRange(min=1), default=None,
              help="Threads of the parallel kernels (default: every core); results do not depend on it.")
@click.version_option(package_name="swarmmap")
@click.pass_context
def cli(click_ctx, quiet, threads):
    """Maps from what resource-constrained robot swarms can sense.

    Simulate a swarm in a domain you describe (or map a PoseLog of real robots) and get
    obstacle counts by persistent homology, a topological roadmap to plan on and a metric map.

    \b
    Example:
      swarmmap demo --out runs/demo
      swarmmap domains
      swarmmap scenario show demo > my.toml && swarmmap scenario check my.toml
    """
    if threads is not None:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    click_ctx.obj = Ctx(quiet)


def _check_out(out: Path, force: bool, keep: Path | None = None) -> None:
    from .io.rundir import check_out_dir

    try:
        check_out_dir(out, force=force, keep=keep)
    except ParameterError as exc:
        raise RunDirError(exc.message("--out").replace("use force", "use --force")) from None


def _in_run_dir(ctx: Ctx, out: Path, force: bool, stage, *, keep: Path | None = None) -> dict:
    """Run ``stage(writer, progress=...)`` into a staged run directory; return its summary."""
    from .io.rundir import run_directory
    from .progress import progress_reporter

    _check_out(out, force, keep)
    with progress_reporter(quiet=ctx.quiet) as progress, run_directory(out, force=force, keep=keep) as writer:
        summary = stage(writer, progress=progress)
    _warn(summary)
    return summary


def _run(ctx: Ctx, scenario, out: Path, force: bool, **stages) -> dict:
    from .pipeline import run_scenario

    return _in_run_dir(ctx, out, force, lambda w, progress: run_scenario(scenario, w, progress=progress, **stages))


def _load_kind(scenario_file: str, cls, table: str):
    """Load a scenario and refuse it unless it is a ``cls`` (one with a ``[table]`` table)."""
    from .scenario import load_any_scenario

    sc = load_any_scenario(scenario_file)
    if not isinstance(sc, cls):
        raise SwarmmapError(f"scenario {scenario_file!r} has no [{table}] table")
    return sc


def _sim_line(summary: dict) -> str:
    s = summary["simulation"]
    return (f"{s['robots']} robots, {s['duration_s']:g} s, {s['samples']} samples, mean error "
            f"{s['mean_error_m']:.3f} m, mean NEES {s['mean_nees']:.2f}, final sigma {s['final_mean_sigma_m']:.3f} m")


@_command(cli)
@click.option("--out", "out", type=click.Path(path_type=Path), default=Path("runs/demo"), show_default=True,
              help="Run directory to write.")
@click.option("--force", is_flag=True, help="Replace a non-empty run directory.")
@click.pass_obj
def demo(ctx: Ctx, out: Path, force: bool):
    """Run the main job on the embedded default scenario (two obstacles, 50 robots, 160 s).

    Simulates the swarm with odometry (thesis section 5.7) and writes scenario.toml,
    poses.parquet, summary.json, figures/*.png and report.html into OUT.

    \b
    Example:
      swarmmap demo --out runs/demo --force
    """
    from .scenario import load_scenario

    scenario = load_scenario("demo")
    summary = _run(ctx, scenario, out, force, map_=True)
    _echo(ctx, f"demo: {summary['domain']['name']}: {_sim_line(summary)}")
    _echo(ctx, f"demo: {_map_line(summary)}; report: {out / 'report.html'}")


def _map_line(summary: dict) -> str:
    truth = summary.get("truth")
    parts = [f"truth b0={truth['betti0']} b1={truth['betti1']}" if truth else "no truth (an imported log)"]
    if "topology" in summary:
        t = summary["topology"]
        parts.append(f"barcode b0={t['betti0']} b1={t['betti1']} (alpha_opt {t['alpha_opt']:.2f})")
        seg = summary["segmentation"]
        parts.append(f"{seg['obstacles']} obstacles segmented"
                     + ("" if seg["agrees_with_h1"] else " (DISAGREES with the H1 arrows)"))
        parts.append(f"roadmap {summary['roadmap']['nodes']} nodes / {summary['roadmap']['edges']} edges")
    if "rips" in summary:
        parts.append(f"rips b0={summary['rips']['betti0']} b1={summary['rips']['betti1']}")
    if "metric" in summary and "mae" in summary["metric"]:
        parts.append(f"metric map error {summary['metric']['mae']:.3f}")
    elif "metric" in summary:
        parts.append(f"metric map threshold {summary['metric']['threshold']:.2f}")
    return ", ".join(parts)


def _warn(summary: dict) -> None:
    """The run's warnings, on stderr even with --quiet."""
    for w in summary.get("warnings", []):
        click.echo(f"swarmmap: warning: {w}", err=True)


def _methods(value: str | None):
    if value is None:
        return None
    items = tuple(v.strip() for v in value.split(",") if v.strip())
    bad = [v for v in items if v not in MAP_METHODS]
    if bad or not items:
        raise click.BadParameter(f"{value!r}: expected a comma-separated list of {', '.join(MAP_METHODS)}",
                                 param_hint="--method")
    return items


@_command(cli)
@click.argument("scenario_file", metavar="SCENARIO")
@click.option("--out", "out", type=click.Path(path_type=Path), required=True, help="Run directory to write.")
@click.option("--force", is_flag=True, help="Replace a non-empty run directory.")
@click.option("--method", "method", default=None, help="Maps to make: topological,metric,rips (default: the scenario's).")
@click.option("--animate", is_flag=True, help="Also write figures/swarm.gif.")
@click.option("--seed", type=int, default=None, help="Override the scenario's seed.")
@click.pass_obj
def run(ctx: Ctx, scenario_file: str, out: Path, force: bool, method, animate: bool, seed):
    """Simulate a scenario, then map it: the whole chapter 4-6 pipeline into one run directory.

    Writes everything `simulate` and `map` write: poses.parquet, evidence.npz, roadmap.graphml,
    map.yaml + map.pgm (ROS map_server), summary.json, figures/*.png and report.html.

    \b
    Example:
      swarmmap run demo --out runs/demo-full --method topological,metric,rips
    """
    from dataclasses import replace

    from .scenario import load_scenario

    scenario = load_scenario(scenario_file)
    if seed is not None:
        scenario = replace(scenario, seed=_seed(seed))
    methods = _methods(method)
    if methods:
        scenario = replace(scenario, mapping=replace(scenario.mapping, methods=methods))
    summary = _run(ctx, scenario, out, force, map_=True, animate=animate)
    _echo(ctx, f"run: {_sim_line(summary)}")
    _echo(ctx, f"run: {_map_line(summary)}; wrote {out}")


def _seed(seed: int) -> int:
    if seed < 0:
        raise click.BadParameter(f"{seed}: expected a seed >= 0", param_hint="--seed")
    return seed


@_command(cli, "import")
@click.argument("log", type=click.Path(path_type=Path))
@click.option("--out", "out", type=click.Path(path_type=Path), required=True, help="Run directory to write.")
@click.option("--force", is_flag=True, help="Replace a non-empty run directory.")
@click.option("--format", "fmt", type=click.Choice(["auto", "rosbag", "carmen", "csv"]), default="auto",
              show_default=True, help="The log's format (auto: from its name).")
@click.option("--topic", "topics", multiple=True, help="rosbag: a pose or LaserScan topic (repeatable; default all).")
@click.option("--columns", default=None, help="csv: our field=their header, comma-separated (robot,t,x,y,cxx,cxy,cyy).")
@click.option("--sigma-m", type=float, default=None,
              help="Position std (m) for logs without a covariance; replaces the log's covariances.")
@click.pass_obj
def import_cmd(ctx: Ctx, log: Path, out: Path, force: bool, fmt: str, topics, columns, sigma_m):
    """Import a real robot log (ROS 1/2 bag, CARMEN log, CSV) into a run directory.

    Writes poses.parquet (the PoseLog, times from 0), scans.parquet (laser scans, where the log
    has them), summary.json {import}, figures/trajectories.png and report.html. Then
    `swarmmap map OUT --method occupancy` maps the scans.

    \b
    Example:
      swarmmap import intel-corrected.log.gz --out runs/intel --sigma-m 0.05
      swarmmap import test1.bag --topic /husky_velocity_controller/odom --out runs/husky
    """
    from .pipeline import import_run

    mapping = None
    if columns:
        pairs = [c.split("=", 1) for c in columns.split(",") if c.strip()]
        if any(len(p) != 2 for p in pairs):
            raise click.BadParameter(f"{columns!r}: expected field=header pairs, e.g. t=time,x=px", param_hint="--columns")
        mapping = {k.strip(): v.strip() for k, v in pairs}
    summary = _in_run_dir(ctx, out, force, lambda w, progress: import_run(
        log, w, format=fmt, topics=list(topics) or None, columns=mapping, sigma_m=sigma_m))
    i = summary["import"]
    _echo(ctx, f"import: {i['format']}, {i['robots']} robot(s), {i['samples']} poses, {i['scans']} scans over "
               f"{i['duration_s']:.2f} s, path {i['path_length_m']:.1f} m; wrote {out}")


@_command(cli, "map")
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False))
@click.option("--method", "method", default=None,
              help="Maps to make: topological,metric,rips (default: the scenario's); occupancy for an imported run.")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="Write a new run directory instead of updating RUN_DIR.")
@click.option("--force", is_flag=True, help="Replace a non-empty --out directory.")
@click.option("--resolution-m", type=float, default=0.1, show_default=True, help="occupancy: the cell size, m.")
@click.option("--model", type=click.Choice(["log-odds", "thesis"]), default="log-odds", show_default=True,
              help="occupancy: the inverse sensor model (log-odds, or the chapter-7 heuristic).")
@click.option("--range-cap-m", type=float, default=None, help="occupancy: beams are cut at this range, m.")
@click.pass_obj
def map_cmd(ctx: Ctx, run_dir: Path, method, out, force, resolution_m, model, range_cap_m):
    """Make maps from the PoseLog of a run: p_f grid, barcode, obstacles, roadmap, metric map.

    RUN_DIR holds scenario.toml and poses.parquet (from `swarmmap simulate`, or a PoseLog
    converted from real robots). Without --out the run directory is updated in one step.

    \b
    Example:
      swarmmap simulate demo --out runs/sim && swarmmap map runs/sim --method topological,metric,rips
    """
    from dataclasses import replace

    from .io.rundir import read_scenario
    from .pipeline import occupancy_run, remap_run

    if method == "occupancy":
        from .explore.occupancy import OccupancyConfig

        if not (resolution_m > 0):
            raise click.BadParameter(f"{resolution_m!r}: expected a positive cell size", param_hint="--resolution-m")
        if range_cap_m is not None and not (range_cap_m > 0):
            raise click.BadParameter(f"{range_cap_m!r}: expected a positive range", param_hint="--range-cap-m")
        cfg = OccupancyConfig(model=model, resolution_m=resolution_m)
        target = out or run_dir
        summary = _in_run_dir(ctx, target, force or out is None, lambda w, progress: occupancy_run(
            run_dir, w, config=cfg, range_cap_m=range_cap_m, progress=progress), keep=None if out else run_dir)
        o = summary["occupancy"]
        _echo(ctx, f"map: occupancy {o['width']} x {o['height']} cells of {o['resolution_m']:g} m, "
                   f"{o['occupied_cells']} occupied, {o['free_cells']} free; wrote {target}")
        return
    methods = _methods(method)
    if (run_dir / "scenario.toml").is_file():
        scenario = read_scenario(run_dir)
        if methods:
            scenario = replace(scenario, mapping=replace(scenario.mapping, methods=methods))
    else:  # an imported log: the domain is its bounding box, the truth unknown
        from .pipeline import imported_scenario

        scenario = imported_scenario(run_dir, methods=methods)
    target = out or run_dir
    summary = _in_run_dir(ctx, target, force or out is None,
                          lambda w, progress: remap_run(run_dir, scenario, w, progress=progress),
                          keep=None if out else run_dir)
    _echo(ctx, f"map: {_map_line(summary)}; wrote {target}")


@_command(cli)
@click.argument("scenario_file", metavar="SCENARIO|analyze")
@click.option("--out", "out", type=click.Path(path_type=Path), required=True, help="Run directory to write.")
@click.option("--force", is_flag=True, help="Replace a non-empty run directory.")
@click.option("--solver", type=click.Choice(["cg", "gradient-descent"]), default=None,
              help="Override the scenario's solver.")
@click.pass_obj
def field(ctx: Ctx, scenario_file: str, out: Path, force: bool, solver):
    """Reconstruct a scalar field from a sensor network's accessible nodes (thesis chapter 8).

    SCENARIO is a [field] scenario file or a built-in name (field-gaussian-chain,
    field-gaussian-grid, field-salinity-grid). Writes field.npz (positions, accessible nodes,
    true, estimated and baseline fields, the data), summary.json {n_nodes, accessible, rmse,
    relative_error, baseline_relative_error, iterations, gramian_trace, bound_lower,
    bound_upper}, figures/field.png (actual, estimated, error) and report.html.
    `swarmmap field analyze --out DIR` draws the Gramian trace and its bounds against the sensor
    ratio (Fig. 8.5) and the Laplacian energy against N (Fig. 8.6).

    \b
    Example:
      swarmmap field field-gaussian-grid --out runs/field-grid
      swarmmap field analyze --out runs/field-analysis
    """
    from dataclasses import replace

    from .pipeline import field_analysis_run, field_run
    from .scenario import FieldScenario

    if scenario_file == "analyze":
        s = _in_run_dir(ctx, out, force, lambda w, progress: field_analysis_run(w))
        _echo(ctx, f"field analyze: bounds hold: {s['bounds_hold']}, grid energy smaller at every N: "
                   f"{s['grid_energy_smaller']}; wrote {out}")
        return
    sc = _load_kind(scenario_file, FieldScenario, "field")
    if solver:
        sc = replace(sc, field=replace(sc.field, solver=solver))
    s = _in_run_dir(ctx, out, force, lambda w, progress: field_run(sc, w, progress=progress))
    error = ("measured readings, no truth" if s["relative_error"] is None else
             f"relative error {s['relative_error']:.4f} (baseline {s['baseline_relative_error']:.4f})")
    _echo(ctx, f"field: {s['network']} of {s['n_nodes']} nodes, {s['accessible']} accessible: {error}, "
               f"{s['iterations']} {sc.field.solver} iterations; wrote {out}")


@_command(cli)
@click.argument("scenario_file", metavar="SCENARIO")
@click.option("--out", "out", type=click.Path(path_type=Path), required=True, help="Run directory to write.")
@click.option("--force", is_flag=True, help="Replace a non-empty run directory.")
@click.option("--optimizer", type=click.Choice(get_args(PdeOptimizer)), default=None,
              help="Override the scenario's optimiser.")
@click.pass_obj
def pde(ctx: Ctx, scenario_file: str, out: Path, force: bool, optimizer):
    """Map a feature from robots' encounter times by inverting an ADR model (thesis chapter 3).

    SCENARIO is a [pde] scenario file or a built-in name (adr-rectangle, adr-inclined-rectangle,
    adr-triangle, adr-small-triangle, adr-center-square, adr-center-square-8, adr-corner-square,
    adr-l-shape); its domain's obstacle is the feature. Writes K.npz (K and the indicator map), summary.json
    {objective_initial, objective_final, objective_truth, objective_noise, discrepancy, iterations,
    pde_solves, iou, deployments_used, start, objective_by_start, indicator_threshold,
    indicator_source, indicator_objective, indicator_perimeter_m, indicator_iou}, figures (feature,
    K and error; objective; g against the integral of u) and report.html.

    \b
    Example:
      swarmmap pde adr-rectangle --out runs/adr-rectangle
    """
    from dataclasses import replace

    from .pipeline import pde_run
    from .scenario import PdeScenario

    sc = _load_kind(scenario_file, PdeScenario, "pde")
    if optimizer:
        sc = replace(sc, pde=replace(sc.pde, optimizer=optimizer))
    s = _in_run_dir(ctx, out, force, lambda w, progress: pde_run(sc, w, progress=progress))
    source = "K" if s["indicator_source"] == "final" else f"iterate {s['indicator_source']}"
    _echo(ctx, f"pde: {s['feature']}: IoU {s['iou']:.3f} (K >= 0.5), {s['indicator_iou']:.3f} (indicator map: "
               f"{source} >= {s['indicator_threshold']:.2f}), objective {s['objective_initial']:.4g} -> "
               f"{s['objective_final']:.4g} (noise level {s['objective_noise']:.4g}) in {s['iterations']} "
               f"iterations from the {s['start']} start "
               f"({s['pde_solves']} PDE solves, all starts), "
               f"{s['deployments_used']}/{s['deployments']} deployments; wrote {out}")


@_command(cli)
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False))
@click.option("--start", nargs=2, type=float, required=True, help="Start point X Y in metres.")
@click.option("--goal", nargs=2, type=float, required=True, help="Goal point X Y in metres.")
@click.option("--clearance-m", "clearance", type=float, default=None,
              help="Least distance to an estimated obstacle or wall, m (default: twice the final sigma).")
@click.option("--mode", type=click.Choice(["shortest", "safest"]), default="shortest", show_default=True,
              help="Shortest route that keeps the clearance, or the route of largest clearance.")
@click.pass_obj
def plan(ctx: Ctx, run_dir: Path, start, goal, clearance, mode):
    """Plan a route on the roadmap of a mapped run that keeps a clearance from every obstacle.

    The route follows the AGVD roadmap (evidence.npz) and joins start and goal to it by straight
    connectors; no part of it comes closer than the clearance to an estimated obstacle or to the
    outer walls. The default clearance is twice the robots' final localization sigma
    (summary.json). --mode shortest takes the shortest such route, safest the route of largest
    clearance and then the shortest. Writes route.geojson (a LineString in metres; length_m,
    min_clearance_m, clearance_requested_m, mode) and figures/route.png (the clearance corridor).

    \b
    Example:
      swarmmap plan runs/demo --start 0.2 0.2 --goal 1.8 1.8
      swarmmap plan runs/demo --start 0.2 0.2 --goal 1.8 1.8 --clearance-m 0.12 --mode safest
    """
    from . import viz
    from .io import rundir
    from .io.atomic import write_png
    from .maps.plan import RoutePlanner

    saved = rundir.read_maps(run_dir, need_roadmap=True)
    if clearance is None:
        sigma = rundir.read_summary(run_dir).get("simulation", {}).get("final_mean_sigma_m")
        clearance = 2.0 * sigma if sigma is not None else 0.0
        origin = f"twice the final sigma {sigma:.3f} m" if sigma is not None else "no localization sigma in the run"
    else:
        origin = "--clearance-m"
    planner = RoutePlanner.build(saved.clearance_m, saved.agvd_cells, saved.grid)
    with _flags({"start": "--start", "goal": "--goal", "clearance_m": "--clearance-m", "mode": "--mode"}):
        route = planner.plan(start, goal, clearance_m=clearance, mode=mode)
    rundir.write_route(run_dir, route.geojson())
    write_png(run_dir / "figures" / "route.png", viz.route_figure(saved, route, route.corridor(saved.grid)))
    _echo(ctx, f"plan: {route.mode} route {route.length_m:.3f} m, minimum clearance {route.min_clearance_m:.3f} m "
               f"(asked {route.clearance_requested_m:.3f} m: {origin}); wrote {run_dir / rundir.ROUTE}")


@_command(cli)
@click.argument("scenario_file", metavar="SCENARIO")
@click.option("--out", "out", type=click.Path(path_type=Path), required=True, help="Run directory to write.")
@click.option("--force", is_flag=True, help="Replace a non-empty run directory.")
@click.option("--animate", is_flag=True, help="Also write figures/swarm.gif (robots and covariance ellipses).")
@click.option("--seed", type=int, default=None, help="Override the scenario's seed.")
@click.pass_obj
def simulate(ctx: Ctx, scenario_file: str, out: Path, force: bool, animate: bool, seed):
    """Simulate a swarm: correlated random walks, avoidance and each robot's estimator.

    SCENARIO is a scenario .toml file or a built-in scenario name. Writes poses.parquet (the
    PoseLog: robot, t, x, y, cxx, cxy, cyy, true_x, true_y), summary.json (errors, NEES, final
    sigma), figures/trajectories.png, figures/localization_error.png and report.html.

    \b
    Example:
      swarmmap simulate demo --out runs/sim --animate
      swarmmap simulate my_lab.toml --out runs/lab --seed 3
    """
    from dataclasses import replace

    from .scenario import load_scenario

    scenario = load_scenario(scenario_file)
    if seed is not None:
        scenario = replace(scenario, seed=_seed(seed))
    summary = _run(ctx, scenario, out, force, animate=animate)
    _echo(ctx, f"simulate: {_sim_line(summary)}; wrote {out}")


@_command(cli)
@click.argument("scenario_file", metavar="SCENARIO")
@click.option("--out", "out", type=click.Path(path_type=Path), required=True, help="Run directory to write.")
@click.option("--force", is_flag=True, help="Replace a non-empty run directory.")
@click.option("--seed", type=int, default=None, help="Override the scenario's seed.")
@click.option("--strategy", type=click.Choice(["levy", "mi-levy", "frontier"]), default=None,
              help="Override exploration.strategy: Lévy walks, information-driven Lévy walks, nearest frontier.")
@click.option("--animate", is_flag=True, help="Also write figures/explore.gif (the swarm beside robot 0's map).")
@click.pass_obj
def explore(ctx: Ctx, scenario_file: str, out: Path, force: bool, seed, strategy, animate: bool):
    """Explore a domain with a lidar swarm on Lévy walks, sharing maps by consensus (chapter 7).

    SCENARIO is an [exploration] scenario file or a built-in name (explore-demo, explore-plain,
    explore-cave, explore-office). Writes metrics.parquet (coverage, entropy and misclassified
    cells over time), maps.npz (every robot's map), map.yaml +
    map.pgm (robot 0's thresholded map), summary.json {explore, truth}, figures and report.html.

    \b
    Examples:
      swarmmap explore explore-demo --out runs/explore
      swarmmap explore explore-cave --strategy mi-levy --out runs/cave --animate
    """
    from dataclasses import replace

    from .pipeline import explore_run
    from .scenario import ExploreScenario

    sc = _load_kind(scenario_file, ExploreScenario, "exploration")
    if seed is not None:
        sc = replace(sc, seed=_seed(seed))
    if strategy is not None:
        sc = replace(sc, exploration=replace(sc.exploration, strategy=strategy))
    s = _in_run_dir(ctx, out, force, lambda w, progress: explore_run(sc, w, animate=animate, progress=progress))
    e = s["explore"]
    _echo(ctx, f"explore: {e['robots']} robots, {e['duration_s']:g} s: swarm coverage {e['coverage_union_final']:.3f}, "
               f"per robot {e['coverage_final']:.3f}, map b0={e['betti0']} b1={e['betti1']} (truth "
               f"b0={s['truth']['betti0']} b1={s['truth']['betti1']}), {e['misclassified']:.3f} of the observed cells "
               f"misclassified; wrote {out}")


@_command(cli)
@click.argument("args", nargs=-1, required=True, metavar="SWEEP | plot DIR | list | show NAME")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="Sweep folder (rerunning the same sweep into it resumes it).")
@click.option("--workers", type=click.IntRange(min=0), default=2, show_default=True,
              help="Dask worker processes on this machine (0: run the trials in this process).")
@click.option("--scheduler", default=None, help="Address of a running Dask scheduler to use instead.")
@click.option("--keep-runs", is_flag=True, help="Keep every trial's run directory under runs/.")
@click.option("--retry-failed", is_flag=True, help="Run the failed trials again.")
@click.option("--x", "x", default=None, help="plot: the swept key on the x axis (e.g. swarm.robots).")
@click.option("--y", "y", default=None, help="plot: the summary number on the y axis (e.g. metric.mae).")
@click.option("--hue", default=None, help="plot: a swept key drawn as separate lines.")
@click.option("--facet", default=None, help="plot: a swept key drawn as separate panels.")
@click.option("--stat", type=click.Choice(["mean-ci95", "median-iqr"]), default="mean-ci95", show_default=True,
              help="plot: mean with its 95 % confidence interval, or median with the 25/75 % quantiles.")
@click.option("--reduced", is_flag=True, help="Run the sweep's [reduced] form (fewer points and seeds).")
@click.pass_obj
def sweep(ctx: Ctx, args, out, workers: int, scheduler, keep_runs: bool, retry_failed: bool, x, y, hue, facet,
          stat, reduced: bool):
    """Run a parameter sweep: one command over a grid of scenario keys, trial by trial on Dask.

    SWEEP is a TOML file (or a built-in sweep: `swarmmap sweep list`, `swarmmap sweep show NAME`)
    naming command, scenario, seeds, seed and a [grid] (and [zip]) of dotted scenario keys.
    Writes results.parquet (one row per trial: parameters, seed, the flattened summary.json,
    status, wall time, worker), trials/*.json, sweep.toml, summary.json {trials, completed,
    failed, wall_s}, figures/ and report.html. `swarmmap sweep plot DIR --x KEY --y KEY` draws a
    summary number (or curve) against a swept key (or a summary curve) into DIR/figures/.

    \b
    Example:
      swarmmap sweep robots.toml --out sweeps/robots --workers 2
      swarmmap sweep plot sweeps/robots --x swarm.robots --y metric.mae
    """
    if args[0] in ("list", "show"):
        from .sweep import builtin_sweeps, sweep_text

        if args[0] == "list" or len(args) != 2:
            for name, line in builtin_sweeps().items():
                click.echo(f"{name:<20} {line}")
        else:
            click.echo(sweep_text(args[1])[0], nl=False)
        return
    if args[0] == "plot":
        if len(args) != 2 or not x or not y:
            raise click.UsageError("expected: swarmmap sweep plot DIR --x KEY --y KEY [--hue KEY] [--facet KEY] [--stat ...]")
        from . import viz
        from .io.atomic import write_png
        from .sweep import ok_rows, plot_columns

        rows = ok_rows(args[1])
        cols = plot_columns(rows, x=x, y=y, hue=hue, facet=facet)
        path = Path(args[1]) / "figures" / f"{y}_vs_{x}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_png(path, viz.sweep_figure(rows, **cols, stat=stat))
        _echo(ctx, f"sweep plot: {len(rows)} trials; wrote {path}")
        return
    if len(args) != 1 or out is None:
        raise click.UsageError("expected: swarmmap sweep SWEEP --out DIR [--workers N | --scheduler ADDRESS]")
    from .progress import progress_reporter
    from .sweep import check_sweep_dir, load_sweep, run_sweep

    sw = load_sweep(args[0], reduced=reduced)
    check_sweep_dir(sw, out)
    with progress_reporter(quiet=ctx.quiet) as progress:
        s = run_sweep(sw, out, workers=workers, scheduler=scheduler, keep_runs=keep_runs, retry_failed=retry_failed,
                      progress=progress, dashboard=lambda link: _echo(ctx, f"sweep: Dask dashboard {link}"))
    _warn(s)
    _echo(ctx, f"sweep: {s['trials']} trials, {s['completed']} completed, {s['failed']} failed, "
               f"{s['wall_s']:.0f} s; wrote {out}")


@_command(cli)
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
@click.pass_obj
def domains(ctx: Ctx, as_json: bool):
    """List the built-in domains with their size, topology and thesis figure.

    \b
    Example:
      swarmmap domains
      swarmmap domains --json | jq '.[].name'
    """
    from .domains.domain import BUILTINS

    rows = []
    for name, spec in BUILTINS.items():
        d = spec.make()
        rows.append({"name": name, "size_m": list(d.size_m), "obstacles": d.n_obstacles,
                     "betti0": spec.betti0, "betti1": spec.betti1, "figure": spec.figure,
                     "transmitters": len(d.transmitters), "description": d.description})
    if as_json:
        click.echo(json.dumps(rows, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title="built-in domains")
    for col in ("name", "size (m)", "b0", "b1", "thesis"):
        table.add_column(col, no_wrap=True)
    table.add_column("description")
    for r in rows:
        table.add_row(r["name"], f"{r['size_m'][0]:g} x {r['size_m'][1]:g}", str(r["betti0"]), str(r["betti1"]),
                      r["figure"], r["description"])
    Console().print(table)


@cli.group(context_settings=CONTEXT)
def domain():
    """Inspect a domain: a built-in name, a scenario file, a ROS map YAML or an image.

    \b
    Example:
      swarmmap domain show two-obstacles --out two.png
    """


@_command(domain, "show")
@click.argument("source", metavar="NAME|FILE")
@click.option("--out", "out", type=click.Path(path_type=Path, dir_okay=False), required=True,
              help="PNG file to write.")
@click.option("--size-m", nargs=2, type=float, default=None, help="Image domains: width and height in metres.")
@click.option("--resolution-m", type=float, default=None, help="Image domains: pixel size in metres.")
@click.option("--unknown", type=click.Choice(["occupied", "free"]), default="occupied", show_default=True,
              help="ROS maps: how unknown cells count.")
@click.option("--force", is_flag=True, help="Overwrite an existing PNG.")
@click.pass_obj
def domain_show(ctx: Ctx, source, out: Path, size_m, resolution_m, unknown, force):
    """Draw a domain (obstacles, transmitters) to a PNG and print its true topology.

    NAME|FILE is a built-in name, a scenario .toml, a ROS map .yaml, or a PNG/PGM image
    (with --size-m or --resolution-m).

    \b
    Example:
      swarmmap domain show complex-20m --out complex.png
      swarmmap domain show ../shared/data/ros_maps/nav2_depot/depot.yaml --out depot.png
      swarmmap domain show cave.png --size-m 16 16 --out cave-domain.png
    """
    from . import viz
    from .io.atomic import write_png
    from .domains.sources import load_domain

    if out.suffix.lower() != ".png":
        raise RunDirError(f"--out {str(out)!r}: expected a .png file")
    if out.exists() and not force:
        raise RunDirError(f"--out {str(out)!r}: file exists (use --force to overwrite)")
    with _flags({"size_m": "--size-m", "resolution_m": "--resolution-m"}):
        d = load_domain(source, size_m=size_m, resolution_m=resolution_m, unknown=unknown)
    topo = d.topology()
    write_png(out, viz.domain_figure(d, title=f"{d.name}: b0={topo.betti0}, b1={topo.betti1}"))
    xmin, xmax, ymin, ymax = d.bounds_m
    _echo(ctx, f"{d.name}: [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] m, betti0={topo.betti0}, "
               f"betti1={topo.betti1}; wrote {out}")


@cli.group(context_settings=CONTEXT)
def scenario():
    """Show built-in scenarios and validate scenario files.

    \b
    Example:
      swarmmap scenario show demo
      swarmmap scenario check my.toml
    """


@_command(scenario, "show")
@click.argument("name", required=False)
def scenario_show(name):
    """Print built-in scenario NAME as TOML (without NAME: list the built-in scenarios).

    \b
    Example:
      swarmmap scenario show demo > my.toml
    """
    from .scenario import builtin_scenario_text, builtin_scenarios

    if name is None:
        for n, desc in builtin_scenarios().items():
            click.echo(f"{n:<24} {desc}")
        return
    click.echo(builtin_scenario_text(name), nl=False)


@_command(scenario, "check")
@click.argument("file", type=click.Path(path_type=Path))
@click.pass_obj
def scenario_check(ctx: Ctx, file: Path):
    """Validate scenario FILE and print what it resolves to (defaults filled, paths absolute).

    Exit 0 if valid; 2 with one line naming the bad key otherwise.

    \b
    Example:
      swarmmap scenario check examples/my_lab.toml
    """
    from .budget import check_fits, describe
    from .scenario import load_any_scenario, scenario_to_toml
    from .sweep import is_sweep_file, load_sweep, trials

    if is_sweep_file(file):
        sw = load_sweep(file)
        if not ctx.quiet:
            click.echo(f"# {file}: a valid sweep of {len(trials(sw))} `swarmmap {sw.command}` trials")
            click.echo(sw.to_toml(), nl=False)
        return
    s = load_any_scenario(file)
    estimate = check_fits(s)
    if not ctx.quiet:
        click.echo(f"# {file}: valid")
        click.echo(f"# {describe(estimate)}")
        click.echo(scenario_to_toml(s), nl=False)


@_command(scenario, "reference")
def scenario_reference():
    """Print the reference of every scenario key (Markdown; docs/scenarios.md is this output).

    \b
    Example:
      swarmmap scenario reference > docs/scenarios.md
    """
    from .scenario import reference_markdown

    click.echo(reference_markdown(), nl=False)


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the CLI and map errors to exit codes (0 ok, 2 bad input, 1 internal failure)."""
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures go to files; a notebook user of the library keeps its own
    try:
        cli.main(args=argv, prog_name="swarmmap", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except click.exceptions.Abort:  # click's form of Ctrl-C (and of EOF at a prompt)
        click.echo("swarmmap: interrupted", err=True)
        return 130
    except click.UsageError as exc:  # one line, the command's help named
        ctx = exc.ctx
        hint = f" (see `{ctx.command_path} --help`)" if ctx is not None else ""
        click.echo(f"swarmmap: error: {exc.format_message()}{hint}", err=True)
        return 2
    except click.ClickException as exc:
        click.echo(f"swarmmap: error: {exc.format_message()}", err=True)
        return 2
    except SwarmmapError as exc:
        click.echo(f"swarmmap: error: {exc}", err=True)
        return 2
    except KeyboardInterrupt:
        click.echo("swarmmap: interrupted", err=True)
        return 130
    except Exception as exc:  # an internal failure: one line, and the traceback on request
        if os.environ.get("SWARMMAP_DEBUG"):
            raise
        click.echo(f"swarmmap: internal error: {type(exc).__name__}: {exc} "
                   "(set SWARMMAP_DEBUG=1 for the traceback)", err=True)
        return 1
    return 0


def console_main() -> None:
    """The ``swarmmap`` console script."""
    sys.exit(main())


if __name__ == "__main__":
    console_main()
