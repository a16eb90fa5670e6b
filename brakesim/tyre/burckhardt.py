"""Burckhardt tyre-road friction curves and a combined-slip tyre built on them.

Friction curve (Burckhardt, *Fahrwerktechnik: Radschlupf-Regelsysteme*, Vogel 1993; the
coefficients of ``SURFACES`` are the ones tabulated by Kiencke & Nielsen, *Automotive
Control Systems*, 2nd ed., Springer 2005)::

    mu(lambda) = c1 (1 - exp(-c2 lambda)) - c3 lambda,     0 <= lambda <= 1

with ``lambda = (v - omega r) / v`` the braking slip (1 when locked). In brakesim's ISO-W
inputs ``lambda = -kappa``. Negative (driving) slip is treated antisymmetrically:
``mu(-lambda) = -mu(lambda)``.

The law is written once, :func:`burckhardt_forces`, compiled over a
:data:`BURCKHARDT_PARAMS` record in brakesim's internal signs (braking slip ``lambda``,
brakesim's slip angle); the :class:`Burckhardt` methods take and return ISO-W and call it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from brakesim.core.jit import jit

__all__ = [
    "BURCKHARDT_PARAMS",
    "SURFACES",
    "Burckhardt",
    "SurfaceCoefficients",
    "burckhardt_forces",
    "peak_mu",
    "peak_slip",
]

#: the coefficients of one surface's friction curve ``mu = c1 (1 - exp(-c2 s)) - c3 s``
BURCKHARDT_PARAMS = np.dtype([("c1", np.float64), ("c2", np.float64), ("c3", np.float64)])

# Below this resultant slip the ratio mu(s)/s is taken at s = _S_MIN (its s -> 0 limit
# c1 c2 - c3 to within c2 * _S_MIN / 2 relative), so no 0/0 occurs at zero slip.
_S_MIN = 1e-12


@dataclass(frozen=True)
class SurfaceCoefficients:
    """Burckhardt coefficients of one road surface: ``mu = c1 (1 - exp(-c2 s)) - c3 s``.

    ``c1`` and ``c3`` are dimensionless friction coefficients, ``c2`` is dimensionless
    (per unit slip).
    """

    c1: float
    c2: float
    c3: float

    def mu(self, slip: float) -> float:
        """Friction coefficient at braking slip ``slip`` (>= 0) on this surface."""
        return burckhardt_mu(self.c1, self.c2, self.c3, float(slip))


SURFACES: MappingProxyType[str, SurfaceCoefficients] = MappingProxyType(
    {
        "dry_asphalt": SurfaceCoefficients(1.2801, 23.99, 0.52),
        "wet_asphalt": SurfaceCoefficients(0.857, 33.822, 0.347),
        "dry_concrete": SurfaceCoefficients(1.1973, 25.168, 0.5373),
        "cobblestone": SurfaceCoefficients(1.3713, 6.4565, 0.6691),
        "wet_cobblestone": SurfaceCoefficients(0.4004, 33.708, 0.1204),
        "snow": SurfaceCoefficients(0.1946, 94.129, 0.0646),
        "ice": SurfaceCoefficients(0.05, 306.39, 0.0),
    }
)
"""Named road surfaces -> Burckhardt coefficients (read-only)."""


def surface_coefficients(surface: str) -> SurfaceCoefficients:
    """The coefficients of a named surface; ``ValueError`` listing the known names."""
    try:
        return SURFACES[surface]
    except (KeyError, TypeError):
        known = ", ".join(sorted(SURFACES))
        raise ValueError(f"unknown road surface {surface!r}; known surfaces: {known}") from None


def peak_slip(surface: str) -> float:
    """Braking slip ``lambda*`` in [0, 1] at which the surface's friction curve peaks.

    Analytic: ``d mu / d lambda = c1 c2 exp(-c2 lambda) - c3 = 0`` gives
    ``lambda* = ln(c1 c2 / c3) / c2``, clipped to [0, 1]; with ``c3 = 0`` the curve rises
    monotonically and the maximum is at ``lambda = 1``.
    """
    c = surface_coefficients(surface)
    if c.c3 <= 0.0:
        return 1.0
    ratio = c.c1 * c.c2 / c.c3
    if ratio <= 1.0:
        return 0.0
    return min(max(math.log(ratio) / c.c2, 0.0), 1.0)


def peak_mu(surface: str) -> float:
    """Maximum of the surface's friction curve over braking slip in [0, 1] (dimensionless)."""
    return surface_coefficients(surface).mu(peak_slip(surface))


@jit(inline=True)
def burckhardt_mu(c1: float, c2: float, c3: float, slip: float) -> float:
    """Burckhardt's friction curve ``mu(s) = c1 (1 - exp(-c2 s)) - c3 s`` at slip ``s >= 0``."""
    return c1 * -math.expm1(-c2 * slip) - c3 * slip


@jit
def _mu_over(c1, c2, c3, slips, out):
    for k in range(slips.shape[0]):
        out[k] = burckhardt_mu(c1, c2, c3, slips[k])


@jit(inline=True)
def burckhardt_forces(params, slip: float, alpha_rad: float, fz_n: float) -> tuple[float, float]:
    """Combined-slip ``(fx_n, fy_n)`` of a :data:`BURCKHARDT_PARAMS` record, brakesim's signs.

    ``slip`` is the braking slip ``lambda`` (positive braking, 1 locked), ``alpha_rad``
    brakesim's slip angle (``tan(alpha) = -v_y / |v_x|``, positive gives ``fy > 0``), ``fz_n``
    the load (clipped at 0). The resultant-slip rule of :class:`Burckhardt`::

        s_x = lambda cos(alpha),  s_y = sin(alpha),  s = max(hypot(s_x, s_y), 1e-12),
        fx = -mu(min(s, 1)) fz s_x / s,   fy = mu(min(s, 1)) fz s_y / s.
    """
    c1, c2, c3 = params["c1"], params["c2"], params["c3"]
    fz_n = max(fz_n, 0.0)
    slip_x = slip * math.cos(alpha_rad)  # longitudinal slip speed / wheel speed
    slip_y = math.sin(alpha_rad)  # lateral slip speed / wheel speed
    s = max(math.hypot(slip_x, slip_y), _S_MIN)
    s_clipped = min(s, 1.0)
    gain = fz_n * burckhardt_mu(c1, c2, c3, s_clipped) / s  # mu(s) fz / s
    return -gain * slip_x, gain * slip_y


@jit
def _burckhardt_forces_iso_w(params, kappa, alpha_rad, fz_n, fx_n, fy_n):
    """:func:`burckhardt_forces` element-wise on flat arrays, ISO-W in and out."""
    for i in range(kappa.shape[0]):
        fx_n[i], fy = burckhardt_forces(params, -kappa[i], -alpha_rad[i], fz_n[i])
        fy_n[i] = fy


def _float_if_0d(value: np.ndarray) -> np.ndarray | float:
    """A 0-d array as a Python float, any other array unchanged."""
    return float(value) if value.ndim == 0 else value


def forces_over_arrays(kernel, record, kappa, alpha, fz) -> tuple:
    """``kernel(record, kappa, alpha, fz, fx, fy)`` (a compiled ISO-W force loop over flat
    float64 arrays) on the inputs broadcast to one shape: (fx, fy) in that shape, floats
    for float inputs."""
    k, a, f = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (kappa, alpha, fz)))
    fx = np.empty(k.size)
    fy = np.empty(k.size)
    kernel(record, k.ravel(), a.ravel(), f.ravel(), fx, fy)
    return _float_if_0d(fx.reshape(k.shape)), _float_if_0d(fy.reshape(k.shape))


class Burckhardt:
    """Burckhardt friction curve of a named surface as a combined-slip tyre.

    Inputs and outputs of ``forces`` and ``steady_state_forces`` are ISO-W (TYDEX W, as
    MFeval): ``kappa`` is the longitudinal slip, negative when braking (``kappa = -lambda``,
    -1 when locked); ``alpha`` is the slip angle in rad with ``tan(alpha) = v_y / |v_x|``
    (y to the left); ``fz`` the vertical load in N (clipped at 0). Outputs ``fx`` (N,
    positive forward: braking gives ``fx < 0``) and ``fy`` (N, positive to the left: a
    positive ``alpha`` gives ``fy < 0``). The equations below are written with brakesim's
    slip angle ``alpha_b = -alpha`` (the contact step's), which gives ``fy > 0`` for
    ``alpha_b > 0``.

    Combined slip (resultant-slip rule of Burckhardt 1993 and Kiencke & Nielsen 2005, ch. 7,
    braking case): the slip velocity of the contact patch divided by the wheel-centre speed
    ``v`` is the slip vector::

        s_x = lambda cos(alpha_b) = -kappa cos(alpha_b),   s_y = sin(alpha_b),
        s   = hypot(s_x, s_y),   mu_res = mu(min(s, 1)),
        fx  = -mu_res fz s_x / s,   fy = mu_res fz s_y / s.

    The friction force is collinear with (and opposes) the sliding velocity, and its
    magnitude is ``mu(s) fz``: a locked wheel (``kappa = -1``) gives ``s = 1`` and a force
    along the wheel-centre velocity; ``alpha = 0`` reduces to the pure-slip curve
    ``fx = sign(kappa) mu(|kappa|) fz``. The same rule is used for driving slip (``kappa >
    0``), so pure slip is antisymmetric; slips ``s > 1`` (wheel spin above twice road speed)
    use ``mu(1)``. As ``s -> 0`` the ratio ``mu(s) / s`` tends to ``c1 c2 - c3`` and the forces
    go smoothly to zero (no 0/0). Lateral behaviour is isotropic: the curve fitted to
    longitudinal tests is used in every direction.

    ``relaxation_length_x_m`` and ``relaxation_length_y_m`` (m) are returned, independent of
    load, by ``relaxation_length_x`` / ``relaxation_length_y``.
    """

    unloaded_radius_m: float | None = None

    def __init__(
        self,
        surface: str = "dry_asphalt",
        relaxation_length_x_m: float = 0.25,
        relaxation_length_y_m: float = 0.5,
    ) -> None:
        self.coefficients = surface_coefficients(surface)
        if relaxation_length_x_m <= 0.0 or relaxation_length_y_m <= 0.0:
            raise ValueError(
                "relaxation lengths must be positive, got "
                f"x = {relaxation_length_x_m} m, y = {relaxation_length_y_m} m"
            )
        self.surface = surface
        self.relaxation_length_x_m = float(relaxation_length_x_m)
        self.relaxation_length_y_m = float(relaxation_length_y_m)
        self.name = f"burckhardt[{surface}]"
        c = self.coefficients
        self._c = (c.c1, c.c2, c.c3)
        self.record = np.array([self._c], dtype=BURCKHARDT_PARAMS)[0]

    def __repr__(self) -> str:
        return (
            f"Burckhardt({self.surface!r}, relaxation_length_x_m={self.relaxation_length_x_m}, "
            f"relaxation_length_y_m={self.relaxation_length_y_m})"
        )

    def mu(self, slip: float | np.ndarray) -> float | np.ndarray:
        """Signed friction coefficient at braking slip ``slip = lambda = -kappa``.

        ``sign(slip) * mu(|slip|)``; dimensionless, floats or arrays.
        """
        lam = np.asarray(slip, dtype=float)
        mu = np.empty(lam.size)
        _mu_over(*self._c, np.abs(lam).ravel(), mu)
        return _float_if_0d(np.sign(lam) * mu.reshape(lam.shape))

    def steady_state_forces(
        self, kappa: float | np.ndarray, alpha: float | np.ndarray, fz: float | np.ndarray
    ) -> tuple[float | np.ndarray, float | np.ndarray]:
        """ISO-W (fx, fy) in N for ISO-W slip ``kappa`` (-), slip angle ``alpha`` (rad), load
        ``fz`` (N). Floats or numpy arrays (broadcast); floats in, floats out."""
        return forces_over_arrays(_burckhardt_forces_iso_w, self.record, kappa, alpha, fz)

    def forces(self, kappa: float, alpha: float, fz: float) -> tuple[float, float]:
        """ISO-W (fx, fy) in N for one wheel (ISO-W ``kappa``, ``alpha`` in rad, ``fz`` in N)."""
        fx, fy = burckhardt_forces(self.record, -float(kappa), -float(alpha), float(fz))
        return float(fx), float(fy)

    def on_surface(self, surface: str) -> Burckhardt:
        """The same tyre (same relaxation lengths) on another named surface."""
        return Burckhardt(surface, self.relaxation_length_x_m, self.relaxation_length_y_m)

    def relaxation_length_x(self, fz: float) -> float:
        """Longitudinal relaxation length in m (load-independent)."""
        return self.relaxation_length_x_m

    def relaxation_length_y(self, fz: float) -> float:
        """Lateral relaxation length in m (load-independent)."""
        return self.relaxation_length_y_m

    def peak_mu_x(self, fz: float) -> float:
        """Peak ``|fx| / fz`` in pure longitudinal slip (load-independent): ``peak_mu``."""
        return peak_mu(self.surface)
