"""Every plot of swarmmap. Nothing outside this package (and the CLI) imports matplotlib.

Functions are ``plot_*(..., ax=None)`` (``axes=None`` where they draw several panels) and return
the axes; the ``*_figures`` functions of :mod:`swarmmap.viz.figures` compose the figures of one
run, and callers decide where they go. No backend is chosen here: figures are
:class:`matplotlib.figure.Figure` objects, saved without pyplot, so a notebook keeps its own
backend and the CLI picks a headless one.
"""
from __future__ import annotations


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
from .figures import (domain_figure, feature_figures, field_analysis_figures, field_figures,  # noqa: E402
                      map_figures, route_figure, simulation_figures)

__all__ = ["new_figure", "ensure_axes", "plot_domain", "plot_trajectories", "plot_error_growth", "animate_swarm",
           "plot_free_probability", "plot_barcode", "plot_segmentation", "plot_agvd", "plot_metric_map",
           "plot_field_reconstruction", "plot_residuals", "plot_gramian_curves", "plot_energy",
           "plot_feature_estimate", "plot_active_fraction", "domain_figure", "simulation_figures", "map_figures",
           "route_figure", "feature_figures", "field_figures", "field_analysis_figures"]
