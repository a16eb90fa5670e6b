r"""Activation and de-activation logic of a wheel controller (the FSM of Figure 3.10).

States (``FSM_STATE["mode"]`` indexes :data:`STATES`):

``"off"``
    Manual mode, ``v > v_on``: the driver torque passes through. The controller runs in
    tracking mode so its torque ``T_bContr`` is available for (3.19).
``"off_low_speed"``
    Manual mode at low speed (entered when ``v <= v_on``, left when ``v > v_on + h_v``;
    the hysteresis ``h_v`` stops chattering between the two manual states). The
    controller cannot be switched on here: closed-loop stability is not guaranteed at low
    speed (Section 3.6) and the slip measurement is unreliable.
``"active"``
    Automatic mode: the closed loop is in authority.
``"low_speed_hold"``
    The controller was active when ``v`` fell to ``v_on`` during a panic stop: the
    torque is held at ``T_b = rho T_bLPF``, with ``T_bLPF`` the low-pass filtered torque the
    controller requested, frozen at the entry of this state (Table 3.1's completion law).
    Two additions make it stop the car whatever the regulator was doing at the hand-over
    (a regulator caught releasing would otherwise hold a torque near zero for good):
    with ``hold_from_road``, ``T_bLPF`` is at least the torque the wheel carried
    (``T_road`` of :func:`fsm_road`, filtered like ``T_bLPF``); and while the car's
    deceleration (filtered ``-dv/dt`` of the vehicle-speed signal) is below
    ``hold_min_decel_mps2``, the held torque rises at ``hold_ramp_nmps`` towards the
    driver's demand. A wheel may lock below ``v_on``, as the regulation allows.

Transitions, evaluated once per sample in this order:

- ``off -> off_low_speed`` when ``v <= v_on``;
- ``off -> active`` when (3.19) holds:
  ``lambda > lambda1_th - (lambda1_th - lambda2_th) Tdot_b / Tdot_bMax``
  AND ``T_bDr > rho_on T_bContr`` AND ``v > v_on``, and the FSM is *armed* (below).
  ``Tdot_b`` is the rate of the brake torque the EMB applies (the braking intensity; the
  driver's torque when no applied torque is given), a backward difference low-pass
  filtered with ``tb_rate_filter_s`` and clipped to ``[0, Tdot_bMax]`` so the slip
  threshold stays between ``lambda2_th`` and ``lambda1_th``;
- ``off_low_speed -> off`` when ``v > v_on + h_v``;
- ``active -> off`` (or ``off_low_speed`` if ``v <= v_on``) when the driver releases:
  ``T_bDr < rho_off T_bContr`` or ``T_bDr <= 0``;
- ``active -> low_speed_hold`` when ``v <= v_on``;
- ``low_speed_hold -> off_low_speed`` when ``v < v_stop`` or ``T_bDr < rho_off T_bLPF``
  or ``T_bDr <= 0``.

Every transition out of ``active`` or ``low_speed_hold`` into a manual state is a
*de-activation*; the controller that owns this FSM resets its regulator there, so that the
next stop starts clean.

The ``T_bDr <= 0`` clause is an addition to the design chapter's rules: with the pedal fully
released and a controller torque of zero, ``T_bDr < rho_off T_bContr`` reads ``0 < 0`` and would
never fire.

Re-arming is the other addition: after a de-activation the FSM is disarmed until the slip
has fallen below ``lambda2_th`` (the wheel has recovered). Right after a release the slip
is still high while the EMB ramps the torque down, the freshly reset regulator asks for
less than the driver's falling demand, and (3.19) would otherwise re-activate at once and
chatter against the release rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brakesim.control._params import (
    check,
    finite_non_negative,
    finite_positive,
    in_unit_interval,
    positive,
    record_of,
)
from brakesim.core.jit import jit

OFF = "off"
OFF_LOW_SPEED = "off_low_speed"
ACTIVE = "active"
LOW_SPEED_HOLD = "low_speed_hold"

#: All FSM state names, in the order of Figure 3.10.
STATES: tuple[str, ...] = (OFF, OFF_LOW_SPEED, ACTIVE, LOW_SPEED_HOLD)
#: their indices (``FSM_STATE["mode"]``)
MODE_OFF, MODE_OFF_LOW_SPEED, MODE_ACTIVE, MODE_LOW_SPEED_HOLD = range(4)


@dataclass(frozen=True, slots=True)
class ActivationParams:
    """Parameters of the activation logic; defaults are those of Table 3.1."""

    rho_off: float = 0.9  # rho_Tb^off (< 1): release when T_bDr < rho_off T_bContr
    rho_on: float = 1.02  # rho_Tb^on (> 1): activate when T_bDr > rho_on T_bContr
    rho: float = 0.97  # (< 1): low-speed hold torque T_b = rho T_bLPF
    lambda1_th: float = 0.2  # slip activation threshold at constant driver torque
    lambda2_th: float = 0.1  # slip activation threshold at Tdot_b = tb_rate_max (hard braking)
    tb_rate_max: float = 5000.0  # Tdot_bMax, N m/s: actuator rate limit (also limits output)
    tb_release_rate_max: float | None = None  # falling-output limit, N m/s (None: tb_rate_max)
    v_on_mps: float = 2.5  # speed above which the controller may be active, m/s
    v_stop_mps: float = 0.05  # speed below which the vehicle is considered still, m/s
    h_v_mps: float = 0.5  # hysteresis on v_on between the two manual states, m/s
    torque_lpf_s: float = 0.1  # time constant of the low-pass filter giving T_bLPF, s
    tb_rate_filter_s: float = 0.01  # time constant of the filter on the brake torque rate, s
    # The wheel, for the torque balance T_road = T_b + J domega/dt that says what the road
    # carries (first cycle, friction drop, completion); the runner fills both from the model
    wheel_inertia_kgm2: float | None = None  # J, spin inertia, kg m^2 (None: no balance)
    wheel_radius_m: float | None = None  # r, rolling radius, m
    road_torque_filter_s: float = 0.005  # time constant of the filter on T_road, s
    start_from_road: bool = True  # at activation, start the regulator from T_road
    # release to T_road while the slip is above the loop's slip by drop_slip_margin and the
    # wheel decelerates faster than drop_wheel_decel_mps2 (a friction drop, a wheel losing
    # its load, the first cycle's overshoot); 0 disables
    drop_wheel_decel_mps2: float = 20.0
    drop_slip_margin: float = 0.05  # slip above the loop's slip that counts as excess
    hold_from_road: bool = True  # low_speed_hold: T_bLPF at least the torque carried
    hold_ramp_nmps: float = 1000.0  # low_speed_hold: rise while the car does not slow, N m/s
    hold_min_decel_mps2: float = 0.3  # ... i.e. while its deceleration is below this, m/s^2

    @property
    def tb_release_rate(self) -> float:
        """The output's falling-rate limit, N m/s (``tb_rate_max`` unless set)."""
        r = self.tb_release_rate_max
        return self.tb_rate_max if r is None else r

    def __post_init__(self) -> None:
        check(self, _ACTIVATION_CHECKS)


_ACTIVATION_CHECKS = (
    ("rho_off", in_unit_interval, "a number in (0, 1)"),
    ("tb_release_rate_max", lambda r, _: r is None or finite_positive(r),
     "a finite number > 0 (N m/s) or null"),
    ("rho_on", lambda v, _: v > 1.0 and math.isfinite(v), "a finite number > 1"),
    ("rho", in_unit_interval, "a number in (0, 1)"),
    ("lambda2_th", positive, "a number > 0"),
    ("lambda1_th", lambda v, p: v > p.lambda2_th,
     lambda p: f"a number > lambda2_th = {p.lambda2_th}"),
    ("tb_rate_max", finite_positive, "a finite number > 0 (N m/s)"),
    ("v_on_mps", positive, "a number > 0 (m/s)"),
    ("v_stop_mps", lambda v, p: 0.0 < v <= p.v_on_mps,
     lambda p: f"a number in (0, v_on_mps = {p.v_on_mps}] (m/s)"),
    ("h_v_mps", positive, "a number > 0 (m/s)"),
    ("torque_lpf_s", positive, "a number > 0 (s)"),
    ("tb_rate_filter_s", lambda v, _: v >= 0.0, "a number >= 0 (s)"),
    ("wheel_inertia_kgm2", lambda v, _: v is None or finite_positive(v),
     "a finite number > 0 (kg m^2) or null"),
    ("wheel_radius_m", lambda v, _: v is None or finite_positive(v),
     "a finite number > 0 (m) or null"),
    ("road_torque_filter_s", finite_non_negative, "a finite number >= 0 (s)"),
    ("drop_wheel_decel_mps2", finite_non_negative, "a finite number >= 0 (m/s^2; 0: off)"),
    ("drop_slip_margin", lambda v, _: 0.0 <= v < 1.0, "a slip in [0, 1)"),
    ("hold_ramp_nmps", finite_non_negative, "a finite number >= 0 (N m/s; 0: off)"),
    ("hold_min_decel_mps2", finite_non_negative, "a finite number >= 0 (m/s^2)"),
)


#: the FSM's constants, from :class:`ActivationParams` and the sample period ``h``
FSM_PARAMS = np.dtype([
    ("sample_time_s", np.float64),  # h, s
    ("rate_alpha", np.float64),  # 1 - exp(-h / tb_rate_filter_s) (1 without the filter)
    ("lpf_alpha", np.float64),  # 1 - exp(-h / torque_lpf_s)
    ("rho_off", np.float64),  # release when T_bDr < rho_off T_bContr
    ("rho_on", np.float64),  # activate when T_bDr > rho_on T_bContr
    ("rho", np.float64),  # low-speed hold torque rho T_bLPF
    ("lambda1_th", np.float64),  # slip threshold at constant brake torque
    ("lambda2_th", np.float64),  # slip threshold at Tdot_b = tb_rate_max
    ("tb_rate_max_nmps", np.float64),  # Tdot_bMax, N m/s
    ("v_on_mps", np.float64),  # m/s
    ("v_stop_mps", np.float64),  # m/s
    ("h_v_mps", np.float64),  # hysteresis on v_on, m/s
    ("inertia_per_radius", np.float64),  # J / r, kg m (0: no torque balance)
    ("road_alpha", np.float64),  # 1 - exp(-h / road_torque_filter_s) (1 without the filter)
    ("start_from_road", np.int64),  # 1: activation starts the regulator from T_road
    ("drop_wheel_decel_mps2", np.float64),  # 0: no release on a friction drop
    ("drop_slip_margin", np.float64),
    ("hold_from_road", np.int64),  # 1: the hold's T_bLPF is at least the torque carried
    ("hold_ramp_step_nm", np.float64),  # hold_ramp_nmps h, N m per sample
    ("hold_min_decel_mps2", np.float64),
])

#: the FSM's state
FSM_STATE = np.dtype([
    ("mode", np.int64),  # index into STATES
    ("deactivated", np.int64),  # 1 on the sample of a de-activation
    ("activated", np.int64),  # 1 on the sample of an activation
    ("torque_lpf_nm", np.float64),  # T_bLPF, N m
    ("hold_torque_nm", np.float64),  # rho T_bLPF frozen at entry of low_speed_hold, N m
    ("brake_rate_nmps", np.float64),  # filtered Tdot_b, N m/s
    ("brake_prev_nm", np.float64),  # brake torque of the previous sample, N m
    ("fresh", np.int64),  # 1 until the first sample after a reset
    ("slip_threshold", np.float64),  # current threshold of (3.19)
    ("armed", np.int64),  # 1: activation allowed (re-armed once the slip recovers)
    ("road_torque_nm", np.float64),  # T_road = T_b + J domega/dt, filtered, N m
    ("carried_lpf_nm", np.float64),  # T_road low-pass filtered while active, N m
    ("speed_prev_mps", np.float64),  # vehicle speed of the previous sample, m/s
    ("decel_mps2", np.float64),  # the vehicle's deceleration -dv/dt, filtered, m/s^2
])


def fsm_record(params: ActivationParams, sample_time_s: float) -> np.ndarray:
    """The :data:`FSM_PARAMS` record (shape ``(1,)``) of ``params`` at period ``h``."""
    tr = params.tb_rate_filter_s
    j, r = params.wheel_inertia_kgm2, params.wheel_radius_m
    tf = params.road_torque_filter_s
    return record_of(FSM_PARAMS, params, sample_time_s=sample_time_s,
                     rate_alpha=-math.expm1(-sample_time_s / tr) if tr > 0.0 else 1.0,
                     lpf_alpha=-math.expm1(-sample_time_s / params.torque_lpf_s),
                     tb_rate_max_nmps=params.tb_rate_max,
                     inertia_per_radius=j / r if j is not None and r is not None else 0.0,
                     road_alpha=-math.expm1(-sample_time_s / tf) if tf > 0.0 else 1.0,
                     start_from_road=int(params.start_from_road),
                     hold_from_road=int(params.hold_from_road),
                     hold_ramp_step_nm=params.hold_ramp_nmps * sample_time_s)


def fsm_initial_state(params: ActivationParams) -> np.ndarray:
    """The :data:`FSM_STATE` record (shape ``(1,)``) after a reset: ``off``, empty filters,
    armed, threshold ``lambda1_th``."""
    rec = np.zeros(1, FSM_STATE)
    rec[0]["mode"] = MODE_OFF
    rec[0]["fresh"] = 1
    rec[0]["armed"] = 1
    rec[0]["slip_threshold"] = params.lambda1_th
    return rec


@jit(inline=True)
def fsm_step(p, s, slip, v_mps, driver_nm, controller_nm, brake_nm):
    """Advance the FSM by one sample; returns the new mode (index into :data:`STATES`).

    ``brake_nm`` is the brake torque whose rate ``Tdot_b`` modulates the slip threshold of
    (3.19) (the EMB's applied torque); ``controller_nm`` is ``T_bContr``. The transitions
    are those of the module docstring, in its order.
    """
    if s["fresh"] != 0:
        s["brake_prev_nm"] = brake_nm
        s["torque_lpf_nm"] = driver_nm
        s["fresh"] = 0
    rate = (brake_nm - s["brake_prev_nm"]) / p["sample_time_s"]
    s["brake_prev_nm"] = brake_nm
    s["brake_rate_nmps"] += p["rate_alpha"] * (rate - s["brake_rate_nmps"])
    deactivated = False
    activated = False
    state = s["mode"]
    if s["armed"] == 0 and slip < p["lambda2_th"]:
        s["armed"] = 1
    v_on = p["v_on_mps"]
    if state == MODE_OFF:
        if v_mps <= v_on:
            state = MODE_OFF_LOW_SPEED
        else:
            r = s["brake_rate_nmps"] / p["tb_rate_max_nmps"]
            r = 0.0 if r < 0.0 else (1.0 if r > 1.0 else r)
            thr = p["lambda1_th"] - (p["lambda1_th"] - p["lambda2_th"]) * r
            s["slip_threshold"] = thr
            if s["armed"] != 0 and slip > thr and driver_nm > p["rho_on"] * controller_nm:
                state = MODE_ACTIVE
                activated = True
    elif state == MODE_ACTIVE:
        if driver_nm <= 0.0 or driver_nm < p["rho_off"] * controller_nm:
            state = MODE_OFF if v_mps > v_on else MODE_OFF_LOW_SPEED
            deactivated = True
            s["armed"] = 0
        elif v_mps <= v_on:
            state = MODE_LOW_SPEED_HOLD
            if p["hold_from_road"] != 0 and s["carried_lpf_nm"] > s["torque_lpf_nm"]:
                s["torque_lpf_nm"] = s["carried_lpf_nm"]
            s["hold_torque_nm"] = p["rho"] * s["torque_lpf_nm"]
    elif state == MODE_OFF_LOW_SPEED:
        if v_mps > v_on + p["h_v_mps"]:
            state = MODE_OFF
    elif state == MODE_LOW_SPEED_HOLD:
        if p["hold_ramp_step_nm"] > 0.0 and s["decel_mps2"] < p["hold_min_decel_mps2"]:
            # the car does not slow down: bring the torque up towards the driver's
            hold = s["hold_torque_nm"] + p["hold_ramp_step_nm"]
            s["hold_torque_nm"] = hold if hold < driver_nm else driver_nm
        if (v_mps < p["v_stop_mps"] or driver_nm <= 0.0
                or driver_nm < p["rho_off"] * s["torque_lpf_nm"]):
            state = MODE_OFF_LOW_SPEED
            deactivated = True
            s["armed"] = 0
    s["mode"] = state
    s["deactivated"] = 1 if deactivated else 0
    s["activated"] = 1 if activated else 0
    return state


@jit(inline=True)
def fsm_road(p, s, applied_nm, wheel_accel_mps2, v_mps):
    """The wheel's and the car's state this sample, before :func:`fsm_step`; returns the
    filtered road torque ``T_road``, N m.

    ``T_road = T_b + (J / r) dv_w/dt`` is the torque the road puts on the wheel (the
    spin balance ``J domega/dt = r F_x - T_b``, with the measured wheel acceleration
    ``dv_w/dt = r domega/dt``, braking < 0), low-pass filtered with
    ``road_torque_filter_s``; it is ``T_b`` without a wheel inertia. The car's deceleration
    ``-dv/dt`` of the vehicle-speed signal is filtered with ``torque_lpf_s``.
    """
    road = applied_nm + p["inertia_per_radius"] * wheel_accel_mps2
    if s["fresh"] != 0:
        s["road_torque_nm"] = road
        s["carried_lpf_nm"] = road if road > 0.0 else 0.0
        s["speed_prev_mps"] = v_mps
        s["decel_mps2"] = 0.0
    s["road_torque_nm"] += p["road_alpha"] * (road - s["road_torque_nm"])
    decel = (s["speed_prev_mps"] - v_mps) / p["sample_time_s"]
    s["speed_prev_mps"] = v_mps
    s["decel_mps2"] += p["lpf_alpha"] * (decel - s["decel_mps2"])
    return s["road_torque_nm"]


@jit(inline=True)
def fsm_observe(p, s, commanded_nm, driver_nm):
    """Update ``T_bLPF`` with the torque commanded this sample: active, a first-order
    filter ``T_bLPF += alpha (T_b - T_bLPF)``; held, frozen; manual, ``T_bLPF = T_bDr``.
    The torque carried (``T_road`` from :func:`fsm_road`, >= 0) is filtered the same way
    outside the hold."""
    state = s["mode"]
    if state == MODE_ACTIVE:
        s["torque_lpf_nm"] += p["lpf_alpha"] * (commanded_nm - s["torque_lpf_nm"])
    elif state != MODE_LOW_SPEED_HOLD:
        s["torque_lpf_nm"] = driver_nm
    if state != MODE_LOW_SPEED_HOLD:
        road = s["road_torque_nm"]
        s["carried_lpf_nm"] += p["lpf_alpha"] * ((road if road > 0.0 else 0.0)
                                                 - s["carried_lpf_nm"])
