"""A topology result as an OpenTURNS reliability problem (FORM, SORM, subset, Monte Carlo).

For reliability engineers who want to run their own methods on our designs:

* ``input_distribution(law)``: the four Young's moduli pi_E = (E_prox1, E_prox2,
  E_dist1, E_dist2) (Pa) as an ``ot.JointDistribution`` of independent marginals,
  the same law the checker samples (``model.moduli.ModuliLaw``): a normal
  N(m, s^2) truncated below ``floor_fraction * m`` (the checker redraws there, which
  is the same law), or the lognormal with mean m and sd s.
* ``limit_state(result)``: g(pi_E) = the worst |u| (m) over the workspace grid (41 x 11
  points of the rectangle by default) and over the loads, computed by the checker's
  own ``worst_deflection``, as a 4 -> 1 ``ot.Function`` that evaluates a whole
  sample in one call.  The robot fails when g > u_max.  Its gradient and Hessian are
  centred finite differences with steps *relative to the mean modulus m*
  (default 1e-4 m and 1e-3 m, in Pa): OpenTURNS' default steps are absolute (1e-5
  and 1e-4 for a PythonFunction in 1.27), ~1e-15 of a modulus of ~1e10 Pa, at the
  rounding of g: its default gradient has the wrong sign or is zero.  g is a maximum
  over configurations and loads, so it is piecewise smooth (kinks where the
  worst configuration changes); FORM only needs it near the design point.
* ``failure_event(result)``: the ``ot.ThresholdEvent`` {g(pi_E) > u_max}.
* ``run_openturns(result, method)``: FORM, SORM, subset sampling or crude Monte
  Carlo on that event, as a plain (JSON-ready) dict.

OpenTURNS is an optional extra (``pip install 'robecolo_nlp[reliability]'``); it is
imported inside the functions, and a missing install is a ``SpecError``.
OpenTURNS draws from its own global generator: ``run_openturns(seed=...)`` sets it
(``ot.RandomGenerator.SetSeed``), so the OpenTURNS samples are not the checker's.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..errors import SolveError, SpecError
from ..model.moduli import ModuliLaw
from .montecarlo import RobotDescription, worst_deflection

#: the names of the four inputs, in the order of ``worst_deflection``'s rows
VARIABLES = ("E_prox1", "E_prox2", "E_dist1", "E_dist2")
METHODS = ("form", "sorm", "subset", "monte_carlo")
SOLVERS = ("abdo-rackwitz", "cobyla", "sqp")
STARTS = ("legs", "mean")


def _openturns():
    try:
        import openturns as ot
    except ImportError:
        raise SpecError("openturns is not installed: pip install 'robecolo_nlp[reliability]'") \
            from None
    return ot


def _law_of(thing):
    if isinstance(thing, ModuliLaw):
        return thing
    if isinstance(thing, RobotDescription):
        return thing.law or ModuliLaw("normal", thing.e_mean, thing.e_std)
    return ModuliLaw.from_material(thing.material)      # a TopologyResult


def _robot_of(result_or_robot, use_part=True):
    if isinstance(result_or_robot, RobotDescription):
        return result_or_robot
    return RobotDescription.from_result(result_or_robot, use_part=use_part)


def input_distribution(law):
    """The four moduli (Pa) as an ``ot.JointDistribution`` of independent marginals.

    ``law``: a ``ModuliLaw``, a ``RobotDescription`` or a ``TopologyResult``.
    normal: ``TruncatedDistribution(Normal(m, s), floor_fraction * m, LOWER)`` (not
    ``ot.TruncatedNormal``, whose moments are NaN in 1.27); lognormal:
    ``LogNormalMuSigma(m, s)`` (mean m, sd s exactly).
    """
    ot = _openturns()
    law = _law_of(law)
    if not law.std > 0.0:
        raise SpecError(f"E_std_Pa is {law.std:g}: the moduli are not random, there is no "
                        f"reliability problem for OpenTURNS")
    if law.distribution == "lognormal":
        marginal = ot.LogNormalMuSigma(law.mean, law.std, 0.0).getDistribution()
    else:   # the checker redraws at or below the floor: the same law (floor 0: E > 0)
        marginal = ot.TruncatedDistribution(ot.Normal(law.mean, law.std),
                                            law.floor_fraction * law.mean,
                                            ot.TruncatedDistribution.LOWER)
    marginals = []
    for name in VARIABLES:
        m = ot.Distribution(marginal)
        m.setDescription([name])
        marginals.append(m)
    dist = ot.JointDistribution(marginals)
    dist.setDescription(list(VARIABLES))
    return dist


def workspace_grid(robot, grid=(41, 11)):
    """The configurations the checker tests: ``grid[0] x grid[1]`` points of the rectangle."""
    r = robot.rectangle
    gx, gy = np.meshgrid(np.linspace(r["x_min"], r["x_max"], grid[0]),
                         np.linspace(r["y_min"], r["y_max"], grid[1]))
    return gx.ravel(), gy.ravel()


def _limit_state(result_or_robot, grid=(41, 11), use_part=True, gradient_step=1e-4,
                 hessian_step=1e-3, scale=1.0):
    """(ot.Function scale * g, robot, counter): counter[0] is the number of points g was
    evaluated at (the finite differences included)."""
    ot = _openturns()
    robot = _robot_of(result_or_robot, use_part)
    law = _law_of(robot)
    x, y = workspace_grid(robot, grid)
    counter = [0]

    def g_sample(sample):
        e = np.asarray(sample, float).reshape(-1, 4).T            # (4, n)
        counter[0] += e.shape[1]
        return (scale * worst_deflection(robot, e, x, y)).reshape(-1, 1)

    def g_point(point):
        return g_sample(np.asarray(point, float).reshape(1, 4))[0]

    g = ot.Function(ot.PythonFunction(4, 1, func=g_point, func_sample=g_sample))
    g.setInputDescription(list(VARIABLES))
    g.setOutputDescription(["worst_deflection_m" if scale == 1.0 else
                            "worst_deflection_over_u_max"])
    evaluation = g.getEvaluation()
    g.setGradient(ot.CenteredFiniteDifferenceGradient([gradient_step * law.mean] * 4,
                                                      evaluation))
    g.setHessian(ot.CenteredFiniteDifferenceHessian([hessian_step * law.mean] * 4, evaluation))
    return g, robot, counter


def limit_state(result_or_robot, grid=(41, 11), use_part=True, gradient_step=1e-4,
                hessian_step=1e-3):
    """g(E_prox1, E_prox2, E_dist1, E_dist2) = worst |u| (m) over the workspace grid and the
    loads, as an ``ot.Function`` (4 -> 1); failure is g > u_max.

    ``result_or_robot``: a ``TopologyResult`` (the part's compliance when it has one and
    ``use_part``) or a ``RobotDescription``.  Gradient and Hessian: centred finite
    differences with steps ``gradient_step * E_mean`` and ``hessian_step * E_mean`` (Pa).
    """
    return _limit_state(result_or_robot, grid, use_part, gradient_step, hessian_step)[0]


def _event(ot, g, dist, u_max):
    return ot.ThresholdEvent(ot.CompositeRandomVector(g, ot.RandomVector(dist)), ot.Greater(),
                             float(u_max))


def failure_event(result_or_robot, grid=(41, 11), use_part=True, **steps):
    """The ``ot.ThresholdEvent`` {g(pi_E) > u_max} on the law of the result's moduli."""
    ot = _openturns()
    g, robot, _ = _limit_state(result_or_robot, grid, use_part, **steps)
    return _event(ot, g, input_distribution(robot), robot.u_max)


def _solver(ot, name):
    if name == "abdo-rackwitz":
        return ot.AbdoRackwitz()
    if name == "cobyla":
        return ot.Cobyla()
    if name == "sqp":
        return ot.SQP()
    raise SpecError(f"solver: expected one of {', '.join(SOLVERS)}, got {name!r}")


def _starts(ot, dist, starts):
    """Physical starting points: "mean", "legs" (the mean and, for each leg, the mean with
    that leg's proximal modulus one standard deviation low) or a list of points."""
    if isinstance(starts, str):
        if starts not in STARTS:
            raise SpecError(f"starts: expected one of {', '.join(STARTS)} or a list of "
                            f"points, got {starts!r}")
        points = [dist.getMean()]
        if starts == "legs":
            to_physical = dist.getInverseIsoProbabilisticTransformation()
            points += [to_physical([-1.0 if i == leg else 0.0 for i in range(4)])
                       for leg in (0, 1)]
        return points
    points = [ot.Point([float(v) for v in p]) for p in starts]
    if not points or any(p.getDimension() != 4 for p in points):
        raise SpecError("starts: expected a list of points (E_prox1, E_prox2, E_dist1, "
                        "E_dist2) in Pa")
    return points


def _sorm_probability(res):
    probs = {}
    for name, p_get, b_get in (
            ("breitung", res.getEventProbabilityBreitung,
             res.getGeneralisedReliabilityIndexBreitung),
            ("hohenbichler", res.getEventProbabilityHohenbichler,
             res.getGeneralisedReliabilityIndexHohenbichler),
            ("tvedt", res.getEventProbabilityTvedt, res.getGeneralisedReliabilityIndexTvedt)):
        try:    # Breitung is undefined when a curvature is below -1 / beta (a kink of g)
            probs[name] = (float(p_get()), float(b_get()))
        except RuntimeError:
            probs[name] = None
    chosen = next((n for n in ("breitung", "tvedt", "hohenbichler") if probs[n]), None)
    return probs, chosen


def _analytical(ot, method, event, dist, g, u_max, solver, starts):
    """FORM / SORM from each start; the design points found, nearest first."""
    found = []
    for start in _starts(ot, dist, starts):
        nearest = _solver(ot, solver)
        nearest.setStartingPoint(start)
        algo = (ot.FORM if method == "form" else ot.SORM)(nearest, event)
        algo.run()
        res = algo.getResult()
        u = np.array(res.getStandardSpaceDesignPoint(), float)
        design = res.getPhysicalSpaceDesignPoint()
        opt = res.getOptimizationResult()
        row = {"start": dict(zip(VARIABLES, map(float, start))),
               "design_point": dict(zip(VARIABLES, map(float, design))),
               "design_point_standard": u.tolist(),
               "hasofer_index": float(res.getHasoferReliabilityIndex()),
               "limit_state_at_design_point_m": float(g(design)[0]) * u_max,
               "importance_factors": dict(zip(VARIABLES,
                                              map(float, res.getImportanceFactors()))),
               "optimiser": {"iterations": int(opt.getIterationNumber()),
                             "constraint_error": float(opt.getConstraintError()),
                             "status": str(opt.getStatusMessage())}}
        if method == "form":
            row["p_fail"] = float(res.getEventProbability())
            row["reliability_index"] = float(res.getGeneralisedReliabilityIndex())
        else:
            probs, chosen = _sorm_probability(res)
            row["sorm"] = {"probability": {k: None if v is None else v[0]
                                           for k, v in probs.items()},
                           "formula": chosen,
                           "curvatures": [float(c) for c in res.getSortedCurvatures()]}
            row["p_fail"], row["reliability_index"] = probs[chosen] if chosen else (None, None)
        found.append(row)
    found.sort(key=lambda r: r["hasofer_index"])
    distinct = []
    for row in found:   # the same point from several starts: keep it once
        u = np.array(row["design_point_standard"])
        if all(np.linalg.norm(u - np.array(d["design_point_standard"]))
               > 1e-3 * max(1.0, row["hasofer_index"]) for d in distinct):
            distinct.append(row)
    return distinct


def _series_probability(ot, points):
    """P(any linearised mode fails) = 1 - Phi_k(beta; R), R_ij = alpha_i . alpha_j
    (multi-point FORM, Der Kiureghian & Dakessian 1998), over the distinct design points."""
    betas = [p["hasofer_index"] for p in points]
    alphas = [np.array(p["design_point_standard"]) / b for p, b in zip(points, betas)]
    if len(points) == 1:
        return float(ot.Normal().computeComplementaryCDF(betas[0]))
    r = ot.CorrelationMatrix(len(points))
    for i in range(len(points)):
        for j in range(i):
            r[i, j] = float(np.clip(alphas[i] @ alphas[j], -0.999999, 0.999999))
    return float(1.0 - ot.Normal([0.0] * len(points), [1.0] * len(points), r)
                 .computeCDF(betas))


def run_openturns(result_or_robot, method="form", grid=(41, 11), use_part=True, seed=0,
                  samples=None, block_size=1000, solver="abdo-rackwitz", starts="legs",
                  conditional_probability=0.1, gradient_step=1e-4, hessian_step=1e-3):
    """One OpenTURNS reliability analysis of {worst |u| > u_max}, as a plain dict.

    ``method``:

    * ``form`` / ``sorm``: ``solver`` (abdo-rackwitz, cobyla, sqp) finds the design
      point from each of ``starts`` ("legs": the mean point, and the mean with E_prox1,
      then E_prox2, one sd low; "mean"; or a list of points).  g is a maximum over the
      workspace, so a robot has a failure mode per leg, and on a mirrored robot the mean
      lies on the kink between the two: a gradient solver started there stays on the
      symmetry plane and converges to a point of both modes at once (a larger beta).
      The nearest design point found gives p_fail, beta and design_point; all distinct
      points the starts converged to are in ``design_points`` (nearest first), and
      ``p_fail_series`` is the multi-point FORM probability of their union
      (1 - Phi_k(beta; alpha_i . alpha_j)); it counts the symmetric point too (by 0.3 %
      in the tests: its mode lies almost inside the union of the two legs').  SORM's
      p_fail is Breitung's, or Tvedt's where Breitung's is undefined (``sorm.formula``).
      The solver runs on g / u_max > 1, so that its absolute tolerances (1e-5) are
      relative ones.
    * ``subset``: ``ot.SubsetSampling``, ``samples`` per step (default 10 000),
      conditional probability ``conditional_probability``.
    * ``monte_carlo``: ``ot.ProbabilitySimulationAlgorithm``, ``samples`` in all (default
      50 000), never stopped early.

    ``samples`` is rounded up to whole blocks of ``block_size``.  Keys: method, p_fail,
    ci95 ([lo, hi], None for FORM / SORM), reliability_index (FORM: the generalised
    index, i.e. Hasofer-Lind's signed; SORM: the index of the formula used; None for
    sampling), design_point ({variable: Pa}; FORM / SORM), evaluations (points g was
    evaluated at: finite differences, and g at each design point, included), wall_s,
    and the method's details.
    The sampling intervals are OpenTURNS' own, p +- 1.96 sd of the asymptotic normal law
    of the estimate (= p +- ``getConfidenceLength(0.95)`` / 2; for subset sampling with
    the c.o.v. of Au & Beck 2001, which counts the Markov chains' correlation), clipped
    to [0, 1].
    """
    ot = _openturns()
    if method not in METHODS:
        raise SpecError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    t0 = time.perf_counter()
    robot = _robot_of(result_or_robot, use_part)
    scale = 1.0 / robot.u_max
    g, _, counter = _limit_state(robot, grid, use_part, gradient_step, hessian_step, scale)
    dist = input_distribution(robot)
    event = _event(ot, g, dist, 1.0)                 # g / u_max > 1
    ot.RandomGenerator.SetSeed(int(seed))
    out = {"method": method, "p_fail": None, "ci95": None, "reliability_index": None,
           "design_point": None, "u_max_m": robot.u_max, "grid": list(grid),
           "link_compliance_of": robot.source, "moduli": _law_of(robot).to_dict(),
           "seed": int(seed), "openturns": ot.__version__}
    if method in ("form", "sorm"):
        points = _analytical(ot, method, event, dist, g, robot.u_max, solver, starts)
        # the nearest point with a probability (SORM: none at a kink of g)
        rank, best = next(((i, p) for i, p in enumerate(points) if p["p_fail"] is not None),
                          (None, points[0]))
        out.update(p_fail=best["p_fail"], reliability_index=best["reliability_index"],
                   design_point=best["design_point"], design_point_rank=rank, solver=solver,
                   p_fail_series=_series_probability(ot, points), design_points=points)
    else:
        block = max(1, int(block_size))
        n = int(samples) if samples is not None else (10_000 if method == "subset" else 50_000)
        outer = max(1, math.ceil(n / block))
        if method == "subset":
            algo = ot.SubsetSampling(event)
            algo.setConditionalProbability(float(conditional_probability))
        else:
            algo = ot.ProbabilitySimulationAlgorithm(event, ot.MonteCarloExperiment())
            algo.setMaximumCoefficientOfVariation(0.0)    # all the samples, no early stop
            algo.setMaximumStandardDeviation(0.0)
        algo.setBlockSize(block)
        algo.setMaximumOuterSampling(outer)
        algo.run()
        res = algo.getResult()
        p = float(res.getProbabilityEstimate())
        # = p -+ getConfidenceLength(0.95) / 2 (the full length; deprecated in 1.27)
        ci = res.getProbabilityDistribution().computeBilateralConfidenceInterval(0.95)
        out.update(p_fail=p, ci95=[max(0.0, float(ci.getLowerBound()[0])),
                                   min(1.0, float(ci.getUpperBound()[0]))],
                   ci_method="OpenTURNS asymptotic normal law of the estimate, 95 % bilateral",
                   coefficient_of_variation=float(res.getCoefficientOfVariation()),
                   block_size=block)
        out["samples_per_step" if method == "subset" else "samples"] = outer * block
        if method == "subset":
            out.update(steps=int(algo.getStepsNumber()),
                       thresholds_m=[float(v) * robot.u_max for v in algo.getThresholdPerStep()],
                       probability_per_step=[float(v)
                                             for v in algo.getProbabilityEstimatePerStep()],
                       conditional_probability=float(conditional_probability))
    if out["p_fail"] is None or not math.isfinite(out["p_fail"]):
        raise SolveError(f"openturns {method}: no finite failure probability "
                         f"({out['p_fail']!r})")
    out["evaluations"] = int(counter[0])
    out["wall_s"] = time.perf_counter() - t0
    return out
