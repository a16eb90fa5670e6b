"""Many stops stepped together: ``mujoco.batch`` for the physics, numpy for the tyres.

``run_batch(scenarios)`` runs the stops of many scenarios at once and returns, per scenario,
a :class:`~brakesim.result.Result` whose KPIs (:func:`brakesim.metrics.summarize`) are those
of :func:`brakesim.sim.simulate` on the same scenario. Each step does what ``sim.simulate``
does, in the same order, on arrays of shape ``(copies, wheels)``:

1. the EMB's torque (actuator state ``act``) is written to each copy's joint
   ``frictionloss`` (an expanded, per-copy model field of the batch);
2. ``Batch.forward(stage=mjSTAGE_VEL)``: positions, velocities and sensors, as ``mj_step1``;
3. tyre forces from the fresh sensors: radial load, transient slip (exact update for the
   relaxation length held over the step), Burckhardt combined slip, the anchored carcass
   spring below ``slide_speed_mps``, written to ``xfrc_applied``;
4. the driver's torque (and, for ``slip_pid``, :class:`~brakesim._batch_control.VectorSlipPid`
   at its sample period), saturation and rate limit, written to ``ctrl``;
5. ``Batch.step()``: the persistent batch continues from the stages of step 2 with
   ``mj_step2`` (only ``ctrl`` and ``xfrc_applied`` changed in between).

Copies whose models differ in parameters (mass, CoG height, inertia, EMB bandwidth) share a
batch: every model array that differs from the first copy's is expanded and filled from the
copy's own compiled model. Copies whose models differ in structure (another model file, or
another EMB delay, which sizes MuJoCo's delay buffer) go to separate batches.

Scope: uniform roads, the Burckhardt tyre, the ideal sensor, controllers ``none`` or
``slip_pid`` without curve adaptation, one timestep and settling time per batch. Anything
else raises ``ValueError`` (run it with ``sim.simulate``).

Exactness. With ``exact=True`` the transcendental functions (``expm1``, ``atan``, ``cos``,
``sin``, ``hypot``) are Python's ``math`` functions mapped over the arrays, and a copy
reproduces ``sim.simulate`` bit for bit. With ``exact=False`` (the default, about twice as
fast) they are numpy's, which differ from ``math`` in the last bit for some arguments (numpy
uses its own SIMD ``expm1``, ``arctan`` and ``hypot``); the KPIs then agree with
``sim.simulate`` to about 1e-9 relative (the tests check 1e-6 on stopping distance).

The Result of a batched run holds the series the KPIs need (time, chassis position,
orientation and velocity, driver demand, and per wheel spin, speed, slip, forces, load,
surface, torques, and the controllers' telemetry); the wheel poses (centre, contact, spin
angle, orientation) are NaN, and ``energy`` is empty.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from brakesim._batch_control import STATE_NAMES, VectorSlipPid
from brakesim.result import ControlSeries, Result, WheelSeries
from brakesim.sim import TyreContactParams
from brakesim.tyre import Burckhardt
from brakesim.vehicle import Vehicle, quat_to_euler_zyx


def _mapped(f):
    g = np.frompyfunc(f, 1, 1)
    return lambda x: g(x).astype(float)


def _mapped2(f):
    g = np.frompyfunc(f, 2, 1)
    return lambda x, y: g(x, y).astype(float)


EXACT = SimpleNamespace(expm1=_mapped(math.expm1), atan=_mapped(math.atan), cos=_mapped(math.cos),
                        sin=_mapped(math.sin), hypot=_mapped2(math.hypot))
FAST = SimpleNamespace(expm1=np.expm1, atan=np.arctan, cos=np.cos, sin=np.sin, hypot=np.hypot)


@dataclass
class _Copy:
    """One stop of the batch: what ``runner.prepare`` built for its scenario."""

    vehicle: Vehicle
    tyre: Burckhardt
    surface: str
    v0_mps: float
    duration_s: float
    brake: object
    brake_key: object
    controllers: dict
    settle_s: float
    stop_speed_mps: float
    stop_hold_s: float


def _copy_of(scenario) -> _Copy:
    from brakesim.runner import prepare

    s = scenario
    if s.tyre.model != "burckhardt":
        raise ValueError(f"{s.name}: the batched path runs the Burckhardt tyre only")
    if s.road.right is not None or s.road.patches:
        raise ValueError(f"{s.name}: the batched path runs uniform roads only")
    sp = s.sensors
    if sp.omega_noise_radps or sp.encoder_teeth or sp.speed_source != "true":
        raise ValueError(f"{s.name}: the batched path runs the ideal sensor only")
    if s.driver.steer.angle_deg != 0.0:
        raise ValueError(f"{s.name}: the batched path runs straight stops only")
    k = prepare(s)
    return _Copy(vehicle=k["vehicle"], tyre=k["tyre"], surface=s.road.surface,
                 v0_mps=float(k["v0_mps"]), duration_s=float(k["duration_s"]),
                 brake=k["brake"], brake_key=(s.driver.brake,), controllers=k["controllers"],
                 settle_s=float(k["settle_s"]), stop_speed_mps=float(k["stop_speed_mps"]),
                 stop_hold_s=float(k["stop_hold_s"]))


def _group_key(c: _Copy) -> tuple:
    v = c.vehicle
    nsample = tuple(int(v.model.actuator_history[a, 0]) if v.model.actuator_history.size else 0
                    for a in range(v.model.nu))
    ctrl_period = {round(cc.sample_time_s / v.dt_s) for cc in c.controllers.values()}
    return (str(v.path), v.dt_s, nsample, c.settle_s, tuple(sorted(ctrl_period)))


def run_batch(scenarios: Sequence, *, nthread: int = 1, exact: bool = False,
              max_copies: int = 128) -> list[Result]:
    """Run the stops of ``scenarios`` (``brakesim.scenario.Scenario``) batched; one Result each.

    Args:
        scenarios: the scenarios; see the module docstring for what the batched path covers.
        nthread: MuJoCo batch threads. On a 2-core machine one thread per process is
            faster (the Python side keeps a core busy): use :func:`run_batch_parallel`.
        exact: bit-for-bit ``sim.simulate`` (``math`` functions) rather than numpy's.
        max_copies: most copies stepped in one batch (memory of the logged series).
    """
    copies = [_copy_of(s) for s in scenarios]
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(copies):
        groups.setdefault(_group_key(c), []).append(i)
    results: list[Result | None] = [None] * len(copies)
    for idx in groups.values():
        for k in range(0, len(idx), max_copies):
            part = idx[k:k + max_copies]
            for i, r in zip(part, _run_group([copies[i] for i in part], nthread,
                                             EXACT if exact else FAST), strict=True):
                results[i] = r
    return results  # type: ignore[return-value]


def _expand_differences(b: mjbatch.Batch, models: Sequence[mujoco.MjModel]) -> None:
    """Expand every model array in which a copy differs from the first, filled per copy."""
    base = models[0]
    for name in sorted(mjbatch.MODEL_FIELDS):
        if name.startswith("opt."):
            continue
        a0 = getattr(base, name, None)
        if not isinstance(a0, np.ndarray) or not a0.size:
            continue
        if all(np.array_equal(getattr(m, name), a0) for m in models[1:]):
            continue
        rows = b.expand(name)
        for i, m in enumerate(models):
            rows[i] = np.asarray(getattr(m, name)).reshape(rows[i].shape)


def _run_group(copies: list[_Copy], nthread: int, xp: SimpleNamespace) -> list[Result]:
    n = len(copies)
    v0 = copies[0].vehicle
    m = v0.model
    dt = v0.dt_s
    wheels = v0.wheels
    nw = len(wheels)
    models = [c.vehicle.model for c in copies]
    b = mjbatch.Batch(m, n, nthread=min(nthread, n), persistent=True)
    _expand_differences(b, models)
    frictionloss = b.expand("dof_frictionloss")
    con = TyreContactParams()
    v_stick, v_slide = con.stick_speed_mps, con.slide_speed_mps
    c_stick, sig_min, v_floor = con.stick_damping_nspm, con.min_relaxation_m, \
        con.slip_speed_floor_mps
    r = v0.rolling_radius_m
    r0 = v0.unloaded_radius_m
    kz = v0.tyre_stiffness_npm
    cz_damp = v0.tyre_damping_nspm
    dofs = np.array([w.spin_dof for w in wheels])
    act_adr = np.array([int(m.actuator_actadr[w.actuator]) for w in wheels])
    act_id = np.array([w.actuator for w in wheels])
    bodies = np.array([w.body for w in wheels])
    pos_a = np.array([w.pos_adr for w in wheels])
    vel_a = np.array([w.vel_adr for w in wheels])
    axis_a = np.array([w.axis_adr for w in wheels])
    om_a = np.array([w.omega_adr for w in wheels])
    cpos, cquat, cvel = v0.chassis_pos_adr, v0.chassis_quat_adr, v0.chassis_vel_adr
    steer_ids = sorted({w.steer_actuator for w in wheels if w.steer_actuator >= 0})

    # per-copy constants, computed exactly as sim.simulate does
    rate_step = np.array([[c.vehicle.actuator_params[w.name].rate_limit_nmps * dt for w in wheels]
                          for c in copies])
    t_max = np.array([[c.vehicle.actuator_params[w.name].max_torque_nm for w in wheels]
                      for c in copies])
    cx_carc, cy_carc, sig_x, sig_y, pmu, coef = [], [], [], [], [], []
    for c in copies:
        veh = c.vehicle
        d = veh.new_data()
        mujoco.mj_forward(veh.model, d)
        weight = veh.mass_kg * -veh.model.opt.gravity[2]
        front_share = veh.static_load_split(d)
        n_front = sum(1 for w in wheels if w.is_front)
        fz0 = [weight * (front_share / n_front if w.is_front else
                         (1 - front_share) / (nw - n_front)) for w in wheels]
        t0 = c.tyre.on_surface("dry_asphalt")  # the carcass is the tyre's (as in sim.py)
        ts = c.tyre.on_surface(c.surface)
        row = [[], [], [], []]
        for i in range(nw):
            ck = -t0.forces(-1e-4, 0.0, fz0[i])[0] / 1e-4
            ca = t0.forces(0.0, 1e-4, fz0[i])[1] / 1e-4
            sx = t0.relaxation_length_x(fz0[i])
            sy = t0.relaxation_length_y(fz0[i])
            row[0].append(ck / sx)
            row[1].append(ca / sy)
            row[2].append(sx)
            row[3].append(sy)
        cx_carc.append(row[0])
        cy_carc.append(row[1])
        sig_x.append(row[2])
        sig_y.append(row[3])
        pmu.append(ts.peak_mu_x(sum(fz0) / nw))
        coef.append(ts._c)
    cx_carc, cy_carc = np.array(cx_carc), np.array(cy_carc)
    sig_x, sig_y = np.array(sig_x), np.array(sig_y)
    pmu = np.array(pmu)[:, None]
    c1 = np.array([k[0] for k in coef])[:, None]
    c2 = np.array([k[1] for k in coef])[:, None]
    c3 = np.array([k[2] for k in coef])[:, None]
    v0s = np.array([c.v0_mps for c in copies])
    v_limit = 2.0 * v0s + 10.0
    duration = np.array([c.duration_s for c in copies])
    stop_speed = np.array([c.stop_speed_mps for c in copies])
    stop_hold = np.array([c.stop_hold_s for c in copies])
    settle_s = copies[0].settle_s

    ctrl_rows = [[c.controllers.get(w.name) for w in wheels] for c in copies]
    has_ctrl = np.array([any(x is not None for x in row) for row in ctrl_rows])
    vec = None
    n_ctrl = 1
    if has_ctrl.any():
        for row in ctrl_rows:
            for cc in row:
                if cc is not None:
                    cc.reset()
        vec = VectorSlipPid([[cc if cc is not None else None for cc in row]
                             for row in ctrl_rows])
        n_ctrl = {round(cc.sample_time_s / dt) for row in ctrl_rows for cc in row
                  if cc is not None}.pop()
    # driver profiles, evaluated once per distinct profile
    keys: dict[object, int] = {}
    prof_of = np.array([keys.setdefault(c.brake_key, len(keys)) for c in copies])
    profiles = [next(c.brake for c in copies if keys[c.brake_key] == k) for k in range(len(keys))]

    # state rows and views
    b.reset()
    qvel, act = b.bind("qvel"), b.bind("act")
    ctrl, xfrc = b.bind("ctrl"), b.bind("xfrc_applied")
    qpos, tm = b.bind("qpos"), b.bind("time")
    sensordata = b.bind("sensordata")
    x_qvel, x_qpos = v0._x_qvel, v0._x_qpos
    qvel[:, x_qvel] = v0s
    for w in wheels:
        qvel[:, w.spin_dof] = v0s / r
    b.forward()

    ux = np.zeros((n, nw))
    uy = np.zeros((n, nw))
    lam = np.zeros((n, nw))
    tan_a = np.zeros((n, nw))
    cmd = np.zeros((n, nw))
    demand = np.zeros((n, nw))
    drv = np.zeros((n, nw))
    alive = np.ones(n, dtype=bool)
    status = ["ok"] * n
    message = [""] * n
    steps = np.zeros(n, dtype=np.int64)
    still_since = np.full(n, np.nan)
    t_start = float(tm[0]) + settle_s
    settled = settle_s <= 0
    logs: list[tuple[np.ndarray, np.ndarray]] = []  # (rows logged, values)
    wall0 = _time.perf_counter()
    step_k = 0
    errs = np.seterr(divide="ignore", invalid="ignore")
    try:
        while alive.any():
            ids = np.flatnonzero(alive)
            time_now = float(tm[ids[0]])
            if not settled and time_now >= t_start - 0.5 * dt:
                settled = True
                qpos[:, x_qpos] += -qpos[:, x_qpos]
                t_start = time_now
            t_rel = time_now - t_start
            if settled:
                end = alive & (t_rel >= duration - 0.5 * dt)
                if end.any():
                    alive &= ~end
                    ids = np.flatnonzero(alive)
                    if not len(ids):
                        break
            # 1. brake as joint friction
            fl = frictionloss
            fl[ids[:, None], dofs[None, :]] = act[ids[:, None], act_adr[None, :]]
            # 2. mj_step1
            b.forward(ids, stage=mujoco.mjtStage.mjSTAGE_VEL)
            sd = sensordata[ids]
            if settled:
                pv = np.array([list(p(t_rel)) for p in profiles])
                drv_i = pv[prof_of[ids]]
            else:
                drv_i = np.zeros((len(ids), nw))
            px = sd[:, pos_a]
            py = sd[:, pos_a + 1]
            pz = sd[:, pos_a + 2]
            vx = sd[:, vel_a]
            vy = sd[:, vel_a + 1]
            vz = sd[:, vel_a + 2]
            ax_ = sd[:, axis_a]
            ay_ = sd[:, axis_a + 1]
            om = sd[:, om_a]
            del px, py
            hn = xp.hypot(ax_, ay_)
            hx, hy = ay_ / hn, -ax_ / hn
            v_long = vx * hx + vy * hy
            v_lat = vy * hx - vx * hy
            defl = r0 - pz
            fz = np.where(defl > 0.0, kz * defl - cz_damp * vz, 0.0)
            fz = np.where(fz < 0.0, 0.0, fz)
            vsx = v_long - om * r
            av = np.abs(v_long)
            # transient slip
            sx = sig_x[ids]
            a = av / sx
            big = a * dt > 1e-9
            g = -xp.expm1(-a * dt)
            li = np.where(big, lam[ids] * (1.0 - g) + vsx * g / av, lam[ids] + vsx * dt / sx)
            sy = sig_y[ids]
            a = av / sy
            big = a * dt > 1e-9
            g = -xp.expm1(-a * dt)
            ti = np.where(big, tan_a[ids] * (1.0 - g) - v_lat * g / av,
                          tan_a[ids] - v_lat * dt / sy)
            lam[ids] = li
            tan_a[ids] = ti
            alpha = xp.atan(ti)
            loaded = fz > 0.0
            # Burckhardt combined slip (brakesim.tyre.burckhardt._combined)
            fzc = np.maximum(fz, 0.0)
            kappa = -li
            sxs = -kappa * xp.cos(alpha)
            sys_ = xp.sin(alpha)
            s = np.maximum(xp.hypot(sxs, sys_), 1e-12)
            sm = np.minimum(s, 1.0)
            ci1, ci2, ci3 = c1[ids], c2[ids], c3[ids]
            gg = fzc * (ci1 * -xp.expm1(-ci2 * sm) - ci3 * sm) / s
            fx = -gg * sxs
            fy = gg * sys_
            # secant relaxation lengths for the next step
            cxi, cyi = cx_carc[ids], cy_carc[ids]
            upd = loaded & ((li > 1e-7) | (li < -1e-7))
            s_new = np.abs(fx / li) / cxi
            sig_x[ids] = np.where(upd, np.where(s_new > sig_min, s_new, sig_min), sx)
            upd = loaded & ((ti > 1e-7) | (ti < -1e-7))
            s_new = np.abs(fy / ti) / cyi
            sig_y[ids] = np.where(upd, np.where(s_new > sig_min, s_new, sig_min), sy)
            # anchored carcass spring
            f_max = pmu[ids] * fz
            u = ux[ids] + vsx * dt
            lim = f_max / cxi
            u = np.where(u > lim, lim, np.where(u < -lim, -lim, u))
            u2 = uy[ids] + v_lat * dt
            lim = f_max / cyi
            u2 = np.where(u2 > lim, lim, np.where(u2 < -lim, -lim, u2))
            ux[ids] = np.where(loaded, u, 0.0)
            uy[ids] = np.where(loaded, u2, 0.0)
            slow = loaded & (av < v_slide)
            sxf = -(cxi * u + c_stick * vsx)
            syf = -(cyi * u2 + c_stick * v_lat)
            n2 = xp.hypot(sxf, syf)
            over = n2 > f_max
            sxf = np.where(over, sxf * (f_max / n2), sxf)
            syf = np.where(over, syf * (f_max / n2), syf)
            w_s = 0.5 * (1.0 + xp.cos(math.pi * (av - v_stick) / (v_slide - v_stick)))
            stick = av <= v_stick
            fxb = np.where(stick, sxf, fx + w_s * (sxf - fx))
            fyb = np.where(stick, syf, fy + w_s * (syf - fy))
            fx = np.where(slow, fxb, fx)
            fy = np.where(slow, fyb, fy)
            fx = np.where(loaded, fx, 0.0)
            fy = np.where(loaded, fy, 0.0)
            bad = ~(np.isfinite(fx) & np.isfinite(fy) & np.isfinite(v_long)).all(axis=1)
            if bad.any():
                for k in np.flatnonzero(bad):
                    j = int(np.flatnonzero(~(np.isfinite(fx[k]) & np.isfinite(fy[k])
                                            & np.isfinite(v_long[k])))[0])
                    c = ids[k]
                    status[c] = "diverged"
                    message[c] = (f"t = {t_rel:.4f} s: non-finite tyre state at wheel "
                                  f"{wheels[j].name}: fx={fx[k, j]}, fy={fy[k, j]}, "
                                  f"v={v_long[k, j]}, omega={om[k, j]}")
                alive[ids[bad]] = False
                keep = ~bad
                ids = ids[keep]
                if not len(ids):
                    break
                (fx, fy, fz, hx, hy, v_long, vsx, av, om, drv_i, sd, alpha) = (
                    x[keep] for x in (fx, fy, fz, hx, hy, v_long, vsx, av, om, drv_i, sd,
                                      alpha))
            fwx = fx * hx - fy * hy
            fwy = fx * hy + fy * hx
            ii = ids[:, None]
            bb = bodies[None, :]
            xfrc[ii, bb, 0] = fwx
            xfrc[ii, bb, 1] = fwy
            xfrc[ii, bb, 2] = fz
            xfrc[ii, bb, 3] = r * fwy
            xfrc[ii, bb, 4] = -r * fwx
            applied_now = act[ii, act_adr[None, :]]
            # 4. demands
            if not settled:
                dem = drv_i
            elif vec is not None and step_k % n_ctrl == 0:
                cmask = has_ctrl[ids]
                dem = drv_i.copy()
                if cmask.any():
                    rows = ids[cmask]
                    w_ = om[cmask] * r
                    vv = v_long[cmask]
                    slip = (vv - w_) / np.where(vv > 0.1, vv, 0.1)
                    dem[cmask] = vec.update(rows, slip, vv, drv_i[cmask], applied_now[cmask])
            elif vec is not None:
                dem = np.where(vec.has[ids], demand[ids], drv_i)
            else:
                dem = drv_i
            demand[ids] = dem
            drv[ids] = drv_i
            # 5. EMB input
            uu = np.where(dem < 0.0, 0.0, np.where(dem > t_max[ids], t_max[ids], dem))
            prev = cmd[ids]
            s_ = rate_step[ids]
            uu = np.where(uu > prev + s_, prev + s_, np.where(uu < prev - s_, prev - s_, uu))
            cmd[ids] = uu
            ctrl[ii, act_id[None, :]] = uu
            for sid in steer_ids:
                ctrl[ids, sid] = 0.0
            if settled:
                slipv = vsx / np.where(av > v_floor, av, v_floor)
                chassis = [np.full(len(ids), t_rel), sd[:, cpos], sd[:, cpos + 1],
                           sd[:, cpos + 2], sd[:, cquat], sd[:, cquat + 1], sd[:, cquat + 2],
                           sd[:, cquat + 3], sd[:, cvel], sd[:, cvel + 1], drv_i.max(axis=1)]
                # per wheel: omega, v, slip, alpha, fx, fy, fz, cmd, applied, driver
                parts = [np.stack(chassis, axis=1), om, v_long, slipv, alpha, fx, fy, fz, prev,
                         applied_now, drv_i]
                if vec is not None:
                    parts += [vec.state[ids].astype(float), vec.setpoint[ids],
                              vec.measured[ids], vec.driver[ids], vec.controller[ids]]
                row = np.concatenate(parts, axis=1)
                if not logs or len(logs[-1][0]) != len(ids):  # the alive set only shrinks
                    logs.append((ids.copy(), []))
                logs[-1][1].append(row)
            # 6. dynamics
            b.step(ids)
            if settled:
                steps[ids] += 1
                step_k += 1
                spd = xp.hypot(sd[:, cvel], sd[:, cvel + 1])
                over = ~(spd < v_limit[ids])
                for k in np.flatnonzero(over):
                    c = ids[k]
                    status[c] = "diverged"
                    message[c] = (f"t = {float(tm[c]) - t_start:.4f} s: speed {spd[k]:.3g} m/s "
                                  "exceeds twice the initial speed: energy is being created")
                    alive[c] = False
                tnow = tm[ids]
                slow_ = spd < stop_speed[ids]
                first = slow_ & np.isnan(still_since[ids])
                ss = still_since[ids]
                ss = np.where(first, tnow, ss)
                done = slow_ & ~first & (tnow - ss >= stop_hold[ids])
                ss = np.where(slow_, ss, np.nan)
                still_since[ids] = ss
                alive[ids[done]] = False
    finally:
        np.seterr(**errs)
    wall = _time.perf_counter() - wall0
    logs = [(ids, np.stack(rows, axis=1)) for ids, rows in logs]  # (copies, steps, width)
    return [_result(copies[c], c, logs, nw, vec is not None, status[c], message[c],
                    int(steps[c]), wall / n) for c in range(n)]


def _result(copy: _Copy, c: int, logs, nw: int, has_ctrl: bool, status: str, message: str,
            steps: int, wall: float) -> Result:
    width = 11 + 10 * nw + (5 * nw if has_ctrl else 0)
    parts = []
    for ids, vals in logs:
        k = int(np.searchsorted(ids, c))
        if k < len(ids) and ids[k] == c:
            parts.append(vals[k])
    arr = np.concatenate(parts, axis=0) if parts else np.zeros((0, width))
    veh = copy.vehicle
    t = arr[:, 0]
    quat = arr[:, 4:8]
    yaw = np.empty(len(t))
    pitch = np.empty(len(t))
    roll = np.empty(len(t))
    for k, q in enumerate(quat.tolist()):
        yaw[k], pitch[k], roll[k] = quat_to_euler_zyx(*q)
    cyaw, syaw = np.cos(yaw), np.sin(yaw)
    vwx, vwy = arr[:, 8], arr[:, 9]
    vx = vwx * cyaw + vwy * syaw
    vy = -vwx * syaw + vwy * cyaw
    ax = np.gradient(vx, t) if len(t) > 1 else np.zeros_like(t)
    nan3 = np.full((len(t), 3), np.nan)
    wheels, control = {}, {}
    peak = copy.tyre.on_surface(copy.surface).peak_mu_x(0.0)
    for j, wi in enumerate(veh.wheels):
        col = [arr[:, 11 + nw * q + j] for q in range(10)]
        wheels[wi.name] = WheelSeries(
            name=wi.name, omega_radps=col[0], speed_mps=col[1], slip=col[2],
            slip_angle_rad=col[3], fx_n=col[4], fy_n=col[5], fz_n=col[6],
            mu=np.full(len(t), peak), surface_index=np.zeros(len(t), dtype=int),
            brake_torque_cmd_nm=col[7], brake_torque_nm=col[8], driver_torque_nm=col[9],
            steer_rad=np.zeros(len(t)), centre_m=nan3, contact_m=nan3,
            spin_angle_rad=np.full(len(t), np.nan), quat_wxyz=np.full((len(t), 4), np.nan))
        cc = copy.controllers.get(wi.name)
        if has_ctrl and cc is not None:
            base = 11 + 10 * nw
            ccol = [arr[:, base + nw * q + j] for q in range(5)]
            state = ccol[0].astype(int)
            control[wi.name] = ControlSeries(
                name=wi.name, kind=cc.kind,
                state=np.array([STATE_NAMES[k] for k in state], dtype=str),
                active=state == 2, setpoint=ccol[1], measured=ccol[2],
                driver_torque_nm=ccol[3], controller_torque_nm=ccol[4])
    return Result(
        model=veh.name, dt_s=veh.dt_s, time_s=t, x_m=arr[:, 1], y_m=arr[:, 2], z_m=arr[:, 3],
        yaw_rad=yaw, pitch_rad=pitch, roll_rad=roll, vx_mps=vx, vy_mps=vy, ax_mps2=ax,
        quat_wxyz=quat, wheels=wheels, control=control, driver_brake=arr[:, 10],
        driver_steer_rad=np.zeros(len(t)), surfaces=(copy.surface,), geometry=veh.geometry(),
        status=status, message=message, steps=steps, wall_time_s=wall, energy={})


def _run_chunk(args: tuple) -> list[Result]:
    scenarios, exact, max_copies = args
    return run_batch(scenarios, nthread=1, exact=exact, max_copies=max_copies)


def run_batch_parallel(scenarios: Sequence, *, workers: int | None = None, exact: bool = False,
                       max_copies: int = 128) -> list[Result]:
    """:func:`run_batch` split over ``workers`` processes (default: the CPU count), one
    single-threaded batch each; results in the order of ``scenarios``."""
    import multiprocessing as mp
    import os
    from concurrent.futures import ProcessPoolExecutor

    workers = max(1, min(workers or os.cpu_count() or 1, len(scenarios)))
    if workers == 1:
        return run_batch(scenarios, exact=exact, max_copies=max_copies)
    chunks = [list(scenarios[i::workers]) for i in range(workers)]
    with ProcessPoolExecutor(workers, mp_context=mp.get_context("forkserver")) as pool:
        parts = list(pool.map(_run_chunk, [(c, exact, max_copies) for c in chunks]))
    out: list[Result | None] = [None] * len(scenarios)
    for i, part in enumerate(parts):
        for k, r in enumerate(part):
            out[i + k * workers] = r
    return out  # type: ignore[return-value]
