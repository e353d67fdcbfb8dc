"""The frontier baseline (Yamauchi 1997, "A frontier-based approach to autonomous exploration"; the
multi-robot baseline explore_lite implements): each robot drives to the nearest reachable frontier
of its own map, a known-free cell next to an unobserved one.

:func:`nearest_frontier` is a breadth-first search over the robot's known-free cells (8-connected,
no corner cutting between two blocked cells) that stops at the first frontier it reaches, so it
costs only the area nearer than that frontier; scipy.sparse.csgraph would need the whole grid's
graph built for every query, which is why the search is written here (a numba kernel).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _bfs(free, frontier, sy, sx):
    ny, nx = free.shape
    parent = np.full(ny * nx, -1, np.int64)
    queue = np.empty(ny * nx, np.int64)
    start = sy * nx + sx
    parent[start] = start
    queue[0] = start
    head, tail = 0, 1
    while head < tail:
        c = queue[head]
        head += 1
        cy, cx = c // nx, c % nx
        if c != start and frontier[cy, cx]:
            n = 1
            k = c
            while k != start:
                k = parent[k]
                n += 1
            path = np.empty(n, np.int64)
            k = c
            for i in range(n - 1, -1, -1):
                path[i] = k
                k = parent[k]
            return path
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == 0 and dx == 0:
                    continue
                y, x = cy + dy, cx + dx
                if y < 0 or y >= ny or x < 0 or x >= nx or not free[y, x] or parent[y * nx + x] >= 0:
                    continue
                if dy != 0 and dx != 0 and not (free[cy, x] and free[y, cx]):
                    continue  # no corner cutting
                parent[y * nx + x] = c
                queue[tail] = y * nx + x
                tail += 1
    return np.empty(0, np.int64)


def frontier_cells(p: np.ndarray, observed: np.ndarray, *, free_below: float) -> np.ndarray:
    """Frontier cells (ny, nx) bool: observed cells with P < ``free_below`` that have an unobserved
    4-neighbour (cells off the map are walls, not unknown)."""
    free = observed & (p < free_below)
    unknown = np.pad(~observed, 1, constant_values=False)
    near = unknown[:-2, 1:-1] | unknown[2:, 1:-1] | unknown[1:-1, :-2] | unknown[1:-1, 2:]
    return free & near


def nearest_frontier(p: np.ndarray, observed: np.ndarray, start: tuple[int, int], *, free_below: float,
                     exclude: np.ndarray | None = None, blocked: np.ndarray | None = None,
                     inflate: int = 1) -> np.ndarray:
    """The cells (k, 2) [iy, ix] of a shortest 8-connected path over known-free cells from ``start``
    to the nearest frontier not in ``exclude`` (ny, nx) bool, avoiding the ``blocked`` cells (where
    the robot bumped into something); empty where none is reachable. Cells within ``inflate`` cells
    of a known-occupied one are not driven through (a cell that holds an obstacle's edge can read
    free); the start cell counts as free (the robot stands there)."""
    from scipy import ndimage

    free = observed & (p < free_below)
    if blocked is not None:
        free &= ~blocked
    if inflate > 0:
        free &= ~ndimage.binary_dilation(observed & ~free, iterations=inflate,
                                         structure=ndimage.generate_binary_structure(2, 2))
    free[start] = True
    frontier = frontier_cells(p, observed, free_below=free_below)
    if exclude is not None:
        frontier &= ~exclude
    path = _bfs(free, frontier, int(start[0]), int(start[1]))
    nx = p.shape[1]
    return np.column_stack([path // nx, path % nx])
