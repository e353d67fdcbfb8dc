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
from numba import njit

from .occupancy import OccupancyMap
from .tiles import BLOCK


def exchange(a: OccupancyMap, b: OccupancyMap) -> int:
    """One consensus exchange between two maps (eq. 7.13, weights 1/2): both become the average of
    the two, tile by tile (a tile one map lacks counts as untouched: L = 0, unobserved). Tiles known to
    agree (the same content id) are skipped; the others are averaged in one kernel. Returns the
    number of tiles averaged."""
    ty, tx = np.nonzero((a.slots >= 0) | (b.slots >= 0))
    for m in (a, b):  # the tiles one map lacks, made untouched
        lacks = m.slots[ty, tx] < 0
        for key in zip(ty[lacks].tolist(), tx[lacks].tolist()):
            m.tile(*key)
    sa, sb = a.slots[ty, tx], b.slots[ty, tx]
    differ = a.pool.content[sa] != b.pool.content[sb]
    sa, sb = sa[differ], sb[differ]
    _average(a.pool.values, a.pool.observed, a.pool.dirty, sa, b.pool.values, b.pool.observed, b.pool.dirty, sb)
    a.pool.touch(sa, blocks=False)
    b.pool.touch(sb, blocks=False)
    b.pool.content[sb] = a.pool.content[sa]  # the same contents: counted once for both
    return len(sa)


@njit(cache=True)
def _average(va, oa, da, sa, vb, ob, db, sb):
    """Tiles ``sa[k]`` of (``va``, ``oa``) and ``sb[k]`` of (``vb``, ``ob``) both become their
    average, and the union of their observed masks. A block of cells (``da``, ``db``: the tiles'
    blocks, :data:`~swarmmap.explore.tiles.BLOCK` cells a side) is dirty in both after it where it
    was in either or where their cells differed; elsewhere both tiles hold the cells they held."""
    n, nb = va.shape[1], da.shape[2]
    for k in range(sa.shape[0]):
        i, j = sa[k], sb[k]
        for y in range(n):
            for bx in range(nb):
                differ = False
                for x in range(bx * BLOCK, min(n, (bx + 1) * BLOCK)):
                    a, b, p, q = va[i, y, x], vb[j, y, x], oa[i, y, x], ob[j, y, x]
                    differ |= (a != b) | (p != q)
                    va[i, y, x] = vb[j, y, x] = 0.5 * (a + b)
                    oa[i, y, x] = ob[j, y, x] = p | q
                if differ:
                    da[i, y // BLOCK, bx] = db[j, y // BLOCK, bx] = True
        for by in range(nb):
            for bx in range(nb):
                da[i, by, bx] = db[j, by, bx] = da[i, by, bx] | db[j, by, bx]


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
