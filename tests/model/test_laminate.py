"""Classical lamination theory of the wooden plies: hand checks, textbook formulas, invariants,
the prototype stack, the isotropic limit and the unit-modulus scaling of the section."""
import dataclasses
import math

import numpy as np
import pytest

from robecolo_nlp.model.laminate import (BEECH, PROTOTYPE, Laminate, Ply, reduced_stiffness,
                                          rotate, rotate_shear)
from robecolo_nlp.model.material import SHEAR_CORRECTION, isotropic_section

T = 0.007  # m, one ply

# All comparisons between two float routes to the same closed-form number use rtol 1e-12 (or
# an atol of 1e-12 of the matrix's largest entry for entries that vanish): the routes differ
# only in the order of a few dozen additions, so their difference is round-off, ~1e-15.
RT = 1e-12


def _close(actual, expected, rtol=RT):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    np.testing.assert_allclose(actual, expected, rtol=rtol,
                               atol=rtol * float(np.abs(expected).max()))


def _q_by_hand(e1, e2, nu12, g12):
    # written out again on purpose: nu21 from the compliance's symmetry, Q = S^-1 by hand
    nu21 = nu12 * e2 / e1
    d = 1.0 - nu12 * nu21
    return np.array([[e1 / d, nu21 * e1 / d, 0.0], [nu12 * e2 / d, e2 / d, 0.0], [0, 0, g12]])


def _invariants(q):
    """Tsai-Pagano invariants U1..U5 (Jones, Mechanics of Composite Materials, eq. 2.93)."""
    q11, q22, q12, q66 = q[0, 0], q[1, 1], q[0, 1], q[2, 2]
    return ((3 * q11 + 3 * q22 + 2 * q12 + 4 * q66) / 8, (q11 - q22) / 2,
            (q11 + q22 - 2 * q12 - 4 * q66) / 8, (q11 + q22 + 6 * q12 - 4 * q66) / 8,
            (q11 + q22 - 2 * q12 + 4 * q66) / 8)


def _q_bar_invariant(q, theta_deg):
    """Q-bar from the invariants: a route independent of the T, R matrix product."""
    u1, u2, u3, u4, u5 = _invariants(q)
    t = math.radians(theta_deg)
    c2, s2, c4, s4 = math.cos(2 * t), math.sin(2 * t), math.cos(4 * t), math.sin(4 * t)
    q11 = u1 + u2 * c2 + u3 * c4
    q22 = u1 - u2 * c2 + u3 * c4
    q12 = u4 - u3 * c4
    q66 = u5 - u3 * c4
    q16 = u2 * s2 / 2 + u3 * s4
    q26 = u2 * s2 / 2 - u3 * s4
    return np.array([[q11, q12, q16], [q12, q22, q26], [q16, q26, q66]])


def _q_bar_jones(q, theta_deg):
    """Q-bar from the explicit expressions of Jones (1999), eq. 2.85."""
    q11, q22, q12, q66 = q[0, 0], q[1, 1], q[0, 1], q[2, 2]
    t = math.radians(theta_deg)
    c, s = math.cos(t), math.sin(t)
    b11 = q11 * c**4 + 2 * (q12 + 2 * q66) * s**2 * c**2 + q22 * s**4
    b12 = (q11 + q22 - 4 * q66) * s**2 * c**2 + q12 * (s**4 + c**4)
    b22 = q11 * s**4 + 2 * (q12 + 2 * q66) * s**2 * c**2 + q22 * c**4
    b16 = (q11 - q12 - 2 * q66) * s * c**3 + (q12 - q22 + 2 * q66) * s**3 * c
    b26 = (q11 - q12 - 2 * q66) * s**3 * c + (q12 - q22 + 2 * q66) * s * c**3
    b66 = (q11 + q22 - 2 * q12 - 2 * q66) * s**2 * c**2 + q66 * (s**4 + c**4)
    return np.array([[b11, b12, b16], [b12, b22, b26], [b16, b26, b66]])


# --------------------------------------------------------------------------
# 1. one ply
# --------------------------------------------------------------------------

def test_single_0_ply_is_q_times_t_and_q_t3_over_12():
    lam = Laminate(angles_deg=(0,), ply_thickness=T)
    q = _q_by_hand(BEECH.E_L, BEECH.E_T, BEECH.nu_LT, BEECH.G_LT)
    # Q from the constants by pencil: nu_TL = 0.705 * 774 / 12205 = 0.044708,
    # 1 - nu_LT nu_TL = 0.968480, Q11 = 12205 / 0.968480 = 12602.2 MPa,
    # Q22 = 774 / 0.968480 = 799.19 MPa, Q12 = 0.705 Q22 = 563.43 MPa, Q66 = G_LT = 595 MPa.
    # rtol 1e-5: the hand values carry 5-6 digits
    np.testing.assert_allclose([q[0, 0], q[1, 1], q[0, 1], q[2, 2]],
                               [12602.2e6, 799.19e6, 563.43e6, 595e6], rtol=1e-5)
    _close(lam.A(), q * T)
    _close(lam.D(), q * T**3 / 12)
    # one ply is symmetric about its own mid-plane: B is round-off of z^2 - z^2, 1e-9 of A h
    assert np.abs(lam.B()).max() <= 1e-9 * np.abs(lam.A()).max() * T
    # transverse shear, plane LT, grain along x: G_LR on xz, rolling shear G_RT on yz
    _close(lam.H(), np.diag([BEECH.G_LR, BEECH.G_RT]) * T)


def test_single_90_ply_swaps_1_and_2():
    a0, a90 = Laminate(angles_deg=(0,)), Laminate(angles_deg=(90,))
    swap = [1, 0, 2]
    _close(a90.A(), a0.A()[np.ix_(swap, swap)])
    _close(a90.D(), a0.D()[np.ix_(swap, swap)])
    _close(a90.H(), a0.H()[::-1, ::-1])
    # and the swap is not the identity (the test could pass on a no-op rotation otherwise):
    assert a90.A()[0, 0] < 0.1 * a0.A()[0, 0]


def test_plane_lr_uses_the_radial_direction():
    lam = Laminate(angles_deg=(0,), plane="LR")
    _close(lam.A(), _q_by_hand(BEECH.E_L, BEECH.E_R, BEECH.nu_LR, BEECH.G_LR) * T)
    _close(lam.H(), np.diag([BEECH.G_LT, BEECH.G_RT]) * T)


# --------------------------------------------------------------------------
# 2. [0/90]s against the invariant form
# --------------------------------------------------------------------------

def test_cross_ply_0_90_s_against_the_invariants():
    lam = Laminate(angles_deg=(0, 90, 90, 0), ply_thickness=T)
    q = _q_by_hand(BEECH.E_L, BEECH.E_T, BEECH.nu_LT, BEECH.G_LT)
    u1, u2, u3, u4, u5 = _invariants(q)
    # plies at 0, 90 have cos 2theta = +-1, cos 4theta = 1, sin = 0: Q-bar(0) = [U1+U2+U3,
    # U4-U3; U1-U2+U3; U5-U3], Q-bar(90) the same with -U2; each angle has 2t of thickness
    a = 4 * T * np.array([[u1 + u3, u4 - u3, 0], [u4 - u3, u1 + u3, 0], [0, 0, u5 - u3]])
    # interfaces -2t, -t, 0, t, 2t: the 0-deg faces weigh 2 (8 - 1) t^3 / 3 = 14 t^3 / 3,
    # the 90-deg core 2 t^3 / 3; Q12 and Q66 are the same in both, h^3/12 = 16 t^3 / 3
    d = T**3 / 3 * np.array([[16 * u1 + 12 * u2 + 16 * u3, 16 * (u4 - u3), 0],
                             [16 * (u4 - u3), 16 * u1 - 12 * u2 + 16 * u3, 0],
                             [0, 0, 16 * (u5 - u3)]])
    _close(lam.A(), a)
    _close(lam.D(), d)
    assert np.abs(lam.B()).max() <= 1e-9 * np.abs(lam.A()).max() * lam.thickness
    # and by pencil from test 1's Q (rtol 1e-4, the 5-6 digits of those numbers):
    # A11 = 2t (Q11 + Q22) = 14 mm * 13.4014 GPa = 187.62 MN/m,
    # D11 = t^3/3 (14 Q11 + 2 Q22) = 114.333 mm^3 * 178.03 GPa = 20.355 kN m
    assert lam.A()[0, 0] == pytest.approx(187.62e6, rel=1e-4)
    assert lam.D()[0, 0] == pytest.approx(20.355e3, rel=1e-4)


# --------------------------------------------------------------------------
# 3. rotation against the textbook formulas, and its invariants
# --------------------------------------------------------------------------

def test_q_bar_at_45_against_the_explicit_formulas():
    q = reduced_stiffness(BEECH.E_L, BEECH.E_T, BEECH.nu_LT, BEECH.G_LT)
    q11, q22, q12, q66 = q[0, 0], q[1, 1], q[0, 1], q[2, 2]
    # c = s = 1/sqrt(2): every c^m s^n with m + n = 4 is 1/4
    expected = np.array([
        [(q11 + q22 + 2 * q12 + 4 * q66) / 4, (q11 + q22 + 2 * q12 - 4 * q66) / 4,
         (q11 - q22) / 4],
        [(q11 + q22 + 2 * q12 - 4 * q66) / 4, (q11 + q22 + 2 * q12 + 4 * q66) / 4,
         (q11 - q22) / 4],
        [(q11 - q22) / 4, (q11 - q22) / 4, (q11 + q22 - 2 * q12) / 4]])
    _close(rotate(q, 45.0), expected)
    # a negative angle flips the sign of the 16, 26 terms only
    flip = expected * np.array([[1, 1, -1], [1, 1, -1], [-1, -1, 1]])
    _close(rotate(q, -45.0), flip)


@pytest.mark.parametrize("theta", [0.0, 10.0, 30.0, 45.0, 60.0, 90.0, -30.0, 123.0, 180.0])
def test_q_bar_against_jones_and_the_invariant_form(theta):
    q = reduced_stiffness(BEECH.E_L, BEECH.E_T, BEECH.nu_LT, BEECH.G_LT)
    _close(rotate(q, theta), _q_bar_jones(q, theta))
    _close(rotate(q, theta), _q_bar_invariant(q, theta))


def test_q_bar_invariants_do_not_change_with_angle():
    q = reduced_stiffness(BEECH.E_L, BEECH.E_T, BEECH.nu_LT, BEECH.G_LT)
    thetas = np.linspace(-180.0, 180.0, 73)
    bars = [rotate(q, t) for t in thetas]
    i1 = np.array([b[0, 0] + b[1, 1] + 2 * b[0, 1] for b in bars])
    i2 = np.array([b[2, 2] - b[0, 1] for b in bars])
    # rtol 1e-12 of Q11: round-off of a handful of products of entries <= Q11
    np.testing.assert_allclose(i1, q[0, 0] + q[1, 1] + 2 * q[0, 1], rtol=0, atol=RT * q[0, 0])
    np.testing.assert_allclose(i2, q[2, 2] - q[0, 1], rtol=0, atol=RT * q[0, 0])
    # Q11-bar itself does change (else the invariants would be trivially constant)
    assert np.ptp([b[0, 0] for b in bars]) > 0.5 * q[0, 0]


def test_transverse_shear_rotation():
    g13, g23 = BEECH.G_LR, BEECH.G_RT
    _close(rotate_shear(g13, g23, 90.0), np.diag([g23, g13]))
    # at 45 deg the faces see the mean, and the grain couples xz and yz by half the difference
    _close(rotate_shear(g13, g23, 45.0),
           np.array([[g13 + g23, g13 - g23], [g13 - g23, g13 + g23]]) / 2)
    _close(rotate_shear(g13, g23, -45.0),
           np.array([[g13 + g23, g23 - g13], [g23 - g13, g13 + g23]]) / 2)
    for t in (17.0, 60.0, 145.0):
        assert np.trace(rotate_shear(g13, g23, t)) == pytest.approx(g13 + g23, rel=RT)


# --------------------------------------------------------------------------
# 4. the prototype
# --------------------------------------------------------------------------

def test_prototype_is_symmetric_and_balanced():
    a, b, d = PROTOTYPE.A(), PROTOTYPE.B(), PROTOTYPE.D()
    assert PROTOTYPE.angles_deg == (0, 45, -45, 0, -45, 45, 0)
    assert PROTOTYPE.thickness == pytest.approx(0.049, rel=RT)
    # B: sums of +-z^2 that cancel pairwise; round-off of A h is ~1e-16 of it, 1e-9 is slack
    assert np.abs(b).max() <= 1e-9 * np.abs(a).max() * PROTOTYPE.thickness
    # A16, A26: two +45 and two -45 plies of equal thickness cancel exactly up to round-off
    assert abs(a[0, 2]) <= RT * a[0, 0] and abs(a[1, 2]) <= RT * a[0, 0]
    # the +45 plies sit farther out than the -45 ones, so bending is not orthotropic:
    # D16 = D26 = 2 (Q11 - Q22)/4 (z^3 differences) ~ 6 % of D11.  Asserted so that a sign slip
    # in the rotation (which would cancel them) shows
    assert d[0, 2] == pytest.approx(d[1, 2], rel=RT)
    assert d[0, 2] > 0.03 * d[0, 0]
    # the balanced stack has no xz-yz shear coupling either
    assert abs(PROTOTYPE.S()[0, 1]) <= RT * PROTOTYPE.S()[0, 0]


def test_prototype_in_plane_moduli():
    q = reduced_stiffness(BEECH.E_L, BEECH.E_T, BEECH.nu_LT, BEECH.G_LT)
    u1, u2, u3, u4, u5 = _invariants(q)
    # thickness fractions: 3/7 at 0 (cos2 = cos4 = 1), 4/7 at +-45 (cos2 = 0, cos4 = -1)
    a11 = u1 + 3 * u2 / 7 + u3 * (3 - 4) / 7
    a22 = u1 - 3 * u2 / 7 + u3 * (3 - 4) / 7
    a12 = u4 - u3 * (3 - 4) / 7
    a66 = u5 - u3 * (3 - 4) / 7
    # a balanced laminate has A16 = A26 = 0: E_x = (A11 A22 - A12^2) / (A22 h), etc.
    ex, ey = a11 - a12**2 / a22, a22 - a12**2 / a11
    m = PROTOTYPE.in_plane_moduli()
    _close([m["E_x"], m["E_y"], m["G_xy"], m["nu_xy"]], [ex, ey, a66, a12 / a22])
    # the numbers, rtol 2e-3 (3 digits): E_x 6.40, E_y 2.26, G_xy 2.01 GPa, nu_xy 0.717
    np.testing.assert_allclose([m["E_x"] / 1e9, m["E_y"] / 1e9, m["G_xy"] / 1e9, m["nu_xy"]],
                               [6.40, 2.26, 2.01, 0.717], rtol=2e-3)
    # The issue quoted E_x ~ 8.0, E_y ~ 2.8, G_xy ~ 2.1 GPa.  Those are the diagonal of A/h
    # (7.82, 2.76, 2.01): the moduli with the lateral strain held at zero, not the engineering
    # moduli.  The large nu_xy of the +-45 plies is what separates the two.
    a = PROTOTYPE.A() / PROTOTYPE.thickness / 1e9
    np.testing.assert_allclose([a[0, 0], a[1, 1], a[2, 2]], [7.82, 2.76, 2.01], rtol=2e-3)
    assert m["E_x"] < 0.85 * PROTOTYPE.A()[0, 0] / PROTOTYPE.thickness


def test_prototype_flexural_moduli_and_density():
    # D by hand from the invariants, each ply weighted by (z_k^3 - z_{k-1}^3) / 3: the +-45
    # plies are not mirrored about the midplane by sign, so D16 = D26 = (U2 / 2) sum
    # sin(2 theta) w_k is not zero and enters the inverse
    q = reduced_stiffness(BEECH.E_L, BEECH.E_T, BEECH.nu_LT, BEECH.G_LT)
    u1, u2, u3, u4, u5 = _invariants(q)
    angles, t_ply = PROTOTYPE.angles_deg, PROTOTYPE.ply_thickness
    h = t_ply * len(angles)
    d_hand = np.zeros((3, 3))
    for k, angle in enumerate(angles):
        z0, z1 = -h / 2 + k * t_ply, -h / 2 + (k + 1) * t_ply
        w = (z1 ** 3 - z0 ** 3) / 3
        c2, c4 = np.cos(np.radians(2 * angle)), np.cos(np.radians(4 * angle))
        s2, s4 = np.sin(np.radians(2 * angle)), np.sin(np.radians(4 * angle))
        d_hand += w * np.array([
            [u1 + u2 * c2 + u3 * c4, u4 - u3 * c4, u2 / 2 * s2 + u3 * s4],
            [u4 - u3 * c4, u1 - u2 * c2 + u3 * c4, u2 / 2 * s2 - u3 * s4],
            [u2 / 2 * s2 + u3 * s4, u2 / 2 * s2 - u3 * s4, u5 - u3 * c4]])
    inv, h3 = np.linalg.inv(d_hand), h ** 3 / 12
    f = PROTOTYPE.flexural_moduli()
    _close([f["E_x"], f["E_y"], f["G_xy"]], [1 / (h3 * inv[0, 0]), 1 / (h3 * inv[1, 1]),
                                             1 / (h3 * inv[2, 2])], rtol=1e-10)
    # the 0-deg face plies make the plate stiffer in bending along x than in tension, softer
    # across: 8.508 against 6.40, 1.626 against 2.26 GPa (4 digits, rtol 5e-4)
    np.testing.assert_allclose([f["E_x"] / 1e9, f["E_y"] / 1e9, f["G_xy"] / 1e9],
                               [8.508, 1.626, 1.297], rtol=5e-4)
    assert PROTOTYPE.areal_density == pytest.approx(720.0 * 0.049, rel=RT)


# --------------------------------------------------------------------------
# 5. the isotropic limit
# --------------------------------------------------------------------------

def _isotropic_ply(e=10e9, nu=0.3):
    g = e / (2 * (1 + nu))
    return Ply(e, e, e, g, g, g, nu, nu, nu, 500.0, 0.1, "isotropic test ply")


@pytest.mark.parametrize("shear", ["equilibrium", SHEAR_CORRECTION])
@pytest.mark.parametrize("plane", ["LT", "LR"])
def test_isotropic_ply_at_any_angles_is_isotropic_section(shear, plane):
    e, nu = 10e9, 0.3
    lam = Laminate(ply=_isotropic_ply(e, nu), angles_deg=(0, 30, -60, 45, 90, 17, 123),
                   ply_thickness=0.004, plane=plane, shear_correction=shear)
    got = lam.section(e)
    ref = isotropic_section(lam.thickness, nu, e)
    # the equilibrium correction is 5/6 for a homogeneous plate (its integrals are exact
    # per ply), so both shear schemes must land on isotropic_section's 5/6
    for name in ("membrane", "bending", "shear"):
        _close(getattr(got, name), getattr(ref, name))
    assert got.thickness == pytest.approx(ref.thickness, rel=RT)


# --------------------------------------------------------------------------
# 6. the unit-modulus scaling of the section
# --------------------------------------------------------------------------

def test_one_factor_on_all_ply_moduli_scales_the_section_exactly():
    # the link's random modulus factor multiplies every ply modulus: the section at unit
    # scale, and the shear correction, must not change
    f = 0.83
    soft = dataclasses.replace(PROTOTYPE, ply=BEECH.scaled(f))
    base, scaled = PROTOTYPE.section(), soft.section(f * BEECH.E_L)
    for name in ("membrane", "bending", "shear"):
        _close(getattr(scaled, name), getattr(base, name))
    _close(soft.A(), f * PROTOTYPE.A())


# --------------------------------------------------------------------------
# transverse shear correction
# --------------------------------------------------------------------------

def _equilibrium_factor_brute(lam, i, n=21000):
    # midpoint rule through the whole thickness: an independent route to k = R^2 / (int G dz
    # int g^2/G dz), with g(z) = int_{-h/2}^{z} E(zeta) zeta d zeta
    h = lam.thickness
    dz = h / n
    z = -h / 2 + dz * (np.arange(n) + 0.5)
    ply = np.minimum((z + h / 2) // lam.ply_thickness, len(lam.angles_deg) - 1).astype(int)
    e = lam.q_bar()[ply, i, i]
    g = lam.shear_bar()[ply, i, i]
    gz = np.cumsum(e * z * dz) - 0.5 * e * z * dz
    r = np.sum(e * z * z * dz)
    return r * r / (np.sum(g * dz) * np.sum(gz * gz / g * dz))


def test_equilibrium_shear_correction_against_quadrature():
    kx, ky = PROTOTYPE.shear_factors()
    # midpoint rule, 3000 cells per ply (cells do not straddle an interface): relative
    # error ~ (1/n)^2 ~ 1e-8, so 1e-5 is slack for round-off of the 21000-term sums
    assert kx == pytest.approx(_equilibrium_factor_brute(PROTOTYPE, 0), rel=1e-5)
    assert ky == pytest.approx(_equilibrium_factor_brute(PROTOTYPE, 1), rel=1e-5)
    # the rolling shear of the 0-deg faces lowers k_yz well below 5/6 (3 digits, rtol 2e-3)
    assert (kx, ky) == pytest.approx((0.791, 0.597), rel=2e-3)
    _close(PROTOTYPE.S(), np.diag([kx, ky]) * PROTOTYPE.H())


def test_numeric_shear_correction_and_unsymmetric_stacks():
    lam = dataclasses.replace(PROTOTYPE, shear_correction=SHEAR_CORRECTION)
    _close(lam.S(), SHEAR_CORRECTION * PROTOTYPE.H())
    unsym = Laminate(angles_deg=(0, 90))
    assert np.abs(unsym.B()).max() > 1e-3 * np.abs(unsym.A()).max() * unsym.thickness
    with pytest.raises(ValueError, match="symmetric"):
        unsym.S()
    with pytest.raises(ValueError, match="symmetric"):
        dataclasses.replace(unsym, shear_correction=5 / 6).section()


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------

@pytest.mark.parametrize("field, value", [("E_T", -1.0), ("G_RT", 0.0), ("E_L", float("nan")),
                                          ("density", 0.0), ("nu_LT", float("inf"))])
def test_ply_rejects_non_physical_numbers(field, value):
    with pytest.raises(ValueError, match=f"Ply.{field}"):
        dataclasses.replace(BEECH, **{field: value})


def test_ply_rejects_poisson_ratios_that_break_positive_definiteness():
    # |nu_RT| < sqrt(E_R / E_T) = 1.549 for beech
    with pytest.raises(ValueError, match="Ply.nu_RT"):
        dataclasses.replace(BEECH, nu_RT=1.6)
    dataclasses.replace(BEECH, nu_RT=1.0)  # pairwise fine, and the determinant still > 0
    # each pair admissible (0.36 < 1) but 1 - 3 nu^2 - 2 nu^3 < 0: only the determinant fails
    iso = _isotropic_ply()
    with pytest.raises(ValueError, match="together"):
        dataclasses.replace(iso, nu_LR=0.6, nu_LT=0.6, nu_RT=0.6)
    with pytest.raises(ValueError, match="moisture_content"):
        dataclasses.replace(BEECH, moisture_content=12.0)


def test_laminate_rejects_bad_input():
    with pytest.raises(ValueError, match="plane"):
        Laminate(plane="RT")
    with pytest.raises(ValueError, match="ply_thickness"):
        Laminate(ply_thickness=-0.007)
    with pytest.raises(ValueError, match="angles_deg"):
        Laminate(angles_deg=())
    with pytest.raises(ValueError, match="shear_correction"):
        Laminate(shear_correction=1.2)
