"""Figures of chapter 3: true feature with deployment arrows, estimated K and error, g vs the integral of u."""
from __future__ import annotations

import numpy as np

from .axes import ensure_axes


def plot_feature_estimate(K, truth, size_m, starts, arrows, *, used=None, indicator=None, threshold=None, axes=None):
    """Three panels (Figs. 3.2-3.9): the true feature with the deployments (white arrows), K, |K - truth|;
    with ``indicator`` (bool: K >= ``threshold``, or a map from elsewhere when ``threshold`` is None) its
    outline in red on the K panel."""
    from matplotlib.figure import Figure

    if axes is None:
        fig = Figure(figsize=(13.0, 4.0), layout="constrained")
        axes = fig.subplots(1, 3)
    ext = (0, size_m, 0, size_m)
    for ax, img, title, cmap in ((axes[0], truth.astype(float), "true feature", "viridis"),
                                 (axes[1], K, "estimated K", "viridis"),
                                 (axes[2], np.abs(K - truth), "|K - true|", "magma")):
        im = ax.imshow(img, origin="lower", extent=ext, vmin=0, vmax=1, cmap=cmap, interpolation="nearest")
        ax.figure.colorbar(im, ax=ax, shrink=0.85)
        ax.set_title(title)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    if indicator is not None and np.any(indicator):
        c = (np.arange(K.shape[0]) + 0.5) * size_m / K.shape[0]
        axes[1].contour(c, c, np.asarray(indicator, float), levels=[0.5], colors="r", linewidths=1.2)
        axes[1].set_title(f"estimated K, K >= {threshold:.2f} outlined" if threshold is not None
                          else "estimated K, indicator map outlined")
    for k, (s, a) in enumerate(zip(starts, arrows)):
        color = "w" if used is None or k in used else "0.5"
        axes[0].annotate("", xy=(s[0] + a[0], s[1] + a[1]), xytext=(s[0], s[1]),
                         arrowprops=dict(arrowstyle="->", color=color, lw=1.5))
    return axes


def plot_active_fraction(pde_times, integral, data_times, g, *, ax=None, title=""):
    """Fig. 3.11: the fraction of active robots g_i(t) against the model's integral of u_i."""
    ax = ensure_axes(ax, size_in=(5.5, 3.5))
    ax.plot(data_times, g, label="g(t), robots")
    ax.plot(pde_times, integral, "--", label="integral of u, ADR model")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("active fraction")
    ax.set_title(title)
    ax.legend()
    return ax
