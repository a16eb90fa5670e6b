"""The slip loop with actuator and transport delay: stability, margins, bandwidth.

Loop (negative unit feedback, brake torque T_b in N m, slip lambda dimensionless):

    L(s) = R(s) G_cal(s) e^{-s tau} G(s),   G_cal(s) = omega_act / (s + omega_act),

with the EMB of the design chapter (section 3.5): ``omega_act`` = 70 rad/s, ``tau`` = 10 ms.

The pure delay is treated exactly wherever only the frequency response is needed
(Nyquist count, crossover, phase and delay margin, bandwidth and peak of
T = L/(1 + L)): ``L(jw)`` is the rational part times ``exp(-j w tau)``. Closed-loop poles
need a finite-dimensional model: there the delay is replaced by a Pade approximation of
order <= 5, and the loop is assembled as a series of state-space blocks (one conversion of
the whole product is badly conditioned). Every result says which of the two it used.

Closed-loop stability of an open-loop unstable loop is decided by the Nyquist criterion
Z = P + N_cw: P open-loop poles in the open right half plane, N_cw clockwise encirclements
of -1 by L(jw) on a D-contour indented to the right around integrator poles at s = 0. The
encirclements are counted from the unwrapped phase of 1 + L(jw) on a frequency grid fine
enough that the phase of 1 + L moves by less than 0.3 rad between samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import control as ct
import numpy as np
from scipy.optimize import brentq

from brakesim.analysis.plant import slip_plant
from brakesim.control.pid import PidParams, schedule_scale

ControllerKind = Literal["P", "PI", "PID"]
_MAX_PADE_ORDER = 5


@dataclass(frozen=True)
class Controller:
    """Slip controller R(s) acting on e = lambda_ref - lambda, output T_b (N m).

    P:   R = K
    PI:  R = K (tau1 s + 1) / s                          (eq. 3.7, tau = tau1)
    PID: R = K (tau1 s + 1)(tau2 s + 1) / (s (T s + 1))  (eq. 3.11)

    ``K`` in N m (P) or N m/s (PI, PID); ``tau1_s``, ``tau2_s``, ``t_s`` in seconds.

    Gain schedule (as :class:`brakesim.control.pid.PidParams`): with
    ``schedule_ref_speed_mps`` = v_ref > 0, ``k`` is the gain at v_ref and the gain at the
    vehicle speed v is K(v) = k max(v, v_min) / v_ref, ``v_min`` =
    ``schedule_min_speed_mps``; the zeros and the pole do not move. A scheduled controller
    has no single R(s): :meth:`at_speed` gives the fixed-gain controller at one speed (the
    linearisation freezes v, so the gain is frozen with it).
    """

    kind: ControllerKind
    k: float
    tau1_s: float = 0.0
    tau2_s: float = 0.0
    t_s: float = 0.0
    schedule_ref_speed_mps: float = 0.0  # v_ref, m/s; 0: fixed gain
    schedule_min_speed_mps: float = 2.5  # v_min, the schedule's floor, m/s

    @property
    def scheduled(self) -> bool:
        """Whether the gain follows the vehicle speed."""
        return self.schedule_ref_speed_mps > 0.0

    def gain_at(self, v_mps: float) -> float:
        """K(v) in the units of ``k``: ``k max(v, v_min) / v_ref``, or ``k`` unscheduled."""
        inv = 1.0 / self.schedule_ref_speed_mps if self.scheduled else 0.0
        return self.k * schedule_scale(float(v_mps), inv, self.schedule_min_speed_mps)

    def at_speed(self, v_mps: float) -> Controller:
        """The fixed-gain controller the schedule gives at ``v_mps`` (itself if fixed)."""
        if not self.scheduled:
            return self
        return Controller(self.kind, self.gain_at(v_mps), self.tau1_s, self.tau2_s, self.t_s)

    def tf(self) -> ct.TransferFunction:
        """R(s) as a python-control transfer function (fixed gain only)."""
        if self.scheduled:
            raise ValueError("a gain-scheduled controller has no single R(s); take "
                             "at_speed(v) first (speed_loop does)")
        if self.kind == "P":
            return ct.tf([self.k], [1.0])
        if self.kind == "PI":
            return ct.tf([self.k * self.tau1_s, self.k], [1.0, 0.0])
        if self.kind == "PID":
            num = self.k * np.polymul([self.tau1_s, 1.0], [self.tau2_s, 1.0])
            return ct.tf(num, [self.t_s, 1.0, 0.0])
        raise ValueError(f"controller type must be P, PI or PID, got {self.kind!r}")


def controller_from_pid(params: PidParams) -> Controller:
    """The analysis' :class:`Controller` of a simulation tuning, schedule included.

    ``PidParams`` (brakesim.control.pid) with integral action and a filter pole is the PID
    (3.11) with its two time constants (either may be 0); with integral action and no
    filter it is the PI ``K (tau s + 1)/s``, ``tau = tau1 + tau2`` (0: the integral
    controller (3.5)); without integral action only the proportional ``K`` is a kind of
    the analysis. ``ValueError`` for a lead/lag without integral.
    """
    sched = {"schedule_ref_speed_mps": params.schedule_ref_speed_mps,
             "schedule_min_speed_mps": params.schedule_min_speed_mps}
    t1, t2, tf = params.tau1_s, params.tau2_s, params.filter_s
    if params.integral and tf > 0.0:
        return Controller("PID", params.gain, t1, t2, tf, **sched)
    if params.integral:
        return Controller("PI", params.gain, t1 + t2, **sched)
    if t1 == t2 == tf == 0.0:
        return Controller("P", params.gain, **sched)
    raise ValueError("a PidParams without integral action and with a lead/lag "
                     f"(tau {t1 + t2} s, T {tf} s) has no analysis controller kind (P, PI, PID)")


def seed_3_17() -> Controller:
    """The design chapter's PID (3.17): R = 12000 (1 + s/20)^2 / (s (1 + s/500))."""
    return Controller("PID", 12000.0, 1.0 / 20.0, 1.0 / 20.0, 1.0 / 500.0)


@dataclass(frozen=True)
class Actuator:
    """EMB seen by the slip loop: first-order lag ``bandwidth_radps`` and delay ``delay_s``."""

    bandwidth_radps: float = 70.0
    delay_s: float = 0.010


def caliper(omega_act: float, tau: float) -> tuple[ct.TransferFunction, float]:
    """G_caliper(s) = e^{-s tau} omega/(s + omega) as (rational lag, delay in s)."""
    if omega_act <= 0 or tau < 0:
        raise ValueError(f"need omega_act > 0 rad/s and tau >= 0 s, got {omega_act}, {tau}")
    return ct.tf([omega_act], [1.0, omega_act]), float(tau)


@dataclass(frozen=True)
class Loop:
    """L(s) = rational(s) e^{-s delay_s}; ``rational`` = R G_cal G (python-control tf)."""

    rational: ct.TransferFunction
    delay_s: float
    blocks: tuple[ct.TransferFunction, ...]  # (R, G_cal, G), for the Pade model

    def __call__(self, omega_radps: np.ndarray | float) -> np.ndarray:
        """Exact L(j omega) including e^{-j omega tau}."""
        w = np.asarray(omega_radps, dtype=float)
        return self.rational(1j * w) * np.exp(-1j * w * self.delay_s)

    def magnitude(self, omega_radps: np.ndarray | float) -> np.ndarray:
        return np.abs(self.rational(1j * np.asarray(omega_radps, dtype=float)))

    def frd(self, omega_radps: np.ndarray) -> ct.FrequencyResponseData:
        """The exact loop as python-control frequency response data."""
        return ct.frd(self(omega_radps), omega_radps)


def make_loop(
    controller: Controller | ct.TransferFunction,
    actuator: Actuator,
    plant: ct.TransferFunction,
) -> Loop:
    """Assemble L(s) = R(s) G_cal(s) e^{-s tau} G(s) (a scheduled controller: see
    :func:`speed_loop`)."""
    r = controller.tf() if isinstance(controller, Controller) else controller
    lag, tau = caliper(actuator.bandwidth_radps, actuator.delay_s)
    return Loop(rational=r * lag * plant, delay_s=tau, blocks=(r, lag, plant))


def speed_loop(
    v: float, *, controller: Controller, actuator: Actuator, rho_v: float, gamma_v: float
) -> Loop:
    """The loop at speed ``v`` (m/s) with the plant (3.4) G = (rho_v/v)/(s + gamma_v/v) and
    the controller's gain at ``v`` (its schedule applied)."""
    return make_loop(controller.at_speed(v), actuator, slip_plant(v, rho_v=rho_v, gamma_v=gamma_v))


# ----------------------------------------------------------------------------------------
# Nyquist count with the exact delay


def _num_den(sys: ct.TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator coefficients of a SISO transfer function."""
    return (np.atleast_1d(np.squeeze(sys.num[0][0])), np.atleast_1d(np.squeeze(sys.den[0][0])))


def _roots_scale(loop: Loop) -> tuple[float, float]:
    num, den = _num_den(loop.rational)
    roots = np.concatenate([np.roots(den), np.roots(num)])
    mags = np.abs(roots[np.abs(roots) > 1e-9])
    lo = float(mags.min()) if mags.size else 1.0
    hi = float(mags.max()) if mags.size else 1.0
    if loop.delay_s > 0:
        lo, hi = min(lo, 1.0 / loop.delay_s), max(hi, 1.0 / loop.delay_s)
    return lo, hi


def _upper_frequency(loop: Loop, small: float = 1e-3) -> float:
    """A frequency beyond which |L(jw)| < ``small`` for good (rational part decays)."""
    num, den = _num_den(loop.rational)
    if len(np.trim_zeros(den, "f")) <= len(np.trim_zeros(num, "f")):
        raise ValueError("the loop must be strictly proper to count encirclements")
    _, hi = _roots_scale(loop)
    w = 10.0 * hi
    while loop.magnitude(w) >= small:
        w *= 2.0
    return float(w)


@dataclass(frozen=True)
class NyquistCount:
    """Z = P + N_cw from the exact-delay frequency response."""

    open_loop_rhp_poles: int  # P
    integrators: int  # open-loop poles at s = 0 (indented around)
    encirclements_cw: int  # N_cw of -1
    closed_loop_rhp_poles: int  # Z
    n_frequencies: int
    method: str = "Nyquist on exact exp(-j w tau), dense grid"

    @property
    def stable(self) -> bool:
        return self.closed_loop_rhp_poles == 0


def nyquist_count(loop: Loop, *, max_phase_step_rad: float = 0.3) -> NyquistCount:
    """Count closed-loop RHP poles of 1 + L(s) = 0 with the exact delay."""
    num, den = _num_den(loop.rational)
    poles = np.roots(den)
    at_origin = np.abs(poles) < 1e-9
    n0 = int(at_origin.sum())
    rest = poles[~at_origin]
    if np.any(np.abs(rest.real) < 1e-12 * np.maximum(1.0, np.abs(rest))):
        raise ValueError("open-loop poles on the imaginary axis away from s = 0")
    p_rhp = int(np.sum(rest.real > 0))

    # phase of 1 + L at s = eps (real axis) and its branch after the quarter indentation
    if n0:  # the sign of the gain of L without its integrators
        val0 = np.polyval(num, 0.0) / np.polyval(np.trim_zeros(den, "b"), 0.0)
    else:
        val0 = 1.0 + np.polyval(num, 0.0) / np.polyval(den, 0.0)
    phi0 = 0.0 if val0 > 0 else math.pi
    start_branch = phi0 - n0 * math.pi / 2.0

    lo, _ = _roots_scale(loop)
    w_hi = _upper_frequency(loop)
    w_lo = 1e-6 * lo if n0 else 0.0
    w = np.unique(np.concatenate([
        np.logspace(np.log10(max(w_lo, 1e-6 * lo)), np.log10(w_hi), 4000),
        np.linspace(w_lo, w_hi, int(min(2e5, w_hi * max(loop.delay_s, 1e-3) / 0.02)) + 2),
        [w_lo],
    ]))
    for _ in range(8):
        f = 1.0 + loop(w)
        dphi = np.abs(np.diff(np.unwrap(np.angle(f))))
        bad = np.nonzero(dphi > max_phase_step_rad)[0]
        if bad.size == 0:
            break
        extra = [np.linspace(w[i], w[i + 1], 12)[1:-1] for i in bad]
        w = np.unique(np.concatenate([w, *extra]))
    else:
        raise RuntimeError("Nyquist grid refinement did not converge (closed-loop pole on axis?)")
    phase = np.unwrap(np.angle(f))
    # put the first sample on the branch reached after the indentation around s = 0
    phase += 2 * math.pi * round((start_branch - phase[0]) / (2 * math.pi))
    delta = phase[-1] - phi0
    turns = delta / math.pi
    n_cw = -int(round(turns))
    if abs(turns - round(turns)) > 0.05:
        raise RuntimeError(f"non-integer Nyquist count {turns:.3f}")
    return NyquistCount(p_rhp, n0, n_cw, p_rhp + n_cw, int(w.size))


# ----------------------------------------------------------------------------------------
# Pade model for closed-loop poles


def pade_closed_loop(loop: Loop, order: int = 5) -> ct.StateSpace:
    """Closed loop T = L/(1 + L) with the delay as Pade(order <= 5), a series of ss blocks."""
    if not 1 <= order <= _MAX_PADE_ORDER:
        raise ValueError(f"Pade order must be 1..{_MAX_PADE_ORDER}, got {order}")
    r, lag, plant = (ct.ss(b) for b in loop.blocks)
    delay = [ct.ss(ct.tf(*ct.pade(loop.delay_s, order)))] if loop.delay_s > 0 else []
    return ct.feedback(ct.series(r, lag, *delay, plant), 1)


def pade_closed_loop_poles(loop: Loop, order: int = 5) -> np.ndarray:
    """Closed-loop poles (rad/s) with the delay replaced by Pade(order)."""
    return np.linalg.eigvals(pade_closed_loop(loop, order).A)


# ----------------------------------------------------------------------------------------
# Margins and bandwidth with the exact delay


@dataclass(frozen=True)
class Crossover:
    """A gain crossover |L(j wc)| = 1 with its phase margin and the delay it tolerates."""

    omega_radps: float
    phase_margin_deg: float  # 180 + angle L(j wc), wrapped to (-180, 180]
    extra_lag_deg: float  # extra phase lag that puts L(j wc) on -1, in [0, 360)

    @property
    def delay_to_instability_s(self) -> float:
        return math.radians(self.extra_lag_deg) / self.omega_radps


def crossovers(loop: Loop, w_lo: float = 1e-3, w_hi: float | None = None) -> list[Crossover]:
    """All gain crossovers of L (the delay does not change |L|), each refined by brentq."""
    w_hi = w_hi or _upper_frequency(loop, small=1e-2)
    w = np.logspace(np.log10(w_lo), np.log10(w_hi), 6000)
    g = np.log(loop.magnitude(w))
    out = []
    for i in np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]:
        wc = brentq(lambda x: float(np.log(loop.magnitude(x))), w[i], w[i + 1], xtol=1e-12)
        ang = math.degrees(float(np.angle(loop(wc))))
        pm = (180.0 + ang + 180.0) % 360.0 - 180.0
        if pm <= -180.0:
            pm += 360.0
        out.append(Crossover(float(wc), pm, (180.0 + ang) % 360.0))
    return out


@dataclass(frozen=True)
class PhaseCrossover:
    """A crossing of the negative real axis, L(j w) = -|L(j w)|: the closed loop of k L has
    a pole on the imaginary axis at the gain factor ``factor`` = 1/|L(j w)|.

    ``direction`` is the sign of d Im L / d w there (+1: the curve crosses upwards). When k
    rises through ``factor`` the point -1/k moves right across the curve and its mirror
    image, so the clockwise encirclement count N_cw changes by 2 ``direction``.
    """

    omega_radps: float
    factor: float  # gain factor k that puts k L(j w) on -1 (> 1: a gain increase)
    direction: int  # sign of d Im L / d omega at the crossing


def _frequency_grid(loop: Loop, w_lo: float, w_hi: float, n_log: int = 6000) -> np.ndarray:
    """A log grid, plus a linear one fine enough that the delay turns the phase by less
    than 0.05 rad between samples."""
    lin = []
    if loop.delay_s > 0:
        lin = [np.linspace(w_lo, w_hi, int(min(2e5, (w_hi - w_lo) * loop.delay_s / 0.05)) + 2)]
    return np.unique(np.concatenate([np.logspace(np.log10(w_lo), np.log10(w_hi), n_log), *lin]))


def phase_crossovers(loop: Loop, w_hi: float | None = None) -> list[PhaseCrossover]:
    """All crossings of the negative real axis by L(j w) up to ``w_hi`` (rad/s; default:
    where |L| < 1e-3 for good, gain factors up to 1000), each refined by brentq on
    Im L = 0 with the exact delay; sorted by frequency."""
    lo, _ = _roots_scale(loop)
    w_hi = w_hi or _upper_frequency(loop, small=1e-3)
    w = _frequency_grid(loop, 1e-3 * lo, w_hi)
    im = loop(w).imag
    out = []
    for i in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0)[0]:
        wp = brentq(lambda x: float(loop(x).imag), w[i], w[i + 1], xtol=1e-12)
        val = complex(loop(wp))
        if val.real < 0:
            out.append(PhaseCrossover(float(wp), 1.0 / abs(val), int(np.sign(im[i + 1]))))
    return out


def stable_gain_intervals(loop: Loop, count: NyquistCount | None = None
                          ) -> list[tuple[float, float]]:
    """The gain factors k > 0 for which the closed loop of k L is stable, as intervals.

    Z(k) = P + N_cw(k) is constant between the factors of :func:`phase_crossovers` and
    changes by 2 ``direction`` when k rises through one of them; Z(1) is the Nyquist count
    of L (exact delay; ``count`` if already known). Factors come from crossings up to
    |L| = 1e-3, so the intervals are exact for k <= 1000.
    """
    z1 = (count or nyquist_count(loop)).closed_loop_rhp_poles
    steps: dict[float, int] = {}
    for c in phase_crossovers(loop):
        steps[c.factor] = steps.get(c.factor, 0) + 2 * c.direction
    edges = sorted(steps)
    # Z on each interval (0, e0), (e0, e1), ..., (e_last, inf), anchored at k = 1
    below = sum(steps[e] for e in edges if e < 1.0)
    z, zs = z1 - below, []
    for e in edges:
        zs.append(z)
        z += steps[e]
    zs.append(z)
    bounds = [0.0, *edges, math.inf]
    out: list[tuple[float, float]] = []
    for a, b, zi in zip(bounds[:-1], bounds[1:], zs, strict=True):
        if zi == 0:
            if out and out[-1][1] == a:
                out[-1] = (out[-1][0], b)
            else:
                out.append((a, b))
    return out


def _closed_loop_gain(loop: Loop, w: np.ndarray | float) -> np.ndarray:
    ell = loop(w)
    return np.abs(ell / (1.0 + ell))


def closed_loop_bandwidth(loop: Loop) -> tuple[float, float, float]:
    """(-3 dB bandwidth in rad/s, peak |T|, frequency of the peak in rad/s) of T = L/(1+L).

    The bandwidth is the first frequency where |T(jw)| falls below |T(0)|/sqrt(2)
    (|T(0)| = 1 with an integrator), exact delay.
    """
    lo, _ = _roots_scale(loop)
    w_hi = _upper_frequency(loop, small=1e-3)
    w = np.logspace(np.log10(1e-3 * lo), np.log10(w_hi), 20000)
    t = _closed_loop_gain(loop, w)
    t0 = float(t[0])
    below = np.nonzero(t < t0 / math.sqrt(2.0))[0]
    if below.size == 0:
        bw = math.inf
    else:
        i = int(below[0])
        bw = brentq(lambda x: float(_closed_loop_gain(loop, x)) - t0 / math.sqrt(2.0),
                    w[i - 1], w[i], xtol=1e-10)
    k = int(np.argmax(t))
    a, b = w[max(k - 1, 0)], w[min(k + 1, w.size - 1)]
    ws = np.linspace(a, b, 201)
    ts = _closed_loop_gain(loop, ws)
    j = int(np.argmax(ts))
    return float(bw), float(ts[j]), float(ws[j])


@dataclass(frozen=True)
class LoopReport:
    """Everything the design analysis reports for one speed."""

    v_mps: float
    stable: bool
    nyquist: NyquistCount
    crossovers: tuple[Crossover, ...]
    crossover_rad_s: float | None  # the crossover that limits the delay margin
    phase_margin_deg: float | None
    delay_margin_s: float | None  # PM / wc, None when the closed loop is unstable
    # gain margins of a stable closed loop, dB: the gain increase (>= 0) and decrease
    # (<= 0; an open-loop unstable loop has one) that put a pole on the imaginary axis,
    # at the phase crossovers omega (rad/s); None when unstable or when there is none
    gain_margin_db: float | None
    gain_margin_rad_s: float | None
    lower_gain_margin_db: float | None
    lower_gain_margin_rad_s: float | None
    stable_gain_factors: tuple[tuple[float, float], ...]  # k for which k L is stable
    bandwidth_hz: float
    t_peak: float
    t_peak_hz: float
    pade_order: int
    pade_rhp_poles: int
    pade_max_real_part: float
    methods: dict[str, str]

    def as_dict(self) -> dict:
        return {
            "v_mps": self.v_mps,
            "stable": self.stable,
            "crossover_rad_s": self.crossover_rad_s,
            "phase_margin_deg": self.phase_margin_deg,
            "delay_margin_s": self.delay_margin_s,
            "gain_margin_db": self.gain_margin_db,
            "gain_margin_rad_s": self.gain_margin_rad_s,
            "lower_gain_margin_db": self.lower_gain_margin_db,
            "lower_gain_margin_rad_s": self.lower_gain_margin_rad_s,
            "stable_gain_factors": [list(i) for i in self.stable_gain_factors],
            "bandwidth_hz": self.bandwidth_hz,
            "t_peak": self.t_peak,
            "t_peak_hz": self.t_peak_hz,
            "nyquist": {
                "open_loop_rhp_poles": self.nyquist.open_loop_rhp_poles,
                "integrators": self.nyquist.integrators,
                "encirclements_cw": self.nyquist.encirclements_cw,
                "closed_loop_rhp_poles": self.nyquist.closed_loop_rhp_poles,
                "n_frequencies": self.nyquist.n_frequencies,
            },
            "all_crossovers": [
                {"omega_rad_s": c.omega_radps, "phase_margin_deg": c.phase_margin_deg,
                 "delay_to_instability_s": c.delay_to_instability_s}
                for c in self.crossovers
            ],
            "pade_check": {
                "order": self.pade_order,
                "closed_loop_rhp_poles": self.pade_rhp_poles,
                "max_real_part_radps": self.pade_max_real_part,
                "agrees_with_nyquist": (self.pade_rhp_poles == 0) == self.stable,
            },
            "method": self.methods,
        }


def analyse_loop(loop: Loop, v_mps: float = math.nan, *, pade_order: int = 5) -> LoopReport:
    """Stability (Nyquist, exact delay; Pade cross-check), margins and bandwidth."""
    nyq = nyquist_count(loop)
    cross = tuple(crossovers(loop))
    if nyq.stable and cross:
        lim = min(cross, key=lambda c: c.delay_to_instability_s)
        wc, pm, dm = lim.omega_radps, lim.phase_margin_deg, lim.delay_to_instability_s
    elif cross:
        lim = min(cross, key=lambda c: c.phase_margin_deg)
        wc, pm, dm = lim.omega_radps, lim.phase_margin_deg, None
    else:
        wc = pm = dm = None
    bw, peak, peak_w = closed_loop_bandwidth(loop)
    poles = pade_closed_loop_poles(loop, pade_order)
    phase_cross = phase_crossovers(loop)
    intervals = tuple(stable_gain_intervals(loop, nyq))
    gm = gm_w = gm_lo = gm_lo_w = None
    if nyq.stable:
        lo, hi = next(((a, b) for a, b in intervals if a < 1.0 < b), (None, None))
        at = {c.factor: c.omega_radps for c in phase_cross}
        if hi is not None and math.isfinite(hi):
            gm, gm_w = 20.0 * math.log10(hi), at[hi]
        if lo:
            gm_lo, gm_lo_w = 20.0 * math.log10(lo), at[lo]
    methods = {
        "stability": "Nyquist Z = P + N on exact exp(-j w tau)",
        "margins": "exact exp(-j w tau); delay margin = min over crossovers of lag/wc; "
                   "gain margins: the stable gain interval around 1 (phase crossovers by "
                   "brentq on Im L = 0, a Nyquist count inside each interval)",
        "bandwidth": "exact exp(-j w tau), first |T| < |T(0)|/sqrt(2)",
        "poles": f"Pade order {pade_order}, series of state-space blocks",
    }
    return LoopReport(
        v_mps=float(v_mps),
        stable=nyq.stable,
        nyquist=nyq,
        crossovers=cross,
        crossover_rad_s=wc,
        phase_margin_deg=pm,
        delay_margin_s=dm,
        gain_margin_db=gm,
        gain_margin_rad_s=gm_w,
        lower_gain_margin_db=gm_lo,
        lower_gain_margin_rad_s=gm_lo_w,
        stable_gain_factors=intervals,
        bandwidth_hz=bw / (2 * math.pi),
        t_peak=peak,
        t_peak_hz=peak_w / (2 * math.pi),
        pade_order=pade_order,
        pade_rhp_poles=int(np.sum(poles.real > 0)),
        pade_max_real_part=float(poles.real.max()),
        methods=methods,
    )


@dataclass(frozen=True)
class CriticalSpeed:
    """Speed (m/s) below which the loop is unstable, with the scan that brackets it."""

    v_mps: float | None
    bracket: tuple[float, float] | None
    transitions: int  # stable/unstable changes seen on the coarse scan
    note: str


def critical_speed(
    *,
    controller: Controller,
    actuator: Actuator,
    rho_v: float,
    gamma_v: float,
    v_min: float = 0.2,
    v_max: float = 60.0,
    tol_mps: float = 1e-3,
    n_scan: int = 40,
) -> CriticalSpeed:
    """Bisection for the lowest speed with a stable loop (exact delay, Nyquist).

    A coarse log scan over [v_min, v_max] first checks that the loop is unstable at low
    speed and stable above one transition; the transition is then bisected to ``tol_mps``.
    """
    def stable(v: float) -> bool:  # Nyquist with the exact delay
        return nyquist_count(speed_loop(v, controller=controller, actuator=actuator,
                                        rho_v=rho_v, gamma_v=gamma_v)).stable

    vs = np.geomspace(v_min, v_max, n_scan)
    flags = [stable(float(v)) for v in vs]
    transitions = sum(a != b for a, b in zip(flags[:-1], flags[1:], strict=True))
    if all(flags):
        return CriticalSpeed(None, None, 0, f"stable at every scanned speed >= {v_min} m/s")
    if not any(flags):
        return CriticalSpeed(None, None, 0, f"unstable at every scanned speed <= {v_max} m/s")
    last_unstable = max(i for i, f in enumerate(flags) if not f)
    if last_unstable == len(flags) - 1:
        return CriticalSpeed(None, None, transitions, f"unstable at v_max = {v_max} m/s")
    lo, hi = float(vs[last_unstable]), float(vs[last_unstable + 1])
    while hi - lo > tol_mps:
        mid = 0.5 * (lo + hi)
        if stable(mid):
            hi = mid
        else:
            lo = mid
    note = "unstable below, stable above" if transitions == 1 else (
        f"{transitions} stability changes on the scan; the highest is reported")
    return CriticalSpeed(0.5 * (lo + hi), (lo, hi), transitions, note)
