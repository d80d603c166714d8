"""Every shipped solver file, and every kind of bad solver file."""
from pathlib import Path

import pytest

from robecolo_nlp.errors import SpecError
from robecolo_nlp.lengths_problem import solve_lengths
from robecolo_nlp.solvers import SOLVER_CONFIG_DIR, load_solver_config

SHIPPED = sorted(p.name for p in SOLVER_CONFIG_DIR.glob("*.toml"))


def test_every_shipped_file_loads_and_names_its_problems():
    assert {"ipopt.toml", "ipopt_exact.toml", "sqpmethod.toml", "mma.toml",
            "pyomo.toml"} <= set(SHIPPED)
    for name in SHIPPED:
        cfg = load_solver_config(SOLVER_CONFIG_DIR / name)
        assert cfg.problems and cfg.describe()["source"].endswith(name)


@pytest.mark.parametrize("name", ["ipopt.toml", "ipopt_exact.toml", "pyomo.toml"])
def test_lengths_solver_files_reach_the_verified_optimum(spec, params, name):
    res = solve_lengths(spec, params, load_solver_config(SOLVER_CONFIG_DIR / name),
                        starts=[spec.reference_design], sampling=(5, 2), log=lambda *a: None)
    assert res.success
    assert res.footprint_m2 == pytest.approx(0.08706, rel=0.01)
    if name == "pyomo.toml":   # the result names the NL solver that actually ran
        assert res.solver["nl_solver"] in ("ipopt", "casadi") and res.solver["pyomo_version"]


def _write(tmp_path, text):
    f = tmp_path / "solver.toml"
    f.write_text(text)
    return f


@pytest.mark.parametrize("text, words", [
    ('[solver]\nbackend = "gurobi"\nplugin = "x"\n', ["solver.backend", "'casadi'"]),
    ('[solver]\nbackend = "casadi"\nplugin = "snopt"\n', ["solver.plugin", "'ipopt'", "'sqpmethod'"]),
    ('[solver]\nbackend = "casadi"\nplugin = "ipopt"\n[options.ipopt]\ntol = "1e-8"\n',
     ["rejected by casadi/ipopt"]),
    ('[solver]\nbackend = "casadi"\nplugin = "ipopt"\n[options.ipopt]\ntolerance = 1e-8\n',
     ["rejected by casadi/ipopt", "tolerance"]),
    ('[solver]\nbackend = "casadi"\nplugin = "sqpmethod"\nproblems = ["topology"]\n',
     ["cannot solve 'topology'"]),
    ('[solver]\nbackend = "nlopt"\nplugin = "LD_MMA"\n[options.nlopt]\nmaxeval = 2.5\n',
     ["options.nlopt.maxeval", "integer"]),
    ('[solver]\nbackend = "nlopt"\nplugin = "LD_MMA"\n[options.nlopt]\nspeed = 1\n',
     ["options.nlopt.speed", "allowed"]),
    ('[solver]\nbackend = "casadi"\nplugin = "ipopt"\ncolour = 1\n', ["unknown key", "colour"]),
    ('[options]\ntol = 1\n', ["missing [solver]"]),
    ('[solver]\nbackend = "pyomo"\nplugin = "baron"\n', ["solver.plugin", "'auto'", "'ripopt'"]),
    ('[solver]\nbackend = "pyomo"\nplugin = "auto"\nproblems = ["topology"]\n',
     ["cannot solve 'topology'"]),
    ('[solver]\nbackend = "pyomo"\nplugin = "casadi"\n[options.model]\nthreshold = 3\n',
     ["options.model.threshold", "share_threshold"]),
    ('[solver]\nbackend = "pyomo"\nplugin = "casadi"\n[options.model]\nbranches = "if"\n',
     ["refuses if-then-else", "frozen"]),
    ('[solver]\nbackend = "pyomo"\nplugin = "casadi"\n[options.model]\nsharing = "tree"\n',
     ["options.model.sharing", "'expression'"]),
    ('[solver]\nbackend = "pyomo"\nplugin = "casadi"\n[options.solver]\ntol = "1e-8"\n',
     ["options.solver rejected by IPOPT"]),
    ('[solver]\nbackend = "pyomo"\nplugin = "casadi"\n[options]\ntol = 1e-8\n',
     ["[options.solver]", "unexpected ['tol']"]),
    ('[solver\nbackend=', ["not valid TOML"]),
])
def test_bad_solver_files_are_explained(tmp_path, text, words):
    with pytest.raises(SpecError) as exc:
        load_solver_config(_write(tmp_path, text))
    for w in words:
        assert w in str(exc.value), str(exc.value)


def test_missing_file_lists_the_shipped_ones(tmp_path):
    with pytest.raises(SpecError, match="ipopt.toml"):
        load_solver_config(tmp_path / "nope.toml")


def test_results_record_the_solver_file(spec, params):
    cfg = load_solver_config(SOLVER_CONFIG_DIR / "ipopt.toml")
    res = solve_lengths(spec, params, cfg, starts=[spec.reference_design], sampling=(5, 2),
                        log=lambda *a: None)
    assert Path(res.solver["source"]).name == "ipopt.toml"
    assert res.solver["plugin"] == "ipopt" and "casadi_version" in res.solver
    assert res.solver["options"]["ipopt"]["hessian_approximation"] == "limited-memory"


def test_a_failed_solve_is_reported_with_the_solver_status(spec, params):
    """sqpmethod does not converge on this problem: the failure must say so,
    with the solver's own status, instead of returning a design."""
    from robecolo_nlp.errors import SolveError

    with pytest.raises(SolveError) as exc:
        solve_lengths(spec, params, load_solver_config(SOLVER_CONFIG_DIR / "sqpmethod.toml"),
                      starts=[spec.reference_design], sampling=(5, 2), log=lambda *a: None)
    assert exc.value.status and "start 1:" in str(exc.value)
    assert exc.value.status[0] in str(exc.value)
