"""The geometric length-scale constraints (topology/geometric.py, Zhou et al. 2015): exact
derivatives against finite differences, bars and holes on either side of the target size,
and the invariance under mirror images.

The hand-made designs are 0/1 fields on a 40 x 40 grid of 1 mm elements with the
default length scale (6 mm members and holes: R = 6.37 mm, eta_e = 0.75, eta_d = 0.25),
filtered by the model's filter with the outside void.  Their margins against eps are
wide (measured numbers in the comments), so the checks hold whatever the rounding."""
from dataclasses import replace

import numpy as np
import pytest

from robecolo_nlp.topology.design import length_scale
from robecolo_nlp.topology.inputs import TopologyInputs, with_element_size
from robecolo_nlp.topology.fe.grid_filter import FilterOperator
from robecolo_nlp.topology.fe.mesh import GridMesh
from robecolo_nlp.topology.geometric import (GeometricConstraints, GridDifference,
                                             default_decay,
                                             geometric_thresholds)

from ..finite_differences import best_relative_error, unit

H = 1e-3
N = 40
LS = length_scale(0.006, 0.006, H)
BETA = 64.0


def _grid(ny=N, nx=N, h=H):
    mask = np.ones((ny, nx), bool)
    return GridMesh(h, 0.0, 0.0, nx, ny, mask, np.zeros_like(mask))


def _setup(mesh=None):
    mesh = _grid() if mesh is None else mesh
    n = mesh.n_elements
    filt = FilterOperator(mesh, LS.radius_m, "void", np.zeros(n, bool), np.arange(n))
    geo = GeometricConstraints(mesh, LS.eta_eroded, LS.eta_dilated, default_decay(LS.radius_m))
    return mesh, filt, geo


def _ratio(design, beta=BETA, geo_kwargs=None):
    """g / eps of a 0/1 design on the 40 x 40 grid."""
    mesh, filt, geo = _setup()
    if geo_kwargs:
        geo = GeometricConstraints(mesh, geo.eta_e, geo.eta_d, geo.decay, **geo_kwargs)
    return geo.evaluate(filt.forward(design), beta, gradient=False).g / geo.tolerance


def _band(width, angle_deg=0.0):
    """A straight band ``width`` elements wide through the grid's centre."""
    mesh = _grid()
    iy, ix = mesh.grid_index
    t = np.deg2rad(angle_deg)
    s = -(ix + 0.5 - N / 2) * np.sin(t) + (iy + 0.5 - N / 2) * np.cos(t)
    lo = -(width // 2)
    return ((s >= lo) & (s < lo + width)).astype(float)


def _disk(diameter):
    mesh = _grid()
    iy, ix = mesh.grid_index
    return (np.hypot(ix + 0.5 - N / 2, iy + 0.5 - N / 2) <= diameter / 2).astype(float)


@pytest.fixture(scope="module")
def coarse_model(spec):
    """The link at 4 mm (R = 2.5 elements: the coarsest the project solves)."""
    return TopologyInputs.of(with_element_size(spec, 0.004)).link_model(0.125)


# ---- thresholds and parameters ------------------------------------------------------------

def test_thresholds_are_the_robust_formulations():
    # the default request (6 mm, 6 mm) sets R for the robust offset 0.25: 0.75 / 0.25
    assert geometric_thresholds(0.006, 0.006, LS.radius_m) == pytest.approx((0.75, 0.25),
                                                                           abs=1e-12)
    # a smaller member than hole: the member's threshold comes down, the hole's stays
    ls = length_scale(0.004, 0.006, H)
    eta_e, eta_d = geometric_thresholds(0.004, 0.006, ls.radius_m)
    assert (eta_e, eta_d) == pytest.approx((ls.eta_eroded, ls.eta_dilated), abs=1e-12)
    assert 0.5 < eta_e < 0.7 and eta_d == pytest.approx(0.25, abs=1e-12)


def test_for_model_takes_the_models_length_scale(coarse_model):
    geo = GeometricConstraints.for_model(coarse_model)
    ls = coarse_model.length_scale
    assert (geo.eta_e, geo.eta_d) == pytest.approx((ls.eta_eroded, ls.eta_dilated), abs=1e-12)
    assert geo.n == coarse_model.mesh.n_elements


# ---- the grid difference --------------------------------------------------------------------

def test_grid_difference_is_exact_on_a_linear_field_and_counts_the_outside_as_zero():
    mesh = _grid(6, 9)
    iy, ix = mesh.grid_index
    f = 0.3 * (ix + 0.5) * H - 0.7 * (iy + 0.5) * H + 2.0
    gx, gy = GridDifference(mesh)(f)
    inner = (ix > 0) & (ix < mesh.nx - 1) & (iy > 0) & (iy < mesh.ny - 1)
    # exact up to rounding of differences of O(1) numbers over 2h (1e-16 / 2e-3 ~ 1e-13)
    np.testing.assert_allclose(gx[inner], 0.3, atol=1e-10)
    np.testing.assert_allclose(gy[inner], -0.7, atol=1e-10)
    left = (ix == 0) & (iy == 2)
    assert gx[left][0] == pytest.approx(f[(ix == 1) & (iy == 2)][0] / (2 * H), rel=1e-14)


def test_grid_difference_adjoint_is_its_transpose(coarse_model, rng):
    # on the link's masked grid (stadium outline, two joint holes): <D v, u> = <v, D^T u>
    diff = GridDifference(coarse_model.mesh)
    n = coarse_model.mesh.n_elements
    v, ux, uy = rng.standard_normal((3, n))
    gx, gy = diff(v)
    lhs, rhs = gx @ ux + gy @ uy, v @ diff.adjoint(ux, uy)
    # sums of ~n terms of size 1 / h: rounding ~1e-16 sqrt(n) relative
    assert lhs == pytest.approx(rhs, rel=1e-12)


# ---- derivatives ---------------------------------------------------------------------------

@pytest.mark.parametrize("beta", [8.0, 32.0])
def test_derivatives_in_the_filtered_field_match_finite_differences(coarse_model, rng, beta):
    model = coarse_model
    geo = GeometricConstraints.for_model(model)
    # a smooth filtered field with ridges, valleys and flanks at every level
    rt = model.filter.forward(model.embed(rng.uniform(0.0, 1.0, model.n_design)))
    r = geo.evaluate(rt, beta)
    assert np.all(r.g > 0)
    scale = np.abs(r.d_rho_tilde).max(axis=1)
    fun = lambda z: geo.evaluate(z, beta, gradient=False).g
    # g is C^1 (min(., 0)^2 has a kink in its second derivative): the best central or
    # Richardson estimate still agrees to ~1e-9; 1e-6 catches any missing term or factor
    for _ in range(3):
        v = rng.standard_normal(rt.size)
        assert best_relative_error(fun, rt, v, r.d_rho_tilde @ v) < 1e-6
    for k in range(2):
        for i in np.argsort(np.abs(r.d_rho_tilde[k]))[-3:]:
            assert best_relative_error(fun, rt, unit(rt.size, i), r.d_rho_tilde[:, i],
                                       scale=scale.max()) < 1e-6


@pytest.mark.parametrize("cells", [1, 2])
def test_derivatives_in_the_design_variables_match_finite_differences(coarse_model, rng,
                                                                      cells):
    model = coarse_model
    model.use_design_cells(cells)
    try:
        geo = GeometricConstraints.for_model(model)
        x = rng.uniform(0.0, 1.0, model.n_design)
        beta = 16.0
        r = geo.of_design(model, x, beta)
        assert r.d_design.shape == (2, model.n_design)
        # the same numbers as evaluating the field of x directly (the chain's first link)
        direct = geo.evaluate(model.filter.forward(model.embed(x)), beta, gradient=False).g
        np.testing.assert_allclose(r.g, direct, rtol=1e-14)
        fun = lambda z: geo.of_design(model, z, beta, gradient=False).g
        for _ in range(3):
            v = rng.standard_normal(x.size)
            assert best_relative_error(fun, x, v, r.d_design @ v) < 1e-6
        for i in rng.choice(x.size, 3, replace=False):
            assert best_relative_error(fun, x, unit(x.size, i), r.d_design[:, i],
                                       scale=np.abs(r.d_design).max()) < 1e-6
    finally:
        model.use_design_cells(1)


# ---- hand-made designs ---------------------------------------------------------------------
# measured g / eps at beta 64 (40 elements of bar length, eps n = 1e-4): a 5-element bar
# ~3e3, an 8-element one ~2e-4; the thresholds 100 and 1e-2 leave a decade or more

@pytest.mark.parametrize("angle", [0.0, 30.0])
def test_a_bar_thinner_than_the_member_violates_and_a_wider_one_does_not(angle):
    thin = _ratio(_band(5, angle))       # 5 mm < 6 mm
    wide = _ratio(_band(8, angle))       # 8 mm
    assert thin[0] > 100.0
    assert wide[0] < 1e-2
    assert wide[1] < 1e-2                 # and the void around it is clean


def test_a_bar_too_thin_for_the_blueprint_shows_in_the_void_constraint():
    # 3 mm: the filtered ridge (0.43) is below 1/2, so the blueprint has next to no bar
    # (1e-4 at beta 64) and g_s little (measured 3.4 eps); but the ridge is above eta_d
    # in the void, where g_v looks (1.1e4 eps)
    g = _ratio(_band(3))
    assert g[1] > 100.0
    assert g[0] < 1e-2 * g[1]


@pytest.mark.parametrize("hole", ["slot", "round"])
def test_a_hole_smaller_than_the_minimum_violates_and_a_larger_one_does_not(hole):
    small, large = ((_band(5), _band(8)) if hole == "slot" else (_disk(6), _disk(12)))
    g_small = _ratio(1.0 - small)
    g_large = _ratio(1.0 - large)
    assert g_small[1] > 100.0
    assert g_large[1] < 1e-2
    assert g_large[0] < 1e-2


def test_solid_and_void_are_dual():
    # about the grid's centre the filtered field of 1 - rho is 1 - that of rho, eta_d =
    # 1 - eta_e and the blueprint's 1/2 is symmetric: a dot's g_s is its hole's g_v
    dot, hole = _ratio(_disk(7)), _ratio(1.0 - _disk(7))
    assert dot[0] > 100.0
    assert hole[1] == pytest.approx(dot[0], rel=1e-6)


def test_the_low_beta_floor_and_the_sharper_indicator():
    # at beta 8 the blueprint is ~1e-4 in the void's filtered tails: a clean 10 mm bar
    # still shows (measured ~20 eps); an indicator projected at beta >= 32 removes it
    bar = _band(10)
    assert _ratio(bar, beta=8.0)[0] > 1.0
    assert _ratio(bar, beta=8.0, geo_kwargs={"indicator_beta_min": 32.0})[0] < 1e-2


# ---- invariance ----------------------------------------------------------------------------

def _blobs(rng, ny, nx):
    """A 0/1 design of blobs of a few elements: members and holes of every size."""
    mesh = _grid(ny, nx)
    _, filt, _ = _setup(mesh)
    return mesh, (filt.forward(rng.uniform(0.0, 1.0, mesh.n_elements)) > 0.5).astype(float)


def test_mirror_images_give_the_same_constraints(rng):
    ny, nx = 30, 44
    mesh, design = _blobs(rng, ny, nx)
    _, filt, geo = _setup(mesh)
    img = mesh.to_image(design)
    g0 = geo.evaluate(filt.forward(design), BETA, gradient=False).g
    assert np.all(g0 > 10 * geo.tolerance)     # a design with violations of both kinds
    for mirrored in (img[:, ::-1], img[::-1, :], img[::-1, ::-1]):
        g = geo.evaluate(filt.forward(mirrored[mesh.grid_index]), BETA, gradient=False).g
        # the FFTs round differently on the mirrored grid: 1e-9 relative is far above that
        np.testing.assert_allclose(g, g0, rtol=1e-9)


def test_the_links_mirror_about_its_axis_gives_the_same_constraints(spec, rng):
    # an 80 mm wide link at 4 mm: 20 rows, so the grid is symmetric about the axis AB
    # (the default 81 mm makes 21 rows of 4 mm starting at the lower edge: not symmetric)
    s = with_element_size(spec, 0.004)
    model = TopologyInputs.of(replace(s, link=replace(s.link, width_m=0.08))).link_model(0.125)
    mesh = model.mesh
    assert np.array_equal(mesh.element_mask, mesh.element_mask[::-1])
    assert np.array_equal(mesh.passive_solid, mesh.passive_solid[::-1])
    geo = GeometricConstraints.for_model(model)
    x = rng.uniform(0.0, 1.0, model.n_design)
    rho = model.embed(x)
    img = mesh.to_image(rho)
    g0 = geo.of_design(model, x, 32.0, gradient=False).g
    flipped = model.design_of(img[::-1][mesh.grid_index])
    g1 = geo.of_design(model, flipped, 32.0, gradient=False).g
    np.testing.assert_allclose(g1, g0, rtol=1e-9)
