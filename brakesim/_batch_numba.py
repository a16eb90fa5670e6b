"""Compiled steps of the batched path (numba); see :mod:`brakesim.batch` for the loop.

At module level with ``cache=True`` so that numba's on-disk cache finds the compiled code
again in the next process. Per copy the contact step is :func:`brakesim._contact_numba.kernel`
itself (the code ``sim.simulate`` runs), the controllers are :func:`feedback_update` (the
arithmetic of :mod:`brakesim.control`'s FSM + PID controllers, column layout in
:mod:`brakesim._batch_control`), and the driver, EMB input, logging and stop logic are those
of :mod:`brakesim.sim` written out on arrays indexed ``[copy, wheel]``.
"""

import math

import numpy as np
from numba import njit

from brakesim.core.jit import drop_if_changed

drop_if_changed(__file__, ("_contact_numba.py", "tyre/_mf_numba.py"))

from brakesim._contact_numba import kernel  # noqa: E402

# cpar columns (brakesim._batch_control.PARAMS)
HAS, SP, K, FLOOR, D, B, KI_H, A, BETA, TRACK, DU, H = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11
ALPHA_RATE, ALPHA_LPF, RHO_OFF, RHO_ON, RHO, L1, L2, TB_MAX = 12, 13, 14, 15, 16, 17, 18, 19
V_ON, V_STOP, H_V, DU_DOWN, KIND = 20, 21, 22, 23, 24
RB_A_DEC, RB_A_ACC, RB_A_HIGH, RB_SLIP, RB_DUMP, RB_BUILD, RB_STAGE = 25, 26, 27, 28, 29, 30, 31
RB_STAGE_S, RB_TIMEOUT_S, RB_V_MIN = 32, 33, 34
KIND_SLIP, KIND_RELATIVE, KIND_DECELERATION, KIND_RULE = 0.0, 1.0, 2.0, 3.0
G_MPS2 = 9.80665  # brakesim.control.deceleration.G_MPS2
# cst columns (brakesim._batch_control.STATE)
XI, XF, E, U, FSM, DEACT, ACT, LPF, HOLD, DRATE, TPREV = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10
FFRESH, THR, ARMED, FRESH, OUT, SETPOINT, MEASURED, DRIVER, CONTR = (11, 12, 13, 14, 15, 16,
                                                                    17, 18, 19)
S_FIRST, S_T, S_OMEGA, S_ACCEL, S_VREF = 20, 21, 22, 23, 24
RB_TQ, RB_TIMER, RB_EXCEEDED = 25, 26, 27
# rule_based phases (brakesim.control.rule_based.PHASES), stored as RULE_BASE + index
RULE_BASE = 4
R_OFF, R_HOLD, R_DUMP, R_HOLD_REACCEL, R_BUILD_FAST, R_HOLD_HIGH, R_BUILD_STAGED = range(7)
# spar: the sensor's parameters (brakesim.sensors.SensorParams; sensor_row packs them)
SP_STD, SP_PITCH, SP_WIN, SP_EST, SP_ADEC, SP_AACC, SP_TF, SP_VMIN, SP_H = range(9)
# meas columns: measured spin [rad/s], wheel speed [m/s], vehicle speed [m/s], slip,
# wheel acceleration [m/s^2]
M_OMEGA, M_SPEED, M_V, M_SLIP, M_ACCEL = range(5)
OFF, OFF_LOW_SPEED, ACTIVE, LOW_SPEED_HOLD = 0, 1, 2, 3
# logged row: chassis columns, then per quantity one column per wheel
N_CHASSIS = 12
N_WHEEL_Q = 17  # the 13 contact columns, cmd, applied, driver, spin angle
N_CTRL_Q = 5  # state, setpoint, measured, driver, controller torque
# end codes (fail[c, 0])
DONE, TYRE, BADQACC, SPEED = -1, 1, 2, 3


@njit(cache=True, nogil=True, inline="always")
def _limited(u, prev, du, dd, t_dr):
    """``FeedbackController._limited``: rate steps from ``prev``, within ``[0, t_dr]``."""
    if u > prev + du:
        u = prev + du
    elif u < prev - dd:
        u = prev - dd
    if u > t_dr:
        u = t_dr
    return u if u > 0.0 else 0.0


@njit(cache=True, nogil=True, inline="always")
def sense(spar, cs, t_s, out, r, qpos, spin_qpos, noise, enc, encn, meas):
    """``brakesim.sensors.Sensors.measure`` of every wheel of one run at a sample at ``t_s``
    [s], into the rows ``meas[i]`` (``M_*`` columns); the same operations in the same order.

    ``out`` are the contact rows (true spin, true speed of the wheel centre), ``qpos`` the
    positions (true spin angles for the encoder), ``noise[i]`` the Gaussian draw of wheel
    ``i`` at this sample (used when ``spar[SP_STD] != 0``), ``enc``/``encn`` the encoder's
    edge history (a ring of ``window + 1`` (count, time) pairs per wheel; length, oldest).
    The sensor's own state lives in the ``S_*`` columns of every wheel's row of ``cs``.
    """
    nw = meas.shape[0]
    first = cs[0, S_FIRST] != 0.0
    dt = spar[SP_H] if first else t_s - cs[0, S_T]
    pitch = spar[SP_PITCH]
    std = spar[SP_STD]
    cap = enc.shape[1]
    for i in range(nw):
        w = out[i, 0]
        if pitch > 0.0:
            n, head = encn[i, 0], encn[i, 1]
            k = (head + n) % cap
            enc[i, k, 0] = math.floor(qpos[spin_qpos[i]] / pitch)
            enc[i, k, 1] = t_s
            if n < cap:
                n += 1
                encn[i, 0] = n
            else:
                head = (head + 1) % cap
                encn[i, 1] = head
            if n >= 2:
                last = (head + n - 1) % cap
                q = (enc[i, last, 0] - enc[i, head, 0]) * pitch / (enc[i, last, 1]
                                                                    - enc[i, head, 1])
                w = q
        if std != 0.0:
            w += noise[i]
        meas[i, M_OMEGA] = w
        meas[i, M_SPEED] = w * r
    tf = spar[SP_TF]
    alpha = -math.expm1(-dt / tf) if (tf > 0.0 and not first and dt > 0.0) else 0.0
    for i in range(nw):
        w = meas[i, M_OMEGA]
        if first or dt <= 0.0:
            acc = 0.0
        elif tf > 0.0:
            a = cs[i, S_ACCEL]
            acc = a + alpha * ((w - cs[i, S_OMEGA]) * r / dt - a)
        else:
            acc = (w - cs[i, S_OMEGA]) * r / dt
        meas[i, M_ACCEL] = acc
        cs[i, S_ACCEL] = acc
        cs[i, S_OMEGA] = w
    if spar[SP_EST] != 0.0:
        top = meas[0, M_SPEED]
        for i in range(1, nw):
            if meas[i, M_SPEED] > top:
                top = meas[i, M_SPEED]
        if first:
            v_ref = top
        else:
            v_ref = cs[0, S_VREF]
            lo = v_ref - spar[SP_ADEC] * dt
            hi = v_ref + spar[SP_AACC] * dt
            v_ref = lo if top < lo else (hi if top > hi else top)
        if v_ref < 0.0:
            v_ref = 0.0
        for i in range(nw):
            cs[i, S_VREF] = v_ref
            meas[i, M_V] = v_ref
    else:
        for i in range(nw):
            meas[i, M_V] = out[i, 1]
    vmin = spar[SP_VMIN]
    for i in range(nw):
        v = meas[i, M_V]
        meas[i, M_SLIP] = (v - meas[i, M_SPEED]) / (v if v > vmin else vmin)
        cs[i, S_T] = t_s
        cs[i, S_FIRST] = 0.0


@njit(cache=True, nogil=True, inline="always")
def rule_update(cp, cs, slip, v, drv, accel):
    """``RuleBasedController.update`` for one wheel; returns the torque demand."""
    t_dr = drv if drv > 0.0 else 0.0
    a = accel / G_MPS2
    state = int(cs[FSM]) - RULE_BASE
    if t_dr <= 0.0 or v < cp[RB_V_MIN]:
        if state != R_OFF:
            cs[RB_TIMER] = 0.0
            cs[RB_EXCEEDED] = 0.0
        state = R_OFF
    elif state == R_OFF:
        if a < cp[RB_A_DEC]:
            state = R_HOLD
            cs[RB_TIMER] = 0.0
            cs[RB_EXCEEDED] = 0.0
    else:
        cs[RB_TIMER] += cp[H]
        new = state
        if state == R_HOLD:
            if slip > cp[RB_SLIP]:
                new = R_DUMP
            elif a > cp[RB_A_DEC]:
                new = R_BUILD_STAGED
        elif state == R_DUMP:
            if a > cp[RB_A_DEC]:
                new = R_HOLD_REACCEL
        elif state == R_HOLD_REACCEL:
            if a > cp[RB_A_HIGH]:
                new = R_BUILD_FAST
            elif a > cp[RB_A_ACC]:
                cs[RB_EXCEEDED] = 1.0
            elif a < cp[RB_A_DEC]:
                new = R_DUMP
            elif cs[RB_EXCEEDED] != 0.0:
                new = R_BUILD_STAGED
            elif cs[RB_TIMER] > cp[RB_TIMEOUT_S]:
                new = R_DUMP if slip > cp[RB_SLIP] else R_BUILD_STAGED
        elif state == R_BUILD_FAST:
            if a < cp[RB_A_HIGH]:
                new = R_HOLD_HIGH
        elif state == R_HOLD_HIGH:
            if a < cp[RB_A_ACC]:
                new = R_BUILD_STAGED
        elif state == R_BUILD_STAGED:
            if a < cp[RB_A_DEC]:
                new = R_DUMP
        if new != state:  # _enter
            state = new
            cs[RB_TIMER] = 0.0
            cs[RB_EXCEEDED] = 0.0
    tq = cs[RB_TQ]
    if state == R_OFF:
        tq = t_dr
    elif state == R_DUMP:
        tq -= cp[RB_DUMP]
    elif state == R_BUILD_FAST:
        tq += cp[RB_BUILD]
    elif state == R_BUILD_STAGED and cs[RB_TIMER] >= cp[RB_STAGE_S]:
        tq += cp[RB_STAGE]
        cs[RB_TIMER] = 0.0
    if tq > t_dr:
        tq = t_dr
    if tq < 0.0:
        tq = 0.0
    cs[RB_TQ] = tq
    cs[FSM] = RULE_BASE + state
    cs[MEASURED] = slip
    cs[DRIVER] = t_dr
    cs[CONTR] = tq
    return tq


@njit(cache=True, nogil=True, inline="always")
def controller_update(cp, cs, slip, v, drv, applied, steer, omega, omega_front, accel):
    """One wheel's compiled controller (``cp[KIND]``) at a sample; its torque demand."""
    if cp[KIND] == KIND_RULE:
        return rule_update(cp, cs, slip, v, drv, accel)
    return feedback_update(cp, cs, slip, v, drv, applied, steer, omega, omega_front, accel)


@njit(cache=True, nogil=True, inline="always")
def feedback_update(cp, cs, slip, v, drv, applied, steer, omega, omega_front, accel):
    """``FeedbackController.update`` of one wheel's ``slip_pid``, ``relative_slip`` or
    ``deceleration`` controller (``cp[KIND]``); returns the torque demand."""
    t_dr = drv
    if t_dr < 0.0:
        t_dr = 0.0
    kind = cp[KIND]
    if kind == KIND_SLIP:
        k = cp[K]
        if k == 0.0:
            sp = cp[SP]
        else:
            f = 1.0 - k * abs(steer)
            sp = cp[SP] * (f if f > cp[FLOOR] else cp[FLOOR])
        y = slip
    elif kind == KIND_RELATIVE:
        sp = 0.0
        y = omega_front - omega
    else:
        sp = cp[SP]
        y = -accel / G_MPS2
    if cs[FRESH] != 0.0:
        cs[XI] = applied
        cs[XF] = 0.0
        cs[E] = 0.0
        cs[U] = applied
        cs[OUT] = applied
        cs[FRESH] = 0.0
    # pid.output
    e = sp - y
    cs[E] = e
    u_c = cp[D] * e + cs[XI] + cp[B] * cs[XF]
    cs[U] = u_c
    # fsm.step(slip, v, t_dr, u_c, applied)
    tb = applied
    if cs[FFRESH] != 0.0:
        cs[TPREV] = tb
        cs[LPF] = t_dr
        cs[FFRESH] = 0.0
    rate = (tb - cs[TPREV]) / cp[H]
    cs[TPREV] = tb
    cs[DRATE] += cp[ALPHA_RATE] * (rate - cs[DRATE])
    deact = False
    activated = False
    state = int(cs[FSM])
    if cs[ARMED] == 0.0 and slip < cp[L2]:
        cs[ARMED] = 1.0
    v_on = cp[V_ON]
    if state == OFF:
        if v <= v_on:
            state = OFF_LOW_SPEED
        else:
            r = cs[DRATE] / cp[TB_MAX]
            r = 0.0 if r < 0.0 else (1.0 if r > 1.0 else r)
            thr = cp[L1] - (cp[L1] - cp[L2]) * r
            cs[THR] = thr
            if cs[ARMED] != 0.0 and slip > thr and t_dr > cp[RHO_ON] * u_c:
                state = ACTIVE
                activated = True
    elif state == ACTIVE:
        if t_dr <= 0.0 or t_dr < cp[RHO_OFF] * u_c:
            state = OFF if v > v_on else OFF_LOW_SPEED
            deact = True
            cs[ARMED] = 0.0
        elif v <= v_on:
            state = LOW_SPEED_HOLD
            cs[HOLD] = cp[RHO] * cs[LPF]
    elif state == OFF_LOW_SPEED:
        if v > v_on + cp[H_V]:
            state = OFF
    elif state == LOW_SPEED_HOLD:
        if v < cp[V_STOP] or t_dr <= 0.0 or t_dr < cp[RHO_OFF] * cs[LPF]:
            state = OFF_LOW_SPEED
            deact = True
            cs[ARMED] = 0.0
    cs[FSM] = state
    cs[DEACT] = 1.0 if deact else 0.0
    cs[ACT] = 1.0 if activated else 0.0
    # output rule
    prev = cs[OUT]
    du = cp[DU]
    dd = cp[DU_DOWN]
    if state == ACTIVE:
        if activated:  # pid.set_output(prev)
            ee = cs[E]
            cs[XF] = ee
            cs[XI] = prev - (cp[D] + cp[B]) * ee
            cs[U] = prev
            u_c = prev
        u = u_c if u_c > 0.0 else 0.0
        u = _limited(u, prev, du, dd, t_dr)
        appl = u
    elif state == LOW_SPEED_HOLD:
        u = _limited(cs[HOLD], prev, du, dd, t_dr)
        appl = u
    else:
        u = t_dr
        appl = applied
    if deact:  # pid.reset(applied)
        cs[XI] = applied
        cs[XF] = 0.0
        cs[E] = 0.0
        cs[U] = applied
    else:  # pid.advance
        adv = applied if cp[TRACK] != 0.0 else appl
        ee = cs[E]
        cs[XI] += cp[KI_H] * ee + cp[BETA] * (adv - cs[U])
        cs[XF] = cp[A] * cs[XF] + (1.0 - cp[A]) * ee
    # fsm.observe(u, t_dr)
    if state == ACTIVE:
        cs[LPF] += cp[ALPHA_LPF] * (u - cs[LPF])
    elif state != LOW_SPEED_HOLD:
        cs[LPF] = t_dr
    cs[OUT] = u if (state == ACTIVE or state == LOW_SPEED_HOLD) else appl
    cs[SETPOINT] = sp
    cs[MEASURED] = y
    cs[DRIVER] = t_dr
    cs[CONTR] = u_c
    return u



@njit(cache=True, nogil=True)
def control_bank(out, cpar, cst, drv, act, act_adr, steer, r, demand, t_s, front, spar, qpos,
                 spin_qpos, noise, enc, encn, meas):
    """Every wheel's controller of one run at a controller sample at ``t_s`` [s]: the
    sensor (:func:`sense`) measures every wheel from the contact rows ``out``, then each
    controller updates (``front[i]`` is the wheel whose spin a ``relative_slip`` controller
    compares with). Wheels without a controller (``has = 0``) take the driver's torque.
    """
    sense(spar, cst, t_s, out, r, qpos, spin_qpos, noise, enc, encn, meas)
    for i in range(cpar.shape[0]):
        if cpar[i, HAS] == 0.0:
            demand[i] = drv[i]
            continue
        demand[i] = controller_update(cpar[i], cst[i], meas[i, M_SLIP], meas[i, M_V], drv[i],
                                      act[act_adr[i]], steer[i], meas[i, M_OMEGA],
                                      meas[front[i], M_OMEGA], meas[i, M_ACCEL])


@njit(cache=True, nogil=True)
def contact_control(ids, settled, t_rel, sample, sd, idx, consts, road_f, road_i, patches,
                    carcass, tstate, coef, pmu, kout, xfrc, act, act_adr, act_id, steer_ids,
                    ctrl, qpos, spin_qpos, chassis_adr, pv, prof_of, wpar, flags, rear, cpar,
                    cst, demand, cmd, buf, nlog, speed, fail, steps, log_every, drv, steer,
                    steered, t_abs, front, spar, noise, noise_at, enc, encn, meas):
    """Steps 3-5 of ``sim.simulate`` for the copies ``ids`` after ``mj_step1``.

    Tyre forces into ``xfrc``, the driver's and the controllers' demands, select-low, the EMB
    input (saturation, rate limit) into ``ctrl``, and, once settled, every ``log_every``-th
    step (``steps[c]`` counts the settled steps) one logged row per copy into
    ``buf[c, nlog[c]]``. A copy whose tyre state became non-finite gets
    ``fail[c] = (TYRE, wheel, omega)`` and nothing else is written for it. ``drv`` is
    scratch space for one copy's driver torques; ``steer[c]`` is the copy's road-wheel angle
    [rad] (the steering actuators' input, and the controllers' of the wheels with
    ``steered[i]``). At a controller sample the sensor (:func:`sense`, parameters ``spar``)
    measures with the copy's noise draws ``noise[c, k - noise_at[c, 0]]`` for sample
    ``k = steps[c] // n_ctrl`` (the caller keeps them filled) and its encoder history
    ``enc[c]``, ``encn[c]``; ``meas[c]`` is scratch space. Returns the number of such copies.
    """
    nw = idx.shape[0]
    r = consts[0]
    cpos, cquat, cvel = chassis_adr[0], chassis_adr[1], chassis_adr[2]
    nfail = 0
    for j in range(ids.shape[0]):
        c = ids[j]
        sdc = sd[c]
        bad = kernel(sdc, idx, carcass[c], consts, tstate[c], road_f, road_i, patches, coef[c],
                     pmu[c], xfrc[c], kout[c])
        if bad >= 0:
            fail[c, 0] = TYRE
            fail[c, 1] = bad
            fail[c, 2] = sdc[idx[bad, 3]]
            nfail += 1
            continue
        out = kout[c]
        p = prof_of[c]
        for i in range(nw):
            drv[i] = pv[p, i] if settled else 0.0
        # 4. demands: the driver's, or the controllers' at their period (zero-order hold)
        if settled and flags[c, 0] != 0:
            mc = meas[c]
            if sample:  # the sensor sees every wheel
                row_k = (steps[c] // flags[c, 2] - noise_at[c, 0]
                         if spar[c, SP_STD] != 0.0 else 0)
                sense(spar[c], cst[c], t_abs[c], out, r, qpos[c], spin_qpos, noise[c, row_k],
                      enc[c], encn[c], mc)
            for i in range(nw):
                if cpar[c, i, HAS] == 0.0:
                    demand[c, i] = drv[i]
                elif not sample:  # zero-order hold, never above the driver's torque
                    if drv[i] < demand[c, i]:
                        demand[c, i] = drv[i]
                else:
                    demand[c, i] = controller_update(cpar[c, i], cst[c, i], mc[i, M_SLIP],
                                                     mc[i, M_V], drv[i], act[c, act_adr[i]],
                                                     steer[c] if steered[i] else 0.0,
                                                     mc[i, M_OMEGA], mc[front[i], M_OMEGA],
                                                     mc[i, M_ACCEL])
        else:
            for i in range(nw):
                demand[c, i] = drv[i]
        if flags[c, 1] != 0:  # select-low on the rear axle
            low = demand[c, rear[0]]
            for q in range(1, rear.shape[0]):
                if demand[c, rear[q]] < low:
                    low = demand[c, rear[q]]
            for q in range(rear.shape[0]):
                demand[c, rear[q]] = low
        # 5. EMB input: saturation and rate limit
        for i in range(nw):
            u = demand[c, i]
            t_max = wpar[c, i, 1]
            u = 0.0 if u < 0.0 else (t_max if u > t_max else u)
            prev = cmd[c, i]
            s_ = wpar[c, i, 2]
            s_d = wpar[c, i, 0]
            u = prev + s_ if u > prev + s_ else (prev - s_d if u < prev - s_d else u)
            cmd[c, i] = u
            ctrl[c, act_id[i]] = u
        for q in range(steer_ids.shape[0]):
            ctrl[c, steer_ids[q]] = steer[c]
        speed[c] = math.hypot(sdc[cvel], sdc[cvel + 1])
        if settled and steps[c] % log_every == 0:
            row = buf[c, nlog[c]]
            nlog[c] += 1
            row[0] = t_rel
            row[1] = sdc[cpos]
            row[2] = sdc[cpos + 1]
            row[3] = sdc[cpos + 2]
            for q in range(4):
                row[4 + q] = sdc[cquat + q]
            row[8] = sdc[cvel]
            row[9] = sdc[cvel + 1]
            top = drv[0]
            for i in range(1, nw):
                if drv[i] > top:
                    top = drv[i]
            row[10] = top
            row[11] = steer[c]
            for i in range(nw):
                for q in range(13):
                    row[N_CHASSIS + q * nw + i] = out[i, q]
                row[N_CHASSIS + 13 * nw + i] = cmd[c, i]
                row[N_CHASSIS + 14 * nw + i] = act[c, act_adr[i]]
                row[N_CHASSIS + 15 * nw + i] = drv[i]
                row[N_CHASSIS + 16 * nw + i] = qpos[c, spin_qpos[i]]
            if flags[c, 0] != 0:
                base = N_CHASSIS + N_WHEEL_Q * nw
                for i in range(nw):
                    cs = cst[c, i]
                    row[base + i] = cs[FSM]
                    row[base + nw + i] = cs[SETPOINT]
                    row[base + 2 * nw + i] = cs[MEASURED]
                    row[base + 3 * nw + i] = cs[DRIVER]
                    row[base + 4 * nw + i] = cs[CONTR]
    return nfail


@njit(cache=True, nogil=True)
def after_step(ids, settled, act, act_adr, dofs, frictionloss, steps, tm, speed, v_limit,
               stop_speed, stop_hold, still, warn, badqacc, fail, qvel, qacc, qfrc_app,
               slide_k, slide_min):
    """Step 6 of ``sim.simulate`` after ``mj_step2``: the brake for the next step (an
    applied torque while the wheel slides, joint friction near rest), the step count and
    the end tests. Sets ``fail[c, 0]`` to ``DONE`` (stopped), ``BADQACC`` or ``SPEED``;
    returns the number of copies that ended."""
    nw = dofs.shape[0]
    ended = 0
    for j in range(ids.shape[0]):
        c = ids[j]
        for i in range(nw):
            q = dofs[i]
            om = qvel[c, q]
            tb = act[c, act_adr[i]]
            lim = slide_k[i] * abs(qacc[c, q])
            if lim < slide_min:
                lim = slide_min
            if om > lim:
                frictionloss[c, q] = 0.0
                qfrc_app[c, q] = -tb
            elif om < -lim:
                frictionloss[c, q] = 0.0
                qfrc_app[c, q] = tb
            else:
                frictionloss[c, q] = tb
                qfrc_app[c, q] = 0.0
        if not settled:
            continue
        steps[c] += 1
        if steps[c] & 255 == 0 and warn[c, badqacc, 1] != 0:
            fail[c, 0] = BADQACC
            ended += 1
            continue
        if not speed[c] < v_limit[c]:
            fail[c, 0] = SPEED
            ended += 1
            continue
        if speed[c] < stop_speed[c]:
            if math.isnan(still[c]):
                still[c] = tm[c]
            elif tm[c] - still[c] >= stop_hold[c]:
                fail[c, 0] = DONE
                ended += 1
        else:
            still[c] = np.nan
    return ended
