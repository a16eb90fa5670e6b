"""The compiled contact step (numba); see :mod:`brakesim.contact` for the algorithm.

Kept in its own module, at module level, so that numba's on-disk cache finds the compiled
code again in the next process (and so that ``import brakesim`` does not import numba).
The arithmetic is :func:`brakesim.contact.contact_python` line for line, with the
Burckhardt combined-slip rule of :mod:`brakesim.tyre.burckhardt` inlined and the Magic
Formula of :mod:`brakesim.tyre._mf_numba`.
"""

import math

from numba import njit

from brakesim.core.jit import drop_if_changed

drop_if_changed(__file__, ("tyre/_mf_numba.py",))

from brakesim.tyre._mf_numba import N_COEF, mf_forces  # noqa: E402

#: a tyre's row of ``coef``: its model, then its coefficients
BURCKHARDT, MAGIC_FORMULA = 0.0, 1.0
COEF_WIDTH = 1 + N_COEF


def coef_row(tyre) -> list[float]:
    """The ``coef`` row of a Burckhardt or Magic Formula tyre (on its surface)."""
    from brakesim.tyre import Burckhardt, MagicFormula

    if isinstance(tyre, MagicFormula):
        row = [MAGIC_FORMULA, *tyre._k]
    elif isinstance(tyre, Burckhardt):
        row = [BURCKHARDT, *tyre._c]
    else:
        raise TypeError(f"the compiled contact runs Burckhardt and Magic Formula tyres, "
                        f"not {type(tyre).__name__}")
    return row + [0.0] * (COEF_WIDTH - len(row))


@njit(cache=True, nogil=True, inline="always")
def road_index(x, y, split_y, left_i, right_i, patches):
    for k in range(patches.shape[0]):
        x0, x1, side, idx = patches[k, 0], patches[k, 1], patches[k, 2], patches[k, 3]
        if x0 <= x < x1 and (side == 0.0 or (side == 1.0) == (y >= split_y)):
            return int(idx)
    return left_i if y >= split_y else right_i


@njit(cache=True, nogil=True, inline="always")
def kernel(sd, idx, carcass, consts, state, road_f, road_i, patches, coef, pmu, xfrc, out):
    r, r0, kz, cz_damp, dt = consts[0], consts[1], consts[2], consts[3], consts[4]
    v_stick, v_slide, c_stick = consts[5], consts[6], consts[7]
    sig_min, v_floor = consts[8], consts[9]
    e_tyre = 0.0
    for i in range(idx.shape[0]):
        pa, va, aa, oa, b = idx[i, 0], idx[i, 1], idx[i, 2], idx[i, 3], idx[i, 4]
        ckx, cky = carcass[i, 0], carcass[i, 1]
        px, py, pz = sd[pa], sd[pa + 1], sd[pa + 2]
        vx, vy, vz = sd[va], sd[va + 1], sd[va + 2]
        ax_, ay_ = sd[aa], sd[aa + 1]
        om = sd[oa]
        hn = math.hypot(ax_, ay_)
        hx, hy = ay_ / hn, -ax_ / hn
        v_long = vx * hx + vy * hy
        v_lat = vy * hx - vx * hy
        defl = r0 - pz
        fz = kz * defl - cz_damp * vz if defl > 0.0 else 0.0
        if fz < 0.0:
            fz = 0.0
        vsx = v_long - om * r
        av = abs(v_long)
        sx = state[i, 2]
        a = av / sx
        if a * dt > 1e-9:
            g = -math.expm1(-a * dt)
            state[i, 0] = state[i, 0] * (1.0 - g) + vsx * g / av
        else:
            state[i, 0] += vsx * dt / sx
        sy = state[i, 3]
        a = av / sy
        if a * dt > 1e-9:
            g = -math.expm1(-a * dt)
            state[i, 1] = state[i, 1] * (1.0 - g) - v_lat * g / av
        else:
            state[i, 1] -= v_lat * dt / sy
        si = road_index(px, py, road_f[0], road_i[0], road_i[1], patches)
        li = state[i, 0]
        ti = state[i, 1]
        alpha = math.atan(ti)
        if fz > 0.0:
            if coef[si, 0] == MAGIC_FORMULA:
                fx, fy = mf_forces(coef[si, 1:], -li, alpha, fz)
            else:
                # Burckhardt combined slip (brakesim.tyre.burckhardt._combined)
                c1, c2, c3 = coef[si, 1], coef[si, 2], coef[si, 3]
                sxs = li * math.cos(alpha)
                sys_ = math.sin(alpha)
                s = max(math.hypot(sxs, sys_), 1e-12)
                sm = min(s, 1.0)
                gg = fz * (c1 * -math.expm1(-c2 * sm) - c3 * sm) / s
                fx = -gg * sxs
                fy = gg * sys_
            if li > 1e-7 or li < -1e-7:
                s_new = abs(fx / li) / ckx
                state[i, 2] = s_new if s_new > sig_min else sig_min
            if ti > 1e-7 or ti < -1e-7:
                s_new = abs(fy / ti) / cky
                state[i, 3] = s_new if s_new > sig_min else sig_min
            f_max = pmu[si] * fz
            u = state[i, 4] + vsx * dt
            lim = f_max / ckx
            u = lim if u > lim else (-lim if u < -lim else u)
            state[i, 4] = u
            u2 = state[i, 5] + v_lat * dt
            lim = f_max / cky
            u2 = lim if u2 > lim else (-lim if u2 < -lim else u2)
            state[i, 5] = u2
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
            fx = 0.0
            fy = 0.0
            state[i, 4] = 0.0
            state[i, 5] = 0.0
        if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(v_long)):
            out[idx.shape[0], 0] = e_tyre
            return i
        fwx = fx * hx - fy * hy
        fwy = fx * hy + fy * hx
        xfrc[b] = fwx
        xfrc[b + 1] = fwy
        xfrc[b + 2] = fz
        xfrc[b + 3] = r * fwy
        xfrc[b + 4] = -r * fwx
        e_tyre -= (fx * vsx + fy * v_lat) * dt
        out[i, 0] = om
        out[i, 1] = v_long
        out[i, 2] = vsx / (av if av > v_floor else v_floor)
        out[i, 3] = alpha
        out[i, 4] = fx
        out[i, 5] = fy
        out[i, 6] = fz
        out[i, 7] = si
        out[i, 8] = px
        out[i, 9] = py
        out[i, 10] = pz
        out[i, 11] = vsx
        out[i, 12] = v_lat
    out[idx.shape[0], 0] = e_tyre
    return -1


@njit(cache=True, nogil=True)
def wheel_quats(chassis, steer, spin, out):
    """``brakesim.sim._wheel_quats`` in one pass: ``out[j, k]`` is the world orientation
    (w, x, y, z) of wheel ``j`` at sample ``k``, chassis * rot_z(steer) * rot_y(spin)."""
    for j in range(steer.shape[0]):
        for k in range(steer.shape[1]):
            h = 0.5 * steer[j, k]
            g = 0.5 * spin[j, k]
            cs, ss, cy, sy = math.cos(h), math.sin(h), math.cos(g), math.sin(g)
            w2, x2, y2, z2 = cs * cy, -ss * sy, cs * sy, ss * cy
            w1, x1, y1, z1 = chassis[k, 0], chassis[k, 1], chassis[k, 2], chassis[k, 3]
            out[j, k, 0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
            out[j, k, 1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
            out[j, k, 2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
            out[j, k, 3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
