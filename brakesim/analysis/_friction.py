"""Burckhardt friction curves and their analytic slip derivative, for the linearisations.

The coefficients come from the shared table ``brakesim.tyre.SURFACES``. While that package
is not importable (for instance in a stripped-down install), a copy of the published
Burckhardt table is used so the analysis still runs; ``FRICTION_SOURCE`` says which.

    mu(lambda)  = c1 (1 - exp(-c2 lambda)) - c3 lambda
    mu1(lambda) = d mu / d lambda = c1 c2 exp(-c2 lambda) - c3

``lambda`` is the longitudinal slip, positive when braking (docs/architecture.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

_BURCKHARDT_TABLE: dict[str, tuple[float, float, float]] = {
    "dry_asphalt": (1.2801, 23.99, 0.52),
    "wet_asphalt": (0.857, 33.822, 0.347),
    "dry_concrete": (1.1973, 25.168, 0.5373),
    "cobblestone": (1.3713, 6.4565, 0.6691),
    "wet_cobblestone": (0.4004, 33.708, 0.1204),
    "snow": (0.1946, 94.129, 0.0646),
    "ice": (0.05, 306.39, 0.0),
}


def _coefficients_of(entry: Any) -> tuple[float, float, float]:
    """Read (c1, c2, c3) from a table entry: a sequence, a mapping or an object."""
    if isinstance(entry, Mapping):
        return float(entry["c1"]), float(entry["c2"]), float(entry["c3"])
    if all(hasattr(entry, name) for name in ("c1", "c2", "c3")):
        return float(entry.c1), float(entry.c2), float(entry.c3)
    c1, c2, c3 = entry
    return float(c1), float(c2), float(c3)


def _load_table() -> tuple[dict[str, tuple[float, float, float]], str]:
    try:
        from brakesim.tyre import SURFACES  # type: ignore[attr-defined]
    except ImportError:
        try:
            from brakesim.tyre.burckhardt import SURFACES
        except ImportError:
            return dict(_BURCKHARDT_TABLE), "analysis fallback copy of the Burckhardt table"
    try:
        table = {str(name): _coefficients_of(entry) for name, entry in SURFACES.items()}
    except (TypeError, KeyError, ValueError):
        return dict(_BURCKHARDT_TABLE), "analysis fallback copy of the Burckhardt table"
    return table, "brakesim.tyre.SURFACES"


BURCKHARDT, FRICTION_SOURCE = _load_table()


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
