"""The design-analysis figures, element by element: the Bode phase on the textbook branch
with its -180 deg line, crossover and margin markers from python-control agreeing with
the analysis' own crossover search; the Nyquist plot with equal axes, direction arrows
and P; mathtext titles; no bandwidth for an unstable loop and an aligned table."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from brakesim.analysis import figures, format_table, load_design, run_analysis
from brakesim.analysis.loop import analyse_loop, speed_loop

SHIPPED = Path(__file__).resolve().parents[1] / "scenarios" / "designs" / "seed_example_3_17.yaml"


@pytest.fixture(scope="module")
def captured(tmp_path_factory):
    """Every figure run_analysis draws on the shipped design, by file name, and its result."""
    figs: dict[str, object] = {}
    original = figures._save

    def keep(fig, path):
        figs[Path(path).name] = fig
        fig.savefig(path, dpi=40)
        return path

    figures._save = keep
    try:
        result = run_analysis(SHIPPED, tmp_path_factory.mktemp("analysis"))
    finally:
        figures._save = original
    yield figs, result
    for fig in figs.values():
        plt.close(fig)


def test_bode_phase_branch_crossovers_and_margins(captured):
    """fig 3.7 (the unstable plant, v = 10..40 m/s): per loop a gain-crossover dot at 0 dB
    whose frequency is the analysis' own crossover (brentq on |L| = 1, loop.py) to 1e-3
    relative; its phase on the drawn curve lies in (-360, 0] and is -180 + PM, with PM the
    analysis' phase margin to 0.2 deg; a -180 deg line is drawn; the legend names PM."""
    figs, result = captured
    d = load_design(SHIPPED)
    fig = figs["fig3_7_bode_unstable.png"]
    am, ap = fig.axes[:2]
    assert any(np.allclose(ln.get_ydata(), -180.0) for ln in ap.lines if len(ln.get_ydata()) == 2)
    dots_m = [ln for ln in am.lines if ln.get_marker() == "o" and len(ln.get_xdata()) == 1]
    dots_p = [ln for ln in ap.lines if ln.get_marker() == "o" and len(ln.get_xdata()) == 1]
    assert len(dots_m) == len(dots_p) == len(d.bode_unstable_speeds)
    for v, dot_m, dot_p in zip(d.bode_unstable_speeds, dots_m, dots_p, strict=True):
        rep = analyse_loop(speed_loop(v, controller=d.controller, actuator=d.actuator,
                                      rho_v=d.rho_v, gamma_v=d.gamma_v), v)
        assert dot_m.get_ydata()[0] == 0.0
        assert dot_m.get_xdata()[0] == pytest.approx(rep.crossover_rad_s, rel=1e-3)
        phase = dot_p.get_ydata()[0]
        assert -360.0 < phase <= 0.0
        assert phase + 180.0 == pytest.approx(rep.phase_margin_deg, abs=0.2)
    labels = am.get_legend_handles_labels()[1]
    assert all("PM" in lab for lab in labels[:len(d.bode_unstable_speeds)])
    assert ap.get_ylabel() == r"$\angle L(j\omega)$ [deg]"
    assert ap.get_ylim()[0] >= figures.PHASE_FLOOR_DEG


def test_nyquist_equal_axes_arrows_and_p(captured):
    """fig 3.6: equal aspect; at least three arrows per loop; each legend entry names
    P = 1 (the plant's pole at -gamma_v/v = +6 rad/s, the only one in the right half
    plane) and Z; the note states P; the critical point is drawn."""
    figs, result = captured
    ax = figs["fig3_6_nyquist.png"].axes[0]
    assert ax.get_aspect() == 1.0
    cases = result["nyquist_example"]["cases"]
    arrows = [a for a in ax.texts if getattr(a, "arrow_patch", None) is not None]
    assert len(arrows) >= 3 * len(cases)
    labels = ax.get_legend_handles_labels()[1]
    for case, label in zip(cases, labels, strict=False):
        assert f"$P$ = 1, $Z$ = {case['closed_loop_rhp_poles']}" in label
    assert "$-1$" in labels
    assert any("open-loop RHP poles $P$ = 1" in t.get_text() for t in ax.texts)


def test_titles_are_mathtext(captured):
    """No raw TeX outside $...$ in any title: braces and backslashes only inside math."""
    figs, _ = captured
    for name, fig in figs.items():
        for ax in fig.axes:
            title = ax.get_title()
            outside = "".join(title.split("$")[0::2])
            assert "{" not in outside and "\\" not in outside and "_" not in outside, (name, title)
    assert figs["fig3_14a_relative_slip.png"].axes[0].get_title().startswith(
        r"$G_{\omega_f - \omega_r}$")


def test_unstable_loop_has_no_bandwidth_and_the_table_is_aligned(captured):
    """v = 2 m/s is unstable on the shipped design: its bandwidth and |T| peak are None in
    the result and '-' in the table; every speed row has the header's width."""
    _, result = captured
    two = next(s for s in result["speeds"] if s["v_mps"] == 2)
    assert not two["stable"] and two["bandwidth_hz"] is None and two["t_peak"] is None
    assert all(s["bandwidth_hz"] > 0 for s in result["speeds"] if s["stable"])
    lines = format_table(result).splitlines()
    header = lines[1]
    rows = lines[2:2 + len(result["speeds"])]
    assert all(len(r) == len(header) for r in rows), rows
    cells = rows[0].split()
    assert cells[:2] == ["2", "NO"] and cells[-2:] == ["-", "-"]


def test_textbook_phase_branch():
    """An integrator times exp(-j w 0.01): phase -90 - 0.573 w deg; with the reference at
    w = 300 rad/s (-261.9 deg) the curve is left as it is; a curve starting at +270 deg is
    moved down one turn; without a reference the first value lands in (-180, 180]."""
    w = np.logspace(-1, 3, 200)
    resp = np.exp(-1j * (math.pi / 2 + 0.01 * w))
    exact = -90.0 - np.degrees(0.01 * w)
    np.testing.assert_allclose(figures.textbook_phase_deg(resp, w, 300.0), exact, atol=1e-9)
    up = resp * np.exp(1j * 2 * math.pi)  # the same response, unwrap starts elsewhere
    np.testing.assert_allclose(figures.textbook_phase_deg(up, w, 300.0), exact, atol=1e-9)
    first = figures.textbook_phase_deg(-resp, w, None)[0]
    assert -180.0 < first <= 180.0


def test_across_speed_figure(captured):
    """across_speed.png of the shipped design: four panels on a log speed axis; the
    bandwidth curve is the result's (NaN, a gap, where the loop is unstable) over the
    shaded 1-10 Hz band; the K(v) curve is the result's gain per speed, with a shaded band
    of stable gains whose edges enclose it where the loop is stable (the axis shows both);
    the crossover is drawn only where the loop is stable; v_on and the critical speed are
    vertical lines on every panel."""
    figs, result = captured
    fig = figs["across_speed.png"]
    ab, ap, ag, ak = fig.axes[:4]
    (op,) = result["across_speed"]["operating_points"]
    rows = op["per_speed"]
    v = [r["v_mps"] for r in rows]
    assert all(ax.get_xscale() == "log" for ax in (ab, ap, ag, ak))
    bw = next(ln for ln in ab.lines if ln.get_label() == "design plant: bandwidth")
    np.testing.assert_allclose(bw.get_xdata(), v)
    expected = [np.nan if r["bandwidth_hz"] is None else r["bandwidth_hz"] for r in rows]
    np.testing.assert_allclose(bw.get_ydata(), expected)
    assert any(not r["stable"] for r in rows) and any(r["stable"] for r in rows)
    spans = [p for p in ab.patches if p.get_label().startswith("required")]
    assert spans and spans[0].get_label() == "required 1-10 Hz"
    kline = next(ln for ln in ak.lines if ln.get_label() == "controller: K(v)")
    np.testing.assert_allclose(kline.get_ydata(), [r["gain"] for r in rows])
    assert any(c.get_label() == "design plant: stable gains" for c in ak.collections)
    lo, hi = ak.get_ylim()
    assert lo < min(r["gain"] for r in rows) and hi > max(r["gain"] for r in rows) and lo > 0
    # the band's edges, where the loop is stable, enclose K(v)
    edges = [ln for ln in ak.lines if len(ln.get_xdata()) == len(rows)
             and ln.get_label().startswith("_")]
    assert len(edges) >= 2
    for i, r in enumerate(rows):
        if r["stable"] and len(r["stable_gains"]) == 1:
            assert edges[0].get_ydata()[i] < r["gain"] < edges[1].get_ydata()[i]
    bw_cross = next(ln for ln in ab.lines if ln.get_label() == "design plant: crossover")
    assert all(np.isnan(y) == (not r["stable"]) for y, r in zip(bw_cross.get_ydata(), rows,
                                                               strict=True))
    crit, v_on = op["critical_speed_mps"], result["critical_speed"]["v_on_mps"]
    for ax in (ab, ap, ag, ak):
        xs = [ln.get_xdata()[0] for ln in ax.lines if len(ln.get_xdata()) == 2
              and ln.get_xdata()[0] == ln.get_xdata()[1]]
        assert any(x == pytest.approx(crit) for x in xs)
        assert any(x == pytest.approx(v_on) for x in xs)
