"""PNG figures of the design analysis (matplotlib, Agg backend), after the design chapter's
figures 3.5-3.8 and 3.14. Every function writes one file and returns its path."""

from __future__ import annotations

from pathlib import Path

import control as ct
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from brakesim.analysis._friction import surface_names  # noqa: E402
from brakesim.analysis.loop import Loop  # noqa: E402
from brakesim.analysis.plant import open_loop_pole  # noqa: E402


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
    _label(ax, "slip lambda [-]", "v * s_p [m/s^2]  (unstable pole, clipped at 0)",
           f"Open-loop pole (3.3) times speed, N = {load_factor}, m = {m_kg} kg, "
           f"J = {j_kgm2} kg m^2, r = {r_m} m")
    return _save(fig, path)


def nyquist(path: Path, loops: list[tuple[str, Loop]], *, title: str) -> Path:
    """Figure 3.6: Nyquist curves of exact-delay loops (positive frequencies and mirror)."""
    w = np.concatenate([np.logspace(-2, 1, 400), np.linspace(10.0, 3000.0, 20000)])
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    for label, loop in loops:
        ell = loop(w)
        line, = ax.plot(ell.real, ell.imag, label=label)
        ax.plot(ell.real, -ell.imag, color=line.get_color(), lw=0.6, ls=":")
    ax.plot([-1], [0], "r+", ms=12, mew=2)
    ax.set_xlim(-4, 2)
    ax.set_ylim(-4, 4)
    _label(ax, "Re L(jw)", "Im L(jw)", title)
    return _save(fig, path)


def _bode_figure(path: Path, w: np.ndarray, responses: list[tuple[str, np.ndarray]], *,
                 title: str, magnitude_label: str, phase_label: str,
                 reference_lines: tuple[float, float] | None = None) -> Path:
    """Magnitude (dB) and unwrapped phase (deg) of frequency responses over ``w`` (rad/s).

    ``reference_lines`` draws a 0 dB and a phase line (e.g. ``(0.0, -180.0)``).
    """
    fig, (am, ap) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    for label, resp in responses:
        am.semilogx(w, 20 * np.log10(np.abs(resp)), label=label)
        ap.semilogx(w, np.degrees(np.unwrap(np.angle(resp))), label=label)
    if reference_lines is not None:
        am.axhline(reference_lines[0], color="k", lw=0.6)
        ap.axhline(reference_lines[1], color="k", lw=0.6)
    am.set_ylabel(magnitude_label)
    ap.set_ylabel(phase_label)
    ap.set_xlabel("omega [rad/s]")
    am.set_title(title, fontsize=9)
    for a in (am, ap):
        a.grid(True, which="both")
    am.legend(fontsize=8)
    return _save(fig, path)


def bode(path: Path, loops: list[tuple[str, Loop]], *, title: str) -> Path:
    """Figures 3.7/3.8: magnitude (dB) and phase (deg) of exact-delay loops."""
    w = np.logspace(-1, 3.0, 2000)
    return _bode_figure(path, w, [(label, loop(w)) for label, loop in loops], title=title,
                        magnitude_label="|L| [dB]", phase_label="phase L [deg]",
                        reference_lines=(0.0, -180.0))


def bode_ss(path: Path, systems: list[tuple[str, ct.StateSpace]], *, title: str,
            unit: str) -> Path:
    """Figure 3.14: Bode diagrams of rational systems (no delay)."""
    w = np.logspace(-1, 3.5, 800)
    return _bode_figure(path, w, [(label, np.squeeze(sys(1j * w))) for label, sys in systems],
                        title=title, magnitude_label=f"|G| [dB {unit}]",
                        phase_label="phase [deg]")
