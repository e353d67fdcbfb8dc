"""New figures and axes for the ``plot_*`` functions (no pyplot state machine, so nothing leaks between runs)."""
from __future__ import annotations


def new_figure(*, size_in=(5.0, 5.0)):
    """A new :class:`matplotlib.figure.Figure` of ``size_in`` inches and its one axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, layout="constrained")
    return fig, fig.add_subplot()


def ensure_axes(ax=None, *, size_in=(5.0, 5.0)):
    """``ax`` itself, or the axes of a :func:`new_figure` when it is None."""
    return ax if ax is not None else new_figure(size_in=size_in)[1]


def map_frame(ax, grid, title):
    """Equal aspect, the grid's bounds, axes in metres and ``title``: the frame of every map figure."""
    ax.set_aspect("equal")
    ax.set_xlim(grid.bounds_m[:2])
    ax.set_ylim(grid.bounds_m[2:])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
