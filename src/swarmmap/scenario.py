"""Scenario files: TOML loaded into frozen, validated dataclasses.

A scenario says which domain to use, how the swarm moves, how robots localize and how maps are
made. :func:`load_scenario` reads a file or a built-in name; :func:`parse_scenario` validates a
dict. Every problem raises :class:`~swarmmap.errors.ScenarioError` naming ``section.key``, the
value and what is expected. Relative paths resolve against the scenario file's folder.
Sections and keys are declared once, as dataclass fields below; the loader is generic, so adding
a key is adding a field (with its check in the field metadata).
"""
from __future__ import annotations

import math
import tomllib
import types
from dataclasses import MISSING, asdict, dataclass, field, fields, is_dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import numpy as np
import tomli_w

from .errors import DomainError, ScenarioError

LocalizationModel = Literal["odometry", "odometry+boundary-fix", "rssi", "exact"]
PdeOptimizer = Literal["l-bfgs-b", "projected-gradient"]
PdeStart = Literal["tube", "empty"]
PdePerimeter = Literal["axis", "crofton"]


def _opt(default=MISSING, *, check=None, doc: str = ""):
    """A scenario field: ``check(value)`` returns None if fine, else the expectation it violates."""
    kw = {"default_factory": default} if callable(default) and default is not MISSING else {"default": default}
    return field(**kw, metadata={"check": check, "doc": doc})


def _positive(v):
    return None if v > 0 else "a positive number"


def _nonneg(v):
    return None if v >= 0 else "a number >= 0"


def _probability(v):
    return None if 0.0 <= v <= 1.0 else "a probability in [0, 1]"


def _positive_pair(v):
    return None if all(t > 0 for t in v) else "two positive lengths in metres"


@dataclass(frozen=True)
class TransmitterConfig:
    """One radio beacon for RSSI localization (eq. 6.2)."""

    position_m: tuple[float, float] = _opt(doc="(x, y) in metres, world frame")
    power: float = _opt(1.0, check=_positive, doc="transmitted power Pow_i")
    gain: float = _opt(1.0, check=_positive, doc="gain K_i")


@dataclass(frozen=True)
class DomainConfig:
    """``[domain]``: exactly one of ``builtin`` | ``ros_map`` | ``image`` | ``size_m`` (+ shapes)."""

    builtin: str | None = _opt(None, doc="name of a built-in domain (swarmmap domains)")
    ros_map: str | None = _opt(None, doc="ROS map_server YAML file")
    image: str | None = _opt(None, doc="PNG/PGM image, dark = obstacle, top row = far edge")
    size_m: tuple[float, float] | None = _opt(None, check=_positive_pair, doc="(width, height) in metres")
    resolution_m: float | None = _opt(None, check=_positive, doc="image pixel size in metres")
    origin_m: tuple[float, float] | None = _opt(None, doc="world position of the lower-left corner, metres")
    obstacles: tuple[tuple[tuple[float, float], ...], ...] = _opt(tuple, doc="polygons, vertices in metres")
    circles: tuple[tuple[float, float, float], ...] = _opt(tuple, doc="discs [cx, cy, r] in metres")
    unknown: Literal["occupied", "free"] = _opt("occupied", doc="how unknown ROS-map cells count")
    transmitters: tuple[TransmitterConfig, ...] | None = _opt(None, doc="replace the domain's beacons")


def _count(v):
    return None if v >= 0 else "an integer >= 0"


@dataclass(frozen=True)
class SwarmConfig:
    """``[swarm]``: the robots, their correlated random walk (eq. 4.1 / 5.1) and what they record.

    Defaults are the thesis's chapter-5 values (section 5.7): v = 0.2 m/s, p_th = 0.2 per step,
    sensing radius 0.06 m. The actuation noise W is Brownian: covariance
    ``motion_noise_var_m2_per_s * dt * I`` per step. The thesis's "diagonal 0.1" (its simulations
    work in cm, and state no time step) is read as 0.1 cm^2 per second of motion, so that the
    noise does not depend on the step chosen here.
    """

    robots: int = _opt(50, check=_positive, doc="number of robots N")
    duration_s: float = _opt(160.0, check=_positive, doc="simulated time T, seconds")
    dt_s: float = _opt(0.2, check=_positive, doc="time step, s (the Pheeno EKF rate, section 4.7)")
    speed_mps: float = _opt(0.2, check=_nonneg, doc="constant speed v, m/s")
    turn_probability: float = _opt(0.2, check=_probability, doc="p_th: chance per step of a new uniform heading")
    motion_noise_var_m2_per_s: float = _opt(1e-5, check=_nonneg, doc="variance rate of W per axis, m^2/s")
    sensing_radius_m: float = _opt(0.06, check=_nonneg, doc="robot-robot avoidance radius r, m")
    obstacle_clearance_m: float = _opt(0.0, check=_nonneg, doc="keep this far from obstacles, m")
    avoidance: Literal["random", "reflect"] = _opt("random", doc="random free heading (4.6) | specular reflection (4.7)")
    max_retries: int = _opt(16, check=_count, doc="headings tried after a blocked move before waiting")
    start: Literal["boundary", "wall", "uniform", "given"] = _opt("boundary", doc="initial placement")
    start_band_m: float = _opt(0.1, check=_positive, doc="width of the start band along the boundary, m")
    start_wall: Literal["left", "right", "bottom", "top"] = _opt("left", doc="the wall of start = 'wall'")
    start_positions_m: tuple[tuple[float, float], ...] = _opt(tuple, doc="start = 'given': one [x, y] per robot")
    record_every_s: float = _opt(0.4, check=_positive, doc="interval between recorded samples, s (a multiple of dt_s)")
    loss_fraction: float = _opt(0.0, check=_probability, doc="fraction of robots that stop at a random time")
    collision_resolution_m: float | None = _opt(None, check=_positive,
                                                doc="collision-map cell, m (default sensing radius / 4)")

    @property
    def motion_noise_std_m(self) -> float:
        """Standard deviation of W per axis per step, m."""
        return (self.motion_noise_var_m2_per_s * self.dt_s) ** 0.5


@dataclass(frozen=True)
class LocalizationConfig:
    """``[localization]``: how each robot estimates its position (thesis sections 4.7, 6.1).

    The Pheeno values P = diag(0.2, 0.2, 0.1), Q = diag(2, 2, 4), R = diag(0.1, 5, 0.4) are in
    the robots' own units; the SI defaults here make the Type II position sigma grow to a few
    centimetres after 160 s (``swarmmap simulate demo`` prints it; see the README).
    """

    model: LocalizationModel = _opt("odometry", doc="odometry (Type II) | odometry+boundary-fix (Type I) | rssi | exact")
    initial_std_m: float = _opt(0.01, check=_positive, doc="P0 position std, m")
    initial_heading_std_rad: float = _opt(0.02, check=_positive, doc="P0 heading std, rad")
    encoder_distance_std_m: float = _opt(0.001, check=_positive, doc="encoder distance noise per step, m")
    encoder_heading_std_rad: float = _opt(0.01, check=_positive, doc="encoder heading-change noise per step, rad")
    compass_std_rad: float = _opt(0.05, check=_positive, doc="compass noise, rad")
    heading_process_std_rad: float = _opt(0.001, check=_positive, doc="heading process noise per step, rad")
    fix_distance_m: float = _opt(0.1, check=_positive, doc="Type I: fixes within this distance of the boundary, m")
    fix_std_m: float = _opt(0.01, check=_positive, doc="Type I: std of the absolute fix, m")
    rssi_std: float = _opt(0.002, check=_positive, doc="RSSI noise N_S (signal units)")
    rssi_alpha: float = _opt(2.0, check=_positive, doc="path-loss exponent alpha of eq. 6.2")
    velocity_std_mps: float = _opt(0.01, check=_positive, doc="velocity measurement noise N_V, m/s")
    velocity_process_std_mps: float = _opt(0.15, check=_positive, doc="std of W_v per step, m/s")
    exact_std_m: float = _opt(0.005, check=_positive, doc="exact: the fixed position std, m")


MapMethod = Literal["topological", "metric", "rips"]


@dataclass(frozen=True)
class MappingConfig:
    """``[mapping]``: the evidence grid and the maps made from it (chapters 4-6)."""

    resolution_m: float = _opt(0.02, check=_positive, doc="grid cell size, metres")
    score: Literal["auto", "sum", "mean-above-rho"] = _opt(
        "auto", doc="eq. 4.3/5.2 sum | eq. 6.3 mean above rho | auto (mean-above-rho for rssi, else sum)")
    rho: float = _opt(0.05, check=_probability, doc="tolerance rho of eq. 6.3")
    scale_c: float = _opt(5.0, check=_positive, doc="C of the sum score's rescale to [0, C]")
    filter_size: int | None = _opt(None, check=_positive, doc="moving-average side (default 3 for eq. 6.3, else 1)")
    window_sigma: float = _opt(6.0, check=_positive, doc="cells within this many sigma are integrated")
    delta_range: tuple[float, float] = _opt((0.1, 0.9), doc="filtration range of delta = 1 - alpha")
    methods: tuple[MapMethod, ...] = _opt(("topological", "metric"), doc="maps to make: topological, metric, rips")
    rips_samples: int = _opt(16000, check=_positive, doc="Algorithm 1 samples")
    rips_threshold: float = _opt(0.2, check=_probability, doc="Algorithm 1 rejection threshold on p_f")
    rips_landmarks: int = _opt(1000, check=_positive, doc="max-min landmarks")
    rips_complex: Literal["rips", "alpha"] = _opt("rips", doc="Rips (thesis) or alpha complex")
    prune_m: float = _opt(0.1, check=_nonneg, doc="roadmap spurs shorter than this are pruned, m")


@dataclass(frozen=True)
class Scenario:
    """A swarm scenario (chapters 4-6): domain, swarm, localization and mapping."""

    seed: int = _opt(0, check=_nonneg, doc="root seed of every random stream")
    name: str = _opt("scenario", doc="label")
    description: str = _opt("", doc="free text")
    domain: DomainConfig = _opt(DomainConfig)
    swarm: SwarmConfig = _opt(SwarmConfig)
    localization: LocalizationConfig = _opt(LocalizationConfig)
    mapping: MappingConfig = _opt(MappingConfig)


@dataclass(frozen=True)
class FieldConfig:
    """``[field]``: a sensor network, the field it samples, and the reconstruction (chapter 8)."""

    network: Literal["grid", "chain", "random"] = _opt("grid", doc="grid (eq. 8.5) | chain (eq. 8.4) | random geometric")
    side: int = _opt(10, check=_positive, doc="grid/chain: l, the lattice side (N = l^2 nodes)")
    nodes: int = _opt(100, check=_positive, doc="random: number of nodes (uniform in the region)")
    radius: float = _opt(0.2, check=_positive, doc="random: communication radius, in region units")
    region: tuple[float, float, float, float] = _opt((0.0, 1.0, 0.0, 1.0), doc="[x_min, x_max, y_min, y_max]")
    accessible: Literal["first-k", "side", "list"] = _opt("first-k", doc="how accessible nodes are chosen")
    k: int = _opt(30, check=_positive, doc="number of accessible nodes")
    accessible_side: Literal["bottom", "top", "left", "right"] = _opt("bottom", doc="accessible = 'side'")
    accessible_nodes: tuple[int, ...] = _opt(tuple, doc="accessible = 'list': node indices")
    source: Literal["gaussian", "csv"] = _opt("gaussian", doc="the field: Gaussian bumps or a gridded CSV")
    bumps: tuple[tuple[float, float, float, float], ...] = _opt(
        lambda: ((0.6, 0.6, 0.15, 1.0),), doc="[cx, cy, width, amplitude] per bump")
    csv: str | None = _opt(None, doc="gridded field file (relative to the scenario's folder)")
    columns: tuple[str, str, str] | None = _opt(None, doc="[x-column, y-column, value-column]")
    missing: Literal["error", "nearest"] = _opt("error", doc="nodes on missing data: refuse | nearest valid cell")
    duration_s: float = _opt(50.0, check=_positive, doc="observation horizon T, s")
    rate_hz: float = _opt(10.0, check=_positive, doc="sampling rate of the accessible nodes, Hz")
    measurement_std: float = _opt(0.0, check=_nonneg, doc="measurement noise std (field units)")
    process_std: float = _opt(0.0, check=_nonneg, doc="process noise intensity of eq. 8.20")
    regularization: float = _opt(1e-6, check=_nonneg, doc="lambda of eq. 8.8")
    solver: Literal["cg", "gradient-descent"] = _opt("cg", doc="conjugate gradients | gradient descent (thesis)")
    tol: float = _opt(1e-8, check=_positive, doc="relative residual at which the solver stops")
    max_iter: int = _opt(5000, check=_positive, doc="solver iteration cap")


@dataclass(frozen=True)
class FieldScenario:
    """A chapter-8 scenario: ``seed`` drives the noise and random networks."""

    seed: int = _opt(0, check=_nonneg, doc="root seed")
    name: str = _opt("field", doc="label")
    description: str = _opt("", doc="free text")
    field: FieldConfig = _opt(FieldConfig)


def parse_field_scenario(data: dict, *, base_dir: Path | None = None) -> FieldScenario:
    """Validate a ``[field]`` scenario dict and return the frozen :class:`FieldScenario`."""
    sc = _build(FieldScenario, data)
    f = sc.field
    x0, x1, y0, y1 = f.region
    if not (x1 > x0 and y1 > y0):
        _fail("field.region", list(f.region), "[x_min, x_max, y_min, y_max] with x_max > x_min and y_max > y_min")
    if f.source == "csv":
        if f.csv is None or f.columns is None:
            raise ScenarioError("field.csv: source = 'csv' needs field.csv and field.columns = [x, y, value]")
        p = Path(f.csv).expanduser()
        if not p.is_absolute():
            p = (base_dir or Path.cwd()) / p
        if not p.is_file():
            _fail("field.csv", f.csv, f"an existing file (looked for {p})")
        sc = replace(sc, field=replace(f, csv=str(p.resolve())))
    if f.accessible == "list" and not f.accessible_nodes:
        raise ScenarioError("field.accessible_nodes = []: expected node indices with accessible = 'list'")
    n = f.nodes if f.network == "random" else f.side ** 2
    if f.accessible != "list" and f.k > n:
        _fail("field.k", f.k, f"at most the {n} nodes of the network")
    return sc


@dataclass(frozen=True)
class DeploymentConfig:
    """One swarm deployment of chapter 3: a start point and a constant heading."""

    start_m: tuple[float, float] = _opt(doc="swarm centre at t = 0, metres")
    heading_deg: float = _opt(doc="constant heading, degrees from +x (counter-clockwise)")


@dataclass(frozen=True)
class PdeConfig:
    """``[pde]``: mapping a feature from encounter times (thesis chapter 3, section 3.7 defaults)."""

    robots: int = _opt(1000, check=_positive, doc="robots per deployment")
    speed_mps: float = _opt(0.012, check=_positive, doc="swarm speed, m/s")
    diffusion_m2_per_s: float = _opt(5e-4, check=_positive, doc="D of eq. 3.2-3.3, m^2/s")
    duration_s: float = _opt(80.0, check=_positive, doc="T, s")
    micro_dt_s: float = _opt(1.0, check=_positive, doc="time step of the microscopic model, s")
    rate_per_s: float | None = _opt(None, check=_positive, doc="k of eq. 3.1 (default 1 / micro_dt_s)")
    micro_grid: int = _opt(26, check=_positive, doc="cells per side of the micro grid (sensing = 'micro-grid')")
    sensing: Literal["exact", "micro-grid"] = _opt(
        "exact", doc="robots sense the true feature | its rasterisation on the micro grid (the thesis's simulator)")
    sensing_range_m: float = _opt(0.0, check=_nonneg, doc="robots stop within this distance of the feature, m")
    macro_grid: int = _opt(51, check=_positive, doc="cells per side of the PDE grid")
    sigma0_m: float = _opt(0.05, check=_positive, doc="std of the initial Gaussian swarm, m")
    deployments: tuple[DeploymentConfig, ...] = _opt(tuple, doc="the deployments")
    regularization: float = _opt(1e-2, check=_nonneg, doc="lambda of eq. 3.10")
    optimizer: PdeOptimizer = _opt("l-bfgs-b", doc="L-BFGS-B (scipy) | projected gradient (the thesis's)")
    max_iter: int = _opt(400, check=_positive, doc="optimiser iteration cap")
    discrepancy: float = _opt(
        0.0, check=_nonneg, doc="stop once J <= this x the data's noise level (a discrepancy principle; 0: run to "
        "convergence)")
    indicator_tolerance: float = _opt(
        1.5, check=_nonneg, doc="the indicator map is the shortest-boundary level set, of the estimate or an iterate, "
        "with J <= this x the noise level (0: the level set of the estimate with the lowest J)")
    indicator_perimeter: PdePerimeter = _opt(
        "axis", doc="boundary length of the indicator's prior: cell edges (L1; corners cost nothing) | Cauchy-Crofton "
        "(rounds corners)")
    min_transitions: float = _opt(0.02, check=_probability, doc="drop deployments where fewer robots stop")
    tube_loss_quantile: float = _opt(
        0.99, check=_probability, doc="initial tubes end when this fraction of the losses happened (1: whole path)")
    initial_guesses: tuple[PdeStart, ...] = _opt(
        ("tube", "empty"), check=lambda v: None if v else "at least one of 'tube', 'empty'",
        doc="the optimiser runs from each (tube of section 3.6 | K = 0) in turn and keeps the lowest objective (with "
            "discrepancy: the first to reach the noise level)")
    workers: int = _opt(1, check=_positive, doc="processes solving deployments in parallel")


@dataclass(frozen=True)
class PdeScenario:
    """A chapter-3 scenario: the domain's obstacles are the feature to map."""

    seed: int = _opt(0, check=_nonneg, doc="root seed")
    name: str = _opt("pde", doc="label")
    description: str = _opt("", doc="free text")
    domain: DomainConfig = _opt(DomainConfig)
    pde: PdeConfig = _opt(PdeConfig)


def parse_pde_scenario(data: dict, *, base_dir: Path | None = None) -> PdeScenario:
    """Validate a ``[pde]`` scenario dict and return the frozen :class:`PdeScenario`."""
    sc = _build(PdeScenario, data)
    sc = replace(sc, domain=_check_domain(sc.domain, base_dir))
    try:
        dom = build_domain(sc.domain)
    except DomainError as exc:
        raise ScenarioError(f"domain: {exc}") from None
    if abs(dom.size_m[0] - dom.size_m[1]) > 1e-9 or dom.origin_m != (0.0, 0.0):
        raise ScenarioError(f"domain: size_m = {list(dom.size_m)}, origin {list(dom.origin_m)}: the PDE model needs a "
                            "square domain with its lower-left corner at (0, 0)")
    if not sc.pde.deployments:
        raise ScenarioError("pde.deployments = []: expected at least one [[pde.deployments]] table")
    for i, d in enumerate(sc.pde.deployments):
        if not dom.contains(np.asarray(d.start_m)):
            _fail(f"pde.deployments[{i}].start_m", list(d.start_m), "a point inside the domain")
    _check_multiple("pde.duration_s", sc.pde.duration_s, "pde.micro_dt_s", sc.pde.micro_dt_s)
    return sc


def load_any_scenario(name_or_path: str | Path) -> Scenario | FieldScenario | PdeScenario:
    """A swarm :class:`Scenario`, or a :class:`FieldScenario` / :class:`PdeScenario` for files with a
    ``[field]`` / ``[pde]`` table."""
    text, base, label = _scenario_text(name_or_path)
    data = _parse_toml(text, label)
    if "field" in data:
        return parse_field_scenario(data, base_dir=base)
    if "pde" in data:
        return parse_pde_scenario(data, base_dir=base)
    return parse_scenario(data, base_dir=base)


# ----------------------------------------------------------------------------------------------
# Generic validation
# ----------------------------------------------------------------------------------------------

def _expectation(tp) -> str:
    origin = get_origin(tp)
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(_expectation(a) for a in get_args(tp) if a is not type(None))
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"an array of ({_expectation(args[0])})"
        return "[" + ", ".join(_expectation(a) for a in args) + "]"
    if is_dataclass(tp):
        return "a table"
    return str(tp)


def _fail(where: str, value: Any, expected: str):
    shown = repr(value)
    if len(shown) > 80:
        shown = shown[:77] + "..."
    raise ScenarioError(f"{where} = {shown}: expected {expected}")


def _convert(value: Any, tp, where: str):
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        (inner,) = [a for a in get_args(tp) if a is not type(None)]
        return _convert(value, inner, where)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            _fail(where, value, "a finite number")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            _fail(where, value, "an integer")
        return value
    if tp in (str, bool):
        if not isinstance(value, tp):
            _fail(where, value, _expectation(tp))
        return value
    if origin is Literal:
        if value not in get_args(tp):
            _fail(where, value, _expectation(tp))
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list):
            _fail(where, value, _expectation(tp))
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            _fail(where, value, _expectation(tp))
        return tuple(_convert(v, a, where) for v, a in zip(value, args))
    if is_dataclass(tp):
        if not isinstance(value, dict):
            _fail(where, value, "a table")
        return _build(tp, value, where)
    raise TypeError(f"unsupported scenario type {tp!r} at {where}")  # a programming error


def _build(cls, data: dict, prefix: str = ""):
    hints = get_type_hints(cls)
    known = {f.name: f for f in fields(cls)}
    for key in data:
        if key not in known:
            where = f"{prefix}.{key}" if prefix else key
            raise ScenarioError(
                f"{where} = {data[key]!r}: unknown key; expected one of " + ", ".join(known)
            )
    kwargs = {}
    for name, f in known.items():
        where = f"{prefix}.{name}" if prefix else name
        if name not in data:
            if f.default is MISSING and f.default_factory is MISSING:
                raise ScenarioError(f"{where} is missing: expected {_expectation(hints[name])}")
            continue
        value = _convert(data[name], hints[name], where)
        check = f.metadata.get("check")
        if check is not None:
            problem = check(value)
            if problem:
                _fail(where, data[name], problem)
        kwargs[name] = value
    return cls(**kwargs)


def _check_domain(d: DomainConfig, base_dir: Path | None) -> DomainConfig:
    sources = [k for k in ("builtin", "ros_map", "image") if getattr(d, k) is not None]
    if not sources and d.size_m is not None:
        sources = ["size_m"]
    if len(sources) != 1:
        shown = ", ".join(sources) if sources else "none"
        raise ScenarioError(
            f"domain = [{shown}]: expected exactly one of domain.builtin, domain.ros_map, "
            f"domain.image or domain.size_m (+ obstacles/circles)"
        )
    src = sources[0]
    if src != "size_m" and (d.obstacles or d.circles):
        raise ScenarioError(f"domain.obstacles: polygons and circles need domain.size_m, not domain.{src}")
    if src in ("builtin", "ros_map") and (d.size_m is not None or d.resolution_m is not None):
        key = "size_m" if d.size_m is not None else "resolution_m"
        raise ScenarioError(f"domain.{key} = {getattr(d, key)!r}: not allowed with domain.{src}")
    if src in ("builtin", "ros_map") and d.origin_m is not None:
        raise ScenarioError(f"domain.origin_m = {list(d.origin_m)!r}: not allowed with domain.{src} (it has its own)")
    if src == "builtin":
        from .domain import BUILTINS

        if d.builtin not in BUILTINS:
            _fail("domain.builtin", d.builtin, "one of " + ", ".join(BUILTINS))
    if src == "image" and (d.size_m is None) == (d.resolution_m is None):
        raise ScenarioError("domain.image: expected exactly one of domain.size_m or domain.resolution_m")
    if src == "size_m" and d.resolution_m is not None:
        raise ScenarioError(f"domain.resolution_m = {d.resolution_m!r}: only used with domain.image")
    updates = {}
    for key in ("ros_map", "image"):
        value = getattr(d, key)
        if value is None:
            continue
        p = Path(value).expanduser()
        if not p.is_absolute():
            p = (base_dir or Path.cwd()) / p
        if not p.is_file():
            _fail(f"domain.{key}", value, f"an existing file (looked for {p})")
        updates[key] = str(p.resolve())
    return replace(d, **updates) if updates else d


def parse_scenario(data: dict, *, base_dir: Path | None = None) -> Scenario:
    """Validate a scenario dict (as read from TOML) and return the frozen :class:`Scenario`.

    The domain is also built once, so that a bad polygon or an unreadable map is reported now,
    as a ScenarioError naming ``domain``.
    """
    scenario = _build(Scenario, data)
    scenario = replace(scenario, domain=_check_domain(scenario.domain, base_dir))
    try:
        dom = build_domain(scenario.domain)
    except DomainError as exc:
        raise ScenarioError(f"domain: {exc}") from None
    _check_swarm(scenario, dom)
    return scenario


def _check_multiple(where: str, value: float, step_key: str, step: float) -> None:
    """Refuse a duration that is not a whole number of time steps (no silent rounding)."""
    steps = value / step
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        _fail(where, value, f"a multiple of {step_key} = {step}")


def _check_swarm(s: Scenario, dom) -> None:
    sw = s.swarm
    if sw.start == "given" and len(sw.start_positions_m) != sw.robots:
        raise ScenarioError(f"swarm.start_positions_m: {len(sw.start_positions_m)} positions given; "
                            f"expected one per robot (swarm.robots = {sw.robots})")
    if sw.start != "given" and sw.start_positions_m:
        raise ScenarioError(f"swarm.start_positions_m: only used with swarm.start = 'given', not {sw.start!r}")
    if sw.duration_s < sw.dt_s or sw.record_every_s < sw.dt_s:
        key = "duration_s" if sw.duration_s < sw.dt_s else "record_every_s"
        raise ScenarioError(f"swarm.{key} = {getattr(sw, key)!r}: expected at least one step (swarm.dt_s = {sw.dt_s})")
    for key in ("record_every_s", "duration_s"):
        _check_multiple(f"swarm.{key}", getattr(sw, key), "swarm.dt_s", sw.dt_s)
    lo, hi = s.mapping.delta_range
    if not 0.0 <= lo < hi <= 1.0:
        raise ScenarioError(f"mapping.delta_range = {list(s.mapping.delta_range)!r}: expected [lo, hi] with 0 <= lo < hi <= 1")
    if not s.mapping.methods:
        raise ScenarioError("mapping.methods = []: expected at least one of 'topological', 'metric', 'rips'")
    if s.localization.model == "rssi":
        from .sim.swarm import check_transmitters

        check_transmitters(dom)


def builtin_scenarios() -> dict[str, str]:
    """Names of the built-in scenarios mapped to their one-line descriptions."""
    out = {}
    for entry in sorted(resources.files("swarmmap.scenarios").iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            data = tomllib.loads(entry.read_text())
            out[entry.name[:-5]] = data.get("description", "")
    return out


def builtin_scenario_text(name: str) -> str:
    """The TOML text of built-in scenario ``name``."""
    entry = resources.files("swarmmap.scenarios") / f"{name}.toml"
    if not entry.is_file():
        raise ScenarioError(f"scenario {name!r} is not built in: expected one of {', '.join(builtin_scenarios())}")
    return entry.read_text()


def _scenario_text(name_or_path: str | Path) -> tuple[str, Path | None, str]:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        try:
            return p.read_text(), p.resolve().parent, str(p)
        except OSError as exc:
            raise ScenarioError(f"scenario file {str(p)!r}: cannot read it ({exc.strerror})") from None
    return builtin_scenario_text(str(name_or_path)), None, str(name_or_path)


def _parse_toml(text: str, label: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario file {label!r}: not valid TOML ({exc})") from None


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a swarm scenario from a TOML file, or a built-in scenario by name."""
    text, base, label = _scenario_text(name_or_path)
    data = _parse_toml(text, label)
    for table, cmd in (("field", "field"), ("pde", "pde")):
        if table in data:
            raise ScenarioError(f"scenario {label!r} is a [{table}] scenario: run it with `swarmmap {cmd}`")
    return parse_scenario(data, base_dir=base)


def scenario_to_dict(scenario) -> dict:
    """Plain dict of the fully resolved scenario (None values dropped, tuples as lists)."""

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items() if x is not None}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    return clean(asdict(scenario))


def scenario_to_toml(scenario) -> str:
    """TOML text of the fully resolved scenario; :func:`parse_scenario` reads it back unchanged."""
    return tomli_w.dumps(scenario_to_dict(scenario))


def build_domain(cfg: DomainConfig):
    """Build the :class:`~swarmmap.domain.Domain` a ``[domain]`` section describes."""
    from . import domain as dm
    from .io import images, rosmap

    if cfg.builtin is not None:
        dom = dm.builtin(cfg.builtin)
    elif cfg.ros_map is not None:
        dom = rosmap.read_ros_map_domain(cfg.ros_map, unknown=cfg.unknown)
    elif cfg.image is not None:
        dom = images.read_image_domain(
            cfg.image, size_m=cfg.size_m, resolution_m=cfg.resolution_m, origin_m=cfg.origin_m or (0.0, 0.0)
        )
    else:
        dom = dm.from_shapes(cfg.size_m, obstacles=cfg.obstacles, circles=cfg.circles,
                             origin_m=cfg.origin_m or (0.0, 0.0), name="polygons")
    if cfg.transmitters is not None:
        dom = dom.with_transmitters(
            dm.Transmitter(position_m=t.position_m, power=t.power, gain=t.gain) for t in cfg.transmitters
        )
    return dom
