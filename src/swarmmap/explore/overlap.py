"""How much of what the robots observed another robot observed too (issue 39's overlap).

Each robot's own observations are the cells its own scans touched (not those its map gained in
exchanges). The overlap is 1 - |union of the robots' own cells| / sum of |each robot's own cells|:
the share of the robot-cell observations that repeat a cell another robot had or would observe; 0
when the robots observe disjoint areas, 1 - 1/n when n robots observe the same ones.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _add_windows(own, robots_per_cell, wins, iy0, ix0, boxes):
    """Mark every robot's touched window cells as its own: (cells new to their robot, cells new to
    every robot). A loop over the windows' cells, so a numba kernel (one scan step of 50 robots
    would otherwise cost 50 numpy calls of several arrays each)."""
    total, union = 0, 0
    for i in range(wins.shape[0]):
        for y in range(boxes[i, 0], boxes[i, 1]):
            for x in range(boxes[i, 2], boxes[i, 3]):
                if wins[i, y - iy0[i], x - ix0[i]] >= 0 and not own[i, y, x]:
                    own[i, y, x] = True
                    robots_per_cell[y, x] += 1
                    total += 1
                    if robots_per_cell[y, x] == 1:
                        union += 1
    return total, union


class Overlap:
    """The robots' own observed cells, kept incrementally from their scans' windows."""

    def __init__(self, robots: int, shape: tuple[int, int]):
        self.own = np.zeros((robots, *shape), np.bool_)
        self.robots_per_cell = np.zeros(shape, np.int32)
        self.total = 0  # sum over robots of their own cells
        self.union = 0  # cells some robot observed itself

    def add(self, wins: np.ndarray, iy0: np.ndarray, ix0: np.ndarray, boxes: np.ndarray) -> None:
        """Every robot's scan window (robots, h, w) as :func:`~swarmmap.explore.occupancy.update_scans`
        gives them: cell (0, 0) at the grid's (iy0[i], ix0[i]), touched cells within boxes[i] =
        (y_lo, y_hi, x_lo, x_hi)."""
        total, union = _add_windows(self.own, self.robots_per_cell, wins, np.asarray(iy0, np.int64),
                                    np.asarray(ix0, np.int64), np.asarray(boxes, np.int64))
        self.total += total
        self.union += union

    def share(self) -> float:
        """The overlap so far (0 before any observation)."""
        return 1.0 - self.union / self.total if self.total else 0.0
