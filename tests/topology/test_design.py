"""The design model (``topology/design.py``): projections and their derivatives, the beta
stages a mesh allows, the design cells (embedding, restriction, their size)."""
import numpy as np
import pytest

from robecolo_nlp.topology.design import beta_stages


def test_projection_and_its_derivative():
    from robecolo_nlp.topology.design import project

    rt = np.linspace(0.0, 1.0, 101)
    for eta, beta in ((0.5, 1.0), (0.75, 8.0), (0.25, 64.0)):
        v, d = project(rt, eta, beta)
        assert v[0] == pytest.approx(0.0, abs=1e-12) and v[-1] == pytest.approx(1.0)
        h = 1e-6
        fd = (project(rt + h, eta, beta)[0] - project(rt - h, eta, beta)[0]) / (2 * h)
        np.testing.assert_allclose(d, fd, rtol=1e-6, atol=1e-6)
    step, _ = project(rt, 0.5, 1e3)            # sharp: a step at eta
    assert np.all(step[rt < 0.49] < 1e-6) and np.all(step[rt > 0.51] > 1 - 1e-6)


def test_coarse_meshes_cap_the_final_beta(spec):
    """Only the listed beta with beta x element size <= topology.beta_element_limit_m: the
    whole list at 1 mm and finer, up to 64 at 2 mm and 32 at 4 mm, whatever set the mesh."""
    from dataclasses import replace

    from robecolo_nlp.topology.design import beta_stages
    from robecolo_nlp.topology.inputs import with_element_size

    t = spec.topology
    assert beta_stages(t) == t.beta_continuation and t.beta_continuation[-1] == 128.0
    assert beta_stages(with_element_size(spec, 0.0005).topology) == t.beta_continuation
    assert beta_stages(with_element_size(spec, 0.002).topology)[-1] == 64.0
    assert beta_stages(with_element_size(spec, 0.004).topology) == (1, 2, 4, 8, 16, 32)
    assert beta_stages(replace(t, element_size_m=0.004)) == (1, 2, 4, 8, 16, 32)
    assert beta_stages(replace(t, element_size_m=0.2)) == (1.0,)   # at least the first


def test_design_cells_embed_restrict_and_transpose(coarse, rng):
    """The continuation stages' design variables: a cell's value reaches each of its active
    elements, the cells' means undo that, and the gradient map is its transpose; every
    active element is in one cell; c = 1 is one variable per element."""
    _, model = coarse
    one = model.use_design_cells(1)
    assert one.n == model.active.size and model.n_design == model.active.size
    cells = model.use_design_cells(2)
    try:
        assert model.n_design == cells.n < model.active.size
        assert cells.sizes.sum() == model.active.size and cells.sizes.max() == 4
        x = rng.uniform(0.0, 1.0, cells.n)
        rho = model.embed(x)
        assert np.all(rho[model.passive] == 1.0)
        np.testing.assert_array_equal(rho[model.active], x[cells.cell_of_active])
        np.testing.assert_allclose(model.design_of(rho), x, rtol=1e-15)
        g = rng.normal(size=(model.active.size, 3))
        np.testing.assert_allclose(x @ model.to_design(g), cells.active_values(x) @ g,
                                   rtol=1e-12)
        # a cell is a 2 x 2 block of the grid
        iy, ix = (np.asarray(i)[model.active] for i in model.mesh.grid_index)
        for cell in rng.choice(cells.n, 5, replace=False):
            members = cells.cell_of_active == cell
            assert np.ptp(iy[members] // 2) == 0 and np.ptp(ix[members] // 2) == 0
            assert np.ptp(iy[members]) <= 1 and np.ptp(ix[members]) <= 1
    finally:
        model.use_design_cells(1)


def test_design_cell_size_follows_the_filter_radius(spec):
    from robecolo_nlp.topology.design import design_cell_elements

    # the shipped spec: R = 6.37 mm; 3 element sizes per R -> 2 x 2 at 1 mm, 1 from 2 mm
    assert design_cell_elements(0.00637, 0.001, 3.0) == 2
    assert design_cell_elements(0.00637, 0.002, 3.0) == 1
    assert design_cell_elements(0.00637, 0.0005, 3.0) == 4
    assert design_cell_elements(0.00637, 0.001, 0.0) == 1   # 0: one per element
    assert design_cell_elements(0.003, 0.001, 3.0) == 1


@pytest.mark.parametrize("h", [0.004, 0.002])
def test_the_solid_links_mass_and_inertia_are_the_stadiums_less_its_holes(spec, h):
    """Closed forms about A for the stadium (a w x l1 rectangle and two half-discs of radius
    w / 2) less the two holes.  The element staircase misplaces at most a strip h / 2 wide
    along the outline: in area half the outline's length times h; in polar moment each piece
    of the outline's length times h / 2 times its largest r^2 (12-25 % here: the inertia is
    checked loosely; measured errors are 0.6-1.2 % for both)."""
    import math

    from robecolo_nlp.topology.inputs import TopologyInputs, with_element_size

    t, m, l1 = spec.link, spec.material, 0.28
    model = TopologyInputs.of(with_element_size(spec, h)).link_model(l1)
    w, R, r = t.width_m, t.width_m / 2, t.hole_diameter_m / 2
    rho_t = m.density_kg_m3 * t.thickness_m
    half_disc = math.pi * R * R / 2
    area = l1 * w + math.pi * R * R - 2 * math.pi * r * r
    polar = (w * l1 ** 3 / 3 + l1 * w ** 3 / 12                  # the rectangle
             + math.pi * R ** 4 / 4                               # the half-disc at A
             + math.pi * R ** 4 / 4 + half_disc * (l1 ** 2 + 8 * l1 * R / (3 * math.pi))
             - 2 * math.pi * r ** 4 / 2 - math.pi * r * r * l1 ** 2)   # the holes
    outline = 2 * l1 + 2 * math.pi * R + 2 * 2 * math.pi * r
    # (length, largest r^2 about A): the arc at A, the straight edges, the arc at B, the holes
    pieces = [(math.pi * R, R * R), (2 * l1, l1 * l1 + R * R), (math.pi * R, (l1 + R) ** 2),
              (2 * math.pi * r, r * r), (2 * math.pi * r, (l1 + r) ** 2)]
    solid = np.ones(model.n)
    assert float(model.element_mass @ solid) == pytest.approx(
        rho_t * area, rel=0.5 * outline * h / area)
    assert model.inertia(solid) == pytest.approx(
        rho_t * polar, rel=0.5 * h * sum(length * r2 for length, r2 in pieces) / polar)
