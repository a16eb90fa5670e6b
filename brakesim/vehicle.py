"""The vehicle: loads an MJCF model of ``models/`` and names its parts.

It compiles the model and knows where everything is; the stepping loop (brakesim.core) and
the contact step read MuJoCo's arrays through the addresses it names. A model is usable by
brakesim when it declares, in ``<custom>``:

- ``brakesim_wheels`` (text): wheel names, space separated (e.g. ``"FL FR RL RR"``);
- ``brakesim_rolling_radius_m``, ``brakesim_unloaded_radius_m``, ``brakesim_wheel_width_m``,
  ``brakesim_tyre_radial_stiffness_npm``, ``brakesim_tyre_radial_damping_nspm`` (numeric);

and, per wheel ``<w>``: a body ``wheel_<w>`` spinning on a hinge ``spin_<w>`` about its own
y axis (positive = rolling forward), an actuator ``emb_<w>`` (``gear="0"``,
``dyntype="filterexact"``: the EMB state), sensors ``wheel_<w>_pos`` (framepos),
``wheel_<w>_linvel`` (framelinvel), ``wheel_<w>_axis`` (frameyaxis), ``wheel_<w>_omega``
(jointvel), and for the body ``chassis``: ``chassis_pos``, ``chassis_quat``,
``chassis_linvel``. Steerable wheels have a position actuator ``steer_<w>``. The chassis
moves on a free joint or on slides named ``x``, ``z`` (and a hinge ``pitch``).

Optional, the inertial sensor (every shipped model has it): a site ``imu`` on the body
``chassis``, its axes those of the chassis frame (x forward, y left, z up), carrying an
``<accelerometer name="imu_acc">`` and a ``<gyro name="imu_gyro">``
(:attr:`Vehicle.imu_acc_adr`, :attr:`Vehicle.imu_gyro_adr`; -1 for a sensor the model
lacks). The shipped models put the site at the chassis body's centre of mass as written
in the file (a ``cog_height_m`` override moves the centre of mass, not the site) and list
the two sensors last, after every sensor above. :attr:`WheelIndex.x_m`,
:attr:`WheelIndex.y_m` are each wheel centre's position relative to the ``imu`` site in
the chassis frame at the model's reference pose (``qpos0``); 0 without the site.

Nobody outside this module indexes ``qpos``, ``qvel`` or ``sensordata``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from brakesim.actuator import EmbParams

MODEL_NAMES = ("quarter_car", "double_corner", "double_corner_two_wheeler", "full_car")


def models_dir() -> Path:
    """The folder of shipped MJCF models (inside the installed package, or the source tree)."""
    packaged = Path(str(resources.files("brakesim"))) / "models"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / "models"


def resolve_model(model: str | Path) -> Path:
    """A shipped model name (``"full_car"``) or a path to an MJCF file."""
    p = Path(model)
    if p.suffix == ".xml" or p.exists():
        if not p.is_file():
            raise FileNotFoundError(f"model file {str(p)!r} does not exist")
        return p
    candidate = models_dir() / f"{model}.xml"
    if not candidate.is_file():
        raise ValueError(
            f"unknown model {str(model)!r}; shipped models are {', '.join(MODEL_NAMES)}, "
            "or give a path to an MJCF file"
        )
    return candidate


@dataclass(frozen=True)
class VehicleOverrides:
    """Changes applied to a model before it is compiled (all optional)."""

    mass_kg: float | None = None  # total vehicle mass; the chassis body absorbs the change
    cog_height_m: float | None = None  # total CoG height at rest; moves the chassis CoG
    wheel_inertia_kgm2: float | None = None  # spin inertia of every wheel

    def __post_init__(self) -> None:
        for name in ("mass_kg", "cog_height_m", "wheel_inertia_kgm2"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")


@dataclass(frozen=True)
class WheelIndex:
    """Addresses of one wheel inside the compiled model."""

    name: str
    body: int
    spin_dof: int
    spin_qpos: int
    actuator: int
    steer_actuator: int  # -1 when the wheel does not steer
    pos_adr: int  # sensordata addresses
    vel_adr: int
    axis_adr: int
    omega_adr: int
    is_front: bool
    left: bool
    x_m: float = 0.0  # wheel centre ahead of the imu site, chassis frame, reference pose
    y_m: float = 0.0  # wheel centre left of the imu site (0 for both without the site)


def _custom_number(spec: mujoco.MjSpec, name: str, source: Path, *, lo: float = 0.0,
                   lo_open: bool = True, hi: float = math.inf) -> float:
    """The first value of the model's ``<custom><numeric name=...>``, a finite number in
    ``(lo, hi]`` (``[lo, hi]`` with ``lo_open=False``)."""
    item = spec.numeric(name)
    if item is None or not len(item.data):
        raise ValueError(f"{source}: model lacks <custom><numeric name={name!r}>")
    value = float(item.data[0])
    low_ok = value > lo if lo_open else value >= lo
    if not (low_ok and value <= hi and math.isfinite(value)):
        low = f"> {lo:g}" if lo_open else f">= {lo:g}"
        high = f" and <= {hi:g}" if math.isfinite(hi) else ""
        raise ValueError(f"{source}: <custom><numeric name={name!r}> is {value:g}; "
                         f"expected a finite number {low}{high}")
    return value


@dataclass(frozen=True)
class ModelFacts:
    """What a scenario's checks need to know of a model before it is built."""

    wheels: dict[str, bool]  # wheel name -> whether it is a front wheel
    mass_kg: float  # total mass of the model as written [kg]
    chassis_mass_kg: float  # mass of the body ``chassis`` [kg]
    has_accelerometer: bool  # the inertial sensor's ``imu_acc`` is there


@functools.cache
def _model_facts(path: Path, mtime_ns: int) -> ModelFacts:
    vehicle = Vehicle(path, imu=True)
    return ModelFacts({w.name: w.is_front for w in vehicle.wheels}, vehicle.mass_kg,
                      float(vehicle.model.body_mass[vehicle.chassis_body]),
                      vehicle.imu_acc_adr >= 0)


def model_facts(model: str | Path) -> ModelFacts:
    """The :class:`ModelFacts` of a shipped model name or an MJCF file (remembered per
    file while it is unchanged: do not change the result). Raises ``ValueError`` or
    ``FileNotFoundError`` for a model brakesim cannot use."""
    path = resolve_model(model).resolve()
    return _model_facts(path, path.stat().st_mtime_ns)


class Vehicle:
    """A compiled model with named accessors.

    Args:
        model: shipped model name or path to an MJCF file.
        actuators: one :class:`EmbParams` for all wheels, or a mapping wheel -> params.
        dt_s: physics timestep (default: the model's).
        overrides: mass / CoG / inertia changes.
        imu: False compiles the model without its ``imu_acc`` and ``imu_gyro`` sensors
            (the site stays): an accelerometer makes MuJoCo compute every body's
            acceleration after each step (+12 % of a bare full-car step); runs whose
            sensing does not read it need not pay (the physics is bit-identical).
    """

    def __init__(
        self,
        model: str | Path = "full_car",
        *,
        actuators: EmbParams | dict[str, EmbParams] | None = None,
        dt_s: float | None = None,
        overrides: VehicleOverrides | None = None,
        imu: bool = True,
    ) -> None:
        self.path = resolve_model(model)
        try:
            spec = mujoco.MjSpec.from_file(str(self.path))
        except Exception as exc:  # MuJoCo raises ValueError with its own message
            raise ValueError(f"{self.path}: cannot load MJCF: {exc}") from None
        text = spec.text("brakesim_wheels")
        if text is None:
            raise ValueError(f"{self.path}: model lacks <custom><text name='brakesim_wheels'>")
        self.wheel_names: tuple[str, ...] = tuple(text.data.split())
        if not self.wheel_names or len(set(self.wheel_names)) < len(self.wheel_names):
            raise ValueError(f"{self.path}: <custom><text name='brakesim_wheels'> must name "
                             f"each wheel once, got {text.data!r}")
        self.name = spec.modelname or self.path.stem
        if dt_s is not None:
            if not dt_s > 0:
                raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
            spec.option.timestep = dt_s
        self.dt_s = float(spec.option.timestep)
        src = self.path
        self.rolling_radius_m = _custom_number(spec, "brakesim_rolling_radius_m", src, hi=10.0)
        self.unloaded_radius_m = _custom_number(spec, "brakesim_unloaded_radius_m", src,
                                                hi=10.0)
        self.wheel_width_m = _custom_number(spec, "brakesim_wheel_width_m", src, hi=10.0)
        self.tyre_stiffness_npm = _custom_number(spec, "brakesim_tyre_radial_stiffness_npm",
                                                 src, hi=1e10)
        self.tyre_damping_nspm = _custom_number(spec, "brakesim_tyre_radial_damping_nspm", src,
                                                lo_open=False, hi=1e10)
        size = spec.numeric("brakesim_chassis_size_m")
        self.chassis_size_m = tuple(size.data) if size is not None else (4.0, 1.6, 1.0)

        self._apply_actuators(spec, actuators)
        self._apply_overrides(spec, overrides or VehicleOverrides())
        if not imu:  # MuJoCo computes every body's acceleration for an accelerometer
            for name in ("imu_acc", "imu_gyro"):
                sensor = spec.sensor(name)
                if sensor is not None:
                    spec.delete(sensor)
        try:
            self.model = spec.compile()
        except Exception as exc:
            raise ValueError(f"{self.path}: cannot compile model: {exc}") from None
        # a diverging state must stop the run with a message, not be reset silently
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self._index()
        # a run's MjData (run_data), reset and reused run to run
        self._run_data: mujoco.MjData | None = None

    # ---------------------------------------------------------------- building
    def _apply_actuators(self, spec: mujoco.MjSpec, actuators) -> None:
        self.actuator_params: dict[str, EmbParams] = {}
        for w in self.wheel_names:
            if actuators is None:
                p = EmbParams()
            elif isinstance(actuators, EmbParams):
                p = actuators
            else:
                p = actuators.get(w, EmbParams())
            act = spec.actuator(f"emb_{w}")
            if act is None:
                raise ValueError(f"{self.path}: model lacks actuator 'emb_{w}'")
            n = p.delay_samples(self.dt_s)
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            act.dynprm[0] = 1.0 / p.bandwidth_radps
            act.gear[0] = 0.0
            act.nsample = n
            act.delay = n * self.dt_s
            self.actuator_params[w] = p

    def _apply_overrides(self, spec: mujoco.MjSpec, o: VehicleOverrides) -> None:
        chassis = spec.body("chassis")
        if chassis is None:
            raise ValueError(f"{self.path}: model lacks a body named 'chassis'")
        if o.wheel_inertia_kgm2 is not None:
            for w in self.wheel_names:
                body = spec.body(f"wheel_{w}")
                j = o.wheel_inertia_kgm2
                # a wheel's diametral inertia is at least half its polar one (thin disc)
                body.inertia = [max(body.inertia[0], j / 2), j, max(body.inertia[2], j / 2)]
        if o.mass_kg is None and o.cog_height_m is None:
            return
        probe = spec.compile()
        data = mujoco.MjData(probe)
        mujoco.mj_forward(probe, data)
        total = float(np.sum(probe.body_mass))
        if o.mass_kg is not None:
            rest = total - chassis.mass
            new_chassis = o.mass_kg - rest
            if not new_chassis > 0:
                raise ValueError(
                    f"{self.path}: mass_kg = {o.mass_kg} kg leaves no mass for the chassis "
                    f"(wheels and suspension weigh {rest:.1f} kg)"
                )
            scale = new_chassis / chassis.mass
            chassis.mass = new_chassis
            chassis.inertia = [i * scale for i in chassis.inertia]
            total = o.mass_kg
        if o.cog_height_m is not None:
            cid = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_BODY, "chassis")
            com_z = 0.0
            for b in range(1, probe.nbody):
                m_b = chassis.mass if b == cid else probe.body_mass[b]
                com_z += m_b * data.xipos[b][2]
            com_z /= total
            chassis.ipos[2] += (o.cog_height_m - com_z) * total / chassis.mass

    def _index(self) -> None:
        m = self.model

        def sensor_adr(name: str) -> int:
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            if sid < 0:
                raise ValueError(f"{self.path}: model lacks sensor {name!r}")
            return int(m.sensor_adr[sid])

        def named(kind, name: str, required: bool = True) -> int:
            i = mujoco.mj_name2id(m, kind, name)
            if i < 0 and required:
                raise ValueError(f"{self.path}: model lacks {kind.name[6:].lower()} {name!r}")
            return i

        self.chassis_body = named(mujoco.mjtObj.mjOBJ_BODY, "chassis")
        self.chassis_pos_adr = sensor_adr("chassis_pos")
        self.chassis_quat_adr = sensor_adr("chassis_quat")
        self.chassis_vel_adr = sensor_adr("chassis_linvel")
        free = named(mujoco.mjtObj.mjOBJ_JOINT, "chassis", required=False)
        self.free_joint = free >= 0 and m.jnt_type[free] == mujoco.mjtJoint.mjJNT_FREE
        x_joint = free if self.free_joint else named(mujoco.mjtObj.mjOBJ_JOINT, "x")
        self._x_qvel = int(m.jnt_dofadr[x_joint])
        self._x_qpos = int(m.jnt_qposadr[x_joint])

        data = mujoco.MjData(m)
        mujoco.mj_forward(m, data)
        chassis_x = float(data.xpos[self.chassis_body][0])
        rot = data.xmat[self.chassis_body].reshape(3, 3)
        imu_pos = self._index_imu(data, rot)
        wheels = []
        self.wheel_positions_m: dict[str, tuple[float, float, float]] = {}
        for w in self.wheel_names:
            body = named(mujoco.mjtObj.mjOBJ_BODY, f"wheel_{w}")
            jid = named(mujoco.mjtObj.mjOBJ_JOINT, f"spin_{w}")
            pos = data.xpos[body]
            rel = rot.T @ (pos - data.xpos[self.chassis_body])
            self.wheel_positions_m[w] = tuple(float(v) for v in rel)
            to_imu = rot.T @ (pos - imu_pos) if imu_pos is not None else np.zeros(3)
            wheels.append(
                WheelIndex(
                    name=w,
                    body=body,
                    spin_dof=int(m.jnt_dofadr[jid]),
                    spin_qpos=int(m.jnt_qposadr[jid]),
                    actuator=named(mujoco.mjtObj.mjOBJ_ACTUATOR, f"emb_{w}"),
                    steer_actuator=named(mujoco.mjtObj.mjOBJ_ACTUATOR, f"steer_{w}", False),
                    pos_adr=sensor_adr(f"wheel_{w}_pos"),
                    vel_adr=sensor_adr(f"wheel_{w}_linvel"),
                    axis_adr=sensor_adr(f"wheel_{w}_axis"),
                    omega_adr=sensor_adr(f"wheel_{w}_omega"),
                    is_front=float(pos[0]) >= chassis_x,
                    left=float(pos[1]) >= -1e-9,
                    x_m=float(to_imu[0]),
                    y_m=float(to_imu[1]),
                )
            )
        self.wheels: tuple[WheelIndex, ...] = tuple(wheels)
        self.mass_kg = float(np.sum(m.body_mass))
        # front wheel on the same side, for relative-slip control of rear wheels
        fronts = [wi for wi in wheels if wi.is_front]
        self.front_of: dict[str, str] = {
            wi.name: wi.name if wi.is_front or not fronts
            else ([f for f in fronts if f.left == wi.left] or fronts)[0].name
            for wi in wheels}

    def _index_imu(self, data: mujoco.MjData, rot: np.ndarray) -> np.ndarray | None:
        """The inertial sensor's sensordata addresses (-1: none) and its site's position in
        the world at the reference pose (None without the site)."""
        m = self.model

        def optional_sensor(name: str, kind: mujoco.mjtSensor, element: str) -> int:
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            if sid < 0:
                return -1
            if m.sensor_type[sid] != kind:
                raise ValueError(f"{self.path}: sensor {name!r} must be an <{element}>")
            return int(m.sensor_adr[sid])

        #: sensordata address of the 3-axis accelerometer ``imu_acc`` (-1: none)
        self.imu_acc_adr = optional_sensor(
            "imu_acc", mujoco.mjtSensor.mjSENS_ACCELEROMETER, "accelerometer")
        #: sensordata address of the 3-axis gyro ``imu_gyro`` (-1: none)
        self.imu_gyro_adr = optional_sensor("imu_gyro", mujoco.mjtSensor.mjSENS_GYRO, "gyro")
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "imu")
        if site < 0:
            return None
        if m.site_bodyid[site] != self.chassis_body:
            raise ValueError(f"{self.path}: site 'imu' must be on the body 'chassis'")
        if not np.allclose(data.site_xmat[site].reshape(3, 3), rot, atol=1e-9):
            raise ValueError(f"{self.path}: site 'imu' must have the chassis frame's axes "
                             "(no rotation of its own)")
        return np.array(data.site_xpos[site])

    # ---------------------------------------------------------------- state
    def new_data(self) -> mujoco.MjData:
        return mujoco.MjData(self.model)

    def run_data(self) -> mujoco.MjData:
        """This vehicle's MjData for a run, reset to the model's initial state: the same as
        :meth:`new_data` without allocating MuJoCo's arena again (14 MB for the full car).
        One run at a time per vehicle: the next call resets it."""
        d = self._run_data
        if d is None:
            d = self._run_data = mujoco.MjData(self.model)
        else:
            mujoco.mj_resetData(self.model, d)
        return d

    def set_speed(self, data: mujoco.MjData, speed_mps: float) -> None:
        """Set the chassis forward speed and roll every wheel at that speed (no slip)."""
        data.qvel[self._x_qvel] = speed_mps
        for wi in self.wheels:
            data.qvel[wi.spin_dof] = speed_mps / self.rolling_radius_m

    def shift_x(self, data: mujoco.MjData, dx_m: float) -> None:
        """Move the vehicle along x (after a settling phase, to start at x = 0)."""
        data.qpos[self._x_qpos] += dx_m

    def chassis_x(self, data: mujoco.MjData) -> float:
        return float(data.qpos[self._x_qpos])

    def com(self, data: mujoco.MjData) -> np.ndarray:
        """Whole-vehicle centre of mass in the world [m] (after a forward pass)."""
        return np.array(data.subtree_com[0 if self.free_joint else 1])

    def static_load_split(self, data: mujoco.MjData) -> float:
        """Front share of the static load from the CoG position MuJoCo computes.

        ``(x_cog - x_rear) / (x_front - x_rear)`` along the chassis x axis, using the mean
        x of the front and of the rear wheel centres. 1.0 for a single wheel.
        """
        front = [wi for wi in self.wheels if wi.is_front]
        rear = [wi for wi in self.wheels if not wi.is_front]
        if not rear:
            return 1.0
        com = self.com(data)
        xf = sum(data.xpos[wi.body][0] for wi in front) / len(front)
        xr = sum(data.xpos[wi.body][0] for wi in rear) / len(rear)
        return float((com[0] - xr) / (xf - xr))

    def wheel_spin(self, name: str) -> tuple[float, float]:
        """``(J, r)`` of a wheel: its spin inertia about the axle (the body's, with the
        joint's armature), kg m^2, and the rolling radius, m."""
        w = next(w for w in self.wheels if w.name == name)
        j = float(self.model.body_inertia[w.body][1] + self.model.dof_armature[w.spin_dof])
        return j, self.rolling_radius_m

    def geometry(self) -> dict:
        return {
            "wheel_radius_m": self.rolling_radius_m,
            "wheel_width_m": self.wheel_width_m,
            "chassis_size_m": self.chassis_size_m,
            "wheel_positions_m": dict(self.wheel_positions_m),
            "mass_kg": self.mass_kg,
        }


def euler_zyx(quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(yaw, pitch, roll) [rad] of an (n, 4) array of unit quaternions (w, x, y, z)."""
    w, x, y, z = np.asarray(quat_wxyz, dtype=float).reshape(-1, 4).T
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    return yaw, pitch, roll


def heading_velocity(
    yaw_rad: np.ndarray, vwx_mps: np.ndarray, vwy_mps: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame velocity (vwx, vwy) in the heading frame: (forward, leftward) [m/s]."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return vwx_mps * c + vwy_mps * s, -vwx_mps * s + vwy_mps * c
