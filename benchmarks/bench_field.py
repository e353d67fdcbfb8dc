"""Chapter 8: conjugate gradients against gradient descent (the thesis's method), and a 10,000-node grid.

Both solvers start from zero on the same data (Gaussian field, 30 % of the nodes accessible on
one side, T = 50 s at 10 Hz); the table gives the iterations each needs to reach the same
relative residual ||(W + lambda I) x - b|| / ||b||, and the relative field error reached.
"""
from __future__ import annotations

import time

import numpy as np

from swarmmap.field import Dynamics, Sampling, accessible_nodes, grid_network, reconstruct
from swarmmap.field.fields import gaussian_bumps


def _problem(side: int):
    net = grid_network(side)
    acc = accessible_nodes(net, "first-k", int(0.3 * net.n))
    dyn = Dynamics(net, acc, Sampling.uniform(50.0, 10.0))
    x0 = gaussian_bumps(net.positions, [(0.6, 0.6, 0.15, 1.0)])
    return dyn, x0, dyn.forward(x0)


def solver_rows(sides=(10, 20), target=1e-4, gd_cap=20_000):
    rows = []
    for side in sides:
        dyn, x0, y = _problem(side)
        err = lambda x: float(np.linalg.norm(x - x0) / np.linalg.norm(x0 - x0.mean()))  # noqa: E731
        t = time.perf_counter()
        gd = reconstruct(dyn, y, regularization=1e-6, solver="gradient-descent", tol=target, max_iter=gd_cap)
        t_gd = time.perf_counter() - t
        reached = max(target, float(gd.residuals[-1]))  # the residual both solvers reach
        t = time.perf_counter()
        cg = reconstruct(dyn, y, regularization=1e-6, solver="cg", tol=reached, max_iter=5000)
        t_cg = time.perf_counter() - t
        gd_its = int(np.argmax(gd.residuals <= reached)) if np.any(gd.residuals <= reached) else gd.iterations
        rows.append({"nodes": side * side, "residual": reached, "gd_iterations": gd_its, "gd_capped": gd.residuals[-1] > target,
                     "cg_iterations": cg.iterations, "ratio": gd_its / max(cg.iterations, 1), "gd_s": t_gd, "cg_s": t_cg,
                     "gd_error": err(gd.x0), "cg_error": err(cg.x0)})
    return rows


def big_grid(side=100, iterations=100):
    """A fixed number of CG iterations on a side x side grid: time per iteration and what it reaches."""
    t = time.perf_counter()
    dyn, x0, y = _problem(side)
    t_setup = time.perf_counter() - t
    t = time.perf_counter()
    rec = reconstruct(dyn, y, regularization=1e-6, solver="cg", tol=1e-12, max_iter=iterations)
    t_solve = time.perf_counter() - t
    return {"nodes": side * side, "setup_s": t_setup, "solve_s": t_solve, "iterations": rec.iterations,
            "residual": float(rec.residuals[-1]),
            "relative_error": float(np.linalg.norm(rec.x0 - x0) / np.linalg.norm(x0 - x0.mean()))}


def main():
    from rich.console import Console
    from rich.table import Table

    t = Table(title="chapter 8: iterations to the same relative residual (grid, 30 % accessible, T = 50 s)")
    for col in ("nodes", "residual", "gradient descent", "conjugate gradients", "ratio", "GD s", "CG s",
                "GD field error", "CG field error"):
        t.add_column(col, justify="right")
    for r in solver_rows():
        t.add_row(str(r["nodes"]), f"{r['residual']:.1e}",
                  f"{r['gd_iterations']:,}{' (cap)' if r['gd_capped'] else ''}", str(r["cg_iterations"]),
                  f"{r['ratio']:.0f}x", f"{r['gd_s']:.2f}", f"{r['cg_s']:.2f}", f"{r['gd_error']:.3f}", f"{r['cg_error']:.3f}")
    Console(width=150).print(t)
    b = big_grid()
    print(f"10,000-node grid (3,000 accessible, 501 samples): setup {b['setup_s']:.2f} s; {b['iterations']} CG "
          f"iterations in {b['solve_s']:.1f} s ({b['solve_s'] / max(b['iterations'], 1):.3f} s each), relative residual "
          f"{b['residual']:.1e}, relative field error {b['relative_error']:.3f} (the rows far from the sensors are "
          "barely observable in 50 s)")


if __name__ == "__main__":
    main()
