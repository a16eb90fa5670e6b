"""``deceleration``: wheel-deceleration control (Section 3.3) inside the activation FSM.

Regulated variable: the normalised linear wheel deceleration
``eta = -wheel_accel / g`` (``wheel_accel = d(omega r)/dt`` from the measured wheel speed,
negative when braking, so ``eta > 0`` when braking), ``g = 9.80665 m/s^2``. Error
``e = eta_set - eta``: the torque falls when the wheel decelerates harder than the
set-point.

This is the baseline that shows the drawbacks analysed in Section 3.3: no single ``eta_set``
suits every road (with ``eta_set`` above the road's friction there is no equilibrium and
the wheel locks until the FSM intervenes; a low ``eta_set`` wastes grip on dry roads), and
beyond the friction peak the linearised loop is unstable for any fixed positive gain. The
default ``eta_set = 0.8`` suits dry asphalt only, on purpose.

Activation uses the same FSM as ``slip_pid``, including the slip condition of (3.19)
(the vehicle speed is needed anyway for ``v_on``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from brakesim.control._feedback import FeedbackController
from brakesim.control._params import require
from brakesim.control.activation import ActivationParams
from brakesim.control.pid import PID_TUNINGS, PidParams
from brakesim.sensors import WheelMeasurement

G_MPS2 = 9.80665  # standard gravity, m/s^2


@dataclass(frozen=True, slots=True)
class DecelerationParams:
    """Parameters of the ``deceleration`` controller."""

    setpoint: float = 0.8  # eta_set, normalised wheel deceleration (units of g, > 0)
    pid: PidParams = field(
        default_factory=lambda: PID_TUNINGS["deceleration_pi"]
    )  # PI: gain in N m/s per unit eta
    activation: ActivationParams = field(default_factory=ActivationParams)  # Table 3.1

    def __post_init__(self) -> None:
        require(
            self.setpoint > 0.0 and math.isfinite(self.setpoint),
            "setpoint",
            "a finite normalised deceleration > 0 (g)",
            self.setpoint,
        )


class DecelerationController(FeedbackController):
    """PI on ``eta = -wheel_accel / g`` inside the Figure 3.10 logic."""

    kind = "deceleration"

    def __init__(self, params: DecelerationParams, *, wheel: str, sample_time_s: float) -> None:
        self.params = params
        self._sp = params.setpoint
        super().__init__(params.pid, params.activation, wheel=wheel, sample_time_s=sample_time_s)

    def regulated(self, m: WheelMeasurement) -> tuple[float, float]:
        """``(eta_set, eta)``, both in units of g."""
        return self._sp, -m.wheel_accel_mps2 / G_MPS2
