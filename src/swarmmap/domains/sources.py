"""Where a domain comes from: the ``[domain]`` table and every source a command accepts.

The one place that decides how a :class:`~swarmmap.domains.domain.Domain` is built from its source: a
built-in name (:func:`swarmmap.domains.catalogue.builtin`), polygons and discs
(:func:`swarmmap.domains.domain.from_shapes`), a ROS map_server YAML (:mod:`swarmmap.io.rosmap`) or a
floor-plan image (:mod:`swarmmap.io.images`). :func:`build_domain` builds the domain a validated
:class:`DomainConfig` describes; :func:`load_domain` takes what a user types (a name or a file) and
goes through the same config.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from ..config import build, option, parse_toml, positive, positive_pair, resolve_path
from ..errors import DomainError, ScenarioError


@dataclass(frozen=True)
class TransmitterConfig:
    """One radio beacon for RSSI localization (eq. 6.2)."""

    position_m: tuple[float, float] = option(doc="(x, y) in metres, world frame")
    power: float = option(1.0, check=positive, doc="transmitted power Pow_i")
    gain: float = option(1.0, check=positive, doc="gain K_i")


@dataclass(frozen=True)
class DomainConfig:
    """``[domain]``: exactly one of ``builtin`` | ``ros_map`` | ``image`` | ``generator`` (+ ``size_m``) |
    ``size_m`` (+ shapes)."""

    builtin: str | None = option(None, doc="name of a built-in domain (swarmmap domains)")
    ros_map: str | None = option(None, doc="ROS map_server YAML file")
    image: str | None = option(None, doc="PNG/PGM image, dark = obstacle, top row = far edge")
    generator: Literal["cave", "office"] | None = option(
        None, doc="a generated chapter-7 environment of size_m: cave | office (swarmmap.domains.generated)")
    generator_seed: int = option(0, doc="the generator's seed")
    size_m: tuple[float, float] | None = option(None, check=positive_pair, doc="(width, height) in metres")
    resolution_m: float | None = option(None, check=positive, doc="image pixel size in metres")
    origin_m: tuple[float, float] | None = option(None, doc="world position of the lower-left corner, metres")
    obstacles: tuple[tuple[tuple[float, float], ...], ...] = option(tuple, doc="polygons, vertices in metres")
    circles: tuple[tuple[float, float, float], ...] = option(tuple, doc="discs [cx, cy, r] in metres")
    unknown: Literal["occupied", "free"] = option("occupied", doc="how unknown ROS-map cells count")
    transmitters: tuple[TransmitterConfig, ...] | None = option(None, doc="replace the domain's beacons")


def check_domain_config(d: DomainConfig, *, base_dir: Path | None) -> DomainConfig:
    """Refuse contradictory sources naming the ``domain.*`` key; resolve file paths (:func:`resolve_path`)."""
    sources = [k for k in ("builtin", "ros_map", "image", "generator") if getattr(d, k) is not None]
    if not sources and d.size_m is not None:
        sources = ["size_m"]
    if len(sources) != 1:
        shown = ", ".join(sources) if sources else "none"
        raise ScenarioError(f"domain = [{shown}]: expected exactly one of domain.builtin, domain.ros_map, "
                            "domain.image, domain.generator or domain.size_m (+ obstacles/circles)")
    src = sources[0]
    if src != "size_m" and (d.obstacles or d.circles):
        raise ScenarioError(f"domain.obstacles: polygons and circles need domain.size_m, not domain.{src}")
    if src in ("builtin", "ros_map") and (d.size_m is not None or d.resolution_m is not None):
        key = "size_m" if d.size_m is not None else "resolution_m"
        raise ScenarioError(f"domain.{key} = {getattr(d, key)!r}: not allowed with domain.{src}")
    if src in ("builtin", "ros_map", "generator") and d.origin_m is not None:
        raise ScenarioError(f"domain.origin_m = {list(d.origin_m)!r}: not allowed with domain.{src} (it has its own)")
    if src == "builtin":
        from .catalogue import BUILTINS

        if d.builtin not in BUILTINS:
            raise ScenarioError(f"domain.builtin = {d.builtin!r}: expected one of " + ", ".join(BUILTINS))
    if src == "image" and (d.size_m is None) == (d.resolution_m is None):
        raise ScenarioError("domain.image: expected exactly one of domain.size_m or domain.resolution_m")
    if src == "generator" and (d.size_m is None or d.resolution_m is not None):
        raise ScenarioError("domain.generator: expected domain.size_m (and no domain.resolution_m)")
    if src in ("size_m", "generator") and d.resolution_m is not None:
        raise ScenarioError(f"domain.resolution_m = {d.resolution_m!r}: only used with domain.image")
    updates = {key: resolve_path(getattr(d, key), f"domain.{key}", base_dir=base_dir)
               for key in ("ros_map", "image") if getattr(d, key) is not None}
    return replace(d, **updates) if updates else d


def build_domain(cfg: DomainConfig):
    """The :class:`~swarmmap.domains.domain.Domain` a (checked) ``[domain]`` table describes."""
    from .. import domains as dm
    from ..io import images, rosmap

    if cfg.builtin is not None:
        dom = dm.builtin(cfg.builtin)
    elif cfg.ros_map is not None:
        dom = rosmap.read_ros_map_domain(cfg.ros_map, unknown=cfg.unknown)
    elif cfg.generator is not None:
        dom = dm.generate(cfg.generator, seed=cfg.generator_seed, size_m=cfg.size_m)
    elif cfg.image is not None:
        dom = images.read_image_domain(cfg.image, size_m=cfg.size_m, resolution_m=cfg.resolution_m,
                                       origin_m=cfg.origin_m or (0.0, 0.0))
    else:
        dom = dm.from_shapes(cfg.size_m, obstacles=cfg.obstacles, circles=cfg.circles,
                             origin_m=cfg.origin_m or (0.0, 0.0), name="polygons")
    if cfg.transmitters is not None:
        dom = dom.with_transmitters(
            dm.Transmitter(position_m=t.position_m, power=t.power, gain=t.gain) for t in cfg.transmitters)
    return dom


def load_domain(source: str | Path, *, size_m=None, resolution_m=None,
                unknown: Literal["occupied", "free"] = "occupied"):
    """The domain a user names: a built-in name, a scenario ``.toml`` (its ``[domain]``), a ROS map
    ``.yaml`` or an image (with ``size_m`` or ``resolution_m``)."""
    from .catalogue import BUILTINS

    source = str(source)
    p = Path(source)
    if source in BUILTINS:
        cfg = DomainConfig(builtin=source)
    elif not p.is_file():
        raise DomainError(f"domain {source!r}: neither a built-in name ({', '.join(BUILTINS)}) nor a file")
    elif p.suffix.lower() == ".toml":
        data = parse_toml(p.read_text(), str(p))
        if "domain" not in data:
            raise DomainError(f"domain {source!r}: the scenario file has no [domain] table")
        cfg = check_domain_config(build(DomainConfig, data["domain"], "domain"), base_dir=p.resolve().parent)
    elif p.suffix.lower() in (".yaml", ".yml"):
        cfg = DomainConfig(ros_map=str(p.resolve()), unknown=unknown)
    else:
        if (size_m is None) == (resolution_m is None):
            raise DomainError(f"image {p.name}: give exactly one of size_m or resolution_m")
        cfg = DomainConfig(image=str(p.resolve()), size_m=None if size_m is None else tuple(size_m),
                           resolution_m=resolution_m)
    return build_domain(cfg)
