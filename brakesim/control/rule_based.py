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

from dataclasses import dataclass

import numpy as np

from brakesim.control._base import RecordController, report
from brakesim.control._params import check, finite_positive, in_unit_interval, record_of
from brakesim.core.jit import drop_if_changed, jit

drop_if_changed(__file__, ("_base.py",))

KIND = "rule_based"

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
MODES: tuple[str, ...] = PHASES
#: their indices (``STATE["phase"]``, ``TELEMETRY["mode"]``)
(PHASE_OFF, PHASE_HOLD, PHASE_DUMP, PHASE_HOLD_REACCEL, PHASE_BUILD_FAST, PHASE_HOLD_HIGH,
 PHASE_BUILD_STAGED) = range(7)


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
        check(self, (*((name, finite_positive, "a finite number > 0") for name in (
            "decel_threshold_g", "accel_threshold_g", "dump_rate_nmps", "build_rate_nmps",
            "stage_step_nm", "stage_period_s", "reaccel_timeout_s", "v_min_mps")),
            ("accel_high_g", lambda v, p: v > p.accel_threshold_g,
             lambda p: f"a number > accel_threshold_g = {p.accel_threshold_g}"),
            ("slip_threshold", in_unit_interval, "a slip in (0, 1)")))


#: the ``rule_based`` constants, from :class:`RuleBasedParams` and the period ``h``
PARAMS = np.dtype([
    ("sample_time_s", np.float64),  # h, s
    ("accel_low_g", np.float64),  # -a = -decel_threshold_g (< 0), g
    ("accel_threshold_g", np.float64),  # +a, g
    ("accel_high_g", np.float64),  # +A, g
    ("slip_threshold", np.float64),  # lambda_1
    ("dump_step_nm", np.float64),  # dump_rate_nmps h, N m per sample
    ("build_step_nm", np.float64),  # build_rate_nmps h, N m per sample
    ("stage_step_nm", np.float64),  # N m
    ("stage_period_s", np.float64),  # s
    ("reaccel_timeout_s", np.float64),  # s
    ("v_min_mps", np.float64),  # m/s
])

#: the ``rule_based`` state
STATE = np.dtype([
    ("phase", np.int64),  # index into PHASES
    ("torque_nm", np.float64),  # the phase logic's torque (before the driver cap), N m
    ("timer_s", np.float64),  # time in the phase (since the last stage step), s
    ("exceeded", np.int64),  # 1 once +a was exceeded in hold_reaccel
])


@jit(inline=True)
def _next_phase(p, s, phase, a, slip):
    """The phase after this sample's transition rule (phases other than ``off``)."""
    new = phase
    if phase == PHASE_HOLD:
        if slip > p["slip_threshold"]:
            new = PHASE_DUMP
        elif a > p["accel_low_g"]:
            new = PHASE_BUILD_STAGED
    elif phase == PHASE_DUMP:
        if a > p["accel_low_g"]:
            new = PHASE_HOLD_REACCEL
    elif phase == PHASE_HOLD_REACCEL:
        if a > p["accel_high_g"]:
            new = PHASE_BUILD_FAST
        elif a > p["accel_threshold_g"]:
            s["exceeded"] = 1
        elif a < p["accel_low_g"]:
            new = PHASE_DUMP
        elif s["exceeded"] != 0:
            new = PHASE_BUILD_STAGED
        elif s["timer_s"] > p["reaccel_timeout_s"]:
            new = PHASE_DUMP if slip > p["slip_threshold"] else PHASE_BUILD_STAGED
    elif phase == PHASE_BUILD_FAST:
        if a < p["accel_high_g"]:
            new = PHASE_HOLD_HIGH
    elif phase == PHASE_HOLD_HIGH:
        if a < p["accel_threshold_g"]:
            new = PHASE_BUILD_STAGED
    elif phase == PHASE_BUILD_STAGED:
        if a < p["accel_low_g"]:
            new = PHASE_DUMP
    return new


@jit
def update(p, s, m, c, tel) -> float:
    """One sample of ``rule_based`` (the phases of the module docstring) with
    ``a = m["wheel_accel_mps2"] / g``; returns ``min(T_bDr, torque)``, clipped at 0."""
    t_dr = c["driver_torque_nm"]
    t_dr = t_dr if t_dr > 0.0 else 0.0
    a = m["wheel_accel_mps2"] / G_MPS2
    slip = m["slip"]
    phase = s["phase"]
    if t_dr <= 0.0 or m["vehicle_speed_mps"] < p["v_min_mps"]:
        if phase != PHASE_OFF:
            s["timer_s"] = 0.0
            s["exceeded"] = 0
        phase = PHASE_OFF
    elif phase == PHASE_OFF:
        if a < p["accel_low_g"]:
            phase = PHASE_HOLD
            s["timer_s"] = 0.0
            s["exceeded"] = 0
    else:
        s["timer_s"] += p["sample_time_s"]
        new = _next_phase(p, s, phase, a, slip)
        if new != phase:  # entering a phase restarts its timer
            phase = new
            s["timer_s"] = 0.0
            s["exceeded"] = 0
    tq = s["torque_nm"]
    if phase == PHASE_OFF:
        tq = t_dr
    elif phase == PHASE_DUMP:
        tq -= p["dump_step_nm"]
    elif phase == PHASE_BUILD_FAST:
        tq += p["build_step_nm"]
    elif phase == PHASE_BUILD_STAGED and s["timer_s"] >= p["stage_period_s"]:
        tq += p["stage_step_nm"]
        s["timer_s"] = 0.0
    if tq > t_dr:
        tq = t_dr
    if tq < 0.0:
        tq = 0.0
    s["torque_nm"] = tq
    s["phase"] = phase
    report(tel, phase, phase != PHASE_OFF, p["slip_threshold"], slip, t_dr, tq)
    return tq


@jit
def _update_first(p, s, m, c, tel) -> float:
    return update(p[0], s[0], m[0], c[0], tel[0])


class RuleBasedController(RecordController):
    """Bosch-type phase ABS; see the module docstring for the phases."""

    kind = KIND
    MODES = PHASES
    STATE = STATE
    SETPOINT_PARAM = "slip_threshold"
    _kernel = staticmethod(_update_first)

    def params_record(self) -> np.ndarray:
        """:data:`PARAMS` of ``self.params`` at ``self.sample_time_s`` (shape (1,))."""
        p, h = self.params, self.sample_time_s
        return record_of(PARAMS, p, sample_time_s=h, accel_low_g=-p.decel_threshold_g,
                         dump_step_nm=p.dump_rate_nmps * h, build_step_nm=p.build_rate_nmps * h)


PARAMS_CLASS = RuleBasedParams
CONTROLLER = RuleBasedController
