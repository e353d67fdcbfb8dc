"""Chapter 7 at the thesis's size: Figs. 7.4 and 7.8-7.11 (Lévy, information-driven Lévy and frontier).

1. Figs. 7.8-7.9: the cave (16 m x 16 m, 5 robots, 1200 s), the Autonomy Lab (40 m x 30 m, 20
   robots, 900 s) and the plain box (16 m x 16 m, 5 robots, 1200 s), every strategy, several seeds:
   median and 25/75 % quantiles of the swarm's coverage and of the robots' mean map entropy against
   time, the time to 90 % coverage and the misclassified share of the observed cells, in the thesis's
   model and (``--full``) in log-odds.
2. Fig. 7.11a: the normalised 2-norms of 50 robots' maps on Freiburg (90 m x 80 m) after the run.
3. Fig. 7.11b: coverage against swarm size 10-50 on Freiburg, at the end and at 1/6 and 1/3 of the
   run (every size covers Freiburg within the hour), and the time to 99 % coverage.
4. Figs. 7.4 and 7.10: the cave's final map, its cubical barcode and its Betti numbers against the truth.

The thesis's floor plans are Stage's bitmaps in ``../shared/data/stage_bitmaps``; where that folder
is absent the generated built-ins of the same sizes stand in (``cave-16m``, ``office-40x30m``, and a
90 m x 80 m generated office for Freiburg). The default is the reduced form of ``make bench`` (3
seeds, the thesis's model, Freiburg for 600 s); ``--full`` is the thesis's (10 seeds, both models,
Freiburg for 3600 s); ``--freiburg`` runs Fig. 7.11 alone; ``--figures DIR`` writes the figures.
``--consensus R [R ...] [--seeds S ...]`` runs only Fig. 7.11a, once per broadcast range R (m; the
thesis gives none, the default is 2 m) and seed, and says why the norms differ: how many distinct
maps the swarm holds (robots whose maps have met share one) and the spread of the robots' own
coverage.
"""
from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from swarmmap import domains as dm
from swarmmap.explore import CommunicationConfig, ExplorationConfig, explore
from swarmmap.explore.occupancy import OccupancyConfig
from swarmmap.maps.topology import count_features, occupancy_persistence

STAGE = Path(__file__).resolve().parents[2] / "shared" / "data" / "stage_bitmaps"
STRATEGIES = ("levy", "mi-levy", "frontier")


def environment(name: str):
    """The domain of a thesis environment: Stage's bitmap where present, else the generated stand-in."""
    from swarmmap.domains.sources import load_domain

    stage = {"cave": ("cave.png", (16.0, 16.0)), "autolab": ("autolab.png", (40.0, 30.0)),
             "freiburg": ("frieburg.png", (90.0, 80.0))}
    if name == "plain":
        return dm.builtin("plain-16m"), "built-in"
    file, size = stage[name]
    if (STAGE / file).is_file():
        return load_domain(STAGE / file, size_m=size), "Stage"
    if name == "freiburg":
        return dm.generate("office", seed=1, size_m=size), "generated"
    return dm.builtin({"cave": "cave-16m", "autolab": "office-40x30m"}[name]), "generated"


CASES = {"cave": (5, 1200.0), "autolab": (20, 900.0), "plain": (5, 1200.0)}
FIG_711B_AT = (1 / 6, 1 / 3, 1.0)  # Fig. 7.11b's coverage at these fractions of the Freiburg run


def _first_time(r, share: float) -> float | None:
    """The first recorded time (s) at which the swarm's coverage reaches ``share``; None if never."""
    reached = np.flatnonzero(r.coverage_union >= share)
    return float(r.times_s[reached[0]]) if reached.size else None


def _run(args):
    env, strategy, model, seed, robots, duration, resolution, *rest = args
    broadcast_m = rest[0] if rest else CommunicationConfig().broadcast_range_m
    d, _ = environment(env)
    t0 = time.perf_counter()
    r = explore(d, exploration=ExplorationConfig(robots=robots, duration_s=duration, strategy=strategy),
                occupancy=OccupancyConfig(model=model, resolution_m=resolution),
                communication=CommunicationConfig(broadcast_range_m=broadcast_m), rng=np.random.default_rng([seed, 7]))
    norms = r.consensus_spread()
    return {"env": env, "strategy": strategy, "model": model, "seed": seed, "robots": robots, "t": r.times_s,
            "coverage": r.coverage_union, "entropy": r.entropy_bits.mean(axis=1),
            "misclassified": float(np.nanmean(r.misclassified[-1])),
            "t90": _first_time(r, 0.9), "t99": _first_time(r, 0.99), "norms": norms,
            "own_coverage": r.coverage[-1], "exchanges": r.exchanges,
            "distinct_maps": len({m.occupancy()[0].tobytes() for m in r.maps}) if robots == 50 else None,
            "wall_s": time.perf_counter() - t0, "map": r.maps[0].occupancy() if env == "cave" and seed == 0 else None}


def runs(jobs: list[tuple], workers: int) -> list[dict]:
    if workers <= 1:
        return [_run(j) for j in jobs]
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:  # numba threads: no fork
        return list(pool.map(_run, jobs))


def _q(values) -> str:
    v = np.asarray([x for x in values if x is not None], float)
    if not v.size:
        return "never"
    q25, q50, q75 = np.quantile(v, [0.25, 0.5, 0.75])
    return f"{q50:.3g} [{q25:.3g}, {q75:.3g}]"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the thesis's form: 10 seeds, both models, Freiburg 3600 s")
    ap.add_argument("--workers", type=int, default=2, help="processes")
    ap.add_argument("--figures", metavar="DIR", help="write the figures here")
    ap.add_argument("--consensus", type=float, nargs="+", metavar="R",
                    help="only Fig. 7.11a, at these broadcast ranges (m)")
    ap.add_argument("--seconds", type=float, default=3600.0, help="--consensus: the run's duration, s")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="--consensus: the seeds (default 0)")
    ap.add_argument("--freiburg", action="store_true", help="only Fig. 7.11 (a and b) on Freiburg")
    args = ap.parse_args(argv)
    if args.consensus:
        return consensus(args.consensus, args.seconds, args.workers, seeds=args.seeds)
    seeds = range(10 if args.full else 3)
    models = ("thesis", "log-odds") if args.full else ("thesis",)
    freiburg_s = 3600.0 if args.full else 600.0
    t_all = time.perf_counter()
    jobs = [(env, s, m, seed, n, T, 0.05) for env, (n, T) in CASES.items() for s in STRATEGIES for m in models
            for seed in seeds]
    rows = [] if args.freiburg else runs(jobs, args.workers)
    if rows:
        small_domains(rows, models)
    big = swarm_sizes(freiburg_s, range(3) if args.full else range(1), args.workers)
    if rows:  # Figs. 7.4 and 7.10 on the cave
        cave = [r for r in rows if r["env"] == "cave" and r["seed"] == 0 and r["model"] == "thesis"]
        truth = environment("cave")[0].topology()
        for r in cave:
            p, obs = r["map"]
            c = count_features(occupancy_persistence(p, obs))
            print(f"Fig. 7.10 cave, {r['strategy']}, seed 0: barcode b0={c.betti0} b1={c.betti1} at threshold "
                  f"{c.delta_opt:.3g} (truth b0={truth.betti0} b1={truth.betti1})")
    if args.figures:
        from swarmmap.io.atomic import write_png
        from figures import exploration_study_figures

        out = Path(args.figures)
        out.mkdir(parents=True, exist_ok=True)
        for name, fig in exploration_study_figures(rows, big, environment("cave")[0],
                                                   coverage_at=FIG_711B_AT).items():
            write_png(out / name, fig)
    print(f"{len(rows) + len(big)} runs in {time.perf_counter() - t_all:.0f} s ({args.workers} processes)")


def small_domains(rows: list[dict], models) -> None:
    """Figs. 7.8-7.9: the table over seeds and MI-Lévy against Lévy at every recorded time."""
    from rich.console import Console
    from rich.table import Table

    console = Console(width=170)
    t = Table(title="Figs. 7.8-7.9: median [25 %, 75 %] over seeds")
    for col in ("environment", "model", "strategy", "coverage at 1/4 T", "at 1/2 T", "at T", "entropy at 1/2 T (kbit)",
                "at T (kbit)", "time to 90 % (s)", "misclassified at T", "wall s/run"):
        t.add_column(col, justify="right")
    for env in CASES:
        for m in models:
            for s in STRATEGIES:
                sub = [r for r in rows if r["env"] == env and r["model"] == m and r["strategy"] == s]
                at = [len(sub[0]["t"]) // 4, len(sub[0]["t"]) // 2, -1]
                t.add_row(f"{env} ({environment(env)[1]})", m, s, *[_q([r["coverage"][k] for r in sub]) for k in at],
                          *[_q([r["entropy"][k] / 1e3 for r in sub]) for k in at[1:]], _q([r["t90"] for r in sub]),
                          _q([r["misclassified"] for r in sub]), f"{np.mean([r['wall_s'] for r in sub]):.0f}")
    console.print(t)
    # mi-levy against levy at every recorded time (the acceptance of Figs. 7.8-7.9)
    for env in CASES:
        med = {s: (np.median([r["entropy"] for r in rows if r["env"] == env and r["model"] == "thesis"
                              and r["strategy"] == s], axis=0),
                   np.median([r["coverage"] for r in rows if r["env"] == env and r["model"] == "thesis"
                              and r["strategy"] == s], axis=0)) for s in STRATEGIES}
        lower = np.mean(med["mi-levy"][0][1:] < med["levy"][0][1:])
        higher = np.mean(med["mi-levy"][1][1:] >= med["levy"][1][1:])
        print(f"{env}: mi-levy's median entropy below levy's at {lower:.0%} of the recorded times, its median "
              f"coverage at least levy's at {higher:.0%}")


def swarm_sizes(freiburg_s: float, seeds, workers: int) -> list[dict]:
    """Fig. 7.11 on Freiburg: 10-50 robots for ``freiburg_s``; prints the 50 robots' norms (7.11a)
    and coverage against swarm size (7.11b)."""
    source = environment("freiburg")[1]
    sizes = (10, 20, 30, 40, 50)
    big = runs([("freiburg", "mi-levy", "thesis", seed, n, freiburg_s, 0.1) for n in sizes for seed in seeds], workers)
    fifty = [r for r in big if r["robots"] == 50][0]
    print(f"Fig. 7.11a ({source} Freiburg, 50 robots, mi-levy, {freiburg_s:g} s): normalised map norms from "
          f"{fifty['norms'].min():.4f} to 1 (spread {1 - fifty['norms'].min():.2%}); coverage {fifty['coverage'][-1]:.3f}; "
          f"{fifty['wall_s']:.0f} s, {freiburg_s / fifty['wall_s']:.0f}x real time")
    for at in FIG_711B_AT:  # the swarm covers Freiburg within the hour: earlier times show the growth
        k = min(int(np.searchsorted(fifty["t"], at * freiburg_s)), len(fifty["t"]) - 1)
        print(f"Fig. 7.11b coverage at {fifty['t'][k]:g} s against swarm size: " + ", ".join(
            f"{n}: {_q([r['coverage'][k] for r in big if r['robots'] == n])}" for n in sizes))
    print("Fig. 7.11b time to 99 % coverage (s) against swarm size: " + ", ".join(
        f"{n}: {_q([r['t99'] for r in big if r['robots'] == n])}" for n in sizes))
    return big


def consensus(ranges, duration_s: float, workers: int, *, seeds=(0,)) -> list[dict]:
    """Fig. 7.11a (50 robots, mi-levy, the thesis's model, Freiburg) at each broadcast range and seed."""
    source = environment("freiburg")[1]
    cases = [(b, seed) for b in ranges for seed in seeds]
    rows = runs([("freiburg", "mi-levy", "thesis", seed, 50, duration_s, 0.1, b) for b, seed in cases], workers)
    for (b, seed), r in zip(cases, rows):
        own = r["own_coverage"]
        print(f"Fig. 7.11a ({source} Freiburg, 50 robots, mi-levy, {duration_s:g} s, broadcast range {b:g} m, seed {seed}): "
              f"normalised map norms from {r['norms'].min():.4f} to 1 (spread {1 - r['norms'].min():.2%}); "
              f"{r['distinct_maps']} distinct maps; the robots' own coverage {own.min():.3f}-{own.max():.3f} "
              f"(the swarm's {r['coverage'][-1]:.3f}); {r['exchanges']} exchanges; {r['wall_s']:.0f} s")
    return rows


if __name__ == "__main__":
    main()
