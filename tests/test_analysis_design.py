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


# ---- gain-scheduled controllers and the across-speed study -------------------------------

FULL_CAR = ROOT / "scenarios" / "designs" / "full_car_scheduled.yaml"
FULL_CAR_24K = ROOT / "scenarios" / "designs" / "full_car_24k.yaml"


def test_tuning_names_read_pid_tunings_with_their_schedule(tmp_path):
    """``tuning: car_scheduled`` is PID_TUNINGS' car_scheduled field by field (gain, zeros,
    pole, reference speed and floor); ``car_24k`` is a fixed gain."""
    from brakesim.control.pid import PID_TUNINGS

    for name in ("car_scheduled", "car_24k", "seed_3_17"):
        d = load_design(_write(tmp_path, MINIMAL.replace(
            "{type: PID, K: 12000, tau1: 0.05, tau2: 0.05, T: 0.002}", f"{{tuning: {name}}}")))
        p, c = PID_TUNINGS[name], d.controller
        assert (c.kind, c.k, c.tau1_s, c.tau2_s, c.t_s) == (
            "PID", p.gain, p.tau1_s, p.tau2_s, p.filter_s)
        assert (c.schedule_ref_speed_mps, c.schedule_min_speed_mps) == (
            p.schedule_ref_speed_mps, p.schedule_min_speed_mps)
        assert c.scheduled == (name == "car_scheduled") and name in d.controller_label


def test_explicit_scheduled_controller(tmp_path):
    """An explicit PID with a schedule: K holds at v_ref, the floor defaults to 2.5 m/s."""
    text = MINIMAL.replace("T: 0.002}", "T: 0.002, schedule_ref_speed_mps: 20}")
    c = load_design(_write(tmp_path, text)).controller
    assert c.scheduled and c.schedule_min_speed_mps == 2.5
    assert c.gain_at(20.0) == 12000 and c.gain_at(10.0) == 6000 and c.gain_at(1.0) == 1500
    text = MINIMAL.replace("T: 0.002}", "T: 0.002, schedule_ref_speed_mps: 20, "
                                        "schedule_min_speed_mps: 8}")
    assert load_design(_write(tmp_path, text)).controller.gain_at(1.0) == 4800


VEHICLE = ("vehicle: {m_kg: 273.33, j_kgm2: 1.7, r_m: 0.344, load_factor: 1.64}\n"
           "operating_point: {surface: dry_asphalt, slip: worst}\n")


@pytest.mark.parametrize("text, key", [
    (MINIMAL.replace("T: 0.002}", "T: 0.002, schedule_min_speed_mps: 3}"),
     "controller.schedule_min_speed_mps"),
    (MINIMAL.replace("T: 0.002}", "T: 0.002, schedule_ref_speed_mps: -25}"),
     "controller.schedule_ref_speed_mps"),
    (MINIMAL.replace("T: 0.002}", "T: 0.002, schedule_ref_speed_mps: 25, "
                                  "schedule_min_speed_mps: 0}"),
     "controller.schedule_min_speed_mps"),
    (MINIMAL.replace("T: 0.002}", "T: 0.002, schedule_ref_speed: 25}"),
     "controller.schedule_ref_speed"),
    (MINIMAL.replace("{type: PID, K: 12000, tau1: 0.05, tau2: 0.05, T: 0.002}",
                     "{tuning: car_schedule}"), "controller.tuning"),
    (MINIMAL.replace("{type: PID, K: 12000, tau1: 0.05, tau2: 0.05, T: 0.002}",
                     "{tuning: car_scheduled, schedule_ref_speed_mps: 10}"),
     "controller.schedule_ref_speed_mps"),
    (MINIMAL.replace("plant: {rho_v: 0.3, gamma_v: -60}\n",
                     "operating_point: {surface: dry_asphalt, slip: worst}\n"),
     "operating_point.slip"),
    (MINIMAL.replace("plant: {rho_v: 0.3, gamma_v: -60}\n",
                     VEHICLE.replace("slip: worst", "slip: peak")), "operating_point.slip"),
    (MINIMAL + "compare_operating_points: [{surface: dry_asphalt, slip: 0.17}]\n", "vehicle"),
    (MINIMAL.replace("plant: {rho_v: 0.3, gamma_v: -60}\n", VEHICLE)
     + "compare_operating_points: [{surface: tarmac, slip: 0.17}]\n",
     "compare_operating_points[0].surface"),
    (MINIMAL.replace("plant: {rho_v: 0.3, gamma_v: -60}\n", VEHICLE)
     + "compare_operating_points: [{surface: snow, slip: 1.5}]\n",
     "compare_operating_points[0].slip"),
    (MINIMAL.replace("plant: {rho_v: 0.3, gamma_v: -60}\n", VEHICLE)
     + "compare_operating_points: {surface: snow, slip: 0.1}\n", "compare_operating_points"),
    (MINIMAL + "speed_sweep: {n: 1}\n", "speed_sweep.n"),
    (MINIMAL + "speed_sweep: {v_max_mps: 30}\n", "speed_sweep.v_max_mps"),
    (MINIMAL + "requirements: {v_on_mps: 50}\n", "requirements.v_on_mps"),
])
def test_bad_schedule_and_operating_points_name_file_and_key(tmp_path, text, key):
    p = _write(tmp_path, text)
    with pytest.raises(ValueError) as err:
        load_design(p)
    assert str(p) in str(err.value) and f"'{key}'" in str(err.value)


def test_worst_slip_is_the_fastest_unstable_pole():
    """``slip: worst`` on dry asphalt is the argmax over slip of -mu1 ((1 - lambda) + m r^2/J)
    (Burckhardt written out here, a 1e-5 grid), to the 5e-4 of the analysis' slip grid."""
    d = load_design(FULL_CAR)
    lam = np.linspace(0.0, 1.0, 100001)
    c1, c2, c3 = 1.2801, 23.99, 0.52
    pole = -(c1 * c2 * np.exp(-c2 * lam) - c3) * ((1 - lam) + 273.33 * 0.344**2 / 1.7)
    assert d.surface == "dry_asphalt" and d.slip == pytest.approx(lam[np.argmax(pole)], abs=5e-4)
    assert d.gamma_v == pytest.approx(-1.64 * 9.81 * pole.max(), rel=1e-4)
    (peak,) = d.compare_points
    assert peak.slip == 0.17 and peak.label == "set-point 0.17"
    mu1 = c1 * c2 * np.exp(-c2 * 0.17) - c3
    assert peak.gamma_v == pytest.approx(1.64 * 9.81 * mu1 * (0.83 + 273.33 * 0.344**2 / 1.7),
                                         rel=1e-9)


@pytest.fixture(scope="module")
def full_car_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("full_car")
    return out, run_analysis(FULL_CAR, out)


def test_full_car_analysis_applies_the_schedule_at_each_speed(full_car_result):
    """Every per-speed row, of the design speeds and of the sweep, carries K(v) computed
    here from PID_TUNINGS' car_scheduled (1e-12); both linearisations are swept from
    v_max = 40 m/s with v_on in the grid; the figure and the table report them."""
    from brakesim.control.pid import PID_TUNINGS

    out, result = full_car_result
    p = PID_TUNINGS["car_scheduled"]

    def k(v):
        return p.gain * max(v, p.schedule_min_speed_mps) / p.schedule_ref_speed_mps

    for row in result["speeds"]:
        assert row["gain_nmps"] == pytest.approx(k(row["v_mps"]), rel=1e-12)
    across = result["across_speed"]
    assert across["schedule"] == {"ref_speed_mps": p.schedule_ref_speed_mps,
                                  "min_speed_mps": p.schedule_min_speed_mps,
                                  "gain_at_ref": p.gain}
    labels = [op["label"] for op in across["operating_points"]]
    assert labels == ["design plant", "set-point 0.17"]
    for op in across["operating_points"]:
        speeds = [r["v_mps"] for r in op["per_speed"]]
        assert speeds[-1] == pytest.approx(40.0) and 4.17 in speeds
        for r in op["per_speed"]:
            assert r["gain"] == pytest.approx(k(r["v_mps"]), rel=1e-12)
            assert any(lo * (1 - 1e-9) <= r["gain"] <= hi * (1 + 1e-9)
                       for lo, hi in r["stable_gains"]) == r["stable"]
        spec = op["specification"]
        assert spec["v_on_mps"] == 4.17 and spec["range_hz"] == [1.0, 10.0]
        assert spec["holds_down_to_v_on"] == (spec["holds_down_to_mps"] is not None
                                              and spec["holds_down_to_mps"] <= 4.17)
    assert (out / "across_speed.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = format_table(result)
    assert "across speed" in table and "set-point 0.17" in table


def _t_min_below(v, rho_v, gamma_v, k, f_max_hz):
    """min over 0 < f <= f_max of |T(j 2 pi f)|, T = L/(1 + L) with the exact delay, the
    loop written out here (car_24k's zeros and pole, the 70 rad/s, 10 ms EMB)."""
    w = 2 * np.pi * np.linspace(0.01, f_max_hz, 200001)
    s = 1j * w
    ell = (k * (1 + s / 20) ** 2 / (s * (1 + s / 500)) * 70 / (s + 70) * np.exp(-s * 0.010)
           * (rho_v / v) / (s + gamma_v / v))
    return float(np.abs(ell / (1 + ell)).min())


def test_specification_boundary_against_independent_closed_loop():
    """car_24k on the full car's two linearisations: where the analysis says the 1-10 Hz
    requirement stops holding (bandwidth above 10 Hz below it), |T| computed here has
    already dropped under 1/sqrt(2) by 10 Hz at that speed and has not 0.02 m/s below it
    (the bisection's 0.01 m/s tolerance, twice)."""
    from brakesim.analysis import across_speed

    d = load_design(FULL_CAR_24K)
    assert d.controller.k == 24000.0 and not d.controller.scheduled
    plants = [(d.rho_v, d.gamma_v)] + [(op.rho_v, op.gamma_v) for op in d.compare_points]
    for rho_v, gamma_v in plants:
        spec = across_speed(controller=d.controller, actuator=d.actuator, rho_v=rho_v,
                            gamma_v=gamma_v, band_hz=d.bandwidth_hz,
                            v_on_mps=d.v_on_mps).specification
        v = spec.holds_down_to_mps
        assert v is not None and spec.failure_below.endswith("> 10 Hz")
        assert _t_min_below(v, rho_v, gamma_v, 24000.0, 10.0) < 1 / np.sqrt(2)
        assert _t_min_below(v - 0.02, rho_v, gamma_v, 24000.0, 10.0) > 1 / np.sqrt(2)
