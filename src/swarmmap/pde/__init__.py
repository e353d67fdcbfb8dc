"""Feature mapping by inversion of an advection-diffusion-reaction swarm model (thesis chapter 3).

Its names are imported from their submodules on first use.
"""
from __future__ import annotations

from ..lazy import lazy_exports

_EXPORTS = {
    "Indicator": "indicator", "indicator_map": "indicator", "iou": "indicator", "perimeter": "indicator",
    "Inversion": "invert", "invert": "invert", "noise_objective": "invert", "tube_initial_guess": "invert",
    "simulate_encounters": "micro", "ADRModel": "model", "Deployment": "model", "gaussian_initial": "model",
    "square_grid": "model", "stable_dt": "model", "step_matrix": "model",
}
"""Each public name and the submodule that defines it."""
__all__ = list(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
