"""The outline of a part: the 0.5 level set of a design field as closed polylines in
millimetres (marching squares, contourpy), written as DXF (ezdxf, R2010, mm) and SVG, and
rasterised back onto a mesh.

The DXF carries one closed LWPOLYLINE per loop on layer OUTER (counter-clockwise) or HOLES
(clockwise) by nesting depth; the SVG is one path per loop.
"""
from __future__ import annotations

import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..files import write_text

def part_elements(model, blueprint, level=0.5):
    """0/1 element field of the part (passive rings always solid)."""
    return ((blueprint >= level) | model.passive).astype(float)


def outlines_mm(mesh, field, level=0.5):
    """Closed polylines (list of (n, 2) arrays, mm) of the ``level`` set of an element field."""
    import contourpy

    img = mesh.to_image(field, fill=0.0)
    img = np.pad(img, 1)  # close contours at the domain border
    xs = (mesh.x0 + mesh.h * (np.arange(-1, mesh.nx + 1) + 0.5)) * 1e3
    ys = (mesh.y0 + mesh.h * (np.arange(-1, mesh.ny + 1) + 0.5)) * 1e3
    gen = contourpy.contour_generator(xs, ys, img, line_type="Separate")
    return [np.asarray(p) for p in gen.lines(level) if len(p) >= 4]


#: the DXF's layers: the part's outer boundaries, and its holes (the loops inside an odd
#: number of other loops)
OUTER_LAYER, HOLES_LAYER = "OUTER", "HOLES"
#: the DXF's version: R2010 (AC1024), LWPOLYLINE entities and layers in a table
DXF_VERSION = "R2010"
#: ezdxf's option for reproducible output is process-wide; writers take turns at it
_DXF_LOCK = threading.Lock()


def signed_area(loop):
    """Shoelace area of a closed polygon (n, 2): > 0 counter-clockwise."""
    p = np.asarray(loop, float)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def outline_loops(polylines):
    """The outline's closed loops as (points (n, 2) in mm, is_hole): each without a repeated
    closing vertex, the outer boundaries counter-clockwise and the holes clockwise.  A loop
    is a hole when it lies inside an odd number of the others (the loops of a level set do
    not cross, so one vertex tells); degenerate loops (under 3 vertices) are left out."""
    from matplotlib.path import Path as PolygonPath

    loops = []
    for line in polylines:
        p = np.asarray(line, float).reshape(-1, 2)
        if len(p) > 1 and np.array_equal(p[0], p[-1]):
            p = p[:-1]
        if len(p) >= 3:
            loops.append(p)
    paths = [PolygonPath(p) for p in loops]
    out = []
    for i, p in enumerate(loops):
        depth = sum(1 for j, other in enumerate(paths) if j != i and other.contains_point(p[0]))
        hole = depth % 2 == 1
        if (signed_area(p) < 0.0) != hole:
            p = p[::-1]
        out.append((p, hole))
    return out


@contextmanager
def _reproducible_dxf():
    """ezdxf's fixed metadata while a document is made and written (creation and update
    dates 2000-01-01, GUIDs of zeros, ezdxf's own stamp a fixed string): the
    same outline gives the same bytes, so a result written again is the same file."""
    import ezdxf

    with _DXF_LOCK:
        previous = ezdxf.options.write_fixed_meta_data_for_testing
        ezdxf.options.write_fixed_meta_data_for_testing = True
        try:
            yield ezdxf
        finally:
            ezdxf.options.write_fixed_meta_data_for_testing = previous


def dxf_text(polylines):
    """The outline as DXF R2010 (AC1024) text, units mm ($INSUNITS = 4): one closed
    LWPOLYLINE per loop, on layer OUTER (outer boundaries, counter-clockwise) or HOLES
    (clockwise), the drawing's extents set to the outline's (``outline_loops``)."""
    import io

    loops = outline_loops(polylines)
    with _reproducible_dxf() as ezdxf:
        doc = ezdxf.new(DXF_VERSION, setup=False, units=ezdxf.units.MM)
        doc.header["$MEASUREMENT"] = 1                     # metric
        doc.layers.add(OUTER_LAYER, color=7)
        doc.layers.add(HOLES_LAYER, color=1)
        msp = doc.modelspace()
        for points, hole in loops:
            msp.add_lwpolyline(points.tolist(), format="xy", close=True,
                               dxfattribs={"layer": HOLES_LAYER if hole else OUTER_LAYER})
        if loops:
            pts = np.vstack([p for p, _ in loops])
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            msp.dxf.extmin = (float(lo[0]), float(lo[1]), 0.0)
            msp.dxf.extmax = (float(hi[0]), float(hi[1]), 0.0)
        stream = io.StringIO()
        doc.write(stream)
    return stream.getvalue()


def svg_text(polylines):
    """The outline as SVG, one path per loop, in mm with y up as in the drawing.

    Written by hand: it is one element per loop, and svgwrite, the library that would
    write it, is no longer maintained (its repository is archived)."""
    pts = np.vstack(polylines)
    lo, hi = pts.min(axis=0) - 2.0, pts.max(axis=0) + 2.0
    w, h = hi - lo
    paths = []
    for line in polylines:
        # SVG y points down: flip about the drawing
        d = " ".join(f"{'M' if i == 0 else 'L'}{x - lo[0]:.3f},{hi[1] - y:.3f}"
                     for i, (x, y) in enumerate(line)) + " Z"
        paths.append(f'<path d="{d}" fill="none" stroke="black" stroke-width="0.1"/>')
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.3f}mm" height="{h:.3f}mm" '
            f'viewBox="0 0 {w:.3f} {h:.3f}">\n' + "\n".join(paths) + "\n</svg>\n")


def export_outline(polylines, stem):
    """The outline as ``<stem>.dxf`` and ``<stem>.svg``, each written atomically (both texts
    are made first, so a failure writes neither); returns the two file names."""
    stem = Path(stem)
    texts = {stem.with_name(stem.name + ".dxf"): dxf_text(polylines),
             stem.with_name(stem.name + ".svg"): svg_text(polylines)}
    for path, text in texts.items():
        write_text(path, text)
    return [path.name for path in texts]


def rasterise(polylines_mm, mesh):
    """0/1 field on ``mesh``: element centres inside the outline (even-odd over the curves,
    each closed), by scanlines through the grid's rows of centres: a segment crosses the
    rows whose y lies in [y_low, y_high) of its ends, and a centre is inside where an odd
    number of crossings of its row lie to its right.  The same field as matplotlib's
    ``Path.contains_points`` (``rasterise_by_paths``, the tests' reference) in ~1/100 of its
    time (measured on the paper's 0.5 mm part mesh, 88 748 elements: 3-4 ms against 0.3-0.4 s),
    except for a centre on the outline itself, which the two rules may count differently
    (here: the half-open [left, right) x [bottom, top)).  The part's outlines meet a centre of
    the finer mesh only by coincidence: their vertices lie on the coarse mesh's rows and
    columns of centres, between two centres (unless a value is exactly the level), and the
    finer mesh's centres lie off those lines."""
    row_y = (mesh.y0 + mesh.h * (np.arange(mesh.ny) + 0.5)) * 1e3
    rows, xs = [], []
    for line in polylines_mm:
        a = np.asarray(line, float)
        b = np.roll(a, -1, axis=0)                      # the closing segment included
        first = np.searchsorted(row_y, np.minimum(a[:, 1], b[:, 1]), side="left")
        stop = np.searchsorted(row_y, np.maximum(a[:, 1], b[:, 1]), side="left")
        count = stop - first                            # 0 for a horizontal segment
        seg = np.repeat(np.arange(a.shape[0]), count)
        row = first[seg] + np.arange(seg.size) - np.repeat(np.cumsum(count) - count, count)
        y = row_y[row]
        rows.append(row)
        xs.append(a[seg, 0] + (y - a[seg, 1]) * (b[seg, 0] - a[seg, 0]) / (b[seg, 1] - a[seg, 1]))
    iy = mesh.grid_index[0]
    centre_x = mesh.centres[:, 0] * 1e3
    rows, xs = np.concatenate(rows or [[]]).astype(int), np.concatenate(xs or [[]])
    # one sorted key (row, x) for all crossings, x offset into (0, width): the crossings of
    # a centre's row to its right lie between the centre's key and the row's end (the key
    # resolves x to ~1e-11 mm at a few hundred rows: only a centre on the outline is that close)
    x_ref = min(xs.min(initial=np.inf), centre_x.min()) - 1.0
    width = max(xs.max(initial=-np.inf), centre_x.max()) - x_ref + 1.0
    key = np.sort(rows * width + (xs - x_ref))
    right = (np.searchsorted(key, (iy + 1) * width, side="left")
             - np.searchsorted(key, iy * width + (centre_x - x_ref), side="right"))
    inside = right % 2 == 1
    return (inside | mesh.passive).astype(float)


def rasterise_by_paths(polylines_mm, mesh):
    """``rasterise`` by matplotlib's point-in-path test (the reference of the tests)."""
    from matplotlib.path import Path

    centres_mm = mesh.centres * 1e3
    inside = np.zeros(mesh.n_elements, int)
    for line in polylines_mm:
        inside += Path(line).contains_points(centres_mm)
    return ((inside % 2 == 1) | mesh.passive).astype(float)
