"""The reliability targets: the probability constraint against finite differences and against
the Monte Carlo checker (an independent code path), the moduli laws, the spec keys."""
from dataclasses import replace

import numpy as np
import pytest

from robecolo_nlp.checks.montecarlo import (RobotDescription, run_montecarlo, wilson_interval,
                                            worst_deflection)
from robecolo_nlp.errors import SpecError
from robecolo_nlp.model.moduli import ModuliLaw
from robecolo_nlp.spec import parse_spec
from robecolo_nlp.topology.inputs import TopologyInputs
from robecolo_nlp.topology.robot import Lengths, WorkspaceGrid
from robecolo_nlp.topology.targets import (KTarget, ProbabilityTarget,
                                           sampled_deflections, sampled_ratios, sampled_vertical,
                                           smoothed_quantile, target_tag)

from ..checks.test_montecarlo import _robot

PAPER = Lengths(0.125, 0.28, 0.4, {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286, "y_max": 0.486},
                "paper")
E, S = 12.772e9, 2043.5e6


@pytest.fixture(scope="module")
def setting(spec):
    robot = TopologyInputs.of(spec).robot_data(PAPER)
    grid = WorkspaceGrid.build(PAPER, (41, 11), robot.working_mode, robot.mirrored)
    checker = _robot()
    c = checker.link_compliance * checker.modulus_Pa
    return spec, robot, grid, checker, (c[0, 0], c[0, 1], c[1, 1])


def _probability(spec, p, **changes):
    t = spec.topology
    s = replace(spec, reliability=replace(spec.reliability, target="probability"),
                topology=replace(t, probability=replace(t.probability, **changes)))
    return s, TopologyInputs.of(s).target(p)


def test_sampled_deflections_equal_the_checkers_worst(setting):
    spec, robot, grid, checker, c = setting
    e, _ = ModuliLaw("normal", E, S).sample(np.random.default_rng(3), 300)
    configs = [(j, li) for li in range(2) for j in range(grid.n)]
    ours = sampled_deflections(robot, grid, configs, c, e).max(axis=1)
    theirs = worst_deflection(checker, e, grid.x, grid.y)
    assert np.allclose(ours, theirs, rtol=1e-10)


def test_deflection_gradient_against_finite_differences(setting):
    spec, robot, grid, _, c = setting
    e, _ = ModuliLaw("normal", E, S).sample(np.random.default_rng(4), 7)
    configs = [(0, 0), (200, 1), (440, 1), (100, 0)]
    _, grad = sampled_deflections(robot, grid, configs, c, e, gradient=True)
    for i in range(3):
        step = 1e-6 * max(abs(c[i]), 1e-3 * abs(c[0]))
        up, down = list(c), list(c)
        up[i] += step
        down[i] -= step
        fd = (sampled_deflections(robot, grid, configs, up, e)
              - sampled_deflections(robot, grid, configs, down, e)) / (2 * step)
        assert np.allclose(grad[..., i], fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())


def test_smoothed_quantile_is_the_sample_quantile_for_a_small_bandwidth():
    w = np.random.default_rng(5).gamma(5.0, 1.0, 100_000)
    q = smoothed_quantile(w, 0.99 * w.size, 1e-4)
    assert q == pytest.approx(np.quantile(w, 0.99), rel=1e-3)
    # samples counted below, not carried: the same quantile
    order = np.sort(w)
    q_top = smoothed_quantile(order[-5000:], 0.99 * w.size, 1e-4, below=w.size - 5000)
    assert q_top == pytest.approx(q, rel=1e-12)


def test_quantile_weights_are_its_derivative_by_finite_differences():
    """dq/dw_s of the smoothed quantile against central differences of q itself, step 1e-3 h:
    brentq stops within xtol = 1e-9 h, so the quotient is good to 1e-6 absolute, 2.2e-5 of
    the smallest weight compared (0.045; measured error 1.4e-7); hence rel 3e-5.  At a clamp
    (the level below every carried sample) q is a bound, not a quantile: no weights."""
    from robecolo_nlp.topology.targets import quantile_weights

    w = np.random.default_rng(11).normal(1.0, 0.05, 4000)
    h, level = 0.002, 0.97 * w.size   # the shipped bandwidth_fraction
    q = smoothed_quantile(w, level, h)
    near, weight = quantile_weights(w, q, h, level)
    # the band leaves most robots out (their weights are below exp(-72))
    assert near.size < w.size / 4 and weight.sum() == pytest.approx(1.0, abs=1e-12)
    step = 1e-3 * h
    for s in near[np.argsort(-weight)[:5]]:
        up, down = w.copy(), w.copy()
        up[s] += step
        down[s] -= step
        fd = (smoothed_quantile(up, level, h) - smoothed_quantile(down, level, h)) / (2 * step)
        assert weight[near == s][0] == pytest.approx(fd, rel=3e-5)
    top = np.sort(w)[-100:]                     # carried: the 100 largest, 3 900 below
    q_top = smoothed_quantile(top, 0.9 * w.size, h, below=w.size - 100)   # level 3 600
    assert q_top == top.min() - 10 * h
    assert quantile_weights(top, q_top, h, 0.9 * w.size, below=w.size - 100)[0].size == 0


def test_probability_constraint_gradient_against_finite_differences(setting):
    spec, robot, grid, _, c = setting
    _, target = _probability(spec, 0.03)
    critical = [(j, li) for li in range(2) for j in (0, 20, 40, 205, 225, 410, 430, 450)]
    target.prepare(robot, grid, c, critical)
    g = target.constraint(robot, grid, critical, 0.0)
    value, grad = g(c)
    assert grad.shape == (1, 3) and value.shape == (1,)
    for i in range(3):
        step = 1e-5 * max(abs(c[i]), 1e-2 * abs(c[0]))
        up, down = list(c), list(c)
        up[i] += step
        down[i] -= step
        fd = (g(up)[0][0] - g(down)[0][0]) / (2 * step)
        assert grad[0, i] == pytest.approx(fd, rel=2e-3, abs=1e-6 * np.abs(grad).max())
    assert np.abs(grad).max() > 0


@pytest.mark.slow
@pytest.mark.parametrize("law", ["normal", "lognormal"])
def test_constraint_value_matches_the_checker(setting, law):
    """A design of known failure fraction (the checker, another seed): the target's sample
    fraction agrees within the interval, and its quantile is where the checker's sample has
    a fraction p' above it."""
    spec, robot, grid, checker, c = setting
    spec = replace(spec, material=replace(spec.material, E_distribution=law))
    _, target = _probability(spec, 0.03)
    v = target.verify(robot, grid, c, [(0, 0), (450, 1)])
    checker = replace(checker, law=ModuliLaw(law, E, S))
    e, _ = checker.law.sample(np.random.default_rng(0), 200_000)
    worst = worst_deflection(checker, e, grid.x, grid.y)
    known = np.mean(worst > robot.u_max)
    lo, hi = wilson_interval(int(v["sample_failures"]), target.n_samples)
    assert lo <= known <= hi, (known, lo, hi)
    above = int(np.count_nonzero(worst > v["quantile"] * robot.u_max))
    lo, hi = wilson_interval(above, worst.size)
    assert lo <= target.p_design <= hi
    assert v["dropped_above_quantile"] == 0


def test_lognormal_has_the_mean_and_sd_and_no_truncation():
    law = ModuliLaw("lognormal", E, S)
    e, redrawn = law.sample(np.random.default_rng(1), 400_000)
    assert redrawn == 0 and e.min() > 0
    assert e.mean() == pytest.approx(E, rel=2e-3) and e.std() == pytest.approx(S, rel=5e-3)
    mu, sigma = law.log_params
    assert np.log(e).mean() == pytest.approx(mu, abs=1e-3)


def test_target_sizes_and_tags(spec):
    _, t = _probability(spec, 2e-4)
    assert t.p_design == pytest.approx(0.85 * 2e-4)
    # the smallest sample with samples_per_failure = 1000 robots expected above the level
    assert t.n_samples * t.p_design >= 1000 > (t.n_samples - 1) * t.p_design
    assert t.n_tail == pytest.approx(1000, rel=1e-3)
    # carried through a stage: screen_factor = 10 times the tail, within the sample
    assert 10 * t.n_tail <= t.n_keep < 10 * t.n_tail + 1 and t.n_keep <= t.n_samples
    assert target_tag(t) == "p0.0002" and target_tag(KTarget(3)) == "k3"


@pytest.mark.parametrize("table, message", [
    ({"target": "sigma"}, "reliability.target"),
    ({"p_fail_values": [0.7]}, "reliability.p_fail_values.0"),
    ({"p_fail_values": []}, "reliability.p_fail_values"),
    ({"design_fraction": 0.9}, r"moved to \[topology\.probability\] as "
                               r"topology\.probability\.design_fraction"),
    ({"unknown": 1}, "reliability: unknown key"),
    ({"probability": {"design_fraction": 2.0}}, r"topology\.probability\.design_fraction"),
    ({"probability": {"samples_per_failure": 1}},
     r"topology\.probability\.samples_per_failure"),
])
def test_reliability_spec_errors_name_the_field(spec, table, message):
    import tomllib

    from robecolo_nlp.files import shipped_file

    data = tomllib.loads(shipped_file("problems", "robecolo.toml").read_text())
    if "probability" in table:            # the sample's settings live in [topology]
        data["topology"]["probability"] = table["probability"]
    else:
        data["reliability"] = table
    with pytest.raises(SpecError, match=message):
        parse_spec(data)


def test_material_distribution_is_a_choice(spec):
    import tomllib

    from robecolo_nlp.files import shipped_file

    data = tomllib.loads(shipped_file("problems", "robecolo.toml").read_text())
    data["material"]["E_distribution"] = "weibull"
    with pytest.raises(SpecError, match="material.E_distribution.*'normal', 'lognormal'"):
        parse_spec(data)


def test_checker_refuses_the_optimisers_seed():
    robot = replace(_robot(), p_fail=1e-2, optimiser_seed=5)
    with pytest.raises(SpecError, match="seed"):
        run_montecarlo(robot, 1000, seed=5)
    out = run_montecarlo(robot, 20_000, seed=6)
    assert out["target"]["p_fail"] == 1e-2 and "published" not in out


@pytest.mark.parametrize("design", ["eroded", "blueprint"])
def test_probability_row_through_the_nlp_against_finite_differences(spec, design):
    """dg/dx of the probability row: quantile -> c -> FE -> SIMP -> projection -> filter."""
    from robecolo_nlp.topology.inputs import with_element_size
    from robecolo_nlp.topology.nlp import TopologyNLP

    s = with_element_size(spec, 0.004)
    s = replace(s, topology=replace(s.topology, linear_solver="superlu", rho_min=1e-3,
                                    constraint_design=design))
    s, target = _probability(s, 0.05, samples_per_failure=200)
    model = TopologyInputs.of(s).link_model(PAPER.l1)
    robot = TopologyInputs.of(s).robot_data(PAPER)
    grid = WorkspaceGrid.build(PAPER, (41, 11), robot.working_mode, robot.mirrored)
    rng = np.random.default_rng(8)
    x = rng.uniform(0.4, 0.9, model.n_design)
    critical = [(0, 0), (440, 1), (225, 0), (20, 1)]
    target.prepare(robot, grid, model.compliance(x, 3.0, 8.0, sensitivities=False)[0], critical)
    nlp = TopologyNLP(model, robot, grid, critical, target, 3.0, 8.0, 0.0, 1.0, 1.0, 0.0)
    g, dg = nlp.constraints(x)
    assert dg.shape == (1, model.n_design)
    for i in np.argsort(-np.abs(dg[0]))[:4]:   # the elements that matter most
        errors = []
        for h in (1e-3, 3e-4):
            xp, xm = x.copy(), x.copy()
            xp[i] += h
            xm[i] -= h
            fd = (nlp.constraints(xp)[0][0] - nlp.constraints(xm)[0][0]) / (2 * h)
            errors.append(abs(fd - dg[0, i]) / abs(dg[0, i]))
        assert min(errors) < 2e-3, errors


def test_k_target_rows_equal_the_grid_deflections_and_their_derivatives(setting):
    """The k-target's rows (one row function mapped over q*, chained through the leg
    terms) against u_d of the whole-grid path (``ud_grid``) and central differences in c."""
    spec, robot, grid, _, c = setting
    critical = [(j, li) for li in range(2) for j in (0, 17, 205, 226, 450)]
    margin = 0.01
    g_of = KTarget(3.0).constraint(robot, grid, critical, margin)
    assert g_of.rows == len(critical)
    g, dg = g_of(c)
    assert g.shape == (len(critical),) and dg.shape == (len(critical), 3)
    ud = robot.ud_grid(grid, c, 3.0)
    u_lim = robot.u_max * (1 - margin)
    expected = np.array([(ud[li, j] ** 2 - u_lim ** 2) / u_lim ** 2 for j, li in critical])
    assert np.allclose(g, expected, rtol=1e-12, atol=1e-14)
    for i in range(3):
        step = 1e-4 * max(abs(c[i]), abs(c[0]))
        up, down = np.array(c, float), np.array(c, float)
        up[i] += step
        down[i] -= step
        fd = (g_of(up)[0] - g_of(down)[0]) / (2 * step)
        assert np.allclose(dg[:, i], fd, rtol=1e-6, atol=1e-8 * np.abs(dg).max())
    assert np.abs(dg).max() > 0
    # no configuration: no rows
    g0, dg0 = KTarget(3.0).constraint(robot, grid, [], margin)(c)
    assert g0.shape == (0,) and dg0.shape == (0, 3)
    # a pickled robot (process runners) rebuilds its row functions: the same rows
    import pickle

    again = pickle.loads(pickle.dumps(robot))
    assert "_row_functions" not in again.__dict__
    g2, dg2 = KTarget(3.0).constraint(again, grid, critical, margin)(c)
    np.testing.assert_array_equal(g2, g)
    np.testing.assert_array_equal(dg2, dg)


# --------------------------------------------------------------------------
# the probability target with the vertical requirement: a robot fails if either fails
# --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def vertical_setting(spec):
    from ..model.test_vertical import coupled_c1

    robot = TopologyInputs.of(spec).robot_data(PAPER, vertical=True)
    grid = WorkspaceGrid.build(PAPER, (41, 11), robot.working_mode, robot.mirrored)
    checker = _robot()
    c = checker.link_compliance * checker.modulus_Pa
    # a plate link 7x softer than the 50 mm strip, so that each requirement fails alone
    # in some robots of a sample
    c9 = np.array([c[0, 0], c[0, 1], c[1, 1]] + [7.0 * v for v in coupled_c1()])
    return robot, grid, checker, c9


def test_sampled_vertical_equals_the_vertical_model_and_its_derivative(vertical_setting):
    """|w_C| of sampled robots against ``model.vertical``'s Monte Carlo path (another
    formula: the blocked linear forms); d|w_C|/dc1 against central differences, whose
    error floor (steps of 1e-6 relative, O(h^2) and round-off ~1e-10) is far below the
    1e-6 tolerance."""
    from robecolo_nlp.model import vertical as vmodel

    robot, grid, _, c9 = vertical_setting
    e, _ = ModuliLaw("normal", E, S).sample(np.random.default_rng(11), 200)
    cols = [0, 40, 205, 225, 410, 450]
    geom = grid.vertical_geometry[:, cols]
    ours, grad = sampled_vertical(robot.vertical, geom, c9[3:], e, gradient=True)
    theirs = vmodel.compliance_samples(geom, c9[3:], robot.vertical.terms, e,
                                       robot.vertical.mirrored) * abs(robot.vertical.fz)
    assert np.allclose(ours, theirs, rtol=1e-12)
    for m in range(6):
        step = 1e-6 * abs(c9[3 + m])
        up, down = c9[3:].copy(), c9[3:].copy()
        up[m] += step
        down[m] -= step
        fd = (sampled_vertical(robot.vertical, geom, up, e)
              - sampled_vertical(robot.vertical, geom, down, e)) / (2 * step)
        assert np.max(np.abs(fd - grad[..., m])) <= 1e-6 * np.abs(grad[..., m]).max()


def test_either_requirement_fails_the_robot(vertical_setting, spec):
    """The target's sample failures equal an independent count: the checker's worst
    in-plane |u| over u_max or the vertical model's worst |w_C| over u_z_max."""
    from robecolo_nlp.model import vertical as vmodel

    robot, grid, checker, c9 = vertical_setting
    _, target = _probability(spec, 0.05, samples_per_failure=100)
    v = target.verify(robot, grid, c9)
    e = target.moduli
    in_plane = worst_deflection(checker, e, grid.x, grid.y) > robot.u_max
    sag = vmodel.worst_deflection(grid.vertical_geometry, c9[3:], robot.vertical.terms, e,
                                  robot.vertical.fz, robot.vertical.mirrored)
    vertical = sag > robot.vertical.u_max
    by = v["sample_failures_by_requirement"]
    assert by["in_plane"] == int(in_plane.sum()) and by["vertical"] == int(vertical.sum())
    assert v["sample_failures"] == int(np.count_nonzero(in_plane | vertical))
    # the design is chosen so that neither requirement alone explains the failures
    assert 0 < by["in_plane"] < v["sample_failures"] and 0 < by["vertical"] < v["sample_failures"]


def test_probability_row_with_vertical_rows_against_finite_differences(vertical_setting, spec):
    """dq/dc of the joint quantile row in all nine numbers (three in-plane, six plate),
    the gradient summed over the robots near the quantile only (GRADIENT_BAND)."""
    robot, grid, _, c9 = vertical_setting
    _, target = _probability(spec, 0.05, samples_per_failure=200)
    critical = [(j, li) for li in range(3) for j in (0, 40, 205, 225, 410, 450)]
    target.prepare(robot, grid, c9, critical)
    g = target.constraint(robot, grid, critical, 0.0)
    value, grad = g(c9)
    assert grad.shape == (1, 9)
    for i in range(9):
        step = 1e-5 * abs(c9[i]) if c9[i] else 1e-5 * abs(c9[0])
        up, down = c9.copy(), c9.copy()
        up[i] += step
        down[i] -= step
        fd = (g(up)[0][0] - g(down)[0][0]) / (2 * step)
        # the smoothed quantile is smooth at the bandwidth's scale; 2e-3 as for the
        # in-plane row (the kernel's curvature at the steps taken)
        assert grad[0, i] == pytest.approx(fd, rel=2e-3, abs=1e-6 * np.abs(grad).max()), i
    assert np.abs(grad[0, 3:]).max() > 0 and np.abs(grad[0, :3]).max() > 0


def test_sampled_deflections_carry_the_joint_springs(spec, vertical_setting):
    """With joint and drive springs the sample paths (in-plane and vertical) equal the
    springs' own deflection models robot by robot, and their gradients stay exact."""
    from robecolo_nlp.model.joints import JointStiffness

    robot, grid, _, c9 = vertical_setting
    springs = JointStiffness()
    sprung = TopologyInputs.of(spec).robot_data(PAPER, vertical=True, joints=springs)
    assert sprung.joints is springs and sprung.vertical.joints is springs
    e, _ = ModuliLaw("normal", E, S).sample(np.random.default_rng(12), 5)
    configs = [(j, li) for li in range(3) for j in (0, 205, 450)]
    ours = sampled_ratios(sprung, grid, configs, c9, e)
    stiff = sampled_ratios(robot, grid, configs, c9, e)
    assert np.all(ours > stiff)   # springs only add compliance
    for s in range(e.shape[1]):
        moduli = tuple(e[:, s])
        for q, (j, li) in enumerate(configs):
            if li < 2:
                ux, uy = sprung.nominal_deflection(grid, c9[:3], sprung.loads[li], moduli)
                ref = np.hypot(ux[j], uy[j]) / sprung.u_max
            else:
                w = sprung.vertical.deflection_grid(c9[3:], grid.vertical_geometry[:, [j]],
                                                    np.reshape(moduli, (4, 1, 1)))
                ref = abs(float(np.ravel(w)[0])) / sprung.vertical.u_max
            assert ours[s, q] == pytest.approx(ref, rel=1e-11)
    _, grad = sampled_ratios(sprung, grid, configs, c9, e, gradient=True)
    for i in (0, 2, 3, 6, 8):
        step = 1e-6 * abs(c9[i])
        up, down = c9.copy(), c9.copy()
        up[i] += step
        down[i] -= step
        fd = (sampled_ratios(sprung, grid, configs, up, e)
              - sampled_ratios(sprung, grid, configs, down, e)) / (2 * step)
        assert np.max(np.abs(fd - grad[..., i])) <= 1e-6 * np.abs(grad).max()
