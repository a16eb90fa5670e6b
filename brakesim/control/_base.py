"""The Python face of a compiled wheel controller: records filled, one kernel called.

A built-in controller class (``SlipPidController`` etc.) holds its parameters as a
1-element PARAMS record (:meth:`RecordController.params_record`) and its state as a
1-element STATE record (:meth:`RecordController.initial_state`); :meth:`update` copies the
:class:`~brakesim.sensors.WheelMeasurement` into 1-element
:data:`~brakesim.core.records.MEASUREMENT` and :data:`~brakesim.core.records.CONTROL_INPUT`
records and calls the kind's kernel, the very code a compiled loop calls, then reads the
:data:`~brakesim.core.records.TELEMETRY` record back into the telemetry attributes.
"""

from __future__ import annotations

import numpy as np

from brakesim.control._params import require
from brakesim.core.jit import jit
from brakesim.core.records import CONTROL_INPUT, MEASUREMENT, TELEMETRY
from brakesim.sensors import WheelMeasurement


@jit(inline=True)
def report(tel, mode, active, setpoint, measured, driver_nm, controller_nm) -> None:
    """A controller's :data:`~brakesim.core.records.TELEMETRY` of this sample."""
    tel["mode"] = mode
    tel["active"] = 1 if active else 0
    tel["setpoint"] = setpoint
    tel["measured"] = measured
    tel["driver_torque_nm"] = driver_nm
    tel["controller_torque_nm"] = controller_nm


class RecordController:
    """Base of the built-in controllers; subclasses set ``kind``, ``MODES``, ``STATE``,
    ``_kernel`` (a compiled ``(p, s, m, c, tel) -> torque`` over 1-element arrays) and
    optionally ``SETPOINT_PARAM`` (the PARAMS field shown as ``setpoint`` before the first
    sample), and implement :meth:`params_record`.

    Telemetry after :meth:`update`: ``state`` (mode name), ``active``, ``setpoint``,
    ``measured``, ``driver_torque_nm`` and ``controller_torque_nm``.
    """

    kind = ""
    MODES: tuple[str, ...] = ("off",)
    STATE: np.dtype = np.dtype([])
    SETPOINT_PARAM = ""  # PARAMS field of the set-point telemetry before any sample
    _kernel = None  # staticmethod of the kind's compiled update over 1-element arrays

    def __init__(self, params, *, wheel: str, sample_time_s: float) -> None:
        require(sample_time_s > 0.0, "sample_time_s", "a number > 0 (s)", sample_time_s)
        self.params = params
        self.wheel = wheel
        self.sample_time_s = sample_time_s
        self.params_array = self.params_record()
        self.state_array = self.initial_state()
        self._measurement = np.zeros(1, MEASUREMENT)
        self._input = np.zeros(1, CONTROL_INPUT)
        self._telemetry = np.zeros(1, TELEMETRY)
        self.reset()

    def params_record(self) -> np.ndarray:
        """The kind's PARAMS record of ``self.params`` at ``self.sample_time_s``, shape (1,)."""
        raise NotImplementedError

    def initial_state(self) -> np.ndarray:
        """The kind's STATE record as after :meth:`reset` (zeros), shape (1,)."""
        return np.zeros(1, self.STATE)

    def initial_telemetry(self) -> tuple:
        """``(mode, active, setpoint, measured, driver, controller)`` before any sample:
        the first mode, the set-point ``SETPOINT_PARAM`` of the PARAMS record (else 0)."""
        sp = self.params_array[0][self.SETPOINT_PARAM] if self.SETPOINT_PARAM else 0.0
        return (0, 0, sp, 0.0, 0.0, 0.0)

    def reset(self) -> None:
        """Back to the first mode with no history."""
        self.state_array[:] = self.initial_state()
        self._telemetry[0] = self.initial_telemetry()
        self._read_telemetry()

    def _read_telemetry(self) -> None:
        mode, active, sp, y, t_dr, u_c = self._telemetry[0].item()
        self.state = self.MODES[mode]
        self.active = bool(active)
        self.setpoint = sp
        self.measured = y
        self.driver_torque_nm = t_dr
        self.controller_torque_nm = u_c

    def update(self, m: WheelMeasurement) -> float:
        """Brake torque demand for this sample, N m (>= 0, <= the driver's demand)."""
        self._measurement[0] = m[1:6]  # omega, wheel speed, vehicle speed, slip, accel
        # t, driver, applied, steer, front omega, front slip; the held demand (read by the
        # speed estimator only) is not a controller's input
        self._input[0] = (m[0],) + m[6:] + (0.0,)
        u = self._kernel(self.params_array, self.state_array, self._measurement,
                         self._input, self._telemetry)
        self._read_telemetry()
        return float(u)
