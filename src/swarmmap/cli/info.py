"""Commands that look, not run: ``domains``, ``domain show`` and ``scenario show | check | reference``."""
from __future__ import annotations

import json
from pathlib import Path

import click

from ..errors import RunDirError, renamed_parameters
from .base import CONTEXT, cli, command, echo


@command(cli)
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
@click.pass_obj
def domains(ctx, as_json: bool):
    """List the built-in domains with their size, topology and thesis figure.

    \b
    Example:
      swarmmap domains
      swarmmap domains --json | jq '.[].name'
    """
    from ..domains import BUILTINS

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


@command(domain, "show")
@click.argument("source", metavar="NAME|FILE")
@click.option("--out", "out", type=click.Path(path_type=Path, dir_okay=False), required=True,
              help="PNG file to write.")
@click.option("--size-m", nargs=2, type=float, default=None, help="Image domains: width and height in metres.")
@click.option("--resolution-m", type=float, default=None, help="Image domains: pixel size in metres.")
@click.option("--unknown", type=click.Choice(["occupied", "free"]), default="occupied", show_default=True,
              help="ROS maps: how unknown cells count.")
@click.option("--force", is_flag=True, help="Overwrite an existing PNG.")
@click.pass_obj
def domain_show(ctx, source, out: Path, size_m, resolution_m, unknown, force):
    """Draw a domain (obstacles, transmitters) to a PNG and print its true topology.

    NAME|FILE is a built-in name, a scenario .toml, a ROS map .yaml, or a PNG/PGM image
    (with --size-m or --resolution-m).

    \b
    Example:
      swarmmap domain show complex-20m --out complex.png
      swarmmap domain show ../shared/data/ros_maps/nav2_depot/depot.yaml --out depot.png
      swarmmap domain show cave.png --size-m 16 16 --out cave-domain.png
    """
    from .. import viz
    from ..io.atomic import write_png
    from ..domains.sources import load_domain

    if out.suffix.lower() != ".png":
        raise RunDirError(f"--out {str(out)!r}: expected a .png file")
    if out.exists() and not force:
        raise RunDirError(f"--out {str(out)!r}: file exists (use --force to overwrite)")
    with renamed_parameters({"size_m": "--size-m", "resolution_m": "--resolution-m"}):
        d = load_domain(source, size_m=size_m, resolution_m=resolution_m, unknown=unknown)
    topo = d.topology()
    write_png(out, viz.domain_figure(d, title=f"{d.name}: b0={topo.betti0}, b1={topo.betti1}"))
    xmin, xmax, ymin, ymax = d.bounds_m
    echo(ctx, f"{d.name}: [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] m, betti0={topo.betti0}, "
              f"betti1={topo.betti1}; wrote {out}")


@cli.group(context_settings=CONTEXT)
def scenario():
    """Show built-in scenarios and validate scenario files.

    \b
    Example:
      swarmmap scenario show demo
      swarmmap scenario check my.toml
    """


@command(scenario, "show")
@click.argument("name", required=False)
def scenario_show(name):
    """Print built-in scenario NAME as TOML (without NAME: list the built-in scenarios).

    \b
    Example:
      swarmmap scenario show demo > my.toml
    """
    from ..scenario import builtin_scenario_text, builtin_scenarios

    if name is None:
        for n, desc in builtin_scenarios().items():
            click.echo(f"{n:<24} {desc}")
        return
    click.echo(builtin_scenario_text(name), nl=False)


@command(scenario, "check")
@click.argument("file", type=click.Path(path_type=Path))
@click.pass_obj
def scenario_check(ctx, file: Path):
    """Validate scenario FILE and print what it resolves to (defaults filled, paths absolute).

    Exit 0 if valid; 2 with one line naming the bad key otherwise.

    \b
    Example:
      swarmmap scenario check examples/my_lab.toml
    """
    from ..budget import check_fits, describe
    from ..scenario import load_any_scenario, scenario_to_toml
    from ..sweep import is_sweep_file, load_sweep, trials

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


@command(scenario, "reference")
def scenario_reference():
    """Print the reference of every scenario key (Markdown; docs/scenarios.md is this output).

    \b
    Example:
      swarmmap scenario reference > docs/scenarios.md
    """
    from ..scenario import reference_markdown

    click.echo(reference_markdown(), nl=False)
