"""A lengths result (check and solve) written, read back and written again gives the same
bytes; the keys its writer needs are validated on reading, naming the field."""
import json

import pytest

from robecolo_nlp.errors import SpecError
from robecolo_nlp.lengths.result import LengthsResult
from ..mutate import mutated as _mutated


@pytest.fixture(scope="module")
def checked(spec):
    from robecolo_nlp.lengths.report import check_design

    return check_design(spec, spec.reference_design, step=0.004)


@pytest.mark.parametrize("which", ["checked", "lengths_coarse"])
def test_write_read_write_gives_the_same_bytes(request, tmp_path, which):
    result = request.getfixturevalue(which)
    result.write(tmp_path / "a.json")
    back = LengthsResult.from_file(tmp_path / "a.json")
    assert back.kind == result.kind and back.design == result.design
    assert back.to_dict() == json.loads((tmp_path / "a.json").read_text())
    back.write(tmp_path / "b.json")
    assert (tmp_path / "b.json").read_bytes() == (tmp_path / "a.json").read_bytes()
    assert back.feasibility_map is None          # not written: the figure's data only


@pytest.mark.parametrize("path, value, words", [
    (("verification", "limiting_constraint"), KeyError,
     ["verification.limiting_constraint", "missing"]),
    (("verification", "limiting_constraint"), 4, ["verification.limiting_constraint",
                                                   "string"]),
    (("sampling",), KeyError, ["sampling: missing"]),
    (("sampling",), [5, 2.5], ["sampling", "2 integers"]),
    (("nlp_rectangle_center",), [0.1], ["nlp_rectangle_center", "2 numbers"]),
    (("nlp_samples",), 0, ["nlp_samples", ">= 1"]),
    (("history",), {"a": 1}, ["history", "list"]),
    (("footprints_all_readings_m2", "extra"), "big", ["footprints_all_readings_m2.extra",
                                                      "number"]),
    (("spec",), 3, ["spec", "string"]),
])
def test_a_bad_solve_result_names_the_field(lengths_coarse, tmp_path, path, value, words):
    f = tmp_path / "r.json"
    f.write_text(json.dumps(_mutated(lengths_coarse.to_dict(), path, value)))
    with pytest.raises(SpecError) as exc:
        LengthsResult.from_file(f)
    msg = str(exc.value)
    assert msg.startswith(str(f)) and "\n" not in msg
    for w in words:
        assert w in msg, msg
