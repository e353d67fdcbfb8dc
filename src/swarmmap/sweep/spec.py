"""Parameter sweeps: many trials of one command over a grid of scenario keys, on Dask or in-process.

A sweep file (TOML) names a ``command`` (``run``, ``pde``, ``field``, ``explore``), a base
``scenario`` (a built-in name or a file, relative to the sweep file), the number of ``seeds`` per
point and a root ``seed``; ``[grid]`` maps dotted scenario keys to value lists (every combination is
a point) and ``[zip]`` maps keys to lists of equal length taken together::

    command = "run"
    scenario = "demo"
    seeds = 3
    seed = 1
    [grid]
    "swarm.robots" = [10, 30, 50]
    "domain.builtin" = ["one-obstacle", "two-obstacles"]
    [[plot]]                       # figures of report.html (optional)
    x = "swarm.robots"
    y = "metric.mae"
    hue = "domain.builtin"         # optional; so are facet (one panel per value) and stat
    [reduced]                      # optional: the smaller sweep of ``--reduced`` (make reproduce)
    seeds = 1
    [reduced.grid]
    "swarm.robots" = [10, 50]

:func:`trials` expands it; each trial's seed is derived from the root seed and the trial's own
parameters and replicate (a hash, never the scheduling order), so any number of workers gives the
same numbers. :func:`run_sweep` runs the trials that have no result yet (each one's record written
atomically to ``trials/<id>.json`` as it finishes, so a rerun resumes), on a Dask ``LocalCluster``
of worker processes (one thread each), an existing scheduler by address, or in this process, and
gathers ``results.parquet``: one row per trial with its parameters, seed, every number of its
``summary.json`` flattened with dotted names, status, error, wall time and worker.
"""
from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal, get_args

from .. import config
from ..config import option
from ..errors import ScenarioError

MAX_TRIALS = 100_000
"""The most trials a sweep may have (points x seeds): 14 hours at a second a trial on 2 workers."""


@dataclass(frozen=True)
class Trial:
    """One trial: its id (a hash of its parameters and replicate), parameters and derived seed."""

    id: str
    params: dict
    replicate: int
    seed: int


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file (module docstring); ``base_text`` is the base scenario's TOML and
    ``base_dir`` the folder its relative paths resolve against."""

    command: str
    scenario: str
    seeds: int
    seed: int
    grid: dict = field(default_factory=dict)
    zipped: dict = field(default_factory=dict)
    plots: tuple = ()
    base_text: str = ""
    base_dir: Path | None = None

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps({"command": self.command, "scenario": self.scenario, "seeds": self.seeds,
                              "seed": self.seed, "grid": self.grid, "zip": self.zipped, "plot": list(self.plots)})


def _valid_keys(command: str) -> list[str]:
    from ..scenario import kind_by_command

    return [k for k, *_ in config.describe(kind_by_command(command).cls) if "[]" not in k]


Command = Literal["run", "pde", "field", "explore"]
COMMANDS: tuple[str, ...] = get_args(Command)
Stat = Literal["mean-ci95", "median-iqr"]
STATS: tuple[str, ...] = get_args(Stat)


@dataclass(frozen=True)
class PlotSpec:
    """A ``[[plot]]`` table (checked by :func:`swarmmap.config.build`)."""

    x: str = option(doc="the swept key (or a summary curve) on the x axis")
    y: str = option(doc="the summary number (or curve) on the y axis")
    hue: str | None = option(None, doc="a swept key drawn as separate lines")
    facet: str | None = option(None, doc="a swept key drawn as separate panels")
    stat: Stat = option(STATS[0], doc="mean with its 95 % interval, or median with the quartiles")


@dataclass(frozen=True)
class SweepHeader:
    """The sweep file's own keys (checked by :func:`swarmmap.config.build`); ``[grid]`` and
    ``[zip]`` name scenario keys, which :func:`parse_sweep` checks against the command's scenario."""

    command: Command = option(doc="the command every trial runs")
    scenario: str = option(doc="the base scenario: a built-in name or a file, relative to the sweep file")
    seeds: int = option(1, check=config.positive, doc="trials per point")
    seed: int = option(0, check=config.nonneg, doc="the root seed the trials' seeds derive from")
    plot: tuple[PlotSpec, ...] = option((), doc="the report's figures")


def _reduce(data: dict) -> dict:
    """The sweep table with its ``[reduced]`` table's seeds and grid or zip lists in place of the full ones."""
    small = data.get("reduced")
    if not isinstance(small, dict):
        raise ScenarioError(f"reduced = {config.shown(small)}: --reduced needs a [reduced] table in the sweep")
    for key in small:
        if key not in ("seeds", "grid", "zip"):
            raise ScenarioError(f"reduced.{key}: unknown key; expected seeds, grid or zip")
    out = {**data, "seeds": small.get("seeds", data.get("seeds", 1))}
    for table in ("grid", "zip"):
        extra = small.get(table, {})
        for key in extra:
            if key not in data.get(table, {}):
                raise ScenarioError(f"reduced.{table}.{key!r}: not in the sweep's [{table}]; expected one of its keys")
        out[table] = {**data.get(table, {}), **extra}
    return out


def parse_sweep(data: dict, *, base_dir: Path | None = None, reduced: bool = False) -> Sweep:
    """Check a sweep table (module docstring); refuse a bad one with a :class:`ScenarioError` naming
    the key. ``reduced``: the sweep of its ``[reduced]`` table (same points, fewer of them)."""
    from ..scenario import scenario_text

    known = {"command", "scenario", "seeds", "seed", "grid", "zip", "plot", "reduced"}
    for key in data:
        if key not in known:
            raise ScenarioError(f"{key} = {config.shown(data[key])}: unknown key; expected one of "
                                + ", ".join(sorted(known)))
    if reduced:
        data = _reduce(data)
    head = config.build(SweepHeader, {k: data[k] for k in ("command", "scenario", "seeds", "seed", "plot") if k in data})
    command, seeds, seed, scenario = head.command, head.seeds, head.seed, head.scenario
    path = Path(scenario)
    if base_dir is not None and not path.is_absolute() and (base_dir / path).exists():
        scenario = str((base_dir / path).resolve())
    text, scenario_dir, _ = scenario_text(scenario)
    valid = _valid_keys(command)
    tables = {}
    for table in ("grid", "zip"):
        values = data.get(table, {})
        if not isinstance(values, dict):
            raise ScenarioError(f"{table} = {config.shown(values)}: expected a table of dotted keys")
        for key, v in values.items():
            if key not in valid:
                near = difflib.get_close_matches(key, valid, n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                raise ScenarioError(f"{table}.{key!r}: not a key of a `swarmmap {command}` scenario{hint}")
            if not isinstance(v, list) or not v:
                raise ScenarioError(f"{table}.{key!r} = {config.shown(v)}: expected a non-empty list of values")
        tables[table] = dict(values)
    lengths = {len(v) for v in tables["zip"].values()}
    if len(lengths) > 1:
        raise ScenarioError(f"zip = {config.shown(tables['zip'])}: expected lists of one length")
    points = math.prod(len(v) for v in tables["grid"].values()) * (lengths.pop() if lengths else 1)
    if points * seeds > MAX_TRIALS:
        raise ScenarioError(f"seeds = {seeds}: {points} points x {seeds} seeds make {points * seeds:,} trials; "
                            f"expected at most {MAX_TRIALS:,} (fewer seeds or values)")
    overlap = set(tables["grid"]) & set(tables["zip"])
    if overlap:
        raise ScenarioError(f"zip.{sorted(overlap)[0]!r}: also in [grid]; expected each key once")
    plots = tuple(data.get("plot", []))  # as written (sweep.toml keeps them), checked by SweepHeader
    swept = {*tables["grid"], *tables["zip"]}
    sections = {k.split(".")[0] for k in valid if "." in k}
    for k, p in enumerate(plots):  # before any trial runs: the swept keys a plot names must be swept
        for key in ("x", "hue", "facet"):
            name = p.get(key)
            if name is None or (key == "x" and name.removeprefix("param.").split(".")[0] not in sections):
                continue  # x may be a summary curve (explore.series.t_s), known only once trials ran
            if name.removeprefix("param.") not in swept:
                near = difflib.get_close_matches(name, sorted(swept), n=1)
                raise ScenarioError(f"plot[{k}].{key} = {name!r}: not a swept key; expected one of "
                                    + ", ".join(sorted(swept)) + (f" (did you mean {near[0]!r}?)" if near else ""))
    sweep = Sweep(command=command, scenario=scenario, seeds=seeds, seed=seed, grid=tables["grid"],
                  zipped=tables["zip"], plots=plots, base_text=text,
                  base_dir=scenario_dir)
    from ..budget import check_fits

    for t in trials(replace(sweep, seeds=1)):  # every point must make a valid scenario (the seed is any)
        check_fits(scenario_for(sweep, t))
    return sweep


def builtin_sweeps() -> dict[str, str]:
    """The built-in sweeps (the thesis's parameter studies) by name, each with its first comment line."""
    from importlib import resources

    folder = Path(str(resources.files("swarmmap.sweep.builtin")))
    return {p.stem: p.read_text().splitlines()[0].lstrip("# ") for p in sorted(folder.glob("*.toml"))}


def sweep_description(name_or_path: str | Path) -> str:
    """The leading comment of a sweep file or built-in sweep, as one paragraph."""
    head = []
    for line in sweep_text(name_or_path)[0].splitlines():
        if not line.startswith("#"):
            break
        head.append(line.lstrip("# ").strip())
    return " ".join(h for h in head if h)


def sweep_text(name_or_path: str | Path) -> tuple[str, Path]:
    """(the TOML text, the folder its relative paths resolve against) of a sweep file or built-in name."""
    from importlib import resources

    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        try:
            return p.read_text(), p.resolve().parent
        except OSError as exc:
            raise ScenarioError(f"sweep file {str(p)!r}: cannot read it ({exc.strerror})") from None
        except UnicodeDecodeError:
            raise ScenarioError(f"sweep file {str(p)!r}: not text; expected a TOML file") from None
    folder = Path(str(resources.files("swarmmap.sweep.builtin")))
    if not (folder / f"{p}.toml").is_file():
        raise ScenarioError(f"sweep {str(p)!r}: neither a file nor a built-in sweep; expected one of "
                            + ", ".join(builtin_sweeps()))
    return (folder / f"{p}.toml").read_text(), folder


def is_sweep_file(path: str | Path) -> bool:
    """True when ``path`` is a readable TOML file with a sweep's ``command`` key (and no scenario table)."""
    import tomllib

    try:
        data = tomllib.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    return "command" in data and isinstance(data.get("grid", {}), dict)


def load_sweep(name_or_path: str | Path, *, reduced: bool = False) -> Sweep:
    """Read and check a sweep file or a built-in sweep (``reduced``: its ``[reduced]`` form)."""
    text, base = sweep_text(name_or_path)
    return parse_sweep(config.parse_toml(text, str(name_or_path)), base_dir=base, reduced=reduced)


def _seed_of(root: int, params: dict, replicate: int) -> int:
    digest = hashlib.blake2b(json.dumps([root, params, replicate], sort_keys=True).encode(), digest_size=8)
    return int.from_bytes(digest.digest(), "big") >> 1  # a non-negative 63-bit integer


def trials(sweep: Sweep) -> list[Trial]:
    """Every trial: the grid's combinations times the zipped rows times the replicates, in a fixed
    order; ids and seeds depend only on the root seed, the parameters and the replicate."""
    keys = list(sweep.grid)
    rows = list(zip(*sweep.zipped.values())) if sweep.zipped else [()]
    out = []
    for combo in itertools.product(*(sweep.grid[k] for k in keys)):
        for row in rows:
            params = {**dict(zip(keys, combo)), **dict(zip(sweep.zipped, row))}
            for rep in range(sweep.seeds):
                tid = hashlib.blake2b(json.dumps([params, rep], sort_keys=True).encode(), digest_size=6).hexdigest()
                out.append(Trial(id=tid, params=params, replicate=rep, seed=_seed_of(sweep.seed, params, rep)))
    return out


def scenario_for(sweep: Sweep, trial: Trial):
    """The trial's scenario: the base with the trial's keys set and its seed (validated as the
    command's own parser does)."""
    from ..scenario import kind_by_command, kind_of

    data = config.parse_toml(sweep.base_text, sweep.scenario)
    for key, value in trial.params.items():
        *tables, leaf = key.split(".")
        node = data
        for t in tables:
            node = node.setdefault(t, {})
        node[leaf] = value
    data["seed"] = trial.seed
    kind = kind_of(data)
    if kind is not kind_by_command(sweep.command):
        raise ScenarioError(f"scenario {sweep.scenario!r} is not a `swarmmap {sweep.command}` scenario")
    return kind.parse(data, base_dir=sweep.base_dir)
