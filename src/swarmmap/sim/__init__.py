"""Swarm simulation (thesis chapters 4-6): correlated random walks with avoidance and per-robot estimators."""
from .config import LocalizationConfig, SwarmConfig
from .swarm import Prefetch, Simulation, SwarmState, World, init_state, simulate, sort_by_cell, step, step_draws
from .world import CollisionMap

__all__ = ["SwarmConfig", "LocalizationConfig", "Simulation", "SwarmState", "World", "CollisionMap", "simulate",
           "step", "step_draws", "Prefetch", "init_state", "sort_by_cell"]
