"""The random test bed: its domains' topology is known by construction."""
import numpy as np
import pytest

from swarmmap.errors import ParameterError
from swarmmap.grid import GridGeometry
from swarmmap.testbed import OBSTACLE_KINDS, random_domain


@pytest.mark.parametrize("seed", range(12))
def test_random_domains_have_one_hole_per_obstacle(seed):
    r = random_domain(seed, obstacles=(0, 6), width_m=(0.08, 0.3), gap_m=0.1, wall_gap_m=0.05)
    topo = r.domain.topology(GridGeometry.covering((0, 0), r.domain.size_m, 0.005))
    assert (topo.betti0, topo.betti1) == (r.betti0, r.betti1) == (1, len(r.kinds))


@pytest.mark.parametrize("kind", OBSTACLE_KINDS)
def test_every_kind_has_its_thickness(kind):
    """Each obstacle's minimum thickness is its drawn width: the largest inscribed disc has that diameter."""
    from scipy import ndimage

    r = random_domain(3, obstacles=1, width_m=(0.3, 0.3), kinds=(kind,))
    assert r.kinds == (kind,) and r.widths_m == (0.3,)
    grid = GridGeometry.covering((0, 0), r.domain.size_m, 0.002)
    occ = r.domain.rasterize(grid)
    inscribed = 2 * ndimage.distance_transform_edt(occ, sampling=0.002).max()
    assert inscribed == pytest.approx(0.3, abs=0.01)


def test_same_seed_same_domain_and_bad_options():
    a, b = random_domain(5), random_domain(5)
    assert a.kinds == b.kinds and [p.tolist() for p in a.domain.polygons] == [p.tolist() for p in b.domain.polygons]
    assert a.domain.circles == b.domain.circles
    with pytest.raises(ParameterError, match="gap_m"):
        random_domain(1, gap_m=0.0)
    with pytest.raises(ParameterError, match="kinds"):
        random_domain(1, kinds=("star",))
