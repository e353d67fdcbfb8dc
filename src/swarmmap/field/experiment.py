"""A chapter-8 experiment end to end, and the observability curves of Figs. 8.5-8.6.

:func:`estimate_field` is the stage behind ``swarmmap field``: build the network a
:class:`~swarmmap.field.config.FieldConfig` describes, sample its field, simulate the accessible
nodes' data (eqs. 8.1-8.3, 8.20), reconstruct the initial field (eq. 8.8) and compare it with the
no-dynamics interpolation baseline. It computes only and returns a frozen :class:`FieldEstimate`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from .config import FieldConfig
from .dynamics import Dynamics, Sampling, spectral_basis
from .network import Network, accessible_nodes, chain_network, grid_network, random_network
from .observability import gramian_trace, laplacian_energy, trace_bounds
from .reconstruct import Reconstruction, baseline_interpolation, reconstruct


def build_network(config: FieldConfig, *, rng: np.random.Generator | int | None = None) -> Network:
    """The network a :class:`FieldConfig` describes (random positions drawn from ``rng``)."""
    if config.network == "grid":
        return grid_network(config.side, region=config.region)
    if config.network == "chain":
        return chain_network(config.side, region=config.region)
    rng = np.random.default_rng(rng)
    x0, x1, y0, y1 = config.region
    pos = np.column_stack([rng.uniform(x0, x1, config.nodes), rng.uniform(y0, y1, config.nodes)])
    return random_network(pos, config.radius)


def field_values(config: FieldConfig, positions: np.ndarray) -> np.ndarray:
    """The true field at the nodes (N,) for a :class:`FieldConfig`."""
    from . import fields

    if config.source == "gaussian":
        return fields.gaussian_bumps(positions, config.bumps)
    xs, ys, grid = fields.read_gridded_csv(config.csv, config.columns)
    return fields.sample_gridded(xs, ys, grid, positions, missing=config.missing)


@dataclass(frozen=True, eq=False)
class FieldEstimate:
    """Result of :func:`estimate_field`: the network, accessible nodes, true field, data y_hat
    (K+1, k), the reconstruction, the baseline, the dynamics (for the Gramian) and the time the
    reconstruction took (s)."""

    config: FieldConfig
    network: Network
    accessible: np.ndarray
    x_true: np.ndarray
    y_hat: np.ndarray
    dynamics: Dynamics
    reconstruction: Reconstruction
    baseline: np.ndarray
    reconstruction_s: float

    def over_time(self, *, frames: int = 20) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """The field at every node at ``frames`` times over the horizon, x(t) = e^{-L t} x0 (eq. 8.1):
        (times (F,) s, the true field (F, N) or None where it is unknown, the one the reconstructed
        x0 gives (F, N)), propagated by scipy's expm_multiply."""
        from scipy.sparse.linalg import expm_multiply

        x0 = self.reconstruction.x0 if self.x_true is None else np.column_stack([self.x_true, self.reconstruction.x0])
        xs = expm_multiply(-self.network.laplacian, np.asarray(x0, float), start=0.0, stop=self.config.duration_s,
                           num=frames, endpoint=True)
        times = np.linspace(0.0, self.config.duration_s, frames)
        return (times, None, xs) if self.x_true is None else (times, xs[..., 0], xs[..., 1])

    def summary(self) -> dict:
        """The numbers of ``summary.json`` (docs/outputs.md)."""
        cfg, rec, x_true = self.config, self.reconstruction, self.x_true
        errors = {"rmse": None, "relative_error": None, "baseline_relative_error": None}  # measured: no truth
        if x_true is not None:
            spread = float(np.linalg.norm(x_true - x_true.mean())) or 1.0
            errors = {"rmse": float(np.sqrt(np.mean((rec.x0 - x_true) ** 2))),
                      "relative_error": float(np.linalg.norm(rec.x0 - x_true)) / spread,
                      "baseline_relative_error": float(np.linalg.norm(self.baseline - x_true)) / spread}
        out = {
            "network": self.network.kind, "n_nodes": self.network.n, "accessible": int(len(self.accessible)),
            **errors,
            "iterations": rec.iterations, "solver": cfg.solver, "final_residual": float(rec.residuals[-1]),
            "objective_initial": rec.objective_initial, "objective_final": rec.objective_final,
            "reconstruction_s": round(self.reconstruction_s, 3),
        }
        basis = self.dynamics.basis
        if basis is not None:
            horizon = float(self.dynamics.s.times[-1])
            lo, hi = trace_bounds(basis.lam, len(self.accessible), horizon)
            out.update(gramian_trace=gramian_trace(basis, self.accessible, horizon), bound_lower=lo,
                       bound_upper=hi, laplacian_energy=laplacian_energy(basis.lam))
        return out


def read_readings(path: str, n_nodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Measured readings of accessible nodes: a CSV with columns ``t_s`` (s, from 0), ``node`` (a
    network index) and ``value``, every node read at every time. Returns (the nodes, sorted; the
    times, sorted; the values (times, nodes)); refuses a bad file naming the row or the gap."""
    import pyarrow as pa

    from ..errors import LogFormatError
    from ..io.tables import read_csv

    where = f"field.readings = {path!r}"
    try:
        table = read_csv(path)
    except (OSError, pa.ArrowException) as exc:
        raise LogFormatError(f"{where}: cannot read it as CSV ({str(exc).splitlines()[0]})") from None
    missing = [c for c in ("t_s", "node", "value") if c not in table.column_names]
    if missing:
        raise LogFormatError(f"{where}: no column {missing[0]!r}; expected t_s, node, value (it has "
                             + ", ".join(table.column_names) + ")")
    try:
        t, node, value = (np.asarray(table.column(c).to_numpy(zero_copy_only=False), float)
                          for c in ("t_s", "node", "value"))
    except (ValueError, TypeError, pa.ArrowException):
        raise LogFormatError(f"{where}: t_s, node and value must be numbers") from None
    bad = np.flatnonzero(~np.isfinite(t) | ~np.isfinite(value) | (node != np.round(node)) | (node < 0)
                         | (node >= n_nodes) | (t < 0))
    if bad.size:
        k = int(bad[0])
        raise LogFormatError(f"{where}: row {k} (t_s = {t[k]}, node = {node[k]}, value = {value[k]}): expected "
                             f"t_s >= 0, a node index in [0, {n_nodes}) and a finite value")
    nodes, times = np.unique(node.astype(int)), np.unique(t)
    if times[0] != 0.0 or len(times) < 2:
        raise LogFormatError(f"{where}: times from {times[0]} ({len(times)} of them); expected at least two, from 0")
    y = np.full((len(times), len(nodes)), np.nan)
    y[np.searchsorted(times, t), np.searchsorted(nodes, node.astype(int))] = value
    gap = np.argwhere(np.isnan(y))
    if gap.size:
        i, j = gap[0]
        raise LogFormatError(f"{where}: node {nodes[j]} has no reading at t_s = {times[i]}; expected every node "
                             "read at every time")
    return nodes, times, y


def estimate_field(config: FieldConfig, *, seed: int | np.random.SeedSequence = 0, progress=None) -> FieldEstimate:
    """Chapter 8 on a :class:`FieldConfig`: one child of ``seed`` draws a random network, another the
    process and measurement noise. With ``readings`` the data are measured (:func:`read_readings`):
    its nodes are the accessible ones, its times the samples, and the truth is unknown (``x_true``
    None)."""
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    net_seed, noise_seed = seq.spawn(2)
    net = build_network(config, rng=np.random.default_rng(net_seed))
    if config.readings is not None:
        acc, times, y_hat = read_readings(config.readings, net.n)
        x_true = None
        dyn = Dynamics(net, acc, Sampling.at(times))
    else:
        spec = list(config.accessible_nodes) if config.accessible == "list" else config.accessible
        acc = accessible_nodes(net, spec, config.k, side=config.accessible_side)
        x_true = field_values(config, net.positions)
        dyn = Dynamics(net, acc, Sampling.uniform(config.duration_s, config.rate_hz))
        y_hat = dyn.simulate(x_true, process_std=config.process_std, measurement_std=config.measurement_std,
                             rng=np.random.default_rng(noise_seed))
    if not np.all(np.isfinite(y_hat)):
        raise ScenarioError("field: the readings overflow to infinity or NaN; expected smaller field values or "
                            "noise (field.bumps, field.process_std, field.measurement_std)")
    if progress is not None:
        progress("field", 0.2)
    t0 = time.perf_counter()
    rec = reconstruct(dyn, y_hat, regularization=config.regularization, solver=config.solver, tol=config.tol,
                      max_iter=config.max_iter)
    wall = time.perf_counter() - t0
    if progress is not None:
        progress("field", 1.0)
    return FieldEstimate(config=config, network=net, accessible=acc, x_true=x_true, y_hat=y_hat, dynamics=dyn,
                         reconstruction=rec, baseline=baseline_interpolation(net.positions, acc, y_hat[0]),
                         reconstruction_s=wall)


def gramian_curves(*, sizes=(100, 400), duration_s: float = 50.0, ratios=np.linspace(0.05, 0.5, 10)
                   ) -> dict[str, np.ndarray]:
    """Fig. 8.5: for chain and grid networks of each size, rows [k / N, Trace W(0, T), lower, upper
    bound of eq. 8.13] over the sensor ratios (the first k nodes accessible)."""
    curves = {}
    for n in sizes:
        side = int(round(np.sqrt(n)))
        for kind, make in (("chain", chain_network), ("grid", grid_network)):
            basis = spectral_basis(make(side))
            rows = []
            for k in sorted({max(1, int(round(f * side * side))) for f in ratios}):
                lo, hi = trace_bounds(basis.lam, k, duration_s)
                rows.append([k / (side * side), gramian_trace(basis, np.arange(k), duration_s), lo, hi])
            curves[f"{kind}-{side * side}"] = np.array(rows)
    return curves


def energy_curves(*, sides=tuple(range(3, 21))) -> dict[str, list[list[float]]]:
    """Fig. 8.6: [N, first-order Laplacian energy (eq. 8.21)] of chain and grid networks of side l."""
    return {kind: [[s * s, laplacian_energy(spectral_basis(make(s)).lam)] for s in sides]
            for kind, make in (("chain", chain_network), ("grid", grid_network))}


@dataclass(frozen=True, eq=False)
class FieldAnalysis:
    """Figs. 8.5-8.6: the Gramian curves (:func:`gramian_curves`) and the Laplacian energies
    (:func:`energy_curves`) over ``duration_s`` (s), and whether they show what the thesis says."""

    duration_s: float
    gramian: dict[str, np.ndarray]
    energy: dict[str, list[list[float]]]

    @property
    def bounds_hold(self) -> bool:
        """Every Gramian trace lies between its bounds of eq. 8.13 (to 1e-9)."""
        return bool(all(np.all((c[:, 2] <= c[:, 1] + 1e-9) & (c[:, 1] <= c[:, 3] + 1e-9)) for c in self.gramian.values()))

    @property
    def grid_energy_smaller(self) -> bool:
        """The grid's Laplacian energy is below the chain's at every N > 1 (Fig. 8.6)."""
        return bool(all(g[1] < c[1] for g, c in zip(self.energy["grid"], self.energy["chain"]) if g[0] > 1))

    def summary(self) -> dict:
        """The run's ``summary.json`` numbers: duration_s, gramian, energy, bounds_hold, grid_energy_smaller."""
        return {"duration_s": self.duration_s, "gramian": {k: v.tolist() for k, v in self.gramian.items()},
                "energy": self.energy, "bounds_hold": self.bounds_hold, "grid_energy_smaller": self.grid_energy_smaller}


def analyse_fields(*, duration_s: float = 50.0) -> FieldAnalysis:
    """Figs. 8.5-8.6 for chain and grid networks of 100 and 400 nodes over ``duration_s`` (s)."""
    return FieldAnalysis(duration_s, gramian_curves(duration_s=duration_s), energy_curves())

