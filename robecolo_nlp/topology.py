"""Problem 2: reliable topology optimisation of the proximal links (paper Section 4.3).

min_rho  zz1R = zz1(rho) + m2 l1^2
s.t.     g = (u_d(f_i, q, k)^2 - u_max^2) / u_max^2 <= 0   for q in q*, i = 1, 2

Flow: spec + lengths -> link FE model (fe.link), density filter, robot
stiffness and Taylor-moment model (stiffness) -> workspace grid -> NLP in
CasADi (the FE solve is a Callback with an exact adjoint Jacobian; filter,
SIMP, objective, robot assembly at q* and moments are symbolic) -> IPOPT with
SIMP continuation -> exchange loop on q* until the whole grid satisfies the
limit -> result dict.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.sparse as sp

from .errors import SolveError
from .fe.link import density_filter, link_model
from .fe.mesh import LinkDomain
from .kinematics import posture
from .stiffness import DistalLink, ReliabilityModel, deflection, leg_geometry


# --------------------------------------------------------------------------
# problem data
# --------------------------------------------------------------------------

@dataclass
class Lengths:
    l0: float
    l1: float
    l2: float
    rectangle: dict          # x_min, x_max, y_min, y_max (m)
    source: str = "paper"


@dataclass
class WorkspaceGrid:
    """Configurations at which u_d is evaluated (NumPy arrays, one per point)."""

    x: np.ndarray
    y: np.ndarray
    units: np.ndarray        # (4, n): u1x, u1y, u2x, u2y
    coef: np.ndarray         # (2, 3, n): a_i = coef[i] . (cxx, cxy, cyy)
    posture: object

    @classmethod
    def build(cls, lengths: Lengths, grid, working_mode, mirrored):
        r = lengths.rectangle
        gx, gy = np.meshgrid(np.linspace(r["x_min"], r["x_max"], grid[0]),
                             np.linspace(r["y_min"], r["y_max"], grid[1]))
        return cls.at(lengths, gx.ravel(), gy.ravel(), working_mode, mirrored)

    @classmethod
    def at(cls, lengths, x, y, working_mode, mirrored):
        x, y = np.asarray(x, float), np.asarray(y, float)
        p = posture(x, y, lengths.l0, lengths.l1, lengths.l2, working_mode)
        if np.any(p.reach1 <= 0) or np.any(p.reach2 <= 0):
            raise SolveError("topology: a workspace configuration is out of reach of the legs; "
                             "check the lengths and the rectangle")
        coef = np.stack([np.stack(leg_geometry(p, c, mirrored)) for c in np.eye(3)], axis=1)
        units = np.vstack([p.u1x, p.u1y, p.u2x, p.u2y])
        return cls(x, y, units, coef, p)

    @property
    def n(self):
        return self.x.size

    def leg_terms(self, c1):
        """(a1, a2) arrays for link compliance entries c1 = (cxx, cxy, cyy)."""
        a = np.einsum("ikn,k->in", self.coef, np.asarray(c1, float))
        return a[0], a[1]


class LinkDesignModel:
    """Everything that maps densities to the link's compliance and inertia."""

    def __init__(self, spec, l1):
        t, m = spec.topology, spec.material
        self.domain = LinkDomain(l1, t.link_width_m, t.hole_diameter_m, t.ring_width_m,
                                 t.thickness_m)
        t0 = time.perf_counter()
        self.fe = link_model(self.domain, t.element_size_m, m.poisson, t.linear_solver)
        self.mesh = self.fe.mesh
        self.build_s = time.perf_counter() - t0
        n = self.mesh.n_elements
        self.passive = self.mesh.passive
        h = density_filter(self.mesh.centres, t.filter_radius_m, t.element_size_m) \
            if t.filter_radius_m > t.element_size_m else sp.identity(n, format="csr")
        # passive (solid ring) elements keep physical density 1
        keep = sp.diags((~self.passive).astype(float))
        self.filter = (keep @ h + sp.diags(self.passive.astype(float))).tocsr()
        self.rho_min = t.rho_min
        el_mass = m.density_kg_m3 * t.thickness_m * t.element_size_m ** 2
        r2 = np.sum(self.mesh.centres ** 2, axis=1)  # squared distance to A at (0, 0)
        self.element_mass = np.full(n, el_mass)
        self.element_inertia = el_mass * (r2 + t.element_size_m ** 2 / 6.0)
        # zz1 = inertia . rho_tilde = (H^T inertia) . rho: linear in the design
        self.inertia_design = self.filter.T @ self.element_inertia
        # design variables: the non-passive elements (passive ones stay at 1)
        self.active = np.nonzero(~self.passive)[0]

    @property
    def n_design(self):
        return self.active.size

    def embed(self, x):
        rho = np.ones(self.n)
        rho[self.active] = x
        return rho

    @property
    def n(self):
        return self.mesh.n_elements

    def physical(self, rho):
        return self.filter @ rho

    def weights(self, rho, p):
        rt = self.physical(rho)
        return self.rho_min + (1.0 - self.rho_min) * np.clip(rt, 0.0, 1.0) ** p, rt

    def compliance(self, rho, p, sensitivities=True):
        """(cxx, cxy, cyy) at unit E and their gradients (3, n) w.r.t. rho."""
        w, rt = self.weights(rho, p)
        comp, dcomp = self.fe.analyse(w, sensitivities)
        c = np.array([comp[0, 0], comp[0, 1], comp[1, 1]])
        if not sensitivities:
            return c, None, comp
        dw = p * (1.0 - self.rho_min) * np.clip(rt, 1e-12, 1.0) ** (p - 1.0)
        dc_drt = np.stack([dcomp[:, 0, 0], dcomp[:, 0, 1], dcomp[:, 1, 1]]) * dw
        return c, (self.filter.T @ dc_drt.T).T, comp


# --------------------------------------------------------------------------
# reliability constraints
# --------------------------------------------------------------------------

@dataclass
class RobotData:
    lengths: Lengths
    distal: DistalLink
    b: float                     # l2 / A_distal
    m2: float                    # distal link mass (kg)
    loads: tuple                 # ((fx, fy), ...)
    u_max: float
    reliability: ReliabilityModel
    working_mode: tuple
    mirrored: bool

    @classmethod
    def from_spec(cls, spec, lengths: Lengths):
        t, m = spec.topology, spec.material
        distal = DistalLink(spec.robot.distal_diameter_m, t.distal_wall_thickness_m)
        return cls(lengths, distal, lengths.l2 / distal.area,
                   distal.mass(lengths.l2, m.density_kg_m3),
                   tuple((f[0], f[1]) for f in spec.requirements.loads_N),
                   spec.requirements.u_max_m,
                   ReliabilityModel(m.E_mean_Pa, m.E_std_Pa, t.moments),
                   spec.robot.mode_signs, t.proximal_2_mirrored)

    def ud_grid(self, grid: WorkspaceGrid, c1, k):
        """u_d (m) for each load (rows) at each grid configuration (columns)."""
        a1, a2 = grid.leg_terms(c1)
        out = []
        for f in self.loads:
            mean, std = self.reliability.evaluate(a1, a2, self.b, grid.units, f)
            out.append(mean + k * std)
        return np.array(out)

    def nominal_deflection(self, grid, c1, e):
        a1, a2 = grid.leg_terms(c1)
        return np.array([np.hypot(*deflection(grid.posture, (a1, a2), self.b, (e,) * 4, f))
                         for f in self.loads])

    def constraint_function(self, grid, critical, k, margin):
        """SX Function c (3: cxx, cxy, cyy at unit E) -> g at every (config, load) in q*."""
        c = ca.SX.sym("c", 3)
        g = ca.vertcat(*[self.constraint_expr(c, grid, i, li, k, margin) for i, li in critical])
        return ca.Function("g_reliability", [c], [g, ca.jacobian(g, c)], ["c"], ["g", "dg_dc"])

    def constraint_expr(self, cvec, grid: WorkspaceGrid, index, load_index, k, margin=0.0):
        """CasADi g for one configuration and load, in the link compliance cvec.

        The paper's g = (u_d^2 - u_max^2) / u_max^2 with u_max tightened by the
        relative ``margin``, so that IPOPT's feasibility tolerance and the
        stopping rule cannot leave u_d above the true limit.
        """
        u_lim = self.u_max * (1.0 - margin)
        coef = ca.DM(grid.coef[:, :, index])          # (2, 3)
        a = ca.mtimes(coef, cvec)
        mean, std = self.reliability.moments(a, self.b, ca.DM(grid.units[:, index]),
                                             ca.DM(self.loads[load_index]))
        ud = mean + k * std
        return (ud ** 2 - u_lim ** 2) / u_lim ** 2


# --------------------------------------------------------------------------
# the solve
# --------------------------------------------------------------------------

class StagnationStop(ca.Callback):
    """IPOPT iteration callback: stop once feasible and no longer improving.

    Topology iterates approach a 0/1 design slowly under a barrier; a design
    that is feasible (max g <= feas_tol) and whose objective changed by less
    than ``rel_tol`` over ``window`` iterations is taken as converged.  The
    final penalty stage is judged by the grid verification anyway.
    """

    def __init__(self, nx, ng, g_scale, rel_tol=2e-4, window=5, feas_tol=1e-3):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.g_scale = nx, ng, g_scale
        self.rel_tol, self.window, self.feas_tol = rel_tol, window, feas_tol
        self.objectives, self.stopped = [], False
        self.construct("stagnation_stop", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name in ("f",):
            return ca.Sparsity.dense(1)
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        f = float(arg[1])
        g = np.asarray(arg[2]).ravel()
        self.objectives.append(f)
        feasible = g.size == 0 or np.max(g) / self.g_scale <= self.feas_tol
        if feasible and len(self.objectives) > self.window:
            old = self.objectives[-1 - self.window]
            if abs(old - f) <= self.rel_tol * abs(f):
                self.stopped = True
                return [1]
        return [0]


@dataclass
class TopologyResult:
    k: float
    rho: np.ndarray
    rho_physical: np.ndarray
    compliance_unit: np.ndarray      # 3x3 at unit E
    zz1R: float
    zz1: float
    link_mass: float
    critical: list
    verification: dict
    solver: dict
    history: list = field(default_factory=list)


def _ipopt_options(solver_config, max_iter):
    opts = {k: (dict(v) if isinstance(v, dict) else v) for k, v in solver_config.options.items()}
    ip = opts.setdefault("ipopt", {})
    ip.setdefault("hessian_approximation", "limited-memory")
    ip["max_iter"] = max_iter
    ip.setdefault("print_level", 0)
    ip.setdefault("sb", "yes")
    ip.setdefault("tol", 1e-5)
    ip.setdefault("acceptable_tol", 1e-3)
    ip.setdefault("acceptable_iter", 5)
    ip.setdefault("acceptable_obj_change_tol", 1e-4)
    ip.setdefault("nlp_scaling_method", "none")
    opts.setdefault("print_time", False)
    return opts


def worst_configurations(ud, grid, existing, per_load=2, tol=1e-9, u_max=None):
    """Indices (config, load) to add: the worst per load, if not yet in q*."""
    new = []
    for li in range(ud.shape[0]):
        order = np.argsort(-ud[li])
        added = 0
        for idx in order:
            if u_max is not None and ud[li, idx] <= u_max * (1 + tol):
                break
            if (int(idx), li) not in existing and (int(idx), li) not in new:
                new.append((int(idx), li))
                added += 1
            if added >= per_load:
                break
    return new


class TopologyNLP:
    """Objective, constraints and exact first derivatives at one SIMP penalty.

    Variables x: densities of the design (non-passive) elements.  f is the
    scaled zz1R (linear in x through the filter); g the scaled reliability
    constraints at the current q*.  Values and gradients come from one FE
    factorisation per distinct x (cached).
    """

    def __init__(self, model, robot, grid, critical, k, penalty, margin, scale, g_scale, const):
        self.model, self.robot, self.penalty = model, robot, penalty
        self.G = robot.constraint_function(grid, critical, k, margin)
        self.m = len(critical)
        self.scale, self.g_scale, self.const = scale, g_scale, const
        self.df = scale * model.inertia_design[model.active]
        # constants (m2 l1^2, the passive rings) stay out of f: relative
        # stopping tests then measure the part the design can change
        self.f_const = const + float(model.inertia_design[model.passive].sum())
        self._key = None
        self.evaluations = 0

    def objective(self, x):
        return float(self.df @ x)

    def _ensure(self, x):
        key = x.tobytes()
        if key != self._key:
            c, dc, _ = self.model.compliance(self.model.embed(x), self.penalty)
            g, dg_dc = self.G(c)
            self._g = self.g_scale * np.asarray(g).ravel()
            self._dg = self.g_scale * (np.asarray(dg_dc) @ dc[:, self.model.active])
            self._c, self._dc = c, dc[:, self.model.active]
            self._key = x.copy().tobytes()
            self.evaluations += 1

    def constraints(self, x):
        self._ensure(x)
        return self._g, self._dg

    def compliance(self, x):
        self._ensure(x)
        return self._c, self._dc


class ComplianceCallback(ca.Callback):
    """CasADi view of the FE solve: design densities -> (cxx, cxy, cyy), exact Jacobian.

    It shares the NLP's cache, so one factorisation serves the value and the
    Jacobian at a point, every configuration in q* and all four moduli.
    """

    def __init__(self, nlp: "TopologyNLP"):
        ca.Callback.__init__(self)
        self.nlp = nlp
        self.construct("link_compliance", {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.nlp.model.n_design, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(3, 1)

    def eval(self, arg):
        c, _ = self.nlp.compliance(np.asarray(arg[0]).ravel())
        return [ca.DM(c)]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        outer = self

        class Jacobian(ca.Callback):
            def __init__(self):
                ca.Callback.__init__(self)
                self.construct(name, {"enable_fd": False})

            def get_n_in(self):
                return 2

            def get_n_out(self):
                return 1

            def get_sparsity_in(self, i):
                # the nominal output (input 1) is not used: structurally empty
                return ca.Sparsity.dense(outer.nlp.model.n_design, 1) if i == 0 \
                    else ca.Sparsity(3, 1)

            def get_sparsity_out(self, i):
                return ca.Sparsity.dense(3, outer.nlp.model.n_design)

            def eval(self, arg):
                _, dc = outer.nlp.compliance(np.asarray(arg[0]).ravel())
                return [ca.DM(dc)]

        self._jacobian = Jacobian()  # CasADi keeps no reference to it
        return self._jacobian


def _run_ipopt(nlp: TopologyNLP, x0, solver_config, max_iter, stop_opts):
    """IPOPT through nlpsol: the FE solve is a Callback, the rest symbolic."""
    n = nlp.model.n_design
    cb = ComplianceCallback(nlp)
    x = ca.MX.sym("rho", n)
    g = nlp.g_scale * nlp.G(cb(x))[0]
    f = ca.dot(ca.DM(nlp.df), x)
    stop = StagnationStop(n, nlp.m, nlp.g_scale, *stop_opts)
    opts = _ipopt_options(solver_config, max_iter)
    opts["iteration_callback"] = stop
    solver = ca.nlpsol("topology", "ipopt", {"x": x, "f": f, "g": g}, opts)
    res = solver(x0=x0, lbx=0.0, ubx=1.0, lbg=-np.inf, ubg=0.0)
    st = solver.stats()
    status = "Stagnation_Stop" if stop.stopped else st["return_status"]
    ok = bool(st["success"]) or stop.stopped
    return np.clip(np.asarray(res["x"]).ravel(), 0.0, 1.0), status, ok, int(st["iter_count"])


def _run_nlopt(nlp: TopologyNLP, x0, solver_config, max_iter, stop_opts):
    """NLopt's MMA/CCSAQ on the same objective, constraints and gradients."""
    import nlopt

    n = nlp.model.n_design
    opt = nlopt.opt(getattr(nlopt, solver_config.plugin), n)
    opt.set_lower_bounds(np.zeros(n))
    opt.set_upper_bounds(np.ones(n))
    history = []

    def objective(x, grad):
        if grad.size:
            grad[:] = nlp.df
        return nlp.objective(x)

    def constraints(result, x, grad):
        g, dg = nlp.constraints(x)
        result[:] = g
        if grad.size:
            grad[:, :] = dg
        history.append(nlp.objective(x))

    opt.set_min_objective(objective)
    opt.add_inequality_mconstraint(constraints, [1e-8] * nlp.m)
    options = dict(solver_config.options.get("nlopt", {}))
    opt.set_maxeval(int(options.pop("maxeval", max_iter)))
    opt.set_ftol_rel(float(options.pop("ftol_rel", stop_opts[0])))
    opt.set_xtol_rel(float(options.pop("xtol_rel", 1e-4)))
    for key, value in options.items():
        opt.set_param(key, value)
    x = opt.optimize(np.clip(x0, 0.0, 1.0))
    code = opt.last_optimize_result()
    names = {nlopt.SUCCESS: "SUCCESS", nlopt.FTOL_REACHED: "FTOL_REACHED",
             nlopt.XTOL_REACHED: "XTOL_REACHED", nlopt.MAXEVAL_REACHED: "MAXEVAL_REACHED",
             nlopt.STOPVAL_REACHED: "STOPVAL_REACHED", nlopt.MAXTIME_REACHED: "MAXTIME_REACHED"}
    return x, names.get(code, str(code)), code > 0, opt.get_numevals()


BACKENDS = {"casadi": _run_ipopt, "nlopt": _run_nlopt}


def solve_topology(spec, lengths: Lengths, k, solver_config, model=None, rho0=None,
                   log=print):
    """Solve problem 2 for one k; returns a TopologyResult (raises SolveError).

    SIMP continuation over ``topology.continuation``; then the whole
    verification grid is checked and violators join q* (exchange) until it
    passes or ``max_exchange_rounds`` is reached.
    """
    solver_config.check_problem("topology")
    t_all = time.perf_counter()
    t = spec.topology
    model = model or LinkDesignModel(spec, lengths.l1)
    robot = RobotData.from_spec(spec, lengths)
    grid = WorkspaceGrid.build(lengths, t.verify_grid, robot.working_mode, robot.mirrored)
    run = BACKENDS[solver_config.backend]
    nd = model.n_design
    x = np.full(nd, t.initial_density) if rho0 is None else np.clip(rho0[model.active], 0, 1)
    const = robot.m2 * lengths.l1 ** 2
    zz1_full = float(model.element_inertia.sum())
    # stopping tests use max-norms: scale so that a typical element's
    # gradient is O(1) for the objective and the constraints alike
    scale, g_scale = nd / zz1_full, float(nd)
    stop_opts = (t.stop_rel_change, t.stop_window, t.constraint_margin)

    c0, _, _ = model.compliance(model.embed(x), t.continuation[0], sensitivities=False)
    critical = worst_configurations(robot.ud_grid(grid, c0, k), grid, [], per_load=1)
    history, total_iter, total_evals = [], 0, 0
    fact0 = model.fe.stats["factorisations"]
    status, ok = "not run", False
    stages = list(t.continuation)
    for rnd in range(t.max_exchange_rounds + 1):
        for p in stages:
            nlp = TopologyNLP(model, robot, grid, critical, k, p, t.constraint_margin,
                              scale, g_scale, const)
            t0 = time.perf_counter()
            x, status, ok, its = run(nlp, x, solver_config, t.max_iter_per_stage, stop_opts)
            wall = time.perf_counter() - t0
            gmax = float(np.max(nlp.constraints(x)[0])) / g_scale
            total_iter += its
            total_evals += nlp.evaluations
            zz = nlp.objective(x) / scale + nlp.f_const
            history.append({"round": rnd, "penalty": p, "status": status, "iterations": its,
                            "wall_s": wall, "zz1R_kgm2": zz, "max_g": gmax,
                            "n_critical": len(critical), "fe_solves": nlp.evaluations})
            log(f"    k={k:g} round {rnd} p={p:g}: {status}, {its} it, {wall:.1f} s, "
                f"zz1R = {zz:.5f} kg m^2, max g = {gmax:+.2e}")
            if not ok and gmax > 1e-2:
                raise SolveError(f"topology k={k}: {solver_config.plugin} stopped with "
                                 f"{status} at an infeasible design (max g = {gmax:.3g})",
                                 status=status)
        stages = [t.continuation[-1]]  # later rounds: final penalty only
        c_fin, _, _ = model.compliance(model.embed(x), t.continuation[-1], sensitivities=False)
        ud = robot.ud_grid(grid, c_fin, k)
        if np.all(ud <= robot.u_max):
            break
        new = worst_configurations(ud, grid, critical, per_load=2, tol=0.0, u_max=robot.u_max)
        log(f"    verification: max u_d = {ud.max() * 1e3:.4f} mm > u_max; "
            f"{len(new)} configuration(s) join q*")
        if not new:
            break
        critical += new
    rho = model.embed(x)
    c_fin, _, comp = model.compliance(rho, t.continuation[-1], sensitivities=False)
    ud = robot.ud_grid(grid, c_fin, k)
    rt = model.physical(rho)
    zz1 = float(model.element_inertia @ rt)
    verification = {
        "grid": list(t.verify_grid), "grid_points": int(grid.n),
        "max_ud_m": {f"f{i + 1}": float(ud[i].max()) for i in range(ud.shape[0])},
        "argmax": {f"f{i + 1}": [float(grid.x[j]), float(grid.y[j])]
                   for i, j in enumerate(ud.argmax(axis=1))},
        "u_max_m": robot.u_max,
        "satisfied": bool(np.all(ud <= robot.u_max)),
        "nlp_margin_rel": t.constraint_margin,
    }
    n_fact = model.fe.stats["factorisations"] - fact0
    solver = {"backend": solver_config.backend, "plugin": solver_config.plugin,
              "status": status, "success": bool(ok and verification["satisfied"]),
              "iterations": total_iter, "fe_solves": total_evals,
              "wall_s": time.perf_counter() - t_all, "factorisations": n_fact,
              "source": solver_config.source, "options": solver_config.options,
              "casadi_version": ca.__version__, "linear_solver": model.fe.linear_solver}
    return TopologyResult(
        k=k, rho=rho, rho_physical=rt, compliance_unit=comp, zz1R=zz1 + const, zz1=zz1,
        link_mass=float(model.element_mass @ rt),
        critical=[{"x": float(grid.x[i]), "y": float(grid.y[i]), "load": f"f{li + 1}",
                   "force_N": list(robot.loads[li])} for i, li in critical],
        verification=verification, solver=solver, history=history)
