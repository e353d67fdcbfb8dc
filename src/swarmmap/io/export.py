"""A run out to the viewers robotics users inspect runs in: ROS 2 messages in MCAP (Foxglove, ``ros2 bag
play``) or a ROS 2 bag folder, through rosbags' writer (``swarmmap export``, docs/viewing.md).

What a run directory holds becomes standard messages, all in one ``map`` frame with a transform
for every frame a message names:

* ``poses.parquet``: each robot's estimate ``/robot_<i>/pose`` (``geometry_msgs/PoseWithCovarianceStamped``,
  the x-y block of the covariance filled, the rest 0), in simulation its truth ``/robot_<i>/true_pose``
  (``PoseStamped``), all robots' estimates per recorded time ``/robots/poses`` (``PoseArray``) and
  ``/tf`` (``tf2_msgs/TFMessage``: map -> robot_<i> at the estimate);
* ``scans.parquet`` (an imported log): ``/robot_<r>/scan`` (``sensor_msgs/LaserScan`` in frame
  robot_<r>/laser) and ``/tf`` (map -> robot_<r>/laser at the scan's pose), so a CARMEN log becomes
  a bag;
* ``evidence.npz``: ``/map/p_free`` (``nav_msgs/OccupancyGrid``, 100 (1 - p_f) rounded); ``map.yaml``:
  ``/map/metric``; ``roadmap.graphml``: ``/roadmap`` (``visualization_msgs/MarkerArray``, a line
  list of the edges' polylines); ``maps.npz`` (an exploration): ``/robot_<i>/map``, each robot's
  final map (-1 where unobserved) at the run's last time, robot 0's also at each kept frame.

Stamps are the run's time from a fixed epoch: an imported log's own start (``import.start_time_s``)
or :data:`EPOCH_S` (ROS time 0 reads as "latest" to tf). The MCAP is chunked, zstd-compressed and
indexed by rosbags' writer. Orientation from a heading theta is the quaternion (0, 0, sin theta/2,
cos theta/2); a pose without heading (the PoseLog has none) is the identity.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import RunDirError
from . import rundir

EPOCH_S = 1_000_000_000
"""Where a simulated run's t = 0 lies in ROS time: 2001-09-09T01:46:40Z."""



class _Messages:
    """The ROS 2 message classes of rosbags' Humble typestore and the CDR serialiser."""

    def __init__(self):
        from rosbags.typesys import Stores, get_typestore

        self.store = get_typestore(Stores.ROS2_HUMBLE)
        t = self.store.types
        self.Time, self.Header = t["builtin_interfaces/msg/Time"], t["std_msgs/msg/Header"]
        self.Point, self.Quaternion, self.Pose = (t[f"geometry_msgs/msg/{n}"] for n in ("Point", "Quaternion", "Pose"))
        self.Vector3, self.Transform = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Transform"]
        self.types = t

    def time(self, ns: int):
        return self.Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))

    def header(self, ns: int, frame: str):
        return self.Header(stamp=self.time(ns), frame_id=frame)

    def pose(self, x: float, y: float, theta: float | None = None):
        q = (0.0, 0.0, 0.0, 1.0) if theta is None else (0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2))
        return self.Pose(position=self.Point(x=float(x), y=float(y), z=0.0),
                         orientation=self.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))

    def transform(self, ns: int, child: str, x: float, y: float, theta: float | None = None):
        p = self.pose(x, y, theta)
        return self.types["geometry_msgs/msg/TransformStamped"](
            header=self.header(ns, "map"), child_frame_id=child,
            transform=self.Transform(translation=self.Vector3(x=p.position.x, y=p.position.y, z=0.0),
                                     rotation=p.orientation))

    def grid(self, ns: int, grid, occupancy: np.ndarray):
        """A ``nav_msgs/OccupancyGrid`` of int8 ``occupancy`` (ny, nx; -1 unknown, 0-100), row 0 at min y."""
        t = self.types
        info = t["nav_msgs/msg/MapMetaData"](map_load_time=self.time(ns), resolution=float(grid.cell_m[0]),
                                              width=int(grid.shape[1]), height=int(grid.shape[0]),
                                              origin=self.pose(*grid.origin_m))
        return t["nav_msgs/msg/OccupancyGrid"](header=self.header(ns, "map"), info=info,
                                               data=np.ascontiguousarray(occupancy, np.int8).ravel())


class _Bag:
    """rosbags' ROS 2 bag writer with one connection per topic, counting what it writes."""

    def __init__(self, path: Path, msgs: _Messages):
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        self.msgs, self.connections, self.counts = msgs, {}, {}
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()

    def write(self, topic: str, msgtype: str, ns: int, msg) -> None:
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=self.msgs.store)
        self.writer.write(self.connections[topic], int(ns), self.msgs.store.serialize_cdr(msg, msgtype))
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def close(self) -> None:
        self.writer.close()


def _poses(bag: _Bag, run_dir: Path, stamp) -> float:
    """The PoseLog's messages, grouped by recorded time over the whole log (a time's rows may lie
    anywhere in the file); returns its last time (s)."""
    from .runfiles import read_poses

    m = bag.msgs
    c = read_poses(run_dir).columns
    PWC, Cov = m.types["geometry_msgs/msg/PoseWithCovarianceStamped"], m.types["geometry_msgs/msg/PoseWithCovariance"]
    PS, PA, TF = (m.types[n] for n in ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseArray",
                                       "tf2_msgs/msg/TFMessage"))
    order = np.lexsort((c["robot"], c["t"]))
    times, starts = np.unique(c["t"][order], return_index=True)
    for t, rows in zip(times, np.split(order, starts[1:])):  # one PoseArray and one TFMessage per recorded time
        ns, poses, tfs = stamp(t), [], []
        for k in rows:
            robot, x, y = int(c["robot"][k]), float(c["x"][k]), float(c["y"][k])
            cov = np.zeros(36)
            if "cxx" in c:
                cov[[0, 1, 6, 7]] = c["cxx"][k], c["cxy"][k], c["cxy"][k], c["cyy"][k]
            pose = m.pose(x, y)
            bag.write(f"/robot_{robot}/pose", "geometry_msgs/msg/PoseWithCovarianceStamped", ns,
                      PWC(header=m.header(ns, "map"), pose=Cov(pose=pose, covariance=cov)))
            if "true_x" in c:
                bag.write(f"/robot_{robot}/true_pose", "geometry_msgs/msg/PoseStamped", ns,
                          PS(header=m.header(ns, "map"), pose=m.pose(c["true_x"][k], c["true_y"][k])))
            poses.append(pose)
            tfs.append(m.transform(ns, f"robot_{robot}", x, y))
        bag.write("/robots/poses", "geometry_msgs/msg/PoseArray", ns, PA(header=m.header(ns, "map"), poses=poses))
        bag.write("/tf", "tf2_msgs/msg/TFMessage", ns, TF(transforms=tfs))
    return float(times[-1]) if len(times) else 0.0


def _scans(bag: _Bag, run_dir: Path, stamp) -> float:
    """An imported log's laser scans and the transforms to their frames; returns the last time (s)."""
    from .runfiles import read_scans

    m, s, last = bag.msgs, read_scans(run_dir), 0.0
    LS, TF = m.types["sensor_msgs/msg/LaserScan"], m.types["tf2_msgs/msg/TFMessage"]
    for k in range(len(s)):
        robot, t, ranges = int(s["robot"][k]), float(s["t"][k]), np.asarray(s.ranges[k], np.float32)
        ns, frame = stamp(t), f"robot_{robot}/laser"
        inc = float(s["angle_increment"][k])
        bag.write("/tf", "tf2_msgs/msg/TFMessage", ns,
                  TF(transforms=[m.transform(ns, frame, s["x"][k], s["y"][k], float(s["theta"][k]))]))
        bag.write(f"/robot_{robot}/scan", "sensor_msgs/msg/LaserScan", ns, LS(
            header=m.header(ns, frame), angle_min=float(s["angle_min"][k]),
            angle_max=float(s["angle_min"][k]) + inc * max(len(ranges) - 1, 0), angle_increment=inc,
            time_increment=0.0, scan_time=0.0, range_min=0.0, range_max=float(s["range_max"][k]), ranges=ranges,
            intensities=np.zeros(0, np.float32)))
        last = max(last, t)
    return last


def _maps(bag: _Bag, run_dir: Path, ns: int, stamp) -> None:
    """The run's grids and roadmap, stamped ``ns`` (the run's last time); an exploration's robot 0
    map also at each kept frame (``stamp``: the run's time to ns)."""
    m = bag.msgs
    if (run_dir / rundir.EVIDENCE).is_file():
        from .runfiles import read_maps

        saved = read_maps(run_dir)
        bag.write("/map/p_free", "nav_msgs/msg/OccupancyGrid", ns,
                  m.grid(ns, saved.grid, np.rint(100.0 * (1.0 - saved.p_free))))
        if saved.roadmap is not None:
            bag.write("/roadmap", "visualization_msgs/msg/MarkerArray", ns, _roadmap(m, ns, saved.roadmap))
    if (run_dir / rundir.ROS_MAP).is_file():
        from .rosmap import read_ros_map

        ros = read_ros_map(run_dir / rundir.ROS_MAP)
        bag.write("/map/metric", "nav_msgs/msg/OccupancyGrid", ns, m.grid(ns, ros.grid, ros.occupancy))
    if (run_dir / rundir.MAPS).is_file():
        from .runfiles import read_exploration_frames, read_exploration_maps

        grid, p, obs = read_exploration_maps(run_dir)
        for t, img in zip(*read_exploration_frames(run_dir)):  # robot 0's map as it grew
            bag.write("/robot_0/map", "nav_msgs/msg/OccupancyGrid", stamp(t),
                      m.grid(stamp(t), grid, np.where(img == 255, -1, np.rint(100.0 * (1.0 - img / 254.0)))))
        for i in range(len(p)):
            bag.write(f"/robot_{i}/map", "nav_msgs/msg/OccupancyGrid", ns,
                      m.grid(ns, grid, np.where(obs[i], np.rint(100.0 * p[i]), -1)))


def _roadmap(m: _Messages, ns: int, graph):
    """The roadmap's edges as one LINE_LIST marker (each polyline's consecutive points)."""
    t = m.types
    points = []
    for _, _, data in graph.edges(data=True):
        line = json.loads(data["path"]) if "path" in data else []
        for a, b in zip(line[:-1], line[1:]):
            points += [m.Point(x=float(a[0]), y=float(a[1]), z=0.0), m.Point(x=float(b[0]), y=float(b[1]), z=0.0)]
    Marker, Color = t["visualization_msgs/msg/Marker"], t["std_msgs/msg/ColorRGBA"]
    marker = Marker(header=m.header(ns, "map"), ns="roadmap", id=0, type=5, action=0, pose=m.pose(0.0, 0.0),
                    scale=m.Vector3(x=0.03, y=0.0, z=0.0), color=Color(r=0.1, g=0.4, b=0.9, a=1.0),
                    lifetime=t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
                    points=points, colors=[], texture_resource="",
                    texture=t["sensor_msgs/msg/CompressedImage"](header=m.header(ns, "map"), format="",
                                                                 data=np.zeros(0, np.uint8)),
                    uv_coordinates=[], text="", mesh_resource="",
                    mesh_file=t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
                    mesh_use_embedded_materials=False)
    return t["visualization_msgs/msg/MarkerArray"](markers=[marker])


def _check_target(to: Path, fmt: str, force: bool) -> None:
    if to.exists() or to.is_symlink():
        bag_dir = to.is_dir() and (to / "metadata.yaml").is_file() and all(
            p.suffix in {".mcap", ".yaml"} for p in to.iterdir())
        if not force:
            raise RunDirError(f"export target {str(to)!r} exists (pass --force to replace it)")
        if fmt == "mcap" and not to.is_file():
            raise RunDirError(f"export target {str(to)!r}: --force replaces a file, and this is not one")
        if fmt == "rosbag2" and not bag_dir:
            raise RunDirError(f"export target {str(to)!r}: --force replaces only a ROS 2 bag folder "
                              "(metadata.yaml and .mcap files), and this is not one")
    parent = to.resolve().parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise RunDirError(f"export target {str(to)!r}: its folder {str(parent)!r} is missing or not writable")


def export_run(run_dir: str | Path, to: str | Path, *, fmt: Literal["mcap", "rosbag2"] = "mcap",
               force: bool = False) -> dict:
    """Write the run directory ``run_dir`` to ``to`` as one MCAP file (``fmt="mcap"``) or a ROS 2
    bag folder (``"rosbag2"``, MCAP storage), built aside and moved into place whole, so a failed
    export leaves nothing. Returns {"messages": per topic, "bytes": the file's or folder's size}.

    Raises :class:`~swarmmap.errors.RunDirError` (one line) for a folder that is not a run
    directory, a run with nothing to export, an existing target without ``force`` (with it, only a
    file, or a bag folder, is replaced) or a target whose folder cannot be written."""
    run_dir, to = Path(run_dir), Path(to)
    summary = rundir.read_summary(run_dir)
    _check_target(to, fmt, force)
    start = (summary.get("import") or {}).get("start_time_s")
    epoch = float(start) if start is not None else float(EPOCH_S)

    def stamp(t: float) -> int:
        return int(round((epoch + float(t)) * 1e9))

    stage = Path(tempfile.mkdtemp(prefix=f".{to.name}.", suffix=".staging", dir=to.resolve().parent))
    try:
        bag = _Bag(stage / "bag", _Messages())
        try:
            last = 0.0
            if (run_dir / rundir.POSES).is_file():
                last = max(last, _poses(bag, run_dir, stamp))
            if (run_dir / rundir.SCANS).is_file():
                last = max(last, _scans(bag, run_dir, stamp))
            if (run_dir / rundir.MAPS).is_file():
                last = max(last, float((summary.get("explore") or {}).get("duration_s", 0.0)))
            _maps(bag, run_dir, stamp(last), stamp)
        finally:
            bag.close()
        if not bag.counts:
            raise RunDirError(f"run directory {str(run_dir)!r}: nothing to export (no poses, scans or maps)")
        made = next((stage / "bag").glob("*.mcap")) if fmt == "mcap" else stage / "bag"
        size = made.stat().st_size if fmt == "mcap" else sum(p.stat().st_size for p in made.iterdir())
        if fmt == "rosbag2" and to.is_dir():
            shutil.rmtree(to)
        os.replace(made, to)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return {"messages": dict(sorted(bag.counts.items())), "bytes": size}
