"""Chapter 3: reproduction of Figs. 3.2-3.9 and the cost of the inversion.

* For every built-in ``adr-*`` scenario: IoU of K >= 0.5 with the true feature, the final
  objective as a fraction of the initial one, iterations and PDE solves (L-BFGS-B).
* The cost of one gradient (objective + adjoint) in forward-solve units.
* L-BFGS-B against projected gradient descent: PDE solves to reach the same objective.
"""
from __future__ import annotations

import time

import numpy as np

from swarmmap.io.rundir import RunWriter
from swarmmap.pipeline import pde_stage
from swarmmap.scenario import builtin_scenarios, load_any_scenario

SCENARIOS = [n for n in builtin_scenarios() if n.startswith("adr-")]


def reproduction(names=SCENARIOS):
    import tempfile
    from pathlib import Path

    rows = []
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            s = pde_stage(load_any_scenario(name), RunWriter(Path(tmp)))
            rows.append({**s, "wall_s": time.perf_counter() - t0})
    return rows


def gradient_cost(name="adr-rectangle", reps=5):
    from swarmmap.pipeline import _pde_model

    model, truth, _ = _pde_model(load_any_scenario(name))
    K = np.full(truth.shape, 0.5)
    t0 = time.perf_counter()
    for _ in range(reps):
        model.forward(K.ravel(), 0)
    t_f = (time.perf_counter() - t0) / reps
    t0 = time.perf_counter()
    for _ in range(reps):
        model.objective_and_gradient(K, use=[0])
    t_g = (time.perf_counter() - t0) / reps
    return t_g / t_f, t_f


def optimisers(name="adr-rectangle", max_iter=100):
    """PDE solves each optimiser spends to reach the objective the worse of the two ends at."""
    from swarmmap.pde.invert import invert
    from swarmmap.pipeline import _pde_model

    model, _, _ = _pde_model(load_any_scenario(name))
    lb = invert(model, method="l-bfgs-b", max_iter=max_iter, reg=1e-2)
    pg = invert(model, method="projected-gradient", max_iter=max_iter, reg=1e-2)
    target = max(lb.history[-1], pg.history[-1])

    def solves_to(inv):
        return int(inv.solves_history[np.flatnonzero(inv.history <= target * (1 + 1e-9))[0]])

    return {"target": target, "lbfgs_solves": solves_to(lb), "pgd_solves": solves_to(pg),
            "lbfgs_final": lb.history[-1], "pgd_final": pg.history[-1]}


def main():
    from rich.console import Console
    from rich.table import Table

    t = Table(title="chapter 3: feature maps by ADR inversion (L-BFGS-B)")
    for col in ("scenario", "deployments used", "IoU", "J final / J initial", "iterations", "PDE solves", "wall (s)"):
        t.add_column(col, justify="right")
    for r in reproduction():
        t.add_row(r["scenario"], f"{r['deployments_used']}/{r['deployments']}", f"{r['iou']:.3f}",
                  f"{r['objective_final'] / r['objective_initial']:.4f}", str(r["iterations"]), str(r["pde_solves"]),
                  f"{r['wall_s']:.1f}")
    Console(width=150).print(t)
    ratio, t_f = gradient_cost()
    print(f"one gradient = {ratio:.2f} forward solves (one forward solve on 51 x 51: {t_f * 1e3:.1f} ms); goal <= 3")
    o = optimisers()
    print(f"to J = {o['target']:.4g}: L-BFGS-B {o['lbfgs_solves']} PDE solves, projected gradient {o['pgd_solves']} "
          f"(after 100 iterations each: J = {o['lbfgs_final']:.4g} vs {o['pgd_final']:.4g}); goal: L-BFGS-B >= 5x fewer")


if __name__ == "__main__":
    main()
