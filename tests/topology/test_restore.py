"""The feasible start (``topology.restore``) against brute force on constraints with a
closed form.

The rows mimic the stiffness rows of the topology NLP: g_i(y) = (a_i / (w_i . y))^p - 1,
a compliance-like inverse power of the material added along the lift y = x + t (1 - x),
with its exact Jacobian.  The smallest feasible t is found independently by bisection to
1e-13 on the closed form.  The claim checked: the returned t is feasible and within the
search's resolution of that root, t <= t* / (1 - RESOLUTION), on every path (Newton with
derivatives, regula falsi, doubling and bisection without them).
"""
import numpy as np
import pytest

from robecolo_nlp.topology.restore import (BISECTIONS, NEWTON_STEPS, RESOLUTION, T0,
                                            feasible_start)


class InversePowerRows:
    """g_i(y) = (a_i / (w_i . y))^p - 1 and dg/dy, counting its evaluations."""

    def __init__(self, a, w, p=2.0, derivatives=True):
        self.a, self.w, self.p, self.derivatives = np.asarray(a), np.asarray(w), p, derivatives
        self.evaluations = 0

    def g(self, y):
        return (self.a / (self.w @ y)) ** self.p - 1.0

    def constraints(self, y):
        self.evaluations += 1
        s = self.w @ y
        g = (self.a / s) ** self.p - 1.0
        if not self.derivatives:
            return g, None
        dg = -self.p * (self.a / s) ** self.p / s
        return g, dg[:, None] * self.w


def smallest_feasible_t(rows, x, upper=None):
    """Bisection on the closed form: the smallest t in [0, 1] with max g <= 0."""
    def point(t):
        y = x + t * (1.0 - x)
        return y if upper is None else np.minimum(y, upper)

    lo, hi = 0.0, 1.0
    assert rows.g(point(hi)).max() <= 0.0
    while hi - lo > 1e-13:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rows.g(point(mid)).max() > 0.0 else (lo, mid)
    return hi


def _case(seed, n=40, rows=3):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 0.6, n)
    w = rng.uniform(0.2, 1.0, (rows, n))
    # each row's limit between the start's stiffness and the full design's
    s0, s1 = w @ x, w.sum(axis=1)
    a = s0 + rng.uniform(0.05, 0.9, rows) * (s1 - s0)
    return x, a, w


def test_a_feasible_start_is_kept_after_one_evaluation():
    x, a, w = _case(0)
    rows = InversePowerRows(0.5 * (w @ x), w)      # every row satisfied at x
    y, t = feasible_start(rows, x, g_scale=1.0)
    assert t == 0.0 and rows.evaluations == 1
    np.testing.assert_array_equal(y, x)


@pytest.mark.parametrize("derivatives", [True, False], ids=["newton", "bisection"])
@pytest.mark.parametrize("seed", range(8))
def test_the_lift_is_feasible_and_within_the_resolution_of_the_smallest(seed, derivatives):
    x, a, w = _case(seed)
    rows = InversePowerRows(a, w, derivatives=derivatives)
    y, t = feasible_start(rows, x, g_scale=1.0)
    t_star = smallest_feasible_t(rows, x)
    assert rows.g(y).max() <= 0.0
    np.testing.assert_allclose(y, x + t * (1.0 - x), rtol=0, atol=1e-15)
    # t* <= t: nothing smaller is feasible; t - t* <= RESOLUTION t: the search's resolution
    assert t_star - 1e-12 <= t <= t_star / (1.0 - RESOLUTION) + 1e-12
    # at most: the start, NEWTON_STEPS steps and BISECTIONS regula falsi evaluations with
    # derivatives; the start, log2(1 / T0) + 1 doublings and BISECTIONS bisections without
    assert rows.evaluations <= (1 + NEWTON_STEPS + BISECTIONS if derivatives else
                                1 + int(np.log2(1 / T0)) + 1 + BISECTIONS)


@pytest.mark.parametrize("seed", range(8))
def test_the_derivatives_save_fe_solves(seed):
    """Newton's steps on log(1 + g) need fewer FE solves than doubling and bisection on the
    same rows (measured: 4 against 10-11), for a lift as close to the smallest."""
    x, a, w = _case(seed)
    newton, blind = InversePowerRows(a, w), InversePowerRows(a, w, derivatives=False)
    feasible_start(newton, x, g_scale=1.0)
    feasible_start(blind, x, g_scale=1.0)
    assert newton.evaluations < blind.evaluations


def test_the_scale_of_the_rows_does_not_move_the_lift():
    x, a, w = _case(3)
    y1, t1 = feasible_start(InversePowerRows(a, w), x, g_scale=1.0)

    class Scaled(InversePowerRows):
        def constraints(self, y):
            g, dg = super().constraints(y)
            return 1e3 * g, 1e3 * dg

    y2, t2 = feasible_start(Scaled(a, w), x, g_scale=1e3)
    assert t2 == pytest.approx(t1, rel=1e-12)


def test_an_infeasible_full_design_returns_the_start_and_none():
    x, a, w = _case(1)
    rows = InversePowerRows(1.1 * w.sum(axis=1), w)   # not even y = 1 meets the rows
    y, t = feasible_start(rows, x, g_scale=1.0)
    assert t is None
    np.testing.assert_array_equal(y, x)


def test_the_lift_stays_below_the_solvers_unmoved_box():
    x, a, w = _case(5)
    upper = 0.97
    x = x.copy()
    x[:3] = 0.99                                       # above the box: capped first
    rows = InversePowerRows(0.5 * (w @ np.minimum(x, upper)) + 0.3 * w.sum(axis=1), w)
    y, t = feasible_start(rows, x, g_scale=1.0, upper=upper)
    assert y.max() <= upper and rows.g(y).max() <= 0.0
    t_star = smallest_feasible_t(rows, np.minimum(x, upper), upper=upper)
    assert t_star - 1e-12 <= t <= t_star / (1.0 - RESOLUTION) + 1e-12
