"""The static ``report.html`` of a run: its summary numbers and every figure."""
from __future__ import annotations

import html
from pathlib import Path

from .tables import dotted


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)) and len(v) > 8:
        return f"[{len(v)} values]"
    return str(v)


def render_report(summary: dict, figures: list[str], *, title: str, scenario_toml: str | None = None) -> str:
    """HTML text of a report; ``figures`` are paths relative to the run directory."""
    rows = "\n".join(
        f"<tr><th>{html.escape(k)}</th><td>{html.escape(_fmt(v))}</td></tr>" for k, v in dotted(summary)
    )
    figs = "\n".join(
        f'<figure><img src="{html.escape(f)}" alt="{html.escape(Path(f).stem)}">'
        f"<figcaption>{html.escape(Path(f).stem)}</figcaption></figure>"
        for f in figures
    )
    scen = (f"<h2>Scenario</h2><pre>{html.escape(scenario_toml)}</pre>" if scenario_toml else "")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }}
table {{ border-collapse: collapse; }} th, td {{ padding: 2px 12px; border-bottom: 1px solid #ddd; text-align: left; }}
th {{ font-weight: 500; color: #555; }} figure {{ display: inline-block; margin: 1em; vertical-align: top; }}
img {{ max-width: 500px; border: 1px solid #eee; }} pre {{ background: #f6f6f6; padding: 1em; }}
</style></head><body>
<h1>{html.escape(title)}</h1>
<h2>Summary</h2><table>
{rows}
</table>
<h2>Figures</h2>
{figs}
{scen}
</body></html>
"""
