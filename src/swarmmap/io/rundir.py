"""Run directories: every computing command's output folder, and the one owner of its layout.

A run is staged in a hidden sibling folder and moved into place only when it completes, so a
failed run never leaves a half-written directory, and a re-run with ``force`` replaces the old one
in one step. Inside, every file is written atomically (:mod:`swarmmap.io.atomic`). The staging
folder's name carries the process id, so the next run removes what a killed one left.

Every artefact has a ``write_*`` / ``read_*`` pair here (the file names and npz keys are
decided nowhere else); ``docs/outputs.md`` documents them.
"""
from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tempfile
import warnings
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ParameterError, RunDirError
from . import atomic

SCENARIO = "scenario.toml"
SUMMARY = "summary.json"
REPORT = "report.html"
POSES = "poses.parquet"
EVIDENCE = "evidence.npz"
ROADMAP = "roadmap.graphml"
ROS_MAP = "map.yaml"
ROUTE = "route.geojson"
FEATURE = "K.npz"
FIELD = "field.npz"
METRICS = "metrics.parquet"
MAPS = "maps.npz"
SCANS = "scans.parquet"


RUN_ENTRIES = frozenset({SCENARIO, SUMMARY, REPORT, POSES, EVIDENCE, ROADMAP, ROS_MAP, "map.pgm", ROUTE, FEATURE,
                         FIELD, METRICS, MAPS, SCANS, "figures"})
"""What a run directory may hold: the only names ``force`` lets a run replace."""


def _not_ours(path: Path) -> str | None:
    """Why folder ``path`` is not a run directory, or None when it is one: a run directory's
    ``summary.json`` is a JSON object naming the swarmmap version that wrote it, and it holds
    nothing but :data:`RUN_ENTRIES` (and the hidden temporary files of an atomic write). Only such
    a folder is replaced by ``force``."""
    try:
        summary = json.loads((path / SUMMARY).read_text())
        names = sorted(p.name for p in path.iterdir())
    except (OSError, ValueError):
        return f"it has no {SUMMARY} of swarmmap's"
    if not (isinstance(summary, dict) and isinstance(summary.get("swarmmap"), str)):
        return f"its {SUMMARY} was not written by swarmmap"
    foreign = [n for n in names if n not in RUN_ENTRIES and not (n.startswith(".") and ".tmp-" in n)]
    return f"it holds {', '.join(foreign[:3])}{' ...' if len(foreign) > 3 else ''}" if foreign else None


def _protected(path: Path) -> str | None:
    """Why ``path`` (resolved, existing) must never be replaced, or None."""
    cwd = Path.cwd().resolve()
    if path == cwd or path in cwd.parents:
        return "the current folder or one of its parents"
    if path == Path.home().resolve():
        return "the home folder"
    if os.path.ismount(path):
        return "a mount point"
    return None


def check_out_dir(out: str | Path, *, force: bool, keep: str | Path | None = None) -> Path:
    """Refuse an ``out`` that a run must not replace: a file; the current folder, a parent of it, the
    home folder or a mount point; a non-empty folder without ``force``; with ``force``, a
    non-empty folder that is not a run directory (:func:`_not_ours`), unless it is
    ``keep``, whose files the run copies first. Refuses, with a :class:`ParameterError` naming
    ``out``, before anything is computed; so is a folder the run could not be written beside."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ParameterError("out", str(out), "a directory (it exists and is not one)")
    if out.is_dir():
        why = _protected(out.resolve())
        if why is not None:
            raise ParameterError("out", str(out), f"a folder of its own for the run; it is {why}, which is never replaced")
        if any(out.iterdir()):
            if not force:
                raise ParameterError("out", str(out), "an empty or new directory (use force to replace it)")
            why = None if keep is not None and Path(keep).resolve() == out.resolve() else _not_ours(out)
            if why is not None:
                raise ParameterError("out", str(out), f"a run directory to replace (the summary.json swarmmap writes "
                                     f"and nothing else); {why}, so nothing was touched")
    parent = out.resolve().parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError("out", str(out), f"a folder that can be written ({parent} is not writable)")
    return out


class RunWriter:
    """Writes the files of one run into a staging folder; paths are relative to the run root."""

    def __init__(self, root: Path):
        self.root = root
        self.caught: list = []  # the warnings raised while the run computed (run_directory records them)
        figs = root / "figures"
        self.figures: list[str] = sorted(f"figures/{p.name}" for p in figs.glob("*.png")) if figs.is_dir() else []

    def path(self, rel: str) -> Path:
        p = self.root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        return p

    def text(self, rel: str, text: str) -> Path:
        return atomic.write_text(self.path(rel), text)

    def json(self, rel: str, obj) -> Path:
        return atomic.write_json(self.path(rel), obj)

    def file(self, rel: str, writer) -> Path:
        """Atomically create ``rel`` with ``writer(tmp_path)``."""
        return atomic.write_atomic(self.path(rel), writer)

    def figure(self, rel: str, fig) -> Path:
        """Save a matplotlib figure as PNG under ``figures/`` and remember it for the report."""
        rel = rel if rel.startswith("figures/") else f"figures/{rel}"
        p = atomic.write_png(self.path(rel), fig)
        self._remember(rel)
        return p

    def animation(self, rel: str, save) -> Path:
        """Create an animation under ``figures/`` with ``save(tmp_path)`` (e.g. :func:`swarmmap.viz.save_gif`)
        and remember it for the report."""
        rel = rel if rel.startswith("figures/") else f"figures/{rel}"
        p = self.file(rel, save)
        self._remember(rel)
        return p

    def _remember(self, rel: str) -> None:
        if rel not in self.figures:
            self.figures.append(rel)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_staging(out: Path) -> list[Path]:
    """Delete the staging (and half-replaced ``.old``) folders of ``out`` whose process is dead."""
    pattern = re.compile(rf"^\.{re.escape(out.name)}\.(\d+)\.[^/]*\.(staging|old)$")
    removed = []
    if not out.parent.is_dir():
        return removed
    for p in out.parent.iterdir():
        m = pattern.match(p.name)
        if m and p.is_dir() and int(m.group(1)) != os.getpid() and not _alive(int(m.group(1))):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


@contextlib.contextmanager
def run_directory(out: str | Path, *, force: bool = False, keep: str | Path | None = None):
    """Context manager yielding a :class:`RunWriter`; on success the run replaces ``out``.

    ``keep``: an existing run directory whose files are copied into the staging folder first
    (to update a run in one step). On an exception the staging folder is deleted and ``out``
    is left as it was.
    """
    out = check_out_dir(out, force=force, keep=keep).resolve()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_staging(out)
        stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.{os.getpid()}.", suffix=".staging", dir=out.parent))
    except OSError as exc:
        raise RunDirError(f"--out {str(out)!r}: cannot create a folder beside it ({exc.strerror})") from None
    try:
        if keep is not None:
            shutil.copytree(keep, stage, dirs_exist_ok=True)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for quiet in (DeprecationWarning, PendingDeprecationWarning, FutureWarning):  # the libraries' own
                warnings.simplefilter("ignore", quiet)
            writer = RunWriter(stage)
            writer.caught = caught
            yield writer
        stage.chmod(0o755)  # mkdtemp makes it private
        _replace(stage, out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _replace(stage: Path, out: Path) -> None:
    """Move the finished ``stage`` to ``out``, the old ``out`` aside first and deleted last; a failed
    move puts the old one back and raises :class:`RunDirError`."""
    old = None
    try:
        if out.exists():
            old = stage.with_name(stage.name[: -len(".staging")] + ".old")
            out.rename(old)
        stage.rename(out)
    except OSError as exc:
        if old is not None and old.exists() and not out.exists():
            old.rename(out)
        raise RunDirError(f"--out {str(out)!r}: cannot move the finished run into place ({exc.strerror}); "
                          "nothing was changed") from None
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _need(run_dir: Path, name: str, hint: str) -> Path:
    p = Path(run_dir) / name
    if not p.is_file():
        raise RunDirError(f"run directory {str(run_dir)!r}: {name} is missing ({hint})")
    return p


# ---- summary, report, scenario -------------------------------------------------------------------

def _non_finite(obj, where: str = "") -> list[str]:
    """Replace, in place, every NaN or infinite float of a summary by None; returns their keys."""
    found = []
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) else ()
    for k, v in list(items):
        name = f"{where}.{k}" if isinstance(obj, dict) and where else str(k) if isinstance(obj, dict) else f"{where}[{k}]"
        if isinstance(v, (float, np.floating)) and not np.isfinite(v):
            obj[k] = None
            found.append(name)
        elif isinstance(v, (dict, list)):
            found += _non_finite(v, name)
    return found


def finish_run(writer: RunWriter, summary: dict, *, title: str, scenario_toml: str | None = None) -> None:
    """Write ``summary.json`` and ``report.html`` (which shows every figure written so far).

    The summary never holds NaN or infinity: such a number is written as null and named in the
    summary's ``warnings``, beside the numerical warnings (numpy's, scipy's) the run raised, which
    are not printed raw."""
    from .report import render_report

    notes = list(summary.get("warnings", []))
    for w in writer.caught:
        line = f"{w.category.__name__}: {str(w.message).splitlines()[0] if str(w.message) else ''}"
        if line not in notes:
            notes.append(line)
    bad = _non_finite(summary)
    if bad:
        shown = ", ".join(bad[:4]) + (f" and {len(bad) - 4} more" if len(bad) > 4 else "")
        notes.append(f"not a finite number, written as null: {shown}")
    if notes:
        summary["warnings"] = notes
    writer.json(SUMMARY, summary)
    writer.text(REPORT, render_report(summary, writer.figures, title=title, scenario_toml=scenario_toml))


def _unreadable(run_dir, name: str, exc: Exception) -> RunDirError:
    """The one-line error for an artefact of a run that cannot be read (truncated, corrupt, foreign)."""
    why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return RunDirError(f"run directory {str(run_dir)!r}: {name} cannot be read ({why}); expected the file "
                       "swarmmap wrote (run the command that makes it again)")


# what a damaged artefact raises on reading: numpy/zip, XML, JSON, text
_DAMAGED = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, ET.ParseError, UnicodeDecodeError)


def read_summary(run_dir: str | Path) -> dict:
    """``summary.json`` of a run, or {} when it has none."""
    p = Path(run_dir) / SUMMARY
    if not p.is_file():
        return {}
    try:
        summary = json.loads(p.read_text())
    except _DAMAGED as exc:
        raise _unreadable(run_dir, SUMMARY, exc) from None
    if not isinstance(summary, dict):
        raise _unreadable(run_dir, SUMMARY, ValueError("not a JSON object"))
    return summary


def write_scenario(writer: RunWriter, scenario) -> str:
    """``scenario.toml``: the fully resolved scenario; returns its text."""
    from ..scenario import scenario_to_toml

    text = scenario_to_toml(scenario)
    writer.text(SCENARIO, text)
    return text


def read_scenario(run_dir: str | Path):
    """The swarm scenario of a run (``scenario.toml``)."""
    from ..scenario import load_scenario

    return load_scenario(_need(run_dir, SCENARIO, "make one with `swarmmap simulate`"))


# ---- poses ---------------------------------------------------------------------------------------

def write_poses(writer: RunWriter, log) -> Path:
    """``poses.parquet``: the PoseLog (a PoseLogFile is copied)."""
    from ..poselog import PoseLogFile, write_parquet

    if isinstance(log, PoseLogFile):
        return writer.file(POSES, lambda t: shutil.copyfile(log.path, t))
    return write_parquet(writer.path(POSES), log)


def read_poses(run_dir: str | Path):
    """The validated PoseLog of a run, in memory."""
    from ..poselog import read_parquet

    return read_parquet(_need(run_dir, POSES, "make one with `swarmmap simulate`"))


def open_poses(run_dir: str | Path):
    """The validated PoseLog of a run as a :class:`~swarmmap.poselog.PoseLogFile`, read chunk by
    chunk (so mapping a long run does not hold its samples)."""
    from ..poselog import PoseLogFile

    return PoseLogFile(_need(run_dir, POSES, "make one with `swarmmap simulate`")).validate()


# ---- maps ----------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class SavedMaps:
    """The maps of a run as :func:`read_maps` reads them: the grid, p_f, the obstacle cells and,
    when the run made the topological map, the AGVD (cells, nearest-source labels, clearance in m)
    and the roadmap graph."""

    grid: object
    p_free: np.ndarray
    occupied: np.ndarray
    labels: np.ndarray | None = None
    agvd_cells: np.ndarray | None = None
    clearance_m: np.ndarray | None = None
    roadmap: object | None = None


def write_maps(writer: RunWriter, maps) -> None:
    """``evidence.npz`` (p_free, score, count, occupied, the grid, and with a roadmap the AGVD cells,
    obstacle labels and clearance), ``roadmap.graphml`` and ``map.yaml`` + ``map.pgm`` of a
    :class:`~swarmmap.maps.stage.MapResult`."""
    import networkx as nx

    from ..maps import metric
    from .rosmap import write_ros_map

    grid, ev = maps.grid, maps.evidence
    arrays = {"p_free": ev.p_free, "score": ev.score, "count": ev.count, "occupied": maps.occupied,
              "origin_m": np.array(grid.origin_m), "cell_m": np.array(grid.cell_m)}
    if maps.roadmap is not None:
        arrays.update(agvd=maps.agvd.cells, labels=maps.segmentation.labels, clearance_m=maps.agvd.clearance_m)
        writer.file(ROADMAP, lambda t: nx.write_graphml(maps.roadmap, t))
    if maps.metric is not None:
        write_ros_map(writer.path(ROS_MAP), grid, metric.occupancy_for_ros(maps.occupied))
    writer.file(EVIDENCE, lambda t: np.savez_compressed(t, **arrays))


def read_maps(run_dir: str | Path, *, need_roadmap: bool = False) -> SavedMaps:
    """The maps :func:`write_maps` wrote; ``need_roadmap`` refuses a run whose last map had none."""
    import networkx as nx

    from ..grid import GridGeometry

    hint = "run `swarmmap map RUN_DIR --method topological` first"
    path = _need(run_dir, EVIDENCE, hint)
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:  # the file closed on a damaged one too
            occupied = z["occupied"]
            grid = GridGeometry(origin_m=tuple(z["origin_m"]), cell_m=tuple(z["cell_m"]), shape=occupied.shape)
            has = "agvd" in z.files
            extra = {"labels": z["labels"], "agvd_cells": z["agvd"], "clearance_m": z["clearance_m"]} if has else {}
            p_free = z["p_free"]
    except _DAMAGED as exc:
        raise _unreadable(run_dir, EVIDENCE, exc) from None
    if need_roadmap and not has:
        raise RunDirError(f"run directory {str(run_dir)!r}: its last map has no roadmap ({hint})")
    try:
        graph = nx.read_graphml(_need(run_dir, ROADMAP, hint)) if has else None
    except RunDirError:
        raise
    except (*_DAMAGED, nx.NetworkXError) as exc:
        raise _unreadable(run_dir, ROADMAP, exc) from None
    return SavedMaps(grid=grid, p_free=p_free, occupied=occupied, roadmap=graph, **extra)


def write_route(run_dir: str | Path, route_geojson: dict) -> Path:
    """``route.geojson`` of ``swarmmap plan`` (written atomically into a finished run)."""
    return atomic.write_json(Path(run_dir) / ROUTE, route_geojson)


# ---- chapter 3 and chapter 8 ---------------------------------------------------------------------

def write_feature(writer: RunWriter, result) -> None:
    """``K.npz`` of a :class:`~swarmmap.pde.experiment.FeatureMap`: K, the indicator map, the true
    feature, the objective history, the deployments used and the domain's side (m)."""
    inv = result.inversion
    writer.file(FEATURE, lambda t: np.savez_compressed(
        t, K=inv.K, indicator=result.indicator.K, truth=result.truth, history=inv.history,
        used=np.array(inv.used), size_m=result.size_m))


def read_feature(run_dir: str | Path) -> dict[str, np.ndarray]:
    """The arrays of ``K.npz`` by name."""
    with np.load(_need(run_dir, FEATURE, "run `swarmmap pde` first")) as z:
        return {k: z[k] for k in z.files}


def write_field(writer: RunWriter, result) -> None:
    """``field.npz`` of a :class:`~swarmmap.field.experiment.FieldEstimate`: node positions,
    accessible nodes, true (absent for measured readings), estimated and baseline fields, and the
    sampled data with their times (s)."""
    truth = {} if result.x_true is None else {"x_true": result.x_true}
    writer.file(FIELD, lambda t: np.savez_compressed(
        t, positions=result.network.positions, accessible=result.accessible, x_estimate=result.reconstruction.x0,
        x_baseline=result.baseline, y_hat=result.y_hat, times_s=result.dynamics.s.times, **truth))


def read_field(run_dir: str | Path) -> dict[str, np.ndarray]:
    """The arrays of ``field.npz`` by name."""
    with np.load(_need(run_dir, FIELD, "run `swarmmap field` first")) as z:
        return {k: z[k] for k in z.files}


def write_exploration(writer: RunWriter, result, *, threshold: float) -> None:
    """``metrics.parquet`` (t_s, robot, coverage, entropy_bits, misclassified (at the result's fixed
    threshold) and the swarm's coverage_union: one row per robot and recorded time), ``maps.npz`` (every robot's P (robots, ny, nx) and observed
    mask, the grid) and ``map.yaml`` + ``map.pgm`` (robot 0's map thresholded at ``threshold``,
    unobserved cells unknown) of a :class:`~swarmmap.explore.run.Exploration`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..maps import metric
    from .rosmap import write_ros_map

    t, cov, ent = result.times_s, result.coverage, result.entropy_bits
    n = cov.shape[1]
    table = pa.table({"t_s": np.repeat(t, n), "robot": np.tile(np.arange(n), len(t)), "coverage": cov.ravel(),
                      "entropy_bits": ent.ravel(), "misclassified": result.misclassified.ravel(),
                      "coverage_union": np.repeat(result.coverage_union, n)})
    writer.file(METRICS, lambda f: pq.write_table(table, f, compression="zstd"))
    ps, obs = zip(*(m.occupancy() for m in result.maps))
    grid = result.maps[0].grid
    writer.file(MAPS, lambda f: np.savez_compressed(f, p_occupied=np.array(ps), observed=np.array(obs),
                                                    origin_m=np.array(grid.origin_m), cell_m=np.array(grid.cell_m)))
    write_ros_map(writer.path(ROS_MAP), grid, metric.occupancy_for_ros(ps[0] >= threshold, observed=obs[0]))


def write_import(writer: RunWriter, imported) -> None:
    """``poses.parquet`` and, where the log has laser scans, ``scans.parquet`` of an imported log
    (:class:`~swarmmap.io.logs.Imported`)."""
    from . import scans as scans_io

    write_poses(writer, imported.log)
    if imported.scans is not None:
        writer.file(SCANS, lambda f: scans_io.write_parquet(f, imported.scans))


def write_bag_import(writer: RunWriter, bag, *, topics=None, sigma_m=None):
    """``poses.parquet`` streamed from a ROS bag (:func:`~swarmmap.io.logs.import_rosbag`) and
    ``scans.parquet`` where it has laser scans; returns the import (its log a preview)."""
    from . import scans as scans_io
    from .logs import import_rosbag

    imported = import_rosbag(bag, writer.path(POSES), topics=topics, sigma_m=sigma_m)
    if imported.scans is not None:
        writer.file(SCANS, lambda f: scans_io.write_parquet(f, imported.scans))
    return imported


def read_scans(run_dir: str | Path):
    """The Scans table of an imported run (``swarmmap import``)."""
    from . import scans as scans_io

    return scans_io.read_parquet(_need(run_dir, SCANS, "an imported log with laser scans: swarmmap import"))
