"""Adhesion utilisation against the friction under the wheels along the stop
(``peak_mu_mean``, ``peak_mu_distance_mean``, ``adhesion_utilisation`` of
:func:`brakesim.metrics.summarize`) on a synthetic stop computed by hand.

The stop: 1 ms samples, the driver braking from t = 0, v = 25 - 8 t m/s, x = 25 t - 4 t^2
m; constant loads, 4500 N on each front wheel and 3000 N on each rear one, the front axle
1.35 m ahead of the centre of mass and the rear one 1.35 m behind. The road is dry
(mu 1.17) up to X and snow (mu 0.19) beyond, so each axle meets the snow when x = X -+
1.35 m. The MFDD window runs from t_80 = 0.2 v0 / a to t_10 = 0.9 v0 / a (v from 20 to
2.5 m/s).

Reference: the piecewise-constant load-weighted friction integrated by hand over the
analytic change times, in time and in distance; MFDD = a (constant deceleration), so the
utilisation is a / (mu g), g = 9.81 m/s^2 (brakesim's). Tolerance: the samples place each
change within half a sample period of its true time, so the time average is within
(dt / 2) sum |jump of the friction| / (t_10 - t_80) (about 2.2e-4 here) and the distance
average within (dt / 2) sum v |jump| / (s_10 - s_80); the utilisation within the same
relative error (plus 1e-3 relative for the MFDD's trapezoidal distance, as in
tests/test_runner.py).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from factories import make_result

from brakesim.metrics import summarize

DT = 0.001
V0, A = 25.0, 8.0
N = int(3.2 / DT)
T = np.arange(N) * DT
V = np.maximum(V0 - A * T, 0.0)
X = V0 * T - 0.5 * A * T**2
G = 9.81
LOAD = {"FL": 4500.0, "FR": 4500.0, "RL": 3000.0, "RR": 3000.0}
AXLE_M = {"FL": 1.35, "FR": 1.35, "RL": -1.35, "RR": -1.35}
MU_DRY, MU_SNOW = 1.17, 0.19


def _stop(change_x_m: float | None, a=A):
    """The synthetic stop of the module docstring (deceleration ``a``); the road changes to
    snow at ``change_x_m`` (None: dry throughout)."""
    v = np.maximum(V0 - a * T, 0.0)
    x = V0 * T - 0.5 * a * T**2
    base = make_result(N, tuple(LOAD), with_control=True, dt_s=DT, v0_mps=V0)
    wheels = {}
    for w, ws in base.wheels.items():
        snow = (np.zeros(N, bool) if change_x_m is None
                else x + AXLE_M[w] >= change_x_m)
        wheels[w] = dataclasses.replace(ws, fz_n=np.full(N, LOAD[w]),
                                        mu=np.where(snow, MU_SNOW, MU_DRY),
                                        surface_index=snow.astype(np.int64))
    return dataclasses.replace(base, vx_mps=v, vy_mps=np.zeros(N), wheels=wheels,
                               driver_brake=np.ones(N))


def _hand_averages(change_x_m: float, a=A):
    """Time and distance averages of the load-weighted friction over the MFDD window,
    and the bounds of their sampling error (module docstring)."""
    front, rear = 2 * 4500.0, 2 * 3000.0
    mu_mid = (front * MU_SNOW + rear * MU_DRY) / (front + rear)  # front on snow, rear dry

    def t_at(x):  # x = V0 t - a t^2 / 2, the root before the stop
        return (V0 - math.sqrt(V0**2 - 2 * a * x)) / a

    t80, t10 = 0.2 * V0 / a, 0.9 * V0 / a
    t_front, t_rear = t_at(change_x_m - 1.35), t_at(change_x_m + 1.35)
    assert t80 < t_front < t_rear < t10  # both changes inside the window
    by_time = (MU_DRY * (t_front - t80) + mu_mid * (t_rear - t_front)
               + MU_SNOW * (t10 - t_rear)) / (t10 - t80)

    def s(t):
        return V0 * t - 0.5 * a * t**2

    by_distance = (MU_DRY * (s(t_front) - s(t80)) + mu_mid * (s(t_rear) - s(t_front))
                   + MU_SNOW * (s(t10) - s(t_rear))) / (s(t10) - s(t80))
    jumps = (MU_DRY - mu_mid, mu_mid - MU_SNOW)
    tol_time = 0.5 * DT * sum(jumps) / (t10 - t80)
    tol_distance = 0.5 * DT * (jumps[0] * (V0 - a * t_front)
                               + jumps[1] * (V0 - a * t_rear)) / (s(t10) - s(t80))
    return by_time, by_distance, tol_time, tol_distance


def test_two_patch_road_time_and_distance_weighted_friction_and_utilisation():
    """Snow from X = 25 m: the fronts meet it at 1.162 s and the rears at 1.342 s, both
    inside the MFDD window (0.625 .. 2.8125 s). peak_mu (at the brake start) stays the dry
    1.17; peak_mu_mean and peak_mu_distance_mean are the hand averages;
    adhesion_utilisation = a / (peak_mu_distance_mean g), MFDD's own weighting."""
    k = summarize(_stop(25.0))
    by_time, by_distance, tol_t, tol_s = _hand_averages(25.0)
    assert k["peak_mu"] == pytest.approx(MU_DRY, rel=1e-12)
    assert k["peak_mu_mean"] == pytest.approx(by_time, abs=tol_t)
    assert k["peak_mu_distance_mean"] == pytest.approx(by_distance, abs=tol_s)
    assert k["mfdd_mps2"] == pytest.approx(A, rel=1e-3)
    assert k["adhesion_utilisation"] == pytest.approx(A / (by_distance * G),
                                                      rel=1e-3 + tol_s / by_distance)
    # the three frictions are far apart here, so the test tells them apart
    assert by_time < by_distance - 0.05 and by_distance < MU_DRY - 0.3


def test_uniform_road_mean_friction_equals_the_start_value():
    """Dry throughout, with the loads as above: peak_mu_mean = peak_mu_distance_mean =
    peak_mu = 1.17 (1e-12 relative: one friction, any weights), utilisation a / (1.17 g)."""
    k = summarize(_stop(None))
    assert k["peak_mu"] == pytest.approx(MU_DRY, rel=1e-12)
    assert k["peak_mu_mean"] == pytest.approx(k["peak_mu"], rel=1e-12)
    assert k["peak_mu_distance_mean"] == pytest.approx(k["peak_mu"], rel=1e-12)
    assert k["adhesion_utilisation"] == pytest.approx(A / (MU_DRY * G), rel=1e-3)


def test_no_mfdd_window_gives_no_mean_friction():
    """A stop that never falls to 0.1 v_b (the run ends at 18 m/s) has no MFDD, so no
    peak_mu_mean, peak_mu_distance_mean or adhesion_utilisation; peak_mu stays."""
    r = _stop(None)
    short = dataclasses.replace(r, vx_mps=np.maximum(V0 - A * T, 18.0))
    k = summarize(short)
    assert k["mfdd_mps2"] is None
    assert (k["peak_mu_mean"], k["peak_mu_distance_mean"], k["adhesion_utilisation"]) == (
        None, None, None)
    assert k["peak_mu"] == pytest.approx(MU_DRY, rel=1e-12)
