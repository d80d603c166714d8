"""Coarse-mesh topology solves (``topology/solve.py``): regression values, the constraints on
the whole grid at the result, the result's values, the cold solve, the continuation on design
cells, a failed solve, the warm multipliers."""
import numpy as np
import pytest

from robecolo_nlp.solvers.config import load_solver_config
from robecolo_nlp.topology.design import beta_stages
from robecolo_nlp.topology.inputs import TopologyInputs
from robecolo_nlp.topology.robot import WorkspaceGrid
from robecolo_nlp.topology.solve import solve_topology

# produced by this code at 4 mm (the in-plane and the vertical requirement on the cut design,
# the blueprint less 0.2 mm; 9.4 mm features held by the geometric rows from beta 16; the
# filter seeing the outside as void, beta 1, 2, 4, 8, 16, 32 (the 1 mm continuation capped
# at 4 mm), every stage from beta 2 started feasible, IPOPT with full steps and the adaptive
# MMA-curvature Hessian (the default solver file), CHOLMOD; NLopt's MMA on the same spec:
# 0.007381, 0.007365, 0.007666); cold starts at 4 mm land in different local optima, so the
# tolerances are those of the stopping rule
REGRESSION = {2.0: 0.007167, 3.0: 0.007177, 5.0: 0.007379}


def test_coarse_solve_regression(solved):
    for k, ref in REGRESSION.items():
        assert solved[k].zz1_kgm2 == pytest.approx(ref, rel=0.02), k


def test_constraints_hold_on_the_whole_grid_at_the_returned_design(solved, coarse, spec, PAPER):
    s, model = coarse
    robot = TopologyInputs.of(s).robot_data(PAPER, vertical=True)
    # an independent, finer grid than the one the solve verified on
    grid = WorkspaceGrid.build(PAPER, (81, 21), robot.working_mode, robot.mirrored)
    for k, res in solved.items():
        assert res.verification["satisfied"] and res.verification["vertical"]["satisfied"]
        beta = res.simp["beta_final"]
        c, _, _ = model.compliance(res.rho[model.active], 3.0, beta, sensitivities=False,
                                   plate=True, design=res.verification["design"])
        # the compliance written is the in-plane part of the same design's
        np.testing.assert_allclose(c[:3] / s.material.E_mean_Pa, res.link_compliance[
            [0, 0, 1], [0, 1, 1]], rtol=1e-12)
        use = robot.ud_grid(grid, c, k).max(axis=1) / robot.limits    # in-plane f1, f2, fz
        # every requirement holds: the constraint margin (2e-3) covers the grid's refinement
        assert use.max() <= 1.0 + 1e-3, use
        # and a stiffness requirement binds, or the length scale does: at 4 mm the member
        # size is raised to 9.4 mm (2.35 elements), which leaves the stiffness rows at
        # 0.76-0.85 of their limits (measured, k = 2, 3, 5)
        assert use.max() >= 0.9 or (use.max() >= 0.6 and
                                     "member_size" in res.extra["part"]["binding"]), use


def test_result_values_follow_from_the_spec(solved, coarse, PAPER):
    s, model = coarse
    data = solved[3.0].to_dict()
    # m2 l1^2 of a solid 80 mm beech leg: 720 kg/m^3 * pi 0.04^2 m^2 * 0.4 m * 0.28^2 m^2
    assert data["m2_l1_sq_kgm2"] == pytest.approx(720 * np.pi * 0.04 ** 2 * 0.4 * 0.28 ** 2,
                                                  rel=1e-12)
    rt = solved[3.0].rho_physical
    assert data["link_mass_kg"] == pytest.approx(720 * 0.05 * 0.004 ** 2 * rt.sum(), rel=1e-12)
    assert data["simp"]["beta_final"] == beta_stages(s.topology)[-1]
    assert data["verification"]["grid_points"] == 41 * 11
    assert data["loads_N"] == [[20.0, 0.0, 0.0], [0.0, 20.0, 0.0]]


def test_ipopt_cold_solve_converges_feasible(coarse, PAPER):
    """IPOPT (ipopt.toml, the lifted formulation, the filter limit and the primal warm
    start of docs/MODEL.md section 10): the cold k = 3 solve at 4 mm converges to a
    design and a part satisfied on the whole grid, near MMA's inertia."""
    s, model = coarse
    res = solve_topology(s, PAPER, 3.0, load_solver_config("ipopt.toml"), model=model,
                         log=lambda *a: None)
    assert res.solver["converged"], res.solver["status"]
    assert res.verification["satisfied"] and res.extra["part"]["satisfied"]
    assert res.history[-1]["max_g"] <= s.topology.constraint_margin
    # the filter limit kept every stage near feasible: no stage ended far infeasible
    assert max(h["max_g"] for h in res.history) < 0.05, [h["max_g"] for h in res.history]
    # measured with the void filter boundary: 0.009267 against MMA's cold 0.008571 (+8 %; MMA
    # with the looser dual tolerance: 0.008643);
    # with the renormalised filter IPOPT was within 5 % of MMA
    assert res.zz1_kgm2 <= 1.10 * REGRESSION[3.0]
    assert res.solver["options_sent"]["ipopt"]["theta_max_fact"] == pytest.approx(
        s.topology.constraint_margin * model.n_design)
    assert res.solver["options_sent"]["ipopt"]["min_refinement_steps"] == 0
    # one FE solve an iteration: each stage after the first starts on a point its
    # feasible start evaluated (inside IPOPT's unmoved box), the first on the point its q*
    # was chosen at
    first, *later = res.history
    assert first["fe_solves"] == first["iterations"] + 1   # its start and one an iteration
    for h in later:
        if len(h["solver_calls"]) == 1:
            # at most one more: IPOPT's last x clipped into [0, 1] (its bounds are relaxed by
            # 1e-8), a point the solver itself never evaluated
            assert h["iterations"] + h["start_fe_solves"] <= h["fe_solves"] <= \
                h["iterations"] + h["start_fe_solves"] + 1, h
    # the factorisations: the one q* was chosen at (the design model keeps it for the first
    # stage's start, which the first stage's fe_solves counts too) and the stages'; the final
    # 3 x 3 compliance of the result reuses the last point's factor (its back-solves only)
    assert res.solver["factorisations"] == sum(h["fe_solves"] for h in res.history)
    assert res.solver["profile"]["fe_factor_reuses"] == 1


def test_continuation_on_design_cells_then_one_variable_per_element(coarse, PAPER):
    """``topology.filter_radius_per_design_cell`` = 1.2 at 4 mm: 2 x 2 cells in every
    continuation stage, one variable per element in the last; the result, its warm start
    and a warm-started further k (from beta = 16: a stage on cells again) are on elements,
    converged and verified."""
    from dataclasses import replace

    s, model = coarse
    s = replace(s, topology=replace(s.topology, filter_radius_per_design_cell=1.2,
                                    warm_start_beta=16.0))
    cfg = load_solver_config("ipopt.toml")
    cold = solve_topology(s, PAPER, 3.0, cfg, model=model, log=lambda *a: None)
    cells = [h["design_cell_elements"] for h in cold.history]
    assert cells[:-1] == [2] * (len(cells) - 1) and cells[-1] == 1
    assert cold.history[0]["n_design"] < cold.history[-1]["n_design"] == model.active.size
    assert cold.solver["converged"], cold.solver["status"]
    assert cold.verification["satisfied"] and cold.extra["part"]["satisfied"]
    assert cold.mesh["n_design_variables"] == model.active.size == model.n_design
    assert cold.warm_start["x"].shape == (model.active.size,) and cold.warm_start["beta"] == 16
    warm = solve_topology(s, PAPER, 4.0, cfg, model=model, log=lambda *a: None,
                          warm=cold.warm_start)
    assert [h["beta"] for h in warm.history][:2] == [16.0, 32.0]
    assert [h["design_cell_elements"] for h in warm.history][:2] == [2, 1]
    assert warm.solver["converged"] and warm.verification["satisfied"]


def test_a_failed_solve_leaves_the_shared_model_on_elements(coarse, PAPER, monkeypatch):
    """A solve that stops mid-continuation (here: its feasible start raises at beta = 4,
    a stage on cells) leaves a passed-in model with one design variable per element."""
    from dataclasses import replace

    from robecolo_nlp.topology import solve as solve_module

    s, model = coarse
    s = replace(s, topology=replace(s.topology, filter_radius_per_design_cell=1.2))

    def failing(nlp, x, g_scale, upper=None):
        if nlp.beta >= 4:
            assert model.n_design < model.active.size   # on cells here
            raise RuntimeError("stop")
        return x, 0.0

    monkeypatch.setattr(solve_module, "feasible_start", failing)
    with pytest.raises(RuntimeError, match="stop"):
        solve_topology(s, PAPER, 3.0, load_solver_config("ipopt.toml"), model=model,
                       log=lambda *a: None)
    assert model.n_design == model.active.size


def test_warm_multipliers_of_other_design_variables_are_dropped():
    from robecolo_nlp.topology.solve import _warm_multipliers

    lam = {"lam_x0": np.zeros(10), "lam_g0": np.array([1.0, 2.0]), "critical": [(0, 0), (5, 1)]}
    assert _warm_multipliers(lam, [(5, 1), (7, 0)], 12) is None
    kept = _warm_multipliers(lam, [(5, 1), (7, 0)], 10)
    np.testing.assert_array_equal(kept["lam_g0"], [2.0, 0.0])
