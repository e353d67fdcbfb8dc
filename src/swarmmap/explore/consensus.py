"""Consensus map sharing (thesis chapter 7, section 7.4.4).

:func:`exchange` is one step of the consensus protocol (eq. 7.13 with weights 1/2): two robots
average their maps, L <- (L_a + L_b) / 2, tile by tile, skipping the tiles whose contents are known
to agree (a content id per tile: fresh on every change, shared by the two tiles an exchange
averages), which gives the same maps as averaging the whole grids. :func:`random_matching` pairs
robots within broadcast range, each with at most one partner (a random maximal matching, so the
averaging stays doubly stochastic), without using identities.
"""
from __future__ import annotations

import numpy as np

from .occupancy import OccupancyMap


def exchange(a: OccupancyMap, b: OccupancyMap) -> int:
    """One consensus exchange between two maps (eq. 7.13, weights 1/2): both become the average of
    the two, tile by tile (a tile one map lacks counts as untouched: L = 0, unobserved). Tiles known to
    agree (the same content id) are skipped. Returns the number of tiles averaged."""
    done = 0
    for key in set(a.tiles) | set(b.tiles):
        ta, tb = a.tile(*key), b.tile(*key)
        if ta.content == tb.content:
            continue
        avg = 0.5 * (ta.values + tb.values)
        obs = ta.observed | tb.observed
        ta.values, tb.values = avg, avg.copy()
        ta.observed, tb.observed = obs, obs.copy()
        ta.touch()
        tb.touch()
        tb.content, tb.memo = ta.content, ta.memo  # the same contents: counted once for both
        done += 1
    return done


def random_matching(positions: np.ndarray, broadcast_range_m: float, *,
                    rng: np.random.Generator | int | None = None) -> list[tuple[int, int]]:
    """A random maximal matching of the disc graph (robots within ``broadcast_range_m`` of each other):
    the edges in random order, each taken if neither end is taken yet."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(rng)
    pairs = np.array(sorted(cKDTree(np.asarray(positions, float)).query_pairs(broadcast_range_m)),
                     dtype=np.int64).reshape(-1, 2)
    taken = np.zeros(len(positions), bool)
    out = []
    for i, j in pairs[rng.permutation(len(pairs))]:
        if not taken[i] and not taken[j]:
            taken[i] = taken[j] = True
            out.append((int(i), int(j)))
    return out
