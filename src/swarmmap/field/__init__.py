"""Scalar-field estimation from a partially accessible sensor network (thesis chapter 8)."""
from .config import FieldConfig
from .dynamics import Dynamics, Sampling, spectral_basis
from .experiment import (FieldEstimate, build_network, energy_curves, estimate_field, field_values,
                         gramian_curves)
from .network import Network, accessible_nodes, chain_network, grid_network, random_network
from .observability import gramian_trace, laplacian_energy, trace_bounds
from .reconstruct import baseline_interpolation, reconstruct

__all__ = ["FieldConfig", "Network", "grid_network", "chain_network", "random_network", "accessible_nodes",
           "Dynamics", "Sampling", "spectral_basis", "reconstruct", "baseline_interpolation", "gramian_trace",
           "trace_bounds", "laplacian_energy", "build_network", "field_values", "FieldEstimate", "estimate_field",
           "gramian_curves", "energy_curves"]
