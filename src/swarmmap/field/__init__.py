"""Scalar-field estimation from a partially accessible sensor network (thesis chapter 8)."""
from .dynamics import Dynamics, Sampling, spectral_basis
from .network import Network, accessible_nodes, chain_network, grid_network, random_network
from .observability import gramian_trace, laplacian_energy, trace_bounds
from .reconstruct import baseline_interpolation, reconstruct

__all__ = ["Network", "grid_network", "chain_network", "random_network", "accessible_nodes", "Dynamics",
           "Sampling", "spectral_basis", "reconstruct", "baseline_interpolation", "gramian_trace", "trace_bounds",
           "laplacian_energy", "build_network", "field_values"]


def build_network(cfg, rng=None) -> Network:
    """The network a :class:`~swarmmap.scenario.FieldConfig` describes."""
    import numpy as np

    if cfg.network == "grid":
        return grid_network(cfg.side, region=cfg.region)
    if cfg.network == "chain":
        return chain_network(cfg.side, region=cfg.region)
    rng = np.random.default_rng(rng)
    x0, x1, y0, y1 = cfg.region
    pos = np.column_stack([rng.uniform(x0, x1, cfg.nodes), rng.uniform(y0, y1, cfg.nodes)])
    return random_network(pos, cfg.radius)


def field_values(cfg, positions):
    """The true field at the nodes for a :class:`~swarmmap.scenario.FieldConfig`."""
    from . import fields

    if cfg.source == "gaussian":
        return fields.gaussian_bumps(positions, cfg.bumps)
    xs, ys, grid = fields.read_gridded_csv(cfg.csv, cfg.columns)
    return fields.sample_gridded(xs, ys, grid, positions, missing=cfg.missing)
