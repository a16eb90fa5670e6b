"""The linearised slip plant G_lambda(s) of eq. (3.2) agrees with the MuJoCo quarter car.

Method. The quarter car (``models/quarter_car.xml``: m = 225 kg, r = 0.3 m, J set by
``VehicleOverrides``) brakes on Burckhardt dry asphalt from ``v0`` with a constant torque
``T0`` chosen so that the static balance of the wheel holds a target slip on the stable
branch (lambda = 0.03 ... 0.07, before the peak at 0.17). After ``T_STEP_S`` (about ten time
constants of the slip) the torque steps by +1 % in one run and by -1 % in a second run.
The odd part of the two responses, ``(lambda_up - lambda_down) / 2``, is the small-signal
step response: it cancels the settling transient and the drift common to both runs and
the quadratic term of the friction curve. A first-order step with a dead time is fitted
to it (``curve_fit``) and gives the measured static gain and pole. They are compared with
``slip_plant_from_vehicle`` at the measured operating point: the mean wheel speed and
vertical load over the identification window, and the mean slip of the two runs. The
measured response is also compared sample by sample with ``lsim`` of the predicted
G_lambda(s).

Tolerances (measured agreement in brackets, shipped timestep dt = 1 ms):

- static gain rho/gamma within ``GAIN_TOL`` = 2 % (0.0-0.2 % with the mu term, 0.2-1.1 %
  with (3.2) as printed);
- pole -gamma within ``POLE_TOL`` = 6 % (-1.2 % ... +3.7 %; faster than predicted when
  gamma is large);
- lsim of G_lambda(s) within ``RESPONSE_TOL`` = 6 % of the step amplitude at every sample
  (1.4-3.9 %).

The gain does not depend on the speed (rho/gamma = r / (J gamma_v)). What remains between
the simulator and (3.2) is mostly in the pole, and each part was measured by changing one
setting:

- Time step. The tyre force of a step is computed from the slip at its start, so the
  simulated slip obeys ``d_lambda[k+1] = (1 - gamma dt) d_lambda[k]``. Its continuous
  equivalent ``-ln(1 - gamma dt)/dt ~ gamma (1 + gamma dt / 2)`` is 2-4 % faster at
  gamma = 48-80 rad/s (with dt = 0.25 ms the excess drops to under 1 %). The applied torque
  also reaches the wheel one step after the demand: the fitted dead time is 1 ms, and the
  lsim input is delayed by one step.
- Tyre relaxation. The force follows the transient slip lambda', which lags lambda by the
  secant relaxation length over v (about 0.3 ms here, with the 0.02 m relaxation length
  from which the simulator derives the carcass stiffness). The lag sits inside the wheel's
  own force feedback, so it makes the pole faster, by about gamma sigma / v: up to +0.6 %
  here, and +20 % with the default 0.25 m.
- Speed drift. v falls at about mu g (about 1.3 m/s over the 0.15 s window), and the pole
  scales as 1/v; G is evaluated at the mean speed, and the early, faster part of the
  response weighs more in the fit (-0.7 %).
- The mu term. Linearising the product (1 - lambda) mu exactly adds -mu Fz / (m v) to
  gamma (``include_mu_term=True``): 0.5 % of gamma at lambda = 0.05, 1 % at 0.07, and it
  is what the measured gain resolves. With constant torque
  the equilibrium slip does not depend on v, so the speed does not enter the slip
  equation to first order and the mu-term version is the exact linearisation; both are
  checked.
- Load. The quarter car has no suspension: Fz = m g to 1e-5 once it sits on its tyre.
- Actuator. The EMB is near-ideal (1e4 rad/s lag, no delay, no rate limit) and the brake
  acts as a saturated friction loss while the wheel spins, so the applied torque is the
  demand.

The test can fail: a prediction with J doubled (pole halves), with the sign of gamma
flipped (gain and pole change sign) or without the (1 - lambda) term (gain 4 % off) is
rejected, see ``test_wrong_plants_are_rejected``; the same changes made inside
``slip_plant_from_vehicle`` fail every comparison of this file.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import signal
from scipy.optimize import curve_fit

from brakesim.actuator import EmbParams
from brakesim.analysis._friction import mu
from brakesim.analysis.plant import Linearisation, slip_plant_from_vehicle
from brakesim.cli import main
from brakesim.sim import RunOptions, simulate
from brakesim.tyre import Burckhardt
from brakesim.vehicle import Vehicle, VehicleOverrides

SURFACE = "dry_asphalt"
M_KG = 225.0  # corner mass of models/quarter_car.xml (chassis 205 kg + wheel 20 kg)
R_M = 0.3  # rolling radius of models/quarter_car.xml
G_MPS2 = 9.81
NEAR_IDEAL_EMB = EmbParams(bandwidth_radps=1e4, delay_s=0.0, rate_limit_nmps=1e9)
RELAXATION_X_M = 0.02  # small, so that the tyre lag sigma/v stays well under 1 ms
T_STEP_S = 0.2  # constant torque before the perturbation (about ten slip time constants)
WINDOW_S = 0.15  # identification window after the step
STEP_FRACTION = 0.01  # +-1 % of the torque
GAIN_TOL = 0.02
POLE_TOL = 0.06
RESPONSE_TOL = 0.06

# (target slip, initial speed m/s, wheel inertia kg m^2). The inertia override sets the
# spin axis only; the wheel's other principal inertias are 0.6 kg m^2, so J above
# 1.2 kg m^2 does not compile (A + B >= C) and the second inertia tested is 0.6.
CASES = [
    (0.03, 40.0, 1.0),
    (0.05, 40.0, 1.0),
    (0.07, 40.0, 1.0),
    (0.05, 25.0, 1.0),
    (0.05, 40.0, 0.6),
]


@dataclass(frozen=True)
class Identified:
    """Small-signal step response of the simulated slip and its first-order fit."""

    target_slip: float
    j_kgm2: float
    dt_s: float
    slip: float  # mean slip of the up and down runs over the window
    pre_step_slip: float  # slip just before the step (the equilibrium of T0)
    v_mps: float  # mean wheel speed over the window
    fz_n: float  # mean vertical load over the window
    torque_step_nm: float
    time_s: np.ndarray  # from the step
    response: np.ndarray  # odd part of the slip response
    gain: float  # measured static gain, slip per N m
    pole_radps: float  # measured pole (negative: stable)
    dead_time_s: float


def hold_torque(slip: float, j_kgm2: float) -> float:
    """Constant brake torque whose wheel equilibrium is ``slip``: r T / J = a Fz mu(slip)."""
    fz = M_KG * G_MPS2
    return j_kgm2 / R_M * ((1.0 - slip) / M_KG + R_M**2 / j_kgm2) * fz * mu(slip, SURFACE)


def _first_order_step(t, k, a, td):
    return k * (1.0 - np.exp(-a * np.clip(t - td, 0.0, None)))


@functools.cache
def identify(target_slip: float, v0_mps: float, j_kgm2: float) -> Identified:
    vehicle = Vehicle("quarter_car", actuators=NEAR_IDEAL_EMB,
                      overrides=VehicleOverrides(wheel_inertia_kgm2=j_kgm2))
    assert vehicle.mass_kg == pytest.approx(M_KG)
    assert vehicle.rolling_radius_m == pytest.approx(R_M)
    t0 = hold_torque(target_slip, j_kgm2)
    tyre = Burckhardt(SURFACE, relaxation_length_x_m=RELAXATION_X_M)
    runs = []
    for sign in (1.0, -1.0):
        level = t0 * (1.0 + sign * STEP_FRACTION)
        res = simulate(
            vehicle=vehicle, tyre=tyre, road=SURFACE, v0_mps=v0_mps,
            duration_s=T_STEP_S + WINDOW_S, options=RunOptions(settle_s=0.05),
            brake=lambda t, level=level: [level if t >= T_STEP_S - 1e-9 else t0],
        )
        assert res.status == "ok", res.message
        runs.append(res)
    up, down = runs
    t = up.time_s
    after = t >= T_STEP_S - 1e-9
    wu, wd = up.wheel("W"), down.wheel("W")
    odd = 0.5 * (wu.slip - wd.slip)[after]
    tt = t[after] - T_STEP_S
    (k, a, td), _ = curve_fit(_first_order_step, tt, odd / odd[-1], p0=[1.0, 40.0, 1e-3])
    du = STEP_FRACTION * t0
    return Identified(
        target_slip=target_slip,
        j_kgm2=j_kgm2,
        dt_s=vehicle.dt_s,
        slip=float(np.mean(0.5 * (wu.slip + wd.slip)[after])),
        pre_step_slip=float(wu.slip[~after][-1]),
        v_mps=float(np.mean(0.5 * (wu.speed_mps + wd.speed_mps)[after])),
        fz_n=float(np.mean(0.5 * (wu.fz_n + wd.fz_n)[after])),
        torque_step_nm=du,
        time_s=tt,
        response=odd,
        gain=float(k * odd[-1] / du),
        pole_radps=float(-a),
        dead_time_s=float(td),
    )


def predicted(ident: Identified, *, j_kgm2: float | None = None,
              include_mu_term: bool = False) -> Linearisation:
    return slip_plant_from_vehicle(
        ident.v_mps, ident.slip, SURFACE, m_kg=M_KG,
        j_kgm2=ident.j_kgm2 if j_kgm2 is None else j_kgm2, r_m=R_M, fz_n=ident.fz_n,
        include_mu_term=include_mu_term,
    )


def response_error(ident: Identified, num: float, den: float) -> float:
    """Largest |lsim of num/(s + den) - measured| over the window, per step amplitude."""
    u = np.where(ident.time_s >= ident.dt_s - 1e-9, ident.torque_step_nm, 0.0)
    _, y, _ = signal.lsim(([num], [1.0, den]), u, ident.time_s)
    return float(np.max(np.abs(y - ident.response)) / abs(ident.response[-1]))


def agrees(ident: Identified, rho: float, gamma: float) -> bool:
    """Measured gain and pole within the tolerances of rho / (s + gamma)."""
    gain_ok = abs(ident.gain / (rho / gamma) - 1.0) <= GAIN_TOL
    pole_ok = abs(ident.pole_radps / -gamma - 1.0) <= POLE_TOL
    return gain_ok and pole_ok


@pytest.mark.parametrize(("slip", "v0", "j"), CASES)
def test_constant_torque_holds_the_static_slip(slip, v0, j):
    ident = identify(slip, v0, j)
    assert ident.pre_step_slip == pytest.approx(slip, rel=0.01)
    assert ident.fz_n == pytest.approx(M_KG * G_MPS2, rel=1e-3)
    assert ident.slip < 0.17  # stable branch of dry asphalt (peak at lambda = 0.17)


@pytest.mark.parametrize("include_mu_term", [False, True])
@pytest.mark.parametrize(("slip", "v0", "j"), CASES)
def test_slip_response_matches_linearisation(slip, v0, j, include_mu_term):
    ident = identify(slip, v0, j)
    lin = predicted(ident, include_mu_term=include_mu_term)
    assert lin.gamma > 0  # stable branch
    assert ident.gain == pytest.approx(lin.dc_gain, rel=GAIN_TOL)
    assert ident.pole_radps == pytest.approx(lin.pole_radps, rel=POLE_TOL)
    assert 0.5 * ident.dt_s <= ident.dead_time_s <= 2.0 * ident.dt_s
    assert response_error(ident, lin.rho, lin.gamma) <= RESPONSE_TOL


def test_pole_scales_with_inverse_speed_and_gain_does_not():
    fast, slow = identify(0.05, 40.0, 1.0), identify(0.05, 25.0, 1.0)
    ratio = fast.v_mps / slow.v_mps
    assert slow.pole_radps / fast.pole_radps == pytest.approx(ratio, rel=0.03)
    assert slow.gain == pytest.approx(fast.gain, rel=0.01)


def test_wrong_plants_are_rejected():
    ident = identify(0.05, 40.0, 1.0)
    lin = predicted(ident)
    assert agrees(ident, lin.rho, lin.gamma)
    assert response_error(ident, lin.rho, lin.gamma) <= RESPONSE_TOL
    double_j = predicted(ident, j_kgm2=2.0)
    assert not agrees(ident, double_j.rho, double_j.gamma)
    assert response_error(ident, double_j.rho, double_j.gamma) > RESPONSE_TOL
    assert not agrees(ident, lin.rho, -lin.gamma)
    assert response_error(ident, lin.rho, -lin.gamma) > RESPONSE_TOL
    no_mass_term = lin.mu1 * lin.fz_n / (M_KG * lin.v_mps) * (M_KG * R_M**2 / 1.0)
    assert not agrees(ident, lin.rho, no_mass_term)


SHIPPED = Path(__file__).resolve().parent.parent / "scenarios"


def test_analyze_accepts_a_scenario_with_an_embedded_design(tmp_path, capsys):
    scenario = yaml.safe_load((SHIPPED / "quarter_car_dry_100kmh.yaml").read_text())
    design = yaml.safe_load((SHIPPED / "designs" / "seed_example_3_17.yaml").read_text())
    del design["name"]
    scenario["design"] = design
    path = tmp_path / "quarter_car_with_design.yaml"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    out = tmp_path / "out"
    assert main(["analyze", str(path), "--out", str(out)]) == 0
    result = json.loads((out / "analysis.json").read_text())
    assert result["design"] == "quarter_car_dry_100kmh"
    assert result["plant"]["rho_v"] == pytest.approx(0.3)
    assert all(Path(f).is_file() and Path(f).stat().st_size > 0 for f in result["figures"])
    assert "quarter_car_dry_100kmh" in capsys.readouterr().out


def test_analyze_explains_a_scenario_without_a_design(capsys):
    assert main(["analyze", str(SHIPPED / "quarter_car_dry_100kmh.yaml")]) == 2
    assert "without a 'design:' mapping" in capsys.readouterr().err
