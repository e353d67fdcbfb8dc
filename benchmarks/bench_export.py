"""`swarmmap export` to MCAP: messages per second and file size for the demo, a 1,000-robot run and a 50-robot exploration, against reading the run's own files.

Each run is made first (``swarmmap demo``; ``simulate`` of 1,000 robots on complex-20m for 60 s;
``explore`` of the built-in explore-office-90x80, 50 robots on a 90 m x 80 m office at 0.1 m
cells, shortened to ``--explore-seconds``), then exported in this process (the library's
``export_run``, best of two). The reference, measured in the same run: reading the files the
export reads (the PoseLog, the scans, the npz grids), and their size on disk.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bench_thesis_scale import SIM  # the 1,000-robot run it times


def _read_inputs(run: Path) -> None:
    """What the export reads, read alone: the reference."""
    from swarmmap.io import runfiles

    if (run / "poses.parquet").is_file():
        runfiles.read_poses(run)
    if (run / "evidence.npz").is_file():
        runfiles.read_maps(run)
    if (run / "maps.npz").is_file():
        runfiles.read_exploration_maps(run)


def measure(run: Path, out: Path) -> dict:
    from swarmmap.io.export import export_run

    inputs = sum(p.stat().st_size for p in run.iterdir() if p.suffix in {".parquet", ".npz", ".pgm", ".graphml"})
    t0 = time.perf_counter()
    _read_inputs(run)
    read_s = time.perf_counter() - t0
    best = float("inf")
    for _ in range(2):
        t0 = time.perf_counter()
        r = export_run(run, out, force=True)
        best = min(best, time.perf_counter() - t0)
    return {"messages": sum(r["messages"].values()), "topics": len(r["messages"]), "bytes": r["bytes"],
            "seconds": best, "read_s": read_s, "input_bytes": inputs}


def main(argv=None) -> dict:
    from swarmmap.cli import main as cli

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--explore-seconds", type=float, default=120.0, help="the exploration's simulated time, s")
    args = ap.parse_args(argv)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "sim.toml").write_text(SIM)
        from swarmmap.scenario.files import builtin_scenario_text

        text = builtin_scenario_text("explore-office-90x80").replace("duration_s = 3600.0", f"duration_s = {args.explore_seconds}")
        (tmp / "explore.toml").write_text(text)
        runs = {"demo": ["demo"], "1,000 robots, 60 s": ["simulate", str(tmp / "sim.toml")],
                f"50-robot exploration, {args.explore_seconds:g} s": ["explore", str(tmp / "explore.toml")]}
        for name, command in runs.items():
            run = tmp / f"run{len(results)}"
            assert cli(["-q", *command, "--out", str(run)]) == 0, name
            results[name] = m = measure(run, tmp / "out.mcap")
            print(f"{name}: {m['messages']} messages on {m['topics']} topics in {m['seconds']:.2f} s, "
                  f"{m['messages'] / m['seconds']:.3g} messages/s, {m['bytes'] / 2**20:.1f} MiB of MCAP (zstd) "
                  f"against the run's input files {m['input_bytes'] / 2**20:.1f} MiB, read alone in {m['read_s']:.2f} s")
    return results


if __name__ == "__main__":
    main()
