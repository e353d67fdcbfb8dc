"""The catalogue of domains: the thesis's built-in domains by name (:data:`BUILTINS`,
:func:`builtin`) and the generated chapter-7 environments (:func:`generate`)."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from ..errors import DomainError, ParameterError
from .domain import Domain, Transmitter, from_bitmap, from_shapes


def _rect(x0, x1, y0, y1):
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def _rotated_rect(cx, cy, w, h, deg):
    a = np.deg2rad(deg)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    corners = np.array(_rect(-w / 2, w / 2, -h / 2, h / 2)) @ rot.T + [cx, cy]
    return corners.tolist()


def _hexagon(cx, cy, r):
    a = np.deg2rad(np.arange(6) * 60.0 + 30.0)
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1).tolist()


def thesis_transmitters(scale: float) -> tuple[Transmitter, ...]:
    # Two beacons below the domain, on the line y = -0.5 * size: it misses the domain (Lemma 1),
    # and stays far enough from it that the two signal gradients are never nearly parallel inside.
    return (Transmitter((-0.5 * scale, -0.5 * scale)), Transmitter((1.5 * scale, -0.5 * scale)))


@dataclass(frozen=True)
class BuiltinSpec:
    """A catalogue entry: how to build the domain, what it stands for and its stated topology."""

    make: Callable[[], Domain] = field(repr=False)
    figure: str
    betti0: int
    betti1: int


def _b(name, size, obstacles=(), circles=(), *, description, transmitters=True):
    def make():
        tx = thesis_transmitters(size) if transmitters else ()
        return from_shapes((size, size), obstacles=obstacles, circles=circles, name=name,
                           description=description, transmitters=tx)
    return make


def _generated(name, kind, seed, size):
    def make():
        return replace(generate(kind, seed=seed, size_m=size), name=name, transmitters=thesis_transmitters(max(size)))
    return make


GENERATORS: tuple[str, ...] = ("cave", "office")
"""The domain generators of :func:`generate` (``[domain] generator``)."""


def generate(kind: str, *, seed: int, size_m: tuple[float, float]) -> Domain:
    """A generated chapter-7 environment: ``"cave"`` (:func:`swarmmap.domains.generated.cave`) or
    ``"office"`` (:func:`swarmmap.domains.generated.office`) of ``size_m`` from ``seed``."""
    from . import generated as environments

    if kind not in GENERATORS:
        raise ParameterError("generator", kind, "one of " + ", ".join(GENERATORS))
    make = environments.cave if kind == "cave" else environments.office
    grid, occ, description = make(np.random.default_rng(seed), size_m=tuple(float(v) for v in size_m))
    return from_bitmap(grid, occ, name=kind, description=description)


BUILTINS: dict[str, BuiltinSpec] = {
    "empty": BuiltinSpec(_b("empty", 2.0, description="2 m x 2 m, no obstacle"), "Fig. 6.2", 1, 0),
    "one-obstacle": BuiltinSpec(_b(
        "one-obstacle", 2.0, [_rect(0.7, 1.3, 0.7, 1.3)],
        description="2 m x 2 m, one central 0.6 m square"), "Figs. 4.2, 5.4a", 1, 1),
    "two-obstacles": BuiltinSpec(_b(
        "two-obstacles", 2.0, [_rect(0.35, 0.85, 0.6, 1.4), _rect(1.15, 1.65, 0.6, 1.4)],
        description="2 m x 2 m, two 0.5 m x 0.8 m blocks (thesis section 5.7)"), "Figs. 4.2, 5.4b", 1, 2),
    "three-obstacles": BuiltinSpec(_b(
        "three-obstacles", 2.0,
        [_rect(0.3, 0.8, 1.2, 1.7), [(1.2, 1.2), (1.7, 1.2), (1.45, 1.7)], _rect(0.5, 1.5, 0.3, 0.7)],
        description="2 m x 2 m, a square, a triangle and a bar"), "Figs. 4.2, 5.4c", 1, 3),
    "four-obstacles": BuiltinSpec(_b(
        "four-obstacles", 2.0,
        [_rect(0.375, 0.825, 0.375, 0.825), [(1.175, 0.375), (1.625, 0.375), (1.4, 0.825)],
         _hexagon(0.6, 1.4, 0.24), _rotated_rect(1.4, 1.4, 0.4, 0.3, 30.0)],
        description="2 m x 2 m, four convex blocks (square, triangle, hexagon, tilted bar)"),
        "Figs. 4.2, 5.4d, 6.2", 1, 4),
    "five-small-squares": BuiltinSpec(_b(
        "five-small-squares", 2.0,
        [_rect(cx - 0.02, cx + 0.02, cy - 0.02, cy + 0.02)
         for cx, cy in ((0.5, 0.5), (1.5, 0.5), (1.0, 1.0), (0.5, 1.5), (1.5, 1.5))],
        description="2 m x 2 m, five 4 cm squares"), "Fig. 6.14", 1, 5),
    "complex-20m": BuiltinSpec(_b(
        "complex-20m", 20.0,
        [_rect(6.0, 9.8, 7.0, 13.0), _rect(10.2, 14.0, 7.0, 13.0), _rect(2.0, 5.0, 2.0, 4.0),
         _rect(14.0, 18.0, 15.0, 18.0), [(13.0, 2.0), (18.0, 2.0), (16.0, 5.0)]],
        circles=[(4.0, 15.0, 1.5)],
        description="20 m x 20 m, six obstacles, a 0.4 m gap between the two central blocks"),
        "Figs. 5.9, 6.8", 1, 6),
    # Chapter 7: the environments the swarm explores (section 7.6), generated (swarmmap.domains.generated).
    "plain-16m": BuiltinSpec(_b("plain-16m", 16.0, description="16 m x 16 m, no obstacle (the thesis's plain box)"),
                             "Figs. 7.8-7.9", 1, 0),
    "cave-16m": BuiltinSpec(_generated("cave-16m", "cave", 1, (16.0, 16.0)), "Figs. 7.4, 7.8-7.9 (the Stage cave's size)", 1, 6),
    "office-40x30m": BuiltinSpec(_generated("office-40x30m", "office", 1, (40.0, 30.0)),
                                 "Figs. 7.4, 7.8-7.9 (the Autonomy Lab's size)", 1, 16),
    # Chapter 3: 1 m x 1 m features mapped by PDE inversion.
    "rectangle": BuiltinSpec(_b(
        "rectangle", 1.0, [_rect(0.3, 0.7, 0.4, 0.6)], description="1 m x 1 m, 0.4 m x 0.2 m rectangle"),
        "Fig. 3.2", 1, 1),
    "inclined-rectangle": BuiltinSpec(_b(
        "inclined-rectangle", 1.0, [_rotated_rect(0.5, 0.5, 0.4, 0.2, 30.0)],
        description="1 m x 1 m, the rectangle rotated by 30 degrees"), "Fig. 3.3", 1, 1),
    "triangle": BuiltinSpec(_b(
        "triangle", 1.0, [[(0.3, 0.3), (0.7, 0.3), (0.5, 0.7)]], description="1 m x 1 m, a triangle"),
        "Fig. 3.4", 1, 1),
    "small-triangle": BuiltinSpec(_b(
        "small-triangle", 1.0, [[(0.45, 0.45), (0.6, 0.45), (0.525, 0.6)]],
        description="1 m x 1 m, a 0.15 m triangle"), "Fig. 3.5", 1, 1),
    "center-square": BuiltinSpec(_b(
        "center-square", 1.0, [_rect(0.4, 0.6, 0.4, 0.6)], description="1 m x 1 m, central 0.2 m square"),
        "Figs. 3.6-3.7", 1, 1),
    "corner-square": BuiltinSpec(_b(
        "corner-square", 1.0, [_rect(0.7, 0.9, 0.7, 0.9)], description="1 m x 1 m, 0.2 m square near a corner"),
        "Fig. 3.8", 1, 1),
    "l-shape": BuiltinSpec(_b(
        "l-shape", 1.0, [[(0.3, 0.3), (0.7, 0.3), (0.7, 0.45), (0.45, 0.45), (0.45, 0.7), (0.3, 0.7)]],
        description="1 m x 1 m, an L-shaped obstacle"), "Fig. 3.9", 1, 1),
}


def builtin(name: str) -> Domain:
    """The built-in domain ``name`` (see :data:`BUILTINS` or ``swarmmap domains``)."""
    try:
        return BUILTINS[name].make()
    except KeyError:
        raise DomainError(f"domain {name!r} is not built in: expected one of {', '.join(BUILTINS)}") from None
