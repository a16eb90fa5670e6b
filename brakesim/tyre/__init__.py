"""Tyre models of brakesim: Burckhardt friction curves and Magic Formula 6.1 / 6.2.

Compiled (numba) laws over numpy records; nothing here knows about MuJoCo. Every model
offers the ``TyreModel`` interface. Conventions (docs/architecture.md): ``kappa`` is the
ISO-W longitudinal slip, negative when braking (``kappa = -lambda``, -1 when locked);
``alpha`` is the slip angle in rad with ``tan(alpha) = -v_y / |v_x|``; ``fz`` is the
vertical load in N; ``fx`` (N) is positive forward (braking gives ``fx < 0``) and ``fy``
(N) positive to the left (positive ``alpha`` gives ``fy > 0``).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from brakesim.tyre.burckhardt import (
    SURFACES,
    Burckhardt,
    SurfaceCoefficients,
    peak_mu,
    peak_slip,
)
from brakesim.tyre.magic_formula import SUPPORTED_FITTYP, MagicFormula
from brakesim.tyre.tir import TirError, TirFile, read_tir

__all__ = [
    "SUPPORTED_FITTYP",
    "SURFACES",
    "Burckhardt",
    "MagicFormula",
    "SurfaceCoefficients",
    "TirError",
    "TirFile",
    "TyreModel",
    "peak_mu",
    "peak_slip",
    "read_tir",
]


@runtime_checkable
class TyreModel(Protocol):
    """What the simulator needs from a tyre model (units and signs: see the module doc)."""

    name: str
    unloaded_radius_m: float | None  # m; None when the model has no geometry

    def steady_state_forces(
        self, kappa: float | np.ndarray, alpha: float | np.ndarray, fz: float | np.ndarray
    ) -> tuple[float | np.ndarray, float | np.ndarray]:
        """(fx, fy) in N; floats or broadcast numpy arrays."""
        ...

    def forces(self, kappa: float, alpha: float, fz: float) -> tuple[float, float]:
        """(fx, fy) in N for one wheel; the scalar fast path of the stepping loop."""
        ...

    def on_surface(self, surface: str) -> TyreModel:
        """The same tyre on a named road surface (a key of ``SURFACES``)."""
        ...

    def relaxation_length_x(self, fz: float) -> float:
        """Longitudinal relaxation length in m at load ``fz`` (N)."""
        ...

    def relaxation_length_y(self, fz: float) -> float:
        """Lateral relaxation length in m at load ``fz`` (N)."""
        ...

    def peak_mu_x(self, fz: float) -> float:
        """Peak ``|fx| / fz`` in pure longitudinal slip at load ``fz`` (N)."""
        ...
