"""The gain-scheduled slip loop against references built here, not by brakesim.analysis.

References: python-control ``stability_margins`` on the loop assembled in this file with
``control.tf`` (plant (3.4), PID (3.11), the 70 rad/s lag) and the delay either exact,
``exp(-j w tau)`` on an ``frd``, or a Pade(8) transfer function (polynomial crossings); and
numpy roots of the closed-loop characteristic polynomial with a Pade(5) delay. The gain
at each speed is computed here from the tuning's fields, K(v) = gain max(v, v_min)/v_ref.
The tuning is read from ``PID_TUNINGS`` (never copied), so the checks follow a retune.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from brakesim.analysis import (
    Actuator,
    Controller,
    analyse_loop,
    controller_from_pid,
    critical_speed,
    pade_closed_loop_poles,
    speed_loop,
    stable_gain_intervals,
)
from brakesim.control.pid import PID_TUNINGS, PidParams

TUNING = PID_TUNINGS["car_scheduled"]
RHO_V = 0.344 / 1.7  # r / J of the full car (models/full_car.xml)
OMEGA_ACT, TAU = 70.0, 0.010  # the EMB of section 3.5
# worst case on dry asphalt (the full car's front corner: about -164 m/s^2) and the set-point
# slip 0.17, a hair below the friction peak (a slow stable pole)
GAMMA_WORST, GAMMA_PEAK = -160.0, 0.0336


def _gain(v: float, p: PidParams = TUNING) -> float:
    """K(v) from the tuning's fields, written out here."""
    assert p.schedule_ref_speed_mps > 0, "car_scheduled is expected to be scheduled"
    return p.gain * max(v, p.schedule_min_speed_mps) / p.schedule_ref_speed_mps


def _rational(v: float, gamma_v: float, k: float) -> ct.TransferFunction:
    """R(s) G_cal(s) G(s) with the tuning's zeros and pole and the gain ``k``."""
    s = ct.tf("s")
    pid = (k * (1 + TUNING.tau1_s * s) * (1 + TUNING.tau2_s * s)
           / (s * (1 + TUNING.filter_s * s)))
    return pid * ct.tf([OMEGA_ACT], [1, OMEGA_ACT]) * ct.tf([RHO_V / v], [1, gamma_v / v])


def _margins(sys_or_frd) -> dict:
    """python-control's margins: the crossovers and PMs, the gain margins above and below."""
    gm, pm, _, _, wgc, _ = ct.stability_margins(sys_or_frd, returnall=True)
    gm = np.asarray(gm)
    up, down = gm[gm > 1], gm[gm < 1]
    return {"wgc": np.asarray(wgc), "pm": np.asarray(pm),
            "gm_db": 20 * np.log10(up.min()) if up.size else None,
            "gm_lo_db": 20 * np.log10(down.max()) if down.size else None}


def _report(v: float, gamma_v: float):
    loop = speed_loop(v, controller=controller_from_pid(TUNING), actuator=Actuator(OMEGA_ACT, TAU),
                      rho_v=RHO_V, gamma_v=gamma_v)
    return analyse_loop(loop, v)


CASES = ([(v, GAMMA_PEAK) for v in (2.0, 4.17, 10.0, 25.0, 40.0)]
         + [(v, GAMMA_WORST) for v in (8.0, 10.0, 15.0, 25.0, 40.0)])


@pytest.mark.parametrize("v, gamma_v", CASES)
def test_scheduled_margins_match_python_control(v, gamma_v):
    """At five speeds on each linearisation (2 m/s is below the schedule's floor): the
    crossover to 1e-4 relative, the phase margin to 0.05 deg and both gain margins to
    0.01 dB against the exact-delay frd; to 1e-4, 0.05 deg and 0.05 dB against Pade(8)."""
    rep = _report(v, gamma_v)
    assert rep.stable, f"car_scheduled unstable at {v} m/s on gamma_v = {gamma_v}"
    rational = _rational(v, gamma_v, _gain(v))
    w = np.logspace(-2, 3.7, 8000)  # the delay turns < 0.02 rad per step below 1000 rad/s
    pn, pd = ct.pade(TAU, 8)
    refs = [(_margins(ct.frd(rational(1j * w) * np.exp(-1j * w * TAU), w)), 0.01),
            (_margins(rational * ct.tf(pn, pd)), 0.05)]
    for ref, gm_tol in refs:
        k = int(np.argmin(np.abs(ref["wgc"] - rep.crossover_rad_s)))
        assert rep.crossover_rad_s == pytest.approx(ref["wgc"][k], rel=1e-4)
        assert rep.phase_margin_deg == pytest.approx(ref["pm"][k], abs=0.05)
        assert rep.gain_margin_db == pytest.approx(ref["gm_db"], abs=gm_tol)
        if ref["gm_lo_db"] is None:
            assert rep.lower_gain_margin_db is None
        else:
            assert rep.lower_gain_margin_db == pytest.approx(ref["gm_lo_db"], abs=gm_tol)
    # the lower gain margin exists exactly when the plant is open-loop unstable
    assert (rep.lower_gain_margin_db is not None) == (gamma_v < 0)


def test_controller_from_pid_is_the_tunings_parallel_form():
    """R(s) of the analysis equals PidParams' own D + Ki/s + B/(T s + 1) at five
    frequencies (1e-12 relative), and the two schedules give the same K(v) (1e-12)."""
    for name, p in PID_TUNINGS.items():
        c = controller_from_pid(p)
        d, b, ki = p.parallel_form()
        s = 1j * np.array([0.3, 3.0, 30.0, 300.0, 3000.0])
        fixed = c.at_speed(p.schedule_ref_speed_mps or 1.0)
        ref = d + ki / s + (b / (p.filter_s * s + 1) if p.filter_s > 0 else 0.0)
        scale = p.gain_scale(p.schedule_ref_speed_mps or 1.0)
        np.testing.assert_allclose(np.squeeze(fixed.tf()(s)), scale * ref, rtol=1e-12,
                                   err_msg=name)
        for v in (0.5, 2.5, 7.0, 40.0):
            assert c.gain_at(v) == pytest.approx(p.gain_at(v), rel=1e-12)
    with pytest.raises(ValueError, match="at_speed"):
        controller_from_pid(TUNING).tf()
    with pytest.raises(ValueError, match="lead"):
        controller_from_pid(PidParams(gain=1.0, tau1_s=0.1, tau2_s=0.0, filter_s=0.01,
                                      integral=False))


def _char_poly(v: float, gamma_v: float, k: float, order: int = 5) -> np.ndarray:
    """Closed-loop characteristic polynomial with a Pade(order) delay, written out here."""
    pn, pd = ct.pade(TAU, order)
    r_num = k * np.polymul([TUNING.tau1_s, 1.0], [TUNING.tau2_s, 1.0])
    r_den = np.polymul([1.0, 0.0], [TUNING.filter_s, 1.0])
    num = np.polymul(np.polymul(r_num, [OMEGA_ACT]), np.polymul([RHO_V / v], pn))
    den = np.polymul(np.polymul(r_den, [1.0, OMEGA_ACT]), np.polymul([1.0, gamma_v / v], pd))
    n = max(len(num), len(den))
    return np.pad(den, (n - len(den), 0)) + np.pad(num, (n - len(num), 0))


def _rhp(v: float, gamma_v: float, k: float) -> int:
    return int(np.sum(np.roots(_char_poly(v, gamma_v, k)).real > 0))


@pytest.mark.parametrize("gamma_v", [GAMMA_WORST, GAMMA_PEAK])
def test_scheduled_critical_speed_brackets_the_closed_loop_poles(gamma_v):
    """The critical speed of the scheduled loop (schedule applied at each speed): 0.5 %
    above it the Pade(5) closed loop, with K(v) computed here, has no right-half-plane
    pole; 0.5 % below it has one at least. (Pade(5) of 10 ms is exact to 1e-6 in phase
    below 300 rad/s, well past the crossovers here.)"""
    cs = critical_speed(controller=controller_from_pid(TUNING), actuator=Actuator(OMEGA_ACT, TAU),
                        rho_v=RHO_V, gamma_v=gamma_v)
    assert cs.v_mps is not None and cs.transitions == 1
    above, below = cs.v_mps * 1.005, cs.v_mps * 0.995
    assert _rhp(above, gamma_v, _gain(above)) == 0
    assert _rhp(below, gamma_v, _gain(below)) > 0


@pytest.mark.parametrize("v, gamma_v", [(4.17, GAMMA_WORST), (10.0, GAMMA_WORST),
                                        (2.0, GAMMA_PEAK), (25.0, GAMMA_PEAK)])
def test_stable_gain_interval_edges_against_pade_poles(v, gamma_v):
    """Inside each stable gain interval (1 % in from its ends) the Pade(5) closed loop has
    no right-half-plane pole, 1 % outside a finite end it has one; the interval contains
    1 exactly when the Nyquist verdict is stable."""
    k = _gain(v)
    loop = speed_loop(v, controller=controller_from_pid(TUNING), actuator=Actuator(OMEGA_ACT, TAU),
                      rho_v=RHO_V, gamma_v=gamma_v)
    intervals = stable_gain_intervals(loop)
    assert intervals, "no stable gain at all"
    for lo, hi in intervals:
        assert hi < 100, "the delay bounds the gain"
        assert _rhp(v, gamma_v, k * hi * 0.99) == 0 and _rhp(v, gamma_v, k * hi * 1.01) > 0
        if lo > 0:
            assert _rhp(v, gamma_v, k * lo * 1.01) == 0 and _rhp(v, gamma_v, k * lo * 0.99) > 0
        else:
            assert _rhp(v, gamma_v, k * 1e-3) == 0
    inside = any(lo < 1 < hi for lo, hi in intervals)
    assert inside == analyse_loop(loop, v).stable
    assert inside == (int(np.sum(pade_closed_loop_poles(loop).real > 0)) == 0)


def test_fixed_controller_is_its_own_schedule():
    """An unscheduled controller keeps its gain at every speed; a scheduled one is clamped
    at its floor and proportional above it."""
    fixed = Controller("PID", 24000.0, 0.05, 0.05, 0.002)
    assert fixed.at_speed(3.0) is fixed and fixed.gain_at(0.1) == 24000.0
    sched = Controller("PID", 24000.0, 0.05, 0.05, 0.002, schedule_ref_speed_mps=20.0,
                       schedule_min_speed_mps=5.0)
    assert sched.gain_at(1.0) == sched.gain_at(5.0) == pytest.approx(6000.0)
    assert sched.gain_at(40.0) == pytest.approx(48000.0)
    assert not sched.at_speed(40.0).scheduled and sched.at_speed(40.0).k == pytest.approx(48000)
