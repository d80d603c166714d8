"""The Monte Carlo report is typed (``MonteCarloResult``), a dict for the callers that use
it as one, and written, read back and written again gives the same bytes."""
import dataclasses
import json

import numpy as np
import pytest

from robecolo_nlp.checks.montecarlo import (MonteCarloResult, ProbabilityCheck, Requirement,
                                            Requirements, RobotDescription, Statistics,
                                            run_montecarlo)
from robecolo_nlp.errors import SpecError
from robecolo_nlp.model.stiffness import ReliabilityModel
from ..mutate import mutated as _mutated

N = 2000


@pytest.fixture(scope="module")
def robot(topology_coarse):
    """The k = 3 part as cut, with its vertical requirement."""
    return RobotDescription.from_result(topology_coarse[2][3.0])


@pytest.fixture(scope="module")
def report(robot):
    rel = ReliabilityModel(robot.e_mean, robot.e_std, "vector")
    return run_montecarlo(robot, N, seed=7, grid=(21, 6), reliability=rel)


def test_the_report_is_typed_and_stays_a_dict(report, robot):
    assert isinstance(report, MonteCarloResult) and isinstance(report, dict)
    assert report.samples == report["samples"] == N and report.seed == 7
    assert report.grid == [21, 6] and report.link_compliance_of == "part"
    assert report.unacceptable == report["unacceptable"] and report.k == 3.0
    req = report.requirements
    assert isinstance(req, Requirements) and isinstance(req.in_plane, Requirement)
    assert isinstance(req.vertical, Requirement) and req.vertical.load_N == robot.vertical.load_N
    assert isinstance(req.in_plane.worst_deflection_m, Statistics)
    assert report.worst_deflection_m.max == report["worst_deflection_m"]["max"] == \
        float(report.worst.max())
    assert report.worst.shape == (N,) and report.taylor_vs_mc["configurations"]
    assert report.target is None and "target" not in report      # a k design
    # what the callers do with it: add keys, take the array out, write it as JSON
    copy = MonteCarloResult(report)
    copy["design"] = "t.json"
    worst = copy.pop("_worst")
    assert worst is report.worst and copy.worst is None and copy.design == "t.json"
    text = json.dumps(copy, allow_nan=False)
    assert json.loads(text) == copy.to_dict()
    assert "_worst" not in report.to_dict() and type(report.to_dict()["requirements"]) is dict


def test_write_read_write_gives_the_same_bytes(report, tmp_path):
    report.write(tmp_path / "a.json")
    back = MonteCarloResult.from_file(tmp_path / "a.json")
    assert isinstance(back.requirements.vertical.worst_deflection_m, Statistics)
    assert back == report.to_dict() and back.worst is None
    back.write(tmp_path / "b.json")
    assert (tmp_path / "b.json").read_bytes() == (tmp_path / "a.json").read_bytes()


def test_a_probability_check_and_caller_keys_round_trip(robot, tmp_path):
    case = dataclasses.replace(robot, p_fail=0.05, optimiser_seed=11, k=None)
    out = run_montecarlo(case, N, seed=7, grid=(21, 6))
    assert isinstance(out.target, ProbabilityCheck) and out.target.p_fail == 0.05
    assert out.k is None and "published" not in out
    out.pop("_worst")
    out["design"] = "topology_p0.05.json"           # as the command line and the run add
    out["constraint_design_check"] = {"unacceptable": 3}
    out.write(tmp_path / "p.json")
    back = MonteCarloResult.from_file(tmp_path / "p.json")
    assert back.design == "topology_p0.05.json" and back.target.met == out.target.met
    back.write(tmp_path / "q.json")
    assert (tmp_path / "q.json").read_bytes() == (tmp_path / "p.json").read_bytes()


def test_no_vertical_data_reads_back(robot, tmp_path):
    out = run_montecarlo(dataclasses.replace(robot, vertical=None,
                                             vertical_skipped="no part"), N, seed=3,
                         grid=(11, 4))
    assert out.requirements.vertical is None and out.unacceptable_both is None
    out.write(tmp_path / "a.json")
    back = MonteCarloResult.from_file(tmp_path / "a.json")
    assert back.requirements.vertical is None and back.vertical_skipped == "no part"


@pytest.mark.parametrize("path, value, words", [
    (("samples",), KeyError, ["samples: missing"]),
    (("samples",), 0, ["samples: must be >= 1"]),
    (("seed",), 1.5, ["seed: expected an integer"]),
    (("fraction",), 1.5, ["fraction: must be <= 1.0"]),
    (("ci95",), [0.1], ["ci95: expected a list of 2"]),
    (("link_compliance_of",), "guess", ["link_compliance_of", "'design'"]),
    (("requirements", "in_plane", "unacceptable"), -1,
     ["requirements.in_plane.unacceptable", ">= 0"]),
    (("requirements", "vertical", "worst_deflection_m", "max"), "big",
     ["requirements.vertical.worst_deflection_m.max", "number"]),
    (("requirements", "in_plane", "limit_m"), KeyError, ["requirements.in_plane.limit_m",
                                                         "missing"]),
    (("k",), "three", ["k: expected a number"]),
    (("_worst",), [0.1, 0.2], ["_worst", "not part of a report"]),
])
def test_a_bad_report_names_the_field(report, tmp_path, path, value, words):
    f = tmp_path / "mc.json"
    f.write_text(json.dumps(_mutated(report.to_dict(), path, value)))
    with pytest.raises(SpecError) as exc:
        MonteCarloResult.from_file(f)
    msg = str(exc.value)
    assert msg.startswith(str(f)) and "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_the_in_plane_numbers_are_those_of_the_robots(report, robot):
    """The typed report's worst deflections against the checker's slow loop reference (full
    2 x 2 algebra per robot and configuration) for the first 30 robots of its sample (the
    same seed and law), to 1e-10: two routes through the same arithmetic in another order."""
    from ..checks.test_montecarlo import _direct_worst

    rng = np.random.default_rng(7)
    e, _ = robot.law.sample(rng, N)
    r = robot.rectangle
    gx, gy = np.meshgrid(np.linspace(r["x_min"], r["x_max"], 21),
                         np.linspace(r["y_min"], r["y_max"], 6))
    first = _direct_worst(robot, e[:, :30], gx.ravel(), gy.ravel())
    np.testing.assert_allclose(report.worst[:30], first, rtol=1e-10)
    assert report.requirements.in_plane.unacceptable == int(np.sum(report.worst > robot.u_max))
