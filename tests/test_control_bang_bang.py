"""``bang_bang``: the relay law of MATLAB's sldemo_absbrake, and a dry stop with it.

References: the law as stated in brakesim.control.bang_bang's docstring, integrated by
hand here (a ramp of ``n rate h`` after ``n`` samples below the set-point, clipped to the
driver's torque; a fall of ``rate h`` per sample above set-point + hysteresis; direction
kept inside the band) and as an independent plain-Python relay run on a random slip
sequence; tolerance 1e-9 N m absolute (sums of the same steps in another order). The stop
is the shipped scenarios/bang_bang_dry_100kmh.yaml against dry_100kmh_no_abs.yaml.
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest
from factories import make_measurement

from brakesim.control import make_controller, params_class, registry
from brakesim.control.bang_bang import BangBangParams
from brakesim.core.records import CONTROL_INPUT, MEASUREMENT, TELEMETRY

H = 0.001
RATE = 5000.0
STEP = RATE * H
SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def bang(**params):
    return make_controller("bang_bang", params, wheel="FL", is_front=True, sample_time_s=H)


def meas(slip: float, t_dr: float = 1500.0):
    return make_measurement(slip, 20.0, t_dr)


def test_ramp_below_the_setpoint_is_n_rate_h_clipped_to_the_driver():
    c = bang(setpoint=0.2, rate_nmps=RATE, hysteresis=0.02)
    for n in range(1, 401):
        u = c.update(meas(0.1, t_dr=1500.0))
        assert u == pytest.approx(min(n * STEP, 1500.0), abs=1e-9)
        assert c.state == "apply" and not c.active
    assert u == 1500.0  # reached the driver's torque at n = 300 and stays there


def test_falls_above_setpoint_plus_hysteresis_and_keeps_direction_in_the_band():
    c = bang(setpoint=0.2, rate_nmps=RATE, hysteresis=0.02)
    for _ in range(200):
        c.update(meas(0.1))
    t0 = 200 * STEP
    u = c.update(meas(0.21))  # inside the band while applying: still rises
    assert c.state == "apply" and u == pytest.approx(t0 + STEP, abs=1e-9)
    for n in range(1, 51):
        u = c.update(meas(0.3))
        assert c.state == "release" and c.active
        assert u == pytest.approx(t0 + STEP - n * STEP, abs=1e-9)
    t1 = u
    u = c.update(meas(0.205))  # inside the band while releasing: still falls
    assert c.state == "release" and u == pytest.approx(t1 - STEP, abs=1e-9)
    u = c.update(meas(0.15))  # below the set-point: rises again
    assert c.state == "apply" and u == pytest.approx(t1, abs=1e-9)
    assert c.active  # engaged since the first release


def test_never_below_zero_nor_above_the_driver_and_off_when_released():
    c = bang()
    for _ in range(100):
        assert c.update(meas(0.9)) == 0.0  # releasing from 0: stays at 0
    for _ in range(500):
        c.update(meas(0.0))
    assert c.update(meas(0.0, t_dr=800.0)) == 800.0  # a lighter pedal is followed at once
    assert c.update(meas(0.0, t_dr=0.0)) == 0.0
    assert c.state == "off" and not c.active
    assert c.update(meas(0.0)) == pytest.approx(STEP, abs=1e-12)  # a new stop from 0


def _reference(slips, drivers, sp, hyst, step):
    """The relay of the module docstring, written independently."""
    torque, direction, out = 0.0, 0, []
    for lam, t_dr in zip(slips, drivers, strict=True):
        if t_dr <= 0.0:
            torque, direction = 0.0, 0
            out.append(0.0)
            continue
        if lam > sp + hyst:
            direction = -1
        elif lam < sp or direction == 0:
            direction = 1
        torque = min(max(torque + direction * step, 0.0), t_dr)
        out.append(torque)
    return out


def test_random_slip_sequence_follows_an_independent_relay():
    rng = random.Random(4)
    slips = [min(max(0.2 + 0.15 * np.sin(k / 37.0) + rng.gauss(0.0, 0.03), 0.0), 1.0)
             for k in range(5000)]
    drivers = [0.0 if 2000 <= k < 2100 else 1800.0 + 300.0 * np.sin(k / 500.0)
               for k in range(5000)]
    c = bang(setpoint=0.18, rate_nmps=8000.0, hysteresis=0.03)
    got = [c.update(meas(s, d)) for s, d in zip(slips, drivers, strict=True)]
    want = _reference(slips, drivers, 0.18, 0.03, 8000.0 * H)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-9)


def test_registered_and_dispatched_like_every_kind():
    assert "bang_bang" in registry.KINDS
    assert params_class("bang_bang") is BangBangParams
    assert registry.mode_names("bang_bang") == ("off", "apply", "release")
    c, own = bang(), bang()
    bank, why = registry.compile_bank([c])
    assert why == "" and bank.codes[0] == registry.CODES["bang_bang"]
    m, ci, tel = np.zeros(1, MEASUREMENT), np.zeros(1, CONTROL_INPUT), np.zeros(1, TELEMETRY)
    for k in range(600):
        x = meas(0.1 if (k // 50) % 2 else 0.4)
        m[0], ci[0] = x[1:6], (x[0],) + x[6:] + (0.0,)
        u = registry.update(bank.codes[0], bank.params[0], bank.state[0], m[0], ci[0], tel[0])
        assert u == own.update(x)
        assert registry.mode_names("bang_bang")[tel[0]["mode"]] == own.state


@pytest.mark.parametrize("kwargs, field", [({"setpoint": 1.2}, "setpoint"),
                                           ({"rate_nmps": 0.0}, "rate_nmps"),
                                           ({"hysteresis": -0.1}, "hysteresis")])
def test_invalid_params_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        BangBangParams(**kwargs)


def test_dry_stop_never_locks_long_and_beats_no_abs():
    from brakesim.runner import run_scenario
    from brakesim.scenario import load_scenario

    def run(name):
        s = load_scenario(SCENARIOS / f"{name}.yaml")
        return run_scenario(s, None, progress=False, outputs=False).summary

    bb, locked = run("bang_bang_dry_100kmh"), run("dry_100kmh_no_abs")
    assert bb["status"] == "ok" and bb["final_speed_mps"] < 0.5
    assert all(w["controller"] == "bang_bang" for w in bb["wheels"].values())
    # locked: slip > 0.9 above 2.5 m/s; the relay keeps every wheel rolling
    assert all(w["locked_time_s"] <= 0.05 for w in bb["wheels"].values()), bb["wheels"]
    assert bb["stopping_distance_m"] < 0.9 * locked["stopping_distance_m"]
