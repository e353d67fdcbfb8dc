"""Behaviour unchanged between two commits: every built-in scenario of every kind run at both, and
their ``summary.json`` numbers compared (timing fields aside), and the demo's ``poses.parquet``
bytes.

Each commit is checked out into a temporary git worktree and run with its own ``src`` first on
``PYTHONPATH`` (the same interpreter and libraries for both).

    python studies/same_results.py BEFORE [AFTER] [--only NAME ...]

AFTER defaults to the working tree. Prints one line per scenario (same / differs, and the keys
that differ) and exits 1 when any differs.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMAND = {"adr": "pde", "field": "field", "explore": "explore"}
TIMING = ("elapsed", "seconds", "wall", "_per_s", "reconstruction_s", "inversion_s", "python")


def _command(name: str) -> str:
    return COMMAND.get(name.split("-")[0], "run")


def _numbers(obj, prefix: str = "") -> dict:
    """The leaves of a summary by dotted name, timing fields left out."""
    out = {}
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else None
    if items is None:
        return {prefix: obj}
    for k, v in items:
        name = f"{prefix}.{k}" if prefix else str(k)
        if any(t in str(k) for t in TIMING):
            continue
        out.update(_numbers(v, name))
    return out


def _run_all(src: Path, names: list[str], out: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(src), "MPLBACKEND": "Agg"}
    for name in names:
        subprocess.run([sys.executable, "-m", "swarmmap.cli", "-q", _command(name), name, "--out", str(out / name)],
                       env=env, check=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after", nargs="?", default=None)
    ap.add_argument("--only", nargs="*", default=None, help="these built-in scenarios only")
    args = ap.parse_args(argv)
    scenarios = sorted(p.stem for p in (ROOT / "src" / "swarmmap" / "scenario" / "builtin").glob("*.toml"))
    names = args.only or scenarios
    tmp = Path(tempfile.mkdtemp(prefix="swarmmap-same-"))
    trees = {}
    for label, rev in (("before", args.before), ("after", args.after)):
        if rev is None:
            trees[label] = ROOT
            continue
        tree = tmp / f"tree-{label}"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", str(tree), rev], check=True)
        trees[label] = tree
    try:
        for label, tree in trees.items():
            _run_all(tree / "src", names, tmp / label)
        differs = 0
        for name in names:
            a, b = (_numbers(json.loads((tmp / label / name / "summary.json").read_text())) for label in trees)
            keys = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
            same_poses = True
            if (tmp / "before" / name / "poses.parquet").is_file():
                same_poses = ((tmp / "before" / name / "poses.parquet").read_bytes()
                              == (tmp / "after" / name / "poses.parquet").read_bytes())
            ok = not keys and same_poses
            differs += not ok
            print(f"{name:<26} {'same' if ok else 'DIFFERS'}"
                  + (f": {', '.join(keys[:6])}" if keys else "") + ("" if same_poses else " (poses.parquet bytes)"))
        return 1 if differs else 0
    finally:
        for label, tree in trees.items():
            if tree != ROOT:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)


if __name__ == "__main__":
    sys.exit(main())
