import json
import shutil

import networkx as nx
import pytest

from swarmmap.cli import main
from swarmmap.poselog import read_parquet

SMALL = """seed = 5
[domain]
builtin = "one-obstacle"
[swarm]
robots = 50
duration_s = 160.0
[localization]
model = "odometry+boundary-fix"
[mapping]
resolution_m = 0.04
methods = ["topological", "metric", "rips"]
rips_samples = 4000
rips_landmarks = 300
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    (root / "s.toml").write_text(SMALL)
    out = root / "run"
    assert main(["--quiet", "run", str(root / "s.toml"), "--out", str(out)]) == 0
    return out


def test_run_writes_every_artefact(run_dir):
    s = json.loads((run_dir / "summary.json").read_text())
    for key in ("simulation", "evidence", "topology", "segmentation", "roadmap", "metric", "rips", "truth"):
        assert key in s
    assert s["truth"] == {"betti0": 1, "betti1": 1, "visited": {"betti0": 1, "betti1": 1}}
    # the barcode and the Rips barcode count the one obstacle (the segmentation at alpha_opt also keeps a
    # noise blob here: it counts 2)
    assert (s["topology"]["betti0"], s["topology"]["betti1"]) == (1, 1)
    assert (s["rips"]["betti0"], s["rips"]["betti1"]) == (1, 1)
    r = s["rips"]
    assert (r["construction"], r["rule"], r["landmarks"], r["complex"]) == ("alpha-opt", "arrows", 300, "rips")
    assert r["correct"] and r["margin"] > 0.1 * r["covering_radius_m"] * 3
    assert s["metric"]["mae"] < 0.03  # Type I localization maps the square to within a few % of the cells
    assert nx.read_graphml(run_dir / "roadmap.graphml").number_of_nodes() == s["roadmap"]["nodes"]
    assert len(read_parquet(run_dir / "poses.parquet")) == s["simulation"]["samples"]
    html = (run_dir / "report.html").read_text()
    for fig in ("free_probability", "barcode", "segmentation", "agvd", "metric_map", "rips_barcode"):
        assert (run_dir / "figures" / f"{fig}.png").is_file() and f"figures/{fig}.png" in html


@pytest.fixture
def own_run(run_dir, tmp_path):
    """A copy of the module's run that a test may change."""
    return shutil.copytree(run_dir, tmp_path / "own")


def test_map_updates_in_place_and_to_out(own_run, tmp_path):
    run_dir = own_run
    assert main(["--quiet", "map", str(run_dir), "--method", "metric"]) == 0
    s = json.loads((run_dir / "summary.json").read_text())
    assert "metric" in s and "topology" not in s and "simulation" in s
    out = tmp_path / "maps"
    assert main(["--quiet", "map", str(run_dir), "--out", str(out), "--method", "topological"]) == 0
    assert (out / "roadmap.graphml").is_file() and (out / "poses.parquet").is_file()
    assert main(["--quiet", "map", str(run_dir), "--method", "bogus"]) == 2


def test_plan_writes_a_route(own_run, capsys):
    run_dir = own_run
    assert main(["--quiet", "map", str(run_dir), "--method", "metric"]) == 0
    assert main(["plan", str(run_dir), "--start", "0.2", "0.2", "--goal", "1.8", "1.8"]) == 2  # no roadmap
    assert main(["--quiet", "map", str(run_dir), "--method", "topological,metric"]) == 0
    assert main(["plan", str(run_dir), "--start", "0.2", "0.2", "--goal", "1.8", "1.8"]) == 0
    gj = json.loads((run_dir / "route.geojson").read_text())
    assert gj["geometry"]["type"] == "LineString" and gj["properties"]["length_m"] > 2.26
    assert (run_dir / "figures" / "route.png").is_file()
    props = gj["properties"]
    sigma = json.loads((run_dir / "summary.json").read_text())["simulation"]["final_mean_sigma_m"]
    assert props["mode"] == "shortest" and props["clearance_requested_m"] == pytest.approx(2 * sigma)
    assert props["min_clearance_m"] >= props["clearance_requested_m"]
    assert "twice the final sigma" in capsys.readouterr().out
    route = json.loads((run_dir / "summary.json").read_text())["route"]  # the run's summary and report know it
    assert route["length_m"] == props["length_m"] and route["start_m"] == [0.2, 0.2] and route["mode"] == "shortest"
    assert "route.png" in (run_dir / "report.html").read_text() and "metric_map.png" in (run_dir / "report.html").read_text()
    assert main(["-q", "plan", str(run_dir), "--start", "0.2", "0.2", "--goal", "1.8", "1.8", "--mode", "safest",
                 "--clearance-m", "0.05"]) == 0
    safest = json.loads((run_dir / "route.geojson").read_text())["properties"]
    assert safest["mode"] == "safest" and safest["min_clearance_m"] >= props["min_clearance_m"]
    for args, flag in ((["--start", "1.0", "1.0"], "--start = [1.0, 1.0]"), (["--clearance-m", "-0.1"], "--clearance-m = -0.1"),
                       (["--clearance-m", "5"], "--start")):
        argv = ["plan", str(run_dir), "--goal", "1.8", "1.8"]
        argv += args if args[0] == "--start" else ["--start", "0.2", "0.2", *args]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert flag in err and err.count("\n") == 1
        assert json.loads((run_dir / "summary.json").read_text())["route"]["mode"] == "safest"  # left as it was


def test_map_needs_a_run(tmp_path):
    assert main(["--quiet", "map", str(tmp_path)]) == 2
    assert main(["--quiet", "plan", str(tmp_path), "--start", "0", "0", "--goal", "1", "1"]) == 2
