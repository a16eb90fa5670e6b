"""The compiled contact step (numba) against the plain-Python reference."""

import math
import random

import numpy as np
import pytest

from brakesim import Patch, Road, Vehicle, simulate
from brakesim.contact import N_OUT, ContactKernel, contact_python, numba_available
from brakesim.control import make_controller
from brakesim.tyre import Burckhardt

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is a dependency")


def test_one_step_matches_the_reference_on_random_states():
    """Random wheel states, loads, slips and surfaces: forces and states agree to 1e-12
    relative (the two differ only in the last bits of libm functions)."""
    rng = random.Random(1)
    road = Road("dry_asphalt", right="snow", patches=[Patch(5.0, 10.0, "ice")])
    tyres = [Burckhardt(s) for s in road.surfaces]
    pmu = [1.17, 0.19, 0.05]
    n = 4
    idx = [(10 * i, 10 * i + 3, 10 * i + 6, 10 * i + 9, 6 * (i + 1)) for i in range(n)]
    carcass = [(4e5, 1.5e5)] * n
    consts = (0.344, 0.3625, 158294.0, 200.0, 0.001, 0.5, 1.5, 8000.0, 0.002, 0.1)
    for _ in range(200):
        sd = []
        for _i in range(n):
            yaw = rng.uniform(-0.3, 0.3)
            v = rng.choice([rng.uniform(0.0, 0.4), rng.uniform(0.5, 1.5), rng.uniform(2, 40)])
            sd += [rng.uniform(0, 15), rng.uniform(-2, 2), rng.uniform(0.33, 0.37),
                   v * math.cos(yaw), v * math.sin(yaw) + rng.uniform(-1, 1),
                   rng.uniform(-0.1, 0.1), -math.sin(yaw), math.cos(yaw), 0.0,
                   v / 0.344 * rng.uniform(0.0, 1.1)]
        state = [[rng.uniform(-0.2, 1.0), rng.uniform(-0.1, 0.1), rng.uniform(0.002, 0.3),
                  rng.uniform(0.002, 0.6), rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01)]
                 for _ in range(n)]
        kern = ContactKernel(idx, carcass, consts, state, road, tyres, pmu)
        xf_ref = [0.0] * (6 * (n + 1))
        out_ref = [[0.0] * N_OUT for _ in range(n)]
        e_ref, bad_ref = contact_python(sd, idx, carcass, consts, state, road.surface_index,
                                        [t.forces for t in tyres], pmu, xf_ref, out_ref)
        xf = np.zeros(6 * (n + 1))
        e, bad = kern.step(np.array(sd), xf)
        assert bad == bad_ref == -1
        np.testing.assert_allclose(xf, xf_ref, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(kern.out[:n], out_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(kern.state, state, rtol=1e-12, atol=1e-15)
        assert e == pytest.approx(e_ref, rel=1e-12, abs=1e-9)


def test_full_car_abs_run_matches_the_reference():
    """A split-mu ABS stop with steering: forces within 1e-6 N and positions within 1e-9 m
    of the reference run over 3 s; the compiled slip controllers (used with ideal sensors)
    go through the same FSM states and ask for the same torques as brakesim.control's."""
    car = Vehicle("full_car")

    def run(accelerate):
        ctrl = {w.name: make_controller("slip_pid", {"setpoint": 0.17}, wheel=w.name,
                                        is_front=w.is_front) for w in car.wheels}
        return simulate(vehicle=car, tyre=Burckhardt("dry_asphalt"),
                        road=Road("dry_asphalt", right="snow", patches=[Patch(20, 30, "ice")]),
                        v0_mps=27.8, duration_s=3.0, brake=lambda t: [2500, 2500, 1200, 1200],
                        steer=lambda t: 0.01, controllers=ctrl, accelerate=accelerate)

    ref, fast = run(False), run(True)
    np.testing.assert_allclose(fast.x_m, ref.x_m, atol=1e-9)
    np.testing.assert_allclose(fast.y_m, ref.y_m, atol=1e-9)
    for name in ref.wheels:
        np.testing.assert_allclose(fast.wheels[name].fx_n, ref.wheels[name].fx_n, atol=1e-6)
        np.testing.assert_array_equal(fast.wheels[name].surface_index,
                                      ref.wheels[name].surface_index)
    assert fast.energy["tyre_J"] == pytest.approx(ref.energy["tyre_J"], rel=1e-9)
    for name in ref.control:
        a, b = ref.control[name], fast.control[name]
        np.testing.assert_array_equal(a.state, b.state)
        np.testing.assert_array_equal(a.active, b.active)
        np.testing.assert_allclose(b.controller_torque_nm, a.controller_torque_nm, atol=1e-6)
        np.testing.assert_allclose(b.setpoint, a.setpoint, rtol=1e-12)
        assert a.active.any()  # the controllers really regulated


def test_accelerate_true_refuses_a_tyre_with_no_compiled_twin():
    class Other:
        """A tyre model of the user's own (here delegating to Burckhardt): no compiled twin."""

        def __init__(self):
            self.base = Burckhardt("dry_asphalt")

        def __getattr__(self, name):
            return getattr(self.base, name)

        def on_surface(self, surface):
            return self

    with pytest.raises(ValueError, match="Burckhardt or Magic Formula"):
        simulate(vehicle="quarter_car", tyre=Other(), v0_mps=10.0, duration_s=0.1,
                 accelerate=True)


def test_magic_formula_forces_compiled_equal_the_plain_python_ones():
    """brakesim.tyre._mf_numba.mf_forces against MagicFormula.forces (math module) on a
    grid of slips, slip angles and loads for both shipped files and a snow-scaled tyre:
    equal to 1e-12 relative (the same equations in the same order)."""
    from brakesim.tyre import MagicFormula
    from brakesim.tyre._mf_numba import mf_forces
    from brakesim.vehicle import models_dir

    for name in ("PacejkaBook_Defaults.tir", "MagicFormula62_Parameters.tir"):
        path = models_dir() / "tyres" / name
        if not path.exists():
            continue
        for mf in (MagicFormula.from_tir(path), MagicFormula.from_tir(path).on_surface("snow")):
            k = np.array(mf._k)
            for kappa in np.linspace(-1.0, 0.3, 27):
                for alpha in np.linspace(-0.3, 0.3, 13):
                    for fz in (0.0, 800.0, 4000.0, 9000.0):
                        ref = mf.forces(float(kappa), float(alpha), fz)
                        got = mf_forces(k, float(kappa), float(alpha), fz)
                        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-9)


def test_full_car_magic_formula_run_matches_the_reference():
    """A 3 s Magic Formula ABS stop: the compiled loop within 1e-6 m and 1e-3 N of the
    plain-Python reference, the same FSM states."""
    from pathlib import Path

    from brakesim.runner import prepare
    from brakesim.scenario import load_scenario

    s = load_scenario(Path(__file__).resolve().parent.parent / "scenarios"
                      / "dry_100kmh_magic_formula.yaml", ["sim.duration_s=3"])
    ref = simulate(**prepare(s), accelerate=False)
    fast = simulate(**prepare(s))
    np.testing.assert_allclose(fast.x_m, ref.x_m, atol=1e-6)
    for name in ref.wheels:
        np.testing.assert_allclose(fast.wheels[name].fx_n, ref.wheels[name].fx_n, atol=1e-3)
    for name in ref.control:
        np.testing.assert_array_equal(fast.control[name].state, ref.control[name].state)
