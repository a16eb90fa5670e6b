"""Speed-independent gain bounds of the design chapter, eqs. (3.1), (3.9)/(3.10), (3.13),
(3.14), and the exact Routh bound of the PID loop without actuator.

With G_lambda = rho/(s + gamma), rho = rho_v/v and gamma = gamma_v/v, every bound is driven
by the ratio ``kappa = -gamma/rho = -gamma_v/rho_v`` (N m), which does not depend on speed:

    P   (3.1):         K > kappa
    PI  (3.9):         K > kappa / tau
    PID (3.13):        K > kappa / (tau1 + tau2)
    PID (3.14):        K > (T - (tau1 + tau2)) / (rho (tau1 + tau2) tau1 tau2)

For a vehicle, ``kappa = -mu1(lambda) Fz J/(m r) ((1 - lambda) + m r^2/J)``; its worst case
is the maximum over the surfaces and the slips in [0, 1].

(3.13) and (3.14) drop the term T gamma of the characteristic polynomial (3.12),

    chi = T s^3 + (K rho tau1 tau2 + T gamma + 1) s^2 + (gamma + K rho (tau1 + tau2)) s + K rho,

and (3.14) also drops the gamma terms of the Routh product a2 a1 - T a0. The exact Routh
condition a2 a1 > T a0 depends on the speed; ``pid_routh_bound`` solves it for K.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brakesim.analysis.loop import Controller
from brakesim.analysis.plant import worst_case_point


@dataclass(frozen=True)
class Kappa:
    """Worst-case ratio -gamma/rho (N m) and where it occurs."""

    value_nm: float
    surface: str | None
    slip: float | None
    source: str


def kappa_from_plant(*, rho_v: float, gamma_v: float) -> Kappa:
    """-gamma/rho of the plant (3.4)-style description (negative for a stable plant)."""
    return Kappa(-gamma_v / rho_v, None, None, "plant rho_v, gamma_v")


def kappa_worst_case(
    *,
    m_kg: float,
    j_kgm2: float,
    r_m: float,
    load_factor: float,
    surfaces: list[str] | None = None,
    n_slip: int = 4001,
) -> Kappa:
    """max over surfaces and slips in [0, 1] of -mu1 Fz J/(m r) ((1 - lambda) + m r^2/J).

    -gamma/rho = (v s_p) J / r with Fz = N m g, so the worst case is the fastest unstable
    pole of ``worst_case_point`` on a grid of ``n_slip`` slips, scaled by J / r.
    """
    wc = worst_case_point(load_factor=load_factor, m_kg=m_kg, j_kgm2=j_kgm2, r_m=r_m,
                          surfaces=surfaces, n_slip=n_slip)
    return Kappa(wc.pole_v * j_kgm2 / r_m, wc.surface, wc.slip,
                 "vehicle, worst case over surfaces and slip")


def pid_routh_bound(
    *, rho: float, gamma: float, tau1_s: float, tau2_s: float, t_s: float
) -> float:
    """Smallest K (N m/s) above which (3.12) is Hurwitz, with T gamma kept (exact Routh).

    Conditions: a0 = K rho > 0, a1 = gamma + K rho (tau1 + tau2) > 0,
    a2 = K rho tau1 tau2 + T gamma + 1 > 0 and a2 a1 - T a0 > 0 (a quadratic in K).
    """
    s, p = tau1_s + tau2_s, tau1_s * tau2_s
    c2 = rho**2 * p * s
    c1 = rho * p * gamma + (t_s * gamma + 1.0) * rho * s - t_s * rho
    c0 = (t_s * gamma + 1.0) * gamma
    roots = np.roots([c2, c1, c0]) if c2 != 0 else np.array([-c0 / c1])
    real = roots[np.abs(roots.imag) < 1e-9 * np.maximum(1.0, np.abs(roots))].real
    candidates = [0.0, -gamma / (rho * s), -(t_s * gamma + 1.0) / (rho * p)]
    candidates += [float(x) for x in real]
    return float(max(candidates))


def pid_314_bound(*, rho: float, tau1_s: float, tau2_s: float, t_s: float) -> float:
    """Right-hand side of (3.14) (N m/s); negative, i.e. always met, when T < tau1 + tau2."""
    s = tau1_s + tau2_s
    return (t_s - s) / (rho * s * tau1_s * tau2_s)


def stability_bounds(
    kappa: Kappa,
    *,
    controller: Controller | None = None,
    rho_v: float | None = None,
    speeds_mps: list[float] | None = None,
) -> dict:
    """The bounds (3.1), (3.9), (3.13), (3.14) as numbers and whether ``controller`` meets them.

    ``rho_v`` (m/(N m s^2)) and ``speeds_mps`` are needed for the speed-dependent (3.14) and
    the exact Routh bound of a PID. A gain-scheduled controller is compared at each speed
    of ``speeds_mps`` with its gain K(v) there; ``*_met_above_mps`` then gives the speed
    above which K(v) exceeds the speed-independent bound (None: met at every speed).
    """
    k = kappa.value_nm
    out: dict = {
        "kappa_nm": k,
        "kappa_source": kappa.source,
        "worst_surface": kappa.surface,
        "worst_slip": kappa.slip,
        "p_min_gain_3_1_nm": max(k, 0.0),
    }
    if controller is None:
        return out
    out["controller"] = controller.kind
    gains = [controller.gain_at(v) for v in speeds_mps or ()] or [controller.k]

    def above(bound: float) -> dict:
        """Whether every gain exceeds ``bound``, and for a schedule where it starts to."""
        res = {"meets": all(g > bound for g in gains)}
        if controller.scheduled:
            # K(v) = k max(v, v_min)/v_ref > bound  <=>  max(v, v_min) > bound v_ref / k
            v_b = bound * controller.schedule_ref_speed_mps / controller.k
            res["met_above_mps"] = v_b if v_b >= controller.schedule_min_speed_mps else None
        return res

    if controller.kind == "P":
        chk = above(k)
        out["meets"] = {"3.1": chk["meets"]}
        if controller.scheduled:
            out["p_3_1_met_above_mps"] = chk["met_above_mps"]
    elif controller.kind == "PI":
        bound = k / controller.tau1_s
        chk = above(bound)
        out["pi_min_gain_3_9_nmps"] = bound
        out["meets"] = {"3.9": chk["meets"]}
        if controller.scheduled:
            out["pi_3_9_met_above_mps"] = chk["met_above_mps"]
    elif controller.kind == "PID":
        s = controller.tau1_s + controller.tau2_s
        chk = above(k / s)
        out["pid_min_gain_3_13_nmps"] = k / s
        if controller.scheduled:
            out["pid_3_13_met_above_mps"] = chk["met_above_mps"]
        meets = {"3.13": chk["meets"]}
        if rho_v is not None and speeds_mps:
            per_speed = []
            for v in speeds_mps:
                rho, kv = rho_v / v, controller.gain_at(v)
                b314 = pid_314_bound(rho=rho, tau1_s=controller.tau1_s,
                                     tau2_s=controller.tau2_s, t_s=controller.t_s)
                exact = pid_routh_bound(rho=rho, gamma=-k * rho, tau1_s=controller.tau1_s,
                                        tau2_s=controller.tau2_s, t_s=controller.t_s)
                per_speed.append({"v_mps": v, "gain_nmps": kv, "min_gain_3_14_nmps": b314,
                                  "min_gain_exact_routh_nmps": exact,
                                  "meets_3_14": kv > b314,
                                  "meets_exact_routh": kv > exact})
            out["pid_speed_dependent"] = per_speed
            meets["3.14"] = all(p["meets_3_14"] for p in per_speed)
            meets["exact_routh"] = all(p["meets_exact_routh"] for p in per_speed)
        out["meets"] = meets
    out["note"] = ("bounds ignore the actuator lag and delay; the loop analysis per speed "
                   "decides stability with them")
    return out
