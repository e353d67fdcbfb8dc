"""Advection-diffusion-reaction model of a swarm (thesis eqs. 3.3-3.5) and its discrete adjoint.

du/dt = div(D grad u - v(t) u) - k K(x) u on the square grid of ``n x n`` cells, no-flux walls.
Conservative finite volumes, one explicit step per dt: upwind advection and central diffusion
(the linear step A, a sparse matrix: every face flux leaves one cell and enters its neighbour,
so mass is conserved to round-off), then the reaction integrated exactly, m <- exp(-k K dt) m.
The state is the mass per cell (fraction of the swarm), so its sum is the integral of u.
The step is chosen automatically for positivity (dt <= cfl / (sum 2 D_a / h_a^2 + |v_a| / h_a)).
Upwind advection adds the numerical diffusion |v| h / 2 (1 - |v| dt / h) per axis; by default it
is subtracted from D (``correct_numerical_diffusion``) so the scheme's modified equation has the
physical D, which keeps the macroscopic model on the microscopic ensemble (on grids so coarse
that |v| h / 2 exceeds D, the scheme's diffusion is the numerical one alone).

The objective (eq. 3.10, time integrals by the rectangle rule on the steps) and its exact
gradient: with m^{n+1} = E(K) A m^n, E = diag(exp(-k K dt)), and residuals r^n = 1.m^n - g^n,
the adjoint is lambda^N = w r^N 1, lambda^n = w r^n 1 + A^T E lambda^{n+1}, and
dJ/dK = -k dt sum_{n>=1} lambda^n * m^n + lambda h^2 K  (hand-derived from the Lagrangian of
the discrete scheme; the thesis's continuous adjoint is A.8-A.9, gradient B.4).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp

from ..errors import ParameterError
from ..grid import GridGeometry
from ._sweeps import deployment_gradients, forward_sweep, padded, step_diagonal, unpadded
from ._tuning import SpacingTuner


# The most memory (bytes) in which the gradient's sweeps may keep every state, all of numba's
# threads together; beyond it they keep checkpoints and recompute the states between them
# (swarmmap.pde._sweeps.adjoint_sweep), one forward pass more. Below it they time both ways and
# use the faster (swarmmap.pde._tuning.SpacingTuner): keeping every state is faster while the
# states stay in cache, and slower once they do not (docs/notes/chapter3-speed.md).
ALL_STATES_BYTES = 256 * 2 ** 20


def square_grid(n: int, size_m: float = 1.0) -> GridGeometry:
    """The PDE's grid: n x n square cells over [0, size_m]^2 (cell (iy, ix), row 0 at the lowest y)."""
    return GridGeometry(origin_m=(0.0, 0.0), cell_m=(size_m / n, size_m / n), shape=(n, n))


def _square(grid: GridGeometry) -> tuple[int, float]:
    """(n, h) of a square grid of square cells at the origin; refuses any other."""
    (ny, nx), (dx, dy) = grid.shape, grid.cell_m
    if ny != nx or abs(dx - dy) > 1e-12 * dx or grid.origin_m != (0.0, 0.0):
        raise ParameterError("grid", grid, "n x n square cells with the origin at (0, 0) (pde.model.square_grid)")
    return nx, dx


def stable_dt(grid: GridGeometry, diffusion_m2_per_s: float, velocity_mps, *, cfl: float = 0.9) -> float:
    """The largest step, s, keeping the explicit scheme positive, times ``cfl``."""
    _, h = _square(grid)
    vx, vy = abs(velocity_mps[0]), abs(velocity_mps[1])
    return cfl / (4.0 * diffusion_m2_per_s / h ** 2 + (vx + vy) / h)


def face_fractions(grid: GridGeometry, diffusion_m2_per_s: float, velocity_mps, dt_s: float, *,
                   correct_numerical_diffusion: bool = True) -> tuple[float, float, float, float]:
    """(x_a, x_b, y_a, y_b): the fractions of a cell's mass that cross one face per step, from the
    cell on the left (below) into its right (upper) neighbour (``_a``) and back (``_b``): central
    diffusion plus upwind advection, the numerical diffusion subtracted (module docstring)."""
    _, h = _square(grid)
    dt = dt_s
    vx, vy = float(velocity_mps[0]), float(velocity_mps[1])
    dx_num = abs(vx) * h / 2 * (1 - abs(vx) * dt / h) if correct_numerical_diffusion else 0.0
    dy_num = abs(vy) * h / 2 * (1 - abs(vy) * dt / h) if correct_numerical_diffusion else 0.0
    # where the grid is too coarse for the full correction, the physical diffusion is dropped entirely
    dxe, dye = max(diffusion_m2_per_s - dx_num, 0.0), max(diffusion_m2_per_s - dy_num, 0.0)
    out = []
    for d_coef, v in ((dxe, vx), (dye, vy)):
        cd = d_coef * dt / h ** 2
        out += [cd + max(v, 0.0) * dt / h, cd + max(-v, 0.0) * dt / h]
    return tuple(out)


def step_matrix(grid: GridGeometry, diffusion_m2_per_s: float, velocity_mps, dt_s: float, *,
                correct_numerical_diffusion: bool = True) -> sp.csr_matrix:
    """The sparse advection-diffusion step A (cells flattened row-major), no-flux boundaries: the
    reference of the fused sweeps (:mod:`swarmmap.pde._sweeps`)."""
    n, _ = _square(grid)
    xa, xb, ya, yb = face_fractions(grid, diffusion_m2_per_s, velocity_mps, dt_s,
                                    correct_numerical_diffusion=correct_numerical_diffusion)
    idx = np.arange(n * n).reshape(n, n)
    rows, cols, vals = [], [], []

    def face(a, b, out_a, out_b):
        # flux from cell a to its right/upper neighbour b across one face, per unit mass in a and b
        rows.extend([b.ravel(), a.ravel(), a.ravel(), b.ravel()])
        cols.extend([a.ravel(), a.ravel(), b.ravel(), b.ravel()])
        vals.extend([np.full(a.size, out_a), np.full(a.size, -out_a), np.full(a.size, out_b), np.full(a.size, -out_b)])

    face(idx[:, :-1], idx[:, 1:], xa, xb)
    face(idx[:-1, :], idx[1:, :], ya, yb)
    rows.append(idx.ravel())
    cols.append(idx.ravel())
    vals.append(np.ones(n * n))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n * n, n * n))


def gaussian_initial(grid: GridGeometry, centre_m, sigma_m: float) -> np.ndarray:
    """Cell masses (n, n) of a Gaussian swarm of total mass 1 (eq. 3.5), exact cell integrals, renormalised."""
    from scipy.special import ndtr

    n, h = _square(grid)
    e = np.arange(n + 1) * h
    px = np.diff(ndtr((e - centre_m[0]) / sigma_m))
    py = np.diff(ndtr((e - centre_m[1]) / sigma_m))
    m = np.outer(py, px)
    return m / m.sum()


@dataclass(frozen=True, eq=False)
class Deployment:
    """One swarm deployment: start (m), constant velocity (m/s), spread sigma0 (m), data g(t) on
    ``times`` (s), and the number of robots g is a fraction of (for the data's noise level)."""

    start_m: tuple[float, float]
    velocity_mps: tuple[float, float]
    sigma0_m: float
    times: np.ndarray | None = None
    g: np.ndarray | None = None
    robots: int | None = None


class ADRModel:
    """Forward and adjoint solves of eq. 3.3 for a set of deployments on one grid."""

    def __init__(self, grid: GridGeometry, deployments: list[Deployment], *, diffusion_m2_per_s: float,
                 rate_per_s: float, duration_s: float, cfl: float = 0.9, correct_numerical_diffusion: bool = True):
        self.n, self.h = _square(grid)
        self.size_m = self.n * self.h
        self.grid, self.deps, self.D, self.k, self.T = grid, deployments, diffusion_m2_per_s, rate_per_s, duration_s
        vmax = max((max(abs(d.velocity_mps[0]), abs(d.velocity_mps[1])) for d in deployments), default=0.0)
        dt = stable_dt(grid, diffusion_m2_per_s, (vmax, vmax), cfl=cfl)
        self.steps = int(np.ceil(duration_s / dt))
        self.dt = duration_s / self.steps
        self.times = np.arange(self.steps + 1) * self.dt
        self.faces = [face_fractions(grid, diffusion_m2_per_s, d.velocity_mps, self.dt,
                                     correct_numerical_diffusion=correct_numerical_diffusion) for d in deployments]
        self.diags = [step_diagonal(self.n, *f) for f in self.faces]
        self.checkpoint_every: int | None = None  # None: the gradient times its options (spacing_options)
        self.correct_numerical_diffusion = correct_numerical_diffusion
        self.m0 = [gaussian_initial(grid, d.start_m, d.sigma0_m).ravel() for d in deployments]
        self._m0_padded = [padded(m, self.n) for m in self.m0]  # the sweeps' layout, padded once
        self.g = [np.interp(self.times, d.times, d.g) if d.g is not None else None for d in deployments]
        self.solves = 0
        self._kept: dict = {}  # the gradient's states by shape, reused between evaluations (parts)
        self._tuners: dict = {}  # a SpacingTuner by (deployments, workers, options): times that compare

    def __getstate__(self):
        # a process pool's task carries the model: not its states, nor timings of this process
        return {**self.__dict__, "_kept": {}, "_tuners": {}}

    def spacing_options(self, workers: int) -> tuple[int, ...]:
        """The spacings at which the gradient's sweeps may keep states and recompute the rest
        (:func:`~swarmmap.pde._sweeps.adjoint_sweep`) when ``workers`` threads solve deployments
        at once: every state (1) where the workers' states fit ALL_STATES_BYTES, and
        ceil(sqrt(steps)), the spacing that keeps the least in memory; :attr:`checkpoint_every` alone where it is set. The results
        are the same bits at any spacing."""
        if self.checkpoint_every is not None:
            return (self.checkpoint_every,)
        sqrt_steps = max(1, int(np.ceil(np.sqrt(self.steps))))
        if workers * (self.steps + 1) * (self.n + 2) ** 2 * 8 <= ALL_STATES_BYTES and sqrt_steps > 1:
            return (1, sqrt_steps)
        return (sqrt_steps,)

    def forward(self, K: np.ndarray, i: int, *, keep: bool = False):
        """Masses of deployment i: the integral G (steps+1,) and, with ``keep``, every state (steps+1, n*n)."""
        self.solves += 1
        n, every = self.n, 1 if keep else self.steps + 1
        G = np.empty(self.steps + 1)
        kept = np.empty((self.steps // every + 1, (n + 2) ** 2))
        forward_sweep(self._m0_padded[i], self._E(K), self.diags[i], n + 2, self.steps, *self.faces[i], every, kept, G)
        return G, unpadded(kept, n) if keep else None

    def _E(self, K) -> np.ndarray:
        """The exact reaction of one step, exp(-k K dt), in the sweeps' padded layout (0 on the frame)."""
        return padded(np.exp(-self.k * np.asarray(K, float).ravel() * self.dt), self.n)

    def step_matrix(self, i: int) -> sp.csr_matrix:
        """Deployment i's step A as a sparse matrix (the reference of the fused sweeps)."""
        return step_matrix(self.grid, self.D, self.deps[i].velocity_mps, self.dt,
                           correct_numerical_diffusion=self.correct_numerical_diffusion)

    def objective(self, K: np.ndarray, *, weights=None, regularization: float = 0.0, use=None) -> float:
        """J (eq. 3.10, discretised) alone: one forward solve per deployment, no adjoint."""
        K = np.asarray(K, float).reshape(-1)
        J = 0.5 * regularization * self.h ** 2 * float(K @ K)
        for i in range(len(self.deps)) if use is None else use:
            r = self.forward(K, i)[0] - self.g[i]
            J += 0.5 * (1.0 if weights is None else weights[i]) * self.dt * float(r @ r)
        return J

    def parts(self, K: np.ndarray, use) -> list[tuple[float, np.ndarray]]:
        """(J_i, dJ_i/dK) of each deployment in ``use`` without the regularisation, the deployments
        solved together (:func:`~swarmmap.pde._sweeps.deployment_gradients`: numba threads over
        the deployments); the same numbers at any thread count, each deployment's alone. The states go to a buffer the
        model keeps between calls, so one model must not be evaluated from two Python threads at
        once (a process pool gets a copy each)."""
        K = np.asarray(K, float).reshape(-1)
        use = list(use)
        n = self.n
        w_t = np.full(self.steps + 1, self.dt)
        G = np.empty((len(use), self.steps + 1))
        acc = np.empty((len(use), (n + 2) ** 2))
        workers = min(len(use), numba.get_num_threads())
        options = self.spacing_options(workers)
        tuner = self._tuners.setdefault((len(use), workers, options), SpacingTuner(options))
        every = tuner.choose()
        shape = (workers, self.steps // every + 1, (n + 2) ** 2)
        if shape not in self._kept:
            # kept between calls: fresh pages for 13 MB of states (51 x 51, 572 steps) would cost
            # their page faults at every evaluation
            self._kept = {k: v for k, v in self._kept.items() if k[0] == workers}
            self._kept[shape] = np.empty(shape)
        t0 = time.perf_counter()
        deployment_gradients(np.array([self._m0_padded[i] for i in use]), self._E(K),
                              np.array([self.diags[i] for i in use]), n + 2, self.steps, every,
                              np.array([self.faces[i] for i in use]), np.array([self.g[i] for i in use]), w_t,
                              self._kept[shape], G, acc)
        tuner.record(every, time.perf_counter() - t0)
        acc = unpadded(acc, n)
        self.solves += 2 * len(use)  # a forward and an adjoint sweep each
        out = []
        for j, i in enumerate(use):
            r = G[j] - self.g[i]
            out.append((0.5 * float(np.sum(w_t * r * r)), -self.k * self.dt * acc[j]))
        return out

    def objective_and_gradient(self, K: np.ndarray, *, weights=None, regularization: float = 0.0, use=None):
        """J (eq. 3.10, discretised) and its exact gradient with respect to the cell values of K."""
        K = np.asarray(K, float).reshape(-1)
        use = range(len(self.deps)) if use is None else use
        J = 0.5 * regularization * self.h ** 2 * float(K @ K)
        grad = regularization * self.h ** 2 * K
        for i, (Ji, gi) in zip(use, self.parts(K, use)):
            wi = 1.0 if weights is None else weights[i]
            J += wi * Ji
            grad += wi * gi
        return J, grad
