r"""How long a wheel must stay locked when the road's friction drops under it: a lower bound.

When a braked wheel passes from a high- to a low-friction surface (dry asphalt to snow, a
high-to-low passage), the brake torque it carried, about ``T0 = mu_high Fz r``, is far
above what the new surface can carry, ``T_low = mu_low Fz r``. The wheel decelerates and,
unless the torque falls fast enough, locks. It cannot spin up again before the applied
torque is below what the road carries: rolling forward (omega > 0), J domega/dt =
|Fx| r - T_b with the braking road force |Fx| <= mu_low Fz at any slip, so omega can rise
only once T_b < mu_low Fz r.

The EMB (:mod:`brakesim.actuator`) bounds how fast the applied torque can fall, whatever
the controller does. Its chain is saturation, rate limit, pure delay, first-order lag:

    c(t):    the command after saturation and rate limit; it falls at most at R
             (``EmbParams.release_rate_nmps``), N m/s
    T_b(t):  = lag(delay(c)):  dT_b/dt = omega_a (c(t - tau) - T_b),
             omega_a = ``bandwidth_radps``, tau = ``delay_s``

The fastest release is that of a controller which, at the instant of the drop (t = 0),
commands zero: the command falls at R from T0 to 0, c(t) = max(0, T0 - R t). With the
torque steady at T0 before the drop (c = T_b = T0 for t < 0), T_b(t) = T0 for t <= tau, and
for t > tau the lag of the delayed ramp u(t) = T0 - R (t - tau) is (with e = T_b - u,
de/dt = -omega_a e + R, e(tau) = 0)

    T_b(t) = T0 - R (t - tau) + (R/omega_a) (1 - exp(-omega_a (t - tau))),
             tau < t <= t_1 = tau + T0/R                                      (1)
    T_b(t) = T_b(t_1) exp(-omega_a (t - t_1)),   t > t_1 (the command is at 0)     (2)

T_b falls monotonically (dT_b/dt = -omega_a e < 0), so T_b(t_rel) = T_low has one root for
0 < T_low < T0: the earliest time after the drop at which the applied torque can be down to
what the low surface carries. It is found by brentq on (1)-(2). On (1) it lies between
tau + (T0 - T_low)/R (T_b >= u) and the asymptote tau + 1/omega_a + (T0 - T_low)/R
(T_b <= u + R/omega_a). Without a rate limit (R = inf), (2) alone: t_rel = tau +
ln(T0/T_low)/omega_a. T0 <= T_low gives t_rel = 0 (nothing to release).

A lock that starts at t_lock (slip > :data:`brakesim.metrics.LOCK_SLIP`) after a drop at
t_drop therefore lasts at least

    bound = max(0, t_drop + t_rel - t_lock),

since the wheel is still locked until then. The measured lock over the bound is then a
figure of merit of the controller's reaction (1 = the best any controller could do with
this EMB).

Spin-up. Once the applied torque is below what the road carries, the wheel still has to
turn fast enough to leave the lock: slip below LOCK_SLIP means omega r >= (1 - LOCK_SLIP) v.
From its slowest spin omega_min in the lock it must gain d_omega = (1 - LOCK_SLIP) v / r -
omega_min, and J domega/dt = |Fx| r - T_b <= T_slide - T_b(t) with T_slide the largest road
torque measured on the locked wheel. With the fastest release T_b(t) of (1)-(2), the
earliest unlock is t_rel(T_slide) + t_spin, where

    integral from t_rel(T_slide) to t_rel(T_slide) + t_spin of (T_slide - T_b(t)) dt
        = J d_omega                                                              (3)

(brentq on the integral, scipy's quad), so given the wheel's spin inertia J

    bound_spin_up = max(0, t_drop + t_rel(T_slide) + t_spin - t_lock),

a lower bound on the lock that includes the time the road needs to spin the wheel up.

Choices, each keeping the bound a lower bound:

- T_low = mu_low Fz_max r with mu_low the new surface's *peak* friction
  (``WheelSeries.mu``) and Fz_max the largest vertical load from the drop to the end of
  the lock (or 1 s after the drop without one): no torque above it can be carried at any
  slip. The locked wheel's own road torque |Fx| r (sliding, lambda ~ 1) is smaller; it is
  reported as ``t_locked_road_nm`` for comparison, not used.
- t_drop is the last sample on the high surface (the change happened within the next
  sample period), T0 the applied torque ``WheelSeries.brake_torque_nm`` there.
- R is the EMB's release rate; a slip controller's own output limit
  (``ActivationParams.tb_release_rate``) is not faster by default (the runner fills it
  from the EMB). A slower controller-side limit can be passed (``release_rates_nmps``;
  the slower of the two is used).
- The torque is taken as steady at the drop: a torque still falling there (command below
  the applied torque) could release faster than (1); ``command_at_drop_nm`` shows it.
- The rolling radius is ``Result.geometry["wheel_radius_m"]``; the lock counts only while
  the vehicle speed is above the wheel's hand-over speed
  (:func:`brakesim.metrics.lock_above_mps`), as the locked time of the metrics does.

Times in s, torques in N m (braking torque >= 0), rates in N m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq

from brakesim.actuator import EmbParams
from brakesim.metrics import LOCK_SLIP, lock_above_mps
from brakesim.result import Result

__all__ = ["applied_torque_after_drop", "friction_drops", "release_time", "spin_up_time"]

# without a lock, the largest vertical load is taken over this long after the drop, s
NO_LOCK_WINDOW_S = 1.0


def _rate(emb: EmbParams, release_rate_nmps: float | None) -> float:
    return emb.release_rate_nmps if release_rate_nmps is None else float(release_rate_nmps)


def applied_torque_after_drop(t_s: np.ndarray | float, t0_nm: float, emb: EmbParams,
                              release_rate_nmps: float | None = None) -> np.ndarray:
    """The applied torque T_b(t) (N m) of (1)-(2) at ``t_s`` seconds after the drop, for the
    fastest release from a steady ``t0_nm``: the command falls at R to 0 from t = 0."""
    t = np.asarray(t_s, dtype=float)
    r = _rate(emb, release_rate_nmps)
    w, tau = emb.bandwidth_radps, emb.delay_s
    t1 = tau + (t0_nm / r if math.isfinite(r) else 0.0)  # the command reaches 0
    s = np.clip(t, tau, t1) - tau
    ramp = t0_nm - r * s + (r / w) * -np.expm1(-w * s) if math.isfinite(r) else t0_nm + 0 * s
    return np.where(t <= t1, ramp, ramp * np.exp(-w * (np.maximum(t, t1) - t1)))


def release_time(t0_nm: float, t_low_nm: float, emb: EmbParams,
                 release_rate_nmps: float | None = None) -> float:
    """t_rel (s): the earliest time after the drop at which the applied torque can be down
    from ``t0_nm`` to ``t_low_nm`` (0 when ``t0_nm <= t_low_nm``; inf when ``t_low_nm <=
    0``). brentq on (1)-(2) of the module docstring, to 1e-9 s."""
    if t0_nm <= t_low_nm:
        return 0.0
    if t_low_nm <= 0.0:
        return math.inf
    r = _rate(emb, release_rate_nmps)
    tau, w = emb.delay_s, emb.bandwidth_radps
    lo = tau + ((t0_nm - t_low_nm) / r if math.isfinite(r) else 0.0)
    t1 = tau + (t0_nm / r if math.isfinite(r) else 0.0)
    hi = max(lo, t1) + 1.0 / w + math.log(t0_nm / t_low_nm) / w  # past the root of (1), (2)
    return float(brentq(lambda t: float(applied_torque_after_drop(t, t0_nm, emb, r))
                        - t_low_nm, lo, hi, xtol=1e-9))


@dataclass(frozen=True)
class _Lock:
    """A contiguous lock episode: first and last sample, and its duration (s)."""

    start: int
    end: int
    duration_s: float


def _lock_after(slip: np.ndarray, fast: np.ndarray, k: int, stop: int, dt: float
                ) -> _Lock | None:
    """The lock episode holding the first locked sample in [k, stop) (slip > LOCK_SLIP
    with the speed above the hand-over speed), extended back over samples locked before
    k and forward while it lasts; the duration counts its samples times ``dt``."""
    locked = (slip > LOCK_SLIP) & fast
    hits = np.flatnonzero(locked[k:stop])
    if hits.size == 0:
        return None
    i = k + int(hits[0])
    start = i
    while start > 0 and locked[start - 1]:
        start -= 1
    end = i
    while end + 1 < locked.size and locked[end + 1]:
        end += 1
    return _Lock(int(start), int(end), float((end - start + 1) * dt))


def spin_up_time(t0_nm: float, t_slide_nm: float, spin_nms: float, emb: EmbParams,
                 release_rate_nmps: float | None = None) -> tuple[float, float]:
    """``(t_rel, t_spin)`` of (3), s: the earliest time after the drop at which the
    applied torque is below ``t_slide_nm`` (the road torque on the locked wheel), and the
    least time after it for that road torque to give the wheel the angular momentum
    ``spin_nms`` = J d_omega (N m s) against the fastest release T_b(t)."""
    t_rel = release_time(t0_nm, t_slide_nm, emb, release_rate_nmps)
    if spin_nms <= 0.0:
        return t_rel, 0.0
    if not math.isfinite(t_rel):
        return t_rel, math.inf

    def gained(x: float) -> float:
        val, _ = quad(lambda u: t_slide_nm - float(applied_torque_after_drop(
            t_rel + u, t0_nm, emb, release_rate_nmps)), 0.0, x, limit=200)
        return val - spin_nms

    hi = spin_nms / t_slide_nm
    while gained(hi) < 0.0:  # T_b -> 0, so the net torque -> T_slide: this ends
        hi *= 2.0
    return t_rel, float(brentq(gained, 0.0, hi, xtol=1e-9))


def friction_drops(result: Result, embs: dict[str, EmbParams], *,
                   release_rates_nmps: dict[str, float] | None = None,
                   inertias_kgm2: dict[str, float] | None = None) -> list[dict]:
    """Every drop of peak friction under a braked wheel, with its lock and the lock bound.

    ``embs`` gives each wheel's EMB (e.g. ``build_vehicle(scenario).actuator_params``);
    ``release_rates_nmps`` optionally a slower release rate per wheel (N m/s). A drop is a
    change of ``WheelSeries.surface_index`` where ``WheelSeries.mu`` falls, with an applied
    torque > 0 on the last sample before it. One JSON-ready dict per drop, in time order:
    ``t_s`` (the drop), ``wheel``, ``from_surface``/``to_surface``, ``mu_from``/``mu_to``,
    ``t0_nm``, ``command_at_drop_nm``, ``fz_max_n``, ``t_low_nm`` (mu_to Fz_max r),
    ``t_locked_road_nm`` (median |Fx| r while locked; None without a lock),
    ``release_rate_nmps``, ``release_time_s`` (t_rel), ``lock_start_s`` and ``lock_s``
    (the episode after the drop above the hand-over speed; None and 0 without one),
    ``locked_at_drop``, ``lock_bound_s`` and ``lock_over_bound`` (None when the bound is 0).
    With ``inertias_kgm2`` (wheel -> spin inertia J, kg m^2) also ``spin_up_s`` (t_spin of
    (3)) and ``lock_bound_spin_up_s``, and ``lock_over_bound`` is against the latter.
    """
    t = np.asarray(result.time_s, dtype=float)
    if t.size < 2:
        return []
    dt = float(np.median(np.diff(t)))
    r_wheel = float(result.geometry["wheel_radius_m"])
    speed = result.speed()
    out = []
    for name, w in result.wheels.items():
        if name not in embs:
            raise KeyError(f"no EmbParams for wheel {name!r}; given for {', '.join(embs)}")
        emb = embs[name]
        rate = min(emb.release_rate_nmps,
                   (release_rates_nmps or {}).get(name, emb.release_rate_nmps))
        fast = speed > lock_above_mps(result.control.get(name))
        idx = np.asarray(w.surface_index)
        changes = np.flatnonzero(idx[1:] != idx[:-1]) + 1  # first sample on the new surface
        for n, k in enumerate(changes):
            before = k - 1
            if not (w.mu[k] < w.mu[before] and w.brake_torque_nm[before] > 0.0):
                continue
            stop = int(changes[n + 1]) if n + 1 < changes.size else t.size
            lock = _lock_after(w.slip, fast, k, stop, dt)
            until = lock.end + 1 if lock else int(np.searchsorted(t, t[before] + NO_LOCK_WINDOW_S))
            fz_max = float(np.max(w.fz_n[before:max(until, k + 1)]))
            t0 = float(w.brake_torque_nm[before])
            t_low = float(w.mu[k]) * fz_max * r_wheel
            t_rel = release_time(t0, t_low, emb, rate)
            t_drop = float(t[before])
            bound = 0.0
            if lock is not None:
                bound = max(0.0, t_drop + t_rel - float(t[lock.start]))
            road = (float(np.median(np.abs(w.fx_n[lock.start:lock.end + 1])) * r_wheel)
                    if lock else None)
            lock_s = lock.duration_s if lock else 0.0
            spin = {}
            if inertias_kgm2 is not None and lock is not None:
                seg = slice(lock.start, lock.end + 1)
                t_slide = float(np.max(np.abs(w.fx_n[seg]))) * r_wheel
                omega_min = max(0.0, float(np.min(w.omega_radps[seg])))
                d_omega = max(0.0, (1.0 - LOCK_SLIP) * float(speed[lock.end]) / r_wheel
                              - omega_min)
                t_rel_s, t_spin = spin_up_time(t0, t_slide, inertias_kgm2[name] * d_omega,
                                               emb, rate)
                b2 = max(0.0, t_drop + t_rel_s + t_spin - float(t[lock.start]))
                spin = {"spin_up_s": t_spin, "lock_bound_spin_up_s": b2}
                bound = b2
            out.append({
                "t_s": t_drop,
                "wheel": name,
                "from_surface": result.surfaces[int(idx[before])],
                "to_surface": result.surfaces[int(idx[k])],
                "mu_from": float(w.mu[before]),
                "mu_to": float(w.mu[k]),
                "t0_nm": t0,
                "command_at_drop_nm": float(w.brake_torque_cmd_nm[before]),
                "fz_max_n": fz_max,
                "t_low_nm": t_low,
                "t_locked_road_nm": road,
                "release_rate_nmps": float(rate),
                "release_time_s": t_rel,
                "lock_start_s": float(t[lock.start]) if lock else None,
                "lock_s": lock_s,
                "locked_at_drop": bool(lock is not None and lock.start <= before),
                "lock_bound_s": bound,
                **spin,
                "lock_over_bound": lock_s / bound if bound > 0 else None,
            })
    return sorted(out, key=lambda d: (d["t_s"], d["wheel"]))
