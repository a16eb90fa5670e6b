"""The controller registry: kinds, union records, the compiled dispatch, compile_bank.

References: each kind's own Python controller class (which runs the kind's kernel on its
own 1-element records), so the dispatch through the union records must give the very same
numbers (bit equality: the same compiled law on the same inputs); and, with
``NUMBA_DISABLE_JIT=1``, the plain-Python oracle of tests/oracle/control.py within 1e-12.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from factories import make_measurement

from brakesim.control import KINDS, make_controller, params_class, registry
from brakesim.control.slip import SlipPidController, SlipPidParams
from brakesim.core.records import CONTROL_INPUT, MEASUREMENT, TELEMETRY

H = 0.001


def _all_kinds():
    """One controller of every registered kind (a rear wheel for each: relative_slip)."""
    return [make_controller(k, None, wheel=f"R{i}", is_front=False, sample_time_s=H)
            for i, k in enumerate(registry.KINDS)]


def test_kinds_codes_and_union_records():
    assert list(registry.KINDS)[:4] == ["slip_pid", "relative_slip", "deceleration",
                                        "rule_based"]
    assert registry.CODES == {k: j for j, k in enumerate(registry.KINDS)}
    assert KINDS == ("none", *registry.KINDS)
    for kind, mod in registry.KINDS.items():
        assert mod.KIND == kind
        assert registry.CONTROLLER_PARAMS[kind] == mod.PARAMS
        assert registry.CONTROLLER_STATE[kind] == mod.STATE
        assert registry.mode_names(kind) == mod.MODES
        assert params_class(kind) is mod.PARAMS_CLASS
    assert registry.mode_names("none") == ("off",)
    root = Path(registry.__file__).resolve().parents[2]
    assert all((root / path).is_file() for path in registry.SOURCES)
    assert {f"brakesim/control/{m.__name__.rsplit('.', 1)[1]}.py"
            for m in registry.KINDS.values()} <= set(registry.SOURCES)


def test_bank_dispatch_equals_each_controllers_own_update():
    ctrls = _all_kinds()
    own = _all_kinds()
    bank, why = registry.compile_bank(ctrls)
    assert why == "" and bank.codes.tolist() == list(range(len(registry.KINDS)))
    m = np.zeros(1, MEASUREMENT)
    c = np.zeros(1, CONTROL_INPUT)
    tel = np.zeros(1, TELEMETRY)
    for k in range(1500):
        slip = 0.05 + 0.3 * (k % 300) / 300
        t_dr = 0.0 if 700 <= k < 800 else 1500.0
        meas = make_measurement(slip, 20.0 - 0.01 * k, t_dr, t_s=k * H,
                                wheel_accel_mps2=-30.0 * np.sin(k / 20.0))
        m[0] = meas[1:6]
        c[0] = (meas[0],) + meas[6:] + (0.0,)
        for i, ctrl in enumerate(own):
            u = registry.update(bank.codes[i], bank.params[i], bank.state[i], m[0], c[0],
                                tel[0])
            assert u == ctrl.update(meas), (k, ctrl.kind)
            assert registry.mode_names(ctrl.kind)[tel[0]["mode"]] == ctrl.state
            assert (tel[0]["setpoint"], tel[0]["measured"], tel[0]["controller_torque_nm"]) \
                == (ctrl.setpoint, ctrl.measured, ctrl.controller_torque_nm)
    # the controllers handed to compile_bank were not touched
    assert all(a.state == "off" for a in ctrls)
    fresh = _all_kinds()
    for a, b in zip(ctrls, fresh, strict=True):
        assert a.state_array.tobytes() == b.state_array.tobytes()


def test_bank_of_fresh_state_and_none():
    ctrls = [None, *_all_kinds()[:2], None]
    bank, why = registry.compile_bank(ctrls, ["FL", "FR", "RL", "RR"])
    assert why == "" and bank.codes.tolist() == [-1, 0, 1, -1]
    assert bank.params.dtype == registry.CONTROLLER_PARAMS
    assert bank.state.dtype == registry.CONTROLLER_STATE
    assert bank.state[1]["slip_pid"].tobytes() == ctrls[1].initial_state()[0].tobytes()
    assert bank.params[2]["relative_slip"].tobytes() == ctrls[2].params_record()[0].tobytes()


class MyController:
    kind = "mine"
    sample_time_s = H

    def reset(self):
        pass

    def update(self, m):
        return 0.0


class MySlip(SlipPidController):
    pass


@pytest.mark.parametrize("mine, name", [(MyController(), "MyController"),
                                        (MySlip(SlipPidParams(), wheel="FR",
                                                sample_time_s=H), "MySlip")])
def test_python_controllers_run_in_the_host_loop(mine, name):
    ctrls = [_all_kinds()[0], mine]
    bank, why = registry.compile_bank(ctrls, ["FL", "FR"])
    assert list(bank.codes) == [registry.CODES[ctrls[0].kind], -1]  # FL still compiled
    assert why == f"controller FR is {name}, a Python class: runs in the host loop"


def test_one_object_on_two_wheels_runs_in_the_host_loop():
    c = _all_kinds()[0]
    bank, why = registry.compile_bank([c, c], ["FL", "FR"])
    assert list(bank.codes) == [-1, -1] and "FR" in why and "FL" in why


def test_plain_python_mode_runs_the_same_law():
    """With NUMBA_DISABLE_JIT=1 the kernels and the dispatch run as plain Python: a stop
    through the registry agrees with the oracle within 1e-12 N m (modes identical)."""
    code = r'''
import numpy as np, numba
assert numba.config.DISABLE_JIT
import test_control_oracle as t
from oracle.control import ORACLES, make_oracle
from brakesim.control import make_controller, registry
from brakesim.core.records import CONTROL_INPUT, MEASUREMENT, TELEMETRY
for kind in ORACLES:
    ctrl = make_controller(kind, None, wheel="RL", is_front=False, sample_time_s=t.H)
    ref = make_oracle(ctrl)
    bank, why = registry.compile_bank([ctrl])
    m, c, tel = np.zeros(1, MEASUREMENT), np.zeros(1, CONTROL_INPUT), np.zeros(1, TELEMETRY)
    for meas in t._measurements(1500):
        m[0] = meas[1:6]; c[0] = (meas[0],) + meas[6:] + (0.0,)
        u = registry.update(bank.codes[0], bank.params[0], bank.state[0], m[0], c[0], tel[0])
        u_own = ctrl.update(meas)
        assert abs(u - ref.update(meas)) <= 1e-12 and u == u_own, (kind, meas.t_s)
        assert registry.mode_names(kind)[tel[0]["mode"]] == ref.state == ctrl.state
print("ok")
'''
    here = Path(__file__).parent
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1",
           "PYTHONPATH": os.pathsep.join([str(here), *sys.path])}
    out = subprocess.run([sys.executable, "-c", code], cwd=here, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().endswith("ok")
