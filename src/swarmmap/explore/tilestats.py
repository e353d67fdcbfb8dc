"""The exploration's per-tile counts (thesis section 7.5.2): of a map's observed cells, those truly
free (its coverage), their entropy (eq. 7.1) and those misclassified at a threshold, counted per
block of a tile in a numba kernel; :class:`SwarmStats` counts many maps' changed blocks at once for
the record step of :func:`swarmmap.explore.run.explore`."""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .tiles import BLOCK

LOG2E = 1.0 / math.log(2.0)


@njit(cache=True)
def _stats(values, observed, free, thesis, threshold, y0, y1, x0, x1):
    """(observed true-free cells, entropy bits of the observed cells, observed cells, misclassified
    ones) of the cells [y0, y1) x [x0, x1) of a tile; ``free`` is the truth over the tile's part
    inside the map (cells beyond it are never observed)."""
    covered, bits, seen, wrong = 0.0, 0.0, 0.0, 0.0
    for a in range(y0, min(y1, free.shape[0])):
        for b in range(x0, min(x1, free.shape[1])):
            if not observed[a, b]:
                continue
            p = math.exp(-values[a, b]) if thesis else 1.0 / (1.0 + math.exp(-values[a, b]))
            seen += 1.0
            if free[a, b]:
                covered += 1.0
            if (p >= threshold) == free[a, b]:
                wrong += 1.0
            if thesis and 1e-12 <= p <= 1.0 - 1e-12:  # log P = -L: one logarithm fewer (the most of the time)
                bits -= (p * -values[a, b] + (1.0 - p) * math.log1p(-p)) * LOG2E
            else:
                p = min(max(p, 1e-12), 1.0 - 1e-12)
                bits -= p * math.log2(p) + (1.0 - p) * math.log2(1.0 - p)
    return covered, bits, seen, wrong


@njit(cache=True)
def _count_blocks(values, observed, free, thesis, threshold, dirty, blocks, out):
    """Count the ``dirty`` blocks of a tile (:data:`~swarmmap.explore.tiles.BLOCK` cells a side) into
    ``blocks`` (nb, nb, 4) by :func:`_stats`, clear ``dirty``, and add every block's counts from 0
    in row order into ``out`` (4,): the tile's counts, summed the same way whichever blocks changed."""
    out[:] = 0.0
    for by in range(blocks.shape[0]):
        for bx in range(blocks.shape[1]):
            if dirty[by, bx]:
                blocks[by, bx, 0], blocks[by, bx, 1], blocks[by, bx, 2], blocks[by, bx, 3] = _stats(
                    values, observed, free, thesis, threshold, by * BLOCK, (by + 1) * BLOCK, bx * BLOCK,
                    (bx + 1) * BLOCK)
                dirty[by, bx] = False
            for c in range(4):
                out[c] += blocks[by, bx, c]


def tile_stats(values, observed, free, thesis: bool, threshold: float) -> np.ndarray:
    """A tile's counts (covered, bits, observed, misclassified), counted afresh block by block as
    :class:`SwarmStats` keeps them."""
    nb = -(-values.shape[0] // BLOCK)
    out = np.zeros(4)
    _count_blocks(values, observed, free, thesis, threshold, np.ones((nb, nb), bool), np.zeros((nb, nb, 4)), out)
    return out


def map_metrics(m, free: np.ndarray, *, threshold: float) -> tuple[int, float, int, int]:
    """From the tiles of the map ``m`` alone: (the observed cells that are True in ``free`` (ny, nx),
    the map's entropy in bits (eq. 7.1 with its minus sign, unobserved cells at p = 0.5, 1 bit each),
    the observed cells, and those of them misclassified: P >= ``threshold`` where ``free`` is True or
    P < ``threshold`` where it is False), summed over the tiles in the order they were made.
    :class:`SwarmStats` gives the same figures counting only the changed tiles."""
    n = m.config.tile_cells
    ny, nx = m.grid.shape
    thesis = m.config.model == "thesis"
    covered = bits = observed = wrong = 0.0
    for (ty, tx), t in m.tiles.items():
        part = free[ty * n:(ty + 1) * n, tx * n:(tx + 1) * n]
        hit = tile_stats(t.values, t.observed, part, thesis, float(threshold))
        covered, bits, observed, wrong = covered + hit[0], bits + hit[1], observed + hit[2], wrong + hit[3]
    return int(covered), float(bits + ny * nx - observed), int(observed), int(wrong)


@njit(cache=True, parallel=True)
def _tiles_stats(values, observed, dirty, blocks, slots, ty, tx, free_tiles, thesis, threshold, out):
    """:func:`_count_blocks` of a pool's tiles ``slots[i]`` (``values``, ``observed`` (slots, T, T),
    their dirty blocks and block counts) into ``out[i]``, in parallel; slot s is tile (``ty[s]``,
    ``tx[s]``) of the grid, whose truth is ``free_tiles[ty[s], tx[s]]`` (the truth cut into tiles,
    False off the map)."""
    for i in prange(slots.shape[0]):
        s = slots[i]
        _count_blocks(values[s], observed[s], free_tiles[ty[s], tx[s]], thesis, threshold, dirty[s], blocks[s], out[i])


@njit(cache=True)
def _sum_rows(rows, order, offsets, out):
    """out[i] = the rows ``order[offsets[i]:offsets[i + 1]]`` of ``rows`` summed one after another
    from 0, in that order (the order :meth:`OccupancyMap.metrics` adds its tiles' counts in)."""
    for i in range(offsets.shape[0] - 1):
        for c in range(rows.shape[1]):
            total = 0.0
            for k in range(offsets[i], offsets[i + 1]):
                total += rows[order[k], c]
            out[i, c] = total


class SwarmStats:
    """The metrics of maps of one pool (:meth:`OccupancyMap.swarm`) over one truth, as
    :meth:`OccupancyMap.metrics` gives them, each call counting only the tiles changed since the last
    one: those are counted together in one parallel kernel (once for tiles that share their
    contents, as the two tiles of an exchange do), and each map's totals are summed over its tiles
    in the order :meth:`OccupancyMap.metrics` sums them, so the figures are the same to the last
    bit. For the record step of :func:`swarmmap.explore.run.explore`, where 50 maps of an hour's
    exploration hold a few hundred tiles each and a few of them change between records."""

    def __init__(self, maps, free: np.ndarray, *, threshold: float):
        self.maps, self.threshold = tuple(maps), float(threshold)
        self.pool = self.maps[0].pool
        if any(m.pool is not self.pool for m in self.maps):
            raise ValueError("SwarmStats counts the maps of one pool (OccupancyMap.swarm)")
        cfg = self.maps[0].config
        n, (ny, nx) = cfg.tile_cells, self.maps[0].grid.shape
        self.thesis, self.cells = cfg.model == "thesis", ny * nx
        padded = np.zeros((-(-ny // n) * n, -(-nx // n) * n), bool)
        padded[:ny, :nx] = free
        self.free_tiles = np.ascontiguousarray(padded.reshape(padded.shape[0] // n, n, -1, n).transpose(0, 2, 1, 3))
        self.indices = np.array([m.index for m in self.maps], np.int64)
        self.counts = np.zeros((0, 4))  # per slot: its counts, as last counted
        nb = -(-n // BLOCK)
        self.blocks = np.zeros((0, nb, nb, 4))  # per slot: its blocks' counts, valid where not dirty
        self.order, self.offsets, self.made = np.zeros(0, np.int64), np.zeros(len(self.maps) + 1, np.int64), 0

    def __call__(self) -> np.ndarray:
        """Each map's (covered, bits, observed, misclassified) (maps, 4), as :meth:`OccupancyMap.metrics`
        gives them; clears the changed flags of the maps' tiles."""
        pool = self.pool
        flagged = np.flatnonzero(pool.changed[:pool.size])
        mine = flagged[np.isin(pool.owner[flagged], self.indices)]
        pool.changed[mine] = False
        if len(self.counts) < pool.size:
            more = len(pool.content) - len(self.counts)
            self.counts = np.concatenate([self.counts, np.zeros((more, 4))])
            self.blocks = np.concatenate([self.blocks, np.zeros((more, *self.blocks.shape[1:]))])
        if len(mine):
            _, first, inverse = np.unique(pool.content[mine], return_index=True, return_inverse=True)
            out = np.empty((len(first), 4))
            _tiles_stats(pool.values, pool.observed, pool.dirty, self.blocks, mine[first], pool.ty, pool.tx,
                         self.free_tiles, self.thesis, self.threshold, out)
            self.counts[mine] = out[inverse]
            self.blocks[mine] = self.blocks[mine[first][inverse]]  # tiles of one content: the same blocks
            pool.dirty[mine] = False
        if pool.size != self.made:  # new tiles: each map's slots in the order they were made (increasing)
            where = np.full(len(pool.table), len(self.maps), np.int64)
            where[self.indices] = np.arange(len(self.maps))
            rank = where[pool.owner[:pool.size]]  # each slot's map among self.maps, len(maps) if not one of them
            self.order = np.argsort(rank, kind="stable")
            self.offsets = np.concatenate([[0], np.cumsum(np.bincount(rank, minlength=len(self.maps) + 1))])[:-1]
            self.made = pool.size
        totals = np.empty((len(self.maps), 4))
        _sum_rows(self.counts, self.order, self.offsets, totals)
        totals[:, 1] = totals[:, 1] + self.cells - totals[:, 2]  # as metrics has it, to the bit
        return totals
