"""Grid persistence (sections 5.4.1 and 7.5.2) beside GUDHI's 2-D fast path called directly in the
same process, and beside CubicalRipser (the implementation before it), on smooth random fields
of 1000 x 1000 cells in the T- and V-constructions; a 4000 x 4000 grid timed with its peak
memory in a fresh process; the pairs checked equal to CubicalRipser's on those fields and on a
real p_f map (the demo's) and a real occupancy map (chapter 7's cave)."""
from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np
from scipy import ndimage

from swarmmap.maps.topology import cubical_pairs


def _canon(pairs: dict) -> list:
    return [np.asarray(sorted(map(tuple, np.asarray(pairs[d], float).reshape(-1, 2)))) for d in (0, 1)]


def _same(a: dict, b: dict) -> bool:
    return all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(_canon(a), _canon(b)))


def _cripser(values: np.ndarray, construction: str) -> dict:
    import cripser
    import tcripser

    r = (cripser if construction == "V" else tcripser).computePH(np.ascontiguousarray(values), maxdim=1)
    out = {}
    for d in (0, 1):
        p = r[r[:, 0] == d][:, 1:3].copy()
        p[p[:, 1] > 1e300, 1] = np.inf
        out[d] = p[p[:, 1] > p[:, 0]]
    return out


def _gudhi_direct(values: np.ndarray) -> list:
    """GUDHI's fast path as its maintainers call it (T input; V reaches it by the same duality)."""
    from gudhi.sklearn.cubical_persistence import CubicalPersistence

    return CubicalPersistence([0, 1], n_jobs=1).fit_transform([values])[0]


def _best(fn, repeat=5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _real_maps() -> dict:
    from swarmmap import domains as dm
    from swarmmap.explore import ExplorationConfig, explore
    from swarmmap.grid import GridGeometry
    from swarmmap.maps import evidence
    from swarmmap.sim import simulate
    from swarmmap.sim.config import LocalizationConfig, SwarmConfig

    d = dm.builtin("two-obstacles")
    log = simulate(d, SwarmConfig(robots=50, duration_s=160.0), LocalizationConfig(), rng=7).log
    pf = evidence.free_probability(log, GridGeometry.covering((0, 0), (2, 2), 0.02)).p_free
    ex = explore(dm.builtin("cave-16m"), exploration=ExplorationConfig(robots=4, duration_s=120.0), rng=3)
    p, obs = ex.maps[0].occupancy()
    return {"demo p_f (T)": (1.0 - pf, "T"), "cave occupancy (V)": (np.where(obs, p, 1.0), "V")}


def _peak(side: int) -> tuple[float, float]:
    """Seconds per construction (mean of T and V) on a side x side field and the peak resident MiB
    of a fresh process doing it (VmHWM: the process's own high-water mark, unlike ru_maxrss of a
    child, which counts the parent's pages at the fork)."""
    code = (f"import re,time,numpy as np;from scipy import ndimage;"
            f"from swarmmap.maps.topology import cubical_pairs;"
            f"f=ndimage.gaussian_filter(np.random.default_rng(1).random(({side},{side})),4);"
            f"t=time.perf_counter();[cubical_pairs(f,construction=c) for c in 'TV'];t=(time.perf_counter()-t)/2;"
            f"print(t,int(re.search(r'VmHWM:\\s+(\\d+)',open('/proc/self/status').read()).group(1))/1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), float(out[1])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--side", type=int, default=1000)
    ap.add_argument("--large", type=int, default=4000)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    f = ndimage.gaussian_filter(rng.random((args.side, args.side)), 3)
    framed = np.full((args.side + 2, args.side + 2), -np.inf)
    framed[1:-1, 1:-1] = -f
    out = {}
    print(f"persistence of a smooth random {args.side} x {args.side} field (best of 5)")
    print(f"{'construction':>12} {'swarmmap s':>11} {'GUDHI direct s':>15} {'ratio':>6} {'CubicalRipser s':>16}"
          f" {'same pairs':>10}")
    for c, direct in (("T", f), ("V", framed)):
        t_ours = _best(lambda: cubical_pairs(f, construction=c))
        t_gudhi = _best(lambda: _gudhi_direct(direct))
        t_cr = _best(lambda: _cripser(f, c), repeat=1)
        same = _same(cubical_pairs(f, construction=c), _cripser(f, c))
        out[c] = {"s": t_ours, "gudhi_s": t_gudhi, "cripser_s": t_cr, "same": same}
        print(f"{c:>12} {t_ours:11.4f} {t_gudhi:15.4f} {t_ours / t_gudhi:6.2f} {t_cr:16.3f} {str(same):>10}")
    t_big, mib = _peak(args.large)
    out["large"] = {"side": args.large, "s": t_big, "peak_mib": mib}
    print(f"{args.large} x {args.large}: {t_big:.2f} s per construction (mean of T and V), "
          f"peak resident {mib:.0f} MiB for the process (input included); goal < 2 s and < 2048 MiB")
    for name, (values, c) in _real_maps().items():
        same = _same(cubical_pairs(values, construction=c), _cripser(values, c))
        out[name] = same
        print(f"{name} {values.shape}: same pairs as CubicalRipser: {same}")
    return out


if __name__ == "__main__":
    main()
