"""Plain-Python oracle of the sensor model of :mod:`brakesim.sensors`.

The implementation ``brakesim.sensors.Sensors.measure`` had before the law was compiled
(deques of edge counts, lists, ``random.Random`` draws inline), kept as an independent
reference for ``tests/test_sensors.py``. Same constructor and ``measure``/``reset`` as
:class:`brakesim.sensors.Sensors`; the parameters and the returned
:class:`~brakesim.sensors.WheelMeasurement` are the package's (data, not law).
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Sequence

from brakesim.sensors import SensorParams, WheelMeasurement


class OracleSensors:
    """Wheel-speed sensing for ``n`` wheels, plain Python (``brakesim.sensors``' law).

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
