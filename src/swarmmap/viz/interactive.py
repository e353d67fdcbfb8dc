"""The interactive panels of ``report.html``: those of swarm runs and their maps, and the pieces
every panel shares (the other commands' panels are :mod:`swarmmap.viz.panels`).

Made with Bokeh (standalone documents whose scripts and data go inline into the page, see
:mod:`swarmmap.io.report`): it measured smaller and faster to load than Plotly for the same page
(``benchmarks/bench_report.py``). Map layers are toggled by clicking their legend entries; the only
JavaScript written for the report is the time sliders' callbacks (here and in
:mod:`swarmmap.viz.panels`), each showing one recorded frame of arrays shipped once. Each ``*_panels`` function mirrors the ``*_figures`` function of
:mod:`swarmmap.viz.figures` of the same run and returns ``{title: Bokeh model}``.
"""
from __future__ import annotations

import json

import numpy as np

TOOLS = "pan,wheel_zoom,box_zoom,reset,save"


def map_figure(bounds_m, *, title: str, width: int = 420):
    """An empty figure over ``bounds_m`` (xmin, xmax, ymin, ymax), metres, a metre as long across as
    up: its plot area ``width`` pixels wide (at most 640 high; the legend and axes outside it)."""
    from bokeh.plotting import figure

    xmin, xmax, ymin, ymax = bounds_m
    ratio = (ymax - ymin) / max(xmax - xmin, 1e-9)
    width = int(min(width, 640 / ratio))
    p = figure(title=title, frame_width=width, frame_height=int(round(width * ratio)), tools=TOOLS,
               x_range=(xmin, xmax), y_range=(ymin, ymax), x_axis_label="x (m)", y_axis_label="y (m)")
    p.grid.visible = False
    return p


def finish_legend(p, *, name: str | None = None) -> None:
    """Legend beside the plot (``name``: the legend model's, for the page's scripts and tests); a
    click on an entry hides or shows its layer."""
    if p.legend:
        p.legend.click_policy = "hide"
        p.legend[0].name = name
        p.legend.label_text_font_size = "9pt"
        p.add_layout(p.legend[0], "right")


def raster_layer(p, image, grid, *, label: str, palette="Viridis256", low=0.0, high=1.0, visible=True,
                 alpha=1.0, max_cells: int = 400):
    """One raster layer (ny, nx) over ``grid`` (NaN transparent), toggled from the legend; a grid
    wider than ``max_cells`` either way is shown every k-th cell, so that a 20 m map at 0.02 m keeps
    the page a few MB, not tens."""
    from bokeh.models import LinearColorMapper

    (ny, nx), (dx, dy), (x0, y0) = grid.shape, grid.cell_m, grid.origin_m
    k = max(1, -(-max(ny, nx) // max_cells))
    mapper = LinearColorMapper(palette=palette, low=low, high=high, nan_color="rgba(0,0,0,0)")
    shown = np.ascontiguousarray(np.asarray(image, np.float32)[::k, ::k])
    r = p.image(image=[shown], x=x0, y=y0, dw=shown.shape[1] * k * dx, dh=shown.shape[0] * k * dy, color_mapper=mapper,
                legend_label=label, global_alpha=alpha, name=f"layer: {label}")
    r.visible = visible
    return r


def draw_domain(p, domain, *, label: str = "true domain") -> None:
    """The true domain's obstacles (polygons, discs or bitmap) as outlines, from the legend."""
    if domain.polygons:
        polys = [np.asarray(q) for q in domain.polygons]
        p.patches([list(q[:, 0]) for q in polys], [list(q[:, 1]) for q in polys],
                  fill_color="#555555", fill_alpha=0.25, line_color="black", legend_label=label)
    if domain.circles:
        c = np.asarray(domain.circles, float)
        p.circle(c[:, 0], c[:, 1], radius=c[:, 2], fill_color="#555555", fill_alpha=0.25, line_color="black",
                 legend_label=label)
    if domain.bitmap is not None:
        grid, occ = domain.bitmap
        raster_layer(p, np.where(occ, 1.0, np.nan), grid, label=label, palette=["#555555"], alpha=0.5)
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
    p = map_figure(domain.bounds_m, title=f"t = {times[last]:.1f} s")
    draw_domain(p, domain)
    if "w" in data:
        p.ellipse("x", "y", "w", "h", angle="a", source=now, fill_alpha=0.0, line_color="#1f77b4", line_alpha=0.6,
                  legend_label=f"{nsigma:g}-sigma ellipse")
    p.scatter("x", "y", source=now, marker="x", size=7, color="#1f77b4", legend_label="estimate")
    if "tx" in data:
        p.scatter("tx", "ty", source=now, size=5, color="#d62728", legend_label="true position")
    finish_legend(p)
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

    p = figure(title=title, width=width, height=height, tools=TOOLS, x_axis_label=x_label, y_axis_label=y_label,
               y_axis_type="log" if log_y else "linear")
    for k, (label, y) in enumerate(series.items()):
        p.line(np.asarray(x, float), np.asarray(y, float), legend_label=label, color=Category10_10[k % 10],
               line_width=2 if k == 0 else 1.2)
    p.add_tools(HoverTool(tooltips=[(x_label, "@x{0.[00]}"), (y_label, "@y{0.[0000]}")], mode="vline"))
    finish_legend(p)
    return p


def barcode_panel(persistence, count=None, *, x_label: str = "delta = 1 - alpha"):
    """H0 and H1 bars, the counted ones bold (``count``, a FeatureCount), the threshold dashed;
    bars alive at the range's end drawn to it."""
    from bokeh.models import ColumnDataSource, HoverTool, Span
    from bokeh.plotting import figure

    lo, hi = persistence.range_
    p = figure(title="barcode", width=560, height=300, tools=TOOLS, x_axis_label=x_label, y_axis_label="bar")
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
    finish_legend(p)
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


def map_layers_panel(grid, p_free, *, occupied, threshold: float | None = None, labels=None, truth=None,
                     agvd_cells=None, roadmap=None, domain=None, route=None):
    """A run's map layers over the true ``domain``, toggled from the legend: p_f (ny, nx), the cells
    ``occupied`` (at the count's ``threshold`` where given), the segmentation ``labels``, the true occupancy
    raster, the AGVD cells and ``roadmap`` (networkx, nodes with x, y in m) and a planned ``route``
    (k, 2) m; the optional ones where given."""
    bounds = domain.bounds_m if domain is not None else grid.bounds_m
    p = map_figure(bounds, title="maps (click a legend entry to show or hide it)")
    raster_layer(p, p_free, grid, label="p_f (free probability)")
    raster_layer(p, np.where(occupied, 1.0, np.nan), grid,
           label="occupied cells" if threshold is None else f"occupied at threshold {threshold:.2f}",
           palette=["#222222"], visible=False, alpha=0.7)
    if labels is not None and labels.max() > 0:
        raster_layer(p, np.where(labels > 0, labels % 10, np.nan), grid, label=f"segmentation ({int(labels.max())})",
               palette="Category10_10", low=0, high=9, visible=False, alpha=0.7)
    if truth is not None:
        raster_layer(p, np.where(truth, 1.0, np.nan), grid, label="true occupancy (raster)", palette=["#d62728"],
               visible=False, alpha=0.4)
    if domain is not None:
        draw_domain(p, domain)
    if agvd_cells is not None:
        raster_layer(p, np.where(agvd_cells, 1.0, np.nan), grid, label="AGVD cells", palette=["#ffbb78"], visible=False)
    if roadmap is not None:
        _roadmap(p, roadmap)
    if route is not None and len(route):
        p.line(*np.asarray(route, float).T, color="#2ca02c", line_width=3, legend_label="route")
    finish_legend(p, name="maps legend")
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


def embed(panels: dict) -> tuple[str, str]:
    """The page parts of {title: Bokeh model}: (the scripts for the head, BokehJS inline, and the
    panels' sections for the body); empty strings for no panels."""
    import html

    if not panels:
        return "", ""
    from bokeh.embed import components
    from bokeh.resources import Resources

    script, divs = components(dict(panels))
    body = "\n".join(f'<section class="panel"><h3>{html.escape(name)}</h3>{div}</section>' for name, div in divs.items())
    # BokehJS and its widgets only: MathJax, WebGL and the tables would add 2.5 MB that no panel uses
    return Resources(mode="inline", components=["bokeh", "bokeh-widgets"]).render() + script, body
