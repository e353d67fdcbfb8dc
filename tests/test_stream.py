"""The streamed PoseLog (issue 21, item 3): a run recorded to Parquet row group by row group and
mapped chunk by chunk gives the bytes, the summary and the maps of the in-memory path."""
import numpy as np
import pytest

from swarmmap.maps import evidence
from swarmmap import poselog
from swarmmap.errors import LogFormatError
from swarmmap.grid import GridGeometry
from swarmmap.domains.sources import build_domain
from swarmmap.maps.stage import dotted_evidence, make_maps, median_sigma, streamed_median
from swarmmap.poselog import PoseLog, PoseLogFile, PoseLogWriter, write_parquet
from swarmmap.scenario import load_scenario
from swarmmap.sim import simulate


@pytest.fixture
def small_chunks(monkeypatch):
    """Row groups and chunks of 1000 rows, so that a small run spans many."""
    monkeypatch.setattr(poselog, "CHUNK_ROWS", 1000)


@pytest.fixture(scope="module")
def demo():
    s = load_scenario("demo")
    return s, build_domain(s.domain)


def test_a_streamed_run_writes_the_in_memory_bytes_and_summary(tmp_path, small_chunks, demo):
    s, dom = demo
    whole = simulate(dom, s.swarm, s.localization, rng=3)
    streamed = simulate(dom, s.swarm, s.localization, rng=3, poses_path=tmp_path / "streamed.parquet")
    assert isinstance(streamed.log, PoseLogFile) and len(streamed.log) == len(whole.log) > 10_000
    write_parquet(tmp_path / "whole.parquet", whole.log)
    assert (tmp_path / "streamed.parquet").read_bytes() == (tmp_path / "whole.parquet").read_bytes()
    assert len(list(streamed.log.chunks())) == -(-len(whole.log) // 1000)
    a, b = streamed.summary(), whole.summary()
    a.pop("wall_s"), b.pop("wall_s"), a.pop("robot_steps_per_s"), b.pop("robot_steps_per_s")
    assert a.keys() == b.keys() and all(a[k] == pytest.approx(b[k], rel=1e-12) for k in a)
    back = streamed.log.read()
    assert all(np.array_equal(back[k], whole.log[k]) for k in whole.log.columns)


def test_maps_of_the_file_equal_the_maps_in_memory(tmp_path, small_chunks, demo):
    s, dom = demo
    log = simulate(dom, s.swarm, s.localization, rng=4).log
    f = PoseLogFile(write_parquet(tmp_path / "p.parquet", log))
    grid = GridGeometry.covering(dom.origin_m, dom.size_m, s.mapping.resolution_m)
    truth = dom.rasterize(grid)
    a = make_maps(f, grid, s.mapping, localization_model="odometry", truth=truth, rng=1)
    b = make_maps(log, grid, s.mapping, localization_model="odometry", truth=truth, rng=1)
    np.testing.assert_array_equal(a.evidence.p_free, b.evidence.p_free)  # the same sums in the same order
    sa, sb = a.summary(), b.summary()
    sa["evidence"].pop("seconds"), sb["evidence"].pop("seconds")
    assert sa == sb
    assert median_sigma(f) == float(np.median(np.sqrt(0.5 * (log["cxx"] + log["cyy"]))))


@pytest.mark.parametrize("n", [1, 2, 5000, 5001])
def test_the_streamed_median_is_numpys(n):
    rng = np.random.default_rng(n)
    values = np.concatenate([rng.lognormal(size=n // 2), np.full(n - n // 2, 0.7)])  # ties at the median
    rng.shuffle(values)
    pieces = lambda: iter(np.array_split(values, 7))  # noqa: E731
    assert streamed_median(pieces, hold=100) == np.median(values)
    assert streamed_median(lambda: iter([np.full(n, 2.5)]), hold=10) == 2.5


def test_the_spacing_warning_reads_a_log_sorted_by_robot_as_one_in_time_order(tmp_path, small_chunks):
    """Type I-like spacing on fine cells warns; the same rows sorted by robot (a robot's samples then
    span chunks out of time order against the others) give the same warning, and shuffled rows too."""
    rng = np.random.default_rng(0)
    robots, steps = 30, 150
    t = np.repeat(np.arange(steps) * 0.4, robots)
    r = np.tile(np.arange(robots), steps)
    x = 0.5 + 0.08 * np.arange(steps).repeat(robots) % 1.0 + 0.001 * rng.standard_normal(t.size)
    y = 0.5 + 0.03 * r
    log = PoseLog.from_arrays(robot=r, t=t, x=x, y=y, cxx=np.full(t.size, 1e-4), cxy=np.zeros(t.size),
                              cyy=np.full(t.size, 1e-4))
    grid = GridGeometry.covering((0.0, 0.0), (2.0, 2.0), 0.02)
    ref = dotted_evidence(log, grid, 0.01)
    assert ref is not None and "lie 0.080" in ref
    for name, order in (("time", np.arange(t.size)), ("robot", np.lexsort((t, r))), ("shuffled", rng.permutation(t.size))):
        f = PoseLogFile(write_parquet(tmp_path / f"{name}.parquet",
                                      PoseLog({k: v[order] for k, v in log.columns.items()})))
        assert dotted_evidence(f, grid, 0.01) == ref, name


def test_a_failing_run_leaves_no_file_and_a_bad_row_is_named(tmp_path, small_chunks):
    log = PoseLog.from_arrays(robot=np.zeros(2500, int), t=np.arange(2500.0), x=np.zeros(2500), y=np.zeros(2500),
                              cxx=np.ones(2500), cxy=np.zeros(2500), cyy=np.ones(2500))
    with pytest.raises(RuntimeError), PoseLogWriter(tmp_path / "p.parquet") as w:
        w.append(log)
        raise RuntimeError("the simulator failed")
    assert list(tmp_path.iterdir()) == []
    log.columns["cyy"][1700] = -1.0
    f = PoseLogFile(write_parquet(tmp_path / "p.parquet", log))
    with pytest.raises(LogFormatError, match="row 1700 covariance"):
        f.validate()
    (tmp_path / "q.parquet").write_text("not parquet")
    with pytest.raises(LogFormatError, match="cannot read it as Parquet"):
        PoseLogFile(tmp_path / "q.parquet")


def test_the_evidence_of_chunks_is_the_evidence_at_once(monkeypatch):
    rng = np.random.default_rng(5)
    n = 3500
    c = rng.uniform(1e-4, 4e-4, n)
    log = PoseLog.from_arrays(robot=np.arange(n), t=np.zeros(n), x=rng.uniform(0, 1, n), y=rng.uniform(0, 1, n),
                              cxx=c, cxy=0.3 * c, cyy=c)
    grid = GridGeometry.covering((0.0, 0.0), (1.0, 1.0), 0.02)
    whole = evidence.free_probability(log, grid, score="mean-above-rho")
    monkeypatch.setattr(poselog, "CHUNK_ROWS", 1000)
    assert len(list(log.chunks())) == 4
    chunked = evidence.free_probability(log, grid, score="mean-above-rho")
    np.testing.assert_array_equal(chunked.score, whole.score)
    np.testing.assert_array_equal(chunked.count, whole.count)
