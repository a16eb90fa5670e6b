"""Many stops stepped together: ``mujoco.batch`` for the physics, numba for the rest.

``run_batch(scenarios)`` runs the stops of many scenarios at once and returns, per scenario,
the :class:`~brakesim.result.Result` that :func:`brakesim.sim.simulate` gives on the same
scenario, bit for bit (the tests compare every series). Each step does what ``sim.simulate``
does, in the same order, for every copy:

1. the EMB's torque (actuator state ``act``) is the brake of each copy's wheel: in
   ``qfrc_applied`` while the wheel slides, else in the joint's ``frictionloss`` (an
   expanded, per-copy model field of the batch), written after the previous step;
2. ``Batch.forward(stage=mjSTAGE_VEL)``: positions, velocities and sensors, as ``mj_step1``;
3. :func:`brakesim._batch_numba.contact_control`, compiled: per copy the contact step of
   ``sim.simulate`` (:func:`brakesim._contact_numba.kernel` itself), the driver's torque,
   ``slip_pid`` at its sample period (:mod:`brakesim._batch_control`), select-low,
   saturation and rate limit into ``ctrl``, and the logged row into a preallocated buffer;
4. ``Batch.step()``: the persistent batch continues from the stages of step 2 with
   ``mj_step2``; then :func:`brakesim._batch_numba.after_step` writes the brake for the next
   step and applies the end tests (stopped, diverged).

Copies whose models differ in parameters (mass, CoG height, inertia, EMB bandwidth) share a
batch: every model array that differs from the first copy's is expanded and filled from the
copy's own compiled model. Copies whose models differ in structure (another model file, or
another EMB delay, which sizes MuJoCo's delay buffer), timestep, settling time or controller
period go to separate batches. Scenarios that share a vehicle (model, timestep, vehicle and
actuator sections) share one compiled :class:`~brakesim.vehicle.Vehicle`.

Scope (:func:`unsupported` says why a scenario is outside it): uniform roads, the Burckhardt
tyre, the ideal sensor, straight stops (no steering), any controller (``none``,
``slip_pid``, ``relative_slip``, ``deceleration``, ``rule_based``),
numba installed. Anything else raises ``ValueError`` (run it with ``sim.simulate``;
:func:`brakesim.sweep.run_sweep` does so by itself).

The Result of a batched run holds every series of ``sim.simulate``'s; ``energy`` is empty
(the brake work needs the constraint forces, which the batch does not copy out).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from brakesim import _batch_control as bc
from brakesim.contact import N_OUT, numba_available
from brakesim.result import Result
from brakesim.sim import SLIDE_MARGIN, SLIDE_MIN_RADPS, TyreContactParams, brake_horizon_s
from brakesim.tyre import Burckhardt
from brakesim.vehicle import Vehicle

#: rows of the log buffer before it is copied out
_CHUNK = 1024


@dataclass
class _Copy:
    """One stop of the batch: what ``runner.prepare`` builds for its scenario."""

    vehicle: Vehicle
    tyre: Burckhardt
    surface: str
    v0_mps: float
    duration_s: float
    brake: Callable[[float], Sequence[float]]
    brake_key: object
    controllers: dict
    settle_s: float
    stop_speed_mps: float
    stop_hold_s: float
    select_low: bool
    slip_speed_min_mps: float


def unsupported(scenario) -> str | None:
    """Why the batched path cannot run ``scenario`` (``None`` when it can)."""
    s = scenario
    if not numba_available():
        return "the batched path needs numba (a brakesim dependency; reinstall brakesim)"
    if s.tyre.model != "burckhardt":
        return "the batched path runs the Burckhardt tyre only"
    if s.road.right is not None or s.road.patches:
        return "the batched path runs uniform roads only"
    sp = s.sensors
    if sp.omega_noise_radps or sp.encoder_teeth or sp.speed_source != "true":
        return "the batched path runs the ideal sensor only"
    if s.driver.steer.angle_deg != 0.0 or s.driver.steer.profile == "yaw_hold":
        return "the batched path runs straight stops only"
    kinds = {s.control.kind} | {c.kind for c in s.control.per_wheel.values()}
    if s.control.rear is not None:
        kinds.add(s.control.rear.kind)
    if kinds - {"none", "slip_pid", "relative_slip", "deceleration", "rule_based"}:
        return ("the batched path runs the controllers none, slip_pid, relative_slip, "
                "deceleration and rule_based only")
    return None


class VehicleCache:
    """Compiled vehicles by what defines them (model, timestep, vehicle and actuator
    sections), so that the stops of a sweep that differ in speed, road or controller share
    one :class:`Vehicle` and its static-load constants."""

    def __init__(self) -> None:
        self._vehicles: dict[str, Vehicle] = {}
        self._fz0: dict[int, list[float]] = {}

    @staticmethod
    def key(s) -> str:
        """What defines the compiled vehicle of scenario ``s``, including the model file's
        stamp (an edited model file is compiled again)."""
        from brakesim.runner import _model_path

        where = str(s.base_dir) if s.model.endswith(".xml") else ""
        path = _model_path(s)
        if not s.model.endswith(".xml"):
            from brakesim.vehicle import models_dir

            path = models_dir() / f"{s.model}.xml"
        try:
            st = Path(path).stat()
            stamp = (st.st_mtime_ns, st.st_size)
        except OSError:
            stamp = None
        return repr((s.model, where, stamp, s.sim.dt_s, s.vehicle, s.actuator))

    def copy_of(self, s) -> _Copy:
        """The batched stop of scenario ``s`` (``ValueError`` outside the batched scope)."""
        from brakesim.runner import prepare

        why = unsupported(s)
        if why is not None:
            raise ValueError(f"{s.name}: {why}")
        key = self.key(s)
        vehicle = self._vehicles.get(key)
        k = prepare(s, vehicle=vehicle)  # the cached vehicle is not built again
        vehicle = self._vehicles[key] = k["vehicle"]
        controllers = k["controllers"]
        brake = k["brake"]
        dt = vehicle.dt_s
        for c in controllers.values():
            bc.check(c)
            q = c.sample_time_s / dt
            if abs(q - round(q)) > 1e-6 or round(q) < 1:
                raise ValueError(f"controller sample time {c.sample_time_s} s is not a whole "
                                 f"number of physics steps dt = {dt} s")
        if len({round(c.sample_time_s / dt) for c in controllers.values()}) > 1:
            raise ValueError("all controllers must share one sample time")
        rear = [w for w in vehicle.wheels if not w.is_front]
        from brakesim.sensors import SensorParams

        return _Copy(vehicle=vehicle, tyre=Burckhardt(
            s.road.surface, relaxation_length_x_m=s.tyre.relaxation_length_x_m,
            relaxation_length_y_m=s.tyre.relaxation_length_y_m), surface=s.road.surface,
            v0_mps=float(s.initial_speed_mps), duration_s=float(s.sim.duration_s),
            brake=brake, brake_key=(s.driver.brake, key), controllers=controllers,
            settle_s=float(s.sim.settle_s), stop_speed_mps=float(s.sim.stop_speed_mps),
            stop_hold_s=float(s.sim.stop_hold_s),
            select_low=bool(s.control.select_low_rear and len(rear) > 1),
            slip_speed_min_mps=SensorParams().slip_speed_min_mps)

    def static_loads(self, veh: Vehicle) -> list[float]:
        """Static load per wheel, as ``sim.simulate`` computes it."""
        fz0 = self._fz0.get(id(veh))
        if fz0 is None:
            d = veh.new_data()
            mujoco.mj_forward(veh.model, d)
            weight = veh.mass_kg * -veh.model.opt.gravity[2]
            front_share = veh.static_load_split(d)
            nw = len(veh.wheels)
            n_front = sum(1 for w in veh.wheels if w.is_front)
            fz0 = [weight * (front_share / n_front if w.is_front else
                             (1 - front_share) / (nw - n_front)) for w in veh.wheels]
            self._fz0[id(veh)] = fz0
        return fz0


def _group_key(c: _Copy) -> tuple:
    v = c.vehicle
    m = v.model
    nsample = tuple(int(m.actuator_history[a, 0]) if m.actuator_history.size else 0
                    for a in range(m.nu))
    ctrl_period = {round(cc.sample_time_s / v.dt_s) for cc in c.controllers.values()}
    return (str(v.path), v.dt_s, m.nq, m.nv, m.na, m.nu, m.nsensordata, nsample, c.settle_s,
            tuple(sorted(ctrl_period)))


def run_batch(scenarios: Sequence, *, nthread: int = 1, max_copies: int = 64,
              on_result: Callable[[int, Result], None] | None = None) -> list[Result | None]:
    """Run the stops of ``scenarios`` (``brakesim.scenario.Scenario``) batched; one Result each.

    Args:
        scenarios: the scenarios; see the module docstring for what the batched path covers.
        nthread: MuJoCo batch threads. The compiled part runs on one thread, so on a
            machine with spare cores :func:`run_batch_parallel` (one single-threaded batch
            per process) is faster.
        max_copies: most copies stepped in one batch (memory of the logged series: about
            0.8 kB per copy and step for the full car).
        on_result: called as ``on_result(i, result)`` as soon as stop ``i`` ends; the list
            returned then holds ``None`` (so that a long sweep keeps only what it needs).
    """
    cache = VehicleCache()
    copies = [cache.copy_of(s) for s in scenarios]
    return _run_copies(copies, cache, nthread=nthread, max_copies=max_copies,
                       on_result=on_result)


def _run_copies(copies: list[_Copy], cache: VehicleCache, *, nthread: int, max_copies: int,
                on_result: Callable[[int, Result], None] | None) -> list[Result | None]:
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(copies):
        groups.setdefault(_group_key(c), []).append(i)
    results: list[Result | None] = [None] * len(copies)

    def done(i: int, r: Result) -> None:
        if on_result is None:
            results[i] = r
        else:
            on_result(i, r)

    for idx in groups.values():
        for k in range(0, len(idx), max_copies):
            part = idx[k:k + max_copies]
            _run_group([copies[i] for i in part], cache, nthread,
                       lambda j, r, part=part: done(part[j], r))
    return results


def _expand_differences(b, models: Sequence[mujoco.MjModel]) -> None:
    """Expand every model array in which a copy differs from the first, filled per copy."""
    from mujoco import batch as mjbatch

    base = models[0]
    others = [m for m in models[1:] if m is not base]
    if not others:
        return
    for name in sorted(mjbatch.MODEL_FIELDS):
        if name.startswith("opt."):
            continue
        a0 = getattr(base, name, None)
        if not isinstance(a0, np.ndarray) or not a0.size:
            continue
        if all(np.array_equal(getattr(m, name), a0) for m in others):
            continue
        rows = b.expand(name)
        for i, m in enumerate(models):
            rows[i] = np.asarray(getattr(m, name)).reshape(rows[i].shape)


def _run_group(copies: list[_Copy], cache: VehicleCache, nthread: int,
               done: Callable[[int, Result], None]) -> None:
    from mujoco import batch as mjbatch

    from brakesim import _batch_numba as bn

    n = len(copies)
    v0 = copies[0].vehicle
    m = v0.model
    dt = v0.dt_s
    wheels = v0.wheels
    nw = len(wheels)
    b = mjbatch.Batch(m, n, nthread=max(1, min(nthread, n)), persistent=True)
    _expand_differences(b, [c.vehicle.model for c in copies])
    frictionloss = b.expand("dof_frictionloss")
    con = TyreContactParams()
    r = v0.rolling_radius_m
    consts = np.array([r, v0.unloaded_radius_m, v0.tyre_stiffness_npm, v0.tyre_damping_nspm, dt,
                       con.stick_speed_mps, con.slide_speed_mps, con.stick_damping_nspm,
                       con.min_relaxation_m, con.slip_speed_floor_mps])
    idx = np.array([(w.pos_adr, w.vel_adr, w.axis_adr, w.omega_adr, 6 * w.body) for w in wheels],
                   dtype=np.int64)
    dofs = np.array([w.spin_dof for w in wheels], dtype=np.int64)
    act_adr = np.array([int(m.actuator_actadr[w.actuator]) for w in wheels], dtype=np.int64)
    act_id = np.array([w.actuator for w in wheels], dtype=np.int64)
    steer_ids = np.array(sorted({w.steer_actuator for w in wheels if w.steer_actuator >= 0}),
                         dtype=np.int64)
    spin_qpos = np.array([w.spin_qpos for w in wheels], dtype=np.int64)
    chassis_adr = np.array([v0.chassis_pos_adr, v0.chassis_quat_adr, v0.chassis_vel_adr],
                           dtype=np.int64)
    rear = np.array([i for i, w in enumerate(wheels) if not w.is_front] or [0], dtype=np.int64)
    road_f = np.array([0.0])
    road_i = np.zeros(2, dtype=np.int64)
    patches = np.zeros((0, 4))

    # per-copy constants, computed exactly as sim.simulate does
    carcass = np.zeros((n, nw, 2))
    tstate = np.zeros((n, nw, 6))
    wpar = np.zeros((n, nw, 3))  # (release rate step, max torque, rate step)
    from brakesim._contact_numba import COEF_WIDTH, coef_row

    coef = np.zeros((n, 1, COEF_WIDTH))
    pmu = np.zeros((n, 1))
    flags = np.zeros((n, 3), dtype=np.int64)  # (has controllers, select-low, period)
    cpar = np.zeros((n, nw, bc.N_PARAMS))
    cst = np.zeros((n, nw, bc.N_STATE))
    carcass_memo: dict[tuple, tuple] = {}
    for k, c in enumerate(copies):
        veh = c.vehicle
        for i, w in enumerate(wheels):
            ap = veh.actuator_params[w.name]
            wpar[k, i, 0] = ap.release_rate_nmps * dt
            wpar[k, i, 1] = ap.max_torque_nm
            wpar[k, i, 2] = ap.rate_limit_nmps * dt
        fz0 = cache.static_loads(veh)
        mk = (id(veh), c.tyre.relaxation_length_x_m, c.tyre.relaxation_length_y_m)
        if mk not in carcass_memo:
            t0 = c.tyre.on_surface("dry_asphalt")  # the carcass is the tyre's (as in sim.py)
            rows = []
            for i in range(nw):
                ck = -t0.forces(-1e-4, 0.0, fz0[i])[0] / 1e-4
                ca = t0.forces(0.0, 1e-4, fz0[i])[1] / 1e-4
                sx = t0.relaxation_length_x(fz0[i])
                sy = t0.relaxation_length_y(fz0[i])
                rows.append((ck / sx, ca / sy, sx, sy))
            carcass_memo[mk] = tuple(rows)
        for i, (cx, cy, sx, sy) in enumerate(carcass_memo[mk]):
            carcass[k, i] = cx, cy
            tstate[k, i, 2] = sx
            tstate[k, i, 3] = sy
        ts = c.tyre.on_surface(c.surface)
        pmu[k, 0] = ts.peak_mu_x(sum(fz0) / nw)
        coef[k, 0] = coef_row(ts)
        row = [c.controllers.get(w.name) for w in wheels]
        flags[k, 0] = any(cc is not None for cc in row)
        flags[k, 1] = c.select_low
        for i, cc in enumerate(row):
            if cc is not None:
                cc.reset()
            cpar[k, i] = bc.pack(cc)
            cst[k, i] = bc.reset_state(cc)
    v0s = np.array([c.v0_mps for c in copies])
    v_limit = 2.0 * v0s + 10.0
    duration = np.array([c.duration_s for c in copies])
    stop_speed = np.array([c.stop_speed_mps for c in copies])
    stop_hold = np.array([c.stop_hold_s for c in copies])
    settle_s = copies[0].settle_s
    periods = {round(cc.sample_time_s / dt) for c in copies for cc in c.controllers.values()}
    n_ctrl = periods.pop() if periods else 1
    # driver profiles, evaluated once per step per distinct profile
    keys: dict[object, int] = {}
    prof_of = np.array([keys.setdefault(c.brake_key, len(keys)) for c in copies], dtype=np.int64)
    profiles = [next(c.brake for c in copies if keys[c.brake_key] == k) for k in range(len(keys))]

    # state rows and views
    b.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    qvel, act = b.bind("qvel"), b.bind("act")
    ctrl, xfrc = b.bind("ctrl"), b.bind("xfrc_applied")
    qpos, tm = b.bind("qpos"), b.bind("time")
    qacc, qfrc_app = b.bind("qacc"), b.bind("qfrc_applied")
    slide_k = np.array([SLIDE_MARGIN * brake_horizon_s(m, w.spin_dof) for w in wheels])
    sensordata = b.bind("sensordata")
    xfrc2 = xfrc.reshape(n, -1)
    if not np.shares_memory(xfrc2, xfrc):
        raise RuntimeError("xfrc_applied rows are not contiguous")
    warn = b.warning
    badqacc = int(mujoco.mjtWarning.mjWARN_BADQACC)
    x_qvel, x_qpos = v0._x_qvel, v0._x_qpos
    qvel[:, x_qvel] = v0s
    for w in wheels:
        qvel[:, w.spin_dof] = v0s / r
    b.forward()
    frictionloss[:, dofs] = act[:, act_adr]

    kout = np.zeros((n, nw + 1, N_OUT))
    demand = np.zeros((n, nw))
    cmd = np.zeros((n, nw))
    speed = np.zeros(n)
    fail = np.zeros((n, 3))
    steps = np.zeros(n, dtype=np.int64)
    still = np.full(n, np.nan)
    width = bn.N_CHASSIS + (bn.N_WHEEL_Q + bn.N_CTRL_Q) * nw
    buf = np.zeros((n, _CHUNK, width))
    nlog = np.zeros(n, dtype=np.int64)
    parts: list[list[np.ndarray]] = [[] for _ in range(n)]
    alive = np.ones(n, dtype=bool)
    ids = np.arange(n, dtype=np.int64)
    t_start = float(tm[0]) + settle_s
    settled = settle_s <= 0
    step_k = 0
    pv = np.zeros((len(profiles), nw))
    flags[:, 2] = n_ctrl
    # the ideal sensor (the batched path's scope): no noise, no encoder, the true speed
    from brakesim.sensors import SensorParams

    spar = np.array([bc.sensor_row(SensorParams(slip_speed_min_mps=c.slip_speed_min_mps),
                                   n_ctrl * dt) for c in copies])
    noise = np.zeros((n, 1, nw))
    noise_at = np.zeros((n, 2), dtype=np.int64)
    enc = np.zeros((n, nw, 2, 2))
    encn = np.zeros((n, nw, 2), dtype=np.int64)
    meas = np.zeros((n, nw, 5))
    drv_scratch = np.zeros(nw)
    no_steer = np.zeros(n)  # straight stops
    steered = np.array([w.steer_actuator >= 0 for w in wheels], dtype=np.int64)
    names = [w.name for w in wheels]
    front = np.array([names.index(v0.front_of[w.name]) for w in wheels], dtype=np.int64)
    wall0 = _time.perf_counter()
    vel = mujoco.mjtStage.mjSTAGE_VEL

    def finish(c: int, status: str, message: str) -> None:
        alive[c] = False
        rows = parts[c] + [buf[c, :nlog[c]]]
        arr = np.concatenate(rows, axis=0)
        parts[c] = []
        wall = (_time.perf_counter() - wall0) / n
        done(c, _result(copies[c], arr, nw, pmu[c, 0], status, message, int(steps[c]), wall))

    def end_ids() -> np.ndarray:
        return np.flatnonzero(alive).astype(np.int64)

    while len(ids):
        time_now = float(tm[ids[0]])
        if not settled and time_now >= t_start - 0.5 * dt:
            settled = True
            qpos[:, x_qpos] += -qpos[:, x_qpos]
            t_start = time_now
        t_rel = time_now - t_start
        if settled:
            end = alive & (t_rel >= duration - 0.5 * dt)
            if end.any():
                for c in np.flatnonzero(end):
                    finish(int(c), "ok", "")
                ids = end_ids()
                if not len(ids):
                    break
            for k, p in enumerate(profiles):
                pv[k] = p(t_rel)
        all_alive = len(ids) == n
        b.forward(None if all_alive else ids, stage=vel)
        nfail = bn.contact_control(
            ids, settled, t_rel, step_k % n_ctrl == 0, sensordata, idx, consts, road_f, road_i,
            patches, carcass, tstate, coef, pmu, kout, xfrc2, act, act_adr, act_id, steer_ids,
            ctrl, qpos, spin_qpos, chassis_adr, pv, prof_of, wpar, flags, rear, cpar, cst,
            demand, cmd, buf, nlog, speed, fail, steps, 1, drv_scratch, no_steer, steered, tm,
            front, spar, noise, noise_at, enc, encn, meas)
        if nfail:
            when = "" if settled else "while settling on the springs, "
            for c in ids[fail[ids, 0] == bn.TYRE]:
                name = wheels[int(fail[c, 1])].name
                finish(int(c), "diverged",
                       f"{when}t = {float(tm[c]) - t_start:.4f} s: non-finite tyre state at "
                       f"wheel {name} (omega = {fail[c, 2]:.6g} rad/s)")
            ids = end_ids()
            all_alive = False
            if not len(ids):
                break
        b.step(None if all_alive else ids)
        ended = bn.after_step(ids, settled, act, act_adr, dofs, frictionloss, steps, tm, speed,
                              v_limit, stop_speed, stop_hold, still, warn, badqacc, fail,
                              qvel, qacc, qfrc_app, slide_k, SLIDE_MIN_RADPS)
        if ended:
            for c in ids[fail[ids, 0] != 0]:
                code = fail[c, 0]
                t_msg = f"t = {float(tm[c]) - t_start:.4f} s: "
                if code == bn.DONE:
                    finish(int(c), "ok", "")
                elif code == bn.BADQACC:
                    finish(int(c), "diverged", t_msg + "MuJoCo reports a bad acceleration "
                           "(mjWARN_BADQACC): the state is unstable at this timestep")
                else:
                    finish(int(c), "diverged", t_msg + f"speed {speed[c]:.3g} m/s exceeds "
                           "twice the initial speed: energy is being created")
            ids = end_ids()
        if settled:
            step_k += 1
            if len(ids) and nlog[ids[0]] == _CHUNK:
                for c in ids:
                    parts[c].append(buf[c].copy())
                nlog[ids] = 0


def _result(copy: _Copy, arr: np.ndarray, nw: int, peak_mu: float, status: str, message: str,
            steps: int, wall: float) -> Result:
    """The Result of one copy from its logged rows: ``sim.simulate``'s own builder for the
    rows of its compiled loop (the same layout)."""
    from brakesim.road import Road
    from brakesim.sim import _Loop

    loop = _Loop(copy.vehicle, copy.tyre, Road(copy.surface), TyreContactParams(),
                 copy.controllers, None)
    loop.peak_mu = [peak_mu]
    return loop._result_columns(arr, status, message, steps, wall, {})


def _run_chunk(args: tuple) -> list[Result | None]:
    scenarios, max_copies = args
    return run_batch(scenarios, nthread=1, max_copies=max_copies)


def run_batch_parallel(scenarios: Sequence, *, workers: int | None = None,
                       max_copies: int = 64) -> list[Result | None]:
    """:func:`run_batch` split over ``workers`` processes (default: the CPU count), one
    single-threaded batch each; results in the order of ``scenarios``."""
    import multiprocessing as mp
    import os
    from concurrent.futures import ProcessPoolExecutor

    workers = max(1, min(workers or os.cpu_count() or 1, len(scenarios)))
    if workers == 1:
        return run_batch(scenarios, max_copies=max_copies)
    chunks = [list(scenarios[i::workers]) for i in range(workers)]
    with ProcessPoolExecutor(workers, mp_context=mp.get_context("forkserver")) as pool:
        parts = list(pool.map(_run_chunk, [(c, max_copies) for c in chunks]))
    out: list[Result | None] = [None] * len(scenarios)
    for i, part in enumerate(parts):
        for k, r in enumerate(part):
            out[i + k * workers] = r
    return out
