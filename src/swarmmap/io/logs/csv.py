"""CSV logs of poses (one row per robot and time, named columns) in."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from ...poselog import PoseLog
from .common import Imported, check_times, covariance_source, isotropic


CSV_FIELDS = ("robot", "t", "x", "y", "cxx", "cxy", "cyy")


def read_csv(path: str | Path, *, columns: dict[str, str] | None = None, sigma_m: float | None = None) -> Imported:
    """A CSV of poses: ``columns`` maps our fields (``robot``, ``t``, ``x``, ``y`` and optionally
    ``cxx``, ``cxy``, ``cyy``, m^2) to the file's headers (default: the same names). ``sigma_m``
    gives an isotropic covariance in place of the file's (without either the PoseLog has none);
    without ``robot``, every row is robot 0."""
    import pyarrow as pa

    from ..tables import read_csv as read_table

    path = Path(path)
    names = {f: f for f in CSV_FIELDS} | dict(columns or {})
    try:
        table = read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise LogFormatError(f"CSV {str(path)!r}: cannot read it ({str(exc).splitlines()[0]})") from None
    have = set(table.column_names)

    def col(f):
        arr = table.column(names[f]).to_numpy(zero_copy_only=False)
        if arr.dtype.kind not in "iuf":
            raise LogFormatError(f"CSV {path.name}: column {names[f]!r} ({f}) is not numeric; expected numbers")
        return arr.astype(float)

    for f in ("t", "x", "y"):
        if names[f] not in have:
            raise LogFormatError(f"CSV {path.name}: column {names[f]!r} ({f}) is missing; the file has "
                                 + ", ".join(table.column_names))
    t = col("t")
    n = len(t)
    in_log = all(names[f] in have for f in ("cxx", "cxy", "cyy"))
    if in_log and sigma_m is None:
        cxx, cxy, cyy = col("cxx"), col("cxy"), col("cyy")
    else:
        cxx, cxy, cyy = isotropic(n, sigma_m)
    robot = col("robot") if names["robot"] in have else np.zeros(n)
    odd = np.flatnonzero(~((robot == np.round(robot)) & (robot >= 0)))
    if odd.size:
        raise LogFormatError(f"CSV {path.name}: row {odd[0] + 1}: {names['robot']} = {robot[odd[0]]!r}; expected a "
                             "robot id, an integer >= 0")
    robot = robot.astype(int)
    t0 = float(t.min()) if n else 0.0
    log = PoseLog.from_arrays(robot=robot, t=t - t0, x=col("x"), y=col("y"), cxx=cxx, cxy=cxy,
                              cyy=cyy).validate(source=f"CSV {path.name}")
    return Imported(log, None, {"format": "csv", "source": str(path), "topics": [], "start_time_s": t0,
                                **check_times(t), "covariance": covariance_source(sigma_m, in_log=in_log)})
