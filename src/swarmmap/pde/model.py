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

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import ParameterError
from ..grid import GridGeometry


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


def step_matrix(grid: GridGeometry, diffusion_m2_per_s: float, velocity_mps, dt_s: float, *,
                correct_numerical_diffusion: bool = True) -> sp.csr_matrix:
    """The sparse advection-diffusion step A (cells flattened row-major), no-flux boundaries."""
    n, h = _square(grid)
    dt = dt_s
    diffusion = diffusion_m2_per_s
    vx, vy = float(velocity_mps[0]), float(velocity_mps[1])
    idx = np.arange(n * n).reshape(n, n)
    rows, cols, vals = [], [], []

    def face(a, b, d_coef, v):
        # flux from cell a to its right/upper neighbour b across one face, per unit mass in a and b
        cd = d_coef * dt / h ** 2
        out_a = cd + (max(v, 0.0) * dt / h)  # leaves a
        out_b = cd + (max(-v, 0.0) * dt / h)  # leaves b
        rows.extend([b.ravel(), a.ravel(), a.ravel(), b.ravel()])
        cols.extend([a.ravel(), a.ravel(), b.ravel(), b.ravel()])
        vals.extend([np.full(a.size, out_a), np.full(a.size, -out_a), np.full(a.size, out_b), np.full(a.size, -out_b)])

    dx_num = abs(vx) * h / 2 * (1 - abs(vx) * dt / h) if correct_numerical_diffusion else 0.0
    dy_num = abs(vy) * h / 2 * (1 - abs(vy) * dt / h) if correct_numerical_diffusion else 0.0
    # where the grid is too coarse for the full correction, the physical diffusion is dropped entirely
    dxe, dye = max(diffusion - dx_num, 0.0), max(diffusion - dy_num, 0.0)
    face(idx[:, :-1], idx[:, 1:], dxe, vx)
    face(idx[:-1, :], idx[1:, :], dye, vy)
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
        self.A = [step_matrix(grid, diffusion_m2_per_s, d.velocity_mps, self.dt,
                              correct_numerical_diffusion=correct_numerical_diffusion) for d in deployments]
        self.m0 = [gaussian_initial(grid, d.start_m, d.sigma0_m).ravel() for d in deployments]
        self.g = [np.interp(self.times, d.times, d.g) if d.g is not None else None for d in deployments]
        self.solves = 0

    def forward(self, K: np.ndarray, i: int, *, keep: bool = False):
        """Masses of deployment i: the integral G (steps+1,) and, with ``keep``, every state (steps+1, n*n)."""
        self.solves += 1
        E = np.exp(-self.k * K.ravel() * self.dt)
        m = self.m0[i].copy()
        G = np.empty(self.steps + 1)
        G[0] = m.sum()
        states = np.empty((self.steps + 1, m.size)) if keep else None
        if keep:
            states[0] = m
        A = self.A[i]
        for n in range(self.steps):
            m = E * (A @ m)
            G[n + 1] = m.sum()
            if keep:
                states[n + 1] = m
        return G, states

    def objective(self, K: np.ndarray, *, weights=None, regularization: float = 0.0, use=None) -> float:
        """J (eq. 3.10, discretised) alone: one forward solve per deployment, no adjoint."""
        K = np.asarray(K, float).reshape(-1)
        J = 0.5 * regularization * self.h ** 2 * float(K @ K)
        for i in range(len(self.deps)) if use is None else use:
            r = self.forward(K, i)[0] - self.g[i]
            J += 0.5 * (1.0 if weights is None else weights[i]) * self.dt * float(r @ r)
        return J

    def objective_and_gradient(self, K: np.ndarray, *, weights=None, regularization: float = 0.0, use=None):
        """J (eq. 3.10, discretised) and its exact gradient with respect to the cell values of K."""
        K = np.asarray(K, float).reshape(-1)
        use = range(len(self.deps)) if use is None else use
        w_t = np.full(self.steps + 1, self.dt)
        E = np.exp(-self.k * K * self.dt)
        J = 0.5 * regularization * self.h ** 2 * float(K @ K)
        grad = regularization * self.h ** 2 * K
        for i in use:
            wi = 1.0 if weights is None else weights[i]
            G, states = self.forward(K, i, keep=True)
            r = G - self.g[i]
            J += 0.5 * wi * float(np.sum(w_t * r * r))
            self.solves += 1  # the adjoint sweep costs one more solve
            lam = wi * w_t[-1] * r[-1] * np.ones_like(K)
            acc = lam * states[-1]
            At = self.A[i].T.tocsr()
            for n in range(self.steps - 1, 0, -1):
                lam = wi * w_t[n] * r[n] + At @ (E * lam)
                acc += lam * states[n]
            grad += -self.k * self.dt * acc
        return J, grad
