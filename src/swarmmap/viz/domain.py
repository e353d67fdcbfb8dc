"""Drawing a domain: walls, obstacles, bitmap and radio transmitters."""
from __future__ import annotations

import numpy as np
from matplotlib.patches import Circle, Polygon, Rectangle

from .axes import ensure_axes


def plot_domain(domain, *, ax=None, show_transmitters: bool = True, obstacle_color: str = "0.35",
                title: str | None = None):
    """Draw ``domain``: the boundary, obstacles (polygons, discs or bitmap) and transmitters.

    Returns the matplotlib axes. Coordinates are metres, equal aspect.
    """
    ax = ensure_axes(ax)
    xmin, xmax, ymin, ymax = domain.bounds_m
    if domain.bitmap is not None:
        grid, occ = domain.bitmap
        ax.imshow(np.where(occ, 0.35, 1.0), origin="lower", extent=grid.bounds_m, cmap="gray",
                  vmin=0, vmax=1, interpolation="nearest")
    for poly in domain.polygons:
        ax.add_patch(Polygon(poly, closed=True, facecolor=obstacle_color, edgecolor="k", lw=0.6))
    for cx, cy, r in domain.circles:
        ax.add_patch(Circle((cx, cy), r, facecolor=obstacle_color, edgecolor="k", lw=0.6))
    ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, edgecolor="k", lw=1.2))
    lo = np.array([xmin, ymin])
    hi = np.array([xmax, ymax])
    if show_transmitters and domain.transmitters:
        pos = np.array([t.position_m for t in domain.transmitters])
        ax.scatter(pos[:, 0], pos[:, 1], marker="^", s=60, color="tab:red", zorder=5, label="transmitter")
        ax.legend(loc="upper right", fontsize="small")
        lo = np.minimum(lo, pos.min(axis=0))
        hi = np.maximum(hi, pos.max(axis=0))
    pad = 0.04 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title if title is not None else domain.name)
    return ax
