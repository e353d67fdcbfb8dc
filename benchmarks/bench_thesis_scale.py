"""The thesis's largest chapter 4-6 cases as a user runs them, each beside its reference in the same run.

1. Fig. 6.8 (complex-20m, 200 robots for 1200 s, RSSI, 0.02 m cells, seed 1): ``swarmmap run`` end to
   end with the default fast evidence path (goal at most 30 s), beside the same command with
   ``[mapping] evidence = "exact"``; the counts and metric errors of both.
2. ``swarmmap --threads 1 simulate`` of 1,000 robots on complex-20m for 60 s: the command's wall
   time beside what its 300 steps cost at the kernel's rate (the same step loop in this process on
   one thread), the fixed cost between them split into start-up, the simulation's set-up and
   recording, and the figures and files; and ``simulation.robot_steps_per_s`` beside the kernel's
   rate (goals: at most 1.5 s of fixed cost, a rate within 3x of the kernel's); beside it the floor
   of that fixed cost: a process that only imports the same libraries and loads one cached kernel.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

FIG68 = """name = "fig6-8"
seed = 1
[domain]
builtin = "complex-20m"
[swarm]
robots = 200
duration_s = 1200.0
start = "boundary"
[localization]
model = "rssi"
[mapping]
resolution_m = 0.02
evidence = "{evidence}"
"""

SIM = """name = "sim-1000"
seed = 1
[domain]
builtin = "complex-20m"
[swarm]
robots = 1000
duration_s = 60.0
"""

SWARMMAP = str(Path(sys.executable).with_name("swarmmap"))


def _command(args: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([SWARMMAP, *args], check=True, capture_output=True)
    return time.perf_counter() - t0


def fig68(tmp: Path) -> dict:
    out = {}
    for evidence in ("fast", "exact"):
        scen = tmp / f"fig68-{evidence}.toml"
        scen.write_text(FIG68.format(evidence=evidence))
        wall = _command(["-q", "run", str(scen), "--out", str(tmp / f"run-{evidence}"), "--force"])
        s = json.loads((tmp / f"run-{evidence}" / "summary.json").read_text())
        out[evidence] = {"wall_s": wall, "evidence_s": s["evidence"]["seconds"],
                         "counts": (s["topology"]["betti0"], s["topology"]["betti1"]), "mae": s["metric"]["mae"]}
    return out


def kernel_seconds(robots: int = 1000, steps: int = 300) -> float:
    """The step loop of the simulate command's run, on one thread, World and state built beforehand."""
    from bench_sim import _stepper

    from swarmmap import domains as dm
    from swarmmap.sim import World, init_state
    from swarmmap.sim.config import LocalizationConfig, SwarmConfig

    swarm, loc = SwarmConfig(robots=robots, duration_s=60.0), LocalizationConfig()
    world = World.build(dm.builtin("complex-20m"), swarm)
    numba.set_num_threads(1)
    try:
        rng = np.random.default_rng(1)
        fn = _stepper(world, swarm, loc, init_state(world, swarm, loc, rng), rng)
        fn()  # compile
        t0 = time.perf_counter()
        for _ in range(steps):
            fn()
        return time.perf_counter() - t0
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


FLOOR = """import time
t0 = time.perf_counter()
import click, matplotlib.backends.backend_agg, matplotlib.figure, numba, numpy, pyarrow.parquet, scipy.ndimage
t1 = time.perf_counter()
from swarmmap.sim.kernels import _wrap
t2 = time.perf_counter()
_wrap(0.5)
print(t1 - t0, time.perf_counter() - t2)
"""


def floor_costs() -> dict:
    """What a process that simulates and draws cannot avoid: starting Python and importing the
    libraries the command uses, and numba's first load of a cached kernel (its compiler's set-up);
    the best of 3 fresh processes."""
    best = None
    for _ in range(3):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", FLOOR], check=True, capture_output=True, text=True).stdout
        wall = time.perf_counter() - t0
        libs, first = (float(v) for v in out.split())
        if best is None or wall < best["wall_s"]:
            best = {"wall_s": wall, "imports_s": libs, "first_kernel_s": first}
    return best


def simulate_costs(tmp: Path) -> dict:
    scen = tmp / "sim.toml"
    scen.write_text(SIM)
    run = tmp / "sim"
    _command(["--threads", "1", "-q", "simulate", str(scen), "--out", str(run), "--force"])  # warm the caches
    wall = min(_command(["--threads", "1", "-q", "simulate", str(scen), "--out", str(run), "--force"])
               for _ in range(3))
    s = json.loads((run / "summary.json").read_text())
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import swarmmap.cli"], check=True)
    imports = time.perf_counter() - t0
    steps = kernel_seconds()
    sim = s["simulation"]
    return {"wall_s": wall, "kernel_s": steps, "fixed_s": wall - steps, "imports_s": imports,
            "simulate_s": sim["wall_s"], "after_simulate_s": s["elapsed_s"] - sim["wall_s"],
            "startup_s": wall - s["elapsed_s"], "rate": sim["robot_steps_per_s"], "kernel_rate": 1000 * 300 / steps,
            "floor": floor_costs()}


def main(argv=None) -> dict:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        f = fig68(tmp)
        c = simulate_costs(tmp)
    fa, ex = f["fast"], f["exact"]
    print(f"Fig. 6.8 `swarmmap run`: {fa['wall_s']:.1f} s end to end (goal <= 30 s; evidence grid {fa['evidence_s']:.1f} s), "
          f"counts {fa['counts']}, metric error {fa['mae']:.4f}; with evidence = \"exact\" {ex['wall_s']:.1f} s "
          f"(evidence grid {ex['evidence_s']:.1f} s), counts {ex['counts']}, metric error {ex['mae']:.4f}")
    print(f"`swarmmap --threads 1 simulate`, 1,000 robots, complex-20m, 60 s: {c['wall_s']:.2f} s (best of 3) against "
          f"{c['kernel_s']:.2f} s for its 300 steps at the kernel's rate, so {c['fixed_s']:.2f} s of fixed cost "
          f"(goal <= 1.5 s): start-up {c['startup_s']:.2f} s (importing the CLI alone {c['imports_s']:.2f} s), "
          f"simulate() {c['simulate_s']:.2f} s (set-up, steps, recording), figures and files "
          f"{c['after_simulate_s']:.2f} s; simulation.robot_steps_per_s {c['rate']:.3g} against the kernel's "
          f"{c['kernel_rate']:.3g} ({c['kernel_rate'] / c['rate']:.1f}x; goal <= 3x)")
    fl = c["floor"]
    print(f"the floor under that fixed cost: a process that only imports the libraries simulate uses (numpy, numba, "
          f"scipy.ndimage, matplotlib's Agg figures, pyarrow, click) and loads one cached numba kernel takes "
          f"{fl['wall_s']:.2f} s (best of 3): the imports {fl['imports_s']:.2f} s, numba's first cached kernel "
          f"{fl['first_kernel_s']:.2f} s")
    return {"fig68": f, "simulate": c}


sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench_sim, beside this file

if __name__ == "__main__":
    main()
