"""Sensor networks (thesis section 8.4): node positions, the communication graph and its Laplacian.

Node numbering follows Fig. 8.1: the nodes of an l x l lattice are numbered row by row from the
lower-left corner; the *grid* joins lattice neighbours, the *chain* joins consecutive numbers
along a serpentine through the same lattice (so both networks sample the same points and the
chain's Laplacian is the path Laplacian of eq. 8.4). Beyond the thesis, a random geometric graph
joins nodes closer than a communication radius.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ..errors import ParameterError


@dataclass(frozen=True, eq=False)
class Network:
    """``positions`` (N, 2) in the field's units; ``laplacian`` (N, N) sparse CSR, L = Delta - A;
    ``kind`` chain | grid | random; ``side`` the lattice side l (0 for random graphs)."""

    positions: np.ndarray
    laplacian: sp.csr_matrix
    kind: str
    side: int = 0

    @property
    def n(self) -> int:
        return self.positions.shape[0]


def _lattice(l: int, region) -> np.ndarray:
    x0, x1, y0, y1 = region
    xs = x0 + (np.arange(l) + 0.5) * (x1 - x0) / l
    ys = y0 + (np.arange(l) + 0.5) * (y1 - y0) / l
    xx, yy = np.meshgrid(xs, ys)
    return np.column_stack([xx.ravel(), yy.ravel()])  # row by row from the lower-left corner


def _laplacian(n: int, edges: np.ndarray) -> sp.csr_matrix:
    a = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    a = ((a + a.T) > 0).astype(float)
    return csgraph.laplacian(a.tocsr()).tocsr()


def grid_network(l: int, *, region=(0.0, 1.0, 0.0, 1.0)) -> Network:
    """An l x l grid network (eq. 8.5): each node joined to its 4 lattice neighbours."""
    idx = np.arange(l * l).reshape(l, l)
    edges = np.concatenate([np.column_stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()]),
                            np.column_stack([idx[:-1, :].ravel(), idx[1:, :].ravel()])])
    return Network(_lattice(l, region), _laplacian(l * l, edges), "grid", l)


def chain_network(l: int, *, region=(0.0, 1.0, 0.0, 1.0)) -> Network:
    """A chain of l * l nodes (eq. 8.4) laid as a serpentine through the l x l lattice.

    Node i is joined to node i + 1; the positions of the odd rows run right to left.
    """
    pos = _lattice(l, region).reshape(l, l, 2)
    pos[1::2] = pos[1::2, ::-1]
    n = l * l
    edges = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    return Network(pos.reshape(n, 2), _laplacian(n, edges), "chain", l)


def random_network(positions, radius: float) -> Network:
    """A random geometric graph: nodes within ``radius`` communicate (scipy cKDTree pairs)."""
    from scipy.spatial import cKDTree

    pos = np.asarray(positions, float)
    pairs = np.array(sorted(cKDTree(pos).query_pairs(radius)), dtype=np.int64).reshape(-1, 2)
    lap = _laplacian(len(pos), pairs)
    n_comp, _ = csgraph.connected_components(lap, directed=False)
    if n_comp > 1:
        raise ParameterError("radius", radius, f"a radius that connects the network (the communication graph has "
                             f"{n_comp} components)")
    return Network(pos, lap, "random", 0)


def accessible_nodes(net: Network, spec: Literal["first-k", "side"] | list[int], k: int,
                     *, side: Literal["bottom", "top", "left", "right"] = "bottom") -> np.ndarray:
    """Indices of the accessible nodes: a list, the first k by number, or the k nearest one side."""
    if isinstance(spec, (list, tuple, np.ndarray)):
        idx = np.asarray(spec, dtype=np.int64)
        if idx.size == 0 or idx.min() < 0 or idx.max() >= net.n or len(np.unique(idx)) != idx.size:
            raise ParameterError("spec", list(spec), f"distinct node indices in 0..{net.n - 1}")
        return np.sort(idx)
    if not 1 <= k <= net.n:
        raise ParameterError("k", k, f"1 <= k <= {net.n} nodes")
    if spec == "first-k":
        return np.arange(k)
    axis, sign = {"bottom": (1, 1), "top": (1, -1), "left": (0, 1), "right": (0, -1)}[side]
    order = np.lexsort((np.arange(net.n), sign * net.positions[:, axis]))
    return np.sort(order[:k])


def path_eigenvalues(n: int) -> np.ndarray:
    """Closed form of the path (chain) Laplacian spectrum: 4 sin^2(pi i / (2 n)), i = 0..n-1."""
    return 4.0 * np.sin(np.pi * np.arange(n) / (2.0 * n)) ** 2


def grid_eigenvalues(l: int) -> np.ndarray:
    """Closed form of the l x l grid Laplacian spectrum: sums of two path eigenvalues (sorted)."""
    p = path_eigenvalues(l)
    return np.sort((p[:, None] + p[None, :]).ravel())
