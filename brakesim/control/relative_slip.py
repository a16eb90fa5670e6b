"""``relative_slip``: rear-wheel relative slip control (Section 3.8.2).

Regulated variable: ``y = omega_f - omega_r`` in rad/s, the measured spin of the front
wheel on the same side minus this (rear) wheel's own, with set-point 0. From
``omega = v (1 - lambda) / r``, ``omega_f - omega_r = (v / r)(lambda_r - lambda_f)`` (the
design chapter's (3.28) prints the opposite sign), so ``y = 0`` means equal slip on both
axles, and the feedback needs wheel encoders only.

Sign: more rear torque slows the rear wheel, so ``y`` grows with the rear torque (positive
plant gain, (3.29)-(3.31)). The error is ``e = 0 - y``: a rear wheel braking harder than
the front (``omega_r < omega_f``, ``y > 0``) gives ``e < 0`` and the torque falls.

Activation: the same FSM as ``slip_pid`` (Figure 3.10). The slip condition of (3.19) uses
the rear wheel's *own* measured slip; the torque condition ``T_bDr > rho_on T_bContr`` then
means that the relative-slip controller wants less torque than the driver, i.e. the rear
is slipping more than the front. The front controller's state is not used, so the rear
logic also works when the front is braked open loop by the driver (Figure 3.15).

Default tuning ``relative_slip_default``: (3.17) rescaled by ``r / v = 0.3 / 25 s`` for the
change of variable (3.28); a starting point, to be checked against (3.29) for a vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from brakesim.control._feedback import FeedbackController
from brakesim.control.activation import ActivationParams
from brakesim.control.pid import PID_TUNINGS, PidParams
from brakesim.sensors import WheelMeasurement


@dataclass(frozen=True, slots=True)
class RelativeSlipParams:
    """Parameters of the ``relative_slip`` controller (rear wheels)."""

    pid: PidParams = field(
        default_factory=lambda: PID_TUNINGS["relative_slip_default"]
    )  # tuning, gain in N m/s per rad/s
    activation: ActivationParams = field(default_factory=ActivationParams)  # Table 3.1


class RelativeSlipController(FeedbackController):
    """PID on ``omega_f - omega_r`` (set-point 0 rad/s) inside the Figure 3.10 logic."""

    kind = "relative_slip"

    def __init__(self, params: RelativeSlipParams, *, wheel: str, sample_time_s: float) -> None:
        self.params = params
        super().__init__(params.pid, params.activation, wheel=wheel, sample_time_s=sample_time_s)

    def regulated(self, m: WheelMeasurement) -> tuple[float, float]:
        """``(0, omega_f - omega_r)`` in rad/s."""
        return 0.0, m.front_omega_radps - m.omega_radps
