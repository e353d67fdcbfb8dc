"""The cell integrals of eq. 4.2 folded into the evidence scores: the numba kernels behind
:func:`swarmmap.maps.evidence.free_probability` (its docstring gives the scores' definitions).

Per sample: the window of cells that can change the score (:func:`_reach`), then the integrals,
exact (products of normal CDF differences when Sigma is diagonal, Genz's BVNU on the corner
lattice when it is correlated) or, for ``method = "fast"``, the midpoint rule with its curvature
term where sigma spans at least :data:`FAST_CELLS` cells, exact again within a band of rho and of
the sample's largest integral.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# Gauss-Legendre nodes (the negative half) and weights on [-1, 1] for 6, 12 and 20 points (BVNU).
_GL = [np.polynomial.legendre.leggauss(k) for k in (6, 12, 20)]
GL_X = np.zeros((3, 10))
GL_W = np.zeros((3, 10))
for _k, (_x, _w) in enumerate(_GL):
    _half = _x < 0
    GL_X[_k, : _half.sum()] = _x[_half]
    GL_W[_k, : _half.sum()] = _w[_half]
GL_N = np.array([3, 6, 10])
_TWO_PI = 2.0 * math.pi
FAST_CELLS = 4.0
"""``method = "fast"``: the least sigma, in cells, of a sample integrated by the midpoint rule."""
_SQRT_TWO_PI = math.sqrt(_TWO_PI)


@njit(cache=True, inline="always")
def _phi(x):
    """Standard normal CDF."""
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


@njit(cache=True)
def bvnu(dh, dk, r, gl_x, gl_w, gl_n):
    """P(X > dh, Y > dk) for a standard bivariate normal with correlation r (Genz's BVNU).

    Accurate to about 1e-15 (A. Genz, "Numerical computation of rectangular bivariate and
    trivariate normal and t probabilities", Stat. Comput. 14, 2004).
    """
    if dh == math.inf or dk == math.inf:
        return 0.0
    if dh == -math.inf:
        return 1.0 if dk == -math.inf else _phi(-dk)
    if dk == -math.inf:
        return _phi(-dh)
    ar = abs(r)
    ng = 0 if ar < 0.3 else (1 if ar < 0.75 else 2)
    lg = gl_n[ng]
    h = dh
    k = dk
    hk = h * k
    bvn = 0.0
    if ar < 0.925:
        hs = (h * h + k * k) / 2.0
        asr = math.asin(r)
        for i in range(lg):
            sn = math.sin(asr * (gl_x[ng, i] + 1.0) / 2.0)
            bvn += gl_w[ng, i] * math.exp((sn * hk - hs) / (1.0 - sn * sn))
            sn = math.sin(asr * (-gl_x[ng, i] + 1.0) / 2.0)
            bvn += gl_w[ng, i] * math.exp((sn * hk - hs) / (1.0 - sn * sn))
        return bvn * asr / (2.0 * _TWO_PI) + _phi(-h) * _phi(-k)
    if r < 0.0:
        k = -k
        hk = -hk
    if ar < 1.0:
        as_ = (1.0 - r) * (1.0 + r)
        a = math.sqrt(as_)
        bs = (h - k) ** 2
        c = (4.0 - hk) / 8.0
        d = (12.0 - hk) / 16.0
        bvn = a * math.exp(-(bs / as_ + hk) / 2.0) * (1.0 - c * (bs - as_) * (1.0 - d * bs / 5.0) / 3.0
                                                    + c * d * as_ * as_ / 5.0)
        if hk > -160.0:
            b = math.sqrt(bs)
            bvn -= math.exp(-hk / 2.0) * _SQRT_TWO_PI * _phi(-b / a) * b * (1.0 - c * bs * (1.0 - d * bs / 5.0) / 3.0)
        a = a / 2.0
        for i in range(lg):
            for sgn in (1.0, -1.0):
                xs = (a * (sgn * gl_x[ng, i] + 1.0)) ** 2
                rs = math.sqrt(1.0 - xs)
                asr = -(bs / xs + hk) / 2.0
                if asr > -100.0:
                    bvn += a * gl_w[ng, i] * math.exp(asr) * (
                        math.exp(-hk * xs / (2.0 * (1.0 + rs) ** 2)) / rs - (1.0 + c * xs * (1.0 + d * xs)))
        bvn = -bvn / _TWO_PI
    if r > 0.0:
        bvn += _phi(-max(h, k))
    else:
        bvn = -bvn + max(0.0, _phi(-h) - _phi(-k))
    return bvn


@njit(cache=True)
def _lattice_small_r(hh, qh, nh, kk, qk, nk, r, F, gl_x, gl_w, gl_n):
    """F[b * nh + a] = P(X < hh[a], Y < kk[b]) for |r| < 0.925: BVNU's first branch with the
    per-sample constants (the sines of the Gauss-Legendre nodes, the marginal CDFs) hoisted out
    of the corner loop. P(X < h, Y < k) = BVNU(-h, -k, r), and h k, h^2 + k^2 do not change sign."""
    ng = 0 if abs(r) < 0.3 else (1 if abs(r) < 0.75 else 2)
    lg = gl_n[ng]
    asr = math.asin(r)
    sn = np.empty(2 * lg)
    inv = np.empty(2 * lg)
    wt = np.empty(2 * lg)
    for i in range(lg):
        for j, t in ((2 * i, gl_x[ng, i] + 1.0), (2 * i + 1, -gl_x[ng, i] + 1.0)):
            v = math.sin(asr * t / 2.0)
            sn[j] = v
            inv[j] = 1.0 / (1.0 - v * v)
            wt[j] = gl_w[ng, i]
    scale = asr / (2.0 * _TWO_PI)
    for b in range(nk):
        k = kk[b]
        for a in range(nh):
            h = hh[a]
            hk = h * k
            hs = (h * h + k * k) / 2.0
            acc = 0.0
            for j in range(2 * lg):
                acc += wt[j] * math.exp((sn[j] * hk - hs) * inv[j])
            F[b * nh + a] = acc * scale + qh[a] * qk[b]


@njit(cache=True, inline="always")
def _interval(a, b):
    """Phi(b) - Phi(a) for a <= b, computed on the tail side for relative accuracy."""
    s = math.sqrt(0.5)
    if a > 0.0:
        return 0.5 * (math.erfc(a * s) - math.erfc(b * s))
    if b < 0.0:
        return 0.5 * (math.erfc(-b * s) - math.erfc(-a * s))
    return 1.0 - 0.5 * (math.erfc(-a * s) + math.erfc(b * s))


@njit(cache=True)
def _window(mu, sd, origin, cell, n, window_sigma):
    lo = int(math.floor((mu - window_sigma * sd - origin) / cell))
    hi = int(math.floor((mu + window_sigma * sd - origin) / cell))
    return max(lo, 0), min(hi, n - 1)


@njit(cache=True)
def _reach(mode, window_sigma, rho, dx, dy, det, lam_min, centre_in_grid):
    """How many sigma of a sample's window can change ``score`` or ``count`` (at most
    ``window_sigma``); -1 when none can. Modes 0 and 3 add every cell of the window. Modes 1 and
    2 add only cells with p > rho, and a cell all of whose points lie at Mahalanobis distance
    >= m from the mean has, over a cell of area A (both bounds exact, no Taylor step):

    * mode 1: p <= A phi_max exp(-m^2 / 2), phi_max = 1 / (2 pi sqrt(det Sigma)), so p <= rho
      beyond m^2 = 2 ln(A phi_max / rho), and no cell at all qualifies when A phi_max <= rho;
    * mode 2 (p relative to the sample's largest cell integral, at least that of the cell holding
      the mean, whose points lie within h^2 = (dx^2 + dy^2) / lambda_min of it): p <= exp(-(m^2 -
      h^2) / 2), so p <= rho beyond m^2 = h^2 + 2 ln(1 / rho). Valid only when the mean's cell is
      on the grid (else the largest integral on the grid may be smaller), so then the whole window.

    The window holding a cell within distance m is the mean +- m sigma_x by +- m sigma_y, the
    bounding box of that ellipse; cells outside it contribute exactly nothing, so this pruning
    leaves every sum unchanged."""
    if mode == 0 or mode == 3 or rho <= 0.0 or det <= 0.0 or lam_min <= 0.0:
        return window_sigma
    if mode == 1:
        amax = dx * dy / (_TWO_PI * math.sqrt(det))
        if amax <= rho:
            return -1.0
        return min(window_sigma, math.sqrt(2.0 * math.log(amax / rho)))
    if not centre_in_grid:
        return window_sigma
    m2 = (dx * dx + dy * dy) / lam_min + 2.0 * math.log(1.0 / rho)
    return min(window_sigma, math.sqrt(max(m2, 0.0)))


@njit(cache=True)
def _midpoint_lattice(mx, my, sxx, sxy, syy, det, x0, y0, dx, dy, ix0, iy0, wx, wy, qmax, P):
    """P[b * wx + a] ~ the integral of N(mu, Sigma) over cell (iy0 + b, ix0 + a) by the midpoint
    rule with its curvature term: A phi(c) (1 + (dx^2 d2phi/dx2 + dy^2 d2phi/dy2) / (24 phi)) at
    the centre c. The odd Taylor terms cancel over the cell, so the remainder is the fourth-order
    one, A phi (dx / sigma)^4 |x^4 - 6 x^2 + 3| / 1920 per axis (x the standardised offset): a
    relative error below 2e-5 within 2.6 sigma of the mean when sigma >= 4 cells, the regime it is
    used in (``fast_cells``). One exp per cell, against 6-20 per corner for Genz's BVNU. Cells
    whose centre lies at squared Mahalanobis distance >= ``qmax`` get 0 without an exp."""
    pa = syy / det
    pb = -sxy / det
    pc = sxx / det
    norm = dx * dy / (_TWO_PI * math.sqrt(det))
    cx = dx * dx / 24.0
    cy = dy * dy / 24.0
    for b in range(wy):
        v = y0 + (iy0 + b + 0.5) * dy - my
        for a in range(wx):
            u = x0 + (ix0 + a + 0.5) * dx - mx
            gx = pa * u + pb * v
            gy = pb * u + pc * v
            q = u * gx + v * gy
            P[b * wx + a] = 0.0 if q >= qmax else norm * math.exp(-0.5 * q) * (
                1.0 + cx * (gx * gx - pa) + cy * (gy * gy - pc))


@njit(cache=True)
def _cell_exact(mx, my, sx, sy, r, x0, y0, dx, dy, ix, iy, gl_x, gl_w, gl_n):
    """The exact integral of the sample over cell (iy, ix): F at its four corners, F(h, k) =
    BVNU(-h, -k, r)."""
    h0 = (x0 + ix * dx - mx) / sx
    h1 = h0 + dx / sx
    k0 = (y0 + iy * dy - my) / sy
    k1 = k0 + dy / sy
    p = (bvnu(-h1, -k1, r, gl_x, gl_w, gl_n) - bvnu(-h0, -k1, r, gl_x, gl_w, gl_n)
         - bvnu(-h1, -k0, r, gl_x, gl_w, gl_n) + bvnu(-h0, -k0, r, gl_x, gl_w, gl_n))
    return max(p, 0.0)


_BAND = 1e-3
"""``method = "fast"``: an approximate integral within this fraction of rho (or, in mode 2, of the
sample's largest) is computed exactly, so that p > rho and the peak decide as the exact path does."""


@njit(cache=True)
def _accumulate(means, covs, x0, y0, dx, dy, nx, ny, window_sigma, rho, mode, score, count,
                gl_x, gl_w, gl_n, fast_cells, start=0, stride=1):
    """Add every sample's cell integrals to ``score`` (and ``count``); returns the number of integrals.

    mode 0: score += -log1p(-p) for every cell; mode 1 (and 2, on relative integrals): only where
    p > rho; mode 3: score += p for every cell. In every mode count += 1 where p > rho (|P_i| of
    eq. 6.3). Each sample's window is cut to the cells that can contribute (:func:`_reach`).
    A correlated sample whose smallest standard deviation spans at least ``fast_cells`` cells
    (0: never) and whose |r| < 0.9 is integrated by :func:`_midpoint_lattice`; the rest exactly.
    """
    total = 0
    px = np.empty(nx + 1)  # per-column x-interval probabilities (diagonal case)
    py = np.empty(ny + 1)
    F = np.empty((ny + 1) * (nx + 1))
    hh = np.empty(nx + 1)  # standardised corner coordinates and their normal CDFs
    qh = np.empty(nx + 1)
    kk = np.empty(ny + 1)
    qk = np.empty(ny + 1)
    for s in range(start, means.shape[0], stride):  # the samples start, start + stride, ...
        mx = means[s, 0]
        my = means[s, 1]
        sxx = covs[s, 0, 0]
        syy = covs[s, 1, 1]
        sxy = covs[s, 0, 1]
        sx = math.sqrt(sxx)
        sy = math.sqrt(syy)
        r = sxy / (sx * sy)
        det = sxx * syy - sxy * sxy
        lam_min = 0.5 * (sxx + syy) - math.sqrt(0.25 * (sxx - syy) ** 2 + sxy * sxy)
        inside = x0 <= mx < x0 + nx * dx and y0 <= my < y0 + ny * dy
        reach = _reach(mode, window_sigma, rho, dx, dy, det, lam_min, inside)
        if reach < 0.0:
            continue
        ix0, ix1 = _window(mx, sx, x0, dx, nx, reach)
        iy0, iy1 = _window(my, sy, y0, dy, ny, reach)
        if ix0 > ix1 or iy0 > iy1:
            continue
        wx = ix1 - ix0 + 1
        wy = iy1 - iy0 + 1
        total += wx * wy
        if abs(r) >= 1e-12 and abs(r) < 0.9 and fast_cells > 0.0 and lam_min >= (fast_cells * max(dx, dy)) ** 2:
            qmax = math.inf
            if reach < window_sigma:  # cells wholly beyond the reach add nothing (see _reach)
                qmax = (reach + 0.5 * math.sqrt((dx * dx + dy * dy) / lam_min)) ** 2
            _midpoint_lattice(mx, my, sxx, sxy, syy, det, x0, y0, dx, dy, ix0, iy0, wx, wy, qmax, F)
            scale = 1.0
            if mode == 2:  # the largest integral, exact: over the cells within the band of the approximate one
                top = F[:wx * wy].max()
                peak = 0.0
                for j in range(wx * wy):
                    if F[j] >= (1.0 - _BAND) * top:
                        peak = max(peak, _cell_exact(mx, my, sx, sy, r, x0, y0, dx, dy, ix0 + j % wx, iy0 + j // wx,
                                                     gl_x, gl_w, gl_n))
                scale = 1.0 / max(peak, 1e-300)
            for b in range(wy):
                for a in range(wx):
                    p = F[b * wx + a] * scale
                    if p == 0.0:  # beyond qmax: adds nothing in any mode
                        continue
                    if abs(p - rho) <= _BAND * rho:
                        p = _cell_exact(mx, my, sx, sy, r, x0, y0, dx, dy, ix0 + a, iy0 + b, gl_x, gl_w, gl_n) * scale
                    _add(score, count, iy0 + b, ix0 + a, p, rho, mode)
        elif abs(r) < 1e-12:
            # diagonal: p = (Phi(bx) - Phi(ax)) (Phi(by) - Phi(ay))
            for a in range(wx):
                px[a] = _interval((x0 + (ix0 + a) * dx - mx) / sx, (x0 + (ix0 + a + 1) * dx - mx) / sx)
            for b in range(wy):
                py[b] = _interval((y0 + (iy0 + b) * dy - my) / sy, (y0 + (iy0 + b + 1) * dy - my) / sy)
            scale = 1.0
            if mode == 2:  # integrals relative to the sample's largest one
                scale = 1.0 / max(px[:wx].max() * py[:wy].max(), 1e-300)
            for b in range(wy):
                for a in range(wx):
                    p = py[b] * px[a] * scale
                    _add(score, count, iy0 + b, ix0 + a, p, rho, mode)
        else:
            # correlated: lower CDF F(h, k) = BVNU(-h, -k, r) on the (wy + 1) x (wx + 1) corner lattice
            for a in range(wx + 1):
                hh[a] = (x0 + (ix0 + a) * dx - mx) / sx
                qh[a] = _phi(hh[a])
            for b in range(wy + 1):
                kk[b] = (y0 + (iy0 + b) * dy - my) / sy
                qk[b] = _phi(kk[b])
            if abs(r) < 0.925:
                _lattice_small_r(hh, qh, wx + 1, kk, qk, wy + 1, r, F, gl_x, gl_w, gl_n)
            else:
                for b in range(wy + 1):
                    for a in range(wx + 1):
                        F[b * (wx + 1) + a] = bvnu(-hh[a], -kk[b], r, gl_x, gl_w, gl_n)
            scale = 1.0
            if mode == 2:
                peak = 0.0
                for b in range(wy):
                    for a in range(wx):
                        j = b * (wx + 1) + a
                        peak = max(peak, F[j + wx + 2] - F[j + wx + 1] - F[j + 1] + F[j])
                scale = 1.0 / max(peak, 1e-300)
            for b in range(wy):
                for a in range(wx):
                    j = b * (wx + 1) + a
                    p = (F[j + wx + 2] - F[j + wx + 1] - F[j + 1] + F[j]) * scale
                    if p < 0.0:
                        p = 0.0
                    _add(score, count, iy0 + b, ix0 + a, p, rho, mode)
    return total


@njit(cache=True, parallel=True)
def accumulate_blocks(means, covs, x0, y0, dx, dy, nx, ny, window_sigma, rho, mode, scores, counts,
                      gl_x, gl_w, gl_n, fast_cells, offset):
    """:func:`_accumulate` in parallel on ``len(scores)`` blocks of samples, block t (the log's
    samples t, t + nb, t + 2 nb, ...) into ``scores[t]`` and ``counts[t]``; ``means[0]`` is the
    log's ``offset``-th sample. The blocks are the log's, not this chunk's, so the sums, added in
    block order afterwards, are the same read at once or chunk by chunk, on any number of threads,
    and every chunk keeps every block busy."""
    nb = scores.shape[0]
    totals = np.zeros(nb, np.int64)
    for t in prange(nb):
        totals[t] = _accumulate(means, covs, x0, y0, dx, dy, nx, ny, window_sigma, rho, mode, scores[t], counts[t],
                                gl_x, gl_w, gl_n, fast_cells, (t - offset) % nb, nb)
    return totals.sum()


@njit(cache=True, inline="always")
def _add(score, count, iy, ix, p, rho, mode):
    if mode == 2:
        if p > 1.0 - 1e-3:  # relative integrals: the peak is 1, capped so that its log stays finite
            p = 1.0 - 1e-3
    elif p >= 1.0:
        p = 1.0 - 1e-16
    if mode == 3:
        score[iy, ix] += p
        if p > rho:
            count[iy, ix] += 1
    elif p > rho:
        count[iy, ix] += 1
        score[iy, ix] += -math.log1p(-p)
    elif mode == 0:
        score[iy, ix] += -math.log1p(-p)


@njit(cache=True)
def cell_integrals(means, covs, x0, y0, dx, dy, nx, ny, window_sigma, gl_x, gl_w, gl_n):
    """Dense (n_samples, ny, nx) array of p_ijk (eq. 4.2), zero outside each window. For tests."""
    out = np.zeros((means.shape[0], ny, nx))
    cnt = np.zeros((ny, nx), np.int64)
    for s in range(means.shape[0]):
        sc = np.zeros((ny, nx))
        _accumulate(means[s:s + 1], covs[s:s + 1], x0, y0, dx, dy, nx, ny, window_sigma, -1.0, 0, sc, cnt,
                    gl_x, gl_w, gl_n, 0.0)
        out[s] = -np.expm1(-sc)
    return out
