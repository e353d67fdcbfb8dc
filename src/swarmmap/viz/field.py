"""Figures of chapter 8: actual / estimated / error fields, residuals, Gramian trace, energy."""
from __future__ import annotations

import numpy as np

from .axes import ensure_axes


def plot_field_reconstruction(positions, x_true, x_est, accessible, *, region=None, axes=None):
    """Three panels of filled contours over the nodes: actual, estimated, |error| (Figs. 8.2-8.4);
    accessible nodes marked. Without a truth (``x_true`` None: measured readings) the estimate
    alone. Returns the axes."""
    from matplotlib.figure import Figure
    from matplotlib.tri import Triangulation

    if x_true is None:
        if axes is None:
            axes = [Figure(figsize=(5.5, 4.5), layout="constrained").subplots()]
        tri = Triangulation(positions[:, 0], positions[:, 1])
        cs = axes[0].tricontourf(tri, x_est, levels=15, cmap="viridis")
        axes[0].figure.colorbar(cs, ax=axes[0], shrink=0.85)
        axes[0].set_title("estimated field (measured readings)")
        axes[0].plot(positions[accessible, 0], positions[accessible, 1], "o", ms=3, mfc="none", mec="w", mew=0.8)
        axes[0].set_aspect("equal")
        return axes
    if axes is None:
        fig = Figure(figsize=(13.0, 4.0), layout="constrained")
        axes = fig.subplots(1, 3)
    tri = Triangulation(positions[:, 0], positions[:, 1])
    lo, hi = float(min(x_true.min(), x_est.min())), float(max(x_true.max(), x_est.max()))
    levels = np.linspace(lo, hi if hi > lo else lo + 1e-9, 15)
    for ax, vals, title in ((axes[0], x_true, "actual field"), (axes[1], x_est, "estimated field")):
        cs = ax.tricontourf(tri, vals, levels=levels, cmap="viridis")
        ax.figure.colorbar(cs, ax=ax, shrink=0.85)
        ax.set_title(title)
    err = np.abs(x_est - x_true)
    cs = axes[2].tricontourf(tri, err, levels=15, cmap="magma")
    axes[2].figure.colorbar(cs, ax=axes[2], shrink=0.85)
    axes[2].set_title(f"|error| (max {err.max():.3g})")
    for ax in axes:
        ax.plot(positions[accessible, 0], positions[accessible, 1], "o", ms=3, mfc="none", mec="w", mew=0.8)
        ax.set_aspect("equal")
        if region is not None:
            ax.set_xlim(region[0], region[1])
            ax.set_ylim(region[2], region[3])
    return axes


def plot_residuals(residuals, *, ax=None, title="relative residual"):
    """Relative residual against iteration (log scale)."""
    ax = ensure_axes(ax, size_in=(5.5, 3.5))
    ax.semilogy(np.arange(len(residuals)), residuals)
    ax.set_xlabel("iteration")
    ax.set_ylabel("||A x - b|| / ||b||")
    ax.set_title(title)
    return ax


def plot_gramian_curves(curves: dict, *, axes=None):
    """Fig. 8.5: trace of the Gramian and the bounds 8.13 against the sensor ratio, per network
    (two panels). Returns the axes."""
    if axes is None:
        from matplotlib.figure import Figure

        axes = Figure(figsize=(11.0, 4.0), layout="constrained").subplots(1, 2)
    a1, a2 = axes
    for k, (name, c) in enumerate(curves.items()):
        col = f"C{k}"
        a1.plot(c[:, 0], c[:, 1], "-o", ms=3, color=col, label=name)
        a2.plot(c[:, 0], c[:, 2], "--", color=col, label=f"{name} lower")
        a2.plot(c[:, 0], c[:, 3], "-", color=col, label=f"{name} upper")
    a1.set_title("trace of W(0, T)")
    a2.set_title("bounds of eq. 8.13")
    for ax in (a1, a2):
        ax.set_yscale("log")
        ax.set_xlabel("sensor ratio k / N")
        ax.legend(fontsize="x-small")
    return axes


def plot_energy(energy: dict, *, ax=None):
    """Fig. 8.6: first-order Laplacian energy (eq. 8.21) against N for chain and grid."""
    ax = ensure_axes(ax, size_in=(5.5, 3.8))
    for name, rows in energy.items():
        r = np.array(rows)
        ax.semilogy(r[:, 0], r[:, 1], "-o", ms=3, label=name)
    ax.set_xlabel("N (nodes)")
    ax.set_ylabel("H2 energy")
    ax.legend()
    ax.set_title("first-order Laplacian energy")
    return ax
