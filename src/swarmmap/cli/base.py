"""What every command shares: the root group, the context, the option decorators, running a stage
into a staged run directory, and the one-line reports."""
from __future__ import annotations

from pathlib import Path

import click

from ..errors import ParameterError, RunDirError, SwarmmapError

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


class Ctx:
    """The root group's options, passed to every command (``click.pass_obj``)."""

    def __init__(self, quiet: bool):
        self.quiet = quiet


def echo(ctx: Ctx, msg: str) -> None:
    """Print ``msg`` unless ``--quiet``."""
    if not ctx.quiet:
        click.echo(msg)


def warn(summary: dict) -> None:
    """The run's warnings, on stderr even with --quiet."""
    for w in summary.get("warnings", []):
        click.echo(f"swarmmap: warning: {w}", err=True)


def _set_quiet(click_ctx, _param, value):
    if value:
        click_ctx.find_object(Ctx).quiet = True


def quiet_option(f):
    """``-q/--quiet`` on a subcommand: the same as before the subcommand's name."""
    return click.option("-q", "--quiet", is_flag=True, expose_value=False, callback=_set_quiet,
                        help="Print nothing but errors; no progress bars.")(f)


def command(group, *args, **kwargs):
    """``group.command`` with the shared context settings and ``-q/--quiet``."""
    def wrap(f):
        return group.command(*args, context_settings=CONTEXT, **kwargs)(quiet_option(f))
    return wrap


def out_option(help: str = "Run directory to write."):
    """``--out DIR`` (required)."""
    return click.option("--out", "out", type=click.Path(path_type=Path), required=True, help=help)


def force_option(help: str = "Replace a non-empty run directory."):
    """``--force``."""
    return click.option("--force", is_flag=True, help=help)


def seed_option(f):
    """``--seed N``: the scenario's seed replaced (refused below 0)."""
    def check(_ctx, _param, value):
        if value is not None and value < 0:
            raise click.BadParameter(f"{value}: expected a seed >= 0")
        return value
    return click.option("--seed", type=int, default=None, callback=check, help="Override the scenario's seed.")(f)


class DefaultGroup(click.Group):
    """A group with a default subcommand: ``swarmmap field SCENARIO`` is ``swarmmap field run
    SCENARIO``, while ``swarmmap field analyze`` names its own. Each subcommand keeps its own
    arguments, options and help (written by hand: click has no default subcommand)."""

    def __init__(self, *args, default: str, **kwargs):
        super().__init__(*args, **kwargs)
        self.default = default

    def parse_args(self, ctx, args):
        if args and args[0] not in self.commands and args[0] not in ctx.help_option_names:
            args = [self.default, *args]
        return super().parse_args(ctx, args)


def default_group(parent, name: str, *, default: str):
    """A :class:`DefaultGroup` ``name`` under ``parent`` whose subcommand ``default`` is implied."""
    return parent.group(name, cls=DefaultGroup, default=default, context_settings=CONTEXT)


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


def check_out(out: Path, force: bool, keep: Path | None = None) -> None:
    """Refuse an ``--out`` that may not be written, before anything is computed."""
    from ..io.rundir import check_out_dir

    try:
        check_out_dir(out, force=force, keep=keep)
    except ParameterError as exc:
        raise RunDirError(exc.message("--out").replace("use force", "use --force")) from None


def in_run_dir(ctx: Ctx, out: Path, force: bool, stage, *, keep: Path | None = None) -> dict:
    """Run ``stage(writer, progress=...)`` into a staged run directory; return its summary."""
    from ..io.rundir import run_directory
    from ..progress import progress_reporter

    check_out(out, force, keep)
    with progress_reporter(quiet=ctx.quiet) as progress, run_directory(out, force=force, keep=keep) as writer:
        summary = stage(writer, progress=progress)
    warn(summary)
    return summary


def load_kind(scenario_file: str, command_name: str):
    """Load a scenario and refuse it unless it is the kind ``swarmmap COMMAND`` runs."""
    from ..scenario import kind_by_command, load_any_scenario

    kind = kind_by_command(command_name)
    sc = load_any_scenario(scenario_file)
    if not isinstance(sc, kind.cls):
        raise SwarmmapError(f"scenario {scenario_file!r} has no [{kind.table}] table")
    return sc
