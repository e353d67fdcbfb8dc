"""Feature mapping by inversion of an advection-diffusion-reaction swarm model (thesis chapter 3).

Its names are imported from their submodules on first use.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "Indicator": "indicator", "indicator_map": "indicator", "iou": "indicator", "perimeter": "indicator",
    "Inversion": "invert", "invert": "invert", "noise_objective": "invert", "tube_initial_guess": "invert",
    "simulate_encounters": "micro", "ADRModel": "model", "Deployment": "model", "gaussian_initial": "model",
    "square_grid": "model", "stable_dt": "model", "step_matrix": "model",
}
"""Each public name and the submodule that defines it."""
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    # PEP 562: a submodule is imported when one of its names is first asked for, so that reading
    # this package's config (the CLI does, at start-up) does not import numba and scipy's solvers
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
