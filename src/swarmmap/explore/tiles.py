"""Where chapter 7's occupancy maps keep their tiles: one :class:`TilePool` of arrays for every map
of a swarm.

A map (:class:`~swarmmap.explore.occupancy.OccupancyMap`) is stored in square tiles allocated on
first touch. Its tiles are slots of a pool, which holds, for every slot, the stored quantity and
the observed mask (slots x T x T), a content id (fresh on every change, shared by the two tiles an
exchange averages: :mod:`swarmmap.explore.consensus`), a changed flag (set on every change,
cleared by :class:`~swarmmap.explore.tilestats.SwarmStats`) and which of its blocks of
:data:`BLOCK` x :data:`BLOCK` cells changed since they were last counted. The maps of one exploration share one
pool (:meth:`OccupancyMap.swarm <swarmmap.explore.occupancy.OccupancyMap.swarm>`), so that one
numba kernel reaches every robot's tiles at once (a scan step's windows, the record step's counts,
an exchange's averages) instead of one Python call per tile: an hour's run of 50 robots made 2.2
million such calls.

Unused capacity costs no memory: the arrays are made by ``np.zeros``, whose pages the system
maps only when first written, and a tile's slot is written only once the tile exists.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_NEXT_ID = [1]  # content ids are unique across pools: an exchange compares two maps' ids; 0 is "untouched"

_GROWN = ("values", "observed", "content", "changed", "dirty", "owner", "ty", "tx")

BLOCK = 8
"""Cells per side of the blocks a tile's counts are kept in: :class:`~swarmmap.explore.tilestats.SwarmStats`
recounts only the blocks whose cells changed."""


def fresh_ids(k: int) -> np.ndarray:
    """``k`` content ids never given before (int64)."""
    start = _NEXT_ID[0]
    _NEXT_ID[0] += k
    return np.arange(start, start + k, dtype=np.int64)


class TilePool:
    """The tiles of one or more maps of one grid: ``tile_cells`` cells a side, ``tiles`` = (rows,
    columns) of tiles of the grid; room for ``capacity`` tiles before the arrays grow (doubling).
    ``table[i]`` holds map i's slot of each tile, -1 where it has none."""

    def __init__(self, tile_cells: int, tiles: tuple[int, int], capacity: int = 16):
        n, cap = int(tile_cells), max(int(capacity), 1)
        self.tiles = tuple(tiles)
        self.values = np.zeros((cap, n, n))
        self.observed = np.zeros((cap, n, n), bool)
        self.content = np.zeros(cap, np.int64)  # 0: untouched, all zero
        self.changed = np.zeros(cap, bool)  # changed since a SwarmStats last read it
        nb = -(-n // BLOCK)
        self.dirty = np.zeros((cap, nb, nb), bool)  # the blocks of each tile changed since a SwarmStats counted them
        self.owner, self.ty, self.tx = (np.zeros(cap, np.int64) for _ in range(3))  # map number, tile row, column
        self.table = np.zeros((0, *self.tiles), np.int64)
        self.size = 0

    def register(self) -> int:
        """A new map's number in the pool (its row of ``table``)."""
        self.table = np.concatenate([self.table, np.full((1, *self.tiles), -1, np.int64)])
        return len(self.table) - 1

    def add(self, owner: int, ty: int, tx: int) -> int:
        """A new, untouched slot for map ``owner``'s tile (ty, tx)."""
        if self.size == len(self.content):
            cap = 2 * self.size
            for name in _GROWN:
                old = getattr(self, name)
                new = np.zeros((cap, *old.shape[1:]), old.dtype)
                new[:self.size] = old[:self.size]
                setattr(self, name, new)
        s = self.size
        self.size += 1
        self.owner[s], self.ty[s], self.tx[s] = owner, ty, tx
        self.table[owner, ty, tx] = s
        return s

    def touch(self, slots, *, blocks: bool = True) -> None:
        """Mark ``slots`` changed: fresh content ids, changed flags set, and with ``blocks`` every block
        dirty (without, the caller has marked the blocks it changed)."""
        slots = np.asarray(slots, np.int64)
        self.content[slots] = fresh_ids(len(slots))
        self.changed[slots] = True
        if blocks:
            self.dirty[slots] = True


class Tile:
    """One tile of a map: a handle on its slot of the pool. ``values`` and ``observed`` (T, T) are
    the pool's arrays at the slot (views: valid until the pool grows, so fetched anew each time);
    ``content`` names the contents (tiles with the same content hold the same values); ``key`` is
    (ty, tx) in its map. A map's tiles hold increasing slots in the order they were made."""

    __slots__ = ("pool", "slot", "key")

    def __init__(self, pool: TilePool, slot: int, key: tuple):
        self.pool, self.slot, self.key = pool, slot, key

    @property
    def values(self) -> np.ndarray:
        return self.pool.values[self.slot]

    @property
    def observed(self) -> np.ndarray:
        return self.pool.observed[self.slot]

    @property
    def content(self) -> int:
        return int(self.pool.content[self.slot])

    def touch(self) -> None:
        """Mark the tile changed (after every change to its arrays)."""
        self.pool.touch([self.slot])


@njit(cache=True)
def read_window(values, observed, table, iy0, ix0, ny, nx, thesis, p, seen):
    """P (``p``) and the observed mask (``seen``, False at first) over the cells [iy0, iy0 + h) x
    [ix0, ix0 + w) of a grid of ``ny`` x ``nx`` cells, (h, w) = ``p.shape``, from a map's tiles in a
    pool (``table``: its slot of each tile, -1 where it has none): exp(-L) (``thesis``) or the
    logistic of the log-odds where observed, 0.5 where not, 1 off the grid (for
    :meth:`~swarmmap.explore.occupancy.OccupancyMap.window`)."""
    n = values.shape[1]
    for a in range(p.shape[0]):
        y = iy0 + a
        for b in range(p.shape[1]):
            x = ix0 + b
            if y < 0 or y >= ny or x < 0 or x >= nx:
                p[a, b] = 1.0
                continue
            s = table[y // n, x // n]
            if s < 0 or not observed[s, y % n, x % n]:
                p[a, b] = 0.5
                continue
            v = values[s, y % n, x % n]
            p[a, b] = math.exp(-v) if thesis else 1.0 / (1.0 + math.exp(-v))
            seen[a, b] = True
