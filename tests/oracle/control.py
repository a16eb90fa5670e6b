"""The plain-Python wheel controllers brakesim had before its compiled kernels: the oracle.

An independent implementation of the PID (3.11) with back-calculation anti-windup and
bumpless transfer, the activation FSM of Figure 3.10 with re-arming, the FSM + PID output
rule shared by ``slip_pid``, ``relative_slip`` and ``deceleration``, and the Bosch-type
``rule_based`` phase logic, written on Python scalars and attributes (no records, no numba).
The tests drive these and brakesim.control's kernel-based controllers with the same
measurements and compare torques (1e-12 N m absolute) and state sequences (identical).

Build one with :func:`make_oracle` from a brakesim controller (same parameters).
"""

from __future__ import annotations

import math

from brakesim.control._params import require
from brakesim.control.activation import ActivationParams
from brakesim.control.deceleration import DecelerationParams
from brakesim.control.pid import PidParams
from brakesim.control.relative_slip import RelativeSlipParams
from brakesim.control.rule_based import RuleBasedParams
from brakesim.control.slip import SlipPidParams
from brakesim.sensors import WheelMeasurement

G_MPS2 = 9.80665

OFF = "off"
OFF_LOW_SPEED = "off_low_speed"
ACTIVE = "active"
LOW_SPEED_HOLD = "low_speed_hold"

HOLD = "hold"
DUMP = "dump"
HOLD_REACCEL = "hold_reaccel"
BUILD_FAST = "build_fast"
HOLD_HIGH = "hold_high"
BUILD_STAGED = "build_staged"


class Pid:
    """Discrete PID (3.11) with back-calculation anti-windup; plain scalar arithmetic.

    Use per sample: ``u = pid.output(e)``, decide the applied torque ``u_a``, then
    ``pid.advance(u_a)``. See the module docstring for the difference equations.
    """

    __slots__ = (
        "params",
        "sample_time_s",
        "_d",
        "_b",
        "_ki_h",
        "_a",
        "_beta",
        "_xi",
        "_xf",
        "_e",
        "_u",
        "_g",
        "_inv_vref",
        "_vmin",
    )

    def __init__(self, params: PidParams, sample_time_s: float) -> None:
        require(
            sample_time_s > 0.0 and math.isfinite(sample_time_s),
            "sample_time_s",
            "a finite number > 0 (s)",
            sample_time_s,
        )
        self.params = params
        self.sample_time_s = sample_time_s
        d, b, ki = params.parallel_form()
        self._d = d
        self._b = b
        self._ki_h = ki * sample_time_s
        self._a = math.exp(-sample_time_s / params.filter_s) if params.filter_s > 0 else 0.0
        tt = params.tracking_s
        self._beta = -math.expm1(-sample_time_s / tt) if tt > 0.0 else 0.0
        self._xi = 0.0
        self._xf = 0.0
        self._e = 0.0
        self._u = 0.0
        self._g = 1.0  # K(v) / K of the last output
        self._inv_vref = 1.0 / params.schedule_ref_speed_mps if params.scheduled else 0.0
        self._vmin = params.schedule_min_speed_mps

    @property
    def integral_state(self) -> float:
        """``x_i``: integral (or bias) state, N m."""
        return self._xi

    @property
    def filter_state(self) -> float:
        """``x_f``: derivative-filter state, in units of the error."""
        return self._xf

    def reset(self, bias_nm: float = 0.0) -> None:
        """Forget the past: ``x_i = bias_nm``, ``x_f = 0`` (zero error history)."""
        self._xi = bias_nm
        self._xf = 0.0
        self._e = 0.0
        self._u = bias_nm
        self._g = 1.0

    def output(self, e: float, v_mps: float = 0.0) -> float:
        """Controller torque ``u[k] = g D e[k] + x_i[k] + g B x_f[k]`` for the error ``e[k]``,
        with the schedule's ``g = max(v, v_min) / v_ref`` (1 without one)."""
        self._e = e
        self._g = max(v_mps, self._vmin) * self._inv_vref if self._inv_vref else 1.0
        u = self._g * self._d * e + self._xi + self._g * self._b * self._xf
        self._u = u
        return u

    def set_output(self, u_nm: float) -> None:
        """Bumpless transfer: shift ``x_i`` so that the current output equals ``u_nm``.

        The derivative filter is put at its steady state for the current error,
        ``x_f = e[k]``, and ``x_i = u_nm - (D + B) e[k]``: the controller continues as if
        the error had always been ``e[k]``, so the switch is followed by no derivative
        transient either.
        """
        e = self._e
        self._xf = e
        self._xi = u_nm - self._g * (self._d + self._b) * e
        self._u = u_nm

    def set_integral(self, x_i_nm: float) -> None:
        """Restart from a torque: ``x_i = x_i_nm`` with the filter at the current error."""
        self._xf = self._e
        self._xi = x_i_nm
        self._u = x_i_nm + self._g * (self._d + self._b) * self._e

    def advance(self, applied_nm: float) -> None:
        """State update to ``k + 1`` given the torque ``u_a[k]`` actually applied, N m."""
        e = self._e
        self._xi += self._g * self._ki_h * e + self._beta * (applied_nm - self._u)
        self._xf = self._a * self._xf + (1.0 - self._a) * e


class ActivationFsm:
    """The FSM of Figure 3.10 for one wheel. Call :meth:`step`, then :meth:`observe`.

    ``step`` decides the state for this sample from the measurement and the controller
    torque; ``observe`` feeds the torque finally commanded, to update ``T_bLPF``.
    """

    __slots__ = (
        "params",
        "sample_time_s",
        "state",
        "deactivated",
        "activated",
        "torque_lpf_nm",
        "hold_torque_nm",
        "driver_rate_nmps",
        "slip_threshold",
        "_alpha_rate",
        "_alpha_lpf",
        "_t_dr_prev",
        "_fresh",
        "armed",
        "road_torque_nm",
        "carried_nm",
        "decel_mps2",
        "_v_prev",
        "_alpha_road",
        "_j_per_r",
    )

    def __init__(self, params: ActivationParams, sample_time_s: float) -> None:
        self.params = params
        self.sample_time_s = sample_time_s
        tr = params.tb_rate_filter_s
        self._alpha_rate = -math.expm1(-sample_time_s / tr) if tr > 0.0 else 1.0
        self._alpha_lpf = -math.expm1(-sample_time_s / params.torque_lpf_s)
        tf = params.road_torque_filter_s
        self._alpha_road = -math.expm1(-sample_time_s / tf) if tf > 0.0 else 1.0
        j, r = params.wheel_inertia_kgm2, params.wheel_radius_m
        self._j_per_r = j / r if j is not None and r is not None else 0.0
        self.reset()

    def reset(self) -> None:
        """Back to ``"off"`` with empty filters."""
        self.state = OFF
        self.deactivated = False  # True on the sample of a de-activation
        self.activated = False  # True on the sample of an activation
        self.torque_lpf_nm = 0.0  # T_bLPF, N m
        self.hold_torque_nm = 0.0  # rho T_bLPF frozen at entry of low_speed_hold, N m
        self.driver_rate_nmps = 0.0  # filtered Tdot_bDr, N m/s
        self.slip_threshold = self.params.lambda1_th  # current threshold of (3.19)
        self._t_dr_prev = 0.0
        self._fresh = True
        self.armed = True  # activation allowed (re-armed once the slip recovers)
        self.road_torque_nm = 0.0  # T_road, filtered
        self.carried_nm = 0.0  # T_road (>= 0) low-pass filtered outside the hold
        self.decel_mps2 = 0.0  # the car's deceleration, filtered
        self._v_prev = 0.0

    @property
    def has_balance(self) -> bool:
        """Whether the wheel's inertia and radius are known (the torque balance)."""
        return self._j_per_r > 0.0

    def road(self, applied_nm: float, wheel_accel_mps2: float, v_mps: float) -> float:
        """Before :meth:`step`: the road's torque on the wheel from the spin balance,
        ``T_b + (J/r) dv_w/dt``, filtered; and the car's deceleration, filtered."""
        raw = applied_nm + self._j_per_r * wheel_accel_mps2
        if self._fresh:
            self.road_torque_nm = raw
            self.carried_nm = max(raw, 0.0)
            self._v_prev = v_mps
            self.decel_mps2 = 0.0
        self.road_torque_nm += self._alpha_road * (raw - self.road_torque_nm)
        decel = (self._v_prev - v_mps) / self.sample_time_s
        self._v_prev = v_mps
        self.decel_mps2 += self._alpha_lpf * (decel - self.decel_mps2)
        return self.road_torque_nm

    def step(
        self,
        slip: float,
        v_mps: float,
        driver_nm: float,
        controller_nm: float,
        brake_torque_nm: float | None = None,
    ) -> str:
        """Advance the FSM by one sample and return the new state name.

        ``brake_torque_nm`` is the brake torque whose rate ``Tdot_b`` modulates the slip
        threshold of (3.19): the EMB's applied torque, which rises at ``Tdot_bMax`` during
        a panic application (the driver's pedal moves in a few ms and then stops, so its
        own rate says little about the braking intensity). Without it the driver torque
        is used.
        """
        p = self.params
        tb = driver_nm if brake_torque_nm is None else brake_torque_nm
        if self._fresh:
            self._t_dr_prev = tb
            self.torque_lpf_nm = driver_nm
            self._fresh = False
        rate = (tb - self._t_dr_prev) / self.sample_time_s
        self._t_dr_prev = tb
        self.driver_rate_nmps += self._alpha_rate * (rate - self.driver_rate_nmps)
        self.deactivated = False
        self.activated = False
        state = self.state
        if not self.armed and slip < p.lambda2_th:
            self.armed = True
        if state == OFF:
            if v_mps <= p.v_on_mps:
                state = OFF_LOW_SPEED
            else:
                r = self.driver_rate_nmps / p.tb_rate_max
                r = 0.0 if r < 0.0 else (1.0 if r > 1.0 else r)
                thr = p.lambda1_th - (p.lambda1_th - p.lambda2_th) * r
                self.slip_threshold = thr
                if self.armed and slip > thr and driver_nm > p.rho_on * controller_nm:
                    state = ACTIVE
                    self.activated = True
        elif state == ACTIVE:
            if driver_nm <= 0.0 or driver_nm < p.rho_off * controller_nm:
                state = OFF if v_mps > p.v_on_mps else OFF_LOW_SPEED
                self.deactivated = True
                self.armed = False
            elif v_mps <= p.v_on_mps:
                state = LOW_SPEED_HOLD
                if p.hold_from_road:  # never less than the torque the wheel carried
                    self.torque_lpf_nm = max(self.torque_lpf_nm, self.carried_nm)
                self.hold_torque_nm = p.rho * self.torque_lpf_nm
        elif state == OFF_LOW_SPEED:
            if v_mps > p.v_on_mps + p.h_v_mps:
                state = OFF
        elif state == LOW_SPEED_HOLD:
            if p.hold_ramp_nmps > 0.0 and self.decel_mps2 < p.hold_min_decel_mps2:
                self.hold_torque_nm = min(
                    self.hold_torque_nm + p.hold_ramp_nmps * self.sample_time_s, driver_nm)
            if (
                v_mps < p.v_stop_mps
                or driver_nm <= 0.0
                or driver_nm < p.rho_off * self.torque_lpf_nm
            ):
                state = OFF_LOW_SPEED
                self.deactivated = True
                self.armed = False
        self.state = state
        return state

    def observe(self, commanded_nm: float, driver_nm: float) -> None:
        """Update ``T_bLPF`` with the torque commanded this sample.

        Active: first-order filter (exact discretisation) of the commanded torque. Manual:
        ``T_bLPF`` follows the driver torque, so a new activation starts from it. Held:
        frozen.
        """
        state = self.state
        if state == ACTIVE:
            self.torque_lpf_nm += self._alpha_lpf * (commanded_nm - self.torque_lpf_nm)
        elif state != LOW_SPEED_HOLD:
            self.torque_lpf_nm = driver_nm
        if state != LOW_SPEED_HOLD:
            self.carried_nm += self._alpha_lpf * (max(self.road_torque_nm, 0.0)
                                                  - self.carried_nm)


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

    def slip_ref(self, m: WheelMeasurement, setpoint: float) -> float:
        """The slip the loop runs at (the reference of the release on a run-away wheel)."""
        return self.activation_params.lambda1_th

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
        fsm = self.fsm
        ap = self.activation_params
        carried = max(fsm.road(m.applied_torque_nm, m.wheel_accel_mps2, m.vehicle_speed_mps),
                      0.0)
        u_c = pid.output(sp - y, m.vehicle_speed_mps)
        state = fsm.step(m.slip, m.vehicle_speed_mps, t_dr, u_c, m.applied_torque_nm)
        prev = self._out_nm
        if state == ACTIVE:
            if fsm.activated:
                # from what the wheel can carry, never above the torque being applied
                start = carried if ap.start_from_road and fsm.has_balance and carried < prev \
                    else prev
                pid.set_output(start)
                u_c = start
            elif (ap.drop_wheel_decel_mps2 > 0.0 and fsm.has_balance
                  and m.slip > self.slip_ref(m, sp) + ap.drop_slip_margin
                  and m.wheel_accel_mps2 < -ap.drop_wheel_decel_mps2
                  and carried < pid.integral_state):
                pid.set_integral(carried)  # a run-away wheel: from the torque carried now
                u_c = pid._u
            u = self._limited(u_c if u_c > 0.0 else 0.0, prev, t_dr)
            applied = u
        elif state == LOW_SPEED_HOLD:
            u = self._limited(fsm.hold_torque_nm, prev, t_dr)
            u_c = u  # the completion law sets the torque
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


class SlipPidController(FeedbackController):
    """Slip PID (3.11) with the Figure 3.10 activation logic; see the module docstring."""

    kind = "slip_pid"

    def __init__(self, params: SlipPidParams, *, wheel: str, sample_time_s: float) -> None:
        self.params = params
        self._sp = params.setpoint
        self._k = params.curve_gain_per_rad
        self._floor = params.curve_floor
        super().__init__(params.pid, params.activation, wheel=wheel, sample_time_s=sample_time_s)

    def slip_ref(self, m: WheelMeasurement, setpoint: float) -> float:
        return setpoint

    def regulated(self, m: WheelMeasurement) -> tuple[float, float]:
        """``(lambda_set(delta), lambda)``."""
        if self._k == 0.0:
            return self._sp, m.slip
        f = 1.0 - self._k * abs(m.steering_rad)
        return self._sp * (f if f > self._floor else self._floor), m.slip


class RelativeSlipController(FeedbackController):
    """PID on ``omega_f - omega_r`` (set-point 0 rad/s) inside the Figure 3.10 logic."""

    kind = "relative_slip"

    def __init__(self, params: RelativeSlipParams, *, wheel: str, sample_time_s: float) -> None:
        self.params = params
        super().__init__(params.pid, params.activation, wheel=wheel, sample_time_s=sample_time_s)

    def slip_ref(self, m: WheelMeasurement, setpoint: float) -> float:
        return m.front_slip

    def regulated(self, m: WheelMeasurement) -> tuple[float, float]:
        """``(0, omega_f - omega_r)`` in rad/s."""
        return 0.0, m.front_omega_radps - m.omega_radps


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


class RuleBasedController:
    """Bosch-type phase ABS; see the module docstring for the phases."""

    kind = "rule_based"

    def __init__(self, params: RuleBasedParams, *, wheel: str, sample_time_s: float) -> None:
        require(sample_time_s > 0.0, "sample_time_s", "a number > 0 (s)", sample_time_s)
        self.params = params
        self.wheel = wheel
        self.sample_time_s = sample_time_s
        p = params
        self._a_dec = -p.decel_threshold_g
        self._a_acc = p.accel_threshold_g
        self._a_high = p.accel_high_g
        self._dump_step = p.dump_rate_nmps * sample_time_s
        self._build_step = p.build_rate_nmps * sample_time_s
        self.reset()

    def reset(self) -> None:
        """Back to ``off``."""
        self.state = OFF
        self.active = False
        self.setpoint = self.params.slip_threshold
        self.measured = 0.0
        self.driver_torque_nm = 0.0
        self.controller_torque_nm = 0.0
        self._tq = 0.0
        self._timer_s = 0.0
        self._exceeded = False

    def _enter(self, state: str) -> None:
        self.state = state
        self._timer_s = 0.0
        self._exceeded = False

    def update(self, m: WheelMeasurement) -> float:
        """Brake torque demand, N m (>= 0, <= the driver's demand)."""
        p = self.params
        t_dr = m.driver_torque_nm if m.driver_torque_nm > 0.0 else 0.0
        a = m.wheel_accel_mps2 / G_MPS2
        slip = m.slip
        state = self.state
        if t_dr <= 0.0 or m.vehicle_speed_mps < p.v_min_mps:
            if state != OFF:
                self._enter(OFF)
            state = OFF
        elif state == OFF:
            if a < self._a_dec:
                self._enter(HOLD)
                state = HOLD
        else:
            self._timer_s += self.sample_time_s
            if state == HOLD:
                if slip > p.slip_threshold:
                    self._enter(DUMP)
                elif a > self._a_dec:
                    self._enter(BUILD_STAGED)
            elif state == DUMP:
                if a > self._a_dec:
                    self._enter(HOLD_REACCEL)
            elif state == HOLD_REACCEL:
                if a > self._a_high:
                    self._enter(BUILD_FAST)
                elif a > self._a_acc:
                    self._exceeded = True
                elif a < self._a_dec:
                    self._enter(DUMP)
                elif self._exceeded:
                    self._enter(BUILD_STAGED)
                elif self._timer_s > p.reaccel_timeout_s:
                    self._enter(DUMP if slip > p.slip_threshold else BUILD_STAGED)
            elif state == BUILD_FAST:
                if a < self._a_high:
                    self._enter(HOLD_HIGH)
            elif state == HOLD_HIGH:
                if a < self._a_acc:
                    self._enter(BUILD_STAGED)
            elif state == BUILD_STAGED:
                if a < self._a_dec:
                    self._enter(DUMP)
            state = self.state
        # torque of the phase
        tq = self._tq
        if state == OFF:
            tq = t_dr
        elif state == DUMP:
            tq -= self._dump_step
        elif state == BUILD_FAST:
            tq += self._build_step
        elif state == BUILD_STAGED and self._timer_s >= p.stage_period_s:
            tq += p.stage_step_nm
            self._timer_s = 0.0
        if tq > t_dr:
            tq = t_dr
        if tq < 0.0:
            tq = 0.0
        self._tq = tq
        self.active = state != OFF
        self.measured = slip
        self.driver_torque_nm = t_dr
        self.controller_torque_nm = tq
        return tq


ORACLES = {
    "slip_pid": SlipPidController,
    "relative_slip": RelativeSlipController,
    "deceleration": DecelerationController,
    "rule_based": RuleBasedController,
}


def make_oracle(controller):
    """The oracle of a brakesim controller: same kind, parameters, wheel and period."""
    cls = ORACLES[controller.kind]
    return cls(controller.params, wheel=controller.wheel,
               sample_time_s=controller.sample_time_s)
