"""Mutual information between a robot's map and its lidar beams (thesis section 7.3, eqs. 7.5-7.9).

A beam through cells with occupancy probabilities P_1..P_n (unobserved cells at 0.5) measures,
by the forward model 7.3, a Gaussian of width sigma centred on the distance to the first occupied
cell, or on s_max when none is: P(z) is the mixture of eq. 7.8 with weights
w_p = P_p prod_{q<p} (1 - P_q) and w_0 = prod_q (1 - P_q). Eq. 7.7 gives the information as the
mixture's entropy minus the noise's, I = h(P(z)) - h(N(0, sigma^2)). A Gaussian mixture's entropy
has no closed form; :func:`beam_information` uses the pairwise-distance estimator of Kolchinsky and
Tracey (Entropy 19, 2017), closed form and exact in the limits:

    I = -sum_i w_i log2 sum_j w_j exp(-D_ij),

with D the Bhattacharyya distance (mu_i - mu_j)^2 / (8 sigma^2) (a lower bound of I) or the
Kullback-Leibler divergence (mu_i - mu_j)^2 / (2 sigma^2) (an upper bound). Where the cells are
several sigma apart (0.05 m cells, 0.01 m noise) both tend to the entropy of the weights,
-sum w log2 w, which is what a beam can tell about where the first obstacle is. A fully known map
(every P 0 or 1) gives 0.

:func:`heading_scores` is eq. 7.5 with approximation 7.9: for each candidate heading the summed
information of a subset of beams at poses spaced along the straight segment the robot would drive
(stopped at the first likely-occupied cell of its own map), divided by the cost
C(v) = 1 + ||v - v_current|| / (2 s) (as printed, C = ||v - v_current|| is 0 for the current
heading); a heading blocked within half the poses' spacing scores 0. The subset: ``beams`` of the lidar's beams evenly over its span at each pose, of which
those above ``min_bits`` are summed (the thesis keeps "beams with an information gain above a
threshold" and gives no value).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .occupancy import beam_cells

LN2 = math.log(2.0)


@njit(cache=True)
def _mixture_information(w, mu, sigma, kl):
    """-sum_i w_i log2 sum_j w_j exp(-D_ij) over components sorted by ``mu``; pairs further apart
    than 12 sigma (exp(-18) of the KL distance) are skipped."""
    n = w.shape[0]
    scale = 1.0 / (2.0 * sigma * sigma) if kl else 1.0 / (8.0 * sigma * sigma)
    reach = 12.0 * sigma
    total = 0.0
    for i in range(n):
        if w[i] <= 0.0:
            continue
        s = 0.0
        j = i
        while j >= 0 and mu[i] - mu[j] <= reach:
            s += w[j] * math.exp(-scale * (mu[i] - mu[j]) ** 2)
            j -= 1
        j = i + 1
        while j < n and mu[j] - mu[i] <= reach:
            s += w[j] * math.exp(-scale * (mu[j] - mu[i]) ** 2)
            j += 1
        total -= w[i] * math.log(s)
    return total / LN2


@njit(cache=True)
def _weights(p, dist, s_max, w, mu):
    """Eq. 7.8's weights and means for cells of occupancy ``p`` at distances ``dist`` (ascending):
    component k < n a hit at cell k, component n no hit (at s_max). Returns n + 1."""
    n = p.shape[0]
    free = 1.0
    for k in range(n):
        w[k] = free * p[k]
        mu[k] = min(max(dist[k], 0.0), s_max)
        free *= 1.0 - p[k]
    w[n] = free
    mu[n] = s_max
    return n + 1


def beam_information(p: np.ndarray, dist_m: np.ndarray, *, range_max: float, sigma: float,
                     bound: str = "lower") -> float:
    """The information (bits) a beam through cells of occupancy ``p`` at distances ``dist_m``
    (ascending, m) carries about them (eqs. 7.6-7.8; the module docstring): ``bound = "lower"``
    (Bhattacharyya, the default) or ``"upper"`` (Kullback-Leibler)."""
    p = np.asarray(p, float)
    w, mu = np.empty(p.size + 1), np.empty(p.size + 1)
    _weights(p, np.asarray(dist_m, float), float(range_max), w, mu)
    return float(_mixture_information(w, mu, float(sigma), bound == "upper"))


@njit(cache=True)
def _beam(pmap, gx0, gy0, dx, x, y, ux, uy, s_max, sigma, iy_b, ix_b, s_b, pc, dc, w, mu):
    """The information of one beam from (x, y) along (ux, uy) through the dense map ``pmap`` (P,
    unobserved 0.5) of origin (gx0, gy0) and square cells dx; cells off the map count as occupied."""
    k = beam_cells(gx0, gy0, dx, dx, x, y, ux, uy, s_max, iy_b, ix_b, s_b)
    ny, nx = pmap.shape
    m = 0
    for c in range(k):
        if s_b[c] >= s_max:
            break
        iy, ix = iy_b[c], ix_b[c]
        pc[m] = pmap[iy, ix] if 0 <= iy < ny and 0 <= ix < nx else 1.0
        dc[m] = s_b[c]
        m += 1
        if pc[m - 1] >= 1.0:
            break  # nothing behind a certain obstacle is seen
    n = _weights(pc[:m], dc[:m], s_max, w, mu)
    return _mixture_information(w[:n], mu[:n], sigma, False)


@njit(cache=True, parallel=True)
def _scores(pmap, gx0, gy0, dx, x, y, theta, headings, length, s_max, sigma, beam_angles, poses, spacing,
            min_bits, speed, blocked_p):
    """The headings' scores (see :func:`heading_scores`), the headings in parallel (each its own
    scratch arrays: a heading's score does not depend on the others')."""
    n_h = headings.shape[0]
    cap = int(2.0 * s_max / dx) + 8
    out = np.zeros(n_h)
    ny, nx = pmap.shape
    for h in prange(n_h):
        iy_b, ix_b, s_b = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap)
        pc, dc, w, mu = np.empty(cap), np.empty(cap), np.empty(cap + 1), np.empty(cap + 1)
        ux, uy = math.cos(headings[h]), math.sin(headings[h])
        # the straight segment, stopped at the first likely-occupied cell of the map
        reach = length
        t = 0.0
        while t < length:
            ix = int(math.floor((x + t * ux - gx0) / dx))
            iy = int(math.floor((y + t * uy - gy0) / dx))
            if not (0 <= iy < ny and 0 <= ix < nx) or pmap[iy, ix] >= blocked_p:
                reach = max(t - dx, 0.0)
                break
            t += 0.5 * dx
        total = 0.0
        if reach < 0.5 * spacing:
            continue  # blocked at once: nothing can be learnt driving this way
        for q in range(poses):
            d = min((q + 1) * spacing, reach)
            px, py = x + d * ux, y + d * uy
            for a in range(beam_angles.shape[0]):
                b = _beam(pmap, gx0, gy0, dx, px, py, math.cos(headings[h] + beam_angles[a]),
                          math.sin(headings[h] + beam_angles[a]), s_max, sigma, iy_b, ix_b, s_b, pc, dc, w, mu)
                if b >= min_bits:
                    total += b
            if d >= reach:
                break
        dv = 2.0 * speed * abs(math.sin(0.5 * (headings[h] - theta)))  # ||v - v_current||
        out[h] = total / (1.0 + dv / (2.0 * speed))
    return out


def heading_scores(p_map: np.ndarray, grid, pose, headings: np.ndarray, *, length_m: float, range_max: float,
                   sigma: float, beam_angles: np.ndarray, poses: int = 3, spacing_m: float = 0.5,
                   min_bits: float = 0.05, speed_mps: float = 0.4, blocked_p: float = 0.8) -> np.ndarray:
    """Eq. 7.5 with 7.9 (the module docstring) for each of ``headings`` (rad) from ``pose`` (x, y,
    theta): ``p_map`` (ny, nx) the robot's P on ``grid`` with unobserved cells at 0.5; the segment
    of ``length_m`` is stopped at the first cell with P >= ``blocked_p``; ``poses`` poses
    ``spacing_m`` apart along it (the first one ``spacing_m`` ahead: the robot's own pose scores the
    same for every heading), at each the beams ``beam_angles`` (rad,
    relative to the heading) of information at least ``min_bits``."""
    x, y, th = (float(v) for v in pose)
    return _scores(np.ascontiguousarray(p_map, dtype=float), float(grid.origin_m[0]), float(grid.origin_m[1]),
                   float(grid.cell_m[0]), x, y, th, np.asarray(headings, float), float(length_m), float(range_max),
                   float(sigma), np.asarray(beam_angles, float), int(poses), float(spacing_m), float(min_bits),
                   float(speed_mps), float(blocked_p))
