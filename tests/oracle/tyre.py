"""Plain-Python tyre laws, independent of brakesim's compiled kernels, for the tests.

The equations as brakesim held them before its laws were compiled, on Python floats
(``MATH``) or broadcast numpy arrays (``NUMPY``). Both take brakesim's old inputs: ISO-W
``kappa`` (negative braking) and brakesim's slip angle ``alpha`` (``-alpha_iso``; positive
gives ``fy > 0``).

- :func:`mf_forces` (Magic Formula 6.1/6.2, Pacejka 2012 (4.E1)-(4.E67), zero camber) over
  the 50 folded coefficients ``MagicFormula._k`` (order of ``MF_COEFFICIENTS``);
- :func:`burckhardt_forces`, the resultant-slip rule over ``(c1, c2, c3)``.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

_EPS = 1e-6  # guards B = K / (C D) (4.E6a), as MFeval
_S_MIN = 1e-12  # floor of the resultant slip of the Burckhardt rule

MATH = SimpleNamespace(
    sin=math.sin,
    cos=math.cos,
    tan=math.tan,
    atan=math.atan,
    exp=math.exp,
    expm1=math.expm1,
    sqrt=math.sqrt,
    hypot=math.hypot,
    copysign=math.copysign,
    minimum=min,
    maximum=max,
    abs=abs,
)

NUMPY = SimpleNamespace(
    sin=np.sin,
    cos=np.cos,
    tan=np.tan,
    atan=np.arctan,
    exp=np.exp,
    expm1=np.expm1,
    sqrt=np.sqrt,
    hypot=np.hypot,
    copysign=np.copysign,
    minimum=np.minimum,
    maximum=np.maximum,
    abs=np.abs,
)


def mf_forces(k: tuple, kappa, alpha, fz, xp: SimpleNamespace):
    """Combined-slip (fx, fy) in N; ``k`` is ``MagicFormula._k``, ``xp`` a backend.

    Written once for floats (``MATH``) and arrays (``NUMPY``). ``alpha`` is brakesim's slip
    angle; the formulas use ``alpha_iso = -alpha``.
    """
    # fmt: off
    (fz0, cx, mux_a, mux_b, kx_a, kx_b, pkx3, shx_a, shx_b, svx_a, svx_b, ex_a, ex_b, ex_c,
     pex4, lex, ky_a, ky_b, pky4, shy_a, shy_b, svy_a, svy_b, cy, muy_a, muy_b, ey_a, ey_b,
     pey3, ley, rbx1, rbx2, rcx1, exa_a, exa_b, rhx1, vyk_a, vyk_b, rvy4, rvy5, rvy6,
     rby1, rby2, rby3, rcy1, eyk_a, eyk_b, shyk_a, shyk_b, lvyka) = k
    # fmt: on
    sin, atan = xp.sin, xp.atan
    fz = xp.maximum(fz, 0.0)
    dfz = (fz - fz0) / fz0  # (4.E2a)
    a_star = -xp.tan(alpha)  # alpha* = tan(alpha_iso) (4.E3)

    # Pure longitudinal slip (4.E9)-(4.E18), zero camber
    dx = (mux_a + mux_b * dfz) * fz  # (4.E12), (4.E13)
    kxk = fz * (kx_a + kx_b * dfz) * xp.exp(pkx3 * dfz)  # (4.E15)
    cdx = cx * dx
    bx = kxk / (cdx + xp.copysign(_EPS, cdx))  # (4.E16)
    kx = kappa + (shx_a + shx_b * dfz)  # (4.E10), (4.E17)
    ex = (ex_a + ex_b * dfz + ex_c * dfz * dfz) * (1.0 - pex4 * xp.copysign(1.0, kx)) * lex
    ex = xp.minimum(ex, 1.0)  # (4.E14), E <= 1
    bkx = bx * kx
    fx0 = dx * sin(cx * atan(bkx - ex * (bkx - atan(bkx)))) + fz * (svx_a + svx_b * dfz)

    # Pure lateral slip (4.E19)-(4.E30), zero camber
    kya = ky_a * sin(pky4 * atan(fz * ky_b))  # (4.E25)
    ay = a_star + (shy_a + shy_b * dfz)  # (4.E20), (4.E27)
    muy = muy_a + muy_b * dfz  # (4.E23)
    dy = muy * fz  # (4.E22)
    ey = (ey_a + ey_b * dfz) * (1.0 - pey3 * xp.copysign(1.0, ay)) * ley
    ey = xp.minimum(ey, 1.0)  # (4.E24), E <= 1
    cdy = cy * dy
    by = kya / (cdy + xp.copysign(_EPS, cdy))  # (4.E26)
    bay = by * ay
    fy0 = dy * sin(cy * atan(bay - ey * (bay - atan(bay)))) + fz * (svy_a + svy_b * dfz)

    # Combined slip, longitudinal (4.E50)-(4.E57)
    bxa = rbx1 * xp.cos(atan(rbx2 * kappa))  # (4.E54), LXAL folded into rbx1
    exa = xp.minimum(exa_a + exa_b * dfz, 1.0)  # (4.E56)
    bs = bxa * (a_star + rhx1)  # (4.E53)
    b0 = bxa * rhx1
    gxa = xp.cos(rcx1 * atan(bs - exa * (bs - atan(bs)))) / xp.cos(
        rcx1 * atan(b0 - exa * (b0 - atan(b0)))
    )  # (4.E51), (4.E52)

    # Combined slip, lateral (4.E58)-(4.E67)
    shyk = shyk_a + shyk_b * dfz  # (4.E65)
    eyk = xp.minimum(eyk_a + eyk_b * dfz, 1.0)  # (4.E64)
    byk = rby1 * xp.cos(atan(rby2 * (a_star - rby3)))  # (4.E62), LYKA folded into rby1
    bk = byk * (kappa + shyk)  # (4.E61)
    b0 = byk * shyk
    gyk = xp.cos(rcy1 * atan(bk - eyk * (bk - atan(bk)))) / xp.cos(
        rcy1 * atan(b0 - eyk * (b0 - atan(b0)))
    )  # (4.E59), (4.E60)
    dvyk = dy * (vyk_a + vyk_b * dfz) * xp.cos(atan(rvy4 * a_star))  # (4.E67)
    svyk = dvyk * sin(rvy5 * atan(rvy6 * kappa)) * lvyka  # (4.E66)
    return gxa * fx0, gyk * fy0 + svyk  # (4.E50), (4.E58)


def burckhardt_forces(c: tuple[float, float, float], kappa, alpha, fz, xp: SimpleNamespace):
    """Combined-slip forces (fx, fy) in N for ISO-W ``kappa``, ``alpha`` (rad), ``fz`` (N).

    Written once for both backends (``xp`` = ``MATH`` or ``NUMPY``); see ``Burckhardt``.
    """
    c1, c2, c3 = c
    fz = xp.maximum(fz, 0.0)
    sx = -kappa * xp.cos(alpha)  # lambda cos(alpha): longitudinal slip speed / wheel speed
    sy = xp.sin(alpha)  # lateral slip speed / wheel speed
    s = xp.maximum(xp.hypot(sx, sy), _S_MIN)
    sm = xp.minimum(s, 1.0)
    g = fz * (c1 * -xp.expm1(-c2 * sm) - c3 * sm) / s  # mu(s) fz / s
    return -g * sx, g * sy
