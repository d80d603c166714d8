import copy
import tomllib

import pytest

from robecolo_nlp.errors import SpecError
from robecolo_nlp.files import shipped_file
from robecolo_nlp.spec import parse_spec

DEFAULT_SPEC_PATH = shipped_file("problems", "robecolo.toml")


@pytest.fixture
def raw():
    with open(DEFAULT_SPEC_PATH, "rb") as fh:
        return tomllib.load(fh)


def _err(raw, mutate):
    data = copy.deepcopy(raw)
    mutate(data)
    with pytest.raises(SpecError) as exc:
        parse_spec(data)
    return str(exc.value)


def test_shipped_spec_loads(raw):
    s = parse_spec(raw)
    assert s.reference_design.l1 == 0.28
    assert s.camera.field_of_view_deg[1] == pytest.approx(60.0, abs=1e-3)
    assert s.requirements.loads_N[1] == (0.0, 20.0, 0.0)


@pytest.mark.parametrize("mutate, words", [
    (lambda d: d["reference_design"].__setitem__("l1", -0.2), ["reference_design.l1", "> 0"]),
    (lambda d: d["requirements"].__setitem__("u_max_m", 0.0), ["requirements.u_max_m", "> 0"]),
    (lambda d: d["requirements"].__setitem__("u_max_m", "0.2 mm"), ["requirements.u_max_m", "number"]),
    (lambda d: d["robot"].pop("distal_diameter_m"), ["robot.distal_diameter_m", "missing"]),
    (lambda d: d["robot"].__setitem__("colour", "oak"), ["robot", "unknown", "colour", "allowed"]),
    (lambda d: d["robot"].__setitem__("working_mode", "elbow_up"), ["robot.working_mode", "'outer'"]),
    (lambda d: d["camera"].__setitem__("width_px", 19.5), ["camera.width_px", "integer"]),
    (lambda d: d["length_problem"].__setitem__("sampling", [9]), ["length_problem.sampling"]),
    (lambda d: d["length_problem"]["bounds"].__setitem__("l0", [0.5, 0.1]), ["bounds.l0", "exceeds"]),
    (lambda d: d["requirements"]["loads_N"].__setitem__("f1", [20.0, 0.0]), ["loads_N.f1", "3 numbers"]),
    (lambda d: d.__setitem__("extra_table", {}), ["unknown", "extra_table"]),
    (lambda d: d["topology"].__setitem__("filter_boundary", "mirror"),
     ["topology.filter_boundary", "'void'", "'normalised'"]),
    (lambda d: d["topology"].__setitem__("divergence_max_g", -1.0),
     ["topology.divergence_max_g", ">= 0.0"]),
    (lambda d: d["topology"].__setitem__("beta_element_limit_m", 0.0),
     ["topology.beta_element_limit_m", "> 0.0"]),
    (lambda d: d["topology"].__setitem__("filter_radius_per_design_cell", -1.0),
     ["topology.filter_radius_per_design_cell", ">= 0.0"]),
    (lambda d: d["topology"].__setitem__("filter_radius_per_design_cell", "two"),
     ["topology.filter_radius_per_design_cell"]),
    (lambda d: d["topology"].__setitem__("filter_radius_per_design_cell", 0.5),
     ["topology.filter_radius_per_design_cell", "0", ">= 1"]),
    (lambda d: d["topology"].__setitem__("hessian", "exact"),
     ["topology.hessian", "'adaptive'", "'diagonal'", "'lbfgs'"]),
    (lambda d: d["topology"].__setitem__("blas_threads", -1), ["topology.blas_threads", ">= 0"]),
])
def test_bad_spec_names_the_field(raw, mutate, words):
    msg = _err(raw, mutate)
    for w in words:
        assert w in msg, msg
