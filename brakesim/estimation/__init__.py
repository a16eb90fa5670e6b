"""The vehicle-speed estimators: the speed a wheel's slip is computed against.

A controller sees wheel speeds, not the car's speed; the estimator gives each wheel the
speed of its centre along its heading (``MEASUREMENT["vehicle_speed_mps"]``), and reports
the estimate (:data:`~brakesim.core.records.ESTIMATE`) and each wheel's part in it
(:data:`~brakesim.core.records.ESTIMATE_WHEEL`). One module per source:

============== ============================================================ ==============
source         what it is                                                   module
============== ============================================================ ==============
``true``       the simulator's own wheel-centre speeds                      ``true``
``reference``  production ABS's slope-limited fastest wheel (alias          ``reference``
               ``estimated``)
``kalman``     accelerometer (attitude-corrected, with the lateral speed)   ``kalman``
               and its bias, updated by the wheels that can be free
               rolling, optionally re-anchored on a rear wheel
============== ============================================================ ==============

Compiled API (the stepping loop calls it at a sample after the wheels are measured, before
the slip)::

    rec = estimator_records(source, decel_max_mps2=..., accel_max_mps2=...,
                            kalman=KalmanParams(), sample_time_s=h,
                            wheel_x_m=..., wheel_y_m=..., rear=...)     # once per run
    estimate(rec.params[0], rec.state[0], rec.wheels, first, dt_s, truth, meas, imu,
             inputs, telemetry, est, est_wheels)                        # at every sample

``first``: the first sample (no history); ``dt_s``: time since the previous sample, s;
``truth``: :data:`~brakesim.core.records.CONTACT_OUT` (n,) (read by ``true`` only);
``meas``: :data:`~brakesim.core.records.MEASUREMENT` (n,) with the wheel speeds and
accelerations measured, ``vehicle_speed_mps`` written; ``imu``:
:data:`~brakesim.core.records.IMU_MEASUREMENT` (1,); ``inputs``:
:data:`~brakesim.core.records.CONTROL_INPUT` (n,); ``telemetry``:
:data:`~brakesim.core.records.TELEMETRY` (n,) of the previous sample; ``est`` (1,) and
``est_wheels`` (n,) written. ``est_wheels[i]["torque_cap"]`` is the factor the loop puts on
wheel ``i``'s demand at this sample (1 but for a ``kalman`` re-anchoring).

The records follow :mod:`brakesim.control.registry`: :data:`ESTIMATOR_PARAMS` and
:data:`ESTIMATOR_STATE` hold one field per source that has constants or state, and
``ESTIMATOR_PARAMS["code"]`` (:data:`CODES`) says which one runs. :class:`Estimator` fills
the same records and calls the same kernel from Python.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from brakesim.core.jit import drop_if_changed, jit

#: the source files :func:`estimate` embeds ("brakesim/..." paths): a compiled caller of it
#: passes them to ``brakesim.core.jit.drop_if_changed``
SOURCES: tuple[str, ...] = tuple(
    f"brakesim/estimation/{name}.py"
    for name in ("geometry", "true", "reference", "kalman", "__init__"))

drop_if_changed(__file__, SOURCES[:-1])

from brakesim.core.records import (  # noqa: E402
    CONTACT_OUT,
    CONTROL_INPUT,
    ESTIMATE,
    ESTIMATE_WHEEL,
    IMU_MEASUREMENT,
    TELEMETRY,
)
from brakesim.estimation import kalman as _kalman  # noqa: E402
from brakesim.estimation import reference as _reference  # noqa: E402
from brakesim.estimation import true as _true  # noqa: E402
from brakesim.estimation.kalman import KalmanParams  # noqa: E402

__all__ = ["CODES", "ESTIMATOR_PARAMS", "ESTIMATOR_STATE", "ESTIMATOR_WHEEL", "KALMAN",
           "REFERENCE", "SOURCES", "SPEED_SOURCES", "TRUE", "Estimator", "EstimatorRecords",
           "KalmanParams", "estimate", "estimator_records"]

f8, i8 = np.float64, np.int64

#: the speed sources a run may use (``estimated`` is ``reference``)
SPEED_SOURCES: tuple[str, ...] = ("true", "reference", "estimated", "kalman")
#: the code of each source's law
TRUE, REFERENCE, KALMAN = 0, 1, 2
#: source name -> code
CODES: dict[str, int] = {"true": TRUE, "reference": REFERENCE, "estimated": REFERENCE,
                         "kalman": KALMAN}

#: the estimator's constants of a run (only the fields of its code's source are read)
ESTIMATOR_PARAMS = np.dtype([
    ("code", i8),  # CODES of the source
    ("sample_time_s", f8),  # the controller period h
    ("reference", _reference.PARAMS),
    ("kalman", _kalman.PARAMS),
])
#: the estimator's state of a run
ESTIMATOR_STATE = np.dtype([
    ("true", _true.STATE),
    ("reference", _reference.STATE),
    ("kalman", _kalman.STATE),
])
#: one wheel's constants and state
ESTIMATOR_WHEEL = np.dtype([
    ("x_m", f8), ("y_m", f8),  # wheel centre from the reference point, chassis x fwd, y left
    ("rear", i8),  # 1 for a rear wheel (kalman anchors on those)
    ("kalman", _kalman.WHEEL),
])


@jit
def estimate(p, s, wheels, first, dt_s, truth, meas, imu, inputs, telemetry, est,
             est_wheels):
    """One sample of the source ``p["code"]`` (see the module docstring for the
    arguments); writes ``meas[i]["vehicle_speed_mps"]``, ``est[0]`` and ``est_wheels``."""
    code = p["code"]
    if code == KALMAN:
        _kalman.estimate(p["kalman"], s["kalman"], wheels, first, dt_s, meas, imu[0], inputs,
                        telemetry, est[0], est_wheels)
    elif code == REFERENCE:
        _reference.estimate(p["reference"], s["reference"], wheels, first, dt_s, meas, imu[0],
                           inputs, est[0], est_wheels)
    else:
        _true.estimate(s["true"], wheels, first, dt_s, truth, meas, imu[0], inputs, est[0],
                      est_wheels)


@dataclass(frozen=True, slots=True)
class EstimatorRecords:
    """The estimator's records of one run (pass ``params[0]`` and ``state[0]``)."""

    params: np.ndarray  # ESTIMATOR_PARAMS (1,)
    state: np.ndarray  # ESTIMATOR_STATE (1,)
    wheels: np.ndarray  # ESTIMATOR_WHEEL (n,)


def _bad(name: str, expected: str, value: object) -> ValueError:
    return ValueError(f"{name}: expected {expected}, got {value!r}")


def estimator_records(
    speed_source: str,
    *,
    decel_max_mps2: float,
    accel_max_mps2: float,
    kalman: KalmanParams,
    sample_time_s: float,
    wheel_x_m: Sequence[float],
    wheel_y_m: Sequence[float],
    rear: Sequence[bool],
) -> EstimatorRecords:
    """The records of a run about to start: ``speed_source`` (:data:`SPEED_SOURCES`), the
    ``reference`` slope limits ``decel_max_mps2``, ``accel_max_mps2`` (> 0, m/s^2), the
    ``kalman`` parameters, the controller period ``sample_time_s`` (> 0, s) and per wheel
    (model order) its centre ``wheel_x_m``, ``wheel_y_m`` from the reference point (chassis
    frame, x forward, y left, m) and whether it is a ``rear`` wheel."""
    if speed_source not in CODES:
        raise _bad("speed_source", "one of " + ", ".join(SPEED_SOURCES), speed_source)
    for name, value in (("decel_max_mps2", decel_max_mps2), ("accel_max_mps2", accel_max_mps2),
                        ("sample_time_s", sample_time_s)):
        if not (value > 0.0 and math.isfinite(value)):
            raise _bad(name, "a finite number > 0", value)
    if not isinstance(kalman, KalmanParams):
        raise _bad("kalman", "KalmanParams", kalman)
    n = len(wheel_x_m)
    if n < 1:
        raise _bad("wheel_x_m", "one entry per wheel (at least one)", wheel_x_m)
    for name, seq in (("wheel_y_m", wheel_y_m), ("rear", rear)):
        if len(seq) != n:
            raise _bad(name, f"{n} entries (one per wheel, as wheel_x_m)", seq)
    for name, seq in (("wheel_x_m", wheel_x_m), ("wheel_y_m", wheel_y_m)):
        for i, value in enumerate(seq):
            if not math.isfinite(value):
                raise _bad(f"{name}[{i}]", "a finite number (m)", value)
    params = np.zeros(1, ESTIMATOR_PARAMS)
    params["code"] = CODES[speed_source]
    params["sample_time_s"] = sample_time_s
    params["reference"]["decel_max_mps2"] = decel_max_mps2
    params["reference"]["accel_max_mps2"] = accel_max_mps2
    params["kalman"] = _kalman.params_record(kalman)
    wheels = np.zeros(n, ESTIMATOR_WHEEL)
    wheels["x_m"] = wheel_x_m
    wheels["y_m"] = wheel_y_m
    wheels["rear"] = [1 if r else 0 for r in rear]
    return EstimatorRecords(params, np.zeros(1, ESTIMATOR_STATE), wheels)


class Estimator:
    """A speed estimator of ``n`` wheels in Python: :func:`estimator_records` once, then
    :meth:`update` per sample calls :func:`estimate` on them (the same kernel as the loop).

    ``speed_source`` one of :data:`SPEED_SOURCES`; the other arguments are
    :func:`estimator_records`' (``kalman`` defaults to ``KalmanParams()``, the slope limits
    to 12 and 5 m/s^2, the period to 1 ms).
    """

    def __init__(
        self,
        speed_source: str,
        *,
        wheel_x_m: Sequence[float],
        wheel_y_m: Sequence[float],
        rear: Sequence[bool],
        kalman: KalmanParams | None = None,
        decel_max_mps2: float = 12.0,
        accel_max_mps2: float = 5.0,
        sample_time_s: float = 0.001,
    ) -> None:
        self.speed_source = speed_source
        self.records = estimator_records(
            speed_source, decel_max_mps2=decel_max_mps2, accel_max_mps2=accel_max_mps2,
            kalman=kalman if kalman is not None else KalmanParams(),
            sample_time_s=sample_time_s, wheel_x_m=wheel_x_m, wheel_y_m=wheel_y_m, rear=rear)
        n = len(wheel_x_m)
        self.n_wheels = n
        self.sample_time_s = sample_time_s
        self.estimate = np.zeros(1, ESTIMATE)
        self.wheels = np.zeros(n, ESTIMATE_WHEEL)
        self._truth = np.zeros(n, CONTACT_OUT)
        self._imu = np.zeros(1, IMU_MEASUREMENT)
        self._inputs = np.zeros(n, CONTROL_INPUT)
        self._telemetry = np.zeros(n, TELEMETRY)
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next :meth:`update` is a first sample."""
        self.records.state[:] = np.zeros(1, ESTIMATOR_STATE)
        self.records.wheels["kalman"] = np.zeros(self.n_wheels, _kalman.WHEEL)
        self._first = True

    def update(self, meas: np.ndarray, *, imu: np.ndarray | None = None,
               inputs: np.ndarray | None = None, telemetry: np.ndarray | None = None,
               truth: np.ndarray | None = None, dt_s: float | None = None) -> np.ndarray:
        """One sample: ``meas`` (MEASUREMENT (n,), ``vehicle_speed_mps`` written in place)
        and optionally ``imu`` (IMU_MEASUREMENT (1,)), ``inputs`` (CONTROL_INPUT (n,)),
        ``telemetry`` (TELEMETRY (n,) of the previous sample), ``truth`` (CONTACT_OUT (n,))
        and ``dt_s`` (default the period); the missing ones are zeros. Returns
        :attr:`estimate` (ESTIMATE (1,)); :attr:`wheels` holds ESTIMATE_WHEEL (n,)."""
        rec = self.records
        first = self._first
        self._first = False
        estimate(rec.params[0], rec.state[0], rec.wheels, first,
                 float(self.sample_time_s if dt_s is None else dt_s),
                 self._truth if truth is None else truth, meas,
                 self._imu if imu is None else imu,
                 self._inputs if inputs is None else inputs,
                 self._telemetry if telemetry is None else telemetry,
                 self.estimate, self.wheels)
        return self.estimate
