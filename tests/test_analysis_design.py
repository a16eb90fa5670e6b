"""Design files: loading with clear errors, and run_analysis on the shipped design."""

import json
from pathlib import Path

import numpy as np
import pytest

from brakesim.analysis import format_table, load_design, run_analysis
from brakesim.analysis.double_corner import (
    DoubleCorner,
    gain_bounds,
    loads,
    psi,
    relative_slip_gains,
)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "scenarios" / "designs" / "seed_example_3_17.yaml"


@pytest.fixture(scope="module")
def shipped_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("analysis")
    return out, run_analysis(SHIPPED, out)


def test_run_analysis_writes_json_and_figures(shipped_result):
    out, result = shipped_result
    on_disk = json.loads((out / "analysis.json").read_text())
    assert on_disk == json.loads(json.dumps(result))
    assert isinstance(on_disk["critical_speed_mps"], float)
    assert [s["v_mps"] for s in on_disk["speeds"]] == [2, 5, 10, 20, 30, 40]
    for s in on_disk["speeds"]:
        for key in ("v_mps", "stable", "crossover_rad_s", "phase_margin_deg",
                    "delay_margin_s", "bandwidth_hz", "t_peak", "method"):
            assert key in s
        assert s["pade_check"]["agrees_with_nyquist"]
        if s["stable"]:
            assert s["delay_margin_s"] == pytest.approx(
                np.radians(s["phase_margin_deg"]) / s["crossover_rad_s"], rel=1e-9)
    names = {Path(f).name for f in on_disk["figures"]}
    assert {"fig3_5_pole_map.png", "fig3_6_nyquist.png", "fig3_7_bode_unstable.png",
            "fig3_8_bode_stable.png", "fig3_14a_relative_slip.png"} <= names
    for f in on_disk["figures"]:
        data = Path(f).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    table = format_table(result)
    assert "critical speed" in table and table.count("\n") >= len(result["speeds"]) + 2


def _write(tmp_path, text):
    p = tmp_path / "d.yaml"
    p.write_text(text)
    return p


MINIMAL = """
plant: {rho_v: 0.3, gamma_v: -60}
actuator: {bandwidth_radps: 70, delay_s: 0.01}
controller: {type: PID, K: 12000, tau1: 0.05, tau2: 0.05, T: 0.002}
speeds_mps: [10]
"""


def test_design_key_wrapper_and_explicit_controller(tmp_path):
    nested = "design:\n" + "".join("  " + line + "\n" for line in MINIMAL.strip().splitlines())
    a = load_design(_write(tmp_path, nested))
    assert a.controller.k == 12000 and a.controller.t_s == 0.002 and a.speeds_mps == [10.0]


@pytest.mark.parametrize("text, key", [
    (MINIMAL.replace("type: PID", "type: PDQ"), "controller.type"),
    (MINIMAL.replace("speeds_mps: [10]", "speeds_mps: [-1]"), "speeds_mps"),
    (MINIMAL.replace("delay_s: 0.01", "delay_s: fast"), "actuator.delay_s"),
    (MINIMAL.replace("rho_v: 0.3", "rho: 0.3"), "plant.rho"),
    (MINIMAL.replace("plant: {rho_v: 0.3, gamma_v: -60}\n", ""), "plant"),
    ("[1, 2]", "<top level>"),
])
def test_bad_design_raises_value_error_with_file_and_key(tmp_path, text, key):
    p = _write(tmp_path, text)
    with pytest.raises(ValueError) as err:
        load_design(p)
    assert str(p) in str(err.value) and f"'{key}'" in str(err.value)


def test_plant_derived_from_vehicle(tmp_path):
    text = MINIMAL.replace("plant: {rho_v: 0.3, gamma_v: -60}",
                           "vehicle: {m_kg: 225, j_kgm2: 1.0, r_m: 0.3, load_factor: 1.5}\n"
                           "operating_point: {surface: dry_asphalt, slip: 0.62}")
    d = load_design(_write(tmp_path, text))
    mu1 = 1.2801 * 23.99 * np.exp(-23.99 * 0.62) - 0.52
    assert d.rho_v == pytest.approx(0.3)
    assert d.gamma_v == pytest.approx(mu1 * 1.5 * 9.81 * (0.38 + 225 * 0.09), rel=1e-9)


# ---- double corner ------------------------------------------------------------------

P = DoubleCorner()


def test_load_transfer_balances():
    lf, lr = np.meshgrid(np.linspace(0, 1, 21), np.linspace(0, 1, 21))
    for s in ("dry_asphalt", "snow"):
        fz_f, fz_r = loads(lf, lr, s, P)
        c = {"dry_asphalt": (1.2801, 23.99, 0.52), "snow": (0.1946, 94.129, 0.0646)}[s]
        mu_f = c[0] * (1 - np.exp(-c[1] * lf)) - c[2] * lf
        mu_r = c[0] * (1 - np.exp(-c[1] * lr)) - c[2] * lr
        fx = mu_f * fz_f + mu_r * fz_r
        wheelbase = P.a_m + P.b_m
        np.testing.assert_allclose(fz_f + fz_r, P.m_kg * 9.81, rtol=1e-12)
        expected = (P.m_kg * 9.81 * P.b_m + P.h_m * fx) / wheelbase
        np.testing.assert_allclose(fz_f, expected, rtol=1e-12)


def test_gain_bounds_are_minus_min_secant_slope():
    gb = gain_bounds(P, n=201)
    lam = np.linspace(0, 1, 201)
    worst_f, worst_r = np.inf, np.inf
    for s in ("dry_asphalt", "wet_asphalt", "dry_concrete", "cobblestone",
              "wet_cobblestone", "snow", "ice"):
        for lr in lam[::20]:
            pf, _ = psi(lam, np.full_like(lam, lr), s, P)
            sec = (pf[None, :] - pf[:, None]) / (lam[None, :] - lam[:, None] + np.eye(lam.size))
            worst_f = min(worst_f, float(sec[~np.eye(lam.size, dtype=bool)].min()))
        for lf in lam[::20]:
            _, pr = psi(np.full_like(lam, lf), lam, s, P)
            sec = (pr[None, :] - pr[:, None]) / (lam[None, :] - lam[:, None] + np.eye(lam.size))
            worst_r = min(worst_r, float(sec[~np.eye(lam.size, dtype=bool)].min()))
    # secants on a coarse grid never undercut the bound and approach it within 2 %
    assert -worst_f <= gb["k_f_bar_nm"] * (1 + 1e-9)
    assert -worst_f == pytest.approx(gb["k_f_bar_nm"], rel=0.02)
    assert -worst_r <= gb["k_r_bar_nm"] * (1 + 1e-9)
    assert -worst_r == pytest.approx(gb["k_r_bar_nm"], rel=0.02)


def test_relative_slip_gains_scale_with_speed():
    rows = relative_slip_gains([5.0, 25.0], 0.05, 0.05, "dry_asphalt", P)
    h = 1e-6
    _, a = psi(0.05, 0.05 + h, "dry_asphalt", P)
    _, b = psi(0.05, 0.05 - h, "dry_asphalt", P)
    psi_rr = (a - b) / (2 * h)
    for row in rows:
        assert row["G_rel_static_radps_per_nm"] == pytest.approx(
            row["v_mps"] / (P.r_m * psi_rr), rel=1e-6)
        assert row["G_rel_high_freq_gain"] == pytest.approx(1 / P.j_kgm2, rel=1e-12)
        assert row["G_rr_static_per_nm"] == pytest.approx(1 / psi_rr, rel=1e-6)
    assert rows[1]["G_rr_high_freq_gain"] == pytest.approx(rows[0]["G_rr_high_freq_gain"] / 5)
