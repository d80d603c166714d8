"""Result files read back are validated like a spec: one line naming the field."""
import json

import pytest

from robecolo_nlp.errors import SpecError
from robecolo_nlp.lengths.result import LengthsResult
from robecolo_nlp.topology.result import TopologyResult
from .mutate import mutated as _mutated


@pytest.fixture(scope="module")
def topo_dict(topology_coarse):
    return topology_coarse[2][3.0].to_dict()


@pytest.fixture(scope="module")
def lengths_dict(lengths_coarse):
    return lengths_coarse.to_dict()


def _write(tmp_path, data, name="r.json"):
    f = tmp_path / name
    f.write_text(data if isinstance(data, str) else json.dumps(data))
    return f


@pytest.mark.parametrize("path, value, words", [
    (("k",), KeyError, ["k: missing"]),
    (("k",), "three", ["k: expected a number"]),
    (("k",), -1, ["k: must be >= 0"]),
    (("lengths", "l1"), 0.0, ["lengths.l1", "> 0"]),
    (("lengths", "l2"), -0.4, ["lengths.l2", "> 0"]),
    (("material", "E_mean_Pa"), -12e9, ["material.E_mean_Pa", "> 0"]),
    (("material", "E_std_Pa"), "wide", ["material.E_std_Pa", "number"]),
    (("link_compliance", "matrix"), [[1, 0], [0, 1]], ["link_compliance.matrix", "3 x 3"]),
    (("link_compliance", "modulus_Pa"), 0, ["link_compliance.modulus_Pa", "> 0"]),
    (("workspace_rectangle", "x_max"), -1.0, ["workspace_rectangle", "x_min", "below"]),
    (("working_mode",), "sideways", ["working_mode", "'outer'"]),
    (("distal_link", "diameter_m"), 0, ["distal_link.diameter_m", "> 0"]),
    (("loads_N",), [[0, 0, 0], [0, 0, 0]], ["loads_N", "zero force"]),
    (("loads_N",), [[20, 0]], ["loads_N.0", "3 numbers"]),
    (("u_max_m",), 0.0, ["u_max_m", "> 0"]),
    (("proximal_2_mirrored",), "yes", ["proximal_2_mirrored", "true or false"]),
])
def test_bad_topology_results_name_the_field(tmp_path, topo_dict, path, value, words):
    f = _write(tmp_path, _mutated(topo_dict, path, value))
    with pytest.raises(SpecError) as exc:
        TopologyResult.from_file(f)
    msg = str(exc.value)
    assert msg.startswith(str(f)) and "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_nan_in_the_compliance_is_refused(tmp_path, topo_dict):
    text = json.dumps(topo_dict).replace(
        str(topo_dict["link_compliance"]["matrix"][0][0]), "NaN", 1)
    with pytest.raises(SpecError, match="not valid JSON|finite"):
        TopologyResult.from_file(_write(tmp_path, text))
    data = _mutated(topo_dict, ("link_compliance", "matrix"), [[float("nan")] * 3] * 3)
    with pytest.raises(SpecError, match="finite"):
        TopologyResult.from_dict(data)


@pytest.mark.parametrize("content, words", [
    ("", ["empty"]),
    ('{"problem": "topology", "k": 3', ["not valid JSON"]),
    ("[1, 2, 3]", ["expected a JSON object", "list"]),
    ('{"problem": "lengths"}', ["not a solve-topology result", "'lengths'"]),
])
def test_unreadable_files_are_explained(tmp_path, content, words):
    with pytest.raises(SpecError) as exc:
        TopologyResult.from_file(_write(tmp_path, content))
    for w in words:
        assert w in str(exc.value)


def test_a_folder_or_a_missing_file_is_explained(tmp_path):
    with pytest.raises(SpecError, match="is a folder"):
        TopologyResult.from_file(tmp_path)
    with pytest.raises(SpecError, match="no such file"):
        LengthsResult.from_file(tmp_path / "nope.json")


@pytest.mark.parametrize("path, value, words", [
    (("design", "l0"), 0.0, ["design.l0", "> 0"]),
    (("design", "camera", "zc"), "high", ["design.camera.zc", "number"]),
    (("kind",), "guess", ["kind", "'check'"]),
    (("verification", "rectangle_fits"), False, ["rectangle_fits = False", "given"]),
    (("footprint_m2",), float("inf"), ["footprint_m2", "finite"]),
])
def test_bad_lengths_results_name_the_field(tmp_path, lengths_dict, path, value, words):
    data = _mutated(lengths_dict, path, value)
    with pytest.raises(SpecError) as exc:
        LengthsResult.from_dict(data)
    for w in words:
        assert w in str(exc.value), str(exc.value)


def test_a_topology_file_is_not_a_lengths_file(tmp_path, topo_dict):
    with pytest.raises(SpecError, match="not a check-lengths or solve-lengths result"):
        LengthsResult.from_file(_write(tmp_path, topo_dict))
