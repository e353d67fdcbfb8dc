"""swarmmap: maps from what resource-constrained robot swarms can sense.

One package per subsystem: :mod:`~swarmmap.domains` (environments), :mod:`~swarmmap.sim` (the
swarm), :mod:`~swarmmap.maps` (chapters 4-6: evidence, barcodes, obstacles, roadmaps, routes,
metric maps), :mod:`~swarmmap.explore` (chapter 7), :mod:`~swarmmap.pde` (chapter 3),
:mod:`~swarmmap.field` (chapter 8), :mod:`~swarmmap.io` (files); :mod:`~swarmmap.scenario`
(validated TOML), :mod:`~swarmmap.budget` (a run's size before it starts), :mod:`~swarmmap.viz`
(plots) and :mod:`~swarmmap.pipeline` (a scenario through its stages into a run directory).
"""
from .errors import DomainError, LogFormatError, ScenarioError, SwarmmapError
from .grid import GridGeometry

__version__ = "0.1.0"
__all__ = ["GridGeometry", "SwarmmapError", "ScenarioError", "DomainError", "LogFormatError", "__version__"]
