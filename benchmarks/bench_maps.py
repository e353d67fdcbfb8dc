"""Map-making throughput, each figure beside a reference measured in the same run.

* Evidence grid (eq. 4.2 cell integrals): integrals/s and samples/s on realistic PoseLogs (the
  demo's, and a 300 s Type II run whose sigma spans many cells), with the recorded full
  covariances and with their correlations dropped (diagonal), beside scipy's
  multivariate_normal (correlated) and a plain vectorised NumPy erf-product (diagonal).
* Persistence threshold (section 5.4.1) and AGVD roadmap (Alg. 3) on 250^2, 500^2 and 1000^2
  grids, with the scaling exponent in the number of cells; the literal SimplexTree flag complex
  is the persistence reference.
"""
from __future__ import annotations

import time

import numpy as np
from scipy import special, stats

from swarmmap import domains as dm
from swarmmap.maps import evidence, roadmap, segment, topology
from swarmmap.grid import GridGeometry
from swarmmap.poselog import PoseLog
from swarmmap.sim.config import LocalizationConfig, SwarmConfig
from swarmmap.sim import simulate


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _numpy_diagonal(log: PoseLog, grid: GridGeometry, window_sigma: float = 6.0) -> tuple[np.ndarray, int]:
    """Reference: per sample, vectorised normal-CDF differences over its window, outer product."""
    score = np.zeros(grid.shape)
    xe, ye = grid.x_edges(), grid.y_edges()
    n = 0
    for mx, my, sxx, syy in zip(log["x"], log["y"], log["cxx"], log["cyy"]):
        sx, sy = np.sqrt(sxx), np.sqrt(syy)
        ix = np.searchsorted(xe, [mx - window_sigma * sx, mx + window_sigma * sx]).clip(1, len(xe) - 1)
        iy = np.searchsorted(ye, [my - window_sigma * sy, my + window_sigma * sy]).clip(1, len(ye) - 1)
        px = np.diff(special.ndtr((xe[ix[0] - 1:ix[1] + 1] - mx) / sx))
        py = np.diff(special.ndtr((ye[iy[0] - 1:iy[1] + 1] - my) / sy))
        p = np.outer(py, px)
        score[iy[0] - 1:iy[1], ix[0] - 1:ix[1]] += -np.log1p(-np.minimum(p, 1 - 1e-16))
        n += p.size
    return score, n


def _scipy_correlated(log: PoseLog, grid: GridGeometry, samples: int, window_sigma: float = 6.0) -> tuple[int, float]:
    """Reference: scipy.stats.multivariate_normal CDF on each sample's corner lattice (first ``samples``)."""
    xe, ye = grid.x_edges(), grid.y_edges()
    n, t0 = 0, time.perf_counter()
    for k in range(samples):
        mu = [log["x"][k], log["y"][k]]
        cov = [[log["cxx"][k], log["cxy"][k]], [log["cxy"][k], log["cyy"][k]]]
        sx, sy = np.sqrt(cov[0][0]), np.sqrt(cov[1][1])
        xs = xe[(xe > mu[0] - window_sigma * sx - grid.cell_m[0]) & (xe < mu[0] + window_sigma * sx + grid.cell_m[0])]
        ys = ye[(ye > mu[1] - window_sigma * sy - grid.cell_m[1]) & (ye < mu[1] + window_sigma * sy + grid.cell_m[1])]
        corners = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        F = stats.multivariate_normal(mu, cov).cdf(corners).reshape(len(ys), len(xs))
        _ = F[1:, 1:] - F[:-1, 1:] - F[1:, :-1] + F[:-1, :-1]
        n += (len(xs) - 1) * (len(ys) - 1)
    return n, time.perf_counter() - t0


def evidence_rows():
    logs = {}
    d = dm.builtin("two-obstacles")
    logs["demo (Type II, 160 s)"] = simulate(d, SwarmConfig(robots=50, duration_s=160.0), LocalizationConfig(), rng=7).log
    logs["Type II, 300 s"] = simulate(d, SwarmConfig(robots=50, duration_s=300.0), LocalizationConfig(), rng=8).log
    grid = GridGeometry.covering((0, 0), (2, 2), 0.02)
    small = PoseLog.from_arrays(**{k: v[:50] for k, v in logs["demo (Type II, 160 s)"].columns.items()})
    evidence.free_probability(small, grid)  # compile
    rows = []
    for name, log in logs.items():
        diag = PoseLog.from_arrays(**{**log.columns, "cxy": np.zeros(len(log))})
        sig = np.sqrt(0.5 * (log["cxx"] + log["cyy"]))
        ev_c, t_c = _timed(lambda: evidence.free_probability(log, grid))
        ev_d, t_d = _timed(lambda: evidence.free_probability(diag, grid))
        (ref_score, n_ref), t_ref = _timed(lambda: _numpy_diagonal(diag, grid))
        k = 40
        n_sp, t_sp = _scipy_correlated(log, grid, k)
        assert np.allclose(ev_d.score, ref_score, atol=1e-9)
        rows.append({"log": name, "samples": len(log), "median_sigma_cells": float(np.median(sig) / 0.02),
                     "diag_ips": ev_d.integrals / t_d, "diag_ref_ips": n_ref / t_ref,
                     "corr_ips": ev_c.integrals / t_c, "corr_ref_ips": n_sp / t_sp,
                     "corr_sps": len(log) / t_c, "corr_ref_sps": k / t_sp, "diag_sps": len(log) / t_d})
    return rows


def _synthetic_pf(n: int, rng) -> tuple[np.ndarray, GridGeometry]:
    d = dm.builtin("four-obstacles")
    grid = GridGeometry.covering((0, 0), (2, 2), 2.0 / n)
    truth = d.rasterize(grid)
    from scipy import ndimage

    # a blurred truth times spatially correlated noise: the same structure at every resolution
    noise = ndimage.gaussian_filter(rng.random(truth.shape), sigma=n / 100)
    noise = (noise - noise.min()) / (noise.max() - noise.min())
    p = ndimage.gaussian_filter(np.where(truth, 0.0, 1.0), sigma=n / 100) * (1 - 0.3 * noise)
    return p, grid


def _gudhi_cubical(p):
    """The section-5.4.1 barcode by GUDHI's general cubical complex: the reference of the
    persistence timing (the fast path's own reference is bench_persistence)."""
    import gudhi

    cc = gudhi.CubicalComplex(top_dimensional_cells=1.0 - p)
    cc.compute_persistence(homology_coeff_field=2, min_persistence=0.0)
    return cc.persistence_intervals_in_dimension(1)


def grid_rows(sizes=(250, 500, 1000)):
    rng = np.random.default_rng(0)
    rows = []
    for n in sizes:
        p, grid = _synthetic_pf(n, rng)
        pers, t_p = _timed(lambda: topology.grid_persistence(p))
        _, t_gudhi = _timed(lambda: _gudhi_cubical(p))
        ref, t_ref = _timed(lambda: topology.flag_persistence(p)) if n <= 500 else (None, float("nan"))
        if ref is not None:
            assert (ref.betti(0), ref.betti(1)) == (pers.betti(0), pers.betti(1))

        def road():
            seg = segment.segment_obstacles(p, pers.alpha_opt)
            vd = roadmap.agvd(seg.labels == 0, seg.labels, grid)
            return roadmap.roadmap_graph(vd)

        g, t_a = _timed(road)
        rows.append({"cells": n * n, "side": n, "persistence_s": t_p, "gudhi_s": t_gudhi, "flag_reference_s": t_ref,
                     "agvd_s": t_a,
                     "betti": (pers.betti(0), pers.betti(1)), "nodes": g.number_of_nodes()})
    return rows


def _exponent(rows, key):
    x = np.log([r["cells"] for r in rows])
    y = np.log([r[key] for r in rows])
    return float(np.polyfit(x, y, 1)[0])


def main():
    from rich.console import Console
    from rich.table import Table

    console = Console(width=150)
    t = Table(title="evidence grid (one core): cell integrals/s and samples/s, swarmmap vs reference")
    for col in ("PoseLog", "samples", "median sigma (cells)", "diagonal", "numpy erf ref", "correlated",
                "scipy mvn ref", "corr. samples/s", "scipy samples/s"):
        t.add_column(col, justify="right")
    for r in evidence_rows():
        t.add_row(r["log"], f"{r['samples']:,}", f"{r['median_sigma_cells']:.1f}", f"{r['diag_ips']:.3g}",
                  f"{r['diag_ref_ips']:.3g}", f"{r['corr_ips']:.3g}", f"{r['corr_ref_ips']:.3g}",
                  f"{r['corr_sps']:.3g}", f"{r['corr_ref_sps']:.3g}")
    console.print(t)
    print("goal: >= 2e7 diagonal and >= 5e6 correlated cell integrals/s")
    rows = grid_rows()
    t = Table(title="persistence threshold and AGVD roadmap on synthetic p_f grids")
    for col in ("grid", "persistence (s)", "GUDHI cubical ref (s)", "flag SimplexTree ref (s)", "AGVD + graph (s)",
                "b0, b1", "roadmap nodes"):
        t.add_column(col, justify="right")
    for r in rows:
        ref = f"{r['flag_reference_s']:.3f}" if np.isfinite(r["flag_reference_s"]) else "(skipped: memory)"
        t.add_row(f"{r['side']}^2", f"{r['persistence_s']:.3f}", f"{r['gudhi_s']:.3f}", ref, f"{r['agvd_s']:.3f}",
                  str(r["betti"]), str(r["nodes"]))
    console.print(t)
    print(f"exponent in cells: persistence {_exponent(rows, 'persistence_s'):.2f}, AGVD {_exponent(rows, 'agvd_s'):.2f}; "
          "goal: under 3 s and 2 s at 1000^2 (issue 21: persistence under 0.5 s)")


if __name__ == "__main__":
    main()
