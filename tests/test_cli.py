import json
import re
from pathlib import Path

import pytest

from swarmmap.cli import cli, main

GOOD = """seed = 3
[domain]
builtin = "one-obstacle"
[swarm]
robots = 10
duration_s = 5.0
[localization]
model = "exact"
[mapping]
resolution_m = 0.05
"""

# (edit to the good scenario, key that the one-line message must name)
BAD = [
    ("[swam]\nrobots = 3\n", "swam"),
    (GOOD.replace("robots = 10", "robot = 10"), "swarm.robot"),
    (GOOD.replace("robots = 10", 'robots = "ten"'), "swarm.robots"),
    (GOOD.replace("robots = 10", "robots = -3"), "swarm.robots"),
    (GOOD.replace("duration_s = 5.0", "duration_s = 0.0"), "swarm.duration_s"),
    (GOOD.replace('model = "exact"', 'model = "gps"'), "localization.model"),
    (GOOD.replace('builtin = "one-obstacle"', 'builtin = "moon"'), "domain.builtin"),
    (GOOD.replace('builtin = "one-obstacle"', 'builtin = "empty"\nimage = "x.png"'), "domain"),
    (GOOD.replace('builtin = "one-obstacle"', 'ros_map = "nowhere.yaml"'), "domain.ros_map"),
    (GOOD.replace('builtin = "one-obstacle"', "size_m = [2.0, 2.0]\nobstacles = [[[0.1, 0.1], [0.5, 0.5]]]"),
     "obstacles[0]"),
    (GOOD.replace("resolution_m = 0.05", "resolution_m = -0.1"), "mapping.resolution_m"),
    (GOOD.replace("seed = 3", "seed = 1.5"), "seed"),
    (GOOD.replace('builtin = "one-obstacle"', "size_m = [2.0]"), "domain.size_m"),
    (GOOD.replace('builtin = "one-obstacle"', "size_m = [2.0, 2.0]\ncircles = [[5.0, 1.0, 0.2]]"), "circles[0]"),
    (GOOD.replace('builtin = "one-obstacle"', 'image = "plan.png"'), "domain.image"),
    (GOOD.replace("[domain]", "[domain]\norigin_m = [1.0, 1.0]"), "domain.origin_m"),
    (GOOD.replace("duration_s = 5.0", "duration_s = 5.0\nrecord_every_s = 0.5"), "swarm.record_every_s"),
    (GOOD.replace('model = "exact"', 'model = "rssi"').replace("[domain]", "[domain]\ntransmitters = [{position_m = [1.0, 1.0]}, {position_m = [3.0, -1.0]}]"),
     "domain.transmitters[0]"),
    ("seed = 3\n[domain\n", "not valid TOML"),
    (GOOD.replace("resolution_m = 0.05", 'resolution_m = 0.05\ncount_rule = "majority"'), "mapping.count_rule"),
    (GOOD.replace("resolution_m = 0.05", "resolution_m = 0.05\ncount_min_persistence = 1.5"),
     "mapping.count_min_persistence"),
]


@pytest.mark.parametrize("text, key", BAD, ids=[k for _, k in BAD])
def test_bad_scenario_exit_2_names_key(tmp_path, capsys, text, key):
    from PIL import Image
    import numpy as np

    Image.fromarray(np.full((4, 4), 255, np.uint8)).save(tmp_path / "plan.png")
    (tmp_path / "bad.toml").write_text(text)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["scenario", "check", str(tmp_path / "bad.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert key in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_good_scenario_check_prints_resolved(tmp_path, capsys):
    (tmp_path / "good.toml").write_text(GOOD)
    assert main(["scenario", "check", str(tmp_path / "good.toml")]) == 0
    out = capsys.readouterr().out
    assert "valid" in out and "robots = 10" in out and "seed = 3" in out


def test_demo_end_to_end(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["--quiet", "demo", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    visited = summary["truth"].pop("visited")
    assert summary["truth"] == {"betti0": 1, "betti1": 2}
    assert (visited["betti0"], visited["betti1"]) == (1, 2)  # 50 robots for 160 s cross every gap
    # the barcode counts the two obstacles, and the segmentation finds them
    assert (summary["topology"]["betti0"], summary["topology"]["betti1"]) == (1, 2)
    assert summary["segmentation"]["obstacles"] == 2 and summary["metric"]["mae"] < 0.03
    assert summary["seed"] == 7
    documented = (Path(__file__).resolve().parents[1] / "docs" / "outputs.md").read_text()
    for section, value in summary.items():  # docs/outputs.md names every key of summary.json
        for key in ([f"{section}.{k}" for k in value] if isinstance(value, dict) else [section]):
            assert f"`{key}`" in documented, key
    assert (out / "figures" / "domain.png").stat().st_size > 1000
    html = (out / "report.html").read_text()
    assert "figures/domain.png" in html and "truth.betti1" in html
    assert 'builtin = "two-obstacles"' in (out / "scenario.toml").read_text()
    # a second run into the non-empty folder is refused (exit 2) unless --force
    assert main(["--quiet", "demo", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["--quiet", "demo", "--out", str(out), "--force"]) == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left over


def test_failed_run_leaves_nothing(tmp_path, monkeypatch):
    from swarmmap.io import report

    def boom(*a, **k):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(report, "render_report", boom)
    out = tmp_path / "run"
    assert main(["--quiet", "demo", "--out", str(out)]) == 1
    assert list(tmp_path.iterdir()) == []


def test_domains_json(capsys):
    assert main(["domains", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    by_name = {r["name"]: r for r in rows}
    assert by_name["two-obstacles"]["betti1"] == 2 and by_name["complex-20m"]["size_m"] == [20.0, 20.0]


def test_domain_show(tmp_path, capsys):
    png = tmp_path / "d.png"
    assert main(["domain", "show", "three-obstacles", "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "betti1=3" in capsys.readouterr().out
    assert main(["domain", "show", "nowhere", "--out", str(tmp_path / "e.png")]) == 2
    assert not (tmp_path / "e.png").exists()


def test_domain_show_ros_map(tmp_path, shared_data, capsys):
    png = tmp_path / "depot.png"
    yaml_path = shared_data / "ros_maps" / "nav2_depot" / "depot.yaml"
    assert main(["domain", "show", str(yaml_path), "--out", str(png)]) == 0
    assert "[0, 30.2] x [0, 15.35] m" in capsys.readouterr().out


def _commands(group, prefix=()):
    import click

    for name, cmd in group.commands.items():
        yield prefix + (name,), cmd
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, prefix + (name,))


@pytest.mark.parametrize("path", [()] + [p for p, _ in _commands(cli)], ids=lambda p: " ".join(p) or "swarmmap")
def test_every_help_has_example(capsys, path):
    assert main([*path, "--help"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"Examples?:\s*\n\s+swarmmap ", out)


def test_simulate_with_animation(tmp_path):
    (tmp_path / "s.toml").write_text(GOOD.replace("duration_s = 5.0", "duration_s = 8.0"))
    out = tmp_path / "sim"
    assert main(["--quiet", "simulate", str(tmp_path / "s.toml"), "--out", str(out), "--animate", "--seed", "4"]) == 0
    s = json.loads((out / "summary.json").read_text())["simulation"]
    assert {"robots", "samples", "duration_s", "mean_error_m", "max_error_m", "mean_nees", "final_mean_sigma_m"} <= set(s)
    assert s["robots"] == 10 and s["samples"] == 10 * 21  # t = 0 and every 0.4 s up to 8 s
    assert (out / "figures" / "swarm.gif").read_bytes()[:6] == b"GIF89a"
    assert (out / "figures" / "trajectories.png").is_file()
    assert 'seed = 4' in (out / "scenario.toml").read_text()
    assert main(["--quiet", "simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "x"), "--seed", "-1"]) == 2
    assert not (tmp_path / "x").exists()


def test_command_families_are_real_subcommands(capsys):
    """Each subcommand has only its own options; the group's default keeps the short form."""
    from swarmmap.cli.base import DefaultGroup

    assert main(["map", "occupancy", "--help"]) == 0
    assert "--resolution-m" in capsys.readouterr().out
    assert main(["map", "evidence", "--help"]) == 0
    assert "--resolution-m" not in capsys.readouterr().out
    assert main(["sweep", "show", "fig6-9-robots"]) == 0
    assert 'command = "run"' in capsys.readouterr().out
    assert main(["sweep", "list"]) == 0
    assert "fig6-9-robots" in capsys.readouterr().out
    assert main(["sweep", "plot", "--help"]) == 0 and "--workers" not in capsys.readouterr().out
    groups = {name: cmd.default for name, cmd in cli.commands.items() if isinstance(cmd, DefaultGroup)}
    assert groups == {"map": "evidence", "field": "run", "sweep": "run"}


def test_map_occupancy_is_its_own_command(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    assert main(["map", str(tmp_path / "run"), "--method", "occupancy"]) == 2
    assert "swarmmap map occupancy RUN_DIR" in capsys.readouterr().err
