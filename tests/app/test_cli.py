import json
import subprocess
import sys
from pathlib import Path

import pytest

from robecolo_nlp.app.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_check_lengths_paper_report(tmp_path):
    out = tmp_path / "paper.json"
    assert main(["check-lengths", "--design", "paper", "--json", str(out), "--step", "0.004"]) == 0
    data = json.loads(out.read_text())
    for key in ("rectangle_fits", "largest_scale", "rectangle", "footprint_m2",
                "limiting_constraint"):
        assert key in data
    assert data["footprint_m2"] == pytest.approx(0.137)
    assert data["rectangle_fits"] is True
    assert set(data["rectangle"]) == {"x_min", "x_max", "y_min", "y_max"}


def test_narrow_field_of_view_breaks_the_paper_design(tmp_path):
    out = tmp_path / "fov.json"
    assert main(["check-lengths", "--json", str(out), "--fov-sweep", "47,62"]) == 0
    rows = json.loads(out.read_text())["fov_sensitivity"]
    assert rows[0]["rectangle_fits"] is False and rows[0]["largest_scale"] < 0.85
    assert rows[1]["rectangle_fits"] is True


def test_bad_solver_file_is_reported_and_nothing_written(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[solver]\nbackend = "casadi"\nplugin = "snopt"\n')
    out = tmp_path / "never.json"
    assert main(["solve-lengths", "--solver", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "solver.plugin" in err and "'ipopt'" in err
    assert not out.exists()


def test_topology_only_solver_refused_for_lengths(tmp_path, capsys):
    mma = tmp_path / "mma.toml"
    mma.write_text('[solver]\nbackend = "nlopt"\nplugin = "LD_MMA"\nproblems = ["topology"]\n')
    assert main(["solve-lengths", "--solver", str(mma), "--out", str(tmp_path / "x.json")]) == 2
    assert "'lengths'" in capsys.readouterr().err


def test_bad_spec_gives_a_message_not_a_traceback(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text((ROOT / "problems" / "robecolo.toml").read_text().replace(
        "u_max_m = 0.0002", "u_max_m = -1"))
    proc = subprocess.run([sys.executable, "-m", "robecolo_nlp", "check-lengths", "--spec",
                           str(spec)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert "requirements.u_max_m" in proc.stderr and "Traceback" not in proc.stderr


#: each command, and an option of its own
COMMAND_OPTIONS = {"check-lengths": "--fov-sweep", "solve-lengths": "--out",
                   "solve-topology": "--lengths", "montecarlo": "--compliance",
                   "run": "--topology-lengths", "compare-prototype": "--element-size"}


def test_the_help_test_lists_every_command_of_the_parser():
    import argparse

    from robecolo_nlp.app.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set(COMMAND_OPTIONS)


@pytest.mark.slow
@pytest.mark.parametrize("cmd", sorted(COMMAND_OPTIONS))
def test_help_for_every_command(cmd):
    """Each command's help, from a subprocess: its own usage line and its own options."""
    proc = subprocess.run([sys.executable, "-m", "robecolo_nlp", cmd, "--help"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert f"robecolo_nlp {cmd}" in proc.stdout and COMMAND_OPTIONS[cmd] in proc.stdout


@pytest.mark.slow
def test_api_example_script_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "api_quick_cascade.py")],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Monte Carlo:" in proc.stdout and "satisfied True" in proc.stdout


def test_montecarlo_refuses_a_lengths_file(tmp_path, capsys):
    f = tmp_path / "l.json"
    f.write_text('{"problem": "lengths"}')
    assert main(["montecarlo", "--design", str(f)]) == 2
    assert "not a solve-topology result" in capsys.readouterr().err


def test_k_and_p_fail_are_exclusive_and_checked(tmp_path, capsys):
    out = tmp_path / "t.json"
    assert main(["solve-topology", "--k", "3", "--p-fail", "1e-3", "--out", str(out)]) == 2
    assert "--k and --p-fail" in capsys.readouterr().err
    assert main(["solve-topology", "--p-fail", "0.7", "--out", str(out)]) == 2
    assert "--p-fail" in capsys.readouterr().err
    assert main(["solve-topology", "--p-fail", "1e-3,0.001", "--out", str(out)]) == 2
    assert "twice" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_probability_design_end_to_end(tmp_path, capsys):
    """solve-topology --p-fail at 4 mm, then the checker on the design with another seed:
    within [0.5, 1.3] p by its 95 % interval, both requirements counted; on the part: at
    most p.  The constraint holds for the eroded design here: on the cut design at 4 mm the
    minimum member sizes the link and the quantile row is not active (checked fraction
    0.04 p), so the check of the optimiser's quantile against fresh robots needs a design
    the row shapes."""
    from robecolo_nlp.files import shipped_file

    text = shipped_file("problems", "robecolo.toml").read_text()
    assert 'constraint_design = "cut"' in text
    spec_path = tmp_path / "eroded.toml"
    spec_path.write_text(text.replace('constraint_design = "cut"',
                                      'constraint_design = "eroded"'))
    out = tmp_path / "t.json"
    assert main(["solve-topology", "--spec", str(spec_path), "--lengths", "paper",
                 "--p-fail", "1e-2", "--element-size", "0.004", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["k"] is None and data["reliability"]["target"] == "probability"
    assert data["verification"]["satisfied"] and data["verification"]["quantile"] <= 1.0
    report = tmp_path / "mc.json"
    assert main(["montecarlo", "--design", str(out), "--compliance", "design",
                 "--json", str(report), "--plot", str(tmp_path / "mc.png")]) == 0
    mc = json.loads(report.read_text())
    assert mc["samples"] == 50_000 and mc["link_compliance_of"] == "design"
    assert mc["ci95"][1] <= 1.3e-2 and mc["fraction"] >= 0.5e-2
    assert mc["target"]["met"] and mc["target"]["not_over_designed"]
    assert main(["montecarlo", "--design", str(out), "--json", str(tmp_path / "part.json")]) == 0
    part = json.loads((tmp_path / "part.json").read_text())
    assert part["link_compliance_of"] == "part" and part["fraction"] <= 1e-2
    seed = str(data["reliability"]["seed"])
    assert main(["montecarlo", "--design", str(out), "--seed", seed]) == 2
    assert "optimiser" in capsys.readouterr().err


@pytest.mark.slow
def test_an_unconverged_topology_solve_is_written_and_exits_3(tmp_path, capsys):
    """A verified design whose solver did not converge (here: no stagnation test, 30
    iterations in the last stage, 4 mm) is written, named with its status, and the command
    exits 3: an unconverged solve is not a pass."""
    from robecolo_nlp.files import shipped_file

    text = Path(shipped_file("problems", "robecolo.toml")).read_text()
    assert "stop_rel_change = 1e-3 " in text and "max_iter_per_stage = 200 " in text
    text = text.replace("stop_rel_change = 1e-3 ", "stop_rel_change = 0.0 ", 1)
    text = text.replace("max_iter_per_stage = 200 ", "max_iter_per_stage = 30 ", 1)
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    out = tmp_path / "t.json"
    assert main(["solve-topology", "--spec", str(spec), "--lengths", "paper", "--k", "3",
                 "--element-size", "0.004", "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert "not converged" in err and "Maximum_Iterations_Exceeded" in err
    data = json.loads(out.read_text())
    assert data["verification"]["satisfied"] and not data["solver"]["converged"]
    assert data["solver"]["status"].startswith("Maximum_Iterations_Exceeded")


def test_a_plot_path_that_is_one_of_the_parts_files_is_refused(tmp_path, capsys):
    """solve-topology writes t.json, t.npz, t_part.dxf and t_part.svg: --plot cannot be one
    of them (it would overwrite the part's outline)."""
    out = tmp_path / "t.json"
    code = main(["solve-topology", "--lengths", "paper", "--k", "3", "--element-size", "0.008",
                 "--out", str(out), "--plot", str(tmp_path / "t_part.svg")])
    assert code == 2 and "--plot" in capsys.readouterr().err
    assert not out.exists()
