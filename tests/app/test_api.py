"""The scripting API (``import robecolo_nlp as rn``): solver settings as names, files, dicts
or objects; targets by k or p_fail; sweeps with and without a runner; warm starts from a
result read back from its files."""
import tomllib

import pytest

import robecolo_nlp as rn
from robecolo_nlp.files import shipped_file


def test_solver_settings_as_name_path_dict_and_object_are_the_same():
    path = shipped_file("solvers_config", "ipopt.toml")
    by_name = rn.solver_config("ipopt.toml")
    by_path = rn.solver_config(str(path))
    by_dict = rn.solver_config(tomllib.loads(path.read_text()))
    assert rn.solver_config(by_name) is by_name
    for other in (by_path, by_dict):
        assert (other.backend, other.plugin, other.options, other.problems) == \
            (by_name.backend, by_name.plugin, by_name.options, by_name.problems)


@pytest.mark.parametrize("settings, message", [
    ({"solver": {"backend": "casadi", "plugin": "snopt7"}}, "solver.plugin"),
    ({"options": {}}, "missing \\[solver\\]"),
    ("no_such_solver", "solver file not found"),
])
def test_bad_solver_settings_name_what_is_wrong(settings, message):
    with pytest.raises(rn.SpecError, match=message):
        rn.solver_config(settings)


def test_bad_targets_and_runners_are_refused(spec):
    with pytest.raises(rn.SpecError, match="k or p_fail"):
        rn.solve_topology(spec, "paper", k=3, p_fail=1e-3, element_size=0.008)
    with pytest.raises(rn.SpecError, match="k_values or p_fail_values"):
        rn.sweep(spec, "paper", k_values=[2], p_fail_values=[1e-2])
    with pytest.raises(rn.SpecError, match="runner"):
        rn.sweep(spec, "paper", k_values=[2], runner=3, element_size=0.008)


@pytest.mark.slow
def test_sweep_serial_runner_and_warm_start_from_a_loaded_result(spec, tmp_path):
    """A k sweep through the serial runner (independent cold solves) at 4 mm; a loaded
    result warm-starts a stricter target on the same mesh, and needs fewer iterations than
    the cold solve of that target (it reruns the final stages only)."""
    quiet = dict(element_size=0.004, log=lambda *a: None)
    results = rn.sweep(spec, "paper", k_values=[2, 3], runner="serial", **quiet)
    assert [r.k for r in results] == [2.0, 3.0]
    assert all(r.verification["satisfied"] for r in results)
    path = tmp_path / "k3.json"
    results[1].write(path)
    loaded = rn.TopologyResult.load(path)
    warm = rn.solve_topology(spec, "paper", k=4, warm_start=loaded, **quiet)
    cold = rn.solve_topology(spec, "paper", k=4, **quiet)
    assert warm.verification["satisfied"] and cold.verification["satisfied"]
    assert warm.solver["iterations"] < cold.solver["iterations"]
    # the same link model is needed: another mesh is refused with the reason
    with pytest.raises(rn.SpecError, match="elements"):
        rn.solve_topology(spec, "paper", k=4, warm_start=loaded, element_size=0.008,
                          log=lambda *a: None)


@pytest.mark.slow
def test_a_plain_runner_object_is_used_and_left_open(spec):
    """Any object with map(function, items) is a runner: no name, no context manager
    needed, and the sweep does not close what the caller passed."""
    class Plain:
        closed = False

        def map(self, function, items):
            return [function(item) for item in items]

        def close(self):
            self.closed = True

    runner = Plain()
    results = rn.sweep(spec, "paper", k_values=[2], element_size=0.008, runner=runner,
                       log=lambda *a: None)
    assert results[0].verification["satisfied"] and not runner.closed
    assert results[0].extra["sweep"]["pass"] == "independent (Plain runner)"


@pytest.mark.slow
def test_thickness_candidates_table_and_figure_from_the_study_script(spec, tmp_path):
    """Two candidate thicknesses at 8 mm through rn.sweep, then
    examples/thickness_study.py --from reads the results back: its table names both and the
    kept one, and the figure is written."""
    import subprocess
    import sys
    from dataclasses import replace
    from pathlib import Path

    from robecolo_nlp.topology.targets import target_tag

    s = replace(spec, link=replace(spec.link, thickness_m=0.04,
                                   thickness_candidates_m=(0.04, 0.05)))
    for res in rn.sweep(s, "paper", k_values=[2, 3], element_size=0.008, log=lambda *a: None):
        table = res.extra["thickness"]
        assert [r["thickness_m"] for r in table["candidates"]] == [0.04, 0.05]
        assert res.link_domain["thickness_m"] == table["chosen_m"]
        res.write(tmp_path / f"topology_{target_tag(res)}.json")
    script = Path(__file__).resolve().parents[2] / "examples" / "thickness_study.py"
    proc = subprocess.run([sys.executable, str(script), str(tmp_path), "--from", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "| k | 40 mm | 50 mm | kept |" in proc.stdout
    assert (tmp_path / "zz1_vs_k_per_thickness.png").stat().st_size > 0
    assert (tmp_path / "thickness_study.md").read_text() in proc.stdout + "\n"
