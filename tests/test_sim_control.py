"""What a controller sees in the stepping loop: fresh, consistent measurements."""

import numpy as np

from brakesim import EmbParams, RunOptions, Vehicle, simulate
from brakesim.tyre import Burckhardt


class Recorder:
    """A controller that passes the driver through and keeps what it was shown.

    ``simulate`` runs its own copy of every controller (the caller's object is never
    changed), so the copy shares ``seen`` with the original: the test reads it there.
    """

    kind = "recorder"

    def __init__(self, sample_time_s=0.001):
        self.sample_time_s = sample_time_s
        self.seen = []
        self.reset()

    def __deepcopy__(self, memo):
        twin = type(self)(self.sample_time_s)
        twin.seen = self.seen
        return twin

    def reset(self):
        self.state, self.active, self.setpoint, self.measured = "off", False, 0.0, 0.0
        self.driver_torque_nm = self.controller_torque_nm = 0.0

    def update(self, m):
        self.seen.append(m)
        return m.driver_torque_nm


def test_measurements_match_the_logged_wheel_state():
    """Ideal sensors: omega and slip equal the logged values of the same step, and the
    wheel acceleration equals the backward difference of omega r over one period
    (to 1e-9 relative)."""
    rec = Recorder()
    res = simulate(vehicle=Vehicle("quarter_car", actuators=EmbParams(rate_limit_nmps=2e4)),
                   tyre=Burckhardt("dry_asphalt"), road="dry_asphalt", v0_mps=20.0,
                   duration_s=1.0, brake=lambda t: [min(1500.0, 3000.0 * t)],
                   controllers={"W": rec}, options=RunOptions(accelerate=False))
    w = res.wheel("W")
    omega = np.array([m.omega_radps for m in rec.seen])
    np.testing.assert_allclose(omega, w.omega_radps, rtol=1e-12)
    accel = np.array([m.wheel_accel_mps2 for m in rec.seen])
    expected = np.diff(w.omega_radps) * 0.3 / 0.001
    np.testing.assert_allclose(accel[1:], expected, rtol=1e-9, atol=1e-9)
    assert np.min(accel) < -5.0  # the wheel really decelerates: the check is not vacuous
    applied = np.array([m.applied_torque_nm for m in rec.seen])
    np.testing.assert_allclose(applied, w.brake_torque_nm, rtol=1e-12)


def test_controller_runs_at_its_own_period_with_zero_order_hold():
    """A 5 ms controller is called every 5th step and its demand is held in between."""
    rec = Recorder(sample_time_s=0.005)
    res = simulate(vehicle="quarter_car", tyre=Burckhardt("dry_asphalt"), road="dry_asphalt",
                   v0_mps=20.0, duration_s=0.5, brake=lambda t: [1000.0 * t],
                   controllers={"W": rec})
    assert len(rec.seen) == int(np.ceil(res.steps / 5))
    times = np.array([m.t_s for m in rec.seen])
    np.testing.assert_allclose(np.diff(times), 0.005, atol=1e-9)


def test_reusing_controllers_and_sensors_gives_the_same_run():
    """simulate() resets controllers and sensors: two runs with the same objects (noisy,
    seeded sensors) are bit-identical."""
    from brakesim.control import make_controller
    from brakesim.sensors import SensorParams, Sensors

    car = Vehicle("full_car")
    ctrl = {w.name: make_controller("slip_pid", {}, wheel=w.name, is_front=w.is_front)
            for w in car.wheels}
    sensors = Sensors(SensorParams(omega_noise_std_radps=0.2, seed=3))

    def run():
        return simulate(vehicle=car, tyre=Burckhardt("dry_asphalt"), road="dry_asphalt",
                        v0_mps=25.0, duration_s=1.0, brake=lambda t: [2500, 2500, 1200, 1200],
                        controllers=ctrl, sensors=sensors)

    a, b = run(), run()
    for name in a.wheels:
        np.testing.assert_array_equal(a.wheels[name].brake_torque_cmd_nm,
                                      b.wheels[name].brake_torque_cmd_nm)
        assert a.control[name].active.any()


class Constant(Recorder):
    """Asks for 300 N m, or less when the driver asks for less (an ABS never adds)."""

    def update(self, m):
        self.seen.append(m)
        return min(300.0, m.driver_torque_nm)


def test_held_demand_never_exceeds_the_driver():
    """A 5 ms controller holds its demand between samples, but when the driver releases
    the EMB input follows the driver at once, not at the next sample."""
    ctrl = Constant(sample_time_s=0.005)
    release = 0.1015
    res = simulate(vehicle=Vehicle("quarter_car", actuators=EmbParams(rate_limit_nmps=1e9)),
                   tyre=Burckhardt("dry_asphalt"), road="dry_asphalt", v0_mps=20.0,
                   duration_s=0.2, brake=lambda t: [500.0 if t < release else 0.0],
                   controllers={"W": ctrl}, options=RunOptions(accelerate=False))
    w = res.wheel("W")
    before = (res.time_s > 0.05) & (res.time_s < release)
    np.testing.assert_allclose(w.brake_torque_cmd_nm[before], 300.0)  # held between samples
    after = res.time_s >= release
    assert np.all(w.brake_torque_cmd_nm[after] == 0.0)
