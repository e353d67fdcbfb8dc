"""The report's panels of the other commands' runs: explorations, fields, chapter-3 features,
imported logs and their occupancy grids, and sweeps (the swarm and map panels and the pieces they
share are :mod:`swarmmap.viz.interactive`); each returns Bokeh models, as there.
"""
from __future__ import annotations

import numpy as np

from .interactive import TOOLS, curves_panel, draw_domain, finish_legend, map_figure, raster_layer


def exploration_panels(result, domain, *, lidar=None) -> dict:
    """The panels of an exploration: each robot's map (P of occupancy, observed cells) and their
    union over the true domain with the robots' final positions, with kept frames the robots, their
    scans (with ``lidar``, its LidarConfig) and robot 0's map over time
    (:func:`exploration_frames_panel`), and coverage and entropy against time."""
    maps = result.maps
    grid = maps[0].grid
    p = map_figure(domain.bounds_m, title="robots' maps (click a legend entry to show or hide it)")
    union_p, union_o = None, None
    for i, m in enumerate(maps):
        prob, obs = m.occupancy()
        union_o = obs if union_o is None else union_o | obs
        union_p = np.where(obs, prob, np.nan) if union_p is None else np.where(obs, np.fmax(union_p, prob), union_p)
        if i < 8:  # the first eight robots' own maps, hidden until asked for
            raster_layer(p, np.where(obs, 1 - prob, np.nan), grid, label=f"robot {i}", palette="Greys256", visible=False)
    raster_layer(p, 1 - union_p, grid, label="union (max P over robots)", palette="Greys256")
    draw_domain(p, domain)
    p.scatter(result.poses[:, 0], result.poses[:, 1], size=7, color="#d62728", legend_label="robots (end)")
    finish_legend(p)
    out = {"maps": p}
    if result.frames:
        out["over time"] = exploration_frames_panel(result, domain, lidar=lidar)
    t = result.times_s
    cov = {"union": result.coverage_union, "robot mean": result.coverage.mean(axis=1)}
    cov.update({f"robot {i}": result.coverage[:, i] for i in range(min(6, result.coverage.shape[1]))})
    return {**out, "coverage": curves_panel(t, cov, x_label="t (s)", y_label="coverage", title="coverage"),
            "entropy": curves_panel(t, {"robot mean": result.entropy_bits.mean(axis=1)}, x_label="t (s)",
                                    y_label="bits", title="map entropy")}


def _hits(frame_scan, lidar, *, beams: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """The hit points (x, y) m of every robot's scan in a kept frame, ``beams`` beams a scan at most."""
    _, poses, ranges = frame_scan
    pick = np.unique(np.linspace(0, ranges.shape[1] - 1, min(beams, ranges.shape[1])).round().astype(int))
    r = ranges[:, pick]
    a = poses[:, 2:3] + lidar.angles()[pick][None, :]
    hit = r < lidar.range_max_m
    x, y = poses[:, :1] + r * np.cos(a), poses[:, 1:2] + r * np.sin(a)
    return x[hit].astype(np.float32), y[hit].astype(np.float32)


def exploration_frames_panel(result, domain, *, lidar=None, max_px: int = 120):
    """An exploration's kept frames (:func:`~swarmmap.explore.run.explore` with ``frames``) behind a
    slider: the robots over the domain, with ``lidar`` (its LidarConfig) the hits of their last
    scans, beside robot 0's map at that time (every cell, or every k-th so that neither side exceeds
    ``max_px``; black occupied, white free, blue-grey unobserved)."""
    from bokeh.layouts import column, row
    from bokeh.models import ColumnDataSource, CustomJS, LinearColorMapper, Slider

    grid = result.maps[0].grid
    step = max(1, -(-max(grid.shape) // max_px))
    times = [float(t) for t, _, _ in result.frames]
    every = ColumnDataSource({"x": [xy[:, 0].astype(np.float32) for _, xy, _ in result.frames],
                              "y": [xy[:, 1].astype(np.float32) for _, xy, _ in result.frames],
                              "image": [np.ascontiguousarray(img[::step, ::step]) for _, _, img in result.frames]},
                             name="explore_frames")
    hits = [_hits(f, lidar) for f in result.frame_scans] if lidar is not None and result.frame_scans else []
    if hits:
        every.data.update(hx=[h[0] for h in hits], hy=[h[1] for h in hits])
    last = len(times) - 1
    robots = ColumnDataSource({"x": every.data["x"][last], "y": every.data["y"][last]}, name="explore_now")
    image = ColumnDataSource({"image": [every.data["image"][last]]}, name="explore_map_now")
    left = map_figure(domain.bounds_m, title=f"t = {times[last]:.0f} s", width=360)
    draw_domain(left, domain)
    scans = ColumnDataSource({"x": hits[last][0], "y": hits[last][1]} if hits else {"x": [], "y": []})
    if hits:
        left.scatter("x", "y", source=scans, size=2, color="#1f77b4", legend_label="scan hits")
    left.scatter("x", "y", source=robots, size=6, color="#d62728", legend_label="robots")
    me = ColumnDataSource({"x": robots.data["x"][:1], "y": robots.data["y"][:1]})
    left.scatter("x", "y", source=me, size=12, fill_alpha=0, line_color="#2ca02c", line_width=2,
                 legend_label="robot 0")
    finish_legend(left)
    right = map_figure(grid.bounds_m, title="robot 0's map", width=360)
    (ny, nx), (dx, dy), (x0, y0) = grid.shape, grid.cell_m, grid.origin_m
    palette = [f"#{v:02x}{v:02x}{v:02x}" for v in range(255)] + ["#c8d0dc"]  # 254 (1 - P) observed, 255 not
    right.image("image", source=image, x=x0, y=y0, dw=nx * dx, dh=ny * dy,
                color_mapper=LinearColorMapper(palette=palette, low=0, high=255))
    slider = Slider(start=0, end=max(last, 1), value=last, step=1, title="kept frame", width=760,
                    disabled=last == 0, name="explore_time")
    slider.js_on_change("value", CustomJS(args=dict(every=every, robots=robots, me=me, scans=scans, image=image,
                                                    times=times, title=left.title), code="""
        const k = cb_obj.value, x = every.data.x[k], y = every.data.y[k];
        robots.data = {x: x, y: y};
        if (every.data.hx) scans.data = {x: every.data.hx[k], y: every.data.hy[k]};
        me.data = {x: x.slice(0, 1), y: y.slice(0, 1)};
        image.data = {image: [every.data.image[k]]};
        title.text = `t = ${times[k].toFixed(0)} s`;"""))
    return column(row(left, right), slider)


def field_panels(result, *, frames: int = 20) -> dict:
    """The panels of a field estimate: the true field (where known) and the one the reconstruction
    gives at the sensor nodes, at a time over the horizon chosen with a slider (``frames`` times,
    :meth:`~swarmmap.field.experiment.FieldEstimate.over_time`; values on hover), and the solver's
    relative residual per iteration."""
    from bokeh.layouts import column, row
    from bokeh.models import ColumnDataSource, CustomJS, LinearColorMapper, Slider
    from bokeh.plotting import figure

    pos = np.asarray(result.network.positions, float)
    times, truth, est = result.over_time(frames=frames)
    shown = est if truth is None else np.concatenate([truth, est])
    mapper = LinearColorMapper(palette="Viridis256", low=float(shown.min()), high=float(shown.max()))
    every = ColumnDataSource({"est": list(est.astype(np.float32)),
                              **({"truth": list(truth.astype(np.float32))} if truth is not None else {})},
                             name="field_frames")
    now = ColumnDataSource(dict(x=pos[:, 0], y=pos[:, 1], est=est[0],
                                **({"truth": truth[0], "err": est[0] - truth[0]} if truth is not None else {})),
                           name="field_now")
    tips = [("estimate", "@est{0.000}")] + ([("true", "@truth{0.000}"), ("error", "@err{0.000}")] if truth is not None else [])
    panels = []
    for col, title in (("truth", "true field"), ("est", "reconstruction")) if truth is not None else (("est", "reconstruction"),):
        p = figure(title=f"{title}, t = 0 s", width=380, height=380, match_aspect=True, tools=TOOLS + ",hover",
                   tooltips=tips)
        p.scatter("x", "y", source=now, size=6, line_color=None, fill_color={"field": col, "transform": mapper})
        panels.append(p)
    slider = Slider(start=0, end=len(times) - 1, value=0, step=1, title="time frame", width=760, name="field_time")
    slider.js_on_change("value", CustomJS(args=dict(every=every, now=now, times=times.tolist(),
                                                    titles=[p.title for p in panels]), code="""
        const k = cb_obj.value, d = {...now.data};
        d.est = every.data.est[k];
        if (every.data.truth) { d.truth = every.data.truth[k]; d.err = d.est.map((v, i) => v - d.truth[i]); }
        now.data = d;
        for (const t of titles) t.text = t.text.replace(/t = [0-9.]+ s/, `t = ${times[k].toFixed(1)} s`);"""))
    res = np.asarray(result.reconstruction.residuals, float)
    return {"field": column(row(*panels), slider),
            "residual": curves_panel(np.arange(len(res)), {"relative residual": res}, x_label="iteration",
                                     y_label="residual", title="solver residual", log_y=bool((res > 0).all()))}


def sweep_panel(rows: list[dict], *, x: str, y: str, hue: str | None = None, facet: str | None = None):
    """One ``[[plot]]`` of a sweep: every trial's ``y`` against ``x`` (columns of its records), one
    colour per ``hue`` value, the per-x mean joined; a trial's point shows its keys on hover and
    opens its record (``trials/<trial>.json``) on a click. ``facet`` goes into the hover. None
    where ``y`` is a curve (those stay PNG figures)."""
    from bokeh.models import ColumnDataSource, HoverTool, OpenURL, TapTool
    from bokeh.palettes import Category10_10
    from bokeh.plotting import figure

    rows = [r for r in rows if r.get(y) is not None and r.get(x) is not None]
    if not rows or isinstance(rows[0][y], (list, np.ndarray)) or isinstance(rows[0][x], (list, np.ndarray)):
        return None
    named = isinstance(rows[0][x], str)
    xs = list(dict.fromkeys(str(r[x]) for r in rows)) if named else None
    short = lambda k: k.split(".", 1)[-1]  # noqa: E731 (the column names without their table)
    p = figure(title=f"{short(y)} against {short(x)}: one point per trial (click one for its record)", width=620,
               height=360, tools=TOOLS + ",tap", x_axis_label=short(x), y_axis_label=short(y),
               **({"x_range": xs} if named else {}))
    for k, g in enumerate(sorted({r.get(hue) for r in rows}, key=str) if hue else [None]):
        sub = [r for r in rows if hue is None or r.get(hue) == g]
        data = dict(x=[str(r[x]) if named else float(r[x]) for r in sub], y=[float(r[y]) for r in sub],
                    trial=[str(r.get("trial")) for r in sub], facet=[str(r.get(facet, "")) for r in sub])
        label = f"{short(hue)} = {g}" if hue else "trials"
        p.scatter("x", "y", source=ColumnDataSource(data), size=7, color=Category10_10[k % 10], legend_label=label)
        at = list(dict.fromkeys(data["x"])) if named else sorted(set(data["x"]))
        means = [float(np.mean([v for u, v in zip(data["x"], data["y"]) if u == a])) for a in at]
        p.line(at, means, color=Category10_10[k % 10], legend_label=label)
    p.add_tools(HoverTool(tooltips=[("trial", "@trial"), (short(x), "@x"), (short(y), "@y{0.[0000]}")]
                          + ([(short(facet), "@facet")] if facet else [])))
    p.select(type=TapTool).callback = OpenURL(url="trials/@trial.json")
    finish_legend(p)
    return p


def feature_panels(result) -> dict:
    """The panels of a chapter-3 feature map (:class:`~swarmmap.pde.experiment.FeatureMap`): the true
    feature, the estimate K and the indicator as layers over the square, and the objective per
    iteration."""
    from ..grid import GridGeometry

    K, size = result.inversion.K, float(result.size_m)
    grid = GridGeometry((0.0, 0.0), (size / K.shape[1], size / K.shape[0]), K.shape)
    p = map_figure((0.0, size, 0.0, size), title="feature (click a legend entry to show or hide it)")
    raster_layer(p, K, grid, label="estimated K")
    raster_layer(p, np.asarray(result.truth, float), grid, label="true feature", visible=False)
    raster_layer(p, np.where(result.indicator.K, 1.0, np.nan), grid, label="indicator", palette=["#d62728"], alpha=0.5,
           visible=False)
    finish_legend(p)
    history = np.asarray(result.inversion.history, float)
    return {"feature": p, "objective": curves_panel(np.arange(len(history)), {"J / J0": history / history[0]},
                                                    x_label="iteration", y_label="J / J0", title="objective",
                                                    log_y=bool((history > 0).all()))}


def draw_paths(p, log, *, points: int = 2000) -> None:
    """Every robot's path of ``log`` (at most ``points`` points each, evenly spread), one legend entry."""
    xs, ys = [], []
    for rid in np.unique(log["robot"]):
        sel = np.flatnonzero(log["robot"] == rid)
        sel = sel[np.argsort(log["t"][sel], kind="stable")]
        sel = sel[np.unique(np.linspace(0, len(sel) - 1, min(points, len(sel))).round().astype(int))]
        xs.append(log["x"][sel].tolist())
        ys.append(log["y"][sel].tolist())
    p.multi_line(xs, ys, color="#1f77b4", line_width=1, legend_label=f"paths ({len(xs)} robots)")


def import_panels(log, scans=None, *, hits: int = 20000) -> dict:
    """The panel of an imported log: every robot's path and, where it has laser scans, up to
    ``hits`` of their hit points spread over the scans (the floor plan a reader recognises)."""
    from .swarm import scan_hits

    x, y = np.asarray(log["x"], float), np.asarray(log["y"], float)
    pts = [(x.min(), x.max(), y.min(), y.max())]
    hx = hy = np.zeros(0)
    if scans is not None and len(scans):
        hx, hy = scan_hits(scans, per_scan=max(1, hits // len(scans)))
        if len(hx):
            pts.append((hx.min(), hx.max(), hy.min(), hy.max()))
    lo = np.min([q[::2] for q in pts], axis=0)
    hi = np.max([q[1::2] for q in pts], axis=0)
    pad = 0.03 * float(max(hi - lo)) + 1e-3
    p = map_figure((lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad), title="the log (click a legend entry to "
                    "show or hide it)", width=560)
    if len(hx):
        p.scatter(hx.astype(np.float32), hy.astype(np.float32), size=1.5, color="#555555", legend_label="laser hits")
    draw_paths(p, log)
    finish_legend(p)
    return {"log": p}


def occupancy_panel(p_occupied, observed, grid, *, threshold: float, log=None):
    """An occupancy grid of a log's scans: 1 - P in grey where observed (unobserved transparent), the
    cells at or above ``threshold`` as a layer of their own, and the robots' paths of ``log``."""
    p = map_figure(grid.bounds_m, title="occupancy (click a legend entry to show or hide it)", width=560)
    raster_layer(p, np.where(observed, 1.0 - p_occupied, np.nan), grid, label="1 - P (observed cells)", palette="Greys256")
    raster_layer(p, np.where(observed & (p_occupied >= threshold), 1.0, np.nan), grid, label=f"occupied (P >= {threshold:g})",
           palette=["#d62728"], visible=False, alpha=0.8)
    if log is not None:
        draw_paths(p, log)
    finish_legend(p)
    return p

