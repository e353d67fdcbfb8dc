"""The model's numba sweeps: the forward step fused with the reaction, the adjoint, and the
deployments' gradients on numba's threads, on the padded layout (:func:`padded`).

The sparse reference of a step is :func:`swarmmap.pde.model.step_matrix`; the tests check these
sweeps against it. The kernels must be loops (one pass over the grid per step, temporal blocking
for L1) and are compiled by numba.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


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
    over them, which indexing s[i - N] directly prevents (several times slower; docs/notes/chapter3-speed.md)."""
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
# (docs/notes/chapter3-speed.md).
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
def deployment_gradients(m0s, E, diags, N, steps, every, faces, gs, w_t, kept, G, acc):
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
