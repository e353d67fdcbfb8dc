"""The input contract, as the fuzz suite (tests/test_fuzz.py) checks it.

Every command, given any input, either completes (exit 0) with finite numbers in its
``summary.json``, or refuses (exit 2) with one line on stderr that names what is wrong and writes
nothing. Exit 1 (an internal error), a traceback, a raw numerical warning or a NaN in a summary
breaks it. :func:`run_cli` runs the CLI in this process (so that a thousand cases take minutes,
not hours) and :func:`check_contract` asserts the contract of one call.

The bases are the built-in scenarios of the four kinds, made small enough that a run takes a
second or two; the mutations set one key (found by walking the scenario's config dataclasses) to
a value from :data:`ODD_VALUES` of its type, or to a value of another type.
"""
from __future__ import annotations

import contextlib
import functools
import io
import json
import math
import re
import signal
import tomllib
import types
import warnings
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Literal, Union, get_args, get_origin, get_type_hints

import tomli_w

from swarmmap.cli import main
from swarmmap.scenario import ExploreScenario, FieldScenario, PdeScenario, Scenario, builtin_scenario_text

_SMALL = {
    "run": ("demo", {"swarm": {"robots": 6, "duration_s": 4.0}, "mapping": {"resolution_m": 0.05}}),
    "pde": ("adr-rectangle", {"pde": {"robots": 200, "macro_grid": 15, "micro_grid": 10, "duration_s": 20.0,
                                      "max_iter": 3, "initial_guesses": ["empty"]}}),
    "field": ("field-gaussian-grid", {"field": {"side": 5, "k": 8, "duration_s": 5.0}}),
    "explore": ("explore-demo", {"exploration": {"robots": 2, "duration_s": 4.0}, "occupancy": {"resolution_m": 0.1}}),
}
KINDS = {"run": Scenario, "pde": PdeScenario, "field": FieldScenario, "explore": ExploreScenario}


def base(kind: str) -> dict:
    """The small base scenario of ``kind`` (a command: run, pde, field, explore) as a TOML dict."""
    name, changes = _SMALL[kind]
    data = tomllib.loads(builtin_scenario_text(name))
    for table, values in changes.items():
        data.setdefault(table, {}).update(values)
    if kind == "pde":
        data["pde"]["deployments"] = data["pde"]["deployments"][:2]
    return data


WORK_FACTOR = 20.0
"""A mutation is run when its estimated work (:func:`swarmmap.budget.estimate`) is at most this many
times its base's: the others would be valid runs of minutes to days, which the size guard lets
through on purpose (a mutation beyond the guard is refused by ``check`` and counted there)."""


@functools.cache
def _base_work(kind: str) -> float:
    from swarmmap.budget import estimate
    from swarmmap.scenario import kind_of

    data = base(kind)
    return estimate(kind_of(data).parse(data))["work"]


def affordable(kind: str, path: str) -> bool:
    """True when the scenario file ``path`` (of ``kind``, valid) is small enough to run in the suite."""
    from swarmmap.budget import estimate
    from swarmmap.scenario import load_any_scenario

    return estimate(load_any_scenario(path))["work"] <= WORK_FACTOR * _base_work(kind)


def _unwrap(tp):
    if get_origin(tp) in (Union, types.UnionType):
        inner = [a for a in get_args(tp) if a is not type(None)]
        return inner[0] if len(inner) == 1 else tp
    return tp


def keys(cls, prefix: str = "") -> list[tuple[str, object]]:
    """Every (dotted key, type) of scenario class ``cls``; an array of tables gives its first element's keys
    as ``table.0.key``."""
    out = []
    hints = get_type_hints(cls)
    for f in fields(cls):
        where = f"{prefix}.{f.name}" if prefix else f.name
        tp = _unwrap(hints[f.name])
        if is_dataclass(tp):
            out += keys(tp, where)
            continue
        args = get_args(tp) if get_origin(tp) is tuple else ()
        if len(args) == 2 and args[1] is Ellipsis and is_dataclass(args[0]):
            out += keys(args[0], f"{where}.0")
            continue
        out.append((where, tp))
    return out


ODD_VALUES = {
    float: [0.0, -1.0, 1e-300, 1e-12, 1e-6, 0.5, 1.0, 3.0, 1e6, 1e12, 1e300, -1e300],
    int: [0, -1, 1, 2, 3, 7, 100, 10**6, 10**9, 2**62],
    str: ["", "x", "nowhere.csv", "../../etc/passwd"],
    bool: [True, False],
}
WRONG_TYPES = ["text", 1.5, 3, [], [1, 2], {"a": 1}, True]


def values_for(tp) -> list:
    """The odd values of type ``tp`` (its choices for a Literal, lists of odd values for a tuple), and
    values of other types."""
    tp = _unwrap(tp)
    if get_origin(tp) is Literal:
        return list(get_args(tp)) + ["not-a-choice"]
    if get_origin(tp) is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            inner = values_for(args[0])
            return [[], [inner[0]], inner[:3], [inner[-1]] * 2]
        per = [values_for(a) for a in args]
        return [[p[i % len(p)] for p in per] for i in range(4)] + [[0.0] * (len(args) + 1)]
    return ODD_VALUES.get(tp, []) + WRONG_TYPES


def mutate(data: dict, key: str, value) -> dict:
    """A copy of scenario dict ``data`` with dotted ``key`` set to ``value`` (``table.0.key``: the
    first table of an array)."""
    out = json.loads(json.dumps(data))
    *path, leaf = key.split(".")
    node = out
    for part in path:
        if part.isdigit():
            node = node[int(part)] if isinstance(node, list) and node else node
        else:
            node = node.setdefault(part, {})
    if isinstance(node, dict):
        node[leaf] = value
    return out


def toml_text(data: dict) -> str:
    return tomli_w.dumps(data)


class Hang(Exception):
    """A call ran past its time limit."""


@contextlib.contextmanager
def _time_limit(seconds: float):
    def alarm(_sig, _frame):
        raise Hang(f"ran past {seconds:g} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def run_cli(args: list[str], *, limit_s: float = 120.0) -> tuple[int, str, str, list[str]]:
    """``swarmmap ARGS`` in this process: (exit code, stdout, stderr, the warnings that escaped)."""
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(out), \
            contextlib.redirect_stderr(err), _time_limit(limit_s):
        warnings.simplefilter("always")
        rc = main(args)
    return rc, out.getvalue(), err.getvalue(), [str(w.message) for w in caught]


def _finite(obj, where: str = "summary") -> list[str]:
    """The paths of the non-finite floats in a parsed JSON object."""
    if isinstance(obj, float):
        return [] if math.isfinite(obj) else [where]
    if isinstance(obj, dict):
        return [p for k, v in obj.items() for p in _finite(v, f"{where}.{k}")]
    if isinstance(obj, list):
        return [p for i, v in enumerate(obj) for p in _finite(v, f"{where}[{i}]")]
    return []


def check_contract(args: list[str], *, out: Path | None = None, names: tuple[str, ...] = (),
                   limit_s: float = 120.0) -> int:
    """Run ``swarmmap ARGS`` and assert the contract (module docstring); ``out``: the folder the call
    would write, which must then hold a summary with finite numbers or not exist; ``names``: words
    of which the error line must hold one (the key, or the file). Returns the exit code."""
    before = out.exists() if out is not None else False
    rc, _, err, escaped = run_cli(args, limit_s=limit_s)
    context = f"swarmmap {' '.join(args)}: exit {rc}, stderr {err!r}"
    assert rc in (0, 2), context
    assert "Traceback" not in err, context
    assert not escaped, f"{context}: raw warnings {escaped}"
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("swarmmap: warning:")]
    if rc == 2:
        assert len(lines) == 1 and lines[0].startswith(("swarmmap: error:", "Error:")), context
        if names:
            named = any(n in lines[0] for n in names) or re.search(r"\b[a-z_]+\.[a-z_0-9]+(\[\d+\])?\b", lines[0])
            assert named, f"{context}: expected one of {names}, or another key, named"
        if out is not None and not before:
            assert not out.exists(), f"{context}: wrote {out}"
    else:
        assert not lines, context
        if out is not None and (out / "summary.json").is_file():
            summary = json.loads((out / "summary.json").read_text(), parse_constant=lambda c: float(c))
            bad = _finite(summary)
            assert not bad, f"{context}: non-finite {bad}"
    return rc
