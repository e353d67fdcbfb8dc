"""The generic validating loader behind every config dataclass.

Each subsystem declares its options once, as fields of a frozen dataclass beside its code
(:mod:`swarmmap.sim.config`, :mod:`swarmmap.maps.stage`, :mod:`swarmmap.pde.config`,
:mod:`swarmmap.field.config`, :mod:`swarmmap.domains.sources`), each field made with :func:`option`
(default, check, one line of documentation), and the checks between its fields in a
``consistency()`` method (returning None, or the ``(key, value, expected)`` it violates).
:func:`build` turns a TOML table into such a dataclass: unknown keys, wrong types and failed
checks raise
:class:`~swarmmap.errors.ScenarioError` naming ``section.key``, the value and what is expected.
:func:`resolve_path` is the one rule for relative paths; :func:`scenario_keys` renames the
library's :class:`~swarmmap.errors.ParameterError` to the scenario keys it came from.
"""
from __future__ import annotations

import contextlib
import math
import tomllib
import types
from dataclasses import MISSING, Field, asdict, field, fields, is_dataclass
from pathlib import Path
from typing import Any, Iterator, Literal, Union, get_args, get_origin, get_type_hints

import tomli_w

from .errors import ScenarioError, renamed_parameters, shown


def option(default=MISSING, *, check=None, doc: str = "") -> Field:
    """A config field: ``check(value)`` returns None if fine, else the expectation it violates."""
    kw = {"default_factory": default} if callable(default) and default is not MISSING else {"default": default}
    return field(**kw, metadata={"check": check, "doc": doc})


def positive(v):
    return None if v > 0 else "a positive number"


def nonneg(v):
    return None if v >= 0 else "a number >= 0"


def count(v):
    return None if v >= 0 else "an integer >= 0"


def probability(v):
    return None if 0.0 <= v <= 1.0 else "a probability in [0, 1]"


def positive_pair(v):
    return None if all(t > 0 for t in v) else "two positive lengths in metres"


def open_probability(v):
    return None if 0.0 < v < 1.0 else "a probability strictly between 0 and 1"


MAX_SPEED_MPS = 100.0
"""The fastest speed a scenario may give a robot (no ground robot comes near it)."""


def speed(v):
    return None if 0.0 <= v <= MAX_SPEED_MPS else f"a speed from 0 to {MAX_SPEED_MPS:g} m/s"


def positive_speed(v):
    return None if 0.0 < v <= MAX_SPEED_MPS else f"a speed above 0 and at most {MAX_SPEED_MPS:g} m/s"


def at_most(limit: int):
    """A check: an integer from 1 to ``limit``."""
    return lambda v: None if 1 <= v <= limit else f"an integer from 1 to {limit:,}"


MIN_STD, MAX_STD = 1e-12, 1e6
"""The range of a noise's standard deviation in a scenario: its square must stay a normal float."""


def std(v):
    return None if MIN_STD <= v <= MAX_STD else f"a standard deviation from {MIN_STD:g} to {MAX_STD:g}"


def noise_std(v):
    return None if 0.0 <= v <= MAX_STD else f"a standard deviation from 0 to {MAX_STD:g}"


MAX_RANGE_M = 1e3
"""The longest sensing range a scenario may give (no lidar of a robot reaches 1 km)."""


def sensor_range(v):
    return None if 0.0 < v <= MAX_RANGE_M else f"a range above 0 and at most {MAX_RANGE_M:g} m"


MIN_CELL_M, MAX_CELL_M = 1e-4, 1e4


def cell(v):
    """A grid cell size: from 0.1 mm to 10 km (the grid against the domain is checked where both are known)."""
    return None if MIN_CELL_M <= v <= MAX_CELL_M else f"a cell size from {MIN_CELL_M:g} to {MAX_CELL_M:g} m"


def fail(where: str, value: Any, expected: str):
    """Raise the one-line :class:`ScenarioError` ``where = value: expected ...``."""
    raise ScenarioError(f"{where} = {shown(value)}: expected {expected}")


def check_multiple(where: str, value: float, step_key: str, step: float) -> None:
    """Refuse a duration that is not a whole number of time steps (no silent rounding)."""
    steps = value / step
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        fail(where, value, f"a multiple of {step_key} = {step}")


@contextlib.contextmanager
def scenario_keys(names: dict[str, str] | str) -> Iterator[None]:
    """Turn a :class:`ParameterError` raised inside into a :class:`ScenarioError` naming the
    scenario key (``names`` as in :meth:`ParameterError.renamed`)."""
    with renamed_parameters(names, ScenarioError):
        yield


def resolve_path(value: str, where: str, *, base_dir: Path | None) -> str:
    """The one relative-path rule: a relative path is relative to the folder of the file that
    names it, never to the working directory; ``package:PATH`` is relative to the built-in
    scenarios' folder (``swarmmap/scenario/builtin``), so a copy of a built-in scenario that names
    the data shipped with the package runs wherever it is saved. Returns the absolute path;
    refuses a missing file naming ``where``."""
    if value.startswith("package:"):
        from importlib import resources

        base_dir, value = Path(str(resources.files("swarmmap.scenario.builtin"))), value.removeprefix("package:")
    p = Path(value).expanduser()
    if not p.is_absolute():
        p = (base_dir or Path.cwd()) / p
    if not p.is_file():
        fail(where, value, f"an existing file (looked for {p})")
    return str(p.resolve())


def expectation(tp) -> str:
    """What a value of type ``tp`` looks like in TOML, as a phrase."""
    origin = get_origin(tp)
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(expectation(a) for a in get_args(tp) if a is not type(None))
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"an array of ({expectation(args[0])})"
        return "[" + ", ".join(expectation(a) for a in args) + "]"
    if is_dataclass(tp):
        return "a table"
    return str(tp)


def _convert(value: Any, tp, where: str):
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        (inner,) = [a for a in get_args(tp) if a is not type(None)]
        return _convert(value, inner, where)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            fail(where, value, "a finite number")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(where, value, "an integer")
        return value
    if tp in (str, bool):
        if not isinstance(value, tp):
            fail(where, value, expectation(tp))
        return value
    if origin is Literal:
        if value not in get_args(tp):
            fail(where, value, expectation(tp))
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list):
            fail(where, value, expectation(tp))
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            fail(where, value, expectation(tp))
        return tuple(_convert(v, a, where) for v, a in zip(value, args))
    if is_dataclass(tp):
        if not isinstance(value, dict):
            fail(where, value, "a table")
        return build(tp, value, where)
    raise TypeError(f"unsupported config type {tp!r} at {where}")  # a programming error


def build(cls, data: dict, prefix: str = ""):
    """Validate ``data`` (a TOML table) against dataclass ``cls`` and return the instance."""
    hints = get_type_hints(cls)
    known = {f.name: f for f in fields(cls)}
    for key in data:
        if key not in known:
            where = f"{prefix}.{key}" if prefix else key
            raise ScenarioError(f"{where} = {shown(data[key])}: unknown key; expected one of " + ", ".join(known))
    kwargs = {}
    for name, f in known.items():
        where = f"{prefix}.{name}" if prefix else name
        if name not in data:
            if f.default is MISSING and f.default_factory is MISSING:
                raise ScenarioError(f"{where} is missing: expected {expectation(hints[name])}")
            continue
        value = _convert(data[name], hints[name], where)
        check = f.metadata.get("check")
        if check is not None:
            problem = check(value)
            if problem:
                fail(where, data[name], problem)
        kwargs[name] = value
    obj = cls(**kwargs)
    consistency = getattr(obj, "consistency", None)
    problem = consistency() if consistency is not None else None
    if problem:
        key, value, expected = problem
        fail(f"{prefix}.{key}" if prefix else key, value, expected)
    return obj


def parse_toml(text: str, label: str) -> dict:
    """``tomllib.loads`` with a one-line :class:`ScenarioError` naming the file."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario file {label!r}: not valid TOML ({exc})") from None


def to_dict(config) -> dict:
    """Plain dict of a config dataclass (None values dropped, tuples as lists)."""

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items() if x is not None}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return clean(asdict(config))


def to_toml(config) -> str:
    """TOML text of a config dataclass; :func:`build` reads it back to an equal object."""
    return tomli_w.dumps(to_dict(config))


def _element_dataclass(tp):
    """The dataclass of an array-of-tables type (``tuple[D, ...]``, optionally ``| None``), or None."""
    if get_origin(tp) in (Union, types.UnionType):
        inner = [a for a in get_args(tp) if a is not type(None)]
        return _element_dataclass(inner[0]) if len(inner) == 1 else None
    args = get_args(tp) if get_origin(tp) is tuple else ()
    return args[0] if len(args) == 2 and args[1] is Ellipsis and is_dataclass(args[0]) else None


def _shown_default(f: Field) -> str:
    if f.default is not MISSING:
        default = f.default
    elif f.default_factory is not MISSING:
        default = f.default_factory()
    else:
        return "(required)"
    if default is None:
        return "(unset)"
    value = to_dict(default) if is_dataclass(default) else default
    return tomli_w.dumps({"v": value})[4:].strip()


def describe(cls, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """Every option of config dataclass ``cls`` and its tables: (``section.key``, type, default, doc);
    an array of tables (``[[pde.deployments]]``) lists its keys as ``pde.deployments[].key``."""
    rows = []
    hints = get_type_hints(cls)
    for f in fields(cls):
        where = f"{prefix}.{f.name}" if prefix else f.name
        tp = hints[f.name]
        if is_dataclass(tp):
            rows.extend(describe(tp, where))
            continue
        element = _element_dataclass(tp)
        rows.append((where, "array of tables" if element else expectation(tp), _shown_default(f),
                     f.metadata.get("doc", "")))
        if element:
            rows.extend(describe(element, f"{where}[]"))
    return rows
