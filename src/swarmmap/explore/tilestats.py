"""The exploration's per-tile counts (thesis section 7.5.2): of a map's observed cells, those truly
free (its coverage), their entropy (eq. 7.1) and those misclassified at a threshold, counted per
tile in a numba kernel; :class:`SwarmStats` counts many maps' changed tiles at once for the record
step of :func:`swarmmap.explore.run.explore`."""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _stats(values, observed, free, thesis, threshold):
    """(observed true-free cells, entropy bits of the observed cells, observed cells, misclassified
    ones) of one tile; ``free`` is the truth over the tile's part inside the map."""
    covered, bits, seen, wrong = 0.0, 0.0, 0.0, 0.0
    for a in range(free.shape[0]):
        for b in range(free.shape[1]):
            if not observed[a, b]:
                continue
            p = math.exp(-values[a, b]) if thesis else 1.0 / (1.0 + math.exp(-values[a, b]))
            seen += 1.0
            if free[a, b]:
                covered += 1.0
            if (p >= threshold) == free[a, b]:
                wrong += 1.0
            p = min(max(p, 1e-12), 1.0 - 1e-12)
            bits -= p * math.log2(p) + (1.0 - p) * math.log2(1.0 - p)
    return covered, bits, seen, wrong


@njit(cache=True)
def tile_stats(values, observed, free, thesis, threshold):
    """:func:`_stats` as an array."""
    return np.array(_stats(values, observed, free, thesis, threshold))


@njit(cache=True, parallel=True)
def _tiles_stats(values, observed, free_tiles, ty, tx, thesis, threshold, out):
    """:func:`_stats` of tiles i = 0.. (``values[i]``, ``observed[i]`` (T, T)) into ``out[i]``, in
    parallel; tile i's truth is ``free_tiles[ty[i], tx[i]]`` (the truth cut into tiles, False off
    the map, where no tile is ever observed)."""
    for i in prange(values.shape[0]):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = _stats(values[i], observed[i], free_tiles[ty[i], tx[i]],
                                                             thesis, threshold)


class SwarmStats:
    """The metrics of many maps over one truth, as :meth:`OccupancyMap.metrics` gives them, each call
    counting only the tiles changed since the last one: those are counted together in one parallel
    kernel (once for the two tiles of an exchange, which share their contents), and each map's
    totals are summed over its tiles in the order :meth:`OccupancyMap.metrics` sums them, so the
    figures are the same to the last bit. For the record step of
    :func:`swarmmap.explore.run.explore`, where 50 maps of an hour's exploration hold a few hundred
    tiles each and a few of them change between records."""

    def __init__(self, maps, free: np.ndarray, *, threshold: float):
        self.maps, self.threshold = tuple(maps), float(threshold)
        cfg = self.maps[0].config
        n, (ny, nx) = cfg.tile_cells, self.maps[0].grid.shape
        self.thesis, self.cells = cfg.model == "thesis", ny * nx
        padded = np.zeros((-(-ny // n) * n, -(-nx // n) * n), bool)
        padded[:ny, :nx] = free
        self.free_tiles = np.ascontiguousarray(padded.reshape(padded.shape[0] // n, n, -1, n).transpose(0, 2, 1, 3))
        self.rows = [np.zeros((0, 4)) for _ in self.maps]
        self.key = object()  # the tiles' memo entry of this truth and threshold

    def __call__(self) -> tuple[np.ndarray, list[list[tuple]]]:
        """(each map's (covered, bits, observed, misclassified) (maps, 4), as :meth:`OccupancyMap.metrics`
        gives them, and each map's keys of the tiles changed since the last call)."""
        changed = []
        todo: dict = {}  # id of a memo -> a tile with it: a content counted once
        for m in self.maps:
            keys = sorted(m.changed)
            m.changed.clear()
            changed.append(keys)
            for key in keys:
                t = m.tiles[key]
                if self.key not in t.memo:
                    todo.setdefault(id(t.memo), t)
        if todo:
            tiles = list(todo.values())
            out = np.empty((len(tiles), 4))
            _tiles_stats(np.stack([t.values for t in tiles]), np.stack([t.observed for t in tiles]), self.free_tiles,
                         np.array([t.key[0] for t in tiles]), np.array([t.key[1] for t in tiles]), self.thesis,
                         self.threshold, out)
            for t, row in zip(tiles, out):
                t.memo[self.key] = row
        totals = np.empty((len(self.maps), 4))
        for i, (m, keys) in enumerate(zip(self.maps, changed)):
            rows = self.rows[i]
            if len(m.tiles) > len(rows):
                rows = self.rows[i] = np.concatenate([rows, np.zeros((max(len(m.tiles), 2 * len(rows)) - len(rows), 4))])
            for key in keys:
                t = m.tiles[key]
                rows[t.row] = t.memo[self.key]
            # a running sum from 0 in the tiles' order: the order OccupancyMap.metrics adds them in
            totals[i] = np.cumsum(rows[:len(m.tiles)], axis=0)[-1] if m.tiles else 0.0
        totals[:, 1] = totals[:, 1] + self.cells - totals[:, 2]  # as metrics has it, to the bit
        return totals, changed
