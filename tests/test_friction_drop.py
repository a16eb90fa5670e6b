"""The friction-drop lock bound (brakesim.friction_drop) against references built here.

References: the EMB chain integrated here with ``scipy.integrate.solve_ivp`` (the lag
driven by the delayed, rate-limited command, an event at T_b = T_low); MuJoCo's own
actuator (the delay ring buffer and ``filterexact`` lag brakesim configures from the
EmbParams) stepped with the rate limit applied here as the stepping loop does; a synthetic
Result whose drops and lock episode are placed by hand; and the shipped high-to-low stop,
where any controller's lock must last at least the bound.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from factories import make_result
from scipy.integrate import solve_ivp

from brakesim.actuator import EmbParams
from brakesim.friction_drop import applied_torque_after_drop, friction_drops, release_time
from brakesim.metrics import LOCK_SLIP

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _ivp_release_time(t0, t_low, emb: EmbParams) -> float:
    """dT/dt = omega (c(t - tau) - T), c(t) = max(0, T0 - R t) for t >= 0 and T0 before,
    T(0) = T0; the first time T = T_low (an event of solve_ivp, rtol 1e-10)."""
    r, w, tau = emb.release_rate_nmps, emb.bandwidth_radps, emb.delay_s

    def command(t):
        return t0 if t < 0 else max(0.0, t0 - r * t) if math.isfinite(r) else 0.0

    def hit(t, y):
        return y[0] - t_low

    hit.terminal, hit.direction = True, -1
    # the command's kinks (at tau and where it reaches 0) split the integration
    knots = sorted({tau, tau + (t0 / r if math.isfinite(r) else 0.0)})
    t, y = 0.0, [t0]
    for end in [*knots, 10.0]:
        if end <= t:
            continue
        sol = solve_ivp(lambda s, x: [w * (command(s - tau) - x[0])], (t, end), y,
                        events=hit, rtol=1e-10, atol=1e-8, max_step=1e-3)
        if sol.t_events[0].size:
            return float(sol.t_events[0][0])
        t, y = end, [sol.y[0, -1]]
    raise AssertionError("T_low never reached")


EMBS = [
    EmbParams(),  # the shipped EMB: 70 rad/s, 10 ms, 5 kN m/s both ways
    EmbParams(release_rate_limit_nmps=20000.0),  # sheds torque four times faster
    EmbParams(bandwidth_radps=10.0, delay_s=0.03),  # slow lag, long delay
    EmbParams(bandwidth_radps=10.0, rate_limit_nmps=50000.0),  # root after the command is 0
    EmbParams(rate_limit_nmps=math.inf),  # no rate limit: tau + ln(T0/T_low)/omega
]


@pytest.mark.parametrize("emb", EMBS)
@pytest.mark.parametrize("t0, t_low", [(1800.0, 300.0), (1000.0, 800.0), (400.0, 20.0)])
def test_release_time_matches_the_integrated_chain(emb, t0, t_low):
    """t_rel to 1e-6 s of the integrated chain; between tau + (T0 - T_low)/R and that plus
    1/omega while the command still falls (the bounds of the docstring)."""
    t_rel = release_time(t0, t_low, emb)
    assert t_rel == pytest.approx(_ivp_release_time(t0, t_low, emb), abs=1e-6)
    r, w, tau = emb.release_rate_nmps, emb.bandwidth_radps, emb.delay_s
    if math.isfinite(r) and t_rel <= tau + t0 / r:
        lo = tau + (t0 - t_low) / r
        assert lo <= t_rel <= lo + 1 / w
    assert float(applied_torque_after_drop(t_rel, t0, emb)) == pytest.approx(t_low, abs=1e-4)


def test_release_time_edge_cases():
    """Nothing to release: 0; a surface that carries nothing: never; no rate limit: the
    closed form tau + ln(T0/T_low)/omega (1e-9 s)."""
    emb = EmbParams()
    assert release_time(300.0, 300.0, emb) == 0.0 and release_time(200.0, 300.0, emb) == 0.0
    assert release_time(300.0, 0.0, emb) == math.inf
    free = EmbParams(rate_limit_nmps=math.inf)
    assert release_time(1800.0, 300.0, free) == pytest.approx(
        0.010 + math.log(6.0) / 70.0, abs=1e-9)


def _mujoco_release_time(t0, t_low, emb: EmbParams, dt_s: float) -> float:
    """The time MuJoCo's EMB state (the applied torque brakesim reads) first reaches T_low,
    the command held at T0 for 4 s and then lowered by R dt per step (clipped at 0), as
    brakesim.core.loop.emb_input does; gravity off, nothing else acts."""
    from brakesim.vehicle import Vehicle

    veh = Vehicle("quarter_car", dt_s=dt_s, actuators=emb, imu=False)
    m = veh.model
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    act = int(m.actuator_actadr[veh.wheels[0].actuator])
    ctrl = veh.wheels[0].actuator
    for _ in range(round(4.0 / dt_s)):
        d.ctrl[ctrl] = t0
        mujoco.mj_step(m, d)
    assert d.act[act] == pytest.approx(t0, rel=1e-9)
    c = t0
    for k in range(1, round(5.0 / dt_s)):
        c = max(0.0, c - emb.release_rate_nmps * dt_s)
        d.ctrl[ctrl] = c
        mujoco.mj_step(m, d)
        if d.act[act] <= t_low:
            return k * dt_s
    raise AssertionError("T_low never reached")


@pytest.mark.parametrize("dt_s", [1e-3, 1e-4])
@pytest.mark.parametrize("emb", EMBS[:3])
def test_release_time_matches_mujocos_actuator(emb, dt_s):
    """MuJoCo's delay and exact lag, stepped at dt: t_rel to one step (the command is held
    over each step and the state read at step ends; measured within half a step)."""
    t0, t_low = 1800.0, 300.0
    assert _mujoco_release_time(t0, t_low, emb, dt_s) == pytest.approx(
        release_time(t0, t_low, emb), abs=dt_s)


# ---- the drops of a Result ----------------------------------------------------------------

T0, FZ = 1500.0, 4000.0
EMB = EmbParams()
LOCK_DELAY, LOCK_LEN = 40, 150  # samples from the first sample on the low surface


def _synthetic():
    """make_result's stop (dry 1.17 -> wet 0.8 part-way, 1 ms samples) with, on FL, a
    steady torque T0 and load FZ, and a lock of LOCK_LEN samples starting LOCK_DELAY after
    the drop; FR keeps rolling; RL's surfaces reversed (a rise of friction only); the
    hand-over speed set so that the lock's last 30 samples fall below it."""
    res = make_result(n=600)
    k = int(np.flatnonzero(np.diff(res.wheels["FL"].surface_index))[0]) + 1
    start, end = k + LOCK_DELAY, k + LOCK_DELAY + LOCK_LEN  # lock samples [start, end)
    fl = res.wheels["FL"]
    slip = np.full_like(fl.slip, 0.1)
    slip[start:end] = 0.97
    wheels = dict(res.wheels)
    wheels["FL"] = dataclasses.replace(
        fl, slip=slip, brake_torque_nm=np.full_like(fl.slip, T0),
        brake_torque_cmd_nm=np.full_like(fl.slip, T0), fz_n=np.full_like(fl.slip, FZ),
        fx_n=np.where(slip > LOCK_SLIP, -0.6 * FZ, -0.8 * FZ))
    rl = res.wheels["RL"]
    wheels["RL"] = dataclasses.replace(rl, surface_index=1 - rl.surface_index,
                                       mu=np.where(rl.surface_index == 1, 1.17, 0.8))
    v_on = float(res.speed()[end - 30])
    control = {w: dataclasses.replace(c, handover_speed_mps=v_on)
               for w, c in res.control.items()}
    return dataclasses.replace(res, wheels=wheels, control=control), k, start, end


def test_friction_drops_on_a_synthetic_stop():
    """FL: the drop at the last dry sample, T0, T_low = 0.8 FZ r, t_rel of the integrated
    chain (1e-6 s), the lock from its first sample counted above the hand-over speed only
    (LOCK_LEN - 30 samples, exactly), the bound t_drop + t_rel - t_lock and the ratio;
    FR: no lock, bound 0, no ratio; RL (friction rises): no entry; entries in time order
    and JSON-ready."""
    import json

    res, k, start, end = _synthetic()
    drops = friction_drops(res, {w: EMB for w in res.wheels})
    assert [d["t_s"] for d in drops] == sorted(d["t_s"] for d in drops)
    assert "RL" not in [d["wheel"] for d in drops]
    assert {d["wheel"] for d in drops} == {"FL", "FR", "RR"}
    json.dumps(drops)
    assert all(type(v) in (str, float, bool, type(None)) for d in drops for v in d.values())
    fl = next(d for d in drops if d["wheel"] == "FL")
    t = res.time_s
    r = res.geometry["wheel_radius_m"]
    t_low = 0.8 * FZ * r
    t_rel = _ivp_release_time(T0, t_low, EMB)
    assert fl["t_s"] == t[k - 1]
    assert (fl["from_surface"], fl["to_surface"]) == ("dry_asphalt", "wet_asphalt")
    assert (fl["mu_from"], fl["mu_to"], fl["t0_nm"]) == (1.17, 0.8, T0)
    assert fl["t_low_nm"] == pytest.approx(t_low, rel=1e-12)
    assert fl["release_time_s"] == pytest.approx(t_rel, abs=1e-6)
    assert fl["lock_start_s"] == t[start] and not fl["locked_at_drop"]
    assert fl["lock_s"] == pytest.approx((LOCK_LEN - 30) * 0.001, abs=1e-9)
    bound = t[k - 1] + t_rel - t[start]
    assert bound > 0
    assert fl["lock_bound_s"] == pytest.approx(bound, abs=1e-6)
    assert fl["lock_over_bound"] == pytest.approx(fl["lock_s"] / bound, rel=1e-5)
    assert fl["t_locked_road_nm"] == pytest.approx(0.6 * FZ * r, rel=1e-12)
    fr = next(d for d in drops if d["wheel"] == "FR")
    assert fr["lock_s"] == 0.0 and fr["lock_bound_s"] == 0.0 and fr["lock_over_bound"] is None
    assert fr["lock_start_s"] is None and fr["t_locked_road_nm"] is None


def test_a_lock_that_began_on_the_high_surface_is_flagged():
    """A wheel already locked at the drop: the episode is the one that holds the drop,
    from its own start, flagged ``locked_at_drop``."""
    res, k, _, _ = _synthetic()
    fl = res.wheels["FL"]
    slip = np.full_like(fl.slip, 0.1)
    slip[k - 20:k + 60] = 0.97
    res = dataclasses.replace(res, wheels={**res.wheels, "FL": dataclasses.replace(
        fl, slip=slip)})
    (d,) = [d for d in friction_drops(res, {w: EMB for w in res.wheels}) if d["wheel"] == "FL"]
    assert d["locked_at_drop"] and d["lock_start_s"] == res.time_s[k - 20]
    assert d["lock_s"] == pytest.approx(0.080, abs=1e-9)


def test_missing_actuator_is_named():
    res, *_ = _synthetic()
    with pytest.raises(KeyError, match="FL"):
        friction_drops(res, {"FR": EMB})


def test_shipped_high_to_low_stop_locks_at_least_the_bound():
    """scenarios/mu_jump_dry_to_snow.yaml (production sensing): both fronts lock after the
    drop to snow, and no controller can beat the EMB: the lock lasts at least the bound
    (ratio >= 1), which itself is positive."""
    from brakesim.runner import build_vehicle, prepare
    from brakesim.scenario import load_scenario
    from brakesim.sim import simulate

    s = load_scenario(SCENARIOS / "mu_jump_dry_to_snow.yaml")
    result = simulate(**prepare(s))
    drops = friction_drops(result, build_vehicle(s).actuator_params)
    fronts = [d for d in drops if d["wheel"] in ("FL", "FR")]
    assert len(fronts) == 2
    for d in fronts:
        assert (d["from_surface"], d["to_surface"]) == ("dry_asphalt", "snow")
        assert d["lock_bound_s"] > 0.1
        assert d["lock_over_bound"] >= 1.0


def _ivp_spin_up(t0, t_slide, spin_nms, emb: EmbParams) -> tuple[float, float]:
    """The EMB chain and the wheel integrated together: dT/dt = omega (c(t - tau) - T) as
    above, and once T < t_slide the wheel's angular momentum J omega grows at t_slide - T
    (the road's torque on the locked wheel against the brake); the first time it reaches
    ``spin_nms`` (events of solve_ivp, rtol 1e-10). Returns (t_rel, t_spin)."""
    t_rel = _ivp_release_time(t0, t_slide, emb)
    r, w, tau = emb.release_rate_nmps, emb.bandwidth_radps, emb.delay_s

    def command(t):
        return t0 if t < 0 else max(0.0, t0 - r * t) if math.isfinite(r) else 0.0

    def rhs(s, x):
        return [w * (command(s - tau) - x[0]), t_slide - x[0]]

    def full(t, y):
        return y[1] - spin_nms

    full.terminal, full.direction = True, 1
    t_brake = float(applied_torque_after_drop(t_rel, t0, emb))  # = t_slide
    knots = sorted({tau + (t0 / r if math.isfinite(r) else 0.0)})
    t, y = t_rel, [t_brake, 0.0]
    for end in [*knots, t_rel + 20.0]:
        if end <= t:
            continue
        sol = solve_ivp(rhs, (t, end), y, events=full, rtol=1e-10, atol=1e-9, max_step=1e-3)
        if sol.t_events[0].size:
            return t_rel, float(sol.t_events[0][0]) - t_rel
        t, y = end, list(sol.y[:, -1])
    raise AssertionError("the wheel never spun up")


@pytest.mark.parametrize("emb", EMBS[:4])
@pytest.mark.parametrize("t0, t_slide, spin", [(1800.0, 125.0, 11.5), (1800.0, 60.0, 4.9),
                                               (600.0, 300.0, 40.0)])
def test_spin_up_time_matches_the_integrated_wheel(emb, t0, t_slide, spin):
    """(3) of the module docstring against the EMB chain and the wheel's spin integrated by
    solve_ivp (the shipped mu_jump front: T0 1.8 kN m, 125 N m on the locked wheel, J
    d_omega = 1.7 x 6.8 N m s). Tolerance: 1e-5 s on each time."""
    from brakesim.friction_drop import spin_up_time

    t_rel, t_spin = spin_up_time(t0, t_slide, spin, emb)
    ref_rel, ref_spin = _ivp_spin_up(t0, t_slide, spin, emb)
    assert t_rel == pytest.approx(ref_rel, abs=1e-5)
    assert t_spin == pytest.approx(ref_spin, abs=1e-5)


def test_shipped_high_to_low_lock_is_within_a_quarter_of_the_bound():
    """The fronts' lock after the drop to snow on scenarios/mu_jump_dry_to_snow.yaml is at
    least the EMB's bound with the spin-up (3) (no controller beats it) and at most 1.25
    times it (the slip loop releases from the first sample after the drop)."""
    from brakesim.runner import build_vehicle, prepare
    from brakesim.scenario import load_scenario
    from brakesim.sim import simulate

    s = load_scenario(SCENARIOS / "mu_jump_dry_to_snow.yaml")
    kw = prepare(s)
    vehicle = kw["vehicle"]
    inertias = {w: vehicle.wheel_spin(w)[0] for w in vehicle.wheel_names}
    drops = friction_drops(simulate(**kw), build_vehicle(s).actuator_params,
                           inertias_kgm2=inertias)
    fronts = [d for d in drops if d["wheel"] in ("FL", "FR")]
    assert len(fronts) == 2
    for d in fronts:
        assert d["spin_up_s"] > 0.0 and d["lock_bound_spin_up_s"] == d["lock_bound_s"]
        assert 1.0 <= d["lock_over_bound"] <= 1.25
