"""Chapter 7's radio budget: what each broadcast range buys in coverage and consensus, against the bytes it costs.

Reads a ``ch7-communication`` sweep's results (``swarmmap sweep ch7-communication --out DIR``; its
``--reduced`` form is ``runs/reproduce/ch7-communication`` after ``make reproduce``). Per strategy,
exchange period and broadcast range: the medians over the seeds (with their 25/75 % quantiles) of
the bytes exchanged per robot per second (the encoding is ``summary.explore.bytes_encoding``), the
union coverage at the end and the consensus spread (1 - the smallest normalised 2-norm of P over
the robots, Fig. 7.11a), printed as a table and drawn as ``--figure`` (coverage and spread against
bytes, each point labelled with its range): the figure a user reads to choose a radio.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

X = "summary.explore.bytes_per_robot_s"
YS = {"summary.explore.coverage_union_final": "union coverage at the end",
      "summary.explore.consensus_spread": "consensus spread (1 - min normalised 2-norm)"}
RANGE, PERIOD, STRATEGY = ("param.communication.broadcast_range_m", "param.communication.exchange_every_s",
                           "param.exploration.strategy")


def budget(rows: list[dict]) -> dict:
    """{(strategy, period): {range: {column: (median, q25, q75, values)}}} over the rows' seeds (NaN
    and 0 values where none has the column)."""
    out: dict = {}
    for key in sorted({(r[STRATEGY], r[PERIOD]) for r in rows}):
        sub = [r for r in rows if (r[STRATEGY], r[PERIOD]) == key]
        out[key] = {}
        for rng in sorted({r[RANGE] for r in sub}):
            vals = {c: np.array([r[c] for r in sub if r[RANGE] == rng and r.get(c) is not None], float)
                    for c in (X, *YS)}
            out[key][rng] = {c: (float(np.median(v)), float(np.quantile(v, 0.25)), float(np.quantile(v, 0.75)), len(v))
                             if len(v) else (float("nan"),) * 3 + (0,) for c, v in vals.items()}
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", default="runs/reproduce/ch7-communication", help="the sweep's folder")
    ap.add_argument("--figure", default=None, help="write the figure here (PNG)")
    args = ap.parse_args(argv)
    from swarmmap.sweep.results import ok_rows

    table = budget(ok_rows(Path(args.sweep)))
    print("| strategy | exchange every (s) | range (m) | seeds | bytes per robot per s | union coverage | consensus spread |")
    print("|---|---|---|---|---|---|---|")
    for (strategy, period), by_range in table.items():
        for rng, v in by_range.items():
            cells = [f"{v[c][0]:.3g} ({v[c][1]:.3g}-{v[c][2]:.3g})" for c in (X, *YS)]
            print(f"| {strategy} | {period:g} | {rng:g} | {v[X][3]} | " + " | ".join(cells) + " |")
    if args.figure:
        from swarmmap import viz
        from swarmmap.io import atomic

        groups = {}
        for (strategy, period), by_range in table.items():
            ranges = list(by_range)
            g = {"x": [by_range[r][X][0] for r in ranges], "x_q": [[by_range[r][X][q] for r in ranges] for q in (1, 2)],
                 "notes": [f"{r:g} m" for r in ranges]}
            for c in YS:
                g[c] = ([by_range[r][c][0] for r in ranges], [[by_range[r][c][q] for r in ranges] for q in (1, 2)])
            groups[f"{strategy}, every {period:g} s"] = g
        fig = viz.tradeoff_figure(groups, x_label="bytes exchanged per robot per second", panels=YS)
        atomic.write_png(Path(args.figure), fig)
        print(f"wrote {args.figure}")
    return table


if __name__ == "__main__":
    main()
