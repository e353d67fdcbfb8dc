"""PoseLog: the table every map is made from, one row per recorded sample (DESIGN.md contract).

Columns: ``robot`` (int), ``t`` (s), ``x``, ``y`` (estimated mean, m), ``cxx``, ``cxy``, ``cyy``
(position covariance, m^2) and, in simulation, ``true_x``, ``true_y`` (m).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import LogFormatError

REQUIRED = ("robot", "t", "x", "y", "cxx", "cxy", "cyy")
OPTIONAL = ("true_x", "true_y")


@dataclass(frozen=True, eq=False)
class PoseLog:
    """Column arrays of equal length; see the module docstring for the schema."""

    columns: dict[str, np.ndarray]

    @classmethod
    def from_arrays(cls, **cols) -> "PoseLog":
        out = {}
        for name in REQUIRED + OPTIONAL:
            if name in cols and cols[name] is not None:
                out[name] = np.asarray(cols[name], dtype=np.int64 if name == "robot" else np.float64)
        return cls(out)

    @classmethod
    def concat(cls, logs: list["PoseLog"]) -> "PoseLog":
        names = logs[0].columns.keys()
        return cls({k: np.concatenate([lg.columns[k] for lg in logs]) for k in names})

    def __len__(self) -> int:
        return len(self.columns["t"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def has_truth(self) -> bool:
        return "true_x" in self.columns and "true_y" in self.columns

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

    def validate(self, *, source: str = "pose log") -> "PoseLog":
        """Check the schema: columns present, at least one row, equal lengths, finite values, covariances
        positive definite."""
        for name in REQUIRED:
            if name not in self.columns:
                raise LogFormatError(f"{source}: column {name!r} is missing; expected columns {', '.join(REQUIRED)}")
        n = len(self.columns["t"])
        if n == 0:
            raise LogFormatError(f"{source}: the pose log has no rows; expected at least one sample")
        for name, col in self.columns.items():
            if col.shape != (n,):
                raise LogFormatError(f"{source}: column {name!r} has shape {col.shape}, expected ({n},)")
            if col.dtype.kind == "f" and not np.all(np.isfinite(col)):
                k = int(np.flatnonzero(~np.isfinite(col))[0])
                raise LogFormatError(f"{source}: column {name!r} row {k} = {col[k]}: expected a finite number")
        a, b, c = self["cxx"], self["cxy"], self["cyy"]
        bad = ~((a > 0) & (c > 0) & (a * c - b * b > 0))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise LogFormatError(
                f"{source}: row {k} covariance [[{a[k]:g}, {b[k]:g}], [{b[k]:g}, {c[k]:g}]] m^2: "
                "expected symmetric positive definite"
            )
        return self

    def to_arrow(self):
        import pyarrow as pa

        return pa.table({k: self.columns[k] for k in REQUIRED + OPTIONAL if k in self.columns})

    @classmethod
    def from_arrow(cls, table, *, source: str = "pose log") -> "PoseLog":
        cols = {}
        for name in table.column_names:
            if name in REQUIRED + OPTIONAL:
                arr = table.column(name).to_numpy(zero_copy_only=False)
                if arr.dtype.kind not in "iuf":
                    raise LogFormatError(f"{source}: column {name!r} has type {table.schema.field(name).type}, expected numbers")
                cols[name] = arr
        return cls.from_arrays(**cols).validate(source=source)


def write_parquet(path: str | Path, log: PoseLog) -> Path:
    """Atomically write ``log`` as Parquet (deterministic bytes for the same data)."""
    from .io.atomic import write_parquet as write_table

    return write_table(path, log.to_arrow())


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
