"""Information-flow dynamics x' = -L x (eqs. 8.1-8.3, 8.6-8.7, 8.20) and the sampled outputs y = C x.

Propagation is exact in the Laplacian's eigenbasis: for chain and grid networks the eigenvectors
are the (2-D) DCT-II basis, applied with scipy.fft in O(N log N); for other small networks a dense
eigendecomposition (scipy.linalg.eigh); for large general graphs scipy.sparse.linalg.expm_multiply.
The same objects give the adjoint (eq. 8.10) used by the reconstruction.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft, linalg
from scipy.sparse.linalg import expm_multiply

from ..errors import ParameterError
from .network import Network, path_eigenvalues

DENSE_LIMIT = 3000  # above this many nodes a general graph is propagated by Krylov expm_multiply


@dataclass(frozen=True, eq=False)
class SpectralBasis:
    """Orthonormal eigenbasis of L: ``lam`` (N,) eigenvalues in the basis's own coefficient order.

    ``kind``: "dct1" (chain, path order), "dct2" (l x l grid, row-major), "dense" (matrix ``V``).
    """

    lam: np.ndarray
    kind: str
    side: int = 0
    V: np.ndarray | None = None

    def to_spectral(self, x: np.ndarray) -> np.ndarray:
        """Coefficients V^T x along the last axis ((..., N) -> (..., N))."""
        if self.kind == "dct1":
            return fft.dct(x, type=2, norm="ortho", axis=-1)
        if self.kind == "dct2":
            sh = x.shape[:-1] + (self.side, self.side)
            return fft.dctn(x.reshape(sh), type=2, norm="ortho", axes=(-2, -1)).reshape(x.shape)
        return x @ self.V

    def from_spectral(self, z: np.ndarray) -> np.ndarray:
        """Node values V z along the last axis."""
        if self.kind == "dct1":
            return fft.idct(z, type=2, norm="ortho", axis=-1)
        if self.kind == "dct2":
            sh = z.shape[:-1] + (self.side, self.side)
            return fft.idctn(z.reshape(sh), type=2, norm="ortho", axes=(-2, -1)).reshape(z.shape)
        return z @ self.V.T


def spectral_basis(net: Network) -> SpectralBasis | None:
    """The exact eigenbasis of ``net.laplacian``, or None for large general graphs (use Krylov)."""
    if net.kind == "chain":
        return SpectralBasis(path_eigenvalues(net.n), "dct1")
    if net.kind == "grid":
        p = path_eigenvalues(net.side)
        return SpectralBasis((p[:, None] + p[None, :]).ravel(), "dct2", side=net.side)
    if net.n <= DENSE_LIMIT:
        lam, V = linalg.eigh(net.laplacian.toarray())
        return SpectralBasis(np.clip(lam, 0.0, None), "dense", V=V)
    return None


@dataclass(frozen=True, eq=False)
class Sampling:
    """Sample times t_k = k / rate, k = 0..K over [0, T], with trapezoid weights w_k (s)."""

    times: np.ndarray
    weights: np.ndarray

    @classmethod
    def at(cls, times) -> "Sampling":
        """Samples at given increasing times (s) from 0, with their trapezoid weights."""
        t = np.asarray(times, float)
        gaps = np.diff(t)
        w = np.zeros(len(t))
        w[:-1] += 0.5 * gaps
        w[1:] += 0.5 * gaps
        return cls(t, w)

    @classmethod
    def uniform(cls, duration_s: float, rate_hz: float) -> "Sampling":
        k = int(round(duration_s * rate_hz))
        t = np.arange(k + 1) / rate_hz
        w = np.full(k + 1, 1.0 / rate_hz)
        w[0] = w[-1] = 0.5 / rate_hz
        return cls(t, w)


class Dynamics:
    """Forward map x0 -> Y (K+1, k) and its adjoint for a network, sampling and accessible set."""

    def __init__(self, net: Network, accessible: np.ndarray, sampling: Sampling):
        self.net, self.acc, self.s = net, np.asarray(accessible), sampling
        self.basis = spectral_basis(net)
        if self.basis is not None:
            self.decay = np.exp(-np.outer(sampling.times, self.basis.lam))  # (K+1, N)

    def forward(self, x0: np.ndarray) -> np.ndarray:
        """Psi(t_k) x0 = C e^{-L t_k} x0 for every sample (eq. 8.7): array (K+1, k)."""
        if self.basis is not None:
            z = self.basis.to_spectral(np.asarray(x0, float))
            return self.basis.from_spectral(self.decay * z)[:, self.acc]
        t = self.s.times
        xs = expm_multiply(-self.net.laplacian, np.asarray(x0, float), start=t[0], stop=t[-1], num=len(t), endpoint=True)
        return xs[:, self.acc]

    def adjoint(self, r: np.ndarray) -> np.ndarray:
        """sum_k w_k Psi(t_k)^T r_k: the adjoint ODE 8.10 (P' = -L^T P + C^T u), solved exactly."""
        r = np.asarray(r, float)
        n = self.net.n
        if self.basis is not None:
            full = np.zeros((len(self.s.times), n))
            full[:, self.acc] = r * self.s.weights[:, None]
            zs = self.basis.to_spectral(full)
            return self.basis.from_spectral(np.sum(self.decay * zs, axis=0))
        dt = np.diff(self.s.times)
        p = np.zeros(n)
        for k in range(len(self.s.times) - 1, -1, -1):  # backward sweep between samples
            if k < len(self.s.times) - 1:
                p = expm_multiply(-self.net.laplacian * dt[k], p)
            p[self.acc] += self.s.weights[k] * r[k]
        return p

    def simulate(self, x0: np.ndarray, *, process_std: float = 0.0, measurement_std: float = 0.0,
                 rng: np.random.Generator | int | None = None) -> np.ndarray:
        """Sampled outputs y_hat (K+1, k) with optional process noise (eq. 8.20: dX = -L X dt + s dW,
        integrated exactly per mode) and measurement noise."""
        rng = np.random.default_rng(rng)
        if process_std > 0:
            if self.basis is None:
                raise ParameterError("process_std", process_std, "0 on a network without a spectral basis (process "
                                     f"noise needs a chain, a grid or at most {DENSE_LIMIT} nodes)")
            lam = self.basis.lam
            dt = np.diff(self.s.times)
            z = self.basis.to_spectral(np.asarray(x0, float))
            zs = [z]
            for h in dt:
                q = np.exp(-lam * h)
                var = np.where(lam > 0, (1 - q * q) / (2 * np.where(lam > 0, lam, 1.0)), h)
                z = q * z + process_std * np.sqrt(var) * rng.standard_normal(z.shape)
                zs.append(z)
            y = self.basis.from_spectral(np.array(zs))[:, self.acc]
        else:
            y = self.forward(x0)
        if measurement_std > 0:
            y = y + measurement_std * rng.standard_normal(y.shape)
        return y
