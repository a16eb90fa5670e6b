"""Plain-Python oracle of a whole stop: the per-step loop brakesim had before its stepping
loop was compiled, on Python floats, with MuJoCo stepped by ``mujoco.mj_step1`` /
``mujoco.mj_step2``.

Each step: the end of settling (the car moves to x = 0) and of the duration; ``mj_step1``;
the driver's torque (:func:`oracle.driver.pedal_profile` times the full-pedal torques) and
steering (:func:`oracle.driver.steer_profile`, or :class:`oracle.driver.YawHoldDriver` fed
the heading and its wrapped rate); the contact (:func:`oracle.contact.contact_python` with
the oracle road lookup and the tyres' ISO-W ``forces``); at the controller period the
sensors (:class:`oracle.sensors.OracleSensors`) and the controllers (oracle.control), the
demand held in between, never above the driver's; select-low; the EMB input
``u = clip(demand, 0, T_max)`` moved by at most the rate steps; one log row; ``mj_step2``;
the brake work and the brake for the next step (``qfrc_applied = -T sign(omega)`` while
``|omega| > max(0.5, 4 horizon |qacc|)``, else the joint's ``frictionloss = T``); the end
tests (stopped for ``stop_hold_s``, bad acceleration, runaway speed).

brakesim supplies only data: the :class:`~brakesim.vehicle.Vehicle` (model, addresses),
the :class:`~brakesim.road.Road`, the tyre objects (``forces``, relaxation lengths, peak
friction) and the EMB parameters. :func:`run_scenario_stop` builds a stop from a
scenario with ``brakesim.runner.prepare``, for those objects only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from oracle.contact import contact_python
from oracle.control import make_oracle
from oracle.driver import YawHoldDriver, YawRate, heading, pedal_profile, steer_profile
from oracle.road import surface_index
from oracle.sensors import OracleSensors

SLIDE_MIN_RADPS = 0.5
SLIDE_MARGIN = 4.0


@dataclass
class OracleStop:
    """What the oracle logged, one row per settled step (wheel series: wheel name -> list)."""

    time_s: list = field(default_factory=list)
    x_m: list = field(default_factory=list)
    y_m: list = field(default_factory=list)
    vx_world_mps: list = field(default_factory=list)
    vy_world_mps: list = field(default_factory=list)
    steer_rad: list = field(default_factory=list)
    wheels: dict = field(default_factory=dict)  # name -> {column -> list}
    states: dict = field(default_factory=dict)  # controlled wheel name -> FSM state names
    status: str = "ok"
    message: str = ""
    steps: int = 0
    energy: dict = field(default_factory=dict)

    def arrays(self, name: str, column: str) -> np.ndarray:
        return np.asarray(self.wheels[name][column], dtype=float)


WHEEL_COLUMNS = ("omega_radps", "v_long_mps", "slip", "fx_n", "fy_n", "fz_n",
                 "brake_torque_cmd_nm", "brake_torque_nm", "driver_torque_nm")


def brake_horizon_s(model, dof: int) -> float:
    """The larger of dt and ``1 / b``, ``b = 2 / (dmax timeconst)`` of the joint friction."""
    dt = float(model.opt.timestep)
    ref = model.dof_solref[dof]
    if ref[0] <= 0.0:
        b = -float(ref[1])
    else:
        b = 2.0 / (float(model.dof_solimp[dof][1]) * max(float(ref[0]), 2.0 * dt))
    return max(dt, 1.0 / b) if b > 0.0 else dt


class OracleLoop:
    """One stop, stepped in plain Python (see the module docstring)."""

    def __init__(self, *, vehicle, tyre, road, v0_mps, duration_s, brake, steer,
                 controllers, sensor_params, contact, stop, select_low=()) -> None:
        self.veh, self.road = vehicle, road
        self.m = vehicle.model
        self.d = mujoco.MjData(self.m)
        self.dt = vehicle.dt_s
        self.v0, self.duration = float(v0_mps), float(duration_s)
        self.brake, self.steer = brake, steer
        self.stop = stop
        names = vehicle.wheel_names
        self.names = names
        self.groups = [tuple(names.index(w) for w in g) for g in select_low]
        self.front_of = [names.index(vehicle.front_of[n]) for n in names]
        self._contact_setup(tyre, contact)
        self._control_setup(controllers, sensor_params)
        self._emb_setup()
        self.log = OracleStop(wheels={n: {c: [] for c in WHEEL_COLUMNS} for n in names},
                              states={names[i]: [] for i, c in enumerate(self.ctrls)
                                      if c is not None})

    def _contact_setup(self, tyre, cp) -> None:
        veh, m, d = self.veh, self.m, self.d
        wheels = veh.wheels
        nw = len(wheels)
        mujoco.mj_forward(m, d)
        weight = veh.mass_kg * -m.opt.gravity[2]
        front_share = veh.static_load_split(d)
        n_front = sum(1 for w in wheels if w.is_front)
        fz0 = [weight * (front_share / n_front if w.is_front
                         else (1 - front_share) / (nw - n_front)) for w in wheels]
        t0 = tyre.on_surface("dry_asphalt")
        self.carcass, self.state = [], []
        for i in range(nw):
            ck = -t0.forces(-1e-4, 0.0, fz0[i])[0] / 1e-4
            ca = t0.forces(0.0, -1e-4, fz0[i])[1] / 1e-4  # brakesim's slip angle 1e-4
            sx, sy = t0.relaxation_length_x(fz0[i]), t0.relaxation_length_y(fz0[i])
            self.carcass.append((ck / sx, ca / sy))
            self.state.append([0.0, 0.0, sx, sy, 0.0, 0.0])
        tyres = [tyre.on_surface(s) for s in self.road.surfaces]
        # the oracle's (old) inputs: ISO-W kappa, brakesim's slip angle
        self.forces = [lambda k, a, fz, t=t: t.forces(k, -a, fz) for t in tyres]
        self.pmu = [t.peak_mu_x(sum(fz0) / nw) for t in tyres]
        self.idx = [(w.pos_adr, w.vel_adr, w.axis_adr, w.omega_adr, 6 * w.body)
                    for w in wheels]
        self.consts = (veh.rolling_radius_m, veh.unloaded_radius_m, veh.tyre_stiffness_npm,
                       veh.tyre_damping_nspm, self.dt, cp.stick_speed_mps, cp.slide_speed_mps,
                       cp.stick_damping_nspm, cp.min_relaxation_m, cp.slip_speed_floor_mps)
        road = self.road
        self.surface_of = lambda x, y: surface_index(road, x, y)
        self.out = [[0.0] * 13 for _ in range(nw)]

    def _control_setup(self, controllers, sensor_params) -> None:
        self.ctrls = [make_oracle(controllers[n]) if n in controllers else None
                      for n in self.names]
        live = [c for c in self.ctrls if c is not None]
        self.n_ctrl = round(live[0].sample_time_s / self.dt) if live else 1
        self.sensors = (OracleSensors(sensor_params, sample_time_s=self.n_ctrl * self.dt)
                        if live else None)

    def _emb_setup(self) -> None:
        veh, m, dt = self.veh, self.m, self.dt
        emb = [veh.actuator_params[w.name] for w in veh.wheels]
        self.t_max = [e.max_torque_nm for e in emb]
        self.rate_up = [e.rate_limit_nmps * dt for e in emb]
        self.rate_down = [e.release_rate_nmps * dt for e in emb]
        self.act_adr = [int(m.actuator_actadr[w.actuator]) for w in veh.wheels]
        self.dofs = [w.spin_dof for w in veh.wheels]
        self.slide_k = [SLIDE_MARGIN * brake_horizon_s(m, q) for q in self.dofs]
        self.cmd = [0.0] * len(emb)
        self.demand = [0.0] * len(emb)

    # ------------------------------------------------------------------ the step
    def run(self) -> OracleStop:
        m, d, veh = self.m, self.d, self.veh
        friction = m.dof_frictionloss.copy()
        veh.set_speed(d, self.v0)
        mujoco.mj_forward(m, d)
        for i, q in enumerate(self.dofs):
            m.dof_frictionloss[q] = d.act[self.act_adr[i]]
        self.t_start = d.time + self.stop["settle_s"]
        self.settled = self.stop["settle_s"] <= 0
        self.steps, self.still_since = 0, None
        self.e_brake = self.e_tyre = 0.0
        self.yaw_rate = YawRate()
        try:
            while self._step():
                pass
        finally:
            m.dof_frictionloss[:] = friction
        self.log.steps = self.steps
        self.log.energy = {"brake_J": self.e_brake, "tyre_J": self.e_tyre}
        return self.log

    def _step(self) -> bool:
        """One physics step; False when the run is over."""
        d, dt = self.d, self.dt
        if not self.settled and d.time >= self.t_start - 0.5 * dt:
            self.settled = True
            self.veh.shift_x(d, -self.veh.chassis_x(d))
            self.t_start = d.time
        t_rel = d.time - self.t_start
        if self.settled and t_rel >= self.duration - 0.5 * dt:
            return False
        mujoco.mj_step1(self.m, d)
        sd = d.sensordata.tolist()
        drv, steer = self._driver(t_rel, sd)
        e, bad = contact_python(sd, self.idx, self.carcass, self.consts, self.state,
                                self.surface_of, self.forces, self.pmu,
                                d.xfrc_applied.reshape(-1), self.out)
        if bad >= 0:
            return self._fail(f"non-finite tyre state at wheel {self.names[bad]} "
                              f"(omega = {sd[self.idx[bad][3]]:.6g} rad/s)")
        self.e_tyre += e
        self._demands(drv, steer)
        self._emb_input(steer)
        if self.settled:
            self._log_row(t_rel, sd, drv, steer)
        mujoco.mj_step2(self.m, d)
        self._brake_mode()
        return self._end_tests(sd)

    def _fail(self, what: str) -> bool:
        when = "while settling on the springs, " if not self.settled else ""
        self.log.status = "diverged"
        self.log.message = f"{when}t = {self.d.time - self.t_start:.4f} s: {what}"
        return False

    def _driver(self, t_rel: float, sd: list) -> tuple[list, float]:
        nw = len(self.names)
        if not self.settled:
            return [0.0] * nw, 0.0
        pedal, full = self.brake
        x = pedal(t_rel)
        drv = [x * q for q in full]
        if getattr(self.steer, "feedback", False):
            q = self.veh.chassis_quat_adr
            yaw = heading(sd[q], sd[q + 1], sd[q + 2], sd[q + 3])
            return drv, self.steer(t_rel, yaw, self.yaw_rate(yaw, self.dt))
        return drv, self.steer(t_rel)

    def _demands(self, drv: list, steer: float) -> None:
        """The demand of every wheel: the driver's, or the controllers' at their period."""
        nw = len(drv)
        if not self.settled or self.sensors is None:
            self.demand = list(drv)
        elif self.steps % self.n_ctrl == 0:
            d = self.d
            applied = [float(d.act[a]) for a in self.act_adr]
            steer_w = [steer if w.steer_actuator >= 0 else 0.0 for w in self.veh.wheels]
            angles = [float(d.qpos[w.spin_qpos]) for w in self.veh.wheels]
            meas = self.sensors.measure(
                d.time, [o[0] for o in self.out], [self.veh.rolling_radius_m] * nw,
                [o[1] for o in self.out], drv, applied, steer_w, angles, self.front_of)
            self.demand = [drv[i] if c is None else c.update(meas[i])
                           for i, c in enumerate(self.ctrls)]
        else:  # zero-order hold, never above the driver's
            self.demand = [drv[i] if c is None or drv[i] < self.demand[i] else self.demand[i]
                           for i, c in enumerate(self.ctrls)]
        for g in self.groups:
            low = min(self.demand[i] for i in g)
            for i in g:
                self.demand[i] = low

    def _emb_input(self, steer: float) -> None:
        d = self.d
        for i, w in enumerate(self.veh.wheels):
            u = self.demand[i]
            u = 0.0 if u < 0.0 else (self.t_max[i] if u > self.t_max[i] else u)
            prev, up, down = self.cmd[i], self.rate_up[i], self.rate_down[i]
            u = prev + up if u > prev + up else (prev - down if u < prev - down else u)
            self.cmd[i] = u
            d.ctrl[w.actuator] = u
            if w.steer_actuator >= 0:
                d.ctrl[w.steer_actuator] = steer

    def _log_row(self, t_rel: float, sd: list, drv: list, steer: float) -> None:
        lg, veh = self.log, self.veh
        p, v = veh.chassis_pos_adr, veh.chassis_vel_adr
        lg.time_s.append(t_rel)
        lg.x_m.append(sd[p])
        lg.y_m.append(sd[p + 1])
        lg.vx_world_mps.append(sd[v])
        lg.vy_world_mps.append(sd[v + 1])
        lg.steer_rad.append(steer)
        for i, name in enumerate(self.names):
            o, col = self.out[i], lg.wheels[name]
            for k, c in enumerate(("omega_radps", "v_long_mps", "slip")):
                col[c].append(o[k])
            col["fx_n"].append(o[4])
            col["fy_n"].append(o[5])
            col["fz_n"].append(o[6])
            col["brake_torque_cmd_nm"].append(self.cmd[i])
            col["brake_torque_nm"].append(float(self.d.act[self.act_adr[i]]))
            col["driver_torque_nm"].append(drv[i])
            if self.ctrls[i] is not None:
                lg.states[name].append(str(self.ctrls[i].state))

    def _brake_mode(self) -> None:
        """The brake work of the step, and the brake for the next one."""
        m, d, dt = self.m, self.d, self.dt
        for q in self.dofs:
            om = float(d.qvel[q])
            self.e_brake -= (float(d.qfrc_constraint[q]) + float(d.qfrc_applied[q])) * om * dt
        for i, q in enumerate(self.dofs):
            om = float(d.qvel[q])
            tb = float(d.act[self.act_adr[i]])
            lim = max(self.slide_k[i] * abs(float(d.qacc[q])), SLIDE_MIN_RADPS)
            if om > lim:
                m.dof_frictionloss[q], d.qfrc_applied[q] = 0.0, -tb
            elif om < -lim:
                m.dof_frictionloss[q], d.qfrc_applied[q] = 0.0, tb
            else:
                m.dof_frictionloss[q], d.qfrc_applied[q] = tb, 0.0

    def _end_tests(self, sd: list) -> bool:
        """Count the step; False when the run ended."""
        if not self.settled:
            return True
        self.steps += 1
        d = self.d
        if self.steps & 255 == 0 and d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number:
            return self._fail("MuJoCo reports a bad acceleration (mjWARN_BADQACC): the "
                              "state is unstable at this timestep")
        v = self.veh.chassis_vel_adr
        speed = math.hypot(sd[v], sd[v + 1])
        if not speed < 2.0 * self.v0 + 10.0:
            return self._fail(f"speed {speed:.3g} m/s exceeds 2 v0 + 10 m/s: energy is "
                              "being created")
        if speed < self.stop["stop_speed_mps"]:
            if self.still_since is None:
                self.still_since = d.time
            elif d.time - self.still_since >= self.stop["stop_hold_s"]:
                return False
        else:
            self.still_since = None
        return True


def oracle_steering(p):
    """The oracle's steering of a ``brakesim.scenario.SteerProfile``."""
    base = steer_profile(p)
    if p.profile != "yaw_hold":
        return base
    return YawHoldDriver(base, k_yaw=p.yaw_gain, k_rate=p.yaw_rate_gain_s,
                         max_angle_rad=math.radians(p.max_angle_deg))


def run_scenario_stop(scenario) -> OracleStop:
    """The oracle's stop of a :class:`brakesim.scenario.Scenario`: the vehicle, tyre, road,
    controllers' parameters and sensor parameters from ``brakesim.runner.prepare``; the
    driver and every law from the oracle."""
    from brakesim.runner import prepare
    from brakesim.sim import TyreContactParams

    kw = prepare(scenario)
    veh = kw["vehicle"]
    b = scenario.driver.brake
    full = [b.front_torque_nm if w.is_front else b.rear_torque_nm for w in veh.wheels]
    sensors = kw["sensors"]
    o = kw["options"]
    stop = {"settle_s": o.settle_s, "stop_speed_mps": o.stop_speed_mps,
            "stop_hold_s": o.stop_hold_s}
    return OracleLoop(
        vehicle=veh, tyre=kw["tyre"], road=kw["road"], v0_mps=kw["v0_mps"],
        duration_s=kw["duration_s"], brake=(pedal_profile(b), full),
        steer=oracle_steering(scenario.driver.steer), controllers=kw["controllers"],
        sensor_params=sensors.params if sensors is not None else None,
        contact=TyreContactParams(), stop=stop, select_low=kw["select_low"]).run()
