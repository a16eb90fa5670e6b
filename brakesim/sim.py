"""``simulate(*, ...)``: one stop, stepped with MuJoCo, tyre forces from brakesim.

Each physics step of ``dt`` does, in this order:

1. ``mj_step1`` (positions and velocities, fresh sensors); the brake acts as dry friction
   with the EMB's applied torque (its actuator state, written after the previous
   ``mj_step2``): near rest it is the wheel joint's ``frictionloss``, so a locked wheel stays
   locked and never spins backwards; while the wheel spins too fast to stop within a few
   steps it is the same torque against the spin in ``qfrc_applied`` (there the friction
   constraint transmits exactly its full torque, so both are one Coulomb brake; the direct
   torque spares MuJoCo's constraint solver, half the cost of a step);
2. tyre forces at each contact patch from the fresh state (:mod:`brakesim.contact`): the
   vertical load from the tyre's radial deflection (``Fz >= 0``; a lifted wheel has no
   force), the transient slip states, the tyre model on the surface under the wheel,
   applied through ``xfrc_applied`` at the patch (force plus the moment about the centre);
3. driver demand ``T_dr(t)`` per wheel; at the control period the sensors measure this
   fresh state and each wheel's controller returns its demand (zero-order hold in between,
   never above the driver's torque);
4. the EMB input: saturation and rate limit on the demand, written to the actuator's
   ``ctrl`` (MuJoCo adds the delay and the first-order lag);
5. ``mj_step2`` (actuation, acceleration, integration), then the new EMB state into the
   brake (``qfrc_applied`` or ``frictionloss``, see 1).

When every part of a run has a compiled twin (the tyres Burckhardt or Magic Formula, the
controllers and sensors of brakesim, the runner's pedal or any Python profile evaluated
ahead, the heading-holding driver) the whole loop runs compiled
(:mod:`brakesim._fused_numba`, MuJoCo's step called from it) and gives the same Result bit
for bit; ``accelerate=False`` runs the plain-Python reference.

Transient slip (relaxation). The tread is joined to the rim by a carcass spring of
stiffness ``C_x`` [N/m]; the transient slip ``lambda'`` is the slip at which the
steady-state curve gives the carcass force, and obeys

    sigma(lambda') d(lambda')/dt = (v - omega r) - |v| lambda',
    sigma(lambda') = F_x(lambda') / (lambda' C_x)     (secant relaxation length, m)

which in the linear range is the usual relaxation length ``C_kappa / C_x`` and shrinks when
the tyre slides, so that the stored deflection ``sigma lambda' = F / C_x`` stays physical
(mm, not tenths of a metre) at lock-up. Differentiating ``u = F(lambda') / C_x`` exactly
would give the tangent length ``F'(lambda') / C_x``; it vanishes at the friction peak and
turns negative beyond it (an ill-posed lag), so the secant is a deliberate regularisation:
below the peak it is longer than the tangent (1.5x at lambda = 0.03, 2x at 0.05 on dry
asphalt), i.e. the transient lag is somewhat slower than a brush model's. ``C_x`` follows
from the tyre's relaxation length at the static load on dry asphalt (it belongs to the
tyre, not to the road): ``C_x = C_kappa(Fz0) / sigma(Fz0)``. The same holds laterally for
``tan(alpha')`` with the lateral velocity. Each step advances the states by the exact
solution of the linear equation with ``sigma`` and the slip velocity held over the step.

Standstill. Slip loses its meaning as ``v -> 0``, so below ``stick_speed_mps`` the force
comes from the carcass spring alone, anchored to the road (an elasto-plastic friction
element): the deflection integrates the slip velocity, ``du/dt = v - omega r``, is bounded
by ``|C_x u| <= mu_peak Fz`` (the tread slides beyond), and ``F = -(C_x u + c (v - omega
r))``, clipped to ``mu_peak Fz``. Between ``stick_speed_mps`` and ``slide_speed_mps`` the two
forces are blended with ``(1 + cos)/2`` weights. This holds a braked car at rest on its
tyres (it rocks back by at most ``mu Fz / C_x``, a few mm) and lets a rolling wheel come to
rest without chatter at ``dt = 1 ms``. The damper ``c`` must keep ``c r^2 dt / J < 1``.
"""

from __future__ import annotations

import math
import operator
import random
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from brakesim.actuator import EmbParams
from brakesim.contact import N_OUT, OUT_COLS, ContactKernel, contact_python, numba_available
from brakesim.result import ControlSeries, Result, WheelSeries
from brakesim.road import Road
from brakesim.vehicle import Vehicle, euler_zyx, heading_velocity

BrakeProfile = Callable[[float], Sequence[float]]  # t [s] -> driver torque per wheel [N m]
SteerProfile = Callable[[float], float]  # t [s] -> road-wheel angle [rad], positive left


class SimulationDiverged(RuntimeError):
    """The state became non-finite or gained energy it cannot have."""


@dataclass(frozen=True)
class TyreContactParams:
    """Transient-slip and low-speed parameters of the tyre contact."""

    stick_speed_mps: float = 0.5  # below it the force is the anchored carcass spring [m/s]
    slide_speed_mps: float = 1.5  # above it the force is the slip model's [m/s]
    stick_damping_nspm: float = 8000.0  # carcass damper of the anchored contact [N s/m]
    min_relaxation_m: float = 0.002  # floor of the secant relaxation length [m]
    slip_speed_floor_mps: float = 0.1  # denominator floor of the logged kinematic slip [m/s]


#: The brake is MuJoCo joint friction (``frictionloss``) only near rest: while the wheel spins
#: faster than ``max(SLIDE_MIN_RADPS, SLIDE_MARGIN * |wheel acceleration| * horizon)`` it is
#: the same Coulomb torque applied directly (``qfrc_applied = -T sign(omega)``), which is what
#: the friction constraint transmits there (it is saturated; measured: exactly ``T``) at half
#: the cost of a step with constraints. ``horizon`` is :func:`brake_horizon_s`.
SLIDE_MIN_RADPS = 0.5
SLIDE_MARGIN = 4.0


def brake_horizon_s(model: mujoco.MjModel, dof: int) -> float:
    """The time [s] in which a wheel's friction constraint stops its spin: the larger of
    the timestep and ``1 / b``, ``b = 2 / (dmax timeconst)`` its reference damping (from the
    joint's ``solreffriction`` / ``solimpfriction``). Beyond ``|omega| > |a| * horizon`` the
    constraint cannot stop the wheel within a step and transmits its full torque."""
    dt = float(model.opt.timestep)
    ref = model.dof_solref[dof]
    if ref[0] <= 0.0:  # direct (stiffness, damping) form
        b = -float(ref[1])
    else:
        b = 2.0 / (float(model.dof_solimp[dof][1]) * max(float(ref[0]), 2.0 * dt))
    return max(dt, 1.0 / b) if b > 0.0 else dt


#: the smallest MuJoCo arena [bytes] the compiled loop runs with (the shipped models: 14 MB)
_MIN_ARENA_BYTES = 1 << 20


def straight(_t: float) -> float:
    """The steering profile of a straight stop: 0 rad at every time."""
    return 0.0


def simulate(
    *,
    vehicle: Vehicle | str = "full_car",
    tyre,
    road: Road | str = "dry_asphalt",
    v0_mps: float,
    duration_s: float = 20.0,
    brake: BrakeProfile | None = None,
    steer: SteerProfile | None = None,
    controllers: Mapping[str, object] | None = None,
    sensors=None,
    actuators: EmbParams | Mapping[str, EmbParams] | None = None,
    contact: TyreContactParams | None = None,
    settle_s: float = 0.5,
    stop_speed_mps: float = 0.01,
    stop_hold_s: float = 0.5,
    log_every: int = 1,
    select_low: Sequence[Sequence[str]] = (),
    on_chunk: Callable[[Result], None] | None = None,
    chunk_steps: int = 2000,
    accelerate: bool | str = "auto",
) -> Result:
    """Simulate one stop and return its frozen :class:`Result`.

    Args:
        vehicle: a :class:`Vehicle` or a shipped model name.
        tyre: a tyre model of :mod:`brakesim.tyre` (it is put on each road surface with
            ``tyre.on_surface(name)``).
        road: a :class:`Road` or a surface name for a uniform road.
        v0_mps: initial forward speed.
        duration_s: simulated time after settling [s].
        brake: driver brake torque per wheel as a function of time (default none).
        steer: road-wheel steering angle as a function of time (default straight). A steer
            object with ``feedback = True`` is called as ``steer(t, yaw_rad, yaw_rate_radps)``
            (a driver who corrects the heading, see :class:`YawHoldDriver`).
        controllers: wheel name -> controller (``brakesim.control``); wheels not named pass
            the driver torque through.
        sensors: a ``brakesim.sensors.Sensors`` (default ideal) used when controllers run.
        select_low: groups of wheels (e.g. ``[("RL", "RR")]``) whose brake demands are
            replaced by the lowest in the group each sample ("select-low", the usual rear-axle
            rule of production ABS on split-mu roads: the axle brakes as hard as its
            low-grip wheel allows and keeps its lateral grip).
        actuators: EMB parameters, one for all wheels or per wheel (used when ``vehicle``
            is a model name).
        contact: transient-slip parameters.
        settle_s: time simulated first, unlogged, with no braking, so that the car sits on
            its springs at ``v0``; the logged run starts at t = 0, x = 0 after it.
        stop_speed_mps, stop_hold_s: the run ends once the speed stayed below
            ``stop_speed_mps`` for ``stop_hold_s``.
        log_every: log one sample every this many physics steps.
        on_chunk: called with each chunk of logged samples (a partial :class:`Result`) as the
            run goes, so a recorder can stream; the last chunk comes before return.
        chunk_steps: samples per chunk for ``on_chunk``.
        accelerate: run compiled with numba (``brakesim.contact``, and the whole loop when
            every part has a compiled twin, ``brakesim._fused_numba``): ``"auto"`` when
            numba is installed and every tyre is Burckhardt or Magic Formula, ``True`` to
            require it, ``False`` for the plain-Python reference path.
    """
    if isinstance(vehicle, str):
        vehicle = Vehicle(vehicle, actuators=actuators)
    elif actuators is not None:
        raise ValueError("actuators= applies when vehicle is a model name; a Vehicle "
                         "carries its own (Vehicle(model, actuators=...))")
    if isinstance(road, str):
        road = Road(road)
    contact = contact or TyreContactParams()
    if not v0_mps >= 0:
        raise ValueError(f"v0_mps must be >= 0, got {v0_mps!r}")
    if not duration_s > 0:
        raise ValueError(f"duration_s must be > 0, got {duration_s!r}")
    if log_every < 1:
        raise ValueError(f"log_every must be >= 1, got {log_every!r}")
    loop = _Loop(vehicle, tyre, road, contact, controllers, sensors)
    from brakesim.tyre import Burckhardt, MagicFormula

    can = numba_available() and all(isinstance(t, (Burckhardt, MagicFormula))
                                    for t in loop.tyres)
    if accelerate is True and not can:
        raise ValueError("accelerate=True needs numba (a brakesim dependency) and "
                         "Burckhardt or Magic Formula tyres on every surface")
    if accelerate not in (True, False, "auto"):
        raise ValueError(f"accelerate must be True, False or 'auto', got {accelerate!r}")
    loop.accelerate = can if accelerate == "auto" else bool(accelerate)
    names = vehicle.wheel_names
    groups = []
    for g in select_low:
        if not g:
            raise ValueError("select_low: a group names no wheel")
        missing = [w for w in g if w not in names]
        if missing:
            raise ValueError(f"select_low names unknown wheels {missing}; wheels are "
                             f"{', '.join(names)}")
        groups.append(tuple(names.index(w) for w in g))
    loop.select_low = tuple(groups)
    return loop.run(
        v0_mps=float(v0_mps),
        duration_s=float(duration_s),
        brake=brake,
        steer=steer or straight,
        settle_s=float(settle_s),
        stop_speed_mps=float(stop_speed_mps),
        stop_hold_s=float(stop_hold_s),
        log_every=int(log_every),
        on_chunk=on_chunk,
        chunk_steps=int(chunk_steps),
    )


# Column layout of one logged chassis row; wheels are logged as brakesim.contact rows.
_CHASSIS_COLS = ("t", "x", "y", "z", "qw", "qx", "qy", "qz", "vwx", "vwy", "drv_brake", "steer")
_NC = len(_CHASSIS_COLS)


class _Loop:
    """The stepping loop of one run (state kept in plain Python floats)."""

    def __init__(self, vehicle: Vehicle, tyre, road: Road, contact, controllers, sensors):
        self.vehicle = vehicle
        self.road = road
        self.contact = contact
        self.tyres = [tyre.on_surface(s) for s in road.surfaces]
        self.peak_mu = [_peak_mu(s) for s in road.surfaces]
        self.controllers = dict(controllers or {})
        unknown = set(self.controllers) - set(vehicle.wheel_names)
        if unknown:
            raise ValueError(
                f"controllers name unknown wheels {sorted(unknown)}; this model's wheels are "
                f"{', '.join(vehicle.wheel_names)}"
            )
        self.sensors = sensors
        self.tyre = tyre

    # The loop is long on purpose: every per-step quantity lives in a local variable.
    def run(self, *, v0_mps, duration_s, brake, steer, settle_s, stop_speed_mps, stop_hold_s,
            log_every, on_chunk, chunk_steps) -> Result:
        veh = self.vehicle
        m = veh.model
        d = veh.run_data()
        dt = veh.dt_s
        wheels = veh.wheels
        nw = len(wheels)
        r = veh.rolling_radius_m
        r0 = veh.unloaded_radius_m
        kz = veh.tyre_stiffness_npm
        cz_damp = veh.tyre_damping_nspm
        c = self.contact
        v_stick, v_slide = c.stick_speed_mps, c.slide_speed_mps
        if not 0 <= v_stick < v_slide:
            raise ValueError("contact: need 0 <= stick_speed_mps < slide_speed_mps")
        c_stick = c.stick_damping_nspm
        sig_min = c.min_relaxation_m
        v_floor = c.slip_speed_floor_mps
        road_index = self.road.surface_index
        forces = [t.forces for t in self.tyres]
        rate_step = [veh.actuator_params[w.name].rate_limit_nmps * dt for w in wheels]
        rate_down = [veh.actuator_params[w.name].release_rate_nmps * dt for w in wheels]
        t_max = [veh.actuator_params[w.name].max_torque_nm for w in wheels]
        act_adr = [int(m.actuator_actadr[w.actuator]) for w in wheels]
        act_id = [w.actuator for w in wheels]
        steer_id = [w.steer_actuator for w in wheels]
        steer_ids = sorted({s for s in steer_id if s >= 0})
        dofs = [w.spin_dof for w in wheels]
        bodies6 = [6 * w.body for w in wheels]
        pos_a = [w.pos_adr for w in wheels]
        vel_a = [w.vel_adr for w in wheels]
        axis_a = [w.axis_adr for w in wheels]
        om_a = [w.omega_adr for w in wheels]
        cpos = veh.chassis_pos_adr
        cquat = veh.chassis_quat_adr
        cvel = veh.chassis_vel_adr
        # memoryviews: element access is ~3x cheaper than numpy scalar indexing
        frictionloss = memoryview(m.dof_frictionloss)
        frictionloss_model = m.dof_frictionloss.copy()  # restored when the run ends
        ctrl = memoryview(d.ctrl)
        act = memoryview(d.act) if m.na else [0.0]
        xfrc = memoryview(d.xfrc_applied).cast("B").cast("d")
        single_surface = len(self.road.surfaces) == 1
        qpos_tolist = d.qpos.tolist
        act_tolist = d.act.tolist if m.na else (lambda: [0.0])
        qvel = memoryview(d.qvel)
        qacc = memoryview(d.qacc)
        qfrc_c = memoryview(d.qfrc_constraint)
        qfrc_app = memoryview(d.qfrc_applied)
        # the brake as an applied torque while the wheel slides, as joint friction near rest
        slide_k = [SLIDE_MARGIN * brake_horizon_s(m, w.spin_dof) for w in wheels]
        slide_min = SLIDE_MIN_RADPS

        # Static load per wheel for the carcass stiffness (the chassis CoG splits the weight).
        mujoco.mj_forward(m, d)
        weight = veh.mass_kg * -m.opt.gravity[2]
        front_share = veh.static_load_split(d)
        n_front = sum(1 for w in wheels if w.is_front)
        fz0 = [
            weight * (front_share / n_front if w.is_front else (1 - front_share) / (nw - n_front))
            for w in wheels
        ]
        # Carcass stiffnesses from the tyre's slip stiffness and relaxation lengths at Fz0.
        cx_carc, cy_carc, sig_x, sig_y = [], [], [], []
        t0 = self.tyre.on_surface("dry_asphalt")  # the carcass is the tyre's, not the road's
        for i in range(nw):
            ck = -t0.forces(-1e-4, 0.0, fz0[i])[0] / 1e-4
            ca = t0.forces(0.0, 1e-4, fz0[i])[1] / 1e-4
            sx = t0.relaxation_length_x(fz0[i])
            sy = t0.relaxation_length_y(fz0[i])
            cx_carc.append(ck / sx)
            cy_carc.append(ca / sy)
            sig_x.append(sx)
            sig_y.append(sy)
        # peak friction per surface at the static load, bounding the anchored contact
        pmu = [t.peak_mu_x(sum(fz0) / nw) for t in self.tyres]
        self.peak_mu = pmu  # the tyre's own peak friction per surface (logged as mu)
        # contact state per wheel: lambda', tan(alpha'), sigma_x, sigma_y, u_x, u_y
        state = [[0.0, 0.0, sig_x[i], sig_y[i], 0.0, 0.0] for i in range(nw)]
        out = [[0.0] * N_OUT for _ in range(nw)]
        c_idx = [(pos_a[i], vel_a[i], axis_a[i], om_a[i], bodies6[i]) for i in range(nw)]
        carcass = [(cx_carc[i], cy_carc[i]) for i in range(nw)]
        consts = (r, r0, kz, cz_damp, dt, v_stick, v_slide, c_stick, sig_min, v_floor)
        surface_of = (lambda x, y: 0) if single_surface else road_index
        kern = None
        if self.accelerate:
            kern = ContactKernel(c_idx, carcass, consts, state, self.road, self.tyres, pmu)
            kern_step = kern.step
            kern_out = kern.out
            sd_array = d.sensordata
            xfrc_np = d.xfrc_applied.reshape(-1)
        cmd = [0.0] * nw  # rate-limited, saturated EMB input
        demand = [0.0] * nw  # torque demand reaching the EMB (driver or controller)
        ctrls = [self.controllers.get(w.name) for w in wheels]
        has_ctrl = any(cc is not None for cc in ctrls)
        n_ctrl = 1
        if has_ctrl:
            periods = {round(cc.sample_time_s / dt) for cc in ctrls if cc is not None}
            for cc in ctrls:
                if cc is not None:
                    n = cc.sample_time_s / dt
                    if abs(n - round(n)) > 1e-6 or round(n) < 1:
                        raise ValueError(
                            f"controller sample time {cc.sample_time_s} s is not a whole "
                            f"number of physics steps dt = {dt} s"
                        )
                    cc.reset()
            if len(periods) != 1:
                raise ValueError("all controllers must share one sample time")
            n_ctrl = periods.pop()
        sensors = self.sensors
        if has_ctrl and sensors is None:
            from brakesim.sensors import Sensors

            sensors = Sensors(sample_time_s=n_ctrl * dt)
        elif sensors is not None:
            sensors.reset()  # a run starts with no sensor history, like its controllers
        front_of = [veh.wheel_names.index(veh.front_of[w.name]) for w in wheels]
        # slip_pid on every controlled wheel with ideal sensors: the compiled controllers of
        # brakesim._batch_numba (the same arithmetic as brakesim.control, checked in tests)
        bank = None
        if has_ctrl and self.accelerate and kern is not None:
            bank = _compiled_bank(ctrls, sensors, dt, n_ctrl)
        if bank is not None:
            from brakesim import _batch_numba as bn
            from brakesim._batch_control import sensor_row as bc_sensor_row

            control_bank = bn.control_bank
            cpar, cst = bank
            drv_np = np.zeros(nw)
            steer_np = np.zeros(nw)
            demand_np = np.zeros(nw)
            act_np = d.act
            act_adr_np = np.asarray(act_adr, dtype=np.int64)
            front_np = np.asarray(front_of, dtype=np.int64)
            spar_np = np.asarray(bc_sensor_row(sensors.params, sensors.sample_time_s))
            enc_np = np.zeros((nw, int(spar_np[bn.SP_WIN]) + 1, 2))
            encn_np = np.zeros((nw, 2), dtype=np.int64)
            meas_np = np.zeros((nw, 5))
            spin_np = np.array([w.spin_qpos for w in wheels], dtype=np.int64)
            bank_noise = np.zeros(nw)
            noise_std = float(sensors.params.omega_noise_std_radps)
            gauss = random.Random(sensors.params.seed).gauss  # the sensor's draws, in order
            self._bank_rows = [i for i in range(nw) if ctrls[i] is not None]
            self._bank_cols = [bn.FSM, bn.SETPOINT, bn.MEASURED, bn.DRIVER, bn.CONTR]
        # the controllers' telemetry, read in C: (state, active, set-point, measured, ...)
        telemetry = operator.attrgetter("state", "active", "setpoint", "measured",
                                        "driver_torque_nm", "controller_torque_nm")
        ctrl_objs = [cc for cc in ctrls if cc is not None]
        ctrl_log: list[tuple] = []

        veh.set_speed(d, v0_mps)
        mujoco.mj_forward(m, d)
        if hasattr(steer, "reset"):
            steer.reset()
        for i in range(nw):
            frictionloss[dofs[i]] = act[act_adr[i]]
        groups = getattr(self, "select_low", ())
        # MuJoCo's own errors (an arena too small) end the process when its step is called
        # from compiled code: models that could overflow theirs run the per-step loop,
        # which raises them
        if (kern is not None and (bank is not None or not has_ctrl) and m.na
                and (not getattr(steer, "feedback", False) or type(steer) is YawHoldDriver)
                and len(groups) <= 1 and _arena_safe(m) and _fused_available()):
            try:
                return self._run_fused(
                    d, kern, bank, brake, steer, groups, v0_mps=v0_mps,
                    duration_s=duration_s, settle_s=settle_s, stop_speed_mps=stop_speed_mps,
                    stop_hold_s=stop_hold_s, log_every=log_every, on_chunk=on_chunk,
                    chunk_steps=chunk_steps, n_ctrl=n_ctrl, rate_down=rate_down,
                    t_max=t_max, rate_step=rate_step, frictionloss_model=frictionloss_model,
                    slide_k=slide_k, slide_min=slide_min, sensors=sensors)
            finally:
                m.dof_frictionloss[:] = frictionloss_model
        omegas = [0.0] * nw
        speeds = [0.0] * nw
        radii = [r] * nw
        applied = [0.0] * nw
        steer_w = [0.0] * nw
        rows: list[tuple] = []
        wrows: list[list] = []
        chunk_start = 0
        t_start = d.time + settle_s
        settled = settle_s <= 0
        still_since = None
        status, message = "ok", ""
        v_limit = 2.0 * v0_mps + 10.0
        steps = 0
        e_brake = 0.0
        e_tyre = 0.0
        log_now = settled
        drv = [0.0] * nw
        steer_now = 0.0
        warning = d.warning
        badqacc = int(mujoco.mjtWarning.mjWARN_BADQACC)
        no_brake = [0.0] * nw
        steer_feedback = bool(getattr(steer, "feedback", False))
        # the encoder model counts edges of the true wheel angle
        spin_q = [w.spin_qpos for w in wheels]
        qpos_mv = memoryview(d.qpos)
        need_angles = bool(sensors is not None and getattr(sensors.params, "encoder_teeth", 0))
        yaw_prev = None
        select_low_groups = getattr(self, "select_low", ())
        wall0 = _time.perf_counter()
        try:
            while True:
                if not settled and d.time >= t_start - 0.5 * dt:
                    settled = log_now = True
                    veh.shift_x(d, -veh.chassis_x(d))
                    t_start = d.time
                t_rel = d.time - t_start
                if settled and t_rel >= duration_s - 0.5 * dt:
                    break
                # 1. the brake as joint friction holds the EMB's torque now (its actuator
                #    state, written after every mj_step2 below)
                # 2. positions and velocities, fresh sensors
                mujoco.mj_step1(m, d)
                sd = d.sensordata.tolist()
                if settled:
                    drv = brake(t_rel) if brake is not None else no_brake  # read, never written
                    if len(drv) != nw:
                        raise ValueError(f"brake({t_rel:.6g}) gave {len(drv)} torques for "
                                         f"{nw} wheels")
                    if steer_feedback:
                        qw_, qx_, qy_, qz_ = (sd[cquat], sd[cquat + 1], sd[cquat + 2],
                                              sd[cquat + 3])
                        yaw = math.atan2(2 * (qw_ * qz_ + qx_ * qy_),
                                         1 - 2 * (qy_ * qy_ + qz_ * qz_))
                        yaw_rate = 0.0 if yaw_prev is None else (
                            (yaw - yaw_prev + math.pi) % (2 * math.pi) - math.pi) / dt
                        yaw_prev = yaw
                        steer_now = steer(t_rel, yaw, yaw_rate)
                    else:
                        steer_now = steer(t_rel)
                # 3. tyre forces at the contact patches (brakesim.contact)
                if kern is not None:
                    de, bad = kern_step(sd_array, xfrc_np)
                    if has_ctrl and bank is None:  # Python controllers read these rows
                        out = kern_out.tolist()
                else:
                    de, bad = contact_python(sd, c_idx, carcass, consts, state, surface_of,
                                             forces, pmu, xfrc, out)
                if bad >= 0:
                    raise SimulationDiverged(
                        f"non-finite tyre state at wheel {wheels[bad].name} "
                        f"(omega = {sd[om_a[bad]]:.6g} rad/s)"
                    )
                e_tyre += de
                # 4. brake demands: the driver's, or the controllers' at their period
                if not settled:
                    demand = drv
                elif has_ctrl:
                    if steps % n_ctrl == 0 and bank is not None:
                        drv_np[:] = drv
                        for i in range(nw):
                            steer_np[i] = steer_now if steer_id[i] >= 0 else 0.0
                        if noise_std:
                            bank_noise[:] = [gauss(0.0, noise_std) for _ in range(nw)]
                        control_bank(kern_out, cpar, cst, drv_np, act_np, act_adr_np, steer_np,
                                     r, demand_np, d.time, front_np, spar_np, d.qpos,
                                     spin_np, bank_noise, enc_np, encn_np, meas_np)
                        demand = demand_np.tolist()
                    elif steps % n_ctrl == 0:
                        for i in range(nw):
                            applied[i] = act[act_adr[i]]
                            steer_w[i] = steer_now if steer_id[i] >= 0 else 0.0
                            omegas[i] = out[i][0]
                            speeds[i] = out[i][1]
                        angles = [qpos_mv[q] for q in spin_q] if need_angles else None
                        meas = sensors.measure(d.time, omegas, radii, speeds, drv, applied,
                                               steer_w, angles, front_of)
                        demand = [drv[i] if ctrls[i] is None else ctrls[i].update(meas[i])
                                  for i in range(nw)]
                    else:  # zero-order hold of the controllers, never above the driver's
                        demand = [drv[i] if ctrls[i] is None or drv[i] < demand[i]
                                  else demand[i] for i in range(nw)]
                else:
                    demand = drv
                for g in select_low_groups:
                    low = min(demand[i] for i in g)
                    demand = list(demand)
                    for i in g:
                        demand[i] = low
                # 5. EMB input: saturation and rate limit (MuJoCo adds delay and lag)
                for i in range(nw):
                    u = demand[i]
                    u = 0.0 if u < 0.0 else (t_max[i] if u > t_max[i] else u)
                    prev = cmd[i]
                    s_ = rate_step[i]
                    s_d = rate_down[i]
                    u = prev + s_ if u > prev + s_ else (prev - s_d if u < prev - s_d else u)
                    cmd[i] = u
                    ctrl[act_id[i]] = u
                for sid in steer_ids:
                    ctrl[sid] = steer_now
                if log_now:
                    rows.append((
                        t_rel, sd[cpos], sd[cpos + 1], sd[cpos + 2], sd[cquat],
                        sd[cquat + 1], sd[cquat + 2], sd[cquat + 3], sd[cvel], sd[cvel + 1],
                        max(drv) if drv else 0.0, steer_now,
                    ))
                    # wheels: the contact rows, EMB command, actuator states, driver, qpos
                    wrows.append((kern_out[:nw].copy() if kern is not None
                                  else [o[:] for o in out], cmd[:], act_tolist(), drv,
                                  qpos_tolist()))
                    if bank is not None:
                        ctrl_log.append(cst.copy())  # rows and columns picked at the end
                    elif has_ctrl:
                        ctrl_log.append([telemetry(cc) for cc in ctrl_objs])
                    if on_chunk is not None and len(rows) - chunk_start >= chunk_steps:
                        on_chunk(self._result(rows[chunk_start:], wrows[chunk_start:],
                                              ctrl_log[chunk_start:], status, message, steps,
                                              0.0, {}))
                        chunk_start = len(rows)
                # 6. dynamics
                mujoco.mj_step2(m, d)
                for i in range(nw):
                    dof = dofs[i]
                    om = qvel[dof]
                    # brake work: the torque the brake transmitted
                    e_brake -= (qfrc_c[dof] + qfrc_app[dof]) * om * dt
                    # the brake for the next step: the EMB's torque against the spin while
                    # the wheel cannot stop within a few steps, else the joint's friction
                    tb = act[act_adr[i]]
                    lim = slide_k[i] * abs(qacc[dof])
                    if lim < slide_min:
                        lim = slide_min
                    if om > lim:
                        frictionloss[dof] = 0.0
                        qfrc_app[dof] = -tb
                    elif om < -lim:
                        frictionloss[dof] = 0.0
                        qfrc_app[dof] = tb
                    else:
                        frictionloss[dof] = tb
                        qfrc_app[dof] = 0.0
                if settled:
                    steps += 1
                    log_now = steps % log_every == 0
                    if steps & 255 == 0 and warning[badqacc].number:
                        raise SimulationDiverged(
                            "MuJoCo reports a bad acceleration (mjWARN_BADQACC): the "
                            "state is unstable at this timestep"
                        )
                    speed = math.hypot(sd[cvel], sd[cvel + 1])
                    if not speed < v_limit:
                        raise SimulationDiverged(
                            f"speed {speed:.3g} m/s exceeds 2 v0 + 10 m/s: energy is being "
                            "created"
                        )
                    if speed < stop_speed_mps:
                        if still_since is None:
                            still_since = d.time
                        elif d.time - still_since >= stop_hold_s:
                            break
                    else:
                        still_since = None
        except SimulationDiverged as exc:
            status = "diverged"
            when = "while settling on the springs, " if not settled else ""
            message = f"{when}t = {d.time - t_start:.4f} s: {exc}"
        except KeyboardInterrupt:
            status = "interrupted"
            message = f"interrupted at t = {d.time - t_start:.4f} s"
        finally:
            m.dof_frictionloss[:] = frictionloss_model  # the model is left as it was given
        wall = _time.perf_counter() - wall0
        energy = {"brake_J": e_brake, "tyre_J": e_tyre}
        result = self._result(rows, wrows, ctrl_log, status, message, steps, wall, energy)
        if on_chunk is not None and len(rows) > chunk_start:
            on_chunk(self._result(rows[chunk_start:], wrows[chunk_start:],
                                  ctrl_log[chunk_start:], status, message, steps, wall, energy))
        return result

    def _run_fused(self, d, kern, bank, brake, steer, groups, *, v0_mps, duration_s, settle_s,
                   stop_speed_mps, stop_hold_s, log_every, on_chunk, chunk_steps, n_ctrl,
                   rate_down, t_max, rate_step, frictionloss_model, slide_k, slide_min,
                   sensors) -> Result:
        """The loop of :meth:`run`, compiled whole (:mod:`brakesim._fused_numba`): the same
        steps in the same order with the same arithmetic, so the same Result bit for bit."""
        from brakesim import _batch_control as bc
        from brakesim import _batch_numba as bn
        from brakesim import _fused_numba as fn

        veh = self.vehicle
        m = veh.model
        dt = veh.dt_s
        wheels = veh.wheels
        nw = len(wheels)
        if bank is not None:
            cpar, cst = bank
        else:
            cpar = np.zeros((nw, bc.N_PARAMS))
            cst = np.array([bc.reset_state(None)] * nw, dtype=float)
        has_ctrl = bool(np.any(cpar[:, bn.HAS] != 0.0))
        pedal = np.zeros(8)  # kind "none"
        full = np.zeros(nw)
        # a pedal profile and no steering run in the loop; any other Python profile is
        # evaluated ahead, a table at a time, at the times the loop will reach
        # the pedal twin only for the runner's own brake function (a wrapper that copied its
        # attributes is a Python profile), with one torque per wheel
        pedal_ok = brake is None or (
            getattr(brake, "pedal_of", None) is brake
            and len(getattr(brake, "pedal_row", ())) == 8
            and len(getattr(brake, "full_nm", ())) == nw)
        tables = not (steer is straight and pedal_ok)
        if brake is not None and not tables:
            pedal = np.asarray(brake.pedal_row, dtype=float)
            full = np.asarray(brake.full_nm, dtype=float)
        yaw = np.zeros(8)  # a heading-holding driver: gains and state (_fused_numba.yaw_hold)
        base = steer
        if type(steer) is YawHoldDriver:
            tables = True
            base = steer.base
            yaw[:4] = 1.0, steer.k_yaw, steer.k_rate, steer.max_angle_rad
        n_table = 512
        drv_table = np.zeros((n_table, nw))
        steer_table = np.zeros(n_table)
        table_at = np.zeros(2, dtype=np.int64)  # settled step of row 0, valid rows
        steered = np.array([w.steer_actuator >= 0 for w in wheels], dtype=np.int64)
        front_of = [veh.wheel_names.index(veh.front_of[w.name]) for w in wheels]
        pending: list[BaseException] = []  # a profile's exception, raised when its time comes

        def fill_tables() -> None:
            if pending:
                raise pending[0]
            t = tm[0]
            table_at[0] = steps[0]
            j = 0
            while j < n_table:
                t_rel = t - t_start
                if t_rel >= duration_s - 0.5 * dt:  # the loop ends before this step
                    break
                try:
                    if brake is not None:
                        v = brake(t_rel)
                        if len(v) != nw:
                            raise ValueError(f"brake({t_rel:.6g}) gave {len(v)} torques for "
                                             f"{nw} wheels")
                        drv_table[j] = v
                    steer_table[j] = base(t_rel)
                except (Exception, KeyboardInterrupt) as exc:  # raised at its own step
                    pending.append(exc)
                    break
                t += dt  # as MuJoCo advances d.time
                j += 1
            table_at[1] = j
        i64 = np.int64
        act_adr = np.array([int(m.actuator_actadr[w.actuator]) for w in wheels], dtype=i64)
        act_id = np.array([w.actuator for w in wheels], dtype=i64)
        steer_ids = np.array(sorted({w.steer_actuator for w in wheels
                                     if w.steer_actuator >= 0}), dtype=i64)
        spin_qpos = np.array([w.spin_qpos for w in wheels], dtype=i64)
        chassis_adr = np.array([veh.chassis_pos_adr, veh.chassis_quat_adr, veh.chassis_vel_adr],
                               dtype=i64)
        dofs = np.array([w.spin_dof for w in wheels], dtype=i64)
        rear = np.array(groups[0] if groups else [0], dtype=i64)
        wpar = np.array([[(rate_down[i], t_max[i], rate_step[i]) for i in range(nw)]])
        flags = np.array([[has_ctrl, bool(groups), n_ctrl]], dtype=i64)
        from brakesim.sensors import SensorParams

        sp = sensors.params if sensors is not None else SensorParams()
        h = sensors.sample_time_s if sensors is not None else n_ctrl * dt
        spar = np.array([bc.sensor_row(sp, h)])
        window = int(spar[0, bn.SP_WIN])
        enc = np.zeros((1, nw, window + 1, 2))
        encn = np.zeros((1, nw, 2), dtype=i64)
        meas = np.zeros((1, nw, 5))
        n_noise = 512
        noise = np.zeros((1, n_noise, nw))
        noise_at = np.zeros((1, 2), dtype=i64)  # sample of row 0, valid rows
        draws = bc.NoiseDraws(sp, nw)

        def fill_noise() -> None:
            noise_at[0, 0] = steps[0] // n_ctrl
            draws.fill(noise[0])
            noise_at[0, 1] = n_noise
        lastinfo = d.warning.lastinfo
        warn = np.lib.stride_tricks.as_strided(
            lastinfo, shape=(1, len(lastinfo), 2),
            strides=(0, lastinfo.strides[0], lastinfo.itemsize))
        width = bn.N_CHASSIS + (bn.N_WHEEL_Q + bn.N_CTRL_Q) * nw
        if on_chunk is not None:  # one chunk at a time, handed over as it fills
            cap = max(1, int(chunk_steps))
            buf = veh.chunk_buffer  # reused: a fresh one costs page faults
            if buf is None or buf.shape != (1, cap, width):
                buf = veh.chunk_buffer = np.empty((1, cap, width))
        else:  # the whole run in one buffer, the Result's series are views of it
            cap = min(int(duration_s / dt / log_every) + 2, 1 << 20)
            buf = np.empty((1, cap, width))  # pages are only touched as rows are logged
        nlog = np.zeros(1, dtype=i64)
        steps = np.zeros(1, dtype=i64)
        fail = np.zeros((1, 3))
        speed = np.zeros(1)
        tm = np.array([d.time])
        energy = np.zeros(2)  # brake, tyre work [J]
        xfrc = d.xfrc_applied.reshape(1, -1)
        if not np.shares_memory(xfrc, d.xfrc_applied):
            raise RuntimeError("xfrc_applied is not contiguous")
        arrays = (
            pedal, full, tables, drv_table, steer_table, table_at, tm, energy, d.qvel,
            d.qfrc_constraint,
            np.zeros(1, dtype=i64), d.sensordata[None], kern.idx, kern.consts, kern.road_f,
            kern.road_i, kern.patches, kern.carcass[None], kern.state[None], kern.coef[None],
            kern.pmu[None], kern.out[None], xfrc, d.act[None], act_adr, act_id, steer_ids,
            d.ctrl[None], d.qpos[None], spin_qpos, chassis_adr, np.zeros((1, nw)),
            np.zeros(1, dtype=i64), wpar, flags, rear, cpar[None], cst[None],
            np.zeros((1, nw)), np.zeros((1, nw)), buf, nlog, speed, fail, dofs,
            m.dof_frictionloss[None], steps, np.array([2.0 * v0_mps + 10.0]),
            np.array([stop_speed_mps]), np.array([stop_hold_s]), np.array([np.nan]), warn,
            int(mujoco.mjtWarning.mjWARN_BADQACC), d.qvel[None], d.qacc[None],
            d.qfrc_applied[None], np.asarray(slide_k, dtype=float), float(slide_min), steered,
            np.asarray(front_of, dtype=np.int64), spar, noise, noise_at, enc, encn, meas, yaw)
        run_steps = fn.run_steps
        m_addr, d_addr = m._address, d._address
        settled = settle_s <= 0
        t_start = d.time + settle_s
        parts: list[np.ndarray] = []
        status, message = "ok", ""

        def emit() -> None:  # hand a full buffer over (and to the recorder)
            parts.append(buf[0, :nlog[0]].copy())
            nlog[0] = 0
            if on_chunk is not None:
                # the per-step loop hands a chunk over before the step that filled it ends
                on_chunk(self._result_columns(parts[-1], status, message,
                                              int(steps[0]) - 1, 0.0, {}))

        wall0 = _time.perf_counter()
        try:
            if settled and tables:
                fill_tables()
            while True:
                code, _ = run_steps(m_addr, d_addr, 1 << 14, settled, t_start, dt, duration_s,
                                    n_ctrl, log_every, *arrays)
                if code == fn.SETTLE:
                    settled = True
                    veh.shift_x(d, -veh.chassis_x(d))
                    t_start = tm[0]
                    if tables:
                        fill_tables()
                elif code == fn.TABLE_END:
                    fill_tables()
                elif code == fn.NOISE_END:
                    fill_noise()
                elif code == fn.BUFFER_FULL:
                    emit()
                elif code == fn.TYRE_FAIL:
                    bad = int(fail[0, 1])
                    when = "while settling on the springs, " if not settled else ""
                    status = "diverged"
                    message = (f"{when}t = {tm[0] - t_start:.4f} s: non-finite tyre state at "
                               f"wheel {wheels[bad].name} (omega = {fail[0, 2]:.6g} rad/s)")
                    break
                elif code == fn.ENDED:
                    why = fail[0, 0]
                    if why == bn.BADQACC:
                        status = "diverged"
                        message = (f"t = {tm[0] - t_start:.4f} s: MuJoCo reports a bad "
                                   "acceleration (mjWARN_BADQACC): the state is unstable at "
                                   "this timestep")
                    elif why == bn.SPEED:
                        status = "diverged"
                        message = (f"t = {tm[0] - t_start:.4f} s: speed "
                                   f"{speed[0]:.3g} m/s exceeds 2 v0 + 10 m/s: energy is "
                                   "being created")
                    break
                elif code == fn.DURATION:
                    break
        except KeyboardInterrupt:
            status = "interrupted"
            message = f"interrupted at t = {tm[0] - t_start:.4f} s"
        finally:
            m.dof_frictionloss[:] = frictionloss_model  # the model is left as it was given
        if status == "ok" and any(isinstance(e, KeyboardInterrupt) for e in pending):
            # Ctrl-C while a table was filled, for a step the run did not reach
            status = "interrupted"
            message = f"interrupted at t = {tm[0] - t_start:.4f} s"
        if tm[0] != d.time:
            raise RuntimeError(f"the compiled loop's time {tm[0]!r} s is not MuJoCo's "
                               f"{d.time!r} s")
        wall = _time.perf_counter() - wall0
        energy_j = {"brake_J": float(energy[0]), "tyre_J": float(energy[1])}
        tail = buf[0, :nlog[0]] if on_chunk is None else buf[0, :nlog[0]].copy()
        rows = np.concatenate(parts + [tail], axis=0) if parts else tail
        result = self._result_columns(rows, status, message, int(steps[0]), wall, energy_j)
        if on_chunk is not None and len(tail):
            if len(tail) == buf.shape[1]:  # the last step filled a chunk: handed over as
                # the per-step loop does, while that step ran
                on_chunk(self._result_columns(tail, "ok", "", int(steps[0]) - 1, 0.0, {}))
            else:
                on_chunk(self._result_columns(tail, status, message, int(steps[0]), wall,
                                              energy_j))
        return result

    def _result_columns(self, arr, status, message, steps, wall, energy) -> Result:
        """The Result of rows logged by the compiled loop (``brakesim._batch_numba`` layout)."""
        from brakesim import _batch_control as bc
        from brakesim import _batch_numba as bn

        nw = len(self.vehicle.wheels)
        n = len(arr)
        b = bn.N_CHASSIS

        def block(q0, q1):  # columns q0..q1-1 of each wheel -> (n, nw, q1 - q0)
            return arr[:, b + q0 * nw:b + q1 * nw].reshape(n, q1 - q0, nw).transpose(0, 2, 1)

        outs = block(0, N_OUT)
        extra = block(N_OUT, bn.N_WHEEL_Q)
        control = {}
        names = np.array(bc.ALL_STATE_NAMES, dtype=str)
        cb = b + bn.N_WHEEL_Q * nw
        for j, wi in enumerate(self.vehicle.wheels):
            cc = self.controllers.get(wi.name)
            if cc is None or n == 0:  # no samples: no series (as the per-step loop)
                continue
            col = [arr[:, cb + nw * q + j] for q in range(bn.N_CTRL_Q)]
            code = col[0].astype(int)
            control[wi.name] = ControlSeries(
                name=wi.name, kind=cc.kind, state=names[code], active=_active(code),
                setpoint=col[1], measured=col[2], driver_torque_nm=col[3],
                controller_torque_nm=col[4])
        return self._build(arr[:, :b], outs, extra[:, :, 0], extra[:, :, 1], extra[:, :, 2],
                           extra[:, :, 3], control, status, message, steps, wall, energy)

    def _result(self, rows, wrows, ctrl_log, status, message, steps, wall, energy) -> Result:
        veh = self.vehicle
        nw = len(veh.wheels)
        m = veh.model
        arr = np.asarray(rows, dtype=float).reshape(-1, _NC)
        n = len(arr)
        outs = np.asarray([w[0] for w in wrows], dtype=float).reshape(n, nw, N_OUT)
        cmds = np.asarray([w[1] for w in wrows], dtype=float).reshape(n, nw)
        act_adr = [int(m.actuator_actadr[w.actuator]) for w in veh.wheels]
        acts = np.asarray([w[2] for w in wrows], dtype=float).reshape(n, max(m.na, 1))
        acts = acts[:, act_adr]
        drvs = np.asarray([w[3] for w in wrows], dtype=float).reshape(n, nw)
        spins = np.asarray([w[4] for w in wrows], dtype=float).reshape(n, m.nq)
        spins = spins[:, [w.spin_qpos for w in veh.wheels]]
        return self._build(arr, outs, cmds, acts, drvs, spins,
                           self._control_series(ctrl_log, n), status, message, steps, wall,
                           energy)

    def _build(self, arr, outs, cmds, acts, drvs, spins, control, status, message, steps,
               wall, energy) -> Result:
        """The Result from the logged arrays: chassis rows ``arr`` (``_CHASSIS_COLS``) and per
        wheel (``[sample, wheel]``) the contact rows, EMB command and state, driver torque and
        spin angle."""
        veh = self.vehicle
        n = len(arr)
        col = {name: arr[:, i] for i, name in enumerate(_CHASSIS_COLS)}
        t = col["t"]
        quat = arr[:, 4:8]
        yaw, pitch, roll = euler_zyx(quat)
        vx, vy = heading_velocity(yaw, col["vwx"], col["vwy"])
        ax = np.gradient(vx, t) if len(t) > 1 else np.zeros_like(t)
        wheels = {}
        r = veh.rolling_radius_m
        surfaces = self.road.surfaces
        peak = np.asarray(self.peak_mu)
        steers = np.stack([col["steer"] if wi.steer_actuator >= 0 else np.zeros(n)
                           for wi in veh.wheels])
        wquat = _wheel_quats(quat, steers, np.ascontiguousarray(spins.T))
        for j, wi in enumerate(veh.wheels):
            wc = {name: outs[:, j, i] for i, name in enumerate(OUT_COLS)}
            wc["cx"], wc["cy"], wc["cz"] = wc["px"], wc["py"], wc["pz"]
            wc["cmd"], wc["applied"], wc["driver"] = cmds[:, j], acts[:, j], drvs[:, j]
            wc["spin"] = spins[:, j]
            wc["steer"] = steers[j]
            centre = np.stack([wc["cx"], wc["cy"], wc["cz"]], axis=1)
            contact = centre.copy()
            contact[:, 2] -= r
            sidx = wc["surface"].astype(int)
            wheels[wi.name] = WheelSeries(
                name=wi.name,
                omega_radps=wc["omega"],
                speed_mps=wc["v_long"],
                slip=wc["slip"],
                slip_angle_rad=wc["alpha"],
                fx_n=wc["fx"],
                fy_n=wc["fy"],
                fz_n=wc["fz"],
                mu=peak[sidx] if len(sidx) else np.zeros(0),
                surface_index=sidx,
                brake_torque_cmd_nm=wc["cmd"],
                brake_torque_nm=wc["applied"],
                driver_torque_nm=wc["driver"],
                steer_rad=wc["steer"],
                centre_m=centre,
                contact_m=contact,
                spin_angle_rad=wc["spin"],
                quat_wxyz=wquat[j],
            )
        regions = ()
        if len(t):
            x0 = float(np.min(col["x"])) - 10.0
            x1 = float(np.max(col["x"])) + 10.0
            regions = tuple(self.road.regions(x0, x1))
        return Result(
            model=veh.name,
            dt_s=veh.dt_s,
            time_s=t,
            x_m=col["x"],
            y_m=col["y"],
            z_m=col["z"],
            yaw_rad=yaw,
            pitch_rad=pitch,
            roll_rad=roll,
            vx_mps=vx,
            vy_mps=vy,
            ax_mps2=ax,
            quat_wxyz=quat,
            wheels=wheels,
            control=control,
            driver_brake=col["drv_brake"],
            driver_steer_rad=col["steer"],
            surfaces=surfaces,
            geometry=veh.geometry(),
            road_regions=regions,
            status=status,
            message=message,
            steps=steps,
            wall_time_s=wall,
            energy=energy,
        )

    def _control_series(self, ctrl_log, n) -> dict[str, ControlSeries]:
        out: dict[str, ControlSeries] = {}
        if not ctrl_log:
            return out
        j = -1
        for wi in self.vehicle.wheels:
            cc = self.controllers.get(wi.name)
            if cc is None:
                continue
            j += 1  # ctrl_log rows hold the wheels that have a controller, in wheel order
            if isinstance(ctrl_log[0], np.ndarray):  # compiled controllers: state rows
                from brakesim._batch_control import ALL_STATE_NAMES

                tel = np.stack(ctrl_log)[:, self._bank_rows[j], self._bank_cols]
                code = tel[:, 0].astype(int)
                out[wi.name] = ControlSeries(
                    name=wi.name, kind=cc.kind,
                    state=np.array(ALL_STATE_NAMES, dtype=str)[code],
                    active=_active(code),
                    setpoint=tel[:, 1].copy(), measured=tel[:, 2].copy(),
                    driver_torque_nm=tel[:, 3].copy(), controller_torque_nm=tel[:, 4].copy(),
                )
                continue
            col = [row[j] for row in ctrl_log]
            out[wi.name] = ControlSeries(
                name=wi.name,
                kind=cc.kind,
                state=np.array([c[0] for c in col], dtype=str),
                active=np.array([c[1] for c in col], dtype=bool),
                setpoint=np.array([c[2] for c in col], dtype=float),
                measured=np.array([c[3] for c in col], dtype=float),
                driver_torque_nm=np.array([c[4] for c in col], dtype=float),
                controller_torque_nm=np.array([c[5] for c in col], dtype=float),
            )
        return out


class YawHoldDriver:
    """A driver who steers to hold the initial heading (split-mu braking).

    ``delta = delta_0(t) - k_yaw (yaw - yaw_ref) - k_rate yaw_rate``, clipped to
    ``+-max_angle_rad`` (road-wheel angle, positive left). ``yaw_ref`` is the heading at
    the first call. A proportional-derivative heading controller is the simplest of the
    classic driver models (cf. the compensatory steering of McRuer's crossover model).
    """

    feedback = True

    def __init__(self, base: SteerProfile | None = None, *, k_yaw: float = 2.0,
                 k_rate: float = 0.3, max_angle_rad: float = 0.3) -> None:
        self.base = base or straight
        self.k_yaw, self.k_rate, self.max_angle_rad = k_yaw, k_rate, max_angle_rad
        self._ref: float | None = None

    def reset(self) -> None:
        """Forget the reference heading (``simulate`` calls this at the start of a run)."""
        self._ref = None

    def __call__(self, t: float, yaw_rad: float, yaw_rate_radps: float) -> float:
        if self._ref is None:
            self._ref = yaw_rad
        err = (yaw_rad - self._ref + math.pi) % (2 * math.pi) - math.pi
        d = self.base(t) - self.k_yaw * err - self.k_rate * yaw_rate_radps
        m = self.max_angle_rad
        return m if d > m else (-m if d < -m else d)


def _compiled_bank(ctrls, sensors, dt: float, n_ctrl: int):
    """(cpar, cst) rows of the compiled controllers, or None when the run needs the Python
    ones (another controller kind)."""
    from brakesim import _batch_control as bc

    if not all(cc is None or type(cc) in bc.KINDS for cc in ctrls):
        return None
    from brakesim.sensors import Sensors

    if type(sensors) is not Sensors:  # a sensor model of the user's own
        return None
    objs = [id(cc) for cc in ctrls if cc is not None]
    if len(set(objs)) != len(objs):  # one controller object on two wheels shares its state
        return None
    cpar = np.array([bc.pack(cc) for cc in ctrls], dtype=float)
    cst = np.array([bc.reset_state(cc) for cc in ctrls], dtype=float)
    return cpar, cst


def _active(code: np.ndarray) -> np.ndarray:
    """``active`` telemetry from the compiled controllers' state codes: the FSM + PID
    controllers in ``active``, ``rule_based`` in any phase but ``off``."""
    from brakesim import _batch_control as bc

    return (code == bc.ACTIVE) | (code > bc.RULE_BASE)


def _arena_safe(m: mujoco.MjModel) -> bool:
    """Whether the model's constraints cannot outgrow its arena: MuJoCo contacts off
    (brakesim's tyres replace them; the shipped models disable them) and at least
    ``_MIN_ARENA_BYTES`` of arena."""
    if m.narena < _MIN_ARENA_BYTES:
        return False
    if m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT:
        return True
    return m.npair == 0 and not (np.any(m.geom_contype) and np.any(m.geom_conaffinity))


def _fused_available() -> bool:
    from brakesim import _fused_numba

    return _fused_numba.available()


def _peak_mu(surface: str) -> float:
    from brakesim.tyre import peak_mu

    return peak_mu(surface)


def _wheel_quats(chassis: np.ndarray, steer: np.ndarray, spin: np.ndarray) -> np.ndarray:
    """World orientation of the wheels: chassis * rot_z(steer) * rot_y(spin) (w, x, y, z).

    ``chassis`` is (n, 4); ``steer`` and ``spin`` [rad] are (wheels, n); returns
    (wheels, n, 4).
    """
    if numba_available():
        from brakesim._contact_numba import wheel_quats

        out = np.empty((steer.shape[0], steer.shape[1], 4))
        wheel_quats(np.ascontiguousarray(chassis), np.ascontiguousarray(steer),
                    np.ascontiguousarray(spin), out)
        return out
    h, g = 0.5 * steer, 0.5 * spin
    cs, ss, cy, sy = np.cos(h), np.sin(h), np.cos(g), np.sin(g)
    # rot_z(steer) * rot_y(spin) = (cs cy, -ss sy, cs sy, ss cy)
    w2, x2, y2, z2 = cs * cy, -ss * sy, cs * sy, ss * cy
    w1, x1, y1, z1 = (chassis[None, :, k] for k in range(4))
    return np.stack([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ], axis=2)
