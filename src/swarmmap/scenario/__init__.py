"""Scenario files: TOML loaded into frozen, validated dataclasses, one of four kinds.

:mod:`~swarmmap.scenario.kinds` declares the kinds (:data:`~swarmmap.scenario.kinds.KINDS`) and
their cross-table checks, :mod:`~swarmmap.scenario.files` reads files and built-in scenarios
(``builtin/*.toml``) and writes the key reference.
"""
from ..domains.sources import DomainConfig, TransmitterConfig, build_domain
from ..field.config import FieldConfig
from ..maps.stage import MappingConfig
from ..pde.config import DeploymentConfig, PdeConfig
from ..sim.config import LocalizationConfig, SwarmConfig
from .files import (builtin_dir, builtin_scenario_text, builtin_scenarios, load_any_scenario, load_scenario,
                    reference_markdown, scenario_text, scenario_to_toml)
from .kinds import (KINDS, ExploreScenario, FieldScenario, Kind, PdeScenario, Scenario, kind_by_command, kind_of,
                    parse_explore_scenario, parse_field_scenario, parse_pde_scenario, parse_scenario)

__all__ = ["Scenario", "PdeScenario", "FieldScenario", "ExploreScenario", "DomainConfig", "TransmitterConfig",
           "SwarmConfig", "LocalizationConfig", "MappingConfig", "PdeConfig", "DeploymentConfig", "FieldConfig",
           "KINDS", "Kind", "kind_of", "kind_by_command", "load_scenario", "load_any_scenario", "parse_scenario",
           "parse_pde_scenario", "parse_field_scenario", "parse_explore_scenario", "scenario_text", "scenario_to_toml",
           "builtin_dir", "builtin_scenarios", "builtin_scenario_text", "build_domain", "reference_markdown"]
