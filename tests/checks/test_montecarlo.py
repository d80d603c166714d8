import dataclasses
import json
import math

import numpy as np
import pytest

from robecolo_nlp.errors import SpecError
from robecolo_nlp.model import vertical
from robecolo_nlp.model.kinematics import posture
from robecolo_nlp.model.moduli import ModuliLaw
from robecolo_nlp.model.stiffness import DistalLink
from robecolo_nlp.checks.montecarlo import (RobotDescription, VerticalDescription,
                                            run_montecarlo, sample_moduli,
                                            vertical_worst_deflection, wilson_interval,
                                            worst_deflection)
from robecolo_nlp.topology.result import TopologyResult, compliance_record

E, S = 12.772e9, 2043.5e6


def _robot(mirrored=True):
    c = np.array([[9.5e-7, 7.6e-7, -2.3e-5], [7.6e-7, 5.2e-6, 1.1e-5], [-2.3e-5, 1.1e-5, 2.4e-2]])
    return RobotDescription(0.125, 0.28, 0.4, {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286,
                                               "y_max": 0.486}, (1, -1), c, E,
                            math.pi * 0.08 ** 2 / 4, mirrored, E, S, 2e-4,
                            ((20.0, 0.0), (0.0, 20.0)), 3.0, [])


def test_sampler_moments_and_reproducibility():
    e, redrawn = sample_moduli(np.random.default_rng(0), 200_000, E, S)
    assert e.shape == (4, 200_000) and redrawn == 0
    assert e.mean() == pytest.approx(E, rel=2e-3)
    assert e.std() == pytest.approx(S, rel=3e-3)
    assert abs(np.corrcoef(e)[0, 1]) < 0.01
    again, _ = sample_moduli(np.random.default_rng(0), 200_000, E, S)
    assert np.array_equal(e, again)


def test_non_positive_tail_is_redrawn():
    e, redrawn = sample_moduli(np.random.default_rng(1), 10_000, 1.0, 1.0)
    assert redrawn > 0 and e.min() > 0.05


def _direct_worst(robot, e, xs, ys):
    """Slow reference: loops over samples and configurations, full 2x2 algebra."""
    out = np.zeros(e.shape[1])
    ct = robot.link_compliance[:2, :2] * robot.modulus_Pa
    mirror = np.diag([1.0, -1.0])
    for s in range(e.shape[1]):
        worst = 0.0
        for x, y in zip(xs, ys):
            p = posture(np.array(x), np.array(y), robot.l0, robot.l1, robot.l2, robot.working_mode)
            k = np.zeros((2, 2))
            for leg, (w, u) in enumerate((((p.w1x, p.w1y), (p.u1x, p.u1y)),
                                          ((p.w2x, p.w2y), (p.u2x, p.u2y)))):
                ang = math.atan2(float(w[1]), float(w[0]))
                r = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
                cl = mirror @ ct @ mirror if leg == 1 and robot.mirrored else ct
                u = np.array([float(u[0]), float(u[1])])
                c = u @ (r @ cl @ r.T) @ u / e[leg, s] + robot.l2 / (robot.distal_area * e[2 + leg, s])
                k += np.outer(u, u) / c
            for f in robot.loads:
                worst = max(worst, np.linalg.norm(np.linalg.solve(k, f)))
        out[s] = worst
    return out


@pytest.mark.parametrize("mirrored", [True, False])
def test_vectorised_checker_matches_a_loop(mirrored):
    robot = _robot(mirrored)
    e, _ = sample_moduli(np.random.default_rng(3), 300, E, S)
    xs, ys = np.meshgrid(np.linspace(-0.4, 0.4, 5), np.linspace(0.286, 0.486, 3))
    fast = worst_deflection(robot, e, xs.ravel(), ys.ravel(), chunk=128)
    slow = _direct_worst(robot, e, xs.ravel(), ys.ravel())
    np.testing.assert_allclose(fast, slow, rtol=1e-10)


def test_wilson_interval_known_case():
    # 53 of 50 000 (paper Table 8, k = 3)
    lo, hi = wilson_interval(53, 50_000)
    assert lo == pytest.approx(8.10e-4, rel=2e-3)
    assert hi == pytest.approx(1.387e-3, rel=2e-3)
    # coverage on a known binomial: about 95 % of intervals hold the truth
    rng = np.random.default_rng(7)
    hits = sum(lo <= 0.01 <= hi for lo, hi in (wilson_interval(c, 2000)
                                               for c in rng.binomial(2000, 0.01, 2000)))
    assert 0.93 <= hits / 2000 <= 0.97


# --------------------------------------------------------------------------
# the vertical requirement
# --------------------------------------------------------------------------

#: a part's (w, theta_x, theta_y) compliance at unit modulus scale: the k = 3 part of
#: ``solve-topology --lengths paper --k 3 --element-size 0.004`` (part.vertical), rounded
C1_VERTICAL = {"ww": 21187.5, "wx": -8653.4, "wy": -133417.3, "xx": 1471126.1,
               "xy": 8654.3, "yy": 1079115.0}
FZ, UZ_MAX = 20.0, 5e-4


def _vertical(shear_ratio=vertical.DEFAULT_SHEAR_RATIO, limit=UZ_MAX):
    c1 = tuple(C1_VERTICAL[name] for name in vertical.ENTRIES)
    terms = vertical.DistalBeam(0.4, DistalLink(0.08), shear_ratio).terms()
    return VerticalDescription(c1, terms, FZ, limit, shear_ratio)


def _vertical_robot(mirrored=True, **kw):
    return dataclasses.replace(_robot(mirrored), vertical=_vertical(**kw))


def _grid(robot, grid=(41, 11)):
    r = robot.rectangle
    gx, gy = np.meshgrid(np.linspace(r["x_min"], r["x_max"], grid[0]),
                         np.linspace(r["y_min"], r["y_max"], grid[1]))
    return gx.ravel(), gy.ravel()


def _direct_vertical_worst(robot, e, xs, ys):
    """Reference: ``model.vertical.deflection`` robot by robot (one robot's four moduli at
    a time), the maximum of |w_C| over the grid."""
    p = posture(np.asarray(xs), np.asarray(ys), robot.l0, robot.l1, robot.l2,
                robot.working_mode)
    geom = vertical.geometry(p)
    v = robot.vertical
    return np.array([np.max(np.abs(vertical.deflection(geom, v.c1, v.terms, tuple(e[:, s]),
                                                         v.load_N, robot.mirrored)))
                     for s in range(e.shape[1])])


def _sample(robot, samples, seed):
    """The moduli ``run_montecarlo`` draws for (samples, seed): its first draw of the rng."""
    law = robot.law or ModuliLaw("normal", robot.e_mean, robot.e_std)
    return law.sample(np.random.default_rng(seed), samples)[0]


@pytest.mark.parametrize("mirrored", [True, False])
def test_vertical_worst_equals_the_model_deflection(mirrored):
    robot = _vertical_robot(mirrored)
    e, _ = sample_moduli(np.random.default_rng(4), 200, E, S)
    xs, ys = _grid(robot)
    fast = vertical_worst_deflection(robot, e, xs, ys)
    slow = _direct_vertical_worst(robot, e, xs, ys)
    # the same algebra summed in another order (linear forms in 1/E by a matrix product):
    # rounding only, ~1e-15; a wrong modulus order or leg is > 1e-3 (asserted below)
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=0.0)
    swapped = vertical_worst_deflection(robot, e[[2, 3, 0, 1]], xs, ys)
    assert np.max(np.abs(swapped / slow - 1)) > 1e-3


def test_run_montecarlo_checks_the_vertical_on_the_same_robots_and_grid():
    robot = _vertical_robot()
    n, seed = 400, 21
    out = run_montecarlo(robot, n, seed=seed)
    ref = _direct_vertical_worst(robot, _sample(robot, n, seed), *_grid(robot))
    got = out["requirements"]["vertical"]["worst_deflection_m"]
    # the same numbers as the test above (1e-12); the mean and std also sum in another
    # order: rounding of 400 terms, < 1e-13
    assert got["max"] == pytest.approx(ref.max(), rel=1e-12)
    assert got["mean"] == pytest.approx(ref.mean(), rel=1e-12)
    assert got["std"] == pytest.approx(ref.std(), rel=1e-9)   # a difference of squares
    assert got["p99"] == pytest.approx(np.quantile(ref, 0.99), rel=1e-12)
    assert out["requirements"]["vertical"]["limit_m"] == UZ_MAX
    assert out["vertical_skipped"] is None


def _worsts(robot, n, seed):
    e = _sample(robot, n, seed)
    xs, ys = _grid(robot)
    return worst_deflection(robot, e, xs, ys), vertical_worst_deflection(robot, e, xs, ys)


def test_vertical_limits_below_and_above_every_robot():
    robot = _vertical_robot()
    n, seed = 2000, 5
    w, wz = _worsts(robot, n, seed)
    # in-plane limit above every robot: only the vertical limit decides
    loose = dataclasses.replace(robot, u_max=2 * w.max())
    low = dataclasses.replace(loose, vertical=_vertical(limit=0.5 * wz.min()))
    out = run_montecarlo(low, n, seed=seed)
    assert out["requirements"]["vertical"]["unacceptable"] == n
    assert out["requirements"]["in_plane"]["unacceptable"] == 0
    assert out["unacceptable"] == n and out["fraction"] == 1.0
    high = dataclasses.replace(loose, vertical=_vertical(limit=2 * wz.max()))
    out = run_montecarlo(high, n, seed=seed)
    assert out["requirements"]["vertical"]["unacceptable"] == 0
    assert out["unacceptable"] == 0 and out["fraction"] == 0.0
    # and the other way round: the vertical limit above all, the in-plane below all
    out = run_montecarlo(dataclasses.replace(high, u_max=0.5 * w.min()), n, seed=seed)
    assert out["requirements"]["in_plane"]["unacceptable"] == n
    assert out["requirements"]["vertical"]["unacceptable"] == 0
    assert out["unacceptable"] == n


def test_either_count_is_the_union_of_the_two_sets():
    robot = _vertical_robot()
    n, seed = 5000, 9
    w, wz = _worsts(robot, n, seed)
    u_max, uz_max = np.quantile(w, 0.9), np.quantile(wz, 0.9)
    case = dataclasses.replace(robot, u_max=float(u_max), vertical=_vertical(limit=uz_max))
    out = run_montecarlo(case, n, seed=seed)
    a, b = np.flatnonzero(w > u_max), np.flatnonzero(wz > uz_max)
    union, both = np.union1d(a, b), np.intersect1d(a, b)
    # neither set holds the other: a max of the two counts or their sum would not pass
    assert len(union) > max(len(a), len(b)) and len(both) > 0
    assert out["requirements"]["in_plane"]["unacceptable"] == len(a)
    assert out["requirements"]["vertical"]["unacceptable"] == len(b)
    assert out["unacceptable"] == len(union) and out["unacceptable_both"] == len(both)
    assert out["fraction"] == len(union) / n
    assert out["ci95"] == list(wilson_interval(len(union), n))


def test_vertical_fraction_at_a_quantile_limit():
    robot = _vertical_robot()
    n, q = 20_000, 0.95
    _, wz = _worsts(robot, n, 1)
    limit = float(np.quantile(wz, q))
    case = dataclasses.replace(robot, vertical=_vertical(limit=limit))
    same = run_montecarlo(case, n, seed=1)["requirements"]["vertical"]["fraction"]
    # the same robots: the quantile lies between two neighbouring order statistics
    assert abs(same - (1 - q)) <= 1.0 / n
    # fresh robots: the fraction estimates 1 - q; the difference of two independent
    # estimates has sd sqrt(2 q (1 - q) / n) = 2.2e-3, allowed 5 sd
    fresh = run_montecarlo(case, n, seed=2)["requirements"]["vertical"]["fraction"]
    assert abs(fresh - (1 - q)) <= 5 * math.sqrt(2 * q * (1 - q) / n)


#: the in-plane report's keys (other code and tests read them)
OLD_KEYS = {"samples", "seed", "grid", "grid_points", "link_compliance_of", "loads", "k",
            "u_max_m", "unacceptable", "fraction", "ci95", "ci_method", "moduli",
            "redrawn_moduli", "truncation", "worst_deflection_m", "mc_wall_s",
            "bounds_implied_by_k", "wall_s", "_worst"}


def test_without_vertical_data_the_in_plane_check_is_the_report():
    robot = _robot()
    n, seed = 3000, 3
    out = run_montecarlo(robot, n, seed=seed)
    assert OLD_KEYS <= set(out)
    assert out["requirements"]["vertical"] is None and out["unacceptable_both"] is None
    assert out["vertical_skipped"]
    ip = out["requirements"]["in_plane"]
    assert out["unacceptable"] == ip["unacceptable"] and out["fraction"] == ip["fraction"]
    assert out["worst_deflection_m"] == ip["worst_deflection_m"]
    # the in-plane numbers do not depend on whether the vertical is checked (same sample)
    with_v = run_montecarlo(dataclasses.replace(robot, vertical=_vertical()), n, seed=seed)
    assert with_v["requirements"]["in_plane"] == {**ip, "wall_s": with_v["requirements"][
        "in_plane"]["wall_s"]}
    np.testing.assert_array_equal(with_v["_worst"], out["_worst"])
    assert OLD_KEYS <= set(with_v)


C_IN_PLANE = np.array([[9.5e-7, 7.6e-7, -2.3e-5], [7.6e-7, 5.2e-6, 1.1e-5],
                       [-2.3e-5, 1.1e-5, 2.4e-2]])


def _result(part=True, vertical_section=True, **material):
    data = {"problem": "topology", "k": 3.0, "zz1R_kgm2": 0.13, "zz1_kgm2": 0.018,
            "link_mass_kg": 0.7, "lengths": {"l0": 0.125, "l1": 0.28, "l2": 0.4,
                                             "source": "paper"},
            "workspace_rectangle": {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286,
                                    "y_max": 0.486},
            "link_compliance": compliance_record(C_IN_PLANE, E),
            "material": {"E_mean_Pa": E, "E_std_Pa": S, "poisson": 0.3,
                         "density_kg_m3": 720.0, **material},
            "distal_link": {"diameter_m": 0.08, "wall_thickness_m": None},
            "working_mode": "outer", "proximal_2_mirrored": True,
            "loads_N": [[20.0, 0.0, 0.0], [0.0, 20.0, 0.0]], "u_max_m": 2e-4}
    if part:
        data["part"] = {"level": 0.5, "link_compliance": compliance_record(C_IN_PLANE, E)}
        if vertical_section:
            data["part"]["vertical"] = {
                "load_N": FZ, "limit_m": UZ_MAX, "max_nominal_m": 2.3e-4, "max_ud_m": 3.1e-4,
                "argmax": [0.4, 0.486], "satisfied": True,
                "link_compliance": {"entries": dict(C1_VERTICAL),
                                    "dofs": ["w", "theta_x", "theta_y"],
                                    "units": "m/N, 1/N, rad/(N m) at unit modulus scale"}}
    return TopologyResult.from_dict(json.loads(json.dumps(data)))


def test_from_result_reads_the_vertical_section():
    robot = RobotDescription.from_result(_result())
    # a result read back always has the material's distal_shear_ratio (its reader fills the
    # spec's default, 1/16, where an older file has none)
    assert robot.vertical == dataclasses.replace(_vertical(), shear_ratio_from="material")
    assert robot.vertical_skipped is None
    out = run_montecarlo(robot, 500, seed=1)
    assert out["requirements"]["vertical"]["shear_ratio_from"] == "material"
    json.dumps({k: v for k, v in out.items() if k != "_worst"}, allow_nan=False)


def test_from_result_takes_the_material_shear_ratio():
    result = _result()
    # set on the read result: the validating reader keeps only the material keys it knows
    result.material["distal_shear_ratio"] = 1 / 20
    v = RobotDescription.from_result(result).vertical
    assert v.shear_ratio == 1 / 20 and v.shear_ratio_from == "material"
    assert v.terms == vertical.DistalBeam(0.4, DistalLink(0.08), 1 / 20).terms()
    result.material["distal_shear_ratio"] = 0.0
    with pytest.raises(SpecError, match="material.distal_shear_ratio"):
        RobotDescription.from_result(result)


@pytest.mark.parametrize("how, words", [
    ({"vertical_section": False}, "no vertical section"),
    ({"part": False}, "no part section")])
def test_results_without_vertical_data_skip_it(how, words):
    robot = RobotDescription.from_result(_result(**how))
    assert robot.vertical is None and words in robot.vertical_skipped
    out = run_montecarlo(robot, 500, seed=1)
    assert out["requirements"]["vertical"] is None and words in out["vertical_skipped"]
    assert out["unacceptable"] == out["requirements"]["in_plane"]["unacceptable"]


def test_the_design_compliance_skips_the_vertical():
    robot = RobotDescription.from_result(_result(), use_part=False)
    assert robot.vertical is None and "--compliance design" in robot.vertical_skipped


@pytest.mark.parametrize("key, value, words", [
    ("xx", -1.0, "not positive definite"), ("ww", float("nan"), "finite")])
def test_a_broken_vertical_compliance_is_refused(key, value, words):
    result = _result()
    result.extra["part"]["vertical"]["link_compliance"]["entries"][key] = value
    with pytest.raises(SpecError, match=words):
        RobotDescription.from_result(result)


def test_checker_carries_the_joint_springs():
    """With springs the checker's worst |u| equals the optimiser's sample path with the
    same springs (``topology.targets.sampled_deflections``, another formula), and exceeds
    the ideal joints' robot by robot."""
    from dataclasses import replace as dc_replace

    from robecolo_nlp.model.joints import JointStiffness
    from robecolo_nlp.spec import load_spec
    from robecolo_nlp.topology.inputs import TopologyInputs
    from robecolo_nlp.topology.robot import Lengths, WorkspaceGrid
    from robecolo_nlp.topology.targets import sampled_deflections

    springs = JointStiffness()
    ideal = _robot()
    sprung = dc_replace(ideal, joints=springs)
    e, _ = sample_moduli(np.random.default_rng(21), 400, E, S)
    lengths = Lengths(ideal.l0, ideal.l1, ideal.l2, ideal.rectangle, "paper")
    robot = TopologyInputs.of(load_spec()).robot_data(lengths, joints=springs)
    grid = WorkspaceGrid.build(lengths, (41, 11), robot.working_mode, robot.mirrored)
    ours = worst_deflection(sprung, e, grid.x, grid.y)
    c = ideal.link_compliance * ideal.modulus_Pa
    configs = [(j, li) for li in range(2) for j in range(grid.n)]
    theirs = sampled_deflections(robot, grid, configs, (c[0, 0], c[0, 1], c[1, 1]),
                                 e).max(axis=1)
    assert np.allclose(ours, theirs, rtol=1e-10)
    assert np.all(ours > worst_deflection(ideal, e, grid.x, grid.y))


def test_published_counts_come_from_the_reference_only():
    """No reference: no published column; with the spec's [reference]: its count for k."""
    from robecolo_nlp.spec import load_spec

    robot = _robot()
    assert "published" not in run_montecarlo(robot, 2000, seed=4)
    out = run_montecarlo(robot, 2000, seed=4, reference=load_spec().reference)
    assert out["published"] == {"unacceptable": 53, "samples": 50_000, "fraction": 53 / 50_000}
