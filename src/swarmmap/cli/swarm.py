"""The chapter 4-6 commands: ``demo``, ``simulate``, ``run``, ``import``, ``map`` (evidence maps
of a PoseLog, or ``map occupancy`` of laser scans) and ``plan``."""
from __future__ import annotations

from pathlib import Path

import click

from ..errors import renamed_parameters
from ..maps.stage import MAP_METHODS
from .base import cli, command, default_group, echo, force_option, in_run_dir, out_option, seed_option


def run_swarm(ctx, scenario, out: Path, force: bool, **stages) -> dict:
    """:func:`~swarmmap.pipeline.run_scenario` into a staged run directory."""
    from ..pipeline import run_scenario

    return in_run_dir(ctx, out, force, lambda w, progress: run_scenario(scenario, w, progress=progress, **stages))


@command(cli)
@click.option("--out", "out", type=click.Path(path_type=Path), default=Path("runs/demo"), show_default=True,
              help="Run directory to write.")
@force_option()
@click.pass_obj
def demo(ctx, out: Path, force: bool):
    """Run the main job on the embedded default scenario (two obstacles, 50 robots, 160 s).

    Simulates the swarm with odometry (thesis section 5.7) and writes scenario.toml,
    poses.parquet, summary.json, figures/*.png and report.html into OUT.

    \b
    Example:
      swarmmap demo --out runs/demo --force
    """
    from ..scenario import load_scenario

    scenario = load_scenario("demo")
    summary = run_swarm(ctx, scenario, out, force, map_=True)
    echo(ctx, f"demo: {summary['domain']['name']}: {sim_line(summary)}")
    echo(ctx, f"demo: {map_line(summary)}; report: {out / 'report.html'}")


def sim_line(summary: dict) -> str:
    """The one-line report of a simulation."""
    s = summary["simulation"]
    return (f"{s['robots']} robots, {s['duration_s']:g} s, {s['samples']} samples, mean error "
            f"{s['mean_error_m']:.3f} m, mean NEES {s['mean_nees']:.2f}, final sigma {s['final_mean_sigma_m']:.3f} m")


def map_line(summary: dict) -> str:
    """The one-line report of the evidence maps."""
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


def map_methods(value: str | None):
    """The ``--method`` list, checked against the evidence methods."""
    if value is None:
        return None
    items = tuple(v.strip() for v in value.split(",") if v.strip())
    if "occupancy" in items:
        raise click.BadParameter(f"{value!r}: an occupancy grid of laser scans is `swarmmap map occupancy RUN_DIR`",
                                 param_hint="--method")
    bad = [v for v in items if v not in MAP_METHODS]
    if bad or not items:
        raise click.BadParameter(f"{value!r}: expected a comma-separated list of {', '.join(MAP_METHODS)}",
                                 param_hint="--method")
    return items


@command(cli)
@click.argument("scenario_file", metavar="SCENARIO")
@out_option()
@force_option()
@click.option("--method", "method", default=None, help="Maps to make: topological,metric,rips (default: the scenario's).")
@click.option("--animate", is_flag=True, help="Also write figures/swarm.gif.")
@seed_option
@click.pass_obj
def run(ctx, scenario_file: str, out: Path, force: bool, method, animate: bool, seed):
    """Simulate a scenario, then map it: the whole chapter 4-6 pipeline into one run directory.

    Writes everything `simulate` and `map` write: poses.parquet, evidence.npz, roadmap.graphml,
    map.yaml + map.pgm (ROS map_server), summary.json, figures/*.png and report.html.

    \b
    Example:
      swarmmap run demo --out runs/demo-full --method topological,metric,rips
    """
    from dataclasses import replace

    from ..scenario import load_scenario

    scenario = load_scenario(scenario_file)
    if seed is not None:
        scenario = replace(scenario, seed=seed)
    methods = map_methods(method)
    if methods:
        scenario = replace(scenario, mapping=replace(scenario.mapping, methods=methods))
    summary = run_swarm(ctx, scenario, out, force, map_=True, animate=animate)
    echo(ctx, f"run: {sim_line(summary)}")
    echo(ctx, f"run: {map_line(summary)}; wrote {out}")


@command(cli)
@click.argument("scenario_file", metavar="SCENARIO")
@out_option()
@force_option()
@click.option("--animate", is_flag=True, help="Also write figures/swarm.gif (robots and covariance ellipses).")
@seed_option
@click.pass_obj
def simulate(ctx, scenario_file: str, out: Path, force: bool, animate: bool, seed):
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

    from ..scenario import load_scenario

    scenario = load_scenario(scenario_file)
    if seed is not None:
        scenario = replace(scenario, seed=seed)
    summary = run_swarm(ctx, scenario, out, force, animate=animate)
    echo(ctx, f"simulate: {sim_line(summary)}; wrote {out}")


@command(cli, "import")
@click.argument("log", type=click.Path(path_type=Path))
@out_option()
@force_option()
@click.option("--format", "fmt", type=click.Choice(["auto", "rosbag", "carmen", "csv"]), default="auto",
              show_default=True, help="The log's format (auto: from its name).")
@click.option("--topic", "topics", multiple=True, help="rosbag: a pose or LaserScan topic (repeatable; default all).")
@click.option("--columns", default=None, help="csv: our field=their header, comma-separated (robot,t,x,y,cxx,cxy,cyy).")
@click.option("--sigma-m", type=float, default=None,
              help="Position std (m): an isotropic covariance in place of the log's (the evidence maps need "
                   "one, map occupancy does not).")
@click.pass_obj
def import_cmd(ctx, log: Path, out: Path, force: bool, fmt: str, topics, columns, sigma_m):
    """Import a real robot log (ROS 1/2 bag, CARMEN log, CSV) into a run directory.

    Writes poses.parquet (the PoseLog, times from 0), scans.parquet (laser scans, where the log
    has them), summary.json {import}, figures/trajectories.png and report.html. Then
    `swarmmap map occupancy OUT` maps the scans. A log without a covariance (CARMEN, a CSV of
    positions) imports without one; the evidence maps (`swarmmap map OUT`) need --sigma-m.

    \b
    Example:
      swarmmap import intel-corrected.log.gz --out runs/intel
      swarmmap import test1.bag --topic /husky_velocity_controller/odom --out runs/husky
    """
    from ..pipeline import import_run

    mapping = None
    if columns:
        pairs = [c.split("=", 1) for c in columns.split(",") if c.strip()]
        if any(len(p) != 2 for p in pairs):
            raise click.BadParameter(f"{columns!r}: expected field=header pairs, e.g. t=time,x=px", param_hint="--columns")
        mapping = {k.strip(): v.strip() for k, v in pairs}
    summary = in_run_dir(ctx, out, force, lambda w, progress: import_run(
        log, w, format=fmt, topics=list(topics) or None, columns=mapping, sigma_m=sigma_m))
    i = summary["import"]
    echo(ctx, f"import: {i['format']}, {i['robots']} robot(s), {i['samples']} poses, {i['scans']} scans over "
              f"{i['duration_s']:.2f} s, path {i['path_length_m']:.1f} m; wrote {out}")


@default_group(cli, "map", default="evidence")
def map_group():
    """Make maps from a run: the evidence maps of its PoseLog (the default), or an occupancy grid
    of its laser scans (`map occupancy`).

    \b
    Example:
      swarmmap map runs/sim --method topological,metric,rips
      swarmmap map occupancy runs/intel --resolution-m 0.05
    """


@command(map_group, "evidence")
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False))
@click.option("--method", "method", default=None, help="Maps to make: topological,metric,rips (default: the scenario's).")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="Write a new run directory instead of updating RUN_DIR.")
@force_option("Replace a non-empty --out directory.")
@click.pass_obj
def map_evidence(ctx, run_dir: Path, method, out, force):
    """Make maps from the PoseLog of a run: p_f grid, barcode, obstacles, roadmap, metric map.

    RUN_DIR holds scenario.toml and poses.parquet (from `swarmmap simulate`, or a PoseLog
    converted from real robots). Without --out the run directory is updated in one step.

    \b
    Example:
      swarmmap simulate demo --out runs/sim && swarmmap map runs/sim --method topological,metric,rips
    """
    from dataclasses import replace

    from ..io.runfiles import read_scenario
    from ..pipeline import remap_run

    methods = map_methods(method)
    if (run_dir / "scenario.toml").is_file():
        scenario = read_scenario(run_dir)
        if methods:
            scenario = replace(scenario, mapping=replace(scenario.mapping, methods=methods))
    else:  # an imported log: the domain is its bounding box, the truth unknown
        from ..pipeline import imported_scenario

        scenario = imported_scenario(run_dir, methods=methods)
    target = out or run_dir
    summary = in_run_dir(ctx, target, force or out is None,
                         lambda w, progress: remap_run(run_dir, scenario, w, progress=progress),
                         keep=None if out else run_dir)
    echo(ctx, f"map: {map_line(summary)}; wrote {target}")


@command(map_group, "occupancy")
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False))
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="Write a new run directory instead of updating RUN_DIR.")
@force_option("Replace a non-empty --out directory.")
@click.option("--resolution-m", type=float, default=0.1, show_default=True, help="The cell size, m.")
@click.option("--model", type=click.Choice(["counting", "log-odds", "thesis"]), default="counting", show_default=True,
              help="hits / (hits + passes) per cell, chapter 7's log-odds, or its Algorithm 4.")
@click.option("--range-cap-m", type=float, default=None,
              help="Hits beyond this range are cut there and count as no-returns, m [default: the usable range].")
@click.option("--max-usable-range-m", type=float, default=None,
              help="No-returns clear free space up to this range, m [default: the 99th percentile of the log's "
                   "hit ranges].")
@click.option("--no-returns", type=click.Choice(["bounded", "usable", "ignore"]), default="bounded",
              show_default=True, help="A no-return clears up to the usable range but no farther than the nearest "
              "hits beside it in its scan, up to the usable range, or not at all.")
@click.pass_obj
def map_occupancy(ctx, run_dir: Path, out, force, resolution_m, model, range_cap_m, max_usable_range_m, no_returns):
    """Make an occupancy grid from the laser scans of an imported run (scans.parquet).

    Writes map.yaml + map.pgm (ROS map_server: free 254, occupied 0, unknown 205), summary.json
    {occupancy}, figures/occupancy.png and report.html; without --out RUN_DIR is updated in one
    step. A beam at the scanner's maximum is a no-return: no obstacle, and free space only up to
    --max-usable-range-m, and by default no farther than the hits beside it (a window or doorway
    clears up to its frame). Cells no beam reached stay unknown.

    \b
    Example:
      swarmmap import intel-corrected.log.gz --out runs/intel
      swarmmap map occupancy runs/intel --resolution-m 0.05
    """
    from ..maps.laser import LaserConfig
    from ..pipeline import occupancy_run

    for name, v in (("--resolution-m", resolution_m), ("--range-cap-m", range_cap_m),
                    ("--max-usable-range-m", max_usable_range_m)):
        if v is not None and not (v > 0):
            raise click.BadParameter(f"{v!r}: expected a positive number of metres", param_hint=name)
    cfg = LaserConfig(model=model, resolution_m=resolution_m, range_cap_m=range_cap_m,
                      max_usable_range_m=max_usable_range_m, no_returns=no_returns)
    target = out or run_dir
    summary = in_run_dir(ctx, target, force or out is None, lambda w, progress: occupancy_run(
        run_dir, w, config=cfg, progress=progress), keep=None if out else run_dir)
    o = summary["occupancy"]
    echo(ctx, f"map: occupancy {o['width']} x {o['height']} cells of {o['resolution_m']:g} m, "
              f"{o['occupied_cells']} occupied, {o['free_cells']} free, {o['unknown_cells']} unknown; wrote {target}")


@command(cli)
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False))
@click.option("--start", nargs=2, type=float, required=True, help="Start point X Y in metres.")
@click.option("--goal", nargs=2, type=float, required=True, help="Goal point X Y in metres.")
@click.option("--clearance-m", "clearance", type=float, default=None,
              help="Least distance to an estimated obstacle or wall, m (default: twice the final sigma).")
@click.option("--mode", type=click.Choice(["shortest", "safest"]), default="shortest", show_default=True,
              help="Shortest route that keeps the clearance, or the route of largest clearance.")
@click.pass_obj
def plan(ctx, run_dir: Path, start, goal, clearance, mode):
    """Plan a route on the roadmap of a mapped run that keeps a clearance from every obstacle.

    The route follows the AGVD roadmap (evidence.npz) and joins start and goal to it by straight
    connectors; no part of it comes closer than the clearance to an estimated obstacle or to the
    outer walls. The default clearance is twice the robots' final localization sigma
    (summary.json). --mode shortest takes the shortest such route, safest the route of largest
    clearance and then the shortest. Writes route.geojson (a LineString in metres; length_m,
    min_clearance_m, clearance_requested_m, mode) and figures/route.png (the clearance corridor)
    into RUN_DIR, and adds the route to its summary.json {route} and report.html, in one step.

    \b
    Example:
      swarmmap plan runs/demo --start 0.2 0.2 --goal 1.8 1.8
      swarmmap plan runs/demo --start 0.2 0.2 --goal 1.8 1.8 --clearance-m 0.12 --mode safest
    """
    from ..io.rundir import ROUTE
    from ..pipeline import plan_run

    with renamed_parameters({"start": "--start", "goal": "--goal", "clearance_m": "--clearance-m", "mode": "--mode"}):
        s = in_run_dir(ctx, run_dir, True, lambda w, progress: plan_run(run_dir, w, start=start, goal=goal,
                                                                         clearance_m=clearance, mode=mode),
                       keep=run_dir)
    r = s["route"]
    source = "--clearance-m" if r["clearance_source"] == "given" else r["clearance_source"]
    echo(ctx, f"plan: {r['mode']} route {r['length_m']:.3f} m, minimum clearance {r['min_clearance_m']:.3f} m "
              f"(asked {r['clearance_requested_m']:.3f} m: {source}); wrote {run_dir / ROUTE}")
