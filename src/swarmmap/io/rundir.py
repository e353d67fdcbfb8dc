"""Run directories: every computing command's output folder, and the one owner of its layout.

A run is staged in a hidden sibling folder and moved into place only when it completes, so a
failed run never leaves a half-written directory, and a re-run with ``force`` replaces the old one
in one step. Inside, every file is written atomically (:mod:`swarmmap.io.atomic`). The staging
folder's name carries the process id, so the next run removes what a killed one left.

The file names of a run are decided here; every artefact has a ``write_*`` / ``read_*`` pair in
:mod:`swarmmap.io.runfiles` (the npz keys are decided nowhere else); ``docs/outputs.md``
documents them.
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
        self.panels: dict = {}  # the report's interactive panels (Bokeh models) by title, in the order shown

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
    writer.text(REPORT, render_report(summary, writer.figures, title=title, scenario_toml=scenario_toml,
                                      panels=writer.panels))


def unreadable(run_dir, name: str, exc: Exception) -> RunDirError:
    """The one-line error for an artefact of a run that cannot be read (truncated, corrupt, foreign)."""
    why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return RunDirError(f"run directory {str(run_dir)!r}: {name} cannot be read ({why}); expected the file "
                       "swarmmap wrote (run the command that makes it again)")


#: what a damaged artefact raises on reading: numpy/zip, XML, JSON, text
DAMAGED = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, ET.ParseError, UnicodeDecodeError)


def read_summary(run_dir: str | Path) -> dict:
    """``summary.json`` of a run, or {} when it has none."""
    p = Path(run_dir) / SUMMARY
    if not p.is_file():
        return {}
    try:
        summary = json.loads(p.read_text())
    except DAMAGED as exc:
        raise unreadable(run_dir, SUMMARY, exc) from None
    if not isinstance(summary, dict):
        raise unreadable(run_dir, SUMMARY, ValueError("not a JSON object"))
    return summary
