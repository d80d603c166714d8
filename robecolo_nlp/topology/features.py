"""Measured feature sizes of a 0/1 part on its square element grid.

The thinnest solid member and the smallest hole, by morphological opening
with digital disks (docs/MODEL.md section 12): opening a set with a disk
larger than a member deletes the member's whole cross-section, so the residue
(the set minus its opening) holds a band as wide as the member, while at
convex corners the opening only shaves slivers.  Hence

    thinnest member = (smallest d whose residue contains disk(ceil(d / 2))) - 1,

and the smallest hole is the same measure of the void phase.  Tested on
straight bars and slots of 3..12 elements at 0, 30 and 45 degrees and on round
dots and holes: exact, or one element too wide for inclined features
(tests/topology/test_features.py).  Widths below 2 elements are not resolved.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage


def disk(d: int) -> np.ndarray:
    """Digital disk of integer diameter d (bool array of shape (d, d))."""
    d = int(d)
    if d < 1:
        raise ValueError("d must be >= 1")
    c = (np.arange(d) - (d - 1) / 2.0)
    X, Y = np.meshgrid(c, c)
    return (X**2 + Y**2) <= (d / 2.0 - 0.25) ** 2 + 1e-9


def _pad(img: np.ndarray, pad: int, border: str) -> np.ndarray:
    if border == "nearest":
        return np.pad(img, pad, mode="edge")
    if border == "void":
        return np.pad(img, pad, mode="constant", constant_values=False)
    if border == "solid":
        return np.pad(img, pad, mode="constant", constant_values=True)
    raise ValueError("border must be 'nearest', 'void' or 'solid'")


class _Opener:
    """Fast exact openings with disk(d) for all d, via Euclidean distance transforms on a
    half-pixel lattice G (pixel centres at odd/odd nodes, pixel corners at even/even nodes).
    A disk(d) centred at node q fits in S iff every non-S pixel centre is farther than d/2
    from q; pixel p is in the opening iff some fitting centre of the right parity (odd d: pixel
    centres, even d: pixel corners) lies within d/2 of p."""

    def __init__(self, S: np.ndarray):
        S = np.asarray(S, bool)
        self.shape = S.shape
        n0, n1 = S.shape
        G = np.ones((2 * n0 + 1, 2 * n1 + 1), bool)      # True = not an obstacle
        G[1::2, 1::2] = S
        self.dist = ndimage.distance_transform_edt(G)      # in half-pixel units
        self.par = {1: (slice(1, None, 2), slice(1, None, 2)),   # pixel centres
                    0: (slice(0, None, 2), slice(0, None, 2))}   # pixel corners

    def __call__(self, d: int) -> np.ndarray:
        d = int(d)
        valid = np.zeros(self.dist.shape, bool)
        sl = self.par[d % 2]
        valid[sl] = self.dist[sl] > d - 0.5 + 1e-9
        if not valid.any():
            return np.zeros(self.shape, bool)
        near = ndimage.distance_transform_edt(~valid)
        return near[1::2, 1::2] <= d - 0.5 + 1e-9


def _lt_padded(P: np.ndarray, dmax: int) -> np.ndarray:
    """Local thickness on an already padded bool array: max d with p in open_d(P).
    Taking the max over all d makes the result monotone even though digital disks are not
    perfectly nested."""
    op = _Opener(P)
    LT = np.zeros(P.shape, int)
    LT[P] = 1
    empty = 0
    for d in range(2, dmax + 2):
        o = op(d)
        if not o.any():
            empty += 1
            if empty >= 2:
                break
            continue
        empty = 0
        LT[o] = d
    return LT


def _min_width(S: np.ndarray, dmax: int | None, frac: float, border: str) -> int | None:
    S = np.asarray(S, bool)
    if not S.any():
        return None
    dmax = dmax or int(max(S.shape))
    pad = dmax + 2
    P = _pad(S, pad, border)
    inner = np.zeros_like(P)
    inner[pad:-pad, pad:-pad] = True
    LT = _lt_padded(P, dmax)
    for d in range(3, dmax + 2):
        res = P & (LT < d) & inner          # residue: not covered by any disk of size >= d
        if not res.any():
            continue
        k = max(2, int(np.ceil(frac * d)))   # ignore 1-px staircase residue and corner slivers
        if ndimage.binary_erosion(res, structure=disk(k)).any():
            return d - 1
    return None  # nothing thinner than dmax found


def min_member_width(img, dmax: int | None = None, frac: float = 0.5, border: str = "nearest"):
    """Thinnest solid member (pixels) of the 0/1 image by the opening/residue criterion.
    ``border``: what lies outside the image ("void", "solid" or "nearest": the edge pixel
    continued).  Returns None if no member thinner than dmax exists (or no solid)."""
    return _min_width(np.asarray(img) > 0.5, dmax, frac, border)


#: the outside of the image, as seen from the void phase
_VOID_PHASE_BORDER = {"void": "solid", "solid": "void", "nearest": "nearest"}


def min_hole_width(img, dmax: int | None = None, frac: float = 0.5, border: str = "nearest"):
    """Smallest hole / void gap (pixels) of the 0/1 image (same criterion on the void phase;
    ``border`` as for ``min_member_width``, in terms of the image)."""
    if border not in _VOID_PHASE_BORDER:
        raise ValueError("border must be 'nearest', 'void' or 'solid'")
    return _min_width(np.asarray(img) <= 0.5, dmax, frac, _VOID_PHASE_BORDER[border])
