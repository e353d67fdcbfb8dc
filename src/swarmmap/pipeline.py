"""A scenario through every pipeline stage that exists, into a run directory.

The CLI stays thin: it parses, loads the scenario and calls :func:`run_scenario`.
"""
from __future__ import annotations

import platform
import time

from . import __version__
from .io.report import render_report
from .io.rundir import RunWriter
from .progress import ProgressFn
from .scenario import Scenario, build_domain, scenario_to_toml


def run_scenario(scenario: Scenario, writer: RunWriter, *, progress: ProgressFn | None = None) -> dict:
    """Run ``scenario``, write its artefacts, figures, ``summary.json`` and ``report.html``.

    Returns the summary dict (also written as ``summary.json``).
    """
    from . import viz

    t0 = time.perf_counter()
    report = progress or (lambda task, frac: None)
    toml_text = scenario_to_toml(scenario)
    writer.text("scenario.toml", toml_text)

    domain = build_domain(scenario.domain)
    report("domain", 0.0)
    truth = domain.topology()
    report("domain", 1.0)
    fig, ax = viz.new_figure()
    viz.plot_domain(domain, ax=ax)
    writer.figure("domain.png", fig)

    summary = {
        "swarmmap": __version__,
        "python": platform.python_version(),
        "scenario": scenario.name,
        "seed": scenario.seed,
        "domain": {
            "name": domain.name,
            "origin_m": list(domain.origin_m),
            "size_m": list(domain.size_m),
            "transmitters": len(domain.transmitters),
        },
        "truth": {"betti0": truth.components, "betti1": truth.holes},
        "elapsed_s": round(time.perf_counter() - t0, 3),
    }
    finish_run(writer, summary, title=f"swarmmap run: {scenario.name}", scenario_toml=toml_text)
    return summary


def finish_run(writer: RunWriter, summary: dict, *, title: str, scenario_toml: str | None = None) -> None:
    """Write ``summary.json`` and ``report.html`` (which shows every figure written so far)."""
    writer.json("summary.json", summary)
    writer.text("report.html", render_report(summary, writer.figures, title=title, scenario_toml=scenario_toml))
