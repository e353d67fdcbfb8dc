"""The thesis's parameter studies, reduced (``make reproduce``): every built-in sweep's ``[reduced]``
form on a 2-worker Dask ``LocalCluster``, and ``docs/reproduction.md``: each study's plots beside
the thesis's stated result, whether our trend matches it (measured from ``results.parquet`` here,
never typed in), the reduced run's size and time, and the full-size command.

    python studies/reproduce.py [--out runs/reproduce] [--workers 2] [--only NAME ...] [--full]

``--full`` runs the full sweeps instead (hours; see the table of times in the page).
"""
from __future__ import annotations

import argparse
import datetime
import json
import platform
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
from scipy import stats

from swarmmap.sweep import builtin_sweeps, load_sweep, ok_rows, run_sweep, sweep_description, trials

ROOT = Path(__file__).resolve().parents[1]


def _by(rows, key, value):
    """{value of ``key``: [``value`` of each row]} over the rows where ``value`` is known."""
    out: dict = {}
    for r in rows:
        if r.get(value) is not None:
            out.setdefault(r[key], []).append(float(r[value]))
    return dict(sorted(out.items()))


def _trend(rows, x, y) -> tuple[float, float, str]:
    """Spearman's rho between ``x`` and ``y`` over the trials, its p-value (NaN where y is constant)
    and the means per x as text."""
    pairs = [(float(r[x]), float(r[y])) for r in rows if r.get(y) is not None]
    xs, ys = zip(*pairs)
    rho, p = (stats.spearmanr(xs, ys) if len(set(xs)) > 1 and len(set(ys)) > 1 else (float("nan"), float("nan")))
    means = ", ".join(f"{k:g}: {np.mean(v):.3g}" for k, v in _by(rows, x, y).items())
    return float(rho), float(p), means


def _rises(rho: float, p: float) -> bool:
    return rho > 0 and p < 0.05


def _falls(rho: float, p: float) -> bool:
    return rho < 0 and p < 0.05


def _flat(rho: float, p: float) -> bool:
    return not p < 0.05  # no significant trend (NaN: constant)


def _share(rows, good, pred) -> tuple[float, int]:
    """The share of the rows satisfying ``pred`` for which ``good`` (a column or a function) holds, and their number."""
    sel = [r for r in rows if pred(r)]
    ok = [bool(good(r) if callable(good) else r[good]) for r in sel]
    return (float(np.mean(ok)) if ok else float("nan")), len(sel)


def _correct_features(r) -> bool:
    return r["summary.rips.betti1"] == r["summary.truth.betti1"]


def check_4_11(rows):
    late, n_late = _share(rows, _correct_features, lambda r: r["param.swarm.duration_s"] >= 100)
    early, n_early = _share(rows, _correct_features, lambda r: r["param.swarm.duration_s"] < 100)
    return ("the correct number of features in every domain for T >= 100 s",
            f"b1 correct in {late:.0%} of the {n_late} trials with T >= 100 s, {early:.0%} of the {n_early} with "
            f"T < 100 s", late >= 0.9)


def check_4_12(rows):
    big, n_big = _share(rows, "summary.rips.correct", lambda r: r["param.swarm.robots"] >= 30)
    small, n_small = _share(rows, "summary.rips.correct", lambda r: r["param.swarm.robots"] < 30)
    return ("components and features counted correctly for N >= 30",
            f"(b0, b1) correct in {big:.0%} of the {n_big} trials with N >= 30, {small:.0%} of the {n_small} "
            f"with N < 30", big >= 0.9)


def _threshold_error_success(rows, x):
    t, e, c = (_trend(rows, x, f"summary.{y}") for y in ("metric.threshold", "metric.mae", "topology.correct"))
    text = (f"threshold: {t[2]} (Spearman rho {t[0]:+.2f}, p {t[1]:.2g}); MAE: {e[2]} (rho {e[0]:+.2f}, p {e[1]:.2g}); "
            f"success rate: {c[2]}" + (f" (rho {c[0]:+.2f}, p {c[1]:.2g})" if c[0] == c[0] else ""))
    success_ok = _rises(*c[:2]) or min(np.mean(v) for v in _by(rows, x, "summary.topology.correct").values()) == 1.0
    return text, t, e, success_ok


def check_6_9(rows):
    text, t, e, success_ok = _threshold_error_success(rows, "param.swarm.robots")
    return ("the threshold and the success rate rise with N; the MAE hardly varies with N at T = 300 s", text,
            _rises(*t[:2]) and _flat(*e[:2]) and success_ok)


def check_6_10(rows):
    text, t, e, success_ok = _threshold_error_success(rows, "param.swarm.duration_s")
    return ("the threshold and the success rate rise with T; the MAE falls with T", text,
            _rises(*t[:2]) and _falls(*e[:2]) and success_ok)


def check_6_11(rows):
    rho, p, means = _trend(rows, "param.swarm.robots", "summary.metric.mae")
    return ("at the short T = 160 s the MAE falls as N rises", f"MAE by N: {means} (Spearman rho {rho:+.2f}, p {p:.2g})",
            _falls(rho, p))


def check_6_12(rows):
    per = _by(rows, "param.domain.builtin", "summary.metric.mae")
    half = {k: 1.96 * np.std(v, ddof=1) / np.sqrt(len(v)) for k, v in per.items()}
    worst = max(np.mean(v) for v in per.values())
    return ("the mean MAE of each domain lies between 5 % and 8 %, with small error bars (checked: at most 8 %)",
            "MAE by domain: " + ", ".join(f"{k}: {np.mean(v):.3f} +- {half[k]:.3f}" for k, v in per.items()),
            worst <= 0.08)


def check_6_15(rows):
    rho, p, means = _trend(rows, "param.localization.rssi_std", "summary.metric.mae")
    worst = max(np.mean(v) for v in _by(rows, "param.localization.rssi_std", "summary.metric.mae").values())
    return ("the map stays accurate when the signal noise departs from the filter's N_S (checked: MAE at most 8 %)",
            f"MAE by rssi_std: {means} (Spearman rho {rho:+.2f}, p {p:.2g})", worst <= 0.08)


def _curves(rows, env, strategy, y):
    sub = [r for r in rows if r["param.domain.builtin"] == env and r["param.exploration.strategy"] == strategy]
    n = min(len(r[y]) for r in sub)
    return np.median(np.array([r[y][:n] for r in sub], float), axis=0)


def check_7_8(rows):
    envs = sorted({r["param.domain.builtin"] for r in rows})
    parts, ok = [], True
    for env in envs:
        e = {s: _curves(rows, env, s, "summary.explore.series.entropy_bits") for s in ("levy", "mi-levy")}
        c = {s: _curves(rows, env, s, "summary.explore.series.coverage_union") for s in ("levy", "mi-levy")}
        n = min(len(e["levy"]), len(e["mi-levy"]))
        below = float(np.mean(e["mi-levy"][1:n] < e["levy"][1:n]))
        above = float(np.mean(c["mi-levy"][1:n] >= c["levy"][1:n]))
        parts.append(f"{env}: mi-levy's median entropy below levy's at {below:.0%} of the times, its median "
                     f"coverage at least levy's at {above:.0%}")
        ok &= below >= 0.5
    return ("the information-driven walk lowers the entropy faster and covers at least as much (Figs. 7.8-7.9), "
            "least clearly in the small cave and plain", "; ".join(parts), ok)


def check_7_11b(rows):
    rho, p, means = _trend(rows, "param.exploration.robots", "summary.explore.coverage_union_final")
    return ("the coverage rises with the swarm size", f"coverage by N: {means} (Spearman rho {rho:+.2f}, p {p:.2g})",
            _rises(rho, p))


def _bed_rank(rows, strategy, generator) -> tuple[float, float]:
    """(the median time to 90 % coverage, s, a run that never got there counting as later than every
    run that did: inf; the median final union coverage) of a strategy's runs in one family."""
    sub = [r for r in rows if r["param.exploration.strategy"] == strategy and r["param.domain.generator"] == generator]
    t = [r.get("summary.explore.time_to_90pct_coverage_s") for r in sub]
    return (float(np.median([np.inf if v is None or v != v else v for v in t])),
            float(np.median([r["summary.explore.coverage_union_final"] for r in sub])))


def check_frontier_bed(rows):
    families = sorted({r["param.domain.generator"] for r in rows})
    strategies = ("levy", "mi-levy", "frontier-nearest", "frontier-coordinated", "frontier-cost")
    parts, ok = [], True
    for g in families:
        rank = {s: _bed_rank(rows, s, g) for s in strategies}
        first = min(rank, key=lambda s: (rank[s][0], -rank[s][1]))  # earliest to 90 %, then most covered
        parts.append(f"{g}: median time to 90 % / final coverage " + ", ".join(
            f"{s} {'never' if np.isinf(t) else f'{t:.0f} s'} / {c:.3f}" for s, (t, c) in rank.items()) + f" (first: {first})")
        t_c, c_c = rank["frontier-coordinated"]
        t_n, c_n = rank["frontier-nearest"]
        ok &= (t_c, -c_c) <= (t_n, -c_n)
    return ("coordinated frontiers reach 90 % coverage no later than the nearest frontier (or, where neither does, "
            "cover at least as much; issue 39's bed)", "; ".join(parts), ok)


def check_communication(rows):
    parts, ok = [], True
    for strategy in sorted({r["param.exploration.strategy"] for r in rows}):
        sub = [r for r in rows if r["param.exploration.strategy"] == strategy]
        rho_s, p_s, spread = _trend(sub, "param.communication.broadcast_range_m", "summary.explore.consensus_spread")
        rho_b, p_b, sent = _trend(sub, "param.communication.broadcast_range_m", "summary.explore.bytes_per_robot_s")
        _, _, cover = _trend(sub, "param.communication.broadcast_range_m", "summary.explore.coverage_union_final")
        parts.append(f"{strategy}: consensus spread by range {spread} (rho {rho_s:+.2f}, p {p_s:.2g}); bytes per robot "
                     f"per s {sent} (rho {rho_b:+.2f}, p {p_b:.2g}); coverage {cover}")
        ok &= rho_s < 0 and rho_b > 0
    return ("a longer broadcast range lowers the consensus spread and costs more bytes (issue 39's radio budget)",
            "; ".join(parts), ok)


CHECKS = {"fig4-11-duration": check_4_11, "fig4-12-robots": check_4_12, "fig6-9-robots": check_6_9,
          "fig6-10-duration": check_6_10, "fig6-11-robots": check_6_11, "fig6-12-domains": check_6_12,
          "fig6-15-noise": check_6_15, "fig7-8-strategies": check_7_8, "fig7-11b-robots": check_7_11b,
          "ch7-frontier-bed": check_frontier_bed, "ch7-communication": check_communication}


def _duration(t) -> float:
    return float(next((v for k, v in t.params.items() if k.endswith("duration_s")), 1.0))


def _scaled_trials(full, reduced) -> tuple[int, float]:
    """The full sweep's trials, and its simulated time over the reduced one's per trial (the factor
    of the full size's time estimate)."""
    big, small = trials(full), trials(reduced)
    return len(big), float(np.mean([_duration(t) for t in big]) / np.mean([_duration(t) for t in small]))


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "reproduce")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", nargs="*", default=None, help="these built-in sweeps only")
    ap.add_argument("--full", action="store_true", help="the full sweeps instead of the reduced ones")
    ap.add_argument("--doc", type=Path, default=ROOT / "docs" / "reproduction.md")
    args = ap.parse_args(argv)
    names = [n for n in builtin_sweeps() if args.only is None or n in args.only]
    figures = args.doc.parent / "figures" / args.doc.stem
    figures.mkdir(parents=True, exist_ok=True)
    sections, t_all = [], time.perf_counter()
    for name in sorted(names, key=lambda n: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", n)]):
        sweep = load_sweep(name, reduced=not args.full)
        out = args.out / name
        before = len(list((out / "trials").glob("*.json"))) if (out / "trials").is_dir() else 0
        t0 = time.perf_counter()
        summary = run_sweep(sweep, out, workers=args.workers)
        wall = time.perf_counter() - t0
        walls = out / "reproduce_wall.json"  # the wall time of the run that did the trials, kept for reruns
        if before == 0 or not walls.is_file():
            walls.write_text(json.dumps({"wall_s": wall, "resumed": before > 0}))
        else:
            wall = json.loads(walls.read_text())["wall_s"] + (wall if before < summary["trials"] else 0.0)
        rows = ok_rows(out)
        claim, measured, ok = CHECKS[name](rows)
        pngs = sorted((out / "figures").glob("plot*.png"))
        for p in pngs:
            shutil.copyfile(p, figures / f"{name}_{p.name}")
        mean_trial = float(np.mean([r["wall_s"] for r in rows])) if rows else float("nan")
        busy = float(sum(r["wall_s"] for r in rows))  # the trials' own times: kept when a rerun resumes
        full = _scaled_trials(load_sweep(name), sweep)
        print(f"{name}: {summary['completed']}/{summary['trials']} trials in {wall:.0f} s; "
              f"{'matches' if ok else 'does NOT match'}: {measured}")
        sections.append((name, sweep_description(name), claim, measured, ok, summary, busy, mean_trial, full,
                         [f"figures/{args.doc.stem}/{name}_{p.name}" for p in pngs], wall))
    total = time.perf_counter() - t_all
    lines = ["# Reproduction of the thesis's parameter studies", "",
             f"Generated by `{'make reproduce' if not args.full else 'python studies/reproduce.py --full'}` "
             f"(`studies/reproduce.py`) on {datetime.date.today()}, commit {_commit()}, "
             f"{platform.machine()} with {args.workers} Dask workers: {len(sections)} studies, {total / 60:.1f} min in this invocation (a rerun "
             "skips the trials already done; \"wall\" is the time of the runs that did a study's trials, "
             "\"trial time\" the sum of the trials' own wall times). "
             + ("Each study ran its built-in sweep's `[reduced]` form (fewer seeds, and fewer points where "
                "stated in the sweep file); the verdicts are this run's, on so few seeds that a close "
                "trend can flip." if not args.full else "Each study ran at full size.")
             + " A rise or a fall is a Spearman correlation over the trials with p < 0.05; \"hardly varies\" is "
             "one with p >= 0.05.",
             "The environments of chapter 7 are the generated stand-ins (`cave-16m`, `office-40x30m`, "
             "`plain-16m`, and a generated 90 m x 80 m office for Freiburg), not Stage's bitmaps; "
             "`studies/reproduce_ch7.py` runs those where `../shared/data` has them.", "",
             "| study | thesis | ours | matches | trials | trial time | wall |", "|---|---|---|---|---|---|---|"]
    for name, title, claim, measured, ok, summary, busy, _, _, _, wall in sections:
        lines.append(f"| [{name}](#{name}) | {claim} | {measured} | {'yes' if ok else '**no**'} | "
                     f"{summary['completed']}/{summary['trials']} | {busy:.0f} s | {wall:.0f} s |")
    if not args.full:
        lines += ["", "Full size: `swarmmap sweep NAME --out sweeps/NAME --workers 2`. Its time below is an "
                  "estimate, not a measurement: the full sweep's trials times the reduced run's mean trial time, "
                  "scaled by the ratio of their mean simulated durations, over the workers. "
                  "[reproduction-full.md](reproduction-full.md) has the full sweeps that were run, with their times."]
    for name, title, claim, measured, ok, summary, busy, mean_trial, full, pngs, wall in sections:
        lines += ["", f"## {name}", "", title, "", f"* Thesis: {claim}.", f"* Ours: {measured}.",
                  f"* Trend matches: {'yes' if ok else 'no'}.",
                  f"* This run: `swarmmap sweep {name}{'' if args.full else ' --reduced'} --out DIR` ({summary['trials']} "
                  f"trials, {busy:.0f} s of trial time, {mean_trial:.1f} s per trial; {wall:.0f} s of wall time in this "
                  "invocation).",
                  *([] if args.full else [
                      f"* Full: `swarmmap sweep {name} --out DIR` ({full[0]} trials, about "
                      f"{full[0] * full[1] * mean_trial / max(args.workers, 1) / 60:.0f} min estimated on "
                      f"{args.workers} workers)."]), ""]
        lines += [f"![{name}]({p})" for p in pngs]
    args.doc.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.doc} ({total:.0f} s)")


if __name__ == "__main__":
    main()
