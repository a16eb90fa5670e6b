"""``slip_pid`` vectorised across copies and wheels: the same law as
:class:`brakesim.control.slip.SlipPidController` (FSM of Figure 3.10 around the PID (3.11)),
element-wise on numpy arrays of shape ``(copies, wheels)``.

Every branch of the scalar controller is evaluated with masks, with the same floating-point
operations in the same order, so a copy reproduces the scalar controller bit for bit (the
law has no transcendental function per sample; its constants come from the scalar classes).
Only the ideal sensor (no noise, no quantisation, true speed) is supported.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from brakesim.control.slip import SlipPidController

OFF, OFF_LOW_SPEED, ACTIVE, LOW_SPEED_HOLD = 0, 1, 2, 3
STATE_NAMES = ("off", "off_low_speed", "active", "low_speed_hold")


class VectorSlipPid:
    """``slip_pid`` for ``(n, nw)`` wheels; ``ctrls[k][i]`` is copy k's scalar controller of
    wheel i (its parameters and constants are read from it), or ``None`` for a wheel that
    passes the driver's torque through."""

    def __init__(self, ctrls: Sequence[Sequence[object | None]]) -> None:
        n, nw = len(ctrls), len(ctrls[0])
        self.has = np.array([[c is not None for c in row] for row in ctrls])

        def param(get, default=0.0):
            return np.array([[get(c) if c is not None else default for c in row]
                             for row in ctrls], dtype=float)

        for row in ctrls:
            for c in row:
                if c is not None and not isinstance(c, SlipPidController):
                    raise ValueError(f"the batched path runs slip_pid only, got {c.kind!r}")
                if c is not None and c._k != 0.0:
                    raise ValueError("the batched path runs slip_pid without curve adaptation")
        self.sp = param(lambda c: c._sp)
        self.d = param(lambda c: c.pid._d)
        self.b = param(lambda c: c.pid._b)
        self.ki_h = param(lambda c: c.pid._ki_h)
        self.a = param(lambda c: c.pid._a)
        self.beta = param(lambda c: c.pid._beta)
        self.track = np.array([[bool(c._track_measured) if c is not None else False
                                for c in row] for row in ctrls])
        self.du = param(lambda c: c._rate_step_nm)
        self.h = param(lambda c: c.fsm.sample_time_s, 1.0)
        self.alpha_rate = param(lambda c: c.fsm._alpha_rate)
        self.alpha_lpf = param(lambda c: c.fsm._alpha_lpf)
        p = {k: param(lambda c, k=k: getattr(c.fsm.params, k), 1.0) for k in (
            "rho_off", "rho_on", "rho", "lambda1_th", "lambda2_th", "tb_rate_max", "v_on_mps",
            "v_stop_mps", "h_v_mps")}
        self.p = p
        z = np.zeros((n, nw))
        # PID
        self.xi, self.xf, self.e, self.u = z.copy(), z.copy(), z.copy(), z.copy()
        # FSM
        self.state = np.zeros((n, nw), dtype=np.int8)
        self.lpf, self.hold, self.rate, self.tprev = z.copy(), z.copy(), z.copy(), z.copy()
        self.fresh = np.ones((n, nw), dtype=bool)
        self.out = z.copy()
        # telemetry
        self.setpoint, self.measured, self.driver, self.controller = (z.copy(), z.copy(),
                                                                      z.copy(), z.copy())

    def update(self, rows: np.ndarray, slip: np.ndarray, v: np.ndarray, t_dr_in: np.ndarray,
               applied_m: np.ndarray) -> np.ndarray:
        """One sample for the copies ``rows`` (index array): torque demands ``(len(rows), nw)``.

        ``slip``, ``v`` (vehicle speed at the wheel, m/s), ``t_dr_in`` (driver torque, N m) and
        ``applied_m`` (the EMB's torque, N m) are the ideal sensor's readings.
        """
        p = {k: a[rows] for k, a in self.p.items()}
        t_dr = np.where(t_dr_in < 0.0, 0.0, t_dr_in)
        sp = self.sp[rows]
        y = slip
        xi, xf = self.xi[rows], self.xf[rows]
        out = self.out[rows]
        fresh = self.fresh[rows]
        # first sample after reset: pid.reset(applied), out = applied
        xi = np.where(fresh, applied_m, xi)
        xf = np.where(fresh, 0.0, xf)
        out = np.where(fresh, applied_m, out)
        d, b = self.d[rows], self.b[rows]
        e = sp - y
        u_c = d * e + xi + b * xf
        # ---- FSM step (brake_torque = applied)
        tb = applied_m
        tprev = np.where(fresh, tb, self.tprev[rows])
        lpf = np.where(fresh, t_dr, self.lpf[rows])
        self.fresh[rows] = False
        rate = (tb - tprev) / self.h[rows]
        tprev = tb
        drate = self.rate[rows]
        drate = drate + self.alpha_rate[rows] * (rate - drate)
        st = self.state[rows]
        hold = self.hold[rows]
        new = st.copy()
        activated = np.zeros(st.shape, dtype=bool)
        deactivated = np.zeros(st.shape, dtype=bool)
        v_on = p["v_on_mps"]
        # off
        m_off = st == OFF
        low = m_off & (v <= v_on)
        new[low] = OFF_LOW_SPEED
        r = drate / p["tb_rate_max"]
        r = np.where(r < 0.0, 0.0, np.where(r > 1.0, 1.0, r))
        thr = p["lambda1_th"] - (p["lambda1_th"] - p["lambda2_th"]) * r
        act_now = m_off & ~low & (y > thr) & (t_dr > p["rho_on"] * u_c)
        new[act_now] = ACTIVE
        activated |= act_now
        # active
        m_act = st == ACTIVE
        release = m_act & ((t_dr <= 0.0) | (t_dr < p["rho_off"] * u_c))
        new[release & (v > v_on)] = OFF
        new[release & ~(v > v_on)] = OFF_LOW_SPEED
        deactivated |= release
        to_hold = m_act & ~release & (v <= v_on)
        new[to_hold] = LOW_SPEED_HOLD
        hold = np.where(to_hold, p["rho"] * lpf, hold)
        # off_low_speed
        m_ols = st == OFF_LOW_SPEED
        new[m_ols & (v > v_on + p["h_v_mps"])] = OFF
        # low_speed_hold
        m_lsh = st == LOW_SPEED_HOLD
        leave = m_lsh & ((v < p["v_stop_mps"]) | (t_dr <= 0.0) | (t_dr < p["rho_off"] * lpf))
        new[leave] = OFF_LOW_SPEED
        deactivated |= leave
        st = new
        # ---- output rule
        prev = out
        du = self.du[rows]
        is_act = st == ACTIVE
        is_lsh = st == LOW_SPEED_HOLD
        # bumpless transfer on activation: pid.set_output(prev)
        set_out = is_act & activated
        xf = np.where(set_out, e, xf)
        xi = np.where(set_out, prev - (d + b) * e, xi)
        u_c = np.where(set_out, prev, u_c)
        u_pid = u_c  # pid._u after output / set_output
        ua = np.where(u_c > 0.0, u_c, 0.0)
        uh = hold
        u_auto = np.where(is_act, ua, uh)
        u_auto = np.where(u_auto > prev + du, prev + du,
                          np.where(u_auto < prev - du, prev - du, u_auto))
        u_auto = np.where(u_auto > t_dr, t_dr, u_auto)
        u_auto = np.where(is_act & (u_auto < 0.0), 0.0, u_auto)
        auto = is_act | is_lsh
        u = np.where(auto, u_auto, t_dr)
        applied = np.where(auto, u_auto, applied_m)
        # PID state: reset on de-activation, else advance
        adv_in = np.where(self.track[rows], applied_m, applied)
        xi_adv = xi + (self.ki_h[rows] * e + self.beta[rows] * (adv_in - u_pid))
        a = self.a[rows]
        xf_adv = a * xf + (1.0 - a) * e
        xi = np.where(deactivated, applied_m, xi_adv)
        xf = np.where(deactivated, 0.0, xf_adv)
        u_store = np.where(deactivated, applied_m, u_pid)
        # FSM observe
        lpf = np.where(st == ACTIVE, lpf + self.alpha_lpf[rows] * (u - lpf),
                       np.where(st != LOW_SPEED_HOLD, t_dr, lpf))
        out = np.where(auto, u, applied)
        has = self.has[rows]
        # write back (wheels without a controller keep zeros)
        self.xi[rows], self.xf[rows], self.e[rows], self.u[rows] = xi, xf, e, u_store
        self.state[rows] = np.where(has, st, self.state[rows])
        self.lpf[rows], self.hold[rows], self.rate[rows], self.tprev[rows] = lpf, hold, drate, tprev
        self.out[rows] = out
        self.setpoint[rows], self.measured[rows] = sp, y
        self.driver[rows], self.controller[rows] = t_dr, u_c
        return np.where(has, u, t_dr_in)
