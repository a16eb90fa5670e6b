"""Plain-Python contact step, independent of brakesim's compiled kernels, for the tests.

:func:`contact_python` is the contact law as brakesim held it before it was compiled
(plain floats and lists, any tyre's ``forces``). ``forces[s](kappa, alpha, fz)`` takes ISO-W
``kappa`` and brakesim's slip angle (``-alpha`` ISO-W, the old tyre API). Per wheel,
``idx`` rows are ``(pos, vel, axis, omega sensordata addresses, 6 * body)``, ``carcass``
rows ``(cx, cy)``, ``consts`` ``(r, r0, kz, cz, dt, v_stick, v_slide, c_stick, sigma_min,
v_floor)``, ``state`` rows ``[lambda', tan(alpha'), sigma_x, sigma_y, u_x, u_y]``; the 13
output columns are those of ``brakesim.core.records.CONTACT_OUT``.
"""

from __future__ import annotations

import math


def contact_python(sd, idx, carcass, consts, state, surface_of, forces, pmu, xfrc, out):
    """Tyre forces of every wheel from the fresh sensors ``sd`` (a list of floats).

    Writes the world force and moment at each patch into ``xfrc`` (flat ``xfrc_applied``),
    updates ``state`` in place, fills ``out`` rows and returns ``(e_tyre_J, bad)``: the slip
    work of this step and the index of a wheel whose state became non-finite (-1 if none).
    ``surface_of(x, y)`` is the road's surface index, ``forces[s]`` the tyre on surface
    ``s``, ``pmu[s]`` its peak friction.
    """
    r, r0, kz, cz_damp, dt, v_stick, v_slide, c_stick, sig_min, v_floor = consts
    e_tyre = 0.0
    for i in range(len(idx)):
        pa, va, aa, oa, b = idx[i]
        st = state[i]
        ckx, cky = carcass[i]
        px, py, pz = sd[pa], sd[pa + 1], sd[pa + 2]
        vx, vy, vz = sd[va], sd[va + 1], sd[va + 2]
        ax_, ay_ = sd[aa], sd[aa + 1]
        om = sd[oa]
        hn = math.hypot(ax_, ay_)
        hx, hy = ay_ / hn, -ax_ / hn  # heading = spin axis x up
        v_long = vx * hx + vy * hy
        v_lat = vy * hx - vx * hy  # lateral axis = up x heading = (-hy, hx)
        defl = r0 - pz
        fz = kz * defl - cz_damp * vz if defl > 0.0 else 0.0
        if fz < 0.0:
            fz = 0.0
        vsx = v_long - om * r
        av = abs(v_long)
        # transient slip states, exact for sigma and slip velocity held over the step
        sx = st[2]
        a = av / sx
        if a * dt > 1e-9:
            g = -math.expm1(-a * dt)
            st[0] = st[0] * (1.0 - g) + vsx * g / av
        else:
            st[0] += vsx * dt / sx
        sy = st[3]
        a = av / sy
        if a * dt > 1e-9:
            g = -math.expm1(-a * dt)
            st[1] = st[1] * (1.0 - g) - v_lat * g / av
        else:
            st[1] -= v_lat * dt / sy
        si = surface_of(px, py)
        li = st[0]
        ti = st[1]
        alpha = math.atan(ti)
        if fz > 0.0:
            fx, fy = forces[si](-li, alpha, fz)
            # secant relaxation lengths for the next step
            if li > 1e-7 or li < -1e-7:
                s_new = abs(fx / li) / ckx
                st[2] = s_new if s_new > sig_min else sig_min
            if ti > 1e-7 or ti < -1e-7:
                s_new = abs(fy / ti) / cky
                st[3] = s_new if s_new > sig_min else sig_min
            # anchored carcass spring (elasto-plastic), always integrated
            f_max = pmu[si] * fz
            u = st[4] + vsx * dt
            lim = f_max / ckx
            u = lim if u > lim else (-lim if u < -lim else u)
            st[4] = u
            u2 = st[5] + v_lat * dt
            lim = f_max / cky
            u2 = lim if u2 > lim else (-lim if u2 < -lim else u2)
            st[5] = u2
            if av < v_slide:
                sxf = -(ckx * u + c_stick * vsx)
                syf = -(cky * u2 + c_stick * v_lat)
                n2 = math.hypot(sxf, syf)
                if n2 > f_max:
                    sxf *= f_max / n2
                    syf *= f_max / n2
                if av <= v_stick:
                    fx, fy = sxf, syf
                else:
                    w_s = 0.5 * (1.0 + math.cos(math.pi * (av - v_stick) / (v_slide - v_stick)))
                    fx += w_s * (sxf - fx)
                    fy += w_s * (syf - fy)
        else:
            fx = fy = 0.0
            st[4] = st[5] = 0.0
        if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(v_long)):
            return e_tyre, i
        # world force at the patch (r below the centre) and its moment about the centre
        fwx = fx * hx - fy * hy
        fwy = fx * hy + fy * hx
        xfrc[b] = fwx
        xfrc[b + 1] = fwy
        xfrc[b + 2] = fz
        xfrc[b + 3] = r * fwy
        xfrc[b + 4] = -r * fwx
        e_tyre -= (fx * vsx + fy * v_lat) * dt
        o = out[i]
        o[0] = om
        o[1] = v_long
        o[2] = vsx / (av if av > v_floor else v_floor)
        o[3] = alpha
        o[4] = fx
        o[5] = fy
        o[6] = fz
        o[7] = si
        o[8] = px
        o[9] = py
        o[10] = pz
        o[11] = vsx
        o[12] = v_lat
    return e_tyre, -1
