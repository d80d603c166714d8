"""The Pyomo model is the CasADi model: replayed instruction by instruction."""
import shutil

import casadi as ca
import numpy as np
import pyomo.environ as pyo
import pytest

from robecolo_nlp.errors import SolveError
from robecolo_nlp.lengths.nlp import build, design_to_z, sample_offsets
from robecolo_nlp.lengths.pyomo_model import build_model
from robecolo_nlp.solvers.pyomo_nl import resolve_nl_solver
from robecolo_nlp.solvers.pyomo_translate import SXToPyomo


def _branchy_function():
    x = ca.SX.sym("x", 2)
    a, b = x[0], x[1]
    out = ca.vertcat(ca.fmin(a * b, ca.sin(b)), ca.fmax(a, b) ** 2,
                     ca.if_else(a < b, ca.exp(a), ca.cos(b)),
                     ca.if_else(a <= 0.5, a * a, -b), ca.fabs(a - b) + ca.sqrt(1 + b * b),
                     ca.logic_not(a < b) * (a + 2 * b))
    return ca.Function("branchy", [x], [out])


@pytest.mark.parametrize("branches", ["if", "frozen"])
@pytest.mark.parametrize("point", [(0.2, 0.9), (0.9, 0.2), (0.5, -1.0), (-2.0, 3.0)])
def test_branches_and_min_max_match_casadi(branches, point):
    f = _branchy_function()
    m = pyo.ConcreteModel()
    m.x = pyo.Var(range(2), initialize=dict(enumerate(point)))
    rows = SXToPyomo(f, m, share_threshold=1, branches=branches, sharing="variable").add(
        [[m.x[0], m.x[1]]])[0]
    expected = np.asarray(f(point)).ravel()
    assert [pyo.value(r) for r in rows] == pytest.approx(expected, rel=1e-14, abs=1e-14)
    if branches == "frozen":   # no if-then-else left for NL readers that refuse it
        assert "Expr_if" not in " ".join(str(r) for r in rows)


def _margins_via_nl(spec, params, z, offsets, sharing, tmp_path):
    problem = build(spec.length_problem, params, offsets)
    model = build_model(problem, z, share_threshold=6, branches="frozen", sharing=sharing)
    path = str(tmp_path / "lengths.nl")
    _, sid = model.write(path, io_options={"symbolic_solver_labels": False})
    smap = model.solutions.symbol_map[sid]
    builder = ca.NlpBuilder()
    builder.import_nl(path)
    g = ca.Function("g", [ca.vertcat(*builder.x)], [ca.vertcat(*builder.g)])
    # the NL writer moves constant terms of a constraint body into its bound
    values = np.asarray(g(builder.x_init)).ravel() - np.asarray(builder.g_lb)
    # margin rows, in NL order, back in the model's order
    row = {int(smap.byObject[id(c)][1:]): k for k, c in enumerate(model.margin.values())}
    nl_rows = np.array([values[r] for r in sorted(row, key=row.get)])
    direct = problem.point_function.map(len(offsets))(
        np.repeat(z[:9, None], len(offsets), axis=1), z[9] + offsets[:, 0], z[10] + offsets[:, 1])
    return nl_rows, np.asarray(direct).ravel(order="F")


@pytest.mark.parametrize("sharing", ["expression", "variable"])
def test_pyomo_model_written_as_nl_evaluates_to_the_casadi_margins(spec, params, sharing,
                                                                   tmp_path):
    z = np.r_[design_to_z(spec.reference_design), 0.0, 0.39]
    offsets = sample_offsets(0.8, 0.2, (3, 2))
    nl_rows, direct = _margins_via_nl(spec, params, z, offsets, sharing, tmp_path)
    np.testing.assert_allclose(nl_rows, direct, rtol=1e-9, atol=1e-9)


def test_shared_results_keep_the_model_linear_in_size(spec, params):
    z = np.r_[design_to_z(spec.reference_design), 0.0, 0.39]
    problem = build(spec.length_problem, params, sample_offsets(0.8, 0.2, (3, 2)))
    model = build_model(problem, z)
    # one sample point is 3 462 CasADi instructions; without sharing the
    # Pyomo trees grew exponentially (min/max name their arguments twice)
    assert 0 < model.n_auxiliary < 3462 * len(problem.offsets)
    assert len(model.margin) == problem.nlp["g"].shape[0]


@pytest.mark.skipif(shutil.which("ipopt") is not None, reason="an ipopt executable is on PATH")
def test_auto_falls_back_to_casadi_and_ipopt_plugin_explains_what_is_missing():
    assert resolve_nl_solver("auto") == "casadi"
    with pytest.raises(SolveError, match="executable on PATH"):
        resolve_nl_solver("ipopt")


def test_auto_prefers_an_ipopt_executable_on_path(monkeypatch):
    from robecolo_nlp.solvers import pyomo_nl

    monkeypatch.setattr(pyomo_nl.shutil, "which",
                        lambda name: "/opt/bin/ipopt" if name == "ipopt" else None)
    assert resolve_nl_solver("auto") == "ipopt"
    assert resolve_nl_solver("ipopt") == "ipopt"


def test_an_nl_file_casadi_cannot_read_is_a_solve_error(spec, params):
    from robecolo_nlp.solvers.config import SolverConfig
    from robecolo_nlp.solvers.drivers import make_driver

    problem = build(spec.length_problem, params, sample_offsets(0.8, 0.2, (2, 2)))
    z = np.r_[design_to_z(spec.reference_design), 0.0, 0.39]
    cfg = SolverConfig("pyomo", "casadi", ("lengths",), {"model": {"branches": "if"}}, "test")
    with pytest.raises(SolveError, match="could not read the NL file") as exc:
        make_driver(cfg, "lengths").solve(problem.as_problem(), z)
    assert exc.value.status == "nl_import_failed"
