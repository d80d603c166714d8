"""The problem spec: the shipped file's values, the declarations, the one-line errors."""
import copy
import dataclasses
import json
import math
import tomllib
from pathlib import Path

import pytest

from robecolo_nlp import spec as S
from robecolo_nlp.errors import SpecError
from robecolo_nlp.files import shipped_file
from robecolo_nlp.spec import load_spec, parse_spec
from robecolo_nlp.spec_reference import declared_names, markdown, rows

DEFAULT_SPEC_PATH = shipped_file("problems", "robecolo.toml")
#: every value of the shipped spec, field by field, with its Python type (tuples marked)
SHIPPED = Path(__file__).parent / "data" / "spec_shipped.json"


@pytest.fixture
def raw():
    with open(DEFAULT_SPEC_PATH, "rb") as fh:
        return tomllib.load(fh)


def _err(raw, mutate):
    data = copy.deepcopy(raw)
    mutate(data)
    with pytest.raises(SpecError) as exc:
        parse_spec(data)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("spec"), msg
    return msg


def _encoded_like(obj, ref, path="spec"):
    """``obj`` in the fixture's encoding, reading only the fields the fixture lists."""
    if isinstance(ref, dict) and "__class__" in ref:
        assert type(obj).__name__ == ref["__class__"], path
        return {"__class__": ref["__class__"],
                **{k: _encoded_like(getattr(obj, k), v, f"{path}.{k}")
                   for k, v in ref.items() if k != "__class__"}}
    if isinstance(ref, dict) and "__tuple__" in ref:
        assert isinstance(obj, tuple), f"{path}: {type(obj).__name__}, expected a tuple"
        assert len(obj) == len(ref["__tuple__"]), path
        return {"__tuple__": [_encoded_like(o, r, f"{path}[{i}]")
                              for i, (o, r) in enumerate(zip(obj, ref["__tuple__"]))]}
    if isinstance(ref, dict):
        assert isinstance(obj, dict) and set(map(str, obj)) == set(ref), path
        return {str(k): _encoded_like(v, ref[str(k)], f"{path}.{k}") for k, v in obj.items()}
    assert type(obj) is type(ref), f"{path}: {type(obj).__name__} vs {type(ref).__name__}"
    return obj


def test_shipped_spec_loads(raw):
    s = parse_spec(raw)
    assert s.reference_design.l1 == 0.28
    assert s.camera.field_of_view_deg[1] == pytest.approx(60.0, abs=1e-3)
    assert s.requirements.loads_N[1] == (0.0, 20.0, 0.0)
    assert s.requirements.end_effector_noise_px == s.requirements.pixel_noise_px == 0.1
    assert s.joints == S.JointSpec() and s.joints.enabled is False
    assert s.reference.footprint_m2 == 0.1372 and s.reference.montecarlo_samples == 50_000
    assert s.reference.montecarlo_failures == {2.0: 160, 3.0: 53, 4.0: 29, 5.0: 10}
    assert s.reference.montecarlo_failures[3] == 53
    assert s.reference.design == s.reference_design
    assert s.topology.penalty == s.topology.continuation[-1]


def test_shipped_spec_has_the_recorded_values():
    """Every field recorded in tests/data/spec_shipped.json: same value, same Python type."""
    ref = json.loads(SHIPPED.read_text())
    got = json.loads(json.dumps(_encoded_like(load_spec(), ref)))
    assert got == ref


def test_the_defaults_are_the_shipped_values(raw):
    """Only the required keys given: every other field takes its declared default, which
    is the shipped value."""
    def required_only(cls, table):
        out = {}
        for name, decl in cls.__spec_decls__.items():
            if decl.required and name in table:
                sub = table[name]
                out[name] = (required_only(decl.table, sub)
                             if decl.table is not None and isinstance(sub, dict)
                             and decl.type_text == "table" else sub)
        return out

    minimal = required_only(S.Spec, raw)
    assert set(minimal) == {"robot", "camera", "requirements", "material"}
    minimal["reference_design"] = raw["reference_design"]
    ref = json.loads(SHIPPED.read_text())
    ref["name"] = "unnamed"
    got = json.loads(json.dumps(_encoded_like(parse_spec(minimal), ref)))
    assert got == ref


@pytest.mark.parametrize("mutate, words", [
    (lambda d: d["reference_design"].__setitem__("l1", -0.2),
     ["spec field reference_design.l1 = -0.2", "(0, 10] m"]),
    (lambda d: d["requirements"].__setitem__("u_max_m", 0.0),
     ["requirements.u_max_m = 0.0", "[1e-06, 1] m"]),
    (lambda d: d["requirements"].__setitem__("u_max_m", "0.2 mm"),
     ["requirements.u_max_m = '0.2 mm'", "expected a number"]),
    (lambda d: d["robot"].pop("distal_diameter_m"), ["robot.distal_diameter_m", "missing"]),
    (lambda d: d["robot"].__setitem__("colour", "oak"),
     ["spec table robot", "unknown", "colour", "allowed", "working_mode"]),
    (lambda d: d["robot"].__setitem__("working_mode", "elbow_up"),
     ["robot.working_mode = 'elbow_up'", "'outer'", "'same_right'"]),
    (lambda d: d["camera"].__setitem__("width_px", 19.5),
     ["camera.width_px = 19.5", "whole number"]),
    (lambda d: d["length_problem"].__setitem__("sampling", [9]),
     ["length_problem.sampling = [9]", "2 whole numbers"]),
    (lambda d: d["length_problem"]["bounds"].__setitem__("l0", [0.5, 0.1]),
     ["length_problem.bounds.l0", "exceeds"]),
    (lambda d: d["length_problem"]["bounds"].__setitem__("l0", [0.0, 0.1]),
     ["length_problem.bounds.l0[0] = 0.0", "(0, 10] m"]),
    (lambda d: d["requirements"]["loads_N"].__setitem__("f1", [20.0, 0.0]),
     ["requirements.loads_N.f1", "3 numbers"]),
    (lambda d: d["requirements"]["loads_N"].__setitem__("f1", [20.0, 0.0, 1e9]),
     ["requirements.loads_N.f1[2] = 1e+09", "[-100000, 100000]"]),
    (lambda d: d.__setitem__("extra_table", {}), ["spec: unknown", "extra_table"]),
    (lambda d: d.pop("robot"), ["spec table robot: missing"]),
    (lambda d: d.__setitem__("robot", 3), ["spec table robot = 3: expected a table"]),
    (lambda d: d["topology"].__setitem__("filter_boundary", "mirror"),
     ["topology.filter_boundary", "'void'", "'normalised'"]),
    (lambda d: d["topology"].__setitem__("divergence_max_g", -1.0),
     ["topology.divergence_max_g = -1.0", "[0, 1e+06]"]),
    (lambda d: d["topology"].__setitem__("beta_element_limit_m", 0.0),
     ["topology.beta_element_limit_m = 0.0", "(0, 100] m"]),
    (lambda d: d["topology"].__setitem__("filter_radius_per_design_cell", -1.0),
     ["topology.filter_radius_per_design_cell", "[0, 100]"]),
    (lambda d: d["topology"].__setitem__("filter_radius_per_design_cell", "two"),
     ["topology.filter_radius_per_design_cell = 'two'", "expected a number"]),
    (lambda d: d["topology"].__setitem__("filter_radius_per_design_cell", 0.5),
     ["topology.filter_radius_per_design_cell", "0", ">= 1"]),
    (lambda d: d["topology"].__setitem__("hessian", "exact"),
     ["topology.hessian", "'adaptive'", "'diagonal'", "'lbfgs'"]),
    (lambda d: d["topology"].__setitem__("blas_threads", -1),
     ["topology.blas_threads = -1", "[0, 1024]"]),
    (lambda d: d["reliability"].__setitem__("k_values", [2.0, math.nan]),
     ["reliability.k_values[1] = nan", "finite", "[0, 1000]"]),
    (lambda d: d["link"].__setitem__("width_m", 0.05),
     ["link.hole_diameter_m = 0.06", "smaller than link.width_m"]),
    (lambda d: d["link"].__setitem__("thickness_m", [0.042, 0.042]),
     ["link.thickness_m", "each candidate once"]),
    (lambda d: d["link"].__setitem__("thickness_m", [0.042, 5.0]),
     ["link.thickness_m[1] = 5.0", "[0.001, 0.5] m"]),
    (lambda d: d["topology"].__setitem__("beta_continuation", [1, 4, 2]),
     ["topology.beta_continuation", "must not decrease"]),
    (lambda d: d["topology"].__setitem__("monotone_k", "yes"),
     ["topology.monotone_k = 'yes'", "true or false"]),
    (lambda d: d["material"].__setitem__("poisson", 0.5), ["material.poisson = 0.5", "[0, 0.5)"]),
    (lambda d: d["material"].__setitem__("E_mean_Pa", 1e15),
     ["material.E_mean_Pa = 1e+15", "[1e+08, 1e+12] Pa"]),
    (lambda d: d["material"].__setitem__("density_kg_m3", 1.0),
     ["material.density_kg_m3 = 1.0", "[50, 20000] kg/m^3"]),
    (lambda d: d["camera"].__setitem__("focal_length_m", 1e6),
     ["camera.focal_length_m = 1e+06", "[0.001, 1] m"]),
    (lambda d: d["reference_design"]["camera"].__setitem__("theta", 100.0),
     ["reference_design.camera.theta = 100.0", "[-2 pi, 2 pi] rad"]),
    (lambda d: d["reliability"].__setitem__("p_fail_values", [0.7]),
     ["reliability.p_fail_values[0] = 0.7", "(0, 0.5)"]),
    (lambda d: d["reference"]["montecarlo_failures"].__setitem__("2", 60_000),
     ["reference.montecarlo_failures", "60000 failures of 50000"]),
    (lambda d: d["reference"]["montecarlo_failures"].__setitem__("two", 3),
     ["reference.montecarlo_failures.two", "k a number in [0, 1000]"]),
    (lambda d: d.__setitem__("joints", {"enabled": True, "drive_tilt_Nm_per_rad": 1.0}),
     ["joints.drive_tilt_Nm_per_rad = 1.0", "[100, 1e+12] N m/rad"]),
    (lambda d: d["length_problem"].__setitem__("starts", [{"l0": 0.1}]),
     ["length_problem.starts[0].l1", "missing"]),
])
def test_bad_spec_names_the_field(raw, mutate, words):
    msg = _err(raw, mutate)
    for w in words:
        assert w in msg, msg


def test_the_message_in_full(raw):
    assert _err(raw, lambda d: d["topology"].__setitem__("element_size_m", 1e308)) == (
        "spec field topology.element_size_m = 1e+308: must be in [0.0001, 0.02] m")
    assert _err(raw, lambda d: d["requirements"].__setitem__("pixel_noise_px", {"x": 1})) == (
        "spec table requirements.pixel_noise_px: unknown key(s) x; allowed keys are: "
        "end_effector, leg_edges")


def test_several_errors_show_the_first_and_count_the_rest(raw):
    def two(d):
        d["camera"]["width_px"] = 0
        d["topology"]["rho_min"] = 5.0
    assert _err(raw, two) == ("spec field camera.width_px = 0: must be in [1, 100000] px "
                              "(and 1 more)")


def test_a_key_that_moved_or_is_computed_says_so(raw):
    msg = _err(raw, lambda d: d["topology"].__setitem__("filter_radius_m", 0.0025))
    assert msg.startswith("spec field topology.filter_radius_m: removed;")
    assert "min_member_m" in msg
    assert "topology.continuation" in _err(raw, lambda d: d["topology"].__setitem__(
        "penalty", 3.0))
    assert "thickness_m = [..]" in _err(raw, lambda d: d["link"].__setitem__(
        "thickness_candidates_m", [0.04, 0.05]))
    assert "leg_edges" in _err(raw, lambda d: d["requirements"].__setitem__(
        "end_effector_noise_override_px", 0.02))
    # attributes of the Python object that are no TOML keys are unknown keys
    assert "unknown key(s) source" in _err(raw, lambda d: d.__setitem__("source", "x"))


def test_a_spec_with_the_link_in_topology_is_told_where_it_moved(raw):
    """The keys that moved out of [topology] (physical inputs apart from the solver's
    settings): one line naming the old key and its new table and name."""
    for old, new in (("link_width_m", "link.width_m"), ("thickness_m", "link.thickness_m"),
                     ("k_values", "reliability.k_values"),
                     ("distal_wall_thickness_m", "robot.distal_wall_thickness_m")):
        msg = _err(raw, lambda d: d["topology"].__setitem__(old, 0.05))
        assert msg == f"spec field topology.{old}: moved to [{new.split('.')[0]}] as {new}"


def test_pixel_noise_a_number_or_per_feature(raw):
    data = copy.deepcopy(raw)
    data["requirements"]["pixel_noise_px"] = {"leg_edges": 0.4, "end_effector": 0.025}
    r = parse_spec(data).requirements
    assert (r.pixel_noise_px, r.end_effector_noise_px) == (0.4, 0.025)
    assert type(r.pixel_noise_px) is float
    data["requirements"]["pixel_noise_px"] = 0.3
    r = parse_spec(data).requirements
    assert r.pixel_noise_px == r.end_effector_noise_px == 0.3
    # one number given: the end-effector value follows a replaced pixel_noise_px
    assert dataclasses.replace(r, pixel_noise_px=0.2).end_effector_noise_px == 0.2
    assert "pixel_noise_px.end_effector: missing" in _err(raw, lambda d: d[
        "requirements"].__setitem__("pixel_noise_px", {"leg_edges": 0.4}))
    assert "pixel_noise_px.end_effector = 50" in _err(raw, lambda d: d[
        "requirements"].__setitem__("pixel_noise_px", {"leg_edges": 0.4, "end_effector": 50}))


def test_thickness_one_or_candidates(raw):
    data = copy.deepcopy(raw)
    data["link"]["thickness_m"] = [0.042, 0.049, 0.056]
    t = parse_spec(data).link
    assert t.thickness_m == 0.042 and t.thickness_candidates_m == (0.042, 0.049, 0.056)
    data["link"]["thickness_m"] = [0.049]
    t = parse_spec(data).link
    assert t.thickness_m == 0.049 and t.thickness_candidates_m == ()


def test_the_reference_tables(raw):
    data = copy.deepcopy(raw)
    del data["reference"]
    assert parse_spec(data).reference is None
    del data["reference_design"]
    s = parse_spec(data)
    assert s.reference_design is None and s.reference is None
    # the paper's design given once, in [reference.design]: [reference_design] is it too
    data["reference"] = {"design": copy.deepcopy(raw["reference_design"])}
    s = parse_spec(data)
    assert s.reference_design == s.reference.design and s.reference_design.l0 == 0.125
    assert s.reference.montecarlo_failures[2] == 160      # the paper's values by default
    both = copy.deepcopy(raw)
    both["reference"]["design"] = copy.deepcopy(raw["reference_design"])
    assert parse_spec(both).reference.design == parse_spec(raw).reference_design
    both["reference"]["design"]["l0"] = 0.2
    assert "spec field reference.design: differs from [reference_design]" in _err(
        both, lambda d: None)


def test_the_joint_table(raw):
    data = copy.deepcopy(raw)
    data["joints"] = {"enabled": True, "bearing_radial_N_per_m": 2e8}
    j = parse_spec(data).joints
    assert j.enabled and j.bearing_radial_N_per_m == 2e8 and j.drive_torsion_Nm_per_rad == 2e4
    assert "spec table joints: unknown key(s) stiff" in _err(
        raw, lambda d: d.__setitem__("joints", {"stiff": 1.0}))


def test_other_tables_are_kept_as_given(raw):
    data = copy.deepcopy(raw)
    data["montecarlo"] = {"samples": 3}
    assert parse_spec(data).extra == {"montecarlo": {"samples": 3}}


def test_spec_objects_are_frozen_dataclasses(raw):
    s = parse_spec(raw)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.link.thickness_m = 0.1
    t = dataclasses.replace(s.topology, element_size_m=0.004)
    assert t.element_size_m == 0.004 and t.rho_min == s.topology.rho_min
    assert dataclasses.asdict(s)["material"]["E_mean_Pa"] == 12772e6
    assert s.camera.with_vertical_fov(47.0).field_of_view_deg[1] == pytest.approx(47.0)
    assert s.length_problem.lower[0] == 0.1 and s.length_problem.upper[-1] == math.pi


def test_every_field_is_declared_with_kind_unit_range_and_description():
    names = [name for name, _ in S.fields()]
    assert len(names) == len(set(names))
    for name, decl in S.fields():
        assert decl.kind in S.KINDS, name
        assert decl.doc and decl.doc[0].isupper(), name
        if decl.type_text.startswith(("number", "integer", "list of")) and "tables" not in \
                decl.type_text:
            r = decl.range
            assert r is not None and r.low is not None and r.high is not None, name
            assert r.low < r.high, name
        if decl.options:
            assert decl.default_value() in decl.options, name
        if decl.range is not None and not decl.required and decl.type_text in ("number",
                                                                              "integer"):
            d = decl.default_value()
            assert d is None or decl.range.contains(d), name
    assert {d.kind for _, d in S.fields() if _.startswith(("robot.", "camera.width",
                                                          "material.", "requirements.",
                                                          "link.", "joints."))} \
        == {S.PHYSICAL}
    # the solver's tables hold solver settings only (the length problem's start points are
    # designs, declared as the reference design is)
    assert {d.kind for name, d in S.fields() if name.startswith(("topology.", "length_problem."))
            and not name.startswith("length_problem.starts[]")} == {S.SOLVER}


def test_the_command_line_rules_come_from_the_declarations():
    assert S.RULES["topology.element_size_m"] == {"low": 1e-4, "low_open": False, "high": 0.02,
                                                  "high_open": False, "unit": "m"}
    assert S.RULES["reliability.p_fail"] == {"low": 0.0, "low_open": True, "high": 0.5,
                                             "high_open": True}
    assert S.RULES["length_problem.verify_step_m"]["high"] == 0.05
    assert S.RULES["reliability.k_values"]["high"] == S.K_MAX


def test_results_read_designs_by_the_same_ranges():
    good = {"l0": 0.125, "l1": 0.28, "l2": 0.4,
            "camera": {"xc": 0.0, "yc": 0.38, "zc": 0.9, "phi": 0.0, "theta": math.pi,
                       "psi": 0.0}}
    assert S.LengthDesign.from_dict(good).l1 == 0.28
    bad = copy.deepcopy(good)
    bad["l0"] = 0.0
    with pytest.raises(SpecError, match=r"design\.l0: must be > 0\.0 \(m\)"):
        S.LengthDesign.from_dict(bad)
    bad["l0"] = 20.0
    with pytest.raises(SpecError, match=r"design\.l0: must be <= 10\.0 \(m\)"):
        S.LengthDesign.from_dict(bad)


def test_the_reference_lists_every_field_grouped_by_kind():
    text = markdown()
    for name in declared_names():        # a row, or the heading of its table
        assert f"`{name}`" in text or f"`[{name}]`" in text, name
    # every declared input field of every class is listed at least once
    listed = {id(d) for _, _, d, _ in rows()}
    for _, decl in S.fields():
        assert id(decl) in listed, decl.name
    physical, solver = text.index("## Physical inputs"), text.index("## Solver settings")
    assert physical < solver
    assert text.index("`material.E_mean_Pa`") < solver < text.index("`topology.element_size_m`")
    row = next(ln for ln in text.splitlines() if ln.startswith("| `topology.element_size_m`"))
    assert "[0.0001, 0.02]" in row and "| m |" in row and "| solver |" in row
