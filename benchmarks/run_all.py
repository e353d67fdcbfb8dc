"""`make bench`: every benchmark, each figure beside its reference measured in the same run."""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_counting  # noqa: E402
import bench_field  # noqa: E402
import bench_import  # noqa: E402
import bench_lidar  # noqa: E402
import bench_maps  # noqa: E402
import bench_memory  # noqa: E402
import bench_pde  # noqa: E402
import bench_plan  # noqa: E402
import bench_sim  # noqa: E402
import bench_sweep  # noqa: E402
import reproduce_ch7  # noqa: E402
import reproduce_thesis  # noqa: E402

if __name__ == "__main__":
    bench_sim.main()
    bench_maps.main()
    bench_memory.main([])
    reproduce_thesis.main()
    bench_counting.main([])
    bench_plan.main([])
    bench_lidar.main([])
    reproduce_ch7.main([])
    bench_field.main()
    bench_pde.main([])
    bench_sweep.main([])
    bench_import.main([])
