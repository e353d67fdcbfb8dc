"""How much of what the robots observed another robot observed too (issue 39's overlap).

Each robot's own observations are the cells its own scans touched (not those its map gained in
exchanges). The overlap is 1 - |union of the robots' own cells| / sum of |each robot's own cells|:
the share of the robot-cell observations that repeat a cell another robot had or would observe; 0
when the robots observe disjoint areas, 1 - 1/n when n robots observe the same ones.
"""
from __future__ import annotations

import numpy as np


class Overlap:
    """The robots' own observed cells, kept incrementally from each scan's window."""

    def __init__(self, robots: int, shape: tuple[int, int]):
        self.own = np.zeros((robots, *shape), bool)
        self.robots_per_cell = np.zeros(shape, np.int32)
        self.total = 0  # sum over robots of their own cells
        self.union = 0  # cells some robot observed itself

    def add(self, robot: int, win: np.ndarray, iy0: int, ix0: int, box) -> None:
        """Robot ``robot``'s scan window (:func:`~swarmmap.explore.occupancy.scan_window`; cell (0, 0)
        at the grid's (iy0, ix0), touched cells within ``box`` = (y_lo, y_hi, x_lo, x_hi))."""
        y_lo, y_hi, x_lo, x_hi = (int(v) for v in box)
        if y_hi <= y_lo or x_hi <= x_lo:
            return
        seen = win[y_lo - iy0:y_hi - iy0, x_lo - ix0:x_hi - ix0] >= 0
        own = self.own[robot, y_lo:y_hi, x_lo:x_hi]
        new = seen & ~own
        own |= new
        count = self.robots_per_cell[y_lo:y_hi, x_lo:x_hi]
        count[new] += 1
        self.total += int(new.sum())
        self.union += int((count[new] == 1).sum())

    def share(self) -> float:
        """The overlap so far (0 before any observation)."""
        return 1.0 - self.union / self.total if self.total else 0.0
