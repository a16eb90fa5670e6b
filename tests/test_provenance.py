"""Provenance of a run: the resolved scenario, the overrides, versions and a content hash
in every run folder, override-labelled default folders, and ``rerun-from`` reproducing a
run from its folder alone, bit for bit.

References: the run's own inputs (the scenario file, its ``--set`` overrides, the model
file's bytes), the versions the imported modules report (``numpy.__version__``,
``mujoco.__version__``), the MCAP file read with the ``mcap`` library's reader. Series and
KPIs of a re-run are compared exactly (``np.array_equal``, ``==``): the same scenario on
the same code is deterministic, so the tolerance is zero.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

import brakesim
from brakesim import cli, runner
from brakesim.provenance import RESOLVED_FILE
from brakesim.result import Result
from brakesim.scenario import Scenario, load_scenario, scenario_to_dict
from brakesim.vehicle import models_dir

# a short quarter-car ABS stop (slip PID, the Kalman speed estimate) writing no rrd/plots
STOP = {
    "name": "prov_stop",
    "model": "quarter_car",
    "v0_kmh": 30,
    "driver": {"brake": {"profile": "step", "level": 1.0, "start_s": 0.1, "ramp_s": 0.05,
                         "front_torque_nm": 1500}},
    "control": {"kind": "slip_pid", "params": {"setpoint": 0.15}},
    "sim": {"duration_s": 8},
    "outputs": {"rrd": False, "plots": False},
}


def write_stop(folder: Path, **changes) -> Path:
    path = folder / "stop.yaml"
    path.write_text(yaml.safe_dump({**STOP, **changes}))
    return path


def same_series(a, b) -> list[str]:
    """Names of the arrays (at any depth of the dataclasses) that are not exactly equal."""
    bad = []

    def walk(x, y, where):
        if dataclasses.is_dataclass(x):
            for f in dataclasses.fields(x):
                walk(getattr(x, f.name), getattr(y, f.name), f"{where}.{f.name}")
        elif isinstance(x, dict):
            if set(x) != set(y):
                bad.append(where)
            for k in x:
                if k in y:
                    walk(x[k], y[k], f"{where}[{k}]")
        elif isinstance(x, np.ndarray):
            if not np.array_equal(x, y):
                bad.append(where)
        elif x != y and where not in (".wall_time_s",):
            bad.append(where)

    walk(a, b, "")
    return bad


KPI_SKIP = ("run_wall_time_s", "wall_time_s", "provenance", "outputs", "scenario_file")


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """A plain run and a run with --set, both through the command in one folder."""
    work = tmp_path_factory.mktemp("prov")
    path = write_stop(work)
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(work)
        assert cli.main(["run", str(path), "--quiet"]) == 0
        assert cli.main(["run", str(path), "--quiet", "--set", "road.surface=snow"]) == 0
    return work, path


def test_overrides_get_their_own_folder(two_runs):
    """``--set road.surface=snow`` writes ``runs/<name>+road.surface=snow/`` and leaves the
    plain run's folder as it was (its summary still says dry asphalt)."""
    work, _ = two_runs
    plain, snow = work / "runs/prov_stop", work / "runs/prov_stop+road.surface=snow"
    assert sorted(p.name for p in (work / "runs").iterdir()) == [plain.name, snow.name]
    assert yaml.safe_load((plain / RESOLVED_FILE).read_text())["road"]["surface"] == \
        "dry_asphalt"
    assert yaml.safe_load((snow / RESOLVED_FILE).read_text())["road"]["surface"] == "snow"
    assert json.loads((plain / "provenance.json").read_text())["overrides"] == []


def test_out_wins_over_the_override_label(two_runs, tmp_path):
    """With ``--out`` the run goes there whatever its overrides; the label is not used."""
    _, path = two_runs
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(tmp_path)
        assert cli.main(["run", str(path), "--quiet", "--set", "road.surface=wet_asphalt",
                         "--out", "mine"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]
    prov = json.loads((tmp_path / "mine/provenance.json").read_text())
    assert prov["overrides"] == ["road.surface=wet_asphalt"]


def test_run_folder_holds_its_provenance(two_runs):
    """The resolved scenario has every section of :class:`Scenario` with its defaults
    filled in and reads back to the scenario that ran; provenance.json records the
    overrides, the command line, the versions the modules report, the platform and the
    model file's SHA-256; summary.json and the MCAP metadata carry the same record."""
    work, path = two_runs
    snow = work / "runs/prov_stop+road.surface=snow"
    data = yaml.safe_load((snow / RESOLVED_FILE).read_text())
    fields = {f.name for f in dataclasses.fields(Scenario) if f.name not in
              ("source", "actuator_per_wheel", "actuator_per_wheel_keys")}
    assert set(data) == fields
    assert data["sim"]["dt_s"] == 0.001 and data["sim"]["stop_hold_s"] == 0.5  # defaults
    expected = scenario_to_dict(load_scenario(path, ["road.surface=snow"]))
    again = scenario_to_dict(load_scenario(snow / RESOLVED_FILE))
    expected.pop("source"), again.pop("source")
    assert again == expected

    prov = json.loads((snow / "provenance.json").read_text())
    assert prov["overrides"] == ["road.surface=snow"]
    assert "--set road.surface=snow" in prov["command"]
    v = prov["versions"]
    assert v["brakesim"] == brakesim.__version__
    assert v["numpy"] == np.__version__ and v["mujoco"] == mujoco.__version__
    for name in ("control", "rerun-sdk", "mcap", "python"):
        assert v[name] and v[name] != "not installed"
    assert prov["platform"]["system"]
    model = models_dir() / "quarter_car.xml"
    assert prov["inputs"]["model"]["sha256"] == hashlib.sha256(model.read_bytes()).hexdigest()
    assert re.fullmatch(r"sha256:[0-9a-f]{64}", prov["content_hash"])

    assert json.loads((snow / "summary.json").read_text())["provenance"] == prov
    with open(snow / "run.mcap", "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}["brakesim"]
    assert json.loads(meta["provenance"]) == prov
    assert meta["content_hash"] == prov["content_hash"]


def test_content_hash_follows_the_scenario_and_the_file_contents(two_runs, tmp_path):
    """Different surfaces give different hashes; the same scenario and model bytes under
    another file name give the same hash; one byte more in the model file changes it."""
    work, _ = two_runs
    plain = json.loads((work / "runs/prov_stop/provenance.json").read_text())
    snow = json.loads((work / "runs/prov_stop+road.surface=snow/provenance.json").read_text())
    assert plain["content_hash"] != snow["content_hash"]

    def user_model_hash(folder: Path, text: str) -> str:
        folder.mkdir()
        (folder / "car.xml").write_text(text)
        s = load_scenario(write_stop(folder, model="car.xml"))
        return runner.run_scenario(s, folder / "out").summary["provenance"]["content_hash"]

    xml = (models_dir() / "quarter_car.xml").read_text()
    a, b = user_model_hash(tmp_path / "a", xml), user_model_hash(tmp_path / "b", xml)
    c = user_model_hash(tmp_path / "c", xml + "\n")
    assert a == b != c


def test_rerun_from_reproduces_the_run_bit_for_bit(two_runs, tmp_path):
    """A run with --set, re-run from its folder (API) into another folder: every series
    and every KPI equal exactly, the same content hash, ``rerun_of`` naming the folder; the
    command ``rerun-from`` gives the same KPIs."""
    _, path = two_runs
    s = load_scenario(path, ["road.surface=snow", "v0_kmh=35"])
    first = runner.run_scenario(s, tmp_path / "first", progress=False,
                                overrides=["road.surface=snow", "v0_kmh=35"])
    assert first.summary["status"] == "ok", first.summary["message"]
    again = runner.rerun_from(tmp_path / "first", tmp_path / "again", progress=False)
    assert same_series(first.result, again.result) == []
    kpis = {k: v for k, v in first.summary.items() if k not in KPI_SKIP}
    assert {k: v for k, v in again.summary.items() if k not in KPI_SKIP} == kpis
    prov = again.summary["provenance"]
    assert prov["content_hash"] == first.summary["provenance"]["content_hash"]
    assert prov["rerun_of"]["folder"] == str(tmp_path / "first")
    assert prov["rerun_of"]["overrides"] == ["road.surface=snow", "v0_kmh=35"]
    assert same_series(first.result, Result.load(tmp_path / "again")) == []

    assert cli.main(["rerun-from", str(tmp_path / "first"), "--out", str(tmp_path / "cli"),
                     "--quiet"]) == 0
    cli_summary = json.loads((tmp_path / "cli/summary.json").read_text())
    assert {k: v for k, v in cli_summary.items() if k not in KPI_SKIP} == json.loads(
        json.dumps(kpis))


def test_rerun_needs_only_the_folder_and_warns_on_changes(tmp_path, capsys):
    """A user's model file is copied into ``inputs/``: with the original deleted the folder
    still re-runs, to the same series. A changed copy, or another recorded brakesim
    version, is named in a warning on stderr."""
    src = tmp_path / "src"
    src.mkdir()
    shutil.copyfile(models_dir() / "quarter_car.xml", src / "car.xml")
    s = load_scenario(write_stop(src, model="car.xml"))
    first = runner.run_scenario(s, tmp_path / "run", progress=False)
    shutil.rmtree(src)
    assert (tmp_path / "run/inputs/car.xml").is_file()
    assert yaml.safe_load((tmp_path / "run" / RESOLVED_FILE).read_text())["model"] == \
        "inputs/car.xml"
    again = runner.rerun_from(tmp_path / "run", tmp_path / "again", progress=False)
    assert same_series(first.result, again.result) == []
    assert "warning" not in capsys.readouterr().err

    prov_path = tmp_path / "run/provenance.json"
    prov = json.loads(prov_path.read_text())
    prov["versions"]["brakesim"] = "0.0.1"
    prov_path.write_text(json.dumps(prov))
    with open(tmp_path / "run/inputs/car.xml", "a") as f:
        f.write("\n<!-- changed -->\n")
    runner.rerun_from(tmp_path / "run", tmp_path / "changed", progress=False)
    err = capsys.readouterr().err
    assert "brakesim 0.0.1" in err and brakesim.__version__ in err
    assert "model file" in err and "not the same run" in err


def test_rerun_from_a_folder_without_provenance_is_bad_input(tmp_path, capsys):
    """A folder that is no run folder: exit 2 and a message naming it, no traceback."""
    assert cli.main(["rerun-from", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path) in err and "provenance.json" in err and "Traceback" not in err


def test_default_out_names_the_overrides():
    """Plain: ``runs/<name>``; overrides joined with ``+``, characters outside
    ``[A-Za-z0-9._=+,-]`` replaced by ``_``; ``name=`` is no label; longer than 80
    characters: ``<name>-<8 hex digits>``, different for different overrides."""
    s = Scenario(name="dry_100kmh")
    assert runner.default_out(s) == Path("runs/dry_100kmh")
    assert runner.default_out(s, ["road.surface=snow"]) == Path(
        "runs/dry_100kmh+road.surface=snow")
    assert runner.default_out(s, ["road.right=wet asphalt/x", "name=x"]) == Path(
        "runs/dry_100kmh+road.right=wet_asphalt_x")
    long_a = runner.default_out(s, [f"sensors.noise_{k}=0.1" for k in range(8)])
    long_b = runner.default_out(s, [f"sensors.noise_{k}=0.2" for k in range(8)])
    assert re.fullmatch(r"dry_100kmh-[0-9a-f]{8}", long_a.name)
    assert long_a != long_b
