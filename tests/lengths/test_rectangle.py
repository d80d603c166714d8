import numpy as np
import pytest

from robecolo_nlp.lengths.rectangle import (find_rectangle, largest_scale,
                                    points_spanned, summed_area, window_all_true)


@pytest.mark.parametrize("density", [0.6, 0.85, 0.95])
def test_window_test_matches_brute_force(rng, density):
    for _ in range(40):
        mask = rng.random((rng.integers(3, 14), rng.integers(3, 20))) < density
        sat = summed_area(mask)
        for n_rows in range(1, mask.shape[0] + 1):
            for n_cols in (1, 2, 3, 5, mask.shape[1]):
                got = bool(window_all_true(sat, n_rows, n_cols).any())
                assert got == brute_force_fits(mask, n_rows, n_cols)


@pytest.mark.slow
def test_largest_scale_matches_brute_force(rng):
    step = 0.01
    xs = step * np.arange(40)
    ys = step * np.arange(15)
    for _ in range(15):
        mask = np.ones((15, 40), bool)
        for _ in range(rng.integers(1, 6)):  # punch random holes
            i, j = rng.integers(0, 15), rng.integers(0, 40)
            mask[max(i - 1, 0):i + 1, max(j - 2, 0):j + 2] = False
        s, rect = largest_scale(mask, xs, ys, 0.08, 0.02, tol=1e-5)
        # brute force over scales on a fine list
        best = 0.0
        for cand in np.arange(0.0, 6.0, 0.001):
            if brute_force_fits(mask, points_spanned(0.02 * cand, step), points_spanned(0.08 * cand, step)):
                best = cand
        assert abs(s - best) < 2e-3
        if rect is not None:
            i0 = int(round(rect["y_min"] / step))
            i1 = int(round(rect["y_max"] / step))
            j0 = int(round(rect["x_min"] / step))
            j1 = int(round(rect["x_max"] / step))
            assert mask[i0:i1 + 1, j0:j1 + 1].all()


def test_find_rectangle_returns_none_or_a_feasible_block(rng):
    xs = 0.002 * np.arange(500)
    ys = 0.002 * np.arange(150)
    mask = np.ones((150, 500), bool)
    mask[:, 450:] = False
    mask[120:, :] = False
    r = find_rectangle(mask, xs, ys, 0.8, 0.2)
    assert r is not None
    assert r["x_max"] - r["x_min"] == pytest.approx(0.8)
    mask[:, 400:] = False
    assert find_rectangle(mask, xs, ys, 0.8, 0.2) is None


def brute_force_fits(mask, n_rows, n_cols):
    """Reference: every placement, every point."""
    rows, cols = mask.shape
    for i in range(rows - n_rows + 1):
        for j in range(cols - n_cols + 1):
            if mask[i:i + n_rows, j:j + n_cols].all():
                return True
    return False
