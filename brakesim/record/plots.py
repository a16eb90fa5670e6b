"""PNG plots of a stop (matplotlib, Agg backend).

``plots.png``: vehicle speed and wheel speeds ``omega r``; per wheel, the slip (solid)
with its set-point (dotted, slip controllers only) and the activation signal (dashed,
right axis), and the brake torque demanded, applied and asked by the driver. A result with a
speed estimate (``Result.estimate``) gets a row below the speed panel: the estimated against
the true longitudinal speed (``vx``), with the windows where a wheel's torque is capped to
re-anchor the estimate shaded in that wheel's colour, and the estimate's error
``v_est - v`` in m/s with, on a second axis, in % of ``v`` where ``v > 5`` m/s.
``forces.png``: vertical load per wheel (load transfer), longitudinal force per wheel,
used friction ``|fx|/fz`` against the peak mu under each wheel, and the deceleration.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from brakesim.record.rerun_writer import slip_setpoint_is_slip, wheel_colour  # noqa: E402

__all__ = ["speed_and_control_figure", "write_plots"]

_DPI = 100
ERROR_PCT_ABOVE_MPS = 5.0  # the relative error is drawn where the true speed exceeds it


def _rgb(name: str, k: int) -> tuple[float, float, float]:
    return tuple(c / 255 for c in wheel_colour(name, k))  # type: ignore[return-value]


def _titled(ax: Any, ylabel: str, title: str) -> None:
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)


def _anchoring(ax: Any, t: np.ndarray, estimate: Any, wheels: tuple[str, ...],
               label: bool) -> None:
    """Shade, in the wheel's colour, where a wheel's torque cap is below 1."""
    for k, w in enumerate(wheels):
        capped = np.asarray(estimate.torque_cap[w], dtype=float) < 1.0
        if capped.any():
            ax.fill_between(t, 0, 1, where=capped, transform=ax.get_xaxis_transform(),
                            color=_rgb(w, k), alpha=0.18, lw=0,
                            label=f"re-anchoring on {w}" if label else None)


def _estimate_row(fig: Any, grid: Any, share: Any, result: Any, t: np.ndarray) -> None:
    """Estimated vs true speed with the re-anchoring windows, and the estimate's error."""
    e = result.estimate
    wheels = tuple(result.wheels)
    v = np.asarray(result.vx_mps, dtype=float)
    v_est = np.asarray(e.vehicle_speed_mps, dtype=float)
    ax = fig.add_subplot(grid[1, 0], sharex=share)
    ax.plot(t, v, color="black", lw=2, label="true $v_x$")
    ax.plot(t, v_est, color="tab:red", lw=1, label=f"estimate ({e.speed_source})")
    _anchoring(ax, t, e, wheels, label=True)
    _titled(ax, "speed [m/s]", "vehicle speed estimate and true speed")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)

    ax_e = fig.add_subplot(grid[1, 1], sharex=share)
    error = v_est - v
    fast = v > ERROR_PCT_ABOVE_MPS
    error_pct = np.where(fast, 100.0 * error / np.where(fast, v, 1.0), np.nan)
    lines = ax_e.plot(t, error, color="tab:red", lw=1, label="$v_{est} - v$ [m/s]")
    ax_e.axhline(0.0, color="0.5", lw=0.8)
    lo, hi = ax_e.get_ylim()
    ax_e.set_ylim(lo, hi + 0.4 * (hi - lo))  # room for the legend above the lines
    ax_p = ax_e.twinx()
    lines += ax_p.plot(t, error_pct, color="tab:purple", lw=0.8, ls="--",
                       label=f"[% of $v$], $v$ > {ERROR_PCT_ABOVE_MPS:g} m/s")
    ax_p.set_ylabel("error [% of v]")
    _align_zero(ax_e, ax_p)
    _anchoring(ax_e, t, e, wheels, label=False)
    _titled(ax_e, "error [m/s]", "speed estimate error $v_{est} - v$")
    ax_p.legend(lines, [ln.get_label() for ln in lines], loc="upper right", fontsize=8)
    ax_e.grid(alpha=0.3)


def _align_zero(a: Any, b: Any) -> None:
    """Limits of ``b`` scaled so that its zero sits at the height of ``a``'s."""
    lo, hi = a.get_ylim()
    blo, bhi = b.get_ylim()
    if not (lo < 0 < hi):
        return
    f = -lo / (hi - lo)  # where zero sits on a, 0..1
    scale = max(-blo / f if blo < 0 else 0.0, bhi / (1 - f) if bhi > 0 else 0.0)
    if scale > 0:
        b.set_ylim(-f * scale, (1 - f) * scale)


def speed_and_control_figure(result: Any, scenario_name: str) -> Any:
    """The figure of ``plots.png`` (a matplotlib Figure; close it when done)."""
    wheels = tuple(result.wheels)
    t = np.asarray(result.time_s, dtype=float)
    radius = float((getattr(result, "geometry", {}) or {}).get("wheel_radius_m", np.nan))
    control = getattr(result, "control", None) or {}
    first = 2 if getattr(result, "estimate", None) is not None else 1  # the first wheel row
    rows = first + len(wheels)
    height = 2.6 * rows + 0.8
    fig = plt.figure(figsize=(13, height), dpi=_DPI)
    grid = fig.add_gridspec(rows, 2, left=0.06, right=0.95, wspace=0.22, hspace=0.42,
                            top=1 - 0.75 / height, bottom=0.5 / height)
    fig.suptitle(f"{scenario_name}: {result.model}, dt {result.dt_s * 1e3:g} ms, "
                 f"status {getattr(result, 'status', 'ok')}", fontsize=12)

    ax = fig.add_subplot(grid[0, :])
    ax.plot(t, np.hypot(result.vx_mps, result.vy_mps), color="black", lw=2, label="vehicle")
    for k, w in enumerate(wheels):
        ax.plot(t, np.asarray(result.wheels[w].omega_radps) * radius, color=_rgb(w, k), lw=1,
                label=f"wheel {w} ($\\omega r$)")
    _titled(ax, "speed [m/s]", "vehicle speed and wheel speeds")
    ax.legend(loc="upper right", ncol=min(len(wheels) + 1, 5), fontsize=8)
    ax.grid(alpha=0.3)
    share = ax
    if first == 2:
        _estimate_row(fig, grid, share, result, t)

    for k, w in enumerate(wheels):
        ws = result.wheels[w]
        colour = _rgb(w, k)
        ax_s = fig.add_subplot(grid[first + k, 0], sharex=share)
        lines = ax_s.plot(t, ws.slip, color=colour, lw=1.2, label=f"slip {w}")
        cs = control.get(w)
        if cs is not None:
            if slip_setpoint_is_slip(cs.kind):
                lines += ax_s.plot(t, cs.setpoint, color="0.3", lw=1, ls=":", label="set-point")
            ax_a = ax_s.twinx()
            lines += ax_a.plot(t, np.asarray(cs.active, dtype=float), color="0.45", lw=1,
                               ls="--", label="activation")
            ax_a.set_ylim(-0.05, 1.6)
            ax_a.set_yticks([0, 1])
            ax_a.set_ylabel("activation [-]")
        _titled(ax_s, "slip $\\lambda$ [-]",
                f"{w}: longitudinal slip" + (f" ({cs.kind})" if cs is not None else ""))
        top = ax_a if cs is not None else ax_s  # the legend above every line
        top.legend(lines, [ln.get_label() for ln in lines], loc="upper right", fontsize=8)
        ax_s.grid(alpha=0.3)

        ax_t = fig.add_subplot(grid[first + k, 1], sharex=share)
        ax_t.plot(t, ws.brake_torque_nm, color="tab:blue", lw=2, label="applied")
        ax_t.plot(t, ws.brake_torque_cmd_nm, color="tab:red", lw=0.8, label="demanded")
        ax_t.plot(t, ws.driver_torque_nm, color="0.4", lw=1, ls="--", label="driver")
        _titled(ax_t, "brake torque [N m]", f"{w}: brake torque")
        ax_t.legend(loc="upper right", fontsize=8)
        ax_t.grid(alpha=0.3)
        if k == len(wheels) - 1:
            ax_s.set_xlabel("time [s]")
            ax_t.set_xlabel("time [s]")
    return fig


def _forces(result: Any, scenario_name: str, path: Path) -> None:
    wheels = tuple(result.wheels)
    t = np.asarray(result.time_s, dtype=float)
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), dpi=_DPI, sharex=True)
    fig.subplots_adjust(left=0.07, right=0.98, top=0.92, bottom=0.07, wspace=0.18, hspace=0.2)
    fig.suptitle(f"{scenario_name}: tyre forces and loads", fontsize=12)
    ax_fz, ax_fx, ax_mu, ax_ax = axes.ravel()
    for k, w in enumerate(wheels):
        ws = result.wheels[w]
        colour = _rgb(w, k)
        ax_fz.plot(t, ws.fz_n, color=colour, lw=1.2, label=w)
        ax_fx.plot(t, ws.fx_n, color=colour, lw=1, label=w)
        used = (ws.fx_over_fz if hasattr(ws, "fx_over_fz")
                else np.abs(ws.fx_n) / np.maximum(ws.fz_n, 1e-6))
        ax_mu.plot(t, used, color=colour, lw=1, label=f"{w} used $|f_x|/f_z$")
        ax_mu.plot(t, ws.mu, color=colour, lw=1.5, ls="--", label=f"{w} peak $\\mu$")
    _titled(ax_fz, "vertical load $f_z$ [N]", "vertical load per wheel (load transfer)")
    _titled(ax_fx, "longitudinal force $f_x$ [N]", "longitudinal tyre force (braking < 0)")
    _titled(ax_mu, "friction [-]", "used friction and peak friction of the surface")
    ax_ax.plot(t, result.ax_mps2, color="black", lw=1, label="$a_x$")
    _titled(ax_ax, "forward acceleration [m/s$^2$]", "vehicle acceleration (braking < 0)")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=2 if ax is ax_mu else 1)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    fig.savefig(path)
    plt.close(fig)


def write_plots(result: Any, out_dir: str | os.PathLike, *, scenario_name: str) -> list[Path]:
    """Write ``plots.png`` and ``forces.png`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "plots.png", out / "forces.png"]
    try:
        speed_and_control_figure(result, scenario_name).savefig(paths[0])
        _forces(result, scenario_name, paths[1])
    finally:
        plt.close("all")  # no figure left open, even when saving fails
    return paths
