"""Every plot of swarmmap. Nothing outside this package (and the CLI) imports matplotlib.

Functions are ``plot_*(..., ax=None)`` (``axes=None`` where they draw several panels) and return
the axes; the ``*_figures`` functions of :mod:`swarmmap.viz.figures` compose the figures of one
run, and callers decide where they go; the ``*_panels`` functions of :mod:`swarmmap.viz.interactive` and
:mod:`swarmmap.viz.panels` do the same for the report's interactive (Bokeh) panels. No backend is chosen here: figures are
:class:`matplotlib.figure.Figure` objects, saved without pyplot, so a notebook keeps its own
backend and the CLI picks a headless one.
"""
from __future__ import annotations

from .axes import ensure_axes, new_figure
from .domain import plot_domain
from .field import plot_energy, plot_field_reconstruction, plot_gramian_curves, plot_residuals
from .pde import plot_active_fraction, plot_feature_estimate
from .maps import plot_agvd, plot_barcode, plot_free_probability, plot_metric_map, plot_occupancy, plot_segmentation
from .swarm import animate_exploration, animate_swarm, plot_error_growth, plot_imported, plot_trajectories, save_gif
from .interactive import map_layers_panel, map_panels, simulation_panels
from .panels import exploration_panels, feature_panels, field_panels, import_panels, occupancy_panel, sweep_panel
from .figures import (domain_figure, exploration_figures, feature_figures, field_analysis_figures, field_figures,
                      map_figures, route_figure, simulation_figures, sweep_figure, tradeoff_figure)

__all__ = ["new_figure", "ensure_axes", "plot_domain", "plot_trajectories", "plot_imported", "plot_occupancy", "plot_error_growth", "animate_swarm",
           "animate_exploration", "save_gif", "plot_free_probability", "plot_barcode", "plot_segmentation", "plot_agvd", "plot_metric_map",
           "plot_field_reconstruction", "plot_residuals", "plot_gramian_curves", "plot_energy",
           "plot_feature_estimate", "plot_active_fraction", "domain_figure", "simulation_figures", "map_figures",
           "route_figure", "feature_figures", "field_figures", "field_analysis_figures",
           "exploration_figures", "sweep_figure", "simulation_panels", "map_panels", "exploration_panels",
           "field_panels", "map_layers_panel", "sweep_panel", "feature_panels", "tradeoff_figure",
           "import_panels", "occupancy_panel"]
