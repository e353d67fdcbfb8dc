"""The commands of chapters 3, 7 and 8: ``pde``, ``explore`` and ``field`` (``field run``, the
default, and ``field analyze``)."""
from __future__ import annotations

from pathlib import Path
from typing import get_args

import click

from ..pde.config import PdeOptimizer
from .base import cli, command, default_group, echo, force_option, in_run_dir, load_kind, out_option, seed_option


@command(cli)
@click.argument("scenario_file", metavar="SCENARIO")
@out_option()
@force_option()
@click.option("--optimizer", type=click.Choice(get_args(PdeOptimizer)), default=None,
              help="Override the scenario's optimiser.")
@click.pass_obj
def pde(ctx, scenario_file: str, out: Path, force: bool, optimizer):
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

    from ..pipeline import pde_run

    sc = load_kind(scenario_file, "pde")
    if optimizer:
        sc = replace(sc, pde=replace(sc.pde, optimizer=optimizer))
    s = in_run_dir(ctx, out, force, lambda w, progress: pde_run(sc, w, progress=progress))
    source = "K" if s["indicator_source"] == "final" else f"iterate {s['indicator_source']}"
    echo(ctx, f"pde: {s['feature']}: IoU {s['iou']:.3f} (K >= 0.5), {s['indicator_iou']:.3f} (indicator map: "
              f"{source} >= {s['indicator_threshold']:.2f}), objective {s['objective_initial']:.4g} -> "
              f"{s['objective_final']:.4g} (noise level {s['objective_noise']:.4g}) in {s['iterations']} "
              f"iterations from the {s['start']} start "
              f"({s['pde_solves']} PDE solves, all starts), "
              f"{s['deployments_used']}/{s['deployments']} deployments; wrote {out}")


@default_group(cli, "field", default="run")
def field():
    """Scalar fields from sensor networks (thesis chapter 8): reconstruct one (`field run`, the
    default) or draw the observability analysis (`field analyze`).

    \b
    Example:
      swarmmap field field-gaussian-grid --out runs/field-grid
      swarmmap field analyze --out runs/field-analysis
    """


@command(field, "run")
@click.argument("scenario_file", metavar="SCENARIO")
@out_option()
@force_option()
@click.option("--solver", type=click.Choice(["cg", "gradient-descent"]), default=None,
              help="Override the scenario's solver.")
@click.pass_obj
def field_run(ctx, scenario_file: str, out: Path, force: bool, solver):
    """Reconstruct a scalar field from a sensor network's accessible nodes (thesis chapter 8).

    SCENARIO is a [field] scenario file or a built-in name (field-gaussian-chain,
    field-gaussian-grid, field-salinity-grid). Writes field.npz (positions, accessible nodes,
    true, estimated and baseline fields, the data), summary.json {n_nodes, accessible, rmse,
    relative_error, baseline_relative_error, iterations, gramian_trace, bound_lower,
    bound_upper}, figures/field.png (actual, estimated, error) and report.html.

    \b
    Example:
      swarmmap field field-gaussian-grid --out runs/field-grid
    """
    from dataclasses import replace

    from .. import pipeline

    sc = load_kind(scenario_file, "field")
    if solver:
        sc = replace(sc, field=replace(sc.field, solver=solver))
    s = in_run_dir(ctx, out, force, lambda w, progress: pipeline.field_run(sc, w, progress=progress))
    error = ("measured readings, no truth" if s["relative_error"] is None else
             f"relative error {s['relative_error']:.4f} (baseline {s['baseline_relative_error']:.4f})")
    echo(ctx, f"field: {s['network']} of {s['n_nodes']} nodes, {s['accessible']} accessible: {error}, "
              f"{s['iterations']} {sc.field.solver} iterations; wrote {out}")


@command(field, "analyze")
@out_option()
@force_option()
@click.pass_obj
def field_analyze(ctx, out: Path, force: bool):
    """Draw the Gramian trace and its bounds against the sensor ratio (Fig. 8.5) and the
    Laplacian energy against N (Fig. 8.6); summary.json {bounds_hold, grid_energy_smaller, ...}.

    \b
    Example:
      swarmmap field analyze --out runs/field-analysis
    """
    from ..pipeline import field_analysis_run

    s = in_run_dir(ctx, out, force, lambda w, progress: field_analysis_run(w))
    echo(ctx, f"field analyze: bounds hold: {s['bounds_hold']}, grid energy smaller at every N: "
              f"{s['grid_energy_smaller']}; wrote {out}")


@command(cli)
@click.argument("scenario_file", metavar="SCENARIO")
@out_option()
@force_option()
@seed_option
@click.option("--strategy", type=click.Choice(["levy", "mi-levy", "frontier", "frontier-nearest", "frontier-coordinated",
                                               "frontier-cost"]), default=None,
              help="Override exploration.strategy: Lévy walks, information-driven Lévy walks, the nearest frontier "
                   "(frontier is its earlier name), Burgard's coordinated frontiers, explore_lite's frontier cost.")
@click.option("--animate", is_flag=True, help="Also write figures/explore.gif (the swarm beside robot 0's map).")
@click.pass_obj
def explore(ctx, scenario_file: str, out: Path, force: bool, seed, strategy, animate: bool):
    """Explore a domain with a lidar swarm on Lévy walks, sharing maps by consensus (chapter 7).

    SCENARIO is an [exploration] scenario file or a built-in name (explore-demo, explore-plain,
    explore-cave, explore-office). Writes metrics.parquet (coverage, entropy and misclassified
    cells over time), maps.npz (every robot's map), map.yaml + map.pgm (robot 0's thresholded
    map), scans.parquet (every robot's last scan at the report's frames, 30 at most), summary.json
    {explore, truth}, figures and report.html.

    \b
    Examples:
      swarmmap explore explore-demo --out runs/explore
      swarmmap explore explore-cave --strategy mi-levy --out runs/cave --animate
    """
    from dataclasses import replace

    from ..pipeline import explore_run

    sc = load_kind(scenario_file, "explore")
    if seed is not None:
        sc = replace(sc, seed=seed)
    if strategy is not None:
        sc = replace(sc, exploration=replace(sc.exploration, strategy=strategy))
    s = in_run_dir(ctx, out, force, lambda w, progress: explore_run(sc, w, animate=animate, progress=progress))
    e = s["explore"]
    echo(ctx, f"explore: {e['robots']} robots, {e['duration_s']:g} s: swarm coverage {e['coverage_union_final']:.3f}, "
              f"per robot {e['coverage_final']:.3f}, map b0={e['betti0']} b1={e['betti1']} (truth "
              f"b0={s['truth']['betti0']} b1={s['truth']['betti1']}), {e['misclassified']:.3f} of the observed cells "
              f"misclassified; wrote {out}")
