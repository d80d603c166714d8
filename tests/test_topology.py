"""Coarse-mesh topology solves: regression values, constraints at the result,
the NLP's derivatives through the whole chain, solver files."""
import numpy as np
import pytest

from robecolo_nlp.solvers import load_solver_config
from robecolo_nlp.topology import (LinkDesignModel, Lengths, RobotData, TopologyNLP,
                                   WorkspaceGrid, solve_topology)
from robecolo_nlp.topology_api import result_dict, with_element_size

PAPER = Lengths(0.125, 0.28, 0.4, {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286, "y_max": 0.486})

# produced by this code at 4 mm (IPOPT L-BFGS, casadi 3.8.2, CHOLMOD); the
# optimum is flat, so the tolerances are those of the stopping rule
REGRESSION = {2.0: 0.005943, 3.0: 0.006035, 5.0: 0.006169}


@pytest.fixture(scope="module")
def coarse(spec):
    s = with_element_size(spec, 0.004)
    return s, LinkDesignModel(s, PAPER.l1)


@pytest.fixture(scope="module")
def solved(coarse):
    s, model = coarse
    cfg = load_solver_config("solvers_config/ipopt.toml")
    return {k: solve_topology(s, PAPER, k, cfg, model=model, log=lambda *a: None)
            for k in (2.0, 3.0, 5.0)}


def test_coarse_solve_regression(solved):
    for k, ref in REGRESSION.items():
        assert solved[k].zz1 == pytest.approx(ref, rel=0.02), k


def test_zz1r_increases_with_k(solved):
    z = [solved[k].zz1R for k in (2.0, 3.0, 5.0)]
    assert z[0] < z[1] < z[2]


def test_constraints_hold_on_the_whole_grid_at_the_returned_design(solved, coarse, spec):
    s, model = coarse
    robot = RobotData.from_spec(s, PAPER)
    # an independent, finer grid than the one the solve verified on
    grid = WorkspaceGrid.build(PAPER, (81, 21), robot.working_mode, robot.mirrored)
    for k, res in solved.items():
        assert res.verification["satisfied"]
        c = (res.compliance_unit[0, 0], res.compliance_unit[0, 1], res.compliance_unit[1, 1])
        ud = robot.ud_grid(grid, c, k)
        assert ud.max() <= spec.requirements.u_max_m * (1 + 1e-3)
        assert ud.max() >= 0.97 * spec.requirements.u_max_m  # the limit is active


def test_result_json_has_the_promised_keys(solved, coarse):
    s, model = coarse
    data = result_dict(s, PAPER, solved[3.0], model)
    for key in ("k", "n_elements", "zz1R_kgm2", "critical_configurations", "verification",
                "discreteness", "solver", "link_compliance", "distal_link", "material",
                "lengths", "working_mode", "workspace_rectangle", "proximal_2_mirrored"):
        assert key in data
    for key in ("backend", "plugin", "status", "success", "iterations", "wall_s"):
        assert key in data["solver"]
    assert np.array(data["link_compliance"]["matrix"]).shape == (3, 3)
    assert data["verification"]["grid_points"] >= 41 * 11


def test_nlp_gradients_through_filter_simp_fe_and_moments(coarse, rng):
    from dataclasses import replace

    s, _ = coarse
    # SuperLU: accurate enough for central differences (CHOLMOD's supernodal
    # factor has no iterative refinement)
    s = replace(s, topology=replace(s.topology, linear_solver="superlu"))
    model = LinkDesignModel(s, PAPER.l1)
    robot = RobotData.from_spec(s, PAPER)
    grid = WorkspaceGrid.build(PAPER, (41, 11), robot.working_mode, robot.mirrored)
    nlp = TopologyNLP(model, robot, grid, [(0, 0), (440, 1)], 3.0, 3.0, 0.0, 1.0, 1.0, 0.0)
    x = rng.uniform(0.3, 0.9, model.n_design)
    g, dg = nlp.constraints(x)
    h = 1e-3  # the response is smooth; a larger step keeps solver round-off out
    for i in rng.choice(model.n_design, 6, replace=False):
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        fd = (nlp.constraints(xp)[0] - nlp.constraints(xm)[0]) / (2 * h)
        np.testing.assert_allclose(dg[:, i], fd, rtol=1e-4, atol=1e-9 * np.abs(dg).max())
    # the objective is linear: its gradient is exact by construction
    np.testing.assert_allclose(nlp.objective(x + 0.01) - nlp.objective(x), 0.01 * nlp.df.sum(),
                               rtol=1e-9)


def test_mma_reaches_the_ipopt_design(coarse, solved):
    s, model = coarse
    res = solve_topology(s, PAPER, 3.0, load_solver_config("solvers_config/mma.toml"),
                         model=model, log=lambda *a: None)
    assert res.verification["satisfied"]
    assert res.zz1 == pytest.approx(solved[3.0].zz1, rel=0.02)


def test_thresholded_link_is_reanalysed(solved, coarse):
    from robecolo_nlp.manufacture import manufacturable_level, reanalyse, threshold

    s, model = coarse
    res = solved[3.0]
    level, rep = manufacturable_level(s, PAPER, model, res.rho_physical, 3.0)
    assert rep["holds"] and rep["margin_m"] >= 0 and rep["threshold"] == level
    # all-void except the rings cannot carry the load: the re-analysis says so
    ring_only = reanalyse(s, PAPER, model, threshold(np.where(model.passive, 1.0, 0.0)), 3.0)
    assert not ring_only["holds"]
