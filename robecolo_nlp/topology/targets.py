"""Reliability targets of problem 2: what "reliable" means for the link design.

The design enters the robot model only through the link's three compliance
numbers c = (cxx, cxy, cyy) at unit modulus (``robot``), so a target is a
function of c alone: its constraint rows g(c) with dg/dc (the NLP chains them
with dc/dx from one FE solve), its verdict on the whole workspace grid, and
the configurations that should join the exchange set q*.

* ``KTarget``: the paper's eq. 10, u_d = E|u| + k sigma|u| <= u_max at every
  (configuration, load) of q*, Taylor moments; one row per member of q*.
* ``ProbabilityTarget``: P(W > 1) <= p_fail, W the worst ratio of a deflection
  to its limit over the workspace and the requirements (|u| / u_max for each
  in-plane load, and |w_C| / u_z_max for the vertical load when the robot has
  the vertical requirement) for the four random moduli: a robot fails if either
  requirement fails, the event the Monte Carlo checker counts.  One row: a
  kernel-smoothed (1 - p') quantile of W over a fixed sample of moduli vectors,
  q(c) <= 1, with p' = ``design_fraction`` * p_fail (docs/MODEL.md section 15).
"""
from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import brentq
from scipy.special import ndtr

from ..model.moduli import ModuliLaw
from ..model.vertical import _form_ww, adjugate, leg_compliances, leg_total
from .nlp import worst_configurations

#: relative change of c (max-norm) after which a stage screens the sample again
RESCREEN_CHANGE = 0.02
#: the quantile's gradient reads the robots within this many bandwidths of it: the kernel
#: weight of the others is below exp(-12^2 / 2) = 5e-32 of the largest
GRADIENT_BAND = 12.0


class KTarget:
    kind = "k"

    def __init__(self, k):
        self.k = float(k)

    @property
    def label(self):
        return f"k={self.k:g}"

    def to_dict(self):
        return {"target": "k", "k": self.k}

    def ud_grid(self, robot, grid, c):
        return robot.ud_grid(grid, c, self.k)

    def initial_critical(self, robot, grid, c):
        return worst_configurations(self.ud_grid(robot, grid, c), [], per_load=1)

    def prepare(self, robot, grid, compliance, critical):
        """Nothing to set up: eq. 10 is deterministic in c."""

    def constraint(self, robot, grid, critical, margin):
        """c -> (g (m,), dg/dc (m, 3)): (u_d^2 - u_lim^2) / u_lim^2 per member of q*."""
        evaluate = robot.constraint_function(grid, critical, self.k, margin)
        evaluate.rows = len(critical)
        return evaluate

    def near_active(self, robot, grid, c, critical, per_round, band):
        return worst_configurations(self.ud_grid(robot, grid, c), critical,
                                    per_load=per_round, u_max=robot.limits * (1 - band))

    def violators(self, robot, grid, c, critical, per_round):
        return worst_configurations(self.ud_grid(robot, grid, c), critical, per_load=per_round,
                                    tol=0.0, u_max=robot.limits)

    def verify(self, robot, grid, c, critical=None):
        ud = self.ud_grid(robot, grid, c)
        n_in = len(robot.loads)
        worst = ud.argmax(axis=1)
        out = {
            "measure": "u_d = E|u| + k sigma|u| (Taylor), max over the grid",
            "max_ud_m": {f"f{i + 1}": float(ud[i].max()) for i in range(n_in)},
            "argmax": {f"f{i + 1}": [float(grid.x[j]), float(grid.y[j])]
                       for i, j in enumerate(worst[:n_in])},
            "satisfied": bool(np.all(ud <= robot.limits[:, None])),
        }
        if robot.vertical is not None:   # the vertical requirement's row (load fz)
            j = int(worst[n_in])
            out["vertical"] = {"max_ud_m": float(ud[n_in].max()),
                               "argmax": [float(grid.x[j]), float(grid.y[j])],
                               "u_z_max_m": robot.vertical.u_max,
                               "load_N": robot.vertical.fz,
                               "satisfied": bool(np.all(ud[n_in] <= robot.vertical.u_max))}
        return out


# --------------------------------------------------------------------------
# the deflection of sampled robots and its derivative in c
# --------------------------------------------------------------------------

def sampled_deflections(robot, grid, configs, c, e, gradient=False):
    """|u| (S, Q) of S sampled robots (moduli e, (4, S)) at Q (configuration, load) pairs,
    and with ``gradient`` d|u|/dc (S, Q, 3).

    u = K^-1 f, K = sum_i k_i n_i n_i^T, k_i = 1 / (a_i / E_p,i + b / E_d,i + s_i), a_i =
    coef_i . c, s_i the joint springs' series compliance (0: ideal joints):
    d|u|/dc = sum_i (k_i^2 / E_p,i) (n_i . v)(n_i . u) / |u| coef_i with v = K^-1 u.
    """
    cols = np.array([j for j, _ in configs], int)
    forces = np.array([robot.loads[li] for _, li in configs], float)          # (Q, 2)
    coef = grid.coef[:, :, cols]                                              # (2, 3, Q)
    a = np.einsum("ikq,k->iq", coef, np.asarray(c, float))                    # (2, Q)
    n1 = grid.units[0:2, cols]                                                # (2, Q)
    n2 = grid.units[2:4, cols]
    ep1, ep2, ed1, ed2 = (e[i][:, None] for i in range(4))                    # (S, 1)
    series = robot.joint_series(grid)   # the joint springs' s_i, not scaled by the moduli
    s1, s2 = (0.0, 0.0) if series is None else (series[0][cols], series[1][cols])
    k1 = 1.0 / (a[0] / ep1 + robot.b / ed1 + s1)                              # (S, Q)
    k2 = 1.0 / (a[1] / ep2 + robot.b / ed2 + s2)
    kxx = k1 * n1[0] ** 2 + k2 * n2[0] ** 2
    kxy = k1 * n1[0] * n1[1] + k2 * n2[0] * n2[1]
    kyy = k1 * n1[1] ** 2 + k2 * n2[1] ** 2
    inv_det = 1.0 / (kxx * kyy - kxy * kxy)
    fx, fy = forces[:, 0], forces[:, 1]
    ux = (kyy * fx - kxy * fy) * inv_det
    uy = (kxx * fy - kxy * fx) * inv_det
    norm = np.sqrt(ux * ux + uy * uy)
    if not gradient:
        return norm
    vx = (kyy * ux - kxy * uy) * inv_det
    vy = (kxx * uy - kxy * ux) * inv_det
    w1 = k1 * k1 / ep1 * (n1[0] * vx + n1[1] * vy) * (n1[0] * ux + n1[1] * uy) / norm
    w2 = k2 * k2 / ep2 * (n2[0] * vx + n2[1] * vy) * (n2[0] * ux + n2[1] * uy) / norm
    grad = w1[..., None] * coef[0].T[None] + w2[..., None] * coef[1].T[None]   # (S, Q, 3)
    return norm, grad


def _symmetric_form(m, v):
    """v^T M v for a symmetric 3x3 M given by its six entries (arrays broadcast)."""
    return (m[0] * v[0] * v[0] + m[3] * v[1] * v[1] + m[5] * v[2] * v[2]
            + 2.0 * (m[1] * v[0] * v[1] + m[2] * v[0] * v[2] + m[4] * v[1] * v[2]))


def _product(m, v):
    """M v for a symmetric 3x3 M given by its six entries and a 3-vector v."""
    return (m[0] * v[0] + m[1] * v[1] + m[2] * v[2],
            m[1] * v[0] + m[3] * v[1] + m[4] * v[2],
            m[2] * v[0] + m[4] * v[1] + m[5] * v[2])


def sampled_vertical(vertical, geom, c1, e, gradient=False):
    """|w_C| (S, Q) of S sampled robots (moduli e, (4, S)) at Q configurations (``geom``:
    the (8, Q) numbers of ``model.vertical.GEOMETRY``), and with ``gradient`` d|w_C|/dc1
    (S, Q, 6), c1 the link's six plate numbers at unit modulus.

    |w_C| = |F_z| e^T S e, S = (K_1 + K_2)^-1 = C_1 (C_1 + C_2)^-1 C_2, K_i = C_i^-1,
    C_i = P_i(c1) / E_p,i + D_i / E_d,i with P_i linear in c1 (one 3x3 inverse, as
    ``model.vertical.compliance_ww``).  dS = S K_i dC_i K_i S, so d|w_C|/dc1_m =
    |F_z| sum_i (v_i^T P_i(e_m) v_i) / E_p,i with v_1 = K_1 S e = (C_1 + C_2)^-1 C_2 e and
    v_2 = (C_1 + C_2)^-1 C_1 e."""
    geom = [np.asarray(g, float).ravel() for g in np.asarray(geom, float).reshape(8, -1)]
    terms = tuple(float(t) for t in vertical.terms)
    legs = leg_compliances(geom, tuple(float(v) for v in np.ravel(c1)), terms,
                           vertical.mirrored, vertical.joint_terms)
    ep1, ep2, ed1, ed2 = (1.0 / e[i][:, None] for i in range(4))            # (S, 1)
    c_1, c_2 = leg_total(legs[0], ep1, ed1), leg_total(legs[1], ep2, ed2)
    adj, det = adjugate(tuple(a + b for a, b in zip(c_1, c_2)))
    fz = abs(vertical.fz)
    norm = fz * _form_ww(c_1, adj, c_2) / det
    if not gradient:
        return norm
    v_1 = tuple(x / det for x in _product(adj, (c_2[0], c_2[1], c_2[2])))
    v_2 = tuple(x / det for x in _product(adj, (c_1[0], c_1[1], c_1[2])))
    grad = np.empty(norm.shape + (6,))
    for m in range(6):
        unit = tuple(1.0 if i == m else 0.0 for i in range(6))
        (p_1, _), (p_2, _) = (leg[:2] for leg in leg_compliances(geom, unit, terms,
                                                                 vertical.mirrored))
        grad[..., m] = fz * (ep1 * _symmetric_form(p_1, v_1) + ep2 * _symmetric_form(p_2, v_2))
    return norm, grad


def sampled_ratios(robot, grid, configs, c, e, gradient=False):
    """The ratio of each deflection to its limit, (S, Q), of S sampled robots at the Q
    (configuration, load) pairs ``configs`` (load index len(robot.loads): the vertical
    load), and with ``gradient`` its derivative in c (S, Q, len(c)): c = (cxx, cxy, cyy)
    and, with the vertical requirement, the plate's six numbers after them."""
    c = np.asarray(c, float).ravel()
    n_in = len(robot.loads)
    rows_in = [r for r, (_, li) in enumerate(configs) if li < n_in]
    rows_v = [r for r, (_, li) in enumerate(configs) if li >= n_in]
    if rows_v and robot.vertical is None:
        raise ValueError("sampled_ratios: a vertical configuration for a robot without the "
                         "vertical requirement")
    shape = (e.shape[1], len(configs))
    if not rows_v:   # in-plane only: no copies
        out = sampled_deflections(robot, grid, configs, c[:3], e, gradient)
        if not gradient:
            return out / robot.u_max
        grad = np.zeros(shape + (c.size,))
        grad[..., :3] = out[1] / robot.u_max
        return out[0] / robot.u_max, grad
    ratio = np.empty(shape)
    grad = np.zeros(shape + (c.size,)) if gradient else None
    if rows_in:
        got = sampled_deflections(robot, grid, [configs[r] for r in rows_in], c[:3], e,
                                  gradient)
        if gradient:
            ratio[:, rows_in] = got[0] / robot.u_max
            grad[:, rows_in, :3] = got[1] / robot.u_max
        else:
            ratio[:, rows_in] = got / robot.u_max
    geom = grid.vertical_geometry[:, [configs[r][0] for r in rows_v]]
    got = sampled_vertical(robot.vertical, geom, c[3:9], e, gradient)
    limit = robot.vertical.u_max
    if gradient:
        ratio[:, rows_v] = got[0] / limit
        grad[:, rows_v, 3:9] = got[1] / limit
        return ratio, grad
    ratio[:, rows_v] = got / limit
    return ratio


def _clamped(n, level_count, below):
    """Whether the smoothed quantile of n carried samples sits at a clamp: every carried
    sample above the level, or none."""
    target = level_count - below
    return not target > 0 or target >= n


def smoothed_quantile(w, level_count, h, below=0):
    """q with below + sum_s Phi((q - w_s) / h) = level_count (a kernel-smoothed quantile;
    ``below`` samples are known to lie below q)."""
    w = np.asarray(w, float)
    target = level_count - below

    def excess(q):
        return float(ndtr((q - w) / h).sum()) - target

    lo, hi = float(w.min()) - 10 * h, float(w.max()) + 10 * h
    if _clamped(w.size, level_count, below):   # the level is beyond every carried sample
        return lo if not target > 0 else hi
    return brentq(excess, lo, hi, xtol=1e-9 * h, rtol=1e-14)


def quantile_weights(w, q, h, level_count, below=0):
    """dq/dw_s of ``smoothed_quantile(w, level_count, h, below)`` = q (implicit
    differentiation: phi_s / sum phi, phi_s = exp(-((q - w_s) / h)^2 / 2)); none at a
    clamp, where q is a bound beyond the carried samples rather than a quantile),
    as (the robots within GRADIENT_BAND bandwidths of q, their weights): the others' phi is
    below exp(-GRADIENT_BAND^2 / 2) of the largest."""
    w = np.asarray(w, float)
    if _clamped(w.size, level_count, below):
        return np.zeros(0, int), np.zeros(0)
    phi = np.exp(-0.5 * ((q - w) / h) ** 2)
    near = np.flatnonzero(np.abs(w - q) <= GRADIENT_BAND * h)
    return near, phi[near] / phi.sum()


def _relative_change(c, last):
    """max-norm change of c relative to ``last``, per block of numbers of one kind (the
    in-plane three, the plate's six): their scales differ by orders of magnitude."""
    return max(np.max(np.abs(c[i:j] - last[i:j])) / np.max(np.abs(last[i:j]))
               for i, j in ((0, 3), (3, c.size)) if j > i)


def in_plane_max_ud(verdict):
    """The largest in-plane u_d of a verdict's ``max_ud_m`` (a probability verdict also
    carries the vertical quantile, "fz", with its own limit)."""
    return max(value for name, value in verdict["max_ud_m"].items() if name != "fz")


class ProbabilityTarget:
    """P(W > 1) <= p_fail, W the worst deflection / its limit over the workspace and the
    requirements, by a smoothed sample quantile.

    The NLP's sample: N = samples_per_failure / p' moduli vectors from the spec's law,
    drawn once with the optimiser's seed (the checker must use another).  Only the
    ``screen_factor`` * N p' samples with the largest worst deflection over q* at the
    start of each stage are carried through the stage (``prepare``); the others are
    counted as below the quantile, which ``verify`` re-checks on the whole sample.
    """

    kind = "probability"

    def __init__(self, p_fail, sample, law: ModuliLaw):
        """``sample``: the optimiser's sample settings (``[topology.probability]``);
        ``law``: the moduli's law."""
        self.p_fail = float(p_fail)
        self.p_design = sample.design_fraction * self.p_fail
        self.n_samples = int(math.ceil(sample.samples_per_failure / self.p_design))
        self.n_tail = self.p_design * self.n_samples      # expected samples above the level
        self.n_keep = min(self.n_samples, int(math.ceil(sample.screen_factor * self.n_tail)))
        # the quantile is of W, the worst deflection over its limit: the bandwidth is a
        # fraction of the limit whichever requirement is worst
        self.h = sample.bandwidth_fraction
        self.seed = sample.seed
        self.law = law
        self.sample = sample
        self._e = None
        self._active = None
        self._below = 0
        self.stats = {"prepare_s": 0.0, "prepares": 0, "evaluations": 0, "evaluate_s": 0.0}

    @property
    def label(self):
        return f"p_fail={self.p_fail:g}"

    @property
    def level_count(self):
        """Samples at or below the (1 - p') quantile."""
        return (1.0 - self.p_design) * self.n_samples

    def to_dict(self):
        return {"target": "probability", "p_fail": self.p_fail,
                "design_fraction": self.sample.design_fraction, "p_design": self.p_design,
                "samples": self.n_samples, "seed": self.seed, "moduli": self.law.to_dict(),
                "bandwidth_rel": self.h, "screened_samples": self.n_keep,
                "method": "kernel-smoothed (1 - p') sample quantile of W <= 1, W the worst "
                          "deflection / its limit over the workspace and the requirements"}

    @property
    def moduli(self):
        if self._e is None:
            self._e, self.redrawn = self.law.sample(np.random.default_rng(self.seed),
                                                    self.n_samples)
        return self._e

    def _worst_on(self, robot, grid, configs, c, e, chunk=100_000):
        out = np.empty(e.shape[1])
        for s0 in range(0, e.shape[1], chunk):
            out[s0:s0 + chunk] = sampled_ratios(robot, grid, configs, c,
                                                e[:, s0:s0 + chunk]).max(axis=1)
        return out

    def _screen(self, robot, grid, c, configs):
        """Indices of the n_keep samples with the largest worst |u| over configs, the count
        below them, and the whole sample's worst |u| over configs."""
        w = self._worst_on(robot, grid, configs, c, self.moduli)
        keep = np.argpartition(-w, self.n_keep - 1)[:self.n_keep] \
            if self.n_keep < w.size else np.arange(w.size)
        return keep, w.size - keep.size, w

    def prepare(self, robot, grid, compliance, critical):
        """Screen the sample at the stage's start design: at c = ``compliance`` now, or, with
        None, at the constraint's first evaluation (the solver's start point), so that the
        stage's first FE solve serves the screening too."""
        if compliance is None:
            self._pending = (robot, grid, tuple(critical))
            return
        self._pending = None
        t0 = time.perf_counter()
        c = np.asarray(compliance, float)
        last = self.__dict__.get("_screened_at")
        # the ranking of robots moves only with q* and with c: screen again when either does
        if last is None or last[1] != tuple(critical) or \
                _relative_change(c, last[0]) > RESCREEN_CHANGE:
            keep, self._below, _ = self._screen(robot, grid, c, critical)
            self._active = self.moduli[:, keep]
            self._screened_at = (c, tuple(critical))
            self.stats["screenings"] = self.stats.get("screenings", 0) + 1
        self.stats["prepare_s"] += time.perf_counter() - t0
        self.stats["prepares"] += 1

    def initial_critical(self, robot, grid, c):
        # the mean robot's worst per load, then what the tail robots add
        critical = worst_configurations(robot.ud_grid(grid, c, 0.0), [], per_load=1)
        self.prepare(robot, grid, c, critical)
        return critical + self._tail_configurations(robot, grid, c, critical, per_round=4)

    def constraint(self, robot, grid, critical, margin):
        """c -> (g (1,), dg/dc (1, len(c))): g = (q^2 - r^2) / r^2, q the smoothed quantile
        of W over q* of the screened sample, r = 1 - ``margin``."""
        u_lim = 1.0 - margin
        configs = list(critical)

        def evaluate(c):
            if self.__dict__.get("_pending"):
                self.prepare(robot, grid, c, configs)
            t0 = time.perf_counter()
            norm = sampled_ratios(robot, grid, configs, c, self._active)
            arg = norm.argmax(axis=1)
            w = norm[np.arange(norm.shape[0]), arg]
            q = smoothed_quantile(w, self.level_count, self.h, self._below)
            # dq/dc = sum_s (dq/dw_s) dw_s/dc over the robots that carry weight
            near, weight = quantile_weights(w, q, self.h, self.level_count, self._below)
            dq = np.zeros(np.asarray(c).size)
            for config in np.unique(arg[near]):   # each robot at its own worst configuration
                at = arg[near] == config
                _, grad = sampled_ratios(robot, grid, [configs[config]], c,
                                         self._active[:, near[at]], gradient=True)
                dq += weight[at] @ grad[:, 0]
            g = (q * q - u_lim * u_lim) / (u_lim * u_lim)
            self.stats["evaluations"] += 1
            self.stats["evaluate_s"] += time.perf_counter() - t0
            return np.array([g]), (2.0 * q / (u_lim * u_lim) * dq)[None, :]

        evaluate.rows = 1
        return evaluate

    def _grid_worst(self, robot, grid, c, e, chunk=2000):
        """Per sample and load (rows: ``robot.load_labels``): the worst deflection / its limit
        over the whole grid, and its configuration."""
        n_loads = len(robot.load_labels)
        worst = np.empty((n_loads, e.shape[1]))
        where = np.empty((n_loads, e.shape[1]), int)
        for li in range(n_loads):
            configs = [(j, li) for j in range(grid.n)]
            for s0 in range(0, e.shape[1], chunk):
                norm = sampled_ratios(robot, grid, configs, c, e[:, s0:s0 + chunk])
                where[li, s0:s0 + chunk] = norm.argmax(axis=1)
                worst[li, s0:s0 + chunk] = norm.max(axis=1)
        return worst, where

    def _tail_configurations(self, robot, grid, c, critical, per_round, u_min=None):
        """Configurations where the tail robots (the screened samples above the level, or
        above u_min, a ratio to the limit, if that is lower) are worst, not yet in q*: the
        most frequent first."""
        worst, where = self._grid_worst(robot, grid, c, self._active)
        overall = worst.max(axis=0)
        q = smoothed_quantile(overall, self.level_count, self.h, self._below)
        load = worst.argmax(axis=0)
        tail = overall >= (q if u_min is None else min(q, u_min))
        counts = {}
        for s in np.flatnonzero(tail):
            key = (int(where[load[s], s]), int(load[s]))
            if key not in critical:
                counts[key] = counts.get(key, 0) + 1
        return [key for key, _ in sorted(counts.items(), key=lambda kv: -kv[1])][:per_round]

    def near_active(self, robot, grid, c, critical, per_round, band):
        return self._tail_configurations(robot, grid, c, critical, per_round,
                                         u_min=1.0 - band)

    def violators(self, robot, grid, c, critical, per_round):
        """Called when ``verify`` failed at c: where the robots above a limit are worst."""
        return self._tail_configurations(robot, grid, c, critical, per_round,
                                         u_min=1.0 - 1e-12)

    def verify(self, robot, grid, c, critical=None, max_passes=4):
        key = (np.asarray(c, float).tobytes(), tuple(critical or ()))
        if self.__dict__.get("_verified_key") != key:
            t0 = time.perf_counter()
            self._verified = self._verify(robot, grid, c, critical, max_passes)
            self._verified_key = key
            self.stats["verify_s"] = self.stats.get("verify_s", 0.0) + time.perf_counter() - t0
            self.stats["verifications"] = self.stats.get("verifications", 0) + 1
        return dict(self._verified)

    def _verify(self, robot, grid, c, critical=None, max_passes=4):
        """On the whole sample: screened on q*, the kept robots on the whole grid.

        The screening set grows by the configurations where the near-tail kept robots are
        worst until it holds them all (a robot worst elsewhere would have been screened
        on the wrong configurations); the dropped robots are checked to stay below the
        quantile on that set."""
        configs = list(critical) if critical else \
            worst_configurations(robot.ud_grid(grid, c, 0.0), [], per_load=1)
        for _ in range(max_passes):
            keep, below, w_q = self._screen(robot, grid, c, configs)
            e = self.moduli[:, keep]
            worst, where = self._grid_worst(robot, grid, c, e)
            overall = worst.max(axis=0)
            q = smoothed_quantile(overall, self.level_count, self.h, below)
            load = worst.argmax(axis=0)
            near = np.flatnonzero(overall >= min(q, 1.0) - 5 * self.h)
            new = sorted({(int(where[load[s], s]), int(load[s])) for s in near} - set(configs))
            if not new:
                break
            configs += new
        labels, limits = robot.load_labels, robot.limits
        # per load: its own (1 - p') quantile, in metres
        per_load = {name: float(limits[li] * smoothed_quantile(
            worst[li], self.level_count, self.h, below)) for li, name in enumerate(labels)}
        failures = int(np.count_nonzero(overall > 1.0))
        n_in = len(robot.loads)
        by_requirement = {"in_plane": int(np.count_nonzero(worst[:n_in].max(axis=0) > 1.0))}
        if robot.vertical is not None:
            by_requirement["vertical"] = int(np.count_nonzero(worst[n_in] > 1.0))
        dropped = np.ones(w_q.size, bool)
        dropped[keep] = False
        dropped_above = int(np.count_nonzero(w_q[dropped] > q))
        return {
            "measure": "(1 - p') quantile of W, the worst deflection / its limit over the "
                       "grid and the requirements, of the optimiser's sample (kernel-smoothed)",
            "quantile": float(q), "max_ud_m": per_load,
            "sample_failures": failures, "sample_failure_fraction": failures / self.n_samples,
            "sample_failures_by_requirement": by_requirement,
            "p_design": self.p_design, "samples": self.n_samples,
            "screened_samples": int(keep.size), "screening_configurations": len(configs),
            "screening_complete": not new, "dropped_above_quantile": dropped_above,
            "satisfied": bool(q <= 1.0 and dropped_above == 0),
        }


def make_target(kind, value, sample=None, material=None):
    """The target of one solve: ``kind`` "k" (value = k) or "probability" (value = p_fail,
    the optimiser's sample as ``sample`` (a ``[topology.probability]`` table) says, drawn
    from ``material``'s law of the moduli)."""
    if kind == "k":
        return KTarget(value)
    if sample is None or material is None:
        raise ValueError("a probability target needs the sample settings and the material")
    return ProbabilityTarget(value, sample, ModuliLaw.from_material(material))


def target_of(obj):
    """("k", k) or ("probability", p_fail) of a target, a TopologyResult, such a pair
    itself, or a number (a k)."""
    if isinstance(obj, tuple):
        return obj
    if hasattr(obj, "kind"):
        return (obj.kind, obj.k if obj.kind == "k" else obj.p_fail)
    if hasattr(obj, "extra"):
        rel = obj.extra.get("reliability") or {}
        if rel.get("target") == "probability":
            return ("probability", float(rel["p_fail"]))
        return ("k", float(obj.k))
    return ("k", float(obj))


def target_tag(obj):
    """How a target names its files: ``k3`` (topology_k3.json) or ``p0.0002``."""
    kind, value = target_of(obj)
    return f"k{value:g}" if kind == "k" else f"p{value:g}"


def target_text(obj):
    """``k = 3`` or ``p_fail = 0.0002``, for messages."""
    kind, value = target_of(obj)
    return f"k = {value:g}" if kind == "k" else f"p_fail = {value:g}"
