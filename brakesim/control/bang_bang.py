"""``bang_bang``: the threshold ABS of MATLAB's ``sldemo_absbrake``, for an EMB.

The brake torque is integrated at a fixed rate whose sign a relay on the slip sets: it
rises while the wheel slips less than the set-point and falls while it slips more, with a
hysteresis band ``[lambda_set, lambda_set + h_lambda]`` in which the direction is kept::

    mode[k] = release   if lambda[k] > lambda_set + h_lambda
              apply     if lambda[k] < lambda_set
              mode[k-1] otherwise
    T[k]    = min(T_bDr, max(0, T[k-1] + s[k] rate h)),  s = +1 (apply), -1 (release)

starting from ``T = 0`` when the driver starts braking (``sldemo_absbrake`` integrates the
brake pressure from zero). The output is ``T[k]``: never above the driver's torque
``T_bDr``, never below 0; the integrated torque is clipped too, so a lighter pedal is
followed at once. Slip ``lambda`` is positive when braking.

Modes (``state``): ``off`` while the driver does not brake (``T_bDr <= 0``: torque and
history cleared), ``apply``, ``release``. ``active`` is true while the driver brakes once
the slip has exceeded ``lambda_set + h_lambda`` (the first release) in this application:
before that the law only ramps the driver's demand up at ``rate``.

The law has no speed condition: near standstill the slip measurement grows noisy and the
relay keeps cycling, as in the MATLAB model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brakesim.control._base import RecordController, report
from brakesim.control._params import check, finite_positive, in_unit_interval, record_of
from brakesim.core.jit import drop_if_changed, jit

drop_if_changed(__file__, ("_base.py",))

KIND = "bang_bang"

#: mode names; ``STATE["mode"]`` and ``TELEMETRY["mode"]`` index them
MODES: tuple[str, ...] = ("off", "apply", "release")
MODE_OFF, MODE_APPLY, MODE_RELEASE = range(3)


@dataclass(frozen=True, slots=True)
class BangBangParams:
    """Parameters of the ``bang_bang`` controller."""

    setpoint: float = 0.2  # lambda_set: slip below which the torque rises (0..1)
    rate_nmps: float = 5000.0  # torque rise and fall rate, N m/s (the EMB's rate limit)
    hysteresis: float = 0.02  # h_lambda: the torque falls above lambda_set + h_lambda (slip)

    def __post_init__(self) -> None:
        check(self, (("setpoint", in_unit_interval, "a slip in (0, 1)"),
                     ("rate_nmps", finite_positive, "a finite number > 0 (N m/s)"),
                     ("hysteresis", lambda v, p: 0.0 <= v < 1.0 - p.setpoint,
                      lambda p: f"a slip in [0, 1 - setpoint = {1.0 - p.setpoint:g})")))


#: the ``bang_bang`` constants
PARAMS = np.dtype([
    ("setpoint", np.float64),  # lambda_set
    ("hysteresis", np.float64),  # h_lambda
    ("step_nm", np.float64),  # rate h: torque change per sample, N m
])

#: the ``bang_bang`` state
STATE = np.dtype([
    ("mode", np.int64),  # index into MODES
    ("torque_nm", np.float64),  # T[k-1], N m
    ("engaged", np.int64),  # 1 once the slip exceeded lambda_set + h_lambda
])


@jit
def update(p, s, m, c, tel) -> float:
    """One sample of the relay law of the module docstring; returns ``T[k]``, N m."""
    t_dr = c["driver_torque_nm"]
    t_dr = t_dr if t_dr > 0.0 else 0.0
    slip = m["slip"]
    if t_dr <= 0.0:
        mode = MODE_OFF
        tq = 0.0
        s["engaged"] = 0
    else:
        mode = s["mode"]
        if slip > p["setpoint"] + p["hysteresis"]:
            mode = MODE_RELEASE
            s["engaged"] = 1
        elif slip < p["setpoint"] or mode == MODE_OFF:
            mode = MODE_APPLY
        step = p["step_nm"] if mode == MODE_APPLY else -p["step_nm"]
        tq = s["torque_nm"] + step
        if tq > t_dr:
            tq = t_dr
        if tq < 0.0:
            tq = 0.0
    s["mode"] = mode
    s["torque_nm"] = tq
    report(tel, mode, s["engaged"] != 0 and t_dr > 0.0, p["setpoint"], slip, t_dr, tq)
    return tq


@jit
def _update_first(p, s, m, c, tel) -> float:
    return update(p[0], s[0], m[0], c[0], tel[0])


class BangBangController(RecordController):
    """Threshold (relay) ABS of ``sldemo_absbrake``; see the module docstring."""

    kind = KIND
    MODES = MODES
    STATE = STATE
    SETPOINT_PARAM = "setpoint"
    _kernel = staticmethod(_update_first)

    def params_record(self) -> np.ndarray:
        """:data:`PARAMS` of ``self.params`` at ``self.sample_time_s`` (shape (1,))."""
        return record_of(PARAMS, self.params, step_nm=self.params.rate_nmps * self.sample_time_s)


PARAMS_CLASS = BangBangParams
CONTROLLER = BangBangController
