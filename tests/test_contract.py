"""Nothing lost, nothing accepted wrong: one test per finding of issue 35's campaign.

Each case is the campaign's own input; :func:`fuzzing.check_contract` asserts the contract
(exit 0 with finite numbers, or exit 2 with one line naming the problem and nothing written).
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from fuzzing import base, check_contract, run_cli
from swarmmap.cli import main


def _write(tmp_path: Path, name: str, data: dict) -> str:
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return str(path)


def _tree(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def field_toml(tmp_path_factory) -> str:
    return _write(tmp_path_factory.mktemp("field"), "f.toml", base("field"))


# ---- 1. --force never deletes what swarmmap did not write --------------------------------------

def _git_clone_like(folder: Path) -> dict:
    (folder / ".git").mkdir(parents=True)
    (folder / ".git" / "HEAD").write_text("ref: refs/heads/main\n")
    (folder / "notes.txt").write_text("uncommitted work\n")
    return _tree(folder)


def test_force_refuses_a_folder_that_is_not_a_run_directory(tmp_path, field_toml):
    clone = tmp_path / "ckout"
    before = _git_clone_like(clone)
    assert check_contract(["-q", "field", field_toml, "--out", str(clone), "--force"], names=("ckout",)) == 2
    assert _tree(clone) == before


def test_force_refuses_a_run_directory_the_user_added_a_file_to(tmp_path, field_toml):
    out = tmp_path / "run"
    assert main(["-q", "field", field_toml, "--out", str(out)]) == 0
    (out / "my-notes.md").write_text("mine\n")
    before = _tree(out)
    rc, _, err, _ = run_cli(["-q", "field", field_toml, "--out", str(out), "--force"])
    assert rc == 2 and "my-notes.md" in err and len(err.splitlines()) == 1
    assert _tree(out) == before
    (out / "my-notes.md").unlink()
    assert main(["-q", "field", field_toml, "--out", str(out), "--force"]) == 0  # its own run it replaces


def test_force_refuses_the_current_folder_a_parent_and_home(tmp_path, field_toml, monkeypatch):
    project = tmp_path / "project"
    (project / "src").mkdir(parents=True)
    (project / "src" / "code.py").write_text("print('mine')\n")
    before = _tree(project)
    monkeypatch.chdir(project / "src")
    for target in (".", "..", "/"):
        rc, _, err, _ = run_cli(["-q", "field", field_toml, "--out", target, "--force"])
        assert rc == 2 and "current folder or one of its parents" in err, (target, err)
    home = tmp_path / "home"
    home.mkdir()
    (home / ".bashrc").write_text("# mine\n")
    monkeypatch.setenv("HOME", str(home))
    rc, _, err, _ = run_cli(["-q", "field", field_toml, "--out", str(home), "--force"])
    assert rc == 2 and "home folder" in err
    assert _tree(project) == before and (home / ".bashrc").read_text() == "# mine\n"


def test_force_refuses_a_mount_point(tmp_path, field_toml, monkeypatch):
    target = tmp_path / "mnt"
    target.mkdir()
    real = os.path.ismount
    monkeypatch.setattr(os.path, "ismount", lambda p: Path(p) == target or real(p))
    rc, _, err, _ = run_cli(["-q", "field", field_toml, "--out", str(target), "--force"])
    assert rc == 2 and "mount point" in err


def test_a_failed_final_move_removes_the_staging_folder_and_keeps_the_old_run(tmp_path, field_toml, monkeypatch):
    out = tmp_path / "run"
    assert main(["-q", "field", field_toml, "--out", str(out)]) == 0
    before = _tree(out)
    real = Path.rename

    def rename(self, target):
        if str(self).endswith(".staging"):
            raise OSError(16, "Device or resource busy")
        return real(self, target)

    monkeypatch.setattr(Path, "rename", rename)
    rc, _, err, _ = run_cli(["-q", "field", field_toml, "--out", str(out), "--force"])
    assert rc == 2 and "cannot move the finished run into place" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging, no .old
    assert _tree(out) == before


def test_an_unwritable_out_is_refused_before_the_run(tmp_path, field_toml, monkeypatch):
    import swarmmap.io.rundir as rundir

    monkeypatch.setattr(rundir.os, "access", lambda p, mode: False)
    assert check_contract(["-q", "field", field_toml, "--out", str(tmp_path / "ro" / "x")],
                          out=tmp_path / "ro" / "x", names=("not writable",)) == 2


# ---- 2. the field baseline on any accessible set ----------------------------------------------

@pytest.mark.parametrize("changes", [{"accessible": "side", "k": 5}, {"accessible": "first-k", "k": 3},
                                     {"accessible": "first-k", "k": 1}, {"accessible": "list", "accessible_nodes": [7]},
                                     {"accessible": "first-k", "k": 25}])
def test_the_field_runs_on_collinear_single_and_all_nodes(tmp_path, changes):
    data = base("field")
    data["field"].update(changes)
    out = tmp_path / "run"
    assert check_contract(["-q", "field", _write(tmp_path, "f.toml", data), "--out", str(out)], out=out) == 0
    assert json.loads((out / "summary.json").read_text())["baseline_relative_error"] >= 0


def test_the_baseline_interpolates_along_a_line_and_holds_a_single_reading():
    from swarmmap.field.reconstruct import baseline_interpolation

    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.5, 1.0], [3.0, 1.0]])
    line = np.array([0, 1, 2])
    est = baseline_interpolation(xy, line, np.array([0.0, 1.0, 4.0]))
    np.testing.assert_allclose(est, [0.0, 1.0, 4.0, 0.5, 4.0])  # projected onto the line, ends held
    np.testing.assert_allclose(baseline_interpolation(xy, np.array([3]), np.array([2.5])), 2.5)


def test_measured_readings_of_one_row(tmp_path):
    rows = ["t_s,node,value"] + [f"{t},{n},{1.0 + 0.1 * n}" for t in (0.0, 0.1, 0.2) for n in range(5)]
    (tmp_path / "readings.csv").write_text("\n".join(rows) + "\n")
    data = base("field")
    data["field"].update(readings="readings.csv")
    out = tmp_path / "run"
    assert check_contract(["-q", "field", _write(tmp_path, "f.toml", data), "--out", str(out)], out=out) == 0


# ---- 3-4. sizes and hangs refused up front; values check accepted that crashed ----------------

SIZE_CASES = [
    ("run", "swarm", "dt_s", 1e-300, "swarm.dt_s"),
    ("run", "swarm", "duration_s", 1e12, "swarm.duration_s"),
    ("run", "mapping", "count_significance", 0.0, "mapping.count_significance"),
    ("run", "mapping", "resolution_m", 1e12, "mapping.resolution_m"),
    ("run", "mapping", "resolution_m", 1e-6, "mapping.resolution_m"),
    ("run", "localization", "initial_std_m", 1e-300, "localization.initial_std_m"),
    ("run", "swarm", "sensing_radius_m", 1e-300, "swarm.sensing_radius_m"),
    ("explore", "exploration", "robots", 10**9, "occupancy.resolution_m"),
    ("explore", "occupancy", "resolution_m", 1e-4, "occupancy.resolution_m"),
    ("explore", "exploration", "dt_s", 1e-300, "exploration.dt_s"),
    ("explore", "lidar", "range_max_m", 1e6, "lidar.range_max_m"),
    ("pde", "pde", "macro_grid", 10**6, "pde.macro_grid"),
    ("pde", "pde", "micro_dt_s", 1e-300, "pde.micro_dt_s"),
    ("pde", "pde", "robots", 2**62, "pde.robots"),
    ("explore", "occupancy", "tile_cells", 10**6, "occupancy.tile_cells"),
    ("field", "field", "side", 10**6, "field.side"),
    ("field", "field", "rate_hz", 1e300, "field.rate_hz"),
    ("field", "field", "process_std", 1e300, "field.process_std"),
]


@pytest.mark.parametrize("kind,table,key,value,named", SIZE_CASES)
def test_impossible_sizes_are_refused_by_check_and_by_the_command(tmp_path, kind, table, key, value, named):
    data = base(kind)
    data.setdefault(table, {})[key] = value
    path = _write(tmp_path, "s.toml", data)
    assert check_contract(["scenario", "check", path], names=(named,), limit_s=20) == 2
    out = tmp_path / "out"
    assert check_contract(["-q", kind, path, "--out", str(out)], out=out, names=(named,), limit_s=20) == 2


def test_check_prints_the_estimate_of_every_kind(tmp_path):
    for kind in ("run", "pde", "field", "explore"):
        rc, out, _, _ = run_cli(["scenario", "check", _write(tmp_path, f"{kind}.toml", base(kind))])
        assert rc == 0 and "time steps" in out and "MiB of memory" in out, (kind, out)


def test_a_sweep_of_a_hundred_million_trials_is_refused_at_once(tmp_path):
    (tmp_path / "big.toml").write_text('command = "field"\nscenario = "field-gaussian-grid"\nseeds = 100000000\n'
                                       '[grid]\n"field.k" = [5, 10]\n')
    for args in (["scenario", "check", str(tmp_path / "big.toml")],
                 ["sweep", str(tmp_path / "big.toml"), "--out", str(tmp_path / "sw"), "--workers", "0"]):
        assert check_contract(args, out=tmp_path / "sw", names=("seeds",), limit_s=20) == 2


# ---- 5. nothing accepted wrong -----------------------------------------------------------------

INCONSISTENT = [
    ("explore", "occupancy", {"model": "log-odds", "l_min": 2.0, "l_max": 1.0}, "occupancy.l_min"),
    ("explore", "exploration", {"levy_min_m": 5.0, "levy_max_m": 1.0}, "exploration.levy_min_m"),
    ("explore", "exploration", {"speed_mps": 1e12}, "exploration.speed_mps"),
    ("run", "swarm", {"speed_mps": 1e12}, "swarm.speed_mps"),
    ("pde", "pde", {"speed_mps": 1e12}, "pde.speed_mps"),
    ("explore", "exploration", {"duration_s": 0.1, "dt_s": 0.2}, "exploration.duration_s"),
    ("field", "field", {"duration_s": 0.01, "rate_hz": 10.0}, "field.duration_s"),
]


@pytest.mark.parametrize("kind,table,changes,named", INCONSISTENT)
def test_inconsistent_or_unphysical_keys_are_refused(tmp_path, kind, table, changes, named):
    data = base(kind)
    data[table].update(changes)
    assert check_contract(["scenario", "check", _write(tmp_path, "s.toml", data)], names=(named,)) == 2


def test_a_summary_never_holds_nan_and_numerical_warnings_become_summary_warnings(tmp_path):
    import warnings

    from swarmmap.io.rundir import finish_run, run_directory

    with run_directory(tmp_path / "run") as w:
        with np.errstate(all="warn"):
            np.float64(1.0) / np.float64(0.0)
        warnings.warn("a number went astray", RuntimeWarning)
        finish_run(w, {"swarmmap": "0", "a": float("nan"), "b": {"c": [1.0, float("inf")]}}, title="t")
    text = (tmp_path / "run" / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    s = json.loads(text)
    assert s["a"] is None and s["b"]["c"] == [1.0, None]
    assert any("a, b.c[1]" in w for w in s["warnings"])
    assert any(w.startswith("RuntimeWarning: divide by zero") for w in s["warnings"])
    assert "RuntimeWarning: a number went astray" in s["warnings"]


def _carmen(path: Path, ranges: str) -> None:
    line = f"FLASER 3 {ranges} 1.0 2.0 0.1 1.0 2.0 0.1 100.5 host 100.5\n"
    path.write_text(line + line.replace("100.5", "100.7"))


def test_importers_refuse_what_they_used_to_accept(tmp_path):
    _carmen(tmp_path / "neg.log", "1.0 -2.0 3.0")
    out = tmp_path / "o"
    assert check_contract(["-q", "import", str(tmp_path / "neg.log"), "--out", str(out), "--sigma-m", "0.05"],
                          out=out, names=("range -2",)) == 2
    _carmen(tmp_path / "ok.log", "1.0 2.0 3.0")
    for sigma in ("-1", "0", "nan", "inf", "1e300"):
        assert check_contract(["-q", "import", str(tmp_path / "ok.log"), "--out", str(out), "--sigma-m", sigma],
                              out=out, names=("--sigma-m",)) == 2
    (tmp_path / "h.csv").write_bytes(b"\x8dobot,t,x,y\n0,0.0,1.0,1.0\n")
    assert check_contract(["-q", "import", str(tmp_path / "h.csv"), "--out", str(out), "--sigma-m", "0.05"],
                          out=out, names=("UTF-8",)) == 2
    (tmp_path / "p.csv").write_text("robot,t,x,y\n0,0.0,1.0,1.0\n0.5,0.1,1.0,1.1\n")
    assert check_contract(["-q", "import", str(tmp_path / "p.csv"), "--out", str(out), "--sigma-m", "0.05"],
                          out=out, names=("robot = 0.5",)) == 2


def test_a_bag_import_refuses_a_negative_sigma(tmp_path):
    from swarmmap.errors import LogFormatError
    from swarmmap.io.logs import write_rosbag
    from swarmmap.poselog import PoseLog

    log = PoseLog.from_arrays(robot=np.zeros(3, int), t=np.arange(3.0), x=np.ones(3), y=np.ones(3),
                              cxx=np.full(3, 0.01), cxy=np.zeros(3), cyy=np.full(3, 0.01))
    bag = write_rosbag(tmp_path / "a.bag", log)
    out = tmp_path / "o"
    assert check_contract(["-q", "import", str(bag), "--out", str(out), "--sigma-m", "-1"], out=out,
                          names=("--sigma-m",)) == 2
    with pytest.raises(LogFormatError):
        from swarmmap.io.logs import read_rosbag

        read_rosbag(bag, sigma_m=-1.0)


# ---- 6. user errors are exit 2 and one line; Ctrl-C is 130 ------------------------------------

def test_binary_files_and_bad_addresses_are_user_errors(tmp_path):
    (tmp_path / "bin.toml").write_bytes(bytes(range(256)) * 4)
    assert check_contract(["sweep", str(tmp_path / "bin.toml"), "--out", str(tmp_path / "s")],
                          out=tmp_path / "s", names=("not text",)) == 2
    assert check_contract(["scenario", "check", str(tmp_path / "bin.toml")], names=("not text",)) == 2
    assert check_contract(["sweep", "fig4-11-duration", "--reduced", "--scheduler", "not-an-address", "--out",
                           str(tmp_path / "s")], out=tmp_path / "s", names=("--scheduler",), limit_s=30) == 2


@pytest.fixture(scope="module")
def mapped_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("mapped")
    data = base("run")
    data["swarm"].update(robots=20, duration_s=40.0)
    out = folder / "run"
    assert main(["-q", "run", _write(folder, "s.toml", data), "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("damage", ["evidence", "roadmap", "summary", "same-point"])
def test_plan_on_a_damaged_run_or_a_null_query_is_a_user_error(tmp_path, mapped_run, damage):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(mapped_run, run)
    start, goal = ["0.2", "0.2"], ["1.8", "1.8"]
    if damage == "evidence":
        (run / "evidence.npz").write_bytes((mapped_run / "evidence.npz").read_bytes()[:400])
    elif damage == "roadmap":
        (run / "roadmap.graphml").write_text("<graphml>\n")
    elif damage == "summary":
        (run / "summary.json").write_text('{"a": 1')
    else:
        start = goal = ["1.0", "0.1"]
    names = {"evidence": "evidence.npz", "roadmap": "roadmap.graphml", "summary": "summary.json",
             "same-point": "--goal"}
    clearance = ["--clearance-m", "0"] if damage == "same-point" else []
    assert check_contract(["plan", str(run), "--start", *start, "--goal", *goal, *clearance],
                          names=(names[damage],)) == 2
    assert not (run / "route.geojson").exists()


def test_ctrl_c_exits_130_and_leaves_nothing(tmp_path, field_toml, monkeypatch):
    import swarmmap.pipeline as pipeline

    def interrupted(*_a, **_k):
        raise KeyboardInterrupt

    monkeypatch.setattr(pipeline, "field_run", interrupted)
    rc, _, err, _ = run_cli(["-q", "field", field_toml, "--out", str(tmp_path / "r")])
    assert rc == 130 and "interrupted" in err
    assert not any(tmp_path.iterdir())


def test_a_bad_plot_key_is_refused_before_any_trial(tmp_path):
    (tmp_path / "sw.toml").write_text('command = "field"\nscenario = "field-gaussian-grid"\n[grid]\n'
                                      '"field.k" = [5, 10]\n[[plot]]\nx = "field.kk"\ny = "rmse"\n')
    assert check_contract(["sweep", str(tmp_path / "sw.toml"), "--out", str(tmp_path / "s"), "--workers", "0"],
                          out=tmp_path / "s", names=("plot[0].x",)) == 2


@pytest.mark.parametrize("text", ["image: map.pgm\nresolution: [1\nfoo", "image: map.pgm\n  resolution: 1\n", "\tx",
                                  "\xff\xfe"])
def test_ros_map_yaml_errors_are_one_line(tmp_path, text):
    (tmp_path / "m.yaml").write_bytes(text.encode("latin-1"))
    assert check_contract(["domain", "show", str(tmp_path / "m.yaml"), "--out", str(tmp_path / "m.png")],
                          names=("m.yaml",)) == 2


@pytest.mark.parametrize("args", [["run"], ["run", "demo", "--bogus"], ["--threads", "0", "domains"],
                                  ["map", "--method"], ["nonsense"]])
def test_usage_errors_are_one_line(args):
    assert check_contract(args) == 2


def test_the_console_script_exits_2_on_bad_input_without_a_traceback(tmp_path):
    """The same contract across a process boundary (what a shell sees)."""
    (tmp_path / "s.toml").write_text('[domain]\nbuiltin = "two-obstacles"\n[swarm]\ndt_s = 1e-300\n')
    p = subprocess.run([sys.executable, "-m", "swarmmap.cli", "scenario", "check", str(tmp_path / "s.toml")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and len(p.stderr.splitlines()) == 1 and "swarm.dt_s" in p.stderr
