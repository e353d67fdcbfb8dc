"""swarmmap export: runs out to MCAP and ROS 2 bags, read back by readers that share none of our
writer's code (the mcap package with its ROS 2 decoder; rosbags' reader for the bag folder)."""
import json
import math

import mcap.reader as mcap_reader
import mcap_ros2.decoder as mcap_ros2
import numpy as np
import pytest

from swarmmap.cli import main
from swarmmap.io.export import EPOCH_S


def _read_mcap(path):
    """{topic: [(log_time ns, decoded message), ...]} and the file's summary, by the mcap package."""
    out = {}
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f, decoder_factories=[mcap_ros2.DecoderFactory()])
        summary = reader.get_summary()
        for _, channel, message, decoded in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out, summary


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    run = tmp_path_factory.mktemp("export") / "demo"
    assert main(["-q", "demo", "--out", str(run)]) == 0
    return run


def test_a_swarm_run_exported_to_mcap_reads_back_as_its_parquet_and_npz(demo, tmp_path):
    from swarmmap.io.rosmap import read_ros_map
    from swarmmap.io.runfiles import read_maps, read_poses

    out = tmp_path / "demo.mcap"
    assert main(["-q", "export", str(demo), "--to", str(out)]) == 0
    got, summary = _read_mcap(out)
    assert summary.chunk_indexes and {c.compression for c in summary.chunk_indexes} == {"zstd"}  # chunked, indexed
    log = read_poses(demo)
    robots, times = np.unique(log["robot"]), np.unique(log["t"])
    for r in robots:
        rows = np.flatnonzero(log["robot"] == r)
        rows = rows[np.argsort(log["t"][rows], kind="stable")]
        msgs = got[f"/robot_{r}/pose"]
        assert len(msgs) == len(rows) and len(got[f"/robot_{r}/true_pose"]) == len(rows)
        stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in msgs])
        np.testing.assert_array_equal(stamps, np.rint((EPOCH_S + log["t"][rows]) * 1e9).astype(np.int64))
        np.testing.assert_array_equal([m.pose.pose.position.x for _, m in msgs], log["x"][rows])
        np.testing.assert_array_equal([m.pose.pose.position.y for _, m in msgs], log["y"][rows])
        cov = np.array([m.pose.covariance for _, m in msgs]).reshape(-1, 6, 6)
        np.testing.assert_array_equal(cov[:, 0, 0], log["cxx"][rows])
        np.testing.assert_array_equal(cov[:, 0, 1], log["cxy"][rows])
        np.testing.assert_array_equal(cov[:, 1, 1], log["cyy"][rows])
        assert cov[:, 2:, :].sum() == 0 and np.array_equal(cov[:, 0, 1], cov[:, 1, 0])
        np.testing.assert_array_equal([m.pose.position.x for _, m in got[f"/robot_{r}/true_pose"]], log["true_x"][rows])
    assert len(got["/robots/poses"]) == len(got["/tf"]) == len(times)
    assert all(len(m.poses) == len(robots) and len(t.transforms) == len(robots)
               for (_, m), (_, t) in zip(got["/robots/poses"], got["/tf"]))
    assert {t.child_frame_id for _, m in got["/tf"] for t in m.transforms} == {f"robot_{r}" for r in robots}
    maps = read_maps(demo)
    (_, grid), = got["/map/p_free"]
    assert (grid.info.height, grid.info.width) == maps.p_free.shape
    assert grid.info.origin.position.x == pytest.approx(maps.grid.origin_m[0])
    np.testing.assert_array_equal(np.asarray(grid.data).reshape(maps.p_free.shape),
                                  np.rint(100 * (1 - maps.p_free)).astype(np.int8))
    (_, metric), = got["/map/metric"]
    np.testing.assert_array_equal(np.asarray(metric.data).reshape(maps.p_free.shape),
                                  read_ros_map(demo / "map.yaml").occupancy)
    (_, roadmap), = got["/roadmap"]
    edges = maps.roadmap.number_of_edges()
    assert edges and len(roadmap.markers[0].points) == 2 * sum(
        len(json.loads(d["path"])) - 1 for _, _, d in maps.roadmap.edges(data=True))


def test_the_ros2_bag_folder_reads_back_with_rosbags_as_the_mcap_does(demo, tmp_path):
    from rosbags.highlevel import AnyReader

    assert main(["-q", "export", str(demo), "--to", str(tmp_path / "demo.mcap")]) == 0
    assert main(["-q", "export", str(demo), "--to", str(tmp_path / "bag"), "--format", "rosbag2"]) == 0
    want, _ = _read_mcap(tmp_path / "demo.mcap")
    with AnyReader([tmp_path / "bag"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        first = next(m for c, _, m in reader.messages(connections=[c for c in reader.connections
                                                                   if c.topic == "/robot_0/pose"]))
        pose = reader.deserialize(first, "geometry_msgs/msg/PoseWithCovarianceStamped")
    assert counts == {t: len(v) for t, v in want.items()}
    assert pose.pose.pose.position.x == want["/robot_0/pose"][0][1].pose.pose.position.x


def test_a_carmen_log_through_import_then_export_keeps_every_scan(tmp_path):
    from test_import import _lidar_scans

    from swarmmap.io.logs import write_carmen
    from swarmmap.io.runfiles import read_scans

    scans, _ = _lidar_scans(30)
    write_carmen(tmp_path / "sim.log", scans)
    run = tmp_path / "run"
    assert main(["-q", "import", str(tmp_path / "sim.log"), "--out", str(run)]) == 0
    assert main(["-q", "export", str(run), "--to", str(tmp_path / "sim.mcap")]) == 0
    got, _ = _read_mcap(tmp_path / "sim.mcap")
    kept = read_scans(run)
    msgs = got["/robot_0/scan"]
    assert len(msgs) == len(kept) == 30
    for k, (_, m) in enumerate(msgs):
        np.testing.assert_array_equal(np.asarray(m.ranges), kept.ranges[k].astype(np.float32))
        assert m.angle_min == np.float32(kept["angle_min"][k]) and m.range_max == np.float32(kept["range_max"][k])
        assert m.header.frame_id == "robot_0/laser"
    tf = [m.transforms[0] for _, m in got["/tf"] if m.transforms[0].child_frame_id == "robot_0/laser"]
    assert len(tf) == 30
    np.testing.assert_allclose([2 * math.atan2(t.transform.rotation.z, t.transform.rotation.w) for t in tf],
                               kept["theta"], atol=1e-12)


def test_an_exploration_exports_its_kept_scans_and_every_robots_map(tmp_path):
    from swarmmap.io.runfiles import read_exploration_frames, read_exploration_maps, read_scans

    run = tmp_path / "run"
    assert main(["-q", "explore", "explore-demo", "--out", str(run)]) == 0
    assert main(["-q", "export", str(run), "--to", str(tmp_path / "e.mcap")]) == 0
    got, _ = _read_mcap(tmp_path / "e.mcap")
    kept, (_, p, obs) = read_scans(run), read_exploration_maps(run)
    robots = len(p)
    assert len(kept) == 30 * robots  # the report's 30 frames, every robot's last scan at each
    for i in range(robots):
        rows = np.flatnonzero(kept["robot"] == i)
        msgs = got[f"/robot_{i}/scan"]
        assert len(msgs) == len(rows) == 30
        for k, (_, m) in zip(rows, msgs):
            np.testing.assert_array_equal(np.asarray(m.ranges), kept.ranges[k].astype(np.float32))
        *growing, (_, grid_msg) = got[f"/robot_{i}/map"]  # robot 0's map also at each kept frame
        cells = np.asarray(grid_msg.data).reshape(p[i].shape)
        np.testing.assert_array_equal(cells == -1, ~obs[i])
        assert len(growing) == (30 if i == 0 else 0)
    times, frames = read_exploration_frames(run)
    stamps = [ns for ns, _ in got["/robot_0/map"][:-1]]
    assert stamps == sorted(stamps) and len(set(stamps)) == 30
    np.testing.assert_allclose(np.diff(stamps) / 1e9, np.diff(times), atol=1e-6)
    unseen = [int((np.asarray(m.data) == -1).sum()) for _, m in got["/robot_0/map"][:-1]]
    assert unseen == [int((f == 255).sum()) for f in frames] and unseen[0] > unseen[-1]  # the map grows


def test_bad_targets_exit_2_and_write_nothing(demo, tmp_path, capsys):
    notrun = tmp_path / "notrun"
    notrun.mkdir()
    assert main(["-q", "export", str(notrun), "--to", str(tmp_path / "x.mcap")]) == 2
    assert main(["-q", "export", str(demo), "--to", str(tmp_path / "missing" / "x.mcap")]) == 2
    existing = tmp_path / "keep.mcap"
    existing.write_text("a user's file")
    assert main(["-q", "export", str(demo), "--to", str(existing)]) == 2
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "notes.txt").write_text("mine")
    assert main(["-q", "export", str(demo), "--to", str(folder), "--format", "rosbag2", "--force"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("swarmmap: error: ") for line in err)
    assert existing.read_text() == "a user's file" and (folder / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.mcap", "notrun", "project"]
    assert main(["-q", "export", str(demo), "--to", str(existing), "--force"]) == 0  # a file is replaced
    assert existing.read_bytes()[:8] == b"\x89MCAP0\r\n"
