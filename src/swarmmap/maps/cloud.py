"""Chapter 4's point-cloud barcodes (thesis section 4.5, Algorithm 1), with GUDHI.

Three constructions (``[mapping] rips_construction``):

* ``"thesis"``: :func:`rips_persistence`. Algorithm 1's cloud (uniform samples kept where
  p_f >= ``threshold``, 0.2), max-min landmarks and a Rips filtration of their distances up to
  3 Delta (Delta the landmarks' covering radius), or an alpha complex, the faster exact
  alternative in 2-D; the thesis counts the arrows.
* ``"alpha-opt"`` (the default): the same, with Algorithm 1's threshold taken from the data
  instead of a fixed 0.2: the free/obstacle threshold alpha_opt of the map's own grid barcode
  (section 5.4.1). A fixed 0.2 keeps the samples that drifting estimates put inside small
  obstacles (their p_f reaches 0.2-0.5), and the cloud fills their holes.
* ``"p_f"``: :func:`weighted_persistence`. The cloud keeps p_f as weights: uniform samples,
  max-min landmarks that cover the domain, each with the value f = 1 - p_f of its cell, and their
  Delaunay triangulation filtered by f (lower-star: a simplex enters with its last vertex) over
  the grid path's range of delta: chapter 5's sublevel filtration sampled at the landmarks,
  counted by the grid path's rules.

``python studies/rips_constructions.py`` measures these and two more (an alpha complex on a 4x
denser cloud, DTM-weighted Rips) side by side on random domains and the thesis's four.
:func:`cloud_checks` are the warnings of a count no user should take for a result.
"""
from __future__ import annotations

from typing import Literal

import numpy as np

from ..grid import GridGeometry
from .topology import Persistence, clip_to_range, count_features, range_values

RipsConstruction = Literal["alpha-opt", "thesis", "p_f"]


def point_cloud(p_free: np.ndarray, grid: GridGeometry, *, samples: int = 16_000, threshold: float = 0.2,
                rng: np.random.Generator | int | None = None) -> np.ndarray:
    """Algorithm 1: uniform samples over the grid, kept where the cell's p_f >= ``threshold``. (k, 2), m."""
    rng = np.random.default_rng(rng)
    xmin, xmax, ymin, ymax = grid.bounds_m
    pts = np.column_stack([rng.uniform(xmin, xmax, samples), rng.uniform(ymin, ymax, samples)])
    iy, ix = grid.to_index(pts)
    return pts[p_free[iy, ix] >= threshold]


def maxmin_landmarks(points: np.ndarray, n: int, *, rng: np.random.Generator | int | None = None
                     ) -> tuple[np.ndarray, float]:
    """Sequential max-min landmark selection (section 4.5); returns (landmarks (n, 2), covering radius Delta).

    Written out (n distance updates of the whole cloud). GUDHI's
    ``subsampling.choose_n_farthest_points`` makes the same selection in C++, but its start and its
    ties differ, so moving to it changes every landmark set and the figures measured with them.
    """
    rng = np.random.default_rng(rng)
    k = min(n, len(points))
    if k == 0:
        return np.zeros((0, 2)), 0.0
    chosen = np.empty(k, dtype=np.int64)
    chosen[0] = rng.integers(len(points))
    dist = np.linalg.norm(points - points[chosen[0]], axis=1)
    for i in range(1, k):
        chosen[i] = int(np.argmax(dist))
        dist = np.minimum(dist, np.linalg.norm(points - points[chosen[i]], axis=1))
    return points[chosen], float(dist.max())


def rips_persistence(p_free: np.ndarray, grid: GridGeometry, *, samples: int = 16_000, threshold: float = 0.2,
                     landmarks: int = 1000, scale: float = 3.0, complex_: Literal["rips", "alpha"] = "rips",
                     rng: np.random.Generator | int | None = None) -> tuple[Persistence, np.ndarray, float]:
    """The chapter-4 barcodes: Rips (edge length up to ``scale`` * Delta) or alpha complex
    (radius up to ``scale`` * Delta / 2) on max-min landmarks of the Algorithm-1 point cloud.

    Returns (persistence, landmarks, Delta); arrows are bars alive at the end of the range.
    """
    import gudhi

    rng = np.random.default_rng(rng)
    cloud = point_cloud(p_free, grid, samples=samples, threshold=threshold, rng=rng)
    marks, delta = maxmin_landmarks(cloud, landmarks, rng=rng)
    top = scale * delta
    if complex_ == "rips":
        st = gudhi.RipsComplex(points=marks, max_edge_length=top).create_simplex_tree(max_dimension=2)
        hi = top
    else:
        st = gudhi.AlphaComplex(points=marks).create_simplex_tree()
        hi = (top / 2.0) ** 2  # alpha filtration values are squared radii
    return Persistence(distance_pairs(st, hi, alpha=complex_ == "alpha"), (0.0, top)), marks, delta


def distance_pairs(st, hi: float, *, alpha: bool = False) -> dict[int, np.ndarray]:
    """H0 and H1 of a distance filtration (a GUDHI SimplexTree) up to ``hi``: bars born after it
    dropped, deaths after it as arrows (inf); an alpha complex's squared radii (``alpha``) read as
    diameters, comparable with Rips edge lengths."""
    st.compute_persistence(homology_coeff_field=2, min_persistence=0.0)
    pairs = {}
    for d in (0, 1):
        b = np.asarray(st.persistence_intervals_in_dimension(d), dtype=float).reshape(-1, 2)
        b = b[b[:, 0] <= hi]
        b = np.column_stack([b[:, 0], np.where(b[:, 1] >= hi, np.inf, b[:, 1])])
        if alpha:
            b = 2.0 * np.sqrt(b)
        pairs[d] = b[b[:, 1] > b[:, 0]]
    return pairs


def landmark_count(landmarks: int | None, grid: GridGeometry) -> int:
    """``landmarks``, or for the ``"p_f"`` construction one per 3 cells of ``grid``, from 1000 to 5000:
    about two cells apart, so that the landmarks sample p_f nearly as finely as the grid holds it
    (the tuning bed of ``studies/rips_constructions.py`` chose it over 1000 and 2000; docs/chapter4.md)."""
    return landmarks if landmarks is not None else int(np.clip(grid.shape[0] * grid.shape[1] // 3, 1000, 5000))


def weighted_persistence(p_free: np.ndarray, grid: GridGeometry, *, samples: int = 16_000, landmarks: int = 1000,
                         delta_range=(0.1, 0.9), rng: np.random.Generator | int | None = None
                         ) -> tuple[Persistence, np.ndarray, float]:
    """The ``"p_f"`` construction (module docstring): ``samples`` uniform points over the grid,
    ``landmarks`` max-min landmarks of them, their Delaunay triangulation filtered by the lower
    star of f = 1 - p_f at each landmark's cell over ``delta_range``. Returns (persistence,
    landmarks (k, 2) m, their covering radius Delta m)."""
    import gudhi
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(rng)
    pts = point_cloud(p_free, grid, samples=samples, threshold=0.0, rng=rng)  # every uniform sample
    marks, delta = maxmin_landmarks(pts, landmarks, rng=rng)
    iy, ix = grid.to_index(marks)
    f, lo, hi = range_values(p_free[iy, ix], delta_range)
    st = gudhi.SimplexTree()
    st.insert_batch(np.arange(len(f)).reshape(1, -1), f)
    if len(marks) >= 3:
        tri = Delaunay(marks).simplices.T
        edges = np.unique(np.sort(np.concatenate([tri[[0, 1]], tri[[1, 2]], tri[[0, 2]]], axis=1), axis=0), axis=1)
        st.insert_batch(edges, f[edges].max(axis=0))
        st.insert_batch(tri, f[tri].max(axis=0))
    st.compute_persistence(homology_coeff_field=2, min_persistence=0.0, persistence_dim_max=False)
    pairs = {d: st.persistence_intervals_in_dimension(d) for d in (0, 1)}
    return Persistence(clip_to_range(pairs, lo, hi), (lo, hi)), marks, delta


def cloud_count(p_free: np.ndarray, grid: GridGeometry, config, *, grid_count, segmentation,
                rng: np.random.Generator | int | None = None):
    """The ``rips`` map of :func:`swarmmap.maps.stage.make_maps` under ``config`` (its
    :class:`~swarmmap.maps.stage.MappingConfig`): (the barcode, its count, the landmarks (k, 2) m,
    their covering radius Delta m, the :func:`cloud_checks` warnings). ``grid_count`` is the grid
    barcode's count of the same map (alpha-opt takes its alpha_opt) and ``segmentation`` its
    obstacles."""
    if config.rips_construction != "p_f":
        threshold = config.rips_threshold if config.rips_construction == "thesis" else grid_count.alpha_opt
        pers, marks, delta = rips_persistence(p_free, grid, samples=config.rips_samples, threshold=threshold,
                                              landmarks=config.rips_landmarks or 1000, complex_=config.rips_complex,
                                              rng=rng)
        count = count_features(pers, rule="arrows")
    else:
        pers, marks, delta = weighted_persistence(p_free, grid, samples=config.rips_samples,
                                                  landmarks=landmark_count(config.rips_landmarks, grid),
                                                  delta_range=config.delta_range, rng=rng)
        count = count_features(pers, rule=config.count_rule, min_persistence=config.count_min_persistence,
                               significance=config.count_significance)
    warnings = cloud_checks(count, pers, delta, grid_count=grid_count, segmentation=segmentation, grid=grid)
    return pers, count, marks, delta, warnings


CLOSE_MARGIN = 0.1
"""A count whose margin (:class:`~swarmmap.maps.topology.FeatureCount`) is below this share of the
filtration's range is a close call."""


def cloud_checks(count, persistence: Persistence, delta_m: float, *, grid_count, segmentation,
                 grid: GridGeometry) -> list[str]:
    """The warnings of a point-cloud count (``count`` of ``persistence``, on landmarks ``delta_m``
    apart at most) that no user should take for a result: a close call (a margin below
    :data:`CLOSE_MARGIN` of the range), a count that differs from the grid filtration's of the
    same map (``grid_count``), and obstacles of the grid's ``segmentation`` thinner than 2 Delta,
    which a cloud of that spacing may not resolve."""
    from scipy import ndimage

    out = []
    lo, hi = persistence.range_
    if count.margin < CLOSE_MARGIN * (hi - lo):
        out.append(f"rips: the count b1 = {count.betti1} is a close call: margin {count.margin:.3g} against a range of "
                   f"{hi - lo:.3g} (below {CLOSE_MARGIN:g} of it); expected a clear gap between the counted and "
                   "the uncounted bars: the map may need more robots or a longer run")
    if (count.betti0, count.betti1) != (grid_count.betti0, grid_count.betti1):
        out.append(f"rips: the cloud counts (b0, b1) = ({count.betti0}, {count.betti1}) where the grid filtration of "
                   f"the same map counts ({grid_count.betti0}, {grid_count.betti1}); expected the same: the "
                   "cloud may be too sparse for this map (mapping.rips_landmarks)")
    labels = segmentation.labels
    if segmentation.interior:
        depth = ndimage.distance_transform_edt(labels > 0, sampling=(grid.cell_m[1], grid.cell_m[0]))
        thick = 2.0 * np.asarray(ndimage.maximum(depth, labels, list(segmentation.interior)), float)
        if thick.min() < 2.0 * delta_m:
            out.append(f"rips: the grid map shows an obstacle {thick.min():.3g} m thick, and the cloud's landmarks "
                       f"are up to {delta_m:.3g} m from its points; expected obstacles at least 2 Delta = "
                       f"{2.0 * delta_m:.3g} m thick: more landmarks (mapping.rips_landmarks) resolve thinner ones")
    return out
