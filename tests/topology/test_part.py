"""The part: outline (DXF/SVG), rasterised outline, re-analysis on two meshes."""
import numpy as np
import pytest

from robecolo_nlp.topology.fe.mesh import LinkDomain
from robecolo_nlp.topology.outline import (dxf_text, export_outline, outlines_mm,
                                           part_elements, rasterise, rasterise_by_paths,
                                           svg_text)
from robecolo_nlp.topology.part import analyse_part


def test_outline_of_a_solid_link_is_its_stadium_with_two_holes(tmp_path):
    dom = LinkDomain(0.12, width=0.04, hole_diameter=0.02, ring_width=0.003)
    mesh = dom.mesh(0.001)
    lines = outlines_mm(mesh, np.ones(mesh.n_elements))
    files = export_outline(lines, tmp_path / "link")
    assert files == ["link.dxf", "link.svg"]
    assert len(lines) == 3  # outer boundary and the two holes
    outer = max(lines, key=len)
    lo, hi = outer.min(axis=0), outer.max(axis=0)
    # the outline lies within one element of the true stadium (mm)
    assert lo[0] == pytest.approx(-20.0, abs=1.0) and hi[0] == pytest.approx(140.0, abs=1.0)
    assert lo[1] == pytest.approx(-20.0, abs=1.0) and hi[1] == pytest.approx(20.0, abs=1.0)
    holes = sorted((ln for ln in lines if ln is not outer), key=lambda ln: ln[:, 0].mean())
    assert holes[0][:, 0].mean() == pytest.approx(0.0, abs=0.5)
    assert holes[1][:, 0].mean() == pytest.approx(120.0, abs=0.5)
    dxf = (tmp_path / "link.dxf").read_text()
    assert dxf.count("POLYLINE") == 3 and dxf.rstrip().endswith("EOF")
    assert (tmp_path / "link.svg").read_text().count("<path") == 3


def test_a_cut_out_appears_in_the_outline_and_survives_rasterising():
    dom = LinkDomain(0.12, width=0.04, hole_diameter=0.02, ring_width=0.003)
    mesh = dom.mesh(0.001)
    field = np.ones(mesh.n_elements)
    cut = (np.abs(mesh.centres[:, 0] - 0.06) < 0.008) & (np.abs(mesh.centres[:, 1]) < 0.008)
    field[cut] = 0.0
    lines = outlines_mm(mesh, field)
    assert len(lines) == 4 and dxf_text(lines).count("POLYLINE") == 4
    # the outline rasterised on the same mesh gives back the 0/1 field
    np.testing.assert_array_equal(rasterise(lines, mesh), part_elements_from(field, mesh))
    # and on a mesh twice as fine the same area, to the staircase
    fine = dom.mesh(0.0005)
    area = rasterise(lines, fine).sum() * 0.0005 ** 2
    assert area == pytest.approx(field.sum() * 0.001 ** 2, rel=0.02)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_scanline_rasterising_equals_matplotlibs_point_in_path(seed):
    """Random blobs (many outlines, holes inside holes) on the same mesh and on one twice as
    fine, and hand-made polygons with vertices on a row of centres and horizontal and
    repeated-closing segments: element by element the field of Path.contains_points."""
    from scipy.ndimage import gaussian_filter

    dom = LinkDomain(0.12, width=0.04, hole_diameter=0.02, ring_width=0.003)
    mesh, fine = dom.mesh(0.002), dom.mesh(0.001)
    rng = np.random.default_rng(seed)
    image = gaussian_filter(rng.random((mesh.ny, mesh.nx)), 1.5)
    field = image[mesh.grid_index]
    field = (field - field.min()) / (field.max() - field.min())
    lines = outlines_mm(mesh, field)
    assert len(lines) > 5
    for target in (mesh, fine):
        np.testing.assert_array_equal(rasterise(lines, target), rasterise_by_paths(lines, target))
    row_y = (fine.y0 + fine.h * 1.5) * 1e3          # a vertex exactly on the second row
    polygons = [np.array([[5.0, -12.0], [60.0, row_y], [100.0, -12.0], [100.0, 15.0],
                          [5.0, 15.0], [5.0, -12.0]]),                  # closed twice
                np.array([[30.0, 0.0], [70.0, 0.0], [70.0, 8.0], [30.0, 8.0]])]   # a hole
    np.testing.assert_array_equal(rasterise(polygons, fine), rasterise_by_paths(polygons, fine))
    assert rasterise([], fine).sum() == fine.passive.sum()


def part_elements_from(field, mesh):
    return ((field >= 0.5) | mesh.passive).astype(float)


def test_the_part_is_the_blueprint_at_one_half_with_its_rings(spec, rng):
    from robecolo_nlp.topology.inputs import TopologyInputs, with_element_size

    model = TopologyInputs.of(with_element_size(spec, 0.004)).link_model(0.28)
    field = rng.uniform(0.0, 1.0, model.n)
    field[:5] = 0.5                                  # the level itself is solid
    np.testing.assert_array_equal(part_elements(model, field),
                                  part_elements_from(field, model.mesh))


def test_svg_paths_are_the_outlines_in_mm():
    import xml.etree.ElementTree as ET

    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 5.0]])
    root = ET.fromstring(svg_text([square, square + 20.0]))
    assert root.get("width") == "34.000mm" and root.get("height") == "29.000mm"  # + 2 mm margins
    paths = [p.get("d") for p in root.iter("{http://www.w3.org/2000/svg}path")]
    assert len(paths) == 2
    first = [tuple(map(float, tok[1:].split(","))) for tok in paths[0].split()[:-1]]
    # x shifted by the 2 mm margin, y flipped about the drawing's top (25 mm + 2)
    assert first == [(2.0, 27.0), (12.0, 27.0), (12.0, 22.0), (2.0, 22.0)]


def test_part_reanalysis_equals_the_fe_on_the_same_densities(topology_coarse, paper_lengths):
    from robecolo_nlp.topology.inputs import TopologyInputs
    from robecolo_nlp.topology.robot import WorkspaceGrid

    s, model, solved = topology_coarse
    res = solved[3.0]
    part_robot = TopologyInputs.of(s).robot_data(paper_lengths, vertical=True)
    section, solid, _ = analyse_part(model, part_robot, res.rho_physical, 3.0)
    np.testing.assert_array_equal(solid, part_elements_from(res.rho_physical, model.mesh))
    # an independent evaluation: SIMP weights of the 0/1 field, the FE, the robot model
    comp, _ = model.fe.analyse(model.rho_min + (1 - model.rho_min) * solid, False)
    np.testing.assert_allclose(section["link_compliance_same_mesh"]["matrix"],
                               comp / s.material.E_mean_Pa, rtol=1e-12)
    robot = TopologyInputs.of(s).robot_data(paper_lengths)
    grid = WorkspaceGrid.build(paper_lengths, (41, 11), robot.working_mode, robot.mirrored)
    ud = robot.ud_grid(grid, (comp[0, 0], comp[0, 1], comp[1, 1]), 3.0)
    assert section["max_ud_m"]["same_mesh"]["f1"] == pytest.approx(ud[0].max(), rel=1e-12)
    # the part is stiffer than the eroded design the constraints were imposed on
    assert max(section["max_ud_m"]["same_mesh"].values()) < 2e-4 and section["satisfied"]
    # the outline re-meshed at half the element size agrees with the same-mesh part
    fine, same = (np.array(section[k]["matrix"]) for k in ("link_compliance",
                                                           "link_compliance_same_mesh"))
    assert fine[0, 0] == pytest.approx(same[0, 0], rel=0.15)
    assert fine[1, 1] == pytest.approx(same[1, 1], rel=0.15)
    assert section["zz1R_kgm2"] == pytest.approx(model.inertia(solid) + res.zz1R_kgm2
                                                 - res.zz1_kgm2, rel=1e-12)


def test_a_part_that_misses_u_max_is_not_satisfied(topology_coarse, paper_lengths):
    from robecolo_nlp.topology.inputs import TopologyInputs

    s, model, _ = topology_coarse
    rings_only = np.where(model.passive, 1.0, 0.0)
    robot = TopologyInputs.of(s).robot_data(paper_lengths, vertical=True)
    section, _, _ = analyse_part(model, robot, rings_only, 3.0)
    assert not section["satisfied"]
    assert max(section["max_ud_m"]["same_mesh"].values()) > 1e-3
