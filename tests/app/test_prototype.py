"""``compare-prototype`` on a 4 mm k = 3 link, its input errors, and the accuracy against
the measured noise (C4's noise per feature, ``check-lengths``' admissible noise)."""
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from robecolo_nlp.app.cli import main
from robecolo_nlp.app.prototype import LETTERS, MEASURED, QUANTITIES
from robecolo_nlp.lengths import constraints as cons

#: the paper's Tables 4-7 and measured noise, transcribed beside the paper (not by this code)
PAPER_MEASUREMENTS = json.loads((Path(__file__).resolve().parents[1] / "data" /
                                 "paper_prototype_measurements.json").read_text())
MODEL_KEYS = {"material", "joints", *QUANTITIES}


@pytest.fixture(scope="module")
def design4(tmp_path_factory):
    """A k = 3 link for the paper's lengths on a 4 mm mesh (solve-topology)."""
    out = tmp_path_factory.mktemp("design") / "topology_k3.json"
    assert main(["solve-topology", "--k", "3", "--element-size", "0.004",
                 "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def report4(design4, tmp_path_factory):
    folder = tmp_path_factory.mktemp("compare")
    out, png = folder / "prototype.json", folder / "prototype.png"
    assert main(["compare-prototype", "--design", str(design4), "--json", str(out),
                 "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000
    return json.loads(out.read_text())


def test_report_has_the_keys_five_finite_values_each_and_the_measurements(report4):
    assert set(report4["measured"]) == set(QUANTITIES)
    ref = PAPER_MEASUREMENTS
    assert report4["measured"] == {
        "inplane_x_mm": ref["table4_inplane_deflection_mm_20N"]["load_x"],
        "inplane_y_mm": ref["table4_inplane_deflection_mm_20N"]["load_y"],
        "vertical_mm": ref["table5_vertical_deflection_mm_20N"],
        "accuracy_caseB_um": ref["table7_accuracy_um"]["case_B"]}
    assert {"isotropic", "laminate", "laminate_joints"} <= set(report4["models"])
    for name, m in report4["models"].items():
        assert set(m) == MODEL_KEYS, name
        assert m["material"] in ("isotropic", "laminate")
        assert isinstance(m["joints"], bool)
        for q in QUANTITIES:
            assert len(m[q]) == 5 and all(math.isfinite(v) and v > 0 for v in m[q]), (name, q)
    models = report4["models"]
    assert models["isotropic"]["material"] == "isotropic" and not models["isotropic"]["joints"]
    assert models["laminate"]["material"] == "laminate" and not models["laminate"]["joints"]
    assert models["laminate_joints"]["joints"] is True
    lam = report4["laminate"]
    assert set(lam) == {"ply", "plane", "angles_deg", "ply_thickness_m", "A_Pa_m", "D_Pa_m3"}
    assert set(lam["ply"]) == {"E_L_Pa", "E_R_Pa", "E_T_Pa", "G_LR_Pa", "G_LT_Pa", "G_RT_Pa",
                               "nu_LR", "nu_LT", "nu_RT"}
    assert np.shape(lam["A_Pa_m"]) == (3, 3) and np.shape(lam["D_Pa_m3"]) == (3, 3)
    assert lam["angles_deg"] == [0.0, 45.0, -45.0, 0.0, -45.0, 45.0, 0.0]
    assert lam["ply_thickness_m"] * len(lam["angles_deg"]) == pytest.approx(0.049)
    assert [p["letter"] for p in report4["points"]] == list(LETTERS)


def test_the_measured_numbers_are_the_papers_tables():
    """The measurements the model faces, against the hand transcription of Tables 4-7."""
    from robecolo_nlp.app.prototype import (MEASURED_ACCURACY_CASE_A_UM, MEASURED_NOISE_PX,
                                            MEASURED_REPEATABILITY_UM)

    ref = PAPER_MEASUREMENTS
    assert ref["table4_inplane_deflection_mm_20N"]["points"] == list(LETTERS)
    assert MEASURED["inplane_x_mm"] == ref["table4_inplane_deflection_mm_20N"]["load_x"]
    assert MEASURED["inplane_y_mm"] == ref["table4_inplane_deflection_mm_20N"]["load_y"]
    assert MEASURED["vertical_mm"] == ref["table5_vertical_deflection_mm_20N"]
    assert MEASURED["accuracy_caseB_um"] == ref["table7_accuracy_um"]["case_B"]
    assert MEASURED_ACCURACY_CASE_A_UM == ref["table7_accuracy_um"]["case_A"]
    assert MEASURED_REPEATABILITY_UM == ref["table6_repeatability_um"]
    assert MEASURED_NOISE_PX == ref["measured_noise_px"]


def test_laminate_is_softer_than_the_isotropic_board_and_springs_add_compliance(report4):
    """E_x of the 0/45/-45 stack (6.4 GPa) < E_L: every in-plane deflection grows; the joint
    springs in series add to every deflection."""
    m = report4["models"]
    for q in ("inplane_x_mm", "inplane_y_mm", "vertical_mm"):
        assert all(b > a for a, b in zip(m["isotropic"][q], m["laminate"][q])), q
        assert all(b > a for a, b in zip(m["laminate"][q], m["laminate_joints"][q])), q
    # the accuracy is the camera's and the geometry's, whatever the link
    for name in m:
        assert m[name]["accuracy_caseB_um"] == m["isotropic"]["accuracy_caseB_um"]
    # the isotropic analysis is the part's own (topology.part, the refined mesh)
    assert report4["design"]["isotropic_vs_own_part_analysis_rel"] < 1e-9
    fit = report4["fit"]
    held_out = set(LETTERS) - set(fit["points"])
    assert set(fit["residuals"]["vertical_mm"]) == held_out


def test_the_solve_path_gives_the_same_part(design4, report4, tmp_path):
    """Without --design the k = 3 link is solved as solve-topology does."""
    out = tmp_path / "solved.json"
    assert main(["compare-prototype", "--element-size", "0.004", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["design"]["solve"]["element_size_m"] == 0.004
    for name in ("isotropic", "laminate", "laminate_joints"):
        for q in QUANTITIES:
            assert data["models"][name][q] == pytest.approx(report4["models"][name][q],
                                                            rel=1e-9)


@pytest.mark.parametrize("argv, option", [
    (["--design", "no_such_result.json"], "--design"),
    (["--element-size", "5"], "--element-size"),
    (["--design", "x.json", "--element-size", "0.004"], "--element-size"),
    (["--plot", "fig.xyz"], "--plot"),
])
def test_bad_input_is_one_line_naming_the_option(argv, option, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["compare-prototype", *argv, "--json", "out.json"]) == 2
    err = capsys.readouterr().err.strip()
    assert option in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out.json").exists()


def test_outputs_never_overwrite_each_other_or_the_input(design4, tmp_path, capsys):
    same = tmp_path / "same.png"
    assert main(["compare-prototype", "--design", str(design4), "--json", str(same),
                 "--plot", str(same)]) == 2
    assert "--plot" in capsys.readouterr().err
    before = design4.read_bytes()
    assert main(["compare-prototype", "--design", str(design4), "--json", str(design4)]) == 2
    assert "--json" in capsys.readouterr().err and design4.read_bytes() == before


# --------------------------------------------------------------------------
# C4 against the measured noise
# --------------------------------------------------------------------------

def test_c4_error_is_linear_in_each_features_noise(spec, params):
    """Case B reads the leg edges' noise, case A the end-effector point's (None: the single
    value, bit for bit); each error is proportional to its noise."""
    d = spec.reference_design
    x, y = np.meshgrid(np.linspace(-0.4, 0.4, 9), np.linspace(0.286, 0.486, 3))
    dv = (d.l0, d.l1, d.l2, d.camera)
    base = cons.evaluate(params, dv, x, y)
    same = cons.evaluate(replace(params, end_effector_noise_px=params.noise_px), dv, x, y)
    assert np.array_equal(base["error_m"], same["error_m"])
    assert all(np.array_equal(a, b) for a, b in zip(base["C4"], same["C4"]))
    # case B ignores the point's noise and scales with the edges'
    other = cons.evaluate(replace(params, end_effector_noise_px=0.025), dv, x, y)
    assert np.array_equal(base["error_m"], other["error_m"])
    four = cons.evaluate(replace(params, noise_px=4 * params.noise_px), dv, x, y)
    assert np.allclose(four["error_m"], 4 * base["error_m"], rtol=1e-13)
    a1 = cons.evaluate(replace(params, controller="A"), dv, x, y)
    a2 = cons.evaluate(replace(params, controller="A", end_effector_noise_px=0.025), dv, x, y)
    assert np.allclose(a2["error_m"], a1["error_m"] * 0.025 / params.noise_px, rtol=1e-13)


def test_check_lengths_reports_the_admissible_noise(tmp_path, capsys):
    out = tmp_path / "paper.json"
    assert main(["check-lengths", "--json", str(out), "--step", "0.004"]) == 0
    assert "admissible pixel noise" in capsys.readouterr().out
    v = json.loads(out.read_text())["verification"]
    a = v["admissible_noise"]
    assert a["feature"] == "leg_edges" and a["controller"] == "B"
    # the judge again with the leg edges' noise at the admissible value: the worst error
    # in the rectangle is then the limit (C4 is linear in the noise; judged to 1e-9)
    spec = (Path(__file__).resolve().parents[2] / "problems" / "robecolo.toml").read_text()
    assert spec.count("pixel_noise_px = 0.1\n") == 1
    variant = tmp_path / "admissible.toml"
    variant.write_text(spec.replace("pixel_noise_px = 0.1\n",
                                    f"pixel_noise_px = {a['admissible_noise_px']!r}\n"))
    again = tmp_path / "again.json"
    assert main(["check-lengths", "--spec", str(variant), "--json", str(again),
                 "--step", "0.004"]) == 0
    v2 = json.loads(again.read_text())["verification"]
    assert v2["max_error_in_rectangle_m"] == pytest.approx(5e-4, rel=1e-9)
    assert v2["admissible_noise"]["admissible_noise_px"] == pytest.approx(
        a["admissible_noise_px"], rel=1e-9)
    # the paper's design at the measured 0.4 px: C4's bound exceeds the limit
    assert 0.1 < a["admissible_noise_px"] < 0.4
