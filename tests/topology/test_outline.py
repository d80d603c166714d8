"""The part's DXF (ezdxf): R2010, millimetres, closed LWPOLYLINE loops on OUTER / HOLES,
read back by ezdxf, audited, and of the part's area.

The area of an outline against the part's elements (each h x h):

* the outline of a 0/1 element field is the marching-squares polygon through the
  midpoints of the element edges between a solid and a void element: it follows the
  element staircase except at its corners, where it cuts a triangle of legs h/2 off a
  convex corner (-h^2/8) and adds one at a concave corner (+h^2/8).  An outer loop turns
  through four more convex than concave corners, a hole through four more concave ones
  (seen from the part), so exactly
  A_outline = A_part - (n_outer - n_holes) h^2 / 2
  (a saddle, two elements touching at a corner, is cut the same way from either side);
* the outline of the blueprint (what the workshop gets) puts each vertex where the
  densities interpolate to 0.5 on the segment between two element centres, not at its
  midpoint.  Each segment of the outline lies in one cell of the grid of element centres,
  and where the outline crosses no cell, the outline and the staircase agree (all four
  centres on one side of 0.5); in a cell it crosses, the two differ by at most half the
  cell, h^2 / 2.  So |A_outline - A_part| <= n_segments h^2 / 2: half an element per
  segment, about half an element row along the perimeter.
"""
import io

import ezdxf
import numpy as np
import pytest

from robecolo_nlp.topology.fe.mesh import LinkDomain
from robecolo_nlp.topology.outline import (HOLES_LAYER, OUTER_LAYER, dxf_text,
                                           export_outline, outline_loops, outlines_mm,
                                           signed_area)

DOMAIN = LinkDomain(0.12, width=0.04, hole_diameter=0.02, ring_width=0.003)


def _link_with_a_cut_out_and_an_island(h):
    """A solid link with a 16 x 16 mm cut-out, and a 6 x 6 mm island inside the cut-out."""
    mesh = DOMAIN.mesh(h)
    c = mesh.centres
    cut = (np.abs(c[:, 0] - 0.06) < 0.008) & (np.abs(c[:, 1]) < 0.008)
    island = (np.abs(c[:, 0] - 0.06) < 0.003) & (np.abs(c[:, 1]) < 0.003)
    field = np.ones(mesh.n_elements)
    field[cut & ~island] = 0.0
    return mesh, field


def _read(path):
    doc = ezdxf.readfile(path)
    auditor = doc.audit()
    assert not auditor.has_errors, [str(e) for e in auditor.errors]
    return doc


def _loops(doc):
    """(points (n, 2), layer) of every entity of the modelspace (each a closed LWPOLYLINE)."""
    out = []
    for e in doc.modelspace():
        assert e.dxftype() == "LWPOLYLINE" and e.closed
        out.append((np.array(e.get_points("xy")), e.dxf.layer))
    return out


def _area(loops):
    """Outer loops minus holes (shoelace; |area| by layer, so orientation does not count)."""
    return sum(abs(signed_area(p)) * (1 if layer == OUTER_LAYER else -1) for p, layer in loops)


def test_the_dxf_is_r2010_in_mm_with_closed_loops_on_named_layers(tmp_path):
    mesh, field = _link_with_a_cut_out_and_an_island(0.001)
    lines = outlines_mm(mesh, field)
    assert export_outline(lines, tmp_path / "link") == ["link.dxf", "link.svg"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.dxf", "link.svg"]  # no temp files
    doc = _read(tmp_path / "link.dxf")
    assert doc.dxfversion == "AC1024" and doc.acad_release == "R2010"
    assert doc.header["$INSUNITS"] == 4 and doc.header["$MEASUREMENT"] == 1
    assert OUTER_LAYER in doc.layers and HOLES_LAYER in doc.layers
    loops = _loops(doc)
    layers = sorted(layer for _, layer in loops)
    # the stadium and the island; the two joint holes and the cut-out
    assert layers == [HOLES_LAYER] * 3 + [OUTER_LAYER] * 2
    for p, layer in loops:   # outer counter-clockwise, holes clockwise; no repeated vertex
        assert (signed_area(p) > 0) == (layer == OUTER_LAYER)
        assert not np.array_equal(p[0], p[-1])
    # the island is an outer loop though it lies inside a hole
    island = [p for p, layer in loops if layer == OUTER_LAYER and np.ptp(p[:, 0]) < 10.0]
    assert len(island) == 1 and np.allclose(island[0].mean(axis=0), [60.0, 0.0], atol=0.5)
    # the extents are the outline's
    pts = np.vstack([p for p, _ in loops])
    assert np.allclose(doc.header["$EXTMIN"][:2], pts.min(axis=0))
    assert np.allclose(doc.header["$EXTMAX"][:2], pts.max(axis=0))


@pytest.mark.parametrize("h", [0.001, 0.002])
def test_the_area_of_a_0_1_field_is_its_elements_less_the_corners(tmp_path, h):
    """Exact (module docstring): A = A_part - (n_outer - n_holes) h^2 / 2."""
    mesh, field = _link_with_a_cut_out_and_an_island(h)
    export_outline(outlines_mm(mesh, field), tmp_path / "link")
    loops = _loops(_read(tmp_path / "link.dxf"))
    n_outer = sum(layer == OUTER_LAYER for _, layer in loops)
    n_holes = len(loops) - n_outer
    h_mm = h * 1e3
    part = field.sum() * h_mm ** 2
    assert _area(loops) == pytest.approx(part - (n_outer - n_holes) * h_mm ** 2 / 2,
                                         rel=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_parts_nested_islands_and_saddles(tmp_path, seed):
    """Blobs with holes in islands in holes, and elements touching at a corner only: the
    layers (from the nesting) give the exact area of the 0/1 field."""
    from scipy.ndimage import gaussian_filter

    mesh = DOMAIN.mesh(0.002)
    rng = np.random.default_rng(seed)
    image = gaussian_filter(rng.random((mesh.ny, mesh.nx)), 1.5)
    values = image[mesh.grid_index]
    solid = ((values - values.min()) / np.ptp(values) >= 0.5).astype(float)
    export_outline(outlines_mm(mesh, solid), tmp_path / "blobs")
    loops = _loops(_read(tmp_path / "blobs.dxf"))
    assert len(loops) > 5
    n_outer = sum(layer == OUTER_LAYER for _, layer in loops)
    h_mm = 2.0
    expected = solid.sum() * h_mm ** 2 - (n_outer - (len(loops) - n_outer)) * h_mm ** 2 / 2
    assert _area(loops) == pytest.approx(expected, rel=1e-12)
    # the orientation carries the same classification
    assert sum(signed_area(p) for p, _ in loops) == pytest.approx(expected, rel=1e-12)


def test_the_solved_part_has_the_area_of_its_elements(topology_coarse, tmp_path):
    s, model, solved = topology_coarse
    res = solved[3.0]
    h_mm = s.topology.element_size_m * 1e3
    part = res.part.sum() * h_mm ** 2     # the part's elements x the element area (mm^2)
    # the part: the blueprint thresholded at 0.5, the passive rings solid
    np.testing.assert_array_equal(res.part, ((res.rho_physical >= 0.5) | model.mesh.passive))
    # the outline the workshop gets: the blueprint's 0.5 level set (module docstring)
    export_outline(res.outline_mm, tmp_path / "part")
    loops = _loops(_read(tmp_path / "part.dxf"))
    segments = sum(len(p) for p, _ in loops)
    tolerance = segments * h_mm ** 2 / 2
    assert abs(_area(loops) - part) <= tolerance
    # the joint holes (centres A at (0, 0) and B at (l1, 0)) are holes, the link is outer
    from matplotlib.path import Path

    for centre in ([0.0, 0.0], [res.lengths.l1 * 1e3, 0.0]):
        around = [layer for p, layer in loops if Path(p).contains_point(centre)]
        assert sorted(around) == [HOLES_LAYER, OUTER_LAYER]
    # the outline of the 0/1 part itself: exactly the elements less the corners
    export_outline(outlines_mm(model.mesh, res.part), tmp_path / "solid")
    loops = _loops(_read(tmp_path / "solid.dxf"))
    n_outer = sum(layer == OUTER_LAYER for _, layer in loops)
    assert _area(loops) == pytest.approx(
        part - (n_outer - (len(loops) - n_outer)) * h_mm ** 2 / 2, rel=1e-12)


def test_the_same_outline_gives_the_same_bytes_and_leaves_ezdxf_as_it_was():
    mesh, field = _link_with_a_cut_out_and_an_island(0.002)
    lines = outlines_mm(mesh, field)
    before = ezdxf.options.write_fixed_meta_data_for_testing
    first = dxf_text(lines)
    assert dxf_text(lines) == first
    assert ezdxf.options.write_fixed_meta_data_for_testing == before
    # the text is what ezdxf reads
    doc = ezdxf.read(io.StringIO(first))
    assert len(_loops(doc)) == len(outline_loops(lines)) == 5


def test_a_repeated_closing_vertex_and_degenerate_loops_are_dropped():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 0.0]])
    hole = np.array([[2.0, 2.0], [2.0, 4.0], [4.0, 4.0], [4.0, 2.0]])   # clockwise already
    sliver = np.array([[20.0, 0.0], [21.0, 0.0]])
    loops = outline_loops([square[::-1], hole, sliver])
    assert [len(p) for p, _ in loops] == [4, 4] and [h for _, h in loops] == [False, True]
    assert signed_area(loops[0][0]) == 100.0 and signed_area(loops[1][0]) == -4.0
