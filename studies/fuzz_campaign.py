"""The input contract over every mutation, in turn (a section of docs/accuracy.md).

Every one-key mutation of the four kinds' small bases (``tests/fuzzing.py``: each key of each
scenario class set to each odd value of its type and to values of other types) goes through
``swarmmap scenario check`` and, where it is accepted, through its command; then damaged logs
(every truncation point and a byte flipped at every tenth of a small CARMEN log and CSV, under
five ``--sigma-m`` values) through ``swarmmap import``. A mutation is run when its estimated work
is at most ``fuzzing.WORK_FACTOR`` times its base's; the larger ones (valid runs of minutes to
days) are counted as accepted and not run. It prints what each call ended in: a run
(exit 0, finite summary), a refusal (exit 2, one line naming the problem, nothing written) or a
breach of the contract (exit 1, a traceback, a raw warning, a NaN, a hang, a refusal that names
nothing), each breach with its case.

    python studies/fuzz_campaign.py [--limit N] [--no-runs]

``make accuracy`` (studies/run_all.py) puts its counts in docs/accuracy.md.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def scenario_cases():
    import fuzzing as fz

    for kind, cls in fz.KINDS.items():
        for key, tp in fz.keys(cls):
            for value in fz.values_for(tp):
                yield kind, key, value


def log_cases():
    from test_fuzz import LOGS

    for fmt, (name, make) in sorted(LOGS.items()):
        data = make()
        damaged = [data[:cut] for cut in range(0, len(data), max(1, len(data) // 40))]
        for k in range(10):
            flipped = bytearray(data)
            flipped[k * len(data) // 10] ^= 0xFF
            damaged.append(bytes(flipped))
        for d in damaged:
            for sigma in ("0.05", "-1", "0", "nan", "1e300"):
                yield fmt, name, d, sigma


def section(result: dict, argv: list[str]) -> str:
    """The campaign's counts as a section of docs/accuracy.md (a table, the slowest run, breaches)."""
    import fuzzing as fz

    c = result["counts"]
    runs = {k: v for k, v in c.items() if k.split()[0] in ("run", "pde", "field", "explore", "import")}
    lines = ["Every one-key mutation of the small bases of the four scenario kinds (`tests/fuzzing.py`: each key set "
             "to each odd value of its type and to values of other types) went through `swarmmap scenario check` and, "
             "where accepted and affordable, through its command; every damaged log (truncations and flipped bytes "
             "of a CARMEN log and a CSV, under five `--sigma-m` values) through `swarmmap import`. A breach is an "
             "exit 1, a traceback, a raw warning, a NaN in a summary, a run past its time limit, or a refusal that "
             "is not one line naming the problem or that left files behind.", "",
             "| what | count |", "|---|---|",
             f"| scenario mutations | {c.get('mutations', 0)} |",
             f"| refused by `scenario check` (exit 2, one line) | {c.get('check exit 2', 0)} |",
             f"| accepted by `scenario check` | {c.get('check exit 0', 0)} |",
             f"| accepted, not run (estimated work above {fz.WORK_FACTOR:g} x the base's) "
             f"| {c.get('accepted, not run (work above the campaign' + chr(39) + 's budget)', 0)} |"]
    lines += [f"| `swarmmap {k.split()[0]}` ended in exit {k.split()[-1]} | {v} |" for k, v in sorted(runs.items())]
    lines += [f"| damaged logs | {c.get('damaged logs', 0)} |",
              f"| **breaches of the contract** | **{c.get('breaches', 0)}** |", "",
              f"The slowest run took {result['slowest_run_s']:g} s ({result['slowest_run']}).", ""]
    if result["breaches"]:
        lines += ["Breaches:", ""] + [f"- {b}" for b in result["breaches"]] + [""]
    lines += ["The same contract is asserted by `tests/test_fuzz.py` (Hypothesis; a fast profile in `make test`, "
              "2,000 scenario mutations and 600 damaged logs in `make test-all`) and, case by case, by "
              "`tests/test_contract.py`."]
    return "\n".join(lines)


def campaign(argv=None) -> dict:
    """Run the campaign (options as on the command line); its counts, wall time, slowest run and breaches."""
    import fuzzing as fz

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limit", type=int, default=None, help="at most this many scenario mutations")
    ap.add_argument("--no-runs", action="store_true", help="only `scenario check` each mutation")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="swarmmap-fuzz-"))
    tally, breaches, slowest = Counter(), [], (0.0, None)
    t0 = time.perf_counter()
    for n, (kind, key, value) in enumerate(scenario_cases()):
        if args.limit is not None and n >= args.limit:
            break
        path = tmp / "s.toml"
        path.write_text(fz.toml_text(fz.mutate(fz.base(kind), key, value)))
        names = (key.split(".")[-1], key.split(".")[0])
        out = tmp / "out"
        shutil.rmtree(out, ignore_errors=True)
        stage = "check"
        try:
            tally["mutations"] += 1
            rc = fz.check_contract(["-q", "scenario", "check", str(path)], names=names, limit_s=60)
            tally[f"check exit {rc}"] += 1
            if rc == 0 and not args.no_runs and not fz.affordable(kind, str(path)):
                tally["accepted, not run (work above the campaign's budget)"] += 1
            elif rc == 0 and not args.no_runs:
                stage = "run"
                t1 = time.perf_counter()
                rc = fz.check_contract(["-q", kind, str(path), "--out", str(out)], out=out, names=names, limit_s=120)
                tally[f"{kind} exit {rc}"] += 1
                slowest = max(slowest, (time.perf_counter() - t1, f"{kind} {key} = {value!r}"), key=lambda s: s[0])
        except (AssertionError, fz.Hang) as exc:
            tally["breaches"] += 1
            breaches.append(f"{stage} {kind} {key} = {value!r}: {str(exc).splitlines()[0][:300]}")
            print("BREACH", breaches[-1], file=sys.stderr, flush=True)
        if n % 200 == 0:
            print(f"# {n} mutations, {tally['breaches']} breaches, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    for fmt, name, data, sigma in log_cases():
        log, out = tmp / name, tmp / "imp"
        log.write_bytes(data)
        shutil.rmtree(out, ignore_errors=True)
        try:
            tally["damaged logs"] += 1
            rc = fz.check_contract(["-q", "import", str(log), "--out", str(out), "--sigma-m", sigma], out=out,
                                   limit_s=60)
            tally[f"import exit {rc}"] += 1
        except (AssertionError, fz.Hang) as exc:
            tally["breaches"] += 1
            breaches.append(f"import {fmt} ({len(data)} bytes, --sigma-m {sigma}): {str(exc).splitlines()[0][:300]}")
            print("BREACH", breaches[-1], file=sys.stderr, flush=True)
    shutil.rmtree(tmp, ignore_errors=True)
    return {"counts": dict(sorted(tally.items())), "wall_s": round(time.perf_counter() - t0, 1),
            "slowest_run_s": round(slowest[0], 1), "slowest_run": slowest[1], "breaches": breaches}


def main(argv=None) -> int:
    result = campaign(argv)
    print(json.dumps(result, indent=2))
    return 1 if result["breaches"] else 0


if __name__ == "__main__":
    sys.exit(main())
