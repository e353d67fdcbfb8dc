"""Topological roadmap: the approximate generalized Voronoi diagram (thesis Algorithm 3, section 5.4.3).

Algorithm 3 propagates labelled waves from every obstacle boundary and every domain wall over
the free cells, and keeps the cells where fronts of different labels meet. The Euclidean
distance transform with nearest-source indices (scipy.ndimage.distance_transform_edt) gives
that wavefront exactly, without a hand-written heap. The AGVD cells become a networkx graph:
junctions and ends are nodes (x, y, clearance in m), chains between them edges (length_m,
min_clearance_m, and the polyline ``path``); spurs shorter than ``prune_m`` ending in a leaf are
removed. :mod:`swarmmap.plan` plans routes with a clearance on the AGVD cells.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy import ndimage

from .grid import GridGeometry


@dataclass(frozen=True, eq=False)
class AGVD:
    """``cells`` (ny, nx) bool, the AGVD cells; ``labels`` the nearest-source label of each free cell;
    ``clearance_m`` the distance of each free cell to the nearest obstacle or wall."""

    grid: GridGeometry
    cells: np.ndarray
    labels: np.ndarray
    clearance_m: np.ndarray


def agvd(free: np.ndarray, obstacle_labels: np.ndarray, grid: GridGeometry) -> AGVD:
    """The AGVD of the free cells, sources = each labelled obstacle and each of the four walls.

    Parameters
    ----------
    free : (ny, nx) bool, True where free.
    obstacle_labels : (ny, nx) int, 0 for free cells, k > 0 for obstacle k (:mod:`swarmmap.segment`).
    """
    free = np.asarray(free, bool)
    ny, nx = free.shape
    k = int(obstacle_labels.max()) if obstacle_labels.size else 0
    # a ring of wall cells around the grid, labelled per wall (left, right, bottom, top)
    lab = np.zeros((ny + 2, nx + 2), dtype=np.int64)
    lab[1:-1, 1:-1] = np.where(free, 0, obstacle_labels)
    lab[1:-1, 1:-1][(~free) & (obstacle_labels == 0)] = k + 5  # obstacle cells with no label
    lab[:, 0], lab[:, -1] = k + 1, k + 2  # left, right walls
    lab[0, :], lab[-1, :] = k + 3, k + 4  # bottom, top walls (they take the ring's corners)
    dy, dx = grid.cell_m[1], grid.cell_m[0]
    dist, (iy, ix) = ndimage.distance_transform_edt(lab == 0, sampling=(dy, dx), return_indices=True)
    nearest = lab[iy, ix][1:-1, 1:-1]
    clearance = dist[1:-1, 1:-1] - 0.5 * min(dx, dy)  # from the cell centre to the source cell's edge
    cells = np.zeros_like(free)
    for axis in (0, 1):
        a = np.take(nearest, range(0, nearest.shape[axis] - 1), axis=axis)
        b = np.take(nearest, range(1, nearest.shape[axis]), axis=axis)
        fa = np.take(free, range(0, free.shape[axis] - 1), axis=axis)
        fb = np.take(free, range(1, free.shape[axis]), axis=axis)
        meet = (a != b) & fa & fb
        # of the two cells where fronts meet, keep the one farther from its source (one-cell-thin)
        ca = np.take(clearance, range(0, clearance.shape[axis] - 1), axis=axis)
        cb = np.take(clearance, range(1, clearance.shape[axis]), axis=axis)
        pick_a = meet & (ca >= cb)
        pick_b = meet & (ca < cb)
        if axis == 0:
            cells[:-1, :] |= pick_a
            cells[1:, :] |= pick_b
        else:
            cells[:, :-1] |= pick_a
            cells[:, 1:] |= pick_b
    return AGVD(grid=grid, cells=cells & free, labels=np.where(free, nearest, 0),
                clearance_m=np.where(free, clearance, 0.0))


def roadmap_graph(a: AGVD, *, prune_m: float = 0.1) -> nx.Graph:
    """Contract the 8-connected AGVD cells into a graph of junctions/ends joined by chains."""
    g = a.grid
    cy, cx = np.nonzero(a.cells)
    cell_graph = nx.Graph()
    index = {(int(y), int(x)) for y, x in zip(cy, cx)}
    for y, x in index:
        cell_graph.add_node((y, x))
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            if (y + dy, x + dx) in index:
                cell_graph.add_edge((y, x), (y + dy, x + dx))
    # drop diagonal edges that shortcut an L of two axis-aligned ones (keeps junctions clean)
    for (y, x) in list(cell_graph.nodes):
        for dy, dx in ((1, 1), (1, -1)):
            v = (y + dy, x + dx)
            if cell_graph.has_edge((y, x), v) and ((y + dy, x) in index or (y, x + dx) in index):
                cell_graph.remove_edge((y, x), v)

    def centre(n):
        return g.to_world(n[0], n[1])

    def clear(n):
        return float(a.clearance_m[n])

    keep = {n for n in cell_graph.nodes if cell_graph.degree(n) != 2}
    for comp in nx.connected_components(cell_graph):  # pure cycles get one node
        if not keep & comp:
            keep.add(min(comp))
    road = nx.Graph()
    for n in keep:
        x, y = centre(n)
        road.add_node(f"{n[0]},{n[1]}", x=float(x), y=float(y), clearance=clear(n))
    seen = set()
    for n in keep:
        for nb in cell_graph.neighbors(n):
            if (n, nb) in seen:
                continue
            chain = [n, nb]
            while chain[-1] not in keep:
                nxt = [m for m in cell_graph.neighbors(chain[-1]) if m != chain[-2]]
                if not nxt:
                    break
                chain.append(nxt[0])
            seen.add((chain[-1], chain[-2]))
            seen.add((n, nb))
            pts = np.array([centre(c) for c in chain])
            length = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
            u, v = f"{chain[0][0]},{chain[0][1]}", f"{chain[-1][0]},{chain[-1][1]}"
            if u == v and length == 0:
                continue
            attrs = dict(length_m=length, min_clearance_m=float(min(clear(c) for c in chain)),
                         path=json.dumps(np.round(pts, 6).tolist()))
            if not (road.has_edge(u, v) and road.edges[u, v]["length_m"] <= length):  # keep the shorter twin
                road.add_edge(u, v, **attrs)
    _prune_spurs(road, prune_m)
    return road


def _prune_spurs(road: nx.Graph, prune_m: float) -> None:
    if prune_m <= 0:
        return
    for _ in range(2):
        leaves = [n for n in road.nodes if road.degree(n) == 1]
        for leaf in leaves:
            (nb,) = road.neighbors(leaf)
            if road.edges[leaf, nb]["length_m"] < prune_m and road.degree(nb) > 2:
                road.remove_node(leaf)
    road.remove_nodes_from([n for n in list(road.nodes) if road.degree(n) == 0 and len(road) > 1])
