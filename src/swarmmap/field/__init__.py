"""Scalar-field estimation from a partially accessible sensor network (thesis chapter 8).

Its names are imported from their submodules on first use.
"""
from __future__ import annotations

from ..lazy import lazy_exports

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
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
