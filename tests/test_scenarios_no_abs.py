"""Every shipped open-loop braking scenario (``*_no_abs.yaml``, ``gentle_stop_dry.yaml``)
against physics, not stored numbers.

References (SI units, g = 9.81 m/s^2; Burckhardt coefficients from the published table of
Kiencke & Nielsen, *Automotive Control Systems*, 2nd ed., 2005, typed in here):

- Panic stop on a uniform road. The tyre never gives more than ``mu_peak Fz``, so the stop
  is no shorter than the ideal ``v0^2 / (2 mu_peak g)``. Once every wheel is locked each
  tyre gives ``mu(1) Fz`` (the curve falls beyond its peak, so ``mu >= mu(1)`` on the way),
  so the stop is no longer than ``v0 t_lock + v0^2 / (2 mu(1) g)``, where ``t_lock`` (from
  the first pedal sample) is an upper bound on the time for the last wheel to lock,
  computed here in closed form from the EMB: the command rises at the 5 kN m/s rate limit
  to the driver's torque (the pedal is faster), is delayed 10 ms and lagged by
  ``1/70`` s; a wheel locks at the latest when the torque in excess of the largest tyre
  torque ``mu_peak Fz_max r`` has removed its spin momentum ``J v0 / r`` (``Fz_max``: the
  static load plus the full load transfer ``m mu_peak g h / L`` on the front axle, the
  static load on the rear). The ramp term assumes no deceleration at all before
  ``t_lock``; it is the margin of the upper bound (about 24 m at 100 km/h on dry asphalt,
  the largest). Both bounds get 1 % more for the 1 ms time step and the 0.05 m/s stop
  threshold.
- While every wheel is locked the deceleration is ``mu(1) g`` within 0.5 % (sliding
  friction of the whole car; the pitch and load transfer only move load between axles).
- Every wheel of a panic stop is locked (slip > 0.9) from ``t_lock`` until the speed falls
  below the 2.5 m/s at which the KPI stops counting, which takes at most
  ``2.5 / (mu(1) g)``: the locked time is at least the rest of the stop.
- Gentle stop: the distance solves the energy balance of the applied torques,
  ``1/2 m_eff v0^2 = integral of sum(T_b) / r ds`` with ``m_eff = m + sum(J) / r^2`` and
  ``T_b(t)`` the EMB's closed-form response to the pedal ramp, within 1 % (the tyres'
  slip, about 1 %, and the suspension's pitch motion are not in the balance); the same
  balance with the recorded torques and speed holds within 1 %; no wheel slips more than
  0.05.
- Split-mu and mu-jump roads: the stop is longer than on the higher-friction road alone
  and shorter than on the lower-friction road alone (same scenario, uniform road).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from brakesim import Vehicle
from brakesim.runner import run_scenario
from brakesim.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parent.parent
OPEN_LOOP = sorted((ROOT / "scenarios").glob("*_no_abs.yaml")) + [
    ROOT / "scenarios" / "gentle_stop_dry.yaml"]
G = 9.81
V_ON = 2.5  # m/s: below it the locked-time KPI stops counting
BURCKHARDT = {  # c1, c2, c3: mu(lambda) = c1 (1 - exp(-c2 lambda)) - c3 lambda
    "dry_asphalt": (1.2801, 23.99, 0.52),
    "wet_asphalt": (0.857, 33.822, 0.347),
    "snow": (0.1946, 94.129, 0.0646),
    "ice": (0.05, 306.39, 0.0),
}


def mu_locked(surface: str) -> float:
    c1, c2, c3 = BURCKHARDT[surface]
    return c1 * (1 - math.exp(-c2)) - c3


def mu_peak(surface: str) -> float:
    """Maximum of the curve: d mu / d lambda = 0 at lambda* = ln(c1 c2 / c3) / c2."""
    c1, c2, c3 = BURCKHARDT[surface]
    lam = 1.0 if c3 == 0 else min(math.log(c1 * c2 / c3) / c2, 1.0)
    return c1 * (1 - math.exp(-c2 * lam)) - c3 * lam


@functools.cache
def run(path: Path, overrides: tuple[str, ...] = ()) -> dict:
    s = load_scenario(path, ("outputs.mcap=false", "outputs.rrd=false", "outputs.plots=false",
                             "outputs.summary=false", *overrides))
    run = run_scenario(s, None, progress=False, outputs=False)
    return {**run.summary, "_scenario": s, "_result": run.result}


def uniform(s: Scenario) -> bool:
    return s.road.right is None and not s.road.patches


@functools.cache
def vehicle_data(model: str) -> dict:
    """Mass, CoG height, wheelbase, static loads, wheel inertias and radius from the MJCF."""
    veh = Vehicle(model)
    d = veh.new_data()
    mujoco.mj_forward(veh.model, d)
    share = veh.static_load_split(d)
    n_front = sum(w.is_front for w in veh.wheels)
    xs = [d.xpos[w.body][0] for w in veh.wheels]
    weight = veh.mass_kg * G
    return {
        "m": veh.mass_kg,
        "h": float(veh.com(d)[2]),
        "L": max(xs) - min(xs),
        "r": veh.rolling_radius_m,
        "wheels": {
            w.name: {
                "front": w.is_front,
                "fz0": weight * (share / n_front if w.is_front
                                 else (1 - share) / (len(veh.wheels) - n_front)),
                "J": float(veh.model.body_inertia[w.body][1]),
                "n_axle": n_front if w.is_front else len(veh.wheels) - n_front,
            }
            for w in veh.wheels
        },
    }


def emb_torque(t: np.ndarray, rate: float, top: float, delay: float, tau: float) -> np.ndarray:
    """Closed-form EMB output for a command rising at ``rate`` from t = 0 to ``top`` and
    held: delay, then the first-order lag ``tau`` (exact solution of tau y' + y = u)."""
    tp = np.asarray(t, dtype=float) - delay
    ts = top / rate
    ramp = rate * (tp - tau * (1 - np.exp(-np.clip(tp, 0, None) / tau)))
    y_s = rate * (ts - tau * (1 - math.exp(-ts / tau)))
    hold = top + (y_s - top) * np.exp(-(tp - ts) / tau)
    return np.where(tp <= 0, 0.0, np.where(tp < ts, ramp, hold))


def wheel_command(s: Scenario, front: bool) -> tuple[float, float]:
    """(rate, top) of the EMB command for a wheel: the pedal ramp, rate-limited."""
    b, a = s.driver.brake, s.actuator
    top = b.level * (b.front_torque_nm if front else b.rear_torque_nm)
    return min(top / max(b.ramp_s, 1e-9), a.rate_limit_nmps), min(top, a.max_torque_nm)


def lock_times(s: Scenario, surface: str) -> dict[str, float]:
    """Upper bound on each wheel's lock time after the pedal starts (module docstring)."""
    veh = vehicle_data(s.model)
    v0, r = s.initial_speed_mps, veh["r"]
    a = s.actuator
    mp = mu_peak(surface)
    t = np.arange(0.0, 5.0, 1e-4)
    out = {}
    for name, w in veh["wheels"].items():
        fz = w["fz0"]
        if w["front"] and len(veh["wheels"]) > 1:
            fz += veh["m"] * mp * G * veh["h"] / veh["L"] / w["n_axle"]
        t_tyre = mp * fz * r
        rate, top = wheel_command(s, w["front"])
        assert top > t_tyre, f"{name}: the driver's torque cannot lock this wheel"
        y = emb_torque(t, rate, top, a.delay_s, 1.0 / a.bandwidth_radps)
        impulse = np.cumsum(np.clip(y - t_tyre, 0.0, None)) * 1e-4  # N m s
        k = int(np.searchsorted(impulse, w["J"] * v0 / r))
        assert k < len(t), f"{name}: does not lock within {t[-1]} s"
        out[name] = float(t[k])
    return out


PANIC = [p for p in OPEN_LOOP if p.stem != "gentle_stop_dry"]
UNIFORM_PANIC = [p for p in PANIC if uniform(load_scenario(p))]
MIXED = [p for p in PANIC if not uniform(load_scenario(p))]


@pytest.mark.parametrize("path", OPEN_LOOP, ids=[p.stem for p in OPEN_LOOP])
def test_runs_to_rest(path):
    k = run(path)
    s = k["_scenario"]
    assert s.control.kind == "none" and s.control.rear is None and not s.control.per_wheel
    assert k["status"] == "ok", k["message"]
    assert k["stopping_distance_m"] is not None, "the car did not stop within sim.duration_s"
    assert k["final_speed_mps"] < s.sim.stop_speed_mps


@pytest.mark.parametrize("path", UNIFORM_PANIC, ids=[p.stem for p in UNIFORM_PANIC])
def test_locked_wheel_stop_lies_between_ideal_and_locked_plus_ramp(path):
    k = run(path)
    s = k["_scenario"]
    surface = s.road.surface
    v0 = k["v_brake_mps"]
    ideal = v0**2 / (2 * mu_peak(surface) * G)
    t_lock = max(lock_times(s, surface).values())
    locked = v0**2 / (2 * mu_locked(surface) * G)
    upper = v0 * t_lock + locked
    d = k["stopping_distance_m"]
    assert ideal * 0.99 <= d <= upper * 1.01, (ideal, d, locked, upper)


@pytest.mark.parametrize("path", UNIFORM_PANIC, ids=[p.stem for p in UNIFORM_PANIC])
def test_locked_deceleration_is_mu_locked_g(path):
    k = run(path)
    res = k["_result"]
    surface = k["_scenario"].road.surface
    v = res.speed()
    all_locked = np.all([w.slip > 0.9 for w in res.wheels.values()], axis=0) & (v > 3.0)
    assert all_locked.sum() * res.dt_s > 0.5, "the wheels were not all locked for 0.5 s"
    decel = -np.polyfit(res.time_s[all_locked], v[all_locked], 1)[0]
    assert decel == pytest.approx(mu_locked(surface) * G, rel=0.005)


@pytest.mark.parametrize("path", UNIFORM_PANIC, ids=[p.stem for p in UNIFORM_PANIC])
def test_every_wheel_locks_for_the_rest_of_the_stop(path):
    k = run(path)
    s = k["_scenario"]
    surface = s.road.surface
    slow = V_ON / (mu_locked(surface) * G)  # longest time from v_on to rest once locked
    for name, t_lock in lock_times(s, surface).items():
        locked = k["wheels"][name]["locked_time_s"]
        assert locked > 0.0, name
        assert locked >= k["stopping_time_s"] - t_lock - slow - 0.01, (name, locked)
        assert k["wheels"][name]["max_slip"] > 0.99


@pytest.mark.parametrize("path", MIXED, ids=[p.stem for p in MIXED])
def test_mixed_road_stop_lies_between_its_uniform_roads(path):
    """Split-mu (left/right) and mu-jump (patches along x) against the same scenario on
    each of its surfaces alone; the lower-friction run gets the time it needs to stop."""
    s = load_scenario(path)
    surfaces = {s.road.surface} | ({s.road.right} if s.road.right else set())
    surfaces |= {p.surface for p in s.road.patches}
    assert len(surfaces) == 2
    high, low = sorted(surfaces, key=mu_peak, reverse=True)
    k = run(path)
    v0 = s.initial_speed_mps
    slow = 1.5 * v0 / (mu_locked(low) * G) + 5.0  # s: ample to stop on the low surface
    alone = {}
    for surface, duration in ((high, s.sim.duration_s), (low, max(s.sim.duration_s, slow))):
        u = run(path, (f"road.surface={surface}", "road.right=null", "road.patches=[]",
                       f"sim.duration_s={duration:.1f}"))
        assert u["status"] == "ok" and u["stopping_distance_m"] is not None, surface
        alone[surface] = u["stopping_distance_m"]
    d = k["stopping_distance_m"]
    assert alone[high] < d < alone[low], (alone[high], d, alone[low])


def test_gentle_stop_follows_the_energy_balance_of_its_torques():
    path = ROOT / "scenarios" / "gentle_stop_dry.yaml"
    k = run(path)
    s, res = k["_scenario"], k["_result"]
    veh = vehicle_data(s.model)
    r = veh["r"]
    m_eff = veh["m"] + sum(w["J"] for w in veh["wheels"].values()) / r**2
    for name, w in k["wheels"].items():
        assert w["max_slip"] <= 0.05, name
        assert w["locked_time_s"] == 0.0, name
    # the premise: the pedal ramp is slower than the EMB's rate limit
    for front in (True, False):
        assert wheel_command(s, front)[0] < s.actuator.rate_limit_nmps
    # 1-DOF energy balance: m_eff dv/dt = -sum(T_b(t)) / r, T_b in closed form
    v_b = k["v_brake_mps"]
    dt = 1e-4
    t = np.arange(0.0, 30.0, dt)
    total = np.zeros_like(t)
    for w in veh["wheels"].values():
        rate, top = wheel_command(s, w["front"])
        total += emb_torque(t, rate, top, s.actuator.delay_s, 1.0 / s.actuator.bandwidth_radps)
    v = v_b - np.cumsum(total / (r * m_eff)) * dt
    stop = int(np.argmax(v <= 0.05))
    assert stop > 0
    predicted = float(np.sum(v[:stop]) * dt)
    assert k["stopping_distance_m"] == pytest.approx(predicted, rel=0.01)
    # the same balance with the recorded torques and speed over the stop
    t_s = res.time_s
    speed = res.speed()
    t_b = t_s[np.argmax(res.driver_brake > 0)]
    braking = (t_s >= t_b) & (t_s <= t_b + k["stopping_time_s"])
    torque = sum(w.brake_torque_nm for w in res.wheels.values())
    work = float(np.sum((torque * speed / r)[braking]) * res.dt_s)
    assert work == pytest.approx(0.5 * m_eff * v_b**2, rel=0.01)
