"""The driver: brake pedal, steering wheel, and a driver who holds the heading.

Each law is written once, as compiled functions (:func:`brakesim.core.jit.jit`) over named
records (numpy structured dtypes); the Python classes fill a record and call the same
function, so the stepping loop and a Python caller compute the same numbers.

Records and kernels:

- :data:`PEDAL` and :func:`pedal_level` (record, time) -> pedal level 0..1;
- :data:`STEER` and :func:`steer_angle` (record, time) -> road-wheel angle [rad], positive
  left;
- :data:`YAW_HOLD` (gains), :data:`YAW_HOLD_STATE` (memory), :func:`heading_rad` (the yaw
  of a chassis quaternion), :func:`heading_rate_radps` (its difference over a step) and
  :func:`yaw_hold_angle` (the heading-holding law); :func:`yaw_hold_step` is the three in
  the order of a step.

Classes: :class:`Pedal`, :class:`DriverBrake` (pedal times the full-pedal torque of each
wheel), :class:`Steering`, :data:`STRAIGHT`, :class:`YawHoldDriver`.

Pass records as ``arr[i]`` of a structured array (a view: a kernel's writes land in the
array). Kernels read fields as ``rec["field"]`` so that ``NUMBA_DISABLE_JIT=1`` runs them
as plain Python on numpy records.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from brakesim.core.jit import jit

__all__ = [
    "PEDAL", "PEDAL_NONE", "PEDAL_PULSES", "PEDAL_STEP", "STEER", "STEER_CONSTANT",
    "STEER_RAMP", "STEER_SINE", "STEER_STRAIGHT", "STRAIGHT", "YAW_HOLD", "YAW_HOLD_STATE",
    "DriverBrake", "Pedal", "Steering", "YawHoldDriver", "heading_rad", "heading_rate_radps",
    "pedal_level", "steer_angle", "yaw_hold_angle", "yaw_hold_step",
]

# --------------------------------------------------------------------------- pedal
#: pedal profile codes (``PEDAL["profile"]``)
PEDAL_NONE, PEDAL_STEP, PEDAL_PULSES = 0, 1, 2

#: the brake pedal profile; ``step`` and ``ramp`` profiles are both :data:`PEDAL_STEP`
PEDAL = np.dtype([
    ("profile", np.int64),  # PEDAL_NONE, PEDAL_STEP (step or ramp), PEDAL_PULSES
    ("level", np.float64),  # pedal level 0..1 when applied
    ("start_s", np.float64),  # first application [s]
    ("ramp_s", np.float64),  # time from 0 to level and back [s], >= 1e-9
    ("release_s", np.float64),  # step/ramp: release time [s], nan = never
    ("period_s", np.float64),  # pulses: time between applications [s]
    ("on_s", np.float64),  # pulses: duration of an application [s]
    ("count", np.int64),  # pulses: number of applications
])


@jit
def pedal_level(p, t_s):
    """Pedal level 0..1 at ``t_s`` [s] of the profile record ``p`` (:data:`PEDAL`).

    With ``x_up(tau) = level min(tau / ramp_s, 1)`` and
    ``x_down(tau) = level max(1 - tau / ramp_s, 0)``: 0 before ``start_s``; a step or
    ramp is ``x_up(t - start_s)``, after ``release_s`` the smaller of that and
    ``x_down(t - release_s)``; pulse ``k = floor((t - start_s) / period_s) < count`` is
    ``x_up(tau)`` while ``tau = t - start_s - k period_s < on_s``, then
    ``x_down(tau - on_s)``; 0 after the last pulse.
    """
    kind, level, start, ramp = p["profile"], p["level"], p["start_s"], p["ramp_s"]
    if kind == PEDAL_NONE or t_s < start:
        return 0.0
    if kind == PEDAL_STEP:
        x = level * min((t_s - start) / ramp, 1.0)
        release = p["release_s"]
        if not math.isnan(release) and t_s >= release:
            x = min(x, level * max(1.0 - (t_s - release) / ramp, 0.0))
        return x
    period, on, count = p["period_s"], p["on_s"], p["count"]
    k = int((t_s - start) // period)
    if k >= count:
        return 0.0
    tau = t_s - start - k * period
    if tau < on:
        return level * min(tau / ramp, 1.0)
    return level * max(1.0 - (tau - on) / ramp, 0.0)


def _record(dtype: np.dtype, **values: Any) -> np.void:
    """A record of ``dtype`` (a view of its own one-row array), zeros but for ``values``."""
    row = np.zeros(1, dtype=dtype)
    for name, value in values.items():
        row[0][name] = value
    return row[0]


def _row_copy(rec: np.void) -> np.ndarray:
    """A one-row array holding a copy of ``rec``."""
    row = np.zeros(1, dtype=rec.dtype)
    row[0] = rec
    return row


class Pedal:
    """The driver's brake pedal 0..1 over time: :func:`pedal_level` on a :data:`PEDAL`
    record. ``Pedal.from_profile(p)`` reads a :class:`brakesim.scenario.BrakeProfile`."""

    def __init__(self, profile: str = "step", *, level: float = 1.0, start_s: float = 0.0,
                 ramp_s: float = 0.05, release_s: float | None = None, period_s: float = 4.0,
                 on_s: float = 2.0, count: int = 3) -> None:
        codes = {"none": PEDAL_NONE, "step": PEDAL_STEP, "ramp": PEDAL_STEP,
                 "pulses": PEDAL_PULSES}
        if profile not in codes:
            raise ValueError(f"profile: expected one of {', '.join(codes)}, got {profile!r}")
        self.profile = profile
        self._rec = _record(
            PEDAL, profile=codes[profile], level=float(level), start_s=float(start_s),
            ramp_s=max(ramp_s, 1e-9), release_s=math.nan if release_s is None else release_s,
            period_s=float(period_s), on_s=float(on_s), count=int(count))

    @classmethod
    def from_profile(cls, p) -> Pedal:
        """The pedal of a :class:`brakesim.scenario.BrakeProfile`."""
        return cls(p.profile, level=p.level, start_s=p.start_s, ramp_s=p.ramp_s,
                   release_s=p.release_s, period_s=p.period_s, on_s=p.on_s, count=p.count)

    def record(self) -> np.ndarray:
        """A copy of the :data:`PEDAL` record, as a one-row array (shape ``(1,)``)."""
        return _row_copy(self._rec)

    def __call__(self, t: float) -> float:
        """Pedal level 0..1 at ``t`` [s] (:func:`pedal_level`)."""
        return pedal_level(self._rec, t)


class DriverBrake:
    """The driver's brake torque per wheel [N m]: ``pedal(t) * full_torque_nm[i]``.

    Called by :func:`brakesim.sim.simulate` as ``brake(t) -> list[float]``; the list is
    reused while the pedal level does not change (the loop only reads it).
    """

    def __init__(self, pedal: Pedal, full_torque_nm: Sequence[float]) -> None:
        self.pedal = pedal
        self.full_torque_nm = tuple(float(q) for q in full_torque_nm)
        self._last_level: float | None = None
        self._last = [0.0] * len(self.full_torque_nm)

    def __call__(self, t: float) -> list[float]:
        x = self.pedal(t)
        if x != self._last_level:  # a new list only when the pedal moves
            self._last_level, self._last = x, [x * q for q in self.full_torque_nm]
        return self._last


# --------------------------------------------------------------------------- steering
#: steering profile codes (``STEER["profile"]``)
STEER_STRAIGHT, STEER_CONSTANT, STEER_RAMP, STEER_SINE = 0, 1, 2, 3

#: the road-wheel steering profile (angle positive left)
STEER = np.dtype([
    ("profile", np.int64),  # STEER_STRAIGHT, STEER_CONSTANT, STEER_RAMP, STEER_SINE
    ("angle_rad", np.float64),  # constant / final ramp angle, or sine amplitude [rad]
    ("start_s", np.float64),  # ramp / sine start [s]
    ("ramp_s", np.float64),  # ramp duration [s], >= 1e-9
    ("frequency_hz", np.float64),  # sine frequency [Hz]
])


@jit
def steer_angle(p, t_s):
    """Road-wheel angle [rad] at ``t_s`` [s] of the profile record ``p`` (:data:`STEER`).

    straight: 0; constant: ``a``; ramp: 0 before ``start_s``, then
    ``a min((t - start_s) / ramp_s, 1)``; sine: 0 before ``start_s``, then
    ``a sin(2 pi f (t - start_s))``.
    """
    kind = p["profile"]
    if kind == STEER_STRAIGHT:
        return 0.0
    a = p["angle_rad"]
    if kind == STEER_CONSTANT:
        return a
    start = p["start_s"]
    if t_s < start:
        return 0.0
    if kind == STEER_RAMP:
        return a * min((t_s - start) / p["ramp_s"], 1.0)
    w = 2 * math.pi * p["frequency_hz"]
    return a * math.sin(w * (t_s - start))


class Steering:
    """Road-wheel steering angle over time [rad], positive left: :func:`steer_angle` on a
    :data:`STEER` record. ``Steering.from_profile(p)`` reads a
    :class:`brakesim.scenario.SteerProfile`."""

    def __init__(self, profile: str = "straight", *, angle_rad: float = 0.0,
                 start_s: float = 0.0, ramp_s: float = 1.0, frequency_hz: float = 0.5) -> None:
        codes = {"straight": STEER_STRAIGHT, "constant": STEER_CONSTANT, "ramp": STEER_RAMP,
                 "sine": STEER_SINE}
        if profile not in codes:
            raise ValueError(f"profile: expected one of {', '.join(codes)}, got {profile!r}")
        if angle_rad == 0.0:
            profile = "straight"
        self.profile = profile
        self._rec = _record(STEER, profile=codes[profile], angle_rad=float(angle_rad),
                            start_s=float(start_s), ramp_s=max(ramp_s, 1e-9),
                            frequency_hz=float(frequency_hz))

    @classmethod
    def from_profile(cls, p) -> Steering:
        """The steering of a :class:`brakesim.scenario.SteerProfile`; of a ``yaw_hold``
        profile its base angle (a constant ``angle_deg``: see
        :meth:`YawHoldDriver.from_profile`)."""
        profile = "constant" if p.profile == "yaw_hold" else p.profile
        return cls(profile, angle_rad=math.radians(p.angle_deg), start_s=p.start_s,
                   ramp_s=p.ramp_s, frequency_hz=p.frequency_hz)

    def record(self) -> np.ndarray:
        """A copy of the :data:`STEER` record, as a one-row array (shape ``(1,)``)."""
        return _row_copy(self._rec)

    def __call__(self, t: float) -> float:
        """Road-wheel angle [rad] at ``t`` [s] (:func:`steer_angle`)."""
        return steer_angle(self._rec, t)


#: straight ahead: 0 rad at every time
STRAIGHT = Steering()

# --------------------------------------------------------------------------- heading hold
#: gains of the heading-holding driver
YAW_HOLD = np.dtype([
    ("k_yaw", np.float64),  # road-wheel angle per heading error [rad/rad]
    ("k_rate_s", np.float64),  # road-wheel angle per yaw rate [rad/(rad/s)] = [s]
    ("max_angle_rad", np.float64),  # steering limit [rad]
])

#: memory of the heading-holding driver (zeros at the start of a run)
YAW_HOLD_STATE = np.dtype([
    ("has_prev", np.bool_),  # yaw_prev_rad holds the heading of the previous step
    ("yaw_prev_rad", np.float64),  # heading at the previous step [rad]
    ("has_ref", np.bool_),  # ref_rad is set (at the first call)
    ("ref_rad", np.float64),  # the heading to hold [rad]
])


@jit
def heading_rad(qw, qx, qy, qz):
    """Yaw [rad] of the unit quaternion ``(qw, qx, qy, qz)`` (world frame, z up):
    ``atan2(2 (qw qz + qx qy), 1 - 2 (qy^2 + qz^2))``."""
    return math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))


@jit
def heading_rate_radps(state, yaw_rad, dt_s):
    """Yaw rate [rad/s] as the wrapped difference of the heading over one step
    ``wrap(yaw - yaw_prev) / dt_s``, 0 at the first call; remembers ``yaw_rad`` in
    ``state`` (:data:`YAW_HOLD_STATE`)."""
    rate = 0.0 if not state["has_prev"] else (
        (yaw_rad - state["yaw_prev_rad"] + math.pi) % (2 * math.pi) - math.pi) / dt_s
    state["has_prev"] = True
    state["yaw_prev_rad"] = yaw_rad
    return rate


@jit
def yaw_hold_angle(params, state, base_rad, yaw_rad, yaw_rate_radps):
    """Road-wheel angle [rad] of the heading-holding driver:
    ``delta = base - k_yaw wrap(yaw - yaw_ref) - k_rate_s yaw_rate``, clipped to
    ``+-max_angle_rad`` (positive left). ``yaw_ref`` is the heading of the first call
    (kept in ``state``, :data:`YAW_HOLD_STATE`); ``params`` is :data:`YAW_HOLD`."""
    if not state["has_ref"]:
        state["has_ref"] = True
        state["ref_rad"] = yaw_rad
    err = (yaw_rad - state["ref_rad"] + math.pi) % (2 * math.pi) - math.pi
    d = base_rad - params["k_yaw"] * err - params["k_rate_s"] * yaw_rate_radps
    m = params["max_angle_rad"]
    return m if d > m else (-m if d < -m else d)


@jit
def yaw_hold_step(params, state, base_rad, yaw_rad, dt_s):
    """One step of the heading-holding driver from the heading alone:
    :func:`heading_rate_radps` then :func:`yaw_hold_angle`."""
    rate = heading_rate_radps(state, yaw_rad, dt_s)
    return yaw_hold_angle(params, state, base_rad, yaw_rad, rate)


class YawHoldDriver:
    """A driver who steers to hold the initial heading (split-mu braking).

    ``delta = delta_0(t) - k_yaw (yaw - yaw_ref) - k_rate yaw_rate``, clipped to
    ``+-max_angle_rad`` (road-wheel angle, positive left; :func:`yaw_hold_angle`).
    ``yaw_ref`` is the heading at the first call. A proportional-derivative heading
    controller is the simplest of the classic driver models (cf. the compensatory steering
    of McRuer's crossover model). :func:`brakesim.sim.simulate` calls it as
    ``driver(t, yaw_rad, yaw_rate_radps)`` (``feedback = True``) and ``reset()`` at the
    start of a run.
    """

    feedback = True

    def __init__(self, base: Callable[[float], float] | None = None, *, k_yaw: float = 2.0,
                 k_rate: float = 0.3, max_angle_rad: float = 0.3) -> None:
        self.base = base if base is not None else STRAIGHT
        self._params = _record(YAW_HOLD, k_yaw=k_yaw, k_rate_s=k_rate,
                               max_angle_rad=max_angle_rad)
        self._state = _record(YAW_HOLD_STATE)

    @classmethod
    def from_profile(cls, p) -> YawHoldDriver:
        """The driver of a ``yaw_hold`` :class:`brakesim.scenario.SteerProfile`: base angle
        ``angle_deg``, gains ``yaw_gain`` and ``yaw_rate_gain_s``, limit ``max_angle_deg``."""
        return cls(Steering.from_profile(p), k_yaw=p.yaw_gain, k_rate=p.yaw_rate_gain_s,
                   max_angle_rad=math.radians(p.max_angle_deg))

    def record(self) -> np.ndarray:
        """A copy of the :data:`YAW_HOLD` record, as a one-row array (shape ``(1,)``)."""
        return _row_copy(self._params)

    def reset(self) -> None:
        """Forget the reference heading (``simulate`` calls this at the start of a run)."""
        for name in YAW_HOLD_STATE.names:
            self._state[name] = 0

    def __call__(self, t: float, yaw_rad: float, yaw_rate_radps: float) -> float:
        return yaw_hold_angle(self._params, self._state, float(self.base(t)), float(yaw_rad),
                              float(yaw_rate_radps))
