"""``swarmmap export``: a run directory out to MCAP or a ROS 2 bag folder (:mod:`swarmmap.io.export`)."""
from __future__ import annotations

import time
from pathlib import Path

import click

from .base import cli, command, echo


@command(cli)
@click.argument("run_dir", type=click.Path(path_type=Path, file_okay=False))
@click.option("--to", "to", type=click.Path(path_type=Path), required=True,
              help="The MCAP file to write (or, with --format rosbag2, the bag folder).")
@click.option("--format", "fmt", type=click.Choice(["mcap", "rosbag2"]), default="mcap", show_default=True,
              help="One MCAP file, or a ROS 2 bag folder (metadata.yaml and its MCAP) for `ros2 bag play`.")
@click.option("--force", is_flag=True, help="Replace an existing MCAP file or ROS 2 bag folder.")
@click.pass_obj
def export(ctx, run_dir: Path, to: Path, fmt: str, force: bool):
    """Write a run's poses (with covariances and truth), scans, grids and roadmap as ROS 2 messages,
    to open in Foxglove or replay with `ros2 bag play` (docs/viewing.md).

    \b
    Example:
      swarmmap export runs/demo --to demo.mcap
      swarmmap export runs/intel --to intel-bag --format rosbag2
    """
    from ..io.export import export_run

    t0 = time.perf_counter()
    out = export_run(run_dir, to, fmt=fmt, force=force)
    n = sum(out["messages"].values())
    echo(ctx, f"wrote {to}: {n} messages on {len(out['messages'])} topics, {out['bytes'] / 2**20:.1f} MiB, "
              f"{time.perf_counter() - t0:.1f} s")
