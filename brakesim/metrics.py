"""Key performance indicators of a stop, computed from a :class:`~brakesim.result.Result`.

Definitions (SI units):

- braking starts at the first sample with a driver brake demand > 0 (``t_b``, ``v_b``);
- the vehicle has stopped at the first later sample with speed <= ``stop_speed_mps``
  (default 0.05 m/s, the ``v_stop`` of the activation logic);
- ``stopping_distance_m``: path length (integral of the speed) from ``t_b`` to the stop;
  ``stopping_time_s`` likewise;
- ``mfdd_mps2``: mean fully developed deceleration, ECE R13-H annex 4:
  ``(v_80^2 - v_10^2) / (2 (s_10 - s_80))`` between 80 % and 10 % of ``v_b``;
- ``mean_decel_mps2``: ``(v_b - v_end) / stopping_time_s``;
- ``mu_load(t)``: the load-weighted peak friction of the road under the wheels,
  ``sum(mu_i Fz_i) / sum(Fz_i)`` (``WheelSeries.mu``, ``fz_n``), with ``mu_i`` the tyre's
  own peak on the surface under wheel ``i``; undefined where every wheel is lifted;
- ``peak_mu``: ``mu_load`` when braking starts (at ``t_b``);
- ``peak_mu_mean``: the time average of ``mu_load`` over the window MFDD is measured in,
  from ``t_80`` (speed 0.8 ``v_b``) to ``t_10`` (0.1 ``v_b``), times interpolated between
  samples, ``mu_load`` integrated by the trapezoidal rule; on a uniform road it equals
  ``peak_mu``;
- ``peak_mu_distance_mean``: the average of ``mu_load`` over the distance travelled in that
  window (``s_80`` to ``s_10``). MFDD is itself a distance average of the deceleration
  (``(v_80^2 - v_10^2) / 2 = integral of a ds``), so on a level road a stop can reach
  ``mfdd = peak_mu_distance_mean g`` at most (drag aside); where the friction changes
  inside the window the time average weights the slow part of the stop more (after a
  change from high to low friction ``peak_mu_mean`` is the lower of the two, and MFDD
  over it can exceed 1 for a stop that uses all the friction there is);
- ``adhesion_utilisation``: ``mfdd / (peak_mu_distance_mean g)`` (the ABS
  adhesion-utilisation measure, against the friction actually under the wheels along the
  stop, averaged over the same distance as MFDD: at most 1 on a level road, drag aside;
  on a uniform road ``mfdd / (peak_mu g)``);
- per wheel: ``max_slip`` and ``locked_time_s`` (the time at slip > 0.9) while the true
  speed is above ``lock_above_mps``: the wheel's controller's hand-over speed (``v_on`` of
  Table 3.1, below which its low-speed logic takes the car to a stop and a wheel may
  lock; :func:`brakesim.control.handover_speed_mps`), or 2.5 m/s (Table 3.1's ``v_on``)
  for a wheel without one; ``abs_activations`` (entries into the active state),
  ``slip_rms_error`` (RMS of measured - set-point while a slip controller is active),
  ``active_time_s``; ``slip_oscillation`` and ``slip_oscillation_hz``, the slip's
  limit-cycle half-amplitude and its frequency, with ``slip_oscillation_v_high_mps`` and
  ``slip_oscillation_v_low_mps``, the highest and lowest true speed in the window it was
  found in (:func:`slip_oscillation`; all four ``None`` when it finds none);
- ``warnings``: statements about the run a reader of the KPIs must not miss
  (:func:`run_warnings`); empty for a clean run;
- ``speed_estimate`` (``None`` when the result has no speed estimate, ``Result.estimate``):
  the vehicle-speed estimate ``v_est`` the controllers used against the true longitudinal
  speed ``v`` (``Result.vx_mps``, the chassis CoM's, where the shipped models put the
  inertial sensor the estimate refers to), over the logged samples from ``t_b`` on where
  ``v > above_mps`` (5 m/s): ``rms_error_rel`` and ``max_error_rel`` of the relative
  error ``|v_est - v| / v``, ``max_error_mps`` of ``|v_est - v|`` (all three ``None`` when
  no sample qualifies), ``speed_source``; and over the whole run, ``anchor_time_s``, the
  time some wheel's torque cap was below 1 (a wheel under-braked to re-anchor the
  estimate; samples times the median sample period), and ``anchor_events``, the number of
  such windows (overlapping caps on several wheels are one window).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brakesim.result import Result

G = 9.81
V_ON_MPS = 2.5  # speed above which a locked wheel without a hand-over speed counts (v_on
# of Table 3.1)
LOCK_SLIP = 0.9  # slip above which a wheel counts as locked
ESTIMATE_ABOVE_MPS = 5.0  # true speed above which the estimate's relative error counts
MFDD_HIGH, MFDD_LOW = 0.8, 0.1  # the MFDD window: from 0.8 v_b down to 0.1 v_b (R13-H)

# slip_oscillation: the slip's limit cycle while a controller regulates it
OSCILLATION_WINDOW_S = 0.5  # length of the windows the half-amplitude is taken over, s
OSCILLATION_SETTLE_S = 1.0  # left out after the controller becomes active and after each
# change of surface under the wheel (the transient of finding the friction peak), s
OSCILLATION_ABOVE_HANDOVER_MPS = 0.5  # counted only while the true speed exceeds the
# hand-over speed by this much: the hand-over itself is not the controller's cycle, m/s
CROSSING_HYSTERESIS = 0.25  # a crossing of the window's mean counts once the slip has
# moved this share of the window's half-amplitude beyond it (ripple does not count)
LIMIT_CYCLE_SLIP = 0.03  # a slip half-amplitude above this is reported as a limit cycle
ADHESION_IMPLAUSIBLE = 1.05  # an adhesion utilisation above this is reported: a car on a
# level road cannot decelerate faster than the friction under its wheels allows (5 % of
# margin for aerodynamic drag and the tyres' load-dependent peak)


def _cumulative_distance(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    if len(t) < 2:
        return np.zeros_like(t)
    seg = 0.5 * (v[1:] + v[:-1]) * np.diff(t)
    return np.concatenate([[0.0], np.cumsum(seg)])


def _cross(t: np.ndarray, v: np.ndarray, s: np.ndarray, level: float, start: int):
    """First time after ``start`` the speed falls to ``level``: (t, s), interpolated."""
    below = np.nonzero(v[start:] <= level)[0]
    if len(below) == 0:
        return None
    k = start + int(below[0])
    if k == start:
        return float(t[k]), float(s[k])
    v0, v1 = v[k - 1], v[k]
    f = (v0 - level) / (v0 - v1) if v0 != v1 else 1.0
    return float(t[k - 1] + f * (t[k] - t[k - 1])), float(s[k - 1] + f * (s[k] - s[k - 1]))


def summarize(result: Result, *, stop_speed_mps: float = 0.05) -> dict:
    """The KPIs of a stop as a JSON-ready dict (``None`` where a KPI is undefined)."""
    t = result.time_s
    v = result.speed()
    s = _cumulative_distance(t, v)
    out: dict = {
        "model": result.model,
        "status": result.status,
        "message": result.message,
        "sim_time_s": float(t[-1]) if len(t) else 0.0,
        "wall_time_s": result.wall_time_s,
        "steps": result.steps,
        "v0_mps": float(v[0]) if len(v) else None,
        "final_speed_mps": float(v[-1]) if len(v) else None,
    }
    braking = np.nonzero(result.driver_brake > 0.0)[0]
    kpis = dict.fromkeys(
        ("stopping_distance_m", "stopping_time_s", "mfdd_mps2", "mean_decel_mps2", "peak_mu",
         "peak_mu_mean", "peak_mu_distance_mean", "adhesion_utilisation", "v_brake_mps"))
    if len(braking):
        b = int(braking[0])
        vb = float(v[b])
        kpis["v_brake_mps"] = vb
        mu_load = load_weighted_mu(result)
        kpis["peak_mu"] = None if np.isnan(mu_load[b]) else float(mu_load[b])
        stop = _cross(t, v, s, stop_speed_mps, b)
        if stop is not None:
            ts, ss = stop
            kpis["stopping_time_s"] = ts - float(t[b])
            kpis["stopping_distance_m"] = ss - float(s[b])
            if kpis["stopping_time_s"] > 0:
                kpis["mean_decel_mps2"] = (vb - stop_speed_mps) / kpis["stopping_time_s"]
        p80 = _cross(t, v, s, MFDD_HIGH * vb, b)
        p10 = _cross(t, v, s, MFDD_LOW * vb, b)
        if p80 is not None and p10 is not None and p10[1] > p80[1]:
            mfdd = ((MFDD_HIGH * vb) ** 2 - (MFDD_LOW * vb) ** 2) / (2 * (p10[1] - p80[1]))
            kpis["mfdd_mps2"] = mfdd
            kpis["peak_mu_mean"] = _window_mean(t, mu_load, p80[0], p10[0])
            kpis["peak_mu_distance_mean"] = _window_mean(s, mu_load, p80[1], p10[1])
            if kpis["peak_mu_distance_mean"]:
                kpis["adhesion_utilisation"] = mfdd / (kpis["peak_mu_distance_mean"] * G)
    out.update(kpis)
    oscillation = slip_oscillation(result)
    wheels = {}
    for name, w in result.wheels.items():
        c = result.control.get(name)
        above = lock_above_mps(c)
        fast = v > above
        entry = {
            "lock_above_mps": above,
            "max_slip": float(np.max(w.slip[fast])) if fast.any() else 0.0,
            "locked_time_s": float(np.sum((w.slip > LOCK_SLIP) & fast) * _sample_dt(t)),
            "abs_activations": 0,
            "active_time_s": 0.0,
            "slip_rms_error": None,
        }
        if c is not None:
            active = c.active.astype(bool)
            starts = np.sum(active[1:] & ~active[:-1]) + int(active[:1].sum())
            entry["abs_activations"] = int(starts)
            entry["active_time_s"] = float(np.sum(active) * _sample_dt(t))
            if "slip" in c.kind and "relative" not in c.kind and active.any():
                err = c.measured[active] - c.setpoint[active]
                entry["slip_rms_error"] = float(math.sqrt(np.mean(err**2)))
            entry["controller"] = c.kind
        osc = oscillation[name]
        entry["slip_oscillation"] = None if osc is None else osc.half_amplitude
        entry["slip_oscillation_hz"] = None if osc is None else osc.frequency_hz
        entry["slip_oscillation_v_high_mps"] = None if osc is None else osc.v_high_mps
        entry["slip_oscillation_v_low_mps"] = None if osc is None else osc.v_low_mps
        wheels[name] = entry
    out["wheels"] = wheels
    out["speed_estimate"] = _speed_estimate(result, int(braking[0]) if len(braking) else None)
    out["warnings"] = run_warnings(out)
    return out


def load_weighted_mu(result: Result) -> np.ndarray:
    """Per sample, the load-weighted peak friction under the wheels ``sum(mu_i Fz_i) /
    sum(Fz_i)`` (``WheelSeries.mu``, ``fz_n``); NaN where no wheel carries load."""
    n = len(result.time_s)
    if not result.wheels:
        return np.full(n, np.nan)
    fz = np.array([np.asarray(w.fz_n, dtype=float) for w in result.wheels.values()])
    mu = np.array([np.asarray(w.mu, dtype=float) for w in result.wheels.values()])
    total = fz.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(total > 0.0, (mu * fz).sum(axis=0) / total, np.nan)


def _window_mean(x: np.ndarray, y: np.ndarray, x0: float, x1: float) -> float | None:
    """The mean of ``y`` over ``x0 <= x <= x1`` against ``x`` (increasing), the
    trapezoidal integral of ``y`` with its ends interpolated, over ``x1 - x0``; the spans
    where ``y`` is NaN are left out of both. ``None`` when nothing is left."""
    inside = (x > x0) & (x < x1)
    xs = np.concatenate([[x0], x[inside], [x1]])
    finite = np.isfinite(y)
    if not finite.any():
        return None
    ends = np.interp([x0, x1], x[finite], y[finite])
    ys = np.concatenate([[ends[0]], y[inside], [ends[1]]])
    span = np.diff(xs)
    both = np.isfinite(ys[1:]) & np.isfinite(ys[:-1])
    width = float(np.sum(span[both]))
    if width <= 0.0:
        return None
    return float(np.sum(0.5 * (ys[1:] + ys[:-1])[both] * span[both]) / width)


@dataclass(frozen=True)
class SlipOscillation:
    """The slip's limit cycle on one wheel: its worst window (:func:`slip_oscillation`)."""

    half_amplitude: float  # (max - min) / 2 of the true slip in the window, slip [-]
    frequency_hz: float | None  # from the crossings of its mid-range (crossing_frequency_hz)
    t_start_s: float  # the window's first sample
    t_end_s: float  # the window's last sample
    v_high_mps: float  # the highest true speed in the window
    v_low_mps: float  # the lowest true speed in the window


def oscillation_samples(result: Result, name: str) -> np.ndarray:
    """The samples where :func:`slip_oscillation` looks at wheel ``name``'s slip (bool):
    its controller active (``ControlSeries.active``), the true speed above the hand-over
    speed (:func:`lock_above_mps`) plus :data:`OSCILLATION_ABOVE_HANDOVER_MPS`, and not
    within :data:`OSCILLATION_SETTLE_S` of the start of an activation (the first active
    sample and every later entry into the active state, as a new brake application
    starts again) nor of a change of surface under the wheel (the first sample with a
    new ``surface_index``). All false for a wheel without a controller."""
    t = np.asarray(result.time_s, dtype=float)
    c = result.control.get(name)
    if c is None:
        return np.zeros(len(t), dtype=bool)
    active = np.asarray(c.active, dtype=bool)
    fast = result.speed() > lock_above_mps(c) + OSCILLATION_ABOVE_HANDOVER_MPS
    surface = np.asarray(result.wheels[name].surface_index)
    event = active & ~np.concatenate([[False], active[:-1]])  # an activation starts
    event[1:] |= surface[1:] != surface[:-1]  # a new surface under the wheel
    last = np.maximum.accumulate(np.where(event, np.arange(len(t)), -1))  # latest event
    settling = (last >= 0) & (t - t[np.maximum(last, 0)] < OSCILLATION_SETTLE_S)
    return active & fast & ~settling


def _windows(counted: np.ndarray, n: int) -> list[tuple[int, int]]:
    """``(start, stop)`` sample ranges of ``n`` samples over each run of true values in
    ``counted``: consecutive from the run's start, and a last one ending at the run's end
    (overlapping the one before) for the rest; a run shorter than ``n`` gives none."""
    edges = np.diff(np.concatenate([[0], counted.astype(np.int8), [0]]))
    out = []
    for a, b in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0], strict=True):
        out += [(k, k + n) for k in range(a, b - n + 1, n)]
        if b - a >= n and (b - a) % n:
            out.append((b - n, b))
    return out


def crossing_frequency_hz(t: np.ndarray, x: np.ndarray) -> float | None:
    """The frequency of ``x`` (Hz) from its crossings of its mid-range ``c = (max + min) /
    2`` (the centre of an oscillation, also over a window that holds no whole number of
    periods, where the mean is off centre). A crossing counts when ``x - c`` has gone
    from below ``-h`` to above ``+h`` or back, ``h`` = :data:`CROSSING_HYSTERESIS` times the
    half-amplitude ``(max - min) / 2`` (so ripple does not count), at the time it last
    crossed zero before (interpolated between samples). With ``n >= 3`` crossings at
    ``t_1 .. t_n``, ``f = k / (t_(2k+1) - t_1)``, ``k = (n - 1) // 2`` whole periods from the
    first crossing to the last one in the same direction. ``None`` with fewer: ``x`` holds
    no whole period (a single excursion, or in a window of 0.5 s an oscillation slower than
    about 2 Hz)."""
    x = np.asarray(x, dtype=float)
    x = x - 0.5 * (np.max(x) + np.min(x))
    h = CROSSING_HYSTERESIS * np.max(x)
    if h <= 0.0:
        return None
    level = np.where(x > h, 1, np.where(x < -h, -1, 0))
    beyond = np.nonzero(level)[0]
    side = level[beyond]
    flips = beyond[1:][side[1:] != side[:-1]]  # first sample beyond the other threshold
    zero = np.nonzero(np.signbit(x[1:]) != np.signbit(x[:-1]))[0]  # zero between j, j + 1
    times = []
    for k in flips:
        j = zero[np.searchsorted(zero, k, side="left") - 1]
        times.append(t[j] + (t[j + 1] - t[j]) * x[j] / (x[j] - x[j + 1]))
    if len(times) < 3:
        return None
    k = (len(times) - 1) // 2
    return float(k / (times[2 * k] - times[0]))


def slip_oscillation(result: Result) -> dict[str, SlipOscillation | None]:
    """Per wheel, the slip's limit cycle under its controller: the true slip
    (``WheelSeries.slip``) on the samples of :func:`oscillation_samples`, cut into windows
    of :data:`OSCILLATION_WINDOW_S` (as many samples as that is long at the median sample
    period): consecutive from the start of each stretch of such samples, and one more
    ending at the stretch's end for what is left over (overlapping the one before, so
    that the last samples before the hand-over count in a whole window); a stretch
    shorter than one window gives none (a shorter span holds too little of a cycle to
    compare). In each window the half-amplitude is ``(max - min) / 2`` of the slip; the
    worst window's half-amplitude is the measure (the first of equal ones), with its
    frequency (:func:`crossing_frequency_hz` of the slip in it) and its speed range.
    ``None`` for a wheel without a controller or without a window."""
    t = np.asarray(result.time_s, dtype=float)
    dt = _sample_dt(t)
    n = max(int(round(OSCILLATION_WINDOW_S / dt)), 2) if dt > 0 else 0
    v = result.speed()
    out: dict[str, SlipOscillation | None] = {}
    for name, ws in result.wheels.items():
        slip = np.asarray(ws.slip, dtype=float)
        windows = _windows(oscillation_samples(result, name), n) if n else []
        if not windows:
            out[name] = None
            continue
        half = [0.5 * float(np.max(slip[a:b]) - np.min(slip[a:b])) for a, b in windows]
        a, b = windows[int(np.argmax(half))]
        out[name] = SlipOscillation(
            half_amplitude=max(half), frequency_hz=crossing_frequency_hz(t[a:b], slip[a:b]),
            t_start_s=float(t[a]), t_end_s=float(t[b - 1]),
            v_high_mps=float(np.max(v[a:b])), v_low_mps=float(np.min(v[a:b])))
    return out


#: the stop's KPIs that a run which did not end "ok" should not be read as a stop by
_STOP_KPIS = (("stopping_distance_m", "stopping distance"), ("stopping_time_s", "stopping time"),
              ("mfdd_mps2", "MFDD"), ("mean_decel_mps2", "mean deceleration"),
              ("adhesion_utilisation", "adhesion utilisation"))


def run_warnings(summary: dict) -> list[str]:
    """What a reader of the KPIs in ``summary`` (:func:`summarize`'s dict) must not miss,
    one sentence each, in this order: a run whose status is not ``ok`` that still has
    stop KPIs (they describe what was simulated, not a valid stop); an adhesion
    utilisation above :data:`ADHESION_IMPLAUSIBLE` (physically implausible, unless the
    friction under the wheels changed inside the MFDD window so that the distance-weighted
    friction MFDD pairs with gives a plausible figure: then that is said instead); then
    per wheel, a wheel locked above its lock speed (``locked_time_s`` > 0) and a slip
    limit cycle (``slip_oscillation`` > :data:`LIMIT_CYCLE_SLIP`; called an excursion when
    its window holds no whole period, so no frequency). Empty for a clean run."""
    out = []
    status = summary.get("status", "ok")
    have = [label for key, label in _STOP_KPIS if summary.get(key) is not None]
    if status != "ok" and have:
        out.append(f"run {status.split(':')[0]}, yet it has {', '.join(have)}: these "
                   "describe the part that was simulated, not a complete stop")
    util = summary.get("adhesion_utilisation")
    if util is not None and util > ADHESION_IMPLAUSIBLE:
        mfdd, mu = summary["mfdd_mps2"], summary["peak_mu_distance_mean"]
        out.append(f"adhesion utilisation {util:.3f} above {ADHESION_IMPLAUSIBLE:g}: "
                   f"physically implausible, the MFDD ({mfdd:.2f} m/s^2) exceeds what the "
                   f"peak friction under the wheels allows ({mu:.3f} g = {mu * G:.2f} "
                   "m/s^2)")
    for name, w in summary.get("wheels", {}).items():
        if w.get("locked_time_s", 0.0) > 0.0:
            out.append(f"{name} locked {w['locked_time_s']:.2f} s above "
                       f"{w['lock_above_mps']:.2f} m/s"
                       + ("" if w.get("controller") else " (no controller on this wheel)"))
        amp = w.get("slip_oscillation")
        if amp is not None and amp > LIMIT_CYCLE_SLIP:
            hz = w.get("slip_oscillation_hz")
            speeds = (f"between {w['slip_oscillation_v_high_mps']:.1f} and "
                      f"{w['slip_oscillation_v_low_mps']:.1f} m/s")
            if hz is None:  # no whole period in the window: not a cycle
                out.append(f"slip excursion on {name}: +-{amp:.3f} slip {speeds} (above "
                           f"+-{LIMIT_CYCLE_SLIP:g}, but less than one period in "
                           f"{OSCILLATION_WINDOW_S:g} s)")
            else:
                out.append(f"limit cycle on {name}: +-{amp:.3f} slip at {hz:.1f} Hz {speeds} "
                           f"(above +-{LIMIT_CYCLE_SLIP:g})")
    return out


def lock_above_mps(control) -> float:
    """The speed above which a wheel with the controller telemetry ``control`` (a
    :class:`~brakesim.result.ControlSeries`, or ``None``) counts as locked, m/s."""
    v = None if control is None else control.handover_speed_mps
    return V_ON_MPS if v is None else float(v)


def anchoring(estimate) -> np.ndarray:
    """Per sample: whether some wheel's torque cap is below 1 (re-anchoring the estimate)."""
    caps = [np.asarray(c, dtype=float) < 1.0 for c in estimate.torque_cap.values()]
    n = np.asarray(estimate.vehicle_speed_mps).shape[0]
    return np.logical_or.reduce(caps) if caps else np.zeros(n, dtype=bool)


def _speed_estimate(result: Result, brake_start: int | None) -> dict | None:
    """The ``speed_estimate`` entry of :func:`summarize` (see the module docstring)."""
    e = getattr(result, "estimate", None)
    if e is None:
        return None
    entry: dict = {"speed_source": e.speed_source, "rms_error_rel": None, "max_error_rel": None,
                   "max_error_mps": None, "above_mps": ESTIMATE_ABOVE_MPS}
    v = np.asarray(result.vx_mps, dtype=float)
    error = np.asarray(e.vehicle_speed_mps, dtype=float) - v
    counted = v > ESTIMATE_ABOVE_MPS
    if brake_start is None:
        counted[:] = False
    else:
        counted[:brake_start] = False
    if counted.any():
        rel = np.abs(error[counted]) / v[counted]
        entry["rms_error_rel"] = float(math.sqrt(np.mean(rel**2)))
        entry["max_error_rel"] = float(np.max(rel))
        entry["max_error_mps"] = float(np.max(np.abs(error[counted])))
    capped = anchoring(e)
    entry["anchor_time_s"] = float(np.sum(capped) * _sample_dt(result.time_s))
    entry["anchor_events"] = int(np.sum(capped[1:] & ~capped[:-1]) + int(capped[:1].sum()))
    return entry


def _sample_dt(t: np.ndarray) -> float:
    return float(np.median(np.diff(t))) if len(t) > 1 else 0.0
