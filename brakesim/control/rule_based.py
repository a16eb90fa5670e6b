"""``rule_based``: a threshold/phase ABS of the classic Bosch type, for an EMB.

The logic follows the public descriptions of the Bosch ABS control cycle (Bosch
Automotive Handbook, "Antilock braking system", control cycle on a high-friction road;
the threshold logic analysed by Wellstead and Pettit, "Analysis and redesign of an
antilock brake system controller", IEE Proc. Control Theory Appl. 144(5), 1997). Brake
pressure becomes brake torque. Signals: the wheel's circumferential acceleration in units
of g, ``a = wheel_accel / g`` (negative when braking), and the slip ``lambda`` from the
reference speed. Thresholds (positive numbers): ``-a`` = ``-decel_threshold_g``,
``+a`` = ``accel_threshold_g``, ``+A`` = ``accel_high_g``, slip switching threshold
``lambda_1`` = ``slip_threshold``.

Phases (``state``):

``off``         phase 1, the driver builds the torque (pass-through). Leaves for ``hold``
                when ``a < -a`` at ``v > v_min_mps``.
``hold``        phase 2, torque held: a high deceleration alone may be the wheel's normal
                response. ``lambda > lambda_1`` -> ``dump``; ``a > -a`` with the slip still
                small -> ``build_staged`` (false alarm).
``dump``        phase 3, torque reduced at ``dump_rate_nmps`` while ``a < -a``; then
                ``hold_reaccel``.
``hold_reaccel`` phase 4, torque held while the wheel re-accelerates. ``a > +A`` ->
                ``build_fast``; once ``a`` has exceeded ``+a`` and falls below it ->
                ``build_staged``; ``a < -a`` again -> ``dump``. If ``+a`` is not reached
                within ``reaccel_timeout_s``: ``lambda > lambda_1`` -> ``dump`` (low
                friction: further reduction), else ``build_staged`` (the wheel is stable).
``build_fast``  phase 5, ``a > +A`` (high friction): torque raised at ``build_rate_nmps``;
                ``a < +A`` -> ``hold_high``.
``hold_high``   phase 6, held until ``a < +a`` -> ``build_staged``.
``build_staged`` phase 7, torque raised by ``stage_step_nm`` every ``stage_period_s``
                (a slower mean gradient that keeps the wheel near the friction peak);
                ``a < -a`` -> ``dump`` directly (phase 8 = phase 3 of the next cycle).

The output is ``min(T_bDr, torque)``; the logic returns to ``off`` (and resets) when the
driver releases (``T_bDr <= 0``) or ``v < v_min_mps``. Once the staged build-up reaches the
driver's torque the output equals the driver's, but the logic stays in ``build_staged`` so
that the next lock tendency is answered with a dump at once.

Defaults are illustrative values in the range found in public descriptions, not a
production calibration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from brakesim.control._params import require
from brakesim.sensors import WheelMeasurement

G_MPS2 = 9.80665  # standard gravity, m/s^2

OFF = "off"
HOLD = "hold"
DUMP = "dump"
HOLD_REACCEL = "hold_reaccel"
BUILD_FAST = "build_fast"
HOLD_HIGH = "hold_high"
BUILD_STAGED = "build_staged"

#: Phase names in cycle order.
PHASES: tuple[str, ...] = (OFF, HOLD, DUMP, HOLD_REACCEL, BUILD_FAST, HOLD_HIGH, BUILD_STAGED)


@dataclass(frozen=True, slots=True)
class RuleBasedParams:
    """Thresholds and torque gradients of the ``rule_based`` ABS."""

    decel_threshold_g: float = 1.6  # -a: wheel deceleration threshold, g (> 0)
    accel_threshold_g: float = 1.0  # +a: wheel re-acceleration threshold, g (> 0)
    accel_high_g: float = 10.0  # +A: high re-acceleration threshold, g (> +a)
    slip_threshold: float = 0.12  # lambda_1: slip switching threshold for the dump
    dump_rate_nmps: float = 5000.0  # torque reduction rate in the dump phase, N m/s
    build_rate_nmps: float = 5000.0  # torque rise rate in the fast build phase, N m/s
    stage_step_nm: float = 40.0  # torque step of the staged build-up, N m
    stage_period_s: float = 0.02  # period of the staged build-up steps, s
    reaccel_timeout_s: float = 0.03  # wait for +a before a further dump, s
    v_min_mps: float = 2.5  # below this vehicle speed the driver torque passes, m/s

    def __post_init__(self) -> None:
        for name in (
            "decel_threshold_g",
            "accel_threshold_g",
            "dump_rate_nmps",
            "build_rate_nmps",
            "stage_step_nm",
            "stage_period_s",
            "reaccel_timeout_s",
            "v_min_mps",
        ):
            v = getattr(self, name)
            require(v > 0.0 and math.isfinite(v), name, "a finite number > 0", v)
        require(
            self.accel_high_g > self.accel_threshold_g,
            "accel_high_g",
            f"a number > accel_threshold_g = {self.accel_threshold_g}",
            self.accel_high_g,
        )
        require(
            0.0 < self.slip_threshold < 1.0,
            "slip_threshold",
            "a slip in (0, 1)",
            self.slip_threshold,
        )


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
