"""The fuzz suite: Hypothesis draws scenario mutations of all four kinds, damaged logs and damaged
run directories, and asserts the input contract of :mod:`fuzzing` on each.

``make test`` runs a small fast profile (checks of many mutations, runs of a few); the ``slow``
tests (``make test-all``) run at least 2,000 mutations, each through ``scenario check`` and, where
it is accepted, through its command. ``studies/fuzz_campaign.py`` runs every mutation in turn
and prints the counts of docs/accuracy.md.
"""
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzing import KINDS, affordable, base, check_contract, keys, mutate, toml_text, values_for
from swarmmap.cli import main

_KEYS = {kind: keys(cls) for kind, cls in KINDS.items()}


@st.composite
def mutations(draw):
    """(kind, key, value): one key of a small base scenario set to an odd value."""
    kind = draw(st.sampled_from(sorted(KINDS)))
    key, tp = draw(st.sampled_from(_KEYS[kind]))
    return kind, key, draw(st.sampled_from(values_for(tp)))


def _mutated(folder: Path, kind: str, key: str, value) -> str:
    path = folder / "s.toml"
    path.write_text(toml_text(mutate(base(kind), key, value)))
    return str(path)


def _names(key: str) -> tuple[str, ...]:
    return key.split(".")[-1], key.split(".")[0]


def _check_then_run(kind: str, key: str, value, *, run: bool) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = _mutated(Path(tmp), kind, key, value)
        rc = check_contract(["-q", "scenario", "check", path], names=_names(key), limit_s=60)
        if rc == 0 and run and affordable(kind, path):
            out = Path(tmp) / "out"
            check_contract(["-q", kind, path, "--out", str(out)], out=out, names=_names(key), limit_s=120)


@settings(max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(mutations())
def test_every_mutation_is_checked_to_the_contract(case):
    _check_then_run(*case, run=False)


@settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(mutations())
def test_a_few_mutations_run_to_the_contract(case):
    _check_then_run(*case, run=True)


@pytest.mark.slow
@settings(max_examples=2000, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
@given(mutations())
def test_two_thousand_mutations_run_to_the_contract(case):
    _check_then_run(*case, run=True)


# ---- damaged logs -------------------------------------------------------------------------------

def _carmen_text(n: int = 6) -> bytes:
    lines = [f"FLASER 4 1.0 2.0 3.0 81.83 {0.1 * k:.2f} 0.5 0.0 {0.1 * k:.2f} 0.5 0.0 {100 + 0.2 * k:.1f} h "
             f"{100 + 0.2 * k:.1f}\n" for k in range(n)]
    return ("# a CARMEN log\n" + "".join(lines)).encode()


def _csv_text(n: int = 6) -> bytes:
    return ("robot,t,x,y\n" + "".join(f"{k % 2},{0.1 * k:.1f},{0.2 * k:.1f},1.0\n" for k in range(n))).encode()


LOGS = {"carmen": ("log.log", _carmen_text), "csv": ("poses.csv", _csv_text)}


@st.composite
def damaged_logs(draw):
    """(file name, bytes): a small valid log of a format, truncated, with bytes flipped or a token
    replaced by NaN, a negative or a huge number."""
    fmt = draw(st.sampled_from(sorted(LOGS)))
    name, make = LOGS[fmt]
    data = bytearray(make())
    how = draw(st.sampled_from(["truncate", "flip", "token"]))
    if how == "truncate":
        data = data[:draw(st.integers(0, len(data)))]
    elif how == "flip":
        for _ in range(draw(st.integers(1, 4))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    else:
        tokens = data.decode().replace(",", " , ").split(" ")
        k = draw(st.integers(0, len(tokens) - 1))
        tokens[k] = draw(st.sampled_from(["nan", "-1", "1e400", "inf", "", "x", "0.5"]))
        data = bytearray(" ".join(tokens).replace(" , ", ",").encode())
    return name, bytes(data)


def _import_contract(name: str, data: bytes, sigma: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / name
        log.write_bytes(data)
        out = Path(tmp) / "run"
        check_contract(["-q", "import", str(log), "--out", str(out), "--sigma-m", sigma], out=out, limit_s=60)


@settings(max_examples=80, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(damaged_logs(), st.sampled_from(["0.05", "-1", "0", "nan", "1e300"]))
def test_damaged_logs_are_imported_or_refused(log, sigma):
    _import_contract(*log, sigma)


@pytest.mark.slow
@settings(max_examples=600, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
@given(damaged_logs(), st.sampled_from(["0.05", "-1", "0", "nan", "1e300"]))
def test_many_damaged_logs_are_imported_or_refused(log, sigma):
    _import_contract(*log, sigma)


# ---- damaged run directories --------------------------------------------------------------------

@pytest.fixture(scope="module")
def mapped_run(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("fuzz-run")
    data = base("run")
    data["swarm"].update(robots=20, duration_s=40.0)
    (folder / "s.toml").write_text(toml_text(data))
    assert main(["-q", "run", str(folder / "s.toml"), "--out", str(folder / "run")]) == 0
    return folder / "run"


RUN_FILES = ["evidence.npz", "roadmap.graphml", "summary.json", "scenario.toml", "poses.parquet"]


@st.composite
def damages(draw):
    """(file, how, where): a file of a run truncated, flipped at a byte or removed."""
    return (draw(st.sampled_from(RUN_FILES)), draw(st.sampled_from(["truncate", "flip", "remove", "empty"])),
            draw(st.floats(0.0, 1.0)))


@settings(max_examples=40, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(damages(), st.sampled_from(["plan", "map"]))
def test_damaged_run_directories_are_used_or_refused(mapped_run, damage, command):
    name, how, where = damage
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        shutil.copytree(mapped_run, run)
        path = run / name
        data = bytearray(path.read_bytes())
        cut = int(where * (len(data) - 1))
        if how == "truncate":
            path.write_bytes(data[:cut])
        elif how == "flip":
            data[cut] ^= 0xFF
            path.write_bytes(data)
        elif how == "remove":
            path.unlink()
        else:
            path.write_bytes(b"")
        if command == "plan":
            check_contract(["plan", str(run), "--start", "0.2", "0.2", "--goal", "1.8", "1.8"], limit_s=60)
        else:
            check_contract(["-q", "map", str(run), "--out", str(Path(tmp) / "new")], out=Path(tmp) / "new",
                           limit_s=120)
