"""How much of what the robots observed another robot observed too (issue 39's overlap).

Each robot's own observations are the cells its own scans touched (not those its map gained in
exchanges). The overlap is 1 - |union of the robots' own cells| / sum of |each robot's own cells|:
the share of the robot-cell observations that repeat a cell another robot had or would observe; 0
when the robots observe disjoint areas, 1 - 1/n when n robots observe the same ones.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def _own_cells(own, wins, iy0, ix0, boxes, new_y, new_x, counts):
    """Mark every robot's touched window cells as its own, the robots in parallel, listing the cells
    new to robot i in ``new_y[i]``, ``new_x[i]`` (``counts[i]`` of them)."""
    for i in prange(wins.shape[0]):
        k = 0
        for y in range(boxes[i, 0], boxes[i, 1]):
            for x in range(boxes[i, 2], boxes[i, 3]):
                if wins[i, y - iy0[i], x - ix0[i]] >= 0 and not own[i, y, x]:
                    own[i, y, x] = True
                    new_y[i, k], new_x[i, k] = y, x
                    k += 1
        counts[i] = k


@njit(cache=True)
def _count_new(anyone, free, new_y, new_x, counts):
    """(cells new to their robot, cells new to every robot, those of them in ``free``), marking the
    latter in ``anyone``. A loop over the few new cells: the robots' cells are marked in parallel by
    :func:`_own_cells`."""
    total, union, union_free = 0, 0, 0
    for i in range(counts.shape[0]):
        total += counts[i]
        for k in range(counts[i]):
            y, x = new_y[i, k], new_x[i, k]
            if not anyone[y, x]:
                anyone[y, x] = True
                union += 1
                if free[y, x]:
                    union_free += 1
    return total, union, union_free


class Overlap:
    """The robots' own observed cells, kept incrementally from their scans' windows. Their union is
    the union of the robots' maps' observed cells too (an exchange only passes observations on), so
    it also gives the swarm's coverage: ``union_free`` counts the union's cells in ``free`` (ny, nx)
    bool, default every cell."""

    def __init__(self, robots: int, shape: tuple[int, int], *, free: np.ndarray | None = None):
        self.own = np.zeros((robots, *shape), np.bool_)
        self.anyone = np.zeros(shape, np.bool_)
        self.free = np.ones(shape, np.bool_) if free is None else np.ascontiguousarray(free, np.bool_)
        self.total = 0  # sum over robots of their own cells
        self.union = 0  # cells some robot observed itself
        self.union_free = 0  # of those, the cells in free
        self._new = (np.zeros((robots, 0), np.int64),) * 2

    def add(self, wins: np.ndarray, iy0: np.ndarray, ix0: np.ndarray, boxes: np.ndarray) -> None:
        """Every robot's scan window (robots, h, w) as :func:`~swarmmap.explore.occupancy.update_scans`
        gives them: cell (0, 0) at the grid's (iy0[i], ix0[i]), touched cells within boxes[i] =
        (y_lo, y_hi, x_lo, x_hi)."""
        boxes = np.asarray(boxes, np.int64)
        if self._new[0].shape[1] < wins.shape[1] * wins.shape[2]:  # room for a whole window each, kept
            self._new = tuple(np.empty((len(self.own), wins.shape[1] * wins.shape[2]), np.int64) for _ in range(2))
        counts = np.zeros(len(wins), np.int64)
        _own_cells(self.own, wins, np.asarray(iy0, np.int64), np.asarray(ix0, np.int64), boxes, *self._new, counts)
        total, union, union_free = _count_new(self.anyone, self.free, *self._new, counts)
        self.total += total
        self.union += union
        self.union_free += union_free

    def share(self) -> float:
        """The overlap so far (0 before any observation)."""
        return 1.0 - self.union / self.total if self.total else 0.0
