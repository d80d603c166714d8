"""The scripting API: each problem in one call, typed results out.

Example::

    import robecolo_nlp as rn
    spec = rn.load_spec()                                   # the shipped problem
    paper = rn.check_lengths(spec)                          # the paper's design, judged
    lengths = rn.solve_lengths(spec, "ipopt.toml")          # a LengthsResult
    topo = rn.solve_topology(spec, lengths, k=3, element_size=0.004)   # a TopologyResult
    tighter = rn.solve_topology(spec, lengths, k=4, element_size=0.004, warm_start=topo)
    sweep = rn.sweep(spec, lengths, k_values=[2, 3], element_size=0.004,
                     runner="processes")                   # [TopologyResult, ...]
    mc = rn.montecarlo(topo, samples=20_000)                # the checker's report
    summary = rn.run_cascade(spec, "results", quick=True)   # the whole cascade, files out

Solver settings are a shipped name (``"ipopt.toml"``), a path to a TOML file, a dict
of the same tables (``{"solver": {"backend": "casadi", "plugin": "ipopt"}, "options":
{"ipopt": {"tol": 1e-6}}}``) or
a ``SolverConfig`` (``rn.solver_config(...)``).  Runners are ``"serial"``,
``"processes"``, ``"dask"`` or an object with ``map(function, items)``.
"""
from __future__ import annotations

from ..checks.montecarlo import RobotDescription, run_montecarlo
from ..lengths import constraints as cons
from ..lengths.report import check_design
from ..progress import info
from ..lengths.result import LengthsResult
from ..lengths.solve import solve_lengths as _solve_lengths
from ..model.stiffness import ReliabilityModel
from ..errors import SpecError
from ..solvers.config import (DEFAULT_SOLVER, DEFAULT_TOPOLOGY_SOLVER, SolverConfig,
                              load_solver_config, parse_solver_config, validate_options)
from ..topology.inputs import TopologyInputs, with_element_size
from ..topology.result import TopologyResult
from ..topology.sweep import solve_k_values
from ..topology.solve import solve_topology as _solve_topology
from ..topology.sweep import final_design
from ..topology.targets import KTarget
from . import cascade as _cascade
from .inputs import lengths_of, topology_lengths
from .runner import make_runner, solve_k_independently


def solver_config(settings=DEFAULT_SOLVER) -> SolverConfig:
    """Solver settings from a shipped name, a TOML path, a dict of the file's tables, or a
    ``SolverConfig`` (returned as it is); validated as a solver file is."""
    if isinstance(settings, SolverConfig):
        return settings
    if isinstance(settings, dict):
        cfg = parse_solver_config(settings, "solver settings (dict)")
        validate_options(cfg)
        return cfg
    return load_solver_config(settings)


def _runner(runner):
    """(runner, whether this call made it and so closes it)."""
    if runner is None or hasattr(runner, "map"):
        return runner, False
    if isinstance(runner, str):
        return make_runner(runner), True
    raise SpecError(f"runner: {runner!r} is not allowed; choose 'serial', 'processes', "
                    f"'dask' or an object with map(function, items)")


def _lengths(spec, lengths):
    """A LengthsResult, topology ``Lengths``, "paper", or a path to a lengths JSON."""
    if isinstance(lengths, LengthsResult):
        return lengths_of(lengths, "api")
    if hasattr(lengths, "rectangle") and hasattr(lengths, "l1"):
        return lengths
    return topology_lengths(spec, str(lengths))


def _target(inputs, k, p_fail):
    if p_fail is not None:
        if k is not None:
            raise SpecError("solve_topology: give k or p_fail, not both")
        return inputs.target(p_fail, "probability")
    return KTarget(3.0 if k is None else k)


def _reference_design(spec, what):
    if spec.reference_design is None:
        raise SpecError(f"{what}: the spec has no reference_design (a [reference_design] "
                        f"table: l0, l1, l2 and [reference_design.camera])")
    return spec.reference_design


def check_lengths(spec, design=None, step=None) -> LengthsResult:
    """Judge a link-length design (default: the spec's reference design)."""
    return check_design(spec, design or _reference_design(spec, "check_lengths"), step=step)


def solve_lengths(spec, solver=DEFAULT_SOLVER, log=info) -> LengthsResult:
    """Solve problem 1 (multi-start from the reference design, exchange, judge); ``solver``
    as for every problem (a name, a path, a dict or a ``SolverConfig``)."""
    _reference_design(spec, "solve_lengths")
    return _solve_lengths(spec, cons.ModelParameters.from_spec(spec), solver_config(solver),
                          log=log)


def solve_topology(spec, lengths, k=None, solver=DEFAULT_TOPOLOGY_SOLVER,
                   element_size=None, log=info, *, p_fail=None,
                   warm_start: TopologyResult | None = None) -> TopologyResult:
    """Solve problem 2 for one reliability target: ``k`` (the paper's eq. 10; 3 when
    neither is given) or ``p_fail`` (a failure probability), on the lengths and verified
    rectangle of ``lengths`` (a LengthsResult, a solve-lengths JSON path, or "paper").

    ``warm_start``: a previous result (solved or loaded) on the same link mesh; the solve
    reruns the final stages from its design and critical configurations."""
    if element_size is not None:
        spec = with_element_size(spec, element_size)
    tl = _lengths(spec, lengths)
    problem = TopologyInputs.of(spec)
    model = problem.link_model(tl.l1)
    warm = None
    if warm_start is not None:
        if warm_start.rho is None or warm_start.warm_start is None:
            raise SpecError("warm_start: the result has no design arrays (its NPZ); load it "
                            "with TopologyResult.load")
        if warm_start.mesh.get("n_elements") != model.n:
            raise SpecError(f"warm_start: its mesh has {warm_start.mesh.get('n_elements')} "
                            f"elements, this link model {model.n}; same lengths and element "
                            f"size needed")
        warm = final_design(warm_start, model)
    return _solve_topology(problem, tl, _target(problem, k, p_fail), solver_config(solver),
                           model=model, log=log, warm=warm)


def sweep(spec, lengths, k_values=None, solver=DEFAULT_TOPOLOGY_SOLVER, element_size=None,
          log=info, *, p_fail_values=None, runner=None) -> list[TopologyResult]:
    """Problem 2 for several targets: ``k_values`` (default: the spec's) or
    ``p_fail_values`` (solved from the loosest to the tightest).

    Without ``runner`` one warm-started sweep on one link model (zz1R non-decreasing in
    the strictness of the target, ``topology.monotone_k``); with one (a name or an object
    with ``map``) independent cold solves sent through it, then the monotone pass."""
    if element_size is not None:
        spec = with_element_size(spec, element_size)
    if k_values is not None and p_fail_values is not None:
        raise SpecError("sweep: give k_values or p_fail_values, not both")
    problem = TopologyInputs.of(spec)
    targets = problem.targets(k_values, p_fail_values)
    tl = _lengths(spec, lengths)
    cfg = solver_config(solver)
    run, made_here = _runner(runner)
    if run is None:
        _, results = solve_k_values(problem, tl, targets, cfg, log=log)
        return results
    try:
        return solve_k_independently(run, problem, tl, targets, cfg, log=log)
    finally:
        if made_here:   # a runner the caller passed stays open for the caller
            run.close()


def run_cascade(spec=None, out="results", quick=False, solver=DEFAULT_SOLVER, log=info, *,
                topology_solver=None, topology_lengths="optimised", samples=None,
                resume=False, runner=None) -> dict:
    """The whole cascade (what ``python -m robecolo_nlp run`` does): the reference design
    judged (if the spec has one), the link lengths, the topology sweep, the Monte Carlo
    check; files in ``out``, the summary returned.  ``spec``: a Spec, a TOML path, or None
    (the shipped problem).  ``solver`` and ``topology_solver`` are solver files (a shipped
    name or a path): the cascade records each input file's hash to resume from."""
    from ..spec import load_spec

    if spec is None or not hasattr(spec, "topology"):
        spec = load_spec(spec)
    run, made_here = _runner(runner)
    try:
        return _cascade.run(spec, out, quick=quick, solver_path=solver, log=log,
                            topology_solver_path=topology_solver,
                            topology_lengths=topology_lengths, samples=samples,
                            resume=resume, runner=run)
    finally:
        if made_here:
            run.close()


def montecarlo(topology_result: TopologyResult, samples=50_000, seed=0):
    """Monte Carlo check of a topology result; ``worst_deflection_samples_m`` holds
    every robot's worst deflection."""
    robot = RobotDescription.from_result(topology_result)
    rel = ReliabilityModel(robot.e_mean, robot.e_std, topology_result.moments)
    out = run_montecarlo(robot, samples, seed, reliability=rel)
    out["worst_deflection_samples_m"] = out.pop("_worst")
    return out
