"""Common machinery of the FSM + PID controllers (slip, relative slip, deceleration).

Per sample ``k`` the controller

1. computes the error ``e = y_set - y`` of its regulated variable and the PID torque
   ``T_bContr = u[k]`` (available in every state, Figure 3.9);
2. steps the activation FSM (:mod:`brakesim.control.activation`) with the wheel's slip,
   the vehicle speed, ``T_bDr`` and ``T_bContr``;
3. chooses the output (the *output rule*):

   - manual states (``off``, ``off_low_speed``): ``T_b = T_bDr``;
   - ``active``: ``T_b = min(T_bDr, RL(max(T_bContr, 0)))``;
   - ``low_speed_hold``: ``T_b = min(T_bDr, RL(T_hold))`` with the completion law of
     :mod:`brakesim.control.activation` (``T_hold = rho T_bLPF``, ``T_bLPF`` at least the
     torque the wheel carried, rising while the car does not slow); the telemetry's
     ``controller_torque_nm`` is then that torque, the one applied;

   where ``RL`` limits the change from the previous output to ``tb_rate_max h`` (the
   actuator's rate limit, so that the anti-windup sees what the actuator can do). The
   output is never above the driver's demand: an ABS only takes torque away. On the
   activation sample the PID is re-initialised so that ``T_bContr`` equals the previous
   output (bumpless transfer), or the torque the road carries on the wheel when that is
   lower (``start_from_road``): ``T_road = T_b + (J / r) dv_w/dt`` from the spin balance
   (:func:`~brakesim.control.activation.fsm_road`), so that the first cycle starts from
   what the wheel can carry, not from the driver's ramp. While active, a wheel that runs
   away (slip above ``slip_ref + drop_slip_margin`` and decelerating faster than
   ``drop_wheel_decel_mps2``: the road's friction dropped, the wheel lost its load, the
   first cycle overshoots) has its integral restarted at ``T_road`` whenever that is
   below it: the regulator releases through its proportional path and comes back to what
   the new road carries, not to the torque of the old one;
4. advances the PID with the torque applied: the output in the automatic states, the
   EMB's measured torque in the manual ones (tracking, so that T_bContr is what the
   regulator would apply from where the brake really is), or the EMB's measured torque
   always when ``PidParams.track_measured_torque`` is set;
5. on a de-activation, resets the PID to the state of a controller that has tracked the
   applied torque with zero error (``x_i = T_applied``, ``x_f = 0``) so the next stop starts
   clean.

:func:`feedback_step` is that law once, over records: a controller's PARAMS holds the
fields of :data:`FEEDBACK_PARAMS_FIELDS` (``pid``, ``fsm``, the rate steps) next to its own,
its STATE is :data:`FEEDBACK_STATE`; the kind's ``update`` computes ``(set-point,
measured)`` and calls it.
"""

from __future__ import annotations

import numpy as np

from brakesim.control._base import RecordController, report
from brakesim.control._params import record_of
from brakesim.control.activation import (
    FSM_PARAMS,
    FSM_STATE,
    MODE_ACTIVE,
    MODE_LOW_SPEED_HOLD,
    STATES,
    fsm_initial_state,
    fsm_observe,
    fsm_record,
    fsm_road,
    fsm_step,
)
from brakesim.control.pid import (
    PID_PARAMS,
    PID_STATE,
    pid_advance,
    pid_output,
    pid_record,
    pid_reset,
    pid_set_integral,
    pid_set_output,
)
from brakesim.core.jit import drop_if_changed, jit

drop_if_changed(__file__, ("_base.py", "pid.py", "activation.py"))

#: the fields every FSM + PID controller's PARAMS starts with
FEEDBACK_PARAMS_FIELDS = [
    ("pid", PID_PARAMS),  # the regulator (3.11)
    ("fsm", FSM_PARAMS),  # the activation logic (Figure 3.10)
    ("rise_step_nm", np.float64),  # tb_rate_max h: largest rise of the output per sample, N m
    ("release_step_nm", np.float64),  # tb_release_rate h: largest fall per sample, N m
]

#: the state of every FSM + PID controller
FEEDBACK_STATE = np.dtype([
    ("pid", PID_STATE),
    ("fsm", FSM_STATE),
    ("fresh", np.int64),  # 1 until the first sample after a reset
    ("output_nm", np.float64),  # the previous output (the applied torque in manual), N m
])


@jit(inline=True)
def limited(u, prev, rise_nm, release_nm, t_dr):
    """``u`` moved from ``prev`` by at most ``rise_nm`` up / ``release_nm`` down, within
    ``[0, t_dr]``."""
    if u > prev + rise_nm:
        u = prev + rise_nm
    elif u < prev - release_nm:
        u = prev - release_nm
    if u > t_dr:
        u = t_dr
    return u if u > 0.0 else 0.0


@jit(inline=True)
def feedback_step(p, s, setpoint, measured, slip_ref, m, c, tel):
    """One sample of the FSM + PID law of the module docstring for the regulated variable
    ``measured`` and its ``setpoint``; ``slip_ref`` is the slip the loop runs at (the
    release rule's reference). Writes ``tel``, returns the torque demand, N m."""
    t_dr = c["driver_torque_nm"]
    if t_dr < 0.0:
        t_dr = 0.0
    applied = c["applied_torque_nm"]
    pid_p = p["pid"]
    pid_s = s["pid"]
    fsm_p = p["fsm"]
    fsm_s = s["fsm"]
    if s["fresh"] != 0:
        # first sample after reset: start as if the driver had been tracked forever
        pid_reset(pid_s, applied)
        s["output_nm"] = applied
        s["fresh"] = 0
    v = m["vehicle_speed_mps"]
    road = fsm_road(fsm_p, fsm_s, applied, m["wheel_accel_mps2"], v)
    u_c = pid_output(pid_p, pid_s, setpoint - measured, v)
    state = fsm_step(fsm_p, fsm_s, m["slip"], v, t_dr, u_c, applied)
    prev = s["output_nm"]
    rise = p["rise_step_nm"]
    release = p["release_step_nm"]
    balance = fsm_p["inertia_per_radius"] > 0.0
    carried = road if road > 0.0 else 0.0
    if state == MODE_ACTIVE:
        if fsm_s["activated"] != 0:  # bumpless transfer, from what the wheel can carry
            start = prev
            if fsm_p["start_from_road"] != 0 and balance and carried < prev:
                start = carried
            pid_set_output(pid_p, pid_s, start)
            u_c = start
        elif (fsm_p["drop_wheel_decel_mps2"] > 0.0 and balance
              and m["slip"] > slip_ref + fsm_p["drop_slip_margin"]
              and m["wheel_accel_mps2"] < -fsm_p["drop_wheel_decel_mps2"]
              and carried < pid_s["integral_nm"]):
            # the wheel runs away (the road's friction dropped, the wheel lost its load,
            # the first cycle overshoots): restart the regulator from the torque the road
            # carries now
            pid_set_integral(pid_p, pid_s, carried)
            u_c = pid_s["output_nm"]
        u = u_c if u_c > 0.0 else 0.0
        u = limited(u, prev, rise, release, t_dr)
        appl = u
    elif state == MODE_LOW_SPEED_HOLD:
        u = limited(fsm_s["hold_torque_nm"], prev, rise, release, t_dr)
        u_c = u  # the completion law, not the regulator, sets the torque
        appl = u
    else:
        # manual: the driver's torque goes to the EMB; the regulator tracks the torque the
        # EMB really applies, so that an activation continues from it without a step
        u = t_dr
        appl = applied
    if fsm_s["deactivated"] != 0:
        # start the next stop clean: a regulator that has tracked the applied torque
        pid_reset(pid_s, applied)
    else:
        pid_advance(pid_p, pid_s, applied if pid_p["track_measured"] != 0 else appl)
    fsm_observe(fsm_p, fsm_s, u, t_dr)
    s["output_nm"] = u if (state == MODE_ACTIVE or state == MODE_LOW_SPEED_HOLD) else appl
    report(tel, state, state == MODE_ACTIVE, setpoint, measured, t_dr, u_c)
    return u


class FeedbackController(RecordController):
    """Base class: FSM (Figure 3.10) around a PID (3.11) on one regulated variable.

    Subclasses set ``kind``, ``_kernel`` and ``PARAMS``; their own PARAMS fields are the
    parameter dataclass' fields of the same names. Telemetry after :meth:`update`:
    ``state`` (FSM state name), ``active`` (the closed loop is in authority, i.e.
    ``state == "active"``; in ``low_speed_hold`` the torque is set open-loop),
    ``setpoint``, ``measured``, ``driver_torque_nm`` and ``controller_torque_nm``
    (``T_bContr``, computed in every state).
    """

    MODES = STATES
    PARAMS: np.dtype = np.dtype(FEEDBACK_PARAMS_FIELDS)

    def params_record(self) -> np.ndarray:
        """The PARAMS record (shape (1,)) of ``self.params``: the FSM + PID fields, and the
        kind's own fields from the ``self.params`` attributes of the same names."""
        activation, h = self.params.activation, self.sample_time_s
        return record_of(self.PARAMS, self.params, pid=pid_record(self.params.pid, h)[0],
                         fsm=fsm_record(activation, h)[0],
                         rise_step_nm=activation.tb_rate_max * h,
                         release_step_nm=activation.tb_release_rate * h)

    def initial_state(self) -> np.ndarray:
        """:data:`FEEDBACK_STATE` after a reset (shape (1,)): PID at zero, FSM ``off``."""
        rec = np.zeros(1, FEEDBACK_STATE)
        rec[0]["fsm"] = fsm_initial_state(self.params.activation)[0]
        rec[0]["fresh"] = 1
        return rec
