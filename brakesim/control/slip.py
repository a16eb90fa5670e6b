"""``slip_pid``: wheel-slip control (Sections 3.2, 3.4, 3.6) inside the activation FSM.

Regulated variable: the measured slip ``lambda = (v - omega r) / max(v, v_min)``
(positive braking). Error ``e = lambda_set - lambda``; torque falls when the slip is too
high (see :mod:`brakesim.control.pid`).

Set-point: ``lambda_set = 0.09`` by default, the value Section 3.2 reports as slightly
sub-optimal but very good on every road (Figure 3.1); it lies below ``lambda2_th = 0.1`` of
Table 3.1 so that the slip is brought back under the activation thresholds once active.

Braking on curves (Section 3.8.3): the set-point may be reduced with the road-wheel
steering angle ``delta`` to leave lateral force for the curve::

    lambda_set(delta) = setpoint * max(curve_floor, 1 - curve_gain_per_rad * |delta|)

``curve_gain_per_rad = 0`` (the default) disables the adaptation. This linear law is
brakesim's choice (the design chapter only says the set-point should be a function of the steering
angle); with e.g. ``curve_gain_per_rad = 5`` and ``curve_floor = 0.5`` the set-point halves
at about 5.7 degrees of road-wheel steering.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from brakesim.control._feedback import FeedbackController
from brakesim.control._params import require
from brakesim.control.activation import ActivationParams
from brakesim.control.pid import PID_TUNINGS, PidParams
from brakesim.sensors import WheelMeasurement


@dataclass(frozen=True, slots=True)
class SlipPidParams:
    """Parameters of the ``slip_pid`` controller."""

    setpoint: float = 0.09  # lambda_set on a straight road (dimensionless slip, 0..1)
    curve_gain_per_rad: float = 0.0  # k of the curve adaptation, 1/rad (0 = off)
    curve_floor: float = 0.5  # lowest fraction of the set-point kept on curves (0..1]
    pid: PidParams = field(default_factory=lambda: PID_TUNINGS["seed_3_17"])  # tuning (3.17)
    activation: ActivationParams = field(default_factory=ActivationParams)  # Table 3.1

    def __post_init__(self) -> None:
        require(0.0 < self.setpoint < 1.0, "setpoint", "a slip in (0, 1)", self.setpoint)
        require(
            self.curve_gain_per_rad >= 0.0 and math.isfinite(self.curve_gain_per_rad),
            "curve_gain_per_rad",
            "a finite number >= 0 (1/rad)",
            self.curve_gain_per_rad,
        )
        require(
            0.0 < self.curve_floor <= 1.0, "curve_floor", "a number in (0, 1]", self.curve_floor
        )


def curve_setpoint(
    setpoint: float, steering_rad: float, gain_per_rad: float, floor: float
) -> float:
    """``setpoint * max(floor, 1 - gain_per_rad * |steering_rad|)`` (Section 3.8.3)."""
    f = 1.0 - gain_per_rad * abs(steering_rad)
    return setpoint * (f if f > floor else floor)


class SlipPidController(FeedbackController):
    """Slip PID (3.11) with the Figure 3.10 activation logic; see the module docstring."""

    kind = "slip_pid"

    def __init__(self, params: SlipPidParams, *, wheel: str, sample_time_s: float) -> None:
        self.params = params
        self._sp = params.setpoint
        self._k = params.curve_gain_per_rad
        self._floor = params.curve_floor
        super().__init__(params.pid, params.activation, wheel=wheel, sample_time_s=sample_time_s)

    def regulated(self, m: WheelMeasurement) -> tuple[float, float]:
        """``(lambda_set(delta), lambda)``."""
        if self._k == 0.0:
            return self._sp, m.slip
        f = 1.0 - self._k * abs(m.steering_rad)
        return self._sp * (f if f > self._floor else self._floor), m.slip
