"""Burckhardt friction curves and their combined-slip tyre.

References: the coefficient table (Kiencke & Nielsen 2005) copied below, the closed-form
curve, dense grids and scipy's bounded scalar minimiser; Coulomb friction (force opposes the
sliding velocity) for the locked wheel.
"""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from brakesim.tyre import SURFACES, Burckhardt, TyreModel, peak_mu, peak_slip

TABLE = {
    "dry_asphalt": (1.2801, 23.99, 0.52),
    "wet_asphalt": (0.857, 33.822, 0.347),
    "dry_concrete": (1.1973, 25.168, 0.5373),
    "cobblestone": (1.3713, 6.4565, 0.6691),
    "wet_cobblestone": (0.4004, 33.708, 0.1204),
    "snow": (0.1946, 94.129, 0.0646),
    "ice": (0.05, 306.39, 0.0),
}


def mu_ref(surface: str, lam):
    c1, c2, c3 = TABLE[surface]
    return c1 * (1.0 - np.exp(-c2 * lam)) - c3 * lam


def test_table_matches_published_coefficients():
    assert set(SURFACES) == set(TABLE)
    for name, (c1, c2, c3) in TABLE.items():
        c = SURFACES[name]
        assert (c.c1, c.c2, c.c3) == (c1, c2, c3)


@pytest.mark.parametrize("surface", sorted(TABLE))
def test_mu_at_lock_is_closed_form(surface):
    c1, c2, c3 = TABLE[surface]
    expected = c1 * (1.0 - math.exp(-c2)) - c3
    tyre = Burckhardt(surface)
    assert tyre.mu(1.0) == pytest.approx(expected, rel=1e-12)
    assert tyre.mu(-1.0) == pytest.approx(-expected, rel=1e-12)  # antisymmetric driving slip
    fx, fy = tyre.forces(-1.0, 0.0, 3000.0)
    assert fx == pytest.approx(-expected * 3000.0, rel=1e-12)
    assert fy == 0.0


@pytest.mark.parametrize("surface", sorted(TABLE))
def test_peak_mu_and_slip_match_numerical_maximum(surface):
    res = minimize_scalar(
        lambda lam: -mu_ref(surface, lam),
        bounds=(0.0, 1.0),
        method="bounded",
        options={"xatol": 1e-12},
    )
    grid = np.linspace(0.0, 1.0, 200_001)
    numeric = max(-res.fun, float(mu_ref(surface, grid).max()))
    assert peak_mu(surface) == pytest.approx(numeric, abs=1e-6)
    if TABLE[surface][2] == 0.0:
        return  # monotonic curve that saturates in floating point: see test_ice_peaks_at_lock
    # the peak is flat, so its slip is only defined to about sqrt(1e-12 / curvature)
    assert peak_slip(surface) == pytest.approx(
        float(grid[np.argmax(mu_ref(surface, grid))]), abs=1e-4
    )
    assert mu_ref(surface, peak_slip(surface)) == pytest.approx(peak_mu(surface), rel=1e-12)


def test_ice_peaks_at_lock():
    assert peak_slip("ice") == 1.0  # c3 = 0: monotonic curve


def test_unknown_surface_lists_known_names():
    with pytest.raises(ValueError) as err:
        Burckhardt("lava")
    msg = str(err.value)
    assert "'lava'" in msg
    for name in TABLE:
        assert name in msg
    with pytest.raises(ValueError, match="lava"):
        peak_mu("lava")


@pytest.mark.parametrize("surface", ["dry_asphalt", "snow", "cobblestone"])
def test_combined_slip_magnitude_and_direction(surface):
    tyre = Burckhardt(surface)
    rng = np.random.default_rng(1)
    kappa = rng.uniform(-1.0, 0.0, 500)
    alpha = rng.uniform(-0.3, 0.3, 500)
    fz = rng.uniform(500.0, 8000.0, 500)
    fx, fy = tyre.steady_state_forces(kappa, -alpha, fz)  # ISO-W slip angle -alpha
    # documented rule: slip vector (lambda cos(alpha), sin(alpha)) in brakesim's alpha,
    # force magnitude mu(s) fz
    s = np.hypot(-kappa * np.cos(alpha), np.sin(alpha))
    np.testing.assert_allclose(np.hypot(fx, fy), mu_ref(surface, s) * fz, rtol=1e-12)
    np.testing.assert_allclose(
        np.arctan2(fy, -fx), np.arctan2(np.sin(alpha), -kappa * np.cos(alpha)), atol=1e-12
    )
    assert np.all(fx <= 0.0)  # braking
    assert np.all(np.sign(fy) == np.sign(alpha))  # positive alpha, positive fy


def test_zero_slip_angle_is_pure_slip():
    tyre = Burckhardt("wet_asphalt")
    kappa = np.linspace(-1.0, 1.0, 401)
    fx, fy = tyre.steady_state_forces(kappa, 0.0, 4000.0)
    np.testing.assert_allclose(
        fx, np.sign(kappa) * mu_ref("wet_asphalt", np.abs(kappa)) * 4000.0, rtol=1e-12, atol=1e-9
    )
    np.testing.assert_array_equal(fy, 0.0)
    np.testing.assert_allclose(fx, -fx[::-1], atol=1e-9)  # antisymmetric in kappa


def test_locked_wheel_force_opposes_sliding_velocity():
    tyre = Burckhardt("dry_asphalt")
    alpha = 0.2
    fx, fy = tyre.forces(-1.0, -alpha, 5000.0)  # ISO-W slip angle -alpha
    # wheel-centre velocity in the wheel frame: v_x = cos(alpha), v_y = -sin(alpha)
    c1, c2, c3 = TABLE["dry_asphalt"]
    mu1 = c1 * (1.0 - math.exp(-c2)) - c3
    assert fx == pytest.approx(-mu1 * 5000.0 * math.cos(alpha), rel=1e-12)
    assert fy == pytest.approx(mu1 * 5000.0 * math.sin(alpha), rel=1e-12)


def test_zero_slip_limit_is_smooth():
    tyre = Burckhardt("ice")
    assert tyre.forces(0.0, 0.0, 3000.0) == (0.0, 0.0)
    c1, c2, c3 = TABLE["ice"]
    for k in (-1e-15, -1e-10, -1e-7):
        fx, fy = tyre.forces(k, 0.0, 3000.0)
        # mu(s)/s -> c1 c2 - c3; at s = 1e-7 the next term is c2 s / 2 = 1.5e-5 relative
        assert fx == pytest.approx((c1 * c2 - c3) * k * 3000.0, rel=2e-5)
        assert fy == 0.0
    fx, fy = tyre.steady_state_forces(np.zeros(3), np.zeros(3), np.full(3, 1000.0))
    assert np.all(np.isfinite(fx)) and np.all(fx == 0.0) and np.all(fy == 0.0)


def test_zero_and_negative_load_give_zero_force():
    tyre = Burckhardt()
    assert tyre.forces(-0.2, 0.1, 0.0) == (0.0, 0.0)
    fx, fy = tyre.forces(-0.2, 0.1, -50.0)
    assert fx == 0.0 and fy == 0.0


def test_scalar_path_equals_array_path():
    tyre = Burckhardt("dry_concrete")
    rng = np.random.default_rng(7)
    kappa = rng.uniform(-1.2, 1.2, 300)
    alpha = rng.uniform(-0.5, 0.5, 300)
    fz = rng.uniform(-100.0, 9000.0, 300)
    fx, fy = tyre.steady_state_forces(kappa, alpha, fz)
    scalar = np.array(
        [
            tyre.forces(float(k), float(a), float(f))
            for k, a, f in zip(kappa, alpha, fz, strict=True)
        ]
    )
    np.testing.assert_allclose(scalar[:, 0], fx, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(scalar[:, 1], fy, rtol=1e-12, atol=1e-9)


def test_broadcasting_and_float_outputs():
    tyre = Burckhardt()
    fx, fy = tyre.steady_state_forces(np.linspace(-1, 0, 5)[:, None], np.array([0.0, 0.1]), 4e3)
    assert fx.shape == fy.shape == (5, 2)
    fx, fy = tyre.steady_state_forces(-0.1, 0.0, 4000.0)
    assert isinstance(fx, float) and isinstance(fy, float)


def test_interface_and_parameters():
    tyre = Burckhardt("snow", relaxation_length_x_m=0.3, relaxation_length_y_m=0.6)
    assert isinstance(tyre, TyreModel)
    assert tyre.unloaded_radius_m is None
    assert "snow" in tyre.name
    assert tyre.relaxation_length_x(4000.0) == 0.3
    assert tyre.relaxation_length_y(4000.0) == 0.6
    assert tyre.peak_mu_x(4000.0) == peak_mu("snow")
    ice = tyre.on_surface("ice")
    assert isinstance(ice, Burckhardt) and ice.surface == "ice"
    assert ice.relaxation_length_x(1.0) == 0.3 and ice.relaxation_length_y(1.0) == 0.6
    with pytest.raises(ValueError, match="positive"):
        Burckhardt("snow", relaxation_length_x_m=0.0)


def test_iso_w_slip_angle():
    """ISO-W at the public API (as MFeval): tan(alpha) = v_y / |v_x|, so a positive slip angle
    (the wheel sliding to the left) gives a force to the right, fy < 0."""
    tyre = Burckhardt("dry_asphalt")
    fx, fy = tyre.forces(-0.05, 0.05, 4000.0)
    assert fx < 0.0 and fy < 0.0
    assert tyre.forces(0.0, -0.05, 4000.0)[1] == -tyre.forces(0.0, 0.05, 4000.0)[1]


@pytest.mark.parametrize("surface", ["dry_asphalt", "snow", "ice"])
def test_kernel_matches_the_oracle(surface):
    """burckhardt_forces (internal signs), the tyre table's tyre_forces and the public ISO-W
    methods against the plain-Python oracle tests/oracle/tyre.py on a grid: 1e-12 relative."""
    from oracle.tyre import NUMPY
    from oracle.tyre import burckhardt_forces as oracle

    from brakesim.tyre.burckhardt import burckhardt_forces
    from brakesim.tyre.table import tyre_forces, tyre_table

    tyre = Burckhardt(surface)
    row = tyre_table([tyre])[0]
    kappa = np.linspace(-1.2, 0.5, 35)[:, None, None]
    alpha = np.linspace(-0.5, 0.5, 21)[None, :, None]
    fz = np.array([-10.0, 0.0, 900.0, 6000.0])[None, None, :]
    fx_ref, fy_ref = oracle(tyre._c, *np.broadcast_arrays(kappa, -alpha, fz), NUMPY)
    fx, fy = tyre.steady_state_forces(kappa, alpha, fz)
    np.testing.assert_allclose(fx, fx_ref, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(fy, fy_ref, rtol=1e-12, atol=1e-9)
    for k, a, f in [(-0.1, 0.05, 4000.0), (-1.0, -0.3, 9000.0), (0.0, 0.0, 800.0)]:
        ref = oracle(tyre._c, k, -a, f, NUMPY)
        np.testing.assert_allclose(tyre.forces(k, a, f), ref, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(burckhardt_forces(tyre.record, -k, -a, f), ref,
                                   rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(tyre_forces(row, -k, -a, f), ref, rtol=1e-12, atol=1e-9)
