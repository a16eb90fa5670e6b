"""The compiled controllers: parameter and state layout.

:func:`brakesim._batch_numba.feedback_update` is :meth:`brakesim.control._feedback.
FeedbackController.update` (the PID (3.11) inside the activation FSM of Figure 3.10,
re-arming included) written out for one wheel on rows of float arrays, with the same
floating-point operations in the same order, so that it reproduces the scalar controllers
bit for bit: :class:`~brakesim.control.slip.SlipPidController` (``slip_pid``),
:class:`~brakesim.control.relative_slip.RelativeSlipController` (``relative_slip``) and
:class:`~brakesim.control.deceleration.DecelerationController` (``deceleration``), which
differ only in their regulated variable. :func:`brakesim._batch_numba.sense` is
:meth:`brakesim.sensors.Sensors.measure` (encoder, noise from pre-drawn samples of the same
generator, wheel acceleration, speed estimate). This module packs a scalar controller's
constants into such a row (:func:`pack`), the sensor's into :func:`sensor_row`, draws the
noise (:class:`NoiseDraws`) and names the columns.
"""

from __future__ import annotations

from brakesim.control.deceleration import DecelerationController
from brakesim.control.relative_slip import RelativeSlipController
from brakesim.control.rule_based import PHASES, RuleBasedController
from brakesim.control.slip import SlipPidController

#: the controller (``kind`` column): the FSM + PID ones by regulated variable, rule-based
KIND_SLIP, KIND_RELATIVE, KIND_DECELERATION, KIND_RULE = 0.0, 1.0, 2.0, 3.0
KINDS = {SlipPidController: KIND_SLIP, RelativeSlipController: KIND_RELATIVE,
         DecelerationController: KIND_DECELERATION, RuleBasedController: KIND_RULE}

OFF, OFF_LOW_SPEED, ACTIVE, LOW_SPEED_HOLD = 0, 1, 2, 3
STATE_NAMES = ("off", "off_low_speed", "active", "low_speed_hold")
#: the ``fsm`` column of a ``rule_based`` controller holds ``RULE_BASE + phase index``
RULE_BASE = len(STATE_NAMES)
ALL_STATE_NAMES = STATE_NAMES + PHASES

#: constants of one wheel's controller (``cpar`` row); ``has`` is 0 for a wheel that passes
#: the driver's torque through
PARAMS = ("has", "sp", "k", "floor", "d", "b", "ki_h", "a", "beta", "track", "du", "h",
          "alpha_rate", "alpha_lpf", "rho_off", "rho_on", "rho", "l1", "l2", "tb_rate_max",
          "v_on", "v_stop", "h_v", "du_down", "kind",
          "rb_a_dec", "rb_a_acc", "rb_a_high", "rb_slip", "rb_dump", "rb_build", "rb_stage",
          "rb_stage_s", "rb_timeout_s", "rb_v_min")
#: the ``rb_*`` columns are those of ``rule_based`` (brakesim.control.rule_based)
#: state of one wheel's controller (``cst`` row): PID, FSM, output and telemetry
STATE = ("xi", "xf", "e", "u", "fsm", "deact", "act", "lpf", "hold", "drate", "tprev",
         "ffresh", "thr", "armed", "fresh", "out", "setpoint", "measured", "driver", "contr",
         "s_first", "s_t", "s_omega", "s_accel", "s_vref", "rb_tq", "rb_timer", "rb_exceeded")
#: the last five are the sensor's (``brakesim.sensors.Sensors``): first sample to come,
#: time, measured spin, wheel acceleration and speed estimate of the previous sample
N_PARAMS = len(PARAMS)
N_STATE = len(STATE)


def check(controller) -> None:
    """Raise ``ValueError`` unless the compiled controllers run ``controller``."""
    if type(controller) not in KINDS:
        raise ValueError("the compiled controllers are slip_pid, relative_slip and "
                         f"deceleration, got {controller.kind!r}")


def pack(c) -> list[float]:
    """The ``cpar`` row of one wheel's controller (zeros with ``has = 0`` for none; the
    sensor's constants are in :func:`sensor_row`)."""
    if c is None:
        return [0.0] * N_PARAMS
    check(c)
    kind = KINDS[type(c)]
    if kind == KIND_RULE:
        rp = c.params
        row = dict.fromkeys(PARAMS, 0.0)
        row.update({
            "has": 1.0, "kind": kind, "h": c.sample_time_s,
            "rb_a_dec": c._a_dec, "rb_a_acc": c._a_acc,
            "rb_a_high": c._a_high, "rb_slip": rp.slip_threshold, "rb_dump": c._dump_step,
            "rb_build": c._build_step, "rb_stage": rp.stage_step_nm,
            "rb_stage_s": rp.stage_period_s, "rb_timeout_s": rp.reaccel_timeout_s,
            "rb_v_min": rp.v_min_mps})
        return [float(row[k]) for k in PARAMS]
    p = c.fsm.params
    row = {
        "has": 1.0, "sp": getattr(c, "_sp", 0.0), "k": getattr(c, "_k", 0.0),
        "floor": getattr(c, "_floor", 0.0), "d": c.pid._d, "b": c.pid._b,
        "ki_h": c.pid._ki_h, "a": c.pid._a, "beta": c.pid._beta,
        "track": 1.0 if c._track_measured else 0.0, "du": c._rate_step_nm,
        "h": c.fsm.sample_time_s, "alpha_rate": c.fsm._alpha_rate,
        "alpha_lpf": c.fsm._alpha_lpf, "rho_off": p.rho_off, "rho_on": p.rho_on, "rho": p.rho,
        "l1": p.lambda1_th, "l2": p.lambda2_th, "tb_rate_max": p.tb_rate_max,
        "v_on": p.v_on_mps, "v_stop": p.v_stop_mps, "h_v": p.h_v_mps,
        "du_down": c._release_step_nm, "kind": kind,
    }
    row.update({k: 0.0 for k in PARAMS if k.startswith("rb_")})
    return [float(row[k]) for k in PARAMS]


def reset_state(c) -> list[float]:
    """The ``cst`` row of a controller just reset (``FeedbackController.reset``)."""
    row = dict.fromkeys(STATE, 0.0)
    row["ffresh"] = row["armed"] = row["fresh"] = row["s_first"] = 1.0
    if isinstance(c, RuleBasedController):
        row["fsm"] = float(RULE_BASE)  # phase "off"
        row["setpoint"] = c.params.slip_threshold
    elif c is not None:
        row["thr"] = c.fsm.params.lambda1_th
    return [row[k] for k in STATE]


def sensor_row(p, sample_time_s: float) -> list[float]:
    """The ``spar`` row of a :class:`brakesim.sensors.SensorParams` (``SP_*`` columns)."""
    import math

    win = p.encoder_window_s if p.encoder_window_s > 0.0 else sample_time_s
    return [float(p.omega_noise_std_radps),
            2.0 * math.pi / p.encoder_teeth if p.encoder_teeth else 0.0,
            float(max(1, round(win / sample_time_s))),
            1.0 if p.speed_source == "estimated" else 0.0,
            float(p.estimate_decel_max_mps2), float(p.estimate_accel_max_mps2),
            float(p.accel_filter_s), float(p.slip_speed_min_mps), float(sample_time_s)]


class NoiseDraws:
    """The sensor's Gaussian draws, ``random.Random(seed).gauss(0, std)`` one per wheel per
    sample in wheel order, as :class:`brakesim.sensors.Sensors` makes them."""

    def __init__(self, p, n_wheels: int) -> None:
        import random

        self._rng = random.Random(p.seed)
        self._std = float(p.omega_noise_std_radps)
        self._n = n_wheels

    def fill(self, table) -> None:
        """The next ``len(table)`` samples' draws into ``table`` (samples x wheels)."""
        g = self._rng.gauss
        std = self._std
        for k in range(len(table)):
            table[k] = [g(0.0, std) for _ in range(self._n)]
