"""Every plot of swarmmap. Nothing outside this package imports matplotlib.

Functions are ``plot_*(..., ax=None)`` and return the axes; callers decide where figures go.
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # headless by default; figures are written to files


def new_figure(*, size_in=(5.0, 5.0)):
    """A new figure and axes (no pyplot state machine, so nothing leaks between runs)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, layout="constrained")
    return fig, fig.add_subplot()


def ensure_axes(ax=None, *, size_in=(5.0, 5.0)):
    """``ax`` itself, or the axes of a :func:`new_figure` when it is None."""
    return ax if ax is not None else new_figure(size_in=size_in)[1]


from .domain import plot_domain  # noqa: E402
from .field import plot_energy, plot_field_reconstruction, plot_gramian_curves, plot_residuals  # noqa: E402
from .pde import plot_active_fraction, plot_feature_estimate  # noqa: E402
from .maps import plot_agvd, plot_barcode, plot_free_probability, plot_metric_map, plot_segmentation  # noqa: E402
from .swarm import animate_swarm, plot_error_growth, plot_trajectories  # noqa: E402

__all__ = ["new_figure", "ensure_axes", "plot_domain", "plot_trajectories", "plot_error_growth", "animate_swarm",
           "plot_free_probability", "plot_barcode", "plot_segmentation", "plot_agvd", "plot_metric_map",
           "plot_field_reconstruction", "plot_residuals", "plot_gramian_curves", "plot_energy",
           "plot_feature_estimate", "plot_active_fraction"]
