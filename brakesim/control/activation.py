r"""Activation and de-activation logic of a wheel controller (the FSM of Figure 3.10).

States (``ActivationFsm.state``):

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
    controller requested, frozen at the entry of this state.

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

from brakesim.control._params import require

OFF = "off"
OFF_LOW_SPEED = "off_low_speed"
ACTIVE = "active"
LOW_SPEED_HOLD = "low_speed_hold"

#: All FSM state names, in the order of Figure 3.10.
STATES: tuple[str, ...] = (OFF, OFF_LOW_SPEED, ACTIVE, LOW_SPEED_HOLD)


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

    @property
    def tb_release_rate(self) -> float:
        """The output's falling-rate limit, N m/s (``tb_rate_max`` unless set)."""
        r = self.tb_release_rate_max
        return self.tb_rate_max if r is None else r

    def __post_init__(self) -> None:
        require(0.0 < self.rho_off < 1.0, "rho_off", "a number in (0, 1)", self.rho_off)
        r = self.tb_release_rate_max
        require(r is None or (r > 0.0 and math.isfinite(r)), "tb_release_rate_max",
                "a finite number > 0 (N m/s) or null", r)
        require(
            self.rho_on > 1.0 and math.isfinite(self.rho_on),
            "rho_on",
            "a finite number > 1",
            self.rho_on,
        )
        require(0.0 < self.rho < 1.0, "rho", "a number in (0, 1)", self.rho)
        require(self.lambda2_th > 0.0, "lambda2_th", "a number > 0", self.lambda2_th)
        require(
            self.lambda1_th > self.lambda2_th,
            "lambda1_th",
            f"a number > lambda2_th = {self.lambda2_th}",
            self.lambda1_th,
        )
        require(
            self.tb_rate_max > 0.0 and math.isfinite(self.tb_rate_max),
            "tb_rate_max",
            "a finite number > 0 (N m/s)",
            self.tb_rate_max,
        )
        require(self.v_on_mps > 0.0, "v_on_mps", "a number > 0 (m/s)", self.v_on_mps)
        require(
            0.0 < self.v_stop_mps <= self.v_on_mps,
            "v_stop_mps",
            f"a number in (0, v_on_mps = {self.v_on_mps}] (m/s)",
            self.v_stop_mps,
        )
        require(self.h_v_mps > 0.0, "h_v_mps", "a number > 0 (m/s)", self.h_v_mps)
        require(self.torque_lpf_s > 0.0, "torque_lpf_s", "a number > 0 (s)", self.torque_lpf_s)
        require(
            self.tb_rate_filter_s >= 0.0,
            "tb_rate_filter_s",
            "a number >= 0 (s)",
            self.tb_rate_filter_s,
        )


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
    )

    def __init__(self, params: ActivationParams, sample_time_s: float) -> None:
        self.params = params
        self.sample_time_s = sample_time_s
        tr = params.tb_rate_filter_s
        self._alpha_rate = -math.expm1(-sample_time_s / tr) if tr > 0.0 else 1.0
        self._alpha_lpf = -math.expm1(-sample_time_s / params.torque_lpf_s)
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
                self.hold_torque_nm = p.rho * self.torque_lpf_nm
        elif state == OFF_LOW_SPEED:
            if v_mps > p.v_on_mps + p.h_v_mps:
                state = OFF
        elif state == LOW_SPEED_HOLD:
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
