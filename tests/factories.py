"""Synthetic :class:`~brakesim.result.Result` objects for tests that need a stop without physics.

``make_result`` builds a plausible straight-line ABS stop: the car decelerates at about
8 m/s^2 from 25 m/s, the wheels slip around 0.1 with a small oscillation, load transfers
to the front axle, and the road is split into a dry and a wet patch along x. The numbers
are shaped like a real run (signs and units of ``docs/architecture.md``) but obey no
physics exactly; use them for recorders, plots and metrics plumbing, not for physics.
``with_estimate`` adds a speed estimate with a chosen error and re-anchoring windows.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from brakesim.result import ControlSeries, Result, WheelSeries
from brakesim.road import Region

WHEEL_SETS: dict[str, tuple[str, ...]] = {
    "full_car": ("FL", "FR", "RL", "RR"),
    "double_corner": ("F", "R"),
    "quarter_car": ("W",),
}


RoadRegion = Region  # the recorders draw brakesim.road.Region items


def _model_for(wheels: tuple[str, ...]) -> str:
    for model, names in WHEEL_SETS.items():
        if names == wheels:
            return model
    return "custom"


def _wheel_position(name: str, wheelbase_m: float, track_m: float) -> tuple[float, float, float]:
    x = wheelbase_m / 2 if name.startswith("F") else -wheelbase_m / 2
    if name in ("W",):
        x = 0.0
    y = track_m / 2 if name.endswith("L") else (-track_m / 2 if name.endswith("R") else 0.0)
    if name in ("F", "R"):
        y = 0.0
    return (x, y, 0.0)


def _quat_about_y(angle_rad: np.ndarray) -> np.ndarray:
    """(n, 4) w, x, y, z quaternions of rotations about +y."""
    half = 0.5 * angle_rad
    q = np.zeros((angle_rad.size, 4))
    q[:, 0] = np.cos(half)
    q[:, 2] = np.sin(half)
    return q


def make_result(
    n: int = 300,
    wheels: tuple[str, ...] | list[str] = ("FL", "FR", "RL", "RR"),
    with_control: bool = True,
    *,
    dt_s: float = 0.001,
    v0_mps: float = 25.0,
    seed: int = 0,
) -> Result:
    """A synthetic stop of ``n`` samples at ``dt_s`` with the given wheel names.

    With ``with_control`` every wheel gets a ``slip_pid`` controller whose FSM switches
    from ``"manual"`` to ``"slip_control"`` after 20 % of the run.
    """
    wheels = tuple(wheels)
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt_s
    decel = 8.0
    v = np.maximum(v0_mps - decel * t, 0.0)
    x = v0_mps * t - 0.5 * decel * t**2
    radius = 0.31
    wheelbase, track = 2.7, 1.6
    mass = 1500.0
    ax = np.where(v > 0.0, -decel, 0.0) + 0.05 * rng.standard_normal(n)
    pitch = 0.02 * (1.0 - np.exp(-t / 0.1))
    quat_chassis = _quat_about_y(pitch)
    surfaces = ("dry_asphalt", "wet_asphalt")
    x_split = 0.5 * float(x[-1]) if n else 0.0

    activation_time = 0.2 * (t[-1] if n else 0.0)
    wheel_series: dict[str, WheelSeries] = {}
    control: dict[str, ControlSeries] = {}
    for k, name in enumerate(wheels):
        pos = _wheel_position(name, wheelbase, track)
        slip = 0.1 + 0.03 * np.sin(2 * np.pi * 8 * t + k) * (t > activation_time)
        slip = np.where(t > activation_time, slip, 0.5 * slip * t / max(activation_time, 1e-9))
        omega = v * (1.0 - slip) / radius
        front = name.startswith("F") or name == "W"
        static_load = mass * 9.81 / len(wheels)
        transfer = mass * decel * 0.55 / wheelbase / max(len(wheels) // 2, 1)
        fz = static_load + (transfer if front else -transfer) * (1 - np.exp(-t / 0.15))
        if name == "W":
            fz = np.full(n, static_load)
        surface_index = (x + pos[0] > x_split).astype(np.int64)
        mu = np.where(surface_index == 0, 1.17, 0.8)
        fx = -mu * fz * np.tanh(slip / 0.05) * 0.95
        spin = np.cumsum(omega) * dt_s
        torque_cmd = np.clip(-fx * radius + 50 * np.sin(2 * np.pi * 8 * t), 0.0, None)
        torque = np.convolve(torque_cmd, np.full(10, 0.1))[:n]
        driver = np.clip(3000.0 * t / max(activation_time, 1e-9), 0.0, 3000.0)
        centre = np.column_stack([x + pos[0], np.full(n, pos[1]), np.full(n, radius)])
        contact = centre - np.array([0.0, 0.0, radius])
        wheel_series[name] = WheelSeries(
            name=name,
            omega_radps=omega,
            speed_mps=v.copy(),
            slip=slip,
            slip_angle_rad=0.001 * rng.standard_normal(n),
            fx_n=fx,
            fy_n=10.0 * rng.standard_normal(n),
            fz_n=fz,
            mu=mu,
            surface_index=surface_index,
            brake_torque_cmd_nm=torque_cmd,
            brake_torque_nm=torque,
            driver_torque_nm=driver,
            steer_rad=np.zeros(n),
            centre_m=centre,
            contact_m=contact,
            spin_angle_rad=spin,
            quat_wxyz=_quat_about_y(spin),
        )
        if with_control:
            active = t > activation_time
            control[name] = ControlSeries(
                name=name,
                kind="slip_pid",
                state=np.where(active, "slip_control", "manual"),
                active=active,
                setpoint=np.full(n, 0.1),
                measured=slip + 0.002 * rng.standard_normal(n),
                driver_torque_nm=driver,
                controller_torque_nm=torque_cmd,
            )

    return Result(
        model=_model_for(wheels),
        dt_s=dt_s,
        time_s=t,
        x_m=x,
        y_m=np.zeros(n),
        z_m=np.full(n, 0.5) - 0.3 * pitch,
        yaw_rad=np.zeros(n),
        pitch_rad=pitch,
        roll_rad=np.zeros(n),
        vx_mps=v,
        vy_mps=np.zeros(n),
        ax_mps2=ax,
        quat_wxyz=quat_chassis,
        wheels=wheel_series,
        control=control,
        driver_brake=np.clip(t / max(activation_time, 1e-9), 0.0, 1.0),
        driver_steer_rad=np.zeros(n),
        surfaces=surfaces,
        geometry={
            "wheel_radius_m": radius,
            "wheel_width_m": 0.22,
            "chassis_size_m": (4.5, 1.8, 1.2),
            "wheel_positions_m": {name: _wheel_position(name, wheelbase, track) for name in wheels},
            "mass_kg": mass,
        },
        road_regions=(
            RoadRegion(-5.0, x_split, -4.0, 4.0, "dry_asphalt", 1.17),
            RoadRegion(x_split, float(x[-1]) + 20.0 if n else 20.0, -4.0, 4.0, "wet_asphalt", 0.8),
        ),
        steps=n,
    )


def make_measurement(slip: float = 0.02, v: float = 20.0, t_dr: float = 1500.0, **kw):
    """A consistent WheelMeasurement of a wheel at slip ``slip`` and speed ``v`` (r = 0.3 m);
    keyword arguments replace any field."""
    from brakesim.sensors import WheelMeasurement

    r = 0.3
    omega = v * (1.0 - slip) / r
    fields = dict(
        t_s=0.0,
        omega_radps=omega,
        wheel_speed_mps=omega * r,
        vehicle_speed_mps=v,
        slip=slip,
        wheel_accel_mps2=-9.0,
        driver_torque_nm=t_dr,
        applied_torque_nm=t_dr,
        steering_rad=0.0,
        front_omega_radps=omega,
        front_slip=slip,
    )
    fields.update(kw)
    return WheelMeasurement(**fields)


def with_estimate(
    result: Result,
    *,
    error_rel: np.ndarray | float = 0.01,
    caps: dict[str, tuple[int, int]] | None = None,
    speed_source: str = "kalman",
    seed: int = 1,
) -> Result:
    """``result`` with a synthetic speed estimate ``vx (1 + error_rel)``.

    ``caps`` gives, per wheel, a sample range ``(start, stop)`` where its torque cap is
    0.5 (re-anchoring on that wheel); ``anchor_wheel`` is the first such wheel in the
    model's order (-1 when none). The other fields are plausible numbers with no physics.
    """
    from brakesim.result import EstimateSeries

    n = result.time_s.size
    rng = np.random.default_rng(seed)
    names = tuple(result.wheels)
    torque_cap = {w: np.ones(n) for w in names}
    for w, (start, stop) in (caps or {}).items():
        torque_cap[w][start:stop] = 0.5
    capped = np.array([torque_cap[w] < 1.0 for w in names]).reshape(len(names), n)
    anchor = np.where(capped.any(axis=0), np.argmax(capped, axis=0), -1).astype(np.int64)
    trust = {w: np.where(torque_cap[w] < 1.0, 1.0, 0.2 + 0.1 * k) for k, w in enumerate(names)}
    estimate = EstimateSeries(
        speed_source=speed_source,
        vehicle_speed_mps=result.vx_mps * (1.0 + np.asarray(error_rel, dtype=float)),
        accel_mps2=result.ax_mps2 + 0.1 * rng.standard_normal(n),
        accel_bias_mps2=np.linspace(0.0, 0.05, n),
        pitch_rad=-result.pitch_rad,
        anchor_wheel=anchor,
        trusted_wheels=np.where(anchor >= 0, 1, len(names)).astype(np.int64),
        trust=trust,
        torque_cap=torque_cap,
        imu_ax_mps2=result.ax_mps2 - 9.81 * result.pitch_rad + 0.02 * rng.standard_normal(n),
        imu_yaw_rate_radps=1e-3 * rng.standard_normal(n),
        imu_pitch_rate_radps=(np.gradient(result.pitch_rad, result.time_s) if n > 1
                              else np.zeros(n)),  # pitch_rad and the gyro y: nose down > 0
    )
    return dataclasses.replace(result, estimate=estimate)
