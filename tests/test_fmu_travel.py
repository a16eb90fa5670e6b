"""FMU controllers that travel: an FMU run's folder reproduces it (``inputs/``, the FMU's
facts in ``provenance.json``, ``rerun-from`` with the original file gone), sweeps of an FMU
scenario (run ids over the FMU's bytes, resume after the file is replaced), and
``--controller FILE`` for ``brakesim compare`` and ``certify``.

The FMU is the example's (``examples/fmu/build.py``: the C twin of ``slip_pid`` from
``tests/data/fmu``, built with gcc), and its controller file ``slip_pid_fmu.yaml``.

References: the FMU's own bytes (``hashlib``) and its ``modelDescription.xml`` read here
with ``zipfile`` and ``ElementTree``; a re-run is compared exactly with the run (the same
scenario and FMU on the same code are deterministic: tolerance zero); the built-in
``slip_pid`` run compiled, for the FMU's stop, with the tolerance of ``tests/test_fmu.py``
(stopping distance within 0.5 %).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import shutil
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
import yaml

pytest.importorskip("fmpy")

from fmu_build import TWIN_LAW, build_fmu, can_build  # noqa: E402
from test_provenance import KPI_SKIP, same_series  # noqa: E402

from brakesim import cli, provenance, runner  # noqa: E402
from brakesim.provenance import RESOLVED_FILE  # noqa: E402
from brakesim.result import Result  # noqa: E402
from brakesim.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def _example():
    """The example's build module (``examples/fmu/build.py``)."""
    spec = importlib.util.spec_from_file_location("fmu_example_build",
                                                  ROOT / "examples" / "fmu" / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def example(tmp_path_factory) -> tuple[Path, Path]:
    """(FMU, controller file) written by the example's script, and an FMI 3.0 build of the
    same C (other bytes, the same law)."""
    if not can_build():
        pytest.skip("building the example FMU needs gcc on Linux")
    out = tmp_path_factory.mktemp("example")
    assert _example().main(["--out", str(out)]) == 0
    build_fmu("slip_pid", out, "3.0")
    return out / "slip_pid2.fmu", out / "slip_pid_fmu.yaml"


def _fmu_block(controller_file: Path, path: str) -> dict:
    """The controller file's ``control:`` block with the FMU at ``path``."""
    block = yaml.safe_load(controller_file.read_text())["control"]
    block["params"]["path"] = path
    return block


def _write_stop(folder: Path, block: dict, **changes) -> Path:
    """A short quarter-car ABS stop (30 km/h, dry) with the controller ``block``."""
    folder.mkdir(parents=True, exist_ok=True)
    stop = {"name": "fmu_stop", "model": "quarter_car", "v0_kmh": 30,
            "driver": {"brake": {"profile": "step", "level": 1.0, "start_s": 0.1,
                                 "ramp_s": 0.05, "front_torque_nm": 1500}},
            "control": block, "sim": {"duration_s": 5},
            "outputs": {"rrd": False, "plots": False}, **changes}
    path = folder / "stop.yaml"
    path.write_text(yaml.safe_dump(stop, sort_keys=False))
    return path


def _description(fmu: Path) -> ET.Element:
    with zipfile.ZipFile(fmu) as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


# ---------------------------------------------------------------- provenance, rerun-from
def test_fmu_run_reruns_from_its_folder_alone(example, tmp_path, capsys):
    """``brakesim run`` of an FMU stop copies the .fmu into ``inputs/``, the resolved
    scenario names the copy, ``provenance.json`` records its SHA-256 and what its
    modelDescription.xml says; with the original FMU (and its scenario folder) deleted,
    ``rerun_from`` (API) gives every series exactly, and ``brakesim rerun-from`` the same
    KPIs and content hash, without a warning."""
    fmu, controller = example
    src = tmp_path / "src"
    src.mkdir()
    shutil.copyfile(fmu, src / "abs.fmu")
    path = _write_stop(src, _fmu_block(controller, "abs.fmu"))
    run = tmp_path / "run"
    assert cli.main(["run", str(path), "--out", str(run), "--quiet"]) == 0
    first = Result.load(run)
    assert first.status == "ok"
    assert (run / "inputs/abs.fmu").read_bytes() == fmu.read_bytes()
    resolved = yaml.safe_load((run / RESOLVED_FILE).read_text())
    assert resolved["control"]["params"]["path"] == "inputs/abs.fmu"
    prov = json.loads((run / "provenance.json").read_text())
    rec, md = prov["inputs"]["fmu"], _description(fmu)
    assert rec["sha256"] == hashlib.sha256(fmu.read_bytes()).hexdigest()
    assert rec["stored_as"] == "inputs/abs.fmu" and rec["shipped"] is False
    assert rec["fmi_version"] == md.get("fmiVersion") == "2.0"
    assert rec["guid"] == md.get("guid") and rec["generation_tool"] == md.get("generationTool")
    assert rec["model_identifier"] == md.find("CoSimulation").get("modelIdentifier")
    summary = json.loads((run / "summary.json").read_text())
    capsys.readouterr()

    shutil.rmtree(src)
    again = runner.rerun_from(run, tmp_path / "again", progress=False)
    assert same_series(first, again.result) == []
    assert again.summary["provenance"]["content_hash"] == prov["content_hash"]
    assert cli.main(["rerun-from", str(run), "--out", str(tmp_path / "cli"), "--quiet"]) == 0
    assert "warning" not in capsys.readouterr().err
    by_cli = json.loads((tmp_path / "cli/summary.json").read_text())
    assert by_cli["provenance"]["content_hash"] == prov["content_hash"]
    assert {k: v for k, v in by_cli.items() if k not in KPI_SKIP} == \
        {k: v for k, v in summary.items() if k not in KPI_SKIP}


def test_content_hash_covers_the_fmu_bytes(example, tmp_path):
    """The same scenario with the same FMU bytes in another folder: the same content hash;
    another FMU (the FMI 3.0 build of the same C) under the same name: another hash."""
    fmu, controller = example

    def hash_with(folder: Path, source: Path) -> str:
        folder.mkdir()
        shutil.copyfile(source, folder / "abs.fmu")
        s = load_scenario(_write_stop(folder, _fmu_block(controller, "abs.fmu")))
        return provenance.record(s)["content_hash"]

    a, b = hash_with(tmp_path / "a", fmu), hash_with(tmp_path / "b", fmu)
    c = hash_with(tmp_path / "c", fmu.with_name("slip_pid3.fmu"))
    assert a == b != c


def test_two_fmus_of_one_name_keep_their_own_copies(example, tmp_path):
    """``control`` and ``control.per_wheel.RL`` name two different files both called
    ``abs.fmu``, and ``control.rear`` the first one again: each file is copied once, the
    second under ``abs-<8 hex digits of its SHA-256>.fmu``; every role is recorded."""
    fmu, controller = example
    for sub, source in (("a", fmu), ("b", fmu.with_name("slip_pid3.fmu"))):
        (tmp_path / sub).mkdir()
        shutil.copyfile(source, tmp_path / sub / "abs.fmu")
    block = _fmu_block(controller, "a/abs.fmu")
    block["rear"] = _fmu_block(controller, "a/abs.fmu")
    block["per_wheel"] = {"RL": _fmu_block(controller, "b/abs.fmu")}
    s = load_scenario(_write_stop(tmp_path, block, model="full_car"))
    prov = provenance.record(s)
    out = tmp_path / "folder"
    out.mkdir()
    provenance.write_files(s, prov, out)
    digest_b = hashlib.sha256((tmp_path / "b/abs.fmu").read_bytes()).hexdigest()
    assert sorted(p.name for p in (out / "inputs").iterdir()) == \
        sorted(["abs.fmu", f"abs-{digest_b[:8]}.fmu"])
    assert (out / f"inputs/abs-{digest_b[:8]}.fmu").read_bytes() == \
        (tmp_path / "b/abs.fmu").read_bytes()
    assert {k: v["stored_as"] for k, v in prov["inputs"].items() if k.startswith("fmu")} == {
        "fmu": "inputs/abs.fmu", "fmu.rear": "inputs/abs.fmu",
        "fmu.RL": f"inputs/abs-{digest_b[:8]}.fmu"}
    assert prov["inputs"]["fmu.RL"]["fmi_version"] == "3.0"
    resolved = yaml.safe_load((out / RESOLVED_FILE).read_text())["control"]
    assert resolved["per_wheel"]["RL"]["params"]["path"] == f"inputs/abs-{digest_b[:8]}.fmu"


# ---------------------------------------------------------------- sweeps
def _distance(result) -> float:
    """The stopping distance of a run that ended ok, m."""
    from brakesim.metrics import summarize

    assert result.status == "ok", result.message
    return summarize(result)["stopping_distance_m"]


def test_sweep_of_an_fmu_scenario_and_resume_after_replacing_the_fmu(example, tmp_path):
    """``brakesim sweep`` over an FMU stop on 2 local workers, the FMU's gain ``K``
    (``control.params.start_values.K``) and the speed swept: every row ok, each matching
    the built-in ``slip_pid`` with that PID gain (run compiled here) within 0.5 % of the
    stopping distance (the tolerance of ``tests/test_fmu.py``). Run again: nothing runs.
    With the FMU file replaced by another (the FMI 3.0 build of the same C), every run id
    changes: the resumed sweep runs all points again and counts them stale; the same law
    gives the same distances (0.5 %)."""
    from brakesim.runner import prepare
    from brakesim.sim import simulate
    from brakesim.sweep import load_sweep, run_sweep

    fmu, controller = example
    base = _write_stop(tmp_path / "src", _fmu_block(controller, "abs.fmu"))
    shutil.copyfile(fmu, tmp_path / "src/abs.fmu")
    sweep_file = tmp_path / "src/fmu_sweep.yaml"
    sweep_file.write_text("name: fmu_sweep\nbase: stop.yaml\n"
                          "grid:\n  control.params.start_values.K: [12000, 24000]\n"
                          "  v0_kmh: [30, 40]\n")
    out = tmp_path / "out"
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--workers", "2",
                     "--quiet"]) == 0
    first = {r["run_id"]: r for r in
             (json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines())}
    assert len(first) == 4 and all(r["status"] == "ok" for r in first.values())
    assert len({r["worker_pid"] for r in first.values()} - {os.getpid()}) == 2
    assert {r["kpi.wheels.W.controller"] for r in first.values()} == {"fmu"}
    for r in first.values():
        s = load_scenario(base, ["control.kind=slip_pid", "control.params={}",
                                 f"control.params.pid.gain={r['control.params.start_values.K']}",
                                 f"v0_kmh={r['v0_kmh']}", *TWIN_LAW])
        ref = _distance(simulate(**prepare(s)))
        assert r["kpi.stopping_distance_m"] == pytest.approx(ref, rel=5e-3), r["run_id"]
    by_k = {}
    for r in first.values():
        by_k.setdefault(r["v0_kmh"], set()).add(round(r["kpi.stopping_distance_m"], 9))
    assert all(len(v) == 2 for v in by_k.values())  # the gain reached the FMU

    assert run_sweep(load_sweep(sweep_file), out, workers=2, progress=False).ran == 0
    shutil.copyfile(fmu.with_name("slip_pid3.fmu"), tmp_path / "src/abs.fmu")
    spec = load_sweep(sweep_file)
    assert not {p.run_id for p in spec.points} & set(first)
    table = run_sweep(spec, out, workers=2, progress=False)
    assert (table.ran, table.stale) == (4, 4)
    old = {(r["v0_kmh"], r["control.params.start_values.K"]): r for r in first.values()}
    for r in table.rows:
        assert r["status"] == "ok"
        was = old[(r["v0_kmh"], r["control.params.start_values.K"])]
        assert r["kpi.stopping_distance_m"] == pytest.approx(
            was["kpi.stopping_distance_m"], rel=5e-3)


def test_run_ids_follow_each_points_own_fmu(example, tmp_path):
    """A sweep over ``control.params.path`` (two FMU files): each point's run id follows
    the bytes of its own FMU; a swept start value reads no other file. Replacing one file
    changes the ids of its points only."""
    from brakesim.sweep import load_sweep

    fmu, controller = example
    _write_stop(tmp_path, _fmu_block(controller, "a.fmu"))
    for name in ("a.fmu", "b.fmu"):
        shutil.copyfile(fmu, tmp_path / name)
    sweep_file = tmp_path / "paths.yaml"
    sweep_file.write_text("base: stop.yaml\ngrid:\n  control.params.path: [a.fmu, b.fmu]\n"
                          "  control.params.start_values.K: [10000, 20000]\n")

    def ids() -> dict[tuple, str]:
        return {(p.overrides["control.params.path"],
                 p.overrides["control.params.start_values.K"]): p.run_id
                for p in load_sweep(sweep_file).points}

    before = ids()
    assert len(set(before.values())) == 4
    shutil.copyfile(fmu.with_name("slip_pid3.fmu"), tmp_path / "b.fmu")
    after = ids()
    assert {k for k in before if before[k] != after[k]} == {("b.fmu", 10000), ("b.fmu", 20000)}


def test_sweep_point_with_a_bad_fmu_mapping_is_refused_before_any_run(example, tmp_path):
    """A swept FMU start value of the wrong type, and an FMU file that does not exist:
    the sweep is refused when it is loaded, naming the sweep file's line, the point and
    the key."""
    from brakesim.scenario import ScenarioError
    from brakesim.sweep import load_sweep

    fmu, controller = example
    _write_stop(tmp_path, _fmu_block(controller, "abs.fmu"))
    shutil.copyfile(fmu, tmp_path / "abs.fmu")
    bad = tmp_path / "bad.yaml"
    bad.write_text("base: stop.yaml\ngrid:\n  control.params.start_values.K: [1000, yes]\n")
    with pytest.raises(ScenarioError) as exc:
        load_sweep(bad)
    assert f"{bad}:3: point 1" in str(exc.value)
    assert "control.params: start_values: K: expected a value of the FMU type Real" in \
        str(exc.value)
    bad.write_text("base: stop.yaml\ngrid:\n  control.params.path: [abs.fmu, gone.fmu]\n")
    with pytest.raises(ScenarioError) as exc:
        load_sweep(bad)
    assert f"{bad}:3: point 1" in str(exc.value) and "no FMU file" in str(exc.value)


# ---------------------------------------------------------------- --controller FILE
def _cli(*args: str, cwd: Path):
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "brakesim.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def test_compare_a_built_in_kind_and_an_fmu_controller_file(example, tmp_path):
    """``brakesim compare STOP --controllers slip_pid --controller ctrl/abs_pid.yaml`` (the
    file in another folder than the scenario and the working folder, its FMU path relative
    to it, no ``name:``): both rows, the FMU's labelled by the file's stem; the built-in
    ``slip_pid`` (its defaults on the twin's law, a controller file named ``slip_pid``:
    the scenario runs ``none``) and the FMU with the defaults as start values give the
    same stop within 0.5 % of the distance and 1 % of the MFDD (``tests/test_fmu.py``'s
    tolerance for the distance)."""
    fmu, controller = example
    (tmp_path / "ctrl").mkdir()
    shutil.copyfile(fmu, tmp_path / "ctrl/abs.fmu")
    data = yaml.safe_load(controller.read_text())
    del data["name"]
    data["control"]["params"]["path"] = "abs.fmu"
    (tmp_path / "ctrl/abs_pid.yaml").write_text(yaml.safe_dump(data))
    stop = _write_stop(tmp_path / "scen", {"kind": "none"})
    activation = dict(item.removeprefix("control.params.activation.").split("=")
                      for item in TWIN_LAW)
    twin = {"name": "slip_pid", "control": {"kind": "slip_pid", "params": {"activation": {
        k: yaml.safe_load(v) for k, v in activation.items()}}}}
    (tmp_path / "ctrl/builtin.yaml").write_text(yaml.safe_dump(twin))
    p = _cli("compare", str(stop), "--controller", str(tmp_path / "ctrl/builtin.yaml"),
             "--controller", str(tmp_path / "ctrl/abs_pid.yaml"), "--out", "cmp",
             cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    rows = {r["controller"]: r for r in
            json.loads((tmp_path / "cmp/compare.json").read_text())["rows"]}
    assert set(rows) == {"slip_pid", "abs_pid"}
    builtin, fmu_row = rows["slip_pid"], rows["abs_pid"]
    assert builtin["controllers"] == {"W": "slip_pid"} and fmu_row["controllers"] == {"W": "fmu"}
    assert builtin["status"] == fmu_row["status"] == "ok"
    assert fmu_row["stopping_distance_m"] == pytest.approx(builtin["stopping_distance_m"],
                                                           rel=5e-3)
    assert fmu_row["mfdd_mps2"] == pytest.approx(builtin["mfdd_mps2"], rel=1e-2)
    table = p.stdout.splitlines()
    assert any(line.split()[1:3] == ["abs_pid", "ok"] for line in table)


def _error(tmp_path: Path, capsys, *args: str) -> str:
    assert cli.main(list(args)) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_bad_controller_files_are_bad_input(example, tmp_path, capsys):
    """A missing controller file, a file without a ``control:`` block, an unknown key, a
    bad block (an unknown signal), an FMU variable the FMU does not have and a missing
    FMU: exit 2 before anything runs, naming the file, the line of the key and the key
    (``compare`` and ``certify r13h``)."""
    fmu, controller = example
    stop = _write_stop(tmp_path / "scen", {"kind": "none"})
    missing = tmp_path / "nope.yaml"
    err = _error(tmp_path, capsys, "compare", str(stop), "--controller", str(missing))
    assert f"{missing}: no such controller file" in err
    err = _error(tmp_path, capsys, "certify", "r13h", "--controller", str(missing))
    assert f"--controller: {missing}: no such controller file" in err

    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nkind: fmu\n")
    err = _error(tmp_path, capsys, "compare", str(stop), "--controller", str(bad))
    assert f"{bad}:" in err and "control: a controller file holds a control: block" in err
    bad.write_text("control: {kind: slip_pid}\ncolour: red\n")
    assert f"{bad}:2: colour: unknown key" in _error(
        tmp_path, capsys, "compare", str(stop), "--controller", str(bad))
    bad.write_text("name: slip_pid\ncontrol: {kind: slip_pid}\n")
    assert "are both labelled 'slip_pid'" in _error(
        tmp_path, capsys, "compare", str(stop), "--controllers", f"slip_pid,{bad}")

    shutil.copyfile(fmu, tmp_path / "abs.fmu")
    block = _fmu_block(controller, "abs.fmu")
    for change, line, key, what in (
            ({"inputs": {"slip": "wheel_slip"}}, 5, "control.params.inputs: slip:",
             "unknown signal 'wheel_slip'"),
            ({"inputs": {"lambda": "slip"}}, 5, "control.params: inputs: lambda:",
             "no such variable in abs.fmu"),
            ({"path": "gone.fmu"}, 4, "control.params: path:", "no FMU file")):
        params = {**block["params"], **change}
        bad.write_text(yaml.safe_dump({"control": {"kind": "fmu", "params": params}},
                                      sort_keys=False))
        err = _error(tmp_path, capsys, "compare", str(stop), "--controller", str(bad))
        assert f"{bad}:{line}: {key}" in err and what in err, err
        err = _error(tmp_path, capsys, "certify", "r13h", "--controller", str(bad))
        assert f"{bad}:{line}: {key}" in err and what in err


def test_certify_runs_the_controller_file_on_every_wheel(example, tmp_path):
    """What ``certify r13h --controller FILE`` runs: its manoeuvres loaded with
    :func:`~brakesim.compare.controller_overrides` of the file (as ``run_r13h`` does) put
    the file's FMU, with its start values, on the four wheels of the full car, the FMU
    path absolute (the file's folder, not the manoeuvre's)."""
    from brakesim.compare import controller_label, controller_overrides
    from brakesim.runner import prepare

    _, controller = example
    extra = controller_overrides(load_scenario("certify/r13h_abs_stop"), str(controller))
    for name in ("r13h_abs_stop", "r13h_split_mu"):
        s = load_scenario(f"certify/{name}", [*extra, "road.surface=snow"])
        ctrls = prepare(s)["controllers"]
        assert sorted(ctrls) == ["FL", "FR", "RL", "RR"]
        for c in ctrls.values():
            assert c.kind == "fmu" and c.model.path == controller.with_name("slip_pid2.fmu")
            assert c.params.start_values["K"] == 12000.0
    assert controller_label(str(controller)) == "slip_pid_fmu"


def test_certify_takes_a_central_ecu_controller_file(tmp_path, capsys):
    """A controller file of a central ECU (``layout: central``, the four-channel C
    ``slip_pid_ecu``): checked when it is read (one instance opened against the wheels
    its outputs name), and on the full car of the manoeuvres every wheel's controller is
    a channel of ONE instance; a central file whose mapping misses a wheel's torque is
    refused at its line, exit 2."""
    from fmu_build import SLIP_PID_MODES, ecu_mapping

    from brakesim.compare import controller_label, controller_overrides
    from brakesim.runner import prepare

    if not can_build():
        pytest.skip("building the ECU FMU needs gcc on Linux")
    ecu = build_fmu("slip_pid_ecu", tmp_path)
    inputs, outputs = ecu_mapping(("FL", "FR", "RL", "RR"))
    data = {"name": "ecu", "control": {"kind": "fmu", "params": {
        "layout": "central", "path": ecu.name, "inputs": inputs, "outputs": outputs,
        "modes": list(SLIP_PID_MODES)}}}
    path = tmp_path / "ecu.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    assert controller_label(str(path)) == "ecu"
    extra = controller_overrides(load_scenario("certify/r13h_abs_stop"), str(path))
    ctrls = prepare(load_scenario("certify/r13h_abs_stop", extra))["controllers"]
    assert sorted(ctrls) == ["FL", "FR", "RL", "RR"]
    assert len({id(c.ecu) for c in ctrls.values()}) == 1

    del data["control"]["params"]["outputs"]["T_brake_RR"]
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    err = _error(tmp_path, capsys, "certify", "r13h", "--controller", str(path))
    line = path.read_text().splitlines().index("    outputs:") + 1
    assert f"{path}:{line}: control.params: outputs: no torque demand for RR" in err, err
