"""Magic Formula 6.1 / 6.2 steady-state tyre forces from a TNO ``.tir`` file.

Equations: Pacejka, *Tire and Vehicle Dynamics*, 3rd ed. (2012), section 4.3.2 and the
equation list (4.E1)-(4.E67), as implemented by MFeval (Furlan et al.), evaluated at zero
camber, zero turn slip, no speed-dependent friction (``LMUV = 0``) and the digressive
friction factor ``A_mu = 1`` (so ``LMUX' = LMUX``), at the file's inflation pressure
``INFLPRES`` (or one given to ``from_tir``). Numbered comments refer to the book's equations.

Sign conventions. brakesim's inputs (docs/architecture.md): ``kappa`` negative when braking
(-1 locked), ``alpha`` in rad with ``tan(alpha) = -v_y / |v_x|`` (y to the left), ``fz`` in N;
outputs ``fx`` (N, positive forward) and ``fy`` (N, positive to the left). The coefficients of
a TNO file are fitted in the TNO ISO-W axis system, whose slip angle is
``tan(alpha_iso) = v_y / |v_x|`` and whose usual cornering stiffness is negative (positive
``alpha_iso`` gives negative ``Fy``). The model therefore evaluates the formulas at
``alpha_iso = -alpha`` and returns the ISO-W forces unchanged, so that a positive brakesim
``alpha`` gives a positive ``fy`` for every physically sensible file.

FITTYP 61 and 62 share the force equations (pressure terms PPX1-4, PPY1-5, ``Fz0' = LFZO
FNOMIN``); MF 6.2 differs from 6.1 in the vertical stiffness, loaded radius and contact
patch (Q_CAM*, Q_FYS*, Q_FCY2, ENV_C*), which do not enter Fx and Fy (as in MFeval).

Not modelled: camber, turn slip, speed-dependent friction, the low-speed slip reductions of
MF (they act on the slips, which the caller computes from velocities), and clipping of the
inputs to the file's KPUMIN/KPUMAX, ALPMIN/ALPMAX, FZMIN/FZMAX ranges. The load is clipped
at zero: ``fz <= 0`` gives zero force.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from brakesim.tyre._backend import MATH, NUMPY, as_arrays, unwrap
from brakesim.tyre.burckhardt import peak_mu
from brakesim.tyre.tir import TirError, TirFile, read_tir

__all__ = ["MagicFormula", "SUPPORTED_FITTYP"]

SUPPORTED_FITTYP = (61, 62)
"""FITTYP values accepted: 61 (MF 6.1) and 62 (MF 6.2)."""

# Small number guarding the B = K / (C D) denominators (4.E6a); MFeval uses the same value.
_EPS = 1e-6

# Relaxation lengths used when the file has neither PTX*/PTY* nor carcass stiffnesses (m).
DEFAULT_RELAXATION_LENGTH_X_M = 0.25
DEFAULT_RELAXATION_LENGTH_Y_M = 0.5
# Lower bound of the returned relaxation lengths (m), so that a first-order slip lag
# d(kappa')/dt = |v_x| / sigma (kappa - kappa') stays finite as the load goes to zero.
MIN_RELAXATION_LENGTH_M = 0.01

_REQUIRED = (
    "FNOMIN",
    "UNLOADED_RADIUS",
    "PCX1",
    "PDX1",
    "PKX1",
    "PCY1",
    "PDY1",
    "PKY1",
    "PKY2",
    "PKY4",
)
_SCALING = (
    "LFZO",
    "LCX",
    "LMUX",
    "LEX",
    "LKX",
    "LHX",
    "LVX",
    "LCY",
    "LMUY",
    "LEY",
    "LKY",
    "LHY",
    "LVY",
    "LXAL",
    "LYKA",
    "LVYKA",
    "LSGKP",
    "LSGAL",
)


def _mf_forces(k: tuple, kappa, alpha, fz, xp: SimpleNamespace):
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


class MagicFormula:
    """Magic Formula 6.1 / 6.2 tyre (steady state, zero camber).

    Build it with ``MagicFormula.from_tir(path)``. Inputs (ISO-W as in docs/architecture.md):
    ``kappa`` longitudinal slip, negative when braking; ``alpha`` slip angle in rad, positive
    ``alpha`` giving positive ``fy``; ``fz`` vertical load in N (clipped at 0). Outputs ``fx``,
    ``fy`` in N (``fx < 0`` when braking, ``fy`` positive to the left). See the module
    docstring for the equations and the mapping of the file's slip-angle convention.

    Attributes: ``name`` (file stem and surface), ``surface`` (road surface whose friction
    scales LMUX/LMUY, "dry_asphalt" = the file's own values), ``fittyp`` (61 or 62),
    ``unloaded_radius_m`` (UNLOADED_RADIUS, m), ``inflation_pressure_pa`` (Pa), ``params``
    (the file's numeric parameters, upper-case keys, before surface scaling).
    """

    def __init__(
        self,
        params: Mapping[str, float],
        *,
        name: str = "magic_formula",
        surface: str = "dry_asphalt",
        inflation_pressure_pa: float | None = None,
        source: str = "<parameters>",
    ) -> None:
        """Model from a ``{KEY: value}`` mapping of MF parameters (upper-case keys).

        ``source`` names where the parameters came from in error messages. Missing optional
        coefficients default to 0 and missing scaling factors (L*) to 1.
        """
        self.params: dict[str, float] = {k.upper(): float(v) for k, v in params.items()}
        p = self.params
        for key in _REQUIRED:
            if key not in p:
                raise TirError(source, f"required parameter {key} is missing", key=key)
        fittyp = int(p.get("FITTYP", 61))
        if fittyp not in SUPPORTED_FITTYP:
            raise TirError(
                source,
                f"FITTYP = {p.get('FITTYP')} is not supported; supported values are 61 "
                "(MF 6.1) and 62 (MF 6.2)",
                key="FITTYP",
            )
        for key in ("FNOMIN", "PKY2", "UNLOADED_RADIUS"):
            if p[key] == 0.0:
                raise TirError(source, f"parameter {key} must not be zero", key=key)
        self.fittyp = fittyp
        self.surface = surface
        self.name = f"{name}[{surface}]"
        self._stem = name
        self._source = source
        self.unloaded_radius_m = p["UNLOADED_RADIUS"]
        nompres = p.get("NOMPRES")
        if inflation_pressure_pa is None:
            inflation_pressure_pa = p.get("INFLPRES", nompres)
        self.inflation_pressure_pa = inflation_pressure_pa
        if nompres is None or inflation_pressure_pa is None:
            self._dpi = 0.0  # no pressure information: pressure terms inactive
        else:
            if nompres <= 0.0:
                raise TirError(source, "parameter NOMPRES must be positive", key="NOMPRES")
            self._dpi = (inflation_pressure_pa - nompres) / nompres  # (4.E2b)
        self._friction_scale = peak_mu(surface) / peak_mu("dry_asphalt")
        self._k = self._constants()

    @classmethod
    def from_tir(
        cls,
        path: str | Path,
        *,
        surface: str = "dry_asphalt",
        inflation_pressure_pa: float | None = None,
    ) -> MagicFormula:
        """Read a TNO ``.tir`` file (FITTYP 61 or 62).

        ``inflation_pressure_pa`` overrides the file's INFLPRES (Pa). Raises ``TirError``
        naming the file, line and key for a missing file, an unparsable line, a missing
        required parameter or an unsupported FITTYP.
        """
        tir = read_tir(path)
        _check_fittyp(tir)
        return cls(
            tir.numbers(),
            name=Path(path).stem,
            surface=surface,
            inflation_pressure_pa=inflation_pressure_pa,
            source=str(path),
        )

    def _get(self, key: str) -> float:
        if key in self.params:
            return self.params[key]
        if key in _SCALING:
            return 1.0
        return 0.0

    def _constants(self) -> tuple:
        g = self._get
        dpi = self._dpi
        lmux = g("LMUX") * self._friction_scale
        lmuy = g("LMUY") * self._friction_scale
        fz0 = g("LFZO") * g("FNOMIN")  # Fz0' (4.E1)
        px_mu = (1.0 + g("PPX3") * dpi + g("PPX4") * dpi * dpi) * lmux
        px_k = (1.0 + g("PPX1") * dpi + g("PPX2") * dpi * dpi) * g("LKX")
        py_mu = (1.0 + g("PPY3") * dpi + g("PPY4") * dpi * dpi) * lmuy
        # fmt: off
        return (
            fz0,
            g("PCX1") * g("LCX"),  # Cx (4.E11)
            g("PDX1") * px_mu, g("PDX2") * px_mu,
            g("PKX1") * px_k, g("PKX2") * px_k, g("PKX3"),
            g("PHX1") * g("LHX"), g("PHX2") * g("LHX"),
            g("PVX1") * g("LVX") * lmux, g("PVX2") * g("LVX") * lmux,  # (4.E18), LMUX' = LMUX
            g("PEX1"), g("PEX2"), g("PEX3"), g("PEX4"), g("LEX"),
            g("PKY1") * fz0 * (1.0 + g("PPY1") * dpi) * g("LKY"),  # (4.E25)
            1.0 / (fz0 * g("PKY2") * (1.0 + g("PPY2") * dpi)),
            g("PKY4"),
            g("PHY1") * g("LHY"), g("PHY2") * g("LHY"),
            g("PVY1") * g("LVY") * lmuy, g("PVY2") * g("LVY") * lmuy,  # (4.E29)
            g("PCY1") * g("LCY"),  # Cy (4.E21)
            g("PDY1") * py_mu, g("PDY2") * py_mu,
            g("PEY1"), g("PEY2"), g("PEY3"), g("LEY"),
            g("RBX1") * g("LXAL"), g("RBX2"), g("RCX1"), g("REX1"), g("REX2"), g("RHX1"),
            g("RVY1"), g("RVY2"), g("RVY4"), g("RVY5"), g("RVY6"),
            g("RBY1") * g("LYKA"), g("RBY2"), g("RBY3"), g("RCY1"), g("REY1"), g("REY2"),
            g("RHY1"), g("RHY2"), g("LVYKA"),
        )
        # fmt: on

    def __repr__(self) -> str:
        return (
            f"MagicFormula(name={self._stem!r}, fittyp={self.fittyp}, surface={self.surface!r}, "
            f"inflation_pressure_pa={self.inflation_pressure_pa})"
        )

    def steady_state_forces(
        self, kappa: float | np.ndarray, alpha: float | np.ndarray, fz: float | np.ndarray
    ) -> tuple[float | np.ndarray, float | np.ndarray]:
        """Combined-slip (fx, fy) in N for ISO-W ``kappa`` (-), ``alpha`` (rad), ``fz`` (N).

        Floats or numpy arrays, broadcast together; floats in, floats out.
        """
        k, a, f = as_arrays(kappa, alpha, fz)
        fx, fy = _mf_forces(self._k, k, a, f, NUMPY)
        return unwrap(fx), unwrap(fy)

    def forces(self, kappa: float, alpha: float, fz: float) -> tuple[float, float]:
        """Scalar fast path of ``steady_state_forces`` (Python floats, ``math`` module)."""
        return _mf_forces(self._k, kappa, alpha, fz, MATH)

    def on_surface(self, surface: str) -> MagicFormula:
        """The same tyre on a named road surface.

        LMUX and LMUY of the file are multiplied by ``peak_mu(surface) /
        peak_mu("dry_asphalt")`` (Burckhardt table); not cumulative: the scaling always
        starts from the file's values.
        """
        return MagicFormula(
            self.params,
            name=self._stem,
            surface=surface,
            inflation_pressure_pa=self.inflation_pressure_pa,
            source=self._source,
        )

    def _dfz(self, fz: float) -> float:
        fz0 = self._k[0]
        return (max(fz, 0.0) - fz0) / fz0

    def relaxation_length_x(self, fz: float) -> float:
        """Longitudinal relaxation length sigma_kappa in m at load ``fz`` (N).

        With PTX1 in the file (the MF 5.2 definition of the MF-Tyre equation manual):
        ``Fz (PTX1 + PTX2 dfz) exp(-PTX3 dfz) (R0 / Fz0) LSGKP``. Otherwise, with
        LONGITUDINAL_STIFFNESS ``c_x`` (MF 6.1/6.2, Besselink et al. 2010, as MFeval):
        ``|K_xkappa| / C_x`` with ``C_x = c_x (1 + PCFX1 dfz + PCFX2 dfz^2)(1 + PCFX3 dpi)``.
        Otherwise ``DEFAULT_RELAXATION_LENGTH_X_M``. Never below
        ``MIN_RELAXATION_LENGTH_M``.
        """
        g = self._get
        fz = max(fz, 0.0)
        dfz = self._dfz(fz)
        if "PTX1" in self.params:
            sigma = (
                fz
                * (g("PTX1") + g("PTX2") * dfz)
                * math.exp(-g("PTX3") * dfz)
                * self.unloaded_radius_m
                / g("FNOMIN")
                * g("LSGKP")
            )
        elif "LONGITUDINAL_STIFFNESS" in self.params:
            kx_a, kx_b, pkx3 = self._k[4:7]
            kxk = fz * (kx_a + kx_b * dfz) * math.exp(pkx3 * dfz)  # (4.E15)
            cx = (
                g("LONGITUDINAL_STIFFNESS")
                * (1.0 + g("PCFX1") * dfz + g("PCFX2") * dfz * dfz)
                * (1.0 + g("PCFX3") * self._dpi)
            )
            sigma = abs(kxk / cx)
        else:
            sigma = DEFAULT_RELAXATION_LENGTH_X_M
        return max(sigma, MIN_RELAXATION_LENGTH_M)

    def relaxation_length_y(self, fz: float) -> float:
        """Lateral relaxation length sigma_alpha in m at load ``fz`` (N), zero camber.

        With PTY1 in the file: ``PTY1 sin(2 atan(Fz / (PTY2 Fz0'))) R0 LFZO LSGAL``.
        Otherwise, with LATERAL_STIFFNESS ``c_y``: ``|K_yalpha| / C_y`` with
        ``C_y = c_y (1 + PCFY1 dfz + PCFY2 dfz^2)(1 + PCFY3 dpi)``. Otherwise
        ``DEFAULT_RELAXATION_LENGTH_Y_M``. Never below ``MIN_RELAXATION_LENGTH_M``.
        """
        g = self._get
        fz = max(fz, 0.0)
        dfz = self._dfz(fz)
        k = self._k
        if "PTY1" in self.params and g("PTY2") != 0.0:
            sigma = (
                g("PTY1")
                * math.sin(2.0 * math.atan(fz / (g("PTY2") * k[0])))
                * self.unloaded_radius_m
                * g("LFZO")
                * g("LSGAL")
            )
        elif "LATERAL_STIFFNESS" in self.params:
            ky_a, ky_b, pky4 = k[16:19]
            kya = ky_a * math.sin(pky4 * math.atan(fz * ky_b))  # (4.E25)
            cy = (
                g("LATERAL_STIFFNESS")
                * (1.0 + g("PCFY1") * dfz + g("PCFY2") * dfz * dfz)
                * (1.0 + g("PCFY3") * self._dpi)
            )
            sigma = abs(kya / cy)
        else:
            sigma = DEFAULT_RELAXATION_LENGTH_Y_M
        return max(sigma, MIN_RELAXATION_LENGTH_M)

    def peak_mu_x(self, fz: float) -> float:
        """Peak ``|fx| / fz`` in pure longitudinal braking slip at load ``fz`` (N).

        Found numerically over ``kappa`` in [-1, 0] (alpha = 0): a 401-point grid, then a
        golden-section search on the best grid interval (to 1e-10 in kappa).
        """
        if not fz > 0.0:
            raise ValueError(f"peak_mu_x needs a positive load, got fz = {fz} N")
        grid = np.linspace(-1.0, 0.0, 401)
        fx, _ = _mf_forces(self._k, grid, np.zeros_like(grid), np.full_like(grid, fz), NUMPY)
        i = int(np.argmax(np.abs(fx)))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]

        def f(kappa: float) -> float:
            return abs(_mf_forces(self._k, kappa, 0.0, fz, MATH)[0])

        invphi = (math.sqrt(5.0) - 1.0) / 2.0
        a, b = float(lo), float(hi)
        c, d = b - invphi * (b - a), a + invphi * (b - a)
        fc, fd = f(c), f(d)
        while b - a > 1e-10:
            if fc > fd:
                b, d, fd = d, c, fc
                c = b - invphi * (b - a)
                fc = f(c)
            else:
                a, c, fc = c, d, fd
                d = a + invphi * (b - a)
                fd = f(d)
        best = max(f(a), f(b), f(0.5 * (a + b)), float(np.abs(fx[i])))
        return best / fz


def _check_fittyp(tir: TirFile) -> None:
    """Raise ``TirError`` (file, line, key) unless FITTYP is 61 or 62."""
    value = tir.get("FITTYP")
    if value is None:
        raise TirError(tir.path, "required parameter FITTYP is missing", key="FITTYP")
    if isinstance(value, str) or value not in SUPPORTED_FITTYP:
        raise TirError(
            tir.path,
            f"FITTYP = {value!r} is not supported; supported values are 61 (MF 6.1) and "
            "62 (MF 6.2)",
            line=tir.lines.get("FITTYP"),
            key="FITTYP",
        )
    for key in _REQUIRED:
        tir.number(key)
