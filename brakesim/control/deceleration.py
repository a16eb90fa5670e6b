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

from dataclasses import dataclass, field

import numpy as np

from brakesim.control._feedback import (
    FEEDBACK_PARAMS_FIELDS,
    FEEDBACK_STATE,
    FeedbackController,
    feedback_step,
)
from brakesim.control._params import check, finite_positive
from brakesim.control.activation import STATES, ActivationParams
from brakesim.control.pid import PID_TUNINGS, PidParams
from brakesim.core.jit import drop_if_changed, jit

drop_if_changed(__file__, ("_base.py", "_feedback.py", "pid.py", "activation.py"))

KIND = "deceleration"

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
        check(self, (("setpoint", finite_positive, "a finite normalised deceleration > 0 (g)"),))


#: the ``deceleration`` constants: the FSM + PID ones and the set-point
PARAMS = np.dtype(FEEDBACK_PARAMS_FIELDS + [
    ("setpoint", np.float64),  # eta_set, units of g
])
STATE = FEEDBACK_STATE
MODES: tuple[str, ...] = STATES


@jit
def update(p, s, m, c, tel) -> float:
    """One sample of ``deceleration``: regulated variable
    ``eta = -m["wheel_accel_mps2"] / g``, set-point ``eta_set``; the FSM + PID law of
    :func:`brakesim.control._feedback.feedback_step`. Returns the torque demand, N m."""
    return feedback_step(p, s, p["setpoint"], -m["wheel_accel_mps2"] / G_MPS2,
                         p["fsm"]["lambda1_th"], m, c, tel)


@jit
def _update_first(p, s, m, c, tel) -> float:
    return update(p[0], s[0], m[0], c[0], tel[0])


class DecelerationController(FeedbackController):
    """PI on ``eta = -wheel_accel / g`` inside the Figure 3.10 logic."""

    kind = KIND
    PARAMS = PARAMS
    _kernel = staticmethod(_update_first)


PARAMS_CLASS = DecelerationParams
CONTROLLER = DecelerationController
