"""CARMEN laser logs (``FLASER`` lines, plain or gzipped) in and out."""
from __future__ import annotations

import gzip
import math
from array import array
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from ...poselog import PoseLog
from ..scans import Scans
from .common import Imported, check_times, covariance_source, isotropic, wrap


def carmen_beam_angles(n: int) -> tuple[float, float]:
    """(angle_min, angle_increment) of an ``FLASER`` of ``n`` beams by CARMEN's rule: 1 degree for
    180/181 beams, 0.5 degree for 360/361, else 180 degrees spread evenly; from -90 degrees."""
    if n in (180, 181):
        inc = math.radians(1.0)
    elif n in (360, 361):
        inc = math.radians(0.5)
    else:
        inc = math.pi / max(n - 1, 1)
    return -math.pi / 2, inc


def read_carmen(path: str | Path, *, sigma_m: float | None = None, range_max_m: float = 81.83) -> Imported:
    """A CARMEN log (plain or gzipped): the trajectory and the scans of its ``FLASER`` lines.

    ``FLASER n r1..rn x y theta odom_x odom_y odom_theta ipc_timestamp hostname logger_timestamp``:
    the pose (x, y, theta) is the laser's, so the laser offset parameters are not applied again. The
    ``ODOM`` lines are not used: in the "corrected" logs they repeat the corrected pose with broken
    timestamps. Times are the ipc timestamps from 0; ones that run backwards or repeat are counted
    in the info, never reordered. Ranges at or above ``range_max_m`` (the SICK LMS's no-return
    reading, 81.83 m) are no-returns. A CARMEN log has no pose covariance: ``sigma_m`` (m) gives
    an isotropic one; without it the PoseLog has none (the occupancy grid of the scans does not
    need one)."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    cols = {c: array("d") for c in ("t", "x", "y", "theta")}
    rows, ranges, ignored = [], [], 0
    try:
        with opener(path, "rt", errors="replace") as f:
            for lineno, line in enumerate(f, 1):
                parts = line.split()
                if not parts or parts[0].startswith("#"):
                    continue
                if parts[0] != "FLASER":
                    ignored += 1
                    continue
                n = int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else -1
                if len(parts) != n + 11:
                    raise LogFormatError(f"{path.name} line {lineno}: FLASER with {n} beams has {len(parts)} "
                                         f"fields; expected {n + 11} (FLASER n r1..rn x y theta odom_x odom_y "
                                         "odom_theta ipc_timestamp hostname logger_timestamp)")
                try:
                    r = np.array(parts[2:2 + n], float)
                    x, y, th = (float(v) for v in parts[2 + n:5 + n])
                    t = float(parts[8 + n])
                except ValueError:
                    raise LogFormatError(f"{path.name} line {lineno}: FLASER fields are not numbers; expected "
                                         "FLASER n r1..rn x y theta odom_x odom_y odom_theta ipc_timestamp ...") from None
                if not (np.all(np.isfinite(r)) and all(map(math.isfinite, (x, y, th, t)))):
                    raise LogFormatError(f"{path.name} line {lineno}: a NaN or infinite value; expected finite numbers")
                if r.size and r.min() < 0:
                    raise LogFormatError(f"{path.name} line {lineno}: range {r.min():g} m; expected ranges >= 0 m")
                for c, v in zip(("t", "x", "y", "theta"), (t, x, y, th)):
                    cols[c].append(v)
                amin, inc = carmen_beam_angles(n)
                rows.append((0, t, x, y, th, amin, inc, range_max_m))
                ranges.append(r)
    except (OSError, EOFError, gzip.BadGzipFile) as exc:
        raise LogFormatError(f"CARMEN log {str(path)!r}: cannot read it ({exc})") from None
    if not rows:
        raise LogFormatError(f"CARMEN log {path.name}: no FLASER lines; expected a CARMEN laser log")
    t = np.frombuffer(cols["t"])
    t0 = float(t[0])
    cxx, cxy, cyy = isotropic(len(t), sigma_m)
    theta = wrap(np.frombuffer(cols["theta"]))
    log = PoseLog.from_arrays(robot=np.zeros(len(t), int), t=t - t0, x=np.frombuffer(cols["x"]),
                              y=np.frombuffer(cols["y"]), cxx=cxx, cxy=cxy, cyy=cyy).validate(source=path.name)
    scans = Scans.from_rows(rows, ranges)
    scans.columns["t"] = scans["t"] - t0
    scans.columns["theta"] = theta
    return Imported(log, scans, {"format": "carmen", "source": str(path), "topics": ["FLASER"],
                                 "start_time_s": t0, "ignored_lines": ignored, **check_times(t),
                                 "covariance": covariance_source(sigma_m, in_log=False)})


def write_carmen(path: str | Path, scans: Scans) -> Path:
    """Write ``scans`` (one robot) as CARMEN ``FLASER`` lines (the format :func:`read_carmen`
    reads; the odometry fields repeat the pose, the host is ``swarmmap``)."""
    from ..atomic import write_text

    lines = ["# message formats defined: FLASER"]
    for k in range(len(scans)):
        r = " ".join(f"{v:.6g}" for v in scans.ranges[k])
        pose = f"{scans['x'][k]:.9g} {scans['y'][k]:.9g} {scans['theta'][k]:.9g}"
        t = f"{scans['t'][k]:.6f}"
        lines.append(f"FLASER {len(scans.ranges[k])} {r} {pose} {pose} {t} swarmmap {t}")
    return write_text(path, "\n".join(lines) + "\n")
