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
from numba import njit, prange

from ..errors import ParameterError
from ..grid import GridGeometry


# The most memory (bytes) in which the gradient's sweeps may keep every state, all of numba's
# threads together; beyond it they keep checkpoints and recompute the states between them
# (:func:`adjoint_sweep`), one forward pass more. Below it they time both ways and use the faster
# (:class:`_SpacingTuner`): keeping every state is faster while the states stay in cache, and
# slower once they do not (docs/benchmarks.md).
ALL_STATES_BYTES = 256 * 2 ** 20


class _SpacingTuner:
    """Chooses the gradient's checkpoint spacing among ``options`` by timing them (as FFTW's
    planner does): each option runs a burst of BURST calls at first, then the fastest by the
    median of its latest SAMPLES times, and every RETRY calls a burst of another, since another
    job's load on the machine can change which is faster. A call is timed only after WARM calls
    in a row of the same option: keeping every state runs slowly for its first several calls
    after the gradient has kept checkpoints (docs/benchmarks.md), and the first call of an option
    also allocates its states. The median keeps one slow or fast run, of which a shared machine's
    other jobs make many, from deciding alone. The results are the same bits at any spacing, so
    only the speed depends on it."""

    BURST, WARM, SAMPLES, RETRY = 10, 6, 3, 100

    def __init__(self, options: tuple[int, ...]):
        self.options = options
        self.seconds: dict[int, list[float]] = {o: [] for o in options}
        self.retries = 0
        self._burst: list[int] = []  # the calls left in the current burst
        self._since = 0  # calls since the last burst
        self._last, self._streak = None, 0  # the last call's option, and the calls of it in a row before

    def estimate(self, option: int) -> float:
        """The median of ``option``'s latest SAMPLES timed runs, s."""
        return float(np.median(self.seconds[option]))

    def best(self) -> int:
        """The option with the lowest :meth:`estimate`."""
        return min(self.options, key=self.estimate)

    def choose(self) -> int:
        if not self._burst:
            untried = [o for o in self.options if not self.seconds[o]]
            if untried:
                self._burst = [untried[0]] * self.BURST
            elif len(self.options) > 1 and self._since >= self.RETRY:
                others = [o for o in self.options if o != self.best()]
                self._burst = [others[self.retries % len(others)]] * self.BURST
                self.retries += 1
                self._since = 0
        return self._burst[0] if self._burst else self.best()

    def record(self, option: int, seconds: float) -> None:
        if self._burst and self._burst[0] == option:
            self._burst.pop()
        else:
            self._since += 1
        self._streak = self._streak + 1 if option == self._last else 0
        self._last = option
        if self._streak >= self.WARM:
            self.seconds[option] = (self.seconds[option] + [seconds])[-self.SAMPLES:]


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


def padded(a, n: int) -> np.ndarray:
    """(n * n,) cell values as the ((n + 2)^2,) padded layout of the sweeps: the grid inside a
    frame of ghost cells that hold 0 (rows and columns 0 and n + 1)."""
    out = np.zeros((n + 2, n + 2))
    out[1:-1, 1:-1] = np.asarray(a, float).reshape(n, n)
    return out.ravel()


def unpadded(a, n: int) -> np.ndarray:
    """The inverse of :func:`padded`: the (..., n * n) cells inside the frame."""
    a = np.asarray(a)
    return a.reshape(a.shape[:-1] + (n + 2, n + 2))[..., 1:-1, 1:-1].reshape(a.shape[:-1] + (n * n,))


def step_diagonal(n: int, xa: float, xb: float, ya: float, yb: float) -> np.ndarray:
    """A's diagonal in the padded layout: 1 minus the fractions that leave each cell through its
    inner faces (the walls let nothing through), 0 on the frame."""
    i = np.arange(n)
    up, right = np.where(i + 1 < n, ya, 0.0), np.where(i + 1 < n, xa, 0.0)
    down, left = np.where(i > 0, yb, 0.0), np.where(i > 0, xb, 0.0)
    return padded(1.0 - right[None, :] - left[None, :] - (up + down)[:, None], n)


@njit(cache=True, inline="always")
def _rows(s, N, ra=1, rb=-1):
    """Rows ra..rb-1 of the padded ``s`` (rb = -1: rows 1..N-2, the grid's rows, each with the
    frame's two columns) and the same cells' neighbours below, left, right and above, as slices
    indexed from 0. Numba then drops its negative-index wraparound and LLVM vectorises the loops
    over them, which indexing s[i - N] directly prevents (several times slower; docs/benchmarks.md)."""
    if rb < 0:
        rb = N - 1
    return (s[(ra - 1) * N:(rb - 1) * N], s[ra * N - 1:rb * N - 1], s[ra * N:rb * N],
            s[ra * N + 1:rb * N + 1], s[(ra + 1) * N:(rb + 1) * N])


@njit(cache=True, inline="always", fastmath={"contract"})
def _forward_step(src, N, wd, wl, wr, wu, diag, E, out, ra=1, rb=-1):
    """out = E (A src) on the padded layout, one flat loop over rows ra..rb-1 (all of the grid's
    by default). The frame's zeros stand in for the walls: a neighbour across a wall reads 0, and
    E = 0 on the frame writes 0 there, so no cell needs a branch."""
    dn, lf, md, rt, up = _rows(src, N, ra, rb)
    _, _, d, _, _ = _rows(diag, N, ra, rb)
    _, _, e, _, _ = _rows(E, N, ra, rb)
    _, _, o, _, _ = _rows(out, N, ra, rb)
    for i in range(d.shape[0]):
        o[i] = e[i] * (wd * dn[i] + wl * lf[i] + d[i] * md[i] + wr * rt[i] + wu * up[i])


@njit(cache=True, inline="always")
def _zero_frame_rows(s, N):
    """The frame's first and last rows of the padded ``s`` set to 0 (the steps write rows 1..N-2)."""
    s[:N] = 0.0
    s[N * (N - 1):] = 0.0


@njit(cache=True, inline="always")
def _add_to_lanes(x, start, lanes):
    """lanes[g % 8] += x[i] in ascending i, g = start + i the index of x[i] in its array: the
    partial sums of :func:`_sum`, which may be taken a band of rows at a time, in the same order,
    so with the same bits."""
    n = x.shape[0]
    h = min((8 - start % 8) % 8, n)
    for i in range(h):
        lanes[(start + i) % 8] += x[i]
    s0, s1, s2, s3, s4, s5, s6, s7 = lanes[0], lanes[1], lanes[2], lanes[3], lanes[4], lanes[5], lanes[6], lanes[7]
    m = h + (n - h) // 8 * 8
    for i in range(h, m, 8):
        s0 += x[i]
        s1 += x[i + 1]
        s2 += x[i + 2]
        s3 += x[i + 3]
        s4 += x[i + 4]
        s5 += x[i + 5]
        s6 += x[i + 6]
        s7 += x[i + 7]
    lanes[0], lanes[1], lanes[2], lanes[3], lanes[4], lanes[5], lanes[6], lanes[7] = s0, s1, s2, s3, s4, s5, s6, s7
    for i in range(m, n):
        lanes[(start + i) % 8] += x[i]


@njit(cache=True, inline="always")
def _combine_lanes(s):
    """The sum of :func:`_add_to_lanes`'s eight partial sums, in a fixed order."""
    return ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))


@njit(cache=True, inline="always")
def _sum(x):
    """sum(x) over eight interleaved partial sums, x[i] in partial sum i % 8, added in a fixed
    order (no fastmath, so the order is the code's): several times faster than one running sum,
    whose adds each wait on the last."""
    s = np.zeros(8)
    _add_to_lanes(x, 0, s)
    return _combine_lanes(s)


# The forward steps run WAVE_STEPS steps per pass over the grid, in bands of WAVE_ROWS rows, each
# step's band a row behind the last step's, so that a band's inputs are still in L1 when the next
# step reads them (temporal blocking). That pays from WAVE_MIN_SIDE padded cells a side, where a
# step's four arrays outgrow a 48 KB L1; below, one step a pass over the whole grid is faster
# (docs/benchmarks.md).
WAVE_STEPS, WAVE_ROWS, WAVE_MIN_SIDE = 8, 8, 40


@njit(cache=True, inline="always")
def _pass_steps(N):
    """The steps of one pass of :func:`_forward_steps` on a padded grid of N x N cells."""
    return WAVE_STEPS if N >= WAVE_MIN_SIDE else 1


@njit(cache=True, fastmath={"contract"})
def _forward_steps(states, steps, N, xa, xb, ya, yb, diag, E, G, every, kept):
    """Forward steps 1..steps from state 0 in states[0], state k written to states[k % len(states)]
    (every state, or a ring of at least :func:`_pass_steps` + 1), several steps a pass over the grid
    on large grids (:data:`WAVE_STEPS`). Writes G[k] = sum(m^k) unless G is empty, G's eight partial
    sums taken a band at a time in :func:`_sum`'s order, so every state and G are the bits of one
    step at a time; and, with ``every`` > 1, m^k to kept[k // every] for every k that it divides."""
    n = N - 2
    L = states.shape[0]
    T = _pass_steps(N)
    rows = WAVE_ROWS if N >= WAVE_MIN_SIDE else n
    sums = G.shape[0] > 0
    lanes = np.zeros((T, 8))
    for k0 in range(0, steps, T):
        Tp = min(T, steps - k0)
        lanes[:] = 0.0
        for j in range(1, Tp + 1):
            _zero_frame_rows(states[(k0 + j) % L], N)
        for p in range(1, n + Tp, rows):  # p: the first row of step k0 + 1's band
            for j in range(1, Tp + 1):  # step k0 + j: rows ra..rb-1, j - 1 rows behind
                ra = max(1, p - j + 1)
                rb = min(n + 1, p - j + 1 + rows)
                if ra < rb:
                    out = states[(k0 + j) % L]
                    _forward_step(states[(k0 + j - 1) % L], N, ya, xa, xb, yb, diag, E, out, ra, rb)
                    if sums:
                        _, _, o, _, _ = _rows(out, N, ra, rb)
                        _add_to_lanes(o, ra * N, lanes[j - 1])
        for k in range(k0 + 1, k0 + Tp + 1):
            if sums:
                G[k] = _combine_lanes(lanes[k - k0 - 1])
            if every > 1 and k % every == 0:
                kept[k // every] = states[k % L]


@njit(cache=True, fastmath={"contract"})
def forward_sweep(m0, E, diag, N, steps, xa, xb, ya, yb, every, kept, G):
    """The forward solve m^{k+1} = E (A m^k), k < steps, of one deployment: the five-point stencil
    of :func:`step_matrix` on the padded layout (:func:`padded`; ``diag`` from
    :func:`step_diagonal`; ``E`` = exp(-k K dt), padded so that it is 0 on the frame), no matrix
    and no Python call per step, several steps a pass over the grid on large grids
    (:func:`_forward_steps`). Writes G[k] = sum(m^k) and m^k to kept[k // every] for every k that
    ``every`` divides (``every`` = 1 keeps every state; the gradient may keep checkpoints,
    :func:`adjoint_sweep`). ``fastmath`` allows only contraction: a product and a sum become one
    fused multiply-add, rounded once, so the results are those of the machine's FMA."""
    G[0] = _sum(m0)
    kept[0] = m0
    if every == 1:  # each state straight into its row of ``kept``: a copy per step would cost half a sweep more
        _forward_steps(kept, steps, N, xa, xb, ya, yb, diag, E, G, every, kept)
    else:  # into a ring of one pass's states, the checkpoints copied out
        ring = np.empty((_pass_steps(N) + 1, N * N))
        ring[0] = m0
        _forward_steps(ring, steps, N, xa, xb, ya, yb, diag, E, G, every, kept)


@njit(cache=True, inline="always", fastmath={"contract"})
def _adjoint_step(k, steps, rk, m_k, v, diag, E, N, xa, xb, ya, yb, acc, v_next):
    """One step back of :func:`adjoint_sweep`: lambda^k = r^k 1 + A^T v (v = E lambda^{k+1}, unused
    at k = steps), acc += lambda^k * m^k, and v_next = E lambda^k, on rows 1..N-2."""
    wd, wl, wr, wu = yb, xb, xa, ya  # A^T's weights: A^T[c, c-N] = A[c-N, c] = yb, ...
    _, _, d, _, _ = _rows(diag, N)
    _, _, e, _, _ = _rows(E, N)
    _, _, m, _, _ = _rows(m_k, N)
    _, _, a, _, _ = _rows(acc, N)
    _, _, vn, _, _ = _rows(v_next, N)
    if k == steps:
        for i in range(m.shape[0]):
            a[i] = rk * m[i]
            vn[i] = e[i] * rk
    else:
        dn, lf, md, rt, up = _rows(v, N)
        for i in range(m.shape[0]):
            lam = rk + (wd * dn[i] + wl * lf[i] + d[i] * md[i] + wr * rt[i] + wu * up[i])  # lambda^k
            a[i] += lam * m[i]
            vn[i] = e[i] * lam


@njit(cache=True, fastmath={"contract"})
def adjoint_sweep(checkpoints, every, E, diag, N, steps, xa, xb, ya, yb, residual_w):
    """The discrete adjoint of :func:`forward_sweep` (module docstring) with unit deployment
    weight: lambda^N = r^N 1, lambda^k = r^k 1 + A^T E lambda^{k+1}, and returns
    sum_{k >= 1} lambda^k * m^k (padded), the gradient's sum. ``residual_w`` (steps + 1,): w_t r^k
    per step; the deployment's weight w scales the result (:meth:`ADRModel.objective_and_gradient`).

    The states come from ``checkpoints``, m^k for every k that ``every`` divides. With ``every``
    = 1 they are all there and are read back in turn. Otherwise each segment between two
    checkpoints is recomputed from the first, last segment first, into a buffer of ``every`` + 1
    states: with ``every`` near sqrt(steps) the checkpoints and the buffer stay in the core's
    cache, for about a sqrt(steps)-th of all states' memory, at the cost of one more forward pass
    (:meth:`ADRModel.spacing_options` and :class:`_SpacingTuner` choose)."""
    NN = N * N
    acc = np.zeros(NN)
    v, v_next = np.zeros(NN), np.zeros(NN)  # E lambda^{k+1}, the stencil's input, and the next one
    if every == 1:
        for k in range(steps, 0, -1):
            _adjoint_step(k, steps, residual_w[k], checkpoints[k], v, diag, E, N, xa, xb, ya, yb, acc, v_next)
            v, v_next = v_next, v
        return acc
    seg = np.zeros((every + 1, NN))
    no_sums = np.empty(0)
    for j in range((steps - 1) // every, -1, -1):
        k0 = j * every
        k1 = min(k0 + every, steps)
        seg[0] = checkpoints[j]
        _forward_steps(seg, k1 - k0, N, xa, xb, ya, yb, diag, E, no_sums, 0, seg)
        for k in range(k1, k0, -1):
            _adjoint_step(k, steps, residual_w[k], seg[k - k0], v, diag, E, N, xa, xb, ya, yb, acc, v_next)
            v, v_next = v_next, v
    return acc


@njit(cache=True, parallel=True)
def _deployment_gradients(m0s, E, diags, N, steps, every, faces, gs, w_t, kept, G, acc):
    """Every deployment's forward and adjoint sweeps at once, in parallel over the deployments
    (numba ``prange`` over ``kept.shape[0]`` workers, worker t taking deployments t, t + workers,
    ...; each writes only its own rows), all on the padded layout: G[j] the integrals of
    deployment j, acc[j] its gradient's sum sum_k lambda^k * m^k with unit weight. kept[t]
    (steps // every + 1, N * N) holds worker t's current deployment's states m^k for every k that
    ``every`` divides (:func:`forward_sweep`): one buffer a worker, not one a deployment, so that
    it stays in cache from one deployment to the next."""
    workers = kept.shape[0]
    for t in prange(workers):
        for j in range(t, m0s.shape[0], workers):
            xa, xb, ya, yb = faces[j, 0], faces[j, 1], faces[j, 2], faces[j, 3]
            forward_sweep(m0s[j], E, diags[j], N, steps, xa, xb, ya, yb, every, kept[t], G[j])
            rw = w_t * (G[j] - gs[j])
            acc[j] = adjoint_sweep(kept[t], every, E, diags[j], N, steps, xa, xb, ya, yb, rw)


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
        self._tuners: dict = {}  # a _SpacingTuner by (deployments, workers, options): times that compare

    def __getstate__(self):
        # a process pool's task carries the model: not its states, nor timings of this process
        return {**self.__dict__, "_kept": {}, "_tuners": {}}

    def spacing_options(self, workers: int) -> tuple[int, ...]:
        """The spacings at which the gradient's sweeps may keep states and recompute the rest
        (:func:`adjoint_sweep`) when ``workers`` threads solve deployments at once: every state (1)
        where the workers' states fit ALL_STATES_BYTES, and ceil(sqrt(steps)), the spacing that
        keeps the least in memory; :attr:`checkpoint_every` alone where it is set. The results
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
        solved together (:func:`_deployment_gradients`: numba threads over the deployments); the
        same numbers at any thread count, each deployment's alone. The states go to a buffer the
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
        tuner = self._tuners.setdefault((len(use), workers, options), _SpacingTuner(options))
        every = tuner.choose()
        shape = (workers, self.steps // every + 1, (n + 2) ** 2)
        if shape not in self._kept:
            # kept between calls: fresh pages for 13 MB of states (51 x 51, 572 steps) would cost
            # their page faults at every evaluation
            self._kept = {k: v for k, v in self._kept.items() if k[0] == workers}
            self._kept[shape] = np.empty(shape)
        t0 = time.perf_counter()
        _deployment_gradients(np.array([self._m0_padded[i] for i in use]), self._E(K),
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
