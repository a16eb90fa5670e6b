"""``brakesim certify r13h``: the UN R13-H Appendix 2 formulas against hand calculations,
the k procedure against the tyre's known peak friction, and the command end to end."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from brakesim.certify.r13h import (
    LIMITS,
    axle_adhesion_k,
    axle_k_search,
    boundary_margin_m,
    braking_rate,
    dynamic_axle_loads,
    lock_episodes,
    mean_near_minimum,
    run_r13h,
    steering_correction_deg,
    utilisation,
    vehicle_k_m,
    z_mals_required,
)
from brakesim.scenario import find_scenario, load_scenario
from brakesim.tyre import peak_mu

ROOT = Path(__file__).resolve().parents[1]
G = 9.81


def test_braking_rate_is_the_regulations_constants():
    """App. 2 1.1.3: z = 0.566 / t for 40 -> 20 km/h, and the z_AL interval 45 -> 15 km/h
    gives 0.849 / t. The regulation prints the constants to 3 decimals, so they agree to
    5e-4 (hand: 20 / 3.6 / 9.81 = 0.56632, 30 / 3.6 / 9.81 = 0.84947)."""
    for t in (0.5, 1.0, 2.7):
        assert braking_rate(t, 40, 20) == pytest.approx(0.566 / t, abs=5e-4 / t)
        assert braking_rate(t, 45, 15) == pytest.approx(0.849 / t, abs=5e-4 / t)
    with pytest.raises(ValueError):
        braking_rate(0.0, 40, 20)


def test_mean_near_minimum_takes_three_times_within_five_percent():
    """App. 2 1.1.3.2: t_min = 2.00 s, band 2.00 .. 2.10 s holds 2.00, 2.05, 2.08 (and 2.09,
    not needed): t_m = (2.00 + 2.05 + 2.08) / 3 = 2.04333 s. With fewer than three in the
    band, t_min alone. Exact arithmetic, tolerance 1e-12."""
    t_m, used = mean_near_minimum([2.2, 2.08, 2.00, 2.11, 2.05, 2.09])
    assert used == [2.00, 2.05, 2.08]
    assert t_m == pytest.approx(6.13 / 3, abs=1e-12)
    t_m, used = mean_near_minimum([2.0, 2.3, 2.2])
    assert (t_m, used) == (2.0, [2.0])


def test_k_k_m_and_epsilon_against_a_hand_calculation():
    """Synthetic car: P = 1500 kg, static loads F_f = 8829 N, F_r = 5886 N (60/40 of
    14715 N), h = 0.55 m, E = 2.70 m; rolling resistance of the unbraked axle 0.010 F_r
    (front test) and 0.015 F_f (rear test), as 1.1.4 gives for a non-driven / driven axle.

    By hand, with the regulation's rounded constants (so to 1e-3 relative):
    front test t_m = 0.80 s: z = 0.566/0.80 = 0.7075, transfer h/E z P g = 0.2037 * 0.7075
    * 14715 = 2120.7 N, F_fdyn = 10949.7 N, k_f = (0.7075 * 14715 - 58.86) / 10949.7 =
    0.9454; rear test t_m = 1.40 s: z = 0.4043, transfer 1211.9 N, F_rdyn = 4674.1 N,
    k_r = (0.4043 * 14715 - 132.44) / 4674.1 = 1.2445; z_AL stop t_m = 0.95 s: z_AL =
    0.849/0.95 = 0.8937, transfer 2678.8 N, F_fdyn = 11507.8 N, F_rdyn = 3207.2 N,
    k_M = (0.9454 * 11507.8 + 1.2445 * 3207.2) / 14715 = 1.0106, epsilon = 0.8843."""
    P, ff, fr, h, e = 1500.0, 8829.0, 5886.0, 0.55, 2.70
    z_f = braking_rate(0.80, 40, 20)
    f_fdyn, _ = dynamic_axle_loads(ff, fr, h, e, z_f, P)
    assert f_fdyn == pytest.approx(10949.7, rel=1e-3)
    k_f = axle_adhesion_k(z_f, P, f_fdyn, 0.010 * fr)
    assert k_f == pytest.approx(0.9454, rel=1e-3)
    z_r = braking_rate(1.40, 40, 20)
    _, f_rdyn = dynamic_axle_loads(ff, fr, h, e, z_r, P)
    assert f_rdyn == pytest.approx(4674.1, rel=1e-3)
    k_r = axle_adhesion_k(z_r, P, f_rdyn, 0.015 * ff)
    assert k_r == pytest.approx(1.2445, rel=1e-3)
    z_al = braking_rate(0.95, 45, 15)
    assert z_al == pytest.approx(0.8937, rel=1e-3)
    f_fdyn, f_rdyn = dynamic_axle_loads(ff, fr, h, e, z_al, P)
    assert (f_fdyn, f_rdyn) == (pytest.approx(11507.8, rel=1e-3),
                                pytest.approx(3207.2, rel=1e-3))
    k_m = vehicle_k_m(k_f, k_r, f_fdyn, f_rdyn, P)
    assert k_m == pytest.approx(1.0106, rel=1e-3)
    assert utilisation(z_al, k_m) == pytest.approx(0.8843, rel=2e-3)


def test_z_mals_required_against_a_hand_calculation():
    """App. 3 para 1.3: z_MALS >= 0.75 (4 k_L + k_H) / 5 and z_MALS >= k_L. By hand: k_H =
    0.8, k_L = 0.2: 0.75 (0.8 + 0.8) / 5 = 0.24 > 0.2, so 0.24; k_H = 1.0, k_L = 0.5: 0.75
    (2.0 + 1.0) / 5 = 0.45 < 0.5, so k_L = 0.5 decides. Exact arithmetic, 1e-12."""
    assert z_mals_required(0.8, 0.2) == pytest.approx(0.24, abs=1e-12)
    assert z_mals_required(1.0, 0.5) == pytest.approx(0.5, abs=1e-12)
    assert z_mals_required(0.8, 0.2, factor=1.0) == pytest.approx(0.32, abs=1e-12)


def test_lock_episodes_count_only_above_the_permitted_speed():
    """Samples every 10 ms; slip > 0.9 on samples 10-19 (0.10 s) at 20 m/s and on 30-34
    (0.05 s) at 20 m/s, and on 50-79 below the 15 km/h line (4 m/s): the total lock above
    15 km/h is 0.15 s, the longest 0.10 s (each sample counts its interval), the lock at
    4 m/s not counted (para 5.3.6). Exact sums of 0.01 s intervals, 1e-9."""
    t = np.arange(100) * 0.01
    v = np.where(np.arange(100) < 50, 20.0, 4.0)
    slip = np.zeros(100)
    slip[10:20] = slip[30:35] = slip[50:80] = 1.0
    total, longest = lock_episodes(t, slip, v, 15.0 / 3.6)
    assert total == pytest.approx(0.15, abs=1e-9)
    assert longest == pytest.approx(0.10, abs=1e-9)
    assert lock_episodes(t, np.zeros(100), v, 15.0 / 3.6) == (0.0, 0.0)


def test_steering_correction_in_steering_wheel_degrees():
    """A road-wheel angle that is 0.01 rad until the brake at t = 1 s, then rises linearly
    to 0.05 rad at t = 2 s and to 0.20 rad at t = 5 s. The initial window is 1 .. 3 s: at
    t = 3 s the angle is 0.05 + 0.15 / 3 = 0.10 rad, a correction of 0.09 rad, times the
    ratio 16 = 82.51 deg; over the test 0.19 rad x 16 = 174.18 deg. 1e-6 relative."""
    t = np.arange(0, 6.0001, 0.001)
    steer = np.interp(t, [0, 1, 2, 5, 6], [0.01, 0.01, 0.05, 0.20, 0.20])
    first, total = steering_correction_deg(t, steer, 1.0, 2.0, 16.0)
    assert first == pytest.approx(np.degrees(0.09) * 16, rel=1e-6)
    assert total == pytest.approx(np.degrees(0.19) * 16, rel=1e-6)


def test_boundary_margin_from_the_tyre_paths():
    """Two wheels at y = +0.7 m and -0.7 m drifting to +0.15 and -0.65 m, tyre width 0.2 m:
    the inner edges come within 0.15 - 0.1 = 0.05 m of the line y = 0; with the line at
    y = 0.1 m the left tyre crosses it (0.05 - 0.1 = -0.05 m). Exact, 1e-12."""
    from types import SimpleNamespace

    def wheel(y0, y1):
        y = np.linspace(y0, y1, 5)
        return SimpleNamespace(contact_m=np.column_stack([np.arange(5.0), y, np.zeros(5)]))

    r = SimpleNamespace(geometry={"wheel_width_m": 0.2},
                        wheels={"FL": wheel(0.7, 0.15), "FR": wheel(-0.7, -0.65)})
    assert boundary_margin_m(r, 0.0) == pytest.approx(0.05, abs=1e-12)
    assert boundary_margin_m(r, 0.1) == pytest.approx(-0.05, abs=1e-12)


def test_limits_are_marked_and_replaceable():
    """Every limit says where it is and whether it was read; --limit replaces one (the line
    then counts as not read: the figure is the user's), an unknown key or a negative value
    is refused naming the key."""
    from brakesim.scenario import ScenarioError

    assert LIMITS["z_mals_factor"].read and not LIMITS["epsilon_min"].read
    assert all(v.clause.startswith(("Annex 6", "App.")) for v in LIMITS.values())
    c = run_r13h(only=["split"], limits={"steer_initial_deg": 10.0})
    lines = {x["key"]: x for x in c["clauses"]}
    assert lines["split_steer_initial"]["verdict"] == "FAIL"  # 66.8 deg > 10 deg
    assert lines["split_steer_initial"]["limit"] == "<= 10"
    assert lines["split_z_mals"]["limit_read"] and not lines["split_lock"]["limit_read"]
    with pytest.raises(ScenarioError, match="steer_initial"):
        run_r13h(only=["split"], limits={"steer_inital_deg": 10.0})
    with pytest.raises(ScenarioError, match="brief_lock_s"):
        run_r13h(only=["split"], limits={"brief_lock_s": -1.0})


@pytest.mark.parametrize("axle", ["front", "rear"])
def test_k_search_finds_the_tyres_peak_friction(axle):
    """The k procedure on dry asphalt (Burckhardt peak mu 1.170 at slip 0.17) must come out
    near the tyre's peak: k <= 1.02 peak mu (no tyre force exceeds peak mu Fz; 2 % for the
    mean-load and timing of the interval) and k >= 0.88 peak mu. It cannot reach the peak:
    a constant torque that does not lock above 20 km/h leaves the slip below the peak slip
    over most of 40 -> 20 km/h (measured 0.12 mean, 0.16 at most for the front axle), and
    z P g leaves out the force that spins down the unbraked wheels; measured k / peak mu
    0.94 (front, k 1.097) and 0.93 (rear, 1.092); on snow 0.96 for both axles. The
    search's bracket must also be tight: the lowest locked torque within 1 % of the
    highest unlocked one, so z_max is the maximum."""
    k = axle_k_search("dry_asphalt", axle)
    mu = peak_mu("dry_asphalt")
    assert 0.88 * mu <= k["k"] <= 1.02 * mu, k["k"]
    assert len(k["used_s"]) == 3  # 1.1.3.2: three times within 1.05 t_min
    assert max(k["used_s"]) <= 1.05 * min(k["used_s"])
    unlocked = max(x["torque_nm"] for x in k["tests"] if not x["locked"])
    locked = min(x["torque_nm"] for x in k["tests"] if x["locked"])
    assert unlocked < locked <= 1.01 * unlocked


def test_certify_scenarios_load_and_run_on_their_own():
    """Every scenarios/certify/ file is a normal scenario: it loads and builds (``brakesim
    validate``'s checks without the output folder)."""
    from brakesim.runner import prepare

    files = sorted((ROOT / "scenarios" / "certify").glob("*.yaml"))
    assert len(files) == 6
    for f in files:
        prepare(load_scenario(f))
    assert find_scenario("certify/r13h_abs_stop").is_file()


def _certify(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "brakesim.cli", "certify", "r13h", "--quiet",
                           *args], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)


def test_certify_command_on_the_high_adhesion_surface(tmp_path):
    """End to end on dry asphalt only (``--only utilisation_high``): exit 0 when the clauses
    pass (slip_pid's epsilon is >= 0.75: its utilisation of the dry stop is 0.99 by
    ``brakesim run``), the report files are written, and report.json's epsilon is its
    z_AL / k_M and k_M the load-weighted mean of its k_f, k_r (recomputed here, 1e-9)."""
    out = tmp_path / "rep"
    p = _certify(tmp_path, "--only", "utilisation_high", "--out", str(out))
    assert p.returncode == 0, p.stdout + p.stderr
    assert "PASS" in p.stdout and "epsilon" in p.stdout
    rep = json.loads((out / "report.json").read_text())
    assert rep["overall"] == "PASS"
    assert (out / "report.md").read_text().count("| PASS |") >= 1
    assert (out / "r13h.png").stat().st_size > 10_000
    u = rep["data"]["utilisation_high"]
    ks = u["k_search"]
    k_m = ((ks["front"]["k"] * u["f_fdyn_n"] + ks["rear"]["k"] * u["f_rdyn_n"])
           / (ks["front"]["mass_kg"] * G))
    assert u["k_m"] == pytest.approx(k_m, rel=1e-9)
    assert u["epsilon"] == pytest.approx(u["z_al"] / u["k_m"], rel=1e-9)
    assert u["epsilon"] >= 0.75
    lines = {c["key"]: c for c in rep["clauses"]}
    assert lines["epsilon_high"]["verdict"] == "PASS"
    assert lines["epsilon_high"]["limit"] == ">= 0.75"


def test_certify_exit_status_fail_and_bad_input(tmp_path):
    """A failing clause exits 1: the jump from dry asphalt onto snow locks slip_pid's front
    wheels (the EMB's 5 kN m/s release rate, README), so ``--only high_to_low`` must FAIL.
    A low surface above k = 0.3 and an unknown controller are bad input (exit 2), with a
    message naming the option."""
    p = _certify(tmp_path, "--only", "high_to_low", "--out", str(tmp_path / "a"))
    assert p.returncode == 1, p.stdout + p.stderr
    assert "FAIL" in p.stdout
    p = _certify(tmp_path, "--low", "wet_asphalt")
    assert p.returncode == 2 and "--low" in p.stderr and "Traceback" not in p.stderr
    p = _certify(tmp_path, "--controller", "fuzzy")
    assert p.returncode == 2 and "--controller" in p.stderr
    p = _certify(tmp_path, "--only", "braking")
    assert p.returncode == 2 and "--only" in p.stderr


def test_certify_command_takes_limits_steering_ratio_and_vmax(tmp_path):
    """``--limit KEY=VALUE`` (repeatable), ``--steering-ratio`` and ``--vmax-kmh`` reach
    the campaign: the report lists the replaced limit with its default, the steering
    correction scales with the ratio (the split stop is the same stop: 32 / 16 = 2 times
    the degrees, 1e-9), and 0.8 v_max sets the sudden test's high speeds (0.8 * 100 = 80
    km/h on both surfaces, under the caps). Bad values exit 2 naming the option."""
    runs = {}
    for ratio in ("16", "32"):
        out = tmp_path / f"r{ratio}"
        p = _certify(tmp_path, "--only", "split", "--steering-ratio", ratio,
                     "--limit", "steer_initial_deg=10", "--limit", "brief_lock_s=0.1",
                     "--out", str(out))
        assert p.returncode == 1, p.stdout + p.stderr  # 10 deg: the correction fails
        runs[ratio] = json.loads((out / "report.json").read_text())
    r16, r32 = runs["16"], runs["32"]
    assert r16["steering_ratio"] == 16 and r32["steering_ratio"] == 32
    assert r16["limits"]["steer_initial_deg"]["value"] == 10.0
    assert r16["limits"]["steer_initial_deg"]["default"] == 120.0
    assert r16["limits"]["brief_lock_s"]["value"] == 0.1
    v16 = {c["key"]: c for c in r16["clauses"]}["split_steer_initial"]
    v32 = {c["key"]: c for c in r32["clauses"]}["split_steer_initial"]
    assert v16["verdict"] == "FAIL" and v16["limit"] == "<= 10"
    assert v32["figure"] == pytest.approx(2 * v16["figure"], rel=1e-9)

    p = _certify(tmp_path, "--only", "sudden", "--vmax-kmh", "100", "--out",
                 str(tmp_path / "s"))
    titles = [c["title"] for c in json.loads((tmp_path / "s/report.json").read_text())[
        "clauses"]]
    for surface in ("dry_asphalt", "snow"):
        assert sum(f"at 40 km/h on {surface}" in t for t in titles) == 1, titles
        assert sum(f"at 80 km/h on {surface}" in t for t in titles) == 1, titles
    for bad, option in ((["--limit", "steer_initial_deg"], "--limit"),
                        (["--limit", "steer_initial_deg=ten"], "--limit"),
                        (["--limit", "steer_inital_deg=10"], "--limit"),
                        (["--steering-ratio", "0"], "--steering-ratio"),
                        (["--vmax-kmh", "-5"], "--vmax-kmh")):
        p = _certify(tmp_path, "--only", "split", *bad)
        assert p.returncode == 2 and option in p.stderr and "Traceback" not in p.stderr, (
            bad, p.stderr)


def test_certify_set_reaches_every_anti_lock_run_and_the_bound_is_reported(tmp_path):
    """``--set actuator.release_rate_limit_nmps=30000`` reaches the passages: the fronts'
    lock after the drop to snow falls from about 0.4 s to about 0.1 s, and each passage
    reports its lock over the EMB's bound (brakesim.friction_drop, tested against
    solve_ivp there), at least 1 (no controller beats the actuator). A bad key is bad
    input, exit 2, naming it."""
    p = _certify(tmp_path, "--only", "high_to_low", "--out", str(tmp_path / "fast"),
                 "--set", "actuator.release_rate_limit_nmps=30000")
    report = json.loads((tmp_path / "fast" / "report.json").read_text())
    by_key = {c["key"]: c for c in report["clauses"]}
    assert by_key["high_to_low_low_lock"]["figure"] <= 0.15
    assert by_key["high_to_low_low_lock_bound"]["figure"] >= 1.0
    assert "locked" in by_key["high_to_low_low_lock_bound"]["note"]
    p = _certify(tmp_path, "--only", "high_to_low", "--set", "actuator.bogus=1")
    assert p.returncode == 2 and "actuator.bogus" in p.stderr and "Traceback" not in p.stderr
