"""Figures of a swarm run: trajectories with covariance ellipses, and the animation."""
from __future__ import annotations

import numpy as np

from matplotlib.patches import Ellipse

from ..poselog import select, time_means, unique_values
from .axes import ensure_axes
from .domain import plot_domain


def _ellipse(mean, cov, *, nsigma=2.0, **kw):
    vals, vecs = np.linalg.eigh(cov)
    vals = np.clip(vals, 0, None)
    angle = np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1]))
    return Ellipse(mean, 2 * nsigma * np.sqrt(vals[1]), 2 * nsigma * np.sqrt(vals[0]), angle=angle, fill=False, **kw)


def plot_trajectories(log, domain, *, ax=None, robots: int = 4, nsigma: float = 2.0,
                      show_transmitters: bool = False):
    """True (solid) and estimated (dashed) paths of the first ``robots`` robots over the domain,
    with the ``nsigma`` covariance ellipse of each robot's last estimate; the radio transmitters
    with ``show_transmitters`` (an RSSI run). Returns the axes."""
    ax = plot_domain(domain, ax=ax, show_transmitters=show_transmitters, title=f"{domain.name}: trajectories")
    ids = unique_values(log, "robot")[:robots]
    log = select(log, robots=ids)
    colors = [f"C{k % 10}" for k in range(len(ids))]
    for rid, col in zip(ids, colors):
        sel = log["robot"] == rid
        if log.has_truth:
            ax.plot(log["true_x"][sel], log["true_y"][sel], "-", color=col, lw=0.8)
        ax.plot(log["x"][sel], log["y"][sel], "--", color=col, lw=0.8)
        last = np.flatnonzero(sel)[-1]
        ax.add_patch(_ellipse(log.means[last], log.covariances[last], nsigma=nsigma, edgecolor=col, lw=1.0))
    ax.plot([], [], "k-", lw=0.8, label="true")
    ax.plot([], [], "k--", lw=0.8, label="estimate")
    ax.legend(loc="upper right", fontsize="small")
    return ax


def plot_error_growth(log, *, ax=None):
    """Mean position error and mean sigma (m) against time (s), with the mean NEES on a twin axis."""
    ax = ensure_axes(ax, size_in=(6.0, 3.5))
    m = time_means(log)
    ts = m["t_s"]
    ax.plot(ts, m["error_m"], label="mean |error|")
    ax.plot(ts, m["sigma_m"], label="mean sigma")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("m")
    ax.legend(loc="upper left", fontsize="small")
    ax2 = ax.twinx()
    ax2.plot(ts, m["nees"], color="0.5", lw=0.8, label="mean NEES")
    ax2.axhline(2.0, color="0.5", ls=":", lw=0.8)
    ax2.set_ylabel("NEES (2 if consistent)")
    return ax


def animate_swarm(log, domain, *, frames: int = 40, nsigma: float = 2.0, size_in=(5.0, 5.0)):
    """A matplotlib animation of the robots (true positions) and their covariance ellipses.

    Returns ``(figure, animation)``; save the animation with a Pillow writer (GIF).
    """
    from matplotlib.animation import FuncAnimation

    from .axes import new_figure

    fig, ax = new_figure(size_in=size_in)
    plot_domain(domain, ax=ax, show_transmitters=False)
    times = unique_values(log, "t")
    picks = times[np.linspace(0, len(times) - 1, min(frames, len(times))).round().astype(int)]
    log = select(log, times=picks)
    dots = ax.plot([], [], "o", ms=3, color="tab:blue")[0]
    patches: list = []

    def draw(k):
        for p in patches:
            p.remove()
        patches.clear()
        sel = log["t"] == picks[k]
        truth = np.column_stack([log["true_x"][sel], log["true_y"][sel]]) if log.has_truth else log.means[sel]
        dots.set_data(truth[:, 0], truth[:, 1])
        for m, c in zip(log.means[sel], log.covariances[sel]):
            patches.append(ax.add_patch(_ellipse(m, c, nsigma=nsigma, edgecolor="tab:orange", lw=0.5)))
        ax.set_title(f"{domain.name}: t = {picks[k]:.0f} s")
        return [dots, *patches]

    return fig, FuncAnimation(fig, draw, frames=len(picks), blit=False)


def save_gif(anim, path, *, fps: int = 8, dpi: int = 60) -> None:
    """Write a matplotlib animation to ``path`` as a GIF (Pillow)."""
    from matplotlib.animation import PillowWriter

    anim.save(path, writer=PillowWriter(fps=fps), dpi=dpi)


def animate_exploration(result, domain, *, size_in=(9.0, 4.5)):
    """A matplotlib animation of an exploration's frames (:func:`swarmmap.explore.run.explore` with
    ``frames``): the robots over the domain beside robot 0's map (dark = occupied, grey = unobserved).

    Returns ``(figure, animation)``; save the animation with :func:`save_gif`.
    """
    from matplotlib.animation import FuncAnimation
    from matplotlib.figure import Figure

    if not result.frames:
        raise ValueError("the exploration kept no frames: run explore(..., frames=N)")
    fig = Figure(figsize=size_in, layout="constrained")
    ax, ax_map = fig.subplots(1, 2)
    plot_domain(domain, ax=ax, show_transmitters=False)
    grid = result.maps[0].grid
    t0, xy0, img0 = result.frames[0]
    dots = ax.plot(xy0[:, 0], xy0[:, 1], "o", ms=4, color="tab:red")[0]
    me = ax.plot(xy0[:1, 0], xy0[:1, 1], "o", ms=8, mfc="none", mec="tab:green", mew=1.5)[0]

    def shade(img):
        return np.where(img == 255, 0.5, img / 254.0)

    im = ax_map.imshow(shade(img0), origin="lower", extent=grid.bounds_m, cmap="gray", vmin=0, vmax=1,
                       interpolation="nearest")
    ax_map.set_aspect("equal")
    ax_map.set_title("robot 0's map (circled)")

    def draw(k):
        t, xy, img = result.frames[k]
        dots.set_data(xy[:, 0], xy[:, 1])
        me.set_data(xy[:1, 0], xy[:1, 1])
        im.set_data(shade(img))
        ax.set_title(f"{domain.name}: t = {t:.0f} s")
        return [dots, me, im]

    return fig, FuncAnimation(fig, draw, frames=len(result.frames), blit=False)


def scan_hits(scans, *, per_scan: int) -> tuple[np.ndarray, np.ndarray]:
    """The hit points (x, y) m of a Scans table, ``per_scan`` beams of each scan spread over it
    (no-returns and zero ranges left out)."""
    xs, ys = [np.zeros(0)], [np.zeros(0)]
    for k in range(len(scans)):
        r = scans.ranges[k]
        pick = np.linspace(0, len(r) - 1, min(per_scan, len(r))).astype(int)
        pick = pick[(r[pick] < scans["range_max"][k]) & (r[pick] > 0)]
        a = scans["theta"][k] + scans.angles(k)[pick]
        xs.append(scans["x"][k] + r[pick] * np.cos(a))
        ys.append(scans["y"][k] + r[pick] * np.sin(a))
    return np.concatenate(xs), np.concatenate(ys)


def plot_imported(log, scans=None, *, ax=None, title: str = "imported log", hits_per_scan: int = 30):
    """An imported log: every robot's path (m) and, where it has laser scans, a sample of their hit
    points (``hits_per_scan`` beams of each scan), the floor plan a reader recognises."""
    ax = ensure_axes(ax, size_in=(6.0, 6.0))
    if scans is not None and len(scans):
        ax.plot(*scan_hits(scans, per_scan=hits_per_scan), ",", color="0.4", label="laser hits")
    ids = np.unique(log["robot"])
    for k, rid in enumerate(ids):
        sel = log["robot"] == rid
        order = np.argsort(log["t"][sel], kind="stable")
        ax.plot(log["x"][sel][order], log["y"][sel][order], "-", color=f"C{k % 10}", lw=0.8,
                label=f"robot {rid}" if len(ids) <= 8 else ("robots" if k == 0 else None))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize="small")
    return ax
