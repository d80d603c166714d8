"""Joint and drive springs (``model.joints``) in both five-bar models: closed forms, an
independent kinematic route, and springs off = the ideal-joint numbers, bit for bit."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from robecolo_nlp.model import vertical as V
from robecolo_nlp.model.joints import (BEARING_7004C, JointReliabilityModel, JointStiffness,
                                       angular_contact_pair, deflection as joint_deflection)
from robecolo_nlp.model.kinematics import posture
from robecolo_nlp.model.stiffness import ReliabilityModel, deflection, leg_geometry
from robecolo_nlp.topology.inputs import TopologyInputs
from robecolo_nlp.topology.robot import Lengths, WorkspaceGrid

L0, L1, L2 = 0.125, 0.28, 0.40
MODE = (1, -1)
E = 12.772e9
RECT = {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286, "y_max": 0.486}
CONFIGS = ((0.0, 0.386), (-0.4, 0.286), (0.4, 0.486), (0.25, 0.45))
#: a proximal link's in-plane compliance at B at unit modulus (link frame; an unsymmetric
#: part: c_xy != 0), the order of the k = 3 part's
C1 = np.array([[2.2e2, 2.4e2, 9.0e2], [2.4e2, 4.6e4, 4.4e5], [9.0e2, 4.4e5, 5.2e6]])
B_DISTAL = L2 / (math.pi * 0.08 ** 2 / 4)
SPRINGS = JointStiffness(drive_torsion=2e4, drive_tilt=5e4, bearing_radial=1e8,
                         bearing_tilt=5e4)


def _posture(x, y):
    return posture(np.atleast_1d(float(x)), np.atleast_1d(float(y)), L0, L1, L2, MODE)


def _circles(b1, r1, b2, r2, sign=1.0):
    """The intersection of two circles on the side ``sign`` of B1 -> B2."""
    d = b2 - b1
    dist = np.hypot(*d)
    a = (r1 * r1 - r2 * r2 + dist * dist) / (2 * dist)
    h = math.sqrt(r1 * r1 - a * a)
    e = d / dist
    return b1 + a * e + sign * h * np.array([-e[1], e[0]])


def _kinematic_compliance(x, y, c1_std, e_link, b_over_e, springs):
    """End-effector compliance (2 x 2) by energy and kinematics alone: eight independent
    coordinates theta = (q_1, q_2, the elastic displacement of B_1 and of B_2 in their link
    frames (2 each), the legs' lengths), each with its own compliance, and C = F(theta) the
    intersection of the two circles; equilibrium gives dC = J K^-1 J^T f, J = dF/dtheta by
    central differences.  Nothing of model.stiffness or model.joints is used."""
    p = _posture(x, y)
    q0 = np.array([p.q1[0], p.q2[0]])
    a = (np.array([-L0 / 2, 0.0]), np.array([L0 / 2, 0.0]))
    c_t, _, c_r, _ = springs.compliances

    def forward(theta):
        bs = []
        for i in range(2):
            q = theta[i]
            w = np.array([math.cos(q), math.sin(q)])
            n = np.array([-w[1], w[0]])
            dx, dy = theta[2 + 2 * i], theta[3 + 2 * i]
            bs.append(a[i] + (L1 + dx) * w + dy * n)
        return _circles(bs[0], theta[6], bs[1], theta[7], 1.0)

    theta0 = np.array([*q0, 0.0, 0.0, 0.0, 0.0, L2, L2])
    assert np.allclose(forward(theta0), [x, y], atol=1e-12)
    jac = np.zeros((2, 8))
    for k in range(8):
        step = np.zeros(8)
        step[k] = 1e-6
        jac[:, k] = (forward(theta0 + step) - forward(theta0 - step)) / 2e-6
    comp = np.zeros((8, 8))
    comp[0, 0] = comp[1, 1] = c_t
    comp[2:4, 2:4] = c1_std[0] / e_link
    comp[4:6, 4:6] = c1_std[1] / e_link
    comp[6, 6] = comp[7, 7] = b_over_e + 2.0 * c_r      # distal stretch, bearings at B and C
    return jac @ comp @ jac.T


def _model_compliance(x, y, c1, moduli, springs):
    p = _posture(x, y)
    a = leg_geometry(p, (c1[0, 0], c1[0, 1], c1[1, 1]), True)
    out = np.zeros((2, 2))
    for j, f in enumerate(((1.0, 0.0), (0.0, 1.0))):
        if springs is None:
            u = deflection(p, a, B_DISTAL, moduli, f)
        else:
            u = joint_deflection(p, a, B_DISTAL, springs.leg_series(p, L1), moduli, f)
        out[:, j] = [float(u[0][0]), float(u[1][0])]
    return out


def _mirrored(c):
    m = np.diag([1.0, -1.0])
    return m @ c[:2, :2] @ m


@pytest.mark.parametrize("x, y", CONFIGS)
def test_springs_alone_give_their_compliance_through_the_kinematics(x, y):
    """Rigid links (every modulus 1e30) and only the springs: the drive's torsion and the
    bearings' radial compliance mapped through the five-bar's kinematics."""
    huge = (1e30,) * 4
    got = _model_compliance(x, y, C1, huge, SPRINGS)
    want = _kinematic_compliance(x, y, (np.zeros((2, 2)),) * 2, 1.0, 0.0, SPRINGS)
    assert np.allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max())
    # the torsion alone: J diag(1/k_t) J^T with J the kinematic Jacobian
    torsion = JointStiffness(2e4, math.inf, math.inf, math.inf)
    got_t = _model_compliance(x, y, C1, huge, torsion)
    from robecolo_nlp.model.kinematics import kinematic_jacobian
    jk = np.array(kinematic_jacobian(_posture(x, y), L1, L2), float).reshape(2, 2)
    assert np.allclose(got_t, jk @ jk.T / 2e4, rtol=1e-9, atol=1e-12 * np.abs(got_t).max())


@pytest.mark.parametrize("x, y", CONFIGS)
def test_springs_on_elastic_links_are_the_series_sum(x, y):
    """Elastic links (the link's 2 x 2 at B, the mirrored part for leg 2, the distal links'
    stretch) with the springs in series: the kinematic route with every compliance at once
    (``_kinematic_compliance``); springs off: the ideal-joint model of model.stiffness."""
    cs = (C1[:2, :2], _mirrored(C1))
    got = _model_compliance(x, y, C1, (E,) * 4, SPRINGS)
    want = _kinematic_compliance(x, y, cs, E, B_DISTAL / E, SPRINGS)
    assert np.allclose(got, want, rtol=1e-6, atol=1e-6 * np.abs(want).max())
    ideal = _model_compliance(x, y, C1, (E,) * 4, None)
    want0 = _kinematic_compliance(x, y, cs, E, B_DISTAL / E, JointStiffness.rigid())
    assert np.allclose(ideal, want0, rtol=1e-6, atol=1e-6 * np.abs(want0).max())
    assert np.trace(got) > np.trace(ideal)


def test_drive_torsion_is_the_rotation_compliance_at_a_seen_at_b():
    """In the link frame the torsion adds l1^2 / k_t to c_yy (g = (0, l1, 1)) and the bearing
    at B 1 / k_r to both translations: the legs' a_i of that sum are a_i + s_i less the
    bearing at C."""
    extra = SPRINGS.link_compliance_at_b(L1)
    assert extra[1, 1] == pytest.approx(L1 ** 2 / 2e4 + 1e-8, rel=1e-14)
    assert extra[2, 2] == pytest.approx(1 / 2e4, rel=1e-14)
    assert extra[0, 0] == pytest.approx(1e-8, rel=1e-14) and extra[0, 1] == 0.0
    p = _posture(0.25, 0.45)
    c = C1 / E + extra
    a_sum = leg_geometry(p, (c[0, 0], c[0, 1], c[1, 1]), True)
    a = leg_geometry(p, (C1[0, 0], C1[0, 1], C1[1, 1]), True)
    s = SPRINGS.leg_series(p, L1)
    for i in range(2):
        assert float(a_sum[i][0]) == pytest.approx(float(a[i][0] / E + s[i][0]) - 1e-8,
                                                   rel=1e-12)


def test_rigid_springs_change_nothing_in_the_plane():
    p = _posture(0.25, 0.45)
    a = leg_geometry(p, (C1[0, 0], C1[0, 1], C1[1, 1]), True)
    s = JointStiffness.rigid().leg_series(p, L1)
    assert np.all(s[0] == 0.0) and np.all(s[1] == 0.0)
    for f in ((20.0, 0.0), (0.0, 20.0)):
        ideal = deflection(p, a, B_DISTAL, (E,) * 4, f)
        got = joint_deflection(p, a, B_DISTAL, s, (E,) * 4, f)
        assert np.array_equal(np.asarray(got), np.asarray(ideal))


# --------------------------------------------------------------------------
# out of the plane
# --------------------------------------------------------------------------

def _vertical(x, y, c1, terms, joints, moduli=(1e20,) * 4):
    p = _posture(x, y)
    geom = np.vstack(V.geometry(p))
    return float(np.ravel(V.deflection(geom, c1, terms, moduli, 20.0, True, joints))[0]), p


BEAM = V.DistalBeam(L2).terms()
PLATE = (2.1e4, 1.2e4, -1.3e5, 4.6e6, -9.2e4, 1.0e6)     # the k = 3 part's, unit modulus


@pytest.mark.parametrize("x, y", CONFIGS)
def test_drive_tilt_alone_turns_the_rigid_robot_about_a1_a2(x, y):
    """Rigid links and the drives' tilt springs only: the two legs, joined at C for
    (w, th_x, th_y), are one rigid body held at A1 and A2 (w = 0), so it turns about the line
    A1 A2 (the x axis) against both springs: w_C = F y_C^2 / (2 k)."""
    w, _ = _vertical(x, y, PLATE, BEAM, (L1, 1 / 5e4, 0.0, 0.0))
    assert w == pytest.approx(20.0 * y * y / (2 * 5e4), rel=1e-7)


@pytest.mark.parametrize("x, y", CONFIGS)
def test_bearing_tilt_at_b_alone_turns_the_distal_links_about_b1_b2(x, y):
    """Rigid links, tilt springs at B_i only: the distal links and C turn about the line
    B1 B2: w_C = F d^2 / (2 k), d the distance of C from that line."""
    w, p = _vertical(x, y, PLATE, BEAM, (L1, 0.0, 1 / 5e4, 0.0))
    b1 = np.array([p.b1x[0], p.b1y[0]])
    b2 = np.array([p.b2x[0], p.b2y[0]])
    e = (b2 - b1) / np.hypot(*(b2 - b1))
    r = np.array([x, y]) - b1
    d = e[0] * r[1] - e[1] * r[0]
    assert w == pytest.approx(20.0 * d * d / (2 * 5e4), rel=1e-7)


def test_tilt_at_c_alone_does_not_sag_a_rigid_robot():
    """The joint at C passes F_z: with rigid legs and tilt springs at C only, C cannot move
    vertically (w_C is the rigid links' 1e-20-scale value)."""
    w, _ = _vertical(0.25, 0.45, PLATE, BEAM, (L1, 0.0, 0.0, 1 / 5e4))
    w0, _ = _vertical(0.25, 0.45, PLATE, BEAM, None)
    assert abs(w) < 1e-12 and w == pytest.approx(w0, rel=1e-6)


@pytest.mark.parametrize("x, y", CONFIGS)
def test_leg_springs_are_the_transported_tilt_compliances(x, y):
    """J_i = sum over the springs of T(r) diag(0, c, c) T(r)^T, T the rigid transport
    w_C = w_P + th_x r_y - th_y r_x (r = C - P), built here as matrices."""
    p = _posture(x, y)
    geom = np.vstack(V.geometry(p))
    terms = SPRINGS.vertical_terms(L1)
    legs = V.leg_compliances(geom, PLATE, BEAM, True, terms)
    ideal = V.leg_compliances(geom, PLATE, BEAM, True)
    a = (np.array([-L0 / 2, 0.0]), np.array([L0 / 2, 0.0]))
    c = np.array([x, y])
    for i, (bx, by) in enumerate(((p.b1x[0], p.b1y[0]), (p.b2x[0], p.b2y[0]))):
        j = np.zeros((3, 3))
        for point, comp in ((a[i], 1 / 5e4), (np.array([bx, by]), 1 / 5e4), (c, 1 / 5e4)):
            r = c - point
            t = np.array([[1.0, r[1], -r[0]], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
            j += t @ np.diag([0.0, comp, comp]) @ t.T
        got = np.array([float(np.ravel(v)[0]) for v in legs[i][2]])
        want = np.array([j[0, 0], j[0, 1], j[0, 2], j[1, 1], j[1, 2], j[2, 2]])
        assert np.allclose(got, want, rtol=1e-12, atol=1e-20)
        for k in range(2):            # (P, D) untouched
            assert all(np.array_equal(u, v) for u, v in zip(legs[i][k], ideal[i][k]))


def test_vertical_samples_and_moments_carry_the_springs():
    """The Monte Carlo path (compliance_samples, a fifth constant factor) and the Taylor
    moments see the same springs as the deflection."""
    geom = np.vstack(V.geometry(posture(np.array([0.0, -0.4, 0.4]), np.array([0.386, 0.286,
                                                                                0.486]),
                                        L0, L1, L2, MODE)))
    terms = SPRINGS.vertical_terms(L1)
    rng = np.random.default_rng(1)
    moduli = E * (1 + 0.16 * rng.standard_normal((4, 7)))
    samples = V.compliance_samples(geom, PLATE, BEAM, moduli, joints=terms)
    for s in range(moduli.shape[1]):
        one = V.deflection(geom, PLATE, BEAM, tuple(moduli[:, s]), 1.0, True, terms)
        assert np.allclose(samples[s], one, rtol=1e-12)
    rel = V.VerticalReliabilityModel(E, 1e-3, True, terms)      # ~no spread: mean = nominal
    mean, std = rel.evaluate(PLATE, geom, BEAM, 20.0)
    nominal = np.abs(V.deflection(geom, PLATE, BEAM, (E,) * 4, 20.0, True, terms))
    assert np.allclose(mean, nominal, rtol=1e-9) and np.all(std < 1e-9 * nominal)
    ideal = np.abs(V.deflection(geom, PLATE, BEAM, (E,) * 4, 20.0, True))
    assert np.all(nominal > ideal)


# --------------------------------------------------------------------------
# the robot models: springs off are the ideal-joint numbers, bit for bit
# --------------------------------------------------------------------------

def _lengths():
    return Lengths(L0, L1, L2, dict(RECT), "paper")


def test_spec_without_or_with_disabled_joints_gives_ideal_joints(spec):
    values = dict(drive_torsion_Nm_per_rad=3e4, drive_tilt_Nm_per_rad=6e4,
                  bearing_radial_N_per_m=2e8, bearing_tilt_Nm_per_rad=7e4)
    off = SimpleNamespace(enabled=False, **values)
    assert JointStiffness.enabled_in(off) is None
    assert JointStiffness.from_table(off) == JointStiffness(3e4, 6e4, 2e8, 7e4)
    on = SimpleNamespace(enabled=True, **values)
    assert JointStiffness.enabled_in(on) == JointStiffness(3e4, 6e4, 2e8, 7e4)
    tables = dict(robot=spec.robot, requirements=spec.requirements, material=spec.material,
                  link=spec.link, topology=spec.topology, reliability=spec.reliability)
    assert TopologyInputs.of(SimpleNamespace(**tables)).joints is None   # no [joints] table
    assert TopologyInputs.of(SimpleNamespace(**tables, joints=on)).joints == \
        JointStiffness(3e4, 6e4, 2e8, 7e4)
    # the shipped spec keeps the joints off: both robot models have ideal joints
    assert spec.joints.enabled is False
    robot = TopologyInputs.of(spec).robot_data(_lengths(), vertical=True)
    assert robot.joints is None and robot.vertical.joints is None


def test_springs_off_leave_the_robot_numbers_bit_identical(spec):
    """RobotData / VerticalRobot without springs evaluate exactly the ideal-joint formulas
    (the same code, not merely the same values to round-off)."""
    lengths = _lengths()
    robot = TopologyInputs.of(spec).robot_data(lengths, vertical=True, joints=None)
    assert robot.joints is None and robot.vertical.joints is None
    grid = WorkspaceGrid.build(lengths, (9, 3), robot.working_mode, robot.mirrored)
    c = np.concatenate([[C1[0, 0], C1[0, 1], C1[1, 1]], PLATE])
    ud = robot.ud_grid(grid, c, 3.0)
    a1, a2 = grid.leg_terms(c[:3])
    rel = ReliabilityModel(spec.material.E_mean_Pa, spec.material.E_std_Pa, spec.topology.moments)
    for row, f in enumerate(robot.loads):
        m, s = rel.evaluate(a1, a2, robot.b, grid.units, f)
        assert np.array_equal(ud[row], m + 3.0 * s)
    vrel = V.VerticalReliabilityModel(spec.material.E_mean_Pa, spec.material.E_std_Pa,
                                      robot.mirrored)
    m, s = vrel.evaluate(PLATE, grid.vertical_geometry, robot.vertical.terms, robot.vertical.fz)
    assert np.array_equal(ud[-1], m + 3.0 * s)
    w = robot.vertical.deflection_grid(PLATE, grid.vertical_geometry)
    assert np.array_equal(w, V.deflection(grid.vertical_geometry, PLATE, robot.vertical.terms,
                                          (spec.material.E_mean_Pa,) * 4, robot.vertical.fz,
                                          robot.mirrored))
    u = robot.nominal_deflection(grid, c[:3], (20.0, 0.0))
    assert np.array_equal(np.asarray(u), np.asarray(deflection(
        grid.posture, (a1, a2), robot.b, (spec.material.E_mean_Pa,) * 4, (20.0, 0.0))))
    # rigid springs through the springs' code: the same values to round-off
    rigid = TopologyInputs.of(spec).robot_data(lengths, vertical=True, joints=JointStiffness.rigid())
    assert np.allclose(rigid.ud_grid(grid, c, 3.0), ud, rtol=1e-12, atol=0.0)


def test_springs_enter_the_constraint_rows_with_exact_derivatives(spec):
    """With springs the u_d rows grow, the NLP's rows agree with ud_grid, and their
    derivatives in the link's compliance numbers match central differences."""
    from tests.finite_differences import best_relative_error

    lengths = _lengths()
    ideal = TopologyInputs.of(spec).robot_data(lengths, vertical=True, joints=None)
    robot = TopologyInputs.of(spec).robot_data(lengths, vertical=True, joints=SPRINGS)
    grid = WorkspaceGrid.build(lengths, (9, 3), robot.working_mode, robot.mirrored)
    c = np.concatenate([[C1[0, 0], C1[0, 1], C1[1, 1]], PLATE])
    ud, ud0 = robot.ud_grid(grid, c, 3.0), ideal.ud_grid(grid, c, 3.0)
    assert np.all(ud > ud0)
    critical = [(i, li) for li in range(3) for i in (0, 4, 13, 26)]
    fun = robot.constraint_function(grid, critical, 3.0, 0.0)
    g, dg = fun(c)
    lim = robot.limits
    for r, (i, li) in enumerate(critical):
        assert g[r] == pytest.approx((ud[li, i] ** 2 - lim[li] ** 2) / lim[li] ** 2, rel=1e-9)
    for k in range(9):
        d = np.zeros(9)
        d[k] = c[k]
        err = best_relative_error(lambda v: fun(v)[0], c, d, dg[:, k] * c[k],
                                  scale=np.abs(dg * c).max())
        assert err < 1e-6, (k, err)
    # the springs' moments with s = 0 are the ideal ones
    jr = JointReliabilityModel(spec.material.E_mean_Pa, spec.material.E_std_Pa)
    a1, a2 = grid.leg_terms(c[:3])
    m, s = jr.evaluate(a1, a2, robot.b, grid.units, (20.0, 0.0), (0.0, 0.0))
    m0, s0 = ideal.reliability.evaluate(a1, a2, robot.b, grid.units, (20.0, 0.0))
    assert np.allclose(m, m0, rtol=1e-12) and np.allclose(s, s0, rtol=1e-9)


def test_catalogue_formula_behind_the_bearing_defaults():
    """The pair of angular-contact bearings of the defaults (7004 C, light preload): the
    radial stiffness within 20 % of 1e8 N/m, the tilt with rows at the faces of the 49 mm
    link within 25 % of 5e4 N m/rad, and tilt / radial = l^2 / cos^2(alpha)."""
    b = BEARING_7004C
    pair = angular_contact_pair(b["preload_N"], b["balls"], b["ball_diameter_m"],
                                b["pitch_diameter_m"], b["contact_angle_deg"], 0.037)
    assert pair["radial_N_per_m"] == pytest.approx(1e8, rel=0.2)
    assert pair["tilt_Nm_per_rad"] == pytest.approx(5e4, rel=0.25)
    alpha = math.radians(b["contact_angle_deg"])
    lever = 0.5 * b["pitch_diameter_m"] * math.sin(alpha) + 0.5 * 0.037 * math.cos(alpha)
    assert pair["tilt_Nm_per_rad"] / pair["radial_N_per_m"] == pytest.approx(
        lever ** 2 / math.cos(alpha) ** 2, rel=1e-12)
    # the Hertz law: the stiffness grows as the preload^(1/3)
    heavy = angular_contact_pair(8 * b["preload_N"], b["balls"], b["ball_diameter_m"],
                                 b["pitch_diameter_m"], b["contact_angle_deg"], 0.037)
    assert heavy["radial_N_per_m"] / pair["radial_N_per_m"] == pytest.approx(2.0, rel=1e-12)
    with pytest.raises(ValueError, match="drive_torsion"):
        JointStiffness(drive_torsion=-1.0)


def test_robot_with_springs_survives_pickling(spec):
    """Process runners ship the robot model: its springs and their moments come back."""
    import pickle

    lengths = _lengths()
    robot = TopologyInputs.of(spec).robot_data(lengths, vertical=True, joints=SPRINGS)
    grid = WorkspaceGrid.build(lengths, (5, 2), robot.working_mode, robot.mirrored)
    c = np.concatenate([[C1[0, 0], C1[0, 1], C1[1, 1]], PLATE])
    before = robot.ud_grid(grid, c, 3.0)
    again = pickle.loads(pickle.dumps(robot))
    assert again.joints == SPRINGS and again.vertical.joints == SPRINGS
    assert np.array_equal(again.ud_grid(grid, c, 3.0), before)
