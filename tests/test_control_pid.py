"""PID (3.11): discretisation against python-control, anti-windup, bumpless re-init.

References: continuous step responses from ``control.step_response`` of ``control.tf``
built from the textbook coefficients (not from brakesim's parallel form); the
anti-windup loop is a plain Euler integration of the design chapter's stable slip model
``G_lambda^st(s) = (0.3 / v) / (s + 60 / v)`` at v = 20 m/s.
"""

from __future__ import annotations

import dataclasses

import control
import numpy as np
import pytest

from brakesim.control.pid import (
    PID_STATE,
    PID_TUNINGS,
    PidParams,
    pid_advance,
    pid_output,
    pid_record,
    pid_reset,
    pid_set_output,
)

H = 0.001  # 1 kHz


class Pid:
    """The kernels of brakesim.control.pid on one PID_PARAMS / PID_STATE record pair."""

    def __init__(self, params: PidParams, sample_time_s: float) -> None:
        self._arrays = (pid_record(params, sample_time_s), np.zeros(1, PID_STATE))
        self.p, self.s = self._arrays[0][0], self._arrays[1][0]  # views: writes land

    def reset(self, bias_nm: float) -> None:
        pid_reset(self.s, bias_nm)

    def output(self, e: float, v_mps: float = 0.0) -> float:
        return pid_output(self.p, self.s, e, v_mps)

    def set_output(self, u_nm: float) -> None:
        pid_set_output(self.p, self.s, u_nm)

    def advance(self, applied_nm: float) -> None:
        pid_advance(self.p, self.s, applied_nm)

    @property
    def output_nm(self) -> float:
        return float(self.s["output_nm"])


def _discrete_step(params: PidParams, n: int) -> np.ndarray:
    pid = Pid(params, H)
    pid.reset(0.0)
    out = np.empty(n)
    for k in range(n):
        u = pid.output(1.0)
        pid.advance(u)  # linear operation: applied torque = controller torque
        out[k] = u
    return out


def _continuous_step(num: list[float], den: list[float], n: int) -> np.ndarray:
    t = np.arange(n) * H
    return control.step_response(control.tf(num, den), T=t).outputs


# (params, textbook numerator, textbook denominator)
CASES = {
    # (3.17): 12000 (1 + s/20)^2 / (s (1 + s/500))
    "seed_3_17": (PID_TUNINGS["seed_3_17"], [12000 / 400, 12000 * 2 / 20, 12000], [1 / 500, 1, 0]),
    # PI (3.7): K (tau s + 1) / s
    "pi": (PidParams(gain=800.0, tau1_s=0.03, tau2_s=0.0, filter_s=0.0), [800 * 0.03, 800], [1, 0]),
    # P (Figure 3.2): K
    "p": (
        PidParams(gain=1000.0, tau1_s=0.0, tau2_s=0.0, filter_s=0.0, integral=False),
        [1000.0],
        [1.0],
    ),
    # I (3.5): K / s
    "i": (PidParams(gain=500.0, tau1_s=0.0, tau2_s=0.0, filter_s=0.0), [500.0], [1, 0]),
    # lead without integral: K (tau s + 1) / (T s + 1)
    "lead": (
        PidParams(gain=300.0, tau1_s=0.02, tau2_s=0.0, filter_s=0.004, integral=False),
        [300 * 0.02, 300],
        [0.004, 1],
    ),
    # PID with distinct zeros and a slower filter
    "pid_distinct": (
        PidParams(gain=5000.0, tau1_s=0.1, tau2_s=0.01, filter_s=0.005),
        [5000 * 0.001, 5000 * 0.11, 5000],
        [0.005, 1, 0],
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_step_response_matches_continuous_tf(name: str) -> None:
    # The ZOH (step-invariant) discretisation is exact for a step: the discrete samples
    # equal the continuous response at t = k h. Tolerance: 1e-9 relative to the largest
    # value (floating point only).
    params, num, den = CASES[name]
    n = 400
    disc = _discrete_step(params, n)
    cont = _continuous_step(num, den, n)
    scale = float(np.max(np.abs(cont)))
    np.testing.assert_allclose(disc, cont, rtol=0.0, atol=1e-9 * scale)


def test_tustin_would_differ_so_the_step_test_can_fail() -> None:
    # Guard on the test itself: a Tustin discretisation of (3.17) is visibly different
    # from the continuous step at 1 kHz, so the exact match above is a real check.
    num, den = CASES["seed_3_17"][1:]
    d = control.c2d(control.tf(num, den), H, method="tustin")
    n = 50
    tustin = control.step_response(d, T=np.arange(n) * H).outputs
    cont = _continuous_step(num, den, n)
    assert np.max(np.abs(tustin - cont)) > 100.0  # N m


def _windup_run(tracking_s: float, cap_until_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Slip loop: d lambda/dt = -gamma lambda + rho (T - T0), lambda in [0, 1].

    gamma = 60/v, rho = 0.3/v at v = 20 m/s (the design chapter's G_lambda^st); T0 = 1000 N m is the
    torque that balances the road at zero slip. Until ``cap_until_s`` the applied torque
    is capped at 900 N m (e.g. a light driver), so the set-point 0.1 is unreachable and a
    plain integrator winds up.
    """
    pid = Pid(dataclasses.replace(PID_TUNINGS["seed_3_17"], tracking_s=tracking_s), H)
    pid.reset(0.0)
    rho, gamma, t0 = 0.3 / 20.0, 60.0 / 20.0, 1000.0
    lam = 0.0
    n = int((cap_until_s + 1.5) / H)
    ts = np.arange(n) * H
    lams = np.empty(n)
    for k in range(n):
        cap = 900.0 if ts[k] < cap_until_s else 3000.0
        u = pid.output(0.1 - lam)
        ua = min(max(u, 0.0), cap)
        pid.advance(ua)
        for _ in range(10):  # plant at 10 kHz, torque held (ZOH)
            lam += 1e-4 * (-gamma * lam + rho * (ua - t0))
            lam = min(max(lam, 0.0), 1.0)
        lams[k] = lam
    return ts, lams


def test_anti_windup_limits_overshoot_after_saturation() -> None:
    ts, lam_aw = _windup_run(tracking_s=0.1, cap_until_s=1.0)
    _, lam_plain = _windup_run(tracking_s=0.0, cap_until_s=1.0)
    _, lam_free = _windup_run(tracking_s=0.1, cap_until_s=0.0)
    after = ts >= 1.0
    over_aw = lam_aw[after].max() - 0.1
    over_plain = lam_plain[after].max() - 0.1
    over_free = lam_free.max() - 0.1  # same loop, never saturated
    # Bound: 0.015 slip above the set-point, and at most 25 % of the wound-up overshoot.
    assert over_aw < 0.015
    assert over_plain > 0.05
    assert over_aw < 0.25 * over_plain
    # Anti-windup recovers like the unsaturated loop (within 0.002 slip).
    assert over_aw < over_free + 0.002
    # Both eventually regulate (integral action kept): within 0.002 at the end.
    assert abs(lam_aw[-1] - 0.1) < 0.002


def test_manual_tracking_settles_at_driver_plus_ki_tt_e() -> None:
    # In manual mode the applied torque is the driver's; for a constant error the
    # back-calculation gives u = T_dr + Ki h e / beta ~ T_dr + Ki T_t e.
    p = PID_TUNINGS["seed_3_17"]
    pid = Pid(p, H)
    pid.reset(0.0)
    for _ in range(5000):
        u = pid.output(-0.05)
        pid.advance(1500.0)
    beta = -np.expm1(-H / p.tracking_s)
    assert u == pytest.approx(1500.0 + p.gain * H * -0.05 / beta, rel=1e-6)
    assert u < 1500.0 / 1.02  # would activate (3.19): the controller wants less


def test_set_output_is_bumpless_and_has_no_derivative_kick() -> None:
    pid = Pid(PID_TUNINGS["seed_3_17"], H)
    pid.reset(1000.0)
    pid.output(0.05)
    pid.advance(1000.0)
    pid.output(-0.1)
    pid.set_output(1200.0)
    u0 = pid.output_nm
    assert u0 == 1200.0
    pid.advance(1200.0)
    # With a constant error the next outputs move by the integral only: Ki h e per step.
    u1 = pid.output(-0.1)
    assert u1 - 1200.0 == pytest.approx(12000.0 * H * -0.1, rel=1e-9)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"gain": 0.0}, "gain"),
        ({"tau1_s": -1.0}, "tau1_s"),
        ({"filter_s": 0.0}, "tau2_s"),  # two zeros need the filter pole
        ({"integral": False}, "tau2_s"),  # two zeros without integral: improper
        ({"integral": False, "filter_s": 0.0, "tau2_s": 0.0}, "tau1_s"),
        ({"tracking_s": -0.1}, "tracking_s"),
    ],
)
def test_invalid_params_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        PidParams(**kwargs)


@pytest.mark.parametrize("v_mps", [1.0, 2.5, 7.5, 15.0, 40.0])
def test_scheduled_gain_is_the_textbook_pid_at_that_speed(v_mps: float) -> None:
    # car_scheduled at a constant speed v is (3.11) with K(v) = K max(v, v_min) / v_ref:
    # its discrete step response equals the continuous one of that transfer function,
    # written here from the tuning's fields (not from PidParams' own methods). Tolerance:
    # 1e-9 relative to the largest value (floating point only).
    tuning = PID_TUNINGS["car_scheduled"]
    k = tuning.gain * max(v_mps, tuning.schedule_min_speed_mps) / tuning.schedule_ref_speed_mps
    t1, t2, tf = tuning.tau1_s, tuning.tau2_s, tuning.filter_s
    num, den = [k * t1 * t2, k * (t1 + t2), k], [tf, 1, 0]
    n = 400
    pid = Pid(tuning, H)
    pid.reset(0.0)
    disc = np.empty(n)
    for j in range(n):
        disc[j] = pid.output(1.0, v_mps)
        pid.advance(disc[j])
    cont = _continuous_step(num, den, n)
    np.testing.assert_allclose(disc, cont, rtol=0.0, atol=1e-9 * float(np.max(np.abs(cont))))


def test_a_gain_change_moves_no_torque() -> None:
    # The schedule scales the error's path, not the integral's memory: with zero error the
    # output holds whatever speed the car has (no bump when the speed changes), and with a
    # constant error the integral grows at K(v) e per second at every speed.
    tuning = PID_TUNINGS["car_scheduled"]
    pid = Pid(tuning, H)
    pid.reset(800.0)
    held = [pid.output(0.0, v) for v in (30.0, 10.0, 3.0)]
    assert held == [800.0, 800.0, 800.0]
    for v in (30.0, 6.0):
        pid = Pid(tuning, H)
        pid.reset(0.0)
        for _ in range(1000):  # 1 s of a constant error 0.01, filter long settled
            pid.advance(pid.output(0.01, v))
        rate = tuning.gain * v / tuning.schedule_ref_speed_mps * 0.01  # N m/s
        # integral after 1 s = rate * 1 s, plus the proportional K(v)(tau1+tau2-T) e
        prop = tuning.gain * v / tuning.schedule_ref_speed_mps * (
            tuning.tau1_s + tuning.tau2_s - tuning.filter_s) * 0.01
        assert pid.output_nm == pytest.approx(rate * 1.0 + prop, rel=2e-3)
