"""The contact law (brakesim.contact) against the plain-Python oracle tests/oracle/contact.py.

References: ``oracle.contact.contact_python`` (the contact as brakesim held it in plain
Python) with the oracle tyres of tests/oracle/tyre.py and the oracle road of
tests/oracle/road.py. Tolerances: one step, 1e-12 relative (the two differ only in the last
bits of libm functions); along a few hundred steps of a real vehicle, where both sides
carry their own state, 1e-9 relative (plus 1e-9 absolute on forces in N and 1e-12 on
states).
"""

import math
import random

import mujoco
import numpy as np
import pytest
from oracle.contact import contact_python as oracle_contact
from oracle.road import surface_index as oracle_surface_index
from oracle.tyre import MATH, burckhardt_forces, mf_forces

from brakesim import Patch, Road, RunOptions, Vehicle, simulate
from brakesim.contact import (
    CONTACT_KINEMATICS,
    CONTACT_PARAMS,
    CONTACT_STATE,
    WHEEL_CONTACT,
    ContactArrays,
    TyreContactParams,
    build_contact,
    contact_step,
    contact_step_python_tyres,
)
from brakesim.control import make_controller
from brakesim.core.records import CONTACT_OUT
from brakesim.tyre import Burckhardt, MagicFormula
from brakesim.tyre.table import tyre_table
from brakesim.vehicle import models_dir

MF62 = models_dir() / "tyres" / "MagicFormula62_Parameters.tir"


def oracle_forces(tyre):
    """The oracle law of a tyre, in the oracle's (old) inputs: ISO-W kappa, brakesim alpha."""
    if isinstance(tyre, MagicFormula):
        k = tyre._k
        return lambda kappa, alpha, fz: mf_forces(k, kappa, alpha, fz, MATH)
    c = tyre._c
    return lambda kappa, alpha, fz: burckhardt_forces(c, kappa, alpha, fz, MATH)


def random_wheels(rng, n):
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
    return sd, state


@pytest.mark.parametrize("model", ["burckhardt", "magic_formula"])
def test_one_step_matches_the_oracle_on_random_states(model):
    """Random wheel states, loads, slips and surfaces (split road with a patch)."""
    rng = random.Random(1)
    road = Road("dry_asphalt", right="snow", patches=[Patch(5.0, 10.0, "ice", "left")])
    base = Burckhardt() if model == "burckhardt" else MagicFormula.from_tir(MF62)
    tyres = [base.on_surface(s) for s in road.surfaces]
    pmu = [1.17, 0.19, 0.05]
    n = 4
    idx = [(10 * i, 10 * i + 3, 10 * i + 6, 10 * i + 9, 6 * (i + 1)) for i in range(n)]
    carcass = [(4e5, 1.5e5)] * n
    consts = (0.344, 0.3625, 158294.0, 200.0, 0.001, 0.5, 1.5, 8000.0, 0.002, 0.1)
    params = np.array([consts], dtype=CONTACT_PARAMS)[0]
    wheels = np.array([(*idx[i], *carcass[i]) for i in range(n)], dtype=WHEEL_CONTACT)
    table = tyre_table(tyres)
    for _ in range(200):
        sd, state = random_wheels(rng, n)
        states = np.array([tuple(s) for s in state], dtype=CONTACT_STATE)
        states_py = states.copy()
        xf_ref = [0.0] * (6 * (n + 1))
        out_ref = [[0.0] * 13 for _ in range(n)]
        e_ref, bad_ref = oracle_contact(sd, idx, carcass, consts, state,
                                        lambda x, y: oracle_surface_index(road, x, y),
                                        [oracle_forces(t) for t in tyres], pmu, xf_ref, out_ref)
        for step, st in ((contact_step, states), (contact_step_python_tyres, states_py)):
            xf = np.zeros(6 * (n + 1))
            out = np.zeros(n, dtype=CONTACT_OUT)
            c = ContactArrays(np.array([params]), wheels, st,
                              np.zeros(1, dtype=CONTACT_KINEMATICS),
                              np.array([road.record]), road.patch_records, table,
                              np.array(pmu), out)
            if step is contact_step:
                bad, e = step(np.array(sd), c, xf)
            else:
                bad, e = step(np.array(sd), c, tyres, xf)
            assert bad == bad_ref == -1
            np.testing.assert_allclose(xf, xf_ref, rtol=1e-12, atol=1e-9)
            got = out.view(np.float64).reshape(n, 13)
            np.testing.assert_allclose(got, out_ref, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(st.view(np.float64).reshape(n, 6), state,
                                       rtol=1e-12, atol=1e-15)
            assert e == pytest.approx(e_ref, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("tyre", [Burckhardt("dry_asphalt"), MagicFormula.from_tir(MF62)],
                         ids=["burckhardt", "magic_formula"])
def test_a_braked_full_car_matches_the_oracle_over_400_steps(tyre):
    """A full car braked from 20 m/s on a split road (MuJoCo stepping it with the compiled
    contact's forces): each step the compiled step, the Python-tyre step and the oracle,
    each with its own state, see the same sensordata."""
    car = Vehicle("full_car")
    d = car.new_data()
    road = Road("dry_asphalt", right="wet_asphalt", patches=[Patch(3.0, 5.0, "snow")])
    contact = build_contact(car, d, tyre, road, TyreContactParams())
    setup = contact.arrays
    car.set_speed(d, 20.0)
    mujoco.mj_forward(car.model, d)
    n = len(car.wheels)
    w = setup.wheels
    idx = [tuple(int(w[i][k]) for k in ("pos_adr", "vel_adr", "axis_adr", "omega_adr",
                                         "xfrc_adr")) for i in range(n)]
    carcass = [(float(w[i]["carcass_x_npm"]), float(w[i]["carcass_y_npm"])) for i in range(n)]
    p = setup.params[0]
    consts = tuple(float(p[name]) for name in CONTACT_PARAMS.names)
    state_ref = setup.states.view(np.float64).reshape(n, 6).tolist()
    states_py = setup.states.copy()
    forces_ref = [oracle_forces(t) for t in contact.tyres]
    xfrc = d.xfrc_applied.reshape(-1)
    for _ in range(400):
        sd = d.sensordata.copy()
        xf_ref = [0.0] * xfrc.size
        out_ref = [[0.0] * 13 for _ in range(n)]
        e_ref, bad_ref = oracle_contact(sd.tolist(), idx, carcass, consts, state_ref,
                                        lambda x, y: oracle_surface_index(road, x, y),
                                        forces_ref, list(setup.peak_mu), xf_ref, out_ref)
        xf_py = np.zeros(xfrc.size)
        out_py = np.zeros(n, dtype=CONTACT_OUT)
        bad_py, e_py = contact_step_python_tyres(
            sd, setup._replace(states=states_py, kinematics=setup.kinematics.copy(),
                               out=out_py), contact.tyres, xf_py)
        bad, e = contact_step(sd, setup, xfrc)
        assert bad == bad_py == bad_ref == -1
        for got_out, got_states, got_e in ((setup.out, setup.states, e), (out_py, states_py, e_py)):
            np.testing.assert_allclose(got_out.view(np.float64).reshape(n, 13), out_ref,
                                       rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(got_states.view(np.float64).reshape(n, 6), state_ref,
                                       rtol=1e-9, atol=1e-12)
            assert got_e == pytest.approx(e_ref, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(xfrc, xf_ref, rtol=1e-9, atol=1e-9)
        for wheel in car.wheels:  # brake every wheel with 600 N m
            d.qfrc_applied[wheel.spin_dof] = -600.0 * np.tanh(d.qvel[wheel.spin_dof])
        mujoco.mj_step(car.model, d)
    assert np.all(setup.out["slip"] > 0.01)  # the brakes really slipped the tyres
    assert set(setup.out["surface"]) <= {0.0, 1.0, 2.0}


def test_full_car_abs_run_matches_the_python_tyre_loop():
    """A split-mu ABS stop with steering: forces within 1e-6 N and positions within 1e-9 m
    of the plain-Python loop over 3 s; the same FSM states and torques."""
    car = Vehicle("full_car")

    def run(accelerate):
        ctrl = {w.name: make_controller("slip_pid", {"setpoint": 0.17}, wheel=w.name,
                                        is_front=w.is_front) for w in car.wheels}
        return simulate(vehicle=car, tyre=Burckhardt("dry_asphalt"),
                        road=Road("dry_asphalt", right="snow", patches=[Patch(20, 30, "ice")]),
                        v0_mps=27.8, duration_s=3.0, brake=lambda t: [2500, 2500, 1200, 1200],
                        steer=lambda t: 0.01, controllers=ctrl,
                        options=RunOptions(accelerate=accelerate))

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
        np.testing.assert_allclose(b.controller_torque_nm, a.controller_torque_nm, atol=1e-6)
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

    with pytest.raises(ValueError, match="cannot run compiled: the tyre is Other"):
        simulate(vehicle="quarter_car", tyre=Other(), v0_mps=10.0, duration_s=0.1,
                 options=RunOptions(accelerate=True))
