"""A plain vectorised NumPy swarm step with a k-d tree: the reference the numba simulator is timed against.

Same model as :mod:`swarmmap.sim` (turns, actuation noise, path check on the collision map,
robot avoidance, bounded retries, odometry EKF with compass), written the obvious way.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def reference_step(pos, heading, mean, cov, cmap, *, step_m, r, p_turn, noise_std, max_retries, rng,
                   sd=0.002, sp=0.01, sc=0.05, q_xy=1e-5, q_phi=1e-6):
    n = len(pos)
    g = cmap.grid
    th = np.where(rng.random(n) < p_turn, rng.uniform(-np.pi, np.pi, n), heading)
    w = noise_std * rng.standard_normal((n, 2))
    tree = cKDTree(pos)
    new = pos.copy()
    todo = np.arange(n)
    n_samples = int(np.ceil(step_m / (0.5 * min(g.cell_m)))) + 1
    fr = np.linspace(0, 1, n_samples + 1)[1:]
    for attempt in range(max_retries + 1):
        u = np.column_stack([np.cos(th[todo]), np.sin(th[todo])])
        prop = pos[todo] + step_m * u + w[todo]
        path = pos[todo, None, :] + fr[None, :, None] * (prop - pos[todo])[:, None, :]
        ok = cmap.is_free(path).all(axis=1)
        dist, j = tree.query(prop, k=2, distance_upper_bound=r)
        for col in (0, 1):
            jj = j[:, col]
            hit = np.isfinite(dist[:, col]) & (jj != todo)
            jj = np.where(hit, jj, 0)
            closer = dist[:, col] < np.linalg.norm(pos[jj] - pos[todo], axis=1)
            ok &= ~(hit & closer)
        new[todo[ok]] = prop[ok]
        todo = todo[~ok]
        if not len(todo) or attempt == max_retries:
            break
        th[todo] = rng.uniform(-np.pi, np.pi, len(todo))
    moved = np.ones(n, bool)
    moved[todo] = False
    dphi = (th - heading + np.pi) % (2 * np.pi) - np.pi
    z = rng.standard_normal((n, 3))
    d = np.where(moved, step_m, 0.0) + sd * z[:, 0]
    phi = mean[:, 2] + dphi + sp * z[:, 1]
    c, s = np.cos(phi), np.sin(phi)
    mean = np.column_stack([mean[:, 0] + d * c, mean[:, 1] + d * s, phi])
    F = np.zeros((n, 3, 3))
    F[:, 0, 0] = F[:, 1, 1] = F[:, 2, 2] = 1.0
    F[:, 0, 2] = -d * s
    F[:, 1, 2] = d * c
    G = np.zeros((n, 3, 2))
    G[:, 0, 0], G[:, 1, 0], G[:, 0, 1], G[:, 1, 1], G[:, 2, 1] = c, s, -d * s, d * c, 1.0
    P = F @ cov @ np.swapaxes(F, 1, 2) + G @ np.diag([sd ** 2, sp ** 2]) @ np.swapaxes(G, 1, 2)
    P[:, 0, 0] += q_xy * moved
    P[:, 1, 1] += q_xy * moved
    P[:, 2, 2] += q_phi
    S = P[:, 2, 2] + sc ** 2
    K = P[:, :, 2] / S[:, None]
    innov = (th + sc * z[:, 2] - phi + np.pi) % (2 * np.pi) - np.pi
    mean = mean + K * innov[:, None]
    cov = P - K[:, :, None] * K[:, None, :] * S[:, None, None]
    return new, th, mean, cov
