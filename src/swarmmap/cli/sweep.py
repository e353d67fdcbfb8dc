"""``swarmmap sweep``: ``run`` (the default), ``plot``, ``list`` and ``show`` of parameter sweeps."""
from __future__ import annotations

from pathlib import Path

import click

from ..sweep.spec import STATS
from .base import cli, command, default_group, echo, warn


@default_group(cli, "sweep", default="run")
def sweep():
    """Parameter sweeps: one command over a grid of scenario keys, trial by trial on Dask.

    `sweep run` (the default) runs one, `sweep plot` draws its results, `sweep list` and
    `sweep show NAME` print the built-in sweeps (the thesis's parameter studies).

    \b
    Example:
      swarmmap sweep robots.toml --out sweeps/robots --workers 2
      swarmmap sweep plot sweeps/robots --x swarm.robots --y metric.mae
      swarmmap sweep show fig6-9-robots > robots.toml
    """


@command(sweep, "run")
@click.argument("sweep_file", metavar="SWEEP")
@click.option("--out", "out", type=click.Path(path_type=Path), required=True,
              help="Sweep folder (rerunning the same sweep into it resumes it).")
@click.option("--workers", type=click.IntRange(min=0), default=2, show_default=True,
              help="Dask worker processes on this machine (0: run the trials in this process).")
@click.option("--scheduler", default=None, help="Address of a running Dask scheduler to use instead.")
@click.option("--keep-runs", is_flag=True, help="Keep every trial's run directory under runs/.")
@click.option("--retry-failed", is_flag=True, help="Run the failed trials again.")
@click.option("--reduced", is_flag=True, help="Run the sweep's [reduced] form (fewer points and seeds).")
@click.pass_obj
def sweep_run(ctx, sweep_file: str, out: Path, workers: int, scheduler, keep_runs: bool, retry_failed: bool,
              reduced: bool):
    """Run a parameter sweep: one command over a grid of scenario keys, trial by trial on Dask.

    SWEEP is a TOML file (or a built-in sweep: `swarmmap sweep list`, `swarmmap sweep show NAME`)
    naming command, scenario, seeds, seed and a [grid] (and [zip]) of dotted scenario keys.
    Writes results.parquet (one row per trial: parameters, seed, the flattened summary.json,
    status, wall time, worker), trials/*.json, sweep.toml, summary.json {trials, completed,
    failed, wall_s}, figures/ and report.html.

    \b
    Example:
      swarmmap sweep run robots.toml --out sweeps/robots --workers 2
    """
    from ..progress import progress_reporter
    from ..sweep import check_sweep_dir, load_sweep, run_sweep

    sw = load_sweep(sweep_file, reduced=reduced)
    check_sweep_dir(sw, out)
    with progress_reporter(quiet=ctx.quiet) as progress:
        s = run_sweep(sw, out, workers=workers, scheduler=scheduler, keep_runs=keep_runs, retry_failed=retry_failed,
                      progress=progress, dashboard=lambda link: echo(ctx, f"sweep: Dask dashboard {link}"))
    warn(s)
    echo(ctx, f"sweep: {s['trials']} trials, {s['completed']} completed, {s['failed']} failed, "
              f"{s['wall_s']:.0f} s; wrote {out}")


@command(sweep, "plot")
@click.argument("sweep_dir", metavar="DIR", type=click.Path(path_type=Path, file_okay=False))
@click.option("--x", "x", required=True, help="The swept key on the x axis (e.g. swarm.robots).")
@click.option("--y", "y", required=True, help="The summary number on the y axis (e.g. metric.mae).")
@click.option("--hue", default=None, help="A swept key drawn as separate lines.")
@click.option("--facet", default=None, help="A swept key drawn as separate panels.")
@click.option("--stat", type=click.Choice(STATS), default=STATS[0], show_default=True,
              help="Mean with its 95 % confidence interval, or median with the 25/75 % quantiles.")
@click.pass_obj
def sweep_plot(ctx, sweep_dir: Path, x, y, hue, facet, stat):
    """Draw a summary number (or curve) against a swept key (or a summary curve) into DIR/figures/.

    \b
    Example:
      swarmmap sweep plot sweeps/robots --x swarm.robots --y metric.mae --hue domain.builtin
    """
    from .. import viz
    from ..io.atomic import write_png
    from ..sweep import ok_rows, plot_columns

    rows = ok_rows(sweep_dir)
    cols = plot_columns(rows, x=x, y=y, hue=hue, facet=facet)
    path = sweep_dir / "figures" / f"{y}_vs_{x}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_png(path, viz.sweep_figure(rows, **cols, stat=stat))
    echo(ctx, f"sweep plot: {len(rows)} trials; wrote {path}")


@command(sweep, "list")
def sweep_list():
    """List the built-in sweeps (the thesis's parameter studies) with their first comment line.

    \b
    Example:
      swarmmap sweep list
    """
    from ..sweep import builtin_sweeps

    for name, line in builtin_sweeps().items():
        click.echo(f"{name:<20} {line}")


@command(sweep, "show")
@click.argument("name")
def sweep_show(name):
    """Print built-in sweep NAME as TOML (a starting point for your own).

    \b
    Example:
      swarmmap sweep show fig6-9-robots > robots.toml
    """
    from ..sweep import sweep_text

    click.echo(sweep_text(name)[0], nl=False)
