"""Reconstruction of the initial field x0 from the accessible nodes' data (thesis section 8.5).

J(x0) = 1/2 sum_k w_k ||Psi(t_k) x0 - y_hat_k||^2 + lambda/2 ||x0||^2 (eq. 8.8, lambda = ``regularization``, the time integral
by the trapezoid rule on the samples). Its gradient (eqs. 8.9-8.11) is sum_k w_k Psi_k^T (Psi_k x0 -
y_hat_k) + lambda x0, evaluated by the adjoint of :class:`~swarmmap.field.dynamics.Dynamics`.
Solvers: gradient descent with the step 1 / (sum w + lambda) (the thesis's method; ||Psi_k|| <= 1
bounds the Lipschitz constant) and, by default, matrix-free conjugate gradients on the normal
equations (W + lambda I) x0 = sum_k w_k Psi_k^T y_hat_k (scipy.sparse.linalg.cg).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.sparse.linalg import LinearOperator, cg

from ..errors import ParameterError
from .dynamics import Dynamics


@dataclass(frozen=True, eq=False)
class Reconstruction:
    """x0 estimate, iterations, relative residual ||A x - b|| / ||b|| per iteration, objective values."""

    x0: np.ndarray
    iterations: int
    residuals: np.ndarray
    objective_initial: float
    objective_final: float


def objective(dyn: Dynamics, x0: np.ndarray, y_hat: np.ndarray, regularization: float) -> float:
    """J(x0) of eq. 8.8."""
    r = dyn.forward(x0) - y_hat
    return 0.5 * float(np.sum(dyn.s.weights[:, None] * r * r)) + 0.5 * regularization * float(x0 @ x0)


def gradient(dyn: Dynamics, x0: np.ndarray, y_hat: np.ndarray, regularization: float) -> np.ndarray:
    """dJ/dx0 by the adjoint (eqs. 8.9-8.11)."""
    return dyn.adjoint(dyn.forward(x0) - y_hat) + regularization * x0


def reconstruct(dyn: Dynamics, y_hat: np.ndarray, *, regularization: float = 1e-6,
                solver: Literal["cg", "gradient-descent"] = "cg", tol: float = 1e-8, max_iter: int = 5000,
                x_init: np.ndarray | None = None) -> Reconstruction:
    """Minimise J (eq. 8.8) from ``x_init`` (zeros by default) until the relative residual <= ``tol``.

    Examples
    --------
    A 4 x 4 grid network observed at its four left nodes for 20 s at 10 Hz, without noise:

    >>> import numpy as np
    >>> from swarmmap.field import Dynamics, Sampling, accessible_nodes, grid_network, reconstruct
    >>> net = grid_network(4)
    >>> dyn = Dynamics(net, accessible_nodes(net, "side", 4, side="left"), Sampling.uniform(20.0, 10.0))
    >>> x0 = np.linspace(0.0, 1.0, net.n)
    >>> rec = reconstruct(dyn, dyn.forward(x0), regularization=1e-12, tol=1e-12)
    >>> bool(np.abs(rec.x0 - x0).max() < 1e-3)
    True
    """
    n = dyn.net.n
    x = np.zeros(n) if x_init is None else np.asarray(x_init, float).copy()
    b = dyn.adjoint(y_hat)
    nb = float(np.linalg.norm(b)) or 1.0

    def apply(v):
        return dyn.adjoint(dyn.forward(v)) + regularization * v

    j0 = objective(dyn, x, y_hat, regularization)
    res = [float(np.linalg.norm(apply(x) - b)) / nb]
    if solver == "cg":
        def cb(xk):
            res.append(float(np.linalg.norm(apply(xk) - b)) / nb)

        op = LinearOperator((n, n), matvec=apply, dtype=float)
        x, _ = cg(op, b, x0=x, rtol=tol, atol=0.0, maxiter=max_iter, callback=cb)
    elif solver == "gradient-descent":
        step = 1.0 / (float(dyn.s.weights.sum()) + regularization)
        for _ in range(max_iter):
            g = apply(x) - b
            res.append(float(np.linalg.norm(g)) / nb)
            if res[-1] <= tol:
                break
            x = x - step * g
    else:
        raise ParameterError("solver", solver, "'cg' or 'gradient-descent'")
    return Reconstruction(x0=x, iterations=len(res) - 1, residuals=np.array(res),
                          objective_initial=j0, objective_final=objective(dyn, x, y_hat, regularization))


def baseline_interpolation(positions: np.ndarray, accessible: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """The no-dynamics baseline: linear interpolation of the accessible nodes' own t = 0 readings
    (scipy griddata), nearest-neighbour outside their convex hull.

    Any accessible set works: one node (or several at one place) gives its reading everywhere;
    nodes on one line, which have no 2-D convex hull to triangulate, are interpolated linearly
    along that line (``numpy.interp`` on the projection onto it, the end readings held beyond).
    """
    from scipy.interpolate import griddata

    pts, y0 = positions[accessible], np.asarray(y0, dtype=float)
    centred = pts - pts.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    scale = max(float(np.ptp(positions, axis=0).max()), 1e-300)
    if sv.size == 0 or sv[0] <= 1e-12 * scale:  # every accessible node at one place
        return np.full(len(positions), float(np.mean(y0)))
    if sv.size < 2 or sv[1] <= 1e-9 * sv[0]:  # collinear: the line through them is the hull
        along = centred @ vt[0]
        order = np.argsort(along, kind="stable")
        return np.interp((positions - pts.mean(axis=0)) @ vt[0], along[order], y0[order])
    est = griddata(pts, y0, positions, method="linear")
    near = griddata(pts, y0, positions, method="nearest")
    return np.where(np.isfinite(est), est, near)
