"""Chapter 7: lidar robots exploring on Lévy walks (plain, information-driven) or to frontiers,
mapping by consensus. :func:`explore` runs it (:mod:`~swarmmap.explore.run`); the strategies are
:mod:`~swarmmap.explore.levy` and :mod:`~swarmmap.explore.frontier` behind
:mod:`~swarmmap.explore.strategy`'s protocol."""
from .config import CommunicationConfig, ExplorationConfig
from .run import Exploration, explore

__all__ = ["CommunicationConfig", "ExplorationConfig", "Exploration", "explore"]
