"""Feature mapping by inversion (thesis section 3.6): min_K sum_i W_i J_i + lambda/2 ||K||^2, K in [K_min, K_max].

L-BFGS-B (scipy.optimize, the default) or projected gradient descent with Armijo backtracking (the
thesis's method), both with the exact discrete gradient of :class:`~swarmmap.pde.model.ADRModel`.
The initial guess is K = 1 on the union of balls of radius delta = 3 sigma0 around the swarm-centre
trajectories (section 3.6), K = 0 elsewhere. The inversion can start from several guesses (the tube,
the empty map K = 0, given arrays) and keep the answer of lowest objective: the tube's K = 1 survives
where the robots' data cannot see it (on the corner square it ends in a local minimum well above the
one reached from the empty map; docs/notes/chapter3.md).
With ``discrepancy`` the optimiser stops once J falls to a multiple of the data's noise level
(:func:`noise_objective`; a discrepancy principle) instead of fitting the noise too.
:func:`~swarmmap.pde.indicator.indicator_map` turns the relaxed estimate into the indicator map.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import optimize
from threadpoolctl import threadpool_limits

from ..errors import ParameterError
from ..grid import GridGeometry
from .model import ADRModel


@dataclass(frozen=True, eq=False)
class Inversion:
    """Estimated K (n, n), objective history (one value per iteration, the initial first), the PDE
    solves spent when each history value was reached, total PDE solves (all starts), deployments used, the
    start the estimate came from, the final objective reached from each start run, and the noise level
    the run stopped at (:func:`noise_objective`; None without ``discrepancy``), and the iterate behind
    every history value of every start run, in the order run (m, n, n), the candidates of
    :func:`indicator_map`."""

    K: np.ndarray
    history: np.ndarray
    solves_history: np.ndarray
    iterations: int
    pde_solves: int
    used: tuple[int, ...]
    start: str
    objective_by_start: dict[str, float]
    noise_objective: float | None = None
    iterates: np.ndarray | None = None


def tube_initial_guess(grid: GridGeometry, model: ADRModel, used, *, delta_m: float, exclude_starts: bool = True,
                       until_s=None) -> np.ndarray:
    """K = 1 within ``delta_m`` of any swarm-centre trajectory x0 + v t, t in [0, T] (clipped to the
    domain), or t in [0, ``until_s[i]``] for deployment i when ``until_s`` is given.

    With ``exclude_starts`` (the default) the balls of radius ``delta_m`` around the start points are
    left at 0: the thesis assumes every swarm starts away from the feature, and K = 1 there would
    absorb the whole swarm at t = 0 and flatten the gradient (docs/notes/chapter3.md, "The initial guesses").
    """
    c = grid.centres().reshape(-1, 2)
    K = np.zeros(len(c))
    starts = np.zeros(len(c), bool)
    for i in used:
        d = model.deps[i]
        a = np.asarray(d.start_m, float)
        t_end = model.T if until_s is None else until_s[i]
        b = np.clip(a + np.asarray(d.velocity_mps) * t_end, 0.0, model.size_m)
        ab = b - a
        t = np.clip(((c - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        dist = np.linalg.norm(c - (a + t[:, None] * ab), axis=1)
        K[dist <= delta_m] = 1.0
        starts |= np.linalg.norm(c - a, axis=1) <= delta_m
    if exclude_starts:
        K[starts] = 0.0
    return K.reshape(grid.shape)


def tube_end_time(model: ADRModel, i: int, *, loss_quantile: float = 0.99) -> float:
    """The time, s, by which deployment i had lost ``loss_quantile`` of all the robots it lost.

    The thesis's tube follows the swarm centre for the whole of [0, T] (``loss_quantile`` = 1). Once a
    swarm has passed the feature it loses no more robots, so the rest of its path is known to be free;
    K = 1 there starts the optimiser next to a local minimum where the far ends of the tubes stay at
    K = 1 and absorb the late robots a shrunken feature misses (docs/notes/chapter3.md, "The initial guesses").
    """
    if loss_quantile >= 1.0:
        return model.T
    lost = 1.0 - model.g[i]
    return float(model.times[min(np.searchsorted(lost, loss_quantile * lost[-1]), len(lost) - 1)])


def noise_objective(model: ADRModel, used) -> float:
    """The objective the exact model would leave on noisy data, delta^2 = sum_i 1/2 int_0^T
    g_i (1 - g_i) / N_i dt over the deployments ``used`` (time integral as in J).

    Each of deployment i's N_i robots is still active at time t independently with probability
    p_i(t), so g_i(t) is a binomial fraction with variance p_i (1 - p_i) / N_i, and the expected
    squared L2(0, T) misfit of the true p_i is the time integral of that variance; g_i stands in for
    p_i. The tests check it against simulated data sets; docs/notes/chapter3.md compares it with the
    misfit of the true feature on the built-in scenarios.
    """
    total = 0.0
    for i in used:
        n = model.deps[i].robots
        if n is None:
            raise ParameterError(f"model.deps[{i}].robots", None, "the number of robots behind g (the noise level needs it)")
        total += 0.5 * model.dt * float(np.sum(model.g[i] * (1.0 - model.g[i]))) / n
    return total


def _evaluate(model: ADRModel, K, used, regularization):
    """J and its gradient, summed over the deployments in order (solved together on numba's
    threads: a process pool over them was twice as slow, docs/notes/chapter3-speed.md)."""
    parts = model.parts(K, used)
    J = sum(p[0] for p in parts) + 0.5 * regularization * model.h ** 2 * float(K.ravel() @ K.ravel())
    g = sum(p[1] for p in parts) + regularization * model.h ** 2 * K.ravel()
    return J, g


def _projected_gradient(fun, x, record, *, k_bounds, max_iter: int, ftol: float, stop_below: float):
    """Projected gradient descent with Armijo backtracking, the step doubled after every iteration."""
    J, g = fun(x)
    step = 1.0
    for _ in range(max_iter):
        if J <= stop_below:
            break
        while True:  # Armijo backtracking on the projected step
            trial = np.clip(x - step * g, *k_bounds)
            Jt, gt = fun(trial)
            if Jt <= J - 1e-4 * float(g @ (x - trial)) or step < 1e-12:
                break
            step *= 0.5
        stalled = J - Jt <= ftol * max(abs(J), 1.0)
        x, J, g = trial, Jt, gt
        record(x, J)
        if stalled:
            break
        step *= 2.0
    return x


def invert(model: ADRModel, *, method: Literal["l-bfgs-b", "projected-gradient"] = "l-bfgs-b",
           regularization: float = 1e-6, k_bounds=(0.0, 1.0), max_iter: int = 200, min_transitions: float = 0.02,
           delta_m: float | None = None, starts: Sequence[str | np.ndarray] = ("tube",),
           ftol: float = 1e-10, tube_loss_quantile: float = 0.99, lbfgs_first_step: float = 100.0,
           discrepancy: float | None = None) -> Inversion:
    """Estimate K from the deployments' g_i (those where at least ``min_transitions`` of the robots
    stopped are used) with ``method`` (see the module docstring) in at most ``max_iter`` iterations
    from each of ``starts`` and keep the estimate of lowest objective.

    With ``discrepancy`` = tau, the starts are tried in order, each stopped at its first iterate with
    J <= tau delta^2 (:func:`noise_objective`; a discrepancy principle: a closer fit fits the robots'
    noise), and the first to get there is kept; the later ones are not run. Where the first start
    cannot get there, the model's own error exceeds the noise and there is no level to stop at, so
    the later starts run to convergence. tau = 1 is Morozov's choice; it maps small features
    almost exactly but stops large ones before they sharpen, so the scenarios run to convergence by
    default (the trade-off is measured in docs/notes/chapter3.md, "The noise level and the discrepancy stop").

    A start is ``"tube"`` (:func:`tube_initial_guess`, each tube ending at :func:`tube_end_time` for
    ``tube_loss_quantile``), ``"empty"`` (K = 0) or an (n, n) array. ``lbfgs_first_step`` is how far L-BFGS-B's first step would move
    the cell of steepest gradient before projection onto the bounds (in units of K).

    Examples
    --------
    Three deployments whose data are the model's own answer for a 5 x 5 cell feature:

    >>> import numpy as np
    >>> from swarmmap.pde import ADRModel, Deployment, invert, square_grid
    >>> truth = np.zeros((21, 21))
    >>> truth[8:13, 9:14] = 1.0
    >>> def model(deployments):
    ...     return ADRModel(square_grid(21), deployments, diffusion_m2_per_s=5e-4, rate_per_s=1.0, duration_s=60.0)
    >>> deps = []
    >>> for start, v in (((0.15, 0.5), (0.012, 0.0)), ((0.5, 0.15), (0.0, 0.012)), ((0.85, 0.5), (-0.012, 0.0))):
    ...     m = model([Deployment(start, v, 0.05)])
    ...     deps.append(Deployment(start, v, 0.05, m.times, m.forward(truth, 0)[0]))
    >>> inv = invert(model(deps), max_iter=30, regularization=1e-6)
    >>> bool(inv.history[-1] < 0.05 * inv.history[0]), inv.iterations <= 30, inv.K.shape
    (True, True, (21, 21))
    """
    if method not in ("l-bfgs-b", "projected-gradient"):
        raise ParameterError("method", method, "'l-bfgs-b' or 'projected-gradient'")
    used = tuple(i for i, g in enumerate(model.g) if g is not None and 1.0 - g[-1] >= min_transitions)
    if not used:
        raise ParameterError("min_transitions", min_transitions,
                             f"a fraction that some deployment's stopped robots reach (none of the {len(model.deps)} "
                             f"reaches {min_transitions:.0%}: do the swarms meet the feature?)")
    guesses = {}
    for j, start in enumerate(starts):
        if not isinstance(start, str):
            guesses[f"array {j}"] = np.asarray(start, float)
        elif start == "tube":
            sigma = max(model.deps[i].sigma0_m for i in used)
            until = {i: tube_end_time(model, i, loss_quantile=tube_loss_quantile) for i in used}
            guesses[start] = tube_initial_guess(model.grid, model, used, until_s=until,
                                                delta_m=3 * sigma if delta_m is None else delta_m)
        elif start == "empty":
            guesses[start] = np.zeros((model.n, model.n))
        else:
            raise ParameterError(f"starts[{j}]", start, "'tube', 'empty' or an array")
    if not guesses:
        raise ParameterError("starts", [], "at least one initial guess")
    noise = None if discrepancy is None else noise_objective(model, used)
    stop_below = -np.inf if noise is None else discrepancy * noise
    solves_before = model.solves  # the model's counter is the caller's: count this call's solves from it
    runs = {}
    # BLAS on one thread: L-BFGS-B's small vector products gain nothing from threads, and threaded
    # OpenBLAS competes with numba's threads over the deployments (measured: 35 s against 21 s for
    # adr-center-square-8, docs/notes/chapter3-speed.md)
    blas = threadpool_limits(limits=1, user_api="blas")
    try:
        for name, K0 in guesses.items():
            runs[name] = _minimise(model, np.clip(K0.ravel(), *k_bounds), used, regularization, method=method,
                                   k_bounds=k_bounds, max_iter=max_iter, ftol=ftol, lbfgs_first_step=lbfgs_first_step,
                                   stop_below=stop_below)
            if runs[name][1][-1] <= stop_below:
                break
            stop_below = -np.inf  # the noise level was out of reach: the later starts run to convergence
    finally:
        blas.restore_original_limits()
    best = min(runs, key=lambda name: runs[name][1][-1])
    x, history, spent, _ = runs[best]
    return Inversion(K=x.reshape(model.n, model.n), history=np.array(history),
                     solves_history=np.array(spent), iterations=len(history) - 1,
                     pde_solves=model.solves - solves_before, used=used,
                     start=best, objective_by_start={name: float(r[1][-1]) for name, r in runs.items()},
                     noise_objective=noise, iterates=np.concatenate([r[3] for r in runs.values()]))


def _minimise(model, x0, used, regularization, *, method, k_bounds, max_iter, ftol, lbfgs_first_step, stop_below):
    """One run of ``method`` from x0, stopped at the first iterate with J <= ``stop_below``:
    (x, objective history, PDE solves spent at each history value, the iterates (m, n, n), float32)."""
    history: list[float] = []
    spent: list[int] = []
    iterates: list[np.ndarray] = []
    last: dict = {}
    base = model.solves

    def fun(x):
        if last.get("x") is None or not np.array_equal(last["x"], x):
            last["x"], last["val"] = x.copy(), _evaluate(model, x, used, regularization)
        return last["val"]

    def record(x, J):
        history.append(J)
        spent.append(model.solves - base)
        iterates.append(x.reshape(model.n, model.n).astype(np.float32))

    def result(x):
        return x, history, spent, np.stack(iterates)

    record(x0, fun(x0)[0])
    if method == "projected-gradient":
        return result(_projected_gradient(fun, x0, record, k_bounds=k_bounds, max_iter=max_iter, ftol=ftol,
                                          stop_below=stop_below))
    if history[0] <= stop_below:
        return result(x0)
    # scipy's L-BFGS-B starts a fully bounded problem with the unit step x - grad J, so J's
    # units set how far the first iteration goes. Scaling J so that the first step moves the
    # cell of steepest gradient by lbfgs_first_step (>> K_max - K_min) makes it a projected
    # bang-bang step that the line search shortens (ten times fewer PDE solves to 1 % of J0 on
    # adr-triangle; docs/notes/chapter3.md). scipy's ftol is relative once |J| > 1.
    scale = lbfgs_first_step / max(float(np.abs(fun(x0)[1]).max()), 1e-300)

    def scaled(x):
        J, g = fun(x)
        return scale * J, scale * g

    def callback(intermediate_result):
        record(intermediate_result.x, fun(intermediate_result.x)[0])  # cached: no new solve
        if history[-1] <= stop_below:
            raise StopIteration  # scipy then returns this iterate

    x = optimize.minimize(scaled, x0, jac=True, method="L-BFGS-B", bounds=[k_bounds] * x0.size, callback=callback,
                          options={"maxiter": max_iter, "ftol": ftol, "gtol": 1e-12}).x
    return result(x)
