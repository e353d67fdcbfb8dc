"""Swarm simulation (thesis chapters 4-6): correlated random walks with avoidance and per-robot estimators."""
from .swarm import SwarmState, World, check_transmitters, init_state, simulate, sort_by_cell, step
from .world import CollisionMap

__all__ = ["SwarmState", "World", "CollisionMap", "simulate", "step", "init_state", "sort_by_cell", "check_transmitters"]
