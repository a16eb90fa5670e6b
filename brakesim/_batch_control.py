"""The compiled controllers: parameter and state layout.

:func:`brakesim._batch_numba.feedback_update` is
:func:`brakesim.control._feedback.feedback_step` (the PID (3.11) inside the activation FSM
of Figure 3.10, re-arming included) written out for one wheel on rows of float arrays, with
the same floating-point operations in the same order, so that it reproduces the record
kernels of the controllers bit for bit:
:class:`~brakesim.control.slip.SlipPidController` (``slip_pid``),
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
    sensor's constants are in :func:`sensor_row`), read from its PARAMS record
    (``c.params_array``, see :mod:`brakesim.control.registry`)."""
    if c is None:
        return [0.0] * N_PARAMS
    check(c)
    kind = KINDS[type(c)]
    rec = c.params_array[0]
    row = dict.fromkeys(PARAMS, 0.0)
    if kind == KIND_RULE:
        row.update({
            "has": 1.0, "kind": kind, "h": rec["sample_time_s"],
            "rb_a_dec": rec["accel_low_g"], "rb_a_acc": rec["accel_threshold_g"],
            "rb_a_high": rec["accel_high_g"], "rb_slip": rec["slip_threshold"],
            "rb_dump": rec["dump_step_nm"], "rb_build": rec["build_step_nm"],
            "rb_stage": rec["stage_step_nm"], "rb_stage_s": rec["stage_period_s"],
            "rb_timeout_s": rec["reaccel_timeout_s"], "rb_v_min": rec["v_min_mps"]})
        return [float(row[k]) for k in PARAMS]
    pid, fsm = rec["pid"], rec["fsm"]
    names = rec.dtype.names
    row.update({
        "has": 1.0, "sp": rec["setpoint"] if "setpoint" in names else 0.0,
        "k": rec["curve_gain_per_rad"] if "curve_gain_per_rad" in names else 0.0,
        "floor": rec["curve_floor"] if "curve_floor" in names else 0.0,
        "d": pid["direct_gain"], "b": pid["filter_gain"], "ki_h": pid["integral_step"],
        "a": pid["filter_pole"], "beta": pid["tracking_step"],
        "track": 1.0 if pid["track_measured"] else 0.0, "du": rec["rise_step_nm"],
        "h": fsm["sample_time_s"], "alpha_rate": fsm["rate_alpha"],
        "alpha_lpf": fsm["lpf_alpha"], "rho_off": fsm["rho_off"], "rho_on": fsm["rho_on"],
        "rho": fsm["rho"], "l1": fsm["lambda1_th"], "l2": fsm["lambda2_th"],
        "tb_rate_max": fsm["tb_rate_max_nmps"], "v_on": fsm["v_on_mps"],
        "v_stop": fsm["v_stop_mps"], "h_v": fsm["h_v_mps"],
        "du_down": rec["release_step_nm"], "kind": kind,
    })
    return [float(row[k]) for k in PARAMS]


def reset_state(c) -> list[float]:
    """The ``cst`` row of a controller just reset (from ``c.initial_state()`` and
    ``c.initial_telemetry()``)."""
    row = dict.fromkeys(STATE, 0.0)
    row["ffresh"] = row["armed"] = row["fresh"] = row["s_first"] = 1.0
    if isinstance(c, RuleBasedController):
        row["fsm"] = float(RULE_BASE)  # phase "off"
        row["setpoint"] = float(c.initial_telemetry()[2])
    elif c is not None:
        row["thr"] = float(c.initial_state()[0]["fsm"]["slip_threshold"])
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
