"""The Magic Formula forces compiled (numba): :func:`brakesim.tyre.magic_formula._mf_forces`
on Python floats, the same equations in the same order, for the compiled contact step.

``k`` is the array of ``MagicFormula._k`` (the file's coefficients folded with its scaling
factors, pressure and road friction). The tests hold it to the plain-Python path.
"""

import math

from numba import njit

#: length of ``k``
N_COEF = 50
_EPS = 1e-6  # brakesim.tyre.magic_formula._EPS


@njit(cache=True, nogil=True, inline="always")
def mf_forces(k, kappa, alpha, fz):
    """Combined-slip (fx, fy) in N for ``kappa`` (ISO-W, negative braking), brakesim's
    ``alpha`` [rad] and ``fz`` [N]."""
    fz0 = k[0]
    cx = k[1]
    mux_a = k[2]
    mux_b = k[3]
    kx_a = k[4]
    kx_b = k[5]
    pkx3 = k[6]
    shx_a = k[7]
    shx_b = k[8]
    svx_a = k[9]
    svx_b = k[10]
    ex_a = k[11]
    ex_b = k[12]
    ex_c = k[13]
    pex4 = k[14]
    lex = k[15]
    ky_a = k[16]
    ky_b = k[17]
    pky4 = k[18]
    shy_a = k[19]
    shy_b = k[20]
    svy_a = k[21]
    svy_b = k[22]
    cy = k[23]
    muy_a = k[24]
    muy_b = k[25]
    ey_a = k[26]
    ey_b = k[27]
    pey3 = k[28]
    ley = k[29]
    rbx1 = k[30]
    rbx2 = k[31]
    rcx1 = k[32]
    exa_a = k[33]
    exa_b = k[34]
    rhx1 = k[35]
    vyk_a = k[36]
    vyk_b = k[37]
    rvy4 = k[38]
    rvy5 = k[39]
    rvy6 = k[40]
    rby1 = k[41]
    rby2 = k[42]
    rby3 = k[43]
    rcy1 = k[44]
    eyk_a = k[45]
    eyk_b = k[46]
    shyk_a = k[47]
    shyk_b = k[48]
    lvyka = k[49]
    fz = max(fz, 0.0)
    dfz = (fz - fz0) / fz0  # (4.E2a)
    a_star = -math.tan(alpha)  # alpha* = tan(alpha_iso) (4.E3)

    # Pure longitudinal slip (4.E9)-(4.E18), zero camber
    dx = (mux_a + mux_b * dfz) * fz  # (4.E12), (4.E13)
    kxk = fz * (kx_a + kx_b * dfz) * math.exp(pkx3 * dfz)  # (4.E15)
    cdx = cx * dx
    bx = kxk / (cdx + math.copysign(_EPS, cdx))  # (4.E16)
    kx = kappa + (shx_a + shx_b * dfz)  # (4.E10), (4.E17)
    ex = (ex_a + ex_b * dfz + ex_c * dfz * dfz) * (1.0 - pex4 * math.copysign(1.0, kx)) * lex
    ex = min(ex, 1.0)  # (4.E14), E <= 1
    bkx = bx * kx
    fx0 = (dx * math.sin(cx * math.atan(bkx - ex * (bkx - math.atan(bkx))))
           + fz * (svx_a + svx_b * dfz))

    # Pure lateral slip (4.E19)-(4.E30), zero camber
    kya = ky_a * math.sin(pky4 * math.atan(fz * ky_b))  # (4.E25)
    ay = a_star + (shy_a + shy_b * dfz)  # (4.E20), (4.E27)
    muy = muy_a + muy_b * dfz  # (4.E23)
    dy = muy * fz  # (4.E22)
    ey = (ey_a + ey_b * dfz) * (1.0 - pey3 * math.copysign(1.0, ay)) * ley
    ey = min(ey, 1.0)  # (4.E24), E <= 1
    cdy = cy * dy
    by = kya / (cdy + math.copysign(_EPS, cdy))  # (4.E26)
    bay = by * ay
    fy0 = (dy * math.sin(cy * math.atan(bay - ey * (bay - math.atan(bay))))
           + fz * (svy_a + svy_b * dfz))

    # Combined slip, longitudinal (4.E50)-(4.E57)
    bxa = rbx1 * math.cos(math.atan(rbx2 * kappa))  # (4.E54), LXAL folded into rbx1
    exa = min(exa_a + exa_b * dfz, 1.0)  # (4.E56)
    bs = bxa * (a_star + rhx1)  # (4.E53)
    b0 = bxa * rhx1
    gxa = math.cos(rcx1 * math.atan(bs - exa * (bs - math.atan(bs)))) / math.cos(
        rcx1 * math.atan(b0 - exa * (b0 - math.atan(b0)))
    )  # (4.E51), (4.E52)

    # Combined slip, lateral (4.E58)-(4.E67)
    shyk = shyk_a + shyk_b * dfz  # (4.E65)
    eyk = min(eyk_a + eyk_b * dfz, 1.0)  # (4.E64)
    byk = rby1 * math.cos(math.atan(rby2 * (a_star - rby3)))  # (4.E62), LYKA folded into rby1
    bk = byk * (kappa + shyk)  # (4.E61)
    b0 = byk * shyk
    gyk = math.cos(rcy1 * math.atan(bk - eyk * (bk - math.atan(bk)))) / math.cos(
        rcy1 * math.atan(b0 - eyk * (b0 - math.atan(b0)))
    )  # (4.E59), (4.E60)
    dvyk = dy * (vyk_a + vyk_b * dfz) * math.cos(math.atan(rvy4 * a_star))  # (4.E67)
    svyk = dvyk * math.sin(rvy5 * math.atan(rvy6 * kappa)) * lvyka  # (4.E66)
    return gxa * fx0, gyk * fy0 + svyk  # (4.E50), (4.E58)
