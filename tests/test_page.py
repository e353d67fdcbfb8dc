"""The generated pages (benchmarks/page.py): one section regenerated in place leaves the others."""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


def _sections(b_prints):
    return [("A", "cmd a", "what a", lambda: print("a1")), ("B", "cmd b", "what b", lambda: print(b_prints)),
            ("C", "cmd c", "what c", lambda: "| a table |")]


def test_one_section_regenerated_in_place(tmp_path):
    from page import write_page

    page = tmp_path / "page.md"
    write_page(page, title="T", command="make x", intro="intro", sections=_sections("b1"))
    whole = page.read_text()
    write_page(page, title="T", command="make x", intro="intro", sections=_sections("b2"), only="B")
    again = page.read_text()
    assert again.replace("b2", "b1").replace(again.split("\n\n")[3] + "\n\n", "") == whole
    assert again.split("\n\n")[3].startswith("Section \u201cB\u201d regenerated on")
    write_page(page, title="T", command="make x", intro="intro", sections=_sections("b3"), only="B")
    assert page.read_text().count("regenerated on") == 1 and "b3" in page.read_text()
    more = _sections("b3")
    more.insert(1, ("A2", "cmd a2", "what a2", lambda: print("new")))
    write_page(page, title="T", command="make x", intro="intro", sections=more, only="A2")
    text = page.read_text()
    assert text.index("## A\n") < text.index("## A2\n") < text.index("## B\n") and text.count("regenerated on") == 2
    with pytest.raises(SystemExit, match="'D'"):
        write_page(page, title="T", command="make x", intro="intro", sections=_sections("b4"), only="D")
