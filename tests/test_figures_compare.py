"""compare.png shows, for each controller, the wheel the table names (its worst by max
slip) with the slip set-point; compare.json's floats are rounded."""

from __future__ import annotations

import json
import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from brakesim.compare import _run_one, compare, compare_figure, rounded
from brakesim.scenario import find_scenario

SHORT = ["sim.duration_s=1.2", "sim.expect_stop=false"]  # through the first slip peak


@pytest.fixture(scope="module")
def group():
    path = find_scenario("dry_100kmh")
    return [_run_one(path, kind, SHORT) for kind in ("none", "slip_pid")]


def test_slip_panel_shows_the_tables_wheel_and_the_set_point(group):
    """Each controller's slip line is labelled with the row's max_slip_wheel, which is
    the wheel with the largest per-wheel max slip of the row (from the per-wheel KPIs),
    whichever wheel that is. The slip controller's
    set-point is drawn (its values are the controller's set-point series), and the
    plotted slip is the worst wheel's, blank below 1 m/s."""
    fig = compare_figure([group])
    ax = next(a for a in fig.axes if "slip of the worst wheel" in a.get_title())
    labels = ax.get_legend_handles_labels()[1]
    for row, _ in group:
        worst = max(row["wheels"], key=lambda w: row["wheels"][w]["max_slip"])
        assert row["max_slip_wheel"] == worst
        assert f"{row['controller']}: {worst}" in labels
    row, res = group[1]
    assert "slip_pid: set-point" in labels
    line = next(ln for ln in ax.lines if ln.get_label() == "slip_pid: set-point")
    np.testing.assert_array_equal(line.get_ydata(), res.control[row["max_slip_wheel"]].setpoint)
    slip = next(ln for ln in ax.lines if ln.get_label() == f"slip_pid: {row['max_slip_wheel']}")
    ws = res.wheels[row["max_slip_wheel"]]
    fast = ws.speed_mps >= 1.0
    np.testing.assert_array_equal(slip.get_ydata()[fast], ws.slip[fast])
    assert np.isnan(slip.get_ydata()[~fast]).all()
    plt.close(fig)


def test_rounded_keeps_six_significant_digits():
    """Floats to 6 significant digits (relative change below 5e-6), nested; ints, strings,
    None and non-finite floats unchanged."""
    data = {"a": 39.0812345678, "b": [0.123456789, 7, "x", None, math.inf], "c": {"d": 1e-9 / 3}}
    out = rounded(data)
    assert out["a"] == 39.0812 and out["b"][0] == 0.123457
    assert out["b"][1:4] == [7, "x", None] and out["b"][4] == math.inf
    assert out["c"]["d"] == pytest.approx(1e-9 / 3, rel=5e-6)


def test_compare_json_floats_are_rounded(tmp_path):
    """Every float in compare.json, written by the quarter car compare, prints in at most
    6 significant digits."""
    compare([find_scenario("quarter_car_dry_100kmh")], ["slip_pid"], out_dir=tmp_path,
            overrides=SHORT)
    data = json.loads((tmp_path / "compare.json").read_text())
    floats = []

    def walk(x):
        if isinstance(x, float):
            floats.append(x)
        elif isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)

    walk(data)
    assert len(floats) > 5
    assert all(float(f"{x:.6g}") == x for x in floats)
    assert (tmp_path / "compare.png").stat().st_size > 10_000
