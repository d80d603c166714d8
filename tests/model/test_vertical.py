"""Vertical (out-of-plane) stiffness model: an independent 3D frame, closed-form limits,
Taylor moments against Monte Carlo, row derivatives, mirror and rotation symmetry."""
import casadi as ca
import numpy as np
import pytest

from robecolo_nlp.model import vertical as V
from robecolo_nlp.model.kinematics import posture
from robecolo_nlp.model.moduli import ModuliLaw
from robecolo_nlp.model.stiffness import DistalLink
from robecolo_nlp.topology.inputs import TopologyInputs
from robecolo_nlp.topology.robot import Lengths

L0, L1, L2 = 0.125, 0.28, 0.40
MODE = (1, -1)                       # spec [robot] working_mode = "outer"
E = 12.772e9                         # acetylated beech, spec [material]
S = 2043.5e6                         # 16 % coefficient of variation
NU = 0.3
FZ = 20.0
# the paper's rectangle for these lengths (tests/conftest.py); all 41 x 11 points reach
RECT = (-0.4, 0.4, 0.286, 0.486)
CONFIGS = ((0.0, 0.40), (0.25, 0.45), (-0.35, 0.32), (0.4, 0.286), (-0.4, 0.486))

# the proximal link as a 50 mm thick, 81 mm wide beech strip, 0.28 m, A clamped
STRIP_B, STRIP_T = 0.081, 0.05
I_OUT = STRIP_B * STRIP_T ** 3 / 12              # bending out of plane
I_IN = STRIP_T * STRIP_B ** 3 / 12               # bending in plane (3D frame only)
# Saint-Venant torsion of a rectangle, J = beta a b^3: beta = 0.196 at a/b = 1.5, 0.229
# at 2 (Timoshenko & Goodier), linear between for a/b = 1.62
J_STRIP = (0.196 + (STRIP_B / STRIP_T - 1.5) / 0.5 * 0.033) * STRIP_B * STRIP_T ** 3
G_P = 1.0 / (2 * (1 + NU))                       # the plate model's isotropic link


def strip_c1(length=L1):
    """(w, th_x, th_y) compliance at B at unit E, link frame; th_y = -dw/dx."""
    return (length ** 3 / (3 * I_OUT), 0.0, -length ** 2 / (2 * I_OUT),
            length / (G_P * J_STRIP), 0.0, length / I_OUT)


C1 = strip_c1()


def coupled_c1():
    """The strip with bending-twist couplings, as an unsymmetric link would have: the
    entries the mirror flips are non-zero.  Still positive definite (asserted)."""
    ww, _, wy, xx, _, yy = C1
    c = (ww, 0.3 * np.sqrt(ww * xx), wy, xx, -0.25 * np.sqrt(xx * yy), yy)
    assert np.all(np.linalg.eigvalsh(_full(c)) > 0)
    return c


def _full(c):
    a, b, cc, d, e, f = c
    return np.array([[a, b, cc], [b, d, e], [cc, e, f]], float)


def _six(m):
    return tuple(m[i, j] for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))


def _geom(x, y):
    p = posture(np.atleast_1d(np.asarray(x, float)), np.atleast_1d(np.asarray(y, float)),
                L0, L1, L2, MODE)
    assert np.all(p.reach1 > 0) and np.all(p.reach2 > 0)
    return np.vstack(V.geometry(p)), p


def _grid(nx=41, ny=11):
    gx, gy = np.meshgrid(np.linspace(RECT[0], RECT[1], nx), np.linspace(RECT[2], RECT[3], ny))
    return _geom(gx.ravel(), gy.ravel())


# --------------------------------------------------------------------------
# 1. an independent 3D frame (6 DOFs a node, joint releases by separate nodes)
# --------------------------------------------------------------------------

def _beam12(length, e, g, area, iy, iz, j, kappa=None):
    """Local 12x12 of a 3D beam (x along the beam; v about z, w about y; Przemieniecki,
    with the Timoshenko shear term when ``kappa`` is given)."""
    k = np.zeros((12, 12))
    ea, gj = e * area / length, g * j / length
    k[0, 0] = k[6, 6] = ea
    k[0, 6] = k[6, 0] = -ea
    k[3, 3] = k[9, 9] = gj
    k[3, 9] = k[9, 3] = -gj
    for (t1, r1, t2, r2, i, sgn) in ((1, 5, 7, 11, iz, 1.0), (2, 4, 8, 10, iy, -1.0)):
        phi = 0.0 if kappa is None else 12 * e * i / (kappa * g * area * length ** 2)
        a = e * i / (length ** 3 * (1 + phi))
        L = length
        sub = a * np.array([[12, 6 * L, -12, 6 * L],
                            [6 * L, (4 + phi) * L * L, -6 * L, (2 - phi) * L * L],
                            [-12, -6 * L, 12, -6 * L],
                            [6 * L, (2 - phi) * L * L, -6 * L, (4 + phi) * L * L]])
        # w with th_y: th_y = -dw/dx, so the translation-rotation terms change sign
        flip = np.diag([1, sgn, 1, sgn])
        idx = [t1, r1, t2, r2]
        k[np.ix_(idx, idx)] = flip @ sub @ flip
    return k


def _frame(axis):
    """Rows: the local axes (x along ``axis``, y = z x x, z vertical)."""
    ex, ey = axis
    return np.array([[ex, ey, 0.0], [-ey, ex, 0.0], [0.0, 0.0, 1.0]])


def _beam_world(p0, p1, e, g, area, iy, iz, j, kappa=None):
    d = np.asarray(p1, float) - np.asarray(p0, float)
    length = np.hypot(*d)
    lam = _frame(d / length)
    t = np.kron(np.eye(4), lam)
    return t.T @ _beam12(length, e, g, area, iy, iz, j, kappa) @ t


def _frame_deflection(x, y, moduli, beam, proximal="beam", c1=None, mirrored=True):
    """w_C of the robot assembled as a 3D frame and solved with numpy.linalg.solve.

    Nodes: A_i (clamped), Bp_i (proximal end), Bd_i (distal start), Cd_i (distal end).
    Bp_i and Bd_i share u_x, u_y, u_z, r_x, r_y (the revolute joint about z) and keep
    their own r_z; so do Cd_1 and Cd_2 at C.  ``proximal``: "beam" a 3D beam element
    A_i -> B_i (the strip), or "given" the 3x3 ``c1`` (link frame) as a grounded spring
    at Bp_i, mirrored by the reflection y' -> -y' of the part (translations diag(1,-1,1),
    rotations, an axial vector, diag(-1,1,-1))."""
    p = posture(np.array(x), np.array(y), L0, L1, L2, MODE)
    e_p, e_d = moduli[:2], moduli[2:]
    # DOF numbering: a shared block of 5 (ux, uy, uz, rx, ry) per joint, one r_z per node
    index = {}
    n = 0

    def block(name):
        nonlocal n
        index[name] = n
        n += 5
        return index[name]

    def rz(name):
        nonlocal n
        index[name] = n
        n += 1
        return index[name]

    jb = [block("B1"), block("B2")]
    jc = block("C")
    rz_bp = [rz("Bp1"), rz("Bp2")]
    rz_bd = [rz("Bd1"), rz("Bd2")]
    rz_cd = [rz("Cd1"), rz("Cd2")]

    def dofs(joint, rzdof):
        return [joint, joint + 1, joint + 2, joint + 3, joint + 4, rzdof]

    k = np.zeros((n, n))
    # the section from its dimensions here, not from the model's DistalBeam
    d_o = beam.link.diameter
    d_i = 0.0 if beam.link.wall_thickness is None else d_o - 2 * beam.link.wall_thickness
    area = np.pi * (d_o ** 2 - d_i ** 2) / 4
    i_d = np.pi * (d_o ** 4 - d_i ** 4) / 64
    j_d = np.pi * (d_o ** 4 - d_i ** 4) / 32
    for leg, (ax, bx, by) in enumerate(((-L0 / 2, p.b1x, p.b1y), (L0 / 2, p.b2x, p.b2y))):
        bp = dofs(jb[leg], rz_bp[leg])
        if proximal == "beam":
            ke = _beam_world((ax, 0.0), (bx, by), e_p[leg], e_p[leg] * G_P,
                             STRIP_B * STRIP_T, I_OUT, I_IN, J_STRIP)
            k[np.ix_(bp, bp)] += ke[6:, 6:]        # node A clamped: its rows dropped
        else:
            k_out = np.linalg.inv(_full(c1)) * e_p[leg]
            k_loc = np.zeros((6, 6))
            oop = [2, 3, 4]                          # u_z, r_x, r_y
            k_loc[np.ix_(oop, oop)] = k_out
            k_loc[0, 0] = k_loc[1, 1] = k_loc[5, 5] = 1e3 * e_p[leg]   # in plane: any SPD
            if leg == 1 and mirrored:
                refl = np.diag([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
                k_loc = refl @ k_loc @ refl
            lam = _frame(((bx - ax) / L1, by / L1))
            t6 = np.kron(np.eye(2), lam)
            k[np.ix_(bp, bp)] += t6.T @ k_loc @ t6
        ke = _beam_world((bx, by), (x, y), e_d[leg], e_d[leg] * beam.shear_ratio, area,
                         i_d, i_d, j_d, beam.shear_factor)
        d_all = dofs(jb[leg], rz_bd[leg]) + dofs(jc, rz_cd[leg])
        k[np.ix_(d_all, d_all)] += ke
    f = np.zeros(n)
    f[jc + 2] = FZ
    u = np.linalg.solve(k, f)
    # the planar frame decouples: a vertical load moves nothing in the plane
    in_plane = [jc, jc + 1] + rz_cd + [jb[0], jb[0] + 1, jb[1], jb[1] + 1]
    assert np.max(np.abs(u[in_plane])) < 1e-12 * abs(u[jc + 2])
    return u[jc + 2]


BEAMS = {
    "solid": V.DistalBeam(L2),
    "solid_timoshenko": V.DistalBeam(L2, shear_factor=0.886),   # Cowper, circle, nu = 0.3
    "tube_6mm": V.DistalBeam(L2, DistalLink(0.08, 0.006)),
}
MODULI = (0.9 * E, 1.2 * E, 1.1 * E, 0.8 * E)


@pytest.mark.parametrize("name", list(BEAMS))
def test_matches_an_independent_3d_frame_with_beam_proximal_links(name):
    """Both are exact linear algebra on the same beam theory (condensed closed form
    against a 6-DOF-per-node assembly): they agree to rounding, 1e-9 relative (measured
    a few 1e-15).  The proximal strip enters the model only through strip_c1(), so its
    link frame and the sign of c_w,thy are checked here too."""
    beam = BEAMS[name]
    for x, y in CONFIGS:
        geom, _ = _geom(x, y)
        w_model = V.deflection(geom, C1, beam.terms(), MODULI, FZ)[0]
        w_frame = _frame_deflection(x, y, MODULI, beam)
        assert w_model == pytest.approx(w_frame, rel=1e-9)


@pytest.mark.parametrize("mirrored", [True, False])
def test_matches_an_independent_3d_frame_with_given_link_compliance(mirrored):
    """A coupled C1 (non-zero entries that the mirror flips), rotated and reflected by the
    frame's own 3D matrices: 1e-9 relative, as above.  Mirroring changes w_C at
    (0.25, 0.45) by 18 % (more than 5 % asserted), so a wrong flip cannot pass."""
    c1 = coupled_c1()
    beam = BEAMS["solid"]
    for x, y in CONFIGS:
        geom, _ = _geom(x, y)
        w_model = V.deflection(geom, c1, beam.terms(), MODULI, FZ, mirrored)[0]
        w_frame = _frame_deflection(x, y, MODULI, beam, "given", c1, mirrored)
        assert w_model == pytest.approx(w_frame, rel=1e-9)
    geom, _ = _geom(0.25, 0.45)
    w_m, w_r = (V.deflection(geom, c1, beam.terms(), MODULI, FZ, m)[0] for m in (True, False))
    assert abs(w_m / w_r - 1) > 0.05


# --------------------------------------------------------------------------
# 2. closed-form limits
# --------------------------------------------------------------------------

def _unit_geom(w1, w2, u1, u2):
    return np.array([[w1[0]], [w1[1]], [w2[0]], [w2[1]], [u1[0]], [u1[1]], [u2[0]], [u2[1]]])


def _dir(angle):
    return np.cos(angle), np.sin(angle)


def test_rigid_proximal_links_parallel_legs_are_two_cantilevers():
    """C1 = 0 (rigid proximal links) and u_1 = u_2: two cantilevers clamped at B side by
    side, w = F l2^3 / (3 I (E_d1 + E_d2)).  Rounding only: 1e-12."""
    beam = BEAMS["solid"]
    for ang in (0.3, 1.9, -2.4):
        geom = _unit_geom(_dir(ang + 1.0), _dir(ang - 0.7), _dir(ang), _dir(ang))
        w = V.deflection(geom, (0.0,) * 6, beam.terms(), MODULI, FZ)[0]
        hand = FZ * L2 ** 3 / (3 * beam.second_moment * (MODULI[2] + MODULI[3]))
        assert w == pytest.approx(hand, rel=1e-12)
    # with shear: l2^3 / (3 E I) + l2 / (kappa G A) per cantilever
    beam = BEAMS["solid_timoshenko"]
    geom = _unit_geom(_dir(1.0), _dir(0.2), _dir(0.5), _dir(0.5))
    w = V.deflection(geom, (0.0,) * 6, beam.terms(), (E,) * 4, FZ)[0]
    hand = FZ / 2 * (L2 ** 3 / (3 * E * beam.second_moment)
                     + L2 / (0.886 * beam.shear_ratio * E * beam.link.area))
    assert w == pytest.approx(hand, rel=1e-12)


def test_rigid_proximal_links_perpendicular_legs():
    """u_2 = u_1 rotated by 90 deg: each leg's bending is the other's torsion.  In a frame
    along u_1, K = [[24a, -6b, 6b], [-6b, 4c + g, 0], [6b, 0, 4c + g]] (a = EI/l^3,
    b = EI/l^2, c = EI/l, g = GJ/l = 2 r EI/l), so w = F l^3 / (EI (24 - 72/(4 + 2r))).
    Independent of the plane's orientation; 1e-12."""
    beam = BEAMS["solid"]
    r = beam.shear_ratio
    hand = FZ * L2 ** 3 / (E * beam.second_moment * (24 - 72 / (4 + 2 * r)))
    for ang in (0.0, 0.7, 2.9):
        geom = _unit_geom(_dir(0.1), _dir(2.0), _dir(ang), _dir(ang + np.pi / 2))
        w = V.deflection(geom, (0.0,) * 6, beam.terms(), (E,) * 4, FZ)[0]
        assert w == pytest.approx(hand, rel=1e-12)


def test_one_leg_alone_is_a_serial_chain_by_hand():
    """Leg 2 made 1e9 x softer: w_C is leg 1's own serial chain.  By hand: the load F at
    C is F at the point of the link axis at distance l1 + d from A plus a torque F h about
    the axis (d = l2 w.u, h = l2 w x u), so
    w = F [((l1 + d)^3 - d^3) / (3 E_p I) + l1 h^2 / (G_p J E_p) + l2^3 / (3 E_d I_d)].
    The soft leg adds ~1e-9 relative; tolerance 1e-7."""
    beam = BEAMS["solid"]
    for x, y in CONFIGS:
        geom, p = _geom(x, y)
        soft = (MODULI[0], 1e-9 * MODULI[1], MODULI[2], 1e-9 * MODULI[3])
        w = V.deflection(geom, C1, beam.terms(), soft, FZ)[0]
        d = L2 * float((p.w1x * p.u1x + p.w1y * p.u1y)[0])
        h = L2 * float((p.w1x * p.u1y - p.w1y * p.u1x)[0])
        hand = FZ * (((L1 + d) ** 3 - d ** 3) / (3 * MODULI[0] * I_OUT)
                     + L1 * h * h / (G_P * J_STRIP * MODULI[0])
                     + L2 ** 3 / (3 * MODULI[2] * beam.second_moment))
        assert w == pytest.approx(hand, rel=1e-7)
        # and a rigid leg 2 holds C: w_C -> 0 like 1/E
        stiff = (MODULI[0], 1e9 * MODULI[1], MODULI[2], 1e9 * MODULI[3])
        assert abs(V.deflection(geom, C1, beam.terms(), stiff, FZ)[0]) < 1e-6 * hand


def test_homogeneous_in_the_moduli_and_linear_odd_in_the_load():
    """w(lambda E) = w(E) / lambda, w(-F) = -w(F): exact up to rounding, 1e-13."""
    geom, _ = _grid(9, 3)
    terms = BEAMS["solid"].terms()
    w = V.deflection(geom, coupled_c1(), terms, MODULI, FZ)
    w3 = V.deflection(geom, coupled_c1(), terms, [3.0 * m for m in MODULI], -FZ)
    np.testing.assert_allclose(w3, -w / 3.0, rtol=1e-13)
    assert np.all(w > 0)   # K_C positive definite: w_C has the sign of F_z


# --------------------------------------------------------------------------
# 3. Taylor moments against Monte Carlo
# --------------------------------------------------------------------------

def _fourth_order_bias(geom, c1, terms):
    """The first neglected term of the mean, (s^4/8) sum_ij d^4 w / dE_i^2 dE_j^2 (normal
    moduli: E[d_i^2 d_j^2] = s^4 (1 + 2 d_ij)), exact symbolic derivatives at the mean."""
    e = ca.SX.sym("e", 4)
    w = FZ * V.compliance_ww(V.leg_compliances([float(g) for g in geom[:, 0]], c1, terms),
                             [e[i] for i in range(4)])
    tr = ca.trace(ca.hessian(w, e)[0])
    b4 = ca.Function("b4", [e], [S ** 4 / 8 * ca.trace(ca.hessian(tr, e)[0])])
    return float(b4(np.full(4, E)))


def test_taylor_moments_against_monte_carlo():
    """200 000 robots (the project's normal law, redrawn at or below 5 % of the mean).

    Mean: the expansion's known bias is its first neglected term b4 (for a single 1/E
    term 3 v^2 = 0.2 %, v = 0.16^2; here measured +0.07 %); the Monte Carlo mean must
    match E_taylor + b4 within 4 of its standard errors (two-sided normal, 6e-5 false
    alarms; SE ~ 2.2e-4 relative) plus 15 v^3 E_taylor (the next term of the 1/E
    series, 2.5e-4 relative: the 6th-order term is not computed), 1.1e-3 in all.
    Measured: MC - (E_taylor + b4) = -0.1 to -0.5 SE.  A wrong mean (e.g. half the
    1/2 s^2 tr H correction, -1.3 %) fails.
    Standard deviation: a second-order expansion of sums of 1/E terms is known to run
    low (single 1/E term: sqrt((1 + 2v)/(1 + 8v + 69v^2)) - 1 = -8 %); measured -4.7 to
    -4.9 % (SE of the MC std ~ 0.2 %): asserted within (-10 %, -2 %)."""
    v = (S / E) ** 2
    terms = BEAMS["solid"].terms()
    rel = V.VerticalReliabilityModel(E, S, True)
    e, _ = ModuliLaw("normal", E, S).sample(np.random.default_rng(20240611), 200_000)
    c1 = coupled_c1()
    for x, y in ((0.0, 0.40), (-0.4, 0.486), (0.4, 0.286)):
        geom, _ = _geom(x, y)
        m_t, s_t = (a[0] for a in rel.evaluate(c1, geom, terms, FZ))
        mc = FZ * V.compliance_samples(geom, c1, terms, e)[:, 0]
        se = mc.std() / np.sqrt(mc.size)
        b4 = _fourth_order_bias(geom, c1, terms)
        assert 0 < b4 < 4 * v * v * m_t            # the bias has the size derived above
        assert abs(mc.mean() - (m_t + b4)) < 4 * se + 15 * v ** 3 * m_t
        assert -0.10 < s_t / mc.std() - 1 < -0.02


# --------------------------------------------------------------------------
# 4. derivatives, NumPy against CasADi
# --------------------------------------------------------------------------

def _robot(mirrored=True):
    lengths = Lengths(L0, L1, L2, dict(x_min=RECT[0], x_max=RECT[1], y_min=RECT[2],
                                       y_max=RECT[3]))
    return V.VerticalRobot(L0, L1, L2, BEAMS["solid"], FZ, 1e-4,
                           V.VerticalReliabilityModel(E, S, mirrored), MODE, mirrored), lengths


def test_row_jacobian_against_central_differences():
    """dg/dc of the mapped rows against central differences.  Step per entry: 1e-4 of its
    natural size (|c_ii| on the diagonal, sqrt(c_ii c_jj) off it, so that a zero entry
    gets a step): truncation ~ 1e-8 of the change, rounding ~ 1e-15 / 1e-4 of g.
    Compared as changes over one step: 1e-7 of the largest plus 1e-12."""
    robot, _ = _robot()
    geom, _ = _grid()
    critical = [0, 40, 200, 225, 410, 450]
    fun = robot.constraint_function(geom, critical, 3.0, 2e-3)
    c = np.array(coupled_c1())
    full = _full(c)
    diag = np.abs(np.diag(full))
    size = np.sqrt(np.outer(diag, diag))
    steps = 1e-4 * np.array(_six(size))
    g0, dg = fun(c)
    assert g0.shape == (6,) and dg.shape == (6, 6)
    fd = np.empty_like(dg)
    for j in range(6):
        h = np.zeros(6)
        h[j] = steps[j]
        fd[:, j] = (fun(c + h)[0] - fun(c - h)[0]) / 2
    scaled = dg * steps
    np.testing.assert_allclose(scaled, fd, rtol=0, atol=1e-7 * np.abs(scaled).max() + 1e-12)
    # the row is the documented function of the NumPy moments
    ud = robot.ud_grid(c, geom[:, critical], 3.0)
    lim = robot.u_limit(2e-3)
    np.testing.assert_allclose(g0, (ud ** 2 - lim ** 2) / lim ** 2, rtol=1e-12)


def test_numpy_and_casadi_agree():
    """The same numbers through NumPy broadcasting, the blocked Monte Carlo code (another
    formula: one matrix product then the adjugate), K_C = K_1 + K_2 inverted by
    numpy.linalg and the CasADi graph: 1e-12 relative (measured 1-2e-15).  The blocked code is checked with a sample count that no block
    size divides."""
    robot, _ = _robot()
    geom, _ = _grid()
    c = coupled_c1()
    terms = robot.terms
    e = ModuliLaw("normal", E, S).sample(np.random.default_rng(3), 1001)[0]
    w_np = V.deflection(geom, c, terms, [m[:, None] for m in e], FZ)          # (s, n)
    w_block = FZ * V.compliance_samples(geom, c, terms, e, block=4096)
    np.testing.assert_allclose(w_block, w_np, rtol=1e-12)
    worst = V.worst_deflection(geom, c, terms, e, FZ, block=4096)
    np.testing.assert_allclose(worst, w_np.max(axis=1), rtol=1e-12)
    # K_C = K_leg,1 + K_leg,2 solved as a matrix: the one-inverse identity of compliance_ww
    kc = _full(V.end_effector_stiffness(V.leg_compliances(list(geom), c, terms), MODULI))
    w_k = FZ * np.linalg.inv(np.moveaxis(kc, -1, 0))[:, 0, 0]
    np.testing.assert_allclose(V.deflection(geom, c, terms, MODULI, FZ), w_k, rtol=1e-12)
    fun = robot.reliability.deflection.map(geom.shape[1])
    for i in (0, 500, 1000):
        w_ca = np.asarray(fun(np.reshape(c, (6, 1)), geom, np.reshape(terms, (5, 1)),
                              e[:, i:i + 1], FZ)).ravel()
        np.testing.assert_allclose(w_ca, w_np[i], rtol=1e-12)


def test_taylor_moments_are_the_expansion_of_the_numpy_model():
    """E|w| = w0 + s^2/2 sum w_ii, s|w| = sqrt(s^2 sum w_i^2 + s^4/2 sum w_ij^2), with
    the derivatives of the NumPy model by central differences in the moduli (step h = 1e-3
    E: for 1/E-like terms the first and second differences err by h^2/E^2 = 1e-6
    relative, rounding 1e-16/1e-6 = 1e-10 on the second ones).  Mean: the correction is
    2.6 % of w0, so 1e-7 (measured 3e-8); std 1e-5."""
    robot, _ = _robot()
    geom, _ = _geom([0.1, -0.3, 0.35], [0.42, 0.3, 0.47])
    c = coupled_c1()
    terms = robot.terms
    h = 1e-3 * E
    eye = np.eye(4) * h

    def w(e):
        return V.deflection(geom, c, terms, tuple(e), FZ)

    e0 = np.full(4, E)
    w0 = w(e0)
    grad = np.array([(w(e0 + eye[i]) - w(e0 - eye[i])) / (2 * h) for i in range(4)])
    hess = np.empty((4, 4, w0.size))
    for i in range(4):
        for j in range(4):
            hess[i, j] = (w(e0 + eye[i] + eye[j]) - w(e0 + eye[i] - eye[j])
                          - w(e0 - eye[i] + eye[j]) + w(e0 - eye[i] - eye[j])) / (4 * h * h)
    mean = w0 + 0.5 * S ** 2 * np.trace(hess)
    std = np.sqrt(S ** 2 * (grad ** 2).sum(0) + 0.5 * S ** 4 * (hess ** 2).sum((0, 1)))
    m_t, s_t = robot.reliability.evaluate(c, geom, terms, FZ)
    np.testing.assert_allclose(m_t, mean, rtol=1e-7)
    np.testing.assert_allclose(s_t, std, rtol=1e-5)


# --------------------------------------------------------------------------
# 5. mirror and rotation
# --------------------------------------------------------------------------

MX = np.diag([1.0, 1.0, -1.0])   # the world reflection x -> -x on (w, th_x, th_y)


def _leg_full(leg, e_p, e_d):
    return _full(V.combine(leg[0], leg[1], 1.0 / e_p, 1.0 / e_d))


def test_symmetric_configuration_gives_mirror_image_legs():
    """At x = 0 the five-bar is symmetric; with link 2 the flipped link 1 (``mirrored``)
    leg 2 is leg 1's mirror image, C_leg,2 = Mx C_leg,1 Mx (th is an axial vector:
    x -> -x maps it to (th_x, -th_y)), so both legs carry the same vertical compliance and
    stiffness.  Exact up to rounding: 1e-12.  Not mirrored, a coupled C1 breaks it (leg
    2's vertical compliance measured 12-14 % off leg 1's: more than 5 % asserted)."""
    c = coupled_c1()
    terms = BEAMS["solid"].terms()
    for y in (0.3, 0.4, 0.48):
        geom, p = _geom(0.0, y)
        legs = V.leg_compliances([g[0] for g in geom], c, terms, True)
        c1_leg = _leg_full(legs[0], E, E)
        c2_leg = _leg_full(legs[1], E, E)
        np.testing.assert_allclose(c2_leg, MX @ c1_leg @ MX, rtol=1e-12,
                                   atol=1e-12 * np.abs(c1_leg).max())
        k1, k2 = (np.array(_full(V.leg_stiffness(leg, E, E))) for leg in legs)
        assert k1[0, 0] == pytest.approx(k2[0, 0], rel=1e-12)
        kc = _full(V.end_effector_stiffness(legs, (E,) * 4))
        np.testing.assert_allclose(kc, k1 + k2, rtol=1e-12, atol=1e-12 * np.abs(kc).max())
        # the symmetric robot: a vertical load at x = 0 does not tilt C about y
        assert abs(np.linalg.solve(kc, [1.0, 0.0, 0.0])[2]) < 1e-12 * np.linalg.solve(
            kc, [1.0, 0.0, 0.0])[0] * L2
        legs_r = V.leg_compliances([g[0] for g in geom], c, terms, False)
        c2_r = _leg_full(legs_r[1], E, E)
        assert abs(c2_r[0, 0] / c1_leg[0, 0] - 1) > 0.05


def test_mirrored_robot_is_symmetric_over_the_workspace():
    """With mirroring, the robot at (-x, y) is the mirror image of the robot at (x, y)
    with the legs' moduli swapped: w_C equal to 1e-12 on the whole grid."""
    geom, p = _grid()
    gm, _ = _geom(-p.x, p.y)
    c = coupled_c1()
    terms = BEAMS["solid"].terms()
    w = V.deflection(geom, c, terms, MODULI, FZ)
    swapped = (MODULI[1], MODULI[0], MODULI[3], MODULI[2])
    np.testing.assert_allclose(V.deflection(gm, c, terms, swapped, FZ), w, rtol=1e-12)


def test_rotating_a_leg_rotates_its_compliance():
    """Rotating w_i and u_i by phi rotates the leg's compliance at C: Q C Q^T with
    Q = diag(1, R(phi)) on (w, th_x, th_y).  1e-12 relative to the largest entry."""
    c = coupled_c1()
    terms = BEAMS["solid"].terms()
    w1, u1 = _dir(1.2), _dir(0.4)
    for phi in (0.5, -2.0, 3.0):
        rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
        q = np.eye(3)
        q[1:, 1:] = rot
        w1r, u1r = rot @ w1, rot @ u1
        for flipped in (False, True):
            base = (V.proximal_at_c(c, *w1, *u1, L2, flipped), V.distal_at_c(terms, *u1))
            turned = (V.proximal_at_c(c, *w1r, *u1r, L2, flipped), V.distal_at_c(terms, *u1r))
            cb, ct = _leg_full(base, 0.7 * E, E), _leg_full(turned, 0.7 * E, E)
            np.testing.assert_allclose(ct, q @ cb @ q.T, rtol=0,
                                       atol=1e-12 * np.abs(cb).max())


def test_robot_from_the_shipped_spec_and_pickling(spec):
    """The spec's distal link, moduli, mirroring and working mode reach the model; the
    model survives pickling (process runners) with its CasADi functions rebuilt."""
    import pickle

    robot = TopologyInputs.of(spec).vertical_robot(Lengths(L0, L1, L2, {}))
    assert robot.mirrored == spec.link.proximal_2_mirrored
    assert robot.working_mode == MODE and robot.u_max == spec.requirements.u_z_max_m
    assert robot.fz == spec.requirements.vertical_load_N
    assert robot.beam.link.diameter == spec.robot.distal_diameter_m
    geom = robot.geometry_at([0.0, 0.3], [0.4, 0.45])
    robot.row_function(3.0, 0.0)
    back = pickle.loads(pickle.dumps(robot))
    np.testing.assert_array_equal(back.ud_grid(C1, geom, 3.0), robot.ud_grid(C1, geom, 3.0))
    with pytest.raises(ValueError):
        robot.geometry_at([0.4], [0.58])   # out of reach for l1 + l2 = 0.68 m
