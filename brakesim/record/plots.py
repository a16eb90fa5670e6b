"""PNG plots of a stop (matplotlib, Agg backend).

``plots.png``: vehicle speed and wheel speeds ``omega r`` (wheels whose speeds agree to
within :data:`OVERLAP_MPS` at most samples share one legend entry, ``FL ~ FR``; right
wheels are dashed, so a wheel hidden under its twin still shows); for a run that steers,
is asymmetric (left and right wheels of an axle on different surfaces) or yaws by more
than :data:`YAW_THRESHOLD_RAD`, a vehicle-motion row:
heading (yaw) and road-wheel steering in degrees, and the lateral offset ``y``; per
wheel, the slip (solid) with its set-point (dotted, slip controllers only), the windows
where the closed loop is in authority shaded, the slip blank where the wheel moves
slower than :data:`SLIP_BELOW_MPS` (the slip of a wheel at rest is meaningless: -1 or
+1 by the slip's floor), and the brake torque demanded, applied and asked by the driver.
A result with a speed estimate (``Result.estimate``) gets a row below the speed panel:
the estimated against the true longitudinal speed (``vx``), with the windows where a
wheel's torque is capped to re-anchor the estimate shaded in that wheel's colour, and
the estimate's error ``v_est - v`` in m/s with, on a second axis, in % of ``v`` where
``v > 5`` m/s.
Every panel marks, with a vertical line labelled at its foot, the hand-over (where the
true speed falls through a controller's hand-over speed, ``hand-over 4.17 m/s``:
:func:`handover_marks`), and with one labelled at its head each change of surface under
the wheels (the new surface's name: :func:`surface_changes`); a wheel's panels mark its
own changes and its controller's hand-over, the others every wheel's, the wheels named
(``snow (FL, FR)``), changes closer than :data:`MARK_MERGE_SHARE` of the time axis under
one label.
``forces.png``: vertical load per wheel (load transfer), longitudinal force per wheel
with their sum against ``m a_x`` (equal: Newton's second law for the chassis, to the
drag the model has), used friction ``|fx|/fz`` against the peak mu under each wheel, and
the deceleration. The samples at rest are shaded: there the locked wheels' carcass
springs (:mod:`brakesim.contact`, the anchored spring below ``stick_speed``) keep the
deflection they had when the wheels stuck, less what the chassis' pitch rebound
released: the front tyres pull back and the rear ones forward, with a sum near zero
(the chassis is at rest). A physical preload, not a braking force. One legend above the panels
names the wheels, so no legend covers the data.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from brakesim.record.rerun_writer import slip_setpoint_is_slip, wheel_colour  # noqa: E402

__all__ = ["Mark", "forces_figure", "handover_marks", "needs_motion_panel", "overlap_groups",
           "speed_and_control_figure", "surface_changes", "write_plots"]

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


def _estimate_row(fig: Any, grid: Any, share: Any, result: Any, t: np.ndarray) -> list[Any]:
    """Estimated vs true speed with the re-anchoring windows, and the estimate's error;
    returns its two time axes."""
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
    return [ax, ax_e]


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


HANDOVER_COLOUR, SURFACE_COLOUR = "teal", "tab:brown"  # the vertical marks (purple is taken)
MARK_MERGE_SHARE = 0.02  # marks closer than this share of the time axis share one label
MARK_GID = "mark"  # the gid of the marks' lines and labels


@dataclass(frozen=True)
class Mark:
    """A vertical line on the time axes: a hand-over or a change of surface."""

    t_s: float
    kind: str  # "hand-over" or "surface"
    text: str  # "hand-over 4.17 m/s", or the new surface's name
    wheels: tuple[str, ...] = ()  # the wheels it concerns (those under a surface change)


def handover_marks(result: Any, wheels: tuple[str, ...] | None = None) -> list[Mark]:
    """Where the true speed (``Result.speed()``) falls through the hand-over speed of the
    controllers of ``wheels`` (default all; ``ControlSeries.handover_speed_mps``; none for a
    controller without one), interpolated between samples: one mark per crossing and
    speed, labelled ``hand-over 4.17 m/s``."""
    control = getattr(result, "control", None) or {}
    names = tuple(result.wheels) if wheels is None else wheels
    speeds = sorted({float(c.handover_speed_mps) for w, c in control.items()
                     if w in names and c.handover_speed_mps is not None}, reverse=True)
    t = np.asarray(result.time_s, dtype=float)
    v = np.hypot(np.asarray(result.vx_mps, float), np.asarray(result.vy_mps, float))
    marks = []
    for vh in speeds:
        for k in np.nonzero((v[:-1] > vh) & (v[1:] <= vh))[0]:
            f = (v[k] - vh) / (v[k] - v[k + 1])
            marks.append(Mark(float(t[k] + f * (t[k + 1] - t[k])), "hand-over",
                              f"hand-over {vh:.2f} m/s"))
    return sorted(marks, key=lambda m: m.t_s)


def surface_changes(result: Any, wheels: tuple[str, ...] | None = None) -> list[Mark]:
    """Each change of surface under ``wheels`` (default all): the time of the first sample
    with a new ``WheelSeries.surface_index``, labelled with the name it has in
    ``Result.surfaces``; wheels that change to the same surface at the same sample share
    one mark."""
    t = np.asarray(result.time_s, dtype=float)
    names = tuple(result.wheels) if wheels is None else wheels
    found: dict[tuple[int, int], list[str]] = {}
    for w in names:
        index = np.asarray(result.wheels[w].surface_index)
        for k in np.nonzero(index[1:] != index[:-1])[0] + 1:
            found.setdefault((int(k), int(index[k])), []).append(w)
    surfaces = tuple(getattr(result, "surfaces", ()) or ())
    return [Mark(float(t[k]), "surface",
                 surfaces[s] if 0 <= s < len(surfaces) else f"surface {s}", tuple(ws))
            for (k, s), ws in sorted(found.items())]


def _mark_labels(marks: list[Mark], span_s: float, name_wheels: bool) -> list[tuple[float, str]]:
    """``(time, label)`` per group of marks of one kind closer than
    :data:`MARK_MERGE_SHARE` of ``span_s`` to the one before: the group's first time, its
    texts joined (a surface named once, its wheels in brackets when ``name_wheels``)."""
    groups: list[list[Mark]] = []
    for m in marks:
        if groups and m.t_s - groups[-1][-1].t_s < MARK_MERGE_SHARE * span_s:
            groups[-1].append(m)
        else:
            groups.append([m])
    out = []
    for g in groups:
        texts = list(dict.fromkeys(m.text for m in g))
        if name_wheels and g[0].kind == "surface":
            if len(texts) == 1:
                label = f"{texts[0]} ({'; '.join(', '.join(m.wheels) for m in g)})"
            else:
                label = "; ".join(f"{m.text} ({', '.join(m.wheels)})" for m in g)
        else:
            label = "; ".join(texts)
        out.append((g[0].t_s, label))
    return out


def _draw_marks(ax: Any, marks: list[Mark], t: np.ndarray, name_wheels: bool) -> None:
    """The marks as vertical lines across ``ax``: hand-overs labelled at the foot, surface
    changes at the head, each label left of its line."""
    span = float(t[-1] - t[0]) if len(t) > 1 else 1.0
    for kind, colour, ls, y, va in (("surface", SURFACE_COLOUR, "-.", 0.97, "top"),
                                    ("hand-over", HANDOVER_COLOUR, "--", 0.03, "bottom")):
        these = [m for m in marks if m.kind == kind]
        for m in these:
            ax.axvline(m.t_s, color=colour, ls=ls, lw=1.0, alpha=0.9, gid=MARK_GID)
        for x, label in _mark_labels(these, span, name_wheels):
            ax.text(x, y, label, transform=ax.get_xaxis_transform(), rotation=90,
                    ha="right", va=va, fontsize=8, color=colour, gid=MARK_GID,
                    bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.7,
                          "pad": 1.0})


SLIP_BELOW_MPS = 1.0  # the slip is not drawn where the wheel moves slower [m/s]
OVERLAP_MPS = 0.05  # wheel speeds closer than this ... [m/s]
OVERLAP_SHARE = 0.9  # ... at this share of the samples or more share a legend entry
YAW_THRESHOLD_RAD = 0.5 * np.pi / 180  # a larger yaw gets the vehicle-motion row
REST_BELOW_MPS = 0.05  # forces.png shades the samples slower than this [m/s]
_DASHES = ("-", (0, (5, 3)))  # left (and centre) wheels, right wheels


def overlap_groups(series: dict[str, np.ndarray], tol: float,
                   share: float = OVERLAP_SHARE) -> list[list[str]]:
    """The names of ``series`` grouped so that each group's series lie within ``tol`` of
    its first one at ``share`` of the samples or more, in the order given."""
    groups: list[list[str]] = []
    for name, values in series.items():
        for g in groups:
            diff = np.abs(np.asarray(values, float) - np.asarray(series[g[0]], float))
            if diff.size == 0 or np.mean(diff <= tol) >= share:
                g.append(name)
                break
        else:
            groups.append([name])
    return groups


def _positions(result: Any) -> dict[str, tuple[float, float]]:
    """Each wheel's ``(x, y)`` in the chassis frame [m], from the geometry, or from its
    name (F / R first: front / rear; L / R last: left / right) when it gives none."""
    given = (getattr(result, "geometry", {}) or {}).get("wheel_positions_m", {}) or {}
    out = {}
    for w in result.wheels:
        if w in given:
            out[w] = (float(given[w][0]), float(given[w][1]))
        else:
            x = 1.0 if w.startswith("F") else -1.0 if w.startswith("R") else 0.0
            y = 1.0 if len(w) > 1 and w.endswith("L") else (
                -1.0 if len(w) > 1 and w.endswith("R") else 0.0)
            out[w] = (x, y)
    return out


def _left_right(result: Any) -> tuple[list[str], list[str]]:
    """The wheels on the left (chassis y > 0) and on the right (y < 0)."""
    pos = _positions(result)
    return ([w for w, (_, y) in pos.items() if y > 1e-6],
            [w for w, (_, y) in pos.items() if y < -1e-6])


def needs_motion_panel(result: Any) -> bool:
    """Whether ``plots.png`` gets the vehicle-motion row: the driver or a wheel steers,
    a left wheel and the right wheel of its axle (the nearest in x) are on surfaces of
    different peak mu at the same time, or the heading changes by more than
    :data:`YAW_THRESHOLD_RAD`."""
    steer = [np.asarray(result.driver_steer_rad, float)]
    steer += [np.asarray(ws.steer_rad, float) for ws in result.wheels.values()]
    if any(np.nanmax(np.abs(s), initial=0.0) > 1e-4 for s in steer):
        return True
    pos = _positions(result)
    left, right = _left_right(result)
    for w in left if right else ():
        twin = min(right, key=lambda r: abs(pos[r][0] - pos[w][0]))
        if np.any(np.abs(np.asarray(result.wheels[w].mu, float)
                         - np.asarray(result.wheels[twin].mu, float)) > 1e-6):
            return True
    yaw = np.unwrap(np.asarray(result.yaw_rad, float))
    return yaw.size > 0 and float(np.nanmax(np.abs(yaw - yaw[0]))) > YAW_THRESHOLD_RAD


def _speed_panel(ax: Any, result: Any, t: np.ndarray) -> None:
    """Vehicle speed and each wheel's omega r: right wheels dashed, so a right wheel on
    top of its left twin leaves both visible; wheels that overlap named together."""
    radius = float((getattr(result, "geometry", {}) or {}).get("wheel_radius_m", np.nan))
    ax.plot(t, np.hypot(result.vx_mps, result.vy_mps), color="black", lw=2, label="vehicle")
    wheels = tuple(result.wheels)
    speeds = {w: np.asarray(result.wheels[w].omega_radps) * radius for w in wheels}
    right = set(_left_right(result)[1])
    for group in overlap_groups(speeds, OVERLAP_MPS):
        for j, w in enumerate(group):
            label = (f"wheel {' ~ '.join(group)} ($\\omega r$, overlapping)" if len(group) > 1
                     else f"wheel {w} ($\\omega r$)")
            ax.plot(t, speeds[w], color=_rgb(w, wheels.index(w)), lw=1.2,
                    ls=_DASHES[1] if w in right else _DASHES[0],
                    label=label if j == 0 else f"_{w}")
    _titled(ax, "speed [m/s]", "vehicle speed and wheel speeds")
    ax.legend(loc="upper right", ncol=min(len(wheels) + 1, 5), fontsize=8)
    ax.grid(alpha=0.3)


def _motion_row(fig: Any, grid: Any, row: int, share: Any, result: Any,
                t: np.ndarray) -> list[Any]:
    """Heading and steering [deg]; lateral offset y [m]; returns the two axes."""
    ax = fig.add_subplot(grid[row, 0], sharex=share)
    yaw = np.unwrap(np.asarray(result.yaw_rad, float))
    ax.plot(t, np.degrees(yaw), color="black", lw=1.5, label="heading (yaw)")
    ax.plot(t, np.degrees(np.asarray(result.driver_steer_rad, float)), color="tab:purple",
            lw=1, ls="--", label="road-wheel steering")
    _titled(ax, "angle [deg]", "vehicle motion: heading and steering (left > 0)")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    ax_y = fig.add_subplot(grid[row, 1], sharex=share)
    ax_y.plot(t, np.asarray(result.y_m, float), color="black", lw=1.5, label="lateral offset y")
    _titled(ax_y, "lateral offset y [m]", "vehicle motion: lateral offset (left > 0)")
    ax_y.legend(loc="upper left", fontsize=8)
    ax_y.grid(alpha=0.3)
    return [ax, ax_y]


def _active_windows(ax: Any, t: np.ndarray, active: np.ndarray) -> None:
    """Shade where the closed loop is in authority (activation 1)."""
    on = np.asarray(active, dtype=bool)
    if on.any():
        ax.fill_between(t, 0, 1, where=on, transform=ax.get_xaxis_transform(),
                        color="0.6", alpha=0.2, lw=0, step="mid",
                        label="closed loop (activation = 1)")


def _slip_panel(ax: Any, ws: Any, cs: Any, w: str, colour: Any, t: np.ndarray) -> None:
    """A wheel's slip (blank below SLIP_BELOW_MPS), set-point and closed-loop windows."""
    slow = np.abs(np.asarray(ws.speed_mps, float)) < SLIP_BELOW_MPS
    slip = np.where(slow, np.nan, np.asarray(ws.slip, float))
    ax.plot(t, slip, color=colour, lw=1.2, label=f"slip {w} (v > {SLIP_BELOW_MPS:g} m/s)")
    if cs is not None:
        if slip_setpoint_is_slip(cs.kind):
            ax.plot(t, cs.setpoint, color="0.3", lw=1, ls=":", label="set-point")
        _active_windows(ax, t, cs.active)
    _titled(ax, "slip $\\lambda$ [-]",
            f"{w}: longitudinal slip" + (f" ({cs.kind})" if cs is not None else ""))
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)


def speed_and_control_figure(result: Any, scenario_name: str) -> Any:
    """The figure of ``plots.png`` (a matplotlib Figure; close it when done)."""
    wheels = tuple(result.wheels)
    t = np.asarray(result.time_s, dtype=float)
    control = getattr(result, "control", None) or {}
    estimate = getattr(result, "estimate", None) is not None
    motion = needs_motion_panel(result)
    first = 1 + int(estimate) + int(motion)  # the first wheel row
    rows = first + len(wheels)
    height = 2.6 * rows + 0.8
    fig = plt.figure(figsize=(13, height), dpi=_DPI)
    grid = fig.add_gridspec(rows, 2, left=0.06, right=0.95, wspace=0.22, hspace=0.42,
                            top=1 - 0.75 / height, bottom=0.5 / height)
    fig.suptitle(f"{scenario_name}: {result.model}, dt {result.dt_s * 1e3:g} ms, "
                 f"status {getattr(result, 'status', 'ok')}", fontsize=12)
    share = fig.add_subplot(grid[0, :])
    _speed_panel(share, result, t)
    car_axes = [share]
    if estimate:
        car_axes += _estimate_row(fig, grid, share, result, t)
    if motion:
        car_axes += _motion_row(fig, grid, 1 + int(estimate), share, result, t)
    car_marks = handover_marks(result) + surface_changes(result)
    for ax in car_axes:
        _draw_marks(ax, car_marks, t, name_wheels=len(wheels) > 1)
    for k, w in enumerate(wheels):
        ws = result.wheels[w]
        ax_s = fig.add_subplot(grid[first + k, 0], sharex=share)
        _slip_panel(ax_s, ws, control.get(w), w, _rgb(w, k), t)
        ax_t = fig.add_subplot(grid[first + k, 1], sharex=share)
        ax_t.plot(t, ws.brake_torque_nm, color="tab:blue", lw=2, label="applied")
        ax_t.plot(t, ws.brake_torque_cmd_nm, color="tab:red", lw=0.8, label="demanded")
        ax_t.plot(t, ws.driver_torque_nm, color="0.4", lw=1, ls="--", label="driver")
        _titled(ax_t, "brake torque [N m]", f"{w}: brake torque")
        ax_t.legend(loc="upper right", fontsize=8)
        ax_t.grid(alpha=0.3)
        marks = handover_marks(result, (w,)) + surface_changes(result, (w,))
        for ax in (ax_s, ax_t):
            _draw_marks(ax, marks, t, name_wheels=False)
        if k == len(wheels) - 1:
            ax_s.set_xlabel("time [s]")
            ax_t.set_xlabel("time [s]")
    return fig


def _rest_shading(ax: Any, t: np.ndarray, at_rest: np.ndarray, label: str | None) -> None:
    if at_rest.any():
        ax.fill_between(t, 0, 1, where=at_rest, transform=ax.get_xaxis_transform(),
                        color="0.85", alpha=0.6, lw=0, step="mid", label=label)


def forces_figure(result: Any, scenario_name: str) -> Any:
    """The figure of ``forces.png`` (a matplotlib Figure; close it when done)."""
    wheels = tuple(result.wheels)
    t = np.asarray(result.time_s, dtype=float)
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), dpi=_DPI, sharex=True)
    fig.subplots_adjust(left=0.07, right=0.98, top=0.86, bottom=0.07, wspace=0.18, hspace=0.22)
    fig.suptitle(f"{scenario_name}: tyre forces and loads", fontsize=12, y=0.985)
    ax_fz, ax_fx, ax_mu, ax_ax = axes.ravel()
    at_rest = np.hypot(result.vx_mps, result.vy_mps) < REST_BELOW_MPS
    for ax in axes.ravel():
        _rest_shading(ax, t, at_rest, f"at rest (v < {REST_BELOW_MPS:g} m/s): tyre preload"
                      if ax is ax_fx else None)
    total = np.zeros_like(t)
    for k, w in enumerate(wheels):
        ws = result.wheels[w]
        colour = _rgb(w, k)
        ax_fz.plot(t, ws.fz_n, color=colour, lw=1.2, label=w)
        ax_fx.plot(t, ws.fx_n, color=colour, lw=1)
        total = total + np.asarray(ws.fx_n, float)
        ax_mu.plot(t, ws.fx_over_fz, color=colour, lw=1)
        ax_mu.plot(t, ws.mu, color=colour, lw=1.5, ls="--")
    ax_fx.plot(t, total, color="black", lw=1.5, label="sum of $f_x$")
    mass = (getattr(result, "geometry", {}) or {}).get("mass_kg")
    if mass:
        ax_fx.plot(t, float(mass) * np.asarray(result.ax_mps2, float), color="0.5", lw=1,
                   ls=":", label="$m\\,a_x$")
    _titled(ax_fz, "vertical load $f_z$ [N]", "vertical load per wheel (load transfer)")
    _titled(ax_fx, "longitudinal force $f_x$ [N]",
            "longitudinal tyre force (braking < 0); at rest the locked wheels' carcass\n"
            "springs keep a preload, front against rear: the sum is $m\\,a_x$ ~ 0")
    _titled(ax_mu, "friction [-]", "used friction $|f_x|/f_z$ (solid) and peak $\\mu$ of "
            "the surface (dashed)")
    ax_ax.plot(t, result.ax_mps2, color="black", lw=1, label="$a_x$")
    _titled(ax_ax, "forward acceleration [m/s$^2$]", "vehicle acceleration (braking < 0)")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    handles, labels = ax_fz.get_legend_handles_labels()
    h2, l2 = ax_fx.get_legend_handles_labels()
    fig.legend(handles + h2, labels + l2, loc="upper center", ncol=len(labels) + len(l2),
               fontsize=9, bbox_to_anchor=(0.5, 0.955), frameon=False)
    return fig


def write_plots(result: Any, out_dir: str | os.PathLike, *, scenario_name: str) -> list[Path]:
    """Write ``plots.png`` and ``forces.png`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "plots.png", out / "forces.png"]
    try:
        speed_and_control_figure(result, scenario_name).savefig(paths[0])
        forces_figure(result, scenario_name).savefig(paths[1])
    finally:
        plt.close("all")  # no figure left open, even when saving fails
    return paths
