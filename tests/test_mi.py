"""Mutual information of a beam (eqs. 7.6-7.8) and the heading choice of eq. 7.5 / 7.9."""
import numpy as np
import pytest
from scipy import stats

from swarmmap.grid import GridGeometry
from swarmmap.explore.information import beam_information, heading_scores


def _monte_carlo(p, d, sigma, s_max, rng, n=400_000):
    """h(P(z)) - h(N(0, sigma^2)) in bits from samples of the eq. 7.8 mixture, densities exact."""
    w, free = [], 1.0
    for q in p:
        w.append(free * q)
        free *= 1 - q
    w, mu = np.array(w + [free]), np.append(d, s_max)
    z = mu[rng.choice(len(w), n, p=w / w.sum())] + sigma * rng.standard_normal(n)
    dens = (w[None, :] * stats.norm.pdf(z[:, None], mu[None, :], sigma)).sum(axis=1)
    return -np.mean(np.log2(dens)) - 0.5 * np.log2(2 * np.pi * np.e * sigma ** 2), w


def test_beam_information_brackets_monte_carlo_and_is_exact_when_separated():
    rng = np.random.default_rng(7)
    for spacing in (0.05, 0.2):  # 5 and 20 sigma between cells
        for _ in range(3):
            p = rng.choice([1e-4, 0.3, 0.5, 0.9], 12)
            d = spacing * (np.arange(12) + 0.5)
            mc, w = _monte_carlo(p, d, 0.01, 3.0, rng)
            lo = beam_information(p, d, range_max=3.0, sigma=0.01)
            hi = beam_information(p, d, range_max=3.0, sigma=0.01, bound="upper")
            assert lo - 0.01 <= mc <= hi + 0.01  # the bounds of the pairwise estimator (MC error ~0.003)
            if spacing == 0.2:  # separated: both bounds and the estimate are the weights' entropy
                h_w = -np.sum(w[w > 0] * np.log2(w[w > 0]))
                assert lo == pytest.approx(h_w, abs=1e-6) and mc == pytest.approx(h_w, abs=0.01)


def test_a_known_beam_carries_no_information():
    d = 0.05 * (np.arange(20) + 0.5)
    assert beam_information(np.r_[np.zeros(10), 1.0, np.zeros(9)], d, range_max=2.0, sigma=0.01) == 0.0
    assert beam_information(np.zeros(20), d, range_max=2.0, sigma=0.01) == 0.0  # all free: the no-return
    unknown = np.full(20, 0.5)  # the first hit's entropy, 2 bits, less the overlap of cells 5 sigma apart
    assert beam_information(unknown, d, range_max=2.0, sigma=0.01, bound="upper") == pytest.approx(2.0, abs=1e-3)
    assert 1.85 < beam_information(unknown, d, range_max=2.0, sigma=0.01) < 2.0


def _half_known(wall: bool):
    g = GridGeometry.covering((0.0, 0.0), (8.0, 8.0), 0.05)
    p = np.full(g.shape, 0.5)
    p[:, :80] = 1e-6  # known free for x < 4 m, unknown beyond
    if wall:
        p[:, 40:42] = 1.0  # a wall at x = 2 m
    return g, p


def test_information_is_zero_on_a_known_map_and_largest_towards_the_unknown():
    g, p = _half_known(wall=False)
    hs = np.linspace(-np.pi, np.pi, 16, endpoint=False)
    beams = np.linspace(-np.pi, np.pi, 12, endpoint=False)
    s = heading_scores(p, g, (3.0, 4.0, 0.0), hs, length_m=4.0, range_max=2.0, sigma=0.01, beam_angles=beams)
    assert hs[np.argmax(s)] == 0.0 and s[np.argmax(s)] > 2 * s[0]
    known = np.where(p == 0.5, 1e-9, p)
    assert heading_scores(known, g, (3.0, 4.0, 0.0), hs, length_m=4.0, range_max=2.0, sigma=0.01,
                          beam_angles=beams).max() == 0.0


def test_a_robot_facing_a_wall_turns_towards_the_open_space():
    g, p = _half_known(wall=True)
    hs = np.linspace(-np.pi, np.pi, 16, endpoint=False)
    beams = np.linspace(-np.pi, np.pi, 12, endpoint=False)
    s = heading_scores(p, g, (3.0, 4.0, np.pi), hs, length_m=4.0, range_max=2.0, sigma=0.01, beam_angles=beams)
    assert abs(hs[np.argmax(s)]) < np.pi / 4  # away from the wall it faces, into the unknown
