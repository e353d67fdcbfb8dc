"""``report.html``: page size and load time in Chromium for the demo and an exploration, against the same content made with Plotly.

Each run is made first (``swarmmap demo``; ``swarmmap explore explore-demo``) and its report opened
in headless Chromium (Playwright) ``--repeats`` times; the load time is from the request to every
panel drawn (the page's canvases), best of the repeats. The reference, built and measured in the
same run: the demo's p_f, its robots at the same recorded frames behind a slider and its
localization-error curve as one Plotly page (``include_plotlyjs=True``, self-contained as ours is).
It is why the report uses Bokeh. Issue 40's goal: the demo's page under 5 MB, loaded in under 2 s.
Without Chromium (``apt-get install chromium``) only the sizes are printed.
"""
from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path


def plotly_page(run: Path, out: Path, *, frames: int = 60) -> Path:
    """The reference: the demo report's p_f, robots over ``frames`` recorded times and error curve in Plotly."""
    import plotly.graph_objects as go

    from swarmmap.io import runfiles
    from swarmmap.poselog import time_means
    from swarmmap.viz.interactive import recorded_frames

    maps, log = runfiles.read_maps(run), runfiles.read_poses(run)
    times, rows, off = recorded_frames(log, frames)
    (x0, y0), (dx, dy) = maps.grid.origin_m, maps.grid.cell_m
    fig = go.Figure(
        [go.Heatmap(z=maps.p_free, x0=x0, dx=dx, y0=y0, dy=dy, colorscale="Viridis"),
         go.Scatter(x=rows["x"][off[-2]:off[-1]], y=rows["y"][off[-2]:off[-1]], mode="markers")],
        frames=[go.Frame(data=[go.Scatter(x=rows["x"][off[k]:off[k + 1]], y=rows["y"][off[k]:off[k + 1]],
                                          mode="markers")], traces=[1], name=str(k)) for k in range(len(times))])
    fig.update_layout(width=560, height=560, yaxis=dict(scaleanchor="x"), sliders=[dict(steps=[
        dict(method="animate", label=f"{t:.1f}", args=[[str(k)], dict(mode="immediate", frame=dict(duration=0))])
        for k, t in enumerate(times)])])
    m = time_means(log)
    curve = go.Figure(go.Scatter(x=m["t_s"], y=m["error_m"]))
    page = fig.to_html(include_plotlyjs=True, full_html=True)
    out.write_text(page.replace("</body>", curve.to_html(include_plotlyjs=False, full_html=False) + "</body>"))
    return out


def _chromium() -> str | None:
    return next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)


def load_s(pages: list[tuple[Path, bool]], *, repeats: int) -> list[float | None]:
    """Best seconds from the request to every canvas drawn (Bokeh) or both plots (Plotly: the page's
    flag), per page."""
    exe = _chromium()
    if exe is None:
        return [None] * len(pages)
    from playwright.sync_api import sync_playwright

    out = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=exe, args=["--no-sandbox"])
        for page_path, plotly in pages:
            want = page_path.read_text().count('class="panel"') or 1
            best = float("inf")
            for _ in range(repeats):
                page = browser.new_page()
                t0 = time.perf_counter()
                page.goto(page_path.as_uri())
                if plotly:
                    page.wait_for_function("document.querySelectorAll('.main-svg').length >= 2")
                else:  # each panel draws at least one canvas inside Bokeh's shadow roots
                    page.wait_for_function(f"""(() => {{ let n = 0; const walk = (r) => {{ for (const e of r.querySelectorAll('*')) {{
                        if (e.tagName === 'CANVAS') n++; if (e.shadowRoot) walk(e.shadowRoot); }} }};
                        walk(document); return n >= {want}; }})()""")
                best = min(best, time.perf_counter() - t0)
                page.close()
            out.append(best)
        browser.close()
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="page loads per report (the best is kept)")
    args = ap.parse_args(argv)
    from swarmmap.cli import main as cli

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        assert cli(["-q", "demo", "--out", str(tmp / "demo")]) == 0
        assert cli(["-q", "explore", "explore-demo", "--out", str(tmp / "explore")]) == 0
        pages = {"demo": tmp / "demo" / "report.html", "exploration (explore-demo)": tmp / "explore" / "report.html",
                 "reference: the demo's p_f, robots and curve in Plotly": plotly_page(tmp / "demo", tmp / "plotly.html")}
        times = load_s([(page, name.startswith("reference")) for name, page in pages.items()], repeats=args.repeats)
        out = {}
        for (name, page), t in zip(pages.items(), times):
            mib = page.stat().st_size / 2 ** 20
            shown = f"loads in {t:.2f} s" if t is not None else "load time not measured (no Chromium)"
            print(f"{name:55s} {mib:5.2f} MiB, {shown}")
            out[name] = {"MiB": mib, "load_s": t}
        print("goal (issue 40): the demo's page under 5 MiB, loaded in under 2 s")
    return out


if __name__ == "__main__":
    main()
