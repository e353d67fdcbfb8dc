"""Chapter 3: reproduction of Figs. 3.2-3.9 and the cost of the inversion.

* For every built-in ``adr-*`` scenario: IoU with the true feature of K >= 0.5 and of the indicator
  map (the shortest-boundary level set of K or an iterate that fits the data to the noise,
  :func:`~swarmmap.pde.indicator.indicator_map`; column "level": the level and K or the iterate), the final
  objective as a fraction of the initial one and of the data's noise level
  (:func:`~swarmmap.pde.invert.noise_objective`), which initial guess won, iterations and PDE solves.
* The thesis's qualitative findings (section 3.7), checked on each seed's rows, for both IoUs.
* ``--candidates SCENARIO SEED``: every candidate indicator map of one run, its fit and IoU.
* One forward and one adjoint sweep on 51 x 51: the fused numba sweeps against the sparse-matrix
  step loop (the reference), and the cost of one gradient (objective + adjoint) in forward-solve units.
* L-BFGS-B against projected gradient descent: PDE solves to reach the same objectives
  (10 %, 1 % and 0.5 % of the initial one), and what projected gradient would spend if its
  rejected trial steps computed J alone.
"""
from __future__ import annotations

import tempfile
import time
from typing import get_args

import numpy as np

from swarmmap.io.rundir import RunWriter
from swarmmap.domains.sources import build_domain
from swarmmap.pde.config import PdeOptimizer, PdePerimeter, PdeStart
from swarmmap.pde.experiment import build_model, choose_indicator, run_inversion
from swarmmap.pde._tuning import SpacingTuner
from swarmmap.pipeline import pde_run
from swarmmap.scenario import builtin_scenarios, load_any_scenario

SCENARIOS = [n for n in builtin_scenarios() if n.startswith("adr-")]


def _one_run(job):
    """pde_run's summary (plus its wall time, s) for one (scenario, seed, keep folder or None)."""
    import tempfile
    from pathlib import Path

    sc, keep = job
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        s = pde_run(sc, RunWriter(Path(keep) / f"{sc.name}-seed{sc.seed}" if keep else Path(tmp)))
        return {**s, "wall_s": time.perf_counter() - t0}


def _model(sc):
    """The ADR model of a PdeScenario with its deployments' data, and the true feature."""
    return build_model(build_domain(sc.domain), sc.pde, seed=sc.seed)


def reproduction(names=SCENARIOS, seeds=None, optimizer=None, starts=None, keep=None, discrepancy=None, jobs=1,
                 indicator_tolerance=None, indicator_perimeter=None):
    """One pde_run summary per scenario and seed (``seeds`` None: each scenario's own seed;
    ``optimizer``, ``starts``, ``discrepancy``, ``indicator_*`` None: the scenario's own), ``jobs`` runs at a time in
    a process pool; with ``keep`` (a folder) the run folders are kept there as NAME-seedN."""
    import dataclasses
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    runs = []
    override = {"optimizer": optimizer or None, "initial_guesses": tuple(starts) if starts else None,
                "discrepancy": discrepancy, "indicator_tolerance": indicator_tolerance,
                "indicator_perimeter": indicator_perimeter}
    override = {k: v for k, v in override.items() if v is not None}
    for name in names:
        base = load_any_scenario(name)
        base = dataclasses.replace(base, pde=dataclasses.replace(base.pde, **override))
        runs += [(dataclasses.replace(base, seed=seed), keep) for seed in seeds or [base.seed]]
    if jobs <= 1:
        return [_one_run(r) for r in runs]
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:  # numba threads: no fork
        return list(pool.map(_one_run, runs))


def findings(rows, key="iou"):
    """The thesis's qualitative findings (section 3.7) on one seed's rows, IoU from ``key``: {finding: holds}."""
    score = {r["scenario"]: r[key] for r in rows}
    out = {}
    if {"adr-center-square", "adr-center-square-8"} <= set(score):
        out["8 data sets map the centre square better than 4"] = score["adr-center-square-8"] > score["adr-center-square"]
    if "adr-small-triangle" in score:
        out["the small triangle is located (IoU >= 0.5)"] = score["adr-small-triangle"] >= 0.5
    if "adr-l-shape" in score and len(score) > 1:
        out["the L-shape is the poorest"] = score["adr-l-shape"] == min(score.values())
        shaped = [v for k, v in score.items() if k != "adr-small-triangle"]  # the thesis only locates it
        if len(shaped) > 1:
            out["the L-shape is the poorest but for the small triangle"] = score["adr-l-shape"] == min(shaped)
    out["the final objective is at most 1 % of the initial one"] = all(
        r["objective_final"] <= 0.01 * r["objective_initial"] for r in rows)
    return out


def candidate_fit(name, seed):
    """Why the indicator map needs a prior: every distinct level set of the final K and of the iterates
    (:func:`~swarmmap.pde.indicator.candidate_maps`) of one scenario's inversion at ``seed``, with its J
    (as a multiple of the noise level delta^2) and IoU, and the map
    :func:`indicator_map` keeps by each metric with its cost."""
    import dataclasses

    from swarmmap.pde.indicator import candidate_maps, iou
    from swarmmap.pde.invert import noise_objective

    sc = dataclasses.replace(load_any_scenario(name), seed=seed)
    cfg = sc.pde
    model, truth = _model(sc)
    inv = run_inversion(model, cfg)
    noise = noise_objective(model, inv.used)
    fits = []
    for _, j, t in candidate_maps(inv.K, inv.iterates, h=model.h).values():
        B = (inv.K if j is None else inv.iterates[j]) >= t
        fits.append((model.objective(B, use=inv.used, regularization=cfg.regularization) / noise, iou(B, truth)))
    kept = {}
    for metric in get_args(PdePerimeter):
        solves, t0 = model.solves, time.perf_counter()
        ind = choose_indicator(model, inv, dataclasses.replace(cfg, indicator_perimeter=metric), noise)
        kept[metric] = {"s": time.perf_counter() - t0, "solves": model.solves - solves, "iou": iou(ind.K, truth),
                        "fit": ind.objective / noise}
    return {"fits": np.array(fits), "truth": model.objective(truth, use=inv.used, regularization=cfg.regularization) / noise,
            "kept": kept, "inversion_solves": inv.pde_solves, "tolerance": cfg.indicator_tolerance}


def gradient_cost(name="adr-rectangle", reps=10):
    """The time of one objective and gradient of the scenario's first deployment in forward solves
    (J alone), and the forward solve's time in seconds: the fastest of ``reps`` each, after a call
    that compiles and allocates."""
    model, truth = _model(load_any_scenario(name))
    K = np.full(truth.shape, 0.5)
    t_f = _fastest(lambda: model.forward(K.ravel(), 0), reps)[0]
    t_g = _fastest(lambda: model.objective_and_gradient(K, use=[0]), reps)[0]
    return t_g / t_f, t_f


def _fastest(fn, reps):
    """(the fastest of ``reps`` timed calls after one untimed call, in seconds; the last result):
    this machine's neighbours add noise to the rest."""
    out = fn()
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def sweep_speed(name="adr-rectangle", reps=10):
    """One forward and one adjoint sweep on the scenario's 51 x 51 grid, in seconds, the fastest of
    ``reps`` each: the fused numba sweeps (:func:`~swarmmap.pde._sweeps.forward_sweep`,
    :func:`~swarmmap.pde._sweeps.adjoint_sweep`) as the model runs them once it has timed its
    spacings (:meth:`~swarmmap.pde.model.ADRModel.spacing_options`), keeping every state, and keeping
    checkpoints (recomputing between them); the sparse-matrix step loop they replaced; and the
    largest relative difference of the gradients."""
    model, truth = _model(load_any_scenario(name))
    K = np.full(truth.size, 0.5)
    A = model.step_matrix(0)
    At = A.T.tocsr()
    E = np.exp(-model.k * K * model.dt)
    w_t = np.full(model.steps + 1, model.dt)

    def sparse():
        m, states = model.m0[0].copy(), [model.m0[0]]
        for _ in range(model.steps):
            m = E * (A @ m)
            states.append(m)
        states = np.array(states)
        r = states.sum(axis=1) - model.g[0]
        lam = w_t[-1] * r[-1] * np.ones_like(K)
        acc = lam * states[-1]
        for n in range(model.steps - 1, 0, -1):
            lam = w_t[n] * r[n] + At @ (E * lam)
            acc += lam * states[n]
        return -model.k * model.dt * acc

    for _ in range(len(model.spacing_options(1)) * SpacingTuner.BURST):  # the tuner's first bursts
        model.objective_and_gradient(K, use=[0])
    t_fused, fused = _fastest(lambda: model.objective_and_gradient(K, use=[0])[1], reps)
    spacing = {}
    for every in (1, int(np.ceil(np.sqrt(model.steps)))):
        model.checkpoint_every = every
        spacing[every] = _fastest(lambda: model.objective_and_gradient(K, use=[0])[1], reps)[0]
    model.checkpoint_every = None
    t_sparse, ref = _fastest(sparse, reps)
    t_all, t_checkpoints = spacing.values()
    return t_fused, t_all, t_checkpoints, t_sparse, float(np.max(np.abs(fused - ref)) / np.max(np.abs(ref)))


TARGETS = (0.1, 0.01, 0.005)


def optimisers(name="adr-triangle", max_iter=400):
    """PDE solves each optimiser spends to bring J down to each fraction of J0 in ``TARGETS``
    (None where it did not within ``max_iter`` iterations)."""
    from swarmmap.pde.invert import invert
    sc = load_any_scenario(name)
    model, _ = _model(sc)
    out = {}
    for method in get_args(PdeOptimizer):
        inv = invert(model, method=method, max_iter=max_iter, regularization=sc.pde.regularization)
        rel = inv.history / inv.history[0]
        reached = [np.flatnonzero(rel <= q) for q in TARGETS]
        out[method] = {"solves_to": [int(inv.solves_history[k[0]]) if k.size else None for k in reached],
                       "final": float(rel[-1]), "solves": inv.pde_solves}
        if method == "projected-gradient":
            # every trial step computes J and its gradient (2 solves per deployment); one that computed
            # J alone where the step is rejected would save one solve per deployment per rejection
            nd = len(inv.used)
            trials = np.diff(inv.solves_history) // (2 * nd)
            lean = inv.solves_history - np.concatenate([[0], np.cumsum(nd * (trials - 1))])
            out["J-only trials"] = [int(lean[k[0]]) if k.size else None for k in reached]
    return out


def main(argv=None):
    import argparse

    from rich.console import Console
    from rich.table import Table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=SCENARIOS, help="adr-* scenarios to reproduce")
    ap.add_argument("--seeds", nargs="+", type=int, help="seeds to run each scenario with (default: its own)")
    ap.add_argument("--optimizer", choices=get_args(PdeOptimizer),
                    help="override the scenarios' optimiser (default: theirs, L-BFGS-B)")
    ap.add_argument("--starts", nargs="+", choices=get_args(PdeStart),
                    help="override the scenarios' initial guesses (default: theirs, tube and empty)")
    ap.add_argument("--discrepancy", type=float, metavar="TAU",
                    help="override the scenarios' discrepancy stop (default: theirs, 0 = run to convergence)")
    ap.add_argument("--indicator-tolerance", type=float, metavar="TOL",
                    help="override the scenarios' indicator tolerance (default: theirs, 1.5; 0 = the lowest-J level of K)")
    ap.add_argument("--indicator-perimeter", choices=get_args(PdePerimeter),
                    help="override the scenarios' boundary length for the indicator (default: theirs, axis)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at a time (processes; default 1)")
    ap.add_argument("--keep", metavar="DIR", help="keep each run's folder (K.npz, figures) under DIR")
    ap.add_argument("--no-cost", action="store_true", help="skip the gradient cost and the optimiser comparison")
    ap.add_argument("--candidates", nargs=2, metavar=("SCENARIO", "SEED"),
                    help="only: every candidate indicator map of one run, its fit and IoU (candidate_fit)")
    args = ap.parse_args(argv)
    if args.candidates:
        c = candidate_fit(args.candidates[0], int(args.candidates[1]))
        f, tol = c["fits"], c["tolerance"]
        low = f[np.argmin(f[:, 0])]
        print(f"{args.candidates[0]}, seed {args.candidates[1]}: {len(f)} distinct level sets of K and the iterates; "
              f"the true feature J = {c['truth']:.2f} delta^2")
        print(f"  lowest J: {low[0]:.2f} delta^2, IoU {low[1]:.3f}")
        for cap in (1.0, tol):
            fit = f[f[:, 0] <= cap]
            if len(fit):
                print(f"  J <= {cap:g} delta^2: {len(fit)} maps, IoU {fit[:, 1].min():.3f}-{fit[:, 1].max():.3f}")
        for metric, k in c["kept"].items():
            print(f"  kept (shortest boundary by {metric} within {tol:g} delta^2): J = {k['fit']:.2f} delta^2, "
                  f"IoU {k['iou']:.3f}; choosing it took {k['s']:.1f} s, {k['solves']} PDE solves "
                  f"(the inversion: {c['inversion_solves']})")
        return
    t = Table(title=f"chapter 3: feature maps by ADR inversion ({args.optimizer or 'scenario optimiser'})")
    for col in ("scenario", "seed", "deployments used", "IoU K>=0.5", "IoU indic.", "level",
                "J final / J initial", "J truth / J initial", "J final / noise", "J truth / noise",
                "start", "J tube / J empty", "iterations", "PDE solves", "wall (s)"):
        t.add_column(col, justify="right")
    rows = reproduction(args.scenarios, args.seeds, args.optimizer, args.starts, args.keep, args.discrepancy,
                        args.jobs, args.indicator_tolerance, args.indicator_perimeter)
    for r in rows:
        by = r["objective_by_start"]
        t.add_row(r["scenario"], str(r["seed"]), f"{r['deployments_used']}/{r['deployments']}", f"{r['iou']:.3f}",
                  f"{r['indicator_iou']:.3f}",
                  f"{r['indicator_threshold']:.2f} " + ("K" if r["indicator_source"] == "final" else
                                                        f"it {r['indicator_source']}"),
                  f"{r['objective_final'] / r['objective_initial']:.4f}",
                  f"{r['objective_truth'] / r['objective_initial']:.4f}",
                  f"{r['objective_final'] / r['objective_noise']:.2f}",
                  f"{r['objective_truth'] / r['objective_noise']:.2f}", r["start"],
                  f"{by['tube'] / by['empty']:.3g}" if {"tube", "empty"} <= set(by) else "-",
                  str(r["iterations"]), str(r["pde_solves"]),
                  f"{r['wall_s']:.1f}")
    Console(width=230).print(t)
    for key, label in (("iou", "K >= 0.5"), ("indicator_iou", "indicator")):
        for seed in sorted({r["seed"] for r in rows}):
            for finding, holds in findings([r for r in rows if r["seed"] == seed], key).items():
                print(f"seed {seed}, IoU of {label}: {finding}: {'holds' if holds else 'does NOT hold'}")
        if args.seeds:
            for name in args.scenarios:
                v = np.array([r[key] for r in rows if r["scenario"] == name])
                print(f"{name}: IoU of {label} min {v.min():.3f}, mean {v.mean():.3f}, max {v.max():.3f} "
                      f"over seeds {args.seeds}")
    if args.no_cost:
        return
    with tempfile.TemporaryDirectory() as tmp:
        from swarmmap.cli import main as cli

        t0 = time.perf_counter()
        cli(["-q", "pde", "adr-center-square-8", "--out", f"{tmp}/run"])
        print(f"swarmmap pde adr-center-square-8 end to end: {time.perf_counter() - t0:.1f} s (goal under 30 s)")
    t_fused, t_all, t_checkpoints, t_sparse, diff = sweep_speed()
    print(f"one forward + one adjoint sweep on 51 x 51: fused {t_fused * 1e3:.2f} ms as the model chooses "
          f"({t_all * 1e3:.2f} ms keeping every state, {t_checkpoints * 1e3:.2f} ms keeping checkpoints), "
          f"sparse-matrix step loop {t_sparse * 1e3:.1f} ms ({t_sparse / t_fused:.1f}x; goal >= 10x); gradients "
          f"differ by {diff:.1e} (relative)")
    ratio, t_f = gradient_cost()
    print(f"one gradient = {ratio:.2f} forward solves (one forward solve on 51 x 51: {t_f * 1e3:.1f} ms); goal <= 3")
    o = optimisers()
    pg = o["projected-gradient"]
    print("adr-triangle, 400 iterations each: J / J0 = "
          + ", ".join(f"{o[m]['final']:.2e} after {o[m]['solves']} PDE solves ({m})" for m in get_args(PdeOptimizer)))
    for q, a, b, c in zip(TARGETS, o["l-bfgs-b"]["solves_to"], pg["solves_to"], o["J-only trials"]):
        ratio = f"{b / a:.1f}x" if a and b else (f"> {pg['solves'] / a:.1f}x" if a else "n/a")
        pgd = str(b) if b else f"not reached in {pg['solves']}"
        lean = f", {c / a:.1f}x against {c} with J-only trial steps" if a and c else ""
        print(f"  to J / J0 = {q:g}: L-BFGS-B {a} PDE solves, projected gradient {pgd}; "
              f"L-BFGS-B uses {ratio} fewer{lean} (goal: >= 5x)")


if __name__ == "__main__":
    main()
