"""Gain bounds (3.1), (3.9), (3.13)/(3.14) against roots of the characteristic polynomials
(3.6)-(3.12) built here with numpy, and the linearisation against finite differences of the
nonlinear quarter-car slip equation written in this file."""

import numpy as np
import pytest

from brakesim.analysis import (
    Controller,
    kappa_from_plant,
    kappa_worst_case,
    open_loop_pole,
    pid_routh_bound,
    slip_plant_from_vehicle,
    stability_bounds,
    vehicle_for_plant,
)
from brakesim.analysis._friction import BURCKHARDT

G = 9.81
RHO_V, GAMMA_V = 0.3, -60.0  # plant (3.4)
M, J, R, N = 225.0, 1.0, 0.3, 1.5


def _mu(lam, c):
    return c[0] * (1 - np.exp(-c[1] * lam)) - c[2] * lam


def _rho_gamma(v, lam, c, m=M, j=J, r=R, n=N):
    h = 1e-7
    mu1 = (_mu(lam + h, c) - _mu(lam - h, c)) / (2 * h)
    return r / (j * v), mu1 * n * G / v * ((1 - lam) + m * r**2 / j)


def _max_real(poly):
    return float(np.roots(poly).real.max())


@pytest.mark.parametrize("v", [2.0, 10.0, 40.0])
def test_p_bound_3_1_worst_case_over_surfaces(v):
    kap = kappa_worst_case(m_kg=M, j_kgm2=J, r_m=R, load_factor=N).value_nm
    lam = np.linspace(0, 1, 4001)
    root_above, root_below = -np.inf, -np.inf
    for c in BURCKHARDT.values():
        rho, gamma = _rho_gamma(v, lam, c)
        # chi = s + gamma + K rho (single real root)
        root_above = max(root_above, float(np.max(-(gamma + 1.001 * kap * rho))))
        root_below = max(root_below, float(np.max(-(gamma + 0.999 * kap * rho))))
    assert root_above < 0 < root_below


@pytest.mark.parametrize("v", [2.0, 10.0, 40.0])
def test_pi_bound_3_9(v):
    rho, gamma = RHO_V / v, GAMMA_V / v
    tau = 0.05
    b = stability_bounds(kappa_from_plant(rho_v=RHO_V, gamma_v=GAMMA_V),
                         controller=Controller("PI", 1.0, tau))["pi_min_gain_3_9_nmps"]
    for k, stable in [(1.001 * b, True), (0.999 * b, False)]:
        assert (_max_real([1.0, k * rho * tau + gamma, k * rho]) < 0) is stable


def test_integral_only_never_stabilises_unstable_plant():
    rho, gamma = RHO_V / 10, GAMMA_V / 10
    for k in [1.0, 1e3, 1e6]:
        assert _max_real([1.0, gamma, k * rho]) > 0  # (3.6)


@pytest.mark.parametrize("v", [2.0, 10.0, 40.0])
def test_pid_bounds_3_13_and_exact_routh(v):
    t1 = t2 = 0.05
    t = 0.002
    rho, gamma = RHO_V / v, GAMMA_V / v
    ctrl = Controller("PID", 12000.0, t1, t2, t)
    out = stability_bounds(kappa_from_plant(rho_v=RHO_V, gamma_v=GAMMA_V), controller=ctrl,
                           rho_v=RHO_V, speeds_mps=[v])
    b313 = out["pid_min_gain_3_13_nmps"]
    exact = out["pid_speed_dependent"][0]["min_gain_exact_routh_nmps"]

    def chi(k):  # (3.12), T gamma kept
        return [t, k * rho * t1 * t2 + t * gamma + 1, gamma + k * rho * (t1 + t2), k * rho]

    assert _max_real(chi(0.999 * b313)) > 0  # (3.13) is necessary
    assert _max_real(chi(1.001 * exact)) < 0  # the exact bound is sufficient ...
    assert _max_real(chi(0.999 * exact)) > 0  # ... and tight
    assert exact > b313  # (3.13) alone is slightly optimistic
    assert _max_real(chi(1.001 * b313)) > 0
    assert out["meets"] == {"3.13": True, "3.14": True, "exact_routh": True}


def test_pid_routh_bound_matches_root_scan():
    rho, gamma, t1, t2, t = 0.05, -40.0, 0.02, 0.08, 0.05  # T > tau1 + tau2 is not needed
    ks = np.linspace(1.0, 3e4, 30001)
    stable = [(_max_real([t, k * rho * t1 * t2 + t * gamma + 1,
                          gamma + k * rho * (t1 + t2), k * rho]) < 0) for k in ks]
    first = ks[int(np.argmax(stable))]
    assert all(stable[int(np.argmax(stable)):])
    bound = pid_routh_bound(rho=rho, gamma=gamma, tau1_s=t1, tau2_s=t2, t_s=t)
    assert bound == pytest.approx(first, abs=1.0)


def test_linearisation_matches_finite_differences_of_slip_equation():
    m, j, r, fz, v = 225.0, 1.0, 0.3, 3300.0, 15.0
    c = BURCKHARDT["wet_asphalt"]

    def lam_dot(lam, tb):  # quarter car with v frozen (module docstring of plant.py)
        return -(1 / v) * ((1 - lam) / m + r**2 / j) * fz * _mu(lam, c) + r / (j * v) * tb

    for lam0 in [0.05, 0.3, 0.8]:
        h = 1e-6
        a = (lam_dot(lam0 + h, 100.0) - lam_dot(lam0 - h, 100.0)) / (2 * h)
        b = (lam_dot(lam0, 100.0 + 1.0) - lam_dot(lam0, 100.0 - 1.0)) / 2.0
        full = slip_plant_from_vehicle(v, lam0, "wet_asphalt", m_kg=m, j_kgm2=j, r_m=r,
                                       fz_n=fz, include_mu_term=True)
        seed = slip_plant_from_vehicle(v, lam0, "wet_asphalt", m_kg=m, j_kgm2=j, r_m=r,
                                       fz_n=fz)
        assert full.pole_radps == pytest.approx(a, rel=1e-6)
        assert full.rho == pytest.approx(b, rel=1e-9)
        assert seed.gamma - full.gamma == pytest.approx(_mu(lam0, c) * fz / (m * v), rel=1e-9)


def test_open_loop_pole_and_back_solved_vehicle():
    c = BURCKHARDT["dry_asphalt"]
    back = vehicle_for_plant(rho_v=0.3, gamma_v=-60.0, slip=0.62, surface="dry_asphalt",
                             load_factor=1.5, r_m=0.3)
    rho, gamma = _rho_gamma(1.0, 0.62, c, m=back["m_kg"], j=back["j_kgm2"], r=0.3, n=1.5)
    assert rho == pytest.approx(0.3, rel=1e-9)
    assert gamma == pytest.approx(-60.0, rel=1e-5)
    lam = np.linspace(0, 1, 11)
    p = open_loop_pole(lam, "dry_asphalt", load_factor=N, m_kg=M, j_kgm2=J, r_m=R)
    _, g = _rho_gamma(1.0, lam, c)
    np.testing.assert_allclose(p, np.maximum(-g, 0.0), rtol=1e-6, atol=1e-9)
