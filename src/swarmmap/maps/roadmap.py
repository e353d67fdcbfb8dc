"""Topological roadmap: the approximate generalized Voronoi diagram (thesis Algorithm 3, section 5.4.3).

Algorithm 3 propagates labelled waves from every obstacle boundary and every domain wall over
the free cells, and keeps the cells where fronts of different labels meet. The Euclidean
distance transform with nearest-source indices (scipy.ndimage.distance_transform_edt) gives
that wavefront exactly, without a hand-written heap. The AGVD cells become a networkx graph:
junctions and ends are nodes (x, y, clearance in m), chains between them edges (length_m,
min_clearance_m, and the polyline ``path``); spurs shorter than ``prune_m`` ending in a leaf are
removed. :mod:`swarmmap.maps.plan` plans routes with a clearance on the AGVD cells.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy import ndimage

from ..grid import GridGeometry


@dataclass(frozen=True, eq=False)
class AGVD:
    """``cells`` (ny, nx) bool, the AGVD cells; ``labels`` the nearest-source label of each free cell;
    ``clearance_m`` the distance of each free cell to the nearest obstacle or wall."""

    grid: GridGeometry
    cells: np.ndarray
    labels: np.ndarray
    clearance_m: np.ndarray


def agvd(free: np.ndarray, obstacle_labels: np.ndarray, grid: GridGeometry) -> AGVD:
    """The AGVD of the free cells; the sources are each labelled obstacle off the walls and the outer
    boundary: the walls together with every obstacle that touches them.

    Algorithm 3 labels each wall apart; then the fronts of two walls meet along the bisectors of the
    corners, and a wall meets the obstacles on it, so the roadmap ran spurs into the corners and
    along the walls, where no route should go. One label for the whole outer boundary keeps the
    diagram between distinct obstacles and between the obstacles and the boundary.

    Parameters
    ----------
    free : (ny, nx) bool, True where free.
    obstacle_labels : (ny, nx) int, 0 for free cells, k > 0 for obstacle k (:mod:`swarmmap.maps.segment`).

    Examples
    --------
    The AGVD of a 2 m domain with two obstacles, on 0.04 m cells:

    >>> import numpy as np
    >>> from scipy import ndimage
    >>> from swarmmap import GridGeometry
    >>> from swarmmap.maps.roadmap import agvd
    >>> from swarmmap.maps.segment import segment_obstacles
    >>> grid = GridGeometry.covering((0.0, 0.0), (2.0, 2.0), 0.04)
    >>> p = np.ones(grid.shape)
    >>> p[10:20, 10:20] = p[30:40, 28:42] = 0.0
    >>> p = ndimage.gaussian_filter(p, 1.5)
    >>> a = agvd(p >= 0.5, segment_obstacles(p, 0.5).labels, grid)
    >>> int(a.cells.sum()), round(float(a.clearance_m.max()), 2)
    (165, 0.58)
    """
    free = np.asarray(free, bool)
    ny, nx = free.shape
    k = int(obstacle_labels.max()) if obstacle_labels.size else 0
    outer = k + 1
    # a ring of wall cells around the grid, one label with the obstacles that touch it
    lab = np.zeros((ny + 2, nx + 2), dtype=np.int64)
    lab[1:-1, 1:-1] = np.where(free, 0, obstacle_labels)
    lab[1:-1, 1:-1][(~free) & (obstacle_labels == 0)] = k + 2  # obstacle cells with no label
    on_wall = np.unique(np.concatenate([obstacle_labels[0], obstacle_labels[-1], obstacle_labels[:, 0],
                                        obstacle_labels[:, -1]]))
    lab[1:-1, 1:-1][(~free) & np.isin(obstacle_labels, on_wall[on_wall > 0])] = outer
    lab[:, 0] = lab[:, -1] = lab[0, :] = lab[-1, :] = outer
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
    cells = _thin_blocks(cells & free, clearance)
    return AGVD(grid=grid, cells=cells, labels=np.where(free, nearest, 0),
                clearance_m=np.where(free, clearance, 0.0))


def _thin_blocks(cells: np.ndarray, clearance: np.ndarray) -> np.ndarray:
    """Drop, from every 2 x 2 block of AGVD cells, its cell of lowest clearance (the diagram is the
    ridge of largest clearance) whose every other AGVD neighbour stays 8-adjacent to the block's other
    cells, until no block can lose one: a block is a small cycle of the cell graph that encloses no
    obstacle."""
    cells = cells.copy()
    ny, nx = cells.shape
    stuck: set[tuple[int, int]] = set()

    def removable(y, x, by, bx):
        rest = [(by + a, bx + b) for a in (0, 1) for b in (0, 1) if (by + a, bx + b) != (y, x)]
        for oy in (-1, 0, 1):
            for ox in (-1, 0, 1):
                q = (y + oy, x + ox)
                if (oy or ox) and 0 <= q[0] < ny and 0 <= q[1] < nx and cells[q] and q not in rest:
                    if not any(max(abs(q[0] - r[0]), abs(q[1] - r[1])) == 1 for r in rest):
                        return False
        return True

    while True:
        block = cells[:-1, :-1] & cells[1:, :-1] & cells[:-1, 1:] & cells[1:, 1:]
        todo = [tuple(b) for b in np.argwhere(block) if tuple(b) not in stuck]
        if not todo:
            return cells
        for by, bx in todo:
            if not cells[by:by + 2, bx:bx + 2].all():
                continue  # an overlapping block already lost a cell
            order = sorted(((clearance[by + a, bx + b], by + a, bx + b) for a in (0, 1) for b in (0, 1)))
            for _, y, x in order:
                if removable(y, x, by, bx):
                    cells[y, x] = False
                    break
            else:
                stuck.add((by, bx))


def roadmap_graph(a: AGVD, *, prune_m: float = 0.1, prune_clearance_m: float = 0.0) -> nx.Graph:
    """Contract the 8-connected AGVD cells into a graph of junctions/ends joined by chains; a spur (a
    leaf edge at a junction) shorter than ``prune_m`` or ending nearer than ``prune_clearance_m`` to an
    obstacle is pruned."""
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
            if u == v or road.has_edge(u, v):
                # a loop, or a second chain between the same two nodes (around an obstacle): a simple graph
                # holds it through nodes inside the chain (two for a loop, one for a twin), so no cycle is lost
                cuts = 3 if u == v else 2
                if len(chain) <= cuts:
                    continue
                marks = [0, *[len(chain) * q // cuts for q in range(1, cuts)], len(chain) - 1]
                for a_, b_ in zip(marks[:-1], marks[1:]):
                    _add_chain(road, chain[a_:b_ + 1], centre, clear)
            else:
                road.add_edge(u, v, **attrs)
    _break_empty_cycles(road, a)
    _prune_spurs(road, prune_m, prune_clearance_m)
    return road


def _break_empty_cycles(road: nx.Graph, a: AGVD) -> None:
    """Remove, from every cycle of the roadmap that encloses no obstacle cell, its edge of least
    clearance: the GVD has one cycle per obstacle, and a loop of AGVD cells around free cells only
    is a digitisation artefact. The polygon of the cycle's polylines is tested against one cell
    centre of each 4-connected obstacle component (:func:`swarmmap.domains.domain.points_in_polygon`):
    a ring through free cells' centres, each step to one of the 8 neighbours, cannot cross a step
    between 4-adjacent obstacle cells, so a component lies wholly inside a cycle or wholly outside
    it, and one centre decides as all would (testing all of them made the test grow with the map)."""
    from scipy import ndimage

    from ..domains.domain import points_in_polygon

    labels, _ = ndimage.label(a.clearance_m <= 0)
    ids, first = np.unique(labels.ravel(), return_index=True)
    obstacles = a.grid.to_world(*np.unravel_index(first[ids > 0], labels.shape)).reshape(-1, 2)
    changed = True
    while changed:
        changed = False
        for cycle in nx.cycle_basis(road):
            ring = []
            for u, v in zip(cycle, cycle[1:] + cycle[:1]):
                path = np.array(json.loads(road.edges[u, v]["path"]))
                start = np.array([road.nodes[u]["x"], road.nodes[u]["y"]])
                ring.append(path if np.allclose(path[0], start) else path[::-1])
            poly = np.concatenate(ring)
            if len(obstacles) and points_in_polygon(obstacles, poly).any():
                continue
            u, v = min(zip(cycle, cycle[1:] + cycle[:1]), key=lambda e: road.edges[e]["min_clearance_m"])
            road.remove_edge(u, v)
            changed = True
            break


def _add_chain(road: nx.Graph, chain, centre, clear) -> None:
    """Add the chain of cells as one edge between its end cells (made nodes if they are not)."""
    pts = np.array([centre(c) for c in chain])
    for c in (chain[0], chain[-1]):
        name = f"{c[0]},{c[1]}"
        if name not in road:
            x, y = centre(c)
            road.add_node(name, x=float(x), y=float(y), clearance=clear(c))
    road.add_edge(f"{chain[0][0]},{chain[0][1]}", f"{chain[-1][0]},{chain[-1][1]}",
                  length_m=float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1))),
                  min_clearance_m=float(min(clear(c) for c in chain)), path=json.dumps(np.round(pts, 6).tolist()))


def _prune_spurs(road: nx.Graph, prune_m: float, prune_clearance_m: float = 0.0) -> None:
    if prune_m <= 0 and prune_clearance_m <= 0:
        return
    for _ in range(2):
        leaves = [n for n in road.nodes if road.degree(n) == 1]
        for leaf in leaves:
            if leaf not in road or road.degree(leaf) != 1:
                continue
            (nb,) = road.neighbors(leaf)
            short = road.edges[leaf, nb]["length_m"] < prune_m
            tight = road.nodes[leaf].get("clearance", np.inf) < prune_clearance_m
            if (short or tight) and road.degree(nb) > 2:
                road.remove_node(leaf)
    road.remove_nodes_from([n for n in list(road.nodes) if road.degree(n) == 0 and len(road) > 1])
