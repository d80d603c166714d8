"""The OpenTURNS bridge against the NumPy checker, on a result built from a compliance matrix.

The design (the link compliance of ``test_montecarlo._robot``, paper lengths and
workspace, u_max = 0.2 mm) fails with probability ~3.3e-2 under the normal law and
~1.1e-2 under the lognormal one, so that 50 000 samples give a tight interval.
"""
import json
import math
import sys

import numpy as np
import pytest

ot = pytest.importorskip("openturns")

from robecolo_nlp.checks import openturns_bridge as bridge  # noqa: E402
from robecolo_nlp.checks.montecarlo import (RobotDescription, run_montecarlo,  # noqa: E402
                                            worst_deflection)
from robecolo_nlp.errors import SpecError  # noqa: E402
from robecolo_nlp.model.moduli import ModuliLaw  # noqa: E402
from robecolo_nlp.topology.result import TopologyResult, compliance_record  # noqa: E402

E, S = 12.772e9, 2043.5e6
C = np.array([[9.5e-7, 7.6e-7, -2.3e-5], [7.6e-7, 5.2e-6, 1.1e-5], [-2.3e-5, 1.1e-5, 2.4e-2]])
RECTANGLE = {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286, "y_max": 0.486}


def _result_dict(distribution="normal", part_scale=None):
    data = {"problem": "topology", "k": 3.0, "zz1R_kgm2": 0.13, "zz1_kgm2": 0.018,
            "link_mass_kg": 0.7, "lengths": {"l0": 0.125, "l1": 0.28, "l2": 0.4,
                                             "source": "paper"},
            "workspace_rectangle": dict(RECTANGLE), "link_compliance": compliance_record(C, E),
            "material": {"E_mean_Pa": E, "E_std_Pa": S, "poisson": 0.3, "density_kg_m3": 720.0,
                         "E_distribution": distribution, "E_floor_fraction": 0.05},
            "distal_link": {"diameter_m": 0.08, "wall_thickness_m": None},
            "working_mode": "outer", "proximal_2_mirrored": True,
            "loads_N": [[20.0, 0.0, 0.0], [0.0, 20.0, 0.0]], "u_max_m": 2e-4}
    if part_scale is not None:
        data["part"] = {"level": 0.5, "link_compliance": compliance_record(part_scale * C, E)}
    return data


def _read(tmp_path_factory, **kw):
    f = tmp_path_factory.mktemp("ot") / "topology.json"
    f.write_text(json.dumps(_result_dict(**kw)))
    return TopologyResult.from_file(f)


@pytest.fixture(scope="module", params=["normal", "lognormal"])
def case(request, tmp_path_factory):
    """(law name, result, the checker's run_montecarlo on 50 000 robots)."""
    result = _read(tmp_path_factory, distribution=request.param)
    check = run_montecarlo(RobotDescription.from_result(result), samples=50_000, seed=11)
    return request.param, result, check


def _overlap(a, b):
    return a[0] <= b[1] and b[0] <= a[1]


# --------------------------------------------------------------------------
# the pieces
# --------------------------------------------------------------------------

def test_missing_openturns_is_a_spec_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "openturns", None)     # import openturns -> ImportError
    with pytest.raises(SpecError, match=r"openturns is not installed: pip install "
                                        r"'robecolo_nlp\[reliability\]'"):
        bridge.input_distribution(ModuliLaw("normal", E, S))


@pytest.mark.parametrize("distribution", ["normal", "lognormal"])
def test_input_distribution_has_the_laws_moments(distribution):
    law = ModuliLaw(distribution, E, S, 0.05)
    dist = bridge.input_distribution(law)
    assert isinstance(dist, ot.JointDistribution) and dist.getDimension() == 4
    assert list(dist.getDescription()) == ["E_prox1", "E_prox2", "E_dist1", "E_dist2"]
    assert dist.hasIndependentCopula()
    # normal: truncated at 0.05 m = m - 5.94 s, the mean moves by ~s * phi(5.94) ~ 1e-8 s
    rel = 1e-9 if distribution == "lognormal" else 1e-7
    for i in range(4):
        marginal = dist.getMarginal(i)
        assert marginal.getMean()[0] == pytest.approx(E, rel=rel)
        assert marginal.getStandardDeviation()[0] == pytest.approx(S, rel=rel)
        if distribution == "normal":
            assert marginal.getRange().getLowerBound()[0] == pytest.approx(0.05 * E, rel=1e-12)
            assert marginal.computeCDF(0.05 * E) == 0.0
        else:
            mu, sigma = law.log_params
            assert marginal.computeQuantile(0.5)[0] == pytest.approx(math.exp(mu), rel=1e-9)
            assert math.log(marginal.computeQuantile(ot.Normal().computeCDF(1.0))[0]) \
                == pytest.approx(mu + sigma, rel=1e-9)


def test_input_distribution_refuses_deterministic_moduli():
    with pytest.raises(SpecError, match="E_std_Pa is 0"):
        bridge.input_distribution(ModuliLaw("normal", E, 0.0))


@pytest.mark.parametrize("part_scale, use_part", [(None, True), (0.7, True), (0.7, False)])
def test_limit_state_is_the_checkers_worst_deflection(tmp_path_factory, part_scale, use_part):
    result = _read(tmp_path_factory, part_scale=part_scale)
    robot = RobotDescription.from_result(result, use_part=use_part)
    g = bridge.limit_state(result, use_part=use_part)
    assert (g.getInputDimension(), g.getOutputDimension()) == (4, 1)
    x, y = bridge.workspace_grid(robot)
    assert x.size == 41 * 11
    mean = np.full((4, 1), E)
    assert g([E] * 4)[0] == pytest.approx(worst_deflection(robot, mean, x, y)[0], rel=1e-14)
    # a sample in one call, the same numbers
    e, _ = robot.law.sample(np.random.default_rng(5), 64)
    np.testing.assert_allclose(np.asarray(g(ot.Sample(e.T))).ravel(),
                               worst_deflection(robot, e, x, y), rtol=1e-14)
    # a RobotDescription is accepted as it is
    assert bridge.limit_state(robot)([E] * 4)[0] == pytest.approx(g([E] * 4)[0], rel=1e-14)


def test_gradient_is_scaled_to_the_moduli(tmp_path_factory):
    """Centred differences of 1e-4 E: the slope of the checker's g, not of its rounding."""
    result = _read(tmp_path_factory)
    robot = RobotDescription.from_result(result)
    x, y = bridge.workspace_grid(robot)
    g = bridge.limit_state(result)
    point = [0.8 * E, 1.0 * E, 1.1 * E, 0.9 * E]     # off the symmetry plane (a kink of g)
    grad = np.asarray(g.gradient(point)).ravel()
    h = 1e-3 * E
    for i in range(4):
        e = np.tile(np.array(point)[:, None], (1, 2))
        e[i, 0] += h
        e[i, 1] -= h
        w = worst_deflection(robot, e, x, y)
        assert grad[i] == pytest.approx((w[0] - w[1]) / (2 * h), rel=1e-3)
    assert np.all(grad < 0)              # a stiffer link deflects less
    assert grad[0] < 10 * grad[1]        # the weak proximal link dominates here
    hess = np.asarray(g.hessian(point)).reshape(4, 4)
    assert np.all(np.isfinite(hess)) and hess[0, 0] > 0


def test_failure_event_is_worst_deflection_above_u_max(tmp_path_factory):
    result = _read(tmp_path_factory)
    event = bridge.failure_event(result)
    assert isinstance(event, ot.ThresholdEvent)
    assert event.getThreshold() == pytest.approx(2e-4, rel=1e-15)
    assert event.getOperator()(1.0, 0.0) and not event.getOperator()(0.0, 1.0)  # Greater
    assert event.getAntecedent().getDimension() == 4


def test_bad_method_or_solver_is_a_spec_error(tmp_path_factory):
    result = _read(tmp_path_factory)
    with pytest.raises(SpecError, match="method: expected one of form, sorm"):
        bridge.run_openturns(result, method="importance")
    with pytest.raises(SpecError, match="solver: expected one of"):
        bridge.run_openturns(result, method="form", solver="newton")


# --------------------------------------------------------------------------
# OpenTURNS against the checker
# --------------------------------------------------------------------------

@pytest.mark.parametrize("method, samples", [("subset", 10_000), ("monte_carlo", 50_000)])
def test_sampling_agrees_with_the_checker(case, method, samples):
    name, result, check = case
    assert 1e-2 <= check["fraction"] <= 5e-2, check["fraction"]
    out = bridge.run_openturns(result, method=method, samples=samples, seed=3)
    p, ci = out["p_fail"], out["ci95"]
    assert ci[0] < p < ci[1]
    assert _overlap(ci, check["ci95"]), (name, out, check["ci95"])
    assert 0.5 < p / check["fraction"] < 2.0
    json.dumps(out)                                   # a plain dict
    if method == "subset":
        assert out["steps"] >= 2 and out["evaluations"] < 3 * samples
    else:
        assert out["evaluations"] == samples


def test_form_and_sorm_find_the_weak_leg(case):
    name, result, check = case
    pf = check["fraction"]
    form = bridge.run_openturns(result, method="form")
    assert form["ci95"] is None
    assert pf / 3 < form["p_fail"] < 3 * pf
    assert form["p_fail"] == pytest.approx(ot.Normal().computeComplementaryCDF(
        form["reliability_index"]), rel=1e-9)
    d = form["design_point"]
    assert d["E_prox1"] < E and d["E_prox2"] < E                 # weaker proximal links fail
    assert min(d["E_prox1"], d["E_prox2"]) < E - 1.5 * S
    best = form["design_points"][0]
    assert best["limit_state_at_design_point_m"] == pytest.approx(2e-4, rel=1e-4)
    # the mirrored robot fails through either leg: two symmetric design points, and the
    # multi-point FORM probability of their union is the checker's to a few per cent
    legs = [p for p in form["design_points"]
            if abs(p["hasofer_index"] - best["hasofer_index"]) < 1e-3]
    assert len(legs) == 2
    assert {int(np.argmin(p["design_point_standard"])) for p in legs} == {0, 1}
    assert abs(form["p_fail_series"] / pf - 1) < 0.15
    sorm = bridge.run_openturns(result, method="sorm")
    assert sorm["p_fail"] == pytest.approx(form["p_fail"], rel=0.05)   # nearly flat
    assert pf / 3 < sorm["p_fail"] < 3 * pf
    json.dumps(form), json.dumps(sorm)


def test_a_gradient_solver_from_the_mean_stays_on_the_kink(tmp_path_factory):
    """Why the default starts include one per leg: from the mean of a mirrored robot the
    finite-difference gradient is symmetric, so Abdo-Rackwitz stays on E_prox1 = E_prox2."""
    result = _read(tmp_path_factory)
    mean_only = bridge.run_openturns(result, method="form", starts="mean")
    legs = bridge.run_openturns(result, method="form")
    d = mean_only["design_point"]
    assert d["E_prox1"] == pytest.approx(d["E_prox2"], rel=1e-9)
    assert mean_only["reliability_index"] > legs["reliability_index"] + 0.3
