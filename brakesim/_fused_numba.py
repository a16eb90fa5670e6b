"""One run's whole stepping loop compiled (numba), calling MuJoCo's C ``mj_step1``/``mj_step2``.

:func:`run_steps` is the loop of :func:`brakesim.sim.simulate` for the runs whose every part
has a compiled twin: Burckhardt tyres (:func:`brakesim._contact_numba.kernel`), the sensor
model and the controllers ``none`` / ``slip_pid`` / ``relative_slip`` / ``deceleration``;
the driver is a pedal profile (:func:`pedal_level`, the arithmetic of
:func:`brakesim.runner.pedal_profile`) or tables of the Python brake and steering profiles
evaluated ahead at the loop's own times, the heading-holding driver
:class:`brakesim.sim.YawHoldDriver` compiled (:func:`yaw_hold`). The step itself is
:func:`brakesim._batch_numba.contact_control` and :func:`~brakesim._batch_numba.after_step`
with a batch of one copy. MuJoCo's step functions are called on the ``MjModel``/``MjData``
of the Python bindings through their addresses, so nothing of a step goes through Python;
the loop comes back to Python only to settle, to refill its tables, to hand over a full log
buffer and to end.

The shared library of the ``mujoco`` package is loaded into numba's symbol table when this
module is imported; :func:`available` says whether that worked. At module level with
``cache=True`` so that numba's on-disk cache finds the compiled code in the next process.
"""

from __future__ import annotations

import glob
import math
import os

import mujoco
import numpy as np
from numba import njit, types

from brakesim.core.jit import drop_if_changed

drop_if_changed(__file__, ("_batch_numba.py", "_contact_numba.py", "tyre/_mf_numba.py"))

from brakesim._batch_numba import SP_STD, after_step, contact_control  # noqa: E402

# run_steps return codes
MAX_STEPS, SETTLE, DURATION, BUFFER_FULL, TYRE_FAIL, ENDED, TABLE_END, NOISE_END = range(8)
# pedal row: kind, level, start [s], ramp [s] (>= 1e-9), release [s] (nan: none),
# period [s], on [s], count
PEDAL_NONE, PEDAL_STEP, PEDAL_PULSES = 0.0, 1.0, 2.0


def _library() -> str | None:
    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        hits = sorted(glob.glob(os.path.join(here, pattern)))
        if hits:
            return hits[0]
    return None


def _load() -> bool:
    path = _library()
    if path is None:
        return False
    try:
        import llvmlite.binding as llvm

        llvm.load_library_permanently(path)
    except (OSError, RuntimeError):
        return False
    return True


_LOADED = _load()


def available() -> bool:
    """Whether MuJoCo's C library could be bound (then :func:`run_steps` can run)."""
    return _LOADED


def compiled_on_disk() -> bool:
    """Whether numba's cache holds a valid :func:`run_steps` for this source (else the
    first run compiles it, some 10-20 s once after an install or an update). Asks numba's
    own index (wherever ``NUMBA_CACHE_DIR`` puts it); a numba without that interface is
    answered from the package's cache folder."""
    try:
        return bool(run_steps._cache._cache_file._load_index())
    except (AttributeError, OSError, TypeError, ValueError):
        cache = os.path.join(os.path.dirname(__file__), "__pycache__")
        return bool(glob.glob(os.path.join(cache, "_fused_numba.run_steps-*.nbi")))


def warm_up() -> None:
    """Compile :func:`run_steps` into numba's cache with a short quarter-car stop (so that
    processes started afterwards load it instead of each compiling it)."""
    from brakesim.sim import simulate
    from brakesim.tyre import Burckhardt

    simulate(vehicle="quarter_car", tyre=Burckhardt(), v0_mps=5.0, duration_s=0.01,
             settle_s=0.0)


_sig = types.void(types.uint64, types.uint64)
mj_step1 = types.ExternalFunction("mj_step1", _sig)
mj_step2 = types.ExternalFunction("mj_step2", _sig)


@njit(cache=True, nogil=True)
def pedal_level(t, p):
    """Pedal level 0..1 at ``t`` [s]: :func:`brakesim.runner.pedal_profile` on a row ``p``."""
    kind, level, start, ramp = p[0], p[1], p[2], p[3]
    if kind == PEDAL_NONE or t < start:
        return 0.0
    if kind == PEDAL_STEP:
        x = level * min((t - start) / ramp, 1.0)
        release = p[4]
        if not math.isnan(release) and t >= release:
            x = min(x, level * max(1.0 - (t - release) / ramp, 0.0))
        return x
    period, on, count = p[5], p[6], p[7]
    k = int((t - start) // period)
    if k >= count:
        return 0.0
    tau = t - start - k * period
    if tau < on:
        return level * min(tau / ramp, 1.0)
    return level * max(1.0 - (tau - on) / ramp, 0.0)


@njit(cache=True, nogil=True)
def yaw_hold(y, base, sd, cquat, dt):
    """``brakesim.sim.YawHoldDriver`` at one step: the road-wheel angle [rad] from the
    chassis quaternion in ``sd`` and the base angle ``base``. ``y`` holds the gains
    ``(1, k_yaw, k_rate, max_angle)`` and the state ``(has_prev, yaw_prev, has_ref, ref)``
    (the yaw rate is the wrapped difference of the yaw over the step, 0 on the first)."""
    qw, qx, qy, qz = sd[cquat], sd[cquat + 1], sd[cquat + 2], sd[cquat + 3]
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    yaw_rate = 0.0 if y[4] == 0.0 else (
        (yaw - y[5] + math.pi) % (2 * math.pi) - math.pi) / dt
    y[4] = 1.0
    y[5] = yaw
    if y[6] == 0.0:
        y[6] = 1.0
        y[7] = yaw
    err = (yaw - y[7] + math.pi) % (2 * math.pi) - math.pi
    d = base - y[1] * err - y[2] * yaw_rate
    m = y[3]
    return m if d > m else (-m if d < -m else d)


@njit(cache=True, nogil=True)
def run_steps(m_addr, d_addr, max_steps, settled, t_start, dt, duration, n_ctrl, log_every,
              pedal, full, tables, drv_table, steer_table, table_at, tm, energy, qvel, qfrc_c,
              ids, sd, idx, consts, road_f, road_i, patches, carcass, tstate, coef, pmu, kout,
              xfrc, act, act_adr, act_id, steer_ids, ctrl, qpos, spin_qpos, chassis_adr, pv,
              prof_of, wpar, flags, rear, cpar, cst, demand, cmd, buf, nlog, speed, fail,
              dofs, frictionloss, steps, v_limit, stop_speed, stop_hold, still, warn, badqacc,
              qvel2, qacc2, qfrc_app2, slide_k, slide_min, steered, front, spar, noise,
              noise_at, enc, encn, meas, yaw):
    """Up to ``max_steps`` steps of one run (copy 0 of the batch arrays); returns
    ``(code, steps_taken)``.

    The driver: with ``tables`` false, the pedal row ``pedal`` times the full-pedal torques
    ``full`` and no steering; with ``tables`` true, row ``steps[0] - table_at[0]`` of
    ``drv_table`` (torque per wheel) and ``steer_table`` (road-wheel angle) for each settled
    step, the caller having evaluated its Python profiles at those times (``TABLE_END``
    when the rows ``table_at[1]`` are used up); with ``yaw[0]`` set the steering table
    holds the base angle of a heading-holding driver (:func:`yaw_hold`). The sensor's noise
    draws likewise
    (``NOISE_END`` when the sample ``steps[0] // n_ctrl`` is past the rows ``noise_at[0]``).
    ``qvel2``, ``qacc2``, ``qfrc_app2`` are ``d.qvel``, ``d.qacc``, ``d.qfrc_applied`` as rows
    of one copy. ``tm[0]`` is the simulated time, advanced by ``dt`` after each ``mj_step2``
    exactly as MuJoCo advances ``d.time``; ``energy`` accumulates the brake and tyre work [J].
    Codes: ``SETTLE`` (the settling time is over: the caller shifts the car to x = 0 and
    calls again with ``settled``), ``DURATION``, ``BUFFER_FULL`` (the caller empties
    ``buf``), ``TYRE_FAIL`` (non-finite tyre state, ``fail`` says where), ``ENDED``
    (``fail[0, 0]``: stopped, bad acceleration or runaway speed), ``MAX_STEPS``.
    """
    nw = idx.shape[0]
    cap = buf.shape[1]
    drv = np.zeros(nw)
    steer = np.zeros(1)
    k = 0
    while k < max_steps:
        t_now = tm[0]
        if not settled and t_now >= t_start - 0.5 * dt:
            return SETTLE, k
        t_rel = t_now - t_start
        if settled:
            if t_rel >= duration - 0.5 * dt:
                return DURATION, k
            if tables:
                row = steps[0] - table_at[0]
                if row >= table_at[1]:
                    return TABLE_END, k
                for i in range(nw):
                    pv[0, i] = drv_table[row, i]
                steer[0] = steer_table[row]
            else:
                x = pedal_level(t_rel, pedal)
                for i in range(nw):
                    pv[0, i] = x * full[i]
            if (spar[0, SP_STD] != 0.0 and flags[0, 0] != 0 and steps[0] % n_ctrl == 0
                    and steps[0] // n_ctrl - noise_at[0, 0] >= noise_at[0, 1]):
                return NOISE_END, k
        mj_step1(m_addr, d_addr)
        if settled and yaw[0] != 0.0:  # the driver holds the heading (base from the table)
            steer[0] = yaw_hold(yaw, steer_table[steps[0] - table_at[0]], sd[0],
                                chassis_adr[1], dt)
        nfail = contact_control(
            ids, settled, t_rel, steps[0] % n_ctrl == 0, sd, idx, consts, road_f, road_i,
            patches, carcass, tstate, coef, pmu, kout, xfrc, act, act_adr, act_id, steer_ids,
            ctrl, qpos, spin_qpos, chassis_adr, pv, prof_of, wpar, flags, rear, cpar, cst,
            demand, cmd, buf, nlog, speed, fail, steps, log_every, drv, steer, steered, tm,
            front, spar, noise, noise_at, enc, encn, meas)
        if nfail:
            return TYRE_FAIL, k
        energy[1] += kout[0, nw, 0]
        mj_step2(m_addr, d_addr)
        tm[0] += dt
        for i in range(nw):
            q = dofs[i]
            energy[0] -= (qfrc_c[q] + qfrc_app2[0, q]) * qvel[q] * dt
        ended = after_step(ids, settled, act, act_adr, dofs, frictionloss, steps, tm, speed,
                           v_limit, stop_speed, stop_hold, still, warn, badqacc, fail, qvel2,
                           qacc2, qfrc_app2, slide_k, slide_min)
        k += 1
        if ended:
            return ENDED, k
        if settled and nlog[0] == cap:
            return BUFFER_FULL, k
    return MAX_STEPS, k
