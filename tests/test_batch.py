"""The batched path against sim.simulate on the same scenarios: every series bit for bit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("numba")

from brakesim import _batch_control as bc  # noqa: E402
from brakesim import _batch_numba as bn  # noqa: E402
from brakesim.batch import run_batch, unsupported  # noqa: E402
from brakesim.runner import prepare  # noqa: E402
from brakesim.scenario import load_scenario  # noqa: E402
from brakesim.sim import simulate  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "scenarios" / "dry_100kmh_no_abs.yaml"
OVERRIDES = [
    # another mass (an expanded model field), no controller
    ["v0_kmh=40", "vehicle.mass_kg=1250", "sim.duration_s=5"],
    # slip_pid on wet asphalt with a slower EMB (another bandwidth per copy)
    ["v0_kmh=45", "control.kind=slip_pid", "road.surface=wet_asphalt",
     "actuator.bandwidth_radps=40", "sim.duration_s=5"],
    # slip_pid with select-low on the rear axle, to standstill (low-speed hold, release)
    ["v0_kmh=60", "control.kind=slip_pid", "control.select_low_rear=true"],
    # slip_pid on the front axle only, driver's torque on the rear
    ["v0_kmh=50", "control.kind=slip_pid", "control.rear={kind: none}", "road.surface=snow",
     "sim.duration_s=4"],
    # a stop cut by its duration while still rolling
    ["v0_kmh=55", "sim.duration_s=0.8"],
    # slip_pid with an EMB that releases faster than it applies
    ["v0_kmh=50", "control.kind=slip_pid", "actuator.release_rate_limit_nmps=20000",
     "sim.duration_s=3"],
]


@pytest.fixture(scope="module")
def pairs():
    scenarios = [load_scenario(BASE, o) for o in OVERRIDES]
    singles = [simulate(**prepare(s)) for s in scenarios]
    return scenarios, singles, run_batch(scenarios)


def _series(result) -> dict[str, np.ndarray]:
    out = {}
    for f in dataclasses.fields(result):
        v = getattr(result, f.name)
        if isinstance(v, np.ndarray):
            out[f.name] = v
    for w, ws in result.wheels.items():
        for f in dataclasses.fields(ws):
            if f.name != "name":
                out[f"{w}.{f.name}"] = getattr(ws, f.name)
    for w, cs in result.control.items():
        for f in dataclasses.fields(cs):
            if f.name not in ("name", "kind"):
                out[f"control.{w}.{f.name}"] = getattr(cs, f.name)
    return out


def test_batch_is_bit_identical_to_simulate(pairs):
    scenarios, singles, batched = pairs
    for o, one, many in zip(OVERRIDES, singles, batched, strict=True):
        assert many.status == one.status == "ok", o
        assert many.steps == one.steps, o
        assert sorted(many.control) == sorted(one.control), o
        a, b = _series(one), _series(many)
        assert a.keys() == b.keys()
        for k in a:
            np.testing.assert_array_equal(b[k], a[k], err_msg=f"{o}: {k}")


def test_the_cases_exercise_the_controller(pairs):
    """The slip_pid cases activate, hold at low speed and release (the FSM's paths)."""
    _, singles, batched = pairs
    states = set()
    for one in singles[1:4]:
        for c in one.control.values():
            states |= set(c.state.tolist())
    assert {"active", "low_speed_hold", "off_low_speed"} <= states
    rear = batched[2].control
    np.testing.assert_array_equal(batched[2].wheels["RL"].brake_torque_cmd_nm,
                                  batched[2].wheels["RR"].brake_torque_cmd_nm)
    assert "RL" in rear and "RL" not in batched[3].control
    assert batched[4].time_s[-1] < 0.8  # cut by the duration, not stopped
    assert batched[4].speed()[-1] > 10.0


def test_on_result_streams_results(pairs):
    scenarios, singles, _ = pairs
    got = {}
    out = run_batch(scenarios[:2], on_result=lambda i, r: got.setdefault(i, r), max_copies=1)
    assert out == [None, None] and sorted(got) == [0, 1]
    np.testing.assert_array_equal(got[1].speed(), singles[1].speed())


def test_column_layout_matches_the_packing():
    for names, first in ((bc.PARAMS, "HAS"), (bc.STATE, "XI")):
        assert getattr(bn, first) == 0
        for i, name in enumerate(names):
            const = {"ki_h": "KI_H", "alpha_rate": "ALPHA_RATE", "alpha_lpf": "ALPHA_LPF",
                     "rho_off": "RHO_OFF", "rho_on": "RHO_ON", "tb_rate_max": "TB_MAX",
                     "v_on": "V_ON", "v_stop": "V_STOP", "h_v": "H_V", "v_min": "V_MIN",
                     "fsm": "FSM", "act": "ACT"}.get(name, name.upper())
            assert getattr(bn, const) == i, name


@pytest.mark.parametrize("name, overrides, why", [
    ("split_mu_no_abs.yaml", [], "uniform roads"),
    ("dry_100kmh_no_abs.yaml", ["sensors.omega_noise_radps=0.5"], "ideal sensor"),
    ("dry_100kmh_no_abs.yaml", ["driver.steer.profile=yaw_hold"], "straight"),
    ("dry_100kmh_magic_formula.yaml", [], "Burckhardt"),
])
def test_out_of_scope_scenarios_are_refused(name, overrides, why):
    s = load_scenario(ROOT / "scenarios" / name, overrides)
    assert why in unsupported(s)
    with pytest.raises(ValueError, match=why):
        run_batch([s])
