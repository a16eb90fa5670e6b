"""Common machinery of the FSM + PID controllers (slip, relative slip, deceleration).

Per sample ``k`` the controller

1. computes the error ``e = y_set - y`` of its regulated variable and the PID torque
   ``T_bContr = u[k]`` (available in every state, Figure 3.9);
2. steps the activation FSM (:mod:`brakesim.control.activation`) with the wheel's slip,
   the vehicle speed, ``T_bDr`` and ``T_bContr``;
3. chooses the output (the *output rule*):

   - manual states (``off``, ``off_low_speed``): ``T_b = T_bDr``;
   - ``active``: ``T_b = min(T_bDr, RL(max(T_bContr, 0)))``;
   - ``low_speed_hold``: ``T_b = min(T_bDr, RL(rho T_bLPF))``;

   where ``RL`` limits the change from the previous output to ``tb_rate_max h`` (the
   actuator's rate limit, so that the anti-windup sees what the actuator can do). The
   output is never above the driver's demand: an ABS only takes torque away. On the
   activation sample the PID is re-initialised so that ``T_bContr`` equals the previous
   output (bumpless transfer; the step is then only the driver's own change);
4. advances the PID with the torque applied: the output in the automatic states, the
   EMB's measured torque in the manual ones (tracking, so that T_bContr is what the
   regulator would apply from where the brake really is), or the EMB's measured torque
   always when ``PidParams.track_measured_torque`` is set;
5. on a de-activation, resets the PID to the state of a controller that has tracked the
   applied torque with zero error (``x_i = T_applied``, ``x_f = 0``) so the next stop starts
   clean.
"""

from __future__ import annotations

from brakesim.control.activation import (
    ACTIVE,
    LOW_SPEED_HOLD,
    ActivationFsm,
    ActivationParams,
)
from brakesim.control.pid import Pid, PidParams
from brakesim.sensors import WheelMeasurement


class FeedbackController:
    """Base class: FSM (Figure 3.10) around a PID (3.11) on one regulated variable.

    Subclasses implement :meth:`regulated` returning ``(set-point, measured)``.
    Telemetry after :meth:`update`: ``state`` (FSM state name), ``active`` (the closed
    loop is in authority, i.e. ``state == "active"``; in ``low_speed_hold`` the torque is
    set open-loop), ``setpoint``, ``measured``, ``driver_torque_nm`` and
    ``controller_torque_nm`` (``T_bContr``, computed in every state).
    """

    kind = "feedback"

    def __init__(
        self, pid: PidParams, activation: ActivationParams, *, wheel: str, sample_time_s: float
    ) -> None:
        self.wheel = wheel
        self.sample_time_s = sample_time_s
        self.pid_params = pid
        self.activation_params = activation
        self.pid = Pid(pid, sample_time_s)
        self.fsm = ActivationFsm(activation, sample_time_s)
        self._rate_step_nm = activation.tb_rate_max * sample_time_s
        self._release_step_nm = activation.tb_release_rate * sample_time_s
        self._track_measured = pid.track_measured_torque
        self.reset()

    def reset(self) -> None:
        """Back to manual mode with no history."""
        self.pid.reset(0.0)
        self.fsm.reset()
        self._fresh = True
        self._out_nm = 0.0
        self.state = self.fsm.state
        self.active = False
        self.setpoint = 0.0
        self.measured = 0.0
        self.driver_torque_nm = 0.0
        self.controller_torque_nm = 0.0

    def regulated(self, m: WheelMeasurement) -> tuple[float, float]:
        """``(set-point, measured value)`` of the regulated variable."""
        raise NotImplementedError

    def _limited(self, u: float, prev: float, t_dr: float) -> float:
        """``u`` moved from ``prev`` by at most the rate step, within ``[0, T_bDr]``."""
        du = self._rate_step_nm
        dd = self._release_step_nm
        if u > prev + du:
            u = prev + du
        elif u < prev - dd:
            u = prev - dd
        if u > t_dr:
            u = t_dr
        return u if u > 0.0 else 0.0

    def update(self, m: WheelMeasurement) -> float:
        """Brake torque demand for this sample, N m (>= 0, <= the driver's demand)."""
        t_dr = m.driver_torque_nm
        if t_dr < 0.0:
            t_dr = 0.0
        sp, y = self.regulated(m)
        pid = self.pid
        if self._fresh:
            # First sample after reset: start as if the driver had been tracked forever.
            pid.reset(m.applied_torque_nm)
            self._out_nm = m.applied_torque_nm
            self._fresh = False
        u_c = pid.output(sp - y)
        fsm = self.fsm
        state = fsm.step(m.slip, m.vehicle_speed_mps, t_dr, u_c, m.applied_torque_nm)
        prev = self._out_nm
        if state == ACTIVE:
            if fsm.activated:
                pid.set_output(prev)
                u_c = prev
            u = self._limited(u_c if u_c > 0.0 else 0.0, prev, t_dr)
            applied = u
        elif state == LOW_SPEED_HOLD:
            u = self._limited(fsm.hold_torque_nm, prev, t_dr)
            applied = u
        else:
            # manual: the driver's torque goes to the EMB; the regulator tracks the torque the
            # EMB really applies (rate limit, delay, lag), so that an activation continues
            # from it without a step
            u = t_dr
            applied = m.applied_torque_nm
        if fsm.deactivated:
            # start the next stop clean: a regulator that has tracked the applied torque
            # with zero error (right after a release the EMB still applies more than the
            # driver asks, so T_bContr > T_bDr and (3.19) cannot re-activate at once)
            pid.reset(m.applied_torque_nm)
        else:
            pid.advance(m.applied_torque_nm if self._track_measured else applied)
        fsm.observe(u, t_dr)
        self._out_nm = u if state == ACTIVE or state == LOW_SPEED_HOLD else applied
        self.state = state
        self.active = state == ACTIVE
        self.setpoint = sp
        self.measured = y
        self.driver_torque_nm = t_dr
        self.controller_torque_nm = u_c
        return u
