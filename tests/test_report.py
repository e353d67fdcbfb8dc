"""report.html: one self-contained page with the run's headline and interactive panels, checked
as text and, where Chromium is installed, in the browser (its one JavaScript callback, the time
slider, moved)."""
import re
import shutil

import numpy as np
import pytest

from swarmmap.cli import main
from swarmmap.io import runfiles
from swarmmap.io.report import headline_rows


@pytest.fixture(scope="module")
def demo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "demo"
    assert main(["--quiet", "demo", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def explore_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "explore"
    assert main(["--quiet", "explore", "explore-demo", "--out", str(out)]) == 0
    return out


def test_the_report_is_one_page_that_needs_no_network(demo_run):
    page = (demo_run / "report.html").read_text()
    assert len(page.encode()) < 5 * 2 ** 20  # the budget for the demo's page
    assert not [a for a in _links(page) if re.match(r"(https?:)?//", a)]  # no script, style or image fetched
    assert {a for a in _links(page) if not a.startswith("#")} == {f"figures/{p.name}" for p in (demo_run / "figures").glob("*.png")}
    for panel in ("swarm", "localization", "NEES", "maps", "barcode"):
        assert f"<h3>{panel}</h3>" in page
    assert "<th>counted b0, b1</th><td>1, 2</td>" in page and "<th>true b0, b1</th><td>1, 2</td>" in page


def _links(page: str) -> list[str]:
    """Every src and href of the page's tags (what a browser would fetch or link)."""
    from html.parser import HTMLParser

    found = []

    class Tags(HTMLParser):
        def handle_starttag(self, tag, attrs):
            found.extend(v for k, v in attrs if k in ("src", "href") and v)

    Tags().feed(page)
    return found


def test_the_headline_shows_what_the_summary_holds_and_nothing_it_lacks():
    rows = dict(headline_rows({"topology": {"betti0": 1, "betti1": 3}, "truth": {"betti0": 1, "betti1": None},
                               "metric": {"mae": 0.25}, "warnings": ["x"]}))
    assert rows == {"counted b0, b1": "1, 3", "metric map error (MAE)": "0.25"}


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@pytest.mark.skipif(_chromium() is None, reason="no Chromium installed (apt-get install chromium; .ci/run does)")
def test_the_report_renders_and_its_time_slider_moves_the_robots_in_chromium(demo_run, tmp_path):
    sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright
    log = runfiles.read_poses(demo_run)
    first = log.columns["t"] == log.columns["t"].min()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=_chromium(), args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1300, "height": 1000})
        errors, fetched = [], []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: fetched.append(r.url) if not r.url.startswith(("file:", "data:", "blob:")) else None)
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.goto((demo_run / "report.html").as_uri())
        page.locator("canvas").first.wait_for()
        assert page.locator("canvas").count() >= 5  # every panel drew
        now = "Bokeh.documents[0].get_model_by_name('swarm_now').data"
        assert page.evaluate(f"{now}.x.length") == 50  # the last frame: every robot
        page.evaluate("Bokeh.documents[0].get_model_by_name('time').value = 0")
        got = np.array(page.evaluate(f"Array.from({now}.x)"))
        title = page.evaluate("Bokeh.documents[0].get_model_by_name('time').title")
        page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
        browser.close()
    assert not errors, errors
    assert not fetched, fetched  # viewed without network
    np.testing.assert_allclose(got, log.columns["x"][first].astype(np.float32), rtol=0, atol=0)
    assert title == "recorded frame" and (tmp_path / "report.png").stat().st_size > 50_000


@pytest.mark.skipif(_chromium() is None, reason="no Chromium installed (apt-get install chromium; .ci/run does)")
def test_an_explorations_slider_shows_robot_0s_map_growing_in_chromium(explore_run):
    sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright
    unseen = "Array.from(Bokeh.documents[0].get_model_by_name('explore_map_now').data.image[0]).filter(v => v == 255).length"
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=_chromium(), args=["--no-sandbox"])
        page = browser.new_page()
        errors, fetched = [], []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("request", lambda r: fetched.append(r.url) if not r.url.startswith(("file:", "data:", "blob:")) else None)
        page.goto((explore_run / "report.html").as_uri())
        page.locator("canvas").first.wait_for()
        at_end = page.evaluate(unseen)
        page.evaluate("Bokeh.documents[0].get_model_by_name('explore_time').value = 0")
        at_start = page.evaluate(unseen)
        robots = page.evaluate("Bokeh.documents[0].get_model_by_name('explore_now').data.x.length")
        hits = page.evaluate("Bokeh.documents[0].get_model_by_name('explore_frames').data.hx[0].length")
        browser.close()
    assert not errors and not fetched, (errors, fetched)
    assert at_start > at_end  # a robot never forgets a cell: fewer unobserved cells at the end
    assert robots == 6 and hits > 0  # explore-demo's robots, and their scans' hits at the first frame


def test_an_imported_logs_and_its_occupancy_grids_reports_draw_the_log(tmp_path):
    """A CARMEN log (a robot driving 2 m east past a wall 1-2 m to its north) through ``import``
    and ``map occupancy``: each report has its panel, the laser hits and the path in its data."""
    lines = [f"FLASER 3 1.5 1.2 1.5 {0.1 * k:.2f} 0.0 0.0 {0.1 * k:.2f} 0.0 0.0 {100 + 0.2 * k:.1f} h 0\n"
             for k in range(20)]
    (tmp_path / "a.log").write_text("".join(lines))
    assert main(["-q", "import", str(tmp_path / "a.log"), "--out", str(tmp_path / "run"), "--sigma-m", "0.1"]) == 0
    page = (tmp_path / "run" / "report.html").read_text()
    assert "<h3>log</h3>" in page and "laser hits" in page and "paths (1 robots)" in page
    assert main(["-q", "map", "occupancy", str(tmp_path / "run")]) == 0
    page = (tmp_path / "run" / "report.html").read_text()
    assert "<h3>occupancy</h3>" in page and "1 - P (observed cells)" in page
    assert "<th>occupied, free, unknown cells</th>" in page


def _legend_entry(page, legend: str, entry: int) -> tuple[float, float]:
    """The page coordinates (px) of entry ``entry`` of the Bokeh legend named ``legend``: its figure's
    element plus the legend's box inside it, entries 23 px apart below 10 px of padding (Bokeh's
    defaults: 20 px labels, 3 px spacing)."""
    box = page.evaluate("""(name) => {
        const walk = (v, fig) => {
            if (v.model.type === 'Figure') fig = v;
            if (v.model.type === 'Legend' && v.model.name === name) {
                const r = fig.el.getBoundingClientRect();
                return [r.left + v.bbox.x, r.top + v.bbox.y];
            }
            for (const c of Array.from(v.children())) { const f = walk(c, fig); if (f) return f; }
            return null;
        };
        for (const v of Object.values(Bokeh.index)) { const f = walk(v, null); if (f) return f; }
        return null; }""", legend)
    assert box is not None, legend
    return box[0] + 20, box[1] + 10 + 23 * entry + 10


@pytest.mark.skipif(_chromium() is None, reason="no Chromium installed (apt-get install chromium; .ci/run does)")
def test_a_click_on_a_legend_entry_hides_its_map_layer_in_chromium(demo_run, tmp_path):
    """The maps panel's first layer is p_f (viridis): a click on its legend entry hides it, in the
    model and on the screen (the panel's yellow-green pixels go); a click on the occupied cells'
    entry shows them (dark pixels come)."""
    from PIL import Image

    sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright
    visible = "(n) => Bokeh.documents[0].get_model_by_name(n).visible"
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=_chromium(), args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1300, "height": 1000})
        page.goto((demo_run / "report.html").as_uri())
        page.locator("canvas").first.wait_for()
        maps = page.locator("section.panel", has=page.locator("h3", has_text="maps"))
        maps.scroll_into_view_if_needed()

        def shot(name):
            maps.screenshot(path=str(tmp_path / name))
            return np.asarray(Image.open(tmp_path / name).convert("RGB"), int)

        before = shot("before.png")
        assert page.evaluate(visible, "layer: p_f (free probability)")
        page.mouse.click(*_legend_entry(page, "maps legend", 0))
        page.wait_for_timeout(300)
        assert not page.evaluate(visible, "layer: p_f (free probability)")
        hidden = shot("hidden.png")
        page.mouse.click(*_legend_entry(page, "maps legend", 1))
        page.wait_for_timeout(300)
        occupied = page.evaluate("""() => { for (const m of Bokeh.documents[0].all_models)
            if (m.name && m.name.startsWith('layer: occupied')) return m.visible; return null; }""")
        shown = shot("shown.png")
        browser.close()
    assert occupied is True

    def share(img, test):
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        return float(test(r, g, b).mean())

    yellow = lambda r, g, b: (r > 150) & (g > 180) & (b < 120)  # noqa: E731 (viridis' free end)
    dark = lambda r, g, b: (r < 130) & (abs(r - g) < 8) & (abs(g - b) < 8)  # noqa: E731 (#222222 at alpha 0.7)
    assert share(before, yellow) > 0.2 and share(hidden, yellow) < 0.01
    assert share(shown, dark) > share(hidden, dark) + 0.02


def test_a_large_map_layer_is_shown_every_kth_cell_over_the_same_extent():
    from bokeh.plotting import figure

    from swarmmap.grid import GridGeometry
    from swarmmap.viz.interactive import raster_layer

    values = np.arange(1000 * 900, dtype=float).reshape(1000, 900)
    r = raster_layer(figure(), values, GridGeometry((1.0, 2.0), (0.02, 0.02), values.shape), label="big")
    shown = r.data_source.data["image"][0]
    assert shown.shape == (334, 300) and shown[1, 1] == values[3, 3]  # every 3rd cell, 400 at most a side
    assert (r.glyph.x, r.glyph.y) == (1.0, 2.0) and r.glyph.dw == pytest.approx(18.0) and r.glyph.dh == pytest.approx(20.04)
    small = raster_layer(figure(), values[:100, :80], GridGeometry((0.0, 0.0), (0.02, 0.02), (100, 80)), label="small")
    np.testing.assert_array_equal(small.data_source.data["image"][0], values[:100, :80])
