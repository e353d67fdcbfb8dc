"""Scalar-field estimation from a partially accessible sensor network (thesis chapter 8).

Its names are imported from their submodules on first use.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "FieldConfig": "config", "Dynamics": "dynamics", "Sampling": "dynamics", "spectral_basis": "dynamics",
    "FieldEstimate": "experiment", "build_network": "experiment", "energy_curves": "experiment",
    "estimate_field": "experiment", "field_values": "experiment", "gramian_curves": "experiment",
    "Network": "network", "accessible_nodes": "network", "chain_network": "network", "grid_network": "network",
    "random_network": "network", "gramian_trace": "observability", "laplacian_energy": "observability",
    "trace_bounds": "observability", "baseline_interpolation": "reconstruct", "reconstruct": "reconstruct",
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
