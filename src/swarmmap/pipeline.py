"""A scenario through every pipeline stage that exists, into a run directory.

The CLI stays thin: it parses, loads the scenario and calls :func:`run_scenario`.
"""
from __future__ import annotations

import platform
import time

import numpy as np

from . import __version__
from .io.report import render_report
from .io.rundir import RunWriter
from .poselog import PoseLog, write_parquet
from .progress import ProgressFn
from .scenario import Scenario, build_domain, scenario_to_toml


def run_scenario(scenario: Scenario, writer: RunWriter, *, simulate: bool = True, animate: bool = False,
                 progress: ProgressFn | None = None) -> dict:
    """Run ``scenario``, write its artefacts, figures, ``summary.json`` and ``report.html``.

    Stages: the domain (figure, true topology), then with ``simulate`` the swarm
    (``poses.parquet``, trajectory and error figures, and with ``animate`` ``figures/swarm.gif``).
    Returns the summary dict (also written as ``summary.json``).
    """
    from . import viz

    t0 = time.perf_counter()
    toml_text = scenario_to_toml(scenario)
    writer.text("scenario.toml", toml_text)

    domain = build_domain(scenario.domain)
    truth = domain.topology()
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
    }
    if simulate:
        summary["simulation"] = simulate_stage(scenario, domain, writer, animate=animate, progress=progress)
    summary["elapsed_s"] = round(time.perf_counter() - t0, 3)
    finish_run(writer, summary, title=f"swarmmap run: {scenario.name}", scenario_toml=toml_text)
    return summary


def simulate_stage(scenario: Scenario, domain, writer: RunWriter, *, animate: bool = False,
                   progress: ProgressFn | None = None) -> dict:
    """Simulate the swarm, write ``poses.parquet`` and its figures; return the summary section."""
    from . import viz
    from .sim import simulate

    seq = np.random.SeedSequence(scenario.seed)
    (sim_seed,) = seq.spawn(1)
    t0 = time.perf_counter()
    log, state = simulate(domain, scenario.swarm, scenario.localization, rng=np.random.default_rng(sim_seed),
                          progress=progress)
    wall = time.perf_counter() - t0
    write_parquet(writer.path("poses.parquet"), log)
    fig, ax = viz.new_figure()
    viz.plot_trajectories(log, domain, ax=ax)
    writer.figure("trajectories.png", fig)
    fig, ax = viz.new_figure(size_in=(6.0, 3.5))
    viz.plot_error_growth(log, ax=ax)
    writer.figure("localization_error.png", fig)
    if animate:
        from matplotlib.animation import PillowWriter

        fig, anim = viz.animate_swarm(log, domain)
        writer.file("figures/swarm.gif", lambda t: anim.save(t, writer=PillowWriter(fps=8), dpi=60))
        writer.figures.append("figures/swarm.gif")
    return simulation_summary(log, wall_s=wall, robots=scenario.swarm.robots, dt_s=scenario.swarm.dt_s)


def simulation_summary(log: PoseLog, *, wall_s: float, robots: int, dt_s: float) -> dict:
    """The numbers of a simulated PoseLog: errors (m), NEES, final sigma (m), throughput."""
    err = np.linalg.norm(log.errors(), axis=1)
    t_end = float(log["t"].max())
    last = log["t"] == t_end
    sigma = np.sqrt(0.5 * (log["cxx"] + log["cyy"]))
    return {
        "robots": robots,
        "samples": len(log),
        "duration_s": t_end,
        "mean_error_m": float(err.mean()),
        "max_error_m": float(err.max()),
        "mean_nees": float(log.nees().mean()),
        "final_mean_sigma_m": float(sigma[last].mean()),
        "wall_s": round(wall_s, 3),
        "robot_steps_per_s": float(robots * round(t_end / dt_s) / max(wall_s, 1e-9)),
    }


def finish_run(writer: RunWriter, summary: dict, *, title: str, scenario_toml: str | None = None) -> None:
    """Write ``summary.json`` and ``report.html`` (which shows every figure written so far)."""
    writer.json("summary.json", summary)
    writer.text("report.html", render_report(summary, writer.figures, title=title, scenario_toml=scenario_toml))
