"""plots.png and forces.png, element by element (not pixels): the slip blank below
1 m/s, the closed-loop windows on the slip axis itself, overlapping wheels named in the
legend, the vehicle-motion row exactly where a run steers, is asymmetric or yaws, and a
forces figure whose legend sits outside the data with the sum of fx against m a_x."""

from __future__ import annotations

import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import pytest
from factories import make_result

from brakesim.record.plots import (
    MARK_GID,
    SLIP_BELOW_MPS,
    forces_figure,
    needs_motion_panel,
    speed_and_control_figure,
)

WHEELS = ("FL", "FR", "RL", "RR")
MOTION_TITLE = "vehicle motion: heading and steering (left > 0)"


def _stopped(n=600, dt_s=0.01):
    """A synthetic stop (25 m/s at 8 m/s^2: at rest from 3.125 s) whose wheels report a
    slip of -1 once at rest, as the slip's floor makes a real run's do."""
    r = make_result(n, WHEELS, with_control=True, dt_s=dt_s)
    wheels = {w: dataclasses.replace(ws, slip=np.where(ws.speed_mps < 1e-3, -1.0, ws.slip))
              for w, ws in r.wheels.items()}
    return dataclasses.replace(r, wheels=wheels)


def _ax(fig, title):
    return next(ax for ax in fig.axes if ax.get_title() == title)


def test_slip_is_blank_below_1_mps_and_the_axis_holds_the_band():
    """Samples where the wheel moves slower than 1 m/s are NaN in the slip line (checked
    against the wheel speed of the result); the axis then spans the tracking band
    (0 .. 0.13 in this result, limits within -0.05 .. 0.2), not the -1 at rest."""
    r = _stopped()
    fig = speed_and_control_figure(r, "t")
    ax = _ax(fig, "FL: longitudinal slip (slip_pid)")
    _, slip = ax.lines[0].get_data()
    slow = r.wheels["FL"].speed_mps < SLIP_BELOW_MPS
    assert slow.any() and np.isnan(slip[slow]).all() and np.isfinite(slip[~slow]).all()
    lo, hi = ax.get_ylim()
    assert -0.05 <= lo < 0.0 and 0.13 < hi <= 0.2
    assert ax.get_ylabel() == "slip $\\lambda$ [-]"
    plt.close(fig)


def test_activation_is_shaded_on_the_slip_axis_without_a_twin_axis():
    """No second y axis on a slip panel: the figure has the speed panel and two panels
    per wheel only; the closed-loop window is a legend entry next to slip and set-point,
    and the set-point line is the controller's."""
    r = _stopped()
    fig = speed_and_control_figure(r, "t")
    assert len(fig.axes) == 1 + 2 * len(WHEELS)
    ax = _ax(fig, "RL: longitudinal slip (slip_pid)")
    labels = ax.get_legend_handles_labels()[1]
    assert labels == [f"slip RL (v > {SLIP_BELOW_MPS:g} m/s)", "set-point",
                      "closed loop (activation = 1)"]
    np.testing.assert_array_equal(ax.lines[1].get_ydata(), r.control["RL"].setpoint)
    plt.close(fig)


def test_overlapping_wheels_share_a_legend_entry_and_right_wheels_are_dashed():
    """FR given FL's spin: the speed legend names them together (``FL ~ FR``), all four
    wheel lines are still drawn, the right ones dashed."""
    r = _stopped()
    wheels = dict(r.wheels)
    wheels["FR"] = dataclasses.replace(wheels["FR"], omega_radps=wheels["FL"].omega_radps)
    r = dataclasses.replace(r, wheels=wheels)
    fig = speed_and_control_figure(r, "t")
    ax = _ax(fig, "vehicle speed and wheel speeds")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["vehicle", "wheel FL ~ FR ($\\omega r$, overlapping)",
                      "wheel RL ($\\omega r$)", "wheel RR ($\\omega r$)"]
    data = [ln for ln in ax.lines if ln.get_gid() != MARK_GID]  # not the surface marks
    assert len(data) == 5
    styles = dict(zip(WHEELS, (ln.get_linestyle() for ln in data[1:]), strict=True))
    assert styles["FR"] == styles["RR"] == "--" and styles["RL"] == "-"
    plt.close(fig)


@pytest.mark.parametrize("change", ["none", "steer", "split", "yaw"])
def test_motion_row_exactly_where_the_run_steers_is_asymmetric_or_yaws(change):
    """The straight symmetric stop has no motion row; a 2 deg steer, the right wheels on
    ice (mu 0.1) while the left ones are on dry, or a 3 deg yaw each add it (a row of two
    panels: heading and steering in degrees, lateral offset in metres)."""
    r = make_result(300, WHEELS, with_control=True, dt_s=0.01)
    n = r.time_s.size
    if change == "steer":
        r = dataclasses.replace(r, driver_steer_rad=np.full(n, np.radians(2.0)))
    elif change == "split":
        wheels = {w: dataclasses.replace(ws, mu=np.full(n, 0.1)) if w.endswith("R") else ws
                  for w, ws in r.wheels.items()}
        r = dataclasses.replace(r, wheels=wheels)
    elif change == "yaw":
        r = dataclasses.replace(r, yaw_rad=np.linspace(0.0, np.radians(3.0), n))
    assert needs_motion_panel(r) is (change != "none")
    fig = speed_and_control_figure(r, "t")
    titles = [ax.get_title() for ax in fig.axes]
    assert (MOTION_TITLE in titles) is (change != "none")
    if change != "none":
        ax = _ax(fig, MOTION_TITLE)
        assert ax.get_ylabel() == "angle [deg]"
        yaw = ax.lines[0].get_ydata()
        np.testing.assert_allclose(yaw, np.degrees(r.yaw_rad), rtol=1e-12)
        assert "lateral offset y [m]" in [a.get_ylabel() for a in fig.axes]
        assert len(fig.axes) == 1 + 2 + 2 * len(WHEELS)
    plt.close(fig)


def test_forces_legend_outside_the_axes_and_sum_of_fx_is_m_ax():
    """No legend inside any panel; one figure legend above them naming the four wheels,
    the rest shading, the sum of fx and m a_x. The black line is the sum of the four fx
    (independent numpy sum, 1e-9 relative); m a_x uses the geometry's mass. The samples
    at rest are shaded (a PolyCollection in every panel)."""
    r = _stopped()
    fig = forces_figure(r, "t")
    assert all(ax.get_legend() is None for ax in fig.axes)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:4] == list(WHEELS)
    assert labels[4].startswith("at rest") and labels[5:] == ["sum of $f_x$", "$m\\,a_x$"]
    ax = next(a for a in fig.axes if a.get_ylabel() == "longitudinal force $f_x$ [N]")
    total = next(ln for ln in ax.lines if ln.get_label() == "sum of $f_x$").get_ydata()
    np.testing.assert_allclose(total, sum(ws.fx_n for ws in r.wheels.values()), rtol=1e-9)
    m_ax = next(ln for ln in ax.lines if ln.get_label() == "$m\\,a_x$").get_ydata()
    np.testing.assert_allclose(m_ax, 1500.0 * r.ax_mps2, rtol=1e-12)
    assert all(ax.collections for ax in fig.axes)  # the rest shading
    plt.close(fig)


@pytest.fixture(scope="module")
def short_runs():
    """1.5 s of three shipped scenarios (the braking and steering begin within 1 s)."""
    from brakesim.runner import run_scenario
    from brakesim.scenario import find_scenario, load_scenario

    out = {}
    for name in ("dry_100kmh", "split_mu", "braking_in_turn"):
        s = load_scenario(find_scenario(name), ["sim.duration_s=1.5", "sim.expect_stop=false"])
        out[name] = run_scenario(s, progress=False, outputs=False).result
    return out


@pytest.mark.parametrize(("name", "expected"),
                         [("dry_100kmh", False), ("split_mu", True), ("braking_in_turn", True)])
def test_motion_row_on_shipped_scenarios(short_runs, name, expected):
    """The straight dry stop gets no motion row; split-mu (surfaces differ left and right)
    and braking in a turn (steering) do."""
    fig = speed_and_control_figure(short_runs[name], name)
    assert (MOTION_TITLE in [ax.get_title() for ax in fig.axes]) is expected
    plt.close(fig)
