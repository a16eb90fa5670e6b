"""Double-corner (front + rear wheel, one side of the car) slip analysis, section 3.8.

Reconstruction of the double-corner model (the design chapter cites it as eqs. 2.25/2.26
of an earlier chapter; this is the standard model it describes). Mass ``m`` (the half
vehicle carried by the two wheels), wheel inertia ``J`` and radius ``r`` per wheel, centre
of mass at ``a`` behind the front axle and ``b`` ahead of the rear axle (wheelbase
``l = a + b``), height ``h``. Braking forces ``Fx_i = mu(lambda_i) Fz_i`` (positive
backwards on the car), deceleration ``-v_dot = (Fx_f + Fx_r)/m``. Static load transfer,

    Fz_f = (m g b + h (Fx_f + Fx_r)) / l,     Fz_r = (m g a - h (Fx_f + Fx_r)) / l,

solved for the loads (the algebraic loop through Fx_i = mu_i Fz_i):

    Fz_f = m g (b + h mu_r) / (l - h (mu_f - mu_r)),
    Fz_r = m g (a - h mu_f) / (l - h (mu_f - mu_r)).

Wheels ``J omega_dot_i = r Fx_i - T_b_i`` and slips ``lambda_i = (v - omega_i r)/v`` give,
with ``v`` a slowly varying parameter (its rate still enters through ``v_dot``),

    lambda_dot_i = -(r / (J v)) [ Psi_i(lambda_f, lambda_r) - T_b_i ],
    Psi_i = r mu(lambda_i) Fz_i + (J / (m r)) (1 - lambda_i) (mu_f Fz_f + mu_r Fz_r),

which is the form (3.21) with ``Psi`` in N m. For a single corner with Fz = m g this Psi
reduces to ``mu Fz J/(m r) ((1 - lambda) + m r^2/J)``, whose mu1-part is the bracket of
(3.1). ``include_inertial_term=False`` keeps only ``r mu(lambda_i) Fz_i``.

Proposition 3.1 asks for gains above minus the minimum secant slope of Psi over surfaces
and slips, (3.25), (3.26). For a smooth Psi on an interval the infimum of the secant
slopes equals the minimum of the derivative (mean value theorem), so the bounds are
computed from the exact derivative (complex step) on a slip grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from brakesim.analysis._friction import coefficients, surface_names
from brakesim.analysis.plant import G_MPS2


@dataclass(frozen=True)
class DoubleCorner:
    """Parameters of the double-corner model (SI units)."""

    # defaults: models/double_corner.xml (half of CommonRoad vehicle parameter set 2)
    m_kg: float = 546.65  # half-vehicle mass carried by one front and one rear wheel
    j_kgm2: float = 1.7  # wheel spin inertia (each wheel)
    r_m: float = 0.344  # rolling radius
    a_m: float = 1.1562  # centre of mass behind the front axle
    b_m: float = 1.4227  # centre of mass ahead of the rear axle
    h_m: float = 0.5749  # centre of mass height
    include_inertial_term: bool = True


def _mu(lam: np.ndarray, surface: str) -> np.ndarray:
    c1, c2, c3 = coefficients(surface)
    return c1 * (1.0 - np.exp(-c2 * lam)) - c3 * lam  # complex-safe


def loads(lam_f, lam_r, surface: str, p: DoubleCorner):
    """(Fz_f, Fz_r) in N for slips (lambda_f, lambda_r) on one surface."""
    mu_f, mu_r = _mu(lam_f, surface), _mu(lam_r, surface)
    wheelbase = p.a_m + p.b_m
    den = wheelbase - p.h_m * (mu_f - mu_r)
    mg = p.m_kg * G_MPS2
    return mg * (p.b_m + p.h_m * mu_r) / den, mg * (p.a_m - p.h_m * mu_f) / den


def psi(lam_f, lam_r, surface: str, p: DoubleCorner):
    """(Psi_f, Psi_r) in N m of the closed-loop form (3.21)."""
    mu_f, mu_r = _mu(lam_f, surface), _mu(lam_r, surface)
    fz_f, fz_r = loads(lam_f, lam_r, surface, p)
    psi_f = p.r_m * mu_f * fz_f
    psi_r = p.r_m * mu_r * fz_r
    if p.include_inertial_term:
        decel_force = mu_f * fz_f + mu_r * fz_r
        c = p.j_kgm2 / (p.m_kg * p.r_m)
        psi_f = psi_f + c * (1.0 - lam_f) * decel_force
        psi_r = psi_r + c * (1.0 - lam_r) * decel_force
    return psi_f, psi_r


_H = 1e-20


def psi_jacobian(lam_f, lam_r, surface: str, p: DoubleCorner) -> dict[str, np.ndarray]:
    """Exact partial derivatives dPsi_i/dlambda_j (N m) by complex step."""
    lf = np.asarray(lam_f, dtype=float)
    lr = np.asarray(lam_r, dtype=float)
    f_df, r_df = psi(lf + 1j * _H, lr, surface, p)
    f_dr, r_dr = psi(lf, lr + 1j * _H, surface, p)
    return {"ff": f_df.imag / _H, "rf": r_df.imag / _H, "fr": f_dr.imag / _H,
            "rr": r_dr.imag / _H}


def gain_bounds(p: DoubleCorner, *, surfaces: list[str] | None = None, n: int = 401) -> dict:
    """k_f_bar (3.25) and k_r_bar (3.26), N m per unit slip, with where they occur.

    ``k_f_bar`` is taken over lambda_f and also over lambda_r (Psi_f depends weakly on it);
    ``k_f_bar_lambda_r_0`` freezes lambda_r = 0. Slips on a grid of ``n`` points in [0, 1].
    """
    lam = np.linspace(0.0, 1.0, n)
    lf, lr = np.meshgrid(lam, lam, indexing="ij")
    best_f = (np.inf, None, None, None)
    best_f0 = (np.inf, None, None)
    best_r = (np.inf, None, None, None)
    for name in surfaces or surface_names():
        jac = psi_jacobian(lf, lr, name, p)
        i, j = np.unravel_index(np.argmin(jac["ff"]), lf.shape)
        if jac["ff"][i, j] < best_f[0]:
            best_f = (float(jac["ff"][i, j]), name, float(lam[i]), float(lam[j]))
        i0 = int(np.argmin(jac["ff"][:, 0]))
        if jac["ff"][i0, 0] < best_f0[0]:
            best_f0 = (float(jac["ff"][i0, 0]), name, float(lam[i0]))
        i, j = np.unravel_index(np.argmin(jac["rr"]), lf.shape)
        if jac["rr"][i, j] < best_r[0]:
            best_r = (float(jac["rr"][i, j]), name, float(lam[i]), float(lam[j]))
    return {
        "k_f_bar_nm": -best_f[0],
        "k_f_worst": {"surface": best_f[1], "lambda_f": best_f[2], "lambda_r": best_f[3]},
        "k_f_bar_lambda_r_0_nm": -best_f0[0],
        "k_r_bar_nm": -best_r[0],
        "k_r_worst": {"surface": best_r[1], "lambda_f": best_r[2], "lambda_r": best_r[3]},
        "grid_points": n,
    }


def rear_transfer_functions(
    v: float, lam_f: float, lam_r: float, surface: str, p: DoubleCorner,
) -> dict[str, ct.StateSpace]:
    """Linearised rear-torque responses at speed ``v`` (m/s): G_rr and G_{omega_f-omega_r}.

    States (delta lambda_f, delta lambda_r), input delta T_b_r (N m); outputs delta lambda_r
    (``G_rr``) and delta(omega_f - omega_r) = (v/r)(delta lambda_r - delta lambda_f) in rad/s
    (``G_rel``, the C row [-v/r, v/r] of section 3.8.2). dPsi_f/dlambda_r is set to 0 as
    in (3.29): the front slip does not feel the rear one.
    """
    jac = psi_jacobian(lam_f, lam_r, surface, p)
    a = p.r_m / (p.j_kgm2 * v)
    A = -a * np.array([[float(jac["ff"]), 0.0], [float(jac["rf"]), float(jac["rr"])]])
    B = np.array([[0.0], [a]])
    g_rr = ct.ss(A, B, [[0.0, 1.0]], [[0.0]])
    g_rel = ct.ss(A, B, [[-v / p.r_m, v / p.r_m]], [[0.0]])
    return {"G_rr": g_rr, "G_rel": g_rel, "psi_rr": float(jac["rr"])}


def relative_slip_gains(
    speeds_mps: list[float], lam_f: float, lam_r: float, surface: str, p: DoubleCorner
) -> list[dict]:
    """Static and high-frequency gains of G_rel and G_rr against speed, (3.29)-(3.31).

    Static gain computed (python-control dcgain) and by the closed forms
    ``G_rel(0) = v/(r Psi_rr)`` (rad/s per N m) and the design chapter's printed (3.30)
    ``v J/(r Psi_rr)``; high-frequency gain ``lim s G`` = C B, compared with 1/J (3.31).
    """
    out = []
    for v in speeds_mps:
        tfs = rear_transfer_functions(v, lam_f, lam_r, surface, p)
        g_rel, g_rr = tfs["G_rel"], tfs["G_rr"]
        out.append({
            "v_mps": v,
            "G_rel_static_radps_per_nm": float(np.squeeze(ct.dcgain(g_rel))),
            "G_rel_static_closed_form": v / (p.r_m * tfs["psi_rr"]),
            "G_rel_static_as_printed_3_30": v * p.j_kgm2 / (p.r_m * tfs["psi_rr"]),
            "G_rel_high_freq_gain": float((g_rel.C @ g_rel.B).item()),
            "inverse_J": 1.0 / p.j_kgm2,
            "G_rr_static_per_nm": float(np.squeeze(ct.dcgain(g_rr))),
            "G_rr_high_freq_gain": float((g_rr.C @ g_rr.B).item()),
            "psi_rr_nm": tfs["psi_rr"],
        })
    return out
