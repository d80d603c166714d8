"""The link-length NLP as a Pyomo model, solved through an AMPL NL file.

The model is generated from the same CasADi functions as the CasADi path
(`lengths_problem.build`): the per-point margin function and the objective
are replayed on Pyomo variables by `pyomo_backend.SXToPyomo` — there is no
second copy of the kinematic or camera equations.  Shared intermediate
results become named Expressions (NL defined variables), so the NL solver
sees the same 11 variables and rows as the CasADi path (docs/MODEL.md §14).

NL solvers (``solver.plugin``):

* ``ipopt``   – an ``ipopt`` executable on PATH (AMPL interface);
* ``ripopt``  – the interior-point solver shipped in the ``pyomo-ripopt`` wheel;
* ``casadi``  – the NL file read back by ``casadi.NlpBuilder.import_nl`` and
  solved by the IPOPT inside casadi (works on any machine with the package
  index; CasADi's NL reader refuses if-then-else, so branches are frozen at the
  start point of each solve, see ``branches="frozen"``);
* ``auto``    – ``ipopt`` when it is on PATH, otherwise ``casadi``.
"""
from __future__ import annotations

import os
import re
import shutil
import tempfile
import time

import casadi as ca
import numpy as np

from .errors import SolveError

NL_SOLVERS = ("auto", "ipopt", "ripopt", "casadi")


def resolve_nl_solver(plugin):
    """The concrete NL solver behind ``plugin`` (``auto`` picks ipopt if on PATH)."""
    if plugin == "auto":
        return "ipopt" if shutil.which("ipopt") else "casadi"
    if plugin == "ipopt" and not shutil.which("ipopt"):
        raise SolveError("solver.plugin = 'ipopt' needs an 'ipopt' executable on PATH "
                         "(none found); use plugin = 'auto', 'casadi' or 'ripopt'")
    if plugin == "ripopt":
        try:
            import pyomo_ripopt  # noqa: F401  (registers SolverFactory('ripopt'))
        except ImportError:
            raise SolveError("solver.plugin = 'ripopt' needs the pyomo-ripopt package "
                             "(pip install pyomo-ripopt)") from None
    return plugin


def build_model(problem, z0, share_threshold=6, branches="if", sharing="expression"):
    """Pyomo ConcreteModel of a `lengths_problem.LengthNLP` (values set to ``z0``)."""
    import pyomo.environ as pyo

    from .pyomo_backend import SXToPyomo

    point_function = problem.point_function
    m = pyo.ConcreteModel(name="robecolo_lengths")
    n = len(z0)
    m.z = pyo.Var(range(n))
    for i in range(n):
        m.z[i].setlb(float(problem.lbx[i]))
        m.z[i].setub(float(problem.ubx[i]))
        m.z[i].set_value(float(np.clip(z0[i], problem.lbx[i], problem.ubx[i])))
    design = [m.z[i] for i in range(9)]
    m.points = pyo.Block()
    lifted = SXToPyomo(point_function, m.points, share_threshold, branches, sharing)
    m.margin = pyo.ConstraintList()
    for ox, oy in problem.offsets:
        rows = lifted.add([design, [m.z[9] + float(ox)], [m.z[10] + float(oy)]])[0]
        for row in rows:
            m.margin.add(row >= 0)
    m.objective_terms = pyo.Block()
    objective = SXToPyomo(problem.objective_function, m.objective_terms, share_threshold)
    m.objective = pyo.Objective(expr=objective.add([[m.z[i] for i in range(n)]])[0][0])
    m.n_auxiliary = lifted.n_aux + objective.n_aux
    return m


def _variable_order(model, symbol_map):
    """Column k of the NL file -> index of the model variable z[i] (writer reorders)."""
    order = {}
    for i in model.z:
        symbol = symbol_map.byObject.get(id(model.z[i]))
        if symbol is not None:
            order[int(symbol[1:])] = i
    return order


def _solve_with_casadi(model, options, workdir):
    """Write NL, read it back with casadi's NlpBuilder, solve with casadi's IPOPT."""
    path = os.path.join(workdir, "lengths.nl")
    _, smap_id = model.write(path, io_options={"symbolic_solver_labels": False})
    order = _variable_order(model, model.solutions.symbol_map[smap_id])
    builder = ca.NlpBuilder()
    try:
        builder.import_nl(path)
    except RuntimeError as exc:
        reason = [ln for ln in str(exc).splitlines() if ln.strip()][-1].strip()
        raise SolveError(f"pyomo/casadi: casadi could not read the NL file ({reason}); "
                         f"options.model.branches must be 'frozen' on this route",
                         status="nl_import_failed") from None
    # the NL file repeats constants and small sub-expressions; CSE shrinks
    # the graph by 3x (224 k -> 74 k instructions at 27 samples)
    nlp = {"x": ca.vertcat(*builder.x), "f": builder.f, "g": ca.cse(ca.vertcat(*builder.g))}
    opts = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}
    opts["ipopt"].update(options)
    solver = ca.nlpsol("lengths_nl", "ipopt", nlp, opts)
    res = solver(x0=builder.x_init, lbx=builder.x_lb, ubx=builder.x_ub,
                 lbg=builder.g_lb, ubg=builder.g_ub)
    stats = solver.stats()
    x = np.asarray(res["x"]).ravel()
    z = np.array([x[k] for k in sorted(order, key=order.get)])
    return z, str(stats["return_status"]), bool(stats["success"]), int(stats["iter_count"])


_ITERATIONS = re.compile(r"Number of Iterations\.*:\s*(\d+)")


def _solve_with_executable(model, name, options, workdir):
    """Pyomo's AMPL-interface plugin (ipopt on PATH, or the ripopt wheel)."""
    import pyomo.environ as pyo
    from pyomo.opt import TerminationCondition

    solver = pyo.SolverFactory(name)
    log = os.path.join(workdir, f"{name}.log")
    try:
        results = solver.solve(model, options=dict(options), logfile=log, tee=False,
                               load_solutions=False)
    except Exception as exc:  # the executable crashed or refused the NL file
        raise SolveError(f"pyomo/{name}: solver did not run: {exc}", status="error") from None
    term = results.solver.termination_condition
    success = term in (TerminationCondition.optimal, TerminationCondition.locallyOptimal)
    status = str(term)
    if len(results.solution):
        model.solutions.load_from(results)
    with open(log, errors="replace") as fh:
        found = _ITERATIONS.findall(fh.read())
    iterations = int(found[-1]) if found else -1
    z = np.array([pyo.value(model.z[i]) for i in model.z])
    return z, status, success, iterations


def solve(problem, solver_config, z0):
    """One solve of a LengthNLP through Pyomo; returns (z, status, success, iterations, info)."""
    options = dict(solver_config.options)
    model_options = dict(options.pop("model", {}))
    nl_options = dict(options.pop("solver", {}))
    name = resolve_nl_solver(solver_config.plugin)
    branches = model_options.get("branches", "frozen" if name == "casadi" else "if")
    t0 = time.perf_counter()
    sharing = model_options.get("sharing", "expression")
    model = build_model(problem, z0, model_options.get("share_threshold", 6), branches, sharing)
    built = time.perf_counter() - t0
    with tempfile.TemporaryDirectory(prefix="robecolo_pyomo_") as workdir:
        if name == "casadi":
            z, status, success, iterations = _solve_with_casadi(model, nl_options, workdir)
        else:
            z, status, success, iterations = _solve_with_executable(model, name, nl_options,
                                                                    workdir)
    info = {"nl_solver": name, "branches": branches, "sharing": sharing, "build_s": built,
            "shared_expressions": model.n_auxiliary}
    return z, status, success, iterations, info
