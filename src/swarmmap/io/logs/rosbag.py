"""ROS 1 bags and ROS 2 bag folders, through ``rosbags`` (no ROS installation), in and out.

Pose topics are one robot each; LaserScan topics belong to the robot of the pose topic in their
namespace. A long bag is streamed to Parquet (:func:`import_rosbag`) in flat memory.
"""
from __future__ import annotations

import math
import struct
from array import array
from pathlib import Path

import numpy as np

from ...errors import LogFormatError
from ...poselog import PoseLog, PoseLogWriter
from ..scans import Scans
from ._ros1 import Ros1Walker
from .common import Imported, Track, check_sigma

POSE_TYPES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseWithCovarianceStamped", "geometry_msgs/msg/PoseStamped")
SCAN_TYPE = "sensor_msgs/msg/LaserScan"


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


def _open_bag(path: Path, topics: list[str] | None):
    """(an open reader, the topics to read, the pose topics, robot of every topic), refusing a
    broken bag or a topic it lacks. A ROS 1 bag file is walked chunk by chunk
    (:class:`Ros1Walker`), a ROS 2 bag through rosbags' AnyReader."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    try:
        if path.is_file() and path.suffix == ".bag":
            reader = Ros1Walker(path)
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
        check_sigma(sigma_m)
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
    track = Track()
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
        track, preview, seen = Track(), [], 0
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
