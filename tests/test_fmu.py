"""FMU controllers (``control.kind: fmu``, :mod:`brakesim.control.fmu`).

The FMUs are built here from the C sources of ``tests/data/fmu`` with the machine's gcc and
the FMI 2.0 headers fmpy ships (``fmpy/c-code``), into a temporary folder:

- ``slip_pid``: a second, plain-C implementation of the built-in ``slip_pid`` law (the
  reference the FMU path is compared with: the built-in controller, run compiled);
- ``faulty``: half the driver's torque until ``fail_at_s``, then a NaN output
  (``fault = 1``) or a failing ``doStep`` (``fault = 2``);
- ``slip_pid_ecu``: a central ECU, four channels of ``slip_pid.c``'s law (included from
  there) in one FMU, variables ``<slip_pid name>_<wheel>``, with a ``steps`` output counting
  its doSteps and the same two faults (``fault_channel`` the wheel of the NaN).
"""

from __future__ import annotations

import copy
import math
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from fmu_build import SLIP_PID_IO as PID_IO  # noqa: E402
from fmu_build import SLIP_PID_MODES as MODES  # noqa: E402
from fmu_build import (  # noqa: E402
    TWIN_FULL_CAR,
    TWIN_LAW,
    build_fmu,
    can_build,
    ecu_mapping,
    ecu_start_values,
    slip_pid_start_values,
)

from brakesim.control.fmu import (  # noqa: E402
    FmuChannel,
    FmuError,
    FmuParams,
    make_central_fmu,
    make_fmu_controller,
)
from brakesim.metrics import summarize  # noqa: E402
from brakesim.runner import prepare  # noqa: E402
from brakesim.scenario import ScenarioError, load_scenario  # noqa: E402
from brakesim.sensors import WheelMeasurement  # noqa: E402
from brakesim.sim import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
QUARTER_DRY = ROOT / "scenarios" / "quarter_car_dry_100kmh.yaml"
@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """The test FMUs, FMI 2.0 (``slip_pid``, ``faulty``, ``slip_pid_ecu``) and 3.0
    (``slip_pid3``, ...)."""
    if not can_build():
        pytest.skip("building the test FMUs needs gcc on Linux")
    out = tmp_path_factory.mktemp("fmus")
    return {name + suffix: build_fmu(name, out, version)
            for name in ("slip_pid", "faulty", "slip_pid_ecu")
            for suffix, version in (("", "2.0"), ("3", "3.0"))}


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _stop_yaml(path: Path, model: str, torques: str, params: str, extra: str = "") -> Path:
    """``path``: a stop of ``model`` from 100 km/h on dry asphalt, the step brake with
    ``torques`` (flow-mapping entries), an FMU controller of ``params`` (its indented
    lines), then ``extra``."""
    return _write(path, f"""\
name: {path.stem}_stop
model: {model}
road: {{surface: dry_asphalt}}
v0_kmh: 100
driver:
  brake: {{profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, {torques}}}
control:
  kind: fmu
  params:
{params}
sim: {{duration_s: 12}}
{extra}""")


def _fmu_scenario(folder: Path, params: str, extra: str = "") -> Path:
    """A quarter-car stop from 100 km/h on dry asphalt with an FMU controller."""
    return _stop_yaml(folder / "fmu.yaml", "quarter_car", "front_torque_nm: 1500", params,
                      extra)


# ---------------------------------------------------------------- the same stop
@pytest.mark.parametrize("overrides, fmu", [
    ([], "slip_pid"), (["road.surface=snow", "sim.duration_s=20"], "slip_pid"),
    ([], "slip_pid3")], ids=["dry", "snow", "dry-fmi3"])
def test_slip_pid_fmu_gives_the_built_in_stop(fmus, overrides, fmu):
    """The C slip PID FMU (run by fmpy in the host loop) against the built-in ``slip_pid``
    (run compiled) on ``quarter_car_dry_100kmh`` and its snow variant (FMI 2.0), and dry with
    the same C built as an FMI 3.0 FMU; production sensors
    (both loops sense with the same compiled sensor code and noise draws).

    Tolerance: stopping distance and time within 0.5 %, the brake torque demand within 1 %
    of its peak at every sample while the two runs last, the same number of activations.
    The two laws are the same arithmetic in the same order, so on x86-64 (gcc without FMA
    contraction, numba's LLVM, one libm) the runs agree to the last bit; the tolerance
    leaves room for a compiler that contracts ``a * b + c`` into an FMA or another libm
    (a last-bit difference per sample, which the closed loop may grow).
    """
    s = load_scenario(QUARTER_DRY, [*TWIN_LAW, *overrides])
    kw = prepare(s)
    ((wheel, builtin),) = kw["controllers"].items()
    assert builtin.kind == "slip_pid"
    ref = simulate(**kw)
    params = FmuParams(path=str(fmus[fmu]), period_s=s.control.sample_time_s,
                       start_values=slip_pid_start_values(builtin), modes=MODES, **PID_IO)
    ctrl = make_fmu_controller(params, base_dir=ROOT, wheel=wheel,
                               sample_time_s=s.control.sample_time_s)
    got = simulate(**{**kw, "controllers": {wheel: ctrl}})
    assert (ref.engine, got.engine) == ("compiled", "python")
    assert ref.status == got.status == "ok", (ref.message, got.message)
    a, b = summarize(ref), summarize(got)
    for key in ("stopping_distance_m", "stopping_time_s"):
        assert b[key] == pytest.approx(a[key], rel=5e-3), key
    n = min(len(ref.time_s), len(got.time_s))
    t_ref = ref.wheels[wheel].brake_torque_cmd_nm[:n]
    t_got = got.wheels[wheel].brake_torque_cmd_nm[:n]
    assert np.max(np.abs(t_got - t_ref)) <= 0.01 * np.max(t_ref)
    act = [np.count_nonzero(np.diff(r.control[wheel].active.astype(int)) == 1)
           for r in (ref, got)]
    assert act[0] == act[1] >= 1  # the ABS acted, as often in both
    assert set(got.control[wheel].state) <= set(MODES)


# ---------------------------------------------------------------- the full car
#: the full-car stops the FMU layouts are compared on (snow shortened: its 17 s stop costs
#: some 5 s a run in the host loop; 8 s is the ABS at work on snow, with the Kalman speed)
FULL_CAR = {"dry": ("dry_100kmh.yaml", [*TWIN_FULL_CAR, "sim.duration_s=6"]),
            "snow": ("snow_100kmh.yaml", [*TWIN_FULL_CAR, "sim.duration_s=8"])}


@pytest.fixture(scope="module")
def full_car():
    """name -> (the prepared run of that FULL_CAR stop with the built-in ``slip_pid`` on
    every wheel, its compiled result), each run once."""
    done = {}

    def get(name: str):
        if name not in done:
            file, overrides = FULL_CAR[name]
            kw = prepare(load_scenario(ROOT / "scenarios" / file, overrides))
            done[name] = kw, simulate(**kw)
        return done[name]

    return get


def _assert_same_stop(ref, got, wheels) -> None:
    """``got`` is the built-in run ``ref``: the same status; the stopping distance (for a
    run cut short, the distance travelled) within 0.5 %; each wheel's torque demand within
    1 % of its peak at every sample while both runs last; the same activations, >= 1."""
    assert (ref.engine, got.engine) == ("compiled", "python")
    assert ref.status == got.status, (ref.message, got.message)
    if ref.status == "ok":
        assert summarize(got)["stopping_distance_m"] == pytest.approx(
            summarize(ref)["stopping_distance_m"], rel=5e-3)
    else:
        assert got.x_m[-1] == pytest.approx(ref.x_m[-1], rel=5e-3)
    n = min(len(ref.time_s), len(got.time_s))
    for w in wheels:
        a, b = ref.wheels[w].brake_torque_cmd_nm[:n], got.wheels[w].brake_torque_cmd_nm[:n]
        assert np.max(np.abs(b - a)) <= 0.01 * np.max(a), w
        act = [np.count_nonzero(np.diff(r.control[w].active.astype(int)) == 1)
               for r in (ref, got)]
        assert act[0] == act[1] >= 1, w
        assert set(got.control[w].state) <= set(MODES), w


@pytest.mark.parametrize("stop", ["dry", "snow"])
def test_one_fmu_instance_per_wheel_on_the_full_car(fmus, full_car, stop):
    """``dry_100kmh`` and ``snow_100kmh`` (full car, slip PID on all four wheels, production
    sensors; snow with the Kalman speed estimate, cut at 8 s): four instances of one FMU,
    each with its own state, give the built-in stop. Reference and tolerances as in
    :func:`test_slip_pid_fmu_gives_the_built_in_stop` (:func:`_assert_same_stop`: stopping
    distance, or distance travelled, 0.5 %; each wheel's torque demand 1 % of its peak;
    the same activations per wheel)."""
    kw, ref = full_car(stop)
    ctrls = {w: make_fmu_controller(
        FmuParams(path=str(fmus["slip_pid"]), start_values=slip_pid_start_values(c), modes=MODES,
                  **PID_IO), base_dir=ROOT, wheel=w,
        sample_time_s=kw["controllers"][w].sample_time_s)
        for w, c in kw["controllers"].items()}
    assert len(ctrls) == 4
    _assert_same_stop(ref, simulate(**{**kw, "controllers": ctrls}), ctrls)


def _ecu(fmu: Path, builtins: dict, outputs=(), start=()):
    """The central ECU (one FMU instance) with every wheel's channel tuned as that wheel's
    built-in ``slip_pid`` controller in ``builtins``, plus ``outputs`` and ``start``."""
    inputs, outs = ecu_mapping(builtins)
    params = FmuParams(path=str(fmu), inputs=inputs, outputs={**outs, **dict(outputs)},
                       start_values={**ecu_start_values(builtins), **dict(start)}, modes=MODES,
                       layout="central")
    return make_central_fmu(params, base_dir=ROOT, wheels=list(builtins),
                            sample_time_s=next(iter(builtins.values())).sample_time_s)


@pytest.mark.parametrize("stop, fmu", [("dry", "slip_pid_ecu"), ("snow", "slip_pid_ecu"),
                                       ("dry", "slip_pid_ecu3")],
                         ids=["dry", "snow", "dry-fmi3"])
def test_central_ecu_gives_the_built_in_stop(fmus, full_car, stop, fmu):
    """One FMU instance for all four wheels (``layout: central``; the C ECU runs
    ``slip_pid.c``'s law per channel, FMI 2.0, and dry as FMI 3.0 too) gives the built-in
    stop on ``dry_100kmh`` and ``snow_100kmh`` (cut at 8 s). Reference: the built-in
    ``slip_pid`` run compiled; tolerances of :func:`_assert_same_stop` (stopping distance,
    or distance travelled, 0.5 %; each wheel's torque demand 1 % of its peak at every
    sample; the same activations per wheel). Each wheel's channel reads its own wheel's
    signals of the same sample, or the torques would differ."""
    kw, ref = full_car(stop)
    ecu = _ecu(fmus[fmu], kw["controllers"])
    assert set(ecu.channels) == {"FL", "FR", "RL", "RR"}
    _assert_same_stop(ref, simulate(**{**kw, "controllers": ecu.channels}), ecu.channels)


def _ecu_scenario(folder: Path, fmu: str, extra_params: str = "", extra: str = "") -> Path:
    """The full car's ``dry_100kmh`` stop with the central ECU ``fmu`` (in ``folder``), every
    wheel's channel mapped (the C defaults as its parameters), in YAML."""
    inputs, outputs = ecu_mapping(("FL", "FR", "RL", "RR"))
    block = "".join(f"      {k}: {v}\n" for k, v in inputs.items())
    out_block = "".join(f"      {k}: {v}\n" for k, v in outputs.items())
    params = (f"    layout: central\n    path: {fmu}\n"
              '    modes: ["off", off_low_speed, active, low_speed_hold]\n'
              f"    inputs:\n{block}    outputs:\n{out_block}{extra_params}").rstrip("\n")
    return _stop_yaml(folder / "ecu.yaml", "full_car",
                      "front_torque_nm: 2500, rear_torque_nm: 1200", params, extra)


def test_central_ecu_steps_once_per_sample(fmus, tmp_path):
    """Through the scenario file (``layout: central``): the four wheels' controllers are
    the channels of one ECU; in a run the ECU's own doStep counter (its ``steps`` output,
    logged as RR's ``setpoint``) is ``k + 1`` at the sample ``k`` of the stop's every
    logged row (controller and log at 1 kHz): exactly one doStep per sample (four would
    count by 4). A copy and a pickled set of channels share one fresh ECU of their own.
    Exact (integer counts)."""
    shutil.copy(fmus["slip_pid_ecu"], tmp_path)
    path = _ecu_scenario(tmp_path, "slip_pid_ecu2.fmu", "      steps: RR.setpoint\n",
                         "")
    kw = prepare(load_scenario(path, ["sim.duration_s=0.5"]))
    chans = kw["controllers"]
    assert all(isinstance(c, FmuChannel) for c in chans.values())
    assert len({id(c.ecu) for c in chans.values()}) == 1
    r = simulate(**kw)
    assert r.engine == "python" and r.status == "incomplete"
    steps = r.control["RR"].setpoint
    assert len(steps) == round(0.5 / 0.001)
    assert np.array_equal(steps, np.arange(1, len(steps) + 1))
    m = WheelMeasurement(0.0, 80.0, 24.0, 25.0, 0.04, 0.0, 1000.0, 900.0, 0.0, 80.0, 0.04)
    for group in (copy.deepcopy(list(chans.values())),
                  pickle.loads(pickle.dumps(list(chans.values())))):
        (ecu,) = {id(c.ecu): c.ecu for c in group}.values()
        assert ecu is not chans["FL"].ecu and ecu.fresh
        assert [ecu.channels[c.wheel] for c in group] == group
        for c in group:
            c.observe(m)
        assert [c.update(m) for c in group] == [1000.0] * 4  # below lambda_1: T_bDr
        assert group[3].setpoint == 1.0  # one doStep for the four channels
        group[1].observe(m)  # the next sample, one wheel's inputs only
        with pytest.raises(FmuError, match="update of wheel FL before every wheel's observe"):
            group[0].update(m)


def test_one_sample_telemetry_and_clipping(fmus):
    """The protocol's telemetry after one sample: at rest below the activation speed the
    law passes the driver's torque through (``off_low_speed``, T_b = T_bDr); the FMU's
    ``setpoint`` parameter reaches the controller (e = setpoint - slip); a copy and a
    pickled controller run their own fresh instance. An FMU demand
    below zero (the faulty FMU's T_driver / 2 for T_driver = -100 N m) is clipped to 0."""
    params = FmuParams(path=str(fmus["slip_pid"]), modes=MODES,
                       start_values={"setpoint": 0.12, "Tt": 0.0}, **PID_IO)
    c = make_fmu_controller(params, base_dir=ROOT, wheel="FL", sample_time_s=0.001)
    m = WheelMeasurement(0.0, 0.0, 0.0, 1.0, 0.02, 0.0, 800.0, 500.0, 0.0, 0.0, 0.02)
    assert c.update(m) == 800.0
    assert c.state == "off_low_speed" and not c.active
    assert c.driver_torque_nm == 800.0
    # first sample: x_i = T_applied, x_f = 0, so T_bContr = D e + T_applied
    d = 12000.0 * 0.05 * 0.05 / 0.002
    assert c.controller_torque_nm == pytest.approx(d * (0.12 - 0.02) + 500.0, rel=1e-12)
    twin = copy.deepcopy(c)  # what the simulator does: its own fresh instance
    assert twin is not c and twin.update(m) == 800.0
    sent = pickle.loads(pickle.dumps(c))  # to another process: a fresh instance there
    assert sent.update(m) == 800.0 and sent.state == "off_low_speed"
    half = _faulty(fmus, fault=1, fail_at_s=1.0)
    assert half.update(m._replace(driver_torque_nm=-100.0)) == 0.0
    assert half.controller_torque_nm == -50.0 and half.driver_torque_nm == 0.0


# ---------------------------------------------------------------- bad input
def _load_error(folder: Path, params: str) -> str:
    with pytest.raises(ScenarioError) as exc:
        prepare(load_scenario(_fmu_scenario(folder, params)))
    return str(exc.value)


def test_missing_fmu_file_names_file_and_key(tmp_path):
    text = _load_error(tmp_path, "    path: nowhere.fmu\n    outputs: {T_brake: brake_torque_nm}")
    assert str(tmp_path / "fmu.yaml") in text
    assert "path" in text and str(tmp_path / "nowhere.fmu") in text


def _zip_description(path: Path, xml: str) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
    return path


def test_model_exchange_only_and_fmi1_are_refused(tmp_path):
    """A model-exchange-only FMU and an FMI 1.0 FMU: refused when the scenario is
    prepared, naming the file and saying what brakesim runs."""
    _zip_description(tmp_path / "me.fmu", """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="me" guid="{me}">
  <ModelExchange modelIdentifier="me"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>""")
    text = _load_error(tmp_path, "    path: me.fmu\n    outputs: {y: brake_torque_nm}")
    assert "me.fmu" in text and "model-exchange" in text and "co-simulation" in text
    _zip_description(tmp_path / "v1.fmu", """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="v1" modelIdentifier="v1" guid="{v1}"
  numberOfContinuousStates="0" numberOfEventIndicators="0">
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>""")
    text = _load_error(tmp_path, "    path: v1.fmu\n    outputs: {y: brake_torque_nm}")
    assert "v1.fmu" in text and "FMI 1.0" in text and "2.0" in text


@pytest.mark.parametrize("params, key, name", [
    ("inputs: {T_drv: driver_torque_nm}\n    outputs: {T_brake: brake_torque_nm}",
     "inputs", "T_drv"),
    ("inputs: {T_driver: driver_torque_nm}\n    outputs: {T_out: brake_torque_nm}",
     "outputs", "T_out"),
    ("outputs: {T_brake: brake_torque_nm}\n    start_values: {gain: 2}",
     "start_values", "gain"),
    ("outputs: {T_driver: brake_torque_nm}", "outputs", "T_driver"),  # an input
])
def test_unknown_or_misplaced_variable_names_the_key(fmus, tmp_path, params, key, name):
    shutil.copy(fmus["faulty"], tmp_path)
    text = _load_error(tmp_path, f"    path: faulty2.fmu\n    {params}")
    assert str(tmp_path / "fmu.yaml") in text
    assert f"{key}: {name}:" in text


def test_bad_mapping_is_refused_by_the_loader_with_its_line(tmp_path):
    """An unknown brakesim signal, or no brake torque output: the loader's file:line error."""
    path = _fmu_scenario(tmp_path, "    path: x.fmu\n    inputs: {u: wheel_slip}\n"
                                   "    outputs: {T_brake: brake_torque_nm}")
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert f"{path}:11: control.params.inputs: u:" in str(exc.value)
    assert "wheel_slip" in str(exc.value)
    assert "allowed: t_s, omega_radps" in str(exc.value)
    path = _fmu_scenario(tmp_path, "    path: x.fmu\n    outputs: {T: brake_torque_nm, "
                                   "U: brake_torque_nm}")
    with pytest.raises(ScenarioError, match=f"{path}:11: control.params.outputs: "
                                            "brake_torque_nm given by more than one output"):
        load_scenario(path)


def test_incomplete_params_are_refused_before_the_run(tmp_path):
    """The defaults load (no file, no outputs); preparing the run names what is missing."""
    path = _fmu_scenario(tmp_path, "    outputs: {T_brake: brake_torque_nm}")
    with pytest.raises(ScenarioError, match=f"{path}: control .W, fmu.: path: give the .fmu"):
        prepare(load_scenario(path))
    path = _fmu_scenario(tmp_path, "    path: x.fmu\n    outputs: {T: controller_torque_nm}")
    with pytest.raises(ScenarioError, match="outputs: .*mapped to brake_torque_nm"):
        prepare(load_scenario(path))


def test_period_must_be_the_control_sample_time(fmus, tmp_path):
    shutil.copy(fmus["faulty"], tmp_path)
    text = _load_error(tmp_path, "    path: faulty2.fmu\n    period_s: 0.002\n"
                                 "    outputs: {T_brake: brake_torque_nm}")
    assert "period_s" in text and "control.sample_time_s" in text


def test_wrong_start_value_type(fmus, tmp_path):
    shutil.copy(fmus["faulty"], tmp_path)
    text = _load_error(tmp_path, "    path: faulty2.fmu\n    outputs: {T_brake: brake_torque_nm}"
                                 "\n    start_values: {fault: 1.5}")
    assert "start_values: fault:" in text and "Integer" in text


# ---------------------------------------------------------------- failures in a run
def _faulty(fmus, fault: int, fail_at_s: float = 0.5, name: str = "faulty"):
    params = FmuParams(path=str(fmus[name]), inputs={"T_driver": "driver_torque_nm"},
                       outputs={"T_brake": "brake_torque_nm"},
                       start_values={"fault": fault, "fail_at_s": fail_at_s})
    return make_fmu_controller(params, base_dir=ROOT, wheel="W", sample_time_s=0.001)


@pytest.mark.parametrize("name, fault, what", [
    ("faulty", 1, "output T_brake (brake_torque_nm) is nan"),
    ("faulty", 2, "fmi2DoStep failed with status 3 (error)"),
    ("faulty3", 1, "output T_brake (brake_torque_nm) is nan"),
    ("faulty3", 2, "fmi3DoStep failed with status 3 (error)")])
def test_fmu_failure_is_a_clear_runtime_error(fmus, name, fault, what):
    """The controller alone (FMI 2.0 and 3.0): half the driver's torque before
    ``fail_at_s`` (the FMU's law), then an FmuError naming the FMU, the wheel, what failed
    and the FMU's time."""
    c = _faulty(fmus, fault, fail_at_s=0.0025, name=name)
    m = WheelMeasurement(0.0, 80.0, 25.0, 25.0, 0.0, 0.0, 1000.0, 0.0, 0.0, 80.0, 0.0)
    assert [c.update(m) for _ in range(3)] == [500.0] * 3  # t = 0, 1, 2 ms
    with pytest.raises(FmuError) as exc:
        c.update(m)  # t = 3 ms
    text = str(exc.value)
    assert isinstance(exc.value, RuntimeError)
    assert f"FMU {fmus[name].name} (wheel W)" in text and what in text and "t = 0.0030 s" in text
    with pytest.raises(FmuError, match="failed before"):
        c.update(m)
    c.reset()  # a new instance: the law runs again from t = 0
    assert c.update(m) == 500.0


def _engine_ends_runs_on_controller_errors() -> bool:
    from brakesim.core import engine

    return hasattr(engine, "ControllerFailed")


@pytest.mark.parametrize("fault", [1, 2], ids=["nan", "doStep"])
def test_failing_fmu_in_a_run(fmus, fault):
    """In :func:`brakesim.sim.simulate`: the run stops at the failing sample with a status
    naming the wheel and the FMU's message (or, on a host loop that lets a controller's
    exception through, that FmuError)."""
    kw = prepare(load_scenario(QUARTER_DRY, ["sensors.preset=ideal"]))
    ((wheel, _),) = kw["controllers"].items()
    c = _faulty(fmus, fault, fail_at_s=0.5)
    if not _engine_ends_runs_on_controller_errors():
        with pytest.raises(FmuError, match="faulty2.fmu"):
            simulate(**{**kw, "controllers": {wheel: c}})
        return
    r = simulate(**{**kw, "controllers": {wheel: c}})
    assert r.status.startswith(f"controller failed: {wheel} (fmu) at t = 0.5")
    assert "faulty2.fmu" in r.message
    assert math.isclose(r.time_s[-1], 0.5, abs_tol=0.0015)
    # up to the failure the FMU's law held: half the driver's torque
    assert r.control[wheel].driver_torque_nm[-1] == pytest.approx(1500.0)
    assert r.wheels[wheel].brake_torque_cmd_nm[-1] == pytest.approx(750.0)


@pytest.mark.skipif(not _engine_ends_runs_on_controller_errors(),
                    reason="the host loop ends a run on a controller error only with "
                           "brakesim.core.engine.ControllerFailed")
@pytest.mark.parametrize("fault", [1, 2], ids=["nan", "doStep"])
def test_failing_fmu_via_the_cli(fmus, tmp_path, fault):
    """``brakesim run``: exit 1, one error line naming the FMU and what failed, no
    traceback, and a finished, readable run.mcap whose metadata holds the status."""
    shutil.copy(fmus["faulty"], tmp_path)
    path = _fmu_scenario(tmp_path, "    path: faulty2.fmu\n"
                                   "    inputs: {T_driver: driver_torque_nm}\n"
                                   "    outputs: {T_brake: brake_torque_nm}\n"
                                   f"    start_values: {{fault: {fault}, fail_at_s: 0.3}}",
                         "outputs: {rrd: false, plots: false}\n")
    proc, meta, n = _run_cli(path, tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "controller failed: W (fmu)" in proc.stderr and "faulty2.fmu" in proc.stderr
    assert meta["brakesim"]["status"].startswith("controller failed: W (fmu)")
    assert n > 0


def _run_cli(path: Path, tmp_path: Path):
    """``brakesim run path`` in a subprocess: the process, run.mcap's metadata (read back
    with the mcap library) and its number of ``/vehicle`` messages."""
    from mcap.reader import make_reader

    out = tmp_path / "out"
    env = {**__import__("os").environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-m", "brakesim.cli", "run", str(path), "--out",
                           str(out), "--quiet"], capture_output=True, text=True,
                          cwd=tmp_path, env=env, timeout=600)
    with open(out / "run.mcap", "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        n = sum(1 for _ in reader.iter_messages(topics=["/vehicle"]))
    return proc, meta, n


@pytest.mark.parametrize("fault, wheel, what", [
    (1, "RR", "output T_brake_RR (RR.brake_torque_nm) is nan"),
    (2, "FL", "fmi2DoStep failed with status 3 (error)")], ids=["nan", "doStep"])
def test_failing_central_ecu_in_a_run(fmus, full_car, fault, wheel, what):
    """The central ECU fails at t = 0.3 s of ``dry_100kmh``: the run stops at that sample
    with ``controller failed: <wheel> (fmu)``, the wheel whose output is NaN (RR), or for
    a failed doStep the first wheel asked (FL; the message names every wheel); before it
    every wheel's torque demand is the built-in run's (within 1 % of its peak, as in
    :func:`_assert_same_stop`)."""
    kw, ref = full_car("dry")
    ecu = _ecu(fmus["slip_pid_ecu"], kw["controllers"],
               start={"fault": fault, "fail_at_s": 0.3})
    r = simulate(**{**kw, "controllers": ecu.channels})
    assert r.status.startswith(f"controller failed: {wheel} (fmu) at t = 0.3"), r.status
    assert "FMU slip_pid_ecu2.fmu (central, wheels FL, FR, RL, RR)" in r.message
    assert what in r.message and "t = 0.3000 s" in r.message
    assert math.isclose(r.time_s[-1], 0.3, abs_tol=0.0015)
    n = len(r.time_s)
    for w in ecu.channels:
        a = ref.wheels[w].brake_torque_cmd_nm
        assert np.max(np.abs(r.wheels[w].brake_torque_cmd_nm - a[:n])) <= 0.01 * np.max(a)


def test_failing_central_ecu_via_the_cli(fmus, tmp_path):
    """``brakesim run`` of a scenario file with a central ECU whose RR output turns NaN at
    0.3 s: exit 1, one error line naming the wheel and the FMU's output, no traceback, a
    finished, readable run.mcap whose metadata holds the status."""
    shutil.copy(fmus["slip_pid_ecu"], tmp_path)
    path = _ecu_scenario(tmp_path, "slip_pid_ecu2.fmu",
                         "    start_values: {fault: 1, fail_at_s: 0.3}\n",
                         "outputs: {rrd: false, plots: false}\n")
    proc, meta, n = _run_cli(path, tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "controller failed: RR (fmu)" in proc.stderr, proc.stderr
    assert "T_brake_RR (RR.brake_torque_nm) is nan" in proc.stderr
    assert meta["brakesim"]["status"].startswith("controller failed: RR (fmu) at t = 0.3")
    assert n > 0


# ---------------------------------------------------------------- the central layout's errors
@pytest.mark.parametrize("change, key, line_of, text", [
    (("T_brake_RR: RR.brake_torque_nm", "T_brake_RR: RX.brake_torque_nm"),
     "control.params.outputs", "T_brake_RR:",
     "T_brake_RR: no wheel 'RX' on this model; its wheels are FL, FR, RL, RR"),
    (("v_RL: RL.vehicle_speed_mps", "v_RL: vehicle_speed_mps"),
     "control.params.inputs", "inputs:",
     "v_RL: 'vehicle_speed_mps' is one wheel's signal: give the wheel, as "
     "'<wheel>.vehicle_speed_mps' (e.g. 'FL.vehicle_speed_mps'); without a wheel only: t_s"),
    (("mode_RR: RR.state", "mode_RR: RR.brake"), "control.params.outputs", "outputs:",
     "mode_RR: unknown quantity 'brake' in 'RR.brake'; allowed: brake_torque_nm"),
    (("T_brake_RR: RR.brake_torque_nm", "T_brake_RR: RL.brake_torque_nm"),
     "control.params.outputs", "outputs:",
     "RL.brake_torque_nm given by more than one output"),
    (("T_brake_RR: RR.brake_torque_nm", "T_brake_RR: RR.measured"),
     "control.params.outputs", "outputs:",
     "no torque demand for RR: a central FMU gives every wheel's, an output mapped to "
     "<wheel>.brake_torque_nm for each (e.g. T_RR: RR.brake_torque_nm)"),
    (("layout: central", "layout: centre"), "control.params.layout", "layout:",
     "expected one of per_wheel, central, got 'centre'"),
    (("layout: central", "layout: per_wheel"), "control.params.inputs", "inputs:",
     "slip_FL: unknown signal 'FL.slip' (a '<wheel>.' prefix needs layout: central)"),
    (("sim: {", "  rear: {kind: slip_pid}\nsim: {"), "control.rear", "rear:",
     "a central FMU (control.params.layout: central) is the controller of every wheel: "
     "remove control.rear and control.per_wheel"),
    (("sim: {", "  per_wheel:\n    FL: {kind: fmu, params: {layout: central}}\nsim: {"),
     "control.per_wheel.FL.params.layout", "FL: {kind: fmu",
     "a central FMU is the controller of every wheel: give it as control.kind: fmu"),
], ids=["unknown-wheel", "no-wheel", "unknown-quantity", "wheel-twice", "wheel-without-demand",
        "unknown-layout", "prefix-per-wheel", "with-rear", "in-per-wheel"])
def test_central_layout_errors_name_file_line_and_key(tmp_path, change, key, line_of, text):
    """A central mapping that names a wheel the full car does not have, a wheel's signal
    without its wheel, an unknown quantity, one wheel's torque from two outputs, a wheel
    left without its torque demand, an unknown layout, a wheel prefix in the per-wheel
    layout, a central FMU beside ``control.rear`` or inside ``control.per_wheel``: the
    loader refuses the file with ``<file>:<line>: <key>: <what>``, the line the one the test
    finds in the text it wrote (no FMU is opened: ``path`` need not exist)."""
    path = _ecu_scenario(tmp_path, "nowhere.fmu")
    old, new = change
    source = path.read_text()
    assert source.count(old) == 1
    path.write_text(source.replace(old, new))
    line = next(n for n, t in enumerate(path.read_text().splitlines(), 1)
                if t.strip().startswith(line_of))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    assert str(exc.value).startswith(f"{path}:{line}: {key}: {text}"), str(exc.value)


def test_central_fmu_variables_are_checked_when_prepared(fmus, tmp_path):
    """What needs the FMU itself (the file, its variables) is refused when the run is
    prepared, naming the file, the central FMU and the key."""
    path = _ecu_scenario(tmp_path, "nowhere.fmu")
    with pytest.raises(ScenarioError, match=f"^{path}: control .central fmu.: path: no FMU "
                                            "file"):
        prepare(load_scenario(path))
    shutil.copy(fmus["slip_pid_ecu"], tmp_path)
    path = _ecu_scenario(tmp_path, "slip_pid_ecu2.fmu", "    start_values: {K_RX: 1.0}\n")
    with pytest.raises(ScenarioError, match=f"^{path}: control .central fmu.: start_values: "
                                            "K_RX: no such variable in slip_pid_ecu2.fmu"):
        prepare(load_scenario(path))
