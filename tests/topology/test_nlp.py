"""The topology NLP (``topology/nlp.py``): its derivatives through the whole chain (filter,
projection, SIMP, FE, plate adjoint, moments) against finite differences, the lifted problem
against the direct one, the adaptive asymptotes."""
import numpy as np
import pytest

from robecolo_nlp.topology.nlp import TopologyNLP
from robecolo_nlp.topology.inputs import TopologyInputs
from robecolo_nlp.topology.robot import WorkspaceGrid
from robecolo_nlp.topology.targets import KTarget
from ..finite_differences import best_relative_error, unit


def mma_curvature_by_differences(slope, s):
    """d2/dx2 at x0 of MMA's approximation p / (U - x) + q / (x - L) of a function of slope
    ``slope`` (Svanberg 1987: p = s^2 max(slope, 0), q = s^2 max(-slope, 0), U - x0 = x0 - L
    = s), by central differences with the step 1e-4 s: truncation (eps / s)^2 = 1e-8 and
    round-off 1e-16 / 1e-8 = 1e-8 relative, hence the tests' 1e-7.  Svanberg's p and q, not
    the closed form 2 |slope| / s that the code evaluates."""
    slope, s = np.asarray(slope, float), np.broadcast_to(np.asarray(s, float), np.shape(slope))
    p, q = s * s * np.maximum(slope, 0.0), s * s * np.maximum(-slope, 0.0)

    def approx(t):                # t = x - x0
        return p / (s - t) + q / (s + t)

    eps = 1e-4 * s
    return (approx(eps) - 2.0 * approx(0.0) + approx(-eps)) / (eps * eps)


@pytest.mark.slow
@pytest.mark.parametrize("design", ["eroded", "cut"])
def test_vertical_rows_gradients_through_the_plate_adjoint(coarse, rng, PAPER, design):
    """The vertical requirement's rows (load fz) and the in-plane rows together, with the
    plate's six compliance numbers after the in-plane three, against central differences
    (the error model of tests/finite_differences.py), on the eroded and the cut design."""
    from dataclasses import replace

    s, _ = coarse
    s = replace(s, topology=replace(s.topology, linear_solver="superlu", rho_min=1e-3,
                                    constraint_design=design))
    model = TopologyInputs.of(s).link_model(PAPER.l1)
    robot = TopologyInputs.of(s).robot_data(PAPER, vertical=True)
    grid = WorkspaceGrid.build(PAPER, (41, 11), robot.working_mode, robot.mirrored)
    critical = [(0, 0), (440, 1), (0, 2), (225, 2)]
    nlp = TopologyNLP(model, robot, grid, critical, KTarget(3.0), 3.0, 8.0, 0.0, 1.0, 1.0,
                      0.0)
    x = rng.uniform(0.3, 0.9, model.n_design)
    g, dg = nlp.constraints(x)
    c, dc, _ = model.compliance(x, 3.0, 8.0, plate=True)
    assert c.shape == (9,) and dc.shape == (9, model.n_design) and g.shape == (4,)
    # the vertical rows read only the plate's numbers, the in-plane rows only the first three
    _, dg_dc = nlp.G(c)
    assert np.all(dg_dc[:2, 3:] == 0) and np.all(dg_dc[2:, :3] == 0)
    assert np.all(np.abs(dg_dc[2:, 3:]).max(axis=1) > 0)
    # the same floor as the in-plane test above (the FE compliances' round-off): along
    # random directions the best estimate is ~1e-7-1e-6 off, a wrong derivative O(1)
    for _ in range(3):
        v = rng.standard_normal(x.size)
        assert best_relative_error(lambda z: nlp.constraints(z)[0], x, v, dg @ v) < 1e-4
        assert best_relative_error(lambda z: model.compliance(z, 3.0, 8.0, plate=True)[0][3:],
                                   x, v,
                                   dc[3:] @ v) < 1e-4


@pytest.mark.parametrize("cells", [1, 2])
def test_nlp_gradients_through_filter_projection_simp_fe_and_moments(coarse, rng, PAPER, cells):
    """g (eroded design) and f (dilated design) against central differences at beta = 8,
    with one design variable per element and on the continuation stages' 2 x 2 cells."""
    from dataclasses import replace

    s, _ = coarse
    # SuperLU: accurate enough for central differences (CHOLMOD's supernodal
    # factor has no iterative refinement)
    # factor), and rho_min = 1e-3 keeps the stiffness matrix well conditioned
    s = replace(s, topology=replace(s.topology, linear_solver="superlu", rho_min=1e-3))
    model = TopologyInputs.of(s).link_model(PAPER.l1)
    model.use_design_cells(cells)
    robot = TopologyInputs.of(s).robot_data(PAPER)
    grid = WorkspaceGrid.build(PAPER, (41, 11), robot.working_mode, robot.mirrored)
    nlp = TopologyNLP(model, robot, grid, [(0, 0), (440, 1)], KTarget(3.0), 3.0, 8.0, 0.0, 1.0, 1.0,
                      0.0)
    x = rng.uniform(0.3, 0.9, model.n_design)
    g, dg = nlp.constraints(x)
    f, df = nlp.objective(x)
    # Elements whose g-derivative is below 1e-3 of the largest are left out: g is a nearly
    # cancelling combination of the three compliances there (measured: an element at
    # 1e-10 of the largest, whose compliance derivatives are ordinary), so its central
    # differences measure the round-off of g, amplified ~1e10, not the derivative
    significant = np.nonzero(np.abs(dg).max(axis=0) >= 1e-3 * np.abs(dg).max())[0]
    # Each check takes the best of 12 steps and their Richardson pairs
    # (tests/finite_differences.py).  The floor is the round-off of the FE compliance
    # (measured here ~3e-8 relative with rho_min = 1e-3): along one element it leaves the
    # best estimate 1e-6-6e-5 off, along a random direction of all variables 1e-7-1e-6.
    # A wrong derivative (a term, a sign or a factor missing) is off by O(1): the
    # tolerances leave 20-100x to another machine's rounding.
    for _ in range(3):
        v = rng.standard_normal(x.size)
        assert best_relative_error(lambda z: nlp.constraints(z)[0], x, v, dg @ v) < 1e-4
        assert best_relative_error(lambda z: nlp.objective(z)[0], x, v, df @ v) < 1e-7
    for i in rng.choice(significant, 6, replace=False):
        scale = max(np.abs(dg[:, i]).max(), 1e-3 * np.abs(dg).max())
        assert best_relative_error(lambda z: nlp.constraints(z)[0], x, unit(x.size, i),
                                   dg[:, i], scale) < 1e-3
        assert best_relative_error(lambda z: nlp.objective(z)[0], x, unit(x.size, i),
                                   df[i]) < 1e-6
    _, dc, _ = model.compliance(x, 3.0, 8.0)
    for _ in range(2):
        v = rng.standard_normal(x.size)
        assert best_relative_error(lambda z: model.compliance(z, 3.0, 8.0)[0], x, v,
                                   dc @ v) < 1e-4
    # as for g: variables whose compliance derivatives are far below the largest measure
    # the solver's round-off of c (measured: a 2 x 2 cell at 1e-7 of the largest)
    sensitive = np.nonzero(np.abs(dc).max(axis=0) >= 1e-3 * np.abs(dc).max())[0]
    for i in rng.choice(sensitive, 4, replace=False):
        assert best_relative_error(lambda z: model.compliance(z, 3.0, 8.0)[0], x,
                                   unit(x.size, i), dc[:, i]) < 1e-3
    # the diagonal Hessian: the curvature of MMA's approximation of each function, weighted
    # by its multiplier (the objective's factor 2 here)
    lam = np.array([0.3, 1.7])
    hd = nlp.hessian_diagonal(x, 2.0, lam)
    s = nlp.asymptote
    expect = mma_curvature_by_differences(2.0 * df, s) + sum(
        li * mma_curvature_by_differences(row, s) for li, row in zip(lam, dg))
    np.testing.assert_allclose(hd, expect, rtol=1e-7, atol=1e-7 * hd.max())
    assert np.all(hd > 0)


def test_lifted_problem_is_the_direct_one(coarse, rng, PAPER):
    """The lifted CasADi form (x, s = c / c_ref): its rows at s = C(x) / c_ref are the
    direct rows, the chain dG/ds dC/dx is the direct Jacobian, dG/ds and the s-block of
    the Hessian agree with central differences, and the KKT sees 3 dense rows."""
    import casadi as ca

    from robecolo_nlp.topology.nlp import LiftedCompliance

    s, model = coarse
    robot = TopologyInputs.of(s).robot_data(PAPER)
    grid = WorkspaceGrid.build(PAPER, (41, 11), robot.working_mode, robot.mirrored)
    critical = [(0, 0), (440, 1), (200, 0), (220, 1)]
    nlp = TopologyNLP(model, robot, grid, critical, KTarget(3.0), 3.0, 8.0, 0.0, 1.0,
                      float(model.n_design), 0.0)
    lifted = LiftedCompliance(nlp)
    problem = lifted.problem()
    x = rng.uniform(0.3, 0.9, model.n_design)
    z = problem.lift.start(x)
    n, m = model.n_design, len(critical)
    assert z.shape == (n + 3,) and np.max(np.abs(z[n:])) == pytest.approx(1.0)
    zs, g = problem.casadi["x"], problem.casadi["g"]
    fun = ca.Function("g", [zs], [g, ca.jacobian(g, zs)])
    gv, jac = fun(z)
    gv, jac = np.asarray(gv).ravel(), jac.sparse()
    # structure: 3 rows dense in x (and -w I in s), the m target rows in s alone
    assert jac.nnz == 3 * n + 3 + 3 * m
    np.testing.assert_allclose(gv[:3], 0.0, atol=1e-9 * lifted.w)
    g_direct, dg_direct = nlp.constraints(x)
    np.testing.assert_allclose(gv[3:], g_direct, rtol=1e-12)
    J = jac.toarray()
    chain = J[3:, n:] @ J[:3, :n] / lifted.w
    np.testing.assert_allclose(chain, dg_direct, rtol=1e-9, atol=1e-12 * np.abs(dg_direct).max())
    h = 1e-6
    for k in range(3):
        e = np.zeros(n + 3)
        e[n + k] = h
        fd = (np.asarray(fun(z + e)[0]).ravel() - np.asarray(fun(z - e)[0]).ravel()) / (2 * h)
        np.testing.assert_allclose(J[:, n + k], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    lam = np.array([0.3, 1.2, 0.5, 0.8])
    Hs = lifted.s_hessian(z[n:], lam)
    fd = np.empty((3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1e-4
        fd[:, k] = lam @ (lifted.G(z[n:] + e)[1] - lifted.G(z[n:] - e)[1]) / 2e-4
    fd = 0.5 * (fd + fd.T)
    w, v = np.linalg.eigh(fd)
    # forward differences in s_hessian: O(h) = 1e-5 relative
    np.testing.assert_allclose(Hs, (v * np.maximum(w, 0)) @ v.T, rtol=1e-4,
                               atol=1e-5 * np.abs(fd).max())
    assert np.all(np.linalg.eigvalsh(Hs) >= -1e-9 * np.abs(Hs).max())
    # the x-block: MMA's curvature of f and of the three equality rows with |nu_k|
    nu = np.array([0.1, -0.2, 0.3])
    hv = lifted.hessian(z, 2.0, np.concatenate([nu, lam]))
    f, df = nlp.objective(x)
    expect = mma_curvature_by_differences(2.0 * df, nlp.asymptote) + sum(
        abs(nk) * mma_curvature_by_differences(row, nlp.asymptote)
        for nk, row in zip(nu, J[:3, :n]))
    np.testing.assert_allclose(hv[:n], expect, rtol=1e-7, atol=1e-7 * expect.max())
    assert hv.size == problem.casadi_options["hess_lag"].sparsity_out(0).nnz() == n + 6


def test_adaptive_asymptotes_follow_mma_rule():
    """topology.hessian = "adaptive": s_j x 0.7 where x_j reversed, x 1.2 (up to the first
    distance) where it kept its direction, unchanged where it did not move; the curvature
    2 |d| / s follows."""
    nlp = TopologyNLP.__new__(TopologyNLP)
    nlp.adaptive, nlp.asymptote, nlp._asymptotes, nlp._iterates = True, 0.5, None, []
    # x_0 reverses, reverses, then keeps its direction twice; x_1 keeps it (at the upper
    # clip 0.5 from the start); x_2 never moves
    for x in ([0.5, 0.5, 0.5], [0.6, 0.6, 0.5], [0.5, 0.7, 0.5], [0.6, 0.8, 0.5],
              [0.7, 0.9, 0.5], [0.8, 0.95, 0.5]):
        nlp.track_asymptotes(np.array(x))
    nlp.track_asymptotes(np.array([0.8, 0.95, 0.5]))     # the same iterate again: no update
    np.testing.assert_allclose(nlp._asymptotes, [0.5 * 0.7 * 0.7 * 1.2 * 1.2, 0.5, 0.5])
    nlp._df = np.array([1.0, -2.0, 0.0])
    h = nlp.mma_curvature(1.0, np.zeros(0), None)
    np.testing.assert_allclose(h, mma_curvature_by_differences(nlp._df, nlp._asymptotes),
                               rtol=1e-7, atol=1e-9)
