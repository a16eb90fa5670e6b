"""The plain-Python driver brakesim had before its compiled kernels: the oracle.

Pedal profiles (step, ramp, pulses, none), steering profiles (constant, ramp, sine) and the
heading-holding driver, written on Python floats with closures and attributes (no
records, no numba). ``tests/test_driver.py`` compares :mod:`brakesim.driver` with these.
"""

from __future__ import annotations

import math
from collections.abc import Callable


def pedal_profile(p) -> Callable[[float], float]:
    """Pedal level 0..1 as a function of time for a ``brakesim.scenario.BrakeProfile``."""
    level, start, ramp = p.level, p.start_s, max(p.ramp_s, 1e-9)
    release = p.release_s
    if p.profile == "none":
        def pedal(t: float) -> float:
            return 0.0
    elif p.profile in ("step", "ramp"):
        def pedal(t: float) -> float:
            if t < start:
                return 0.0
            x = level * min((t - start) / ramp, 1.0)
            if release is not None and t >= release:
                x = min(x, level * max(1.0 - (t - release) / ramp, 0.0))
            return x
    else:
        period, on, count = p.period_s, p.on_s, p.count

        def pedal(t: float) -> float:
            if t < start:
                return 0.0
            k = int((t - start) // period)
            if k >= count:
                return 0.0
            tau = t - start - k * period
            if tau < on:
                return level * min(tau / ramp, 1.0)
            return level * max(1.0 - (tau - on) / ramp, 0.0)

    return pedal


def straight(_t: float) -> float:
    """0 rad at every time."""
    return 0.0


def steer_profile(p) -> Callable[[float], float]:
    """Road-wheel angle [rad] over time for a constant / ramp / sine
    ``brakesim.scenario.SteerProfile`` (the base angle of ``yaw_hold``: constant)."""
    a = math.radians(p.angle_deg)
    if p.profile == "yaw_hold":
        return lambda t: a
    if a == 0.0:
        return straight
    if p.profile == "constant":
        return lambda t: a
    if p.profile == "ramp":
        start, ramp = p.start_s, max(p.ramp_s, 1e-9)
        return lambda t: 0.0 if t < start else a * min((t - start) / ramp, 1.0)
    w = 2 * math.pi * p.frequency_hz
    start = p.start_s
    return lambda t: 0.0 if t < start else a * math.sin(w * (t - start))


def heading(qw: float, qx: float, qy: float, qz: float) -> float:
    """Yaw [rad] of a unit quaternion (z up)."""
    return math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))


class YawRate:
    """The yaw rate of the per-step loop: the wrapped heading difference over a step."""

    def __init__(self) -> None:
        self.prev: float | None = None

    def __call__(self, yaw: float, dt: float) -> float:
        rate = 0.0 if self.prev is None else (
            (yaw - self.prev + math.pi) % (2 * math.pi) - math.pi) / dt
        self.prev = yaw
        return rate


class YawHoldDriver:
    """``delta = delta_0(t) - k_yaw wrap(yaw - yaw_ref) - k_rate yaw_rate``, clipped to
    ``+-max_angle_rad``; ``yaw_ref`` is the heading at the first call."""

    feedback = True

    def __init__(self, base=None, *, k_yaw: float = 2.0, k_rate: float = 0.3,
                 max_angle_rad: float = 0.3) -> None:
        self.base = base or straight
        self.k_yaw, self.k_rate, self.max_angle_rad = k_yaw, k_rate, max_angle_rad
        self._ref: float | None = None

    def reset(self) -> None:
        self._ref = None

    def __call__(self, t: float, yaw_rad: float, yaw_rate_radps: float) -> float:
        if self._ref is None:
            self._ref = yaw_rad
        err = (yaw_rad - self._ref + math.pi) % (2 * math.pi) - math.pi
        d = self.base(t) - self.k_yaw * err - self.k_rate * yaw_rate_radps
        m = self.max_angle_rad
        return m if d > m else (-m if d < -m else d)
