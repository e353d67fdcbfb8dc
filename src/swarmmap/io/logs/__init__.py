"""Real robot logs in: ROS 1 and ROS 2 bags, CARMEN laser logs and CSV, to a PoseLog and Scans.

Every reader returns an :class:`Imported`: the PoseLog (times from 0 at the first sample), the
Scans table where the log has laser scans, and what the summary's ``import`` section reports. Bad
input raises :class:`~swarmmap.errors.LogFormatError` naming the topic and message, or the line.
"""
from __future__ import annotations

from pathlib import Path

from ...errors import LogFormatError
from .carmen import carmen_beam_angles, read_carmen, write_carmen
from .common import Imported, summarise
from .csv import CSV_FIELDS, read_csv
from .rosbag import POSE_TYPES, SCAN_TYPE, import_rosbag, read_rosbag, write_rosbag

__all__ = ["FORMATS", "CSV_FIELDS", "POSE_TYPES", "SCAN_TYPE", "Imported", "carmen_beam_angles", "detect_format",
           "import_rosbag", "read_carmen", "read_csv", "read_log", "read_rosbag", "summarise", "write_carmen",
           "write_rosbag"]

FORMATS = ("auto", "rosbag", "carmen", "csv")


def detect_format(path: str | Path) -> str:
    """``rosbag`` (a ``.bag`` file or a folder with ``metadata.yaml``), ``carmen`` (``.log``,
    ``.log.gz``, ``.clf``) or ``csv``."""
    p = Path(path)
    name = p.name.lower()
    if p.is_dir() or name.endswith((".bag", ".db3", ".mcap")):
        return "rosbag"
    if name.endswith((".log", ".log.gz", ".clf", ".clf.gz")):
        return "carmen"
    if name.endswith((".csv", ".csv.gz")):
        return "csv"
    raise LogFormatError(f"{str(path)!r}: cannot tell its format from the name; expected --format rosbag, carmen or csv")


def read_log(path: str | Path, *, format: str = "auto", topics: list[str] | None = None,
             columns: dict[str, str] | None = None, sigma_m: float | None = None) -> Imported:
    """Read a log of any supported format (``FORMATS``; ``auto`` from the name)."""
    p = Path(path)
    if not p.exists():
        raise LogFormatError(f"{str(path)!r}: no such file or folder; expected a ROS bag, CARMEN log or CSV")
    fmt = detect_format(p) if format == "auto" else format
    if fmt == "rosbag":
        return read_rosbag(p, topics=topics, sigma_m=sigma_m)
    if fmt == "carmen":
        return read_carmen(p, sigma_m=sigma_m)
    return read_csv(p, columns=columns, sigma_m=sigma_m)
