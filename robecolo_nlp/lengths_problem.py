"""Problem 1: link lengths and camera pose (paper Section 3.3, eq. 5).

Decision z = (l0, l1, l2, xc, yc, zc, phi, theta, psi, rx, ry): the design
plus the centre (rx, ry) of the W x H rectangle.  The constraints C3, C4, C5,
reachability and the Type-1 margin are imposed at an nx x ny grid of sample
points covering the rectangle (edges and corners included); C1 and C2 follow
from C5 (sin xi >= 0.1 keeps the mechanism and the case-B controller away
from their common singular set).  The rectangle is inflated by a guard band
(one verification step) so that the fine-grid judge sees a full W x H block.

Flow: ``build`` (CasADi nlp dict + bounds) -> ``solve`` (nlpsol chosen by a
SolverConfig) -> ``solve_lengths`` (multi-start, edge consistency,
verification and refinement loop).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from . import constraints as cons
from .camera import ChartPose, Pose
from .errors import SolveError
from .footprint import footprint
from .spec import DESIGN_VARIABLES, LengthDesign
from .workspace import verify

#: families imposed in the NLP (C1, C2 are implied by C5, see module doc)
NLP_FAMILIES = ("reach", "type1", "C5", "C3", "C4")


@dataclass
class LengthNLP:
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    offsets: np.ndarray      # (n, 2) sample offsets from the rectangle centre
    families: list           # family name of each constraint row
    sample_of_row: np.ndarray
    point_function: ca.Function = None      # (design[9], x, y) -> margins at one point
    objective_function: ca.Function = None  # z[11] -> objective


def sample_offsets(width, height, sampling):
    nx, ny = sampling
    gx, gy = np.meshgrid(np.linspace(-0.5 * width, 0.5 * width, nx),
                         np.linspace(-0.5 * height, 0.5 * height, ny))
    return np.column_stack([gx.ravel(), gy.ravel()])


def _design_symbols(z):
    return (z[0], z[1], z[2], ChartPose(z[3], z[4], z[5], z[6], z[7], z[8]))


def design_to_z(design: LengthDesign):
    """NLP coordinates of a design (camera orientation in the regular chart)."""
    return np.r_[design.l0, design.l1, design.l2, design.camera.to_chart().as_tuple()]


def design_from_z(z) -> LengthDesign:
    z = [float(v) for v in z]
    return LengthDesign(z[0], z[1], z[2], ChartPose(*z[3:9]).to_zyz())


def _point_function(params):
    """CasADi Function (design[9], x, y) -> stacked margins at one point."""
    d = ca.SX.sym("d", 9)
    x = ca.SX.sym("x")
    y = ca.SX.sym("y")
    m = cons.evaluate(params, _design_symbols(d), x, y)
    rows, names = [], []
    for fam in NLP_FAMILIES:
        rows += m[fam]
        names += [fam] * len(m[fam])
    return ca.Function("margins", [d, x, y], [ca.vertcat(*rows)]), names


def nlp_parameters(spec, params):
    """The judge's model with the NLP's smooth conservative bounds switched on."""
    lp = spec.length_problem
    return replace(params, noise_model="box", aggregate_ks=lp.ks_aggregation,
                   smooth_abs=lp.smooth_abs_m_per_px, smooth_corner_px=lp.smooth_corner_px)


def build(spec, params, offsets, footprint_kind=None, point_function=None):
    """The NLP for the given sample offsets (relative to the rectangle centre).

    MX graph over a mapped SX point function: construction is ~30x faster
    than expanding everything to SX, for a similar cost per iteration.
    """
    lp = spec.length_problem
    z = ca.MX.sym("z", 11)
    n = offsets.shape[0]
    fun, names = point_function or _point_function(nlp_parameters(spec, params))
    out = fun.map(n)(ca.repmat(z[:9], 1, n), z[9] + ca.DM(offsets[:, 0]).T,
                     z[10] + ca.DM(offsets[:, 1]).T)  # (rows, n)
    g = ca.vec(out)
    zs = ca.SX.sym("z", 11)
    fs = footprint(footprint_kind or lp.footprint, zs[0], zs[1], zs[2])
    # the camera does not enter the footprint, so optimal poses form a
    # continuum that leaves an exact Hessian singular; a small preference for
    # a low, level camera picks one (docs/MODEL.md, "camera regularisation")
    fs = fs + lp.camera_regularization * (zs[5] + zs[6] ** 2 + zs[7] ** 2)
    objective = ca.Function("objective", [zs], [fs])
    return LengthNLP(
        nlp={"x": z, "f": objective(z), "g": g},
        lbx=np.r_[lp.lower, -5.0, -5.0], ubx=np.r_[lp.upper, 5.0, 5.0],
        lbg=np.zeros(g.shape[0]), ubg=np.full(g.shape[0], np.inf),
        offsets=offsets, families=names * n,
        sample_of_row=np.repeat(np.arange(n), len(names)),
        point_function=fun, objective_function=objective,
    )


@dataclass
class SolveRecord:
    design: LengthDesign
    center: tuple
    status: str
    success: bool
    iterations: int
    wall_s: float
    footprint_m2: float
    max_violation: float
    backend_info: dict = field(default_factory=dict)


def solve_nlp(problem: LengthNLP, solver_config, z0):
    """One solve by the configured backend; returns a SolveRecord (raises nothing on failure)."""
    t0 = time.perf_counter()
    if solver_config.backend == "pyomo":
        from . import lengths_pyomo

        z, status, success, iterations, info = lengths_pyomo.solve(problem, solver_config, z0)
    else:
        solver = ca.nlpsol("lengths", solver_config.plugin, problem.nlp,
                           dict(solver_config.options))
        res = solver(x0=z0, lbx=problem.lbx, ubx=problem.ubx, lbg=problem.lbg,
                     ubg=problem.ubg)
        try:
            stats = solver.stats()
        except RuntimeError as exc:   # casadi 3.8 sqpmethod can leave a null status behind
            stats = {"return_status": f"unknown (solver stats unavailable: "
                                      f"{str(exc).splitlines()[-1].strip()})"}
        z = np.asarray(res["x"]).ravel()
        status = str(stats.get("return_status", "unknown"))
        success, iterations = bool(stats.get("success", False)), int(stats.get("iter_count", -1))
        info = {}
    wall = time.perf_counter() - t0
    z = np.clip(z, problem.lbx, problem.ubx)
    # constraints and objective re-evaluated by the CasADi functions, whatever solved
    out = problem.point_function.map(len(problem.offsets))(
        np.repeat(z[:9, None], len(problem.offsets), axis=1),
        z[9] + problem.offsets[:, 0], z[10] + problem.offsets[:, 1])
    g = np.asarray(out).ravel(order="F")
    viol = float(max(0.0, -np.min(g))) if g.size else 0.0
    return SolveRecord(
        design=design_from_z(z[:9]), center=(float(z[9]), float(z[10])),
        status=status, success=success, iterations=iterations, wall_s=wall,
        footprint_m2=float(problem.objective_function(z)), max_violation=viol,
        backend_info=info,
    )


def default_starts(spec):
    """Deterministic multi-start set: the reference design and three variants."""
    ref = spec.reference_design
    c = ref.camera
    starts = [ref]
    for scale, dz in ((1.15, 0.1), (0.9, -0.05), (1.3, 0.3)):
        starts.append(LengthDesign(ref.l0 * scale, ref.l1 * scale, ref.l2 * scale,
                                   Pose(c.xc, c.yc * scale, c.zc + dz, c.phi, c.theta, c.psi)))
    return starts


@dataclass
class LengthsResult:
    design: LengthDesign
    footprint_m2: float
    solver: dict
    verification: dict
    sampling: tuple
    history: list = field(default_factory=list)
    success: bool = False
    fmap: object = None

    def to_dict(self):
        return {
            "problem": "lengths",
            "success": self.success,
            "design": self.design.to_dict(),
            "footprint_m2": self.footprint_m2,
            "solver": self.solver,
            "verification": self.verification,
            "sampling": list(self.sampling),
            "history": self.history,
        }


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


def _backend_versions(solver_config, rec):
    if solver_config.backend != "pyomo":
        return {}
    import pyomo.version

    return {"pyomo_version": pyomo.version.version,
            "nl_solver": rec.backend_info.get("nl_solver"),
            "pyomo_model": {k: v for k, v in rec.backend_info.items() if k != "nl_solver"}}


def solve_from(spec, params, solver_config, start: LengthDesign, log=print,
               sampling=None, max_refinements=None, verify_result=True):
    """Solve from one start; exchange (adaptive refinement) until the fine grid agrees.

    After each solve the judge's exact model is evaluated on the fine grid
    inside the NLP's rectangle; violating points (worst per family first) are
    added to the samples and the NLP is solved again from the last point.
    """
    lp, req = spec.length_problem, spec.requirements
    sampling = tuple(sampling or lp.sampling)
    max_ref = lp.max_refinements if max_refinements is None else max_refinements
    step = lp.verify_step_m
    # guard band: a (W + h) x (H + h) feasible block holds a W x H block of grid points
    width, height = req.workspace_width_m + step, req.workspace_height_m + step
    point_function = _point_function(nlp_parameters(spec, params))
    offsets = sample_offsets(width, height, sampling)
    z0 = np.r_[design_to_z(start), _start_center(params, start, spec)]
    history, total_iter, total_wall = [], 0, 0.0
    for round_ in range(max_ref + 1):
        problem = build(spec, params, offsets, point_function=point_function)
        rec = solve_nlp(problem, solver_config, z0)
        total_iter += rec.iterations
        total_wall += rec.wall_s
        pts, margins, fams = rectangle_violations(params, rec.design, rec.center,
                                                  width, height, step)
        history.append({"samples": int(offsets.shape[0]), "status": rec.status,
                        "success": rec.success, "iterations": rec.iterations,
                        "footprint_m2": rec.footprint_m2, "fine_grid_violations": int(len(pts)),
                        "worst_fine_margin": float(margins[0]) if len(pts) else 0.0})
        log(f"  round {round_}: {offsets.shape[0]} samples, {rec.status} in {rec.iterations} it, "
            f"A = {rec.footprint_m2:.5f} m^2, fine-grid violations: {len(pts)}"
            + (f" ({', '.join(sorted(set(fams)))})" if len(pts) else ""))
        if not rec.success or not len(pts):
            break
        offsets = np.vstack([offsets, _exchange_points(pts, fams, 8)])
        z0 = np.r_[design_to_z(rec.design), rec.center]
    result = LengthsResult(
        design=rec.design, footprint_m2=rec.footprint_m2,
        solver={"backend": solver_config.backend, "plugin": solver_config.plugin,
                "status": rec.status, "success": rec.success, "iterations": total_iter,
                "wall_s": total_wall, "source": solver_config.source,
                "options": solver_config.options, "casadi_version": ca.__version__,
                **_backend_versions(solver_config, rec)},
        verification={}, sampling=sampling, history=history, success=False,
    )
    result.center = rec.center
    result.samples = int(offsets.shape[0])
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
    result.verification, result.fmap = ver, fmap
    result.success = bool(result.solver["success"] and ver["rectangle_fits"])
    return result


def solve_lengths(spec, params, solver_config, starts=None, log=print, sampling=None,
                  max_refinements=None):
    """Multi-start solve; the best *verified* result wins."""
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
