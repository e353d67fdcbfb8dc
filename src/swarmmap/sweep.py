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
import os
import shutil
import socket
import tempfile
import time
from contextlib import ExitStack
from dataclasses import dataclass, field, replace
from pathlib import Path

from . import config
from .errors import ScenarioError

COMMANDS = ("run", "pde", "field", "explore")
MAX_TRIALS = 100_000
"""The most trials a sweep may have (points x seeds): 14 hours at a second a trial on 2 workers."""
_KIND_TABLE = {"pde": "pde", "field": "field", "explore": "exploration"}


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


def _scenario_class(command: str):
    from .scenario import ExploreScenario, FieldScenario, PdeScenario, Scenario

    return {"run": Scenario, "pde": PdeScenario, "field": FieldScenario, "explore": ExploreScenario}[command]


def _valid_keys(command: str) -> list[str]:
    return [k for k, *_ in config.describe(_scenario_class(command)) if "[]" not in k]


_PLOT_KEYS = {"x", "y", "hue", "facet", "stat"}
STATS = ("mean-ci95", "median-iqr")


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


def _check_plots(plots) -> tuple:
    if not isinstance(plots, list) or not all(isinstance(p, dict) for p in plots):
        raise ScenarioError(f"plot = {config.shown(plots)}: expected [[plot]] tables of x, y, hue, facet, stat")
    for k, p in enumerate(plots):
        for key in p:
            if key not in _PLOT_KEYS:
                raise ScenarioError(f"plot[{k}].{key}: unknown key; expected one of " + ", ".join(sorted(_PLOT_KEYS)))
        for key in ("x", "y"):
            if not isinstance(p.get(key), str):
                raise ScenarioError(f"plot[{k}].{key} = {config.shown(p.get(key))}: expected a column name")
        if p.get("stat", STATS[0]) not in STATS:
            raise ScenarioError(f"plot[{k}].stat = {config.shown(p['stat'])}: expected one of " + ", ".join(STATS))
    return tuple(plots)


def parse_sweep(data: dict, *, base_dir: Path | None = None, reduced: bool = False) -> Sweep:
    """Check a sweep table (module docstring); refuse a bad one with a :class:`ScenarioError` naming
    the key. ``reduced``: the sweep of its ``[reduced]`` table (same points, fewer of them)."""
    from .scenario import _scenario_text

    known = {"command", "scenario", "seeds", "seed", "grid", "zip", "plot", "reduced"}
    for key in data:
        if key not in known:
            raise ScenarioError(f"{key} = {config.shown(data[key])}: unknown key; expected one of "
                                + ", ".join(sorted(known)))
    if reduced:
        data = _reduce(data)
    command = data.get("command")
    if command not in COMMANDS:
        raise ScenarioError(f"command = {config.shown(command)}: expected one of " + ", ".join(COMMANDS))
    if not isinstance(data.get("scenario"), str):
        raise ScenarioError(f"scenario = {config.shown(data.get('scenario'))}: expected a built-in name or a file")
    seeds, seed = data.get("seeds", 1), data.get("seed", 0)
    if not isinstance(seeds, int) or isinstance(seeds, bool) or seeds < 1:
        raise ScenarioError(f"seeds = {config.shown(seeds)}: expected a positive integer")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ScenarioError(f"seed = {config.shown(seed)}: expected a non-negative integer")
    scenario = data["scenario"]
    path = Path(scenario)
    if base_dir is not None and not path.is_absolute() and (base_dir / path).exists():
        scenario = str((base_dir / path).resolve())
    text, scenario_dir, _ = _scenario_text(scenario)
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
    plots = _check_plots(data.get("plot", []))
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
    from .budget import check_fits

    for t in trials(replace(sweep, seeds=1)):  # every point must make a valid scenario (the seed is any)
        check_fits(scenario_for(sweep, t))
    return sweep


def builtin_sweeps() -> dict[str, str]:
    """The built-in sweeps (the thesis's parameter studies) by name, each with its first comment line."""
    from importlib import resources

    folder = Path(str(resources.files("swarmmap.sweeps")))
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
    folder = Path(str(resources.files("swarmmap.sweeps")))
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
    from .scenario import _kind

    data = config.parse_toml(sweep.base_text, sweep.scenario)
    for key, value in trial.params.items():
        *tables, leaf = key.split(".")
        node = data
        for t in tables:
            node = node.setdefault(t, {})
        node[leaf] = value
    data["seed"] = trial.seed
    table = _KIND_TABLE.get(sweep.command)
    if (table is None and any(t in data for t in _KIND_TABLE.values())) or (table is not None and table not in data):
        raise ScenarioError(f"scenario {sweep.scenario!r} is not a `swarmmap {sweep.command}` scenario")
    return _kind(data)(data, base_dir=sweep.base_dir)


def flatten(obj, prefix: str = "") -> dict:
    """The numbers, strings, booleans and lists of numbers (curves such as ``explore.series``) of a
    nested dict with dotted names; other lists are left out."""
    out = {}
    for key, value in obj.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(flatten(value, name))
        elif isinstance(value, (int, float, str, bool)) or value is None:
            out[name] = value
        elif (isinstance(value, list) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                          for v in value)):
            out[name] = [float(v) for v in value] if any(isinstance(v, float) for v in value) else list(value)
    return out


def run_trial(sweep: Sweep, trial: Trial, *, keep_dir: str | None = None) -> dict:
    """Run one trial and return its record: id, parameters, seed, the flattened summary, status
    (``ok`` or ``failed``), the error's line, wall time (s) and worker. Never raises for the trial's
    own errors, so one bad trial does not stop the sweep."""
    from .io.rundir import run_directory
    from .pipeline import explore_run, field_run, pde_run, run_scenario

    os.environ.setdefault("MPLBACKEND", "Agg")
    t0 = time.perf_counter()
    record = {"trial": trial.id, **{f"param.{k}": v for k, v in trial.params.items()}, "replicate": trial.replicate,
              "seed": trial.seed}
    stage = {"run": lambda sc, w: run_scenario(sc, w, map_=True), "pde": lambda sc, w: pde_run(sc, w),
             "field": lambda sc, w: field_run(sc, w), "explore": lambda sc, w: explore_run(sc, w)}[sweep.command]
    tmp = None
    try:
        sc = scenario_for(sweep, trial)
        if keep_dir is None:
            tmp = tempfile.mkdtemp(prefix="swarmmap-trial-")
            out = Path(tmp) / trial.id
        else:
            out = Path(keep_dir) / trial.id
        with run_directory(out, force=True) as writer:
            summary = stage(sc, writer)
        record.update({f"summary.{k}": v for k, v in flatten(summary).items()})
        record.update(status="ok", error="")
    except Exception as exc:  # the trial fails, the sweep goes on
        record.update(status="failed", error=f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}")
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    record.update(wall_s=time.perf_counter() - t0, worker=f"{socket.gethostname()}:{os.getpid()}")
    return record


def _done(out: Path, *, retry_failed: bool) -> dict[str, dict]:
    done = {}
    for p in (out / "trials").glob("*.json"):
        rec = json.loads(p.read_text())
        if rec.get("status") == "ok" or not retry_failed:
            done[rec["trial"]] = rec
    return done


def results_table(records: list[dict]):
    """The tidy table of trial records (pyarrow), one row per trial, columns in a fixed order."""
    import pyarrow as pa

    columns = sorted({k for r in records for k in r}, key=lambda k: (not k == "trial", k))
    return pa.Table.from_pylist([{c: r.get(c) for c in columns} for r in records])


def _client(stack: ExitStack, workers: int, scheduler: str | None):
    """A Dask client of the cluster at ``scheduler``, or of a new ``LocalCluster`` of ``workers``
    single-thread processes (numba's threads set to one as well); closed with ``stack``."""
    from dask.distributed import Client, LocalCluster

    from .errors import SwarmmapError

    if scheduler:
        try:
            return stack.enter_context(Client(scheduler, timeout="10s"))
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise SwarmmapError(f"--scheduler {scheduler!r}: cannot reach it ({type(exc).__name__}); expected the "
                                "address of a running Dask scheduler, e.g. tcp://host:8786") from None
    os.environ["NUMBA_NUM_THREADS"] = "1"  # inherited by the worker processes
    cluster = stack.enter_context(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                               dashboard_address=":0"))
    return stack.enter_context(Client(cluster))


def check_sweep_dir(sweep: Sweep, out: str | Path) -> None:
    """Refuse an ``out`` that holds something other than this sweep (a rerun of the same sweep
    resumes it)."""
    from .errors import RunDirError

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RunDirError(f"--out {str(out)!r}: a file; expected a sweep folder")
    if out.is_dir() and any(out.iterdir()):
        old = out / "sweep.toml"
        if not old.is_file():
            raise RunDirError(f"--out {str(out)!r}: a non-empty folder that holds no sweep; expected a new or a sweep folder")
        if old.read_text() != sweep.to_toml():
            raise RunDirError(f"--out {str(out)!r}: holds another sweep (its sweep.toml differs); expected this sweep's "
                              "folder or a new one")


def run_sweep(sweep: Sweep, out: str | Path, *, workers: int = 2, scheduler: str | None = None,
              keep_runs: bool = False, retry_failed: bool = False, progress=None, dashboard=None) -> dict:
    """Run the sweep's missing trials into ``out`` and write ``results.parquet``, ``sweep.toml`` and
    ``summary.json`` {trials, completed, failed, wall_s}. ``workers`` = 0 runs in this process;
    otherwise a Dask ``LocalCluster`` of that many single-thread worker processes, or the cluster at
    ``scheduler``. A worker that dies has its trial retried on another (Dask's ``retries``).
    ``progress(task, fraction)`` is told the share of trials done, ``dashboard(link)`` Dask's
    dashboard address."""
    import pyarrow.parquet as pq

    from .io import atomic

    out = Path(out)
    check_sweep_dir(sweep, out)
    t0 = time.perf_counter()
    todo_all = trials(sweep)
    done = _done(out, retry_failed=retry_failed)
    todo = [t for t in todo_all if t.id not in done]
    keep = str((out / "runs").resolve()) if keep_runs else None
    with ExitStack() as stack:
        client = _client(stack, workers, scheduler) if todo and (workers > 0 or scheduler) else None  # before writing
        (out / "trials").mkdir(parents=True, exist_ok=True)
        atomic.write_text(out / "sweep.toml", sweep.to_toml())

        def finished(rec: dict) -> None:
            atomic.write_json(out / "trials" / f"{rec['trial']}.json", rec)
            done[rec["trial"]] = rec
            if progress is not None:
                progress("trials", len(done) / len(todo_all))

        if client is None:
            for t in todo:
                finished(run_trial(sweep, t, keep_dir=keep))
        else:
            from dask.distributed import as_completed

            if dashboard is not None:
                dashboard(client.dashboard_link)
            futures = [client.submit(run_trial, sweep, t, keep_dir=keep, key=f"trial-{t.id}", retries=2, pure=False)
                       for t in todo]
            for fut in as_completed(futures):
                finished(fut.result())
    records = [done[t.id] for t in todo_all if t.id in done]
    atomic.write_atomic(out / "results.parquet", lambda p: pq.write_table(results_table(records), p))
    failed = sum(r["status"] != "ok" for r in records)
    summary = {"trials": len(todo_all), "completed": len(records) - failed, "failed": failed,
               "wall_s": time.perf_counter() - t0}
    write_report(sweep, out, summary, rows=[r for r in records if r["status"] == "ok"])
    atomic.write_json(out / "summary.json", summary)
    return summary


_HEADLINE = {"run": ("metric.mae", "topology.correct", "rips.correct"), "pde": ("iou", "objective_final"),
             "field": ("rmse", "relative_error"),
             "explore": ("explore.coverage_union_final", "explore.entropy_final_bits")}


def _column(columns: list[str], key: str, prefix: str, what: str) -> str:
    """The column of ``key`` given with or without its ``param.``/``summary.`` prefix; refuses a
    missing one naming the closest choice."""
    for c in (key, f"{prefix}.{key}"):
        if c in columns:
            return c
    choices = [c[len(prefix) + 1:] for c in columns if c.startswith(prefix + ".")]
    near = difflib.get_close_matches(key, choices, n=1)
    raise ScenarioError(f"--{what} {key!r}: not a column of the sweep" + (f" (did you mean {near[0]!r}?)" if near
                                                                          else f"; expected one of {', '.join(choices[:8])}"))


def ok_rows(sweep_dir: str | Path) -> list[dict]:
    """The completed trials of a sweep folder's ``results.parquet``."""
    import pyarrow.parquet as pq

    from .errors import LogFormatError

    path = Path(sweep_dir) / "results.parquet"
    if not path.is_file():
        raise LogFormatError(f"{str(path)!r}: no results.parquet; expected a sweep folder (swarmmap sweep)")
    return [r for r in pq.read_table(path).to_pylist() if r.get("status") == "ok"]


def plot_columns(rows: list[dict], *, x: str, y: str, hue: str | None = None, facet: str | None = None) -> dict:
    """The columns of a plot: ``x``, ``hue`` and ``facet`` swept keys (``swarm.robots`` or
    ``param.swarm.robots``) or, for ``x``, a summary curve (``explore.series.t_s``), ``y`` a summary
    number or curve (``metric.mae`` or ``summary.metric.mae``)."""
    columns = sorted({k for r in rows for k in r})
    try:
        xc = _column(columns, x, "param", "x")
    except ScenarioError:
        xc = _column(columns, x, "summary", "x")
    return {"x": xc, "y": _column(columns, y, "summary", "y"),
            "hue": _column(columns, hue, "param", "hue") if hue else None,
            "facet": _column(columns, facet, "param", "facet") if facet else None}


def default_plots(sweep: Sweep, rows: list[dict]) -> list[dict]:
    """The plots of a sweep without ``[[plot]]``: its command's headline numbers against the first
    key with several values, one line per value of the second."""
    varied = [k for k, v in {**sweep.grid, **sweep.zipped}.items() if len({json.dumps(e) for e in v}) > 1]
    if not varied:
        return []
    present = {k for r in rows for k in r}
    return [{"x": varied[0], "y": y, **({"hue": varied[1]} if len(varied) > 1 else {})}
            for y in _HEADLINE[sweep.command] if f"summary.{y}" in present]


def write_report(sweep: Sweep, out: str | Path, summary: dict, *, rows: list[dict] | None = None) -> list[str]:
    """``figures/*.png`` of the sweep's plots (its ``[[plot]]`` tables, else :func:`default_plots`)
    and ``report.html``; returns the figures' paths relative to ``out``. ``rows``: the completed
    trials' records (default: read from ``results.parquet``)."""
    from . import viz
    from .io import atomic
    from .io.report import render_report

    out = Path(out)
    rows = ok_rows(out) if rows is None else rows
    figures = []
    for k, spec in enumerate(sweep.plots or default_plots(sweep, rows)):
        if not rows:
            break
        try:
            cols = plot_columns(rows, **{key: spec.get(key) for key in ("x", "y", "hue", "facet")})
        except ScenarioError as exc:  # a y the trials' summaries lack: the sweep's results stand, the plot is skipped
            summary.setdefault("warnings", []).append(f"plot[{k}] skipped: {exc}")
            continue
        name = f"figures/plot{k + 1}_{cols['y'].split('.', 1)[-1].replace('.', '_')}.png"
        atomic.write_png(out / name, viz.sweep_figure(rows, **cols, stat=spec.get("stat", STATS[0])))
        figures.append(name)
    atomic.write_text(out / "report.html", render_report(summary, figures, title=f"swarmmap sweep: {out.name}",
                                                         scenario_toml=sweep.to_toml()))
    return figures
