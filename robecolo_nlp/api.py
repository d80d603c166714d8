"""The scripting API: each stage in one call, plain dicts and arrays out.

    import robecolo_nlp as rn
    spec = rn.load_spec()                                   # problems/robecolo.toml
    report = rn.check_lengths(spec)                         # the paper's design, judged
    lengths = rn.solve_lengths(spec, "solvers_config/ipopt.toml")
    topo = rn.solve_topology(spec, lengths, k=3, element_size=0.004)
    mc = rn.montecarlo(spec, topo, samples=20_000)
"""
from __future__ import annotations

from .lengths_api import check_design, solve_design
from .montecarlo import RobotDescription, run_montecarlo
from .solvers import load_solver_config
from .stiffness import ReliabilityModel
from .topology import LinkDesignModel, Lengths
from .topology import solve_topology as _solve_topology
from .topology_api import result_dict, with_element_size


def check_lengths(spec, design=None, step=None):
    """Judge a link-length design (default: the spec's reference design)."""
    report, _, _ = check_design(spec, design or spec.reference_design, step=step)
    return report


def solve_lengths(spec, solver="solvers_config/ipopt.toml", log=print):
    """Solve problem 1; the returned dict has design, footprint_m2, solver, verification."""
    out, _, _ = solve_design(spec, load_solver_config(solver), log=log)
    return out


def solve_topology(spec, lengths, k=3.0, solver="solvers_config/ipopt.toml",
                   element_size=None, log=print):
    """Solve problem 2 for a lengths dict (a solve_lengths or check_lengths result)."""
    if element_size:
        spec = with_element_size(spec, element_size)
    d = lengths["design"]
    rect = lengths.get("rectangle") or lengths["verification"]["rectangle"]
    tl = Lengths(d["l0"], d["l1"], d["l2"], rect, "api")
    model = LinkDesignModel(spec, tl.l1)
    res = _solve_topology(spec, tl, k, load_solver_config(solver), model=model, log=log)
    out = result_dict(spec, tl, res, model)
    out["rho_physical"] = res.rho_physical
    return out


def montecarlo(spec, topology_result, samples=50_000, seed=0):
    """Monte Carlo check of a solve_topology result."""
    robot = RobotDescription.from_result(topology_result, spec)
    rel = ReliabilityModel(robot.e_mean, robot.e_std, topology_result.get("moments", "vector"))
    out = run_montecarlo(robot, samples, seed, reliability=rel)
    out["worst_deflection_samples_m"] = out.pop("_worst")
    return out
