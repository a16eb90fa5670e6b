"""Tyre-road contact of one physics step, for every wheel.

``contact_python`` is the reference: plain Python floats, any tyre model of
:mod:`brakesim.tyre`. ``ContactKernel`` is the same arithmetic, line for line, compiled
with numba for Burckhardt tyres (numba is a dependency); ``simulate(accelerate=...)``
picks it. The equations (radial load, transient slip with a secant relaxation length, the
anchored carcass spring at standstill, the force at the patch) are documented in
:mod:`brakesim.sim`.

Per wheel, the sensor block read from ``sensordata`` is: centre position (3), centre
linear velocity in the world (3), spin axis in the world (3), spin rate (1). The state
per wheel is ``[lambda', tan(alpha'), sigma_x, sigma_y, u_x, u_y]``; the output row is
``OUT_COLS``.
"""

from __future__ import annotations

import math

import numpy as np

# one output row per wheel
OUT_COLS = ("omega", "v_long", "slip", "alpha", "fx", "fy", "fz", "surface", "px", "py",
            "pz", "vsx", "v_lat")
N_OUT = len(OUT_COLS)
# constants shared by all wheels (``consts`` array)
CONST_NAMES = ("r", "r0", "kz", "cz", "dt", "v_stick", "v_slide", "c_stick", "sig_min",
               "v_floor")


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


def numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


_KERNEL = None


def _compile():
    """The compiled kernel (numba caches it on disk next to ``_contact_numba.py``)."""
    global _KERNEL
    if _KERNEL is None:
        from brakesim._contact_numba import kernel

        _KERNEL = kernel
    return _KERNEL


class ContactKernel:
    """The compiled contact step for Burckhardt or Magic Formula tyres on a
    :class:`~brakesim.road.Road`.

    ``step(sensordata, xfrc_flat)`` does what :func:`contact_python` does and returns
    ``(e_tyre_J, bad)``; the state and output rows live in numpy arrays
    (``self.state``, ``self.out``; ``out[:n]`` are the wheels' rows).
    """

    def __init__(self, idx, carcass, consts, state, road, tyres, pmu) -> None:
        from brakesim._contact_numba import coef_row

        coef = [coef_row(t) for t in tyres]  # TypeError for another tyre model
        self._kernel = _compile()
        n = len(idx)
        self.idx = np.asarray(idx, dtype=np.int64).reshape(n, 5)
        self.carcass = np.asarray(carcass, dtype=float).reshape(n, 2)
        self.consts = np.asarray(consts, dtype=float)
        self.state = np.asarray(state, dtype=float).reshape(n, 6).copy()
        self.road_f = np.array([road.split_y_m])
        self.road_i = np.array([road.surfaces.index(road.left),
                                road.surfaces.index(road.right)], dtype=np.int64)
        side = {"both": 0.0, "left": 1.0, "right": 2.0}
        rows = [(x0, x1, side[s], i) for x0, x1, s, i in road._patches]
        self.patches = np.array(rows, dtype=float).reshape(-1, 4)
        self.coef = np.array(coef, dtype=float)
        self.pmu = np.asarray(pmu, dtype=float)
        self.out = np.zeros((n + 1, N_OUT))

    def step(self, sensordata: np.ndarray, xfrc: np.ndarray) -> tuple[float, int]:
        bad = self._kernel(sensordata, self.idx, self.carcass, self.consts, self.state,
                           self.road_f, self.road_i, self.patches, self.coef, self.pmu, xfrc,
                           self.out)
        return float(self.out[len(self.idx), 0]), int(bad)
