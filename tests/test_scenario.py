import tomllib

import pytest

from swarmmap.errors import ScenarioError
from swarmmap.scenario import load_scenario, parse_scenario, scenario_to_toml

BASE = """seed = 7
[domain]
builtin = "two-obstacles"
[swarm]
robots = 50
duration_s = 160.0
[localization]
model = "odometry"
[mapping]
resolution_m = 0.02
"""


def test_demo_scenario_values():
    s = load_scenario("demo")
    assert (s.seed, s.domain.builtin, s.swarm.robots, s.swarm.duration_s) == (7, "two-obstacles", 50, 160.0)
    assert s.localization.model == "odometry" and s.mapping.resolution_m == 0.02


def test_resolved_toml_round_trips(tmp_path):
    s = load_scenario("demo")
    again = parse_scenario(tomllib.loads(scenario_to_toml(s)))
    assert again == s


def test_relative_paths_resolve_against_scenario_folder(tmp_path):
    from PIL import Image
    import numpy as np

    (tmp_path / "maps").mkdir()
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(tmp_path / "maps" / "plan.png")
    (tmp_path / "s.toml").write_text('[domain]\nimage = "maps/plan.png"\nsize_m = [3.0, 3.0]\n')
    s = load_scenario(tmp_path / "s.toml")
    assert s.domain.image == str((tmp_path / "maps" / "plan.png").resolve())


def test_polygon_scenario():
    s = parse_scenario({"domain": {"size_m": [3, 2], "obstacles": [[[1, 1], [2, 1], [1.5, 1.5]]],
                                   "circles": [[0.5, 0.5, 0.2]]}})
    assert s.domain.size_m == (3.0, 2.0) and len(s.domain.obstacles) == 1


def test_transmitters_table():
    s = parse_scenario({"domain": {"builtin": "empty",
                                   "transmitters": [{"position_m": [-1, -1], "power": 2.0}, {"position_m": [3, -1]}]}})
    assert s.domain.transmitters[0].power == 2.0 and s.domain.transmitters[1].gain == 1.0


def test_missing_file_error_names_key():
    with pytest.raises(ScenarioError, match=r"domain\.ros_map"):
        parse_scenario({"domain": {"ros_map": "/nonexistent/map.yaml"}})
