"""The ``warnings`` of summary.json (:func:`brakesim.metrics.run_warnings`) and how the
terminal summary prints them (:func:`brakesim.runner.format_summary`), on synthetic stops.

The stop: 1 ms samples, the driver braking from t = 0, v = 25 - a t m/s (a = 8 m/s^2
unless told), x = 25 t - a t^2 / 2 m; 4500 N on each front wheel and 3000 N on each rear
one; a slip_pid controller on every wheel, active from t = 0.2 s, handing over at 4.17 m/s
(so its slip counts from t = 1.2 s while v > 4.67 m/s, t < 2.54 s); the slip 0.1 unless
told. References: the statements follow from the numbers put in (the wheel locked from
2.0 s to 2.6 s is locked 0.60 s above 4.17 m/s, since v = 4.2 m/s at 2.6 s; a 6 Hz sine of
0.06 at 1.7 s <= t < 2.0 s lies in the window from 1.7 to 2.2 s, 11.4 .. 7.4 m/s), printed
to the digits the text gives.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from factories import make_result

from brakesim.metrics import summarize
from brakesim.runner import format_summary

DT = 0.001
V0 = 25.0
N = 7000  # 7 s: long enough for the stop at 4 m/s^2 (6.25 s)
T = np.arange(N) * DT
LOAD = {"FL": 4500.0, "FR": 4500.0, "RL": 3000.0, "RR": 3000.0}
AXLE_M = {"FL": 1.35, "FR": 1.35, "RL": -1.35, "RR": -1.35}


def _stop(*, a=8.0, slips=None, snow_from_x_m=None, status="ok", drop=()):
    """The stop of the module docstring: ``slips`` per wheel, snow (mu 0.19) beyond
    ``snow_from_x_m`` under each axle (dry, 1.17, before), ``status``, and no controller on
    the wheels in ``drop``."""
    v = np.maximum(V0 - a * T, 0.0)
    x = V0 * T - 0.5 * a * T**2
    base = make_result(N, tuple(LOAD), with_control=True, dt_s=DT, v0_mps=V0)
    wheels, control = {}, {}
    for w, ws in base.wheels.items():
        snow = (np.zeros(N, bool) if snow_from_x_m is None
                else x + AXLE_M[w] >= snow_from_x_m)
        wheels[w] = dataclasses.replace(
            ws, fz_n=np.full(N, LOAD[w]), mu=np.where(snow, 0.19, 1.17),
            surface_index=snow.astype(np.int64), speed_mps=v.copy(),
            slip=(slips or {}).get(w, np.full(N, 0.1)))
        if w not in drop:
            control[w] = dataclasses.replace(base.control[w], active=T >= 0.2,
                                             handover_speed_mps=4.17)
    return dataclasses.replace(base, vx_mps=v, vy_mps=np.zeros(N), wheels=wheels,
                               control=control, driver_brake=np.ones(N), status=status)


def _printed(result):
    summary = {"scenario": "synthetic", **summarize(result)}
    return summary, format_summary(summary).splitlines()


def test_a_clean_run_has_no_warnings():
    """Constant slip 0.1, nothing locked, uniform dry road, a = 8 m/s^2 (utilisation
    8 / (1.17 g) = 0.70), status ok: an empty list, and the terminal says just ok."""
    summary, lines = _printed(_stop())
    assert summary["warnings"] == []
    assert lines[0] == "synthetic: ok"
    assert not any("WARNING" in line for line in lines)


def test_limit_cycle_text_and_threshold():
    """FL: +-0.06 at 6 Hz in the window 1.7 .. 2.2 s; RL +-0.031 (above 0.03) and FR
    +-0.029 (below) at 6 Hz throughout: FL and RL are named, FR is not. The first line
    says how many warnings there are; each is printed below the wheel table."""
    sine = np.sin(2 * np.pi * 6.0 * T)
    slips = {"FL": 0.1 + np.where((T >= 1.7) & (T < 2.0), 0.06, 0.02) * sine,
             "FR": 0.1 + 0.029 * sine, "RL": 0.1 + 0.031 * sine}
    summary, lines = _printed(_stop(slips=slips))
    warnings = summary["warnings"]
    assert len(warnings) == 2
    assert warnings[0] == ("limit cycle on FL: +-0.060 slip at 6.0 Hz between 11.4 and 7.4 m/s "
                           "(above +-0.03)")
    assert warnings[1].startswith("limit cycle on RL: +-0.031 slip at 6.0 Hz between ")
    assert lines[0] == "synthetic: ok -- 2 WARNINGS, listed below the wheel table"
    last_wheel = max(i for i, line in enumerate(lines) if line.startswith("  RR "))
    assert lines[last_wheel + 1:last_wheel + 3] == [f"  WARNING: {w}"
                                                    for w in summary["warnings"]]


def test_a_single_excursion_is_not_called_a_cycle():
    """FL's slip at 0.8 from 1.8 to 2.0 s (one excursion, no whole period in its window,
    below the 0.9 of a lock): named as an excursion of +-0.350, not a limit cycle."""
    fl = np.where((T >= 1.8) & (T < 2.0), 0.8, 0.1)
    warnings = summarize(_stop(slips={"FL": fl}))["warnings"]
    assert len(warnings) == 1 and warnings[0].startswith("slip excursion on FL: +-0.350 slip ")
    assert "less than one period in 0.5 s" in warnings[0]


def test_locked_wheels_above_their_lock_speed():
    """FL (controller, hand-over 4.17 m/s) and RR (no controller: 2.5 m/s) at slip 1 from
    2.0 to 2.6 s, where v falls from 9 to 4.2 m/s: both locked 0.60 s above their speeds.
    (FL's lock also spans one of its slip windows: an excursion of +-0.450 is named.)"""
    locked = np.where((T >= 2.0) & (T < 2.6), 1.0, 0.1)
    warnings = summarize(_stop(slips={"FL": locked, "RR": locked}, drop=("RR",)))["warnings"]
    assert "FL locked 0.60 s above 4.17 m/s" in warnings
    assert "RR locked 0.60 s above 2.50 m/s (no controller on this wheel)" in warnings
    assert not any(w.startswith("limit cycle") for w in warnings)


def test_a_failed_run_with_kpis_says_so_and_one_without_does_not():
    """A diverged run that reached a stop still has its KPIs: the first warning says they
    describe the part simulated. A run whose driver never brakes has none: no warning."""
    diverged = summarize(_stop(status="diverged: height at t = 3.1 s (braking)"))
    assert diverged["warnings"] == [
        "run diverged, yet it has stopping distance, stopping time, MFDD, mean deceleration, "
        "adhesion utilisation: these describe the part that was simulated, not a complete "
        "stop"]
    idle = dataclasses.replace(_stop(status="interrupted"), driver_brake=np.zeros(N))
    assert summarize(idle)["warnings"] == []


def test_adhesion_utilisation_above_1_05():
    """Uniform dry road at a = 12.5 m/s^2: utilisation 12.5 / (1.17 g) = 1.089, physically
    implausible. Snow from x = 40 m at a = 4 m/s^2: against the distance-averaged friction
    (MFDD's own weighting) the utilisation is 0.97, no warning (against the time average
    it would read 1.24)."""
    too_fast = summarize(_stop(a=12.5))
    assert too_fast["warnings"] == [
        "adhesion utilisation 1.089 above 1.05: physically implausible, the MFDD "
        "(12.50 m/s^2) exceeds what the peak friction under the wheels allows "
        "(1.170 g = 11.48 m/s^2)"]
    patch = summarize(_stop(a=4.0, snow_from_x_m=40.0))
    by_time = patch["mfdd_mps2"] / (patch["peak_mu_mean"] * 9.81)
    assert f"{patch['adhesion_utilisation']:.2f}" == "0.97" and f"{by_time:.2f}" == "1.24"
    assert patch["warnings"] == []