"""What a wheel controller may see: wheel-speed sensing, its errors, and a speed estimate.

:class:`Sensors` turns the simulator's truth into one :class:`WheelMeasurement` per wheel
per controller sample, deterministic for a given seed. The law is written once, as the
compiled function :func:`measure` over the records :data:`SENSOR_PARAMS`,
:data:`SENSOR_STATE`, :data:`SENSOR_WHEEL_STATE` and an encoder edge ring (built fresh for a
run by :func:`sensor_records`); :class:`Sensors` fills those records and calls it, and the
compiled stepping loop calls it on its own copies.

Wheel spin (in this order)
--------------------------
1. *Encoder quantisation* (``encoder_teeth = N > 0``): a toothed wheel with pitch
   ``d = 2 pi / N``; the sensor counts the edges passed during the last window of
   ``encoder_window_s`` (``W`` samples; 0 = one sample period ``h``) and reports
   ``omega = d (n(theta_k) - n(theta_{k-W})) / (t_k - t_{k-W})``,
   ``n(theta) = floor(theta / d)``. The error against the mean spin over the window is
   below one tooth per window, ``|omega_meas - (theta_k - theta_{k-W}) / (W h)| < d / (W h)``
   at a constant sample period. On the very first sample (no edge history) the true rate is
   reported; until ``W`` samples exist the window is shorter. The wheel angle comes
   from the simulator (``spin_angles_rad``) or, if not given, is integrated here from the
   true spin rate with the sample times (rectangle rule). With ``N = 48`` at 1 kHz the
   resolution is 131 rad/s per single-period window, which is why a longer window (or the
   ideal sensor) is usually wanted.
2. *Noise*: zero-mean Gaussian with standard deviation ``omega_noise_std_radps`` added to
   the spin rate, from ``random.Random(seed)`` (one draw per wheel per sample, wheels in
   order), so a run is reproducible.

Derived signals
---------------
- ``wheel_speed_mps = omega_meas * r``.
- ``wheel_accel_mps2``: backward difference ``(omega_meas[k] - omega_meas[k-1]) r / dt``
  of the measured wheel speed (0 on the first sample), optionally low-pass filtered with
  ``accel_filter_s`` (first order, exact discretisation); braking gives ``< 0``.
- ``vehicle_speed_mps``: ``speed_source = "true"`` passes the simulator's speed at each
  wheel centre; ``"estimated"`` uses one reference speed for all wheels from the wheel
  speeds, the classic production-ABS estimator (e.g. Bosch Automotive Handbook,
  "reference speed")::

      v_ref[k] = min( max( max_i(omega_meas_i r_i), v_ref[k-1] - a_dec dt ),
                      v_ref[k-1] + a_acc dt )

  It follows the fastest wheel, but cannot fall faster than ``a_dec``
  (``estimate_decel_max_mps2``, a bit above what the tyres can give) nor rise faster
  than ``a_acc`` (``estimate_accel_max_mps2``). When all wheels slip it extrapolates
  with slope ``-a_dec``; it does not know the yaw rate (on a curve the outer wheels are
  faster). ``v_ref[0]`` is the fastest wheel speed of the first sample.
- ``slip = (v - omega_meas r) / max(v, slip_speed_min_mps)`` with ``v`` the speed above.
- ``front_omega_radps``, ``front_slip``: those of wheel ``front_index[i]`` (for a front
  wheel, its own).

With ``SensorParams()`` (no noise, no quantisation, true speed) the spin, speeds and slip
are the truth (the same numbers, copied).

Compiled API (what a stepping loop calls; every record is passed as ``array[0]`` or as the
per-wheel array, so that writes land in the arrays)::

    rec = sensor_records(params, sample_time_s, n_wheels)      # once per run
    measure(rec.params[0], rec.state[0], rec.wheels, rec.ring, t_s,
            truth, spin_angles_rad, noise_radps, radius_m, meas)   # at every sample

with ``truth`` a :data:`~brakesim.core.records.CONTACT_OUT` array (n,), ``spin_angles_rad``,
``noise_radps`` (this sample's draws, one row of a :class:`NoiseDraws` table) and
``radius_m`` float64 arrays (n,), and ``meas`` a
:data:`~brakesim.core.records.MEASUREMENT` array (n,) written in place.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from brakesim.core.jit import jit
from brakesim.core.records import CONTACT_OUT, MEASUREMENT

f8, i8 = np.float64, np.int64

#: the sensor's constants for a run (one row), filled by :func:`sensor_records`
SENSOR_PARAMS = np.dtype([
    ("omega_noise_std_radps", f8),  # std of the Gaussian noise on the spin rate
    ("encoder_pitch_rad", f8),  # 2 pi / teeth; 0 = no quantisation
    ("encoder_window_samples", i8),  # W >= 1: the edge-counting window, in samples
    ("speed_estimated", i8),  # 1: the reference-speed estimate, 0: the true speed
    ("estimate_decel_max_mps2", f8),  # a_dec: fastest fall of the estimate
    ("estimate_accel_max_mps2", f8),  # a_acc: fastest rise of the estimate
    ("accel_filter_s", f8),  # time constant of the wheel-acceleration filter; 0 = none
    ("slip_speed_min_mps", f8),  # v_min in the slip's denominator
    ("sample_time_s", f8),  # h: the controller period (dt of the first sample)
])

#: the sensor's state of a run (one row)
SENSOR_STATE = np.dtype([
    ("first_sample", i8),  # 1 until the first sample has been measured
    ("t_prev_s", f8),  # time of the previous sample
    ("v_ref_mps", f8),  # the reference-speed estimate
])

#: the sensor's state of one wheel (one row per wheel)
SENSOR_WHEEL_STATE = np.dtype([
    ("omega_prev_radps", f8),  # measured spin at the previous sample
    ("accel_mps2", f8),  # (filtered) wheel acceleration at the previous sample
    ("ring_length", i8),  # edge records held in this wheel's ring, <= W + 1
    ("ring_head", i8),  # index of the oldest one
    ("angle_rad", f8),  # spin angle integrated from the true rate (no simulator angle)
])

#: columns of the encoder ring ``ring[wheel, slot, :]``: edge count, time of the sample [s]
RING_COUNT, RING_TIME = 0, 1


class WheelMeasurement(NamedTuple):
    """One wheel's measured signals at one controller sample (immutable).

    A named tuple rather than a dataclass: four are built every millisecond, and a tuple
    is built three times faster.
    """

    t_s: float  # time of the sample, s
    omega_radps: float  # measured wheel spin rate (after quantisation/noise), rad/s
    wheel_speed_mps: float  # omega * rolling radius, m/s
    vehicle_speed_mps: float  # true or estimated vehicle speed at this wheel, m/s
    slip: float  # lambda = (v - omega r)/max(v, v_min), positive braking
    wheel_accel_mps2: float  # d(omega r)/dt from the measured signal (braking < 0), m/s^2
    driver_torque_nm: float  # T_bDr, the torque the driver asks on this wheel (>= 0), N m
    applied_torque_nm: float  # the actuator's torque (EMB estimate; for anti-windup), N m
    steering_rad: float  # road-wheel steering angle, positive left, rad
    front_omega_radps: float  # measured spin of the same-side front wheel (own, if front)
    front_slip: float  # slip of that front wheel


SPEED_SOURCES: tuple[str, ...] = ("true", "estimated")


@dataclass(frozen=True, slots=True)
class SensorParams:
    """Sensor model parameters; the defaults are an ideal sensor."""

    omega_noise_std_radps: float = 0.0  # std of Gaussian noise on the spin rate, rad/s
    encoder_teeth: int = 0  # teeth of the encoder wheel; 0 = no quantisation
    encoder_window_s: float = 0.0  # edge-counting window, s; 0 = one sample period
    speed_source: str = "true"  # "true" | "estimated" vehicle speed for the slip
    estimate_decel_max_mps2: float = 12.0  # a_dec: fastest fall of the speed estimate
    estimate_accel_max_mps2: float = 5.0  # a_acc: fastest rise of the speed estimate
    accel_filter_s: float = 0.0  # time constant of the wheel-acceleration filter, s
    slip_speed_min_mps: float = 0.1  # v_min in the slip's denominator, m/s
    seed: int = 0  # seed of the noise generator

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> ValueError:
            return ValueError(f"{name}: expected {expected}, got {getattr(self, name)!r}")

        if not (self.omega_noise_std_radps >= 0.0 and math.isfinite(self.omega_noise_std_radps)):
            raise bad("omega_noise_std_radps", "a finite number >= 0 (rad/s)")
        teeth = self.encoder_teeth
        if isinstance(teeth, bool) or not isinstance(teeth, int) or teeth < 0:
            raise bad("encoder_teeth", "an integer >= 0 (0 = ideal)")
        if not self.encoder_window_s >= 0.0:
            raise bad("encoder_window_s", "a number >= 0 (s)")
        if self.speed_source not in SPEED_SOURCES:
            raise bad("speed_source", "one of " + ", ".join(SPEED_SOURCES))
        for name in ("estimate_decel_max_mps2", "estimate_accel_max_mps2", "slip_speed_min_mps"):
            if not getattr(self, name) > 0.0:
                raise bad(name, "a number > 0")
        if not self.accel_filter_s >= 0.0:
            raise bad("accel_filter_s", "a number >= 0 (s)")


# ---------------------------------------------------------------------------------------
# The law (compiled; NUMBA_DISABLE_JIT=1 runs it as plain Python). Records are read and
# written as rec["field"] so that numpy's record views work too.


@jit(inline=True)
def _sample_step(p, s, t_s):
    """(first sample?, dt [s]): ``dt = h`` on the first sample, else ``t_s - t_prev``."""
    first = s["first_sample"] != 0
    dt = p["sample_time_s"] if first else t_s - s["t_prev_s"]
    return first, dt


@jit(inline=True)
def encoder_rate(p, wheel, ring, t_s, angle_rad, true_rate_radps):
    """Edge-counting spin rate of one wheel, ``d (n_k - n_{k-W}) / (t_k - t_{k-W})``.

    Pushes ``(n_k = floor(angle / d), t_s)`` into the wheel's ``ring`` (``W + 1`` slots of
    (count, time); ``wheel`` holds its length and head) and returns the rate over the
    records held, or ``true_rate_radps`` while only one is held (no edge history yet).
    """
    pitch = p["encoder_pitch_rad"]
    cap = ring.shape[0]
    n, head = wheel["ring_length"], wheel["ring_head"]
    k = (head + n) % cap
    ring[k, RING_COUNT] = math.floor(angle_rad / pitch)
    ring[k, RING_TIME] = t_s
    if n < cap:
        n += 1
        wheel["ring_length"] = n
    else:
        head = (head + 1) % cap
        wheel["ring_head"] = head
    if n < 2:
        return true_rate_radps
    last = (head + n - 1) % cap
    return (ring[last, RING_COUNT] - ring[head, RING_COUNT]) * pitch / (
        ring[last, RING_TIME] - ring[head, RING_TIME])


@jit(inline=True)
def wheel_accelerations(p, wheels, first, dt, radius_m, meas):
    """``a_k = (omega_k - omega_{k-1}) r / dt`` of the measured spin (0 on the first sample
    or when ``dt <= 0``), low-passed ``a_k = a_{k-1} + (1 - exp(-dt / tau)) (raw - a_{k-1})``
    when ``tau = accel_filter_s > 0``; into ``meas[i]["wheel_accel_mps2"]``."""
    tf = p["accel_filter_s"]
    alpha = -math.expm1(-dt / tf) if (tf > 0.0 and not first and dt > 0.0) else 0.0
    for i in range(meas.shape[0]):
        wheel = wheels[i]
        w = meas[i]["omega_radps"]
        if first or dt <= 0.0:
            acc = 0.0
        elif tf > 0.0:
            a = wheel["accel_mps2"]
            acc = a + alpha * ((w - wheel["omega_prev_radps"]) * radius_m[i] / dt - a)
        else:
            acc = (w - wheel["omega_prev_radps"]) * radius_m[i] / dt
        meas[i]["wheel_accel_mps2"] = acc
        wheel["accel_mps2"] = acc
        wheel["omega_prev_radps"] = w


@jit(inline=True)
def vehicle_speeds(p, s, first, dt, truth, meas):
    """The true wheel-centre speed, or the reference speed
    ``v_k = max(0, min(max(max_i v_wheel_i, v_{k-1} - a_dec dt), v_{k-1} + a_acc dt))``
    (``v_0`` the fastest wheel speed) for every wheel; into ``meas[i]["vehicle_speed_mps"]``."""
    nw = meas.shape[0]
    if p["speed_estimated"] != 0:
        top = meas[0]["wheel_speed_mps"]
        for i in range(1, nw):
            if meas[i]["wheel_speed_mps"] > top:
                top = meas[i]["wheel_speed_mps"]
        if first:
            v_ref = top
        else:
            v_ref = s["v_ref_mps"]
            lo = v_ref - p["estimate_decel_max_mps2"] * dt
            hi = v_ref + p["estimate_accel_max_mps2"] * dt
            v_ref = lo if top < lo else (hi if top > hi else top)
        if v_ref < 0.0:
            v_ref = 0.0
        s["v_ref_mps"] = v_ref
        for i in range(nw):
            meas[i]["vehicle_speed_mps"] = v_ref
    else:
        for i in range(nw):
            meas[i]["vehicle_speed_mps"] = truth[i]["v_long_mps"]


@jit(inline=True)
def slips(p, meas):
    """``lambda = (v - omega r) / max(v, v_min)`` of every wheel, positive braking."""
    vmin = p["slip_speed_min_mps"]
    for i in range(meas.shape[0]):
        v = meas[i]["vehicle_speed_mps"]
        meas[i]["slip"] = (v - meas[i]["wheel_speed_mps"]) / (v if v > vmin else vmin)


@jit
def measure(p, s, wheels, ring, t_s, truth, spin_angles_rad, noise_radps, radius_m, meas):
    """Every wheel's measurement at the sample at ``t_s`` [s] (the module docstring's law).

    ``p``: a :data:`SENSOR_PARAMS` record, ``s``: a :data:`SENSOR_STATE` record (pass
    ``array[0]``), ``wheels``: :data:`SENSOR_WHEEL_STATE` (n,), ``ring``: float64
    (n, W + 1, 2) encoder edge records; ``truth``: :data:`~brakesim.core.records.CONTACT_OUT`
    (n,) (true spin ``omega_radps``, wheel-centre speed ``v_long_mps``); ``spin_angles_rad``
    (true spin angles, read when ``encoder_pitch_rad > 0``), ``noise_radps`` (this sample's
    Gaussian draws, added when ``omega_noise_std_radps != 0``) and ``radius_m`` (rolling
    radii): float64 (n,). Writes ``meas``, :data:`~brakesim.core.records.MEASUREMENT` (n,),
    and advances the state.
    """
    first, dt = _sample_step(p, s, t_s)
    pitch = p["encoder_pitch_rad"]
    std = p["omega_noise_std_radps"]
    for i in range(meas.shape[0]):
        w = truth[i]["omega_radps"]
        if pitch > 0.0:
            w = encoder_rate(p, wheels[i], ring[i], t_s, spin_angles_rad[i], w)
        if std != 0.0:
            w += noise_radps[i]
        meas[i]["omega_radps"] = w
        meas[i]["wheel_speed_mps"] = w * radius_m[i]
    wheel_accelerations(p, wheels, first, dt, radius_m, meas)
    vehicle_speeds(p, s, first, dt, truth, meas)
    slips(p, meas)
    s["t_prev_s"] = t_s
    s["first_sample"] = 0


@jit
def integrate_spin_angles(p, s, wheels, t_s, truth, spin_angles_rad):
    """Spin angles from the true rates when the simulator gives none (rectangle rule):
    ``theta_k = theta_{k-1} + omega_k dt`` (``theta_0 = 0``), into ``spin_angles_rad`` (n,)
    and ``wheels[i]["angle_rad"]``. Call before :func:`measure` of the same sample."""
    first, dt = _sample_step(p, s, t_s)
    for i in range(wheels.shape[0]):
        angle = wheels[i]["angle_rad"] + (0.0 if first else truth[i]["omega_radps"] * dt)
        wheels[i]["angle_rad"] = angle
        spin_angles_rad[i] = angle


# ---------------------------------------------------------------------------------------
# Python side: the records of a run, the noise draws, the friendly class


@dataclass(frozen=True, slots=True)
class SensorRecords:
    """The sensor's records of one run (arrays; pass ``params[0]`` and ``state[0]``)."""

    params: np.ndarray  # SENSOR_PARAMS (1,)
    state: np.ndarray  # SENSOR_STATE (1,)
    wheels: np.ndarray  # SENSOR_WHEEL_STATE (n,)
    ring: np.ndarray  # float64 (n, W + 1, 2): encoder (edge count, time) records


def sensor_records(params: SensorParams, sample_time_s: float, n_wheels: int) -> SensorRecords:
    """The records of a run about to start: ``params`` packed for the controller period
    ``sample_time_s`` [s] (window ``W = max(1, round(window / h))``, 0 meaning one
    period), no history."""
    window_s = params.encoder_window_s if params.encoder_window_s > 0.0 else sample_time_s
    window = max(1, round(window_s / sample_time_s))
    p = np.zeros(1, dtype=SENSOR_PARAMS)
    p[0] = (float(params.omega_noise_std_radps),
            2.0 * math.pi / params.encoder_teeth if params.encoder_teeth else 0.0,
            window, 1 if params.speed_source == "estimated" else 0,
            float(params.estimate_decel_max_mps2), float(params.estimate_accel_max_mps2),
            float(params.accel_filter_s), float(params.slip_speed_min_mps),
            float(sample_time_s))
    state = np.zeros(1, dtype=SENSOR_STATE)
    state[0]["first_sample"] = 1
    return SensorRecords(p, state, np.zeros(n_wheels, dtype=SENSOR_WHEEL_STATE),
                         np.zeros((n_wheels, window + 1, 2)))


class NoiseDraws:
    """The sensor's Gaussian draws, ``random.Random(seed).gauss(0, std)`` one per wheel per
    sample in wheel order (the sequence :class:`Sensors` adds)."""

    def __init__(self, p: SensorParams, n_wheels: int) -> None:
        self._rng = random.Random(p.seed)
        self._std = float(p.omega_noise_std_radps)
        self._n = n_wheels

    def fill(self, table) -> None:
        """The next ``len(table)`` samples' draws into ``table`` (samples x wheels)."""
        g = self._rng.gauss
        std = self._std
        for k in range(len(table)):
            table[k] = [g(0.0, std) for _ in range(self._n)]


class Sensors:
    """Wheel-speed sensing for ``n`` wheels; see the module docstring for the model.

    ``front_index[i]`` is the index of the front wheel on the same side as wheel ``i``
    (``front_index[i] == i`` for a front wheel), given here or to :meth:`measure`;
    ``Sensors()`` is the ideal sensor. ``sample_time_s`` is the controller
    period, used for the encoder window; the actual ``dt`` between calls comes from
    ``t_s``. The measurement is :func:`measure` on this object's own records.
    """

    def __init__(
        self,
        params: SensorParams | None = None,
        front_index: Sequence[int] | None = None,
        *,
        sample_time_s: float = 0.001,
    ) -> None:
        if params is None:
            params = SensorParams()
        if not sample_time_s > 0.0:
            raise ValueError(f"sample_time_s: expected a number > 0 (s), got {sample_time_s!r}")
        self.params = params
        self.sample_time_s = sample_time_s
        self.front_index: tuple[int, ...] = ()
        self.n_wheels = 0
        self._front_src: object = None
        if front_index is not None:
            self._set_front_index(front_index)
        self.reset()

    def _set_front_index(self, front_index: Sequence[int]) -> None:
        n = len(front_index)
        for i, f in enumerate(front_index):
            if not 0 <= f < n:
                raise ValueError(
                    f"front_index[{i}]: expected a wheel index in 0..{n - 1}, got {f!r}"
                )
        self.front_index = tuple(int(f) for f in front_index)
        self._front_src = front_index
        if n != self.n_wheels:
            self.n_wheels = n
            self.reset()

    def reset(self) -> None:
        """Forget the history (angles, filters, speed estimate) and re-seed the noise."""
        n = self.n_wheels
        self.records = sensor_records(self.params, self.sample_time_s, n)
        self._draws = NoiseDraws(self.params, n)
        self._noise = np.zeros((1, n))
        self._truth = np.zeros(n, dtype=CONTACT_OUT)
        self._angles = np.zeros(n)
        self._radii = np.zeros(n)
        self._meas = np.zeros(n, dtype=MEASUREMENT)

    def measure(
        self,
        t_s: float,
        omegas_radps: Sequence[float],
        radii_m: Sequence[float],
        vehicle_speeds_mps: Sequence[float],
        driver_torques_nm: Sequence[float],
        applied_torques_nm: Sequence[float],
        steering_rad: Sequence[float],
        spin_angles_rad: Sequence[float] | None = None,
        front_index: Sequence[int] | None = None,
    ) -> tuple[WheelMeasurement, ...]:
        """Measurements of every wheel at time ``t_s`` from the simulator's truth.

        All sequences are per wheel, in the order of ``front_index``: true spin rate
        (rad/s, positive rolling forward), rolling radius (m, may differ per wheel), true
        speed of the wheel centre along its heading (m/s), driver torque and actuator
        torque (N m), road-wheel steering angle (rad, positive left), and optionally the
        true wheel spin angle (rad) for the encoder (integrated from the spin rate when
        not given). ``front_index`` may be given here instead of to the constructor (it
        is validated once per new sequence object).
        """
        if front_index is not None and front_index is not self._front_src:
            self._set_front_index(front_index)
        elif not self.n_wheels:
            raise ValueError(
                "front_index: expected the front wheel index of every wheel, "
                "given to Sensors() or to measure()"
            )
        rec = self.records
        p, s = rec.params[0], rec.state[0]
        truth = self._truth
        truth["omega_radps"] = omegas_radps
        truth["v_long_mps"] = vehicle_speeds_mps
        self._radii[:] = radii_m
        t_s = float(t_s)
        if self.params.encoder_teeth:
            if spin_angles_rad is None:
                integrate_spin_angles(p, s, rec.wheels, t_s, truth, self._angles)
            else:
                self._angles[:] = spin_angles_rad
        if self.params.omega_noise_std_radps:
            self._draws.fill(self._noise)
        measure(p, s, rec.wheels, rec.ring, t_s, truth, self._angles, self._noise[0],
                self._radii, self._meas)
        rows = self._meas.tolist()  # (omega, wheel speed, vehicle speed, slip, accel)
        wm = WheelMeasurement
        return tuple([
            wm(t_s, *rows[i], driver_torques_nm[i], applied_torques_nm[i], steering_rad[i],
               rows[f][0], rows[f][3])
            for i, f in enumerate(self.front_index)
        ])
