"""Solving problem 1: multi-start, exchange refinement against the judge, the verdict.

Flow: ``nlp.build`` (sampled constraints) -> the solver driver named by a
solver file -> ``rectangle_violations`` (the judge's exact model inside the
NLP's rectangle) -> more samples, solve again -> ``judge`` on the full fine
grid.  The best *verified* start wins.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SolveError
from ..progress import info
from ..solvers.drivers import SolveOutcome, make_driver
from ..spec import LengthDesign, Pose
from . import constraints as cons
from .judge import verify
from .nlp import build, design_from_z, design_to_z, margin_function, nlp_parameters, sample_offsets
from .report import design_summary
from .result import LengthsResult


@dataclass
class RoundResult:
    """One NLP solve of the exchange loop, read back through the CasADi functions."""

    design: LengthDesign
    center: tuple
    footprint_m2: float
    outcome: SolveOutcome


def solve_round(problem, driver, z0, max_iter):
    outcome = driver.solve(problem.as_problem(), z0, max_iter=max_iter)
    z = np.clip(outcome.x, problem.lbx, problem.ubx)
    return RoundResult(design_from_z(z[:9]), (float(z[9]), float(z[10])),
                       float(problem.objective_function(z)), outcome)


def default_starts(spec):
    """Deterministic multi-start set: the reference design and three variants."""
    ref = spec.reference_design
    c = ref.camera
    starts = [ref]
    for scale, dz in ((1.15, 0.1), (0.9, -0.05), (1.3, 0.3)):
        starts.append(LengthDesign(ref.l0 * scale, ref.l1 * scale, ref.l2 * scale,
                                   Pose(c.xc, c.yc * scale, c.zc + dz, c.phi, c.theta, c.psi)))
    return starts


def _start_center(params, design, spec):
    """Rectangle centre to start from: where the judge finds the largest block."""
    req = spec.requirements
    dv = (design.l0, design.l1, design.l2, design.camera)
    res, _ = verify(params, dv, req.workspace_width_m, req.workspace_height_m, step=0.01)
    rect = res["rectangle_at_largest_scale"]
    if rect is None:
        return (0.0, 0.5 * (design.l1 + design.l2))
    return (0.5 * (rect["x_min"] + rect["x_max"]), 0.5 * (rect["y_min"] + rect["y_max"]))


def rectangle_violations(params, design: LengthDesign, center, width, height, step):
    """Judge's model on the aligned fine-grid points inside one rectangle.

    Returns (offsets of violating points relative to ``center``, their worst
    margin, their family) sorted worst first.
    """
    cx, cy = center
    xs = step * np.arange(np.ceil((cx - 0.5 * width) / step - 1e-9),
                          np.floor((cx + 0.5 * width) / step + 1e-9) + 1)
    ys = step * np.arange(np.ceil((cy - 0.5 * height) / step - 1e-9),
                          np.floor((cy + 0.5 * height) / step + 1e-9) + 1)
    X, Y = np.meshgrid(xs, ys)
    dv = (design.l0, design.l1, design.l2, design.camera)
    with np.errstate(all="ignore"):
        worst = cons.worst_margins(cons.evaluate(params, dv, X, Y))
    stack = np.stack([worst[f] for f in cons.FAMILIES])
    margin = stack.min(axis=0)
    bad = margin < 0
    order = np.argsort(margin[bad])
    fam = np.argmin(stack, axis=0)[bad][order]
    pts = np.column_stack([X[bad][order] - cx, Y[bad][order] - cy])
    return pts, margin[bad][order], [cons.FAMILIES[k] for k in fam]


def _exchange_points(pts, fams, max_new):
    """Worst violator of each family first, then the next worst, spread out."""
    chosen = []
    for fam in dict.fromkeys(fams):
        chosen.append(fams.index(fam))
    for k in range(len(fams)):
        if len(chosen) >= max_new:
            break
        if all(np.hypot(*(pts[k] - pts[j])) > 0.02 for j in chosen):
            chosen.append(k)
    return pts[chosen[:max_new]]


def _solver_record(solver_config, driver, last: SolveOutcome, total_iter, total_wall):
    record = {"backend": solver_config.backend, "plugin": solver_config.plugin,
              "status": last.status, "success": last.success, "iterations": total_iter,
              "wall_s": total_wall, "source": solver_config.source,
              "options": driver.options, "options_sent": last.options_sent,
              "casadi_version": ca.__version__}
    if solver_config.backend == "pyomo":
        import pyomo.version

        record.update(pyomo_version=pyomo.version.version, nl_solver=last.info.get("nl_solver"),
                      pyomo_model={k: v for k, v in last.info.items() if k != "nl_solver"})
    return record


def solve_from(spec, params, solver_config, start: LengthDesign, log=info,
               sampling=None, max_refinements=None, verify_result=True):
    """Solve from one start; exchange (adaptive refinement) until the fine grid agrees.

    After each solve the judge's exact model is evaluated on the fine grid
    inside the NLP's rectangle; violating points (worst per family first) are
    added to the samples and the NLP is solved again from the last point.
    """
    lp, req = spec.length_problem, spec.requirements
    driver = make_driver(solver_config, "lengths")
    sampling = tuple(sampling or lp.sampling)
    max_ref = lp.max_refinements if max_refinements is None else max_refinements
    step = lp.verify_step_m
    # guard band: a (W + h) x (H + h) feasible block holds a W x H block of grid points
    width, height = req.workspace_width_m + step, req.workspace_height_m + step
    margins_at_point = margin_function(nlp_parameters(lp, params))
    offsets = sample_offsets(width, height, sampling)
    z0 = np.r_[design_to_z(start), _start_center(params, start, spec)]
    history, total_iter, total_wall = [], 0, 0.0
    for round_ in range(max_ref + 1):
        problem = build(lp, params, offsets, point_function=margins_at_point)
        rnd = solve_round(problem, driver, z0, lp.max_iter)
        out = rnd.outcome
        total_iter += out.iterations
        total_wall += out.wall_s
        pts, margins, fams = rectangle_violations(params, rnd.design, rnd.center,
                                                  width, height, step)
        history.append({"samples": int(offsets.shape[0]), "status": out.status,
                        "success": out.success, "iterations": out.iterations,
                        "footprint_m2": rnd.footprint_m2, "fine_grid_violations": int(len(pts)),
                        "worst_fine_margin": float(margins[0]) if len(pts) else 0.0,
                        **({"timings_s": out.info["timings"]} if "timings" in out.info else {})})
        log(f"  round {round_}: {offsets.shape[0]} samples, {out.status} in {out.iterations} it, "
            f"A = {rnd.footprint_m2:.5f} m^2, fine-grid violations: {len(pts)}"
            + (f" ({', '.join(sorted(set(fams)))})" if len(pts) else ""))
        if not out.success or not len(pts):
            break
        offsets = np.vstack([offsets, _exchange_points(pts, fams, 8)])
        z0 = np.r_[design_to_z(rnd.design), rnd.center]
    result = LengthsResult(
        kind="solve", design=rnd.design, success=False,
        solver=_solver_record(solver_config, driver, out, total_iter, total_wall),
        verification={}, sampling=sampling, history=history,
        nlp_rectangle_center=rnd.center, nlp_samples=int(offsets.shape[0]),
        spec=spec.source, **design_summary(spec, rnd.design))
    if verify_result:
        judge(spec, params, result)
    return result


def judge(spec, params, result):
    """Full independent verification on the fine grid; sets ``success``."""
    req, lp = spec.requirements, spec.length_problem
    d = result.design
    t0 = time.perf_counter()
    ver, fmap = verify(params, (d.l0, d.l1, d.l2, d.camera), req.workspace_width_m,
                       req.workspace_height_m, step=lp.verify_step_m)
    ver["wall_s"] = time.perf_counter() - t0
    result.verification, result.feasibility_map = ver, fmap
    result.success = bool(result.solver["success"] and ver["rectangle_fits"])
    return result


def solve_lengths(spec, params, solver_config, starts=None, log=info, sampling=None,
                  max_refinements=None):
    """Multi-start solve; the best *verified* result wins (raises SolveError if none)."""
    solver_config.check_problem("lengths")
    starts = list(starts or spec.length_problem.starts or default_starts(spec))
    results = []
    t0 = time.perf_counter()
    for i, start in enumerate(starts):
        log(f"start {i + 1}/{len(starts)}: l = ({start.l0:.3f}, {start.l1:.3f}, {start.l2:.3f}) m, "
            f"zc = {start.camera.zc:.3f} m")
        results.append(solve_from(spec, params, solver_config, start, log, sampling,
                                  max_refinements, verify_result=False))
    # the judge runs on candidates best first until one is confirmed
    best = None
    for cand in sorted((r for r in results if r.solver["success"]),
                       key=lambda r: r.footprint_m2):
        judge(spec, params, cand)
        log(f"judge: A = {cand.footprint_m2:.5f} m^2 -> fits={cand.verification['rectangle_fits']}, "
            f"largest scale {cand.verification['largest_scale']:.4f}")
        if cand.success:
            best = cand
            break
    wall = time.perf_counter() - t0
    if best is None:
        statuses = "; ".join(f"start {i + 1}: {r.solver['status']}" for i, r in enumerate(results))
        raise SolveError(f"link-length problem: no start gave a design confirmed by the "
                         f"fine-grid judge ({statuses})",
                         status=[r.solver["status"] for r in results])
    best.solver["wall_s_all_starts"] = wall
    best.solver["starts"] = [{"status": r.solver["status"], "footprint_m2": r.footprint_m2,
                              "iterations": r.solver["iterations"],
                              "wall_s": r.solver["wall_s"]} for r in results]
    return best
