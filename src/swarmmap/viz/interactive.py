"""The interactive panels of ``report.html``, by name: what each command's run shows in a browser.

Made with Bokeh (standalone documents whose scripts and data go inline into the page, see
:mod:`swarmmap.io.report`): it measured smaller and faster to load than Plotly for the same page
(``benchmarks/bench_report.py``). Map layers are toggled by clicking their legend entries; the only
JavaScript written here is the time slider's callback, which shows one recorded frame of arrays
shipped once. Each ``*_panels`` function mirrors the ``*_figures`` function of
:mod:`swarmmap.viz.figures` of the same run and returns ``{title: Bokeh model}``.
"""
from __future__ import annotations

import json

import numpy as np

_TOOLS = "pan,wheel_zoom,box_zoom,reset,save"


def _map_figure(bounds_m, *, title: str, width: int = 420):
    """An empty figure over ``bounds_m`` (xmin, xmax, ymin, ymax), metres, a metre as long across as
    up: its plot area ``width`` pixels wide (at most 640 high; the legend and axes outside it)."""
    from bokeh.plotting import figure

    xmin, xmax, ymin, ymax = bounds_m
    ratio = (ymax - ymin) / max(xmax - xmin, 1e-9)
    width = int(min(width, 640 / ratio))
    p = figure(title=title, frame_width=width, frame_height=int(round(width * ratio)), tools=_TOOLS,
               x_range=(xmin, xmax), y_range=(ymin, ymax), x_axis_label="x (m)", y_axis_label="y (m)")
    p.grid.visible = False
    return p


def _finish_legend(p) -> None:
    """Legend beside the plot; a click on an entry hides or shows its layer."""
    if p.legend:
        p.legend.click_policy = "hide"
        p.legend.label_text_font_size = "9pt"
        p.add_layout(p.legend[0], "right")


def _layer(p, image, grid, *, label: str, palette="Viridis256", low=0.0, high=1.0, visible=True, alpha=1.0):
    """One raster layer (ny, nx) over ``grid`` (NaN transparent), toggled from the legend."""
    from bokeh.models import LinearColorMapper

    (ny, nx), (dx, dy), (x0, y0) = grid.shape, grid.cell_m, grid.origin_m
    mapper = LinearColorMapper(palette=palette, low=low, high=high, nan_color="rgba(0,0,0,0)")
    r = p.image(image=[np.asarray(image, np.float32)], x=x0, y=y0, dw=nx * dx, dh=ny * dy, color_mapper=mapper,
                legend_label=label, global_alpha=alpha)
    r.visible = visible
    return r


def _domain(p, domain, *, label: str = "true domain") -> None:
    """The true domain's obstacles (polygons, discs or bitmap) as outlines, from the legend."""
    if domain.polygons:
        p.patches([list(np.asarray(q)[:, 0]) for q in domain.polygons], [list(np.asarray(q)[:, 1]) for q in domain.polygons],
                  fill_color="#555555", fill_alpha=0.25, line_color="black", legend_label=label)
    if domain.circles:
        c = np.asarray(domain.circles, float)
        p.circle(c[:, 0], c[:, 1], radius=c[:, 2], fill_color="#555555", fill_alpha=0.25, line_color="black",
                 legend_label=label)
    if domain.bitmap is not None:
        grid, occ = domain.bitmap
        _layer(p, np.where(occ, 1.0, np.nan), grid, label=label, palette=["#555555"], alpha=0.5)
    xmin, xmax, ymin, ymax = domain.bounds_m
    p.line([xmin, xmax, xmax, xmin, xmin], [ymin, ymin, ymax, ymax, ymin], color="black", line_width=1.5)


def _ellipses(cxx, cxy, cyy, *, nsigma: float = 2.0):
    """Width, height (m) and angle (rad) of the ``nsigma`` ellipses of 2 x 2 covariances (m^2)."""
    half, mean = 0.5 * (cxx - cyy), 0.5 * (cxx + cyy)
    r = np.hypot(half, cxy)
    major, minor = np.sqrt(np.clip(mean + r, 0, None)), np.sqrt(np.clip(mean - r, 0, None))
    return 2 * nsigma * major, 2 * nsigma * minor, 0.5 * np.arctan2(2 * cxy, cxx - cyy)


def recorded_frames(log, count: int) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Up to ``count`` recorded times spread over the log: (times s, the rows at them concatenated
    frame after frame, the offsets (count + 1) of each frame's rows)."""
    from ..poselog import unique_values

    ts = unique_values(log, "t")
    times = ts[np.unique(np.linspace(0, len(ts) - 1, min(count, len(ts))).round().astype(int))]
    names = ["t", "x", "y"] + (["cxx", "cxy", "cyy"] if log.has_covariance else []) + \
        (["true_x", "true_y"] if log.has_truth else [])
    parts = {k: [] for k in names}
    for c in log.chunks(columns=names):
        keep = np.isin(c["t"], times)
        for k in names:
            parts[k].append(np.asarray(c[k])[keep])
    rows = {k: np.concatenate(v) for k, v in parts.items()}
    order = np.argsort(rows["t"], kind="stable")
    rows = {k: v[order] for k, v in rows.items()}
    return times, rows, np.searchsorted(rows["t"], times, side="left").tolist() + [len(order)]


def swarm_panel(log, domain, *, frames: int = 60, nsigma: float = 2.0):
    """The robots over the domain at a recorded time chosen with a slider: true positions (dots),
    estimates (crosses) and their ``nsigma`` covariance ellipses, ``frames`` times at most."""
    from bokeh.layouts import column
    from bokeh.models import ColumnDataSource, CustomJS, Slider

    times, rows, offsets = recorded_frames(log, frames)
    data = {"x": rows["x"].astype(np.float32), "y": rows["y"].astype(np.float32)}
    if "cxx" in rows:
        w, h, a = _ellipses(rows["cxx"], rows["cxy"], rows["cyy"], nsigma=nsigma)
        data.update(w=w.astype(np.float32), h=h.astype(np.float32), a=a.astype(np.float32))
    if "true_x" in rows:
        data.update(tx=rows["true_x"].astype(np.float32), ty=rows["true_y"].astype(np.float32))
    every = ColumnDataSource(data, name="swarm_frames")
    last = len(times) - 1
    now = ColumnDataSource({k: v[offsets[last]:offsets[last + 1]] for k, v in data.items()}, name="swarm_now")
    p = _map_figure(domain.bounds_m, title=f"t = {times[last]:.1f} s")
    _domain(p, domain)
    if "w" in data:
        p.ellipse("x", "y", "w", "h", angle="a", source=now, fill_alpha=0.0, line_color="#1f77b4", line_alpha=0.6,
                  legend_label=f"{nsigma:g}-sigma ellipse")
    p.scatter("x", "y", source=now, marker="x", size=7, color="#1f77b4", legend_label="estimate")
    if "tx" in data:
        p.scatter("tx", "ty", source=now, size=5, color="#d62728", legend_label="true position")
    _finish_legend(p)
    slider = Slider(start=0, end=max(last, 1), value=last, step=1, title="recorded frame", width=520,
                    disabled=last == 0, name="time")
    slider.js_on_change("value", CustomJS(args=dict(every=every, now=now, offsets=offsets, times=times.tolist(),
                                                    title=p.title), code="""
        const k = cb_obj.value, a = offsets[k], b = offsets[k + 1], d = {};
        for (const name of Object.keys(every.data)) d[name] = every.data[name].slice(a, b);
        now.data = d;
        title.text = `t = ${times[k].toFixed(1)} s`;"""))
    return column(p, slider)


def curves_panel(x, series: dict, *, x_label: str, y_label: str, title: str = "", log_y: bool = False,
                 width: int = 560, height: int = 300):
    """Lines of ``series`` ({label: values}) against ``x``, hover showing values, legend toggling."""
    from bokeh.models import HoverTool
    from bokeh.palettes import Category10_10
    from bokeh.plotting import figure

    p = figure(title=title, width=width, height=height, tools=_TOOLS, x_axis_label=x_label, y_axis_label=y_label,
               y_axis_type="log" if log_y else "linear")
    for k, (label, y) in enumerate(series.items()):
        p.line(np.asarray(x, float), np.asarray(y, float), legend_label=label, color=Category10_10[k % 10],
               line_width=2 if k == 0 else 1.2)
    p.add_tools(HoverTool(tooltips=[(x_label, "@x{0.[00]}"), (y_label, "@y{0.[0000]}")], mode="vline"))
    _finish_legend(p)
    return p


def barcode_panel(persistence, count=None, *, x_label: str = "delta = 1 - alpha"):
    """H0 and H1 bars, the counted ones bold (``count``, a FeatureCount), the threshold dashed;
    bars alive at the range's end drawn to it."""
    from bokeh.models import ColumnDataSource, HoverTool, Span
    from bokeh.plotting import figure

    lo, hi = persistence.range_
    p = figure(title="barcode", width=560, height=300, tools=_TOOLS, x_axis_label=x_label, y_axis_label="bar")
    y = 0
    for dim, color in ((0, "#1f77b4"), (1, "#d62728")):
        bars = persistence.bars(dim)
        order = np.argsort(bars[:, 0], kind="stable")
        b, d = bars[order, 0], bars[order, 1]
        kept = count.counted[dim][order] if count is not None else ~np.isfinite(d)
        rows = y + np.arange(len(b))
        src = ColumnDataSource(dict(y=rows, b=b, d=np.where(np.isfinite(d), d, hi), kept=kept.astype(int)))
        for sel, width, alpha, what in ((~kept, 1, 0.35, "not counted"), (kept, 3, 1.0, "counted")):
            if sel.any():
                sub = ColumnDataSource({k: np.asarray(v)[sel] for k, v in src.data.items()})
                p.segment("b", "y", "d", "y", source=sub, line_width=width, line_alpha=alpha, color=color,
                          legend_label=f"H{dim} {what} ({int(sel.sum())})")
        y += len(b) + 2
    delta = count.delta_opt if count is not None else persistence.delta_opt
    p.add_layout(Span(location=delta, dimension="height", line_dash="dashed", line_color="#444444"))
    p.add_tools(HoverTool(tooltips=[("birth", "@b{0.000}"), ("death", "@d{0.000}")]))
    _finish_legend(p)
    return p


def _roadmap(p, graph, *, label: str = "roadmap") -> None:
    """A roadmap's edges along their paths and its nodes, toggled from the legend."""
    xs, ys = [], []
    for _, _, e in graph.edges(data=True):
        path = np.asarray(json.loads(e["path"]), float) if "path" in e else None
        if path is not None and len(path):
            xs.append(path[:, 0].tolist())
            ys.append(path[:, 1].tolist())
    if xs:
        p.multi_line(xs, ys, color="#ff7f0e", line_width=2, legend_label=label)
    nodes = [(float(v["x"]), float(v["y"])) for _, v in graph.nodes(data=True)]
    if nodes:
        p.scatter(*np.array(nodes).T, size=8, color="#ff7f0e", line_color="black", legend_label=label)


def map_layers_panel(grid, p_free, *, occupied, threshold: float | None = None, labels=None, truth=None, agvd_cells=None,
                     roadmap=None, domain=None, route=None):
    """A run's map layers over the true ``domain``, toggled from the legend: p_f (ny, nx), the cells
    ``occupied`` (at the count's ``threshold`` where given), the segmentation ``labels``, the true occupancy
    raster, the AGVD cells and ``roadmap`` (networkx, nodes with x, y in m) and a planned ``route``
    (k, 2) m; the optional ones where given."""
    bounds = domain.bounds_m if domain is not None else grid.bounds_m
    p = _map_figure(bounds, title="maps (click a legend entry to show or hide it)")
    _layer(p, p_free, grid, label="p_f (free probability)")
    _layer(p, np.where(occupied, 1.0, np.nan), grid,
           label="occupied cells" if threshold is None else f"occupied at threshold {threshold:.2f}",
           palette=["#222222"], visible=False, alpha=0.7)
    if labels is not None and labels.max() > 0:
        _layer(p, np.where(labels > 0, labels % 10, np.nan), grid, label=f"segmentation ({int(labels.max())})",
               palette="Category10_10", low=0, high=9, visible=False, alpha=0.7)
    if truth is not None:
        _layer(p, np.where(truth, 1.0, np.nan), grid, label="true occupancy (raster)", palette=["#d62728"],
               visible=False, alpha=0.4)
    if domain is not None:
        _domain(p, domain)
    if agvd_cells is not None:
        _layer(p, np.where(agvd_cells, 1.0, np.nan), grid, label="AGVD cells", palette=["#ffbb78"], visible=False)
    if roadmap is not None:
        _roadmap(p, roadmap)
    if route is not None and len(route):
        p.line(*np.asarray(route, float).T, color="#2ca02c", line_width=3, legend_label="route")
    _finish_legend(p)
    return p


def map_panels(maps, domain=None) -> dict:
    """The panels of a :class:`~swarmmap.maps.stage.MapResult`: its layers
    (:func:`map_layers_panel`) and the barcode with the counted bars marked."""
    layers = map_layers_panel(maps.grid, maps.evidence.p_free, occupied=maps.occupied, threshold=maps.threshold,
                              labels=maps.segmentation.labels, truth=maps.truth, domain=domain,
                              agvd_cells=maps.agvd.cells if maps.agvd is not None else None, roadmap=maps.roadmap)
    return {"maps": layers, "barcode": barcode_panel(maps.persistence, maps.count)}


def simulation_panels(log, domain) -> dict:
    """The panels of a simulated PoseLog: the swarm over time, and the localization error and NEES
    against time (mean over robots)."""
    from ..poselog import time_means

    out = {"swarm": swarm_panel(log, domain)}
    m = time_means(log)
    series = {"mean sigma (m)": m["sigma_m"]}
    if "error_m" in m:
        series = {"mean |error| (m)": m["error_m"], **series}
        out["NEES"] = curves_panel(m["t_s"], {"mean NEES": m["nees"], "consistent (2)": np.full(len(m["t_s"]), 2.0)},
                                   x_label="t (s)", y_label="NEES", title="NEES (2 if the covariances are right)")
    out = {"swarm": out["swarm"], "localization": curves_panel(m["t_s"], series, x_label="t (s)", y_label="m",
                                                               title="localization error"), **out}
    return out


def exploration_panels(result, domain, *, lidar=None) -> dict:
    """The panels of an exploration: each robot's map (P of occupancy, observed cells) and their
    union over the true domain with the robots' final positions, with kept frames the robots, their
    scans (with ``lidar``, its LidarConfig) and robot 0's map over time
    (:func:`exploration_frames_panel`), and coverage and entropy against time."""
    maps = result.maps
    grid = maps[0].grid
    p = _map_figure(domain.bounds_m, title="robots' maps (click a legend entry to show or hide it)")
    union_p, union_o = None, None
    for i, m in enumerate(maps):
        prob, obs = m.occupancy()
        union_o = obs if union_o is None else union_o | obs
        union_p = np.where(obs, prob, np.nan) if union_p is None else np.where(obs, np.fmax(union_p, prob), union_p)
        if i < 8:  # the first eight robots' own maps, hidden until asked for
            _layer(p, np.where(obs, 1 - prob, np.nan), grid, label=f"robot {i}", palette="Greys256", visible=False)
    _layer(p, 1 - union_p, grid, label="union (max P over robots)", palette="Greys256")
    _domain(p, domain)
    p.scatter(result.poses[:, 0], result.poses[:, 1], size=7, color="#d62728", legend_label="robots (end)")
    _finish_legend(p)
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
    return ((poses[:, :1] + r * np.cos(a))[hit].astype(np.float32), (poses[:, 1:2] + r * np.sin(a))[hit].astype(np.float32))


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
    left = _map_figure(domain.bounds_m, title=f"t = {times[last]:.0f} s", width=360)
    _domain(left, domain)
    scans = ColumnDataSource({"x": hits[last][0], "y": hits[last][1]} if hits else {"x": [], "y": []})
    if hits:
        left.scatter("x", "y", source=scans, size=2, color="#1f77b4", legend_label="scan hits")
    left.scatter("x", "y", source=robots, size=6, color="#d62728", legend_label="robots")
    me = ColumnDataSource({"x": robots.data["x"][:1], "y": robots.data["y"][:1]})
    left.scatter("x", "y", source=me, size=12, fill_alpha=0, line_color="#2ca02c", line_width=2,
                 legend_label="robot 0")
    _finish_legend(left)
    right = _map_figure(grid.bounds_m, title="robot 0's map", width=360)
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


def field_panels(result) -> dict:
    """The panels of a field estimate: the true field and the reconstruction at the sensor nodes,
    and the solver's relative residual per iteration."""
    from bokeh.layouts import row
    from bokeh.models import ColumnDataSource, LinearColorMapper
    from bokeh.plotting import figure

    pos = np.asarray(result.network.positions, float)
    truth, est = np.asarray(result.x_true, float).ravel(), np.asarray(result.reconstruction.x0, float).ravel()
    lo, hi = float(min(truth.min(), est.min())), float(max(truth.max(), est.max()))
    src = ColumnDataSource(dict(x=pos[:, 0], y=pos[:, 1], truth=truth, est=est, err=est - truth))
    panels = []
    for col, title in (("truth", "true field"), ("est", "reconstruction")):
        p = figure(title=title, width=380, height=380, match_aspect=True, tools=_TOOLS + ",hover",
                   tooltips=[("true", "@truth{0.000}"), ("estimate", "@est{0.000}"), ("error", "@err{0.000}")])
        p.scatter("x", "y", source=src, size=6, line_color=None,
                  fill_color={"field": col, "transform": LinearColorMapper(palette="Viridis256", low=lo, high=hi)})
        panels.append(p)
    res = np.asarray(result.reconstruction.residuals, float)
    return {"field": row(*panels),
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
               height=360, tools=_TOOLS + ",tap", x_axis_label=short(x), y_axis_label=short(y),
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
    _finish_legend(p)
    return p


def feature_panels(result) -> dict:
    """The panels of a chapter-3 feature map (:class:`~swarmmap.pde.experiment.FeatureMap`): the true
    feature, the estimate K and the indicator as layers over the square, and the objective per
    iteration."""
    from ..grid import GridGeometry

    K, size = result.inversion.K, float(result.size_m)
    grid = GridGeometry((0.0, 0.0), (size / K.shape[1], size / K.shape[0]), K.shape)
    p = _map_figure((0.0, size, 0.0, size), title="feature (click a legend entry to show or hide it)")
    _layer(p, K, grid, label="estimated K")
    _layer(p, np.asarray(result.truth, float), grid, label="true feature", visible=False)
    _layer(p, np.where(result.indicator.K, 1.0, np.nan), grid, label="indicator", palette=["#d62728"], alpha=0.5,
           visible=False)
    _finish_legend(p)
    history = np.asarray(result.inversion.history, float)
    return {"feature": p, "objective": curves_panel(np.arange(len(history)), {"J / J0": history / history[0]},
                                                    x_label="iteration", y_label="J / J0", title="objective",
                                                    log_y=bool((history > 0).all()))}


def _paths(p, log, *, points: int = 2000) -> None:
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
    x, y = np.asarray(log["x"], float), np.asarray(log["y"], float)
    pts = [(x.min(), x.max(), y.min(), y.max())]
    if scans is not None and len(scans):
        per = max(1, hits // len(scans))
        hx, hy = [], []
        for k in range(len(scans)):
            r = scans.ranges[k]
            pick = np.linspace(0, len(r) - 1, min(per, len(r))).astype(int)
            pick = pick[(r[pick] < scans["range_max"][k]) & (r[pick] > 0)]
            a = scans["theta"][k] + scans.angles(k)[pick]
            hx.append(scans["x"][k] + r[pick] * np.cos(a))
            hy.append(scans["y"][k] + r[pick] * np.sin(a))
        hx, hy = np.concatenate(hx), np.concatenate(hy)
        if len(hx):
            pts.append((hx.min(), hx.max(), hy.min(), hy.max()))
    lo = np.min([q[::2] for q in pts], axis=0)
    hi = np.max([q[1::2] for q in pts], axis=0)
    pad = 0.03 * float(max(hi - lo)) + 1e-3
    p = _map_figure((lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad), title="the log (click a legend entry to "
                    "show or hide it)", width=560)
    if scans is not None and len(scans) and len(hx):
        p.scatter(hx.astype(np.float32), hy.astype(np.float32), size=1.5, color="#555555", legend_label="laser hits")
    _paths(p, log)
    _finish_legend(p)
    return {"log": p}


def occupancy_panel(p_occupied, observed, grid, *, threshold: float, log=None):
    """An occupancy grid of a log's scans: 1 - P in grey where observed (unobserved transparent), the
    cells at or above ``threshold`` as a layer of their own, and the robots' paths of ``log``."""
    p = _map_figure(grid.bounds_m, title="occupancy (click a legend entry to show or hide it)", width=560)
    _layer(p, np.where(observed, 1.0 - p_occupied, np.nan), grid, label="1 - P (observed cells)", palette="Greys256")
    _layer(p, np.where(observed & (p_occupied >= threshold), 1.0, np.nan), grid, label=f"occupied (P >= {threshold:g})",
           palette=["#d62728"], visible=False, alpha=0.8)
    if log is not None:
        _paths(p, log)
    _finish_legend(p)
    return p
