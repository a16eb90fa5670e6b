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

import numpy as np

from brakesim.control._feedback import (
    FEEDBACK_PARAMS_FIELDS,
    FEEDBACK_STATE,
    FeedbackController,
    feedback_step,
)
from brakesim.control.activation import STATES, ActivationParams
from brakesim.control.pid import PID_TUNINGS, PidParams
from brakesim.core.jit import drop_if_changed, jit

drop_if_changed(__file__, ("_base.py", "_feedback.py", "pid.py", "activation.py"))

KIND = "relative_slip"


@dataclass(frozen=True, slots=True)
class RelativeSlipParams:
    """Parameters of the ``relative_slip`` controller (rear wheels)."""

    pid: PidParams = field(
        default_factory=lambda: PID_TUNINGS["relative_slip_default"]
    )  # tuning, gain in N m/s per rad/s
    activation: ActivationParams = field(default_factory=ActivationParams)  # Table 3.1


#: the ``relative_slip`` constants: the FSM + PID ones (the set-point is 0 rad/s)
PARAMS = np.dtype(FEEDBACK_PARAMS_FIELDS)
STATE = FEEDBACK_STATE
MODES: tuple[str, ...] = STATES


@jit
def update(p, s, m, c, tel) -> float:
    """One sample of ``relative_slip``: regulated variable
    ``y = c["front_omega_radps"] - m["omega_radps"]`` (rad/s), set-point 0; the FSM + PID
    law of :func:`brakesim.control._feedback.feedback_step`. Returns the torque demand."""
    return feedback_step(p, s, 0.0, c["front_omega_radps"] - m["omega_radps"],
                         c["front_slip"], m, c, tel)


@jit
def _update_first(p, s, m, c, tel) -> float:
    return update(p[0], s[0], m[0], c[0], tel[0])


def check_wheel(wheel: str, is_front: bool) -> None:
    """Raise ``ValueError`` for a front wheel: the law compares a rear wheel with the front."""
    if is_front:
        raise ValueError(
            f"kind: 'relative_slip' regulates a rear wheel against the front "
            f"one; wheel {wheel!r} is a front wheel"
        )


class RelativeSlipController(FeedbackController):
    """PID on ``omega_f - omega_r`` (set-point 0 rad/s) inside the Figure 3.10 logic."""

    kind = KIND
    PARAMS = PARAMS
    _kernel = staticmethod(_update_first)


PARAMS_CLASS = RelativeSlipParams
CONTROLLER = RelativeSlipController
