"""PoseLog: the table every map is made from, one row per recorded sample (``poses.parquet``,
docs/outputs.md).

Columns: ``robot`` (int), ``t`` (s), ``x``, ``y`` (estimated mean, m), ``cxx``, ``cxy``, ``cyy``
(position covariance, m^2) and, in simulation, ``true_x``, ``true_y`` (m). The covariance is all
three columns or none: a log imported without one (a CARMEN log or a CSV of positions, no
``--sigma-m``) has none, which the occupancy grid of its scans does not need and the evidence maps
refuse (:attr:`PoseLog.has_covariance`).

A log is held in memory (:class:`PoseLog`) or read from Parquet one row group at a time
(:class:`PoseLogFile`, which :class:`PoseLogWriter` fills as a run records). Both offer ``len``,
``has_truth`` and ``chunks()``; the stages that read every sample (the evidence grid, the
simulation summary, the figures) go through ``chunks()``, so that their memory does not grow with
the number of samples.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import LogFormatError

REQUIRED = ("robot", "t", "x", "y")
COVARIANCE = ("cxx", "cxy", "cyy")
OPTIONAL = ("true_x", "true_y")
COLUMNS = REQUIRED + COVARIANCE + OPTIONAL
"""Every column, in the order of the Parquet files."""
CHUNK_ROWS = 1 << 16
"""Rows per chunk of :meth:`PoseLog.chunks`, and per Parquet row group of the files written here
(4.7 MB of the nine columns)."""


@dataclass(frozen=True, eq=False)
class PoseLog:
    """Column arrays of equal length; see the module docstring for the schema."""

    columns: dict[str, np.ndarray]

    @classmethod
    def from_arrays(cls, **cols) -> "PoseLog":
        out = {}
        for name in COLUMNS:
            if name in cols and cols[name] is not None:
                out[name] = np.asarray(cols[name], dtype=np.int64 if name == "robot" else np.float64)
        return cls(out)

    @classmethod
    def concat(cls, logs: list["PoseLog"]) -> "PoseLog":
        names = logs[0].columns.keys()
        return cls({k: np.concatenate([lg.columns[k] for lg in logs]) for k in names})

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def chunks(self, *, columns=None, rows: int | None = None):
        """The log in consecutive pieces of at most ``rows`` rows (views, no copy; default
        :data:`CHUNK_ROWS`); ``columns`` keeps only those (all by default)."""
        rows = rows or CHUNK_ROWS
        names = [k for k in self.columns if columns is None or k in columns]
        for a in range(0, max(len(self), 1), rows):
            yield PoseLog({k: self.columns[k][a:a + rows] for k in names})

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def has_truth(self) -> bool:
        return "true_x" in self.columns and "true_y" in self.columns

    @property
    def has_covariance(self) -> bool:
        return all(c in self.columns for c in COVARIANCE)

    @property
    def means(self) -> np.ndarray:
        """(n, 2) estimated positions, m."""
        return np.column_stack([self["x"], self["y"]])

    @property
    def covariances(self) -> np.ndarray:
        """(n, 2, 2) position covariances, m^2."""
        c = np.empty((len(self), 2, 2))
        c[:, 0, 0] = self["cxx"]
        c[:, 0, 1] = c[:, 1, 0] = self["cxy"]
        c[:, 1, 1] = self["cyy"]
        return c

    def errors(self) -> np.ndarray:
        """(n, 2) estimate minus truth, m (needs the truth columns)."""
        return self.means - np.column_stack([self["true_x"], self["true_y"]])

    def nees(self) -> np.ndarray:
        """Normalised estimation error squared e^T Sigma^-1 e per sample (chi-square(2) if consistent)."""
        e = self.errors()
        a, b, c = self["cxx"], self["cxy"], self["cyy"]
        det = a * c - b * b
        return (c * e[:, 0] ** 2 - 2 * b * e[:, 0] * e[:, 1] + a * e[:, 1] ** 2) / det

    def validate(self, *, source: str = "pose log", first_row: int = 0) -> "PoseLog":
        """Check the schema: columns present, at least one row, equal lengths, finite values, covariances
        positive definite. Rows are named counting from ``first_row`` (a chunk of a longer log)."""
        for name in REQUIRED:
            if name not in self.columns:
                raise LogFormatError(f"{source}: column {name!r} is missing; expected columns {', '.join(REQUIRED)}")
        have = [c for c in COVARIANCE if c in self.columns]
        if have and len(have) < 3:
            raise LogFormatError(f"{source}: covariance columns {', '.join(have)} without "
                                 f"{', '.join(c for c in COVARIANCE if c not in have)}; expected all three or none")
        n = len(self.columns["t"])
        if n == 0:
            raise LogFormatError(f"{source}: the pose log has no rows; expected at least one sample")
        for name, col in self.columns.items():
            if col.shape != (n,):
                raise LogFormatError(f"{source}: column {name!r} has shape {col.shape}, expected ({n},)")
            if col.dtype.kind == "f" and not np.all(np.isfinite(col)):
                k = int(np.flatnonzero(~np.isfinite(col))[0])
                raise LogFormatError(f"{source}: column {name!r} row {first_row + k} = {col[k]}: "
                                     "expected a finite number")
        if not have:
            return self
        a, b, c = self["cxx"], self["cxy"], self["cyy"]
        bad = ~((a > 0) & (c > 0) & (a * c - b * b > 0))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise LogFormatError(
                f"{source}: row {first_row + k} covariance [[{a[k]:g}, {b[k]:g}], [{b[k]:g}, {c[k]:g}]] m^2: "
                "expected symmetric positive definite"
            )
        return self

    def to_arrow(self):
        import pyarrow as pa

        return pa.table({k: self.columns[k] for k in COLUMNS if k in self.columns})

    @classmethod
    def from_arrow(cls, table, *, source: str = "pose log", validate: bool = True, first_row: int = 0) -> "PoseLog":
        cols = {}
        for name in table.column_names:
            if name in COLUMNS:
                arr = table.column(name).to_numpy(zero_copy_only=False)
                if arr.dtype.kind not in "iuf":
                    raise LogFormatError(f"{source}: column {name!r} has type {table.schema.field(name).type}, expected numbers")
                cols[name] = arr
        log = cls.from_arrays(**cols)
        return log.validate(source=source, first_row=first_row) if validate else log


class PoseLogFile:
    """A PoseLog Parquet file, read one row group at a time by :meth:`chunks` (a streamed run's log).

    Opening reads only the file's metadata; :meth:`validate` checks every row group as
    :meth:`PoseLog.validate` does, :meth:`read` loads the whole log. Files written here have row
    groups of :data:`CHUNK_ROWS` rows; another writer's row groups are read as they are.
    """

    def __init__(self, path: str | Path):
        import pyarrow as pa
        import pyarrow.parquet as pq

        self.path = Path(path)
        self.source = f"pose log {self.path.name}"
        try:
            meta = pq.ParquetFile(self.path).metadata
        except (OSError, pa.ArrowException) as exc:
            raise LogFormatError(f"pose log {str(self.path)!r}: cannot read it as Parquet ({exc})") from None
        self.num_rows = meta.num_rows
        self.names = tuple(meta.schema.names)

    def __len__(self) -> int:
        return self.num_rows

    @property
    def has_truth(self) -> bool:
        return "true_x" in self.names and "true_y" in self.names

    @property
    def has_covariance(self) -> bool:
        return all(c in self.names for c in COVARIANCE)

    def chunks(self, *, columns=None, validate: bool = False):
        """The log one row group at a time, as PoseLogs of the ``columns`` asked for (all by default)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        f = pq.ParquetFile(self.path)
        cols = None if columns is None else [c for c in self.names if c in columns]
        first = 0
        try:
            for g in range(f.num_row_groups):
                table = f.read_row_group(g, columns=cols, use_threads=False)
                yield PoseLog.from_arrow(table, source=self.source, validate=validate, first_row=first)
                first += table.num_rows
        finally:
            pa.default_memory_pool().release_unused()  # Arrow's allocator keeps a pass's pages otherwise (60 MB)

    def validate(self) -> "PoseLogFile":
        """Check the schema and every row (raises LogFormatError naming the first bad one)."""
        if self.num_rows == 0:
            raise LogFormatError(f"{self.source}: the pose log has no rows; expected at least one sample")
        for _ in self.chunks(validate=True):
            pass
        return self

    def read(self) -> PoseLog:
        """The whole log in memory."""
        return PoseLog.concat(list(self.chunks()))


class PoseLogWriter:
    """Appends PoseLogs to a Parquet file in row groups of :data:`CHUNK_ROWS` rows, holding at most
    one row group in memory. The file appears at ``path`` on :meth:`close` (atomically; nothing is
    left on an exception inside ``with``) and has the bytes :func:`write_parquet` gives the same rows."""

    def __init__(self, path: str | Path):
        from .io.atomic import atomic_path

        self.path = Path(path)
        self._target = atomic_path(self.path)
        self._tmp = self._target.__enter__()
        self._writer = None
        self._pending: list[PoseLog] = []
        self._rows = 0

    def append(self, log: PoseLog) -> None:
        self._pending.append(log)
        self._rows += len(log)
        if self._rows >= CHUNK_ROWS:
            self._flush(final=False)

    def _flush(self, *, final: bool) -> None:
        import pyarrow.parquet as pq

        if not self._pending:
            return
        log = PoseLog.concat(self._pending)
        whole = len(log) if final else len(log) - len(log) % CHUNK_ROWS
        table = log.to_arrow()
        if self._writer is None:
            self._writer = pq.ParquetWriter(self._tmp, table.schema, compression="zstd")
        if whole:
            self._writer.write_table(table.slice(0, whole), row_group_size=CHUNK_ROWS)
        rest = PoseLog({k: v[whole:] for k, v in log.columns.items()})
        self._pending, self._rows = ([rest], len(rest)) if len(rest) else ([], 0)

    def close(self) -> PoseLogFile:
        """Write what is pending, close the file and move it into place."""
        import pyarrow as pa

        self._flush(final=True)
        if self._writer is None:
            raise LogFormatError(f"pose log {self.path.name}: nothing was recorded; expected at least one sample")
        self._writer.close()
        self._target.__exit__(None, None, None)
        pa.default_memory_pool().release_unused()
        return PoseLogFile(self.path)

    def abort(self) -> None:
        """Discard the file."""
        if self._writer is not None:
            self._writer.close()
        stop = RuntimeError("pose log writer aborted")
        self._target.__exit__(RuntimeError, stop, None)  # atomic_path deletes the temporary

    def __enter__(self) -> "PoseLogWriter":
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if kind is not None:
            self.abort()


def unique_values(log, column: str) -> np.ndarray:
    """The sorted distinct values of one column of a PoseLog or PoseLogFile (``robot``, ``t``)."""
    out = np.empty(0, np.int64 if column == "robot" else float)
    for c in log.chunks(columns=(column,)):
        out = np.union1d(out, c[column])
    return out


def select(log, *, robots=None, times=None) -> PoseLog:
    """The rows of a PoseLog or PoseLogFile whose robot is in ``robots`` and whose t is in ``times``
    (either None: every one), in memory."""
    parts = []
    for c in log.chunks():
        keep = np.ones(len(c), bool)
        if robots is not None:
            keep &= np.isin(c["robot"], robots)
        if times is not None:
            keep &= np.isin(c["t"], times)
        parts.append(PoseLog({k: v[keep] for k, v in c.columns.items()}))
    return PoseLog.concat(parts)


def time_means(log) -> dict[str, np.ndarray]:
    """Per recorded time: ``t_s`` (the distinct times, s) and the mean over the samples at each of
    ``sigma_m`` (sqrt of the mean of the covariance's diagonal, m) and, with the truth, ``error_m``
    (|estimate - truth|, m) and ``nees``."""
    ts = unique_values(log, "t")
    n = np.zeros(ts.size)
    sums = {k: np.zeros(ts.size) for k in (("sigma_m", "error_m", "nees") if log.has_truth else ("sigma_m",))}
    for c in log.chunks():
        k = np.searchsorted(ts, c["t"])
        n += np.bincount(k, minlength=ts.size)
        sums["sigma_m"] += np.bincount(k, np.sqrt(0.5 * (c["cxx"] + c["cyy"])), minlength=ts.size)
        if log.has_truth:
            sums["error_m"] += np.bincount(k, np.linalg.norm(c.errors(), axis=1), minlength=ts.size)
            sums["nees"] += np.bincount(k, c.nees(), minlength=ts.size)
    return {"t_s": ts, **{name: v / n for name, v in sums.items()}}


def write_parquet(path: str | Path, log: PoseLog) -> Path:
    """Atomically write ``log`` as Parquet in row groups of :data:`CHUNK_ROWS` rows (deterministic
    bytes for the same data)."""
    from .io.atomic import write_parquet as write_table

    return write_table(path, log.to_arrow(), row_group_rows=CHUNK_ROWS)


def read_parquet(path: str | Path) -> PoseLog:
    """Read and validate a PoseLog Parquet file (raises LogFormatError naming the problem)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise LogFormatError(f"pose log {str(path)!r}: cannot read it as Parquet ({exc})") from None
    return PoseLog.from_arrow(table, source=f"pose log {path.name}")
