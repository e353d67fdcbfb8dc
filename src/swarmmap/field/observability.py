"""Observability of the network dynamics (thesis sections 8.7-8.8).

The finite-horizon Gramian W(0, T) = int_0^T e^{-L t} C^T C e^{-L t} dt (eq. 8.12) in the eigenbasis
L = V Lambda V^T: Trace W = sum_{i accessible} sum_j V_ij^2 c_j with c_j = int_0^T e^{-2 lambda_j t} dt
(exact, including lambda = 0 where python-control's gram refuses). Bounds 8.13, the large-N form
8.18 (chain), and the first-order Laplacian energy 8.21.
"""
from __future__ import annotations

import numpy as np

from .dynamics import SpectralBasis


def c_values(lam: np.ndarray, duration_s: float) -> np.ndarray:
    """c_j = int_0^T exp(-2 lambda_j t) dt = (1 - exp(-2 lambda_j T)) / (2 lambda_j), T where lambda = 0."""
    lam = np.asarray(lam, float)
    safe = np.where(lam > 1e-14, lam, 1.0)
    return np.where(lam > 1e-14, -np.expm1(-2.0 * safe * duration_s) / (2.0 * safe), duration_s)


def gramian_trace(basis: SpectralBasis, accessible: np.ndarray, duration_s: float, *, chunk: int = 256) -> float:
    """Trace of W(0, T) (eq. 8.12) = sum over accessible i of (V diag(c) V^T)_ii."""
    c = c_values(basis.lam, duration_s)
    n = len(basis.lam)
    total = 0.0
    acc = np.asarray(accessible)
    for s in range(0, len(acc), chunk):
        rows = acc[s:s + chunk]
        e = np.zeros((len(rows), n))
        e[np.arange(len(rows)), rows] = 1.0
        z = basis.to_spectral(e)  # row r holds V[rows[r], :]
        total += float(np.sum(z * z * c))
    return total


def trace_bounds(lam: np.ndarray, k: int, duration_s: float) -> tuple[float, float]:
    """Theorem 8 (eq. 8.13): the sums of the k smallest and the k largest c_j."""
    c = np.sort(c_values(lam, duration_s))
    return float(c[:k].sum()), float(c[-k:].sum())


def chain_upper_large_n(n: int, k: int, duration_s: float) -> float:
    """Eq. 8.18: T + N^2 / (2 pi^2) sum_{i=1}^{k-1} (1 - exp(-2 pi^2 i^2 T / N^2)) / i^2."""
    i = np.arange(1, k)
    return float(duration_s + n ** 2 / (2 * np.pi ** 2) * np.sum(-np.expm1(-2 * np.pi ** 2 * i ** 2 * duration_s / n ** 2) / i ** 2))


def laplacian_energy(lam: np.ndarray) -> float:
    """First-order Laplacian energy (eq. 8.21): sum over the nonzero eigenvalues of 1 / (2 lambda_i)."""
    lam = np.asarray(lam, float)
    nz = lam[lam > 1e-10]
    return float(np.sum(1.0 / (2.0 * nz)))
