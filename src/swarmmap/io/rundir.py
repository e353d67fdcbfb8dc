"""Run directories: every computing command's output folder.

A run is staged in a hidden sibling folder and moved into place only when it completes, so a
failed run never leaves a half-written directory, and a re-run with ``force`` replaces the old one
in one step. Inside, every file is written atomically (:mod:`swarmmap.io.atomic`).
"""
from __future__ import annotations

import contextlib
import shutil
import tempfile
from pathlib import Path

from ..errors import RunDirError
from . import atomic


def check_out_dir(out: str | Path, *, force: bool) -> Path:
    """Refuse ``out`` if it is a file, or a non-empty folder and ``force`` is False."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise RunDirError(f"--out {str(out)!r}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise RunDirError(f"--out {str(out)!r}: directory is not empty (use --force to replace it)")
    return out


class RunWriter:
    """Writes the files of one run into a staging folder; paths are relative to the run root."""

    def __init__(self, root: Path):
        self.root = root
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
        if rel not in self.figures:
            self.figures.append(rel)
        return p


@contextlib.contextmanager
def run_directory(out: str | Path, *, force: bool = False, keep: str | Path | None = None):
    """Context manager yielding a :class:`RunWriter`; on success the run replaces ``out``.

    ``keep``: an existing run directory whose files are copied into the staging folder first
    (to update a run in one step). On an exception the staging folder is deleted and ``out``
    is left as it was.
    """
    out = check_out_dir(out, force=force).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".staging", dir=out.parent))
    try:
        if keep is not None:
            shutil.copytree(keep, stage, dirs_exist_ok=True)
        yield RunWriter(stage)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    stage.chmod(0o755)  # mkdtemp makes it private
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.{stage.name}.old")
        out.rename(old)
    stage.rename(out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
