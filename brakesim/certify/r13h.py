"""The anti-lock tests of UN Regulation No 13-H, Annex 6, run on brakesim's ``full_car``.

What the regulation's text says, as far as it could be read (the searchable copies hold the
wording of Annex 6 Appendices 2 and 3 as reproduced in the EU texts that take them over,
without the formula images; see ``TEXT_NOT_FOUND`` for what could not be read, and
:data:`LIMITS` for every figure a clause is judged on, each marked read or not):

- Appendix 2, para 1.1.1: the coefficient of adhesion ``k`` of an axle is the quotient of
  the maximum braking force without locking the wheels and the dynamic load on that axle.
- 1.1.2: only one axle is braked, from an initial speed of 50 km/h, the anti-lock system
  inoperative between 40 and 20 km/h.
- 1.1.3: tests at increments of the line pressure, each with a constant input, find the
  maximum braking rate ``z_max``; the braking rate of a test comes from the time ``t`` the
  speed takes to fall from 40 to 20 km/h: ``z = (40 - 20) / 3.6 / (g t) = 0.566 / t``.
  1.1.3.1: a wheel may lock below 20 km/h. 1.1.3.2: from the shortest time ``t_min``, take
  three values of ``t`` within ``t_min .. 1.05 t_min``, their mean ``t_m``, and ``z_m``
  from it (``t_min`` alone if three cannot be had).
- 1.1.4: the braking force is the measured braking rate less the rolling resistance of the
  unbraked axle (0.015 of its static load when driven, 0.010 when not).
- z_AL: the braking rate with the anti-lock system working, the mean of three tests timed
  from 45 to 15 km/h: ``z_AL = (45 - 15) / 3.6 / (g t_m) = 0.849 / t_m``.
- Utilisation of adhesion ``epsilon = z_AL / k_M``, with ``k_M`` the two axles' ``k``
  weighted with their dynamic loads, ``k_M = (k_f F_fdyn + k_r F_rdyn) / (P g)``; the
  requirement ``epsilon >= 0.75``. (The k_f, k_r and k_M formulas, the loads at z_AL and
  the 55 km/h start of the z_AL stops come from a published implementation of the
  procedure quoting the EU text, not from the regulation's own text: ``TEXT_NOT_FOUND``.)
- Appendix 3 (read in the EU text): the laden vehicle's braking rate on split adhesion
  ``z_MALS >= 0.75 (4 k_L + k_H) / 5`` and ``z_MALS >= k_L`` (:func:`z_mals_required`),
  ``k_H`` and ``k_L`` found by Appendix 2 para 1.1.
- Annex 6 para 5.3 (as commonly quoted, not read: :data:`LIMITS`): 5.3.1 the full force
  suddenly applied at 40 km/h and at 0.8 v_max (at most 120 km/h) on both surfaces, no
  lock; 5.3.2 the passage from high (k_H >= 0.5) to low adhesion (k_H / k_L >= 2) at low
  and at high speed, the anti-lock system fully cycling, no lock; 5.3.3 from low to high
  at about 50 km/h: the deceleration rises "within a reasonable time", the vehicle keeps
  its course; 5.3.4 split adhesion from 50 km/h, no lock; 5.3.6 lock permitted below
  15 km/h and for brief periods; 5.3.7 a steering correction of at most 120 deg in the
  initial 2 s and 240 deg in all, no tyre crossing the boundary between the surfaces.

How brakesim's model maps to each quantity (all from the :class:`~brakesim.result.Result`
of a run of the shipped files in ``scenarios/certify/``):

- ``P``: the model's total mass (``Result.geometry["mass_kg"]``), ``g`` = 9.81 m/s^2.
- speed: ``Result.speed()``, the chassis centre of mass over ground; the times ``t`` are its
  crossings of the speed marks, interpolated between logged samples (1 kHz).
- "one axle braked, anti-lock inoperative, constant input": ``control.kind: none`` and the
  driver's per-wheel torque ``driver.brake.front_torque_nm`` (or ``rear_torque_nm``) at a
  constant value, the other axle's 0. "Increments of line pressure": the torque per wheel,
  raised by bisection between a level that does not lock and one that does.
- wheel lock: slip > 0.9 (:data:`brakesim.metrics.LOCK_SLIP`) while the speed is above
  20 km/h for the k tests (1.1.3.1); for the anti-lock tests, slip > 0.9 of a directly
  controlled wheel (every wheel with a controller: with select-low, every sensed wheel)
  while the vehicle speed is above 15 km/h (``lock_free_above_kmh``), the longest such
  episode at most ``brief_lock_s`` (0 s: the text allows brief periods without a figure).
- the steering-wheel angle: the driver's road-wheel angle times ``steering_ratio`` (16).
- dynamic axle loads ``F_fdyn``, ``F_rdyn``: measured, the mean over the timed interval of
  the summed vertical loads ``Result.wheels[w].fz_n`` of the axle's wheels (the regulation
  computes them from the static loads, the centre-of-gravity height and the wheelbase,
  :func:`dynamic_axle_loads`, because a test track cannot measure them; brakesim's load
  transfer comes from the chassis pitch and the suspension and is measured instead).
- rolling resistance: brakesim's tyres have none, so the rolling resistance of the unbraked
  axle in 1.1.4 is 0 N here (the regulation's 0.015 / 0.010 describe real tyres;
  :func:`axle_adhesion_k` takes it as an argument).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from brakesim.metrics import LOCK_SLIP, G, _cross
from brakesim.result import Result
from brakesim.scenario import ScenarioError, load_scenario
from brakesim.suggest import did_you_mean
from brakesim.tyre import SURFACES, peak_mu

KMH = 1 / 3.6  # m/s per km/h
K_TEST_KMH = (40.0, 20.0)  # App. 2 para 1.1.3: the timed interval of the k tests
K_TEST_START_KMH = 50.0  # App. 2 para 1.1.2: initial speed of the k tests
ZAL_TEST_KMH = (45.0, 15.0)  # App. 2: the timed interval of the z_AL stops
NEAR_MIN = 1.05  # App. 2 para 1.1.3.2: times within t_min .. 1.05 t_min
ZAL_RUNS = 3  # "the average value of three tests"
BRACKET_REL = 0.01  # a k search bisects until the lowest locking torque is within 1 %
MAX_BISECTION_STEPS = 12  # ... of the highest that does not lock, or this many steps
NEAR_LOCK_STEPS = (0.99, 0.98)  # torques of the last two k tests, x the highest unlocked
STEERING_RATIO = 16.0  # steering-wheel / road-wheel angle of a typical passenger car [-]
VMAX_KMH = 180.0  # the vehicle's maximum speed [km/h] (brakesim's models have none)
FULL_CYCLING_S = 0.3  # a passage comes this long after every controlled wheel is cycling [s]


@dataclass(frozen=True)
class Limit:
    """A figure of the regulation a clause is judged against.

    ``read`` says whether the figure was read in a stored copy of the text (see
    :data:`TEXT_NOT_FOUND`): a limit that was not is the figure as the regulation is
    commonly quoted, used for the verdict and marked in the report; ``brakesim certify
    r13h --limit KEY=VALUE`` replaces any of them.
    """

    value: float
    unit: str
    clause: str  # where in Regulation No 13-H (Annex 6 unless said)
    read: bool  # whether the figure was read in a stored copy of the text
    text: str  # what it limits


#: Every limit of the campaign, by key (``--limit KEY=VALUE`` changes one).
LIMITS: dict[str, Limit] = {
    "epsilon_min": Limit(0.75, "-", "Annex 6 para 5.2", False,
                         "utilisation of adhesion epsilon >= this"),
    "low_k_max": Limit(0.3, "-", "Annex 6 para 5.2", False,
                       "the low-adhesion surface has k <= this"),
    "high_k_min": Limit(0.5, "-", "Annex 6 paras 5.3.2-5.3.4", False,
                        "the high-adhesion surface of the differing-adhesion tests has k >= this"),
    "ratio_min": Limit(2.0, "-", "Annex 6 paras 5.3.2-5.3.4", False, "k_H / k_L >= this"),
    "sudden_low_kmh": Limit(40.0, "km/h", "Annex 6 para 5.3.1", False,
                            "the low initial speed of the sudden full application"),
    "sudden_high_cap_kmh": Limit(120.0, "km/h", "Annex 6 para 5.3.1", False,
                                 "the high initial speed 0.8 v_max, at most this, on the "
                                 "high-adhesion surface"),
    "sudden_high_cap_low_kmh": Limit(80.0, "km/h", "Annex 6 para 5.3.1", False,
                                     "the high initial speed 0.8 v_max, at most this, on the "
                                     "low-adhesion surface"),
    "low_to_high_kmh": Limit(50.0, "km/h", "Annex 6 para 5.3.3", False,
                             "the speed of the passage from low to high adhesion (about)"),
    "split_kmh": Limit(50.0, "km/h", "Annex 6 para 5.3.4", False,
                       "the initial speed of the split-adhesion stop"),
    "lock_free_above_kmh": Limit(15.0, "km/h", "Annex 6 para 5.3.6", False,
                                 "wheel lock is permitted below this vehicle speed"),
    "brief_lock_s": Limit(0.0, "s", "Annex 6 para 5.3.6", False,
                          "the longest lock counted as brief (the text allows brief periods "
                          "of lock and gives no figure: brakesim counts every lock)"),
    "steer_window_s": Limit(2.0, "s", "Annex 6 para 5.3.7", False,
                            "the initial window of the steering-correction bound"),
    "steer_initial_deg": Limit(120.0, "deg", "Annex 6 para 5.3.7", False,
                               "steering-wheel correction within the initial window"),
    "steer_total_deg": Limit(240.0, "deg", "Annex 6 para 5.3.7", False,
                             "steering-wheel correction over the whole test"),
    "boundary_margin_m": Limit(0.0, "m", "Annex 6 para 5.3.7", False,
                               "the smallest distance between a tyre's inner edge and the "
                               "boundary between the surfaces (no tyre crosses it)"),
    "z_mals_factor": Limit(0.75, "-", "App. 3 para 1.3", True,
                           "z_MALS >= this x (4 k_L + k_H) / 5, and z_MALS >= k_L"),
}
TEXT_NOT_FOUND = (
    "The searchable copies of Regulation No 13-H hold only the beginnings of long pages. "
    "Read there: Appendix 2 para 1.1 (the k tests: one axle braked from 50 km/h, anti-lock "
    "inoperative between 40 and 20 km/h, z from the 40 -> 20 km/h time, t_min .. 1.05 t_min, "
    "rolling resistance 0.015 / 0.010), in the text of Regulation (EU) 2015/68 Annex XI "
    "Appendix 2 that takes it over; Appendix 3 (z_MALS >= 0.75 (4 k_L + k_H) / 5 and z_MALS "
    ">= k_L, k_H and k_L by Appendix 2 para 1.1), in the German text of 2015/68 Annex XI "
    "Appendix 3, its signs lost and restored; the definitions of 'full force', 'full "
    "cycling' and of select-low wheels as directly controlled (2015/68 Annex XI para 1). "
    "Not read: the formula images of Appendix 2 (0.566 and 0.849 are rebuilt from the words: "
    "the speed interval over g t), the dynamic-load formulas of para 1.1.5 and the clause "
    "weighting k_M, the 55 km/h start of the z_AL stops (taken from a published "
    "implementation of the procedure that quotes the EU text), and the wording of Annex 6 "
    "paras 5.2 and 5.3: epsilon >= 0.75, the sudden full application at 40 km/h and at 0.8 "
    "v_max, the passages between surfaces (k_H >= 0.5, k_H / k_L >= 2, about 50 km/h from "
    "low to high), split adhesion at 50 km/h, lock permitted below 15 km/h and brief periods "
    "of lock, the steering correction of 120 deg in the initial 2 s and 240 deg in all. "
    "Those limits are the figures as the regulation is commonly quoted; each is marked "
    "'not read' in the report and can be replaced with --limit KEY=VALUE. The paragraph "
    "numbers of Annex 6 are R13-H's as commonly quoted (2015/68's text confirms 5.3.4 and "
    "5.3.5 for the split-adhesion checks)."
)
TESTS = ("utilisation_high", "utilisation_low", "sudden", "high_to_low", "low_to_high",
         "split")


# ---- the formulas of Appendix 2 -------------------------------------------------------
def braking_rate(t_s: float, v1_kmh: float, v2_kmh: float) -> float:
    """Braking rate ``z = (v1 - v2) / (3.6 g t)`` (dimensionless, a fraction of g) of a
    stop that took ``t_s`` seconds to fall from ``v1_kmh`` to ``v2_kmh`` (App. 2 para 1.1.3:
    ``0.566 / t`` for 40 -> 20 km/h; ``0.849 / t`` for the z_AL interval 45 -> 15 km/h)."""
    if not t_s > 0:
        raise ValueError(f"time {t_s!r} s must be > 0")
    return (v1_kmh - v2_kmh) * KMH / (G * t_s)


def mean_near_minimum(times_s: Sequence[float], *, factor: float = NEAR_MIN,
                      count: int = 3) -> tuple[float, list[float]]:
    """App. 2 para 1.1.3.2: from the shortest time ``t_min``, the mean ``t_m`` of ``count``
    times within ``t_min .. factor t_min`` (the shortest such), and the times used; ``t_min``
    alone when fewer than ``count`` lie in that band (the text allows it)."""
    ts = sorted(float(t) for t in times_s if t is not None and math.isfinite(t))
    if not ts:
        raise ValueError("no valid time")
    band = [t for t in ts if t <= factor * ts[0]]
    if len(band) < count:
        return ts[0], ts[:1]
    used = band[:count]
    return sum(used) / count, used


def axle_adhesion_k(z: float, mass_kg: float, f_dyn_n: float,
                    rolling_resistance_n: float = 0.0) -> float:
    """App. 2 paras 1.1.1 and 1.1.4: ``k = (z P g - R) / F_dyn``, the braking force of the
    braked axle (the vehicle's braking rate ``z`` times its weight ``P g``, less the rolling
    resistance ``R`` [N] of the unbraked axle) over the axle's dynamic load ``F_dyn`` [N]."""
    if not f_dyn_n > 0:
        raise ValueError(f"dynamic axle load {f_dyn_n!r} N must be > 0")
    return (z * mass_kg * G - rolling_resistance_n) / f_dyn_n


def dynamic_axle_loads(f_front_n: float, f_rear_n: float, cog_height_m: float,
                       wheelbase_m: float, z: float, mass_kg: float) -> tuple[float, float]:
    """The rigid-body dynamic axle loads at braking rate ``z``: ``F_fdyn = F_f + (h/E) z P
    g`` and ``F_rdyn = F_r - (h/E) z P g`` [N], from the static loads ``F_f``, ``F_r`` [N],
    the centre-of-gravity height ``h`` and the wheelbase ``E`` [m] (the load transfer the
    regulation's computation assumes; brakesim measures the loads instead)."""
    transfer = cog_height_m / wheelbase_m * z * mass_kg * G
    return f_front_n + transfer, f_rear_n - transfer


def vehicle_k_m(k_f: float, k_r: float, f_fdyn_n: float, f_rdyn_n: float,
                mass_kg: float) -> float:
    """``k_M = (k_f F_fdyn + k_r F_rdyn) / (P g)``: the axles' coefficients of adhesion
    weighted with their dynamic loads [N] during the z_AL stop."""
    return (k_f * f_fdyn_n + k_r * f_rdyn_n) / (mass_kg * G)


def utilisation(z_al: float, k_m: float) -> float:
    """Utilisation of adhesion ``epsilon = z_AL / k_M``."""
    if not k_m > 0:
        raise ValueError(f"k_M {k_m!r} must be > 0")
    return z_al / k_m


# ---- measuring a run -------------------------------------------------------------------
@dataclass(frozen=True)
class TimedRun:
    """One run timed over a speed interval."""

    t_s: float | None  # time from v1 to v2 (None: the run did not reach v2)
    locked: bool  # a braked (or controlled) wheel locked where it must not
    f_dyn_n: dict[str, float]  # axle ("front", "rear") -> mean summed fz over the interval
    status: str  # the run's status


def _axles(result: Result) -> dict[str, list[str]]:
    front = [w for w in result.wheels if w.startswith("F")]
    return {"front": front, "rear": [w for w in result.wheels if w not in front]}


def timed_run(result: Result, v1_kmh: float, v2_kmh: float,
              lock_wheels: Sequence[str]) -> TimedRun:
    """Time ``result`` from ``v1_kmh`` to ``v2_kmh`` after the brake comes on, the mean
    summed vertical load of each axle in that interval, and whether a wheel of
    ``lock_wheels`` had slip > LOCK_SLIP while the speed was above ``v2_kmh``."""
    t, v = result.time_s, result.speed()
    braking = np.nonzero(result.driver_brake > 0.0)[0]
    if not len(braking):
        return TimedRun(None, False, {}, result.status)
    b = int(braking[0])
    zeros = np.zeros_like(t)
    c1 = _cross(t, v, zeros, v1_kmh * KMH, b)
    c2 = _cross(t, v, zeros, v2_kmh * KMH, b)
    fast = (v > v2_kmh * KMH) & (np.arange(len(t)) >= b)
    locked = any(bool(np.any(result.wheels[w].slip[fast] > LOCK_SLIP)) for w in lock_wheels)
    if c1 is None or c2 is None or c2[0] <= c1[0]:
        return TimedRun(None, locked, {}, result.status)
    window = (t >= c1[0]) & (t <= c2[0])
    loads = {axle: float(np.mean(sum(result.wheels[w].fz_n[window] for w in ws)))
             for axle, ws in _axles(result).items() if ws}
    return TimedRun(c2[0] - c1[0], locked, loads, result.status)


def _run(name: str, overrides: Sequence[str]) -> Result:
    from brakesim.runner import run_scenario

    s = load_scenario(f"certify/{name}", overrides)
    return run_scenario(s, outputs=False, progress=False, overrides=overrides).result


# ---- the k search (App. 2 para 1.1) ----------------------------------------------------
def _k_duration_s(surface: str, axle_share: float) -> float:
    """Simulated time an axle-alone test needs to reach 20 km/h at about 80 % of the
    surface's peak friction on that axle's share of the weight (longer runs are too weak
    to matter: they cannot be the fastest)."""
    z_guess = 0.8 * peak_mu(surface) * axle_share
    return 0.15 + 1.5 * (K_TEST_START_KMH - K_TEST_KMH[1]) * KMH / (z_guess * G) + 0.3


def axle_k_search(surface: str, axle: str, *, rel: float = BRACKET_REL,
                  log: Callable[[str], None] = lambda _: None) -> dict[str, Any]:
    """Find the maximum braking rate without locking of ``axle`` ("front" or "rear")
    braked alone on ``surface`` and its ``k`` (App. 2 para 1.1): constant torque runs of
    ``scenarios/certify/r13h_axle_alone.yaml``, bracketed and bisected on "a wheel locks
    above 20 km/h" until the bracket is within ``rel`` (then two tests at 0.99 and 0.98 of
    the highest torque that did not lock); every run that does not lock is a test of
    1.1.3."""
    other = "rear" if axle == "front" else "front"
    base = [f"road.surface={surface}", "road.patches=[]", f"v0_kmh={K_TEST_START_KMH}"]
    probe = _run("r13h_axle_alone", [*base, f"driver.brake.{axle}_torque_nm=100",
                                     f"driver.brake.{other}_torque_nm=0",
                                     "sim.duration_s=0.3"])
    wheels = _axles(probe)[axle]
    b = int(np.nonzero(probe.driver_brake > 0.0)[0][0])
    fz_wheel = float(np.mean([probe.wheels[w].fz_n[b] for w in wheels]))
    mass = float(probe.geometry["mass_kg"])
    share = fz_wheel * len(wheels) / (mass * G)
    lock_torque = peak_mu(surface) * fz_wheel * float(probe.geometry["wheel_radius_m"])
    duration = _k_duration_s(surface, share)
    tests: list[dict[str, Any]] = []

    def test(torque: float) -> bool:
        r = _run("r13h_axle_alone", [*base, f"driver.brake.{axle}_torque_nm={torque:.3f}",
                                     f"driver.brake.{other}_torque_nm=0",
                                     f"sim.duration_s={duration:.3f}"])
        tr = timed_run(r, *K_TEST_KMH, wheels)
        tests.append({"torque_nm": torque, "t_s": tr.t_s, "locked": tr.locked,
                      "f_dyn_n": tr.f_dyn_n.get(axle), "status": tr.status,
                      "z": None if tr.t_s is None else braking_rate(tr.t_s, *K_TEST_KMH)})
        log(f"  k {surface} {axle}: {torque:7.1f} N m -> "
            + ("locked" if tr.locked else "-" if tr.t_s is None else f"t = {tr.t_s:.3f} s"))
        return tr.locked

    lo, hi = 0.5 * lock_torque, 1.6 * lock_torque
    for _ in range(4):  # bracket: lo must not lock, hi must
        if not test(lo):
            break
        lo *= 0.5
    for _ in range(4):
        if test(hi):
            break
        hi *= 1.6
    for _ in range(MAX_BISECTION_STEPS):
        if hi <= (1 + rel) * lo:
            break
        mid = 0.5 * (lo + hi)
        if test(mid):
            hi = mid
        else:
            lo = mid
    for f in NEAR_LOCK_STEPS:  # two more tests just below the highest one that did not lock,
        test(f * lo)  # for the three times within t_min .. 1.05 t_min of 1.1.3.2
    valid = [x for x in tests if not x["locked"] and x["t_s"] is not None
             and x["status"] in ("ok", "incomplete")]
    out: dict[str, Any] = {"surface": surface, "axle": axle, "tests": tests,
                           "mass_kg": mass, "lock_torque_estimate_nm": lock_torque}
    if not valid:
        out.update(k=None, z_m=None, t_m_s=None, used_s=[], f_dyn_n=None)
        return out
    t_m, used = mean_near_minimum([x["t_s"] for x in valid])
    f_dyn = float(np.mean([x["f_dyn_n"] for x in valid if x["t_s"] in used]))
    z_m = braking_rate(t_m, *K_TEST_KMH)
    out.update(t_m_s=t_m, used_s=used, z_m=z_m, f_dyn_n=f_dyn,
               k=axle_adhesion_k(z_m, mass, f_dyn, 0.0))
    return out


# ---- the figures of Annex 6 para 5.3 and Appendix 3 ------------------------------------
def z_mals_required(k_h: float, k_l: float, factor: float = 0.75) -> float:
    """App. 3 para 1.3: the split-adhesion braking rate the laden vehicle must reach,
    ``max(factor (4 k_L + k_H) / 5, k_L)`` (both conditions at once)."""
    return max(factor * (4.0 * k_l + k_h) / 5.0, k_l)


def lock_episodes(t_s: np.ndarray, slip: np.ndarray, v_mps: np.ndarray,
                  above_mps: float) -> tuple[float, float]:
    """The total and the longest time [s] a wheel is locked (slip > ``LOCK_SLIP``) while
    the vehicle speed ``v_mps`` is above ``above_mps`` (a lock below it is permitted, para
    5.3.6); each logged sample counts its own interval to the next."""
    t = np.asarray(t_s, dtype=float)
    if len(t) < 2:
        return 0.0, 0.0
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    locked = (np.asarray(slip) > LOCK_SLIP) & (np.asarray(v_mps) > above_mps)
    total = float(np.sum(dt[locked]))
    longest = run = 0.0
    for on, d in zip(locked, dt, strict=True):
        run = run + d if on else 0.0
        longest = max(longest, run)
    return total, float(longest)


def steering_correction_deg(t_s: np.ndarray, steer_rad: np.ndarray, t0_s: float,
                            window_s: float, ratio: float) -> tuple[float, float]:
    """The largest steering-wheel angle change [deg] from its value at ``t0_s`` (the brake
    application) within ``t0_s .. t0_s + window_s`` and over the rest of the test (para
    5.3.7), from the road-wheel angle ``steer_rad`` times the steering ratio ``ratio``."""
    t = np.asarray(t_s, dtype=float)
    after = t >= t0_s
    if not after.any():
        return 0.0, 0.0
    b = int(np.argmax(after))
    turn = np.degrees(np.abs(np.asarray(steer_rad)[b:] - steer_rad[b])) * ratio
    first = t[b:] <= t0_s + window_s
    return float(turn[first].max()), float(turn.max())


# ---- the campaign -----------------------------------------------------------------------
@dataclass(frozen=True)
class ClauseResult:
    """One line of the report."""

    key: str  # short name, e.g. "epsilon_high"
    clause: str  # where in Regulation No 13-H
    title: str
    figure: float | None  # the measured figure (None: could not be measured)
    unit: str
    limit: str  # the limit as text, e.g. ">= 0.75"
    verdict: str  # "PASS", "FAIL", "MEASURED" (no limit of its own; FAIL if not measured)
    note: str = ""
    limit_read: bool = True  # whether the limit was read in the regulation's stored text


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def _measured(value: float | None) -> str:
    """The verdict of a quantity the procedure measures without a limit of its own:
    ``MEASURED``, or ``FAIL`` when it could not be measured."""
    return "MEASURED" if value is not None else "FAIL"


@dataclass
class _Campaign:
    controller: str
    high: str
    low: str
    ctrl: list[str]  # the controller overrides of every anti-lock run
    log: Callable[[str], None]
    limits: dict[str, float]
    steering_ratio: float
    vmax_kmh: float
    clauses: list[ClauseResult] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)
    results: dict[str, Result] = field(default_factory=dict)

    def lim(self, key: str) -> float:
        return self.limits[key]

    def add(self, key: str, limit_key: str | None, title: str, figure: float | None,
            unit: str, limit: str, verdict: str, note: str = "", clause: str = "") -> None:
        """A clause line; ``limit_key`` names the :data:`LIMITS` entry it is judged on
        (its paragraph and whether it was read), ``clause`` overrides the paragraph."""
        read = True if limit_key is None else (LIMITS[limit_key].read
                                               and self.limits[limit_key]
                                               == LIMITS[limit_key].value)
        where = clause or (LIMITS[limit_key].clause if limit_key else "")
        self.clauses.append(ClauseResult(key, where, title, figure, unit, limit, verdict,
                                         note, read))

    def high_speed_kmh(self, surface: str) -> float:
        """Para 5.3.1's high initial speed on ``surface``: 0.8 v_max, capped."""
        cap = self.lim("sudden_high_cap_kmh" if surface == self.high
                       else "sudden_high_cap_low_kmh")
        return min(0.8 * self.vmax_kmh, cap)


def _utilisation(c: _Campaign, surface: str, tag: str) -> None:
    """App. 2: k_f, k_r on ``surface``, three anti-lock stops, z_AL, k_M and epsilon."""
    ks = {axle: axle_k_search(surface, axle, log=c.log) for axle in ("front", "rear")}
    stops, timed = [], []
    for seed in range(1, ZAL_RUNS + 1):
        r = _run("r13h_abs_stop", [*c.ctrl, f"road.surface={surface}", f"sensors.seed={seed}"])
        stops.append(r)
        timed.append(timed_run(r, *ZAL_TEST_KMH, list(r.control)))
        c.log(f"  z_AL {surface} seed {seed}: {r.status}, t = {timed[-1].t_s}")
    c.results[f"abs_{tag}"] = stops[0]
    ok_runs = all(r.status == "ok" for r in stops) and all(x.t_s for x in timed)
    entry: dict[str, Any] = {"surface": surface, "k_search": ks,
                             "zal_times_s": [x.t_s for x in timed],
                             "zal_status": [r.status for r in stops]}
    eps = z_al = k_m = None
    if ok_runs and ks["front"]["k"] and ks["rear"]["k"]:
        t_m = float(np.mean([x.t_s for x in timed]))
        z_al = braking_rate(t_m, *ZAL_TEST_KMH)
        f_f = float(np.mean([x.f_dyn_n["front"] for x in timed]))
        f_r = float(np.mean([x.f_dyn_n["rear"] for x in timed]))
        mass = ks["front"]["mass_kg"]
        k_m = vehicle_k_m(ks["front"]["k"], ks["rear"]["k"], f_f, f_r, mass)
        eps = utilisation(z_al, k_m)
        entry.update(t_m_s=t_m, z_al=z_al, f_fdyn_n=f_f, f_rdyn_n=f_r, k_m=k_m, epsilon=eps,
                     **load_transfer_check(stops[0], f_f, z_al, mass))
    c.data[f"utilisation_{tag}"] = entry
    src = "App. 2 para 1.1"
    for axle in ("front", "rear"):
        k = ks[axle]
        c.add(f"k_{axle}_{tag}", None, f"k_{axle[0]} on {surface} ({axle} axle alone, no ABS, "
              "40 -> 20 km/h)", k["k"], "-", "none (an input of epsilon)", _measured(k["k"]),
              f"peak mu of the tyre on {surface}: {peak_mu(surface):.3f}; z_m = "
              + (f"{k['z_m']:.3f} from t_m = {k['t_m_s']:.3f} s over {len(k['used_s'])} "
                 "test(s)" if k["k"] is not None else "no test without lock"),
              clause=f"{src}.1-1.1.4")
    c.add(f"z_al_{tag}", None, f"z_AL on {surface} with {c.controller}", z_al, "-",
          "none (an input of epsilon)", _measured(z_al),
          "sensor seeds 1-3 make the three tests; stops: " + ", ".join(entry["zal_status"]),
          clause="App. 2 (z_AL, mean of three tests 45 -> 15 km/h)")
    c.add(f"k_m_{tag}", None, f"k_M on {surface}", k_m, "-", "none (an input of epsilon)",
          _measured(k_m), "dynamic loads measured (fz_n)",
          clause="App. 2 (k_M weighted with the dynamic axle loads)")
    lim = c.lim("epsilon_min")
    c.add(f"epsilon_{tag}", "epsilon_min", f"utilisation of adhesion on {surface}", eps, "-",
          f">= {lim:g}", _verdict(eps is not None and eps >= lim),
          "epsilon > 1: the anti-lock stop holds the slip nearer the friction peak than the "
          "constant-torque k tests can (their k is below the tyre's peak mu)"
          if eps is not None and eps > 1.0 else "")


def load_transfer_check(result: Result, f_fdyn_n: float, z: float,
                        mass_kg: float) -> dict[str, float]:
    """The centre-of-gravity height ``h = (F_fdyn - F_f) E / (z P g)`` [m] that the
    measured front dynamic load ``f_fdyn_n`` implies at braking rate ``z`` under the
    rigid-body transfer of :func:`dynamic_axle_loads`, with the static front load ``F_f``
    (summed fz when the brake comes on) and the wheelbase ``E`` of ``result``: how
    brakesim's measured loads compare with the regulation's computed ones."""
    b = int(np.nonzero(result.driver_brake > 0.0)[0][0])
    axles = _axles(result)
    pos = result.geometry["wheel_positions_m"]
    e = (float(np.mean([pos[w][0] for w in axles["front"]]))
         - float(np.mean([pos[w][0] for w in axles["rear"]])))
    f_f = float(sum(result.wheels[w].fz_n[b] for w in axles["front"]))
    return {"f_f_static_n": f_f, "wheelbase_m": e,
            "implied_cog_height_m": (f_fdyn_n - f_f) * e / (z * mass_kg * G)}


def _lock_clause(c: _Campaign, key: str, clause: str, title: str, result: Result,
                 note: str = "") -> None:
    """No lock of a directly controlled wheel (every wheel with a controller: with
    select-low every sensed wheel counts as directly controlled) above the permitted
    speed, a lock up to ``brief_lock_s`` counted as brief."""
    above_kmh, brief = c.lim("lock_free_above_kmh"), c.lim("brief_lock_s")
    v = result.speed()
    per = {w: lock_episodes(result.time_s, result.wheels[w].slip, v, above_kmh * KMH)
           for w in result.control}
    longest = max((x[1] for x in per.values()), default=None)
    ok = result.status == "ok" and longest is not None and longest <= brief
    c.add(key, "brief_lock_s", title, longest, "s",
          f"longest lock <= {brief:g} s above {above_kmh:g} km/h", _verdict(ok),
          (f"run {result.status}; " if result.status != "ok" else "")
          + f"locked above {above_kmh:g} km/h [s] (total / longest): "
          + ", ".join(f"{w} {a:.3f} / {b:.3f}" for w, (a, b) in per.items())
          + (f"; {note}" if note else ""), clause=clause)


def _patches(surface: str, x_m: float) -> str:
    return f"road.patches=[{{x_start_m: {x_m:.3f}, x_end_m: 100000.0, surface: {surface}}}]"


def _brake_index(result: Result) -> int:
    return int(np.nonzero(result.driver_brake > 0.0)[0][0])


def cycling_time_s(result: Result) -> float | None:
    """The time [s] by which every controlled wheel's controller has become active after
    the brake came on (the anti-lock system "fully cycling"), None if one never does."""
    t, b = result.time_s, _brake_index(result)
    first = []
    for series in result.control.values():
        on = np.nonzero(series.active[b:].astype(bool))[0]
        if not len(on):
            return None
        first.append(float(t[b + int(on[0])]))
    return max(first) if first else None


def front_x_m(result: Result) -> np.ndarray:
    """Per sample: the x [m] of the foremost front-wheel contact point."""
    front = [w for w in result.wheels if w.startswith("F")]
    return np.max([result.wheels[w].contact_m[:, 0] for w in front], axis=0)


def _passage(result: Result, x_m: float) -> tuple[float | None, float | None]:
    """The time [s] and the vehicle speed [km/h] when a front wheel reaches ``x_m``."""
    on = np.nonzero(front_x_m(result) >= x_m)[0]
    if not len(on):
        return None, None
    k = int(on[0])
    return float(result.time_s[k]), float(result.speed()[k] / KMH)


def _sudden(c: _Campaign) -> None:
    """Para 5.3.1: the full force suddenly applied at 40 km/h and at the high initial
    speed, on both surfaces: no lock."""
    for surface, tag in ((c.high, "high"), (c.low, "low")):
        for speed_key, v_kmh in (("low", c.lim("sudden_low_kmh")),
                                 ("high", c.high_speed_kmh(surface))):
            r = _run("r13h_sudden", [*c.ctrl, f"road.surface={surface}", f"v0_kmh={v_kmh:g}"])
            c.results[f"sudden_{tag}_{speed_key}"] = r
            c.log(f"  sudden {surface} {v_kmh:g} km/h: {r.status}")
            _lock_clause(c, f"sudden_{tag}_{speed_key}", "Annex 6 para 5.3.1",
                         f"full force suddenly at {v_kmh:g} km/h on {surface}: controlled "
                         "wheels do not lock", r)


def _reference(c: _Campaign, key: str, scenario: str, overrides: Sequence[str]) -> Result:
    """A run the campaign already made under ``key``, or made now."""
    if key not in c.results:
        c.results[key] = _run(scenario, [*c.ctrl, *overrides])
    return c.results[key]


def _cycling_clause(c: _Campaign, key: str, clause: str, result: Result,
                    t_pass: float | None) -> None:
    t_cyc = cycling_time_s(result)
    ok = t_pass is not None and t_cyc is not None and t_cyc <= t_pass
    c.add(key, None, "test condition: the anti-lock system fully cycling at the passage "
          "(every controlled wheel active before it)",
          None if t_cyc is None or t_pass is None else t_pass - t_cyc, "s",
          "cycling before the passage", _verdict(ok),
          "time from the last wheel's activation to the passage", clause=clause)


def _high_to_low(c: _Campaign) -> None:
    """Para 5.3.2: from high to low adhesion, the passage at low and at high speed, the
    anti-lock system fully cycling on the high surface: no lock. Each passage is placed
    FULL_CYCLING_S after every wheel cycles in the same stop on the high surface alone."""
    for tag, key, scenario, v_kmh in (
            ("low", "abs_high", "r13h_abs_stop", None),
            ("high", "sudden_high_high", "r13h_sudden", c.high_speed_kmh(c.high))):
        over = [f"road.surface={c.high}"] + ([f"v0_kmh={v_kmh:g}"] if v_kmh else [])
        ref = _reference(c, key, scenario, over)
        t_cyc = cycling_time_s(ref)
        if t_cyc is None:
            c.add(f"high_to_low_{tag}_lock", None, f"{c.high} -> {c.low} at {tag} speed",
                  None, "s", "-", "FAIL", "the anti-lock system never cycled on the high "
                  "surface: no passage can be placed", clause="Annex 6 para 5.3.2")
            continue
        x_pass = float(np.interp(t_cyc + FULL_CYCLING_S, ref.time_s, front_x_m(ref)))
        v0 = float(ref.speed()[0] / KMH)
        r = _run("r13h_high_to_low", [*c.ctrl, f"road.surface={c.high}", f"v0_kmh={v0:.3f}",
                                       _patches(c.low, x_pass)])
        c.results[f"high_to_low_{tag}"] = r
        t_pass, v_pass = _passage(r, x_pass)
        c.data[f"high_to_low_{tag}"] = {"x_pass_m": x_pass, "v_pass_kmh": v_pass, "v0_kmh": v0}
        c.add(f"high_to_low_{tag}_speed", None, f"{c.high} -> {c.low}: speed at the passage "
              f"({tag} speed)", v_pass, "km/h", "none (a test condition)", _measured(v_pass),
              f"from {v0:.0f} km/h, the low surface from x = {x_pass:.2f} m",
              clause="Annex 6 para 5.3.2")
        _cycling_clause(c, f"high_to_low_{tag}_cycling", "Annex 6 para 5.3.2", r, t_pass)
        _lock_clause(c, f"high_to_low_{tag}_lock", "Annex 6 para 5.3.2",
                     f"{c.high} -> {c.low} at {tag} speed: controlled wheels do not lock", r)
        _lock_bound_clause(c, f"high_to_low_{tag}_lock_bound", tag, r,
                           [*c.ctrl, f"road.surface={c.high}", f"v0_kmh={v0:.3f}"])


def _lock_bound_clause(c: _Campaign, key: str, tag: str, r: Result,
                       overrides: Sequence[str]) -> None:
    """The longest lock after the passage against the lower bound the EMB's release rate,
    delay and lag and the road's spin-up impose (:mod:`brakesim.friction_drop`): 1 is the
    best any controller can do with this actuator."""
    from brakesim.friction_drop import friction_drops
    from brakesim.runner import build_vehicle

    vehicle = build_vehicle(load_scenario("certify/r13h_high_to_low", overrides))
    inertias = {w: vehicle.wheel_spin(w)[0] for w in vehicle.wheel_names}
    drops = [d for d in friction_drops(r, vehicle.actuator_params, inertias_kgm2=inertias)
             if d["lock_s"] > 0.0 and d["lock_over_bound"] is not None]
    worst = max(drops, key=lambda d: d["lock_s"], default=None)
    figure = None if worst is None else worst["lock_over_bound"]
    detail = ("no wheel locked after the passage" if worst is None else
              f"{worst['wheel']} locked {worst['lock_s']:.3f} s against the EMB's bound "
              f"{worst['lock_bound_s']:.3f} s (release at {worst['release_rate_nmps']:g} "
              f"N m/s to {worst['t_low_nm']:.0f} N m, then the wheel's spin-up "
              f"{worst['spin_up_s']:.3f} s)")
    c.add(key, None, f"{c.high} -> {c.low} at {tag} speed: lock over the actuator's bound",
          figure, "x", "none (1 = the best an anti-lock system can do with this actuator)",
          "MEASURED", detail, clause="Annex 6 para 5.3.2")


def _low_to_high(c: _Campaign) -> None:
    """Para 5.3.3: from low to high adhesion at about 50 km/h, the anti-lock system fully
    cycling on the low surface: no lock; the deceleration's rise and the course."""
    v0 = c.high_speed_kmh(c.low)
    ref = _reference(c, "sudden_low_high", "r13h_sudden", [f"road.surface={c.low}",
                                                           f"v0_kmh={v0:g}"])
    target = c.lim("low_to_high_kmh")
    where = "Annex 6 para 5.3.3"
    below = np.nonzero(ref.speed() <= target * KMH)[0]
    if not len(below):
        c.add("low_to_high_lock", None, f"{c.low} -> {c.high}", None, "s", "-", "FAIL",
              f"the stop on {c.low} never fell to {target:g} km/h", clause=where)
        return
    x_pass = float(front_x_m(ref)[int(below[0])])
    r = _run("r13h_low_to_high", [*c.ctrl, f"road.surface={c.low}", f"v0_kmh={v0:g}",
                                   _patches(c.high, x_pass)])
    c.results["low_to_high"] = r
    t_pass, v_pass = _passage(r, x_pass)
    c.add("low_to_high_speed", "low_to_high_kmh", f"{c.low} -> {c.high}: speed at the passage",
          v_pass, "km/h", f"about {target:g} km/h", _measured(v_pass),
          f"from {v0:.0f} km/h, the high surface from x = {x_pass:.2f} m")
    _cycling_clause(c, "low_to_high_cycling", where, r, t_pass)
    _lock_clause(c, "low_to_high_lock", where,
                 f"{c.low} -> {c.high}: controlled wheels do not lock", r)
    level = 0.75 * peak_mu(c.high) * G
    rise = decel_rise_time(r, x_pass, level)
    k = None if t_pass is None else int(np.searchsorted(r.time_s, t_pass))
    lateral = None if k is None else float(np.max(np.abs(r.y_m[k:] - r.y_m[k])))
    heading = None if k is None else float(np.degrees(np.max(np.abs(r.yaw_rad[k:]
                                                                    - r.yaw_rad[k]))))
    c.data["low_to_high"] = {"x_pass_m": x_pass, "v_pass_kmh": v_pass, "rise_s": rise,
                             "lateral_m": lateral, "heading_deg": heading}
    c.add("low_to_high_rise", None, f"{c.low} -> {c.high}: deceleration rises to 0.75 k_H g "
          f"= {level:.2f} m/s^2 after a front wheel reaches the high surface", rise, "s",
          "\"within a reasonable time\" (no figure in the text)", _measured(rise),
          "a 50 ms moving average of the deceleration", clause=where)
    c.add("low_to_high_course", None, f"{c.low} -> {c.high}: lateral deviation after the "
          "passage", lateral, "m", "\"shall not deviate from its initial course\" (no "
          "figure)", _measured(lateral), f"heading change {heading:.2f} deg"
          if heading is not None else "", clause=where)


def decel_rise_time(result: Result, x_jump_m: float, level_mps2: float,
                    smooth_s: float = 0.05) -> float | None:
    """Time [s] from a front wheel's contact point reaching ``x_jump_m`` until the vehicle
    deceleration ``-ax`` (a ``smooth_s`` moving average) first reaches ``level_mps2``;
    None if either never happens."""
    t = result.time_s
    on = np.nonzero(front_x_m(result) >= x_jump_m)[0]
    if not len(on):
        return None
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1e-3
    n = max(1, int(round(smooth_s / dt)))
    decel = np.convolve(-result.ax_mps2, np.ones(n) / n, mode="same")
    k0 = int(on[0])
    hit = np.nonzero(decel[k0:] >= level_mps2)[0]
    return None if not len(hit) else float(t[k0 + int(hit[0])] - t[k0])


def _k_of(c: _Campaign, surface: str, tag: str) -> tuple[float, str]:
    """k of ``surface`` for Appendix 3 (by App. 2 para 1.1: the k_M of its utilisation
    test), or the tyre's peak mu when that test was not run."""
    k_m = c.data.get(f"utilisation_{tag}", {}).get("k_m")
    return (k_m, "k_M of App. 2") if k_m else (peak_mu(surface), "tyre's peak mu")


def boundary_margin_m(result: Result, split_y_m: float) -> float | None:
    """The smallest distance [m] between a tyre's inner edge and the split line over the
    run: positive while every tyre stays on its own side (left wheels, which start at
    y > split_y_m, above it; right wheels below)."""
    half = 0.5 * float(result.geometry.get("wheel_width_m", 0.0))
    margins = []
    for w in result.wheels.values():
        y = w.contact_m[:, 1] - split_y_m
        side = 1.0 if y[0] > 0 else -1.0
        margins.append(float(np.min(side * y)) - half)
    return min(margins) if margins else None


def _split(c: _Campaign) -> None:
    """Para 5.3.4 (no lock at 50 km/h on split adhesion), App. 3 (z_MALS), para 5.3.7
    (steering correction) and the boundary."""
    k_h, src_h = _k_of(c, c.high, "high")
    k_l, src_l = _k_of(c, c.low, "low")
    ratio = k_h / k_l
    c.add("split_ratio", "ratio_min", f"k_H / k_L ({c.high} / {c.low})", ratio, "-",
          f">= {c.lim('ratio_min'):g}", _verdict(ratio >= c.lim("ratio_min")),
          f"k_H: {src_h}, k_L: {src_l}")
    v0 = c.lim("split_kmh")
    base = load_scenario("certify/r13h_split_mu")
    r = _run("r13h_split_mu", [*c.ctrl, f"road.surface={c.high}", f"road.right={c.low}",
                               f"v0_kmh={v0:g}"])
    c.results["split"] = r
    _lock_clause(c, "split_lock", "Annex 6 para 5.3.4",
                 f"split adhesion from {v0:g} km/h: controlled wheels do not lock", r,
                 "rear axle select-low")
    z = timed_run(r, *ZAL_TEST_KMH, []).t_s
    z_mals = None if z is None else braking_rate(z, *ZAL_TEST_KMH)
    need = z_mals_required(k_h, k_l, c.lim("z_mals_factor"))
    c.add("split_z_mals", "z_mals_factor", "split adhesion braking rate z_MALS", z_mals, "-",
          f">= {need:.3f} = max({c.lim('z_mals_factor'):g} (4 k_L + k_H) / 5, k_L)",
          _verdict(z_mals is not None and z_mals >= need),
          "z timed from 45 to 15 km/h as z_AL (App. 3 names no interval); brakesim's model "
          "has one mass, laden = as modelled")
    t0 = float(r.time_s[_brake_index(r)])
    first, total = steering_correction_deg(r.time_s, r.driver_steer_rad, t0,
                                           c.lim("steer_window_s"), c.steering_ratio)
    note = (f"steering-wheel angle = {c.steering_ratio:g} x the driver's road-wheel angle "
            "(brakesim's models have no steering column; --steering-ratio)")
    c.add("split_steer_initial", "steer_initial_deg", f"steering correction in the initial "
          f"{c.lim('steer_window_s'):g} s", first, "deg", f"<= {c.lim('steer_initial_deg'):g}",
          _verdict(first <= c.lim("steer_initial_deg")), note)
    c.add("split_steer_total", "steer_total_deg", "steering correction over the test", total,
          "deg", f"<= {c.lim('steer_total_deg'):g}",
          _verdict(total <= c.lim("steer_total_deg")), note)
    margin = boundary_margin_m(r, base.road.split_y_m)
    lim = c.lim("boundary_margin_m")
    c.add("split_boundary", "boundary_margin_m", "no tyre crosses the boundary between the "
          "surfaces", margin, "m", f">= {lim:g} (inner tyre edge to the boundary)",
          _verdict(margin is not None and margin >= lim),
          "the car starts centred on the boundary; the tyre's half width from the model")
    b = _brake_index(r)
    yaw = float(np.degrees(np.max(np.abs(r.yaw_rad[b:] - r.yaw_rad[b]))))
    c.data["split"] = {"steer_initial_deg": first, "steer_total_deg": total, "yaw_deg": yaw,
                       "z_mals": z_mals, "z_mals_required": need, "boundary_margin_m": margin,
                       "k_h": k_h, "k_l": k_l}
    c.add("split_yaw", None, "yaw angle over the stop", yaw, "deg",
          "none (the text bounds the steering correction)", _measured(yaw),
          "the driver model holds the heading", clause="Annex 6 para 5.3.4")


def _limits(overrides: Mapping[str, float] | None) -> dict[str, float]:
    out = {k: v.value for k, v in LIMITS.items()}
    for key, value in (overrides or {}).items():
        if key not in LIMITS:
            raise ScenarioError(f"--limit: unknown limit {key!r}{did_you_mean(key, LIMITS)}; "
                                f"allowed: {', '.join(LIMITS)}")
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
            raise ScenarioError(f"--limit: {key}: expected a number >= 0 "
                                f"({LIMITS[key].unit}), got {value!r}")
        out[key] = float(value)
    return out


def _check_surfaces(high: str, low: str, limits: Mapping[str, float]) -> None:
    for name, s in (("--high", high), ("--low", low)):
        if s not in SURFACES:
            raise ScenarioError(f"{name}: unknown surface {s!r}{did_you_mean(s, SURFACES)}; "
                                f"allowed: {', '.join(SURFACES)}")
    if peak_mu(low) > limits["low_k_max"]:
        raise ScenarioError(f"--low: {low} has peak mu {peak_mu(low):.3f}; the low-adhesion "
                            f"surface must have k <= {limits['low_k_max']:g}")
    if peak_mu(high) < limits["high_k_min"]:
        raise ScenarioError(f"--high: {high} has peak mu {peak_mu(high):.3f}; the "
                            f"high-adhesion surface must have k >= {limits['high_k_min']:g}")
    if peak_mu(high) / peak_mu(low) < limits["ratio_min"]:
        raise ScenarioError(f"--high/--low: {high}/{low} have a peak-mu ratio "
                            f"{peak_mu(high) / peak_mu(low):.2f}; it must be >= "
                            f"{limits['ratio_min']:g}")


def run_r13h(controller: str = "slip_pid", *, high: str = "dry_asphalt", low: str = "snow",
             only: Sequence[str] | None = None, limits: Mapping[str, float] | None = None,
             steering_ratio: float = STEERING_RATIO, vmax_kmh: float = VMAX_KMH,
             overrides: Sequence[str] = (),
             log: Callable[[str], None] = lambda _: None) -> dict[str, Any]:
    """Run the R13-H anti-lock tests with ``controller`` (a ``control.kind``, or a file
    holding a ``control:`` block, :func:`brakesim.compare.controller_overrides`) on every
    wheel, production sensing, and return ``{"clauses": [...], "data": ..., "results":
    {name: Result}}``. ``only`` names a subset of :data:`TESTS`; ``limits`` replaces
    entries of :data:`LIMITS`; ``steering_ratio`` turns the driver's road-wheel angle into
    the steering-wheel angle; ``vmax_kmh`` is the vehicle's maximum speed (para 5.3.1's
    high speed is 0.8 of it, capped); ``overrides`` (``key.path=value`` texts, as
    ``brakesim run --set``) apply to every anti-lock run after the controller's. Raises
    ``ValueError`` (a ``ScenarioError``) for an unknown controller, surface, test or limit
    or a bad override."""
    from brakesim.compare import controller_label, controller_overrides

    lims = _limits(limits)
    _check_surfaces(high, low, lims)
    for name, value in (("--steering-ratio", steering_ratio), ("--vmax-kmh", vmax_kmh)):
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"{name}: expected a number > 0, got {value!r}")
    which = list(TESTS if not only else only)
    for w in which:
        if w not in TESTS:
            raise ScenarioError(f"--only: unknown test {w!r}{did_you_mean(w, TESTS)}; "
                                f"allowed: {', '.join(TESTS)}")
    base = load_scenario("certify/r13h_abs_stop")
    label = controller_label(controller)  # a controller file's name: or stem
    ctrl = [*controller_overrides(base, controller), *overrides]
    if overrides:
        load_scenario("certify/r13h_abs_stop", ctrl)  # a bad override is refused here
    c = _Campaign(label, high, low, ctrl, log, lims, float(steering_ratio), float(vmax_kmh))
    steps = {"utilisation_high": lambda: _utilisation(c, high, "high"),
             "utilisation_low": lambda: _utilisation(c, low, "low"),
             "sudden": lambda: _sudden(c), "high_to_low": lambda: _high_to_low(c),
             "low_to_high": lambda: _low_to_high(c), "split": lambda: _split(c)}
    for name in TESTS:
        if name in which:
            steps[name]()
    return {"controller": label, **({"controller_file": controller} if label != controller
                                    else {}),
            "controller_overrides": c.ctrl, "high": high,
            "low": low, "tests": which, "steering_ratio": c.steering_ratio,
            "vmax_kmh": c.vmax_kmh,
            "limits": {k: {**asdict(v), "value": lims[k], "default": v.value}
                       for k, v in LIMITS.items()},
            "clauses": [asdict(x) for x in c.clauses], "data": c.data, "results": c.results,
            "text_not_found": TEXT_NOT_FOUND}
