"""The batched path against sim.simulate on the same scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from brakesim.batch import run_batch
from brakesim.metrics import summarize
from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate
from brakesim.sweep import flatten

BASE = "scenarios/dry_100kmh_no_abs.yaml"
OVERRIDES = [
    ["v0_kmh=40", "vehicle.mass_kg=1250", "sim.duration_s=5"],
    ["v0_kmh=45", "control.kind=slip_pid", "road.surface=wet_asphalt",
     "actuator.bandwidth_radps=40", "sim.duration_s=5"],
]


@pytest.fixture(scope="module")
def pairs():
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    scenarios = [load_scenario(root / BASE, o) for o in OVERRIDES]
    singles = [simulate(**prepare(s)) for s in scenarios]
    return scenarios, singles


def _kpis(result) -> dict:
    out = flatten(summarize(result))
    return {k: v for k, v in out.items() if k != "wall_time_s"}


def test_exact_batch_is_bit_identical(pairs):
    scenarios, singles = pairs
    batched = run_batch(scenarios, exact=True)
    for s, one, many in zip(scenarios, singles, batched, strict=True):
        assert many.status == one.status == "ok"
        assert _kpis(many) == _kpis(one), s.name
        np.testing.assert_array_equal(many.speed(), one.speed())
        for w in one.wheels:
            np.testing.assert_array_equal(many.wheel(w).slip, one.wheel(w).slip)
            np.testing.assert_array_equal(many.wheel(w).fz_n, one.wheel(w).fz_n)
            np.testing.assert_array_equal(many.wheel(w).brake_torque_nm,
                                          one.wheel(w).brake_torque_nm)
        for w, c in one.control.items():
            np.testing.assert_array_equal(many.control[w].measured, c.measured)
            np.testing.assert_array_equal(many.control[w].state, c.state)


def test_fast_batch_matches_to_tolerance(pairs):
    """numpy's expm1/arctan/hypot differ from math's in the last bit: 1e-9 relative."""
    scenarios, singles = pairs
    for one, many in zip(singles, run_batch(scenarios, exact=False), strict=True):
        a, b = _kpis(many), _kpis(one)
        assert a.keys() == b.keys()
        for k, v in b.items():
            if isinstance(v, float):
                assert a[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k
            else:
                assert a[k] == v, k


def test_out_of_scope_scenarios_are_refused():
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    s = load_scenario(root / "scenarios" / "split_mu_no_abs.yaml")
    with pytest.raises(ValueError, match="uniform roads"):
        run_batch([s])
