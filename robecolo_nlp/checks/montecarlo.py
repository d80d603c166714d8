"""NumPy Monte Carlo checker of an optimised robot (paper Section 6.2).

Independent of the optimiser's code path: it reads only a topology result
(``TopologyResult``: the link compliance *matrix*, lengths, workspace, loads,
material) and rotates it into each leg with
explicit 2x2 matrices, assembles K = sum_i u_i u_i^T / c_i and solves for
every sampled robot (four moduli each) at every configuration of the
workspace grid, both loads.  When the result's part has a vertical section
(``part.vertical``: the part's 3x3 compliance on (w, theta_x, theta_y), the
vertical load and limit), the same robots are also checked out of the plane:
the worst |u_z| of C under the vertical load over the same grid, by the NumPy
functions of ``model.vertical`` (the model layer, not the optimiser's code).
A robot is unacceptable when its worst in-plane deflection exceeds u_max, or
its worst vertical deflection exceeds the vertical limit, anywhere on the grid.

Sampling: the result's moduli law (``model.moduli.ModuliLaw``): normal per
link, independent, redrawn at or below ``floor_fraction * mean`` (physically
impossible, P = Phi(-6.25 * 0.95) ~ 1e-9 for beech; the number redrawn is
reported), or lognormal with the same mean and sd.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import SolveError, SpecError
from ..files import read_result, write_json
from ..model import vertical as vmodel
from ..model.joints import JointStiffness
from ..model.kinematics import posture
from ..model.moduli import ModuliLaw
from ..model.stiffness import DistalLink
from ..spec import WORKING_MODES, Table
from ..topology.result import Record, key



@dataclass
class VerticalDescription:
    """The vertical requirement of a result's part (``part.vertical``)."""

    #: the part's compliance on (w, theta_x, theta_y) at unit modulus scale, as the six
    #: ``model.vertical.ENTRIES`` (the compliance is c1 / E)
    c1: tuple
    #: ``model.vertical.DistalBeam.terms()`` of the distal legs
    terms: tuple
    load_N: float
    limit_m: float
    shear_ratio: float
    #: where ``shear_ratio`` came from: "material" (the result's) or "default"
    shear_ratio_from: str = "material"

    @classmethod
    def from_result(cls, result, section, label="part.vertical"):
        """From a ``TopologyResult`` and its ``part.vertical`` section, or another section of
        that form named ``label``.  Validated here for what the checker uses: a section
        set on a result after it was read is checked too, and the compliance must be
        positive definite."""
        t = Table(section, label)
        load = t.number("load_N", low=0.0, low_open=True, unit="N")
        limit = t.number("limit_m", low=0.0, low_open=True, unit="m")
        entries = t.table("link_compliance").table("entries")
        c1 = tuple(entries.number(name) for name in vmodel.ENTRIES)
        ww, wx, wy, xx, xy, yy = c1
        eig = np.linalg.eigvalsh(np.array([[ww, wx, wy], [wx, xx, xy], [wy, xy, yy]]))
        if not eig.min() > 0:
            raise SpecError(f"{label}.link_compliance.entries: not positive definite "
                            f"(eigenvalues {', '.join(f'{e:.3g}' for e in eig)}); not a "
                            f"compliance")
        if "distal_shear_ratio" in result.material:
            ratio = Table(result.material, "material").number("distal_shear_ratio",
                                                              low=0.01, high=0.5)
            origin = "material"
        else:   # results written before the material recorded it
            ratio, origin = vmodel.DEFAULT_SHEAR_RATIO, "default"
        link = DistalLink(result.distal_link["diameter_m"],
                          result.distal_link.get("wall_thickness_m"))
        terms = vmodel.DistalBeam(result.lengths.l2, link, ratio).terms()
        return cls(c1, tuple(float(x) for x in terms), load, limit, ratio, origin)


@dataclass
class RobotDescription:
    """What the checker needs, read from a topology result JSON."""

    l0: float
    l1: float
    l2: float
    rectangle: dict
    working_mode: tuple
    link_compliance: np.ndarray   # 3x3 at modulus_Pa, link frame
    modulus_Pa: float
    distal_area: float
    mirrored: bool
    e_mean: float
    e_std: float
    u_max: float
    loads: tuple
    k: float
    critical: list

    #: which link compliance the checker used ("part": the part as cut, re-analysed)
    source: str = "design"
    law: ModuliLaw | None = None
    #: the probability target the design was made for (None: a k design)
    p_fail: float | None = None
    optimiser_seed: int | None = None
    #: the vertical requirement (None: not checked, ``vertical_skipped`` says why)
    vertical: VerticalDescription | None = None
    vertical_skipped: str | None = None
    #: the joint and drive springs the design was solved with (None: ideal joints)
    joints: JointStiffness | None = None

    @classmethod
    def from_result(cls, result, use_part=True):
        """From a ``TopologyResult`` (validated when it was read): the part's compliance
        (``part.link_compliance``, the part as cut) when the result has one, and the
        part's vertical requirement (``part.vertical``) when the part has one."""
        part = result.extra.get("part") if use_part else None
        vertical, skipped = None, None
        design_vertical = result.extra.get("design_vertical")
        if part is None and use_part is False and design_vertical is not None:
            # the design's own plate compliance (a design solved with the vertical
            # requirement records it)
            vertical = VerticalDescription.from_result(result, design_vertical,
                                                       "design_vertical")
        elif part is None:
            skipped = ("the design's compliance is checked (--compliance design) and the "
                       "result has no design plate compliance (solved without the vertical "
                       "requirement)" if use_part is False
                       else "the result has no part section")
        elif part.get("vertical") is None:
            skipped = "the result's part has no vertical section (an older result)"
        else:
            vertical = VerticalDescription.from_result(result, part["vertical"])
        target = result.extra.get("reliability") or {}
        if part is not None:
            compliance = np.asarray(part["link_compliance"]["matrix"], float)
            modulus, source = part["link_compliance"]["modulus_Pa"], "part"
        else:
            compliance, modulus, source = np.asarray(result.link_compliance), \
                result.modulus_Pa, "design"
        d = result.distal_link["diameter_m"]
        wall = result.distal_link.get("wall_thickness_m")
        area = math.pi * d * d / 4 if wall is None else math.pi * (d * d - (d - 2 * wall) ** 2) / 4
        ln = result.lengths
        return cls(
            l0=ln.l0, l1=ln.l1, l2=ln.l2, rectangle=ln.rectangle,
            working_mode=WORKING_MODES[result.working_mode],
            link_compliance=compliance, modulus_Pa=modulus,
            distal_area=area, mirrored=result.proximal_2_mirrored,
            e_mean=result.material["E_mean_Pa"], e_std=result.material["E_std_Pa"],
            u_max=result.u_max_m, loads=tuple((f[0], f[1]) for f in result.loads_N),
            k=result.k, critical=result.critical, source=source,
            law=ModuliLaw.from_material(result.material),
            p_fail=target.get("p_fail"), optimiser_seed=target.get("seed"),
            vertical=vertical, vertical_skipped=skipped, joints=_joints_of(result))


# --------------------------------------------------------------------------
# the report
# --------------------------------------------------------------------------

WHAT = "a Monte Carlo report (montecarlo --json)"


class Statistics(Record):
    """Of the worst deflection of every robot (m)."""

    mean: float = key(required=True, low=0.0, unit="m")
    std: float = key(required=True, low=0.0, unit="m")
    p99: float = key(required=True, low=0.0, unit="m")
    max: float = key(required=True, low=0.0, unit="m")


class Requirement(Record):
    """One requirement's count of failing robots and their worst deflections."""

    unacceptable: int = key(required=True, low=0)
    fraction: float = key(required=True, low=0.0, high=1.0)
    ci95: list = key(required=True, length=2, items=float)
    limit_m: float = key(required=True, low=0.0, low_open=True, unit="m")
    worst_deflection_m: Statistics = key(required=True)
    wall_s: float = key(low=0.0, unit="s")
    # the vertical requirement's
    load_N: float = key(low=0.0, low_open=True, unit="N")
    shear_ratio: float = key(low=0.0, low_open=True)
    shear_ratio_from: str = key(choices=("material", "default"))


class Requirements(Record):
    in_plane: Requirement = key(required=True)
    vertical: Requirement | None


class ProbabilityCheck(Record):
    """``target``: the check of a failure-probability design against its target."""

    p_fail: float = key(required=True, low=0.0, low_open=True, high=1.0)
    optimiser_seed: int | None
    expected_failures_at_target: float = key(low=0.0)
    upper95_over_target: float = key(low=0.0)
    estimate_over_target: float = key(low=0.0)
    met: bool = key(required=True)
    not_over_designed: bool


class MonteCarloResult(Record):
    """The report of ``run_montecarlo``: a dict (every key as before, ``json.dumps`` and
    ``write_json`` take it as it is) whose keys are also typed attributes.

    ``"_worst"`` (``worst``: every robot's worst in-plane deflection, an array) is not part
    of the JSON: ``to_dict`` and ``write`` leave it out.  Keys a caller adds (``design``,
    ``constraint_design_check``, ...) are kept and written."""

    samples: int = key(required=True, low=1)
    seed: int = key(required=True, low=0)
    grid: list = key(required=True, length=2, items=int)
    grid_points: int = key(low=1)
    link_compliance_of: str = key(choices=("design", "part"))
    loads: list = key(items=list)
    k: float | None = key(required=True, low=0.0)
    u_max_m: float = key(required=True, low=0.0, low_open=True, unit="m")
    unacceptable: int = key(required=True, low=0)
    fraction: float = key(required=True, low=0.0, high=1.0)
    ci95: list = key(required=True, length=2, items=float)
    ci_method: str
    unacceptable_means: str
    requirements: Requirements
    unacceptable_both: int | None = key(low=0)
    vertical_skipped: str | None
    moduli: dict
    redrawn_moduli: int = key(low=0)
    truncation: str
    worst_deflection_m: Statistics
    mc_wall_s: float = key(low=0.0, unit="s")
    bounds_implied_by_k: dict = key(values=float)
    published: dict
    target: ProbabilityCheck
    taylor_vs_mc: dict
    wall_s: float = key(low=0.0, unit="s")
    design: str
    constraint_design_check: dict

    #: the key of the per-robot array (not written)
    WORST = "_worst"

    @property
    def worst(self):
        """Every robot's worst in-plane deflection (m), or None once a caller took it."""
        return self.get(self.WORST)

    def to_dict(self):
        """The JSON object: plain dicts and lists, without the per-robot array."""
        out = super().to_dict()
        out.pop(self.WORST, None)
        return out

    def write(self, path):
        """The report as JSON at ``path`` (atomically); returns the dict written."""
        data = self.to_dict()
        write_json(path, data)
        return data

    @classmethod
    def _check_more(cls, table):
        if cls.WORST in table.data:
            raise SpecError(f"{table._name(cls.WORST)}: the per-robot array is not part of a "
                            f"report file")

    @classmethod
    def from_file(cls, path):
        """A report written by ``write`` (``montecarlo --json``), validated."""
        return read_result(path, None, WHAT, lambda data, source: cls.from_dict(data))


def sample_moduli(rng, n, mean, std, floor_fraction=0.05, distribution="normal"):
    """(4, n) moduli of the law and the number of normal draws redrawn below the floor."""
    return ModuliLaw(distribution, mean, std, floor_fraction).sample(rng, n)


def _joints_of(result):
    """The springs a result records (``joints``, written when they were enabled)."""
    values = result.extra.get("joints")
    if values is None:
        return None
    t = Table(values, "joints")
    return JointStiffness(*(math.inf if values.get(name) is None else
                            t.number(name, low=0.0, low_open=True)
                            for name in ("drive_torsion_Nm_per_rad", "drive_tilt_Nm_per_rad",
                                         "bearing_radial_N_per_m", "bearing_tilt_Nm_per_rad")))


def leg_terms(robot: RobotDescription, x, y):
    """Per configuration: unit leg directions u_i (2, n) and a_i = u_i^T C_w,i u_i at unit E."""
    p = posture(np.asarray(x, float), np.asarray(y, float), robot.l0, robot.l1, robot.l2,
                robot.working_mode)
    ct = robot.link_compliance[:2, :2] * robot.modulus_Pa   # unit-modulus, translations
    mirror = np.diag([1.0, -1.0])
    out = []
    for k, (wx, wy, ux, uy) in enumerate(((p.w1x, p.w1y, p.u1x, p.u1y),
                                          (p.w2x, p.w2y, p.u2x, p.u2y))):
        c_local = mirror @ ct @ mirror if (k == 1 and robot.mirrored) else ct
        rot = np.stack([np.stack([wx, -wy], -1), np.stack([wy, wx], -1)], -2)  # (n, 2, 2)
        c_world = rot @ c_local @ np.swapaxes(rot, -1, -2)
        u = np.stack([ux, uy], -1)                                           # (n, 2)
        out.append((u, np.einsum("ni,nij,nj->n", u, c_world, u)))
    return out


def joint_series(robot, x, y):
    """(s_1, s_2) (m/N): the legs' series compliance of the joint springs at (x, y), or
    (0, 0) for ideal joints (``robot.joints`` None)."""
    joints = getattr(robot, "joints", None)
    if joints is None:
        return 0.0, 0.0
    p = posture(np.asarray(x, float), np.asarray(y, float), robot.l0, robot.l1, robot.l2,
                robot.working_mode)
    return joints.leg_series(p, robot.l1)


def worst_deflection(robot, e, x, y, chunk=2048):
    """Worst |u| over the configurations (x, y) and the loads, per sample (n,)."""
    (u1, a1), (u2, a2) = leg_terms(robot, x, y)
    s1, s2 = joint_series(robot, x, y)
    b = robot.l2 / robot.distal_area
    # entries of the projectors u_i u_i^T, one column per configuration
    p1 = (u1[:, 0] ** 2, u1[:, 0] * u1[:, 1], u1[:, 1] ** 2)
    p2 = (u2[:, 0] ** 2, u2[:, 0] * u2[:, 1], u2[:, 1] ** 2)
    worst = np.empty(e.shape[1])
    for s0 in range(0, e.shape[1], chunk):
        ep1, ep2, ed1, ed2 = (e[i, s0:s0 + chunk, None] for i in range(4))
        k1 = 1.0 / (a1 / ep1 + b / ed1 + s1)                                 # (s, n)
        k2 = 1.0 / (a2 / ep2 + b / ed2 + s2)
        kxx = k1 * p1[0] + k2 * p2[0]
        kxy = k1 * p1[1] + k2 * p2[1]
        kyy = k1 * p1[2] + k2 * p2[2]
        inv_det = 1.0 / (kxx * kyy - kxy * kxy)
        best = np.zeros(kxx.shape[0])
        for fx, fy in robot.loads:
            ux = (kyy * fx - kxy * fy) * inv_det
            uy = (kxx * fy - kxy * fx) * inv_det
            best = np.maximum(best, np.max(ux * ux + uy * uy, axis=1))
        worst[s0:s0 + chunk] = np.sqrt(best)
    return worst


def vertical_worst_deflection(robot, e, x, y):
    """Worst |u_z| of C over the configurations (x, y) under the vertical load, per
    sample (n,), for the moduli ``e`` (4, n) in the order of ``worst_deflection``."""
    v = robot.vertical
    p = posture(np.asarray(x, float).ravel(), np.asarray(y, float).ravel(), robot.l0,
                robot.l1, robot.l2, robot.working_mode)
    joints = getattr(robot, "joints", None)
    return vmodel.worst_deflection(vmodel.geometry(p), v.c1, v.terms, e, v.load_N,
                                   robot.mirrored, joints=None if joints is None else
                                   joints.vertical_terms(robot.l1))


def deflection_norms(robot, e, x, y, force):
    """|u| at one configuration for every sample (Taylor check)."""
    (u1, a1), (u2, a2) = leg_terms(robot, np.atleast_1d(x), np.atleast_1d(y))
    b = robot.l2 / robot.distal_area
    k1 = 1.0 / (a1[0] / e[0] + b / e[2])
    k2 = 1.0 / (a2[0] / e[1] + b / e[3])
    kmat = (k1[:, None, None] * np.outer(u1[0], u1[0])[None]
            + k2[:, None, None] * np.outer(u2[0], u2[0])[None])
    rhs = np.broadcast_to(np.asarray(force, float), (e.shape[1], 2))[..., None]
    return np.linalg.norm(np.linalg.solve(kmat, rhs)[..., 0], axis=1)


def wilson_interval(count, n, z=1.959963984540054):
    p = count / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def samples_for(p_fail, expected_failures=200, minimum=50_000):
    """Samples for a check of a probability design: enough for ``expected_failures`` at
    p_fail (the Wilson 95 % upper bound is then ~ (1 + 1.96 / sqrt(n)) times the estimate)."""
    return max(minimum, int(math.ceil(expected_failures / p_fail)))


def _statistics(worst):
    return {"mean": float(worst.mean()), "std": float(worst.std()),
            "p99": float(np.quantile(worst, 0.99)), "max": float(worst.max())}


def _requirement(worst, limit, wall):
    """One requirement's entry of the report and its failing robots (bool, (n,))."""
    fails = worst > limit
    count = int(np.count_nonzero(fails))
    lo, hi = wilson_interval(count, worst.size)
    return {"unacceptable": count, "fraction": count / worst.size, "ci95": [lo, hi],
            "limit_m": limit, "worst_deflection_m": _statistics(worst), "wall_s": wall}, fails


def run_montecarlo(robot: RobotDescription, samples=50_000, seed=0, grid=(41, 11),
                   reliability=None, reference=None) -> MonteCarloResult:
    """The report (``MonteCarloResult``, a dict) of ``samples`` robots on the ``grid``
    workspace grid.

    ``unacceptable`` / ``fraction`` (and ``ci95``, ``target``) count the robots that fail
    either requirement; ``reference`` (the spec's ``[reference]``, or None) adds the published
    count for the robot's k (``published``); ``requirements`` has each requirement's own count and worst
    deflections (``vertical`` None when ``robot.vertical`` is None, ``vertical_skipped``
    then says why).  ``worst_deflection_m`` and ``_worst`` (``worst``: every robot's worst,
    an array the caller pops; not written) are the in-plane ones."""
    t0 = time.perf_counter()
    if robot.optimiser_seed is not None and int(seed) == int(robot.optimiser_seed):
        raise SpecError(f"--seed: {seed} is the optimiser's own sample seed; "
                         f"a check needs a seed the optimiser did not use (--seed)")
    rng = np.random.default_rng(seed)
    law = robot.law or ModuliLaw("normal", robot.e_mean, robot.e_std)
    e, redrawn = law.sample(rng, samples)
    r = robot.rectangle
    gx, gy = np.meshgrid(np.linspace(r["x_min"], r["x_max"], grid[0]),
                         np.linspace(r["y_min"], r["y_max"], grid[1]))
    t1 = time.perf_counter()
    worst = worst_deflection(robot, e, gx.ravel(), gy.ravel())
    n_bad = int(np.count_nonzero(~np.isfinite(worst)))
    if n_bad:   # NaN > u_max is false: without this a broken design would pass
        raise SolveError(f"montecarlo: {n_bad} of {samples} robots have a NaN or infinite "
                         f"worst deflection; no verdict")
    t2 = time.perf_counter()
    in_plane, fails = _requirement(worst, robot.u_max, t2 - t1)
    vertical, both = None, None
    if robot.vertical is not None:
        worst_z = vertical_worst_deflection(robot, e, gx.ravel(), gy.ravel())
        n_bad = int(np.count_nonzero(~np.isfinite(worst_z)))
        if n_bad:
            raise SolveError(f"montecarlo: {n_bad} of {samples} robots have a NaN or infinite "
                             f"worst vertical deflection; no verdict")
        vertical, fails_z = _requirement(worst_z, robot.vertical.limit_m,
                                         time.perf_counter() - t2)
        vertical.update(load_N=robot.vertical.load_N,
                        shear_ratio=robot.vertical.shear_ratio,
                        shear_ratio_from=robot.vertical.shear_ratio_from)
        both = int(np.count_nonzero(fails & fails_z))
        fails = fails | fails_z
    t_mc = time.perf_counter() - t0
    bad = int(np.count_nonzero(fails))
    lo, hi = wilson_interval(bad, samples)
    k = robot.k
    # the published count for this k (the spec's [reference]: e.g. the paper's Table 8)
    published = None if reference is None or k is None else \
        reference.montecarlo_failures.get(float(k))
    out = {
        "samples": samples, "seed": seed, "grid": list(grid), "grid_points": int(gx.size),
        "link_compliance_of": robot.source,
        "loads": [list(f) for f in robot.loads], "k": k, "u_max_m": robot.u_max,
        "unacceptable": bad, "fraction": bad / samples, "ci95": [lo, hi], "ci_method": "Wilson",
        "unacceptable_means": ("fails the in-plane or the vertical requirement"
                               if vertical is not None else "fails the in-plane requirement"),
        "requirements": {"in_plane": in_plane, "vertical": vertical},
        "unacceptable_both": both,
        "vertical_skipped": None if vertical is not None else (
            robot.vertical_skipped or "the robot description has no vertical data"),
        "moduli": law.to_dict(), "redrawn_moduli": redrawn,
        "truncation": (f"normal redrawn at or below {law.floor_fraction:g} * mean"
                       if law.distribution == "normal" else "none (lognormal)"),
        "worst_deflection_m": _statistics(worst),
        "mc_wall_s": t_mc,
    }
    if k is not None:
        out["bounds_implied_by_k"] = {
            "chebyshev_two_sided": 1.0 / (k * k) if k else 1.0,
            "cantelli_one_sided": 1.0 / (1.0 + k * k)}
        if reference is not None:
            n_pub = reference.montecarlo_samples
            out["published"] = {"unacceptable": published, "samples": n_pub,
                                "fraction": None if published is None else published / n_pub}
    if robot.p_fail is not None:
        p = robot.p_fail
        out["target"] = {
            "p_fail": p, "optimiser_seed": robot.optimiser_seed,
            "expected_failures_at_target": p * samples,
            "upper95_over_target": hi / p, "estimate_over_target": (bad / samples) / p,
            # the acceptance rule of docs/MODEL.md section 15: the target is met (upper
            # bound within 1.3 p) and not over-designed (estimate at least half of p)
            "met": bool(hi <= 1.3 * p), "not_over_designed": bool(bad / samples >= 0.5 * p)}
    if reliability is not None and robot.critical and robot.e_std > 0 and k is not None:
        rows = []
        for q in robot.critical:
            f = q["force_N"][:2]
            norms = deflection_norms(robot, e, q["x"], q["y"], f)
            (u1, a1), (u2, a2) = leg_terms(robot, np.atleast_1d(q["x"]), np.atleast_1d(q["y"]))
            units = np.array([u1[0, 0], u1[0, 1], u2[0, 0], u2[0, 1]]).reshape(4, 1)
            m, s = reliability.evaluate(a1, a2, robot.l2 / robot.distal_area, units, f)
            rows.append({"x": q["x"], "y": q["y"], "load": q["load"],
                         "taylor_mean_m": float(m[0]), "mc_mean_m": float(norms.mean()),
                         "taylor_std_m": float(s[0]), "mc_std_m": float(norms.std()),
                         "mc_fraction_above_ud": float(np.mean(norms > m[0] + robot.k * s[0]))})
        out["taylor_vs_mc"] = {
            "configurations": rows,
            "mean_rel_err": max(abs(r_["taylor_mean_m"] / r_["mc_mean_m"] - 1) for r_ in rows),
            "std_rel_err": max(abs(r_["taylor_std_m"] / r_["mc_std_m"] - 1) for r_ in rows),
        }
    out["wall_s"] = time.perf_counter() - t0
    out[MonteCarloResult.WORST] = worst
    return MonteCarloResult(out)
