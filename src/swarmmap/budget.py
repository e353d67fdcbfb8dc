"""What a run will cost, before it starts: steps, cells, memory and disk for every scenario kind.

``swarmmap scenario check`` prints :func:`estimate` and every command refuses, through
:func:`check_fits`, a scenario whose run could not finish on this machine: more time steps than
:data:`MAX_STEPS`, a peak memory above the machine's, a ``poses.parquet`` above the free disk.
The refusal is one :class:`~swarmmap.errors.ScenarioError` naming the key that drives the
largest part, so that a value such as ``swarm.dt_s = 1e-300`` is refused at once instead of
running for ever.

The byte counts are upper bounds of the arrays each stage allocates (their shapes are read off
the code named in each function); ``libraries`` is what the imports, numba's kernels and
Parquet's first use hold (about 240 MB, measured by ``benchmarks/bench_memory.py``'s runs).
"""
from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

from .errors import ScenarioError

MAX_STEPS = 10**8
"""The most time steps a run may take (a simulated swarm, an exploration, the PDE's explicit
scheme, the micro model, the field's samples): at 0.2 s steps 230 simulated days, beyond every
study of the thesis by four orders of magnitude."""

MAX_CELLS = 4 * 10**8
"""The most cells of one grid (a 20,000 x 20,000 map): beyond it the int32 indices of the
persistence libraries and the figures' rasters overflow long before the memory check bites."""

LIBRARIES_BYTES = 240e6

# bytes per sample: 9 float64/int64 columns (zstd leaves the PoseLog's floats at about 67 bytes a sample);
# held in the writer's pending frames, their concatenation and Arrow
_BYTES_PER_SAMPLE = 9 * 8


def machine_memory_bytes() -> float:
    """Physical memory of this machine, bytes."""
    return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def _cells(size_m, cell_m: float) -> float:
    """Cells of a grid of ``cell_m`` cells over a ``size_m`` box, as a float (no overflow)."""
    return max(1.0, float(round(size_m[0] / cell_m))) * max(1.0, float(round(size_m[1] / cell_m)))


def _result(steps: float, parts: dict, *, keys: dict, work: float, cells: float = 0.0, disk_bytes: float = 0.0,
            **extra) -> dict:
    """The estimate dict: ``steps``, ``work`` (the run's elementary updates: robot-steps, cell
    updates of the PDE, node-samples of the field's solver; a scale of its time, not seconds),
    ``cells`` (of the largest grid), ``peak_bytes`` (the sum of ``parts``), ``disk_bytes``,
    ``parts`` and ``keys`` (part -> (scenario key, value, the hint that shrinks it)), and what the
    kind adds."""
    parts = {**{k: float(v) for k, v in parts.items()}, "libraries": LIBRARIES_BYTES}
    return {"steps": float(steps), "work": float(work), "cells": float(cells), "disk_bytes": float(disk_bytes),
            "peak_bytes": float(sum(parts.values())), "parts": parts, "keys": keys, **extra}


def _steps_key(hint: str, *candidates: tuple) -> tuple:
    """The key to name for too many steps: of the ``(key, value, excess)`` candidates, the one whose
    ``excess`` (how many times beyond its default it drives the steps) is largest."""
    key, value, _ = max(candidates, key=lambda c: c[2])
    return key, value, hint


def swarm_estimate(scenario, *, domain=None) -> dict:
    """A swarm run (chapters 4-6): ``samples`` is an upper bound (robots x recorded frames, no
    losses), ``disk_bytes`` the size of its ``poses.parquet`` at most. The PoseLog is streamed to
    disk, so at most two row groups of samples are held (``samples``), beside the swarm's state
    (``robots``), the collision map (``collision``) and the evidence grid with its persistence
    (``map``, about 250 bytes a cell: CubicalRipser's T-construction needs 170, measured on a
    1580 x 1580 grid)."""
    from .domains.sources import build_domain
    from .poselog import CHUNK_ROWS

    sw, mp = scenario.swarm, scenario.mapping
    steps = sw.duration_s / sw.dt_s
    every = max(1.0, round(sw.record_every_s / sw.dt_s))
    samples = sw.robots * (1 + math.ceil(steps / every)) if steps <= MAX_STEPS else math.inf
    dom = build_domain(scenario.domain) if domain is None else domain
    res = sw.collision_resolution_m or (sw.sensing_radius_m / 4.0 if sw.sensing_radius_m > 0 else 0.01)
    map_cells, collision_cells = _cells(dom.size_m, mp.resolution_m), _cells(dom.size_m, res)
    parts = {"samples": 3 * min(samples, 2 * CHUNK_ROWS) * _BYTES_PER_SAMPLE, "robots": 400 * sw.robots,
             "collision": 24 * collision_cells, "map": 250 * map_cells}
    keys = {"steps": _steps_key("a shorter swarm.duration_s or a longer swarm.dt_s",
                                ("swarm.duration_s", sw.duration_s, sw.duration_s / 160.0),
                                ("swarm.dt_s", sw.dt_s, 0.2 / sw.dt_s)),
            "samples": ("swarm.record_every_s", sw.record_every_s, "a longer swarm.record_every_s"),
            "robots": ("swarm.robots", sw.robots, "fewer robots"),
            "collision": ("swarm.collision_resolution_m", sw.collision_resolution_m, "a coarser collision map")
            if sw.collision_resolution_m else ("swarm.sensing_radius_m", sw.sensing_radius_m,
                                               "a larger avoidance radius (a quarter of it is the collision map's cell) "
                                               "or a swarm.collision_resolution_m"),
            "map": ("mapping.resolution_m", mp.resolution_m, "coarser map cells")}
    return _result(steps, parts, keys=keys, work=sw.robots * steps + samples * mp.window_sigma ** 2 + map_cells,
                   cells=max(map_cells, collision_cells),
                   disk_bytes=samples * _BYTES_PER_SAMPLE, samples=samples)


def pde_estimate(scenario, *, domain=None) -> dict:
    """A chapter-3 run: the explicit scheme's steps over T (:func:`~swarmmap.pde.model.stable_dt`
    at the fastest deployment), its kept states (``states``: every state below
    ``ALL_STATES_BYTES``, else every ceil(sqrt(steps))-th, per deployment), the micro model's robots
    and its own steps (``micro``)."""
    from .grid import GridGeometry
    from .domains.sources import build_domain
    from .pde.model import ALL_STATES_BYTES, stable_dt

    p = scenario.pde
    n = p.macro_grid
    dom = build_domain(scenario.domain) if domain is None else domain
    grid = GridGeometry.covering(dom.origin_m, dom.size_m, dom.size_m[0] / n)
    steps = p.duration_s / stable_dt(grid, p.diffusion_m2_per_s, (p.speed_mps, p.speed_mps))
    micro_steps = p.duration_s / p.micro_dt_s
    deps = max(1, len(p.deployments))
    state = (n + 2) ** 2 * 8.0
    kept = min(steps + 1, max(ALL_STATES_BYTES / state, math.sqrt(steps) + 1)) * state
    parts = {"states": deps * (kept + 8 * state) + 16 * (steps + 1) * deps,
             "micro": 48.0 * p.robots + 8 * micro_steps + 16.0 * p.micro_grid**2}
    keys = {"steps": _steps_key("a shorter pde.duration_s or a coarser PDE grid",
                                ("pde.duration_s", p.duration_s, p.duration_s / 80.0),
                                ("pde.macro_grid", n, (n / 51.0) ** 2),
                                ("pde.diffusion_m2_per_s", p.diffusion_m2_per_s, p.diffusion_m2_per_s / 5e-4)),
            "micro_steps": _steps_key("a shorter pde.duration_s or a longer pde.micro_dt_s",
                                      ("pde.duration_s", p.duration_s, p.duration_s / 80.0),
                                      ("pde.micro_dt_s", p.micro_dt_s, 1.0 / p.micro_dt_s)),
            "states": ("pde.macro_grid", n, "a coarser PDE grid"),
            "micro": ("pde.robots", p.robots, "fewer robots")}
    solves = p.max_iter * len(p.initial_guesses) * 2 * deps
    return _result(max(steps, micro_steps), parts, keys=keys, cells=float(n) ** 2,
                   work=solves * steps * n**2 + deps * p.robots * micro_steps,
                   micro_steps=micro_steps, pde_steps=steps)


def field_estimate(scenario) -> dict:
    """A chapter-8 run: the network's N nodes (``side``^2 or ``nodes``), the K + 1 samples over T
    (``steps``), the dense eigenbasis where N is small enough for it (``basis``, N^2 floats thrice:
    :func:`~swarmmap.field.dynamics.spectral_basis`) and the sampled states (``samples``: the decay
    table, the data and the adjoint's full state, (K + 1) x N floats each)."""
    from .field.dynamics import DENSE_LIMIT

    f = scenario.field
    n = float(f.nodes if f.network == "random" else f.side ** 2)
    steps = f.duration_s * f.rate_hz
    parts = {"basis": 24.0 * n * n if n <= DENSE_LIMIT else 8.0 * 32 * n,
             "samples": 4 * 8.0 * (steps + 1) * n}
    side = ("field.nodes", f.nodes) if f.network == "random" else ("field.side", f.side)
    keys = {"steps": _steps_key("a shorter field.duration_s or a lower field.rate_hz",
                                ("field.duration_s", f.duration_s, f.duration_s / 50.0),
                                ("field.rate_hz", f.rate_hz, f.rate_hz / 10.0)),
            "basis": (*side, "a smaller network"),
            "samples": ("field.rate_hz", f.rate_hz, "a lower sampling rate or a shorter field.duration_s")}
    return _result(steps, parts, keys=keys, cells=n, nodes=n, work=f.max_iter * (steps + 1) * n + min(n, 3000.0) ** 3)


def explore_estimate(scenario, *, domain=None) -> dict:
    """A chapter-7 run: its steps, every robot's map of the domain at the occupancy resolution
    (``maps``: P and the observed mask, 9 bytes a cell, allocated tile by tile but bounded by the
    whole grid; the frontier strategy's two masks per robot), the swarm's union, truth and metrics
    (``grid``) and the recorded metrics (``records``)."""
    from .domains.sources import build_domain

    ex, oc = scenario.exploration, scenario.occupancy
    dom = build_domain(scenario.domain) if domain is None else domain
    cells = _cells(dom.size_m, oc.resolution_m)
    steps = ex.duration_s / ex.dt_s
    records = ex.duration_s / ex.record_every_s
    window = (2 * scenario.lidar.range_max_m / oc.resolution_m + 2) ** 2
    parts = {"maps": ex.robots * cells * 11.0, "grid": cells * 40.0, "records": records * ex.robots * 40.0,
             "window": 16.0 * window}
    keys = {"steps": _steps_key("a shorter exploration.duration_s or a longer exploration.dt_s",
                                ("exploration.duration_s", ex.duration_s, ex.duration_s / 120.0),
                                ("exploration.dt_s", ex.dt_s, 0.2 / ex.dt_s)),
            "maps": ("occupancy.resolution_m", oc.resolution_m, "coarser map cells or fewer robots"),
            "grid": ("occupancy.resolution_m", oc.resolution_m, "coarser map cells"),
            "records": ("exploration.record_every_s", ex.record_every_s, "a longer exploration.record_every_s"),
            "window": ("lidar.range_max_m", scenario.lidar.range_max_m, "a shorter range or coarser map cells")}
    beams = scenario.lidar.beams * scenario.lidar.range_max_m / oc.resolution_m
    return _result(steps, parts, keys=keys, cells=cells, work=ex.robots * steps * (beams + 1) + records * cells)


def estimate(scenario, *, domain=None) -> dict:
    """The estimate of any scenario kind (the functions above, by the kind's command)."""
    from .scenario import KINDS

    command = next(k.command for k in KINDS if isinstance(scenario, k.cls))
    if command == "field":
        return field_estimate(scenario)
    return {"run": swarm_estimate, "pde": pde_estimate, "explore": explore_estimate}[command](scenario, domain=domain)


def _refuse(key: str, value, what: str, hint: str):
    shown = f"{value:g}" if isinstance(value, float) else repr(value)
    raise ScenarioError(f"{key} = {shown}: {what}; expected {hint}")


def check_fits(scenario, *, domain=None, memory_bytes: float | None = None, out_dir: str | Path = ".") -> dict:
    """:func:`estimate`, refused with a :class:`ScenarioError` naming the key behind the largest
    part when the run takes more than :data:`MAX_STEPS` steps, a grid has more than
    :data:`MAX_CELLS` cells, its output would not fit the disk that holds ``out_dir`` (or its
    nearest existing parent) or its peak memory the machine's."""
    est = estimate(scenario, domain=domain)
    keys = est["keys"]
    for part in ("steps", "micro_steps"):
        if est.get(part, 0.0) > MAX_STEPS:
            key, value, hint = keys[part]
            _refuse(key, value, f"the run would take {est[part]:.3g} time steps, more than the {MAX_STEPS:.0e} "
                    "a run may take", hint)
    if est["cells"] > MAX_CELLS:
        key, value, hint = max(((keys[p], est["parts"][p]) for p in keys if p in est["parts"]), key=lambda kv: kv[1])[0]
        _refuse(key, value, f"a grid of {est['cells']:.3g} cells, more than the {MAX_CELLS:.0e} a run may hold", hint)
    where = Path(out_dir).resolve()
    while not where.exists():
        where = where.parent
    free = float(shutil.disk_usage(where).free)
    if est["disk_bytes"] > free:
        key, value, hint = keys["samples"]
        _refuse(key, value, f"{est['samples']:.3g} samples make a poses.parquet of about "
                f"{est['disk_bytes'] / 2**30:.3g} GiB, more than the {free / 2**30:.3g} GiB free on {where}",
                f"{hint}, fewer robots or a shorter run")
    have = machine_memory_bytes() if memory_bytes is None else memory_bytes
    if est["peak_bytes"] > have:
        part = max((p for p in est["parts"] if p in keys), key=lambda p: est["parts"][p])
        key, value, hint = keys[part]
        _refuse(key, value, f"the run needs about {est['peak_bytes'] / 2**30:.3g} GiB, more than this machine's "
                f"{have / 2**30:.3g} GiB", hint)
    return est


def _n(x: float) -> str:
    return f"{x:.0f}" if x < 1e9 else f"{x:.3g}"


def describe(est: dict) -> str:
    """One line of what :func:`estimate` found, for ``swarmmap scenario check``."""
    parts = [f"{_n(math.ceil(est['steps']))} time steps"]
    if "samples" in est:
        parts.append(f"records at most {_n(est['samples'])} samples (poses.parquet of at most "
                     f"{est['disk_bytes'] / 2**20:.0f} MiB)")
    if est["cells"] > 1:
        parts.append(f"{_n(est['cells'])} {'nodes' if 'nodes' in est else 'cells'} in its largest grid")
    return f"a run takes {', '.join(parts)}, about {est['peak_bytes'] / 2**20:.0f} MiB of memory at its peak"
