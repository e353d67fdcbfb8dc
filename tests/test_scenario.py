import tomllib

import pytest

from swarmmap.errors import ScenarioError
from swarmmap.scenario import (FieldScenario, PdeScenario, Scenario, builtin_scenarios, load_any_scenario, load_scenario, parse_field_scenario,
                               parse_pde_scenario, parse_scenario, scenario_to_toml)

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


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_every_builtin_scenario_round_trips_through_toml(name):
    """What a run writes as scenario.toml reads back to the same scenario, of every kind."""
    s = load_any_scenario(name)
    from swarmmap.scenario import ExploreScenario, parse_explore_scenario

    parse = {Scenario: parse_scenario, PdeScenario: parse_pde_scenario, FieldScenario: parse_field_scenario,
             ExploreScenario: parse_explore_scenario}[type(s)]
    assert parse(tomllib.loads(scenario_to_toml(s))) == s


def test_builtin_relative_paths_resolve_against_the_package():
    s = load_any_scenario("field-salinity-grid")
    assert s.field.csv.endswith("scenario/builtin/data/woa13_surface_61W29W_19N41N.csv")


def test_run_estimate_counts_the_recorded_samples():
    from dataclasses import replace

    from swarmmap.domains.sources import build_domain
    from swarmmap.budget import swarm_estimate
    from swarmmap.sim import simulate

    s = load_scenario("demo")
    s = replace(s, swarm=replace(s.swarm, robots=7, duration_s=5.0, record_every_s=0.6))
    est = swarm_estimate(s)
    log = simulate(build_domain(s.domain), s.swarm, s.localization, rng=1).log
    assert est["samples"] == len(log) == 7 * 10 and est["steps"] == 25  # t = 0, every 0.6 s (8), the last step


def test_scenario_reference_in_docs_is_current():
    """docs/scenarios.md is generated from the option declarations; regenerate it with
    `swarmmap scenario reference > docs/scenarios.md` when an option changes."""
    from pathlib import Path

    from swarmmap.scenario import reference_markdown

    page = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
    assert page.read_text() == reference_markdown()
