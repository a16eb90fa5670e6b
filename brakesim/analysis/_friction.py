"""Burckhardt friction curves and their analytic slip derivative, for the linearisations.

The coefficients come from the shared table ``brakesim.tyre.SURFACES``.

    mu(lambda)  = c1 (1 - exp(-c2 lambda)) - c3 lambda
    mu1(lambda) = d mu / d lambda = c1 c2 exp(-c2 lambda) - c3

``lambda`` is the longitudinal slip, positive when braking (docs/architecture.md).
"""

from __future__ import annotations

import numpy as np

from brakesim.tyre import SURFACES

BURCKHARDT: dict[str, tuple[float, float, float]] = {
    name: (c.c1, c.c2, c.c3) for name, c in SURFACES.items()
}
FRICTION_SOURCE = "brakesim.tyre.SURFACES"


def surface_names() -> list[str]:
    """Names of the Burckhardt surfaces known to the analysis."""
    return list(BURCKHARDT)


def coefficients(surface: str) -> tuple[float, float, float]:
    """Burckhardt (c1, c2, c3) of a named surface; ``ValueError`` for an unknown name."""
    try:
        return BURCKHARDT[surface]
    except KeyError:
        known = ", ".join(BURCKHARDT)
        raise ValueError(f"unknown surface {surface!r}; expected one of: {known}") from None


def mu(slip: float | np.ndarray, surface: str) -> float | np.ndarray:
    """Friction coefficient mu(lambda) (dimensionless) of a surface at slip ``lambda``."""
    c1, c2, c3 = coefficients(surface)
    lam = np.asarray(slip, dtype=float)
    out = c1 * (1.0 - np.exp(-c2 * lam)) - c3 * lam
    return float(out) if out.ndim == 0 else out


def mu_slope(slip: float | np.ndarray, surface: str) -> float | np.ndarray:
    """Analytic slope mu1(lambda) = d mu / d lambda (dimensionless) of a surface."""
    c1, c2, c3 = coefficients(surface)
    lam = np.asarray(slip, dtype=float)
    out = c1 * c2 * np.exp(-c2 * lam) - c3
    return float(out) if out.ndim == 0 else out
