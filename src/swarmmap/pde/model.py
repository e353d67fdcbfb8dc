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
from numba import njit, prange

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
    reference of the fused sweeps (:func:`forward_sweep`, :func:`adjoint_sweep`)."""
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


@njit(cache=True, inline="always")
def _stencil_row(src, iy, n, wd, wl, wr, wu, xa, xb, ya, yb, out):
    """One grid row of the five-point step: out[ix] = the sum over cell (iy, ix) and its neighbours
    of src times their weights (``wd``, ``wl``, ``wr``, ``wu``: below, left, right, above), the
    cell's own weight A's diagonal, 1 minus what leaves through its inner faces (``xa`` right,
    ``xb`` left, ``ya`` up, ``yb`` down). The interior of a row reads the three rows it needs
    through slices indexed from 0, so that numba drops its negative-index wraparound and LLVM
    vectorises the loop (1.5x the flat-index form, the same bits; ``benchmarks/bench_pde.py``).
    The code generated is fragile: a copy that differed only in two local names (``below`` and
    ``above``) measured at the slow speed, so time an edit with the benchmark."""
    base = iy * n
    down, up = iy > 0, iy + 1 < n
    dy = (ya if up else 0.0) + (yb if down else 0.0)
    for ix in (0, n - 1):  # the row's two ends
        c = base + ix
        a = (1.0 - dy - (xa if ix + 1 < n else 0.0) - (xb if ix > 0 else 0.0)) * src[c]
        if ix > 0:
            a += wl * src[c - 1]
        if ix + 1 < n:
            a += wr * src[c + 1]
        if down:
            a += wd * src[c - n]
        if up:
            a += wu * src[c + n]
        out[ix] = a
    dd = 1.0 - xa - xb - dy
    md = src[base:base + n]
    if down and up:
        dn = src[base - n:base]
        upr = src[base + n:base + 2 * n]
        for ix in range(1, n - 1):
            out[ix] = wd * dn[ix] + wl * md[ix - 1] + dd * md[ix] + wr * md[ix + 1] + wu * upr[ix]
    else:  # the first or the last row: one neighbour row
        oth = src[base - n:base] if down else src[base + n:base + 2 * n]
        wo = wd if down else wu
        for ix in range(1, n - 1):
            out[ix] = wl * md[ix - 1] + dd * md[ix] + wr * md[ix + 1] + wo * oth[ix]


@njit(cache=True)
def forward_sweep(m0, E, n, steps, xa, xb, ya, yb, keep, states, G):
    """The forward solve m^{k+1} = E (A m^k), k < steps, of one deployment in place: the five-point
    stencil of :func:`step_matrix` applied row by row with the exact reaction E = exp(-k K dt),
    no matrix and no Python call per step. Writes G[k] = sum(m^k) and, with ``keep``, every state
    to ``states`` (steps + 1, n * n); without, ``states`` (2, n * n) is the double buffer."""
    nn = n * n
    row = np.empty(n)
    for c in range(nn):
        states[0, c] = m0[c]
    G[0] = m0.sum()
    for k in range(steps):
        cur = states[k] if keep else states[k % 2]
        nxt = states[k + 1] if keep else states[(k + 1) % 2]
        total = 0.0
        for iy in range(n):
            _stencil_row(cur, iy, n, ya, xa, xb, yb, xa, xb, ya, yb, row)  # (A m)[c]: A[c, c-n] = ya, ...
            e, out = E[iy * n:(iy + 1) * n], nxt[iy * n:(iy + 1) * n]
            for ix in range(n):
                v = e[ix] * row[ix]
                out[ix] = v
                total += v
        G[k + 1] = total


@njit(cache=True)
def adjoint_sweep(states, E, n, steps, xa, xb, ya, yb, residual_w):
    """The discrete adjoint of :func:`forward_sweep` (module docstring) with unit deployment
    weight: lambda^N = r^N 1, lambda^k = r^k 1 + A^T E lambda^{k+1}, and returns
    sum_{k >= 1} lambda^k * m^k (n * n,), the gradient's sum. ``residual_w`` (steps + 1,): w_t r^k
    per step; the deployment's weight w scales the result (:meth:`ADRModel.objective_and_gradient`)."""
    nn = n * n
    lam = np.full(nn, residual_w[steps])
    acc = lam * states[steps]
    v, v_next = E * lam, np.empty(nn)  # E lambda^{k+1}, the stencil's input, and the next one
    row = np.empty(n)
    for k in range(steps - 1, 0, -1):
        base_r = residual_w[k]
        for iy in range(n):
            _stencil_row(v, iy, n, yb, xb, xa, ya, xa, xb, ya, yb, row)  # (A^T v)[c]: A[c-n, c] = yb, ...
            rows = slice(iy * n, (iy + 1) * n)
            acc_r, m_r, e_r, vn_r = acc[rows], states[k, rows], E[rows], v_next[rows]
            for ix in range(n):
                lam_c = base_r + row[ix]  # lambda^k
                acc_r[ix] += lam_c * m_r[ix]
                vn_r[ix] = e_r[ix] * lam_c
        v, v_next = v_next, v
    return acc


@njit(cache=True, parallel=True)
def _deployment_gradients(m0s, E, n, steps, faces, gs, w_t, G, acc):
    """Every deployment's forward and adjoint sweeps at once, in parallel over the deployments
    (numba ``prange``; each writes only its own rows): G[j] the integrals of deployment j, acc[j]
    its gradient's sum sum_k lambda^k * m^k with unit weight."""
    for j in prange(m0s.shape[0]):
        states = np.empty((steps + 1, n * n))
        forward_sweep(m0s[j], E, n, steps, faces[j, 0], faces[j, 1], faces[j, 2], faces[j, 3], True, states, G[j])
        rw = w_t * (G[j] - gs[j])
        acc[j] = adjoint_sweep(states, E, n, steps, faces[j, 0], faces[j, 1], faces[j, 2], faces[j, 3], rw)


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
        self.correct_numerical_diffusion = correct_numerical_diffusion
        self.m0 = [gaussian_initial(grid, d.start_m, d.sigma0_m).ravel() for d in deployments]
        self.g = [np.interp(self.times, d.times, d.g) if d.g is not None else None for d in deployments]
        self.solves = 0

    def forward(self, K: np.ndarray, i: int, *, keep: bool = False):
        """Masses of deployment i: the integral G (steps+1,) and, with ``keep``, every state (steps+1, n*n)."""
        self.solves += 1
        E = np.exp(-self.k * np.asarray(K, float).ravel() * self.dt)
        G = np.empty(self.steps + 1)
        states = np.empty((self.steps + 1 if keep else 2, self.n * self.n))
        forward_sweep(self.m0[i], E, self.n, self.steps, *self.faces[i], keep, states, G)
        return G, states if keep else None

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
        solved together (:func:`_deployment_gradients`: numba threads over the deployments); the
        same numbers at any thread count, each deployment's alone."""
        K = np.asarray(K, float).reshape(-1)
        use = list(use)
        E = np.exp(-self.k * K * self.dt)
        w_t = np.full(self.steps + 1, self.dt)
        G = np.empty((len(use), self.steps + 1))
        acc = np.empty((len(use), self.n * self.n))
        _deployment_gradients(np.array([self.m0[i] for i in use]), E, self.n, self.steps,
                              np.array([self.faces[i] for i in use]), np.array([self.g[i] for i in use]), w_t, G, acc)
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
