"""``slip_pid`` of the batched path: parameter and state layout of the compiled controller.

:func:`brakesim._batch_numba.slip_pid_update` is :meth:`brakesim.control._feedback.
FeedbackController.update` of a :class:`~brakesim.control.slip.SlipPidController` (the PID
(3.11) inside the activation FSM of Figure 3.10, re-arming included) written out for one
wheel on rows of float arrays, with the same floating-point operations in the same order, so
that a copy reproduces the scalar controller bit for bit (the law has no transcendental
function per sample). This module packs a scalar controller's constants into such a row
(:func:`pack`) and names the columns of both rows. Only the ideal sensor is supported (no
noise, no quantisation, true speed): the measurement is computed from the contact rows.
"""

from __future__ import annotations

from brakesim.control.slip import SlipPidController

OFF, OFF_LOW_SPEED, ACTIVE, LOW_SPEED_HOLD = 0, 1, 2, 3
STATE_NAMES = ("off", "off_low_speed", "active", "low_speed_hold")

#: constants of one wheel's controller (``cpar`` row); ``has`` is 0 for a wheel that passes
#: the driver's torque through
PARAMS = ("has", "sp", "k", "floor", "d", "b", "ki_h", "a", "beta", "track", "du", "h",
          "alpha_rate", "alpha_lpf", "rho_off", "rho_on", "rho", "l1", "l2", "tb_rate_max",
          "v_on", "v_stop", "h_v", "v_min", "du_down")
#: state of one wheel's controller (``cst`` row): PID, FSM, output and telemetry
STATE = ("xi", "xf", "e", "u", "fsm", "deact", "act", "lpf", "hold", "drate", "tprev",
         "ffresh", "thr", "armed", "fresh", "out", "setpoint", "measured", "driver", "contr")
N_PARAMS = len(PARAMS)
N_STATE = len(STATE)


def check(controller) -> None:
    """Raise ``ValueError`` unless the batched path runs ``controller``."""
    if not isinstance(controller, SlipPidController):
        raise ValueError(f"the batched path runs slip_pid only, got {controller.kind!r}")


def pack(c: SlipPidController | None, slip_speed_min_mps: float = 0.1) -> list[float]:
    """The ``cpar`` row of one wheel's controller (zeros with ``has = 0`` for none)."""
    if c is None:
        return [0.0] * N_PARAMS
    check(c)
    p = c.fsm.params
    row = {
        "has": 1.0, "sp": c._sp, "k": c._k, "floor": c._floor, "d": c.pid._d, "b": c.pid._b,
        "ki_h": c.pid._ki_h, "a": c.pid._a, "beta": c.pid._beta,
        "track": 1.0 if c._track_measured else 0.0, "du": c._rate_step_nm,
        "h": c.fsm.sample_time_s, "alpha_rate": c.fsm._alpha_rate,
        "alpha_lpf": c.fsm._alpha_lpf, "rho_off": p.rho_off, "rho_on": p.rho_on, "rho": p.rho,
        "l1": p.lambda1_th, "l2": p.lambda2_th, "tb_rate_max": p.tb_rate_max,
        "v_on": p.v_on_mps, "v_stop": p.v_stop_mps, "h_v": p.h_v_mps,
        "v_min": slip_speed_min_mps, "du_down": c._release_step_nm,
    }
    return [float(row[k]) for k in PARAMS]


def reset_state(c: SlipPidController | None) -> list[float]:
    """The ``cst`` row of a controller just reset (``FeedbackController.reset``)."""
    row = dict.fromkeys(STATE, 0.0)
    row["ffresh"] = row["armed"] = row["fresh"] = 1.0
    if c is not None:
        row["thr"] = c.fsm.params.lambda1_th
    return [row[k] for k in STATE]
