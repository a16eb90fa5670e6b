"""Loop analysis against python-control and polynomial roots computed independently here.

References: python-control ``stability_margins`` on the same loop (frd with the exact
delay, and a Pade-5 state-space series), and numpy roots of the closed-loop
characteristic polynomial with a Pade-5 delay assembled in this file.
"""

import control as ct
import numpy as np
import pytest

from brakesim.analysis import (
    Actuator,
    Controller,
    analyse_loop,
    critical_speed,
    nyquist_count,
    pade_closed_loop_poles,
    seed_3_17,
    speed_loop,
)

RHO_V, GAMMA_V = 0.3, -60.0  # plant (3.4)


def _pid_317_polys():
    # R = 12000 (1 + s/20)^2 / (s (1 + s/500)), written out independently
    num = 12000.0 * np.polymul([1 / 20, 1.0], [1 / 20, 1.0])
    den = np.polymul([1.0, 0.0], [1 / 500, 1.0])
    return num, den


def _char_poly_pade(v, ctrl_num, ctrl_den, omega_act, tau, gamma_v=GAMMA_V, order=5):
    """den_R den_A den_G den_P + num_R num_A num_G num_P, with Pade(order) of the delay."""
    pn, pd = ct.pade(tau, order)
    num = np.polymul(np.polymul(ctrl_num, [omega_act]), np.polymul([RHO_V / v], pn))
    den = np.polymul(np.polymul(ctrl_den, [1.0, omega_act]), np.polymul([1.0, gamma_v / v], pd))
    n = max(len(num), len(den))
    return np.pad(den, (n - len(den), 0)) + np.pad(num, (n - len(num), 0))


def _independent_rhp_count(v, ctrl_num, ctrl_den, omega_act=70.0, tau=0.010, **kw):
    roots = np.roots(_char_poly_pade(v, ctrl_num, ctrl_den, omega_act, tau, **kw))
    return int(np.sum(roots.real > 0)), float(roots.real.max())


@pytest.mark.parametrize("v", [5.0, 10.0, 20.0, 40.0])
def test_margins_match_python_control_frd_and_pade(v):
    rep = analyse_loop(speed_loop(v, controller=seed_3_17(), actuator=Actuator(),
                                  rho_v=RHO_V, gamma_v=GAMMA_V), v)
    s = ct.tf("s")
    rational = (12000 * (1 + s / 20) ** 2 / (s * (1 + s / 500)) * ct.tf([70], [1, 70])
                * ct.tf([RHO_V / v], [1, GAMMA_V / v]))
    w = np.logspace(-1, 3, 4000)
    _, pm_frd, _, _, wc_frd, _ = ct.stability_margins(
        ct.frd(rational(1j * w) * np.exp(-1j * w * 0.010), w))
    pn, pd = ct.pade(0.010, 5)
    pade_loop = ct.series(ct.ss(12000 * (1 + s / 20) ** 2 / (s * (1 + s / 500))),
                          ct.ss(ct.tf([70], [1, 70])), ct.ss(ct.tf(pn, pd)),
                          ct.ss(ct.tf([RHO_V / v], [1, GAMMA_V / v])))
    _, pm_pade, _, _, wc_pade, _ = ct.stability_margins(pade_loop)
    assert rep.stable
    assert rep.crossover_rad_s == pytest.approx(wc_frd, rel=1e-4)
    assert rep.crossover_rad_s == pytest.approx(wc_pade, rel=1e-4)
    assert rep.phase_margin_deg == pytest.approx(pm_frd, abs=0.05)
    assert rep.phase_margin_deg == pytest.approx(pm_pade, abs=0.05)
    assert rep.delay_margin_s == pytest.approx(np.radians(pm_frd) / wc_frd, rel=1e-3)


@pytest.mark.parametrize("v", [2.0, 3.0, 3.9, 4.1, 5.0, 10.0, 40.0])
def test_nyquist_count_matches_pade_poles_pid(v):
    num, den = _pid_317_polys()
    n_rhp, _ = _independent_rhp_count(v, num, den)
    count = nyquist_count(speed_loop(v, controller=seed_3_17(), actuator=Actuator(),
                                     rho_v=RHO_V, gamma_v=GAMMA_V))
    assert count.open_loop_rhp_poles == 1
    assert count.closed_loop_rhp_poles == n_rhp


@pytest.mark.parametrize("omega_act, tau", [(70.0, 0.010), (70.0, 0.050), (10.0, 0.010),
                                            (10.0, 0.030)])
def test_nyquist_count_matches_pade_poles_p_controller(omega_act, tau):
    v = 10.0
    n_rhp, _ = _independent_rhp_count(v, [1000.0], [1.0], omega_act, tau)
    loop = speed_loop(v, controller=Controller("P", 1000.0),
                      actuator=Actuator(omega_act, tau), rho_v=RHO_V, gamma_v=GAMMA_V)
    assert nyquist_count(loop).closed_loop_rhp_poles == n_rhp
    assert int(np.sum(pade_closed_loop_poles(loop, 5).real > 0)) == n_rhp


def test_nyquist_count_stable_plant_and_no_integrator():
    # stable plant (gamma sign flipped), P controller: no integrator, P = 0
    for v, k in [(10.0, 1000.0), (2.0, 20000.0)]:
        n_rhp, _ = _independent_rhp_count(v, [k], [1.0], gamma_v=60.0)
        loop = speed_loop(v, controller=Controller("P", k), actuator=Actuator(),
                          rho_v=RHO_V, gamma_v=60.0)
        c = nyquist_count(loop)
        assert c.open_loop_rhp_poles == 0 and c.integrators == 0
        assert c.closed_loop_rhp_poles == n_rhp


def test_bandwidth_is_minus_3db_of_exact_T():
    v = 20.0
    rep = analyse_loop(speed_loop(v, controller=seed_3_17(), actuator=Actuator(),
                                  rho_v=RHO_V, gamma_v=GAMMA_V), v)
    num, den = _pid_317_polys()
    wb = 2 * np.pi * rep.bandwidth_hz
    w = np.array([0.999 * wb, wb, 1.001 * wb])
    s = 1j * w
    ell = (np.polyval(num, s) / np.polyval(den, s) * 70 / (s + 70) * np.exp(-s * 0.010)
           * (RHO_V / v) / (s + GAMMA_V / v))
    t = np.abs(ell / (1 + ell))
    assert t[1] == pytest.approx(1 / np.sqrt(2), abs=1e-6)
    assert t[0] > 1 / np.sqrt(2) > t[2]
    # peak |T| from a dense independent grid
    wg = np.linspace(0.1, 500, 200000)
    sg = 1j * wg
    lg = (np.polyval(num, sg) / np.polyval(den, sg) * 70 / (sg + 70) * np.exp(-sg * 0.010)
          * (RHO_V / v) / (sg + GAMMA_V / v))
    assert rep.t_peak == pytest.approx(np.abs(lg / (1 + lg)).max(), rel=1e-4)


def test_critical_speed_brackets_independent_pole_check():
    cs = critical_speed(controller=seed_3_17(), actuator=Actuator(), rho_v=RHO_V,
                        gamma_v=GAMMA_V)
    assert cs.v_mps is not None and cs.transitions == 1
    num, den = _pid_317_polys()
    above, _ = _independent_rhp_count(cs.v_mps * 1.005, num, den)
    below, _ = _independent_rhp_count(cs.v_mps * 0.995, num, den)
    assert above == 0
    assert below > 0
