"""The out-of-plane (MITC4 plate) link model: element properties, cantilever strips
against beam and torsion theory, exact symmetries, sensitivities, and a second
implementation (scikit-fem) on the solid paper link."""
import numpy as np
import pytest

from robecolo_nlp.model.material import (SectionStiffness, isotropic_plane_stress,
                                         isotropic_section)
from robecolo_nlp.topology.fe.link import CondensedLink, TieGroup
from robecolo_nlp.topology.fe.mesh import GridMesh, LinkDomain, rectangle_mesh
from robecolo_nlp.topology.fe.plate import (CondensedPlateLink, element_stiffness,
                                            mitc4_matrices, plate_link_model)

NU, T, L = 0.3, 0.05, 0.28          # Poisson's ratio, plate thickness, strip length (m)
G = 0.5 / (1 + NU)                  # shear modulus at unit E
KAPPA = 5.0 / 6.0                   # the section's shear correction factor
ISO = isotropic_section(T, NU, 1.0)


def _strip_model(b, section=ISO, h=0.001, solver="auto"):
    """[0, L] x [-b/2, b/2]: edge x = 0 clamped, edge x = L tied to a master at (L, 0)."""
    m = rectangle_mesh(L, b, h)
    x = m.node_xy
    clamp = np.nonzero(np.isclose(x[:, 0], 0.0))[0]
    tip = np.nonzero(np.isclose(x[:, 0], L))[0]
    return m, CondensedPlateLink(m, TieGroup(clamp, np.zeros(2)),
                                 TieGroup(tip, np.array([L, 0.0])), section, solver)


@pytest.fixture(scope="module")
def strips():
    """The two cantilever strips of the brief at 1 mm: compliance and unit-load fields."""
    out = {}
    for b in (0.08, 0.006):
        m, fe = _strip_model(b)
        w = np.ones(m.n_elements)
        out[b] = (m, fe.analyse(w, sensitivities=False)[0], fe.nodal_displacements(w))
    return out


def _saint_venant_beta(a, b, terms=200):
    """J / (a b^3) of an a x b rectangle (a >= b), Saint-Venant's series (Timoshenko &
    Goodier, Theory of Elasticity, sec. 109): the exact values behind the usual table."""
    n = np.arange(1, 2 * terms, 2)
    return (1 - 192 / np.pi ** 5 * (b / a) * np.sum(np.tanh(n * np.pi * a / (2 * b)) / n ** 5)) / 3


def _mindlin_strip_j(b, t=T, kappa=KAPPA):
    """Torsion constant of an infinitely long Mindlin plate strip of width b, free edges:
    J = b t^3 / 3 (1 - tanh(z) / z), z = k b / 2, k^2 = S / D_66 = 12 kappa / t^2 (warping
    free; derived from the plate equations with beta_x = phi chi(y), beta_y = phi x)."""
    z = np.sqrt(12 * kappa) / t * b / 2
    return b * t ** 3 / 3 * (1 - np.tanh(z) / z)


def _orthotropic(theta, e_l=1.0, e_t=0.12, g_lt=0.08, nu_lt=0.45):
    """Plane-stress matrix of an orthotropic ply with its grain at theta to x (unit E_L)."""
    d = 1 - nu_lt * nu_lt * e_t / e_l
    q = np.array([[e_l / d, nu_lt * e_t / d, 0], [nu_lt * e_t / d, e_t / d, 0], [0, 0, g_lt]])
    c, s = np.cos(theta), np.sin(theta)
    strain_to_ply = np.array([[c * c, s * s, c * s], [s * s, c * c, -c * s],
                              [-2 * c * s, 2 * c * s, c * c - s * s]])
    return strain_to_ply.T @ q @ strain_to_ply


#: fully anisotropic: D_16, D_26 != 0 and a coupled transverse shear S_12 != 0
ANISO = SectionStiffness(T, _orthotropic(np.radians(30)) * T,
                         _orthotropic(np.radians(30)) * T ** 3 / 12,
                         np.array([[0.06, 0.015], [0.015, 0.02]]) * T, 1.0)


def _scaled(k, h):
    """K with rotations measured as h * theta: comparable entries for eigenvalue checks."""
    s = np.tile([1.0, 1.0 / h, 1.0 / h], k.shape[0] // 3)
    return k * s[:, None] * s[None, :]


def _patch(n=3, h=0.01):
    """Free n x n patch of elements: (mesh, assembled 3-DOF-per-node stiffness)."""
    m = rectangle_mesh(n * h, n * h, h)
    ke = element_stiffness(h, ANISO.bending, ANISO.shear)
    k = np.zeros((3 * m.n_nodes, 3 * m.n_nodes))
    for el in m.elements:
        d = np.ravel([[3 * i, 3 * i + 1, 3 * i + 2] for i in el])
        k[np.ix_(d, d)] += ke
    return m, k


# ----------------------------------------------------------------------------------------
# the element

@pytest.mark.parametrize("h_el", [0.001, 0.02])
def test_element_and_patch_have_only_the_three_rigid_body_modes(h_el):
    """MITC4's known property (no spurious zero-energy modes): one element and a free 3 x 3
    patch each have exactly 3 zero eigenvalues, spanned by w = 1, rotation about x, about
    y.  One-point shear integration would leave w-hourglass modes: 4 or more zeros."""
    ke = element_stiffness(h_el, ISO.bending, ISO.shear)
    m, k = _patch(3, h_el)
    one = h_el * np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # element order
    for mat, xy in ((ke, one), (k, m.node_xy)):
        ev = np.linalg.eigvalsh(_scaled(mat, h_el))
        # 1e-9: rounding of an O(1) matrix is ~1e-15; the smallest straining mode of these
        # patches is > 1e-4 of the largest eigenvalue
        assert np.sum(ev < 1e-9 * ev.max()) == 3
        assert ev[3] > 1e-6 * ev.max()
        n = xy.shape[0]
        for wxy in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):   # (w_B, theta_x, theta_y), B at 0
            u = np.zeros((n, 3))
            u[:, 0] = wxy[0] + wxy[1] * xy[:, 1] - wxy[2] * xy[:, 0]
            u[:, 1], u[:, 2] = wxy[1], wxy[2]
            # a rigid motion with the notes' sign convention strains nothing
            assert np.abs(mat @ u.ravel()).max() < 1e-12 * np.abs(mat).max()


def test_constant_curvature_patch_test():
    """Nodal values of w = (a x^2 + 2 b xy + c y^2) / 2 with beta = grad w: the MITC4 shear
    strains vanish at the tying points, so the patch's energy is exactly the bending energy
    area * kappa^T D kappa / 2, kappa = (a, c, 2b), to rounding (1e-12).  A bilinear plate
    with fully integrated shear adds 0.8 % of parasitic shear energy here (h = 10 mm,
    t = 50 mm), the origin of shear locking as t / h falls."""
    h_el, a, b, c = 0.01, 0.7, -0.3, 0.4
    m, k = _patch(3, h_el)
    x, y = m.node_xy.T
    u = np.zeros((m.n_nodes, 3))
    u[:, 0] = 0.5 * (a * x * x + 2 * b * x * y + c * y * y)
    beta_x, beta_y = a * x + b * y, b * x + c * y
    u[:, 1], u[:, 2] = beta_y, -beta_x         # theta_x = beta_y, theta_y = -beta_x
    kappa = np.array([a, c, 2 * b])
    exact = 0.5 * (3 * h_el) ** 2 * kappa @ ANISO.bending @ kappa
    assert 0.5 * u.ravel() @ k @ u.ravel() == pytest.approx(exact, rel=1e-12)
    kb, ks = mitc4_matrices(h_el, ANISO.bending, ANISO.shear)
    ue = u[m.elements[0]]
    ub = np.column_stack([ue[:, 0], -ue[:, 2], ue[:, 1]]).ravel()   # one element, (w, beta)
    assert abs(ub @ ks @ ub) < 1e-12 * (ub @ kb @ ub)


# ----------------------------------------------------------------------------------------
# cantilever strips against beam theory (1 mm elements, L = 280 mm, t = 50 mm)

@pytest.mark.parametrize("b", [0.08, 0.006])
def test_cantilever_strip_bending_matches_timoshenko(strips, b):
    """Tip force: w = L^3/(3 E I) + L/(kappa G A), section rotation theta_y = -L^2/(2 E I);
    tip moment: theta_y = L / (E I); I = b t^3 / 12, A = b t.

    Beam E, not the plate's E / (1 - nu^2), for both widths: the long edges are free, so
    M_yy = 0 and the strip is in uniaxial bending stress (the anticlastic curvature is
    free).  Only near the clamp, which suppresses the anticlastic curvature over a length
    of about b, is the plate modulus approached: measured 1.25 % stiffer than Timoshenko
    at b = 80 mm, 0.09 % at b = 6 mm.  2 %: that root effect plus 1 mm discretisation; the
    plate modulus would be 9 % off and the Euler-Bernoulli beam 2.5 % off (shear term)."""
    _, c, _ = strips[b]
    inertia, area = b * T ** 3 / 12, b * T
    w_ref = L ** 3 / (3 * inertia) + L / (KAPPA * G * area)
    assert c[0, 0] == pytest.approx(w_ref, rel=0.02)
    assert c[0, 2] == pytest.approx(-L ** 2 / (2 * inertia), rel=0.02)   # sign: beta_x = -theta_y
    assert c[2, 2] == pytest.approx(L / inertia, rel=0.02)
    assert abs(c[0, 0] / (w_ref * (1 - NU ** 2)) - 1) > 0.05          # not the plate modulus
    # a symmetric strip: bending and torsion uncoupled
    assert abs(c[0, 1]) < 1e-9 * np.sqrt(c[0, 0] * c[1, 1])
    assert abs(c[1, 2]) < 1e-9 * np.sqrt(c[1, 1] * c[2, 2])


@pytest.mark.parametrize("b", [0.08, 0.006])
def test_cantilever_strip_torsion_matches_saint_venant(strips, b):
    """Tip torque: theta_x = T L / (G J), J = beta a b^3 (a x b the 80 x 50 or 50 x 6 mm
    section, beta 0.204 and 0.308).  Measured: 0.970 at 80 mm, 1.027 at 6 mm.  6 %: the
    tip tie and the clamp restrain warping (-3 % at 80 mm, -9 % at 6 mm, see the twist-rate
    test), and at 6 mm the Mindlin plate's own torsion is 12 % softer than Saint-Venant's:
    at 6 mm the two cancel, they are not small (test_free_twist_rate...)."""
    _, c, _ = strips[b]
    a_, b_ = max(b, T), min(b, T)
    j = _saint_venant_beta(a_, b_) * a_ * b_ ** 3
    assert c[1, 1] == pytest.approx(L / (G * j), rel=0.06)


def test_saint_venant_series_reproduces_the_table():
    # Timoshenko & Goodier's table: a/b = 1, 1.5, 2, 3, 10 -> 0.141, 0.196, 0.229, 0.263, 0.312
    for ratio, beta in ((1, 0.141), (1.5, 0.196), (2, 0.229), (3, 0.263), (10, 0.312)):
        assert _saint_venant_beta(ratio, 1.0) == pytest.approx(beta, abs=6e-4)


@pytest.mark.parametrize("b, sv_ratio", [(0.08, (0.98, 1.02)), (0.006, (1.08, 1.17))])
def test_free_twist_rate_matches_the_mindlin_strip(strips, b, sv_ratio):
    """Mid-span twist rate d theta_x / dx (middle third, centre line), away from the ends'
    warping restraint, against the Mindlin strip's closed form (_mindlin_strip_j): 1 %
    (discretisation only; measured 0.25 % at 80 mm, 0.04 % at 6 mm).

    Against Saint-Venant the Mindlin plate is right for the wide strip (measured 1.000)
    and 12 % too soft for the narrow one (1.125): across a 6 mm width the torsion is
    carried by transverse shear gamma_xz nearly uniform through the 50 mm thickness,
    which the shear factor 5/6 (fitted to the parabolic profile of bending) undervalues.
    A model property, not a discretisation error: asserted so that a change shows."""
    m, c, u = strips[b]
    x, y = m.node_xy.T
    mid = np.isclose(y, 0.0) & (x > L / 3) & (x < 2 * L / 3)
    rate = np.polyfit(x[mid], u[mid, 1, 1], 1)[0]        # theta_x under the unit torque
    assert rate * G * _mindlin_strip_j(b) == pytest.approx(1.0, rel=0.01)
    a_, b_ = max(b, T), min(b, T)
    ratio = rate * G * _saint_venant_beta(a_, b_) * a_ * b_ ** 3
    assert sv_ratio[0] < ratio < sv_ratio[1]
    # the tip twist sits below the free rate's L * rate: warping restrained at both ends
    assert c[1, 1] < L * rate


def test_anisotropic_narrow_strip_matches_its_reduced_compliance():
    """A 6 mm strip of the fully anisotropic section: free edges and narrowness give
    M_yy = M_xy = Q_y = 0, so w_tip = L^3/(3b) (D^-1)_11 + L/b (S^-1)_11 and
    theta_y = -L^2/(2b) (D^-1)_11 under a tip force.  1 %: measured 0.15 % (the clamp's
    boundary layer, about b long).  Any mix-up of D's or S's indices shifts these by far
    more (D_11 alone instead of 1/(D^-1)_11 is 55 % off)."""
    b = 0.006
    m, fe = _strip_model(b, ANISO)
    c, _ = fe.analyse(np.ones(m.n_elements), sensitivities=False)
    di, si = np.linalg.inv(ANISO.bending)[0, 0], np.linalg.inv(ANISO.shear)[0, 0]
    assert c[0, 0] == pytest.approx(L ** 3 / (3 * b) * di + L / b * si, rel=0.01)
    assert c[0, 2] == pytest.approx(-L ** 2 / (2 * b) * di, rel=0.01)
    assert abs(1 / ANISO.bending[0, 0] / di - 1) > 0.3


# ----------------------------------------------------------------------------------------
# exact properties

def _small_link():
    dom = LinkDomain(0.12, width=0.04, hole_diameter=0.02, ring_width=0.003, thickness=T)
    return dom, dom.mesh(0.004)


def _ties(dom, mesh):
    ra, ca = dom.rim_nodes(mesh, "A")
    rb, cb = dom.rim_nodes(mesh, "B")
    return TieGroup(ra, ca), TieGroup(rb, cb)


def test_quarter_turn_rotates_the_compliance(rng):
    """The strip along x and the same strip along y (mesh, weights and material turned by
    +90 deg about z) give C' = G C G^T, G = diag(1, Q), Q the rotation (theta' = Q theta):
    with D' = P D P (P swaps xx, yy and flips the shear) and S' = Q S Q^T.  To rounding
    (1e-10): the two meshes are exact images of each other."""
    b, length, h = 0.012, 0.06, 0.002
    m1 = rectangle_mesh(length, b, h)
    x = m1.node_xy
    fe1 = CondensedPlateLink(m1, TieGroup(np.nonzero(np.isclose(x[:, 0], 0))[0], np.zeros(2)),
                             TieGroup(np.nonzero(np.isclose(x[:, 0], length))[0],
                                      np.array([length, 0.0])), ANISO, "superlu")
    q = np.array([[0.0, -1.0], [1.0, 0.0]])
    p = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    turned = SectionStiffness(T, p @ ANISO.membrane @ p, p @ ANISO.bending @ p,
                              q @ ANISO.shear @ q.T, 1.0)
    ny, nx = m1.element_mask.shape
    m2 = GridMesh(h, -0.5 * b, 0.0, ny, nx, np.ones((nx, ny), bool), np.zeros((nx, ny), bool))
    y2 = m2.node_xy
    fe2 = CondensedPlateLink(m2, TieGroup(np.nonzero(np.isclose(y2[:, 1], 0))[0], np.zeros(2)),
                             TieGroup(np.nonzero(np.isclose(y2[:, 1], length))[0],
                                      np.array([0.0, length])), turned, "superlu")
    w1 = rng.uniform(0.2, 1.0, m1.n_elements)
    # element of m2 at q @ (centre of m1's element)
    key = {tuple(np.rint(cxy / h * 2).astype(int)): i for i, cxy in enumerate(m2.centres)}
    w2 = np.empty(m2.n_elements)
    for i, cxy in enumerate(m1.centres):
        w2[key[tuple(np.rint(q @ cxy / h * 2).astype(int))]] = w1[i]
    c1, _ = fe1.analyse(w1, sensitivities=False)
    c2, _ = fe2.analyse(w2, sensitivities=False)
    g = np.eye(3)
    g[1:, 1:] = q
    np.testing.assert_allclose(c2, g @ c1 @ g.T, rtol=0, atol=1e-10 * np.abs(c1).max())
    assert np.abs(c1[1, 2]) > 1e-3 * np.sqrt(c1[1, 1] * c1[2, 2])   # not trivially diagonal


@pytest.mark.parametrize("section", [ISO, ANISO], ids=["isotropic", "anisotropic"])
def test_a_part_flipped_over_mirrors_the_compliance(section, rng):
    """y -> -y (the mirrored proximal link): weights mirrored and the material with it
    (D_16, D_26, S_12 change sign) give diag(1, -1, 1) C diag(1, -1, 1), to rounding;
    a random, non-symmetric design so that C has the coupling terms that flip."""
    dom, mesh = _small_link()
    assert np.array_equal(mesh.element_mask, mesh.element_mask[::-1])   # the grid is symmetric
    r3, r2 = np.diag([1.0, 1.0, -1.0]), np.diag([1.0, -1.0])
    flipped = SectionStiffness(T, r3 @ section.membrane @ r3, r3 @ section.bending @ r3,
                               r2 @ section.shear @ r2, 1.0)
    w = rng.uniform(0.1, 1.0, mesh.n_elements)
    w_m = mesh.to_image(w)[::-1][mesh.grid_index]
    c = CondensedPlateLink(mesh, *_ties(dom, mesh), section, "superlu").analyse(w, False)[0]
    c_m = CondensedPlateLink(mesh, *_ties(dom, mesh), flipped, "superlu").analyse(w_m, False)[0]
    s = np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(c_m, s @ c @ s, rtol=0, atol=1e-10 * np.abs(c).max())
    assert abs(c[0, 1]) > 1e-3 * np.sqrt(c[0, 0] * c[1, 1])


def test_compliance_is_linear_in_the_modulus_and_spd(rng):
    """C(E) = C1 / E: the section scaled by E, or every SIMP weight scaled by E (weights
    act on bending and shear alike), divides C by E (rtol 1e-11: rounding of two
    factorisations).  C is symmetric before symmetrisation (1e-10) and positive definite."""
    dom, mesh = _small_link()
    fe = CondensedPlateLink(mesh, *_ties(dom, mesh), ANISO)
    w = rng.uniform(0.1, 1.0, mesh.n_elements)
    c, _ = fe.analyse(w, sensitivities=False)
    e = 7.3e9
    stiffer = SectionStiffness(T, ANISO.membrane * e, ANISO.bending * e, ANISO.shear * e, 1.0)
    c_e, _ = CondensedPlateLink(mesh, *_ties(dom, mesh), stiffer).analyse(w, False)
    np.testing.assert_allclose(c_e * e, c, rtol=1e-11, atol=0)
    np.testing.assert_allclose(fe.analyse(w * 3.7, False)[0] * 3.7, c, rtol=1e-11, atol=0)
    rhs = np.zeros((fe.n_reduced, 3))
    rhs[fe.master_b, [0, 1, 2]] = 1.0
    x = fe._solve(w, rhs)[fe.master_b]
    np.testing.assert_allclose(x, x.T, rtol=0, atol=1e-10 * np.abs(x).max())
    assert np.linalg.eigvalsh(c).min() > 0


def test_sensitivities_match_finite_differences(rng):
    """dC/dw_e = -x_e^T K_e x_e against central differences on 10 elements: of the steps
    1e-3, 1e-4, 1e-5 (relative), the best agrees to 1e-6 of the element's largest entry
    (truncation ~ step^2, rounding ~ 1e-16 / step: one step is below 1e-7 whatever the
    element); and exactly for all elements at once, C being homogeneous of degree -1
    in w: sum_e w_e dC/dw_e = -C (1e-10: rounding)."""
    dom, mesh = _small_link()
    fe = CondensedPlateLink(mesh, *_ties(dom, mesh), ANISO, "superlu")
    w = rng.uniform(0.2, 1.0, mesh.n_elements)
    c, dc = fe.analyse(w)
    np.testing.assert_allclose(np.einsum("e,eab->ab", w, dc), -c, rtol=0,
                               atol=1e-10 * np.abs(c).max())
    for e in rng.choice(mesh.n_elements, 10, replace=False):
        errors = []
        for rel_step in (1e-3, 1e-4, 1e-5):
            step = rel_step * w[e]
            wp, wm = w.copy(), w.copy()
            wp[e] += step
            wm[e] -= step
            fd = (fe.analyse(wp, False)[0] - fe.analyse(wm, False)[0]) / (2 * step)
            errors.append(np.abs(fd - dc[e]).max() / np.abs(dc[e]).max())
        assert min(errors) < 1e-6
    assert np.all(np.einsum("eaa->ea", dc) <= 0)   # more material, less compliance


def test_solver_choice_and_factor_reuse(rng):
    """CHOLMOD and SuperLU agree (1e-9); the same weights again cost back-solves only."""
    dom, mesh = _small_link()
    w = rng.uniform(0.1, 1.0, mesh.n_elements)
    fe = CondensedPlateLink(mesh, *_ties(dom, mesh), ISO, "cholmod")
    c_chol, _ = fe.analyse(w, sensitivities=False)
    c_lu, _ = CondensedPlateLink(mesh, *_ties(dom, mesh), ISO, "superlu").analyse(w, False)
    np.testing.assert_allclose(c_chol, c_lu, rtol=1e-9)
    fe.analyse(w.copy())
    fe.nodal_displacements(w)
    assert (fe.stats["factorisations"], fe.stats["factor_reuses"]) == (1, 2)
    w[3] *= 1.1
    fe.analyse(w, sensitivities=False)
    assert fe.stats["factorisations"] == 2


def test_plate_link_model_builds_the_paper_link():
    """The 1 mm paper link: 3 reduced DOFs per node off the rims, and 3 for B."""
    dom = LinkDomain(0.28)
    fe = plate_link_model(dom, ISO, 0.004)
    rims = np.union1d(dom.rim_nodes(fe.mesh, "A")[0], dom.rim_nodes(fe.mesh, "B")[0])
    assert fe.n_reduced == 3 * (fe.mesh.n_nodes - rims.size) + 3
    with pytest.raises(ValueError):
        plate_link_model(dom, isotropic_section(0.03, NU, 1.0), 0.004)


def test_in_plane_element_takes_a_general_plane_stress_matrix(rng):
    """q4.element_stiffness(plane_stress=...) with the isotropic matrix is the default
    element (1e-14), and the in-plane link built from ``SectionStiffness.plane_stress``
    gives the default link's compliance (1e-10)."""
    from robecolo_nlp.topology.fe.q4 import element_stiffness as q4

    np.testing.assert_allclose(q4(NU, T, plane_stress=isotropic_plane_stress(NU)), q4(NU, T),
                               rtol=0, atol=1e-14)
    dom, mesh = _small_link()
    w = rng.uniform(0.1, 1.0, mesh.n_elements)
    c0, _ = CondensedLink(mesh, *_ties(dom, mesh), NU, T).analyse(w, False)
    c1, _ = CondensedLink(mesh, *_ties(dom, mesh), NU, T,
                          plane_stress=ISO.plane_stress).analyse(w, False)
    np.testing.assert_allclose(c1, c0, rtol=1e-10, atol=0)
    aniso, _ = CondensedLink(mesh, *_ties(dom, mesh), NU, T,
                             plane_stress=ANISO.plane_stress).analyse(w, False)
    assert not np.allclose(aniso, c0, rtol=0.01)


# ----------------------------------------------------------------------------------------
# a second implementation: scikit-fem

def _refined(mesh, k):
    """The same cells, each split into k x k."""
    ones = np.ones((k, k), bool)
    return GridMesh(mesh.h / k, mesh.x0, mesh.y0, mesh.nx * k, mesh.ny * k,
                    np.kron(mesh.element_mask, ones), np.kron(mesh.passive_solid, ones))


def _corner_nodes(mesh, cells):
    """Mesh nodes that are a corner of a grid cell in ``cells`` (ny, nx)."""
    ix = np.rint((mesh.node_xy[:, 0] - mesh.x0) / mesh.h).astype(int)
    iy = np.rint((mesh.node_xy[:, 1] - mesh.y0) / mesh.h).astype(int)
    on = np.zeros(mesh.n_nodes, bool)
    for dx in (-1, 0):
        for dy in (-1, 0):
            jx, jy = ix + dx, iy + dy
            ok = (jx >= 0) & (jy >= 0) & (jx < mesh.nx) & (jy < mesh.ny)
            on[ok] |= cells[jy[ok], jx[ok]]
    return np.nonzero(on)[0]


def _skfem_compliance(grid, dom, section):
    """3 x 3 compliance at B of the plate on the cells of ``grid``: biquadratic (Q2)
    Lagrange w, beta_x, beta_y, full 4th-order Gauss integration, assembled by scikit-fem;
    the joints as Dirichlet conditions on every DOF of the holes' boundary edges (A zero,
    B the three rigid motions of the master), K_B[a, b] = u_a^T K u_b, C = K_B^-1."""
    import scipy.sparse.linalg as spla
    from skfem import Basis, BilinearForm, ElementQuad2, MeshQuad, asm

    mesh = MeshQuad(grid.node_xy.T.copy(), grid.elements.T.copy())
    e = ElementQuad2()
    basis = Basis(mesh, e * e * e, intorder=4)
    d, s = section.bending, section.shear

    @BilinearForm
    def mindlin(w, bx, by, vw, vbx, vby, _):
        k = (bx.grad[0], by.grad[1], bx.grad[1] + by.grad[0])
        kv = (vbx.grad[0], vby.grad[1], vbx.grad[1] + vby.grad[0])
        g = (w.grad[0] - bx, w.grad[1] - by)
        gv = (vw.grad[0] - vbx, vw.grad[1] - vby)
        return (sum(d[i, j] * k[j] * kv[i] for i in range(3) for j in range(3))
                + sum(s[i, j] * g[j] * gv[i] for i in range(2) for j in range(2)))

    k = asm(mindlin, basis).tocsr()
    mid = mesh.p[:, mesh.facets].mean(axis=1)
    bnd = mesh.boundary_facets()
    comps = basis.split_indices()
    r_hole = 0.5 * dom.hole_diameter

    def rim(centre):
        f = bnd[np.hypot(*(mid[:, bnd] - np.array(centre)[:, None])) < r_hole + 1.5 * grid.h]
        dofs = basis.get_dofs(facets=f).all()
        return [np.intersect1d(dofs, c) for c in comps]

    ra, rb = rim((0.0, 0.0)), rim((dom.length, 0.0))
    fixed = np.concatenate(ra + rb)
    free = np.setdiff1d(np.arange(basis.N), fixed)
    lu = spla.splu(k[free][:, free].tocsc())
    xy = basis.doflocs
    u = np.zeros((basis.N, 3))
    for case in range(3):
        w_b, th_x, th_y = np.eye(3)[case]
        wd, bxd, byd = rb
        u[wd, case] = w_b + th_x * xy[1, wd] - th_y * (xy[0, wd] - dom.length)
        u[bxd, case], u[byd, case] = -th_y, th_x
        u[free, case] = -lu.solve(k[free][:, fixed] @ u[fixed, case])
    kb = u.T @ (k @ u)
    return np.linalg.inv(0.5 * (kb + kb.T))


def _scaled_difference(a, b):
    """max |a - b|_ij / sqrt(b_ii b_jj): entries of mixed units made comparable."""
    s = 1 / np.sqrt(np.diag(b))
    return np.abs((a - b) * s[:, None] * s[None, :]).max()


@pytest.mark.slow
def test_solid_paper_link_agrees_with_scikit_fem():
    """The solid paper link (length 0.28, all weights 1) on the cells of its 2 mm grid:
    MITC4 at 2 mm and at 1 mm (each cell split in four) against scikit-fem's Q2 plate at
    2 mm.  Measured on the diagonal, MITC4 - Q2(1 mm): -0.13 % (2 mm), -0.05 % (1 mm),
    -0.013 % (0.5 mm); Q2(2 mm) - Q2(1 mm) -0.02 %: MITC4 converges at about O(h^1.5..2)
    to the same limit.  Against the Q2 at 2 mm (the reference here; its own error 2.2e-4
    in _scaled_difference) measured 1.15e-3 at 2 mm and 2.95e-4 at 1 mm: tolerances
    2.5e-3 and 1e-3 (the MITC4 error plus the reference's, with a factor ~2 to spare), and
    the 1 mm difference at most half the 2 mm one (measured a quarter)."""
    pytest.importorskip("skfem")
    dom = LinkDomain(0.28)
    coarse = dom.mesh(0.002)
    r_hole = 0.5 * dom.hole_diameter
    xc = coarse.x0 + coarse.h * (np.arange(coarse.nx) + 0.5)
    yc = coarse.y0 + coarse.h * (np.arange(coarse.ny) + 0.5)
    xg, yg = np.meshgrid(xc, yc)
    holes = (np.hypot(xg, yg) < r_hole, np.hypot(xg - dom.length, yg) < r_hole)
    assert np.array_equal(_corner_nodes(coarse, holes[1]), dom.rim_nodes(coarse, "B")[0])
    ref = _skfem_compliance(coarse, dom, ISO)
    errors = []
    for k in (1, 2):
        m = _refined(coarse, k)
        cells = [np.kron(hc, np.ones((k, k), bool)) for hc in holes]
        fe = CondensedPlateLink(m, TieGroup(_corner_nodes(m, cells[0]), np.zeros(2)),
                                TieGroup(_corner_nodes(m, cells[1]), np.array([dom.length, 0.0])),
                                ISO)
        errors.append(_scaled_difference(fe.analyse(np.ones(m.n_elements), False)[0], ref))
    assert errors[0] < 2.5e-3 and errors[1] < 1e-3
    assert errors[1] < 0.5 * errors[0]
