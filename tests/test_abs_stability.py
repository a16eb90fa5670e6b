"""The shipped ABS stops with production sensing (the default): no limit cycle, no lock
above the hand-over, a first cycle without overshoot, the rear following the front.

References, each stated where it is used, none taken from the code under test's output:

- limit cycle: :func:`brakesim.metrics.slip_oscillation` (the slip's half peak-to-peak in
  0.5 s windows while the controller is active above its hand-over speed + 0.5 m/s,
  leaving out 1.0 s after each activation and after each change of surface) at most 0.03
  on every wheel (the floor brake-control engineers call ringing; the metric itself is
  checked against sinusoids of known amplitude in ``tests/test_metrics_oscillation.py``);
- lock: no time at slip > 0.9 above the hand-over speed;
- first cycle on ``dry_100kmh``: every wheel's slip at most 0.25 in the first second of
  control (the set-point is 0.17; the dry Burckhardt curve falls 3 % from its peak by
  0.25);
- rear relative slip: RMS of lambda_f - lambda_r over the rear controller's whole active
  window at most 0.02.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brakesim.metrics import LIMIT_CYCLE_SLIP, slip_oscillation, summarize
from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
_CACHE: dict = {}


def run(name: str):
    if name not in _CACHE:
        result = simulate(**prepare(load_scenario(SCENARIOS / f"{name}.yaml")))
        _CACHE[name] = result, summarize(result)
    return _CACHE[name]


#: known shortfalls, each said in the README: a slow wander of the Magic Formula tyre's
#: flat peak at 5-10 m/s, the roll and touchdown of a lifted wheel in the turn, the
#: recovery from the lock the EMB's release rate imposes after the drop to snow
SHORT_OF = {
    "dry_100kmh_magic_formula": "slip wanders +-0.04 at 1.5 Hz on the flat MF peak, 10-5 m/s",
    "braking_in_turn": "load swings of a lifted and landing wheel at 12-5 m/s",
    "mu_jump_dry_to_snow": "the spin-up after the 0.44 s lock the 5 kN m/s release imposes",
}
STOPS = ["dry_100kmh", "wet_100kmh", "snow_100kmh", "ice_50kmh", "cobblestone_100kmh",
         "split_mu", "quarter_car_dry_100kmh", "repeated_braking_dry", "repeated_braking_snow",
         "rear_relative_slip", "rear_relative_slip_front_pid", *SHORT_OF]


#: repeated_braking_dry's applications are too short to leave a window after their first
#: 1.0 s of activity: nothing to measure
MEASURED = [n for n in STOPS if n != "repeated_braking_dry"]


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=SHORT_OF[n]))
    if n in SHORT_OF else n for n in MEASURED])
def test_no_limit_cycle(name):
    result, _ = run(name)
    worst = {w: o.half_amplitude for w, o in slip_oscillation(result).items() if o is not None}
    assert worst, "no wheel was measured"
    assert max(worst.values()) <= LIMIT_CYCLE_SLIP, worst


@pytest.mark.parametrize("name", [n for n in STOPS if n != "mu_jump_dry_to_snow"])
def test_no_lock_above_the_hand_over(name):
    _, summary = run(name)
    locked = {w: e["locked_time_s"] for w, e in summary["wheels"].items()}
    assert max(locked.values()) == 0.0, locked


def test_first_cycle_without_overshoot():
    result, _ = run("dry_100kmh")
    t = result.time_s
    for name, c in result.control.items():
        k = int(np.argmax(c.active))
        first = (t >= t[k]) & (t < t[k] + 1.0)
        assert result.wheels[name].slip[first].max() <= 0.25, name


@pytest.mark.parametrize("name", ["rear_relative_slip", "rear_relative_slip_front_pid"])
def test_rear_follows_the_front(name):
    result, _ = run(name)
    active = result.control["R"].active.astype(bool)
    diff = result.wheels["F"].slip[active] - result.wheels["R"].slip[active]
    assert np.sqrt(np.mean(diff**2)) <= 0.02
