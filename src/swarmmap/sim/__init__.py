"""Swarm simulation (thesis chapters 4-6): correlated random walks with avoidance and per-robot estimators."""
from .config import LocalizationConfig, SwarmConfig
from .swarm import Simulation, SwarmState, init_state, simulate, sort_by_cell, step
from .world import CollisionMap, World

__all__ = ["SwarmConfig", "LocalizationConfig", "Simulation", "SwarmState", "World", "CollisionMap", "simulate",
           "step", "init_state", "sort_by_cell"]
