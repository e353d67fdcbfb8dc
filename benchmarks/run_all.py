"""`make bench`: every speed and memory benchmark, each figure beside its reference measured in the
same run, into docs/performance.md (the correctness studies are `make accuracy`, studies/run_all.py)."""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_export  # noqa: E402
import bench_field  # noqa: E402
import bench_frontier  # noqa: E402
import bench_import  # noqa: E402
import bench_lidar  # noqa: E402
import bench_maps  # noqa: E402
import bench_memory  # noqa: E402
import bench_persistence  # noqa: E402
import bench_pde  # noqa: E402
import bench_plan  # noqa: E402
import bench_report  # noqa: E402
import bench_sim  # noqa: E402
import bench_sweep  # noqa: E402
import bench_thesis_scale  # noqa: E402
import profile_freiburg  # noqa: E402
from page import ROOT, write_page  # noqa: E402


def _what(module) -> str:
    """The first paragraph of a benchmark's docstring: what it measures against what."""
    return " ".join(module.__doc__.split("\n\n")[0].split())


SECTIONS = [("Simulator", "python benchmarks/bench_sim.py", bench_sim, lambda: bench_sim.main()),
            ("Maps: evidence grid, persistence, roadmap", "python benchmarks/bench_maps.py", bench_maps,
             lambda: bench_maps.main()),
            ("Thesis scale", "python benchmarks/bench_thesis_scale.py", bench_thesis_scale,
             lambda: bench_thesis_scale.main([])),
            ("Persistence", "python benchmarks/bench_persistence.py", bench_persistence,
             lambda: bench_persistence.main([])),
            ("Memory of simulate + map", "python benchmarks/bench_memory.py", bench_memory,
             lambda: bench_memory.main([])),
            ("Routes", "python benchmarks/bench_plan.py", bench_plan, lambda: bench_plan.main([])),
            ("Chapter 7: lidar, maps, consensus", "python benchmarks/bench_lidar.py", bench_lidar,
             lambda: bench_lidar.main([])),
            ("Chapter 7: frontier strategies against Lévy's wall time", "python benchmarks/bench_frontier.py",
             bench_frontier, lambda: bench_frontier.main([])),
            ("Chapter 7: where the time goes", "python benchmarks/profile_freiburg.py", profile_freiburg,
             lambda: profile_freiburg.main([])),
            ("Chapter 8: fields", "python benchmarks/bench_field.py", bench_field, lambda: bench_field.main()),
            ("Chapter 3: the inversion", "python benchmarks/bench_pde.py", bench_pde, lambda: bench_pde.main([])),
            ("Sweeps", "python benchmarks/bench_sweep.py", bench_sweep, lambda: bench_sweep.main([])),
            ("Import", "python benchmarks/bench_import.py", bench_import, lambda: bench_import.main([])),
            ("Export to MCAP", "python benchmarks/bench_export.py", bench_export, lambda: bench_export.main([])),
            ("The report in a browser", "python benchmarks/bench_report.py", bench_report,
             lambda: bench_report.main([]))]

if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--section", default=None, metavar="HEADING",
                    help="run this section alone and put it in place in docs/performance.md")
    args = ap.parse_args()
    write_page(ROOT / "docs" / "performance.md", title="Performance", command="make bench",
               intro="How fast swarmmap is, today, subsystem by subsystem. Each figure is printed beside a "
                     "reference measured in the same run (a plain NumPy or scipy implementation, the thesis's "
                     "method, or the same step on one thread), so ratios hold on a loaded machine; wall times "
                     "are upper bounds there. How accurate it is: [accuracy.md](accuracy.md).",
               sections=[(h, cmd, _what(mod), run) for h, cmd, mod, run in SECTIONS], only=args.section)
