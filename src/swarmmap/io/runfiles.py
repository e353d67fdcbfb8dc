"""What a run directory holds, written and read: one ``write_*`` / ``read_*`` pair per artefact
(the npz keys and GraphML attributes are decided nowhere else; ``docs/outputs.md`` documents
them). Writes go through the :class:`~swarmmap.io.rundir.RunWriter` of a staged run; reads name
the run and the file in one line when it is missing or damaged."""
from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import RunDirError
from .rundir import (DAMAGED, EVIDENCE, FEATURE, FIELD, MAPS, METRICS, POSES, ROADMAP, ROS_MAP, ROUTE, SCANS,
                     SCENARIO, RunWriter, unreadable)


def _need(run_dir: Path, name: str, hint: str) -> Path:
    p = Path(run_dir) / name
    if not p.is_file():
        raise RunDirError(f"run directory {str(run_dir)!r}: {name} is missing ({hint})")
    return p


def write_scenario(writer: RunWriter, scenario) -> str:
    """``scenario.toml``: the fully resolved scenario; returns its text."""
    from ..scenario import scenario_to_toml

    text = scenario_to_toml(scenario)
    writer.text(SCENARIO, text)
    return text


def read_scenario(run_dir: str | Path):
    """The swarm scenario of a run (``scenario.toml``)."""
    from ..scenario import load_scenario

    return load_scenario(_need(run_dir, SCENARIO, "make one with `swarmmap simulate`"))


# ---- poses ---------------------------------------------------------------------------------------

def write_poses(writer: RunWriter, log) -> Path:
    """``poses.parquet``: the PoseLog (a PoseLogFile is copied)."""
    from ..poselog import PoseLogFile, write_parquet

    if isinstance(log, PoseLogFile):
        return writer.file(POSES, lambda t: shutil.copyfile(log.path, t))
    return write_parquet(writer.path(POSES), log)


def read_poses(run_dir: str | Path):
    """The validated PoseLog of a run, in memory."""
    from ..poselog import read_parquet

    return read_parquet(_need(run_dir, POSES, "make one with `swarmmap simulate`"))


def open_poses(run_dir: str | Path):
    """The validated PoseLog of a run as a :class:`~swarmmap.poselog.PoseLogFile`, read chunk by
    chunk (so mapping a long run does not hold its samples)."""
    from ..poselog import PoseLogFile

    return PoseLogFile(_need(run_dir, POSES, "make one with `swarmmap simulate`")).validate()


# ---- maps ----------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class SavedMaps:
    """The maps of a run as :func:`read_maps` reads them: the grid, p_f, the obstacle cells and,
    when the run made the topological map, the AGVD (cells, nearest-source labels, clearance in m)
    and the roadmap graph."""

    grid: object
    p_free: np.ndarray
    occupied: np.ndarray
    labels: np.ndarray | None = None
    agvd_cells: np.ndarray | None = None
    clearance_m: np.ndarray | None = None
    roadmap: object | None = None


def write_maps(writer: RunWriter, maps) -> None:
    """``evidence.npz`` (p_free, score, count, occupied, the grid, and with a roadmap the AGVD cells,
    obstacle labels and clearance), ``roadmap.graphml`` and ``map.yaml`` + ``map.pgm`` of a
    :class:`~swarmmap.maps.stage.MapResult`."""
    import networkx as nx

    from ..maps import metric
    from .rosmap import write_ros_map

    grid, ev = maps.grid, maps.evidence
    arrays = {"p_free": ev.p_free, "score": ev.score, "count": ev.count, "occupied": maps.occupied,
              "origin_m": np.array(grid.origin_m), "cell_m": np.array(grid.cell_m)}
    if maps.roadmap is not None:
        arrays.update(agvd=maps.agvd.cells, labels=maps.segmentation.labels, clearance_m=maps.agvd.clearance_m)
        writer.file(ROADMAP, lambda t: nx.write_graphml(maps.roadmap, t))
    if maps.metric is not None:
        write_ros_map(writer.path(ROS_MAP), grid, metric.occupancy_for_ros(maps.occupied))
    writer.file(EVIDENCE, lambda t: np.savez_compressed(t, **arrays))


def read_maps(run_dir: str | Path, *, need_roadmap: bool = False) -> SavedMaps:
    """The maps :func:`write_maps` wrote; ``need_roadmap`` refuses a run whose last map had none."""
    import networkx as nx

    from ..grid import GridGeometry

    hint = "run `swarmmap map RUN_DIR --method topological` first"
    path = _need(run_dir, EVIDENCE, hint)
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:  # the file closed on a damaged one too
            occupied = z["occupied"]
            grid = GridGeometry(origin_m=tuple(z["origin_m"]), cell_m=tuple(z["cell_m"]), shape=occupied.shape)
            has = "agvd" in z.files
            extra = {"labels": z["labels"], "agvd_cells": z["agvd"], "clearance_m": z["clearance_m"]} if has else {}
            p_free = z["p_free"]
    except DAMAGED as exc:
        raise unreadable(run_dir, EVIDENCE, exc) from None
    if need_roadmap and not has:
        raise RunDirError(f"run directory {str(run_dir)!r}: its last map has no roadmap ({hint})")
    try:
        graph = nx.read_graphml(_need(run_dir, ROADMAP, hint)) if has else None
    except RunDirError:
        raise
    except (*DAMAGED, nx.NetworkXError) as exc:
        raise unreadable(run_dir, ROADMAP, exc) from None
    return SavedMaps(grid=grid, p_free=p_free, occupied=occupied, roadmap=graph, **extra)


def write_route(writer: RunWriter, route_geojson: dict) -> Path:
    """``route.geojson`` of ``swarmmap plan``: a GeoJSON LineString in metres with its properties."""
    return writer.json(ROUTE, route_geojson)


# ---- chapter 3 and chapter 8 ---------------------------------------------------------------------

def write_feature(writer: RunWriter, result) -> None:
    """``K.npz`` of a :class:`~swarmmap.pde.experiment.FeatureMap`: K, the indicator map, the true
    feature, the objective history, the deployments used and the domain's side (m)."""
    inv = result.inversion
    writer.file(FEATURE, lambda t: np.savez_compressed(
        t, K=inv.K, indicator=result.indicator.K, truth=result.truth, history=inv.history,
        used=np.array(inv.used), size_m=result.size_m))


def read_feature(run_dir: str | Path) -> dict[str, np.ndarray]:
    """The arrays of ``K.npz`` by name."""
    with np.load(_need(run_dir, FEATURE, "run `swarmmap pde` first")) as z:
        return {k: z[k] for k in z.files}


def write_field(writer: RunWriter, result) -> None:
    """``field.npz`` of a :class:`~swarmmap.field.experiment.FieldEstimate`: node positions,
    accessible nodes, true (absent for measured readings), estimated and baseline fields, and the
    sampled data with their times (s)."""
    truth = {} if result.x_true is None else {"x_true": result.x_true}
    writer.file(FIELD, lambda t: np.savez_compressed(
        t, positions=result.network.positions, accessible=result.accessible, x_estimate=result.reconstruction.x0,
        x_baseline=result.baseline, y_hat=result.y_hat, times_s=result.dynamics.s.times, **truth))


def read_field(run_dir: str | Path) -> dict[str, np.ndarray]:
    """The arrays of ``field.npz`` by name."""
    with np.load(_need(run_dir, FIELD, "run `swarmmap field` first")) as z:
        return {k: z[k] for k in z.files}


def write_exploration(writer: RunWriter, result, *, threshold: float, lidar=None) -> None:
    """``metrics.parquet`` (t_s, robot, coverage, entropy_bits, misclassified (at the result's fixed
    threshold), path_m (the robot's path so far), and the swarm's coverage_union, bytes_exchanged
    and overlap so far: one row per robot and recorded time), ``maps.npz`` (every robot's P
    (robots, ny, nx) and observed mask, the grid, and with kept frames their times and robot 0's
    map at each as uint8, 254 (1 - P) observed and 255 not), ``map.yaml`` + ``map.pgm`` (robot 0's map thresholded at ``threshold``,
    unobserved cells unknown) and, with ``lidar`` (its LidarConfig) and kept frames, ``scans.parquet`` (every robot's
    last scan at each frame) of a :class:`~swarmmap.explore.run.Exploration`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..maps import metric
    from .rosmap import write_ros_map

    t, cov, ent = result.times_s, result.coverage, result.entropy_bits
    n = cov.shape[1]
    table = pa.table({"t_s": np.repeat(t, n), "robot": np.tile(np.arange(n), len(t)), "coverage": cov.ravel(),
                      "entropy_bits": ent.ravel(), "misclassified": result.misclassified.ravel(),
                      "coverage_union": np.repeat(result.coverage_union, n), "path_m": result.path_m.ravel(),
                      "bytes_exchanged": np.repeat(result.bytes_exchanged, n), "overlap": np.repeat(result.overlap, n)})
    writer.file(METRICS, lambda f: pq.write_table(table, f, compression="zstd"))
    ps, obs = zip(*(m.occupancy() for m in result.maps))
    grid = result.maps[0].grid
    frames = {"frame_t_s": np.array([t for t, _, _ in result.frames]),
              "frame_robot0": np.array([img for _, _, img in result.frames], np.uint8)} if result.frames else {}
    writer.file(MAPS, lambda f: np.savez_compressed(f, p_occupied=np.array(ps), observed=np.array(obs),
                                                    origin_m=np.array(grid.origin_m), cell_m=np.array(grid.cell_m),
                                                    **frames))
    write_ros_map(writer.path(ROS_MAP), grid, metric.occupancy_for_ros(ps[0] >= threshold, observed=obs[0]))
    if lidar is not None and result.frame_scans:
        from . import scans as scans_io

        rows = [(i, t, *pose[i], lidar.angle_min, lidar.angle_increment, lidar.range_max_m)
                for t, pose, _ in result.frame_scans for i in range(len(pose))]
        kept = scans_io.Scans.from_rows(rows, [r for _, _, ranges in result.frame_scans for r in ranges])
        writer.file(SCANS, lambda f: scans_io.write_parquet(f, kept))


def read_exploration_maps(run_dir: str | Path):
    """``maps.npz`` of an exploration: (the grid, every robot's P (robots, ny, nx), observed)."""
    from ..grid import GridGeometry

    path = _need(run_dir, MAPS, "make one with `swarmmap explore`")
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            p, obs, origin, cell = z["p_occupied"], z["observed"], tuple(z["origin_m"]), tuple(z["cell_m"])
    except DAMAGED as exc:
        raise unreadable(run_dir, MAPS, exc) from None
    return GridGeometry(origin_m=origin, cell_m=cell, shape=p.shape[1:]), p, obs


def read_exploration_frames(run_dir: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """The kept frames of ``maps.npz``: (times (F,) s, robot 0's map at each (F, ny, nx) uint8, 254
    (1 - P) where observed, 255 where not); empty where the run kept none."""
    path = _need(run_dir, MAPS, "make one with `swarmmap explore`")
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            if "frame_t_s" not in z.files:
                return np.zeros(0), np.zeros((0, 0, 0), np.uint8)
            return z["frame_t_s"], z["frame_robot0"]
    except DAMAGED as exc:
        raise unreadable(run_dir, MAPS, exc) from None


def write_import(writer: RunWriter, imported) -> None:
    """``poses.parquet`` and, where the log has laser scans, ``scans.parquet`` of an imported log
    (:class:`~swarmmap.io.logs.Imported`)."""
    from . import scans as scans_io

    write_poses(writer, imported.log)
    if imported.scans is not None:
        writer.file(SCANS, lambda f: scans_io.write_parquet(f, imported.scans))


def write_bag_import(writer: RunWriter, bag, *, topics=None, sigma_m=None):
    """``poses.parquet`` streamed from a ROS bag (:func:`~swarmmap.io.logs.import_rosbag`) and
    ``scans.parquet`` where it has laser scans; returns the import (its log a preview)."""
    from . import scans as scans_io
    from .logs import import_rosbag

    imported = import_rosbag(bag, writer.path(POSES), topics=topics, sigma_m=sigma_m)
    if imported.scans is not None:
        writer.file(SCANS, lambda f: scans_io.write_parquet(f, imported.scans))
    return imported


def read_scans(run_dir: str | Path):
    """The Scans table of an imported run (``swarmmap import``)."""
    from . import scans as scans_io

    return scans_io.read_parquet(_need(run_dir, SCANS, "an imported log with laser scans: swarmmap import"))
