"""Benchmark: topology problem at full resolution (1 mm, ~22 000 elements).

Per solver file: the cold k = 3 solve and the warm-started sweep k = 2..5, each
with wall time, iterations, time per iteration and its ratio to one
factorisation + solve of the same link matrices measured in this run (goals: cold
k = 3 <= 30 s with IPOPT, each warm k <= 10 s, ratio <= 1.5),
and whether the design and its part are verified.  Two units: the mean of the
solve's own factorisations + back-solves (its link matrices, timed while it ran:
the ratio the goal is read on, stable to +-0.01 over five runs), and the
median of 18 back-to-back ones around the solve (``timed_solve``; this machine's
speed moves by up to ~15 % within a minute, so that ratio scatters by as much).
``BENCH_SOLVERS`` selects solver files (default: ipopt.toml,mma.toml); ``BENCH_K``
the sweep.  After the
table: where the time of each cold k = 3 went (``solver.profile``, measured with timers).
"""
from __future__ import annotations

import os
import statistics
import time

import numpy as np

from robecolo_nlp.errors import SolveError
from robecolo_nlp.solvers.config import load_solver_config
from robecolo_nlp.spec import load_spec
from robecolo_nlp.topology.inputs import TopologyInputs
from robecolo_nlp.topology.robot import Lengths
from robecolo_nlp.topology.solve import solve_topology
from robecolo_nlp.topology.sweep import solve_k_sweep

GOAL_COLD_S, GOAL_WARM_S, GOAL_RATIO = 30.0, 10.0, 1.5
PAPER = Lengths(0.125, 0.28, 0.4, {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286, "y_max": 0.486},
                "paper")


def factor_solve_samples(model, density, p=3.0, repeats=9,
                         plate=load_spec().topology.vertical_constraint):
    """Wall times of ``repeats`` factorisations + the two back-solves of the optimiser
    (assembly included, the sensitivities not; taken as a median of 9 or more: a busy second
    of the machine once made the median of 5 82.6 ms against ~52 ms), the plate's with them
    when the vertical requirement is on."""
    w = model.simp_weights(density, p)
    plate = model.plate() if plate else None
    times = []
    for r in range(repeats):
        t0 = time.perf_counter()
        # a new matrix each time (the FE model reuses the factor of the matrix it factorised
        # last: the result's 3 x 3 compliance at the last point); with the vertical
        # requirement an iteration also factorises the plate and back-solves its 3 loads
        model.fe.force_displacements(w * (1 + 1e-9 * (r + 1)))
        if plate is not None:
            plate.analyse(w * (1 + 1e-9 * (r + 1)), sensitivities=False)
        times.append(time.perf_counter() - t0)
    return times


def timed_solve(design_model, density_before, solve, *args, **kwargs):
    """(result, unit): ``solve(*args, **kwargs)`` and one factorisation + solve of
    ``design_model``'s link matrix timed as the median of 9 runs right before it (on
    ``density_before``) and 9 right after (on its final design).  This machine's speed
    moves by up to ~15 % within a minute (the same numeric factorisation: 40 ms, then
    52-55 ms minutes later; the unit after a 6 s warm solve read 53.8 ms against the
    solve's own mean of 60 ms): the 18 runs span the solve.  The
    design matters little (52.5-53.0 ms for solid, void, gray and random fields)."""
    before = factor_solve_samples(design_model, density_before)
    res = solve(*args, **kwargs)
    return res, statistics.median(before + factor_solve_samples(design_model,
                                                                  res.rho_physical))


def row(name, label, res, t_fs):
    its = max(res.solver["iterations"], 1)
    per_it = res.solver["wall_s"] / its
    ok = res.verification["satisfied"] and res.extra["part"]["satisfied"]
    in_loop = res.solver["profile"].get("per_iteration_over_factorisation")
    return (f"| {name} | {label} | {res.solver['wall_s']:.1f} s | {its} | {per_it:.3f} s | "
            f"{'-' if in_loop is None else f'{in_loop:.2f} x'} | {per_it / t_fs:.2f} x | "
            f"{res.zz1R_kgm2:.5f} | "
            f"{res.extra['grayness_pct']:.2f} % | {'yes' if ok else 'no'} |")


def main():
    spec = load_spec()
    solvers = os.environ.get("BENCH_SOLVERS", "ipopt.toml,mma.toml").split(",")
    ks = [float(k) for k in os.environ.get("BENCH_K", "2,3,4,5").split(",")]
    model = TopologyInputs.of(spec).link_model(PAPER.l1)
    uniform = np.full(model.n, spec.topology.initial_density)   # a cold solve's start
    print(f"topology mesh: {model.n} elements, {model.fe.n_reduced} DOFs, built in "
          f"{model.build_s:.2f} s, linear solver {model.fe.linear_solver}")
    # the two units of the module doc: the solve's own factorisations + solves, and the
    # back-to-back ones around it
    print("| solver file | solve | wall | iterations | per iteration | / its own factorisation+"
          "solve | / back-to-back factorisation+solve | zz1R [kg m^2] | M_nd | "
          "verified (design and part) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    profiles, verdicts = [], []
    for name in solvers:
        cfg = load_solver_config(name)
        cold, sweep = None, []
        try:
            cold, t_fs = timed_solve(model, uniform, solve_topology, spec, PAPER, 3.0, cfg,
                                     model=model, log=lambda *a: None)
            cold.extra["bench_unit_s"] = t_fs
            print(row(name, "cold k = 3", cold, t_fs), flush=True)
            profiles.append((name, cold.solver["profile"], t_fs))
        except SolveError as exc:
            print(f"| {name} | cold k = 3 | failed: {exc} |", flush=True)
        try:
            last = [uniform]

            def solve_and_time(*args, **kwargs):
                """The sweep's solve with its unit timed around it (``timed_solve``), kept
                with the result."""
                res, res.extra["bench_unit_s"] = timed_solve(model, last[0], solve_topology,
                                                             *args, **kwargs)
                last[0] = res.rho_physical
                return res

            sweep = solve_k_sweep(spec, PAPER, ks, cfg, model, log=lambda *a: None,
                                  solve=solve_and_time)
            for res in sweep:
                how = res.extra.get("sweep", {})
                label = f"k = {res.k:g}" + (
                    f" (monotone re-solve from {how.get('warm_from')})"
                    if how.get("pass") == "monotone" else
                    " (cold)" if res is sweep[0] else " (warm)")
                print(row(name, label, res, res.extra["bench_unit_s"]), flush=True)
        except SolveError as exc:
            print(f"| {name} | sweep {ks} | failed: {exc} |", flush=True)
        verdicts.append(verdict(name, cold, sweep))
    print(f"goals: cold k = 3 <= {GOAL_COLD_S:.0f} s, warm k <= {GOAL_WARM_S:.0f} s, per "
          f"iteration <= {GOAL_RATIO} x one factorisation + solve (the solve's own)")
    for line in verdicts:
        print(line)
    for name, prof, t_fs in profiles:
        print_profile(name, prof, t_fs)


def verdict(name, cold, sweep):
    """One line: the solver file's results against the goals (a failed or unverified solve
    misses them)."""
    solves = ([cold] if cold is not None else []) + list(sweep)
    if cold is None or not sweep:
        return f"{name}: a solve failed: goals not met"
    warm = [r for r in sweep if r.extra.get("sweep", {}).get("warm_from")]
    own = max(r.solver["profile"]["per_iteration_over_factorisation"] for r in solves)
    back = max(r.solver["wall_s"] / max(r.solver["iterations"], 1) / r.extra["bench_unit_s"]
               for r in solves)
    verified = all(r.verification["satisfied"] and r.extra["part"]["satisfied"]
                   for r in solves)
    cold_ok = cold.solver["converged"] and cold.solver["wall_s"] <= GOAL_COLD_S
    warm_s = max((r.solver["wall_s"] for r in warm), default=0.0)

    def met(ok):
        return "met" if ok else "NOT met"

    return (f"{name}: cold k = 3 {cold.solver['wall_s']:.1f} s, "
            f"{'converged' if cold.solver['converged'] else 'not converged'} "
            f"({met(cold_ok)}); warm k at most {warm_s:.1f} s ({met(warm_s <= GOAL_WARM_S)}); "
            f"per iteration at most {own:.2f} x the solve's own unit "
            f"({met(own <= GOAL_RATIO)}; back-to-back at most {back:.2f} x); "
            f"designs and parts verified: {'yes' if verified else 'NO'}")


#: (label, seconds key, count key) of the cold solve's profile, in the order of the table
PROFILE_ROWS = (
    ("FE factorisation (assembly + CHOLMOD numeric), in-plane", "fe_factorisation_s",
     "fe_factorisations"),
    ("FE back-solves, in-plane", "fe_back_solves_s", "fe_factorisations"),
    ("FE factorisation, plate", "plate_factorisation_s", "plate_factorisations"),
    ("FE back-solves, plate", "plate_back_solves_s", "plate_factorisations"),
    ("sensitivities, plate", "plate_sensitivities_s", "plate_factorisations"),
    ("FE back-solves of a kept factor (the result's 3 x 3 compliance)", "fe_factor_reuse_s",
     "fe_factor_reuses"),
    ("sensitivities, in-plane", "sensitivities_s", "sensitivities"),
    ("constraint functions (robot model, moments)", "constraint_functions_s", None),
    ("objective", "objective_s", None),
    ("Hessian approximation", "hessian_s", "hessian_evaluations"),
    ("solver's own work", "solver_own_s", None),
    ("solver calls (stages' walls)", "solver_calls_wall_s", None),
    ("feasible starts (between the calls)", "feasible_start_s", "feasible_start_fe_solves"),
    ("everything between the calls", "between_solver_calls_s", None),
    ("whole solve", "wall_s", "iterations"),
)


def print_profile(name, prof, t_fs):
    """Where the cold k = 3 time went, and the two per-iteration ratios."""
    its = max(prof["iterations"], 1)
    print(f"\nprofile of the cold k = 3 with {name} ({its} iterations; one factorisation + "
          f"solve {t_fs * 1e3:.1f} ms timed around the solve):")
    print("| part | seconds | count | ms per iteration |")
    print("|---|---|---|---|")
    for label, key, count in PROFILE_ROWS:
        if key not in prof:
            continue
        n = prof.get(count, "") if count else ""
        print(f"| {label} | {prof[key]:.2f} | {n} | {prof[key] / its * 1e3:.1f} |")
    own = prof.get("per_iteration_over_factorisation")
    mean = prof.get("one_factorisation_and_solve_s")
    print("per iteration: "
          + ("" if own is None else
             f"whole solve {own:.2f} x, inside the solver calls "
             f"{prof['solver_calls_wall_s'] / its / mean:.2f} x the mean of its own "
             f"factorisations + solves ({mean * 1e3:.1f} ms); ")
          + f"whole solve {prof['wall_s'] / its / t_fs:.2f} x, inside the solver calls "
          f"{prof['solver_calls_wall_s'] / its / t_fs:.2f} x the back-to-back one")


if __name__ == "__main__":
    main()
