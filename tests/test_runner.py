"""The scenario runner: recordings read back, diverged and interrupted runs, the summary.

References: message counts and log times follow from the Result's own time base and the
recording rate (``outputs.rate_hz`` keeps the first sample of every ``1/rate`` period);
the ``.rrd`` file is checked by Rerun's own ``rerun rrd verify``; KPIs of a synthetic
constant-deceleration stop are the closed-form ``v0^2 / (2 a)`` and ``a``.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from factories import make_result
from mcap.reader import make_reader

from brakesim import runner
from brakesim.metrics import G, summarize
from brakesim.runner import run_scenario
from brakesim.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
NO_ABS = ROOT / "scenarios" / "dry_100kmh_no_abs.yaml"
WHEELS = ("FL", "FR", "RL", "RR")
# a short full-car stop from 30 km/h with slip control on every wheel (about 1.5 s)
SHORT = ["v0_kmh=30", "sim.duration_s=3", "control.kind=slip_pid",
         "control.params={setpoint: 0.12}"]

SUMMARY_KEYS = {
    "scenario", "model", "v0_mps", "stopping_distance_m", "stopping_time_s", "mfdd_mps2",
    "mean_decel_mps2", "peak_mu", "adhesion_utilisation", "final_speed_mps", "sim_time_s",
    "wall_time_s", "steps", "status",
}
WHEEL_KEYS = {"max_slip", "locked_time_s", "abs_activations", "slip_rms_error"}


def read_mcap(path: Path) -> tuple[dict[str, list], dict[str, dict]]:
    """topic -> [(log time since the recording's epoch [ns], message dict, schema)], and the
    file metadata."""
    topics: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        epoch = int(metadata["brakesim"]["log_time_epoch_ns"])  # log time = epoch + sim time
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topics.setdefault(channel.topic, []).append(
                (message.log_time - epoch, json.loads(message.data), schema))
    return topics, metadata


def kept_indices(result, rate_hz: float) -> np.ndarray:
    """Indices of the samples a recorder at ``rate_hz`` keeps: one every ``1/(rate dt)``
    steps, counted from the first logged sample (the time base is ``k dt``)."""
    per = 1.0 / (rate_hz * result.dt_s)
    assert per == pytest.approx(round(per), abs=1e-9), "rate is not a whole number of steps"
    return np.arange(0, len(result.time_s), int(round(per)))


def check_recording(path: Path, result, rate_hz: float, control: tuple[str, ...]) -> dict:
    """Topics, JSON schemas, message counts from the time base, monotone log times."""
    topics, metadata = read_mcap(path)
    expected = {"/vehicle", "/driver", "/tf", "/scene"} | {f"/wheel/{w}" for w in WHEELS}
    expected |= {f"/control/{w}" for w in control}
    estimate = ("/estimate",) if result.estimate is not None else ()  # runs with controllers
    expected |= set(estimate)
    assert set(topics) == expected
    keep = kept_indices(result, rate_hz)
    t_ns = np.round(result.time_s[keep] * 1e9)
    for topic in ["/vehicle", "/driver", *(f"/wheel/{w}" for w in WHEELS),
                  *(f"/control/{w}" for w in control), *estimate]:
        msgs = topics[topic]
        assert len(msgs) == len(keep), topic
        log = np.array([m[0] for m in msgs], dtype=float)
        assert np.all(np.diff(log) > 0), f"{topic}: log times not increasing"
        np.testing.assert_allclose(log, t_ns, atol=1e3)  # 1 us
        schema = msgs[0][2]
        assert schema.encoding == "jsonschema"
        spec = json.loads(schema.data)
        assert spec["type"] == "object"
        for _, msg, _ in msgs[:: max(len(msgs) // 10, 1)]:
            assert set(spec["required"]) <= set(msg), topic
    vehicle_t = np.array([m[1]["t"] for m in topics["/vehicle"]])
    np.testing.assert_allclose(vehicle_t, result.time_s[keep], atol=1e-9)
    vx = np.array([m[1]["vx"] for m in topics["/vehicle"]])
    np.testing.assert_allclose(vx, result.vx_mps[keep], rtol=1e-9, atol=1e-9)
    # /tf: one transform for the chassis and each wheel, at 50 Hz
    tf_keep = kept_indices(result, 50.0)
    assert len(topics["/tf"]) == (1 + len(WHEELS)) * len(tf_keep)
    tf_log = np.array([m[0] for m in topics["/tf"]], dtype=float)
    assert np.all(np.diff(tf_log) >= 0)
    assert len(topics["/scene"]) == 1
    return metadata


# --------------------------------------------------------------------------- a normal run
@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    s = load_scenario(NO_ABS, SHORT)
    run = run_scenario(s, out, progress=False)
    return s, out, run


def test_run_writes_every_output(short_run):
    _, out, run = short_run
    for name in ("summary.json", "run.mcap", "run.rrd", "plots.png", "forces.png"):
        assert (out / name).stat().st_size > 0, name
    assert run.summary["status"] == "ok", run.summary["message"]
    assert run.paths == {"summary": out / "summary.json", "mcap": out / "run.mcap",
                         "rrd": out / "run.rrd", "plots": out / "plots.png",
                         "forces": out / "forces.png",
                         "resolved": out / "scenario.resolved.yaml",
                         "provenance": out / "provenance.json", "series": out / "series.npz"}
    for name in ("scenario.resolved.yaml", "provenance.json", "series.npz"):
        assert (out / name).stat().st_size > 0, name
    assert isinstance(run, runner.RunResult) and "_result" not in run.summary
    with pytest.raises(dataclasses.FrozenInstanceError):
        run.result = None


def test_summary_names_the_engine_when_the_result_does(short_run):
    _, out, run = short_run
    data = json.loads((out / "summary.json").read_text())
    engine = getattr(run.result, "engine", None)
    if engine is None:
        assert "engine" not in data
    else:
        assert data["engine"] == engine
        assert data["engine_reason"] == getattr(run.result, "engine_reason", None)


def test_prepare_gives_the_driver_objects():
    from brakesim.driver import DriverBrake, Steering, YawHoldDriver

    kw = runner.prepare(load_scenario(NO_ABS))
    assert isinstance(kw["brake"], DriverBrake) and isinstance(kw["steer"], Steering)
    assert kw["brake"].full_torque_nm == (2500.0, 2500.0, 1200.0, 1200.0)
    kw = runner.prepare(load_scenario(ROOT / "scenarios" / "split_mu.yaml"))
    assert isinstance(kw["steer"], YawHoldDriver)


def test_mcap_reads_back_with_counts_from_the_time_base(short_run):
    s, out, run = short_run
    result = run.result
    assert s.outputs.rate_hz == 200.0
    metadata = check_recording(out / "run.mcap", result, s.outputs.rate_hz, WHEELS)
    assert metadata["brakesim"]["scenario_name"] == s.name
    assert metadata["brakesim"]["status"] == "ok"


def test_rrd_passes_rerun_verify(short_run):
    _, out, _ = short_run
    exe = shutil.which("rerun")
    assert exe is not None, "the rerun CLI (installed with rerun-sdk) is missing"
    proc = subprocess.run([exe, "rrd", "verify", str(out / "run.rrd")], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    # rerun exits 0 on a file it does not recognise at all, so check it counted ours
    assert "1 file verified without error" in proc.stdout + proc.stderr


def test_summary_json_has_every_key(short_run):
    _, out, run = short_run
    summary = run.summary
    data = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(data)
    assert set(data["wheels"]) == set(WHEELS)
    for w in WHEELS:
        assert WHEEL_KEYS <= set(data["wheels"][w])
    result = run.result
    assert data["status"] == "ok"
    assert data["scenario"] == "dry_100kmh_no_abs" and data["model"] == "full_car"
    assert data["steps"] == len(result.time_s)  # one logged sample per step
    assert data["sim_time_s"] == pytest.approx(result.time_s[-1], abs=1e-12)
    assert data["v0_mps"] == pytest.approx(30 / 3.6, rel=1e-3)
    assert data["stopping_distance_m"] > 0 and data["final_speed_mps"] < 0.05
    assert data["controllers"] == dict.fromkeys(WHEELS, "slip_pid")
    for key in SUMMARY_KEYS - {"wall_time_s"}:
        assert data[key] == summary[key], key


def test_no_controller_means_no_control_topics(tmp_path):
    s = load_scenario(NO_ABS, ["v0_kmh=20", "sim.duration_s=0.3", "outputs.rrd=false",
                               "outputs.plots=false", "outputs.rate_hz=100"])
    run = run_scenario(s, tmp_path, progress=False)
    check_recording(tmp_path / "run.mcap", run.result, 100.0, ())
    assert not (tmp_path / "run.rrd").exists() and not (tmp_path / "plots.png").exists()


def test_outputs_false_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = load_scenario(NO_ABS, ["v0_kmh=20", "sim.duration_s=0.3", "sim.expect_stop=false"])
    run = run_scenario(s, tmp_path / "out", progress=False, outputs=False)
    assert run.summary["status"] == "ok" and run.paths == {}
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- failures
class _NanAboveSlip:
    """A tyre that returns NaN forces once the braking slip exceeds ``limit`` (a model
    evaluated outside its range), delegating everything else to ``tyre``."""

    def __init__(self, tyre, limit: float = 0.05) -> None:
        self._tyre = tyre
        self._limit = limit

    def __getattr__(self, name):
        return getattr(self._tyre, name)

    def on_surface(self, surface):
        return _NanAboveSlip(self._tyre.on_surface(surface), self._limit)

    def forces(self, kappa, alpha, fz):
        if -kappa > self._limit:
            return math.nan, math.nan
        return self._tyre.forces(kappa, alpha, fz)


@pytest.fixture(scope="module")
def diverged_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("diverged")
    mp = pytest.MonkeyPatch()
    tyre_of = runner._tyre
    mp.setattr(runner, "_tyre", lambda s: _NanAboveSlip(tyre_of(s)))
    try:
        s = load_scenario(NO_ABS, ["v0_kmh=40", "sim.duration_s=2", "outputs.plots=false"])
        run = run_scenario(s, out, progress=False)
    finally:
        mp.undo()
    return s, out, run


def test_diverged_run_stops_with_status_time_and_state(diverged_run):
    s, out, run = diverged_run
    summary, result = run.summary, run.result
    assert summary["status"].startswith("diverged: non-finite tyre state at t = ")
    message = summary["message"]
    match = re.match(r"t = (\d+\.\d+) s: .*non-finite.* wheel (\w+)", message)
    assert match, message
    assert match.group(2) in WHEELS
    assert re.search(r"omega ?= ?-?\d", message), f"no wheel state in: {message}"
    # it stopped at once: the reported time is the last simulated step, well before the end
    assert float(match.group(1)) == pytest.approx(result.time_s[-1], abs=2 * result.dt_s)
    assert 0.2 < result.time_s[-1] < 1.0
    data = json.loads((out / "summary.json").read_text())
    assert data["status"] == summary["status"] and data["message"] == summary["message"]
    assert np.all(np.isfinite(result.vx_mps))  # the non-finite step was not logged
    check_recording(out / "run.mcap", result, s.outputs.rate_hz, ())
    assert (out / "run.rrd").stat().st_size > 0


@pytest.fixture(scope="module")
def interrupted_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("interrupted")
    mp = pytest.MonkeyPatch()
    prepare = runner.prepare

    def interrupting(s):
        kwargs = prepare(s)
        brake = kwargs["brake"]

        def wrapped(t):
            if t >= 0.5:
                raise KeyboardInterrupt
            return brake(t)

        return {**kwargs, "brake": wrapped}

    mp.setattr(runner, "prepare", interrupting)
    try:
        s = load_scenario(NO_ABS, ["sim.duration_s=3", "outputs.plots=false",
                                   "control.kind=slip_pid"])
        run = run_scenario(s, out, progress=False)
    finally:
        mp.undo()
    return s, out, run


def test_interrupted_run_leaves_a_finished_recording(interrupted_run):
    s, out, run = interrupted_run
    summary, result = run.summary, run.result
    assert summary["status"] == "interrupted"
    assert summary["message"] == "interrupted at t = 0.5000 s"
    # every step before t = 0.5 s was simulated and logged, none after
    assert result.time_s[-1] == pytest.approx(0.5 - result.dt_s, abs=1e-9)
    assert len(result.time_s) == round(0.5 / result.dt_s)
    check_recording(out / "run.mcap", result, s.outputs.rate_hz, WHEELS)
    topics, _ = read_mcap(out / "run.mcap")
    assert topics["/vehicle"][-1][0] == round(0.495e9)  # the last 200 Hz sample before 0.5 s
    data = json.loads((out / "summary.json").read_text())
    assert data["status"] == "interrupted"


@pytest.mark.parametrize("which", ["diverged_run", "interrupted_run"])
def test_mcap_metadata_records_the_run_status(which, request):
    """The recording says how the run ended: ``"<status>: <message>"``."""
    _, out, run = request.getfixturevalue(which)
    summary = run.summary
    _, metadata = read_mcap(out / "run.mcap")
    assert metadata["brakesim"]["status"] == f"{summary['status']}: {summary['message']}"


# --------------------------------------------------------------------------- metrics
def constant_decel(v0: float, a: float, t_brake: float, n: int, dt: float = 0.001):
    """A synthetic stop: speed v0 until t_brake, then falling at ``a`` to rest."""
    base = make_result(n, WHEELS, with_control=False, dt_s=dt, v0_mps=v0)
    t = base.time_s
    v = np.where(t < t_brake, v0, np.maximum(v0 - a * (t - t_brake), 0.0))
    brake = (t >= t_brake - 1e-12).astype(float)
    # a uniform dry road (peak mu 1.17) under every wheel
    wheels = {name: dataclasses.replace(w, mu=np.full(n, 1.17)) for name, w in base.wheels.items()}
    return dataclasses.replace(base, vx_mps=v, vy_mps=np.zeros(n), driver_brake=brake,
                               wheels=wheels)


@pytest.mark.parametrize(("v0", "a", "t_brake"), [(25.0, 8.0, 0.0), (30.0, 6.5, 0.5),
                                                  (12.0, 2.0, 0.25)])
def test_kpis_of_a_constant_deceleration(v0, a, t_brake):
    """Stopping distance v0^2/(2a), MFDD = mean decel = a, to 1e-3 relative (the stop is
    taken at 0.05 m/s, which changes the distance by (0.05/v0)^2 < 2e-5); stopping time
    (v0 - 0.05)/a to 1e-6."""
    n = int((t_brake + v0 / a + 0.3) / 0.001)
    res = constant_decel(v0, a, t_brake, n)
    k = summarize(res)
    assert k["v_brake_mps"] == pytest.approx(v0, rel=1e-12)
    assert k["stopping_distance_m"] == pytest.approx(v0**2 / (2 * a), rel=1e-3)
    assert k["stopping_time_s"] == pytest.approx((v0 - 0.05) / a, rel=1e-6)
    assert k["mfdd_mps2"] == pytest.approx(a, rel=1e-3)
    assert k["mean_decel_mps2"] == pytest.approx(a, rel=1e-3)
    assert k["peak_mu"] == pytest.approx(1.17, rel=1e-9)
    assert k["adhesion_utilisation"] == pytest.approx(a / (1.17 * G), rel=1e-3)


def _fl_locked(t0_s: float, t1_s: float):
    """v = 20 - 5 t (1 ms rows) with FL at slip 1 for t0_s <= t < t1_s (0.05 otherwise):
    the Result and its wheels."""
    res = constant_decel(20.0, 5.0, 0.0, 4200)
    t = res.time_s
    wheels = dict(res.wheels)
    wheels["FL"] = dataclasses.replace(
        wheels["FL"], slip=np.where((t >= t0_s) & (t < t1_s), 1.0, 0.05))
    return res, wheels


def test_locked_time_counts_samples_above_lock_slip_at_speed():
    """A wheel held at slip 1 for 0.8 s while v > 2.5 m/s is locked for 0.8 s (one sample)."""
    res, wheels = _fl_locked(1.0, 1.8)
    k = summarize(dataclasses.replace(res, wheels=wheels))
    assert k["wheels"]["FL"]["locked_time_s"] == pytest.approx(0.8, abs=1.5e-3)
    assert k["wheels"]["FL"]["max_slip"] == 1.0
    assert k["wheels"]["FR"]["locked_time_s"] == 0.0


def test_locked_time_counts_above_the_controllers_hand_over_speed():
    """v = 20 - 5 t and FL at slip 1 from t = 3.0 s (5 m/s) to 3.6 s (2 m/s): with a
    controller handing over at 4.17 m/s, FL is locked while v > 4.17, 0.166 s (t < 3.166
    s); without one, while v > 2.5 m/s (Table 3.1's v_on), 0.5 s. One sample (1 ms)."""
    res, wheels = _fl_locked(3.0, 3.6)
    plain = summarize(dataclasses.replace(res, wheels=wheels))
    assert plain["wheels"]["FL"]["lock_above_mps"] == 2.5
    assert plain["wheels"]["FL"]["locked_time_s"] == pytest.approx(0.5, abs=1.5e-3)
    with_c = make_result(4200, WHEELS, dt_s=0.001, v0_mps=20.0)
    control = {n: dataclasses.replace(c, handover_speed_mps=4.17)
               for n, c in with_c.control.items()}
    k = summarize(dataclasses.replace(res, wheels=wheels, control=control))
    assert k["wheels"]["FL"]["lock_above_mps"] == 4.17
    assert k["wheels"]["FL"]["locked_time_s"] == pytest.approx((20.0 - 4.17) / 5.0 - 3.0,
                                                                abs=1.5e-3)
    assert k["wheels"]["FL"]["max_slip"] == 1.0


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize("overrides", [
    ["v0_kmh=30"],  # a stop that comes to rest long before sim.duration_s
    ["v0_kmh=30", "driver.brake.level=0.05", "sim.duration_s=1", "sim.expect_stop=false"],
])
def test_progress_bar_reaches_100_percent_when_the_run_ends(overrides, monkeypatch):
    """On a terminal the bar's last frame is full (30 of 30, 100 %) for a stop that ends
    at rest (reference: its final speed is below ``sim.stop_speed_mps``) and for a
    manoeuvre that ends moving when ``sim.duration_s`` is up; the wall clock is faked so
    that the bar shows at once."""
    clock = iter(range(10**6))
    monkeypatch.setattr(runner.time, "perf_counter", lambda: float(next(clock)))
    err = _Terminal()
    monkeypatch.setattr(runner.sys, "stderr", err)
    s = load_scenario(ROOT / "scenarios" / "quarter_car_dry_100kmh.yaml", overrides)
    run = run_scenario(s, progress=True, outputs=False)
    frames = [f for f in err.getvalue().split("\r") if f.strip()]
    assert frames, err.getvalue()
    last = frames[-1]
    assert "[" + "#" * 30 + "]" in last and "100 %" in last, last
    if s.sim.expect_stop:
        assert run.summary["status"] == "ok" and run.result.speed()[-1] < s.sim.stop_speed_mps
    else:
        assert run.result.time_s[-1] == pytest.approx(s.sim.duration_s, abs=2 * s.sim.dt_s)
    first = frames[0]
    assert "#" * 30 not in first  # it starts short of full
