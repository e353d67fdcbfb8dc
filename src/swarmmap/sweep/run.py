"""Running a sweep's trials: in this process or on Dask, each record written as it finishes, so
that a rerun resumes; ``results.parquet`` gathered at the end (:mod:`swarmmap.sweep`)."""
from __future__ import annotations

import json
import os
import shutil
import socket
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

from ..io.tables import flatten
from .results import write_report
from .spec import Sweep, Trial, scenario_for, trials


def run_trial(sweep: Sweep, trial: Trial, *, keep_dir: str | None = None) -> dict:
    """Run one trial and return its record: id, parameters, seed, the flattened summary, status
    (``ok`` or ``failed``), the error's line, wall time (s) and worker. Never raises for the trial's
    own errors, so one bad trial does not stop the sweep."""
    from ..io.rundir import run_directory
    from ..pipeline import explore_run, field_run, pde_run, run_scenario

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

    from ..errors import SwarmmapError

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
    from ..errors import RunDirError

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

    from ..io import atomic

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
