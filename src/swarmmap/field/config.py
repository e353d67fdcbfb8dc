"""``[field]``: a sensor network, the field it samples and the reconstruction (thesis chapter 8)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..config import at_most, noise_std, nonneg, option, positive


@dataclass(frozen=True)
class FieldConfig:
    """``[field]``: a sensor network, the field it samples, and the reconstruction (chapter 8)."""

    network: Literal["grid", "chain", "random"] = option("grid", doc="grid (eq. 8.5) | chain (eq. 8.4) | random geometric")
    side: int = option(10, check=positive, doc="grid/chain: l, the lattice side (N = l^2 nodes)")
    nodes: int = option(100, check=positive, doc="random: number of nodes (uniform in the region)")
    radius: float = option(0.2, check=positive, doc="random: communication radius, in region units")
    region: tuple[float, float, float, float] = option((0.0, 1.0, 0.0, 1.0), doc="[x_min, x_max, y_min, y_max]")
    accessible: Literal["first-k", "side", "list"] = option("first-k", doc="how accessible nodes are chosen")
    k: int = option(30, check=positive, doc="number of accessible nodes")
    accessible_side: Literal["bottom", "top", "left", "right"] = option("bottom", doc="accessible = 'side'")
    accessible_nodes: tuple[int, ...] = option(tuple, doc="accessible = 'list': node indices")
    source: Literal["gaussian", "csv"] = option("gaussian", doc="the field: Gaussian bumps or a gridded CSV")
    bumps: tuple[tuple[float, float, float, float], ...] = option(
        lambda: ((0.6, 0.6, 0.15, 1.0),), doc="[cx, cy, width, amplitude] per bump")
    csv: str | None = option(None, doc="gridded field file (relative to the scenario's folder; package:PATH: the package's data)")
    columns: tuple[str, str, str] | None = option(None, doc="[x-column, y-column, value-column]")
    missing: Literal["error", "nearest"] = option("error", doc="nodes on missing data: refuse | nearest valid cell")
    readings: str | None = option(None, doc="a CSV of measured readings, columns t_s, node, value (relative to the "
                                  "scenario's folder): its nodes are the accessible ones, its times the samples; "
                                  "no truth is compared")
    duration_s: float = option(50.0, check=positive, doc="observation horizon T, s")
    rate_hz: float = option(10.0, check=positive, doc="sampling rate of the accessible nodes, Hz")
    measurement_std: float = option(0.0, check=noise_std, doc="measurement noise std (field units)")
    process_std: float = option(0.0, check=noise_std, doc="process noise intensity of eq. 8.20")
    regularization: float = option(1e-6, check=nonneg, doc="lambda of eq. 8.8")
    solver: Literal["cg", "gradient-descent"] = option("cg", doc="conjugate gradients | gradient descent (thesis)")
    tol: float = option(1e-8, check=positive, doc="relative residual at which the solver stops")
    max_iter: int = option(5000, check=at_most(1_000_000), doc="solver iteration cap")

    def consistency(self):
        """At least one sampling interval over the horizon."""
        if self.duration_s * self.rate_hz < 1.0:
            return "duration_s", self.duration_s, f"at least one sampling interval (1 / rate_hz = {1 / self.rate_hz:g} s)"
        return None
