"""Svanberg's Method of Moving Asymptotes in NumPy: min f(x) s.t. g_i(x) <= 0, xmin <= x <= xmax.

The classic method (Svanberg 1987, in the form of his 2007 ``mmasub.m``), one
evaluation of f, g and their gradients per outer iteration:

1. *Asymptotes* L < x < U (``asymptotes``): at the first two iterations
   x -+ asy_init (xmax - xmin); then per variable, the distance to x grows by
   asy_incr where x moved the same way twice, shrinks by asy_decr where it
   oscillated, clamped to 0.01 ... 10 box widths.
2. *Approximation* (``approximate``): every function h (f and each g_i) is
   replaced by the convex separable
   h~(x) = r + sum_j p_j / (U_j - x_j) + q_j / (x_j - L_j),
   p_j = (U_j - x_j)^2 (1.001 h'_j+ + 0.001 h'_j- + raa0 / (xmax - xmin)_j),
   q_j the same with the signs swapped (Svanberg 2007: the small terms make
   every h~ strictly convex); it agrees with h and h' at x.  Each x_j is kept
   in [alpha_j, beta_j]: 10 % of the way to an asymptote, at most ``move`` box
   widths from x, and inside the box.
3. *Subproblem*  min f~(x) + sum_i c_i y_i + d_i y_i^2 / 2  s.t.  g~_i(x) - y_i <= 0,
   y >= 0, alpha <= x <= beta.  The artificial y_i (Svanberg's a0 = 1, a_i = 0,
   so his z is 0 at the optimum and is left out) keep it feasible when the
   linearised constraints are not; a large c_i makes y = 0 whenever possible.
   Before it is solved, the objective and every constraint row are divided by
   their size at x (and c, d follow): the same subproblem, whose dual no longer
   depends on how the caller scaled f and g.
4. *Dual* (``solve_dual``): for multipliers lam >= 0 the Lagrangian separates,
   x_j(lam) and y_i(lam) are closed form, and the concave dual W(lam) is
   maximised by an interior-point Newton method in the m multipliers only (as
   the dual solver of Aage's TopOpt_in_PETSc MMA.cc): each Newton step costs a
   few passes over the m x n coefficients and one m x m solve, no loop over the
   n variables.  Warm-started from the previous iteration's multipliers.

``minimize`` runs the outer loop with a caller's stopping test.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

#: Svanberg (2007, mmasub.m): how far alpha/beta stay from the asymptotes, and the
#: absolute term that keeps p and q positive where a gradient is zero
ALBEFA = 0.1
RAA0 = 1e-5
#: asymptote distances are clamped to this many box widths (mmasub.m)
ASY_MIN, ASY_MAX = 0.01, 10.0


@dataclass(frozen=True)
class MMAOptions:
    """The method's parameters: Svanberg's mmasub.m values for the asymptotes, c, d and
    the final barrier parameter; a move limit of half the box.  The shipped solver file
    sets its own (solvers_config/mma_numpy.toml; ranges: config.MMA_OPTIONS)."""

    move: float = 0.5          # move limit, in box widths
    asy_init: float = 0.5      # first asymptote distance, in box widths
    asy_incr: float = 1.2      # widen where a variable moved the same way twice
    asy_decr: float = 0.7      # narrow where it oscillated
    c: float = 1000.0          # linear cost of the artificial variables y_i
    d: float = 1.0             # quadratic cost of y_i (> 0: y(lam) is then unique)
    sub_tol: float = 1e-7      # final barrier parameter of the dual solve (mmasub's epsimin)
    sub_max_iter: int = 300    # Newton steps per dual solve, all barrier levels together


@dataclass
class Subproblem:
    """The convex separable approximation at one point (step 2 of the module doc)."""

    low: np.ndarray
    upp: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    p0: np.ndarray             # (n,) objective, divided by obj_scale
    q0: np.ndarray
    P: np.ndarray              # (m, n) constraints, in the caller's units: row i is divided
    Q: np.ndarray              #   by row_scale[i] where it is used (an m-vector operation)
    b: np.ndarray              # (m,) the normalised constraints read
                               #   (P/(U-x) + Q/(x-L)) / row_scale - y <= b
    c: np.ndarray              # (m,) costs of the normalised y
    d: np.ndarray
    row_scale: np.ndarray      # (m,) the caller's multipliers are lam * obj_scale / row_scale
    obj_scale: float

    def y_of(self, lam):
        return np.maximum(lam - self.c, 0.0) / self.d

    def constraints(self, x):
        """The normalised constraints' variable part: the subproblem asks
        constraints(x) - y <= b."""
        return (_rows(self.P, 1.0 / (self.upp - x))
                + _rows(self.Q, 1.0 / (x - self.low))) / self.row_scale

    def objective(self, x):
        """The normalised objective without its constant."""
        return _dot(self.p0, 1.0 / (self.upp - x)) + _dot(self.q0, 1.0 / (x - self.low))


def asymptotes(iteration, x, x1, x2, low, upp, xmin, xmax, opts: MMAOptions):
    """(L, U) for the subproblem at x; ``iteration`` counts from 1, x1 and x2 are the
    previous two iterates, low and upp the previous asymptotes."""
    width = xmax - xmin
    if iteration <= 2:
        return x - opts.asy_init * width, x + opts.asy_init * width
    trend = (x - x1) * (x1 - x2)
    factor = np.where(trend > 0, opts.asy_incr, np.where(trend < 0, opts.asy_decr, 1.0))
    low = np.clip(x - factor * (x1 - low), x - ASY_MAX * width, x - ASY_MIN * width)
    upp = np.clip(x + factor * (upp - x1), x + ASY_MIN * width, x + ASY_MAX * width)
    return low, upp


def approximate(x, df, g, dg, low, upp, xmin, xmax, opts: MMAOptions):
    """The subproblem at x (f's gradient df (n,), g (m,), dg (m, n)), normalised."""
    width = np.maximum(xmax - xmin, 1e-5)
    alpha = np.maximum.reduce([low + ALBEFA * (x - low), x - opts.move * width, xmin])
    beta = np.minimum.reduce([upp - ALBEFA * (upp - x), x + opts.move * width, xmax])
    ux, xl = upp - x, x - low
    ux2, xl2 = ux * ux, xl * xl
    floor = RAA0 / width

    def coefficients(grad):
        """p = (1.001 h+ + 0.001 h- + floor) (U - x)^2, q = (0.001 h+ + 1.001 h- + floor)
        (x - L)^2, written 0.501 |h| + floor -+ h / 2: few passes over an (m, n) grad."""
        base = np.abs(grad)
        base *= 0.501
        base += floor
        half = 0.5 * grad
        p = base + half
        p *= ux2
        base -= half
        base *= xl2
        return p, base

    p0, q0 = coefficients(df)
    P, Q = coefficients(dg)
    uxinv, xlinv = 1.0 / ux, 1.0 / xl
    # Rows in units of their own size at x (the sum of their positive terms), the
    # objective too: the same subproblem (c and d follow, below), but the dual's
    # barrier and tolerances no longer depend on how the caller scaled f and g
    # (measured: a disconnected design gave constraint terms of 1e11 and the unscaled
    # dual stalled)
    obj_scale = _dot(p0, uxinv) + _dot(q0, xlinv)
    row_scale = _rows(P, uxinv) + _rows(Q, xlinv)
    return Subproblem(low, upp, alpha, beta, p0 / obj_scale, q0 / obj_scale, P, Q,
                      1.0 - g / row_scale, opts.c * row_scale / obj_scale,
                      opts.d * row_scale ** 2 / obj_scale, row_scale, obj_scale)


@dataclass
class DualSolution:
    """The subproblem's solution, y and lam in the caller's units of f and g."""

    x: np.ndarray
    y: np.ndarray
    lam: np.ndarray
    newton_steps: int
    residual: float            # max |grad phi| at the end (rows normalised)
    converged: bool


# Products over the n variables.  OpenBLAS runs a dot product of more than 10 000
# elements, and larger matrix-vector and matrix products, on several threads; with the
# other core busy, a threaded call waits for a scheduler slice (measured, n = 19 747:
# 7-8 ms for one dot product or one 24 x n matrix-vector product, against 0.01 and
# 0.2 ms single-threaded), so these use einsum's own loops, and the m x m Gram matrix
# is summed over column blocks small enough for OpenBLAS to keep on one thread.

def _rows(M, v):
    """M @ v for (m, n) M and (n,) v."""
    return np.einsum("ij,j->i", M, v)


def _combine(lam, M):
    """lam @ M for (m,) lam and (m, n) M."""
    return np.einsum("i,ij->j", lam, M)


def _dot(a, b):
    return float(np.einsum("i,i->", a, b))


#: OpenBLAS keeps a product of m x k by k x m on one thread while m m k < 2^18 (its
#: 65 536 x GEMM_MULTITHREAD_THRESHOLD, 4 by default)
GRAM_FLOPS = 2 ** 18 - 1


def _gram(A, B):
    """A @ B.T for wide (m, n) A and B, in column blocks."""
    block = max(16, GRAM_FLOPS // A.shape[0] ** 2)
    out = A[:, :block] @ B[:, :block].T
    for s in range(block, A.shape[1], block):
        out += A[:, s:s + block] @ B[:, s:s + block].T
    return out


#: each barrier level divides eps by this
EPS_FACTOR = 0.1


class _DualPoint:
    """The dual at one lam: x(lam), y(lam), W(lam) and grad W(lam) = g~(x(lam)) - y(lam) - b,
    the subproblem's constraint values (<= 0 where feasible).  x_j(lam) minimises the
    Lagrangian over [alpha_j, beta_j]: where (p0 + lam P)_j / (U_j - x_j)^2 =
    (q0 + lam Q)_j / (x_j - L_j)^2, clipped."""

    def __init__(self, sub, lam):
        self.lam = lam
        per_row = lam / sub.row_scale
        self.pl = sub.p0 + _combine(per_row, sub.P)
        self.ql = sub.q0 + _combine(per_row, sub.Q)
        sp, sq = np.sqrt(self.pl), np.sqrt(self.ql)
        self.x = np.clip((sp * sub.low + sq * sub.upp) / (sp + sq), sub.alpha, sub.beta)
        self.uxinv = 1.0 / (sub.upp - self.x)
        self.xlinv = 1.0 / (self.x - sub.low)
        self.y = sub.y_of(lam)
        self.grad = (_rows(sub.P, self.uxinv) + _rows(sub.Q, self.xlinv)) / sub.row_scale \
            - self.y - sub.b
        # the Lagrangian at (x(lam), y(lam)): f~ + c y + d y^2 / 2 + lam . grad
        self.W = (_dot(sub.p0, self.uxinv) + _dot(sub.q0, self.xlinv)
                  + float(sub.c @ self.y + 0.5 * sub.d @ self.y ** 2 + lam @ self.grad))

    def curvature(self, sub):
        """-d^2 W / d lam^2 (m x m, positive semi-definite)."""
        # x(lam) is clipped: only variables strictly inside [alpha, beta] move with lam
        # (measured at 1 mm: 2-4 % of them, most sit at a move limit or a bound)
        inside = np.flatnonzero((self.x > sub.alpha) & (self.x < sub.beta))
        uxinv, xlinv = self.uxinv[inside], self.xlinv[inside]
        uxinv2, xlinv2 = uxinv * uxinv, xlinv * xlinv
        hess_x = 2.0 * (self.pl[inside] * uxinv2 * uxinv + self.ql[inside] * xlinv2 * xlinv)
        G = sub.P[:, inside] * uxinv2 - sub.Q[:, inside] * xlinv2     # dg~/dx at x(lam)
        G /= sub.row_scale[:, None]
        A = _gram(G / hess_x, G)
        A[np.diag_indices_from(A)] += (self.lam > sub.c) / sub.d
        return A


#: Armijo constant and the number of step halvings of the dual line search
ARMIJO, HALVINGS = 1e-4, 40


def _step_to_boundary(lam, direction):
    """The largest step <= 1 that keeps 1 % of every lam_i > 0."""
    shrink = (-direction / lam).max()
    return min(1.0, 0.99 / shrink) if shrink > 0 else 1.0


def solve_dual(sub: Subproblem, opts: MMAOptions, lam0=None) -> DualSolution:
    """Maximise the concave dual W(lam) over lam >= 0 by a barrier method in the m
    multipliers: phi(lam) = W(lam) + eps sum log lam, eps from 1 down to ``sub_tol`` by
    factors of 10 (from a previous subproblem's lam: at ``sub_tol`` at once).  At each
    level, damped Newton steps (lam kept positive; an ascent of phi or a smaller
    residual) until |grad phi| <= 0.9 eps: every constraint of the normalised
    subproblem within 0.9 eps of its central-path slack eps / lam_i (Svanberg's
    subsolv rule).

    The Newton matrix is m x m:  G_F diag(1/D_F) G_F^T + diag([lam > c] / d) + diag(s / lam),
    with G = dg~/dx and D = d^2 L / dx^2 over the variables strictly inside
    [alpha, beta] (x(lam) is clipped, so the others do not move with lam), and s
    each constraint's slack (see below).  Falls back to a cold start when a warm
    start does not converge."""
    m = sub.b.size
    if m == 0:
        point = _DualPoint(sub, np.zeros(0))
        return DualSolution(point.x, point.y, point.lam, 0, 0.0, True)
    to_caller = sub.obj_scale / sub.row_scale      # multipliers in the caller's units
    if lam0 is None:
        lam, eps = np.ones(m), 1.0
    else:
        # the multipliers move little from one outer iteration to the next: start at the
        # last barrier level (measured on the topology problem: 2-5 Newton steps against
        # 13-17 from eps = 1 for the same x to 1e-10)
        eps = opts.sub_tol
        lam = np.maximum(lam0 / to_caller, eps)
    point = _DualPoint(sub, lam)
    steps, converged = 0, True
    while True:
        grad = point.grad + eps / point.lam
        while np.abs(grad).max() > 0.9 * eps:
            if steps >= opts.sub_max_iter:
                converged = False
                break
            steps += 1
            # Two Newton matrices on the same -d^2 W: with the barrier's curvature eps / lam^2
            # replaced by slack / lam (the primal-dual matrix, mu = the constraint's slack),
            # whose step sends a multiplier straight to its central value eps / slack (the
            # pure barrier step moves one by at most 2x per step from below: measured 8-10
            # steps per barrier level) and lets a violated constraint's grow 100x per step;
            # and, where that step runs into lam = 0, the barrier's own curvature wherever
            # it is larger, which is never too small (nearly equal constraint rows leave
            # -d^2 W singular and the first step zig-zags: measured 129 steps)
            A = point.curvature(sub)
            diagonal = np.diag_indices_from(A)
            A_pd = A.copy()
            A_pd[diagonal] += np.maximum(-point.grad, 1e-2 * eps / point.lam) / point.lam
            direction = np.linalg.solve(A_pd, grad)
            step = _step_to_boundary(point.lam, direction)
            if step < 0.5:
                A[diagonal] += np.maximum(-point.grad, eps / point.lam) / point.lam
                direction = np.linalg.solve(A, grad)
                step = _step_to_boundary(point.lam, direction)
            # accept an ascent of phi, or (where phi is too large for its change to show
            # in double precision) a smaller residual
            phi = point.W + eps * np.log(point.lam).sum()
            ascent, norm = ARMIJO * float(grad @ direction), float(grad @ grad)
            for _ in range(HALVINGS):
                trial = _DualPoint(sub, point.lam + step * direction)
                grad_t = trial.grad + eps / trial.lam
                if trial.W + eps * np.log(trial.lam).sum() >= phi + step * ascent or \
                        float(grad_t @ grad_t) < norm:
                    break
                step *= 0.5
            else:
                converged = False      # no progress left at this precision
                break
            point, grad = trial, grad_t
        if eps <= opts.sub_tol or not converged:
            break
        eps = max(EPS_FACTOR * eps, opts.sub_tol)
    if not converged and lam0 is not None:
        cold = solve_dual(sub, opts)
        cold.newton_steps += steps
        return cold
    return DualSolution(point.x, point.y * sub.row_scale, point.lam * to_caller, steps,
                        float(np.abs(grad).max()), converged)


def kkt_residual(x, df, g, dg, lam, xmin, xmax):
    """Max-norm of the original problem's KKT conditions at x with multipliers lam:
    the projected gradient of the Lagrangian on the box, lam_i g_i, and max(g, 0)."""
    grad = df + (_combine(lam, dg) if g.size else 0.0)
    stationarity = np.abs(x - np.clip(x - grad, xmin, xmax)).max()
    if not g.size:
        return float(stationarity)
    return float(max(stationarity, np.abs(lam * g).max(), max(g.max(), 0.0)))


@dataclass
class MMAResult:
    x: np.ndarray
    f: float
    g: np.ndarray
    iterations: int            # subproblems solved (= evaluations after the start)
    stopped: str | None        # the stopping test's reason, or None at the iteration limit
    lam: np.ndarray
    kkt: float
    newton_steps: int          # dual Newton steps, all subproblems
    dual_failures: int         # subproblems whose dual solve hit sub_max_iter
    optimizer_s: float         # time in asymptotes, approximation and dual solves
    dual_s: float              # of which the dual solves


def minimize(evaluate, x0, xmin, xmax, max_iter, stop, opts: MMAOptions = MMAOptions(),
             on_iteration=None):
    """MMA from x0.  ``evaluate(x) -> (f, df, g, dg)``; ``stop(k, f, g, kkt) -> reason or
    None`` is asked after every evaluation (k = 0 at x0); ``on_iteration()`` is called
    before each subproblem (an interrupt check).  Returns an ``MMAResult``; the point
    returned is the last one evaluated, with its f and g."""
    xmin = np.broadcast_to(np.asarray(xmin, float), np.shape(x0)).copy()
    xmax = np.broadcast_to(np.asarray(xmax, float), np.shape(x0)).copy()
    x = np.clip(np.asarray(x0, float), xmin, xmax)
    f, df, g, dg = evaluate(x)
    m = g.size
    lam = np.zeros(m)
    kkt = kkt_residual(x, df, g, dg, lam, xmin, xmax)
    x1 = x2 = low = upp = None
    steps = failures = 0
    opt_s = dual_s = 0.0
    reason = stop(0, f, g, kkt)
    k = 0
    while reason is None and k < max_iter:
        if on_iteration is not None:
            on_iteration()
        k += 1
        t0 = time.perf_counter()
        low, upp = asymptotes(k, x, x1, x2, low, upp, xmin, xmax, opts)
        sub = approximate(x, df, g, dg, low, upp, xmin, xmax, opts)
        t1 = time.perf_counter()
        sol = solve_dual(sub, opts, lam0=lam if k > 1 else None)
        t2 = time.perf_counter()
        opt_s += t2 - t0
        dual_s += t2 - t1
        steps += sol.newton_steps
        failures += not sol.converged
        x2, x1, x, lam = x1, x, sol.x, sol.lam
        f, df, g, dg = evaluate(x)
        kkt = kkt_residual(x, df, g, dg, lam, xmin, xmax)
        reason = stop(k, f, g, kkt)
    return MMAResult(x, f, g, k, reason, lam, kkt, steps, failures, opt_s, dual_s)
