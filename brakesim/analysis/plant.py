"""Linearised single-corner slip dynamics: the plant G_lambda(s) and its pole.

The quarter car, with the vehicle speed ``v`` frozen as a parameter, reads

    lambda_dot = -(1/v) [ (1 - lambda)/m + r^2/J ] Fz mu(lambda) + r/(J v) T_b,

with ``lambda = (v - omega r)/v`` (positive braking) and ``T_b >= 0`` the brake torque.
Linearising around ``(lambda_bar, T_b_bar)`` as in the design chapter, eq. (3.2), gives

    G_lambda(s) = delta lambda / delta T_b = rho / (s + gamma),
    rho   = r / (J v)                                            [1/(N m s)]
    gamma = mu1(lambda_bar) Fz / (m v) ((1 - lambda_bar) + m r^2 / J)    [1/s]

and the pole (3.3) ``s_p = -gamma = -mu1 N g / v ((1 - lambda) + m r^2 / J)`` with the
load factor ``N = Fz / (m g)``. Both ``rho`` and ``gamma`` scale as ``1/v``: the design
chapter writes ``rho = rho_v / v`` and ``gamma = gamma_v / v`` (eq. (3.4): ``rho_v = 0.3``,
``gamma_v = -60``). ``gamma < 0`` is an open-loop unstable equilibrium (past the peak).

Eq. (3.2) keeps only the ``mu1`` term. Differentiating the product ``(1 - lambda) mu``
exactly also gives ``-mu(lambda_bar) Fz / (m v)`` in ``gamma``; pass
``include_mu_term=True`` to keep it (the equation of a simulation with ``v`` frozen).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from brakesim.analysis._friction import mu, mu_slope, surface_names

G_MPS2 = 9.81


def slip_plant(v: float, *, rho_v: float, gamma_v: float) -> ct.TransferFunction:
    """G(s) = (rho_v / v) / (s + gamma_v / v): brake torque (N m) to slip (-) at ``v`` m/s."""
    if v <= 0:
        raise ValueError(f"speed must be positive, got v = {v} m/s")
    return ct.tf([rho_v / v], [1.0, gamma_v / v])


@dataclass(frozen=True)
class Linearisation:
    """Gain and pole of G_lambda(s) = rho / (s + gamma) at one operating point.

    ``rho`` in 1/(N m s), ``gamma`` in 1/s, ``pole_radps = -gamma`` (positive = unstable),
    ``rho_v = rho v`` in m/(N m s^2) and ``gamma_v = gamma v`` in m/s^2.
    """

    v_mps: float
    slip: float
    surface: str
    fz_n: float
    mu: float
    mu1: float
    rho: float
    gamma: float
    include_mu_term: bool

    @property
    def rho_v(self) -> float:
        return self.rho * self.v_mps

    @property
    def gamma_v(self) -> float:
        return self.gamma * self.v_mps

    @property
    def pole_radps(self) -> float:
        """Open-loop pole s_p = -gamma (rad/s); positive for an unstable equilibrium."""
        return -self.gamma

    @property
    def dc_gain(self) -> float:
        """Static gain G(0) = rho / gamma (slip per N m); negative past the friction peak."""
        return self.rho / self.gamma


def slip_plant_from_vehicle(
    v: float,
    lambda_: float,
    surface: str,
    *,
    m_kg: float,
    j_kgm2: float,
    r_m: float,
    fz_n: float | None = None,
    load_factor: float | None = None,
    include_mu_term: bool = False,
) -> Linearisation:
    """Linearise the quarter car at speed ``v`` (m/s), slip ``lambda_`` on ``surface``.

    ``m_kg`` is the corner mass, ``j_kgm2`` the wheel inertia, ``r_m`` the rolling radius;
    the vertical load is ``fz_n`` (N) or ``load_factor * m_kg * g``. Returns rho and gamma of
    eq. (3.2), with mu1 the analytic Burckhardt slope.
    """
    if v <= 0:
        raise ValueError(f"speed must be positive, got v = {v} m/s")
    if (fz_n is None) == (load_factor is None):
        raise ValueError("give exactly one of fz_n (N) and load_factor N = Fz/(m g)")
    fz = float(fz_n) if fz_n is not None else float(load_factor) * m_kg * G_MPS2
    mu_val = float(mu(lambda_, surface))
    mu1 = float(mu_slope(lambda_, surface))
    rho = r_m / (j_kgm2 * v)
    gamma = mu1 * fz / (m_kg * v) * ((1.0 - lambda_) + m_kg * r_m**2 / j_kgm2)
    if include_mu_term:
        gamma -= mu_val * fz / (m_kg * v)
    return Linearisation(
        v_mps=float(v),
        slip=float(lambda_),
        surface=surface,
        fz_n=fz,
        mu=mu_val,
        mu1=mu1,
        rho=rho,
        gamma=gamma,
        include_mu_term=include_mu_term,
    )


def open_loop_pole(
    slip: float | np.ndarray,
    surface: str,
    *,
    load_factor: float,
    m_kg: float,
    j_kgm2: float,
    r_m: float,
    clip: bool = True,
) -> np.ndarray:
    """Pole (3.3) times the speed, v s_p = -mu1 N g ((1 - lambda) + m r^2/J), in m/s^2.

    This is the quantity of the design chapter's figure 3.5 (rad/s per 1/(m/s)); with
    ``clip`` the stable points (negative pole) are set to 0 as the figure does.
    """
    lam = np.asarray(slip, dtype=float)
    pole_v = -mu_slope(lam, surface) * load_factor * G_MPS2 * ((1.0 - lam) + m_kg * r_m**2 / j_kgm2)
    pole_v = np.asarray(pole_v, dtype=float)
    return np.maximum(pole_v, 0.0) if clip else pole_v


@dataclass(frozen=True)
class WorstCase:
    """Operating point with the fastest unstable pole: v s_p in m/s^2 at ``slip``."""

    surface: str
    slip: float
    pole_v: float


def worst_case_point(
    *,
    load_factor: float,
    m_kg: float,
    j_kgm2: float,
    r_m: float,
    surfaces: list[str] | None = None,
    n_slip: int = 2001,
) -> WorstCase:
    """Largest v s_p over the surfaces and slips in [0, 1] (grid of ``n_slip`` points)."""
    lam = np.linspace(0.0, 1.0, n_slip)
    best = WorstCase("", 0.0, -np.inf)
    for name in surfaces or surface_names():
        p = open_loop_pole(lam, name, load_factor=load_factor, m_kg=m_kg, j_kgm2=j_kgm2,
                           r_m=r_m, clip=False)
        i = int(np.argmax(p))
        if p[i] > best.pole_v:
            best = WorstCase(name, float(lam[i]), float(p[i]))
    return best


def vehicle_for_plant(
    *, rho_v: float, gamma_v: float, slip: float, surface: str, load_factor: float, r_m: float
) -> dict[str, float]:
    """Corner mass and wheel inertia that reproduce (rho_v, gamma_v) at one operating point.

    From rho_v = r/J and gamma_v = mu1 N g ((1 - lambda) + m r^2/J): returns ``j_kgm2``,
    ``m_kg`` and the dimensionless ``m_r2_over_j``. ``m_kg`` is negative (no vehicle) when
    the operating point cannot produce a pole of that sign and size.
    """
    j = r_m / rho_v
    mu1 = float(mu_slope(slip, surface))
    m_r2_over_j = gamma_v / (mu1 * load_factor * G_MPS2) - (1.0 - slip)
    return {"j_kgm2": j, "m_kg": m_r2_over_j * j / r_m**2, "m_r2_over_j": m_r2_over_j,
            "mu1": mu1}
