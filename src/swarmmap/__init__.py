"""swarmmap: maps from what resource-constrained robot swarms can sense.

Stages (one module each): :mod:`~swarmmap.domain` and :mod:`~swarmmap.grid` (environments),
:mod:`~swarmmap.scenario` (validated TOML), :mod:`~swarmmap.io` (files), :mod:`~swarmmap.viz` (plots),
:mod:`~swarmmap.pipeline` (a scenario through every stage into a run directory).
"""
from .errors import DomainError, LogFormatError, ScenarioError, SwarmmapError
from .grid import GridGeometry

__version__ = "0.1.0"
__all__ = ["GridGeometry", "SwarmmapError", "ScenarioError", "DomainError", "LogFormatError", "__version__"]
