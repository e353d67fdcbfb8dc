"""Chapter-7 environments: generated caves and offices of known topology, the Stage examples."""
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from swarmmap import domains as dm
from swarmmap.scenario import load_any_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("kind", dm.GENERATORS)
def test_generated_domains_repeat_and_have_one_free_component(kind):
    for seed in range(3):
        a = dm.generate(kind, seed=seed, size_m=(16.0, 12.0))
        b = dm.generate(kind, seed=seed, size_m=(16.0, 12.0))
        np.testing.assert_array_equal(a.bitmap[1], b.bitmap[1])
        t = a.topology()
        assert t.betti0 == 1 and t.betti1 >= 1 and a.size_m == pytest.approx((16.0, 12.0))
    assert not np.array_equal(dm.generate(kind, seed=0, size_m=(16.0, 12.0)).bitmap[1],
                              dm.generate(kind, seed=1, size_m=(16.0, 12.0)).bitmap[1])


def test_office_holes_are_the_inner_block_and_the_desks():
    """Every obstacle off the outer walls is the block of inner rooms (the largest) or a 1.2 m x 0.6 m desk."""
    for seed in range(3):
        d = dm.generate("office", seed=seed, size_m=(40.0, 30.0))
        grid, occ = d.bitmap
        labels, n = ndimage.label(np.pad(occ, 1, constant_values=True), structure=np.ones((3, 3)))
        areas = np.bincount(labels.ravel())[1:] * grid.cell_m[0] * grid.cell_m[1]
        holes = np.delete(areas, labels[0, 0] - 1)
        assert len(holes) == d.topology().betti1
        desks = np.sort(holes)[:-1]
        assert np.sort(holes)[-1] > 20.0 and np.allclose(desks, 0.72, rtol=0.1)


def test_generator_in_a_scenario_and_its_errors(tmp_path):
    from swarmmap.errors import ScenarioError
    from swarmmap.domains.sources import build_domain

    (tmp_path / "e.toml").write_text('[domain]\ngenerator = "cave"\ngenerator_seed = 4\nsize_m = [10.0, 8.0]\n'
                                     '[exploration]\nrobots = 2\n')
    sc = load_any_scenario(tmp_path / "e.toml")
    np.testing.assert_array_equal(build_domain(sc.domain).bitmap[1],
                                  dm.generate("cave", seed=4, size_m=(10.0, 8.0)).bitmap[1])
    for text, key in (('generator = "cave"\n', "domain.generator"), ('generator = "maze"\nsize_m = [4.0, 4.0]\n',
                                                                     "domain.generator"),
                      ('generator = "office"\nsize_m = [20.0, 16.0]\norigin_m = [1.0, 1.0]\n', "domain.origin_m")):
        (tmp_path / "b.toml").write_text("[domain]\n" + text + "[exploration]\nrobots = 2\n")
        with pytest.raises(ScenarioError, match=key):
            load_any_scenario(tmp_path / "b.toml")


def test_exploration_starts_and_covers_only_the_reachable_free_space():
    from swarmmap.explore import ExplorationConfig, explore

    # a closed 1 m x 1 m room in a 4 m x 4 m box: no robot may start inside, and coverage 1 is reachable
    walls = [[(1.0, 1.0), (2.1, 1.0), (2.1, 1.1), (1.0, 1.1)], [(1.0, 2.0), (2.1, 2.0), (2.1, 2.1), (1.0, 2.1)],
             [(1.0, 1.0), (1.1, 1.0), (1.1, 2.1), (1.0, 2.1)], [(2.0, 1.0), (2.1, 1.0), (2.1, 2.1), (2.0, 2.1)]]
    d = dm.from_shapes((4.0, 4.0), obstacles=walls)
    assert d.topology().betti0 == 2
    for seed in range(3):
        r = explore(d, exploration=ExplorationConfig(robots=30, duration_s=1.0), rng=seed)
        inside = (r.poses[:, 0] > 1.0) & (r.poses[:, 0] < 2.1) & (r.poses[:, 1] > 1.0) & (r.poses[:, 1] < 2.1)
        assert not inside.any()
    r = explore(d, exploration=ExplorationConfig(robots=4, duration_s=60.0), rng=1)
    assert r.coverage_union[-1] > 0.97


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.name)
def test_examples_parse_and_their_floor_plans_load(path, shared_data):
    from swarmmap.domains.sources import build_domain

    sc = load_any_scenario(path)
    d = build_domain(sc.domain)
    assert d.size_m == pytest.approx(sc.domain.size_m)
    assert d.bitmap[1].mean() < 0.6  # dark = obstacle, most of a floor plan is free
