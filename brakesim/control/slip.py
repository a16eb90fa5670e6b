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

from dataclasses import dataclass, field

import numpy as np

from brakesim.control._feedback import (
    FEEDBACK_PARAMS_FIELDS,
    FEEDBACK_STATE,
    FeedbackController,
    feedback_step,
)
from brakesim.control._params import check, finite_non_negative, in_unit_interval
from brakesim.control.activation import STATES, ActivationParams
from brakesim.control.pid import PID_TUNINGS, PidParams
from brakesim.core.jit import drop_if_changed, jit

drop_if_changed(__file__, ("_base.py", "_feedback.py", "pid.py", "activation.py"))

KIND = "slip_pid"


@dataclass(frozen=True, slots=True)
class SlipPidParams:
    """Parameters of the ``slip_pid`` controller."""

    setpoint: float = 0.09  # lambda_set on a straight road (dimensionless slip, 0..1)
    curve_gain_per_rad: float = 0.0  # k of the curve adaptation, 1/rad (0 = off)
    curve_floor: float = 0.5  # lowest fraction of the set-point kept on curves (0..1]
    pid: PidParams = field(default_factory=lambda: PID_TUNINGS["seed_3_17"])  # tuning (3.17)
    activation: ActivationParams = field(default_factory=ActivationParams)  # Table 3.1

    def __post_init__(self) -> None:
        check(self, (("setpoint", in_unit_interval, "a slip in (0, 1)"),
                     ("curve_gain_per_rad", finite_non_negative, "a finite number >= 0 (1/rad)"),
                     ("curve_floor", lambda v, _: 0.0 < v <= 1.0, "a number in (0, 1]")))


#: the ``slip_pid`` constants: the FSM + PID ones and the set-point law
PARAMS = np.dtype(FEEDBACK_PARAMS_FIELDS + [
    ("setpoint", np.float64),  # lambda_set on a straight road
    ("curve_gain_per_rad", np.float64),  # k of the curve adaptation, 1/rad (0 = off)
    ("curve_floor", np.float64),  # lowest fraction of the set-point kept on curves
])
STATE = FEEDBACK_STATE
MODES: tuple[str, ...] = STATES


@jit
def update(p, s, m, c, tel) -> float:
    """One sample of ``slip_pid``: regulated variable the measured slip ``m["slip"]``,
    set-point ``lambda_set(delta)`` with ``delta = c["steer_rad"]``; the FSM + PID law of
    :func:`brakesim.control._feedback.feedback_step`. Returns the torque demand, N m."""
    k = p["curve_gain_per_rad"]
    if k == 0.0:
        sp = p["setpoint"]
    else:
        f = 1.0 - k * abs(c["steer_rad"])
        sp = p["setpoint"] * (f if f > p["curve_floor"] else p["curve_floor"])
    return feedback_step(p, s, sp, m["slip"], sp, m, c, tel)


@jit
def _update_first(p, s, m, c, tel) -> float:
    return update(p[0], s[0], m[0], c[0], tel[0])


class SlipPidController(FeedbackController):
    """Slip PID (3.11) with the Figure 3.10 activation logic; see the module docstring."""

    kind = KIND
    PARAMS = PARAMS
    _kernel = staticmethod(_update_first)


PARAMS_CLASS = SlipPidParams
CONTROLLER = SlipPidController
