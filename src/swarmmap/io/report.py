"""``report.html`` of a run or sweep: one self-contained page (no network when viewed).

First the headline (what was asked, what came out against the truth where there is one, and the
run's warnings), then the run's interactive panels (:mod:`swarmmap.viz.interactive`: Bokeh, its
scripts and data inline), the figures (PNG files beside the page) and, folded, the full summary
and the resolved scenario.
"""
from __future__ import annotations

import html
from pathlib import Path

from .tables import dotted

#: the headline's rows: (label, the dotted summary key or keys shown), each where the summary has it
_HEADLINE = (
    ("robots", "simulation.robots"), ("simulated (s)", "simulation.duration_s"),
    ("counted b0, b1", ("topology.betti0", "topology.betti1")),
    ("true b0, b1", ("truth.betti0", "truth.betti1")),
    ("count correct", "topology.correct"), ("count margin", "topology.margin"),
    ("metric map error (MAE)", "metric.mae"),
    ("mean localization error (m)", "simulation.mean_error_m"), ("mean NEES (2 if consistent)", "simulation.mean_nees"),
    ("roadmap", ("roadmap.nodes", "roadmap.edges", "roadmap.length_m")),
    ("route length (m)", "route.length_m"),
    ("strategy", "explore.strategy"), ("lidar robots", "explore.robots"), ("explored (s)", "explore.duration_s"),
    ("swarm coverage at the end", "explore.coverage_union_final"),
    ("time to 90 % coverage (s)", "explore.time_to_90pct_coverage_s"),
    ("map balanced accuracy (union)", "explore.map_accuracy.union.balanced_accuracy"),
    ("occupied IoU (union)", "explore.map_accuracy.union.iou_occupied"),
    ("bytes exchanged", "explore.bytes_exchanged"),
    ("sensor nodes", "n_nodes"), ("field relative error", "relative_error"),
    ("feature", "feature"), ("feature IoU", "iou"),
    ("imported", ("import.format", "import.samples", "import.scans")),
    ("occupied, free, unknown cells", ("occupancy.occupied_cells", "occupancy.free_cells", "occupancy.unknown_cells")),
    ("occupancy model, cell (m)", ("occupancy.model", "occupancy.resolution_m")),
    ("trials, completed, failed", ("trials", "completed", "failed")),
)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)) and len(v) > 8:
        return f"[{len(v)} values]"
    return str(v)


def headline_rows(summary: dict) -> list[tuple[str, str]]:
    """(label, value) of the headline numbers a summary holds (keys it lacks are left out)."""
    flat = dict(dotted(summary))
    out = []
    for label, keys in _HEADLINE:
        keys = (keys,) if isinstance(keys, str) else keys
        if all(k in flat and flat[k] is not None for k in keys):
            out.append((label, ", ".join(_fmt(flat[k]) for k in keys)))
    return out


def render_report(summary: dict, figures: list[str], *, title: str, scenario_toml: str | None = None,
                  panels: dict | None = None) -> str:
    """HTML text of a report; ``figures`` are paths relative to the run directory, ``panels``
    ({title: Bokeh model}) go inline."""
    head = "\n".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in headline_rows(summary))
    notes = summary.get("warnings") or []
    warn = ("<div class='warn'><b>Warnings</b><ul>" + "".join(f"<li>{html.escape(str(w))}</li>" for w in notes)
            + "</ul></div>") if notes else ""
    rows = "\n".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(_fmt(v))}</td></tr>" for k, v in dotted(summary))
    figs = "\n".join(f'<figure><img src="{html.escape(f)}" alt="{html.escape(Path(f).stem)}" loading="lazy">'
                     f"<figcaption>{html.escape(Path(f).stem)}</figcaption></figure>" for f in figures)
    from ..viz.interactive import embed

    scripts, body = embed(panels or {})
    scen = (f"<details><summary>Scenario (resolved)</summary><pre>{html.escape(scenario_toml)}</pre></details>"
            if scenario_toml else "")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #222; padding: 0 1em; }}
table {{ border-collapse: collapse; }} th, td {{ padding: 2px 12px; border-bottom: 1px solid #ddd; text-align: left; }}
th {{ font-weight: 500; color: #555; }} figure {{ display: inline-block; margin: 1em; vertical-align: top; }}
img {{ max-width: 500px; border: 1px solid #eee; }} pre {{ background: #f6f6f6; padding: 1em; overflow-x: auto; }}
.warn {{ background: #fff4e5; border-left: 4px solid #f0a030; padding: 0.5em 1em; margin: 1em 0; }}
.panel {{ display: inline-block; vertical-align: top; margin: 0 1.5em 1.5em 0; }} h3 {{ margin: 0.3em 0; }}
details {{ margin: 1em 0; }} summary {{ cursor: pointer; font-weight: 600; }}
</style>
{scripts}
</head><body>
<h1>{html.escape(title)}</h1>
<table class="headline">
{head}
</table>
{warn}
{body}
<details><summary>Figures ({len(figures)} PNG files beside this page)</summary>
{figs}
</details>
<details><summary>Summary (every number of summary.json)</summary><table>
{rows}
</table></details>
{scen}
</body></html>
"""
