"""The Scans table (``scans.parquet``, docs/outputs.md): one row per laser scan.

Columns ``robot`` (int), ``t`` (s), the sensor's pose ``x``, ``y`` (m), ``theta`` (rad),
``angle_min``, ``angle_increment`` (rad, beam k at ``theta + angle_min + k * angle_increment``),
``range_max`` (m; a range at or above it is a no-return, a miss and not a hit) and ``ranges``
(a list column, m). Simulated lidar and imported logs (ROS ``sensor_msgs/LaserScan``, CARMEN
``FLASER``) write the same table; :func:`swarmmap.explore.occupancy.update` consumes its rows.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import LogFormatError

COLUMNS = ("robot", "t", "x", "y", "theta", "angle_min", "angle_increment", "range_max")


@dataclass(frozen=True, eq=False)
class Scans:
    """Column arrays (``COLUMNS``, each (n,)) and ``ranges``, one float array per scan."""

    columns: dict[str, np.ndarray]
    ranges: list[np.ndarray]

    @classmethod
    def from_rows(cls, rows: list[tuple], ranges: list) -> "Scans":
        """From tuples in ``COLUMNS`` order and one range sequence per row."""
        arr = np.array(rows, float).reshape(len(rows), len(COLUMNS))
        cols = {c: arr[:, k] for k, c in enumerate(COLUMNS)}
        cols["robot"] = cols["robot"].astype(np.int64)
        return cls(cols, [np.asarray(r, float) for r in ranges])

    def __len__(self) -> int:
        return len(self.columns["t"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def angles(self, k: int) -> np.ndarray:
        """Beam angles of scan ``k`` relative to its theta, rad."""
        return self["angle_min"][k] + self["angle_increment"][k] * np.arange(len(self.ranges[k]))

    def to_arrow(self):
        import pyarrow as pa

        return pa.table({**{c: self.columns[c] for c in COLUMNS},
                         "ranges": pa.array([r.tolist() for r in self.ranges], type=pa.list_(pa.float64()))})


def write_parquet(path: str | Path, scans: Scans) -> Path:
    """Atomically write the table as Parquet."""
    from .atomic import write_parquet as write_table

    return write_table(path, scans.to_arrow())


def read_parquet(path: str | Path) -> Scans:
    """Read a Scans Parquet file (raises LogFormatError naming a missing column)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise LogFormatError(f"scans {str(path)!r}: cannot read it as Parquet ({exc})") from None
    for c in COLUMNS + ("ranges",):
        if c not in table.column_names:
            raise LogFormatError(f"scans {path.name}: column {c!r} is missing; expected {', '.join(COLUMNS)}, ranges")
    cols = {c: table.column(c).to_numpy() for c in COLUMNS}
    cols["robot"] = cols["robot"].astype(np.int64)
    return Scans(cols, [np.asarray(r, float) for r in table.column("ranges").to_pylist()])
