"""Peak memory of simulate + map against the run's duration (issue 21, item 3; part of `make bench`).

10,000 robots start uniformly on an empty 31.6 m square and are mapped (the metric map). Each
case runs in a fresh process, whose peak resident memory is its own VmHWM (``ru_maxrss`` of a
``subprocess`` child counts the parent's pages at the fork):

* ``streamed``: ``swarmmap run`` as users run it: the PoseLog goes to ``poses.parquet`` row group
  by row group as it is recorded, and the evidence grid reads it back chunk by chunk;
* ``in memory`` (the reference, what ``swarmmap run`` did before): the whole PoseLog held by the
  simulator, written, drawn and mapped at once.

Localization is ``exact`` (a fixed 0.03 m sigma) on 0.05 m cells, so that the mapping's cost grows
with the samples alone and the 600 s cases take about a minute each; ``--default-cells`` adds the
streamed run on the default 0.02 m cells, where the grid (2.5 million cells, whose persistence
alone needs about 420 MB) rather than the samples sets the peak. Goal: under 400 MB at 60 s and
at 600 s.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENARIO = """
[domain]
size_m = [31.6, 31.6]
[swarm]
robots = 10000
duration_s = {duration}
start = "uniform"
[localization]
model = "{model}"
exact_std_m = 0.03
[mapping]
methods = ["metric"]
resolution_m = {cell}
"""

CHILD = """
import sys
from pathlib import Path

def peak_mb():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0

toml, out, mode = sys.argv[1:4]
if mode == "streamed":
    from swarmmap.cli import main
    assert main(["-q", "run", toml, "--out", out]) == 0
else:  # the whole PoseLog in memory, as run_scenario held it before the log was streamed
    import numpy as np
    from swarmmap import viz
    from swarmmap.grid import GridGeometry
    from swarmmap.domains.sources import build_domain
    from swarmmap.maps.stage import make_maps
    from swarmmap.poselog import write_parquet
    from swarmmap.scenario import load_scenario
    from swarmmap.sim import simulate
    sc = load_scenario(toml)
    dom = build_domain(sc.domain)
    sim = simulate(dom, sc.swarm, sc.localization, rng=np.random.default_rng(1))
    Path(out).mkdir()
    write_parquet(Path(out) / "poses.parquet", sim.log)
    for name, fig in viz.simulation_figures(sim.log, dom).items():
        fig.savefig(Path(out) / name)
    grid = GridGeometry.covering(dom.origin_m, dom.size_m, sc.mapping.resolution_m)
    maps = make_maps(sim.log, grid, sc.mapping, localization_model=sc.localization.model, truth=dom.rasterize(grid))
    for name, fig in viz.map_figures(maps).items():
        fig.savefig(Path(out) / name)
print(peak_mb())
"""


def peak(duration_s: float, mode: str, tmp: Path, *, model: str = "exact", cell_m: float = 0.05) -> tuple[float, float]:
    """(VmHWM in MB, wall-clock s) of one case in a fresh process."""
    toml = tmp / f"{mode}-{duration_s:g}-{cell_m:g}.toml"
    toml.write_text(SCENARIO.format(duration=float(duration_s), model=model, cell=cell_m))
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", CHILD, str(toml), str(tmp / toml.stem), mode],
                         capture_output=True, text=True, check=True).stdout.split()
    return float(out[-1]), time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="*", default=[60.0, 600.0])
    ap.add_argument("--default-cells", action="store_true", help="also the streamed run on 0.02 m cells (Type II)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for d in args.durations:
            streamed, ts = peak(d, "streamed", Path(tmp))
            held, th = peak(d, "in-memory", Path(tmp))
            samples = 10_000 * (int(round(d / 0.4)) + 1)
            print(f"simulate + map, 10,000 robots for {d:g} s ({samples:.3g} samples, 0.05 m cells): peak {streamed:.0f} MB "
                  f"streamed ({ts:.0f} s) against {held:.0f} MB with the PoseLog in memory ({th:.0f} s); goal < 400 MB")
        if args.default_cells:
            streamed, ts = peak(60.0, "streamed", Path(tmp), model="odometry", cell_m=0.02)
            print(f"simulate + map, 10,000 robots for 60 s, Type II odometry on the default 0.02 m cells (1580 x 1580): "
                  f"peak {streamed:.0f} MB streamed ({ts:.0f} s)")


if __name__ == "__main__":
    main()
