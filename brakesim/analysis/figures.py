"""PNG figures of the design analysis (matplotlib, Agg backend), after the design chapter's
figures 3.5-3.8 and 3.14. Every function writes one file and returns its path.

Conventions, as a control textbook draws them: the Bode phase is unwrapped and then
shifted by whole turns so that the phase at the gain crossover lies in (-360, 0] deg,
so the -180 deg line is the one the phase margin is measured from; each loop's gain
crossover is marked on both panels with its phase margin (an arrow up from -180 deg),
and each phase crossover with its gain margin, all from python-control's
``stability_margins`` on the exact-delay frequency response. The Nyquist plot has equal
axes, arrows in the direction of increasing frequency, the critical point -1 and, per
loop, the open-loop right-half-plane pole count P and the closed-loop count Z = P + N.
Titles and labels use matplotlib mathtext.
"""

from __future__ import annotations

import math
from pathlib import Path

import control as ct
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from brakesim.analysis._friction import surface_names  # noqa: E402
from brakesim.analysis.across_speed import AcrossSpeed  # noqa: E402
from brakesim.analysis.loop import Loop, nyquist_count  # noqa: E402
from brakesim.analysis.plant import open_loop_pole  # noqa: E402

__all__ = ["bode", "bode_ss", "loop_margins", "nyquist", "pole_map", "speed_figure",
           "textbook_phase_deg"]


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _label(ax, xlabel: str, ylabel: str, title: str) -> None:
    """Axis labels, a small title, a grid and the legend of a one-panel figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(True)
    ax.legend(fontsize=8)


def pole_map(path: Path, *, load_factor: float, m_kg: float, j_kgm2: float, r_m: float,
             surfaces: list[str] | None = None) -> Path:
    """Figure 3.5: v s_p (rad/s times m/s) against slip, stable points clipped to 0."""
    lam = np.linspace(0.0, 1.0, 501)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name in surfaces or surface_names():
        ax.plot(lam, open_loop_pole(lam, name, load_factor=load_factor, m_kg=m_kg,
                                    j_kgm2=j_kgm2, r_m=r_m), label=name)
    _label(ax, r"slip $\lambda$ [-]", r"$v\,s_p$ [m/s$^2$]  (unstable pole, clipped at 0)",
           f"Open-loop pole (3.3) times speed, $N$ = {load_factor:g}, $m$ = {m_kg:g} kg, "
           f"$J$ = {j_kgm2:g} kg m$^2$, $r$ = {r_m:g} m")
    return _save(fig, path)


def _arrows(ax, ell: np.ndarray, colour, count: int = 4) -> None:
    """Arrows along a Nyquist curve in the direction of increasing frequency, at points
    spread evenly along the part of the curve inside the axes."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    inside = np.flatnonzero((ell.real > x0) & (ell.real < x1) & (ell.imag > y0)
                            & (ell.imag < y1))
    if inside.size < 3:
        return
    seg = np.abs(np.diff(ell[inside]))
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    for frac in (np.arange(count) + 0.5) / count:
        k = inside[min(int(np.searchsorted(arc, frac * arc[-1])), inside.size - 2)]
        ax.annotate("", xy=(ell[k + 1].real, ell[k + 1].imag), xytext=(ell[k].real, ell[k].imag),
                    arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.2,
                                "mutation_scale": 14})


def nyquist(path: Path, loops: list[tuple[str, Loop]], *, title: str) -> Path:
    """Figure 3.6: Nyquist curves of exact-delay loops (positive frequencies solid with
    arrows, the mirror image dotted), equal axes; each label gives P (open-loop poles in
    the right half plane) and Z = P + N (closed-loop ones, Nyquist count of the exact
    delay)."""
    w = np.concatenate([np.logspace(-2, 1, 400), np.linspace(10.0, 3000.0, 20000)])
    fig, ax = plt.subplots(figsize=(6.6, 8.0))
    ax.set_xlim(-4, 2)
    ax.set_ylim(-4, 4)
    ax.set_aspect("equal", adjustable="box")
    counts = [nyquist_count(loop) for _, loop in loops]
    for (label, loop), count in zip(loops, counts, strict=True):
        ell = loop(w)
        line, = ax.plot(ell.real, ell.imag,
                        label=f"{label}: $P$ = {count.open_loop_rhp_poles}, "
                              f"$Z$ = {count.closed_loop_rhp_poles}")
        ax.plot(ell.real, -ell.imag, color=line.get_color(), lw=0.6, ls=":")
        _arrows(ax, ell, line.get_color())
    ax.plot([-1], [0], "r+", ms=12, mew=2, label="$-1$")
    p_counts = sorted({c.open_loop_rhp_poles for c in counts})
    note = (f"open-loop RHP poles $P$ = {', '.join(map(str, p_counts))}: the closed loop is "
            f"stable iff $L$ encircles $-1$\n$P$ times counter-clockwise "
            "($Z = P + N_{cw} = 0$); arrows: increasing $\\omega$")
    ax.text(0.02, 0.02, note, transform=ax.transAxes, fontsize=7.5, va="bottom",
            bbox={"facecolor": "white", "alpha": 0.85, "lw": 0})
    _label(ax, r"Re $L(j\omega)$", r"Im $L(j\omega)$", title)
    ax.legend(fontsize=7.5, loc="upper left")
    return _save(fig, path)


def textbook_phase_deg(resp: np.ndarray, w: np.ndarray, w_ref: float | None) -> np.ndarray:
    """The unwrapped phase of ``resp`` (deg) shifted by whole turns so that its value at
    ``w_ref`` (rad/s; the gain crossover) lies in (-360, 0]; without ``w_ref``, so that
    the phase at the first frequency lies in (-180, 180]."""
    phase = np.degrees(np.unwrap(np.angle(resp)))
    if w_ref is None:
        return phase - 360.0 * math.ceil((phase[0] - 180.0) / 360.0)
    return phase - 360.0 * math.ceil(float(np.interp(w_ref, w, phase)) / 360.0)


def loop_margins(resp: np.ndarray, w: np.ndarray) -> dict:
    """python-control's ``stability_margins`` of a frequency response over ``w`` (rad/s):
    gain margin (dB) at the phase crossover, phase margin (deg) at the gain crossover,
    both frequencies (rad/s; None where there is none)."""
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(ct.frd(resp, w))

    def finite(x):
        return float(x) if x is not None and np.isfinite(x) else None

    gm, wpc, pm, wgc = finite(gm), finite(wpc), finite(pm), finite(wgc)
    return {"gm_db": None if gm is None or gm <= 0 else 20 * math.log10(gm),
            "w_pc": wpc, "pm_deg": pm if wgc is not None else None, "w_gc": wgc}


PHASE_FLOOR_DEG = -450.0  # the Bode phase axis ends here (the delay's phase falls on)


def _bode_figure(path: Path, w: np.ndarray, responses: list[tuple[str, np.ndarray]], *,
                 title: str, magnitude_label: str, phase_label: str,
                 margins: bool = False) -> Path:
    """Magnitude (dB) and textbook phase (deg) of frequency responses over ``w`` (rad/s);
    with ``margins``, the 0 dB and -180 deg lines and each loop's crossovers and margins."""
    fig, (am, ap) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 8.0 if margins else 6.5))
    for label, resp in responses:
        m = loop_margins(resp, w) if margins else {"w_gc": None}
        mag = 20 * np.log10(np.abs(resp))
        phase = textbook_phase_deg(resp, w, m["w_gc"])
        if margins and m["pm_deg"] is not None:
            label += f": PM {m['pm_deg']:.1f}$^\\circ$ at {m['w_gc']:.3g} rad/s"
        if margins and m["gm_db"] is not None:
            label += f", GM {m['gm_db']:.1f} dB at {m['w_pc']:.3g} rad/s"
        line, = am.semilogx(w, mag, label=label)
        ap.semilogx(w, phase, color=line.get_color())
        if not margins:
            continue
        c = line.get_color()
        if m["w_gc"] is not None:
            p_gc = float(np.interp(m["w_gc"], w, phase))
            am.plot([m["w_gc"]], [0.0], "o", color=c, ms=5)
            ap.plot([m["w_gc"]], [p_gc], "o", color=c, ms=5)
            ap.annotate("", xy=(m["w_gc"], p_gc), xytext=(m["w_gc"], -180.0),
                        arrowprops={"arrowstyle": "->", "color": c, "lw": 1})
        if m["w_pc"] is not None and m["gm_db"] is not None:
            am.plot([m["w_pc"]], [-m["gm_db"]], "s", color=c, ms=5, mfc="none")
            am.annotate("", xy=(m["w_pc"], -m["gm_db"]), xytext=(m["w_pc"], 0.0),
                        arrowprops={"arrowstyle": "->", "color": c, "lw": 1})
    if margins:
        am.axhline(0.0, color="k", lw=0.7)
        ap.axhline(-180.0, color="k", lw=0.7)
        lo, hi = ap.get_ylim()
        lo, hi = max(min(lo, -200.0), PHASE_FLOOR_DEG), max(hi, 0.0)
        ap.set_ylim(lo, hi)
        ap.set_yticks(np.arange(90 * math.ceil(lo / 90), 90 * math.floor(hi / 90) + 1, 90))
        am.plot([], [], "ko", ms=5, label=r"gain crossover ($|L|$ = 0 dB), PM arrow")
        am.plot([], [], "ks", ms=5, mfc="none",
                label=r"phase crossover ($\angle L$ = -180$^\circ$), GM arrow")
    am.set_ylabel(magnitude_label)
    ap.set_ylabel(phase_label)
    ap.set_xlabel(r"$\omega$ [rad/s]")
    am.set_title(title, fontsize=9)
    for a in (am, ap):
        a.grid(True, which="both", alpha=0.5)
    if margins:  # below the panels, clear of the curves
        fig.subplots_adjust(top=0.94, bottom=0.27, hspace=0.12)
        am.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -1.35), ncol=1)
    else:
        am.legend(fontsize=7.5)
    return _save(fig, path)


def bode(path: Path, loops: list[tuple[str, Loop]], *, title: str) -> Path:
    """Figures 3.7/3.8: magnitude (dB) and phase (deg) of exact-delay loops, with their
    crossovers and margins."""
    w = np.logspace(-1, 3.0, 4000)
    return _bode_figure(path, w, [(label, loop(w)) for label, loop in loops], title=title,
                        magnitude_label=r"$|L(j\omega)|$ [dB]",
                        phase_label=r"$\angle L(j\omega)$ [deg]", margins=True)


def bode_ss(path: Path, systems: list[tuple[str, ct.StateSpace]], *, title: str,
            unit: str) -> Path:
    """Figure 3.14: Bode diagrams of rational systems (no delay)."""
    w = np.logspace(-1, 3.5, 800)
    return _bode_figure(path, w, [(label, np.squeeze(sys(1j * w))) for label, sys in systems],
                        title=title, magnitude_label=f"$|G|$ [dB {unit}]",
                        phase_label="phase [deg]")


def _series(a: AcrossSpeed, key: str, scale: float = 1.0) -> np.ndarray:
    """``key`` of every speed point of ``a`` (NaN where None), times ``scale``."""
    vals = [p.as_dict()[key] for p in a.points]
    return np.array([np.nan if x is None else x * scale for x in vals], dtype=float)


def speed_figure(path: Path, studies: list[tuple[str, AcrossSpeed]], *,
                 band_hz: tuple[float, float], v_on_mps: float, title: str,
                 gain_unit: str = "N m/s per unit slip") -> Path:
    """The loop across speed, one colour per linearisation: closed-loop bandwidth (solid)
    and gain crossover (dashed) in Hz with the required band shaded; phase margin; gain
    margins (upper solid, lower dashed, dB); the controller's gain K(v) (black, the same
    for every linearisation) and, per linearisation, the band of gains that give a stable
    loop at each speed (shaded, its edges thin). Unstable speeds have no bandwidth,
    crossover or margins (gaps); v_on (dotted black) and each critical speed (dotted, in
    its colour) are marked on every panel."""
    fig, (ab, ap, ag, ak) = plt.subplots(4, 1, sharex=True, figsize=(7.5, 11.0))
    ab.axhspan(*band_hz, color="0.85", label=f"required {band_hz[0]:g}-{band_hz[1]:g} Hz")
    gains: list[float] = []
    for label, a in studies:
        v = np.array([p.v_mps for p in a.points])
        unstable = np.array([not p.report.stable for p in a.points])
        line, = ab.plot(v, _series(a, "bandwidth_hz"), label=f"{label}: bandwidth")
        c = line.get_color()
        cross = _series(a, "crossover_hz")
        cross[unstable] = np.nan
        ab.plot(v, cross, ls="--", color=c, label=f"{label}: crossover")
        ap.plot(v, _series(a, "phase_margin_deg"), color=c, label=label)
        ag.plot(v, _series(a, "gain_margin_db"), color=c, label=f"{label}: upper")
        ag.plot(v, _series(a, "lower_gain_margin_db"), color=c, ls="--",
                label=f"{label}: lower")
        gains += [p.gain for p in a.points]
        n_bands = max(len(p.report.stable_gain_factors) for p in a.points)
        for j in range(n_bands):
            edges = np.array([[p.gain * f for f in p.report.stable_gain_factors[j]]
                              if len(p.report.stable_gain_factors) > j else [np.nan, np.nan]
                              for p in a.points])
            ak.fill_between(v, edges[:, 0], edges[:, 1], color=c, alpha=0.15, lw=0,
                            label=f"{label}: stable gains" if j == 0 else None)
            ak.plot(v, edges[:, 0], color=c, lw=0.8)
            ak.plot(v, edges[:, 1], color=c, lw=0.8)
            gains += [g for g in edges[np.isfinite(edges) & (edges > 0)]]
        crit = a.critical.v_mps
        if crit is not None:
            for ax in (ab, ap, ag, ak):
                ax.axvline(crit, color=c, ls=":", lw=1.2)
            ab.plot([], [], color=c, ls=":", label=f"{label}: critical {crit:.2f} m/s")
    first = studies[0][1]
    ak.plot([p.v_mps for p in first.points], [p.gain for p in first.points], color="k",
            lw=1.6, label="controller: K(v)")
    ak.set_yscale("log")
    ak.set_ylim(min(gains) / 2.0, max(gains) * 2.0)  # a band open to 0 ends at the axis
    for ax in (ab, ap, ag, ak):
        ax.axvline(v_on_mps, color="k", ls=":", lw=1.0)
        ax.grid(True, which="both", alpha=0.5)
        ax.set_xscale("log")
    ab.plot([], [], color="k", ls=":", label=f"$v_{{on}}$ = {v_on_mps:g} m/s")
    ab.set_yscale("log")
    ab.set_ylabel("[Hz]")
    ap.set_ylabel("phase margin [deg]")
    ag.set_ylabel("gain margin [dB]")
    ak.set_ylabel(f"$K$ [{gain_unit}]")
    ak.set_xlabel(r"vehicle speed $v$ [m/s]")
    ab.set_title(title, fontsize=9)
    for ax in (ab, ap, ag, ak):
        ax.legend(fontsize=6.5, loc="best")
    fig.tight_layout()
    return _save(fig, path)
