"""Scenario files: TOML loaded into frozen, validated dataclasses.

A scenario is one of three kinds, told apart by its tables: a swarm :class:`Scenario`
(``[domain]``, ``[swarm]``, ``[localization]``, ``[mapping]``; chapters 4-6), a
:class:`PdeScenario` (``[domain]`` + ``[pde]``; chapter 3) or a :class:`FieldScenario`
(``[field]``; chapter 8). Each table's options are declared beside the subsystem that uses them
(:mod:`swarmmap.domains.sources`, :mod:`swarmmap.sim.config`, :mod:`swarmmap.maps.stage`,
:mod:`swarmmap.pde.config`, :mod:`swarmmap.field.config`) and validated by the generic loader
:mod:`swarmmap.config`. This module composes them and adds the checks that span tables. Every
problem raises :class:`~swarmmap.errors.ScenarioError` naming ``section.key``, the value and what
is expected. Relative paths resolve against the scenario file's folder (for a built-in scenario,
the package's ``scenario/builtin/`` folder, also named ``package:``). :data:`KINDS` is the one
registry of the kinds: the table that tells each, its command, class and parser.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import config
from ..config import check_multiple, fail, nonneg, option, scenario_keys
from ..errors import DomainError, ScenarioError
from ..explore.config import CommunicationConfig, ExplorationConfig
from ..field.config import FieldConfig
from ..domains.sources import DomainConfig, build_domain, check_domain_config
from ..maps.stage import MAP_METHODS, MappingConfig
from ..explore.occupancy import OccupancyConfig
from ..pde.config import PdeConfig
from ..sim.config import LocalizationConfig, SwarmConfig
from ..explore.lidar import LidarConfig

@dataclass(frozen=True)
class _Header:
    """The keys every scenario starts with."""

    seed: int = option(0, check=nonneg, doc="root seed of every random stream")
    name: str = option("scenario", doc="label")
    description: str = option("", doc="free text")


@dataclass(frozen=True)
class Scenario(_Header):
    """A swarm scenario (chapters 4-6): domain, swarm, localization and mapping."""

    domain: DomainConfig = option(DomainConfig)
    swarm: SwarmConfig = option(SwarmConfig)
    localization: LocalizationConfig = option(LocalizationConfig)
    mapping: MappingConfig = option(MappingConfig)


@dataclass(frozen=True)
class PdeScenario(_Header):
    """A chapter-3 scenario: the domain's obstacles are the feature to map."""

    name: str = option("pde", doc="label")
    domain: DomainConfig = option(DomainConfig)
    pde: PdeConfig = option(PdeConfig)


@dataclass(frozen=True)
class FieldScenario(_Header):
    """A chapter-8 scenario: ``seed`` drives the noise and random networks."""

    name: str = option("field", doc="label")
    field: FieldConfig = option(FieldConfig)


@dataclass(frozen=True)
class ExploreScenario(_Header):
    """A chapter-7 scenario: robots with lidar explore the domain and share maps."""

    name: str = option("explore", doc="label")
    domain: DomainConfig = option(DomainConfig)
    exploration: ExplorationConfig = option(ExplorationConfig)
    lidar: LidarConfig = option(LidarConfig)
    occupancy: OccupancyConfig = option(OccupancyConfig)
    communication: CommunicationConfig = option(CommunicationConfig)


def _domain(cfg: DomainConfig, base_dir: Path | None):
    """Check and build the ``[domain]`` table once, so a bad polygon or map is reported now."""
    cfg = check_domain_config(cfg, base_dir=base_dir)
    try:
        return cfg, build_domain(cfg)
    except DomainError as exc:
        raise ScenarioError(f"domain: {exc}") from None


def _cells_across(dom, key: str, cell_m: float) -> None:
    """Refuse a grid cell that leaves fewer than three cells across the domain's shorter side."""
    if cell_m * 3 > min(dom.size_m):
        fail(key, cell_m, f"a cell at most a third of the domain's shorter side ({min(dom.size_m):g} m)")


def parse_scenario(data: dict, *, base_dir: Path | None = None) -> Scenario:
    """Validate a swarm scenario dict (as read from TOML) and return the frozen :class:`Scenario`."""
    s = config.build(Scenario, data)
    domain_cfg, dom = _domain(s.domain, base_dir)
    s = replace(s, domain=domain_cfg)
    sw = s.swarm
    if sw.start == "given" and len(sw.start_positions_m) != sw.robots:
        raise ScenarioError(f"swarm.start_positions_m: {len(sw.start_positions_m)} positions given; "
                            f"expected one per robot (swarm.robots = {sw.robots})")
    if sw.start != "given" and sw.start_positions_m:
        raise ScenarioError(f"swarm.start_positions_m: only used with swarm.start = 'given', not {sw.start!r}")
    if sw.duration_s < sw.dt_s or sw.record_every_s < sw.dt_s:
        key = "duration_s" if sw.duration_s < sw.dt_s else "record_every_s"
        raise ScenarioError(f"swarm.{key} = {getattr(sw, key)!r}: expected at least one step (swarm.dt_s = {sw.dt_s})")
    for key in ("record_every_s", "duration_s"):
        check_multiple(f"swarm.{key}", getattr(sw, key), "swarm.dt_s", sw.dt_s)
    _cells_across(dom, "mapping.resolution_m", s.mapping.resolution_m)
    if sw.collision_resolution_m is not None:
        _cells_across(dom, "swarm.collision_resolution_m", sw.collision_resolution_m)
    lo, hi = s.mapping.delta_range
    if not 0.0 <= lo < hi <= 1.0:
        fail("mapping.delta_range", list(s.mapping.delta_range), "[lo, hi] with 0 <= lo < hi <= 1")
    if not s.mapping.methods:
        fail("mapping.methods", [], "at least one of " + ", ".join(repr(m) for m in MAP_METHODS))
    if s.localization.model == "rssi":
        with scenario_keys("domain"):
            dom.check_transmitters()
    return s


def parse_pde_scenario(data: dict, *, base_dir: Path | None = None) -> PdeScenario:
    """Validate a ``[pde]`` scenario dict and return the frozen :class:`PdeScenario`."""
    sc = config.build(PdeScenario, data)
    domain_cfg, dom = _domain(sc.domain, base_dir)
    sc = replace(sc, domain=domain_cfg)
    if abs(dom.size_m[0] - dom.size_m[1]) > 1e-9 or dom.origin_m != (0.0, 0.0):
        raise ScenarioError(f"domain: size_m = {list(dom.size_m)}, origin {list(dom.origin_m)}: the PDE model needs a "
                            "square domain with its lower-left corner at (0, 0)")
    if not sc.pde.deployments:
        raise ScenarioError("pde.deployments = []: expected at least one [[pde.deployments]] table")
    deps = []
    for i, d in enumerate(sc.pde.deployments):
        if not dom.contains(np.asarray(d.start_m)):
            fail(f"pde.deployments[{i}].start_m", list(d.start_m), "a point inside the domain")
        if d.data is not None:
            d = replace(d, data=config.resolve_path(d.data, f"pde.deployments[{i}].data", base_dir=base_dir))
        deps.append(d)
    sc = replace(sc, pde=replace(sc.pde, deployments=tuple(deps)))
    check_multiple("pde.duration_s", sc.pde.duration_s, "pde.micro_dt_s", sc.pde.micro_dt_s)
    return sc


def parse_field_scenario(data: dict, *, base_dir: Path | None = None) -> FieldScenario:
    """Validate a ``[field]`` scenario dict and return the frozen :class:`FieldScenario`."""
    sc = config.build(FieldScenario, data)
    f = sc.field
    x0, x1, y0, y1 = f.region
    if not (x1 > x0 and y1 > y0):
        fail("field.region", list(f.region), "[x_min, x_max, y_min, y_max] with x_max > x_min and y_max > y_min")
    if f.source == "csv":
        if f.csv is None or f.columns is None:
            raise ScenarioError("field.csv: source = 'csv' needs field.csv and field.columns = [x, y, value]")
        sc = replace(sc, field=replace(f, csv=config.resolve_path(f.csv, "field.csv", base_dir=base_dir)))
    if sc.field.readings is not None:
        sc = replace(sc, field=replace(sc.field, readings=config.resolve_path(sc.field.readings, "field.readings",
                                                                              base_dir=base_dir)))
    if f.accessible == "list" and not f.accessible_nodes:
        raise ScenarioError("field.accessible_nodes = []: expected node indices with accessible = 'list'")
    n = f.nodes if f.network == "random" else f.side ** 2
    if f.accessible != "list" and f.k > n:
        fail("field.k", f.k, f"at most the {n} nodes of the network")
    return sc


def parse_explore_scenario(data: dict, *, base_dir: Path | None = None) -> ExploreScenario:
    """Validate an ``[exploration]`` scenario dict and return the frozen :class:`ExploreScenario`."""
    sc = config.build(ExploreScenario, data)
    domain_cfg, dom = _domain(sc.domain, base_dir)
    _cells_across(dom, "occupancy.resolution_m", sc.occupancy.resolution_m)
    return replace(sc, domain=domain_cfg)


@dataclass(frozen=True)
class Kind:
    """One scenario kind: the ``table`` that tells it (None: a swarm scenario, which has none of the
    others), the ``command`` that runs it, its frozen ``cls``, its ``parse`` function and its
    heading in ``docs/scenarios.md``."""

    table: str | None
    command: str
    cls: type
    parse: Callable
    title: str


KINDS = (Kind(None, "run", Scenario, parse_scenario, "Swarm scenarios (`swarmmap run`, `simulate`, `demo`; chapters 4-6)"),
         Kind("pde", "pde", PdeScenario, parse_pde_scenario, "Feature scenarios (`swarmmap pde`; chapter 3)"),
         Kind("field", "field", FieldScenario, parse_field_scenario, "Field scenarios (`swarmmap field`; chapter 8)"),
         Kind("exploration", "explore", ExploreScenario, parse_explore_scenario,
              "Exploration scenarios (`swarmmap explore`; chapter 7)"))
"""The scenario kinds, in the order of ``docs/scenarios.md``."""


def kind_of(data: dict) -> Kind:
    """The kind of a scenario table: the last of :data:`KINDS` whose table it has, else a swarm scenario."""
    return next((k for k in reversed(KINDS) if k.table in data), KINDS[0])


def kind_by_command(command: str) -> Kind:
    """The kind that ``swarmmap COMMAND`` runs (``run``, ``pde``, ``field``, ``explore``)."""
    return next(k for k in KINDS if k.command == command)
