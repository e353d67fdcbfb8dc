"""Tables in and out: one reader for every CSV the package reads (poses, readings, active
fractions, fields), and one flattener of nested summaries into dotted names (the report's rows,
a sweep's columns)."""
from __future__ import annotations

from collections.abc import Iterator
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


def dotted(obj: dict, prefix: str = "") -> Iterator[tuple[str, object]]:
    """Every leaf of a nested dict as (dotted name, value), in the dict's order:
    ``{"a": {"b": 1}}`` gives ``("a.b", 1)``."""
    for key, value in obj.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict):
            yield from dotted(value, name)
        else:
            yield name, value


def flatten(obj: dict) -> dict:
    """The numbers, strings, booleans, None and lists of numbers (curves such as
    ``explore.series``) of a nested dict by dotted name (:func:`dotted`); other lists are left out."""
    out = {}
    for name, value in dotted(obj):
        if isinstance(value, (int, float, str, bool)) or value is None:
            out[name] = value
        elif (isinstance(value, list) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                          for v in value)):
            out[name] = [float(v) for v in value] if any(isinstance(v, float) for v in value) else list(value)
    return out
