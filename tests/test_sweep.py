"""Parameter sweeps: exact over workers, resumable, failures recorded, bad input refused."""
import json

import pyarrow.parquet as pq
import pytest

from swarmmap.cli import main

BASE = """name = "tiny"
seed = 1
[domain]
builtin = "one-obstacle"
[swarm]
robots = 10
duration_s = 10.0
[mapping]
methods = ["metric"]
"""
SWEEP = """command = "run"
scenario = "base.toml"
seeds = 2
seed = 5
[grid]
"swarm.robots" = [10, 20]
"""
TIMING = ("wall_s", "worker", "summary.elapsed_s", "summary.simulation.wall_s", "summary.simulation.robot_steps_per_s",
          "summary.evidence.seconds")


@pytest.fixture
def sweep_file(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(SWEEP)
    return tmp_path / "s.toml"


def _rows(out):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in pq.read_table(out / "results.parquet").to_pylist()]


def test_trials_and_seeds_depend_only_on_the_parameters(sweep_file):
    from swarmmap.sweep import load_sweep, trials

    t = trials(load_sweep(sweep_file))
    assert len(t) == 4 and len({x.id for x in t}) == 4 and len({x.seed for x in t}) == 4
    other = sweep_file.with_name("o.toml")
    other.write_text(SWEEP.replace("[10, 20]", "[20, 10, 30]"))
    again = {x.id: x.seed for x in trials(load_sweep(other))}
    assert all(again[x.id] == x.seed for x in t)  # the same point keeps its id and seed in another sweep


def test_two_dask_workers_give_the_serial_rows_and_a_rerun_skips(sweep_file, tmp_path):
    assert main(["-q", "sweep", str(sweep_file), "--out", str(tmp_path / "serial"), "--workers", "0"]) == 0
    assert main(["-q", "sweep", str(sweep_file), "--out", str(tmp_path / "dask"), "--workers", "2"]) == 0
    serial, dask = _rows(tmp_path / "serial"), _rows(tmp_path / "dask")
    assert len(serial) == 4 and serial == dask
    assert all(r["status"] == "ok" and r["summary.metric.mae"] >= 0 for r in serial)
    s = json.loads((tmp_path / "dask" / "summary.json").read_text())
    assert (s["trials"], s["completed"], s["failed"]) == (4, 4, 0)
    report = (tmp_path / "dask" / "report.html").read_text()  # no [[plot]]: the headline number against N
    assert "figures/plot1_metric_mae.png" in report and (tmp_path / "dask" / "figures" / "plot1_metric_mae.png").is_file()
    # the same plot interactive: a point per trial, a click opening the trial's record
    assert "<h3>plot 1: metric.mae</h3>" in report and "trials/@trial.json" in report
    assert all(f'"{r["trial"]}"' in report and (tmp_path / "dask" / "trials" / f'{r["trial"]}.json').is_file()
               for r in dask)
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "serial" / "trials").iterdir()}
    assert main(["-q", "sweep", str(sweep_file), "--out", str(tmp_path / "serial"), "--workers", "0"]) == 0
    assert stamps == {p.name: p.stat().st_mtime_ns for p in (tmp_path / "serial" / "trials").iterdir()}


def test_a_failing_trial_is_recorded_and_the_others_complete(sweep_file, tmp_path, monkeypatch):
    import swarmmap.pipeline as pipeline

    real = pipeline.run_scenario

    def flaky(sc, writer, **kw):
        if sc.swarm.robots == 20:
            raise RuntimeError("the simulator broke")
        return real(sc, writer, **kw)

    monkeypatch.setattr(pipeline, "run_scenario", flaky)
    out = tmp_path / "out"
    assert main(["-q", "sweep", str(sweep_file), "--out", str(out), "--workers", "0"]) == 0
    rows = _rows(out)
    assert [r["status"] for r in rows] == ["ok", "ok", "failed", "failed"]
    assert rows[2]["error"] == "RuntimeError: the simulator broke"
    monkeypatch.setattr(pipeline, "run_scenario", real)
    assert main(["-q", "sweep", str(sweep_file), "--out", str(out), "--workers", "0", "--retry-failed"]) == 0
    assert [r["status"] for r in _rows(out)] == ["ok"] * 4


@pytest.mark.parametrize("text, says", [
    ('"swarm.robot" = [10]', "did you mean 'swarm.robots'"),
    ('"swarm.robots" = []', "non-empty list"),
    ('"swarm.robots" = ["many"]', "swarm.robots"),
])
def test_bad_grids_are_refused_naming_the_key(sweep_file, tmp_path, capsys, text, says):
    sweep_file.write_text(SWEEP.split("[grid]")[0] + "[grid]\n" + text + "\n")
    out = tmp_path / "out"
    assert main(["-q", "sweep", str(sweep_file), "--out", str(out), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1 and not out.exists()


def test_the_reduced_sweep_is_a_subset_of_the_full_one_with_the_same_seeds(sweep_file):
    from swarmmap.sweep import load_sweep, trials

    sweep_file.write_text(SWEEP.replace("[10, 20]", "[10, 20, 30]") + '[reduced]\nseeds = 1\n[reduced.grid]\n"swarm.robots" = [30]\n')
    full = {t.id: t.seed for t in trials(load_sweep(sweep_file))}
    small = trials(load_sweep(sweep_file, reduced=True))
    assert len(full) == 6 and [t.params for t in small] == [{"swarm.robots": 30}]
    assert full[small[0].id] == small[0].seed


@pytest.mark.parametrize("extra, says", [
    ('[reduced]\nseed = 3\n', "reduced.seed: unknown key"),
    ('[reduced.grid]\n"swarm.speed_mps" = [0.1]\n', "not in the sweep's [grid]"),
    ('[reduced]\n[[plot]]\nx = "swarm.robots"\ny = "metric.mae"\nstat = "mode"\n', "plot[0].stat = 'mode'"),
    ('[reduced]\n[[plot]]\nx = "swarm.robots"\n', "plot[0].y"),
])
def test_bad_reduced_and_plot_tables_are_refused(sweep_file, tmp_path, capsys, extra, says):
    sweep_file.write_text(SWEEP + extra)
    out = tmp_path / "out"
    assert main(["-q", "sweep", str(sweep_file), "--out", str(out), "--workers", "0", "--reduced"]) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1 and not out.exists()


def test_curves_are_kept_and_plotted_point_by_point():
    import numpy as np

    from swarmmap.io.tables import flatten
    from swarmmap.viz import sweep_figure

    flat = flatten({"explore": {"series": {"t_s": [0, 10, 20], "entropy_bits": [9.0, 5.0, 1.0]}, "ok": True},
                    "names": ["a", "b"]})
    assert flat == {"explore.series.t_s": [0, 10, 20], "explore.series.entropy_bits": [9.0, 5.0, 1.0], "explore.ok": True}
    rng = np.random.default_rng(3)
    curves = rng.random((5, 3))
    rows = [{"param.s": "levy", "summary.t": [0.0, 1.0, 2.0], "summary.e": list(c)} for c in curves]
    fig = sweep_figure(rows, x="summary.t", y="summary.e", hue="param.s", stat="median-iqr")
    line = fig.axes[0].lines[0]
    assert np.allclose(line.get_xdata(), [0, 1, 2]) and np.allclose(line.get_ydata(), np.median(curves, axis=0))


def test_unknown_command_and_unreachable_scheduler(sweep_file, tmp_path, capsys):
    sweep_file.write_text(SWEEP.replace('command = "run"', 'command = "fly"'))
    assert main(["-q", "sweep", str(sweep_file), "--out", str(tmp_path / "a")]) == 2
    assert "command = 'fly'" in capsys.readouterr().err
    sweep_file.write_text(SWEEP)
    assert main(["-q", "sweep", str(sweep_file), "--out", str(tmp_path / "b"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert "--scheduler" in err and err.count("\n") == 1 and not (tmp_path / "b").exists()


@pytest.fixture
def cluster(tmp_path):
    """A Dask scheduler and two single-thread workers started as separate processes."""
    import socket
    import subprocess
    import sys
    import time

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    log = open(tmp_path / "cluster.log", "w")
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--dashboard-address", ":0"], stdout=log, stderr=log)]
    time.sleep(2.0)
    procs += [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                "--nworkers", "1"], stdout=log, stderr=log) for _ in range(2)]
    from dask.distributed import Client

    with Client(address, timeout="30s") as c:
        c.wait_for_workers(2, timeout=30)
    yield address, procs
    for p in procs:
        p.kill()
        p.wait()
    log.close()


@pytest.mark.slow
def test_a_sweep_on_a_separately_started_cluster_survives_a_killed_worker(sweep_file, tmp_path, cluster):
    import threading
    import time

    address, procs = cluster
    sweep_file.write_text(SWEEP.replace("seeds = 2", "seeds = 4"))
    out = tmp_path / "out"
    result = {}
    run = threading.Thread(target=lambda: result.update(rc=main(["-q", "sweep", str(sweep_file), "--out", str(out),
                                                                 "--scheduler", address])))
    run.start()
    time.sleep(3.0)
    procs[1].kill()  # a worker dies mid-sweep: Dask retries its trial on the other
    run.join(timeout=240)
    assert result["rc"] == 0
    rows = _rows(out)
    assert len(rows) == 8 and len({r["trial"] for r in rows}) == 8 and all(r["status"] == "ok" for r in rows)
    assert main(["-q", "sweep", str(sweep_file), "--out", str(tmp_path / "serial"), "--workers", "0"]) == 0
    assert rows == _rows(tmp_path / "serial")
    assert main(["-q", "sweep", "plot", str(out), "--x", "swarm.robots", "--y", "metric.mae"]) == 0
    assert (out / "figures" / "metric.mae_vs_swarm.robots.png").stat().st_size > 1000


def test_builtin_sweeps_are_the_thesis_studies(capsys):
    from swarmmap.sweep import builtin_sweeps, load_sweep, trials

    names = builtin_sweeps()
    assert {"fig4-11-duration", "fig4-12-robots", "fig6-9-robots", "fig6-10-duration"} <= set(names)
    sizes = {n: len(trials(load_sweep(n))) for n in names}
    assert sizes["fig4-11-duration"] == 4 * 11 * 10 and sizes["fig6-9-robots"] == 5 * 5 * 10
    assert sizes["fig6-12-domains"] == 5 * 20 and sizes["fig7-8-strategies"] == 2 * 3 * 10
    for n in names:  # every built-in has a reduced form for make reproduce, and plots for its report
        assert load_sweep(n).plots and 0 < len(trials(load_sweep(n, reduced=True))) < sizes[n]
    assert main(["sweep", "list"]) == 0 and "fig6-10-duration" in capsys.readouterr().out
    assert main(["sweep", "show", "fig6-9-robots"]) == 0 and '"swarm.robots" = [20, 30, 40, 50, 60]' in capsys.readouterr().out
