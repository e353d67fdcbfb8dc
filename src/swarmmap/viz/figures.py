"""The figures of each command's run, by file name: what a run directory's ``figures/`` holds."""
from __future__ import annotations

import numpy as np

from .axes import new_figure
from .domain import plot_domain
from .field import plot_energy, plot_field_reconstruction, plot_gramian_curves, plot_residuals
from .maps import plot_agvd, plot_barcode, plot_free_probability, plot_metric_map, plot_segmentation
from .pde import plot_active_fraction, plot_feature_estimate
from .swarm import plot_error_growth, plot_trajectories


def domain_figure(domain, *, title: str | None = None):
    """The domain alone (obstacles and transmitters)."""
    fig, ax = new_figure()
    plot_domain(domain, ax=ax, title=title)
    return fig


def simulation_figures(log, domain, *, show_transmitters: bool = False) -> dict:
    """``trajectories.png`` and ``localization_error.png`` of a simulated PoseLog."""
    fig, ax = new_figure()
    plot_trajectories(log, domain, ax=ax, show_transmitters=show_transmitters)
    err, ax2 = new_figure(size_in=(6.0, 3.5))
    plot_error_growth(log, ax=ax2)
    return {"trajectories.png": fig, "localization_error.png": err}


def map_figures(maps) -> dict:
    """The figures of a :class:`~swarmmap.maps.stage.MapResult`: p_f, and for each map made its barcode,
    segmentation, roadmap, metric map and Rips barcode."""
    grid, pers = maps.grid, maps.persistence
    out = {}
    fig, ax = new_figure(size_in=(5.6, 5.0))
    plot_free_probability(maps.evidence.p_free, grid, ax=ax)
    out["free_probability.png"] = fig
    if maps.roadmap is not None:
        fig, ax = new_figure(size_in=(6.0, 4.0))
        c = maps.count
        plot_barcode(pers, ax=ax, count=c, title=f"barcode: b0 = {c.betti0}, b1 = {c.betti1} ({c.rule} rule, "
                     f"margin {c.margin:.2f})")
        out["barcode.png"] = fig
        fig, ax = new_figure()
        plot_segmentation(maps.segmentation, grid, ax=ax)
        out["segmentation.png"] = fig
        fig, ax = new_figure()
        plot_agvd(maps.agvd, maps.roadmap, maps.occupied, grid, ax=ax)
        out["agvd.png"] = fig
    if maps.metric is not None:
        axes = plot_metric_map(maps.occupied, grid, truth=maps.truth, threshold=maps.threshold)
        out["metric_map.png"] = axes[0].figure
    if maps.rips is not None:
        fig, ax = new_figure(size_in=(6.0, 4.0))
        c, by_distance = maps.rips_count, maps.config.rips_construction != "p_f"
        plot_barcode(maps.rips, ax=ax, count=c, xlabel="scale (m)" if by_distance else "delta = 1 - alpha",
                     title=f"{maps.config.rips_complex if by_distance else 'p_f-filtered'} barcode on "
                     f"{len(maps.landmarks)} landmarks: b0 = {c.betti0}, b1 = {c.betti1} (margin {c.margin:.2f})")
        out["rips_barcode.png"] = fig
    return out


def route_figure(saved, route, corridor=None):
    """A route (:class:`~swarmmap.maps.plan.Route`) on a run's roadmap (:class:`~swarmmap.io.runfiles.SavedMaps`),
    with its clearance ``corridor`` (bool (ny, nx)) shaded."""
    from ..maps.roadmap import AGVD

    vd = AGVD(grid=saved.grid, cells=saved.agvd_cells, labels=saved.labels, clearance_m=saved.clearance_m)
    fig, ax = new_figure()
    if corridor is not None:
        ax.imshow(np.where(corridor, 1.0, np.nan), origin="lower", extent=saved.grid.bounds_m, cmap="Greens",
                  vmin=0, vmax=2, alpha=0.6, interpolation="nearest", zorder=2)
    plot_agvd(vd, saved.roadmap, saved.occupied, saved.grid, ax=ax, route=route,
              title=f"{route.mode} route, clearance {route.clearance_requested_m:.2f} m")
    return fig


def feature_figures(result) -> dict:
    """``feature.png``, ``objective.png`` and ``active_fraction.png`` of a
    :class:`~swarmmap.pde.experiment.FeatureMap`."""
    inv, ind, model = result.inversion, result.indicator, result.model
    deps = model.deps
    starts = np.array([d.start_m for d in deps])
    vels = np.array([d.velocity_mps for d in deps])
    axes = plot_feature_estimate(inv.K, result.truth, result.size_m, starts, vels * result.config.duration_s / 4,
                                 used=inv.used, indicator=ind.K,
                                 threshold=ind.threshold if ind.source is None else None)
    out = {"feature.png": axes[0].figure}
    fig, ax = new_figure(size_in=(5.5, 3.5))
    plot_residuals(inv.history / inv.history[0], ax=ax, title="objective / initial objective")
    ax.set_ylabel("J / J0")
    out["objective.png"] = fig
    i = inv.used[0]
    G, _ = model.forward(inv.K.ravel(), i)
    fig, ax = new_figure(size_in=(5.5, 3.5))
    plot_active_fraction(model.times, G, deps[i].times, deps[i].g, ax=ax, title=f"deployment {i}")
    out["active_fraction.png"] = fig
    return out


def field_figures(result) -> dict:
    """``field.png`` and ``residuals.png`` of a :class:`~swarmmap.field.experiment.FieldEstimate`."""
    axes = plot_field_reconstruction(result.network.positions, result.x_true, result.reconstruction.x0,
                                     result.accessible, region=result.config.region)
    fig, ax = new_figure(size_in=(5.5, 3.5))
    plot_residuals(result.reconstruction.residuals, ax=ax, title=f"{result.config.solver}: relative residual")
    return {"field.png": axes[0].figure, "residuals.png": fig}


def field_analysis_figures(curves: dict, energy: dict) -> dict:
    """Figs. 8.5-8.6: ``gramian_trace.png`` and ``laplacian_energy.png``."""
    axes = plot_gramian_curves(curves)
    fig, ax = new_figure(size_in=(5.5, 3.8))
    plot_energy(energy, ax=ax)
    return {"gramian_trace.png": axes[0].figure, "laplacian_energy.png": fig}


def exploration_figures(result, domain, persistence=None) -> dict:
    """The figures of an exploration: the swarm over the domain, four robots' maps, coverage and
    entropy against time, the consensus norms (Fig. 7.11a) and the map's barcode."""
    from .axes import map_frame

    out = {}
    fig, ax = new_figure()
    plot_domain(domain, ax=ax, show_transmitters=False, title=f"{domain.name}: {len(result.maps)} robots")
    ax.plot(result.poses[:, 0], result.poses[:, 1], "o", color="tab:red", ms=4)
    out["swarm.png"] = fig
    from matplotlib.figure import Figure

    k = min(4, len(result.maps))
    fig = Figure(figsize=(3.2 * k, 3.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, k))
    for i, ax in enumerate(axes):
        p, obs = result.maps[i].occupancy()
        grid = result.maps[i].grid
        ax.imshow(np.where(obs, 1 - p, np.nan), origin="lower", extent=grid.bounds_m, cmap="gray", vmin=0, vmax=1,
                  interpolation="nearest")
        map_frame(ax, grid, f"robot {i}")
    out["maps.png"] = fig
    fig = Figure(figsize=(10.0, 3.5), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    a1.plot(result.times_s, result.coverage, lw=0.8)
    a1.plot(result.times_s, result.coverage_union, "k-", lw=2, label="swarm (union)")
    a1.set_xlabel("t (s)")
    a1.set_ylabel("coverage")
    a1.legend(fontsize="small")
    a2.plot(result.times_s, result.entropy_bits, lw=0.8)
    a2.set_xlabel("t (s)")
    a2.set_ylabel("map entropy (bits)")
    out["coverage_entropy.png"] = fig
    fig, ax = new_figure(size_in=(5.0, 3.5))
    ax.plot(np.arange(len(result.maps)), result.consensus_spread(), "o")
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("robot")
    ax.set_ylabel("normalised 2-norm of P")
    ax.set_title("consensus (Fig. 7.11a)")
    out["consensus.png"] = fig
    if persistence is not None:
        fig, ax = new_figure(size_in=(6.0, 4.0))
        plot_barcode(persistence, ax=ax, title="barcode of robot 0's map", xlabel="P of occupancy")
        out["barcode.png"] = fig
    return out


def _summary_stat(vals: list[np.ndarray], stat: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(middle, lower error, upper error) of each array: mean and 1.96 standard errors, or median
    and the 25/75 % quantiles."""
    if stat == "median-iqr":
        mid = np.array([np.median(v) for v in vals])
        return mid, mid - np.array([np.quantile(v, 0.25) for v in vals]), np.array([np.quantile(v, 0.75) for v in vals]) - mid
    mid = np.array([v.mean() for v in vals])
    half = np.array([1.96 * v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else 0.0 for v in vals])
    return mid, half, half


def sweep_figure(rows: list[dict], *, x: str, y: str, hue: str | None = None, facet: str | None = None,
                 stat: str = "mean-ci95"):
    """A summary number ``y`` against a swept key ``x`` over a sweep's trials (``swarmmap sweep plot``):
    per x the mean with its 95 % confidence interval (1.96 standard errors) or the median with the
    25/75 % quantiles, one line per value of ``hue``, one panel per value of ``facet``. Where ``y``
    is a curve (a list per trial, such as ``explore.series.entropy_bits``) and ``x`` the curve's
    abscissa (``explore.series.t_s``), the statistic is taken at each point across the trials, with
    a shaded band (Figs. 7.8-7.9)."""
    panels = sorted({r.get(facet) for r in rows}, key=str) if facet else [None]
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.6 * len(panels) + 1.4, 4.0), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    groups = sorted({r.get(hue) for r in rows}, key=str) if hue else [None]
    for ax, panel in zip(axes, panels):
        for k, g in enumerate(groups):
            sub = [r for r in rows if (hue is None or r.get(hue) == g) and (facet is None or r.get(facet) == panel)
                   and r.get(y) is not None]
            if not sub:
                continue
            label = f"{hue.split('.', 1)[-1]} = {g}" if hue else None
            if isinstance(sub[0][y], (list, np.ndarray)):  # curves: the statistic at each point
                n = min(len(r[y]) for r in sub)
                xs = np.asarray(sub[0][x], float)[:n] if isinstance(sub[0][x], (list, np.ndarray)) else np.arange(n)
                mid, lo, hi = _summary_stat(list(np.array([r[y][:n] for r in sub], float).T), stat)
                ax.plot(xs, mid, color=f"C{k}", label=label)
                ax.fill_between(xs, mid - lo, mid + hi, color=f"C{k}", alpha=0.2, lw=0)
                continue
            named = isinstance(sub[0][x], str)  # categories (domains) in the sweep's order, unjoined
            xs = list(dict.fromkeys(r[x] for r in sub)) if named else sorted({r[x] for r in sub})
            mid, lo, hi = _summary_stat([np.array([r[y] for r in sub if r[x] == v], float) for v in xs], stat)
            ax.errorbar(xs, mid, yerr=[lo, hi], marker="o", ms=4, capsize=3, color=f"C{k}", label=label,
                        ls="none" if named else "-")
            if named:
                ax.tick_params(axis="x", labelrotation=20)
        ax.set_xlabel(x.split(".", 1)[-1])
        ax.set_ylabel(y.split(".", 1)[-1])
        ax.set_title((f"{facet.split('.', 1)[-1]} = {panel}: " if facet else "")
                     + ("mean, 95 % CI" if stat == "mean-ci95" else "median, 25-75 %")
                     + f", {sum(facet is None or r.get(facet) == panel for r in rows)} trials", fontsize="small")
        if hue:
            ax.legend(fontsize="small")
    return fig


def tradeoff_figure(groups: dict, *, x_label: str, panels: dict, log_x: bool = True):
    """What a budget buys: per group ({label: {"x": (k,) medians, "x_q": (2, k) 25/75 % quantiles,
    "notes": k labels, name: (medians, quantiles) for each y of ``panels``}}), the medians of each y
    against x joined in order, whiskers over the quartiles and each point labelled (a broadcast
    range, say). ``panels``: {name: y axis label}, one panel each."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.2 * len(panels), 4.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(panels)))
    for ax, (name, y_label) in zip(axes, panels.items()):
        for k, (label, g) in enumerate(groups.items()):
            x, (y, yq) = np.asarray(g["x"]), g[name]
            ax.errorbar(x, y, xerr=np.abs(np.asarray(g["x_q"]) - x), yerr=np.abs(np.asarray(yq) - y), marker="o",
                        ms=4, capsize=2, color=f"C{k}", label=label, lw=1.2)
            for xi, yi, note in zip(x, y, g["notes"]):
                ax.annotate(note, (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=7, color=f"C{k}")
        if log_x:
            ax.set_xscale("log")
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize="small")
    return fig
