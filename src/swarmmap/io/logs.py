"""Real robot logs in: ROS 1 and ROS 2 bags, CARMEN laser logs and CSV, to a PoseLog and Scans.

Every reader returns an :class:`Imported`: the PoseLog (times from 0 at the first sample), the
Scans table where the log has laser scans, and what the summary's ``import`` section reports. Bad
input raises :class:`~swarmmap.errors.LogFormatError` naming the topic and message, or the line.
"""
from __future__ import annotations

import gzip
import math
import struct
from array import array
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import LogFormatError
from ..poselog import PoseLog, PoseLogWriter
from .scans import Scans

FORMATS = ("auto", "rosbag", "carmen", "csv")
POSE_TYPES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseWithCovarianceStamped", "geometry_msgs/msg/PoseStamped")
SCAN_TYPE = "sensor_msgs/msg/LaserScan"


@dataclass(frozen=True, eq=False)
class Imported:
    """A log read in: ``log`` (PoseLog), ``scans`` (Scans or None) and ``info`` (the summary's
    ``import`` section without its derived numbers)."""

    log: PoseLog
    scans: Scans | None
    info: dict = field(default_factory=dict)


def _wrap(theta):
    """Angles in (-pi, pi]."""
    out = np.mod(np.asarray(theta, float) + math.pi, 2 * math.pi) - math.pi
    return np.where(out == -math.pi, math.pi, out)


def _check_sigma(sigma_m: float) -> None:
    if not (sigma_m > 0 and math.isfinite(sigma_m * sigma_m) and sigma_m * sigma_m > 0):  # its square a normal float
        raise LogFormatError(f"--sigma-m {sigma_m!r}: expected a positive number of metres")


def _isotropic(n: int, sigma_m: float | None, what: str):
    if sigma_m is None:
        raise LogFormatError(f"{what}: no pose covariance; expected --sigma-m (the position std, m)")
    _check_sigma(sigma_m)
    return np.full(n, sigma_m ** 2), np.zeros(n), np.full(n, sigma_m ** 2)


def _check_times(t: np.ndarray) -> dict:
    d = np.diff(t)
    return {"backwards_timestamps": int(np.sum(d < 0)), "repeated_timestamps": int(np.sum(d == 0))}


def summarise(imp: Imported) -> dict:
    """The summary's ``import`` section: the reader's info and robots, samples, scans, duration_s,
    path_length_m (summed over the robots, each path in the log's order) and bbox_m [xmin, xmax,
    ymin, ymax] of poses and scan poses (a streamed import has them in its info already)."""
    log = imp.log
    if "samples" in imp.info:
        return dict(imp.info)
    track = _Track()
    track.add(np.column_stack([log["robot"], log["t"], log["x"], log["y"]]))
    info = track.info(imp.scans)
    return {**imp.info, **{k: info[k] for k in ("robots", "samples", "scans", "duration_s", "path_length_m", "bbox_m")}}


# ---- CARMEN --------------------------------------------------------------------------------------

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
    an isotropic one."""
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
    cxx, cxy, cyy = _isotropic(len(t), sigma_m, f"CARMEN log {path.name}")
    theta = _wrap(np.frombuffer(cols["theta"]))
    log = PoseLog.from_arrays(robot=np.zeros(len(t), int), t=t - t0, x=np.frombuffer(cols["x"]),
                              y=np.frombuffer(cols["y"]), cxx=cxx, cxy=cxy, cyy=cyy).validate(source=path.name)
    scans = Scans.from_rows(rows, ranges)
    scans.columns["t"] = scans["t"] - t0
    scans.columns["theta"] = theta
    return Imported(log, scans, {"format": "carmen", "source": str(path), "topics": ["FLASER"],
                                 "start_time_s": t0, "ignored_lines": ignored, **_check_times(t)})


def write_carmen(path: str | Path, scans: Scans) -> Path:
    """Write ``scans`` (one robot) as CARMEN ``FLASER`` lines (the format :func:`read_carmen`
    reads; the odometry fields repeat the pose, the host is ``swarmmap``)."""
    from .atomic import write_text

    lines = ["# message formats defined: FLASER"]
    for k in range(len(scans)):
        r = " ".join(f"{v:.6g}" for v in scans.ranges[k])
        pose = f"{scans['x'][k]:.9g} {scans['y'][k]:.9g} {scans['theta'][k]:.9g}"
        t = f"{scans['t'][k]:.6f}"
        lines.append(f"FLASER {len(scans.ranges[k])} {r} {pose} {pose} {t} swarmmap {t}")
    return write_text(path, "\n".join(lines) + "\n")


# ---- CSV -----------------------------------------------------------------------------------------

CSV_FIELDS = ("robot", "t", "x", "y", "cxx", "cxy", "cyy")


def read_csv(path: str | Path, *, columns: dict[str, str] | None = None, sigma_m: float | None = None) -> Imported:
    """A CSV of poses: ``columns`` maps our fields (``robot``, ``t``, ``x``, ``y`` and optionally
    ``cxx``, ``cxy``, ``cyy``, m^2) to the file's headers (default: the same names). Without a
    covariance, ``sigma_m`` gives an isotropic one; without ``robot``, every row is robot 0."""
    import pyarrow as pa

    from .tables import read_csv as read_table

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
    if all(names[f] in have for f in ("cxx", "cxy", "cyy")):
        cxx, cxy, cyy = col("cxx"), col("cxy"), col("cyy")
        if sigma_m is not None:
            cxx, cxy, cyy = _isotropic(n, sigma_m, "")
    else:
        cxx, cxy, cyy = _isotropic(n, sigma_m, f"CSV {path.name} (no columns {names['cxx']}, {names['cxy']}, "
                                               f"{names['cyy']})")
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
                                **_check_times(t)})


# ---- ROS bags ------------------------------------------------------------------------------------

def _pose_fields(raw, msgtype: str, ros2: bool) -> tuple:
    """(stamp s, x, y, yaw, cxx, cxy, cyy or NaN) of a serialized pose message, read straight from
    the bytes at the message's fixed layout (ROS 1 or CDR). Written by hand: rosbags' deserializer
    builds a Python object per message, several times slower than the bag can be read, and only
    these fields are needed; a test checks them against rosbags' deserializer."""
    buf = bytes(raw)
    if ros2:  # CDR: a 4-byte encapsulation header, then fields aligned relative to the body
        end = "<" if buf[1] == 1 else ">"
        body = buf[4:]
        sec, nsec, n1 = struct.unpack_from(end + "iII", body, 0)
        o = 12 + n1
        if msgtype == POSE_TYPES[0]:  # nav_msgs/Odometry: child_frame_id
            o = (o + 3) & ~3
            o += 4 + struct.unpack_from(end + "I", body, o)[0]
        o = (o + 7) & ~7
    else:  # ROS 1: packed, little-endian; the header has a seq
        end, body = "<", buf
        _, sec, nsec, n1 = struct.unpack_from("<IIII", body, 0)
        o = 16 + n1
        if msgtype == POSE_TYPES[0]:
            o += 4 + struct.unpack_from("<I", body, o)[0]
    x, y, _, qx, qy, qz, qw = struct.unpack_from(end + "7d", body, o)
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    if msgtype == POSE_TYPES[2]:  # geometry_msgs/PoseStamped: no covariance
        return sec + 1e-9 * nsec, x, y, yaw, math.nan, math.nan, math.nan
    cov = struct.unpack_from(end + "8d", body, o + 56)  # the first row and the second's start
    return sec + 1e-9 * nsec, x, y, yaw, cov[0], cov[1], cov[7]


def _namespace(topic: str) -> str:
    parts = [p for p in topic.split("/") if p]
    return parts[0] if len(parts) > 1 else ""


@dataclass(frozen=True)
class _Connection:
    topic: str
    msgtype: str


class _Ros1Walker:
    """A ROS 1 bag (format 2.0) read front to back one chunk at a time: the part of an AnyReader
    that :func:`_bag_rows` uses (``connections``, ``messages``, ``deserialize``, ``is2``). Written
    by hand because rosbags' ROS 1 reader holds the bag's whole message index (196 MB after opening
    a 1e6-message bag against 44 MB for 1e5, docs/benchmarks.md), and a long bag must import in
    flat memory. Only the records needed are parsed: the bag header, the connection records at its
    index position, and the message data records inside the (none, bz2 or lz4) chunks."""

    is2 = False

    def __init__(self, path: Path):
        self.path = path
        self.f = open(path, "rb")
        try:
            self._open()
        except BaseException:
            self.f.close()
            raise

    def _open(self) -> None:
        if self.f.read(13) != b"#ROSBAG V2.0\n":
            raise ValueError("not a ROS 1 bag of format 2.0")
        head, _ = self._record()
        self.data_start = self.f.tell()
        self.index_pos = struct.unpack("<Q", head[b"index_pos"])[0]
        count = struct.unpack("<I", head[b"conn_count"])[0]
        self.f.seek(self.index_pos)
        self.conns: dict[int, _Connection] = {}
        while len(self.conns) < count:
            head, data = self._record()
            if head[b"op"] == b"\x07":
                fields = self._fields(data)
                msgtype = fields[b"type"].decode()
                pkg, _, name = msgtype.partition("/")
                self.conns[struct.unpack("<I", head[b"conn"])[0]] = _Connection(head[b"topic"].decode(),
                                                                                 f"{pkg}/msg/{name}")
        self.connections = list(self.conns.values())

    @staticmethod
    def _fields(buf: bytes) -> dict:
        out, k = {}, 0
        while k < len(buf):
            n = struct.unpack_from("<I", buf, k)[0]
            name, _, value = buf[k + 4:k + 4 + n].partition(b"=")
            out[name] = value
            k += 4 + n
        if k != len(buf):
            raise struct.error("a record header runs past its end")
        return out

    def _record(self, src=None):
        f = src or self.f
        n = struct.unpack("<I", f.read(4))[0]
        head = self._fields(f.read(n))
        size = struct.unpack("<I", f.read(4))[0]
        data = f.read(size)
        if len(data) != size:
            raise struct.error("the bag ends inside a record")
        return head, data

    def messages(self, connections=()):
        """(connection, receive time ns, raw message bytes) of the messages on ``connections``, in
        the bag's order."""
        import bz2
        import io

        wanted = {id_ for id_, c in self.conns.items() if c in connections}
        self.f.seek(self.data_start)
        while self.f.tell() < self.index_pos:
            head, data = self._record()
            if head[b"op"] != b"\x05":  # only chunks hold messages; index data and others are skipped
                continue
            kind = head.get(b"compression", b"none")
            if kind == b"bz2":
                data = bz2.decompress(data)
            elif kind == b"lz4":
                import lz4.frame

                data = lz4.frame.decompress(data)
            elif kind != b"none":
                raise ValueError(f"chunk compression {kind.decode()!r}")
            chunk = io.BytesIO(data)
            while chunk.tell() < len(data):
                h, raw = self._record(chunk)
                if h[b"op"] == b"\x02":
                    conn = struct.unpack("<I", h[b"conn"])[0]
                    if conn in wanted:
                        sec, nsec = struct.unpack("<II", h[b"time"])
                        yield self.conns[conn], sec * 10 ** 9 + nsec, raw

    def deserialize(self, raw, msgtype):
        from rosbags.typesys import Stores, get_typestore

        return get_typestore(Stores.ROS1_NOETIC).deserialize_ros1(raw, msgtype)

    def close(self):
        self.f.close()


def _open_bag(path: Path, topics: list[str] | None):
    """(an open reader, the topics to read, the pose topics, robot of every topic), refusing a
    broken bag or a topic it lacks. A ROS 1 bag file is walked chunk by chunk
    (:class:`_Ros1Walker`), a ROS 2 bag through rosbags' AnyReader."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    try:
        if path.is_file() and path.suffix == ".bag":
            reader = _Ros1Walker(path)
        else:
            reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS1_NOETIC))
            reader.open()
    except Exception as exc:  # rosbags raises its own classes for every kind of broken bag
        raise LogFormatError(f"ROS bag {str(path)!r}: cannot read it ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    try:
        present = {c.topic: c.msgtype for c in reader.connections}
        wanted = topics or sorted(t for t, m in present.items() if m in POSE_TYPES + (SCAN_TYPE,))
        for t in wanted:
            if t not in present:
                raise LogFormatError(f"--topic {t!r}: not in the bag; its topics are "
                                     + ", ".join(f"{k} ({v})" for k, v in sorted(present.items())))
            if present[t] not in POSE_TYPES + (SCAN_TYPE,):
                raise LogFormatError(f"--topic {t!r}: type {present[t]}; expected one of "
                                     + ", ".join(POSE_TYPES + (SCAN_TYPE,)))
        pose_topics = [t for t in wanted if present[t] in POSE_TYPES]
        if not pose_topics:
            raise LogFormatError(f"ROS bag {path.name}: no pose topic among {', '.join(wanted) or 'none'}; "
                                 "expected a topic of type " + ", ".join(POSE_TYPES))
        robot_of = {t: k for k, t in enumerate(pose_topics)}
        for t in wanted:
            if present[t] == SCAN_TYPE:
                same = [p for p in pose_topics if _namespace(p) == _namespace(t)]
                if not same and len(pose_topics) > 1:
                    raise LogFormatError(f"--topic {t!r}: no pose topic in its namespace; expected one of "
                                         + ", ".join(pose_topics) + " to share it")
                robot_of[t] = robot_of[(same or pose_topics)[0]]
    except BaseException:
        reader.close()
        raise
    return reader, wanted, pose_topics, robot_of


ROW = ("robot", "t", "x", "y", "theta", "cxx", "cxy", "cyy")
"""The columns of the pose rows read from a bag (t: the absolute header stamp, s)."""


def _messages(reader, connections):
    """``reader.messages`` with a broken bag's error (a truncated chunk, say) as one line."""
    it = reader.messages(connections=connections)
    while True:
        try:
            item = next(it)
        except StopIteration:
            return
        except Exception as exc:  # rosbags and the ROS 1 walker raise their own classes
            name = getattr(reader, "path", None) or reader.paths[0]
            raise LogFormatError(f"ROS bag {Path(name).name!r}: cannot read it ({type(exc).__name__}: "
                                 f"{str(exc).splitlines()[0] if str(exc) else 'broken'})") from None
        yield item


def _bag_rows(reader, wanted, robot_of, sigma_m, scans: list, *, chunk_rows: int = 65536):
    """The pose rows of the bag's ``wanted`` topics in chunks of (at most ``chunk_rows``, 8) arrays
    (columns ``ROW``), one message at a time; LaserScan messages go to ``scans`` as (robot, stamp,
    angle_min, angle_increment, range_max, ranges)."""
    if sigma_m is not None:
        _check_sigma(sigma_m)
    flat = array("d")
    index = {t: 0 for t in wanted}
    ros2 = reader.is2
    for conn, _, raw in _messages(reader, [c for c in reader.connections if c.topic in wanted]):
        k = index[conn.topic]
        index[conn.topic] += 1
        if conn.msgtype == SCAN_TYPE:
            msg = reader.deserialize(raw, conn.msgtype)
            scans.append((robot_of[conn.topic], msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                          msg.angle_min, msg.angle_increment, msg.range_max, np.array(msg.ranges, float)))
            continue
        try:
            stamp, x, y, yaw, *c = _pose_fields(raw, conn.msgtype, ros2)
        except struct.error:
            raise LogFormatError(f"--topic {conn.topic!r} message {k}: truncated; expected a whole "
                                 f"{conn.msgtype}") from None
        if sigma_m is not None:
            c = (sigma_m ** 2, 0.0, sigma_m ** 2)
        elif conn.msgtype == POSE_TYPES[2]:
            raise LogFormatError(f"--topic {conn.topic!r}: geometry_msgs/PoseStamped has no covariance; "
                                 "expected --sigma-m (the position std, m)")
        elif not (c[0] > 0 and c[2] > 0 and c[0] * c[2] - c[1] ** 2 > 0):  # NaN fails too
            raise LogFormatError(f"--topic {conn.topic!r} message {k}: covariance x-y block "
                                 f"[[{c[0]:g}, {c[1]:g}], [{c[1]:g}, {c[2]:g}]] m^2; expected positive "
                                 "definite (or --sigma-m to replace it)")
        values = (robot_of[conn.topic], stamp, x, y, yaw, *c)
        if not math.isfinite(sum(values)):
            raise LogFormatError(f"--topic {conn.topic!r} message {k}: a NaN or infinite pose; expected "
                                 "finite numbers")
        flat.extend(values)
        if len(flat) >= 8 * chunk_rows:
            yield np.frombuffer(flat).reshape(-1, 8).copy()
            flat = array("d")
    if flat:
        yield np.frombuffer(flat).reshape(-1, 8).copy()


def _poselog(rows: np.ndarray, t0: float, source: str) -> PoseLog:
    return PoseLog.from_arrays(robot=rows[:, 0].astype(int), t=rows[:, 1] - t0, x=rows[:, 2], y=rows[:, 3],
                               cxx=rows[:, 5], cxy=rows[:, 6], cyy=rows[:, 7]).validate(source=source)


class _Track:
    """What the summary's ``import`` section needs, accumulated chunk by chunk (rows in bag order):
    per robot its last time and position, the path length, and the times that run backwards or
    repeat; the box and span of all rows."""

    def __init__(self):
        self.last: dict[int, tuple[float, float, float]] = {}
        self.length, self.samples, self.backwards, self.repeated = 0.0, 0, 0, 0
        self.box = [math.inf, -math.inf, math.inf, -math.inf]
        self.tmin, self.tmax = math.inf, -math.inf

    def add(self, rows: np.ndarray) -> None:
        self.samples += len(rows)
        r, t, x, y = rows[:, 0].astype(int), rows[:, 1], rows[:, 2], rows[:, 3]
        for rid in np.unique(r):
            k = r == rid
            tk, xk, yk = t[k], x[k], y[k]
            if rid in self.last:
                pt, px, py = self.last[rid]
                tk, xk, yk = np.r_[pt, tk], np.r_[px, xk], np.r_[py, yk]
            d = np.diff(tk)
            self.backwards += int(np.sum(d < 0))
            self.repeated += int(np.sum(d == 0))
            self.length += float(np.sum(np.hypot(np.diff(xk), np.diff(yk))))
            self.last[rid] = (float(tk[-1]), float(xk[-1]), float(yk[-1]))
        self.box = [min(self.box[0], float(x.min())), max(self.box[1], float(x.max())),
                    min(self.box[2], float(y.min())), max(self.box[3], float(y.max()))]
        self.tmin, self.tmax = min(self.tmin, float(t.min())), max(self.tmax, float(t.max()))

    def info(self, scans: Scans | None) -> dict:
        box = list(self.box)
        if scans is not None and len(scans):
            box = [min(box[0], float(scans["x"].min())), max(box[1], float(scans["x"].max())),
                   min(box[2], float(scans["y"].min())), max(box[3], float(scans["y"].max()))]
        return {"robots": len(self.last), "samples": self.samples, "scans": len(scans) if scans is not None else 0,
                "duration_s": self.tmax - self.tmin, "path_length_m": self.length, "bbox_m": box,
                "backwards_timestamps": self.backwards, "repeated_timestamps": self.repeated}


def _scan_table(scans: list, poses: np.ndarray, t0: float) -> Scans | None:
    """The Scans of a bag's LaserScan messages, each at its robot's latest pose (rows ``ROW``)."""
    if not scans:
        return None
    rows = []
    for robot, stamp, amin, inc, rmax, _ in scans:
        k = poses[:, 0] == robot
        tk = poses[k, 1]
        j = max(int(np.searchsorted(tk, stamp, side="right")) - 1, 0)
        rows.append((robot, stamp - t0, poses[k, 2][j], poses[k, 3][j], poses[k, 4][j], amin, inc, rmax))
    return Scans.from_rows(rows, [s[5] for s in scans])


def read_rosbag(path: str | Path, *, topics: list[str] | None = None, sigma_m: float | None = None) -> Imported:
    """A ROS 1 bag or ROS 2 bag folder, through ``rosbags`` (no ROS installation), into memory
    (:func:`import_rosbag` streams a long bag to Parquet instead).

    Pose topics (``nav_msgs/Odometry``, ``geometry_msgs/PoseWithCovarianceStamped``,
    ``geometry_msgs/PoseStamped``) are one robot each, in the order of their names; a
    ``sensor_msgs/LaserScan`` topic belongs to the robot of the pose topic in its namespace (the
    only robot if there is one), its pose that robot's nearest earlier pose. Times are the header
    stamps. The covariance is the x-y block of the 6 x 6 row-major pose covariance; a zero, NaN
    or non-positive-definite one is refused naming the topic and the message index unless
    ``sigma_m`` (m) replaces every covariance. Messages are read one at a time."""
    path = Path(path)
    reader, wanted, _, robot_of = _open_bag(path, topics)
    scans: list = []
    try:
        rows = np.concatenate(list(_bag_rows(reader, wanted, robot_of, sigma_m, scans)) or [np.zeros((0, 8))])
    finally:
        reader.close()
    if not len(rows):
        raise LogFormatError(f"ROS bag {path.name}: no pose message on {', '.join(wanted)}; expected at least one")
    t0 = float(rows[:, 1].min())
    track = _Track()
    track.add(rows)
    table = _scan_table(scans, rows, t0)
    return Imported(_poselog(rows, t0, path.name), table, {"format": "rosbag", "source": str(path), "topics": wanted,
                                                           "start_time_s": t0, **track.info(table)})


def import_rosbag(path: str | Path, poses_path: str | Path, *, topics: list[str] | None = None,
                  sigma_m: float | None = None, chunk_rows: int = 65536, preview_rows: int = 20000) -> Imported:
    """:func:`read_rosbag` streamed: the PoseLog is written to ``poses_path`` (Parquet, by
    :class:`~swarmmap.poselog.PoseLogWriter`; the bag is read in pieces of ``chunk_rows`` rows), so
    that memory does not grow with the bag's length; the returned
    :class:`Imported` holds every k-th row of it (at most about ``preview_rows``, for figures) and
    the whole log's numbers in its info. Two passes: the first finds the first stamp (times start at
    0) and keeps the rows with their stamps in a temporary file beside ``poses_path``. A bag with
    LaserScan topics keeps its poses in memory to place the scans."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path, poses_path = Path(path), Path(poses_path)
    reader, wanted, _, robot_of = _open_bag(path, topics)
    scans: list = []
    raw_path = poses_path.with_name(poses_path.name + ".stamps")
    schema = pa.schema([(c, pa.float64()) for c in ROW])
    t0, kept = math.inf, []
    has_scans = any(c.msgtype == SCAN_TYPE for c in reader.connections if c.topic in wanted)
    try:
        with pq.ParquetWriter(raw_path, schema) as raw:
            for rows in _bag_rows(reader, wanted, robot_of, sigma_m, scans, chunk_rows=chunk_rows):
                t0 = min(t0, float(rows[:, 1].min()))
                raw.write_table(pa.table({c: rows[:, j] for j, c in enumerate(ROW)}, schema=schema))
                if has_scans:
                    kept.append(rows[:, :5].copy())
    finally:
        reader.close()
    try:
        if not math.isfinite(t0):
            raise LogFormatError(f"ROS bag {path.name}: no pose message on {', '.join(wanted)}; expected at least one")
        source = pq.ParquetFile(raw_path)
        total = source.metadata.num_rows
        every = max(1, -(-total // preview_rows))
        track, preview, seen = _Track(), [], 0
        with PoseLogWriter(poses_path) as out:  # atomic, in the PoseLog's row groups
            for g in range(source.num_row_groups):  # one row group at a time
                batch = source.read_row_group(g)
                rows = np.column_stack([batch.column(c).to_numpy() for c in ROW])
                track.add(rows)
                out.append(_poselog(rows, t0, path.name))
                pick = (seen + np.arange(len(rows))) % every == 0
                preview.append(rows[pick])
                seen += len(rows)
            out.close()
    finally:
        raw_path.unlink(missing_ok=True)
    table = _scan_table(scans, np.concatenate(kept) if kept else np.zeros((0, 5)), t0)
    return Imported(_poselog(np.concatenate(preview), t0, path.name), table,
                    {"format": "rosbag", "source": str(path), "topics": wanted, "start_time_s": t0,
                     **track.info(table), **({"preview_every": every} if every > 1 else {})})


def write_rosbag(path: str | Path, log: PoseLog, *, version: int = 1, topic: str = "/robot{robot}/odom",
                 start_s: float = 0.0) -> Path:
    """Write a PoseLog as ``nav_msgs/Odometry`` messages, one topic per robot (``topic`` with
    ``{robot}``), in a ROS 1 bag (``version`` 1) or a ROS 2 bag folder (2, sqlite3): stamps
    ``start_s`` + t, the heading 0, the x-y block of the pose covariance from the log and 1 m^2
    on the other diagonal entries. What :func:`read_rosbag` reads back; for round trips and for
    handing a simulated swarm to ROS tools."""
    from rosbags.typesys import Stores, get_typestore

    ros1 = version == 1
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    T = ts.types
    odom = "nav_msgs/msg/Odometry"
    path = Path(path)
    if ros1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    else:
        from rosbags.rosbag2 import Writer

        writer = Writer(path, version=8)
    order = np.lexsort((log["robot"], log["t"]))
    zero3 = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    twist = T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](linear=zero3, angular=zero3),
                                                       covariance=np.zeros(36))
    with writer:
        conns = {int(r): writer.add_connection(topic.format(robot=int(r)), odom, typestore=ts)
                 for r in np.unique(log["robot"])}
        for k in order:
            stamp_ns = int(round((start_s + float(log["t"][k])) * 1e9))
            sec, nsec = divmod(stamp_ns, 10 ** 9)
            stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
            header = (T["std_msgs/msg/Header"](seq=int(k), stamp=stamp, frame_id="odom") if ros1
                      else T["std_msgs/msg/Header"](stamp=stamp, frame_id="odom"))
            cov = np.diag([1.0] * 6)
            cov[0, 0], cov[0, 1], cov[1, 0], cov[1, 1] = log["cxx"][k], log["cxy"][k], log["cxy"][k], log["cyy"][k]
            pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=float(log["x"][k]),
                                                                                  y=float(log["y"][k]), z=0.0),
                                               orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
            msg = T[odom](header=header, child_frame_id="base_link",
                          pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov.ravel()),
                          twist=twist)
            data = ts.serialize_ros1(msg, odom) if ros1 else ts.serialize_cdr(msg, odom)
            writer.write(conns[int(log["robot"][k])], stamp_ns, data)
    return path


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
