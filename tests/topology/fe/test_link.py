"""The link FE model against beam theory, mesh convergence and finite differences."""
import numpy as np
import pytest

from robecolo_nlp.topology.fe.link import CondensedLink, TieGroup, density_filter
from robecolo_nlp.topology.fe.mesh import LinkDomain, rectangle_mesh

NU = 0.3


def _bar(length, height, h, thickness=0.01):
    m = rectangle_mesh(length, height, h)
    x = m.node_xy
    a = np.nonzero(np.isclose(x[:, 0], 0.0))[0]
    b = np.nonzero(np.isclose(x[:, 0], length))[0]
    return m, CondensedLink(m, TieGroup(a, np.array([0.0, 0.0])),
                            TieGroup(b, np.array([length, 0.0])), NU, thickness)


def _beam_theory(length, height, thickness):
    e = 1.0
    area, inertia = thickness * height, thickness * height ** 3 / 12
    g, kappa = e / (2 * (1 + NU)), 5.0 / 6.0
    return {"axial": length / (e * area),
            "bend": length ** 3 / (3 * e * inertia) + length / (kappa * g * area),
            "rot": length / (e * inertia), "coupling": length ** 2 / (2 * e * inertia)}


def test_cantilever_matches_timoshenko_beam():
    length, height, t = 0.2, 0.02, 0.01
    m, fe = _bar(length, height, 0.001, t)
    c, _ = fe.analyse(np.ones(m.n_elements), sensitivities=False)
    ref = _beam_theory(length, height, t)
    assert c[0, 0] == pytest.approx(ref["axial"], rel=5e-3)
    assert c[1, 1] == pytest.approx(ref["bend"], rel=5e-3)
    assert c[2, 2] == pytest.approx(ref["rot"], rel=5e-3)
    assert c[1, 2] == pytest.approx(ref["coupling"], rel=5e-3)


def test_stubby_beam_needs_the_shear_term():
    # L/H = 4: Timoshenko's shear term adds 4.9 % to Euler-Bernoulli
    length, height, t = 0.08, 0.02, 0.01
    m, fe = _bar(length, height, 0.0005, t)
    c, _ = fe.analyse(np.ones(m.n_elements), sensitivities=False)
    timo = _beam_theory(length, height, t)["bend"]
    eb = length ** 3 / (3 * t * height ** 3 / 12)
    assert abs(c[1, 1] / timo - 1) < 0.01
    assert abs(c[1, 1] / eb - 1) > 0.03


def test_bending_error_decreases_with_refinement():
    length, height, t = 0.2, 0.02, 0.01
    ref = _beam_theory(length, height, t)["bend"]
    errors = []
    for h in (0.004, 0.002, 0.001):
        m, fe = _bar(length, height, h, t)
        c, _ = fe.analyse(np.ones(m.n_elements), sensitivities=False)
        errors.append(abs(c[1, 1] / ref - 1))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 4e-3


def test_compliance_sensitivities_match_finite_differences(rng):
    dom = LinkDomain(0.12, width=0.04, hole_diameter=0.02, ring_width=0.003, thickness=0.02)
    mesh = dom.mesh(0.004)
    ra, ca_ = dom.rim_nodes(mesh, "A")
    rb, cb = dom.rim_nodes(mesh, "B")
    # SuperLU: a direct solve accurate enough for central differences
    fe = CondensedLink(mesh, TieGroup(ra, ca_), TieGroup(rb, cb), NU, 0.02,
                       "superlu")
    w = rng.uniform(0.2, 1.0, mesh.n_elements)
    c, dc = fe.analyse(w)
    for e in rng.choice(mesh.n_elements, 8, replace=False):
        step = 1e-4
        wp, wm = w.copy(), w.copy()
        wp[e] += step
        wm[e] -= step
        fd = (fe.analyse(wp, False)[0] - fe.analyse(wm, False)[0]) / (2 * step)
        np.testing.assert_allclose(dc[e], fd, rtol=1e-5, atol=1e-9 * np.abs(c).max())


def test_both_linear_solvers_agree(rng):
    dom = LinkDomain(0.12, width=0.04, hole_diameter=0.02, ring_width=0.003, thickness=0.02)
    mesh = dom.mesh(0.004)
    ra, ca_ = dom.rim_nodes(mesh, "A")
    rb, cb = dom.rim_nodes(mesh, "B")
    w = rng.uniform(0.1, 1.0, mesh.n_elements)
    comps = []
    for solver in ("superlu", "cholmod"):
        fe = CondensedLink(mesh, TieGroup(ra, ca_), TieGroup(rb, cb), NU, 0.02, solver)
        comps.append(fe.analyse(w, False)[0])
    np.testing.assert_allclose(comps[0], comps[1], rtol=1e-9)


@pytest.mark.parametrize("solver", ["superlu", "cholmod"])
def test_a_solve_of_the_matrix_factorised_last_reuses_its_factor(solver, rng):
    """The 3 x 3 compliance at the optimiser's last point: the same weights again cost the
    back-solves only, and give what a model that never saw them factorises; new weights,
    even one element apart, are factorised."""
    dom = LinkDomain(0.12, width=0.04, hole_diameter=0.02, ring_width=0.003, thickness=0.02)
    mesh = dom.mesh(0.004)
    ra, ca_ = dom.rim_nodes(mesh, "A")
    rb, cb = dom.rim_nodes(mesh, "B")
    w = rng.uniform(0.1, 1.0, mesh.n_elements)

    def model():
        return CondensedLink(mesh, TieGroup(ra, ca_), TieGroup(rb, cb), NU, 0.02, solver)

    fe = model()
    c2, _ = fe.translational(w)
    comp, _ = fe.analyse(w.copy(), sensitivities=False)
    assert (fe.stats["factorisations"], fe.stats["factor_reuses"]) == (1, 1)
    fresh = model().analyse(w, sensitivities=False)[0]
    np.testing.assert_allclose(comp, fresh, rtol=1e-12)
    np.testing.assert_allclose(c2, [comp[0, 0], comp[0, 1], comp[1, 1]], rtol=1e-9)
    w2 = w.copy()
    w2[7] *= 1.5
    fe.analyse(w2, sensitivities=False)
    assert fe.stats["factorisations"] == 2
    np.testing.assert_allclose(fe.analyse(w, sensitivities=False)[0], fresh, rtol=1e-12)
    assert fe.stats["factorisations"] == 3
    # the caller's array changed in place after its factorisation: a new matrix
    w[7] *= 1.5
    np.testing.assert_allclose(fe.analyse(w, sensitivities=False)[0],
                               model().analyse(w, sensitivities=False)[0], rtol=1e-12)
    assert fe.stats["factorisations"] == 4


def test_paper_link_mesh_size():
    mesh = LinkDomain(0.28).mesh(0.001)
    assert abs(mesh.n_elements - 22152) / 22152 < 0.01  # the paper's 22 152 elements


def test_density_filter_rows_sum_to_one_and_preserve_constants(rng):
    centres = rng.uniform(0, 0.05, (300, 2))
    h = density_filter(centres, 0.008)
    np.testing.assert_allclose(np.asarray(h.sum(axis=1)).ravel(), 1.0)
    np.testing.assert_allclose(h @ np.full(300, 0.7), 0.7)


def test_density_filter_weights_equal_a_direct_computation(rng):
    """Every entry against max(0, r - |x_i - x_j|) / sum_k (...), the self-weight r once."""
    centres = np.vstack([rng.uniform(0, 0.03, (150, 2)), [[0.5, 0.5]]])  # one isolated element
    r = 0.006
    h = density_filter(centres, r).toarray()
    dist = np.linalg.norm(centres[:, None, :] - centres[None, :, :], axis=2)
    w = np.maximum(0.0, r - dist)
    np.testing.assert_allclose(h, w / w.sum(axis=1, keepdims=True), rtol=1e-12, atol=1e-15)
    assert h[-1, -1] == 1.0   # alone in its radius: it keeps its own density
    # on a square grid the self-weight share is r / sum(r - d): 1 mm cells, r = 2.5 mm
    xs, ys = np.meshgrid(np.arange(21) * 1e-3, np.arange(21) * 1e-3)
    grid = np.column_stack([xs.ravel(), ys.ravel()])
    hg = density_filter(grid, 2.5e-3)
    centre = 10 * 21 + 10
    d = np.linalg.norm(grid - grid[centre], axis=1)
    expected = 2.5e-3 / np.maximum(0.0, 2.5e-3 - d).sum()
    assert hg[centre, centre] == pytest.approx(expected, rel=1e-12)


def test_void_boundary_filter_divides_every_row_by_the_full_disk_weight():
    """Entries against max(0, r - |x_i - x_j|) / W, W the weight sum of a whole disk on the
    grid: interior rows equal the normalised filter's, rows at the edge sum to less than 1."""
    h_el, r = 1e-3, 3.3e-3
    xs, ys = np.meshgrid(np.arange(30) * h_el, np.arange(12) * h_el)
    grid = np.column_stack([xs.ravel(), ys.ravel()])
    hv = density_filter(grid, r, "void", spacing=h_el).toarray()
    hn = density_filter(grid, r).toarray()
    d = np.linalg.norm(grid[:, None, :] - grid[None, :, :], axis=2)
    w = np.maximum(0.0, r - d)
    m = int(np.ceil(r / h_el))
    offsets = np.arange(-m, m + 1) * h_el
    full = sum(max(0.0, r - np.hypot(a, b)) for a in offsets for b in offsets)
    np.testing.assert_allclose(hv, w / full, rtol=1e-12, atol=1e-15)
    interior = np.all((grid > r) & (grid < grid.max(axis=0) - r), axis=1)
    np.testing.assert_allclose(hv[interior], hn[interior], rtol=1e-12, atol=1e-15)
    rows = hv.sum(axis=1)
    corner = 0
    assert rows[corner] < rows[5] < 1.0 and rows[interior] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        density_filter(grid, r, "void")          # needs the grid spacing
    with pytest.raises(ValueError):
        density_filter(grid, r, "mirror", spacing=h_el)


@pytest.mark.parametrize("boundary, survives", [("normalised", True), ("void", False)])
def test_an_edge_bar_of_half_the_length_scale_survives_erosion_only_under_the_normalised_filter(
        boundary, survives):
    """Why the void boundary (docs/MODEL.md section 12): a solid bar along the domain's edge,
    0.6 of the minimum width the eroded threshold allows, keeps an eroded image when the
    filter mirrors the inside, and none when it sees the outside as void (an interior bar of
    the same width has none either)."""
    from robecolo_nlp.topology.design import blueprint_width_per_radius, project

    h_el, r, eta_e = 1e-3, 10e-3, 0.75
    width = int(round(0.6 * blueprint_width_per_radius(eta_e) * r / h_el))   # elements
    ny, nx = 60, 80
    xs, ys = np.meshgrid(np.arange(nx) * h_el, np.arange(ny) * h_el)
    grid = np.column_stack([xs.ravel(), ys.ravel()])
    h = density_filter(grid, r, boundary, spacing=h_el)
    edge_bar = (np.arange(ny)[:, None] < width) & np.ones(nx, bool)
    eroded, _ = project(h @ edge_bar.ravel().astype(float), eta_e, 200.0)
    assert (eroded.max() > 0.5) == survives
    inner_bar = (np.abs(np.arange(ny)[:, None] - ny // 2) < width / 2) & np.ones(nx, bool)
    eroded_inner, _ = project(h @ inner_bar.ravel().astype(float), eta_e, 200.0)
    assert eroded_inner.max() < 0.5


def test_rim_ties_take_exactly_the_nodes_on_the_stepped_rim():
    dom = LinkDomain(0.28)
    mesh = dom.mesh(0.001)
    r_hole = 0.5 * dom.hole_diameter
    for which, centre in (("A", (0.0, 0.0)), ("B", (0.28, 0.0))):
        rim, _ = dom.rim_nodes(mesh, which)
        # brute force: corners of every grid cell whose centre is in the hole
        hole_corners = set()
        for jy in range(mesh.ny):
            for jx in range(mesh.nx):
                cx, cy = mesh.x0 + (jx + 0.5) * mesh.h, mesh.y0 + (jy + 0.5) * mesh.h
                if np.hypot(cx - centre[0], cy - centre[1]) < r_hole:
                    hole_corners |= {(jx + a, jy + b) for a in (0, 1) for b in (0, 1)}
        keys = {(int(round((x - mesh.x0) / mesh.h)), int(round((y - mesh.y0) / mesh.h))): i
                for i, (x, y) in enumerate(mesh.node_xy)}
        expected = sorted(keys[c] for c in hole_corners if c in keys)
        assert list(rim) == expected
        assert len(rim) == 236          # 1 mm mesh, 60 mm hole
        d = np.hypot(*(mesh.node_xy[rim] - np.array(centre)).T)
        assert d.min() > r_hole - 0.71 * mesh.h and d.max() < r_hole + 0.71 * mesh.h


@pytest.mark.parametrize("boundary", ["void", "normalised"])
def test_grid_filter_equals_the_sparse_filter(boundary, rng):
    """The FFT grid convolution (what the design model uses) against the sparse matrix of
    density_filter, forward and transposed on the design rows, passive rings included."""
    import scipy.sparse as sp

    from robecolo_nlp.topology.fe.grid_filter import FilterOperator
    from robecolo_nlp.topology.fe.mesh import LinkDomain

    mesh = LinkDomain(0.1, 0.04, 0.02, 0.004).mesh(0.002)
    radius = 0.0061
    h = density_filter(mesh.centres, radius, boundary, spacing=mesh.h)
    passive = mesh.passive
    active = np.nonzero(~passive)[0]
    full = (sp.diags((~passive).astype(float)) @ h + sp.diags(passive.astype(float))).tocsr()
    op = FilterOperator(mesh, radius, boundary, passive, active)
    rho = rng.random(mesh.n_elements)
    rho[passive] = 1.0
    np.testing.assert_allclose(op.forward(rho), full @ rho, rtol=0, atol=1e-13)
    u = rng.standard_normal((mesh.n_elements, 3))
    np.testing.assert_allclose(op.adjoint_active(u), (full[:, active].T @ u), rtol=0,
                               atol=1e-13)
    np.testing.assert_allclose(op.adjoint_active(u[:, 0]), full[:, active].T @ u[:, 0],
                               rtol=0, atol=1e-13)
