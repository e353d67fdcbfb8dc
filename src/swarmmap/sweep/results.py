"""A sweep's results read back: completed rows, plot columns, default plots, figures and report."""
from __future__ import annotations

import difflib
import json
from pathlib import Path

from ..errors import ScenarioError
from .spec import STATS, Sweep


_HEADLINE = {"run": ("metric.mae", "topology.correct", "rips.correct"), "pde": ("iou", "objective_final"),
             "field": ("rmse", "relative_error"),
             "explore": ("explore.coverage_union_final", "explore.entropy_final_bits")}


def _column(columns: list[str], key: str, prefix: str, what: str) -> str:
    """The column of ``key`` given with or without its ``param.``/``summary.`` prefix; refuses a
    missing one naming the closest choice."""
    for c in (key, f"{prefix}.{key}"):
        if c in columns:
            return c
    choices = [c[len(prefix) + 1:] for c in columns if c.startswith(prefix + ".")]
    near = difflib.get_close_matches(key, choices, n=1)
    raise ScenarioError(f"--{what} {key!r}: not a column of the sweep" + (f" (did you mean {near[0]!r}?)" if near
                                                                          else f"; expected one of {', '.join(choices[:8])}"))


def ok_rows(sweep_dir: str | Path) -> list[dict]:
    """The completed trials of a sweep folder's ``results.parquet``."""
    import pyarrow.parquet as pq

    from ..errors import LogFormatError

    path = Path(sweep_dir) / "results.parquet"
    if not path.is_file():
        raise LogFormatError(f"{str(path)!r}: no results.parquet; expected a sweep folder (swarmmap sweep)")
    return [r for r in pq.read_table(path).to_pylist() if r.get("status") == "ok"]


def plot_columns(rows: list[dict], *, x: str, y: str, hue: str | None = None, facet: str | None = None) -> dict:
    """The columns of a plot: ``x``, ``hue`` and ``facet`` swept keys (``swarm.robots`` or
    ``param.swarm.robots``) or, for ``x``, a summary curve (``explore.series.t_s``), ``y`` a summary
    number or curve (``metric.mae`` or ``summary.metric.mae``)."""
    columns = sorted({k for r in rows for k in r})
    try:
        xc = _column(columns, x, "param", "x")
    except ScenarioError:
        xc = _column(columns, x, "summary", "x")
    return {"x": xc, "y": _column(columns, y, "summary", "y"),
            "hue": _column(columns, hue, "param", "hue") if hue else None,
            "facet": _column(columns, facet, "param", "facet") if facet else None}


def default_plots(sweep: Sweep, rows: list[dict]) -> list[dict]:
    """The plots of a sweep without ``[[plot]]``: its command's headline numbers against the first
    key with several values, one line per value of the second."""
    varied = [k for k, v in {**sweep.grid, **sweep.zipped}.items() if len({json.dumps(e) for e in v}) > 1]
    if not varied:
        return []
    present = {k for r in rows for k in r}
    return [{"x": varied[0], "y": y, **({"hue": varied[1]} if len(varied) > 1 else {})}
            for y in _HEADLINE[sweep.command] if f"summary.{y}" in present]


def write_report(sweep: Sweep, out: str | Path, summary: dict, *, rows: list[dict] | None = None) -> list[str]:
    """``figures/*.png`` of the sweep's plots (its ``[[plot]]`` tables, else :func:`default_plots`)
    and ``report.html`` (each plot of a number also interactive, a point per trial); returns the figures' paths relative to ``out``. ``rows``: the completed
    trials' records (default: read from ``results.parquet``)."""
    from .. import viz
    from ..io import atomic
    from ..io.report import render_report

    out = Path(out)
    rows = ok_rows(out) if rows is None else rows
    figures, panels = [], {}
    for k, spec in enumerate(sweep.plots or default_plots(sweep, rows)):
        if not rows:
            break
        try:
            cols = plot_columns(rows, **{key: spec.get(key) for key in ("x", "y", "hue", "facet")})
        except ScenarioError as exc:  # a y the trials' summaries lack: the sweep's results stand, the plot is skipped
            summary.setdefault("warnings", []).append(f"plot[{k}] skipped: {exc}")
            continue
        name = f"figures/plot{k + 1}_{cols['y'].split('.', 1)[-1].replace('.', '_')}.png"
        atomic.write_png(out / name, viz.sweep_figure(rows, **cols, stat=spec.get("stat", STATS[0])))
        figures.append(name)
        panel = viz.sweep_panel(rows, **cols)
        if panel is not None:
            panels[f"plot {k + 1}: {cols['y'].split('.', 1)[-1]}"] = panel
    atomic.write_text(out / "report.html", render_report(summary, figures, title=f"swarmmap sweep: {out.name}",
                                                         scenario_toml=sweep.to_toml(), panels=panels))
    return figures
