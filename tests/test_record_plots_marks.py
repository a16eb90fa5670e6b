"""plots.png marks the hand-over and every change of surface under the wheels on every
panel with a time axis (element by element, not pixels).

The stop: 1 ms samples, v = 25 - 8 t m/s, with a speed estimate and a steer (so that the
figure has its estimate and vehicle-motion rows too); FL, FR and RL hand over at 4.17 m/s,
RR's controller has no hand-over speed. FL and FR run onto wet asphalt at t = 1.00 s, RL
and RR at 1.04 s, RL back onto dry asphalt at 2.00 s. References: the hand-over where
25 - 8 t = 4.17, t = 2.60375 s (linear speed: the interpolation is exact, 1e-9 s); the
surface changes at the first sample on the new surface, as set (exactly).
"""

from __future__ import annotations

import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import pytest
from factories import make_result, with_estimate

from brakesim.record.plots import MARK_GID, handover_marks, speed_and_control_figure

WHEELS = ("FL", "FR", "RL", "RR")
N, DT = 3300, 0.001
T_HANDOVER_S = (25.0 - 4.17) / 8.0
CHANGES = {"FL": {1000: 1}, "FR": {1000: 1}, "RL": {1040: 1, 2000: 0}, "RR": {1040: 1}}


def _result():
    r = make_result(N, WHEELS, with_control=True, dt_s=DT)
    t = r.time_s
    wheels, control = {}, {}
    for w, ws in r.wheels.items():
        index = np.zeros(N, np.int64)
        for k, s in sorted(CHANGES[w].items()):
            index[k:] = s
        wheels[w] = dataclasses.replace(ws, surface_index=index)
        control[w] = dataclasses.replace(r.control[w],
                                         handover_speed_mps=None if w == "RR" else 4.17)
    r = dataclasses.replace(r, vx_mps=np.maximum(25.0 - 8.0 * t, 0.0), vy_mps=np.zeros(N),
                            wheels=wheels, control=control,
                            driver_steer_rad=np.full(N, np.radians(1.0)))
    return with_estimate(r, error_rel=0.01)


def _marks(ax):
    """``{x: colour}`` of the mark lines and the texts of the mark labels on ``ax``."""
    lines = {round(float(ln.get_xdata()[0]), 9): ln.get_color() for ln in ax.lines
             if ln.get_gid() == MARK_GID}
    return lines, [t.get_text() for t in ax.texts if t.get_gid() == MARK_GID]


@pytest.fixture(scope="module")
def figure():
    fig = speed_and_control_figure(_result(), "marks")
    yield fig
    plt.close(fig)


def test_every_car_panel_marks_the_hand_over_and_every_surface_change(figure):
    """The speed panel, both estimate panels and both vehicle-motion panels (every panel
    that is not a wheel's, the error's % axis being a twin of its panel) carry a line at
    the hand-over and at each of the three changes; the two changes 0.04 s apart (1.2 % of
    the 3.3 s axis) share one label naming the wheels of each."""
    wheel_titles = tuple(f"{w}:" for w in WHEELS)
    car = [ax for ax in figure.axes if ax.get_title() and not ax.get_title().startswith(
        wheel_titles)]
    assert len(car) == 5  # speed, estimate (2), vehicle motion (2)
    for ax in car:
        lines, texts = _marks(ax)
        assert sorted(lines) == pytest.approx([1.0, 1.04, 2.0, T_HANDOVER_S], abs=1e-9)
        assert sorted(texts) == ["dry_asphalt (RL)", "hand-over 4.17 m/s",
                                 "wet_asphalt (FL, FR; RL, RR)"]


@pytest.mark.parametrize(("wheel", "changes", "texts"), [
    ("FL", [1.0], ["wet_asphalt", "hand-over 4.17 m/s"]),
    ("RL", [1.04, 2.0], ["wet_asphalt", "dry_asphalt", "hand-over 4.17 m/s"]),
    ("RR", [1.04], ["wet_asphalt"]),  # its controller has no hand-over speed
])
def test_each_wheel_panel_marks_its_own_changes_and_hand_over(figure, wheel, changes, texts):
    """A wheel's slip and torque panels mark the changes under that wheel, labelled with
    the new surface alone, and its controller's hand-over."""
    axes = [ax for ax in figure.axes if ax.get_title().startswith(f"{wheel}:")]
    assert len(axes) == 2
    hand_over = [T_HANDOVER_S] if wheel != "RR" else []
    for ax in axes:
        lines, got = _marks(ax)
        assert sorted(lines) == pytest.approx(sorted(changes + hand_over), abs=1e-9)
        assert got == texts


def test_hand_over_is_where_the_true_speed_falls_through_it():
    """One mark per downward crossing: a speed that falls through 4.17 m/s at 2.60375 s,
    jumps back up to 10 m/s at 3.0 s (upwards: not a hand-over) and falls at 40 m/s^2
    again has two, the second at 3 + (10 - 4.17) / 40 = 3.14575 s (1e-9 s)."""
    r = _result()
    t = r.time_s
    v = np.where(t < 3.0, 25.0 - 8.0 * t, 10.0 - 40.0 * (t - 3.0))
    marks = handover_marks(dataclasses.replace(r, vx_mps=np.maximum(v, 0.0)))
    assert [m.t_s for m in marks] == pytest.approx([T_HANDOVER_S, 3.0 + (10.0 - 4.17) / 40.0],
                                                   abs=1e-9)
    assert {m.text for m in marks} == {"hand-over 4.17 m/s"}
