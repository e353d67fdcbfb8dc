import numpy as np
import pytest

from swarmmap.errors import DomainError
from swarmmap.io import images, rosmap


def _read_pgm(path):
    """Independent P5 reader (header tokens, then raw bytes) for cross-checking Pillow."""
    data = path.read_bytes()
    tokens, pos = [], 0
    while len(tokens) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        tokens.append(data[pos:end])
        pos = end
    assert tokens[0] == b"P5"
    w, h, maxval = int(tokens[1]), int(tokens[2]), int(tokens[3])
    assert maxval < 256
    return np.frombuffer(data[pos + 1:pos + 1 + w * h], dtype=np.uint8).reshape(h, w)


@pytest.mark.parametrize("rel, shape, origin, free_th", [
    ("ros_maps/turtlebot3_world/map.yaml", (384, 384), (-10.0, -10.0), 0.196),
    ("ros_maps/nav2_depot/depot.yaml", (307, 604), (0.0, 0.0), 0.25),
])
def test_shared_ros_maps(shared_data, rel, shape, origin, free_th):
    path = shared_data / rel
    m = rosmap.read_ros_map(path)
    assert m.grid.shape == shape
    assert m.grid.cell_m == (0.05, 0.05)
    assert m.grid.origin_m == origin
    ny, nx = shape
    assert m.grid.bounds_m == pytest.approx((origin[0], origin[0] + nx * 0.05, origin[1], origin[1] + ny * 0.05))
    raw = _read_pgm(m.image_path).astype(float)
    p = (255.0 - raw) / 255.0
    n_occ, n_free = int((p > 0.65).sum()), int((p < free_th).sum())
    assert (m.occupancy == rosmap.OCCUPIED).sum() == n_occ > 0
    assert (m.occupancy == rosmap.FREE).sum() == n_free > 0
    assert (m.occupancy == rosmap.UNKNOWN).sum() == raw.size - n_occ - n_free
    # the top image row is the far edge
    np.testing.assert_array_equal(m.occupancy[::-1] == rosmap.OCCUPIED, p > 0.65)
    dom = rosmap.read_ros_map_domain(path)
    assert dom.bounds_m == pytest.approx(m.grid.bounds_m)
    assert dom.bitmap[1].sum() == raw.size - n_free  # unknown counts as obstacle by default
    free_dom = rosmap.read_ros_map_domain(path, unknown="free")
    assert free_dom.bitmap[1].sum() == n_occ


def test_ros_map_round_trip(tmp_path, rng):
    from swarmmap.grid import GridGeometry

    g = GridGeometry(origin_m=(1.5, -2.0), cell_m=(0.1, 0.1), shape=(7, 11))
    occ = rng.choice([-1, 0, 100], size=g.shape).astype(np.int8)
    occ[0, 0] = 100
    rosmap.write_ros_map(tmp_path / "m.yaml", g, occ)
    m = rosmap.read_ros_map(tmp_path / "m.yaml")
    assert m.grid == g
    np.testing.assert_array_equal(m.occupancy, occ)


def test_ros_map_negate_and_scale(tmp_path):
    from PIL import Image

    pix = np.array([[0, 128, 255]], dtype=np.uint8)
    Image.fromarray(pix).save(tmp_path / "a.pgm")
    (tmp_path / "a.yaml").write_text("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: scale\n")
    m = rosmap.read_ros_map(tmp_path / "a.yaml")
    assert m.occupancy[0, 0] == rosmap.FREE and m.occupancy[0, 2] == rosmap.OCCUPIED
    assert 0 < m.occupancy[0, 1] < 100


@pytest.mark.parametrize("yaml_text, match", [
    ("image: a.pgm\nresolution: -1\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n", "resolution"),
    ("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n", "yaw"),
    ("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.1\nfree_thresh: 0.2\n", "free_thresh"),
    ("image: missing.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n", "cannot read"),
    ("resolution: 0.1\n", "'image' is missing"),
])
def test_bad_ros_maps(tmp_path, yaml_text, match):
    from PIL import Image

    Image.fromarray(np.zeros((2, 2), np.uint8)).save(tmp_path / "a.pgm")
    (tmp_path / "m.yaml").write_text(yaml_text)
    with pytest.raises(DomainError, match=match):
        rosmap.read_ros_map(tmp_path / "m.yaml")


def test_image_domain_size_and_orientation(tmp_path):
    from PIL import Image

    pix = np.full((40, 80), 255, np.uint8)
    pix[:10, :20] = 0  # top-left block in the image = far (max-y), low-x corner of the domain
    Image.fromarray(pix).save(tmp_path / "plan.png")
    d = images.read_image_domain(tmp_path / "plan.png", size_m=(8.0, 2.0), origin_m=(1.0, 1.0))
    assert d.bounds_m == (1.0, 9.0, 1.0, 3.0)
    assert d.bitmap[0].cell_m == (0.1, 0.05)  # non-square pixels
    assert not d.is_free([1.5, 2.9]) and d.is_free([1.5, 1.1])
    d2 = images.read_image_domain(tmp_path / "plan.png", resolution_m=0.25)
    assert d2.size_m == (20.0, 10.0)


def test_stage_bitmap(shared_data):
    d = images.read_image_domain(shared_data / "stage_bitmaps" / "cave.png", size_m=(16.0, 16.0))
    assert d.size_m == (16.0, 16.0)
    occ = d.bitmap[1]
    assert 0.01 < occ.mean() < 0.5  # thin walls
    assert d.topology().betti0 >= 1


def test_unreadable_image(tmp_path):
    (tmp_path / "x.png").write_text("not an image")
    with pytest.raises(DomainError, match="cannot read"):
        images.read_image_domain(tmp_path / "x.png", size_m=(1, 1))
