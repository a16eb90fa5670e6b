"""The compiled stepping loop (brakesim._fused_numba) against the per-step loop of sim.py,
and the brake applied outside MuJoCo's constraint solver while a wheel slides.

The per-step loop (Python glue around the compiled contact and controllers) and the
plain-Python reference stay the references: the compiled loop must give the same Result
bit for bit, the plain-Python one to the stated tolerances.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("numba")

from brakesim import _fused_numba as fn  # noqa: E402
from brakesim import sim  # noqa: E402
from brakesim.runner import pedal_profile, prepare  # noqa: E402
from brakesim.scenario import BrakeProfile, load_scenario  # noqa: E402
from brakesim.tyre import Burckhardt  # noqa: E402
from brakesim.vehicle import Vehicle  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SC = ROOT / "scenarios"

pytestmark = pytest.mark.skipif(not fn.available(), reason="MuJoCo's C library not bound")


def _arrays(obj, prefix=""):
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, np.ndarray):
            yield prefix + f.name, v


def assert_same_result(a, b):
    """Every series, the energy, the step count, status and message equal."""
    assert (a.status, a.message, a.steps) == (b.status, b.message, b.steps)
    assert a.energy == b.energy
    for name, x in _arrays(a):
        np.testing.assert_array_equal(x, getattr(b, name), err_msg=name)
    assert set(a.wheels) == set(b.wheels) and set(a.control) == set(b.control)
    for w in a.wheels:
        for name, x in _arrays(a.wheels[w]):
            np.testing.assert_array_equal(x, getattr(b.wheels[w], name), err_msg=f"{w}.{name}")
    for w in a.control:
        for name, x in _arrays(a.control[w]):
            np.testing.assert_array_equal(x, getattr(b.control[w], name),
                                          err_msg=f"{w}.control.{name}")


class _Calls:
    def __init__(self):
        self.n = 0

    def wrap(self, f):
        def counted(*a, **k):
            self.n += 1
            return f(*a, **k)

        return counted


def run_both(monkeypatch, kwargs_of):
    """(per-step loop, compiled loop) Results of the same stop; checks the compiled loop ran."""
    calls = _Calls()
    monkeypatch.setattr(sim, "_fused_available", lambda: False)
    ref = sim.simulate(**kwargs_of())
    monkeypatch.undo()
    monkeypatch.setattr(fn, "run_steps", calls.wrap(fn.run_steps))
    fast = sim.simulate(**kwargs_of())
    monkeypatch.undo()
    assert calls.n > 0, "the compiled loop did not run"
    return ref, fast


CASES = [
    # four slip controllers to standstill (low-speed hold, stop hold)
    ("dry_100kmh.yaml", []),
    # locked wheels, no controller
    ("dry_100kmh_no_abs.yaml", ["v0_kmh=60"]),
    # pulsed pedal (apply, release, apply), controllers re-armed
    ("repeated_braking_dry.yaml", []),
    # select-low on the rear axle, a slow EMB that releases fast
    ("dry_100kmh.yaml", ["control.select_low_rear=true", "actuator.bandwidth_radps=40",
                         "actuator.release_rate_limit_nmps=20000"]),
    # a road that changes under the wheels (patches), cut by its duration while rolling
    ("mu_jump_dry_to_snow.yaml", ["sim.duration_s=2.5"]),
    # front axle regulated, rear with the driver's torque; ramped pedal with release
    ("dry_100kmh.yaml", ["control.rear={kind: none}", "driver.brake.profile=ramp",
                         "driver.brake.ramp_s=0.4", "driver.brake.release_s=2.0"]),
    # the quarter car (one wheel)
    ("quarter_car_dry_100kmh.yaml", ["sim.duration_s=2"]),
    # steering (a ramp into a curve): the profiles go to the loop as tables; the set-point
    # follows the steering angle
    ("braking_in_turn.yaml", ["sim.duration_s=3"]),
    # rear relative slip (front open loop, then with front slip control), deceleration
    ("rear_relative_slip.yaml", ["sim.duration_s=3"]),
    ("rear_relative_slip_front_pid.yaml", []),
    ("dry_100kmh_no_abs.yaml", ["control.kind=deceleration", "sim.duration_s=3"]),
    # the rule-based (Bosch-type phase) ABS
    ("dry_100kmh_no_abs.yaml", ["control.kind=rule_based", "sim.duration_s=3"]),
    # Magic Formula tyres (the .tir file's coefficients in the compiled contact step)
    ("dry_100kmh_magic_formula.yaml", ["sim.duration_s=2"]),
    # split-mu: a driver who holds the heading (compiled), select-low on the rear axle;
    # without ABS the car spins
    ("split_mu.yaml", ["sim.duration_s=3"]),
    ("split_mu_no_abs.yaml", ["sim.duration_s=3"]),
    # sensors: noise (more than one table of draws), an encoder, the speed estimate
    ("dry_100kmh.yaml", ["sensors.omega_noise_radps=0.2", "sensors.seed=3"]),
    ("wet_100kmh.yaml", ["sensors.encoder_teeth=96", "sensors.encoder_window_s=0.004",
                         "sensors.speed_source=estimated", "sim.duration_s=3"]),
    # no settling: the tables start with the run
    ("dry_100kmh.yaml", ["sim.settle_s=0", "sim.duration_s=1", "driver.steer.angle_deg=0.5"]),
]


@pytest.mark.parametrize("name,over", CASES, ids=[f"{n}{'+' if o else ''}{len(o)}"
                                                  for n, o in CASES])
def test_compiled_loop_gives_the_per_step_loops_result_bit_for_bit(monkeypatch, name, over):
    s = load_scenario(SC / name, over)
    ref, fast = run_both(monkeypatch, lambda: prepare(s))
    assert len(ref.time_s) > 100
    assert_same_result(ref, fast)


def test_compiled_loop_logs_every_nth_step_and_streams_chunks(monkeypatch):
    s = load_scenario(SC / "dry_100kmh.yaml", ["sim.duration_s=1.5"])
    chunks_ref, chunks = [], []
    sinks = iter([chunks_ref, chunks])  # the first run is the per-step loop's

    def kw():
        return {**prepare(s), "log_every": 3, "on_chunk": next(sinks).append,
                "chunk_steps": 97}

    ref, fast = run_both(monkeypatch, kw)
    assert_same_result(ref, fast)
    assert len(fast.time_s) == math.ceil(1.5 / 0.001 / 3)
    assert [len(c.time_s) for c in chunks] == [len(c.time_s) for c in chunks_ref]
    np.testing.assert_array_equal(np.concatenate([c.time_s for c in chunks]), fast.time_s)
    np.testing.assert_array_equal(
        np.concatenate([c.wheels["FL"].slip for c in chunks]), fast.wheels["FL"].slip)


@pytest.mark.parametrize("name,over", [
    ("dry_100kmh.yaml", []), ("rear_relative_slip_front_pid.yaml", []), ("split_mu.yaml", []),
    ("dry_100kmh_no_abs.yaml", ["control.kind=rule_based"]),
    ("dry_100kmh.yaml", ["sensors.omega_noise_radps=0.2", "sensors.encoder_teeth=96",
                         "sensors.encoder_window_s=0.004", "sensors.speed_source=estimated"]),
])
def test_compiled_loop_agrees_with_the_plain_python_reference(name, over):
    """A 4 s ABS stop (slip control; front slip and rear relative slip control; split-mu
    with the heading-holding driver; with noise, an encoder and the speed estimate):
    positions within 1e-6 m and forces within 1e-3 N of the plain-Python loop (contact,
    sensors and controllers in Python, the same formulas), the same FSM states at every
    sample."""
    s = load_scenario(SC / name, ["sim.duration_s=4", *over])
    ref = sim.simulate(**prepare(s), accelerate=False)
    fast = sim.simulate(**prepare(s))
    assert ref.status == fast.status == "ok" and ref.steps == fast.steps
    np.testing.assert_allclose(fast.x_m, ref.x_m, atol=1e-6)
    for w in ref.wheels:
        np.testing.assert_allclose(fast.wheels[w].fx_n, ref.wheels[w].fx_n, atol=1e-3)
        np.testing.assert_array_equal(fast.control[w].state, ref.control[w].state)
    assert fast.energy["brake_J"] == pytest.approx(ref.energy["brake_J"], rel=1e-9)


def test_an_interrupt_while_streaming_keeps_what_was_simulated():
    s = load_scenario(SC / "dry_100kmh.yaml")
    seen = []

    def on_chunk(chunk):
        seen.append(chunk)
        if len(seen) == 2:
            raise KeyboardInterrupt

    r = sim.simulate(**prepare(s), on_chunk=on_chunk, chunk_steps=500)
    assert r.status == "interrupted"
    assert r.message == f"interrupted at t = {1000 * 0.001:.4f} s"
    assert len(r.time_s) == 1000  # the two chunks handed over
    np.testing.assert_array_equal(r.time_s, np.concatenate([c.time_s for c in seen]))


class _NanTyre(Burckhardt):
    """A Burckhardt tyre whose forces are not finite (on every surface)."""

    def __init__(self):
        super().__init__("dry_asphalt")
        self._c = (math.nan, *self._c[1:])

    def on_surface(self, surface):
        return self


def test_non_finite_tyre_force_in_the_compiled_loop_is_reported(monkeypatch):
    calls = _Calls()
    monkeypatch.setattr(fn, "run_steps", calls.wrap(fn.run_steps))
    tyre = _NanTyre()
    brake = pedal_profile(BrakeProfile())
    full = [2500.0, 2500.0, 1200.0, 1200.0]

    def drv(t):
        return [brake(t) * q for q in full]

    drv.pedal_row, drv.full_nm, drv.pedal_of = brake.row, full, drv
    r = sim.simulate(vehicle="full_car", tyre=tyre, v0_mps=20.0, duration_s=1.0, brake=drv)
    assert r.status == "diverged"
    assert r.message.startswith("while settling on the springs, t = -0.5000 s: non-finite "
                                "tyre state at wheel FL")
    assert calls.n == 1


@pytest.mark.parametrize("profile", [
    BrakeProfile(),
    BrakeProfile(profile="ramp", ramp_s=0.7, start_s=0.3, level=0.8, release_s=1.6),
    BrakeProfile(profile="step", ramp_s=0.0, release_s=0.9),
    BrakeProfile(profile="pulses", start_s=0.2, period_s=0.9, on_s=0.4, count=3,
                 ramp_s=0.05, level=0.6),
    BrakeProfile(profile="none"),
])
def test_compiled_pedal_is_the_python_pedal_bit_for_bit(profile):
    python = pedal_profile(profile)
    row = np.asarray(python.row, dtype=float)
    t = 0.0
    for _ in range(4000):  # the loop's times: a sum of 1 ms steps from -0.5 s
        t_rel = t - 0.5
        assert fn.pedal_level(t_rel, row) == python(t_rel), t_rel
        t += 0.001


def test_sliding_wheel_brake_is_the_emb_torque_outside_the_solver(monkeypatch):
    """While a wheel spins it is braked by exactly its EMB torque through qfrc_applied
    (no constraint rows); near rest by the joint friction. A run with the joint friction
    alone (the brake of a constraint solver throughout) stops within 1e-9 m of it: the
    saturated friction constraint transmits the same torque."""
    import mujoco

    s = load_scenario(SC / "dry_100kmh_no_abs.yaml", ["v0_kmh=50"])
    kw = prepare(s)
    veh = kw["vehicle"]
    dofs = [w.spin_dof for w in veh.wheels]
    act_adr = [int(veh.model.actuator_actadr[w.actuator]) for w in veh.wheels]
    seen = {"applied": 0, "friction": 0}
    step1 = mujoco.mj_step1

    def checking(m, d):
        for q, a in zip(dofs, act_adr, strict=True):
            tb, om = d.act[a], d.qvel[q]
            if d.qfrc_applied[q] != 0.0:
                assert m.dof_frictionloss[q] == 0.0
                assert d.qfrc_applied[q] == -math.copysign(tb, om)
                assert abs(om) > sim.SLIDE_MIN_RADPS
                seen["applied"] += 1
            elif tb > 0.0:
                assert m.dof_frictionloss[q] == tb
                seen["friction"] += 1
        step1(m, d)

    monkeypatch.setattr(sim, "_fused_available", lambda: False)
    monkeypatch.setattr(mujoco, "mj_step1", checking)
    mixed = sim.simulate(**kw, accelerate=False)
    monkeypatch.setattr(mujoco, "mj_step1", step1)
    assert seen["applied"] > 100 and seen["friction"] > 100
    monkeypatch.setattr(sim, "SLIDE_MIN_RADPS", math.inf)
    friction = sim.simulate(**prepare(s), accelerate=False)
    assert mixed.status == friction.status == "ok"
    assert mixed.x_m[-1] == pytest.approx(friction.x_m[-1], abs=1e-9)
    assert mixed.energy["brake_J"] == pytest.approx(friction.energy["brake_J"], rel=1e-9)


def test_wheel_orientations_against_scipy_rotations(monkeypatch):
    """World orientation of a wheel = chassis * Rz(steer) * Ry(spin), compiled and numpy
    versions both against scipy's rotation composition (1e-12 on the quaternion, sign
    aligned)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(3)
    n = 200
    chassis = rng.standard_normal((n, 4))
    chassis /= np.linalg.norm(chassis, axis=1, keepdims=True)
    steer = 0.4 * rng.standard_normal((2, n))
    spin = 30.0 * rng.standard_normal((2, n))
    fast = sim._wheel_quats(chassis, steer, spin)
    monkeypatch.setattr(sim, "numba_available", lambda: False)
    plain = sim._wheel_quats(chassis, steer, spin)
    for j in range(2):
        ref = (Rotation.from_quat(chassis, scalar_first=True)
               * Rotation.from_euler("z", steer[j][:, None])
               * Rotation.from_euler("y", spin[j][:, None]))
        q = ref.as_quat(scalar_first=True)
        for got in (fast[j], plain[j]):
            sign = np.sign(np.sum(got * q, axis=1))[:, None]
            np.testing.assert_allclose(got, sign * q, atol=1e-12)


def test_python_profiles_go_to_the_compiled_loop_as_tables(monkeypatch):
    """A brake given as a plain function and a steering function: the compiled loop runs
    (more than one table of 512 steps) and gives the per-step loop's Result."""
    def kw():
        return dict(vehicle="full_car", tyre=Burckhardt("wet_asphalt"), v0_mps=25.0,
                    duration_s=2.2, brake=lambda t: [2000.0 * min(t / 0.3, 1.0)] * 2
                    + [900.0] * 2, steer=lambda t: 0.02 * math.sin(3.0 * t))

    ref, fast = run_both(monkeypatch, kw)
    assert len(ref.time_s) > 3 * 512
    assert np.ptp(fast.driver_steer_rad) > 0.03
    assert_same_result(ref, fast)


def test_an_exception_in_a_profile_comes_at_its_own_time(monkeypatch):
    """A profile that fails at t = 0.8 s fails the compiled run as it fails the per-step
    one (although its table is filled ahead), and a KeyboardInterrupt from it stops the run
    at that time with everything before it kept."""
    def failing(t):
        if t >= 0.8:
            raise ValueError("no pedal beyond 0.8 s")
        return [1500.0] * 4

    for use_fused in (False, True):
        if not use_fused:
            monkeypatch.setattr(sim, "_fused_available", lambda: False)
        with pytest.raises(ValueError, match="beyond 0.8"):
            sim.simulate(vehicle="full_car", tyre=Burckhardt(), v0_mps=20.0, duration_s=2.0,
                         brake=failing)
        monkeypatch.undo()

    def interrupting(t):
        if t >= 0.8:
            raise KeyboardInterrupt
        return [1500.0] * 4

    ref, fast = run_both(monkeypatch, lambda: dict(
        vehicle="full_car", tyre=Burckhardt(), v0_mps=20.0, duration_s=2.0,
        brake=interrupting))
    assert fast.status == "interrupted"
    # the first logged time at or beyond 0.8 s (a sum of 1 ms steps) is never simulated
    assert fast.time_s[-1] < 0.8 <= fast.time_s[-1] + 0.001 + 1e-9
    assert_same_result(ref, fast)


def test_a_small_mujoco_arena_runs_the_per_step_loop(tmp_path):
    """MuJoCo's errors end the process when its step is called from compiled code, so a
    model with a tiny arena runs the per-step loop, where an overflow is an exception."""
    import mujoco

    from brakesim.vehicle import models_dir

    text = (models_dir() / "quarter_car.xml").read_text().replace(
        '<compiler angle="radian" autolimits="true"/>',
        '<compiler angle="radian" autolimits="true"/>\n  <size memory="800"/>')
    assert 'memory="800"' in text
    path = tmp_path / "small.xml"
    path.write_text(text)
    with pytest.raises(mujoco.FatalError, match="out of memory"):
        sim.simulate(vehicle=Vehicle(path), tyre=Burckhardt(), v0_mps=10.0, duration_s=1.0,
                     brake=lambda t: [1500.0])


def test_inputs_the_compiled_loop_cannot_take_are_refused_or_run_per_step(monkeypatch):
    """A brake giving the wrong number of torques fails on both paths with the same
    message; a wrapper of the runner's brake is evaluated as a Python profile; an empty
    select-low group is refused."""
    import functools

    bad = dict(vehicle="full_car", tyre=Burckhardt(), v0_mps=10.0, duration_s=0.5,
               brake=lambda t: [1000.0, 1000.0])
    msgs = []
    for fused in (False, True):
        if not fused:
            monkeypatch.setattr(sim, "_fused_available", lambda: False)
        with pytest.raises(ValueError, match="gave 2 torques for 4 wheels") as e:
            sim.simulate(**bad)
        msgs.append(str(e.value))
        monkeypatch.undo()
    assert msgs[0] == msgs[1]

    s = load_scenario(SC / "dry_100kmh_no_abs.yaml", ["sim.duration_s=1"])
    kw = prepare(s)
    inner = kw["brake"]

    @functools.wraps(inner)  # copies the pedal attributes, but halves the torque
    def half(t):
        return [0.5 * q for q in inner(t)]

    r = sim.simulate(**{**kw, "brake": half})
    full = sim.simulate(**prepare(s))
    assert r.wheels["FL"].driver_torque_nm.max() == pytest.approx(
        0.5 * full.wheels["FL"].driver_torque_nm.max(), rel=1e-12)
    with pytest.raises(ValueError, match="names no wheel"):
        sim.simulate(**{**prepare(s), "select_low": [()]})


def test_a_run_with_no_logged_sample_is_the_same_on_both_paths(monkeypatch):
    """Four controllers, a tyre that fails while the car settles: no sample, no series."""
    s = load_scenario(SC / "dry_100kmh.yaml")
    ref, fast = run_both(monkeypatch, lambda: {**prepare(s), "tyre": _NanTyre()})
    assert fast.status == "diverged" and len(fast.time_s) == 0 and fast.control == {}
    assert_same_result(ref, fast)


def test_the_compiled_loop_is_found_in_the_cache_and_the_cli_says_when_it_is_not(
        monkeypatch, capsys):
    import argparse
    import os

    from brakesim import cli

    fn.warm_up()
    if os.access(os.path.join(os.path.dirname(fn.__file__), "__pycache__"), os.W_OK):
        assert fn.compiled_on_disk()
    cli._say_if_compiling(argparse.Namespace(quiet=False))
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(fn, "compiled_on_disk", lambda: False)
    cli._say_if_compiling(argparse.Namespace(quiet=False))
    assert "compiling brakesim's stepping loop" in capsys.readouterr().err
    cli._say_if_compiling(argparse.Namespace(quiet=True))
    assert capsys.readouterr().err == ""


def test_chunks_match_when_the_last_step_fills_one(monkeypatch):
    """A stop whose logged rows are a whole number of chunks: the last chunk is handed over
    as the per-step loop does (within the step that filled it), the same lengths, step
    counts and statuses on both paths."""
    s = load_scenario(SC / "quarter_car_dry_100kmh_no_abs.yaml", ["v0_kmh=30"])
    n = len(sim.simulate(**prepare(s)).time_s)
    for size in (n, n // 2) if n % 2 == 0 else (n,):
        seen = [[], []]
        sinks = iter(seen)

        def kw(size=size, sinks=sinks):
            return {**prepare(s), "on_chunk": next(sinks).append, "chunk_steps": size}

        ref, fast = run_both(monkeypatch, kw)
        assert_same_result(ref, fast)
        got = [[(len(c.time_s), c.steps, c.status) for c in chunks] for chunks in seen]
        assert got[0] == got[1] and sum(x[0] for x in got[0]) == n


def test_models_with_mujoco_contacts_run_the_per_step_loop(tmp_path, monkeypatch):
    """MuJoCo contacts could outgrow any arena; such a model runs per step (where an
    overflow is an exception, not the end of the process)."""
    from brakesim.vehicle import models_dir

    text = (models_dir() / "quarter_car.xml").read_text()
    assert 'contact="disable"' in text
    path = tmp_path / "contacts.xml"
    path.write_text(text.replace('<flag contact="disable"/>', '')
                    .replace('contype="0" conaffinity="0"', 'contype="1" conaffinity="1"'))
    calls = _Calls()
    monkeypatch.setattr(fn, "run_steps", calls.wrap(fn.run_steps))
    r = sim.simulate(vehicle=Vehicle(path), tyre=Burckhardt(), v0_mps=10.0, duration_s=0.2)
    assert r.status == "ok" and calls.n == 0
