"""Solving problem 2 for one reliability target: SIMP continuation, exchange on q*,
verification, result.

Flow: the spec's tables problem 2 reads (``inputs.TopologyInputs``) + lengths ->
``LinkDesignModel`` (FE, filter, inertia: the material, ``[link]`` and ``[topology]``) and
``RobotData`` (loads, moments: the robot, its requirements, the material's moments and the
joints) -> workspace grid -> the target (``targets``: k
or a failure probability) -> ``TopologyNLP`` at the current q* -> the solver
driver named by the solver file -> the whole grid checked by the target;
violators join q* (exchange) until it passes -> ``TopologyResult``.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..errors import SolveError, check_interrupt
from ..model.vertical import ENTRIES
from ..progress import info
from ..solvers.config import merged
from ..solvers.drivers import StopRule, make_driver
from ..threads import blas_threads
from .design import beta_stages
from .nlp import Profile, TopologyNLP
from .part import analyse_part
from .restore import feasible_start
from .result import TopologyResult
from .geometric import GeometricConstraints
from .inputs import TopologyInputs
from .robot import Lengths, WorkspaceGrid
from .targets import KTarget, in_plane_max_ud


def continuation_stages(t):
    """(SIMP penalty, projection beta) per stage: penalties at the first beta, then the betas."""
    beta = beta_stages(t)
    return [(p, beta[0]) for p in t.continuation] + [(t.continuation[-1], b) for b in beta[1:]]


def grayness(rho_bar):
    """Measure of non-discreteness M_nd = 100 mean(4 rho (1 - rho)) in % (Sigmund 2007)."""
    return float(100.0 * np.mean(4.0 * rho_bar * (1.0 - rho_bar)))


#: IPOPT options for a stage started from the previous stage's point and multipliers
WARM_START = {"ipopt": {"warm_start_init_point": "yes", "mu_init": 1e-4,
                        "warm_start_bound_push": 1e-6, "warm_start_slack_bound_push": 1e-6,
                        "warm_start_mult_bound_push": 1e-6}}

#: IPOPT options for a stage started from a previous design only (docs/MODEL.md section 10):
#: a small barrier and a small push from the bounds, the bound multipliers mu / slack, so
#: that IPOPT does not first pull a nearly 0/1 design back to the middle of [0, 1]
PRIMAL_WARM_START = {"ipopt": {"mu_init": 1e-3, "bound_push": 1e-4, "bound_frac": 1e-4,
                               "bound_mult_init_method": "mu-based"}}


#: IPOPT's steps taken as they are (no filter line search): one FE solve an iteration
#: (docs/MODEL.md section 10); a solver file that sets accept_every_trial_step wins
FULL_STEPS = {"ipopt": {"accept_every_trial_step": "yes"}}

#: IPOPT refines its KKT solve only when the residual asks for it (its default: at least
#: one refinement step every solve; measured at 1 mm: 0.28 s of IPOPT's 3.18 s, the
#: iterates unchanged to 1e-11 in zz1R: docs/MODEL.md section 10.0.1)
KKT_REFINEMENT = {"ipopt": {"min_refinement_steps": 0}}
#: the geometric rows' indicators read the blueprint at least this sharp: below beta ~ 16
#: a clean design's own edges give the solid row a floor of 20 eps (docs/MODEL.md 19)
GEOMETRIC_BETA = 32.0


def solve_topology(spec, lengths: Lengths, k, solver_config, model=None, rho0=None,
                   log=info, warm=None):
    """Solve problem 2 for one reliability target (``_solve_topology``), with numpy's BLAS
    limited to ``topology.blas_threads`` threads (``robecolo_nlp.threads``).  ``spec``: a
    ``Spec`` or its ``TopologyInputs``."""
    inputs = TopologyInputs.of(spec)
    with blas_threads(inputs.topology.blas_threads):
        try:
            return _solve_topology(inputs, lengths, k, solver_config, model, rho0, log, warm)
        finally:   # a shared model is left with one design variable per element
            if model is not None:
                model.use_design_cells(1)


def _solve_topology(inputs, lengths: Lengths, k, solver_config, model=None, rho0=None,
                    log=info, warm=None):
    """Solve problem 2 for one reliability target; returns a TopologyResult (raises SolveError).

    ``k``: a number (the paper's eq. 10 with that k) or a target of ``targets``
    (``KTarget``, ``ProbabilityTarget``).

    Continuation over (penalty, beta) stages (``continuation_stages``); then the
    whole verification grid is checked for the constraint design and violators join
    q* (exchange) until it passes or ``max_exchange_rounds`` is reached.
    ``warm`` (a previous TopologyResult's ``warm_start``) reruns the stages with
    beta >= its ``beta`` (``topology.warm_start_beta``) from its design at that
    beta, with its critical configurations; its multipliers are used only with
    ``topology.warm_start_multipliers``.
    """
    run = TopologySolve(inputs, lengths, k, solver_config, model, rho0, log, warm)
    stages = run.stages
    for rnd in range(inputs.topology.max_exchange_rounds + 1):
        for stage, (p, beta) in enumerate(stages):
            run.solve_stage(rnd, stage, p, beta, last=stage == len(stages) - 1)
        stages = run.stages[-1:]   # later rounds: the final stage only
        if run.verify_and_exchange():
            break
    return run.result()


class TopologySolve:
    """One topology solve, in its named steps: set-up (the robot, the design the
    constraints hold for, the start point and q*), ``solve_stage`` (one continuation
    stage: the NLP at its (penalty, beta), the feasible start, the solver call), the
    verification on the whole grid with the exchange of q* (``verify_and_exchange``), and
    the result with its part (``result``)."""

    def __init__(self, inputs, lengths, k, solver_config, model=None, rho0=None, log=info,
                 warm=None):
        self.t_all = time.perf_counter()
        self.inputs, self.lengths, self.solver_config = inputs, lengths, solver_config
        self.log, self.warm, self.rho0 = log, warm, rho0
        self.driver = make_driver(solver_config, "topology")
        self.target = target = k if hasattr(k, "kind") else KTarget(k)
        self.k = target.k if target.kind == "k" else None
        self.label = target.label
        self.t = t = inputs.topology
        self.model = model = model or inputs.link_model(lengths.l1)
        # the vertical requirement (docs/MODEL.md section 18) joins the design: rows
        # E|w| + k sigma|w| <= u_z_max for a k target; for a probability target a robot
        # fails if either requirement fails (its quantile row reads both)
        self.vertical = bool(t.vertical_constraint)
        self.robot = inputs.robot_data(lengths, vertical=self.vertical)
        # the stiffness rows hold for the cut design, about the blueprint: its minimum
        # member and hole are kept by the geometric rows (docs/MODEL.md section 19) from
        # topology.geometric_beta_min on; the eroded design keeps them by itself
        self.design = model.constraint_design
        self.geometric = (GeometricConstraints.for_model(model, indicator_beta_min=GEOMETRIC_BETA)
                          if self.design == "cut" else None)
        self.grid = WorkspaceGrid.build(lengths, t.verify_grid, self.robot.working_mode,
                                        self.robot.mirrored)
        stages = continuation_stages(t)
        if warm is not None:
            # from the previous k's design at the warm-start sharpness: at the final beta
            # the projection leaves gradients only on the boundary, and the design cannot
            # move
            stages = [st for st in stages if st[1] >= warm["beta"]] or stages[-1:]
        self.stages = stages
        self.coarse = model.continuation_cell_elements(t.filter_radius_per_design_cell)
        self.cells = model.use_design_cells(self._cells_of(len(stages) == 1))
        if warm is not None:   # a warm start's x is an active-element field (``x_warm``)
            x = np.clip(self.cells.of_active(warm["x"]), 0.0, 1.0)
        elif rho0 is not None:
            x = np.clip(model.design_of(rho0), 0.0, 1.0)
        else:
            x = np.full(model.n_design, t.initial_density)
        self.const = self.robot.m2 * lengths.l1 ** 2
        self.zz1_full = float(model.element_inertia.sum())
        self.fe0 = dict(model.fe.stats)
        self.plate0 = dict(model.plate().stats) if self.vertical else None
        # stage 0 starts inside IPOPT's unmoved box (below) and on the point q* is chosen
        # at: the design model keeps that evaluation
        self.x = _inside(x, self.driver.unmoved_start(_stage_defaults(
            self._scaled(model.n_design)[3], False, _primal(0, 0, warm, rho0))))
        c0, _, _ = model.compliance(self.x, stages[0][0], stages[0][1], plate=self.vertical,
                                    design=self.design)
        critical = target.initial_critical(self.robot, self.grid, c0)
        if warm is not None:   # the previous q* first, then whatever this target adds
            critical = list(dict.fromkeys([tuple(q) for q in warm["critical"]] + critical))
        self.critical = critical
        self.history, self.total_iter, self.total_evals = [], 0, 0
        self.profile = Profile()
        self.solver_time, self.solver_calls = {}, {}
        self.lifting = {"s": 0.0, "fe_solves": 0}   # the feasible starts, between solver calls
        self.status, self.ok, self.sent = "not run", False, {}
        self.lam = None if warm is None or warm["lam_g"] is None else {
            "lam_x0": warm["lam_x"], "lam_g0": warm["lam_g"],
            "critical": [tuple(q) for q in warm["critical"]]}
        self.x_warm, self.beta_warm = self.cells.active_values(self.x), stages[0][1]
        self.nlp, self.check = None, None

    def _cells_of(self, last):
        """The stage's design cells: c x c elements in the continuation stages, one per
        element in the last (docs/MODEL.md section 10.0.1)."""
        return 1 if last else self.coarse

    def _scaled(self, nd):
        """(scale, g_scale, stop rule, IPOPT's problem defaults) for nd design variables.

        Stopping tests use max-norms: scale so that a typical variable's gradient is O(1)
        for the objective and the constraints alike.  IPOPT's filter accepts a violation
        up to theta_max_fact max(1, theta(x0)) (the sum of the rows' violations; default
        factor 1e4): here the constraint margin in g's units, independent of the mesh
        (docs/MODEL.md section 10); and IPOPT's full steps and KKT refinement."""
        t = self.t
        g_scale = float(nd)
        rule = StopRule(t.stop_rel_change, t.stop_window, t.constraint_margin, g_scale,
                        divergence=t.divergence_max_g or None)   # 0: no guard
        ipopt = merged(merged({"ipopt": {"theta_max_fact": t.constraint_margin * g_scale}},
                              FULL_STEPS), KKT_REFINEMENT)
        return nd / self.zz1_full, g_scale, rule, ipopt

    def solve_stage(self, rnd, stage, p, beta, last):
        """One continuation stage of exchange round ``rnd``: the NLP at (p, beta) on the
        stage's design cells, from a feasible start, to the stopping rule or the stage's
        iteration cap; then, between stages, the near-active configurations join q*."""
        t, model, target, log = self.t, self.model, self.target, self.log
        robot, grid, critical = self.robot, self.grid, self.critical
        if self._cells_of(last) != self.cells.c:   # the design on this stage's cells
            x_active = self.cells.active_values(self.x)
            self.cells = model.use_design_cells(self._cells_of(last))
            self.x = self.cells.of_active(x_active)
        x = self.x
        scale, g_scale, stop_rule, ipopt_defaults = self._scaled(model.n_design)
        target.prepare(robot, grid, None, critical)
        nlp = TopologyNLP(model, robot, grid, critical, target, p, beta,
                          t.constraint_margin, scale, g_scale, self.const,
                          profile=self.profile, adaptive=t.hessian == "adaptive",
                          geometric=self.geometric if beta >= t.geometric_beta_min else None,
                          design=self.design)
        self.nlp = nlp
        start = _warm_multipliers(self.lam, critical, model.n_design) \
            if self.lam and t.warm_start_multipliers else None
        # continuation stages only move the design towards the next beta; the last stage is
        # solved until the stopping rule or the iteration limit
        cap = t.max_iter_per_stage if last else \
            min(t.max_iter_continuation_stage, t.max_iter_per_stage)
        defaults = _stage_defaults(ipopt_defaults, bool(start),
                                   _primal(rnd, stage, self.warm, self.rho0))
        # IPOPT would move a start this close to a bound and evaluate the moved point (an FE
        # solve more): move it first, and keep the lift below the same cap, so that IPOPT
        # starts on the point the lift evaluated last
        box = self.driver.unmoved_start(defaults)
        x = _inside(x, box)
        # an infeasible start costs IPOPT's full steps ~100 iterations, and can wreck NLopt's
        # MMA (restore.py): lift it first
        lift_fe = 0
        if beta >= t.feasible_start_beta:
            t_lift, n_lift = time.perf_counter(), nlp.evaluations
            x, lift = feasible_start(nlp.stiffness_rows(), x, g_scale,
                                     upper=None if box is None else box[1])
            lift_fe = nlp.evaluations - n_lift
            self.lifting["s"] += time.perf_counter() - t_lift
            self.lifting["fe_solves"] += lift_fe
        else:
            lift = None
        out = self.driver.solve(nlp.as_problem(t.hessian, t.formulation), x, max_iter=cap,
                                stop_rule=stop_rule, warm=start, defaults=defaults)
        check_interrupt()
        _add_solver_time(out, self.solver_time, self.solver_calls)
        stage_iterations, stage_wall, calls = out.iterations, out.wall_s, [out.iterations]
        if out.info.get("diverged"):
            # steps taken without a line search ran away (max g / g_scale >
            # divergence_max_g): the stage ends at its best feasible iterate
            log(f"    {self.label} round {rnd} p={p:g} beta={beta:g}: diverged after "
                f"{stage_iterations} it; the stage ends at its best feasible iterate")
        # (max g at the stage's last iterate: evaluated, no FE solve)
        if not last and not out.success and cap < t.max_iter_per_stage and \
                nlp.max_g(np.clip(out.x, 0.0, 1.0)) > t.constraint_margin:
            # never sharpen an infeasible design: finish this stage first (from inside
            # IPOPT's unmoved box, so that the start IPOPT evaluates is the one recorded)
            finish = _stage_defaults(ipopt_defaults, False, True)
            out = self.driver.solve(nlp.as_problem(t.hessian, t.formulation),
                                    _inside(out.x, self.driver.unmoved_start(finish)),
                                    max_iter=t.max_iter_per_stage - cap,
                                    stop_rule=stop_rule, defaults=finish)
            _add_solver_time(out, self.solver_time, self.solver_calls)
            stage_iterations += out.iterations
            stage_wall += out.wall_s
            calls.append(out.iterations)
        x = self.x = np.clip(out.x, 0.0, 1.0)
        if rnd == 0 and beta <= t.warm_start_beta:
            self.x_warm, self.beta_warm = self.cells.active_values(x), beta
        self.status, self.ok, self.sent = out.status, out.success, out.options_sent
        if out.lam_g is not None:
            self.lam = {"lam_x0": out.lam_x, "lam_g0": out.lam_g, "critical": list(critical)}
        gmax = nlp.max_g(x)
        self.total_iter += stage_iterations
        self.total_evals += nlp.evaluations
        designs = model.designs(x, beta)
        zz = model.inertia(designs.blueprint) + self.const
        history = self.history
        history.append({"round": rnd, "penalty": p, "beta": beta, "status": self.status,
                        "iterations": stage_iterations, "solver_calls": calls,
                        "wall_s": stage_wall,
                        "zz1R_kgm2": zz, "zz1R_dilated_kgm2": nlp.zz1R(x),
                        "grayness_pct": grayness(designs.blueprint), "max_g": gmax,
                        "n_critical": len(critical), "fe_solves": nlp.evaluations,
                        "start_fe_solves": lift_fe, "start_lift": lift,
                        "design_cell_elements": self.cells.c, "n_design": model.n_design})
        log(f"    {self.label} round {rnd} p={p:g} beta={beta:g}: {self.status}, "
            f"{stage_iterations} it, "
            f"{stage_wall:.1f} s, zz1R = {zz:.5f} kg m^2, M_nd = "
            f"{history[-1]['grayness_pct']:.2f} %, max g = {gmax:+.2e}, "
            f"{len(critical)} in q*" + (f", start lifted by t = {lift:.3g}" if lift else ""))
        if not self.ok and gmax > 1e-2 and last:
            raise SolveError(f"topology {self.label}: design not satisfied: "
                             f"{self.solver_config.plugin} stopped with {self.status} at an "
                             f"infeasible design (max g = {gmax:.3g})",
                             status=self.status, stats={"history": history,
                                                        "options_sent": self.sent})
        if not last:
            # the critical set moves with the design: near-active configurations join q*
            # between continuation stages (each costs only a small robot model)
            critical += target.near_active(robot, grid, nlp.compliance_at(x), critical,
                                           t.critical_per_round, t.critical_band)

    def verify_and_exchange(self):
        """The whole grid checked for the constraint design; True when it passes (or
        nothing can join q*), else the violators join q* for another round."""
        robot, grid, critical = self.robot, self.grid, self.critical
        c_now = self.nlp.compliance_at(self.x)
        self.check = check = self.target.verify(robot, grid, c_now, critical)
        if check["satisfied"]:
            return True
        new = self.target.violators(robot, grid, c_now, critical, self.t.critical_per_round)
        self.log(f"    verification: max u_d = {in_plane_max_ud(check) * 1e3:.4f} mm > "
                 f"u_max; {len(new)} configuration(s) join q*")
        if not new:
            return True
        critical += new
        return False

    def result(self):
        """The TopologyResult of the final design, its part analysed."""
        inputs, lengths, t, model, target = self.inputs, self.lengths, self.t, self.model, \
            self.target
        robot, grid, critical, x, design = self.robot, self.grid, self.critical, self.x, \
            self.design
        p_last, b_last = self.stages[-1]
        # the in-plane 3 x 3 and, with the vertical requirement, the plate's six numbers: one
        # analysis of the final design serves the result and design_vertical
        c_all, _, comp = model.compliance(x, p_last, b_last, sensitivities=False,
                                          plate=self.vertical, design=design)
        # ``check``: the last exchange round's verdict on this very design (x is unchanged
        # since)
        verification = {"design": design, "grid": list(t.verify_grid),
                        "grid_points": int(grid.n), "u_max_m": robot.u_max, **self.check,
                        "nlp_margin_rel": t.constraint_margin}
        wall = time.perf_counter() - self.t_all
        fe = {key: model.fe.stats[key] - self.fe0[key] for key in self.fe0}
        plate_fe = None if self.plate0 is None else {
            key: model.plate().stats[key] - self.plate0[key] for key in self.plate0}
        cfg = self.solver_config
        solver = {"backend": cfg.backend, "plugin": cfg.plugin,
                  "status": self.status, "success": bool(self.ok and verification["satisfied"]),
                  "converged": bool(self.ok), "iterations": self.total_iter,
                  "fe_solves": self.total_evals,
                  "wall_s": wall, "factorisations": fe["factorisations"],
                  "source": cfg.source, "options": self.driver.options,
                  "options_sent": self.sent,
                  "casadi_version": ca.__version__, "linear_solver": model.fe.linear_solver,
                  "profile": {**_profile(fe, self.profile, self.solver_time, wall,
                                         self.total_iter, self.history, self.lifting,
                                         plate_fe),
                              "solver_call_counts": self.solver_calls}}
        if target.kind == "probability":
            solver["profile"]["probability_constraint"] = dict(target.stats)
        result = build_result(inputs, lengths, model, robot, self.k, x, b_last, comp, critical,
                              grid, verification, solver, self.history, self.lam)
        result.extra["reliability"] = target.to_dict()
        if robot.joints is not None:   # the springs the design was solved with
            result.extra["joints"] = robot.joints.to_dict()
        if self.vertical:
            # the constraint design's plate compliance: a Monte Carlo of the design (not of
            # the part) checks both requirements with it
            result.extra["design_vertical"] = {
                "design": design, "load_N": robot.vertical.fz, "limit_m": robot.vertical.u_max,
                "link_compliance": {"entries": dict(zip(ENTRIES, np.asarray(
                                        c_all[3:9], float).tolist())),
                                    "dofs": ["w", "theta_x", "theta_y"],
                                    "units": "m/N, 1/N, rad/(N m) at unit modulus scale"}}
            # the vertical requirement's members of q* (load fz)
            result.extra["critical_vertical"] = [
                {"x": float(grid.x[i]), "y": float(grid.y[i])} for i, li in critical
                if li >= len(robot.loads)]
        result.warm_start["x"], result.warm_start["beta"] = self.x_warm, self.beta_warm
        # the part the workshop cuts, re-analysed: it, not the optimiser's design, is
        # guaranteed
        part_robot = robot if robot.vertical is not None else \
            inputs.robot_data(lengths, vertical=True)
        section, result.part, result.outline_mm = analyse_part(
            model, part_robot, result.rho_physical, target, critical, grid,
            vertical_constraint=self.vertical)
        result.extra["part"] = section
        verification["part_satisfied"] = section["satisfied"]
        solver["success"] = bool(solver["success"] and section["satisfied"])
        return result


def _primal(rnd, stage, warm, rho0):
    """A stage from a previous design (IPOPT's primal warm start)."""
    return rnd > 0 or stage > 0 or warm is not None or rho0 is not None


def _stage_defaults(ipopt_defaults, with_multipliers, primal):
    """The stage's problem defaults: IPOPT's warm start from multipliers, its primal warm
    start from a previous design, or a cold start (a solver file's options win)."""
    return merged(ipopt_defaults, WARM_START if with_multipliers else
                  PRIMAL_WARM_START if primal else {})


def _inside(x, box):
    """x clipped to the solver's unmoved box (``Driver.unmoved_start``), or to [0, 1]."""
    return np.clip(x, *(box or (0.0, 1.0)))


def _add_solver_time(out, solver_time, solver_calls):
    """Sum one driver call's timers and call counts into the solve's (a stage that ends
    infeasible is finished by a second call: both count)."""
    for key, value in out.info.get("timing_s", {}).items():
        solver_time[key] = solver_time.get(key, 0.0) + value
    for key, value in out.info.get("calls", {}).items():
        solver_calls[key] = solver_calls.get(key, 0) + value


def _warm_multipliers(lam, critical, n):
    """Multipliers of the previous stage for this stage's constraints (new ones at 0);
    None where its design variables were others (another cell size)."""
    if lam["lam_x0"] is not None and np.size(lam["lam_x0"]) != n:
        return None
    old = {q: v for q, v in zip(lam["critical"], np.asarray(lam["lam_g0"]).ravel())}
    return {"lam_x0": lam["lam_x0"], "lam_g0": np.array([old.get(tuple(q), 0.0)
                                                          for q in critical])}


def _profile(fe, profile, solver_time, wall, iterations, history, lifting, plate_fe=None):
    """Where the time went (seconds and counts, measured), and the per-iteration ratio:
    of the whole solve (wall / iterations), and of the solver calls alone (the stages'
    walls / iterations; the rest is the feasible starts, the q* updates and the
    verification between them).  With the plate (``plate_fe``: its model's stats over the
    solve) the unit is one in-plane and one plate factorisation and their back-solves."""
    callbacks = sum(v for key, v in solver_time.items()
                    if key.startswith("nlp_") or key == "callback_fun")
    in_solver = float(sum(h["wall_s"] for h in history))
    factor_solve = (fe["factor_s"] + fe["solve_s"]) / max(fe["factorisations"], 1)
    plate = {}
    if plate_fe is not None:
        one_plate = (plate_fe["factor_s"] + plate_fe["solve_s"]) / \
            max(plate_fe["factorisations"], 1)
        plate = {"plate_factorisations": plate_fe["factorisations"],
                 "plate_factorisation_s": plate_fe["factor_s"],
                 "plate_back_solves_s": plate_fe["solve_s"],
                 "plate_sensitivities_s": plate_fe["sensitivity_s"],
                 "one_in_plane_factorisation_and_solve_s": factor_solve,
                 "one_plate_factorisation_and_solve_s": one_plate}
        factor_solve += one_plate
    out = {**plate,
        "fe_factorisation_s": fe["factor_s"], "fe_back_solves_s": fe["solve_s"],
        "fe_factorisations": fe["factorisations"],
        # solves of the matrix factorised just before: its back-solves only
        "fe_factor_reuses": fe["factor_reuses"], "fe_factor_reuse_s": fe["factor_reuse_s"],
        "sensitivities_s": fe["sensitivity_s"], "sensitivities": fe["sensitivities"],
        "constraint_functions_s": profile.seconds["constraint_functions"],
        "objective_s": profile.seconds["objective"],
        "hessian_s": profile.seconds["hessian"], "hessian_evaluations": profile.counts["hessian"],
        "solver_callbacks_s": callbacks,
        "solver_construction_s": solver_time.get("construct", 0.0),
        "solver_own_s": max(solver_time.get("solve", 0.0) - callbacks, 0.0),
        # a solver that times its own parts (solvers/mma.py: the whole step, the dual solves)
        **{f"{key}_s": value for key, value in solver_time.items() if key.startswith("optimizer")},
        "solver_calls_s": {k[4:] if k.startswith("nlp_") else k: v
                           for k, v in solver_time.items()
                           if k.startswith("nlp_") or k == "callback_fun"},
        "wall_s": wall, "iterations": iterations,
        "per_iteration_s": wall / max(iterations, 1),
        "one_factorisation_and_solve_s": factor_solve,
        "per_iteration_over_factorisation": wall / max(iterations, 1) / factor_solve
        if factor_solve > 0 else None,
        "solver_calls_wall_s": in_solver,
        "per_iteration_in_solver_calls_s": in_solver / max(iterations, 1),
        "per_iteration_in_solver_calls_over_factorisation":
            in_solver / max(iterations, 1) / factor_solve if factor_solve > 0 else None,
        "feasible_start_s": lifting["s"], "feasible_start_fe_solves": lifting["fe_solves"],
        "between_solver_calls_s": wall - in_solver,
    }
    return out


def build_result(inputs, lengths, model, robot, k, x, beta, comp_unit, critical, grid,
                 verification, solver, history, lam=None):
    """The TopologyResult of design ``x`` at projection sharpness ``beta``."""
    t, m, link = inputs.topology, inputs.material, inputs.link
    designs = model.designs(x, beta)
    blueprint = designs.blueprint
    ls = model.length_scale
    zz1 = model.inertia(blueprint)
    const = robot.m2 * lengths.l1 ** 2
    return TopologyResult(
        k=k, lengths=lengths, zz1R_kgm2=zz1 + const, zz1_kgm2=zz1,
        link_mass_kg=float(model.element_mass @ blueprint),
        link_compliance=comp_unit / m.E_mean_Pa, modulus_Pa=m.E_mean_Pa,
        material={"E_mean_Pa": m.E_mean_Pa, "E_std_Pa": m.E_std_Pa, "poisson": m.poisson,
                  "density_kg_m3": m.density_kg_m3, "E_distribution": m.E_distribution,
                  "E_floor_fraction": m.E_floor_fraction,
                  "distal_shear_ratio": m.distal_shear_ratio},
        distal_link={"diameter_m": inputs.robot.distal_diameter_m,
                     "wall_thickness_m": inputs.robot.distal_wall_thickness_m},
        working_mode=inputs.robot.working_mode, proximal_2_mirrored=link.proximal_2_mirrored,
        loads_N=[list(f) for f in inputs.requirements.loads_N], u_max_m=robot.u_max,
        moments=t.moments,
        critical=[{"x": float(grid.x[i]), "y": float(grid.y[i]), "load": f"f{li + 1}",
                   "force_N": list(robot.loads[li])} for i, li in critical
                  if li < len(robot.loads)],
        verification=verification, solver=solver, history=history,
        mesh={"n_elements": int(model.n), "n_design_variables": int(model.n_design),
              "element_size_m": t.element_size_m},
        simp={"penalty": t.continuation[-1], "continuation": list(t.continuation),
              "rho_min": t.rho_min, "filter_radius_m": ls.radius_m,
              "beta_continuation": list(beta_stages(t)), "beta_final": beta,
              "beta_listed": list(t.beta_continuation)},
        link_domain={"shape": "stadium", "width_m": link.width_m,
                     "hole_diameter_m": link.hole_diameter_m, "ring_width_m": link.ring_width_m,
                     "thickness_m": link.thickness_m},
        discreteness=float(np.mean((blueprint > 0.1) & (blueprint < 0.9))),
        extra={"robust": {"eta_eroded": ls.eta_eroded, "eta_blueprint": ls.eta_blueprint,
                          "eta_dilated": ls.eta_dilated, "filter_radius_m": ls.radius_m,
                          "min_member_m": ls.min_member_m, "min_hole_m": ls.min_hole_m,
                          "zz1R_eroded_kgm2": model.inertia(designs.eroded) + const,
                          "zz1R_dilated_kgm2": model.inertia(designs.dilated) + const,
                          "objective_design": "dilated",
                          "constraint_design": verification["design"],
                          "eta_cut": model.eta_cut,
                          "cut_tolerance_m": link.cut_tolerance_m},
               "grayness_pct": grayness(blueprint)},
        rho=model.embed(x), rho_physical=blueprint,
        warm_start={"x": x, "beta": beta, "lam_x": None if lam is None else lam["lam_x0"],
                    "lam_g": None if lam is None else lam["lam_g0"],
                    "critical": [tuple(q) for q in critical]})
