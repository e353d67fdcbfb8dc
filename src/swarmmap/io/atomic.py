"""Atomic file writes: write to a temporary file in the same folder, then rename over the target."""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Callable

_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path``; on a clean exit it is renamed to ``path``, on an
    exception deleted (for writers that fill a file piece by piece)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # the temporary keeps the real extension last: writers that infer the format from it work
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp creates files private to the owner
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: str | Path, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` and rename the result to ``path``; on failure nothing is left behind."""
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Atomically write ``data`` to ``path``."""
    return write_atomic(path, lambda t: t.write_bytes(data))


def write_text(path: str | Path, text: str) -> Path:
    """Atomically write UTF-8 ``text`` to ``path``."""
    return write_atomic(path, lambda t: t.write_text(text, encoding="utf-8"))


def write_parquet(path: str | Path, table, *, row_group_rows: int | None = None) -> Path:
    """Atomically write a pyarrow ``table`` as zstd-compressed Parquet (the same bytes for the same
    data), in row groups of ``row_group_rows`` rows (pyarrow's default when None)."""
    import pyarrow.parquet as pq

    return write_atomic(path, lambda t: pq.write_table(table, t, compression="zstd", row_group_size=row_group_rows))


def write_png(path: str | Path, fig, *, dpi: int = 120) -> Path:
    """Atomically save a matplotlib figure as PNG."""
    return write_atomic(path, lambda t: fig.savefig(t, format="png", dpi=dpi))


def _jsonable(obj):
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_json(path: str | Path, obj) -> Path:
    """Atomically write ``obj`` as indented JSON (numpy scalars and arrays allowed)."""
    return write_text(path, json.dumps(obj, indent=2, default=_jsonable, allow_nan=True) + "\n")
