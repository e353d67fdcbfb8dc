"""Figures of the maps: p_f contours, barcodes, segmentation, AGVD, metric map and error, routes."""
from __future__ import annotations

import json

import numpy as np

from .axes import ensure_axes, map_frame


def plot_free_probability(p_free, grid, *, ax=None, title="p_f: probability that a cell is free"):
    """Filled contours of p_f over the grid (thesis Figs. 4.3, 5.5, 6.3)."""
    ax = ensure_axes(ax)
    cs = ax.contourf(grid.x_centres(), grid.y_centres(), p_free, levels=np.linspace(0, 1, 11), cmap="viridis")
    ax.figure.colorbar(cs, ax=ax, shrink=0.8, label="p_f")
    map_frame(ax, grid, title)
    return ax


def plot_barcode(persistence, *, ax=None, title="barcode", xlabel="delta = 1 - alpha", count=None):
    """H0 and H1 bars; arrows (alive at the range end) end in an arrow head; the threshold dashed
    (Figs. 5.6, 6.5). With ``count`` (:class:`~swarmmap.maps.topology.FeatureCount`) the counted bars are
    drawn bold and the others faint, and the threshold is the count's."""
    ax = ensure_axes(ax, size_in=(6.0, 4.0))
    lo, hi = persistence.range_
    y = 0
    ticks = []
    for dim, color in ((0, "tab:blue"), (1, "tab:red")):
        bars = persistence.bars(dim)
        order = np.argsort(bars[:, 0], kind="stable")
        kept = count.counted[dim][order] if count is not None else ~np.isfinite(bars[order, 1])
        start = y
        b, d = bars[order, 0], bars[order, 1]
        rows = y + np.arange(len(b))
        end = np.where(np.isfinite(d), d, hi)
        for sel, lw, alpha in ((~kept, 1.2, 0.35), (kept, 2.4, 1.0)):  # one collection each: maps hold 10^4 bars
            if sel.any():
                ax.hlines(rows[sel], b[sel], end[sel], colors=color, lw=lw, alpha=alpha)
        for r in rows[~np.isfinite(d)]:
            ax.annotate("", xy=(hi + 0.03 * (hi - lo), r), xytext=(hi, r),
                        arrowprops=dict(arrowstyle="->", color=color, lw=1.5))
        y += len(b)
        n = int(kept.sum())
        label = f"H{dim} ({n} counted)" if count is not None else f"H{dim} ({persistence.betti(dim)} arrows)"
        ticks.append(((start + y - 1) / 2 if y > start else start, label))
        y += 2
    delta = count.delta_opt if count is not None else persistence.delta_opt
    ax.axvline(delta, ls="--", color="0.3", lw=1)
    ax.text(delta, 0.98, f" delta_opt = {delta:.2f}", va="top", fontsize="small", transform=ax.get_xaxis_transform())
    ax.set_yticks([t for t, _ in ticks], [lab for _, lab in ticks])
    ax.set_xlim(lo, hi + 0.06 * (hi - lo))
    ax.set_xlabel(xlabel)
    ax.set_title(title)
    return ax


def plot_segmentation(seg, grid, *, ax=None, title=None):
    """Each segmented obstacle in its own colour, boundaries in black (Fig. 5.7)."""
    from matplotlib.colors import ListedColormap

    ax = ensure_axes(ax)
    lab = np.where(seg.labels > 0, seg.labels, np.nan)
    n = max(seg.n, 1)
    cmap = ListedColormap([f"C{k % 10}" for k in range(n)])
    ax.imshow(lab, origin="lower", extent=grid.bounds_m, cmap=cmap, vmin=0.5, vmax=n + 0.5, interpolation="nearest")
    ax.imshow(np.where(seg.boundary, 0.0, np.nan), origin="lower", extent=grid.bounds_m, cmap="gray",
              interpolation="nearest")
    map_frame(ax, grid, title or f"segmentation: {seg.obstacles} obstacles off the boundary ({seg.n} in all)")
    return ax


def plot_agvd(agvd, graph, occupied, grid, *, ax=None, title=None, route=None):
    """Obstacles (grey), AGVD cells and the roadmap edges (black) (Fig. 5.8); optionally a route."""
    ax = ensure_axes(ax)
    ax.imshow(np.where(occupied, 0.45, 1.0), origin="lower", extent=grid.bounds_m, cmap="gray", vmin=0, vmax=1,
              interpolation="nearest")
    for _, _, data in graph.edges(data=True):
        pts = np.array(json.loads(data["path"]))
        ax.plot(pts[:, 0], pts[:, 1], "k-", lw=1.2)
    xy = np.array([[d["x"], d["y"]] for _, d in graph.nodes(data=True)]).reshape(-1, 2)
    ax.plot(xy[:, 0], xy[:, 1], "o", ms=2.5, color="tab:orange")
    if route is not None:
        p = route.points
        ax.plot(p[:, 0], p[:, 1], "-", color="tab:red", lw=2.0, label=f"route {route.length_m:.2f} m")
        ax.plot(*p[0], "s", color="tab:green", ms=7)
        ax.plot(*p[-1], "*", color="tab:red", ms=10)
        ax.legend(loc="upper right", fontsize="small")
    map_frame(ax, grid, title or f"AGVD roadmap: {graph.number_of_nodes()} nodes, {graph.number_of_edges()} edges")
    return ax


def plot_metric_map(occupied, grid, *, truth=None, axes=None, threshold=None):
    """The thresholded map (Fig. 6.6) and, with ``truth``, the absolute error (Fig. 6.7). Returns the axes."""
    if axes is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(9.5 if truth is not None else 5.0, 4.5), layout="constrained")
        axes = fig.subplots(1, 2 if truth is not None else 1, squeeze=False)[0]
    t = f" (p_f < {threshold:.2f} occupied)" if threshold is not None else ""
    axes[0].imshow(np.where(occupied, 0.0, 1.0), origin="lower", extent=grid.bounds_m, cmap="gray", vmin=0, vmax=1,
                   interpolation="nearest")
    map_frame(axes[0], grid, "metric map" + t)
    if truth is not None:
        err = np.asarray(occupied) != np.asarray(truth)
        axes[1].imshow(err, origin="lower", extent=grid.bounds_m, cmap="Reds", vmin=0, vmax=1, interpolation="nearest")
        map_frame(axes[1], grid, f"error: {err.mean():.3f} of the cells misclassified")
    return axes


def plot_occupancy(p, observed, grid, *, ax=None, title=None, threshold=None):
    """An occupancy grid: 1 - P in grey (white free, black occupied), unobserved cells light blue;
    with ``threshold``, as ROS draws a map: occupied (observed, P >= threshold) black, free white,
    unknown grey (map_server's 205)."""
    ax = ensure_axes(ax, size_in=(6.0, 6.0))
    if threshold is not None:
        shade = np.where(~observed, 205 / 255, np.where(p >= threshold, 0.0, 1.0))
        ax.imshow(shade, origin="lower", extent=grid.bounds_m, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
    else:
        ax.set_facecolor("#dde8f0")
        ax.imshow(np.where(observed, 1 - p, np.nan), origin="lower", extent=grid.bounds_m, cmap="gray", vmin=0,
                  vmax=1, interpolation="nearest")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)
    return ax
