"""The topology NLP at one SIMP penalty, one projection sharpness and one set q*.

min_x  f = scale * zz1(dilated design)                       (the heaviest part)
s.t.   g(c) <= 0    the reliability target's rows (``targets``) in the eroded design's
                    (the softest part's) compliance c: for k, g = g_scale (u_d^2 -
                    u_lim^2) / u_lim^2 at every (configuration, load) in q*; for a failure
                    probability, one row on a sample quantile of the worst deflection

Variables x: densities of the design (non-passive) elements.  One FE
factorisation per distinct x (cached) serves the value and the Jacobian of g
at every configuration in q* and all four moduli.  IPOPT reads the functions
as CasADi Callbacks with exact first derivatives and, with
``topology.hessian = "diagonal"``, a diagonal positive-definite Hessian of the
Lagrangian (the convex separable curvature of MMA's approximation, Svanberg
1987), so that its KKT system stays sparse.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..errors import check_interrupt
from ..solvers.drivers import Problem


def worst_configurations(ud, existing, per_load=2, tol=1e-9, u_max=None):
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


class Profile:
    """Seconds and counts of the work done per call, measured with timers."""

    KEYS = ("constraint_functions", "objective", "hessian")

    def __init__(self):
        self.seconds = {k: 0.0 for k in self.KEYS}
        self.counts = {k: 0 for k in self.KEYS}

    def add(self, key, seconds):
        self.seconds[key] += seconds
        self.counts[key] += 1


class TopologyNLP:
    """Objective, constraints, exact first derivatives and a diagonal Hessian."""

    def __init__(self, model, robot, grid, critical, target, penalty, beta, margin, scale,
                 g_scale, const, asymptote=0.5, profile=None):
        self.model, self.robot, self.penalty, self.beta = model, robot, penalty, beta
        # the reliability target's rows in c = (cxx, cxy, cyy): (g, dg/dc) (``targets``)
        self.G = target.constraint(robot, grid, critical, margin)
        self.m = self.G.rows
        self.scale, self.g_scale, self.const = scale, g_scale, const
        self.asymptote = asymptote
        self.profile = profile or Profile()
        self._key = None
        self.evaluations = 0

    def _ensure(self, x):
        key = x.tobytes()
        if key == self._key:
            return
        c, dc, _ = self.model.compliance(x, self.penalty, self.beta)
        t1 = time.perf_counter()
        g, dg_dc = self.G(c)
        self._g = self.g_scale * g
        self._dg = self.g_scale * (dg_dc @ dc)
        t2 = time.perf_counter()
        zz1, dzz1 = self.model.dilated_inertia(x, self.beta)
        self._f, self._df = self.scale * zz1, self.scale * dzz1
        t3 = time.perf_counter()
        self._c = c
        self._key = key
        self.evaluations += 1
        self.profile.add("constraint_functions", t2 - t1)
        self.profile.add("objective", t3 - t2)

    def objective(self, x):
        """(f, df/dx) at the design densities x."""
        self._ensure(x)
        return self._f, self._df

    def constraints(self, x):
        """(g, dg/dx) at the design densities x."""
        self._ensure(x)
        return self._g, self._dg

    def compliance_at(self, x):
        """(cxx, cxy, cyy) of the eroded design at x (unit modulus)."""
        self._ensure(x)
        return self._c

    def zz1R(self, x):
        """zz1R (kg m^2) of the dilated design (the objective, unscaled)."""
        return self.objective(x)[0] / self.scale + self.const

    def hessian_diagonal(self, x, lam_f, lam_g):
        """Diagonal of a convex separable approximation of the Lagrangian's Hessian.

        MMA's approximation of a function with gradient d at x, asymptotes at
        x -+ s, has the curvature 2 |d_j| / s in x_j; summed over the
        objective and the constraints with their multipliers (Svanberg 1987).
        """
        t0 = time.perf_counter()
        self._ensure(x)
        h = abs(float(lam_f)) * np.abs(self._df)
        if self.m:
            h = h + np.abs(np.asarray(lam_g, float)) @ np.abs(self._dg)
        h = (2.0 / self.asymptote) * h + 1e-12 * (np.abs(self._df).max() + 1.0)
        self.profile.add("hessian", time.perf_counter() - t0)
        return h

    def as_problem(self, hessian="diagonal"):
        """The NLP in the forms the drivers read: CasADi Callbacks (exact Jacobians,
        and the diagonal Hessian as ``hess_lag``) and the numeric functions (NLopt)."""
        n = self.model.n_design
        f_cb = NumericFunction("zz1_dilated", n, 1, lambda x: [self.objective(x)[0]],
                               lambda x: self.objective(x)[1][None, :])
        g_cb = NumericFunction("g_eroded", n, self.m, lambda x: self.constraints(x)[0],
                               lambda x: self.constraints(x)[1])
        x = ca.MX.sym("rho", n)
        problem = Problem("topology", np.zeros(n), np.ones(n), np.full(self.m, -np.inf),
                          np.zeros(self.m), casadi={"x": x, "f": f_cb(x), "g": g_cb(x)},
                          numeric=self)
        keep = [f_cb, g_cb]
        if hessian == "diagonal":
            hess = DiagonalHessian(self)
            problem.casadi_options = {"hess_lag": hess}
            problem.solver_defaults = {"casadi": {"ipopt": {"hessian_approximation": "exact"}}}
            keep.append(hess)
        else:
            problem.solver_defaults = {"casadi": {"ipopt": {
                "hessian_approximation": "limited-memory"}}}
        problem.keep_alive = keep   # CasADi holds no reference to Python Callbacks
        return problem


class NumericFunction(ca.Callback):
    """x -> y computed in Python, with its exact Jacobian (also Python)."""

    def __init__(self, name, n, m, value, jacobian):
        ca.Callback.__init__(self)
        self.n, self.m, self.value, self.jacobian = n, m, value, jacobian
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.n, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.m, 1)

    def eval(self, arg):
        check_interrupt()
        return [ca.DM(np.asarray(self.value(np.asarray(arg[0]).ravel()), float))]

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
                return ca.Sparsity.dense(outer.n, 1) if i == 0 else ca.Sparsity(outer.m, 1)

            def get_sparsity_out(self, i):
                return ca.Sparsity.dense(outer.m, outer.n)

            def eval(self, arg):
                check_interrupt()
                return [ca.DM(outer.jacobian(np.asarray(arg[0]).ravel()))]

        self._jacobian = Jacobian()  # CasADi keeps no reference to it
        return self._jacobian


class DiagonalHessian(ca.Callback):
    """IPOPT's ``hess_lag`` (x, p, lam_f, lam_g) -> triu(H): the NLP's diagonal approximation."""

    def __init__(self, nlp: TopologyNLP):
        ca.Callback.__init__(self)
        self.nlp = nlp
        self.n = nlp.model.n_design
        self.pattern = ca.Sparsity.diag(self.n)
        self.construct("hess_lag", {"enable_fd": False})

    def get_n_in(self):
        return 4

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ("x", "p", "lam_f", "lam_g")[i]

    def get_name_out(self, i):
        return "triu_hess_gamma_x_x"

    def get_sparsity_in(self, i):
        return (ca.Sparsity.dense(self.n, 1), ca.Sparsity(0, 1), ca.Sparsity.dense(1, 1),
                ca.Sparsity.dense(self.nlp.m, 1))[i]

    def get_sparsity_out(self, i):
        return self.pattern

    def eval(self, arg):
        check_interrupt()
        h = self.nlp.hessian_diagonal(np.asarray(arg[0]).ravel(), float(arg[2]),
                                      np.asarray(arg[3]).ravel())
        return [ca.DM(self.pattern, h)]
