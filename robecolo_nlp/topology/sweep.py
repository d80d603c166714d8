"""A k sweep on one link model whose zz1R does not decrease with k.

The forward pass solves the k values in the given order, each warm-started
from the previous k's design (``solve_topology(..., warm=...)``).  The
designs are local optima: a higher k can come out lighter than a lower one.
A design verified for a higher k is feasible for every lower k (u_d = E|u| +
k sigma|u| grows with k), so the monotone pass walks the k values from the
second highest down and, where a lower k is heavier than the next higher k's
kept design by more than ``topology.monotone_tolerance`` (relative), solves that
lower k again, warm-started from the higher k's design.  The re-solve replaces the
forward result only if it converged, is verified (grid and part) and is lighter by more
than the tolerance: differences below it are ties, set by where the solver stopped, not
by the problem (the stopping rule leaves zz1 free to 0.1 %, about 6e-5 of zz1R on the
RobEcolo links).  A re-solve that fails, does not converge or is not lighter never
replaces a converged, verified forward result, and it does not count as a failure of
the sweep.  No design is ever relabelled: every result in the list is
``solve_topology``'s own for its k (verification, part and history included).

The re-solve starts from the higher k's *final* design at its final beta and
reruns only the final stage: that design is feasible for the lower k, and MMA
from a feasible start accepts only feasible points of lower objective.
Measured (1 mm, optimised lengths, beta up to 32, before ``restore.py``):
restarting instead from the higher k's design at beta = 8 and rerunning
beta 8, 16, 32 gave k = 4 a design 6 % heavier (zz1R 0.06537 against
0.06143) with the limit far from active (max g = -0.997).
"""
from __future__ import annotations

import time

from ..errors import SolveError
from ..progress import info
from .inputs import TopologyInputs
from .solve import solve_topology
from .targets import target_of, target_text


def solve_k_values(spec, lengths, k_values, solver_config, log=info, model=None):
    """A sweep of targets (k values, or ``targets`` objects) on one link model
    (``solve_k_sweep``: each warm-started from the previous design; zz1R non-decreasing in
    the strictness of the target); over the thickness candidates when
    ``link.thickness_m`` is a list (``thickness``).  ``spec``: a ``Spec`` or its
    ``TopologyInputs``.  Returns (the link model, results)."""
    inputs = TopologyInputs.of(spec)
    if inputs.link.thickness_candidates_m:
        from .thickness import solve_over_thickness

        return solve_over_thickness(inputs, lengths, k_values, solver_config,
                                    lambda s, ln, ks, cfg, lg: solve_k_values(s, ln, ks, cfg,
                                                                              log=lg),
                                    log=log)
    model = model or inputs.link_model(lengths.l1)
    c = model.continuation_cell_elements(inputs.topology.filter_radius_per_design_cell)
    log(f"  link mesh: {model.n} Q4 elements ({model.n_design} design variables"
        + (f"; on {c} x {c} cells in the continuation stages" if c > 1 else "") + "), "
        f"{model.fe.n_reduced} DOFs, built in {model.build_s:.1f} s")
    return model, solve_k_sweep(inputs, lengths, k_values, solver_config, model, log=log)


def solve_k_sweep(inputs, lengths, k_values, solver_config, model, log=info, solve=None,
                  monotone=None):
    """Results for ``k_values`` (same order), zz1R non-decreasing in k where it could be made so
    (``inputs``: a ``TopologyInputs`` or a ``Spec``).

    ``solve`` is ``solve_topology`` (replaceable for tests); ``monotone``
    defaults to ``topology.monotone_k``.  Each result carries a ``sweep``
    section (``extra["sweep"]``): which pass produced it, what it replaced or
    which re-solve was tried and not kept.
    """
    solve = solve or solve_topology
    t = inputs.topology
    monotone = t.monotone_k if monotone is None else monotone
    results, warm = [], None
    for k in k_values:
        res = solve(inputs, lengths, k, solver_config, model=model, log=log, warm=warm)
        warm = res.warm_start
        res.extra["sweep"] = {"pass": "forward", "warm_from": None if not results
                              else target_text(results[-1])}
        results.append(res)
    if not monotone:
        return results
    return monotone_pass(results, k_values, inputs, lengths, solver_config, model, log, solve)


def monotone_pass(results, k_values, inputs, lengths, solver_config, model, log=info,
                  solve=None):
    """The monotone pass over solved ``results`` (one per target of ``k_values``, same order;
    from a warm-started sweep or from independent solves through a runner): returns the
    list with every lower target re-solved where the next stricter one came out lighter."""
    solve = solve or solve_topology
    results = list(results)
    if len(results) < 2:
        return results
    tolerance = inputs.topology.monotone_tolerance
    order = sorted(range(len(results)), key=lambda i: strictness(results[i]))
    for pos in range(len(order) - 2, -1, -1):
        i, j = order[pos], order[pos + 1]
        low, high = results[i], results[j]
        if low.zz1R_kgm2 <= high.zz1R_kgm2 * (1.0 + tolerance):
            continue
        lo_t, hi_t = target_text(low), target_text(high)
        log(f"  monotone pass: {lo_t} (zz1R {low.zz1R_kgm2:.5f}) is heavier than "
            f"{hi_t} ({high.zz1R_kgm2:.5f}); {lo_t} again from the {hi_t} final design")
        t0 = time.perf_counter()
        try:
            cand = solve(inputs, lengths, k_values[i], solver_config, model=model, log=log,
                         warm=final_design(high, model))
        except SolveError as err:
            log(f"  monotone pass: {lo_t} re-solve failed ({err}); the forward "
                f"result stays")
            low.extra["sweep"]["resolve"] = {"warm_from": hi_t, "failed": str(err)}
            continue
        wall = time.perf_counter() - t0
        record = {"warm_from": hi_t, "wall_s": wall,
                  "zz1R_kgm2": cand.zz1R_kgm2, "grayness_pct": cand.extra.get("grayness_pct"),
                  "usable": _usable(cand), "converged": _converged(cand),
                  "status": cand.solver.get("status")}
        if (_usable(cand) and _converged(cand)
                and cand.zz1R_kgm2 < low.zz1R_kgm2 * (1.0 - tolerance)):
            cand.extra["sweep"] = {"pass": "monotone", "warm_from": hi_t,
                                   "wall_s": wall,
                                   "replaced": {"zz1R_kgm2": low.zz1R_kgm2,
                                                "grayness_pct": low.extra.get("grayness_pct"),
                                                "iterations": low.solver.get("iterations"),
                                                "wall_s": low.solver.get("wall_s")}}
            results[i] = cand
            kept = "the re-solve"
        else:
            low.extra["sweep"]["resolve"] = record
            why = ("not verified" if not _usable(cand) else
                   f"not converged: {cand.solver.get('status')}" if not _converged(cand) else
                   f"not lighter by more than {tolerance:g}")
            kept = f"the forward result (the re-solve is {why})"
        log(f"  monotone pass: {lo_t} re-solved: zz1R {cand.zz1R_kgm2:.5f} "
            f"(forward {low.zz1R_kgm2:.5f}); kept {kept}"
            + ("" if results[i].zz1R_kgm2 <= high.zz1R_kgm2 * (1.0 + tolerance) else
               f"; still heavier than {hi_t}"))
    return results


def strictness(res):
    """Orders targets: a design verified for a stricter one is feasible for a looser one
    (u_d grows with k; the (1 - p') quantile grows as p_fail falls)."""
    kind, value = target_of(res)
    return value if kind == "k" else -value


def _converged(res):
    return bool(res.solver.get("converged", True))


def _usable(res):
    """Verified on the grid and its part satisfied."""
    return bool(res.verification.get("satisfied", False)
                and res.extra.get("part", {}).get("satisfied", True))


def final_design(res, model):
    """A warm start from ``res``'s final design at its final beta, with its critical
    configurations (``solve_topology`` then reruns the final stage only)."""
    warm = dict(res.warm_start)
    warm["x"] = res.rho[model.active]   # an active-element field, as ``x_warm``
    warm["beta"] = res.simp["beta_final"]
    return warm
