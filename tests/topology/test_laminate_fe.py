"""The prototype's laminate (seven 7 mm beech plies, ``model.laminate``) in both FE models
of the link, against closed forms for a cantilever strip, and through the spec
(``material.model = "laminate"``)."""
from dataclasses import replace

import numpy as np
import pytest

from robecolo_nlp.errors import SpecError
from robecolo_nlp.model.laminate import PROTOTYPE
from robecolo_nlp.topology.design import section_of
from robecolo_nlp.topology.inputs import TopologyInputs, with_element_size
from robecolo_nlp.topology.fe.link import CondensedLink, TieGroup
from robecolo_nlp.topology.fe.mesh import rectangle_mesh
from robecolo_nlp.topology.fe.plate import CondensedPlateLink

L = 0.28                      # strip length (m)
E_REF = 12772e6               # the spec's mean modulus: the section's reference
SECTION = PROTOTYPE.section(E_REF)
T = SECTION.thickness         # 49 mm


def _strip(b, h=0.001):
    m = rectangle_mesh(L, b, h)
    x = m.node_xy
    clamp = np.nonzero(np.isclose(x[:, 0], 0.0))[0]
    tip = np.nonzero(np.isclose(x[:, 0], L))[0]
    return m, TieGroup(clamp, np.zeros(2)), TieGroup(tip, np.array([L, 0.0]))


def test_in_plane_strip_bends_with_the_laminates_E_x():
    """An 80 mm wide strip loaded in its plane at the tip: a Timoshenko beam of the laminate's
    in-plane engineering moduli, E_x = 1 / (a_11 t) and G_xy = 1 / (a_66 t) (a = A^-1): w =
    P L^3 / (3 E_x I) + P L / (kappa G_xy t b), I = t b^3 / 12.  2.5 %: the clamp's boundary
    layer, which stiffens the root as for the isotropic strip, and 1 mm elements (measured
    1.5 % stiffer); the diagonal A_11 / t instead of E_x would be 20 % off (the +-45 deg
    plies' nu_xy = 0.72)."""
    b = 0.08
    m, clamp, tip = _strip(b)
    fe = CondensedLink(m, clamp, tip, thickness=T, plane_stress=SECTION.plane_stress)
    c, _ = fe.analyse(np.ones(m.n_elements), sensitivities=False)
    a = np.linalg.inv(SECTION.membrane)          # at unit modulus scale (m^-1)
    e_x, g_xy = 1.0 / (a[0, 0] * T), 1.0 / (a[2, 2] * T)
    w = L ** 3 / (3 * e_x * T * b ** 3 / 12) + L / (5.0 / 6.0 * g_xy * T * b)
    assert c[1, 1] == pytest.approx(w, rel=0.025)
    assert abs(c[1, 1] / (w * e_x * T / SECTION.membrane[0, 0]) - 1) > 0.1
    # in physical units at the mean modulus: E_x of the stack, 6.40 GPa (the hand value of
    # tests/model/test_laminate.py, 3 digits)
    assert e_x * E_REF == pytest.approx(6.40e9, rel=2e-3)


def test_plate_strip_bends_with_the_laminates_reduced_D11():
    """A 6 mm strip bent out of its plane by a tip force: free edges and narrowness give
    M_yy = M_xy = 0, so w = L^3 / (3 b) (D^-1)_11 + L / b (S^-1)_11, D^-1 including the
    bending-twist terms D_16, D_26 of the +-45 deg plies.  1 % (measured 0.11 %, the clamp's
    boundary layer); 1 / D_11 alone is 11 % off."""
    b = 0.006
    m, clamp, tip = _strip(b)
    fe = CondensedPlateLink(m, clamp, tip, SECTION)
    c, _ = fe.analyse(np.ones(m.n_elements), sensitivities=False)
    di = np.linalg.inv(SECTION.bending)[0, 0]
    si = np.linalg.inv(SECTION.shear)[0, 0]
    assert c[0, 0] == pytest.approx(L ** 3 / (3 * b) * di + L / b * si, rel=0.01)
    assert abs(di * SECTION.bending[0, 0] - 1) > 0.1


def test_the_spec_selects_the_laminate_and_checks_its_thickness(spec):
    lam = replace(spec.material, model="laminate")
    assert np.allclose(section_of(lam, 0.049).membrane, SECTION.membrane, rtol=1e-12)
    with pytest.raises(SpecError, match="link.thickness_m"):
        section_of(lam, 0.05)                          # seven 7 mm plies are 49 mm
    s = with_element_size(replace(spec, material=lam,
                                  link=replace(spec.link, thickness_m=0.049)), 0.004)
    model = TopologyInputs.of(s).link_model(0.28)
    iso = TopologyInputs.of(with_element_size(replace(
        spec, link=replace(spec.link, thickness_m=0.049)), 0.004)).link_model(0.28)
    ones = np.ones(model.n)
    # the laminate is softer in the link's plane than the isotropic 12.77 GPa board: along
    # the link (E_x 6.4 GPa) about twice as compliant at the solid link's tip
    ratio = model.solid_compliance(ones)[1, 1] / iso.solid_compliance(ones)[1, 1]
    assert 1.5 < ratio < 3.0, ratio
