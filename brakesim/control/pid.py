r"""The wheel-slip PID of (3.11), discretised exactly, with anti-windup and bumpless transfer.

Continuous law
--------------
With the error ``e = y_set - y`` (set-point minus measured regulated variable), the
controller torque is ``u = R(s) e`` with

.. math::

    R(s) = K \frac{(\tau_1 s + 1)(\tau_2 s + 1)}{s (T s + 1)}            \qquad (3.11)

Sign: every plant brakesim regulates this way has a *positive* gain from brake torque to
the regulated variable (more torque gives more slip, more wheel deceleration, a larger
``omega_f - omega_r`` at a rear wheel). With ``e = y_set - y`` the torque therefore *falls*
when the measured variable is above its set-point (slip too high -> release), which is the
unitary negative feedback of Figure 3.2.

Special cases (``PidParams``):

- ``filter_s = 0`` and one of ``tau1_s``, ``tau2_s`` zero: PI, ``K (tau s + 1) / s``
  (``tau = tau1 + tau2``), i.e. ``Kp = K tau``, ``Ki = K`` as in (3.7);
  both zero: pure integral ``K / s`` (3.5).
- ``integral = False``: the ``1/s`` is removed, ``R(s) = K (tau s + 1)/(T s + 1)`` (one tau at
  most); with ``tau = T = 0`` this is the proportional controller ``K`` of Figure 3.2. A
  constant bias state (no integration) then carries the bumpless-transfer offset.

Partial fractions give the parallel form used in the code,
``u = D e + x_i + B x_f`` with ``dx_i/dt = Ki e`` and ``T dx_f/dt = -x_f + e``:

===========================  ======================  ==========================  ======
case                         D                       B                           Ki
===========================  ======================  ==========================  ======
integral, T > 0              K tau1 tau2 / T         -K (T - tau1)(T - tau2) / T   K
integral, T = 0              K (tau1 + tau2)         0                            K
no integral, T > 0           K tau / T               K (1 - tau / T)              0
no integral, T = 0           K                       0                            0
===========================  ======================  ==========================  ======

Gain scheduled with speed
-------------------------
The slip plant's gain is ``r / (J v)`` (3.2): with a fixed ``K`` the loop's crossover climbs
as the car slows until the delay destabilises it. With ``schedule_ref_speed_mps = v_ref``
the gain follows the vehicle speed ``v`` the controller is given,
``K(v) = K max(v, v_min) / v_ref``: every term of the parallel form scales with ``K``, so
the law is ``u = g(v) (D e + B x_f) + x_i`` and ``dx_i/dt = g(v) Ki e`` with
``g(v) = K(v) / K``. The integral carries torque, not error, so a change of ``g`` moves no
torque (no bump as the car slows); at a constant speed the law is exactly (3.11) with the
gain ``K(v)``.

Discrete law (sample period ``h``)
----------------------------------
The state-space realisation is discretised *exactly* for a zero-order-held error (the
"step-invariant" or ZOH equivalent, what ``scipy.signal.cont2discrete(..., "zoh")`` gives):
the discrete step response equals the continuous one at every sample instant. With
``a = exp(-h / T)`` (``a = 0`` when ``T = 0``, the filter state is then unused) and
``beta = 1 - exp(-h / T_t)`` for the tracking time constant ``T_t`` (``beta = 0`` when
``T_t = 0``), the controller computes, at sample ``k``::

    u[k]       = D e[k] + x_i[k] + B x_f[k]                       (controller torque)
    x_i[k+1]   = x_i[k] + h Ki e[k] + beta (u_a[k] - u[k])        (integral + back-calculation)
    x_f[k+1]   = a x_f[k] + (1 - a) e[k]                          (derivative filter)

where ``u_a[k]`` is the torque actually applied at sample ``k`` (after the driver cap, the
saturation at zero and the rate limit, or the actuator's measured torque, see
``PidParams.track_measured_torque``). In linear operation ``u_a = u`` and the
back-calculation term vanishes, so the law is exactly (3.11) discretised.

Anti-windup and manual mode (Figure 3.9)
----------------------------------------
The back-calculation term is the Figure 3.9 structure: the integral state is driven by the
applied torque, so it cannot wind up while the output is limited. With
``T_t = tau1 + tau2`` it reproduces the classical "automatic reset" PI in which the integral
is a first-order filter of the applied torque in positive feedback. In manual mode the
applied torque is the driver's, so the integral tracks it and, for a constant error, the
controller torque settles at ``T_bDr + Ki T_t e``: above the driver torque when the slip is
below its set-point, below it when the slip is too high. This is the ``T_bContr`` that
the activation logic (3.19) compares with ``T_bDr``. The exact bumpless switch itself is
done by :func:`pid_set_output` at the activation sample: the filter state is set to the
current error and the integral state so that the output equals the torque being applied.

Setting ``tracking_s = 0`` disables the back-calculation (a plain PID that winds up); it
exists to show the difference.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from brakesim.control._params import check, finite_non_negative, finite_positive, require
from brakesim.core.jit import jit


@dataclass(frozen=True, slots=True)
class PidParams:
    """Tuning of the PID (3.11). Units of ``gain`` depend on the regulated variable.

    With integral action ``gain`` is N m per second per unit of error (per unit slip for
    slip control, per rad/s for relative slip, per unit normalised deceleration ``eta``);
    without it, N m per unit of error.
    """

    gain: float = 12000.0  # K; N m/s per unit error (integral) or N m per unit error
    tau1_s: float = 0.05  # tau_1, first zero's time constant, s (>= 0)
    tau2_s: float = 0.05  # tau_2, second zero's time constant, s (>= 0)
    filter_s: float = 0.002  # T, derivative filter pole time constant, s (>= 0)
    integral: bool = True  # keep the 1/s of (3.11); False gives P / lead controllers
    tracking_s: float = 0.1  # T_t, back-calculation time constant, s; 0 disables anti-windup
    track_measured_torque: bool = False  # back-calculate with the EMB's measured torque
    # Gain scheduled with the vehicle speed v (see the module docstring): 0 keeps K fixed;
    # > 0 makes ``gain`` the K at this speed and K(v) = gain max(v, v_min) / v_ref, m/s
    schedule_ref_speed_mps: float = 0.0
    schedule_min_speed_mps: float = 2.5  # v_min: the schedule's floor, m/s (> 0)

    def __post_init__(self) -> None:
        check(self, (("gain", finite_positive, "a finite number > 0"),
                     *((name, finite_non_negative, "a finite number >= 0 (s)")
                       for name in ("tau1_s", "tau2_s", "filter_s", "tracking_s")),
                     ("schedule_ref_speed_mps", finite_non_negative,
                      "a finite number >= 0 (m/s; 0: fixed gain)"),
                     ("schedule_min_speed_mps", finite_positive, "a finite number > 0 (m/s)")))
        if self.filter_s == 0.0 and self.integral:
            require(
                self.tau1_s * self.tau2_s == 0.0,
                "tau2_s",
                "0 when filter_s = 0 (two zeros need the filter pole to be proper)",
                self.tau2_s,
            )
        if not self.integral:
            if self.filter_s == 0.0:
                require(
                    self.tau1_s == 0.0 and self.tau2_s == 0.0,
                    "tau1_s",
                    "0 (with integral = false and filter_s = 0 only P is proper)",
                    (self.tau1_s, self.tau2_s),
                )
            else:
                require(
                    self.tau1_s * self.tau2_s == 0.0,
                    "tau2_s",
                    "0 (with integral = false at most one zero is proper)",
                    self.tau2_s,
                )

    @property
    def scheduled(self) -> bool:
        """Whether the gain follows the vehicle speed."""
        return self.schedule_ref_speed_mps > 0.0

    def gain_scale(self, v_mps: float) -> float:
        """``K(v) / gain``: ``max(v, v_min) / v_ref`` when scheduled, else 1."""
        return schedule_scale(float(v_mps), self.inv_ref_speed, self.schedule_min_speed_mps)

    @property
    def inv_ref_speed(self) -> float:
        """``1 / v_ref``, s/m (0 without a schedule)."""
        return 1.0 / self.schedule_ref_speed_mps if self.scheduled else 0.0

    def gain_at(self, v_mps: float) -> float:
        """The gain K(v) at the vehicle speed ``v_mps``, in the units of ``gain``."""
        return self.gain * self.gain_scale(v_mps)

    def at_speed(self, v_mps: float) -> PidParams:
        """The fixed-gain tuning the schedule gives at ``v_mps`` (for linear analysis)."""
        return dataclasses.replace(self, gain=self.gain_at(v_mps), schedule_ref_speed_mps=0.0)

    def parallel_form(self) -> tuple[float, float, float]:
        """``(D, B, Ki)`` of ``R(s) = D + Ki/s + B/(T s + 1)`` (see the module docstring)."""
        k, t1, t2, tf = self.gain, self.tau1_s, self.tau2_s, self.filter_s
        if self.integral:
            if tf > 0.0:
                return k * t1 * t2 / tf, -k * (tf - t1) * (tf - t2) / tf, k
            return k * (t1 + t2), 0.0, k
        if tf > 0.0:
            tau = t1 + t2
            return k * tau / tf, k * (1.0 - tau / tf), 0.0
        return k, 0.0, 0.0


#: Shipped tunings, by name. ``seed_3_17`` is (3.17): 12000 (1 + s/20)^2 / (s (1 + s/500)),
#: designed for slip on the front wheel with a 70 rad/s, 10 ms EMB.
PID_TUNINGS: dict[str, PidParams] = {
    "seed_3_17": PidParams(
        gain=12000.0, tau1_s=1.0 / 20.0, tau2_s=1.0 / 20.0, filter_s=1.0 / 500.0
    ),
    # The zeros and pole of (3.17) with twice its gain: retuned on the full car, whose
    # r / J = 0.344 / 1.7 = 0.2 m/(kg m^2) is two thirds of the chapter's 0.3 and whose rear
    # axle loses load fast under pitch; on the shipped ABS scenarios it raises dry-asphalt
    # adhesion utilisation from 0.965 to 0.993 and keeps the outer front wheel rolling when
    # braking in a turn (compare with `brakesim compare ... --set control.params.pid=...`).
    "car_24k": PidParams(
        gain=24000.0, tau1_s=1.0 / 20.0, tau2_s=1.0 / 20.0, filter_s=1.0 / 500.0
    ),
    # car_24k's zeros and pole with its gain following the speed: K(v) = 24000 v / 15 m/s
    # (1600 N m/s per unit slip per m/s), floored at 2.5 m/s. The slip plant's gain is
    # r / (J v) (3.2): a fixed K that holds the peak at 25 m/s makes the loop's crossover
    # climb as the car slows until the delay destabilises it (car_24k rings below about
    # 10 m/s on the shipped stops); K proportional to v keeps K r / (J v), and with it the
    # crossover and the phase margin, where they were designed
    # (scenarios/designs/full_car_scheduled.yaml; README: design analysis). 24000 at 15 m/s is where
    # car_24k held its set-point best on the shipped stops.
    "car_scheduled": PidParams(
        gain=24000.0, tau1_s=1.0 / 20.0, tau2_s=1.0 / 20.0, filter_s=1.0 / 500.0,
        schedule_ref_speed_mps=15.0, schedule_min_speed_mps=2.5,
    ),
    # (3.17) rescaled for omega_f - omega_r by (3.28), r / v = 0.3 m / 25 m/s: a starting
    # point for relative slip control, N m/s per rad/s.
    "relative_slip_default": PidParams(
        gain=144.0, tau1_s=1.0 / 20.0, tau2_s=1.0 / 20.0, filter_s=1.0 / 500.0
    ),
    # PI on the normalised wheel deceleration eta (Section 3.3): Kp = 20 N m, Ki = 400 N m/s
    # per unit eta. The plant has a direct feedthrough r / (J g) ~ 0.025 per N m.
    "deceleration_pi": PidParams(
        gain=400.0, tau1_s=0.05, tau2_s=0.0, filter_s=0.0, tracking_s=0.05
    ),
}


#: the PID's constants, from :meth:`PidParams` and the sample period ``h``
PID_PARAMS = np.dtype([
    ("direct_gain", np.float64),  # D, N m per unit error
    ("filter_gain", np.float64),  # B, N m per unit of the filter state
    ("integral_step", np.float64),  # Ki h, N m per unit error per sample
    ("filter_pole", np.float64),  # a = exp(-h / T) (0 when T = 0)
    ("tracking_step", np.float64),  # beta = 1 - exp(-h / T_t) (0 when T_t = 0)
    ("track_measured", np.int64),  # 1: back-calculate with the EMB's measured torque
    ("schedule_inv_speed", np.float64),  # 1 / v_ref, s/m (0: fixed gain)
    ("schedule_min_speed", np.float64),  # v_min, m/s
])

#: the PID's state at sample k
PID_STATE = np.dtype([
    ("integral_nm", np.float64),  # x_i, integral (or bias) state, N m
    ("filter_state", np.float64),  # x_f, derivative-filter state, units of the error
    ("error", np.float64),  # e[k] of the last output, units of the regulated variable
    ("output_nm", np.float64),  # u[k], the last controller torque, N m
    ("gain_scale", np.float64),  # K(v) / K of the last output (1 without a schedule)
])


def pid_record(params: PidParams, sample_time_s: float) -> np.ndarray:
    """The :data:`PID_PARAMS` record (shape ``(1,)``) of ``params`` at period ``h``."""
    require(
        sample_time_s > 0.0 and math.isfinite(sample_time_s),
        "sample_time_s",
        "a finite number > 0 (s)",
        sample_time_s,
    )
    rec = np.zeros(1, PID_PARAMS)
    d, b, ki = params.parallel_form()
    tt = params.tracking_s
    rec[0] = (
        d,
        b,
        ki * sample_time_s,
        math.exp(-sample_time_s / params.filter_s) if params.filter_s > 0 else 0.0,
        -math.expm1(-sample_time_s / tt) if tt > 0.0 else 0.0,
        1 if params.track_measured_torque else 0,
        params.inv_ref_speed,
        params.schedule_min_speed_mps,
    )
    return rec


@jit(inline=True)
def pid_reset(s, bias_nm: float) -> None:
    """Forget the past: ``x_i = u = bias_nm``, ``x_f = e = 0`` (zero error history)."""
    s["integral_nm"] = bias_nm
    s["filter_state"] = 0.0
    s["error"] = 0.0
    s["output_nm"] = bias_nm
    s["gain_scale"] = 1.0


@jit(inline=True)
def schedule_scale(v_mps: float, inv_ref_speed: float, min_speed_mps: float) -> float:
    """The gain schedule, ``K(v) / K = max(v, v_min) / v_ref`` (``inv_ref_speed = 1 /
    v_ref``, s/m; 0: a fixed gain, 1). The one law: the compiled PID, :class:`PidParams`
    and the linear analysis all call it."""
    if inv_ref_speed == 0.0:
        return 1.0
    return (v_mps if v_mps > min_speed_mps else min_speed_mps) * inv_ref_speed


@jit(inline=True)
def pid_gain_scale(p, v_mps: float) -> float:
    """``K(v) / K`` of the :data:`PID_PARAMS` record ``p`` (:func:`schedule_scale`)."""
    return schedule_scale(v_mps, p["schedule_inv_speed"], p["schedule_min_speed"])


@jit(inline=True)
def pid_output(p, s, e: float, v_mps: float) -> float:
    """Controller torque ``u[k] = g(v) D e[k] + x_i[k] + g(v) B x_f[k]`` for the error ``e[k]``
    at the vehicle speed ``v_mps`` (``g = K(v)/K``, 1 without a schedule)."""
    g = pid_gain_scale(p, v_mps)
    s["gain_scale"] = g
    s["error"] = e
    # in the order of the fixed-gain law (g = 1 multiplies exactly)
    u = g * p["direct_gain"] * e + s["integral_nm"] + g * p["filter_gain"] * s["filter_state"]
    s["output_nm"] = u
    return u


@jit(inline=True)
def pid_set_output(p, s, u_nm: float) -> None:
    """Bumpless transfer: ``x_f = e[k]``, ``x_i = u_nm - g (D + B) e[k]``, so that the output
    is ``u_nm`` now and no derivative transient follows (as if the error had always been
    ``e[k]``)."""
    e = s["error"]
    s["filter_state"] = e
    s["integral_nm"] = u_nm - s["gain_scale"] * (p["direct_gain"] + p["filter_gain"]) * e
    s["output_nm"] = u_nm


@jit(inline=True)
def pid_set_integral(p, s, x_i_nm: float) -> None:
    """Restart from a torque: ``x_i = x_i_nm``, ``x_f = e[k]`` (no derivative transient); the
    output is ``x_i_nm + g (D + B) e[k]`` now and ``x_i_nm`` once the error is back to 0."""
    e = s["error"]
    s["filter_state"] = e
    s["integral_nm"] = x_i_nm
    s["output_nm"] = x_i_nm + s["gain_scale"] * (p["direct_gain"] + p["filter_gain"]) * e


@jit(inline=True)
def pid_advance(p, s, applied_nm: float) -> None:
    """State update to ``k + 1`` given the torque ``u_a[k]`` actually applied, N m:
    ``x_i += g Ki h e + beta (u_a - u)``, ``x_f = a x_f + (1 - a) e``."""
    e = s["error"]
    s["integral_nm"] += s["gain_scale"] * p["integral_step"] * e + p["tracking_step"] * (
        applied_nm - s["output_nm"])
    s["filter_state"] = p["filter_pole"] * s["filter_state"] + (1.0 - p["filter_pole"]) * e
