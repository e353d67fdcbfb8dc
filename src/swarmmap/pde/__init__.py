"""Feature mapping by inversion of an advection-diffusion-reaction swarm model (thesis chapter 3)."""
from .indicator import Indicator, indicator_map, iou, perimeter
from .invert import Inversion, invert, noise_objective, tube_initial_guess
from .micro import simulate_encounters
from .model import ADRModel, Deployment, gaussian_initial, square_grid, stable_dt, step_matrix

__all__ = ["ADRModel", "Deployment", "square_grid", "Indicator", "Inversion", "indicator_map", "invert", "iou",
           "noise_objective", "perimeter", "tube_initial_guess", "simulate_encounters", "gaussian_initial",
           "stable_dt", "step_matrix"]
