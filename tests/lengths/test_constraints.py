import casadi as ca
import numpy as np
from dataclasses import replace

from robecolo_nlp.lengths import constraints as cons
from robecolo_nlp.model.camera import ChartPose
from robecolo_nlp.lengths.nlp import design_to_z, margin_function, nlp_parameters


def _grid():
    return np.meshgrid(np.linspace(-0.45, 0.45, 11), np.linspace(0.25, 0.55, 7))


def test_numpy_and_casadi_margins_agree(spec, params):
    d = spec.reference_design
    X, Y = _grid()
    for p in (params, nlp_parameters(spec.length_problem, params)):
        fun, names = margin_function(p)
        z = design_to_z(d)
        pose = ChartPose(*z[3:9])
        margins = cons.evaluate(p, (d.l0, d.l1, d.l2, pose), X, Y)
        ref = np.concatenate([np.stack(np.broadcast_arrays(*margins[f])).reshape(-1, X.size)
                              for f in ("reach", "type1", "C5", "C3", "C4")])
        out = np.array(fun.map(X.size)(np.tile(z[:, None], X.size), X.ravel(), Y.ravel()))
        assert out.shape == ref.shape
        np.testing.assert_allclose(out, ref, atol=1e-12, rtol=1e-12)


def test_nlp_bounds_are_conservative(spec, params):
    """KS aggregation and the box noise model never accept what the judge rejects."""
    d = spec.reference_design
    X, Y = np.meshgrid(np.linspace(-0.6, 0.6, 61), np.linspace(0.05, 0.65, 31))
    dv = (d.l0, d.l1, d.l2, d.camera)
    with np.errstate(all="ignore"):
        exact = cons.worst_margins(cons.evaluate(params, dv, X, Y))
        nlp = cons.worst_margins(cons.evaluate(nlp_parameters(spec.length_problem, params), dv, X, Y))
    for fam in ("C3", "C4"):
        ok = np.isfinite(exact[fam]) & np.isfinite(nlp[fam])
        assert np.all(nlp[fam][ok] <= exact[fam][ok] + 1e-12), fam


def test_ks_is_a_lower_bound_within_log_n_over_rho():
    v = [np.array(0.3), np.array(0.1), np.array(0.5), np.array(0.1001)]
    ks = cons.ks_min(v, 500.0)
    assert ks <= 0.1
    assert ks >= 0.1 - np.log(4) / 500.0


def test_every_nlp_constraint_gradient_matches_finite_differences(spec, params):
    fun, _ = margin_function(nlp_parameters(spec.length_problem, params))
    d = ca.SX.sym("d", 9)
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    jac = ca.Function("j", [d, x, y], [ca.jacobian(fun(d, x, y), ca.vertcat(d, x, y))])
    z = design_to_z(spec.reference_design) + np.array([0, 0, 0, 0.01, -0.02, 0.05, 0.03, -0.02, 0.1])
    for (px, py) in ((0.1, 0.4), (-0.35, 0.3), (0.3, 0.5)):
        j = np.array(jac(z, px, py))
        base = np.r_[z, px, py]
        h = 1e-6
        fd = np.zeros_like(j)
        for k in range(base.size):
            e = np.zeros(base.size)
            e[k] = h
            up = np.array(fun((base + e)[:9], *(base + e)[9:])).ravel()
            dn = np.array(fun((base - e)[:9], *(base - e)[9:])).ravel()
            fd[:, k] = (up - dn) / (2 * h)
        scale = np.maximum(1.0, np.abs(j))
        assert np.max(np.abs(j - fd) / scale) < 1e-5


def test_base_clearance_excludes_points_near_the_motors(params, spec):
    d = spec.reference_design
    m = cons.evaluate(params, (d.l0, d.l1, d.l2, d.camera), np.array(-0.0625), np.array(0.05))
    assert min(m["reach"][2:]) < 0
    p2 = replace(params, base_clearance=0.01)
    m2 = cons.evaluate(p2, (d.l0, d.l1, d.l2, d.camera), np.array(-0.0625), np.array(0.05))
    assert min(m2["reach"][2:]) > 0
