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
the package's ``scenarios/`` folder).
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from . import config
from .config import check_multiple, fail, nonneg, option, scenario_keys
from .errors import DomainError, ScenarioError
from .explore.run import CommunicationConfig, ExplorationConfig
from .field.config import FieldConfig
from .domains.sources import DomainConfig, TransmitterConfig, build_domain, check_domain_config
from .maps.stage import MAP_METHODS, MappingConfig
from .explore.occupancy import OccupancyConfig
from .pde.config import DeploymentConfig, PdeConfig
from .sim.config import LocalizationConfig, SwarmConfig
from .explore.lidar import LidarConfig

__all__ = ["Scenario", "PdeScenario", "FieldScenario", "DomainConfig", "TransmitterConfig", "SwarmConfig",
           "LocalizationConfig", "MappingConfig", "PdeConfig", "DeploymentConfig", "FieldConfig",
           "load_scenario", "load_any_scenario", "parse_scenario", "parse_pde_scenario", "parse_field_scenario",
           "scenario_to_toml", "builtin_scenarios", "builtin_scenario_text", "build_domain"]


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


def _kind(data: dict):
    if "exploration" in data:
        return parse_explore_scenario
    if "field" in data:
        return parse_field_scenario
    if "pde" in data:
        return parse_pde_scenario
    return parse_scenario


def load_any_scenario(name_or_path: str | Path) -> Scenario | FieldScenario | PdeScenario | ExploreScenario:
    """A swarm :class:`Scenario`, or a :class:`FieldScenario` / :class:`PdeScenario` for files with a
    ``[field]`` / ``[pde]`` table."""
    text, base, label = _scenario_text(name_or_path)
    data = config.parse_toml(text, label)
    return _kind(data)(data, base_dir=base)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a swarm scenario from a TOML file, or a built-in scenario by name."""
    text, base, label = _scenario_text(name_or_path)
    data = config.parse_toml(text, label)
    for table, cmd in (("field", "field"), ("pde", "pde"), ("exploration", "explore")):
        if table in data:
            raise ScenarioError(f"scenario {label!r} is a [{table}] scenario: run it with `swarmmap {cmd}`")
    return parse_scenario(data, base_dir=base)


def _builtin_dir() -> Path:
    return Path(str(resources.files("swarmmap.scenarios")))


def builtin_scenarios() -> dict[str, str]:
    """Names of the built-in scenarios mapped to their one-line descriptions."""
    out = {}
    for entry in sorted(_builtin_dir().glob("*.toml")):
        out[entry.stem] = tomllib.loads(entry.read_text()).get("description", "")
    return out


def builtin_scenario_text(name: str) -> str:
    """The TOML text of built-in scenario ``name``."""
    entry = _builtin_dir() / f"{name}.toml"
    if not entry.is_file():
        raise ScenarioError(f"scenario {name!r} is not built in: expected one of {', '.join(builtin_scenarios())}")
    return entry.read_text()


def _scenario_text(name_or_path: str | Path) -> tuple[str, Path, str]:
    """(text, the folder its relative paths resolve against, label)."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        try:
            return p.read_text(), p.resolve().parent, str(p)
        except OSError as exc:
            raise ScenarioError(f"scenario file {str(p)!r}: cannot read it ({exc.strerror})") from None
        except UnicodeDecodeError:
            raise ScenarioError(f"scenario file {str(p)!r}: not text; expected a TOML file") from None
    return builtin_scenario_text(str(name_or_path)), _builtin_dir(), str(name_or_path)


def scenario_to_toml(scenario) -> str:
    """TOML text of the fully resolved scenario; the parse functions read it back unchanged."""
    return config.to_toml(scenario)


def reference_markdown() -> str:
    """``docs/scenarios.md``: every key of the three scenario kinds, from the config fields' own
    documentation (``swarmmap scenario reference``; a test fails when the file is stale)."""
    kinds = ((Scenario, "Swarm scenarios (`swarmmap run`, `simulate`, `demo`; chapters 4-6)"),
             (PdeScenario, "Feature scenarios (`swarmmap pde`; chapter 3)"),
             (FieldScenario, "Field scenarios (`swarmmap field`; chapter 8)"),
             (ExploreScenario, "Exploration scenarios (`swarmmap explore`; chapter 7)"))
    out = ["# Scenario files", "",
           "Generated by `swarmmap scenario reference > docs/scenarios.md` from the option declarations",
           "(`swarmmap.config.option` fields beside each subsystem); do not edit by hand. A scenario is one",
           "TOML file; its kind is told by its tables (`[pde]`, `[field]`, else a swarm scenario). Unknown",
           "keys, wrong types and impossible values are refused with one line naming `section.key` (exit 2).",
           "Relative paths are relative to the scenario file's folder. Units are in the key names:",
           "`_m` metres, `_s` seconds, `_mps` m/s, `_m2_per_s` m^2/s, `_hz` Hz, `_deg` degrees.", ""]
    for cls, title in kinds:
        out += [f"## {title}", "", "| key | type | default | meaning |", "|---|---|---|---|"]
        for key, tp, default, doc in config.describe(cls):
            cell = lambda t: t.replace("|", "\\|")  # noqa: E731
            out.append(f"| `{key}` | {cell(tp)} | `{cell(default)}` | {cell(doc)} |")
        out.append("")
    return "\n".join(out)
