"""Where the Freiburg exploration's time goes: 50 robots, mi-levy, lidar and consensus on Stage's
Freiburg bitmap (a generated 90 m x 80 m office without ../shared/data) at 0.1 m cells, under
cProfile for ``--seconds`` simulated seconds. Prints the real-time factor of an unprofiled run of
the same length, then the numba kernels' own time beside the rest (Python per robot and per tile,
set-up): the kernels alone bound the real-time factor from above."""
from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))

KERNELS = ("_tiles_stats", "_scan_windows", "_apply_windows", "_scores", "cast_rays", "_own_cells", "read_window",
           "_average", "_free_paths")


def main(argv=None) -> dict:
    from reproduce_ch7 import environment

    from swarmmap.explore import ExplorationConfig, explore
    from swarmmap.explore.occupancy import OccupancyConfig

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=300.0, help="simulated seconds")
    args = ap.parse_args(argv)
    d, source = environment("freiburg")
    cfg = OccupancyConfig(resolution_m=0.1)
    ex = ExplorationConfig(robots=50, duration_s=args.seconds, strategy="mi-levy")
    explore(d, exploration=ExplorationConfig(robots=2, duration_s=1.0, strategy="mi-levy"), occupancy=cfg, rng=0)
    t0 = time.perf_counter()
    explore(d, exploration=ex, occupancy=cfg, rng=1)
    wall = time.perf_counter() - t0
    prof = cProfile.Profile()
    prof.enable()
    explore(d, exploration=ex, occupancy=cfg, rng=1)
    prof.disable()
    stats = pstats.Stats(prof).stats
    total = sum(v[2] for v in stats.values())  # own time of every function
    own = {name: sum(v[2] for (f, line, fn), v in stats.items() if fn == name) for name in KERNELS}
    kernels = sum(own.values())
    print(f"{source} plan, 50 robots, mi-levy, {args.seconds:g} s: {args.seconds / wall:.1f}x real time unprofiled "
          f"({wall:.1f} s)")
    print("under cProfile, own time: " + ", ".join(f"{k} {v:.2f} s" for k, v in own.items())
          + f"; the kernels {kernels:.1f} s of {total:.1f} s ({100 * kernels / total:.0f} %), so on one core they "
          f"alone allow at most {args.seconds / kernels:.0f}x real time "
          f"({args.seconds:g} s / {kernels:.1f} s)")
    return {"realtime": args.seconds / wall, "kernels_s": kernels, "total_s": total, "own": own}


if __name__ == "__main__":
    main()
