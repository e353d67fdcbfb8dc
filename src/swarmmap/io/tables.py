"""CSV tables in: one reader for every CSV the package reads (poses, readings, active fractions, fields)."""
from __future__ import annotations

from pathlib import Path


def read_csv(path: str | Path):
    """``pyarrow.csv.read_csv`` of ``path`` with its header decoded at once: a header that is not
    UTF-8 raises ``pyarrow.ArrowInvalid`` (a ``ValueError``) here, like any other unreadable CSV,
    instead of a ``UnicodeDecodeError`` where a column name is first used."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    table = pacsv.read_csv(path)
    try:
        table.column_names
    except UnicodeDecodeError:
        raise pa.ArrowInvalid("its header is not UTF-8 text") from None
    return table
