"""Rays cast per second, and the cost of a consensus exchange with tile tracking.

1. ``swarmmap.sim.lidar.cast_rays`` on one core against a plain NumPy ray march (every ray advanced
   by a quarter cell per step, all rays at once) on the same raster and rays; the ranges agree to
   the march's step.
2. One consensus exchange between two maps of a 90 m x 80 m domain at 0.1 m cells that differ in a
   few tiles (the common case late in a run: neighbours have already agreed) with tile tracking,
   against averaging the two full grids.
"""
from __future__ import annotations

import time

import numpy as np

from swarmmap import domain as dm
from swarmmap.grid import GridGeometry
from swarmmap.occupancy import OccupancyConfig, OccupancyMap, exchange, update
from swarmmap.sim.lidar import cast_rays


def _numpy_march(occ, grid, poses, angles, s_max, step=None):
    step = 0.25 * min(grid.cell_m) if step is None else step
    x = np.repeat(poses[:, 0], len(angles))
    y = np.repeat(poses[:, 1], len(angles))
    a = (poses[:, 2][:, None] + angles[None, :]).ravel()
    ux, uy = np.cos(a), np.sin(a)
    out = np.full(x.size, s_max)
    alive = np.ones(x.size, bool)
    for t in np.arange(0.0, s_max, step):
        px, py = x + t * ux, y + t * uy
        iy, ix, inside = grid.to_index(np.column_stack([px, py]), outside="mask")
        hit = alive & (~inside | occ[iy, ix])
        out[hit] = t
        alive &= ~hit
        if not alive.any():
            break
    return out.reshape(len(poses), len(angles))


def rays(n_poses: int = 2000, beams: int = 360, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    grid = GridGeometry.covering((0, 0), (40.0, 30.0), 0.05)
    occ = np.ascontiguousarray(rng.random(grid.shape) < 0.02, dtype=np.uint8)
    poses = np.column_stack([rng.uniform(1, 39, n_poses), rng.uniform(1, 29, n_poses), rng.uniform(-3, 3, n_poses)])
    angles = np.linspace(-np.pi, np.pi, beams, endpoint=False)
    out = np.empty((n_poses, beams))
    args = (occ, 0.0, 0.0, 0.05, 0.05, poses, angles, 2.0, np.zeros((0, 2)), 0.0, out)
    cast_rays(*args)  # compile
    t0 = time.perf_counter()
    n = cast_rays(*args)
    fast = n / (time.perf_counter() - t0)
    sub = slice(0, 200)
    t0 = time.perf_counter()
    ref = _numpy_march(occ.astype(bool), grid, poses[sub], angles, 2.0)
    slow = ref.size / (time.perf_counter() - t0)
    # agreement with a fine march (0.5 mm; the quarter-cell march steps over cells a ray only grazes)
    fine = _numpy_march(occ.astype(bool), grid, poses[:10], angles, 2.0, step=5e-4)
    differ = np.abs(fine - out[:10]) > 1e-3
    return {"rays_per_s": fast, "numpy_rays_per_s": slow, "differ": int(differ.sum()), "checked": differ.size}


def exchange_cost(seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    d = dm.from_shapes((90.0, 80.0))
    cfg = OccupancyConfig(resolution_m=0.1)
    a, b = OccupancyMap.over(d, cfg), OccupancyMap.over(d, cfg)
    for _ in range(400):  # both maps explore the same places, then agree
        pose = (rng.uniform(2, 88), rng.uniform(2, 78), 0.0)
        for m in (a, b):
            update(m, pose, np.linspace(-np.pi, np.pi, 72, endpoint=False), np.full(72, 2.0), range_max=2.0)
    exchange(a, b)
    for m in (a, b):
        update(m, (45.0, 40.0, 0.0), np.linspace(-np.pi, np.pi, 72, endpoint=False), np.full(72, 1.0), range_max=2.0)
    update(a, (10.0, 10.0, 0.0), np.linspace(-np.pi, np.pi, 72, endpoint=False), np.full(72, 1.0), range_max=2.0)
    t0 = time.perf_counter()
    touched = exchange(a, b)
    tracked = time.perf_counter() - t0
    La, Lb = a.dense()[0], b.dense()[0]
    t0 = time.perf_counter()
    avg = 0.5 * (La + Lb)
    _ = avg.copy(), (La > 0) | (Lb > 0)
    full = time.perf_counter() - t0
    return {"tiles": len(a.tiles), "touched": touched, "tracked_s": tracked, "full_s": full,
            "map_mib": a.memory_bytes() / 2**20}


def swarm_memory(robots: int = 50, duration_s: float = 60.0) -> dict:
    """Peak memory of every robot's map: 50 robots exploring a 90 m x 80 m domain (the thesis's Freiburg
    size, here an empty box) at 0.1 m cells for ``duration_s``, against dense grids of the same maps."""
    from swarmmap.explore import CommunicationConfig, ExplorationConfig, explore
    from swarmmap.sim.lidar import LidarConfig

    d = dm.from_shapes((90.0, 80.0))
    t0 = time.perf_counter()
    r = explore(d, exploration=ExplorationConfig(robots=robots, duration_s=duration_s),
                lidar=LidarConfig(beams=36, rate_hz=2.0), occupancy=OccupancyConfig(resolution_m=0.1),
                communication=CommunicationConfig(broadcast_range_m=2.0), rng=1)
    wall = time.perf_counter() - t0
    tiles = sum(m.memory_bytes() for m in r.maps)
    dense = robots * 900 * 800 * 9  # float64 values and a bool mask per cell
    return {"tiles_mib": tiles / 2**20, "dense_mib": dense / 2**20, "wall_s": wall,
            "coverage": float(r.coverage_union[-1])}


def main(argv=None):
    r = rays()
    print(f"ray casting: {r['rays_per_s']:.3g} rays/s on one core (goal >= 5e6), a NumPy ray march "
          f"{r['numpy_rays_per_s']:.3g} rays/s ({r['rays_per_s'] / r['numpy_rays_per_s']:.0f}x); against a 0.5 mm march "
          f"{r['differ']} of {r['checked']} ranges differ by more than 1 mm (rays that clip a cell's corner by less "
          f"than the march's step)")
    e = exchange_cost()
    print(f"consensus exchange on 90 m x 80 m at 0.1 m: {e['touched']} of {e['tiles']} tiles differ; tracked "
          f"{e['tracked_s'] * 1e3:.2f} ms against {e['full_s'] * 1e3:.1f} ms averaging the full grids; "
          f"one map {e['map_mib']:.1f} MiB after 400 scans")
    m = swarm_memory()
    print(f"50 robots' maps on 90 m x 80 m at 0.1 m after 60 s of exploration: {m['tiles_mib']:.0f} MiB in tiles "
          f"against {m['dense_mib']:.0f} MiB as dense grids (goal: well under 1 GB); swarm coverage {m['coverage']:.3f}, "
          f"{m['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
