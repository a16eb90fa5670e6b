"""What a wheel controller may see: wheel-speed sensing, its errors, and a speed estimate.

:class:`Sensors` turns the simulator's truth into one :class:`WheelMeasurement` per wheel
per controller sample. Pure Python, deterministic for a given seed.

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
are the truth and :meth:`Sensors.measure` skips the sensor model entirely; its cost
(about 9 us for four wheels in CPython 3.11) is mostly building the four frozen records.
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple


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
        if (
            isinstance(self.encoder_teeth, bool)
            or not isinstance(self.encoder_teeth, int)
            or self.encoder_teeth < 0
        ):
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


class Sensors:
    """Wheel-speed sensing for ``n`` wheels; see the module docstring for the model.

    ``front_index[i]`` is the index of the front wheel on the same side as wheel ``i``
    (``front_index[i] == i`` for a front wheel), given here or to :meth:`measure`;
    ``Sensors()`` is the ideal sensor. ``sample_time_s`` is the controller
    period, used for the encoder window; the actual ``dt`` between calls comes from
    ``t_s``.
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
        win = params.encoder_window_s if params.encoder_window_s > 0.0 else sample_time_s
        self._window_samples = max(1, round(win / sample_time_s))
        self._pitch = 2.0 * math.pi / params.encoder_teeth if params.encoder_teeth else 0.0
        self._ideal = params.encoder_teeth == 0 and params.omega_noise_std_radps == 0.0
        self._estimated = params.speed_source == "estimated"
        self._accel_tf = params.accel_filter_s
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
        self._rng = random.Random(self.params.seed)
        self._t_prev: float | None = None
        self._angle = [0.0] * n
        self._counts: list[deque[tuple[int, float]]] = [deque() for _ in range(n)]
        self._omega_prev = [0.0] * n
        self._accel = [0.0] * n
        self._v_ref = 0.0

    def _quantise(self, i: int, angle: float, t_s: float) -> float:
        """Edge count over the last window, as a spin rate; NaN with no history yet."""
        hist = self._counts[i]
        hist.append((math.floor(angle / self._pitch), t_s))
        if len(hist) > self._window_samples + 1:
            hist.popleft()
        if len(hist) < 2:
            return math.nan
        (c0, t0), (c1, t1) = hist[0], hist[-1]
        return (c1 - c0) * self._pitch / (t1 - t0)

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
        (rad/s, positive rolling forward), rolling radius (m), true speed of the wheel
        centre along its heading (m/s), driver torque and actuator torque (N m), road-wheel
        steering angle (rad, positive left), and optionally the true wheel spin angle
        (rad) for the encoder. ``front_index`` may be given here instead of to the
        constructor (it is validated once per new sequence object).
        """
        if front_index is not None and front_index is not self._front_src:
            self._set_front_index(front_index)
        elif not self.n_wheels:
            raise ValueError(
                "front_index: expected the front wheel index of every wheel, "
                "given to Sensors() or to measure()"
            )
        p = self.params
        n = self.n_wheels
        first = self._t_prev is None
        dt = self.sample_time_s if first else t_s - self._t_prev
        self._t_prev = t_s
        if self._ideal:
            omegas = omegas_radps
        else:
            omegas = self._measured_omegas(t_s, dt, first, omegas_radps, spin_angles_rad)
        speeds = [omegas[i] * radii_m[i] for i in range(n)]
        # wheel acceleration from the measured signal
        accels = self._accel
        prev = self._omega_prev
        if first or dt <= 0.0:
            accels = [0.0] * n
        elif self._accel_tf > 0.0:
            alpha = -math.expm1(-dt / self._accel_tf)
            accels = [
                a + alpha * ((omegas[i] - prev[i]) * radii_m[i] / dt - a)
                for i, a in enumerate(accels)
            ]
        else:
            accels = [(omegas[i] - prev[i]) * radii_m[i] / dt for i in range(n)]
        self._accel = accels
        self._omega_prev = list(omegas)  # a copy: the caller may reuse its list
        # vehicle speed
        if self._estimated:
            top = max(speeds)
            if first:
                v_ref = top
            else:
                v_ref = self._v_ref
                lo = v_ref - p.estimate_decel_max_mps2 * dt
                hi = v_ref + p.estimate_accel_max_mps2 * dt
                v_ref = lo if top < lo else (hi if top > hi else top)
            if v_ref < 0.0:
                v_ref = 0.0
            self._v_ref = v_ref
            vs = [v_ref] * n
        else:
            vs = vehicle_speeds_mps
        vmin = p.slip_speed_min_mps
        slips = [(v - w) / (v if v > vmin else vmin) for v, w in zip(vs, speeds, strict=True)]
        wm = WheelMeasurement
        return tuple([
            wm(t_s, omegas[i], speeds[i], vs[i], slips[i], accels[i], driver_torques_nm[i],
               applied_torques_nm[i], steering_rad[i], omegas[f], slips[f])
            for i, f in enumerate(self.front_index)
        ])

    def _measured_omegas(
        self,
        t_s: float,
        dt: float,
        first: bool,
        omegas_radps: Sequence[float],
        spin_angles_rad: Sequence[float] | None,
    ) -> list[float]:
        """Quantised and noisy spin rates (module docstring, steps 1 and 2)."""
        n = self.n_wheels
        omegas = [0.0] * n
        rng = self._rng
        std = self.params.omega_noise_std_radps
        for i in range(n):
            w = omegas_radps[i]
            if self._pitch:
                if spin_angles_rad is not None:
                    ang = spin_angles_rad[i]
                else:
                    ang = self._angle[i] + (0.0 if first else w * dt)
                    self._angle[i] = ang
                q = self._quantise(i, ang, t_s)
                w = w if q != q else q  # NaN on the first sample: no edge history yet
            if std:
                w += rng.gauss(0.0, std)
            omegas[i] = w
        return omegas
