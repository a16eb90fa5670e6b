"""The slip loop across speed: a controller (gain-scheduled or fixed) on one linearisation.

The plant (3.4) G = (rho_v/v)/(s + gamma_v/v) is evaluated at each speed ``v`` of a grid,
with the controller's gain at that speed (K(v) = k max(v, v_min)/v_ref for a schedule),
and analysed by :func:`brakesim.analysis.loop.analyse_loop` (Nyquist with the exact delay,
margins, bandwidth, the stable gain interval). Two speeds sum it up:

- the critical speed (:func:`brakesim.analysis.loop.critical_speed`, schedule applied):
  the loop is stable at every speed above it;
- the speed down to which the design chapter's specification (section 3.6: a closed-loop
  bandwidth between about 1 and 10 Hz, with a stable loop) holds without a break from
  ``v_max``: the highest failing speed of a log grid, bisected against the grid speed
  above it to ``tol_mps`` (the speed reported is one where it holds). A failure narrower
  than one grid step can pass unseen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brakesim.analysis.loop import (
    Actuator,
    Controller,
    CriticalSpeed,
    LoopReport,
    analyse_loop,
    critical_speed,
    speed_loop,
)


@dataclass(frozen=True)
class SpeedPoint:
    """The loop at one speed: the gain there (N m/s, or N m for P) and its analysis."""

    v_mps: float
    gain: float
    report: LoopReport

    def meets(self, band_hz: tuple[float, float]) -> bool:
        """Stable, with the -3 dB bandwidth inside ``band_hz``."""
        return self.report.stable and band_hz[0] <= self.report.bandwidth_hz <= band_hz[1]

    def as_dict(self) -> dict:
        r = self.report
        stable = r.stable  # an unstable closed loop has no bandwidth, peak or margins
        return {
            "v_mps": self.v_mps,
            "gain": self.gain,
            "stable": stable,
            "closed_loop_rhp_poles": r.nyquist.closed_loop_rhp_poles,
            "crossover_hz": r.crossover_rad_s / (2 * math.pi) if r.crossover_rad_s else None,
            "phase_margin_deg": r.phase_margin_deg if stable else None,
            "delay_margin_s": r.delay_margin_s,
            "gain_margin_db": r.gain_margin_db,
            "lower_gain_margin_db": r.lower_gain_margin_db,
            "bandwidth_hz": r.bandwidth_hz if stable else None,
            "t_peak": r.t_peak if stable else None,
            # the gains (units of ``gain``) that give a stable loop at this speed
            "stable_gains": [[self.gain * a, self.gain * b] for a, b in r.stable_gain_factors],
        }


def point(v: float, *, controller: Controller, actuator: Actuator, rho_v: float,
          gamma_v: float) -> SpeedPoint:
    """The loop at ``v`` (m/s), the schedule applied."""
    loop = speed_loop(v, controller=controller, actuator=actuator, rho_v=rho_v,
                      gamma_v=gamma_v)
    return SpeedPoint(float(v), controller.gain_at(v), analyse_loop(loop, v))


@dataclass(frozen=True)
class Specification:
    """Where the bandwidth specification holds, from ``v_max`` down (m/s)."""

    band_hz: tuple[float, float]
    v_max_mps: float
    v_on_mps: float
    holds_down_to_mps: float | None  # None: fails at v_max already
    failure_below: str | None  # what fails just below it, or at v_max (None: holds to the end)
    grid_min_mps: float
    tol_mps: float

    @property
    def holds_to_v_on(self) -> bool:
        return self.holds_down_to_mps is not None and self.holds_down_to_mps <= self.v_on_mps

    def as_dict(self) -> dict:
        return {"range_hz": list(self.band_hz), "v_max_mps": self.v_max_mps,
                "v_on_mps": self.v_on_mps, "holds_down_to_mps": self.holds_down_to_mps,
                "holds_down_to_v_on": self.holds_to_v_on, "failure_below": self.failure_below,
                "grid_min_mps": self.grid_min_mps, "tol_mps": self.tol_mps}


def _failure(p: SpeedPoint, band_hz: tuple[float, float]) -> str:
    if not p.report.stable:
        return "unstable"
    bw = p.report.bandwidth_hz
    return (f"bandwidth {bw:.2f} Hz < {band_hz[0]:g} Hz" if bw < band_hz[0] else
            f"bandwidth {bw:.2f} Hz > {band_hz[1]:g} Hz")


@dataclass(frozen=True)
class AcrossSpeed:
    """One linearisation across speed."""

    points: list[SpeedPoint]
    critical: CriticalSpeed
    specification: Specification


def across_speed(
    *,
    controller: Controller,
    actuator: Actuator,
    rho_v: float,
    gamma_v: float,
    band_hz: tuple[float, float],
    v_on_mps: float,
    v_max_mps: float = 40.0,
    v_min_mps: float = 1.0,
    n: int = 40,
    tol_mps: float = 0.01,
) -> AcrossSpeed:
    """The loop on a log grid of ``n`` speeds in [``v_min_mps``, ``v_max_mps``] (and at
    ``v_on_mps``), its critical speed and where the specification ``band_hz`` holds."""
    kw = {"controller": controller, "actuator": actuator, "rho_v": rho_v, "gamma_v": gamma_v}
    grid = np.unique(np.concatenate([np.geomspace(v_min_mps, v_max_mps, n), [v_on_mps]]))
    points = [point(float(v), **kw) for v in grid if v_min_mps <= v <= v_max_mps]
    crit = critical_speed(**kw)
    failing = [i for i, p in enumerate(points) if not p.meets(band_hz)]
    if not failing:
        holds, why = points[0].v_mps, None
    elif failing[-1] == len(points) - 1:
        holds, why = None, _failure(points[-1], band_hz)
    else:
        i = failing[-1]
        lo, hi = points[i], points[i + 1]  # fails at lo, meets at hi
        while hi.v_mps - lo.v_mps > tol_mps:
            mid = point(0.5 * (lo.v_mps + hi.v_mps), **kw)
            lo, hi = (lo, mid) if mid.meets(band_hz) else (mid, hi)
        holds, why = hi.v_mps, _failure(lo, band_hz)
    spec = Specification(tuple(band_hz), float(v_max_mps), float(v_on_mps), holds, why,
                         float(points[0].v_mps), tol_mps)
    return AcrossSpeed(points, crit, spec)
