"""A coarse-sampling solve of the link-length problem against stored values.

Regression values were produced by this code (IPOPT L-BFGS, casadi 3.8.2) and
confirmed by the fine-grid judge; the optimum is a vertex of the geometry
(l0 at its bound, reach at the top corners, motor clearance at the bottom),
so it is insensitive to the solver's path.
"""
import pytest

from robecolo_nlp.lengths.judge import verify

REGRESSION = {"l0": 0.1, "l1": 0.221528, "l2": 0.320635, "footprint_m2": 0.0870613,
              "center_y": 0.19960}


def test_coarse_solve_matches_regression(lengths_coarse):
    r = lengths_coarse
    assert r.success
    assert r.design.l0 == pytest.approx(REGRESSION["l0"], abs=1e-6)
    assert r.design.l1 == pytest.approx(REGRESSION["l1"], abs=1e-3)
    assert r.design.l2 == pytest.approx(REGRESSION["l2"], abs=1e-3)
    assert r.footprint_m2 == pytest.approx(REGRESSION["footprint_m2"], rel=2e-3)
    assert r.nlp_rectangle_center[1] == pytest.approx(REGRESSION["center_y"], abs=2e-3)


def test_solution_is_confirmed_independently_and_beats_the_paper(lengths_coarse, spec, params):
    r = lengths_coarse
    req = spec.requirements
    d = r.design
    ver, _ = verify(params, (d.l0, d.l1, d.l2, d.camera), req.workspace_width_m,
                    req.workspace_height_m, step=0.002)
    assert ver["rectangle_fits"]
    assert ver["max_error_in_rectangle_m"] < req.max_position_error_m
    assert ver["min_sin_xi_in_rectangle"] >= req.sin_xi_min
    assert r.footprint_m2 < 0.137  # the paper's design under the same model


def test_exchange_added_samples_where_the_fine_grid_disagreed(lengths_coarse):
    h = lengths_coarse.history
    assert h[0]["fine_grid_violations"] > 0
    assert h[-1]["fine_grid_violations"] == 0
    assert lengths_coarse.nlp_samples > 10
