"""The command line's value, resource and path checks (``app.validate``), one by one: each
refusal names the option and what is allowed, each estimate bounds what is allocated."""
import os
from pathlib import Path

import pytest

from robecolo_nlp.app import validate
from robecolo_nlp.errors import SpecError
from robecolo_nlp.lengths.judge import _grid, default_region
from robecolo_nlp.spec import K_MAX


def _refused(fn, *args, words=()):
    with pytest.raises(SpecError) as err:
        fn(*args)
    text = str(err.value)
    for word in words:
        assert word in text, text
    return text


@pytest.mark.parametrize("text, value", [("12", 12), (" 7 ", 7), ("1e5", 100_000), (3, 3)])
def test_whole_numbers_read_as_written(text, value):
    assert validate.parse_integer("--samples", text) == value


@pytest.mark.parametrize("text", ["2.5", "ten", "nan", "inf", "", True])
def test_anything_else_is_not_a_whole_number(text):
    _refused(validate.parse_integer, "--samples", text, words=("--samples", "whole number"))


def test_bounds_of_a_whole_number_are_in_the_message():
    _refused(validate.samples, "1", words=("--samples", ">= 2"))
    _refused(validate.samples, str(validate.MAX_SAMPLES + 1), words=("<= 10,000,000",))
    assert validate.samples_or_auto(" Auto ") is None


def test_k_values_follow_the_rule_of_reliability_k_values():
    assert validate.k_values("2, 3,4") == (2.0, 3.0, 4.0)
    _refused(validate.k_values, "2,,3", words=("--k", "empty entry"))
    _refused(validate.k_values, "", words=("--k", "comma-separated"))
    _refused(validate.k_values, "-1", words=("--k", "reliability.k_values"))
    _refused(validate.k_values, str(2 * K_MAX), words=("--k",))
    # two values that print alike would write the same files
    _refused(validate.k_values, "3,3.0000001", words=("'_k3'", "give each k once"))
    _refused(validate.k_values, "3,3", words=("given twice",))


def test_failure_probabilities_are_in_the_open_interval_and_each_once():
    assert validate.p_fail_values("1e-3, 2e-4") == (1e-3, 2e-4)
    _refused(validate.p_fail_values, "0.5", words=("--p-fail",))
    _refused(validate.p_fail_values, "0", words=("--p-fail",))
    _refused(validate.p_fail_values, "1e-3,0.001", words=("given twice",))


def test_grid_and_montecarlo_limits():
    assert validate.grid(["41", "11"]) == (41, 11)
    _refused(validate.grid, ["1", "11"], words=("--grid", ">= 2"))
    _refused(validate.grid, ["41"], words=("--grid", "two whole numbers"))
    _refused(validate.grid, ["1000", "1000"], words=("at most 5000",))
    validate.check_montecarlo_size(50_000, (41, 11))
    _refused(validate.check_montecarlo_size, validate.MAX_SAMPLES, (1000, 5),
             words=("deflection solves",))


@pytest.mark.parametrize("h", [0.004, 0.002, 0.001])
def test_the_mesh_estimate_bounds_the_grid_the_link_is_cut_from(spec, h):
    """The estimate is made before any allocation: not below the real grid, and at most its
    two-cell margin per side above it."""
    from robecolo_nlp.topology.inputs import TopologyInputs, with_element_size

    model = TopologyInputs.of(with_element_size(spec, h)).link_model(0.28)
    nx, ny = model.mesh.nx, model.mesh.ny
    estimate = validate.mesh_cells(0.28, spec.link.width_m, h)
    assert nx * ny <= estimate <= (nx + 3) * (ny + 3)


def test_a_mesh_too_fine_is_refused_with_the_finest_allowed(spec):
    from robecolo_nlp.topology.inputs import with_element_size

    fine = with_element_size(spec, 0.0002)
    text = _refused(validate.check_mesh_size, fine, 0.28, "--element-size",
                    words=("--element-size", "at most", "element size >="))
    finest = float(text.rsplit(">=", 1)[1].split("mm")[0]) * 1e-3
    validate.check_mesh_size(with_element_size(spec, finest * 1.01), 0.28, "--element-size")


@pytest.mark.parametrize("step", [0.004, 0.002])
def test_the_judge_estimate_is_the_judges_own_grid(spec, params, step):
    d = spec.reference_design
    region = default_region((d.l0, d.l1, d.l2, None), params)
    real = _grid(region[0], region[1], step).size * _grid(region[2], region[3], step).size
    estimate = validate.judge_points(d.l0, d.l1, d.l2, step)
    assert real <= estimate <= real + (_grid(region[0], region[1], step).size
                                       + _grid(region[2], region[3], step).size + 1)


def test_zero_loads_are_refused(spec):
    from dataclasses import replace

    zero = replace(spec, requirements=replace(spec.requirements,
                                              loads_N=((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))))
    _refused(validate.check_loads, zero, words=("requirements.loads_N", "zero force"))
    validate.check_loads(spec)


def test_outputs_distinct_from_each_other_and_the_inputs_and_nothing_created(tmp_path):
    spec_file = tmp_path / "mine.toml"
    spec_file.write_text("")
    out = tmp_path / "new" / "deeper" / "result.json"
    validate.check_outputs([("--out", out), ("--plot", tmp_path / "new" / "a.png")],
                           [("--spec", spec_file)])
    assert not (tmp_path / "new").exists()            # a check creates nothing
    _refused(validate.check_outputs, [("--out", spec_file)], [("--spec", spec_file)],
             words=("--out", "also the input --spec"))
    # the same file by two spellings
    _refused(validate.check_outputs, [("--out", out), ("--plot", tmp_path / "new" / ".." /
                                                      "new" / "deeper" / "result.json")],
             words=("--out and --plot would both write",))
    link = tmp_path / "alias.toml"
    link.symlink_to(spec_file)
    _refused(validate.check_outputs, [("--out", link)], [("--spec", spec_file)],
             words=("also the input",))


def test_unwritable_places_are_named(tmp_path):
    a_file = tmp_path / "plain"
    a_file.write_text("x")
    _refused(validate.check_writable, "--out", a_file / "r.json", words=("is a file",))
    _refused(validate.check_writable, "--out", tmp_path, words=("is a folder",))
    _refused(validate.check_writable, "--out", "", words=("not a file name",))
    broken = tmp_path / "gone"
    broken.symlink_to(tmp_path / "nowhere")
    _refused(validate.check_writable, "--out", broken / "r.json", words=("broken link",))
    if os.geteuid() != 0:                             # root writes anywhere
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        try:
            _refused(validate.check_writable, "--out", locked / "r.json",
                     words=("not writable",))
        finally:
            locked.chmod(0o700)


def test_figure_formats_are_matplotlibs():
    validate.check_plot("--plot", Path("links.svg"))
    validate.check_plot("--plot", Path("links"))      # no suffix: the default format
    _refused(validate.check_plot, "--plot", "links.docx", words=("--plot", ".png"))
