"""The :class:`~brakesim.result.Result` of a run, from the rows its loop logged."""

from __future__ import annotations

import math

import numpy as np

from brakesim.control import registry
from brakesim.core import loop
from brakesim.core.jit import jit
from brakesim.result import ControlSeries, Result, WheelSeries
from brakesim.vehicle import euler_zyx, heading_velocity


def join(parts: list[loop.LogArrays]) -> loop.LogArrays:
    """One log of the parts handed over, in order."""
    if len(parts) == 1:
        return parts[0]
    return loop.LogArrays(*(np.concatenate([p[k] for p in parts]) for k in range(4)))


@jit
def wheel_quats(chassis, steer, spin, out):
    """World orientation (w, x, y, z) of each wheel at each sample: chassis * rot_z(steer) *
    rot_y(spin); ``chassis`` (n, 4), ``steer`` and ``spin`` [rad] (wheels, n), ``out``
    (wheels, n, 4)."""
    for j in range(steer.shape[0]):
        for k in range(steer.shape[1]):
            h = 0.5 * steer[j, k]
            g = 0.5 * spin[j, k]
            cs, ss, cy, sy = math.cos(h), math.sin(h), math.cos(g), math.sin(g)
            w2, x2, y2, z2 = cs * cy, -ss * sy, cs * sy, ss * cy
            w1, x1, y1, z1 = chassis[k, 0], chassis[k, 1], chassis[k, 2], chassis[k, 3]
            out[j, k, 0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
            out[j, k, 1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
            out[j, k, 2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
            out[j, k, 3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2


def _col(a: np.ndarray, name: str, j: int | None = None) -> np.ndarray:
    """Field ``name`` of the log (of wheel ``j``) as a float series: a view, no copy."""
    return a[name] if j is None else a[name][:, j]


def _wheel_series(p, log, quat, steers) -> dict[str, WheelSeries]:
    n = len(log.chassis)
    peak = p.contact.arrays.peak_mu
    r = p.vehicle.rolling_radius_m
    spins = np.ascontiguousarray(log.wheels["spin_rad"].T, dtype=float)
    wquat = np.empty((len(p.wheels), n, 4))
    wheel_quats(np.ascontiguousarray(quat), np.ascontiguousarray(steers), spins, wquat)
    out = {}
    for j, name in enumerate(p.vehicle.wheel_names):
        c = log.contact
        centre = np.stack([_col(c, "px_m", j), _col(c, "py_m", j), _col(c, "pz_m", j)], axis=1)
        contact = centre.copy()
        contact[:, 2] -= r
        sidx = _col(c, "surface", j).astype(int)
        out[name] = WheelSeries(
            name=name, omega_radps=_col(c, "omega_radps", j), speed_mps=_col(c, "v_long_mps", j),
            slip=_col(c, "slip", j), slip_angle_rad=_col(c, "alpha_rad", j),
            fx_n=_col(c, "fx_n", j), fy_n=_col(c, "fy_n", j), fz_n=_col(c, "fz_n", j),
            mu=peak[sidx] if len(sidx) else np.zeros(0), surface_index=sidx,
            brake_torque_cmd_nm=_col(log.wheels, "emb_input_nm", j),
            brake_torque_nm=_col(log.wheels, "applied_nm", j),
            driver_torque_nm=_col(log.wheels, "driver_nm", j), steer_rad=steers[j].copy(),
            centre_m=centre, contact_m=contact, spin_angle_rad=spins[j].copy(),
            quat_wxyz=wquat[j])
    return out


def _control_series(p, log) -> dict[str, ControlSeries]:
    out = {}
    if not len(log.chassis):
        return out
    for j, (name, c) in enumerate(zip(p.vehicle.wheel_names, p.controllers, strict=True)):
        if c is None:
            continue
        tel = log.control[:, j]
        if j in p.python_controllers:
            names = p.user_modes.get(j, [""])
        else:
            names = registry.mode_names(c.kind)
        out[name] = ControlSeries(
            name=name, kind=c.kind, state=np.array(names, dtype=str)[tel["mode"]],
            active=tel["active"] != 0, setpoint=_col(tel, "setpoint"),
            measured=_col(tel, "measured"), driver_torque_nm=_col(tel, "driver_torque_nm"),
            controller_torque_nm=_col(tel, "controller_torque_nm"))
    return out


def build_result(p, log: loop.LogArrays, *, status: str, message: str, wall_time_s: float,
                 road, energy: dict) -> Result:
    """The Result of the rows ``log`` of the prepared run ``p``."""
    ch = log.chassis
    n = len(ch)
    t = _col(ch, "t_s")
    quat = np.stack([_col(ch, k) for k in ("qw", "qx", "qy", "qz")], axis=1)
    yaw, pitch, roll = euler_zyx(quat)
    vx, vy = heading_velocity(yaw, _col(ch, "vx_world_mps"), _col(ch, "vy_world_mps"))
    ax = np.gradient(vx, t) if n > 1 else np.zeros_like(t)
    steer = _col(ch, "steer_rad")
    steers = np.stack([steer if w["steer_actuator"] >= 0 else np.zeros(n) for w in p.wheels])
    x = _col(ch, "x_m")
    regions = tuple(road.regions(float(x.min()) - 10.0, float(x.max()) + 10.0)) if n else ()
    r = p.run[0]
    return Result(
        model=p.vehicle.name, dt_s=p.vehicle.dt_s, time_s=t, x_m=x, y_m=_col(ch, "y_m"),
        z_m=_col(ch, "z_m"), yaw_rad=yaw, pitch_rad=pitch, roll_rad=roll, vx_mps=vx,
        vy_mps=vy, ax_mps2=ax, quat_wxyz=quat, wheels=_wheel_series(p, log, quat, steers),
        control=_control_series(p, log), driver_brake=_col(ch, "driver_brake_nm"),
        driver_steer_rad=steer, surfaces=tuple(road.surfaces), geometry=p.vehicle.geometry(),
        road_regions=regions, status=status, message=message, steps=int(r["steps"]),
        wall_time_s=wall_time_s, energy=energy, engine=p.engine, engine_reason=p.reason)
