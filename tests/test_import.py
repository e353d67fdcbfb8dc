"""Real robot logs in: ROS bags, CARMEN and CSV round trips, the shared logs, bad input refused."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from swarmmap.cli import main
from swarmmap.io.logs import read_carmen, read_csv, read_rosbag, write_carmen, write_rosbag
from swarmmap.io.scans import Scans
from swarmmap.poselog import PoseLog

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
BAG = DATA / "ros_bags" / "robot_localization" / "test1.bag"
INTEL = DATA / "carmen_logs" / "intel-corrected.log.gz"


def _log(n=60, robots=2, seed=4):
    rng = np.random.default_rng(seed)
    k = n // robots
    a = rng.uniform(0.01, 0.04, n)
    c = rng.uniform(0.01, 0.04, n)
    return PoseLog.from_arrays(robot=np.repeat(np.arange(robots), k), t=np.tile(np.arange(k) * 0.25, robots),
                               x=rng.uniform(-3, 3, n), y=rng.uniform(-3, 3, n), cxx=a, cxy=0.3 * np.sqrt(a * c),
                               cyy=c)


def _sorted(log):
    o = np.lexsort((log["t"], log["robot"]))
    return {k: log[k][o] for k in ("robot", "t", "x", "y", "cxx", "cxy", "cyy")}


@pytest.mark.parametrize("version", [1, 2])
def test_a_poselog_round_trips_through_a_ros_bag(tmp_path, version):
    log = _log()
    path = write_rosbag(tmp_path / ("b.bag" if version == 1 else "b2"), log, version=version, start_s=1.7e9)
    imp = read_rosbag(path)
    got, want = _sorted(imp.log), _sorted(log)
    assert imp.info["topics"] == ["/robot0/odom", "/robot1/odom"] and imp.info["start_time_s"] == pytest.approx(1.7e9)
    for k in want:
        assert np.allclose(got[k], want[k], rtol=1e-12, atol=1e-6 if k == "t" else 1e-12), k  # stamps: 1 ns


def test_the_byte_reader_equals_the_rosbags_deserializer(tmp_path):
    from rosbags.highlevel import AnyReader

    from swarmmap.io.logs.rosbag import _pose_fields

    for version, path in ((1, tmp_path / "b.bag"), (2, tmp_path / "b2")):
        write_rosbag(path, _log(n=10), version=version)
        with AnyReader([path]) as r:
            for conn, _, raw in r.messages():
                m = r.deserialize(raw, conn.msgtype)
                stamp, x, y, yaw, cxx, cxy, cyy = _pose_fields(raw, conn.msgtype, r.is2)
                p, q = m.pose.pose.position, m.pose.pose.orientation
                assert (stamp, x, y, cxx, cxy, cyy) == (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, p.x, p.y,
                                                        m.pose.covariance[0], m.pose.covariance[1], m.pose.covariance[7])
                assert yaw == pytest.approx(2 * math.atan2(q.z, q.w))


def _lidar_scans(n=25):
    """Scans of a simulated lidar driving across the demo domain."""
    from swarmmap import domains as dm
    from swarmmap.grid import GridGeometry
    from swarmmap.explore.lidar import LidarConfig, scan

    d = dm.builtin("two-obstacles")
    grid = GridGeometry.covering(d.origin_m, d.size_m, 0.01)
    cfg = LidarConfig(beams=181, span_rad=math.pi, range_max_m=1.5)
    t = np.linspace(0, 1, n)
    poses = np.column_stack([0.2 + 1.6 * t, 0.25 + 0.05 * np.sin(6 * t), np.mod(7 * t + math.pi, 2 * math.pi) - math.pi])
    ranges = scan(d.rasterize(grid), grid, poses, cfg, rng=3)
    rows = [(0, 0.2 * k, *poses[k], cfg.angle_min, cfg.angle_increment, cfg.range_max_m) for k in range(n)]
    return Scans.from_rows(rows, list(ranges)), cfg


def test_a_carmen_log_of_a_simulated_lidar_run_imports_to_the_same_poses_and_scans(tmp_path):
    scans, cfg = _lidar_scans()
    write_carmen(tmp_path / "sim.log", scans)
    imp = read_carmen(tmp_path / "sim.log", sigma_m=0.02, range_max_m=cfg.range_max_m)
    got = imp.scans
    assert len(got) == len(scans) == len(imp.log)
    for k in ("t", "x", "y", "theta", "angle_min", "angle_increment"):
        assert np.allclose(got[k], scans[k], atol=1e-6), k  # CARMEN's 1-degree rule for 181 beams
    assert all(np.allclose(a, b, atol=1e-5) for a, b in zip(got.ranges, scans.ranges))
    assert np.allclose(imp.log["x"], scans["x"]) and np.allclose(imp.log["cxx"], 0.02 ** 2)
    assert np.all((got["theta"] > -math.pi) & (got["theta"] <= math.pi))


def test_carmen_times_that_run_backwards_are_counted_not_reordered(tmp_path):
    scans, _ = _lidar_scans(5)
    scans.columns["t"] = np.array([0.0, 1.0, 0.5, 2.0, 2.0])
    write_carmen(tmp_path / "b.log", scans)
    imp = read_carmen(tmp_path / "b.log", sigma_m=0.02)
    assert (imp.info["backwards_timestamps"], imp.info["repeated_timestamps"]) == (1, 1)
    assert list(imp.log["t"]) == [0.0, 1.0, 0.5, 2.0, 2.0]


def test_a_csv_with_a_column_mapping(tmp_path):
    log = _log()
    header = "id,time,px,py,sxx,sxy,syy\n"
    rows = "\n".join(",".join(repr(float(v)) for v in r) for r in zip(*(log[k] for k in
                                                                        ("robot", "t", "x", "y", "cxx", "cxy", "cyy"))))
    (tmp_path / "p.csv").write_text(header + rows + "\n")
    imp = read_csv(tmp_path / "p.csv", columns={"robot": "id", "t": "time", "x": "px", "y": "py", "cxx": "sxx",
                                                "cxy": "sxy", "cyy": "syy"})
    assert all(np.array_equal(imp.log[k], log[k]) for k in ("robot", "t", "x", "y", "cxx", "cxy", "cyy"))


def test_import_then_map_occupancy_writes_a_ros_map(tmp_path):
    from swarmmap.io.rosmap import read_ros_map_domain

    scans, _ = _lidar_scans(40)
    write_carmen(tmp_path / "sim.log", scans)
    run = tmp_path / "run"
    assert main(["-q", "import", str(tmp_path / "sim.log"), "--out", str(run), "--sigma-m", "0.02"]) == 0
    s = json.loads((run / "summary.json").read_text())
    assert s["import"]["scans"] == 40 and s["truth"] is None and (run / "scans.parquet").is_file()
    assert main(["-q", "map", "occupancy", str(run), "--resolution-m", "0.02"]) == 0
    o = json.loads((run / "summary.json").read_text())["occupancy"]
    assert o["occupied_cells"] > 0 and o["occupied_cells"] + o["free_cells"] + o["unknown_cells"] == o["width"] * o["height"]
    d = read_ros_map_domain(run / "map.yaml")  # map_server's format, read back by our domain loader
    assert d.size_m[0] == pytest.approx(o["width"] * 0.02) and d.origin_m[0] == pytest.approx(o["origin_m"][0])


def _truncate(src: Path, dst: Path) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: len(data) // 2])
    return dst


@pytest.mark.parametrize("case", ["truncated", "topic", "nan", "covariance", "carmen-fields", "csv-column"])
def test_bad_logs_are_refused_in_one_line_writing_nothing(tmp_path, capsys, case):
    log = _log(n=10, robots=1)
    args = []
    if case == "truncated":
        src = _truncate(write_rosbag(tmp_path / "b.bag", _log(n=400, robots=1)), tmp_path / "t.bag")
        says = "t.bag"
    elif case == "topic":
        src = write_rosbag(tmp_path / "b.bag", log)
        args, says = ["--topic", "/odom"], "its topics are /robot0/odom (nav_msgs/msg/Odometry)"
    elif case == "nan":
        log.columns["x"][3] = np.nan
        src, says = write_rosbag(tmp_path / "b.bag", log), "message 3: a NaN"
    elif case == "covariance":
        log.columns["cxy"][2] = 1.0  # |cxy| > sqrt(cxx cyy)
        src, says = write_rosbag(tmp_path / "b.bag", log), "message 2: covariance"
    elif case == "carmen-fields":
        scans, _ = _lidar_scans(3)
        write_carmen(tmp_path / "c.log", scans)
        lines = (tmp_path / "c.log").read_text().splitlines()
        lines[2] = lines[2].rsplit(" ", 2)[0]
        (tmp_path / "c.log").write_text("\n".join(lines) + "\n")
        src, args, says = tmp_path / "c.log", ["--sigma-m", "0.1"], "c.log line 3: FLASER with 181 beams has 190 fields"
    else:
        (tmp_path / "p.csv").write_text("robot,t,x\n0,0.0,1.0\n")
        src, args, says = tmp_path / "p.csv", ["--sigma-m", "0.1"], "column 'y' (y) is missing"
    out = tmp_path / "out"
    assert main(["-q", "import", str(src), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1 and not out.exists()


@pytest.mark.skipif(not BAG.is_file(), reason="../shared/data is absent")
def test_the_shared_bag_odometry_imports_to_3952_samples_over_395_30_s(tmp_path):
    imp = read_rosbag(BAG, topics=["/husky_velocity_controller/odom"])
    assert len(imp.log) == 3952 and imp.log["t"].max() == pytest.approx(395.30, abs=0.005)
    with pytest.raises(ValueError, match="/imu/data"):  # a missing topic lists the topics there are
        read_rosbag(BAG, topics=["/odom"])


def _reference_occupied(scans, grid, *, l_occ=0.85, l_free=-0.4, l_min=-2.0, l_max=3.5):
    """An independent log-odds grid: each beam sampled every quarter cell (not traversed exactly);
    per scan, the cells its beams pass are free once and the end cells of its hits occupied (an
    occupied reading wins within a scan)."""
    (gx, gy), (dx, dy), (ny, nx) = grid.origin_m, grid.cell_m, grid.shape
    L = np.zeros((ny, nx))
    for k in range(len(scans)):
        r = scans.ranges[k]
        a = scans["theta"][k] + scans.angles(k)
        rmax = scans["range_max"][k]
        passed, hit = np.zeros((ny, nx), bool), np.zeros((ny, nx), bool)
        for rb, ab in zip(r, a):
            s = np.arange(0.0, min(rb, rmax), dx / 4)
            ix = np.floor((scans["x"][k] + s * np.cos(ab) - gx) / dx).astype(int)
            iy = np.floor((scans["y"][k] + s * np.sin(ab) - gy) / dy).astype(int)
            ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
            passed[iy[ok], ix[ok]] = True
            if rb < rmax:
                ex = int(np.floor((scans["x"][k] + rb * np.cos(ab) - gx) / dx))
                ey = int(np.floor((scans["y"][k] + rb * np.sin(ab) - gy) / dy))
                if 0 <= ex < nx and 0 <= ey < ny:
                    hit[ey, ex] = True
        L = np.clip(L + np.where(hit, l_occ, np.where(passed, l_free, 0.0)), l_min, l_max)
    return int((L > 0).sum())


@pytest.mark.skipif(not INTEL.is_file(), reason="../shared/data is absent")
def test_the_intel_log_imports_to_910_scans_and_its_map_agrees_with_a_reference():
    from swarmmap.maps.laser import LaserConfig, map_scans

    imp = read_carmen(INTEL, sigma_m=0.05)
    assert len(imp.scans) == 910 and len(imp.log) == 910 and imp.info["start_time_s"] == pytest.approx(32.9068)
    sub = Scans({k: v[::10] for k, v in imp.scans.columns.items()}, imp.scans.ranges[::10])  # 91 scans, for speed
    m = map_scans(sub, config=LaserConfig(model="log-odds", resolution_m=0.2, range_cap_m=20.0,
                                          max_usable_range_m=20.0))
    p, obs = m.occupancy()
    ours = int((obs & (p >= 0.5)).sum())
    capped = Scans({**sub.columns, "range_max": np.full(len(sub), 20.0)}, [np.minimum(r, 20.0) for r in sub.ranges])
    ref = _reference_occupied(capped, m.grid)
    assert abs(ours - ref) <= 0.15 * ref, (ours, ref)


def test_a_simulated_log_through_csv_maps_without_its_scenario(tmp_path):
    """The demo's PoseLog as a CSV, imported and mapped on its bounding box: the same two obstacles
    as the run that knew its domain, and no truth."""
    from swarmmap.io.runfiles import read_poses

    assert main(["-q", "simulate", "demo", "--out", str(tmp_path / "sim")]) == 0
    log = read_poses(tmp_path / "sim")
    cols = ("robot", "t", "x", "y", "cxx", "cxy", "cyy")
    text = ",".join(cols) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in zip(*(log[c] for c in cols)))
    (tmp_path / "demo.csv").write_text(text + "\n")
    assert main(["-q", "import", str(tmp_path / "demo.csv"), "--out", str(tmp_path / "imp")]) == 0
    assert main(["-q", "map", str(tmp_path / "imp"), "--method", "topological,metric"]) == 0
    s = json.loads((tmp_path / "imp" / "summary.json").read_text())
    assert s["truth"] is None and "mae" not in s["metric"] and s["topology"]["betti1"] == 2
    assert (tmp_path / "imp" / "map.yaml").is_file() and (tmp_path / "imp" / "roadmap.graphml").is_file()


def test_the_streamed_import_writes_the_in_memory_log_and_its_numbers(tmp_path):
    from swarmmap.io.logs import import_rosbag, summarise
    from swarmmap.poselog import read_parquet

    log = _log(n=300, robots=3)
    log.columns["t"][5] = log.columns["t"][4]  # a repeated stamp, counted the same way by both
    bag = write_rosbag(tmp_path / "b.bag", log)
    whole = read_rosbag(bag)
    streamed = import_rosbag(bag, tmp_path / "poses.parquet", chunk_rows=37, preview_rows=50)
    written = read_parquet(tmp_path / "poses.parquet")
    assert all(np.array_equal(written[k], whole.log[k]) for k in ("robot", "t", "x", "y", "cxx", "cxy", "cyy"))
    a, b = summarise(streamed), summarise(whole)
    assert a.pop("preview_every") == 6 and a.keys() == b.keys()
    assert all(
        a[k] == b[k] if isinstance(b[k], (str, list)) and k != "bbox_m" else a[k] == pytest.approx(b[k], rel=1e-12)
        for k in a)
    assert len(streamed.log) == 50 and not (tmp_path / "poses.parquet.stamps").exists()


def test_the_ros1_walker_reads_what_rosbags_reads(tmp_path):
    """The chunk-by-chunk ROS 1 reader against rosbags' AnyReader: the same connections and the same
    messages in the same order, on a synthetic bag and (where present) on the shared bz2 bag."""
    from rosbags.highlevel import AnyReader

    from swarmmap.io.logs._ros1 import Ros1Walker

    bags = [write_rosbag(tmp_path / "b.bag", _log(n=200, robots=2))] + ([BAG] if BAG.is_file() else [])
    for bag in bags:
        walker = Ros1Walker(bag)
        try:
            with AnyReader([bag]) as ref:
                assert sorted((c.topic, c.msgtype) for c in walker.connections) == sorted(
                    (c.topic, c.msgtype) for c in ref.connections)
                ours = [(c.topic, t, bytes(raw)) for c, t, raw in walker.messages(walker.connections)]
                theirs = [(c.topic, t, bytes(raw)) for c, t, raw in ref.messages()]
        finally:
            walker.close()
        assert ours == theirs and len(ours) > 0


def test_invalid_ranges_are_left_out_and_inf_is_a_no_return():
    """REP 117: NaN, -inf and 0 carry nothing (the beam is dropped), +inf is a no-return."""
    from swarmmap.maps.laser import LaserConfig, map_scans

    cfg = LaserConfig(model="log-odds", resolution_m=0.05, max_usable_range_m=2.0)
    row = (0, 0.0, 0.0, 0.0, 0.0, -0.5, 0.25, 2.0)  # 5 beams from -0.5 rad
    dirty = Scans.from_rows([row, row], [[1.0, np.nan, 0.0, -np.inf, np.inf], [1.5, 1.5, 1.5, 1.5, 1.5]])
    clean = Scans.from_rows([row[:5] + (-0.5, 1.0, 2.0), row], [[1.0, 2.0], [1.5] * 5])  # beams 0 and 4 only
    a, b = map_scans(dirty, config=cfg), map_scans(clean, config=cfg)
    assert a.grid == b.grid and all(np.array_equal(x, y) for x, y in zip(a.occupancy(), b.occupancy()))


def test_a_carmen_log_imports_without_sigma_and_only_the_evidence_maps_ask_for_it(tmp_path, capsys):
    """A CARMEN log has no covariance: it imports without --sigma-m, its scans map, and the
    evidence maps (which need one) refuse in one line naming the fix."""
    scans, _ = _lidar_scans(20)
    write_carmen(tmp_path / "sim.log", scans)
    run = tmp_path / "run"
    assert main(["-q", "import", str(tmp_path / "sim.log"), "--out", str(run)]) == 0
    s = json.loads((run / "summary.json").read_text())["import"]
    assert s["covariance"].startswith("none") and s["samples"] == 20
    from swarmmap.poselog import PoseLogFile

    assert not PoseLogFile(run / "poses.parquet").has_covariance
    assert main(["-q", "map", "occupancy", str(run), "--resolution-m", "0.05"]) == 0
    before = (run / "summary.json").read_bytes()
    capsys.readouterr()
    assert main(["-q", "map", str(run)]) == 2
    err = capsys.readouterr().err
    assert "--sigma-m" in err and err.count("\n") == 1 and (run / "summary.json").read_bytes() == before
    assert main(["-q", "import", str(tmp_path / "sim.log"), "--out", str(tmp_path / "r2"), "--sigma-m", "0.05"]) == 0
    assert json.loads((tmp_path / "r2" / "summary.json").read_text())["import"]["covariance"] == "isotropic, --sigma-m 0.05 m"


def test_a_pose_log_has_all_three_covariance_columns_or_none():
    from swarmmap.errors import LogFormatError
    from swarmmap.poselog import PoseLog

    PoseLog.from_arrays(robot=[0], t=[0.0], x=[0.0], y=[0.0]).validate()
    with pytest.raises(LogFormatError, match="cxx, cxy without cyy"):
        PoseLog.from_arrays(robot=[0], t=[0.0], x=[0.0], y=[0.0], cxx=[1.0], cxy=[0.0]).validate()
