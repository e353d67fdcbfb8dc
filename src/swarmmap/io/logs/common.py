"""What every log reader shares: the :class:`Imported` result, the covariance and time checks,
and the summary's ``import`` section (:func:`summarise`, :class:`Track`)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...errors import LogFormatError
from ...poselog import PoseLog
from ..scans import Scans


@dataclass(frozen=True, eq=False)
class Imported:
    """A log read in: ``log`` (PoseLog), ``scans`` (Scans or None) and ``info`` (the summary's
    ``import`` section without its derived numbers)."""

    log: PoseLog
    scans: Scans | None
    info: dict = field(default_factory=dict)


def wrap(theta):
    """Angles in (-pi, pi]."""
    out = np.mod(np.asarray(theta, float) + math.pi, 2 * math.pi) - math.pi
    return np.where(out == -math.pi, math.pi, out)


def check_sigma(sigma_m: float) -> None:
    if not (sigma_m > 0 and math.isfinite(sigma_m * sigma_m) and sigma_m * sigma_m > 0):  # its square a normal float
        raise LogFormatError(f"--sigma-m {sigma_m!r}: expected a positive number of metres")


def isotropic(n: int, sigma_m: float | None):
    """(cxx, cxy, cyy) of ``n`` poses with the isotropic position std ``sigma_m`` (m), or three
    Nones without it: the log then has no covariance, which only the evidence maps need."""
    if sigma_m is None:
        return None, None, None
    check_sigma(sigma_m)
    return np.full(n, sigma_m ** 2), np.zeros(n), np.full(n, sigma_m ** 2)


def covariance_source(sigma_m: float | None, *, in_log: bool) -> str:
    """The summary's ``import.covariance``: where the PoseLog's covariance came from."""
    if sigma_m is not None:
        return f"isotropic, --sigma-m {sigma_m:g} m"
    return "from the log" if in_log else "none (the log has none; --sigma-m gives one for the evidence maps)"


def check_times(t: np.ndarray) -> dict:
    d = np.diff(t)
    return {"backwards_timestamps": int(np.sum(d < 0)), "repeated_timestamps": int(np.sum(d == 0))}


class Track:
    """What the summary's ``import`` section needs, accumulated chunk by chunk (rows in bag order):
    per robot its last time and position, the path length, and the times that run backwards or
    repeat; the box and span of all rows."""

    def __init__(self):
        self.last: dict[int, tuple[float, float, float]] = {}
        self.length, self.samples, self.backwards, self.repeated = 0.0, 0, 0, 0
        self.box = [math.inf, -math.inf, math.inf, -math.inf]
        self.tmin, self.tmax = math.inf, -math.inf

    def add(self, rows: np.ndarray) -> None:
        self.samples += len(rows)
        r, t, x, y = rows[:, 0].astype(int), rows[:, 1], rows[:, 2], rows[:, 3]
        for rid in np.unique(r):
            k = r == rid
            tk, xk, yk = t[k], x[k], y[k]
            if rid in self.last:
                pt, px, py = self.last[rid]
                tk, xk, yk = np.r_[pt, tk], np.r_[px, xk], np.r_[py, yk]
            d = np.diff(tk)
            self.backwards += int(np.sum(d < 0))
            self.repeated += int(np.sum(d == 0))
            self.length += float(np.sum(np.hypot(np.diff(xk), np.diff(yk))))
            self.last[rid] = (float(tk[-1]), float(xk[-1]), float(yk[-1]))
        self.box = [min(self.box[0], float(x.min())), max(self.box[1], float(x.max())),
                    min(self.box[2], float(y.min())), max(self.box[3], float(y.max()))]
        self.tmin, self.tmax = min(self.tmin, float(t.min())), max(self.tmax, float(t.max()))

    def info(self, scans: Scans | None) -> dict:
        box = list(self.box)
        if scans is not None and len(scans):
            box = [min(box[0], float(scans["x"].min())), max(box[1], float(scans["x"].max())),
                   min(box[2], float(scans["y"].min())), max(box[3], float(scans["y"].max()))]
        return {"robots": len(self.last), "samples": self.samples, "scans": len(scans) if scans is not None else 0,
                "duration_s": self.tmax - self.tmin, "path_length_m": self.length, "bbox_m": box,
                "backwards_timestamps": self.backwards, "repeated_timestamps": self.repeated}


def summarise(imp: Imported) -> dict:
    """The summary's ``import`` section: the reader's info and robots, samples, scans, duration_s,
    path_length_m (summed over the robots, each path in the log's order) and bbox_m [xmin, xmax,
    ymin, ymax] of poses and scan poses (a streamed import has them in its info already)."""
    log = imp.log
    if "samples" in imp.info:
        return dict(imp.info)
    track = Track()
    track.add(np.column_stack([log["robot"], log["t"], log["x"], log["y"]]))
    info = track.info(imp.scans)
    return {**imp.info, **{k: info[k] for k in ("robots", "samples", "scans", "duration_s", "path_length_m", "bbox_m")}}
