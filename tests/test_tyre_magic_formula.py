"""Magic Formula 6.1 / 6.2 against references written here from the book's equations.

The coefficients are read from the file text with a tiny regex parse independent of
brakesim's .tir reader. References: Pacejka (2012) eqs. (4.E9)-(4.E67) transcribed in their
simplest form for the terms each check needs; Burckhardt peak friction from the published
coefficients for the surface scaling.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from brakesim.tyre import MagicFormula, TyreModel

DATA = Path(__file__).resolve().parents[1] / "models" / "tyres"  # shipped .tir files
BOOK = DATA / "PacejkaBook_Defaults.tir"
MF62 = DATA / "MagicFormula62_Parameters.tir"



def raw_numbers(path: Path) -> dict[str, float]:
    out = {}
    for line in path.read_text().splitlines():
        m = re.match(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([-+0-9.eE]+)", line)
        if m:
            out[m.group(1).upper()] = float(m.group(2))
    return out


def mu_burckhardt(c1, c2, c3):
    lam = min(max(math.log(c1 * c2 / c3) / c2, 0.0), 1.0) if c3 > 0 else 1.0
    return c1 * (1 - math.exp(-c2 * lam)) - c3 * lam


def ref_fx0(p: dict, kappa, fz, pressure_pa):
    """Pure longitudinal force (4.E9)-(4.E18), zero camber, all scaling factors 1."""
    fz0 = p["FNOMIN"]
    dfz = (fz - fz0) / fz0
    dpi = (pressure_pa - p["NOMPRES"]) / p["NOMPRES"]
    c = p["PCX1"]
    mu = (p["PDX1"] + p["PDX2"] * dfz) * (1 + p["PPX3"] * dpi + p["PPX4"] * dpi**2)
    d = mu * fz
    kx = (
        fz
        * (p["PKX1"] + p["PKX2"] * dfz)
        * math.exp(p["PKX3"] * dfz)
        * (1 + p["PPX1"] * dpi + p["PPX2"] * dpi**2)
    )
    b = kx / (c * d)
    shx = p["PHX1"] + p["PHX2"] * dfz
    svx = fz * (p["PVX1"] + p["PVX2"] * dfz)
    k = np.asarray(kappa) + shx
    e = (p["PEX1"] + p["PEX2"] * dfz + p["PEX3"] * dfz**2) * (1 - p["PEX4"] * np.sign(k))
    e = np.minimum(e, 1.0)
    return d * np.sin(c * np.arctan(b * k - e * (b * k - np.arctan(b * k)))) + svx


def ref_combined(p: dict, kappa, alpha, fz, pressure_pa):
    """Combined-slip (fx, fy) at zero camber: (4.E19)-(4.E30), (4.E50)-(4.E67).

    Scaling factors 1; ``kappa``, ``alpha`` ISO-W, as the file's coefficients and MFeval.
    """
    kappa, alpha = np.broadcast_arrays(np.asarray(kappa, float), np.asarray(alpha, float))
    fz0 = p["FNOMIN"]
    dfz = (fz - fz0) / fz0
    dpi = (pressure_pa - p["NOMPRES"]) / p["NOMPRES"]
    a = np.tan(alpha)
    # pure lateral
    kya = (
        p["PKY1"]
        * fz0
        * (1 + p["PPY1"] * dpi)
        * np.sin(p["PKY4"] * np.arctan(fz / (p["PKY2"] * fz0 * (1 + p["PPY2"] * dpi))))
    )
    ay = a + p["PHY1"] + p["PHY2"] * dfz
    muy = (p["PDY1"] + p["PDY2"] * dfz) * (1 + p["PPY3"] * dpi + p["PPY4"] * dpi**2)
    dy = muy * fz
    cy = p["PCY1"]
    ey = np.minimum((p["PEY1"] + p["PEY2"] * dfz) * (1 - p["PEY3"] * np.sign(ay)), 1.0)
    by = kya / (cy * dy)
    fy0 = dy * np.sin(cy * np.arctan(by * ay - ey * (by * ay - np.arctan(by * ay)))) + fz * (
        p["PVY1"] + p["PVY2"] * dfz
    )
    # longitudinal weighting
    bxa = p["RBX1"] * np.cos(np.arctan(p["RBX2"] * kappa))
    exa = min(p["REX1"] + p["REX2"] * dfz, 1.0)
    shxa = p["RHX1"]

    def g(b, x, c, e):
        return np.cos(c * np.arctan(b * x - e * (b * x - np.arctan(b * x))))

    gxa = g(bxa, a + shxa, p["RCX1"], exa) / g(bxa, shxa, p["RCX1"], exa)
    # lateral weighting and kappa-induced side force
    byk = p["RBY1"] * np.cos(np.arctan(p["RBY2"] * (a - p["RBY3"])))
    eyk = min(p["REY1"] + p["REY2"] * dfz, 1.0)
    shyk = p["RHY1"] + p["RHY2"] * dfz
    gyk = g(byk, kappa + shyk, p["RCY1"], eyk) / g(byk, shyk, p["RCY1"], eyk)
    dvyk = muy * fz * (p["RVY1"] + p["RVY2"] * dfz) * np.cos(np.arctan(p["RVY4"] * a))
    svyk = dvyk * np.sin(p["RVY5"] * np.arctan(p["RVY6"] * kappa))
    return gxa * ref_fx0(p, kappa, fz, pressure_pa), gyk * fy0 + svyk


@pytest.fixture(scope="module")
def book():
    return MagicFormula.from_tir(BOOK)


@pytest.fixture(scope="module")
def mf62():
    return MagicFormula.from_tir(MF62)


def test_book_file_has_no_shifts_or_curvatures():
    p = raw_numbers(BOOK)
    zero = [
        "PHX1",
        "PHX2",
        "PVX1",
        "PVX2",
        "PEX1",
        "PEX2",
        "PEX3",
        "PEX4",
        "PHY1",
        "PHY2",
        "PVY1",
        "PVY2",
        "PEY1",
        "PEY2",
        "PEY3",
        "REX1",
        "REX2",
        "RHX1",
        "REY1",
        "REY2",
        "RHY1",
        "RHY2",
        "RVY1",
        "RVY2",
        "PKX2",
        "PKX3",
    ]
    assert {k: p[k] for k in zero} == dict.fromkeys(zero, 0.0)
    assert p["NOMPRES"] == p["INFLPRES"]


@pytest.mark.parametrize("fz", [4000.0, 6000.0, 2500.0])
def test_pure_longitudinal_is_d_sin_c_atan_b_kappa(book, fz):
    p = raw_numbers(BOOK)
    dfz = (fz - p["FNOMIN"]) / p["FNOMIN"]
    c = p["PCX1"]
    d = (p["PDX1"] + p["PDX2"] * dfz) * fz
    kx = fz * (p["PKX1"] + p["PKX2"] * dfz) * math.exp(p["PKX3"] * dfz)
    b = kx / (c * d)
    kappa = np.linspace(-1.0, 1.0, 201)
    expected = d * np.sin(c * np.arctan(b * kappa))
    fx, fy = book.steady_state_forces(kappa, 0.0, fz)
    # 1e-9 relative; the model's 1e-6 N guard in B = K/(C D + eps) is ~1e-10 relative
    np.testing.assert_allclose(fx, expected, rtol=1e-9, atol=1e-9 * d)
    np.testing.assert_array_equal(fy, 0.0)


@pytest.mark.parametrize("fz", [4000.0, 5500.0])
def test_pure_lateral_is_d_sin_c_atan_b_alpha(book, fz):
    p = raw_numbers(BOOK)
    fz0 = p["FNOMIN"]
    dfz = (fz - fz0) / fz0
    c = p["PCY1"]
    d = (p["PDY1"] + p["PDY2"] * dfz) * fz
    kya = p["PKY1"] * fz0 * math.sin(p["PKY4"] * math.atan(fz / (p["PKY2"] * fz0)))
    b = kya / (c * d)
    alpha = np.array([-0.3, -0.1, -0.02, 0.0, 0.01, 0.05, 0.2, 0.5])
    # ISO-W slip angle, as the file's coefficients; MF uses alpha* = tan(alpha) (4.E3)
    a_iso = np.tan(alpha)
    expected = d * np.sin(c * np.arctan(b * a_iso))
    fx, fy = book.steady_state_forces(0.0, alpha, fz)
    np.testing.assert_allclose(fy, expected, rtol=1e-9, atol=1e-9 * d)
    assert np.all(np.sign(fy) == -np.sign(alpha))  # ISO-W: PKY1 < 0, positive alpha, fy < 0
    np.testing.assert_array_equal(fx, 0.0)


def test_combined_slip_weights_match_book_formulas(book):
    p = raw_numbers(BOOK)
    fz = 4000.0
    kappa = np.linspace(-1.0, 0.2, 25)[:, None]
    alpha = np.linspace(-0.4, 0.4, 17)[None, :]
    a_iso = np.tan(alpha)
    # Gxa (4.E51) and Gyk (4.E59) with the file's zero shifts and curvatures
    gxa = np.cos(p["RCX1"] * np.arctan(p["RBX1"] * np.cos(np.arctan(p["RBX2"] * kappa)) * a_iso))
    byk = p["RBY1"] * np.cos(np.arctan(p["RBY2"] * (a_iso - p["RBY3"])))
    gyk = np.cos(p["RCY1"] * np.arctan(byk * kappa))
    fx0, _ = book.steady_state_forces(kappa, 0.0, fz)
    _, fy0 = book.steady_state_forces(0.0, alpha, fz)
    fx, fy = book.steady_state_forces(kappa, alpha, fz)
    np.testing.assert_allclose(fx, gxa * fx0, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(fy, gyk * fy0, rtol=1e-12, atol=1e-9)  # SVyk = 0: RVY1 = RVY2 = 0


def test_combined_slip_never_exceeds_pure_slip(book):
    kappa = np.linspace(-1.0, 1.0, 81)[:, None]
    alpha = np.linspace(-0.6, 0.6, 61)[None, :]
    for fz in (1500.0, 4000.0, 7000.0):
        fx, fy = book.steady_state_forces(kappa, alpha, fz)
        fx_pure, _ = book.steady_state_forces(kappa, 0.0, fz)
        _, fy_pure = book.steady_state_forces(0.0, alpha, fz)
        assert np.all(np.abs(fx) <= np.abs(fx_pure) * (1 + 1e-12) + 1e-9)
        assert np.all(np.abs(fy) <= np.abs(fy_pure) * (1 + 1e-12) + 1e-9)
        assert np.any(np.abs(fx) < 0.9 * np.abs(fx_pure))  # the reduction is not trivial


def test_gxa_is_one_at_zero_slip_angle_with_shifts(mf62):
    """The 6.2 file has non-zero RHX1 (SHxa): Gxa(alpha = 0) = 1 all the same."""
    p = raw_numbers(MF62)
    assert p["RHX1"] != 0.0 and p["PHX1"] != 0.0 and p["PVX1"] != 0.0 and p["PEX1"] != 0.0
    kappa = np.linspace(-1.0, 1.0, 101)
    for fz in (3000.0, 6752.0, 9000.0):
        fx, _ = mf62.steady_state_forces(kappa, 0.0, fz)
        np.testing.assert_allclose(fx, ref_fx0(p, kappa, fz, p["INFLPRES"]), rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("pressure_pa", [260e3, 230e3])
def test_mf62_combined_slip_matches_book_equations(pressure_pa):
    """Every force term of the 6.2 file (shifts, curvatures, SHxa, SHyk, SVyk, pressure)."""
    p = raw_numbers(MF62)
    tyre = MagicFormula.from_tir(MF62, inflation_pressure_pa=pressure_pa)
    kappa = np.linspace(-1.0, 1.0, 41)[:, None]
    alpha = np.linspace(-0.5, 0.5, 31)[None, :]
    for fz in (1500.0, 6752.0, 11000.0):
        fx, fy = tyre.steady_state_forces(kappa, alpha, fz)
        fx_ref, fy_ref = ref_combined(p, kappa, alpha, fz, pressure_pa)
        # 1e-9 relative, 1e-6 N absolute (the 1e-6 N guards in B = K/(C D + eps))
        np.testing.assert_allclose(fx, fx_ref, rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(fy, fy_ref, rtol=1e-9, atol=1e-6)


def test_peak_friction_falls_with_load(book):
    p = raw_numbers(BOOK)
    assert p["PDX2"] < 0
    loads = [1000.0, 2000.0, 4000.0, 6000.0, 8000.0]
    peaks = [book.peak_mu_x(fz) for fz in loads]
    assert all(a > b for a, b in zip(peaks[:-1], peaks[1:], strict=True))
    for fz, peak in zip(loads, peaks, strict=True):
        dfz = (fz - p["FNOMIN"]) / p["FNOMIN"]
        # no shifts and C > 1, so the peak of D sin(...) is D: mu_x = PDX1 + PDX2 dfz (4.E13)
        assert peak == pytest.approx(p["PDX1"] + p["PDX2"] * dfz, rel=1e-9)


def test_mf62_is_finite_and_signed(mf62):
    kappa = np.linspace(-1.0, 1.0, 81)[:, None]
    alpha = np.linspace(-0.9, 0.9, 61)[None, :]
    for fz in (0.0, 500.0, 6752.0, 15000.0):
        fx, fy = mf62.steady_state_forces(kappa, alpha, fz)
        assert np.all(np.isfinite(fx)) and np.all(np.isfinite(fy))
    braking = np.linspace(-1.0, -0.02, 50)
    fx, _ = mf62.steady_state_forces(braking, 0.0, 6752.0)
    assert np.all(fx < 0.0)
    driving = np.linspace(0.02, 1.0, 50)
    fx, _ = mf62.steady_state_forces(driving, 0.0, 6752.0)
    assert np.all(fx > 0.0)
    _, fy = mf62.steady_state_forces(0.0, np.linspace(0.02, 0.5, 25), 6752.0)
    assert np.all(fy < 0.0)  # ISO-W, as MFeval: positive alpha, negative fy
    _, fy = mf62.steady_state_forces(0.0, np.linspace(-0.5, -0.02, 25), 6752.0)
    assert np.all(fy > 0.0)


def test_mf62_pressure_dependence(mf62, tmp_path):
    p = raw_numbers(MF62)
    assert p["PPX1"] != 0.0 and p["PPX3"] != 0.0 and p["PPY1"] != 0.0 and p["PPY3"] != 0.0
    low = MagicFormula.from_tir(MF62, inflation_pressure_pa=220e3)
    kappa = np.linspace(-1.0, 0.0, 41)
    for fz in (4000.0, 6752.0, 9000.0):
        fx_nom, _ = mf62.steady_state_forces(kappa, 0.0, fz)
        fx_low, _ = low.steady_state_forces(kappa, 0.0, fz)
        assert np.max(np.abs(fx_low - fx_nom)) > 0.01 * np.max(np.abs(fx_nom))
        np.testing.assert_allclose(fx_low, ref_fx0(p, kappa, fz, 220e3), rtol=1e-9, atol=1e-6)
    _, fy_nom = mf62.steady_state_forces(0.0, 0.05, 6752.0)
    _, fy_low = low.steady_state_forces(0.0, 0.05, 6752.0)
    assert abs(fy_low - fy_nom) > 0.01 * abs(fy_nom)
    # the same through the file's INFLPRES
    text = MF62.read_text()
    edited = re.sub(r"(?m)^(INFLPRES\s*=\s*)260000", r"\g<1>220000", text)
    assert edited != text
    copy = tmp_path / "low.tir"
    copy.write_text(edited)
    from_file = MagicFormula.from_tir(copy)
    assert from_file.inflation_pressure_pa == 220e3
    np.testing.assert_array_equal(
        from_file.steady_state_forces(kappa, 0.1, 5000.0),
        low.steady_state_forces(kappa, 0.1, 5000.0),
    )


@pytest.mark.parametrize("path", [BOOK, MF62])
def test_scalar_path_equals_array_path(path):
    tyre = MagicFormula.from_tir(path)
    rng = np.random.default_rng(3)
    kappa = rng.uniform(-1.0, 1.0, 400)
    alpha = rng.uniform(-0.6, 0.6, 400)
    fz = rng.uniform(-200.0, 12000.0, 400)
    kappa[:5] = 0.0
    alpha[5:10] = 0.0
    fx, fy = tyre.steady_state_forces(kappa, alpha, fz)
    scalar = np.array(
        [
            tyre.forces(float(k), float(a), float(f))
            for k, a, f in zip(kappa, alpha, fz, strict=True)
        ]
    )
    np.testing.assert_allclose(scalar[:, 0], fx, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(scalar[:, 1], fy, rtol=1e-12, atol=1e-9)
    assert isinstance(tyre.forces(-0.1, 0.0, 3000.0)[0], float)


@pytest.mark.parametrize("path", [BOOK, MF62])
def test_zero_load_gives_zero_force(path):
    tyre = MagicFormula.from_tir(path)
    for fz in (0.0, -10.0):
        assert tyre.forces(-0.3, 0.2, fz) == (0.0, 0.0)
    fx, fy = tyre.steady_state_forces(np.array([-0.3, 0.0]), np.array([0.2, 0.0]), 0.0)
    np.testing.assert_array_equal(fx, 0.0)
    np.testing.assert_array_equal(fy, 0.0)


@pytest.mark.parametrize("path", [BOOK, MF62])
def test_on_surface_scales_peak_friction(path):
    tyre = MagicFormula.from_tir(path)
    ratio = mu_burckhardt(0.1946, 94.129, 0.0646) / mu_burckhardt(1.2801, 23.99, 0.52)
    snow = tyre.on_surface("snow")
    assert isinstance(snow, MagicFormula) and snow.surface == "snow"
    for fz in (2000.0, 4000.0, 6000.0):
        assert snow.peak_mu_x(fz) / tyre.peak_mu_x(fz) == pytest.approx(ratio, rel=0.01)
        alpha = np.linspace(0.0, 0.8, 801)
        peak_y = np.max(np.abs(tyre.steady_state_forces(0.0, alpha, fz)[1]))
        peak_y_snow = np.max(np.abs(snow.steady_state_forces(0.0, alpha, fz)[1]))
        assert peak_y_snow / peak_y == pytest.approx(ratio, rel=0.01)
    # not cumulative: back on dry asphalt gives the file's own tyre
    back = snow.on_surface("dry_asphalt")
    assert back.forces(-0.1, 0.05, 4000.0) == tyre.forces(-0.1, 0.05, 4000.0)
    with pytest.raises(ValueError, match="lava"):
        tyre.on_surface("lava")


def test_relaxation_lengths_from_carcass_stiffness(book):
    p = raw_numbers(BOOK)
    fz0 = p["FNOMIN"]
    # MF 6.1: sigma_kappa = K_xkappa / C_x, sigma_alpha = |K_yalpha| / C_y (nominal pressure)
    kxk = fz0 * p["PKX1"]
    kya = abs(p["PKY1"] * fz0 * math.sin(p["PKY4"] * math.atan(1.0 / p["PKY2"])))
    assert book.relaxation_length_x(fz0) == pytest.approx(
        kxk / p["LONGITUDINAL_STIFFNESS"], rel=1e-12
    )
    assert book.relaxation_length_y(fz0) == pytest.approx(kya / p["LATERAL_STIFFNESS"], rel=1e-12)
    assert book.relaxation_length_x(0.0) > 0.0 and book.relaxation_length_y(0.0) > 0.0


def test_relaxation_lengths_from_ptx_pty_and_defaults(tmp_path):
    text = BOOK.read_text()
    extra = "PTX1 = 2.3 $\nPTX2 = 1.4 $\nPTX3 = 0.2 $\nPTY1 = 2.1 $\nPTY2 = 1.8 $\n"
    with_pt = tmp_path / "pt.tir"
    with_pt.write_text(
        text.replace("[LONGITUDINAL_COEFFICIENTS]\n", "[LONGITUDINAL_COEFFICIENTS]\n" + extra)
    )
    tyre = MagicFormula.from_tir(with_pt)
    r0, fz0, fz = 0.3135, 4000.0, 5000.0
    dfz = (fz - fz0) / fz0
    assert tyre.relaxation_length_x(fz) == pytest.approx(
        fz * (2.3 + 1.4 * dfz) * math.exp(-0.2 * dfz) * r0 / fz0, rel=1e-12
    )
    assert tyre.relaxation_length_y(fz) == pytest.approx(
        2.1 * math.sin(2 * math.atan(fz / (1.8 * fz0))) * r0, rel=1e-12
    )
    bare = tmp_path / "bare.tir"
    bare.write_text(re.sub(r"(?m)^(LONGITUDINAL|LATERAL)_STIFFNESS.*\n", "", text))
    tyre = MagicFormula.from_tir(bare)
    assert tyre.relaxation_length_x(fz) == 0.25  # documented defaults
    assert tyre.relaxation_length_y(fz) == 0.5


def test_interface_attributes(book, mf62):
    for tyre, path in ((book, BOOK), (mf62, MF62)):
        assert isinstance(tyre, TyreModel)
        assert tyre.unloaded_radius_m == raw_numbers(path)["UNLOADED_RADIUS"]
        assert path.stem in tyre.name
    assert (book.fittyp, mf62.fittyp) == (61, 62)
    with pytest.raises(ValueError, match="positive load"):
        book.peak_mu_x(0.0)


def kya_4e25(p: dict, fz: float, pressure_pa: float) -> float:
    """Cornering stiffness dFy/dalpha at zero slip, (4.E25) with zero camber and scaling 1,
    the quantity MFeval reports as ``Kya`` (output column 26), ISO-W."""
    fz0 = p["FNOMIN"]
    dpi = (pressure_pa - p["NOMPRES"]) / p["NOMPRES"]
    return (p["PKY1"] * fz0 * (1 + p["PPY1"] * dpi)
            * math.sin(p["PKY4"] * math.atan(fz / (p["PKY2"] * fz0 * (1 + p["PPY2"] * dpi)))))


@pytest.mark.parametrize("path", [BOOK, MF62])
def test_iso_w_slip_angle_as_mfeval(path):
    """ISO-W at the public API, as MFeval: the slope dFy/dalpha at alpha = 0 is Kya of
    (4.E25) (negative: PKY1 < 0 in both files), so a positive ISO-W slip angle gives a
    negative fy; and fy(alpha = 0.05 rad) follows the book's equations.

    Reference: (4.E25) evaluated here from the file's raw numbers (MFeval's ``Kya``), a
    central difference over +-1e-6 rad (1e-6 relative), and ``ref_combined`` (1e-9)."""
    p = raw_numbers(path)
    tyre = MagicFormula.from_tir(path)
    pressure = p.get("INFLPRES", p.get("NOMPRES", 1.0))
    if "NOMPRES" not in p:
        p["NOMPRES"] = pressure
    for fz in (2000.0, p["FNOMIN"], 7000.0):
        fy_plus = tyre.forces(0.0, 1e-6, fz)[1]
        fy_minus = tyre.forces(0.0, -1e-6, fz)[1]
        slope = (fy_plus - fy_minus) / 2e-6
        kya = kya_4e25(p, fz, pressure)
        assert kya < 0.0
        # Gyk(kappa = 0) = 1. The book file has no shifts (the slope is Kya to 1e-6); the
        # 6.2 file's SHy moves the curve's origin off alpha = 0 (within 2e-3 there)
        assert slope == pytest.approx(kya, rel=1e-6 if path == BOOK else 2e-3)
        fx, fy = tyre.forces(-0.05, 0.05, fz)
        fx_ref, fy_ref = ref_combined(p, -0.05, 0.05, fz, pressure)
        assert fy < 0.0 and fx < 0.0
        assert fy == pytest.approx(float(fy_ref), rel=1e-9, abs=1e-6)
        assert fx == pytest.approx(float(fx_ref), rel=1e-9, abs=1e-6)


@pytest.mark.parametrize("path", [BOOK, MF62])
@pytest.mark.parametrize("surface", ["dry_asphalt", "snow"])
def test_kernels_match_the_oracle(path, surface):
    """The compiled law (public ISO-W methods, the internal-sign magic_formula_forces and the
    tyre table's tyre_forces) against the plain-Python oracle tests/oracle/tyre.py on a grid
    of slips, slip angles and loads: 1e-12 relative, 1e-9 N absolute."""
    from oracle.tyre import MATH, NUMPY, mf_forces

    from brakesim.tyre.magic_formula import magic_formula_forces
    from brakesim.tyre.table import tyre_forces, tyre_table

    tyre = MagicFormula.from_tir(path).on_surface(surface)
    row = tyre_table([tyre])[0]
    kappa = np.linspace(-1.0, 0.3, 27)[:, None, None]
    alpha = np.linspace(-0.4, 0.4, 17)[None, :, None]
    fz = np.array([0.0, 800.0, 4000.0, 9000.0])[None, None, :]
    # oracle inputs: ISO-W kappa, brakesim's alpha = -alpha_iso
    fx_ref, fy_ref = mf_forces(tyre._k, *np.broadcast_arrays(kappa, -alpha, fz), NUMPY)
    fx, fy = tyre.steady_state_forces(kappa, alpha, fz)
    np.testing.assert_allclose(fx, fx_ref, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(fy, fy_ref, rtol=1e-12, atol=1e-9)
    for k, a, f in [(-0.1, 0.05, 4000.0), (-1.0, -0.3, 9000.0), (0.2, 0.1, 800.0)]:
        ref = mf_forces(tyre._k, k, -a, f, MATH)
        np.testing.assert_allclose(tyre.forces(k, a, f), ref, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(magic_formula_forces(tyre.record, -k, -a, f), ref,
                                   rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(tyre_forces(row, -k, -a, f), ref, rtol=1e-12, atol=1e-9)
