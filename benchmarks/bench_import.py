"""Import speed and memory: Odometry messages per second from synthetic ROS bags, the peak memory
against the bag's length, and scans per second into the occupancy grid on the Intel log.

1. Synthetic ROS 1 and ROS 2 bags of 1e5 and 1e6 ``nav_msgs/Odometry`` messages (10 robots,
   ``swarmmap.io.logs.write_rosbag``) are imported by ``import_rosbag`` (what ``swarmmap import``
   runs: streamed to Parquet in row groups) in a fresh process each; the
   rate (goal at least 1e5 messages/s) beside rosbags' own iteration over the same bag (the
   ceiling: reading without decoding), and each process's peak resident memory, VmHWM (goal: the same at
   both lengths).
2. The Intel CARMEN log (``../shared/data``, skipped where absent): its 910 scans into a 0.1 m
   grid with ``map occupancy``'s default (counting) model, scans per second (``map_scans``).
"""
from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

INTEL = Path(__file__).resolve().parents[2] / "shared" / "data" / "carmen_logs" / "intel-corrected.log.gz"

CHILD = """
import sys, time

def peak_mb():  # VmHWM: this process's own high-water mark (ru_maxrss would count the parent's at fork)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0

from rosbags.highlevel import AnyReader
from swarmmap.io.logs import import_rosbag
path = sys.argv[1]
t0 = time.perf_counter()
imp = import_rosbag(path, sys.argv[2])
rate = imp.info["samples"] / (time.perf_counter() - t0)
peak = peak_mb()  # the import's, before rosbags' own pass
with AnyReader([__import__("pathlib").Path(path)]) as r:
    t0 = time.perf_counter()
    n = sum(1 for _ in r.messages())
    ceiling = n / (time.perf_counter() - t0)
print(imp.info["samples"], rate, ceiling, peak)
"""


def _bag(path: Path, n: int, version: int) -> Path:
    from swarmmap.io.logs import write_rosbag
    from swarmmap.poselog import PoseLog

    rng = np.random.default_rng(1)
    robots = 10
    k = n // robots
    log = PoseLog.from_arrays(robot=np.repeat(np.arange(robots), k), t=np.tile(np.arange(k) * 0.02, robots),
                              x=rng.uniform(-50, 50, n), y=rng.uniform(-50, 50, n), cxx=np.full(n, 0.01),
                              cxy=np.zeros(n), cyy=np.full(n, 0.01))
    return write_rosbag(path, log, version=version)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[100_000, 1_000_000])
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for version in (1, 2):
            for n in args.sizes:
                t0 = time.perf_counter()
                path = _bag(Path(tmp) / (f"b{n}.bag" if version == 1 else f"b{n}"), n, version)
                written = time.perf_counter() - t0
                out = subprocess.run([sys.executable, "-c", CHILD, str(path), str(Path(tmp) / "poses.parquet")],
                                     capture_output=True, text=True, check=True).stdout.split()
                got, rate, ceiling, peak = int(out[0]), float(out[1]), float(out[2]), float(out[3])
                print(f"ROS {version} bag of {got:.0e} Odometry messages (written in {written:.0f} s): "
                      f"{rate:,.0f} messages/s imported (goal >= 1e5; rosbags iterates {ceiling:,.0f}/s without "
                      f"decoding), peak memory {peak:.0f} MB")
                if path.is_dir():
                    shutil.rmtree(path)
                else:
                    path.unlink()
    if INTEL.is_file():
        from swarmmap.io.logs import read_carmen
        from swarmmap.maps.laser import LaserConfig, map_scans

        scans = read_carmen(INTEL, sigma_m=0.05).scans
        map_scans(scans, config=LaserConfig(resolution_m=0.1))  # numba's first call compiles
        t0 = time.perf_counter()
        m = map_scans(scans, config=LaserConfig(resolution_m=0.1))
        dt = time.perf_counter() - t0
        print(f"Intel log: {len(scans)} scans of 180 beams into a {m.grid.shape[1]} x {m.grid.shape[0]} grid of "
              f"0.1 m cells: {len(scans) / dt:,.0f} scans/s ({dt:.2f} s)")
    else:
        print("Intel log: ../shared/data absent, skipped")
    print(f"(this process peaked at {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0:.0f} MB)")


if __name__ == "__main__":
    main()
