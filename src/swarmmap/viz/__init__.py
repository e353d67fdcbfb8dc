"""Every plot of swarmmap. Nothing outside this package imports matplotlib.

Functions are ``plot_*(..., ax=None)`` and return the axes; callers decide where figures go.
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # headless by default; figures are written to files

from .domain import plot_domain  # noqa: E402
from .swarm import animate_swarm, plot_error_growth, plot_trajectories  # noqa: E402

__all__ = ["plot_domain", "plot_trajectories", "plot_error_growth", "animate_swarm", "new_figure"]


def new_figure(*, size_in=(5.0, 5.0)):
    """A new figure and axes (no pyplot state machine, so nothing leaks between runs)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, layout="constrained")
    return fig, fig.add_subplot()
