"""The rough edges a new user hit (issue 16, item 7): each test failed on the main of 2026-12-15."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from swarmmap.cli import cli, main
from swarmmap.poselog import PoseLog, write_parquet

SMALL = """seed = 3
[domain]
builtin = "one-obstacle"
[swarm]
robots = 10
duration_s = 5.0
[localization]
model = "odometry"
[mapping]
resolution_m = 0.05
"""


def _leaf_commands(group, prefix=()):
    import click

    for name, cmd in group.commands.items():
        if isinstance(cmd, click.Group):
            yield from _leaf_commands(cmd, prefix + (name,))
        else:
            yield prefix + (name,)


def test_quiet_after_the_subcommand(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SMALL)
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "a"), "--quiet"]) == 0
    assert main(["simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "b"), "-q"]) == 0
    assert capsys.readouterr().out == ""
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["seed"] == 3


@pytest.mark.parametrize("path", list(_leaf_commands(cli)), ids=" ".join)
def test_every_subcommand_takes_quiet(capsys, path):
    assert main([*path, "--help"]) == 0
    assert "-q, --quiet" in capsys.readouterr().out


def _run_dir_with_log(tmp_path, log: PoseLog):
    run = tmp_path / "run"
    run.mkdir()
    (run / "scenario.toml").write_text(SMALL)
    write_parquet(run / "poses.parquet", log)
    return run


def _log(x, y):
    n = len(x)
    return PoseLog.from_arrays(robot=np.arange(n) % 5, t=np.arange(n) * 0.4, x=x, y=y, cxx=np.full(n, 1e-4),
                               cxy=np.zeros(n), cyy=np.full(n, 1e-4))


def test_empty_pose_log_is_refused(tmp_path, capsys):
    run = _run_dir_with_log(tmp_path, _log(np.zeros(0), np.zeros(0)))
    before = sorted(p.name for p in run.iterdir())
    assert main(["map", str(run)]) == 2
    err = capsys.readouterr().err
    assert "the pose log has no rows" in err and "internal error" not in err and err.count("\n") == 1
    assert sorted(p.name for p in run.iterdir()) == before


def test_pose_log_outside_the_domain_is_refused(tmp_path, capsys, rng):
    x, y = rng.uniform(0.1, 1.9, (2, 400))
    run = _run_dir_with_log(tmp_path, _log(x + 100.0, y + 100.0))
    assert main(["map", str(run)]) == 2
    err = capsys.readouterr().err
    assert "400 of its 400 samples" in err and "[0, 2] x [0, 2] m" in err
    assert not (run / "evidence.npz").exists()
    # a few samples a little outside (drift at the walls) are mapped
    x[:5] = 2.01
    (tmp_path / "ok").mkdir()
    ok = _run_dir_with_log(tmp_path / "ok", _log(x, y))
    assert main(["-q", "map", str(ok)]) == 0


def test_a_run_too_big_for_the_machine_is_refused_before_it_starts(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(SMALL.replace("duration_s = 5.0", "duration_s = 1e12"))
    assert main(["scenario", "check", str(tmp_path / "s.toml")]) == 2
    err = capsys.readouterr().err
    assert "swarm.duration_s = 1e+12" in err and "time steps" in err
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "r")]) == 2
    assert not (tmp_path / "r").exists()
    (tmp_path / "ok.toml").write_text(SMALL)
    assert main(["scenario", "check", str(tmp_path / "ok.toml")]) == 0
    # 10 robots x 14 frames: t = 0, every 0.4 s (12 frames) and the last step, 5 s
    assert "records at most 140 samples" in capsys.readouterr().out


def test_stale_staging_of_a_killed_run_is_removed(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # its pid names no live process now
    stale = tmp_path / f".run.{dead.pid}.k1ll3d.staging"
    (stale / "figures").mkdir(parents=True)
    live = tmp_path / f".run.{os.getppid()}.alive.staging"  # a live process's staging folder is left alone
    live.mkdir()
    (tmp_path / "s.toml").write_text(SMALL)
    assert main(["-q", "simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "run")]) == 0
    assert not stale.exists() and live.exists()
    assert (tmp_path / "run" / "poses.parquet").is_file()


def test_boundary_start_inside_thick_outer_walls(tmp_path):
    """A floor plan whose outer walls (0.4 m) are thicker than the start band (0.1 m)."""
    from PIL import Image

    px = np.full((200, 200), 255, np.uint8)
    px[:20], px[-20:], px[:, :20], px[:, -20:] = 0, 0, 0, 0  # 20 px = 0.4 m of wall on every side
    px[90:110, 90:110] = 0  # an inner pillar: not a wall to start along
    Image.fromarray(px).save(tmp_path / "plan.png")
    (tmp_path / "s.toml").write_text(SMALL.replace('builtin = "one-obstacle"', 'image = "plan.png"\nsize_m = [4.0, 4.0]'))
    assert main(["-q", "simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "run")]) == 0

    from swarmmap.io.images import read_image_domain
    from swarmmap.sim import LocalizationConfig, SwarmConfig, World, init_state

    domain = read_image_domain(tmp_path / "plan.png", size_m=(4.0, 4.0))
    swarm = SwarmConfig(robots=200, duration_s=0.2)
    state = init_state(World.build(domain, swarm), swarm, LocalizationConfig(), np.random.default_rng(1))
    p = state.true_xy
    to_wall = np.minimum.reduce([p[:, 0] - 0.4, 3.6 - p[:, 0], p[:, 1] - 0.4, 3.6 - p[:, 1]])
    assert to_wall.min() >= 0 and to_wall.max() <= 0.1 + 0.02  # within the band of the walls' inner faces


def test_salinity_scenario_runs_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["-q", "field", "field-salinity-grid", "--out", "sal"]) == 0
    s = json.loads((tmp_path / "sal" / "summary.json").read_text())
    assert s["n_nodes"] == 100 and s["relative_error"] < s["baseline_relative_error"]


def test_odometry_trajectories_draw_no_transmitters(tmp_path, monkeypatch):
    from swarmmap.viz import swarm as viz_swarm

    calls = []
    real = viz_swarm.plot_domain

    def spy(domain, **kw):
        calls.append(kw.get("show_transmitters", True))
        return real(domain, **kw)

    monkeypatch.setattr(viz_swarm, "plot_domain", spy)
    (tmp_path / "s.toml").write_text(SMALL)
    assert main(["-q", "simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "odo")]) == 0
    rssi = SMALL.replace('model = "odometry"', 'model = "rssi"')
    (tmp_path / "r.toml").write_text(rssi)
    assert main(["-q", "simulate", str(tmp_path / "r.toml"), "--out", str(tmp_path / "rssi")]) == 0
    assert calls == [False, True]


def test_cells_too_fine_for_type_i_samples_are_warned_about(tmp_path, capsys):
    """Type I sigma (about 1 cm) on 2 cm cells, samples 8 cm apart: the sum score maps dots."""
    (tmp_path / "s.toml").write_text(SMALL.replace('model = "odometry"', 'model = "odometry+boundary-fix"')
                                     .replace("resolution_m = 0.05", "resolution_m = 0.02"))
    assert main(["-q", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "fine")]) == 0
    err = capsys.readouterr().err
    assert "warning: mapping.resolution_m = 0.02" in err and "apart" in err
    s = json.loads((tmp_path / "fine" / "summary.json").read_text())
    assert s["warnings"] and "at least 0.0397 m" in s["warnings"][0]
    (tmp_path / "c.toml").write_text(SMALL.replace('model = "odometry"', 'model = "odometry+boundary-fix"'))
    assert main(["-q", "run", str(tmp_path / "c.toml"), "--out", str(tmp_path / "coarse")]) == 0
    assert "warning" not in capsys.readouterr().err
