"""The ``swarmmap`` command line. Thin: parse, load the scenario, call the library, write the run.

One module per command family (:mod:`~swarmmap.cli.swarm`, :mod:`~swarmmap.cli.chapters`,
:mod:`~swarmmap.cli.sweep`, :mod:`~swarmmap.cli.export`, :mod:`~swarmmap.cli.info`) on the root group and shared options of
:mod:`~swarmmap.cli.base`. Exit codes: 0 success; 2 bad input (one line on stderr, nothing
written); 1 internal failure.
"""
from __future__ import annotations

import os
import sys

import click

from ..errors import SwarmmapError
from . import chapters, export, info, swarm, sweep
from .base import cli

COMMAND_MODULES = (swarm, chapters, sweep, export, info)
"""The modules whose commands the root group holds (importing one registers its commands)."""

__all__ = ["cli", "main", "console_main"]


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
