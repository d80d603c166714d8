"""Measured feature sizes against shapes of known width (bars, slots, dots, holes)."""
import numpy as np
import pytest

from robecolo_nlp.topology.features import min_hole_width, min_member_width


def bar_image(w, angle_deg, solid=True, n=100, length=50):
    """Two blocks joined by a straight member of width w at angle_deg; ``solid=False``
    gives the complement: a slot of width w in solid."""
    y, x = np.mgrid[0:n, 0:n] + 0.5
    c = n / 2 + 0.5 * (w % 2)
    t = np.deg2rad(angle_deg)
    along = (x - c) * np.cos(t) + (y - c) * np.sin(t)
    across = -(x - c) * np.sin(t) + (y - c) * np.cos(t)
    member = (np.abs(across) < w / 2) & (np.abs(along) <= length / 2)
    blocks = (np.abs(along) > length / 2) & (np.abs(along) < length / 2 + 20) & \
        (np.abs(across) < 20)
    img = member | blocks
    return img if solid else ~img


@pytest.mark.parametrize("w", [3, 4, 6, 7, 10])
def test_axis_aligned_bars_and_slots_are_measured_exactly(w):
    assert min_member_width(bar_image(w, 0), dmax=24) == w
    assert min_hole_width(bar_image(w, 0, solid=False), dmax=24) == w


@pytest.mark.parametrize("angle", [30, 45])
@pytest.mark.parametrize("w", [4, 6, 9])
def test_inclined_features_are_at_most_one_element_wide(angle, w):
    assert min_member_width(bar_image(w, angle), dmax=24) in (w, w + 1)
    assert min_hole_width(bar_image(w, angle, solid=False), dmax=24) in (w, w + 1)


def test_round_dot_and_hole():
    y, x = np.mgrid[0:70, 0:70] + 0.5
    r = np.hypot(x - 35, y - 35)
    corners = (np.abs(x - 35) > 26) & (np.abs(y - 35) > 26)
    dot = (r < 4) | corners          # a dot of diameter 8 and four big blocks
    assert min_member_width(dot, dmax=20) == 8
    assert min_hole_width(~dot, dmax=20) == 8


def test_border_says_what_lies_outside_the_image_for_both_phases():
    """A 3-element void strip between the image's edge and a thick solid: outside the part
    when the outside is void (nothing thinner than the request), a slot when it is solid;
    a 3-element solid strip at the edge is a member when the outside is void."""
    img = np.ones((40, 60), bool)
    img[:3, :] = False                       # void strip along the bottom edge
    assert min_hole_width(img, dmax=20, border="solid") == 3
    assert min_hole_width(img, dmax=20, border="void") is None
    assert min_member_width(~img | (np.arange(40)[:, None] > 20), dmax=20, border="void") == 3
    with pytest.raises(ValueError):
        min_hole_width(img, border="air")
