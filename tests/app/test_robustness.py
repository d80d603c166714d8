"""Robustness: every command fed the input classes a new user produces.

Each case runs ``main(argv)`` in-process and is classified:

* ``result``     exit 0 with the outputs written (a correct result);
* ``clean``      the expected exit code (2 bad input, 3 solve failed / not satisfied /
                 no verdict), one line on stderr naming the input, no traceback, and
                 no file created, changed or removed;
* ``traceback``  an exception escaped ``main`` or stderr holds "Traceback";
* ``silent``     exit 0 where an error was due;
* ``hang``       no answer within the time limit (SIGALRM);
* ``data lost``  an input, or a file that existed before, changed or vanished;
* ``other``      a clean-looking failure with the wrong exit code or several lines.

Each case requires its own outcome to be ``result`` or ``clean``; after the module the
``robustness_table`` fixture tallies the cases that ran into a table (``-s`` prints it;
``ROBUSTNESS_TABLE=path`` writes it as Markdown).  Signals are tested in subprocesses (a
real SIGINT / SIGTERM).
"""
import copy
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robecolo_nlp.app.cli import main

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data"
TOPO = DATA / "topology_k3_6mm.json"      # solve-topology --element-size 0.006 --solver mma
SPEC_TEXT = (ROOT / "problems" / "robecolo.toml").read_text()
TIME_LIMIT_S = 120

#: case id -> (command, outcome); filled as the cases run
OUTCOMES = {}
COMMANDS = ("check-lengths", "solve-lengths", "solve-topology", "montecarlo", "run")


# --------------------------------------------------------------------------
# inputs
# --------------------------------------------------------------------------

def _spec_variant(text_from, text_to, count=1):
    assert SPEC_TEXT.count(text_from) >= 1, text_from
    return SPEC_TEXT.replace(text_from, text_to, count)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A folder of good and bad input files (read-only for the cases)."""
    d = tmp_path_factory.mktemp("inputs")
    assert main(["check-lengths", "--step", "0.01", "--json", str(d / "lengths.json")]) == 0
    lengths = json.loads((d / "lengths.json").read_text())
    topo = json.loads(TOPO.read_text())
    (d / "topology.json").write_text(json.dumps(topo))

    def put(name, text):
        (d / name).write_text(text)

    put("empty.json", "")
    put("blank.json", "   \n")
    put("truncated.json", TOPO.read_text()[:200])
    put("list.json", "[1, 2, 3]")
    put("text.json", "not json at all")
    (d / "binary.json").write_bytes(b"\xff\xfe\x00\x01garbage")
    (d / "folder.json").mkdir()
    put("afile", "a plain file")
    put("lengths_problem_only.json", '{"problem": "lengths"}')
    put("topology_problem_only.json", '{"problem": "topology"}')

    def topo_variant(name, change):
        t = copy.deepcopy(topo)
        change(t)
        put(name, json.dumps(t))

    topo_variant("t_nan.json", lambda t: t["link_compliance"].update(matrix=[[float("nan")] * 3] * 3))
    topo_variant("t_l2zero.json", lambda t: t["lengths"].update(l2=0.0))
    topo_variant("t_zero_loads.json", lambda t: t.update(loads_N=[[0, 0, 0], [0, 0, 0]]))
    topo_variant("t_neg_mean.json", lambda t: t["material"].update(E_mean_Pa=-1e10))
    topo_variant("t_neg_std.json", lambda t: t["material"].update(E_std_Pa=-1.0))
    topo_variant("t_k_inf.json", lambda t: t.update(k=1e999))
    topo_variant("t_k_huge.json", lambda t: t.update(k=1e300))
    topo_variant("t_k_text.json", lambda t: t.update(k="three"))
    topo_variant("t_no_k.json", lambda t: t.pop("k"))
    topo_variant("t_far.json", lambda t: t["workspace_rectangle"].update(y_min=5.0, y_max=5.2))
    topo_variant("t_empty_rect.json", lambda t: t["workspace_rectangle"].update(y_min=0.5,
                                                                              y_max=0.4))
    topo_variant("t_crit_far.json", lambda t: t["critical_configurations"][0].update(x=50.0))
    topo_variant("t_indefinite.json", lambda t: t["link_compliance"].update(
        matrix=[[1e-7, 5e-6, 0], [5e-6, 1e-7, 0], [0, 0, 1e-4]]))
    topo_variant("t_asymmetric.json", lambda t: t["link_compliance"]["matrix"][0].__setitem__(
        1, 1e-3))
    topo_variant("t_modulus.json", lambda t: t["link_compliance"].update(modulus_Pa=1e-300))
    topo_variant("t_diameter.json", lambda t: t["distal_link"].update(diameter_m=1e-200))
    topo_variant("t_huge_loads.json", lambda t: t.update(loads_N=[[1e300, 0, 0], [0, 1e300, 0]]))
    topo_variant("t_mode.json", lambda t: t.update(working_mode="sideways"))
    topo_variant("t_std_zero.json", lambda t: t["material"].update(E_std_Pa=0.0))
    topo_variant("t_lengths_kind.json", lambda t: t.update(problem="lengths"))
    if "part" in topo:      # the part as cut: the compliance the checker uses
        topo_variant("p_indefinite.json", lambda t: t["part"]["link_compliance"].update(
            matrix=[[1e-7, 5e-6, 0], [5e-6, 1e-7, 0], [0, 0, 1e-4]]))
        topo_variant("p_modulus.json", lambda t: t["part"]["link_compliance"].update(
            modulus_Pa=1.0))
        topo_variant("p_nan.json", lambda t: t["part"]["link_compliance"].update(
            matrix=[[float("nan")] * 3] * 3))

    def lengths_variant(name, change):
        t = copy.deepcopy(lengths)
        change(t)
        put(name, json.dumps(t))

    lengths_variant("l_nofit.json", lambda t: t["verification"].update(rectangle_fits=False,
                                                                       rectangle=None))
    lengths_variant("l_l2zero.json", lambda t: t["design"].update(l2=0.0))
    lengths_variant("l_no_design.json", lambda t: t.pop("design"))
    lengths_variant("l_kind.json", lambda t: t.update(kind="guess"))

    put("spec_bad_toml.toml", "this is = = not toml")
    put("spec_umax_neg.toml", _spec_variant("u_max_m = 0.0002", "u_max_m = -1"))
    put("spec_umax_tiny.toml", _spec_variant("u_max_m = 0.0002", "u_max_m = 0.000001"))
    put("spec_step_nan.toml", _spec_variant("verify_step_m = 0.002", "verify_step_m = nan"))
    put("spec_step_fine.toml", _spec_variant("verify_step_m = 0.002", "verify_step_m = 0.00001"))
    put("spec_iter1.toml", _spec_variant("[length_problem]\n", "[length_problem]\nmax_iter = 1\n")
        .replace("max_refinements = 3", "max_refinements = 0"))
    loads = [ln for ln in SPEC_TEXT.splitlines() if ln.strip().startswith(("f1", "f2"))]
    assert len(loads) == 2, loads
    zero = SPEC_TEXT
    for ln in loads:
        zero = zero.replace(ln, ln.split("=")[0] + "= [0.0, 0.0, 0.0]")
    put("spec_zero_loads.toml", zero)
    ks = [ln for ln in SPEC_TEXT.splitlines() if ln.strip().startswith("k_values")]
    assert len(ks) == 1, ks
    put("spec_dup_k.toml", SPEC_TEXT.replace(ks[0], "k_values = [3.0, 3.0]"))
    put("spec_near_dup_k.toml", SPEC_TEXT.replace(ks[0], "k_values = [3.0, 3.0000001]"))
    put("spec_k_huge.toml", SPEC_TEXT.replace(ks[0], "k_values = [1e300]"))
    put("solver_bad.toml", '[solver]\nbackend = "casadi"\nplugin = "snopt"\n')
    put("solver_not_toml.toml", "[solver\n")
    put("solver_bad_option.toml", '[solver]\nbackend = "casadi"\nplugin = "ipopt"\n'
                                  '[options.ipopt]\nno_such_option = 3\n')
    os.makedirs(d / "sub", exist_ok=True)
    os.makedirs(d / "runspec", exist_ok=True)
    put("runspec/lengths.json", SPEC_TEXT)     # a spec under a name the cascade writes
    return d


# --------------------------------------------------------------------------
# the cases: (id, expected exit code, argv with {i} = inputs, {o} = outputs,
#             text the message must contain, outputs that must exist on success)
# --------------------------------------------------------------------------

T = "{i}/topology.json"
L = "{i}/lengths.json"
MC = ["montecarlo", "--design", T, "--samples", "200"]
TOPO_FAST = ["solve-topology", "--element-size", "0.006", "--solver", "mma"]

CASES = [
    # ---- check-lengths -------------------------------------------------
    ("cl-ok", 0, ["check-lengths", "--step", "0.01", "--json", "{o}/r.json"], "", ["r.json"]),
    ("cl-ok-file", 0, ["check-lengths", "--design", L, "--step", "0.01", "--json", "{o}/r.json",
                       "--fov-sweep", "55,60"], "", ["r.json"]),
    ("cl-step-0", 2, ["check-lengths", "--step", "0"], "--step", []),
    ("cl-step-neg", 2, ["check-lengths", "--step", "-0.002"], "--step", []),
    ("cl-step-nan", 2, ["check-lengths", "--step", "nan"], "--step", []),
    ("cl-step-inf", 2, ["check-lengths", "--step", "inf"], "--step", []),
    ("cl-step-text", 2, ["check-lengths", "--step", "fine"], "--step", []),
    ("cl-step-coarse", 2, ["check-lengths", "--step", "0.06"], "--step", []),
    ("cl-step-memory", 2, ["check-lengths", "--step", "1e-5"], "--step", []),
    ("cl-spec-step-memory", 2, ["check-lengths", "--spec", "{i}/spec_step_fine.toml"],
     "verify_step_m", []),
    ("cl-fov-0", 2, ["check-lengths", "--fov-sweep", "0"], "--fov-sweep", []),
    ("cl-fov-180", 2, ["check-lengths", "--fov-sweep", "180"], "--fov-sweep", []),
    ("cl-fov-neg", 2, ["check-lengths", "--fov-sweep", "-40"], "--fov-sweep", []),
    ("cl-fov-nan", 2, ["check-lengths", "--fov-sweep", "nan"], "--fov-sweep", []),
    ("cl-fov-empty-entry", 2, ["check-lengths", "--fov-sweep", "47,,60"], "--fov-sweep", []),
    ("cl-fov-commas", 2, ["check-lengths", "--fov-sweep", ",,"], "--fov-sweep", []),
    ("cl-fov-blank", 2, ["check-lengths", "--fov-sweep", ""], "--fov-sweep", []),
    ("cl-json-blank", 2, ["check-lengths", "--json", ""], "--json", []),
    ("cl-fov-text", 2, ["check-lengths", "--fov-sweep", "wide"], "--fov-sweep", []),
    ("cl-fov-many", 2, ["check-lengths", "--fov-sweep", ",".join(str(40 + i) for i in range(25))],
     "--fov-sweep", []),
    ("cl-design-missing", 2, ["check-lengths", "--design", "{i}/nope.json"], "nope.json", []),
    ("cl-design-folder", 2, ["check-lengths", "--design", "{i}/folder.json"], "folder", []),
    ("cl-design-empty", 2, ["check-lengths", "--design", "{i}/empty.json"], "empty", []),
    ("cl-design-blank", 2, ["check-lengths", "--design", "{i}/blank.json"], "empty", []),
    ("cl-design-truncated", 2, ["check-lengths", "--design", "{i}/truncated.json"], "JSON", []),
    ("cl-design-list", 2, ["check-lengths", "--design", "{i}/list.json"], "list", []),
    ("cl-design-text", 2, ["check-lengths", "--design", "{i}/text.json"], "JSON", []),
    ("cl-design-binary", 2, ["check-lengths", "--design", "{i}/binary.json"], "binary.json", []),
    ("cl-design-topology", 2, ["check-lengths", "--design", T], "not a check-lengths", []),
    ("cl-design-keys", 2, ["check-lengths", "--design", "{i}/lengths_problem_only.json"],
     "missing", []),
    ("cl-design-l2zero", 2, ["check-lengths", "--design", "{i}/l_l2zero.json"], "l2", []),
    ("cl-design-nodesign", 2, ["check-lengths", "--design", "{i}/l_no_design.json"], "design", []),
    ("cl-design-kind", 2, ["check-lengths", "--design", "{i}/l_kind.json"], "kind", []),
    ("cl-json-is-design", 2, ["check-lengths", "--design", L, "--json", L], "--json", []),
    ("cl-json-folder", 2, ["check-lengths", "--json", "{i}/folder.json"], "folder", []),
    ("cl-json-under-file", 2, ["check-lengths", "--json", "{i}/afile/r.json"], "afile", []),
    ("cl-json-is-plot", 2, ["check-lengths", "--json", "{o}/x.png", "--plot", "{o}/x.png"],
     "--plot", []),
    ("cl-plot-format", 2, ["check-lengths", "--plot", "{o}/map.xyz"], ".xyz", []),
    ("cl-spec-missing", 2, ["check-lengths", "--spec", "{i}/nope.toml"], "nope.toml", []),
    ("cl-spec-bad-toml", 2, ["check-lengths", "--spec", "{i}/spec_bad_toml.toml"], "TOML", []),
    ("cl-spec-value", 2, ["check-lengths", "--spec", "{i}/spec_umax_neg.toml"],
     "requirements.u_max_m", []),
    ("cl-spec-nan", 2, ["check-lengths", "--spec", "{i}/spec_step_nan.toml"], "verify_step_m", []),
    ("cl-spec-folder", 2, ["check-lengths", "--spec", "{i}/sub"], "sub", []),
    ("cl-json-is-spec", 2, ["check-lengths", "--spec", "{i}/spec_umax_neg.toml", "--json",
                            "{i}/spec_umax_neg.toml"], "--json", []),
    ("cl-unknown-option", 2, ["check-lengths", "--stepp", "0.01"], "--stepp", []),
    ("cl-no-command", 2, [], "command", []),
    ("cl-unknown-command", 2, ["check-length"], "check-length", []),
    # ---- solve-lengths -------------------------------------------------
    ("sl-solver-missing", 2, ["solve-lengths", "--solver", "{i}/nope.toml", "--out", "{o}/l.json"],
     "nope.toml", []),
    ("sl-solver-missing-name", 2, ["solve-lengths", "--solver", "ipopt_fast", "--out",
                                   "{o}/l.json"], "ipopt_fast", []),
    ("sl-solver-path-no-fallback", 2, ["solve-lengths", "--solver", "{i}/sub/ipopt.toml",
                                       "--out", "{o}/l.json"], "ipopt.toml", []),
    ("sl-solver-folder", 2, ["solve-lengths", "--solver", "{i}/sub", "--out", "{o}/l.json"],
     "sub", []),
    ("sl-solver-plugin", 2, ["solve-lengths", "--solver", "{i}/solver_bad.toml", "--out",
                             "{o}/l.json"], "solver.plugin", []),
    ("sl-solver-toml", 2, ["solve-lengths", "--solver", "{i}/solver_not_toml.toml", "--out",
                           "{o}/l.json"], "TOML", []),
    ("sl-solver-option", 2, ["solve-lengths", "--solver", "{i}/solver_bad_option.toml", "--out",
                             "{o}/l.json"], "no_such_option", []),
    ("sl-solver-topology-only", 2, ["solve-lengths", "--solver", "mma", "--out", "{o}/l.json"],
     "'lengths'", []),
    ("sl-out-is-solver", 2, ["solve-lengths", "--solver", "{i}/solver_bad.toml", "--out",
                             "{i}/solver_bad.toml"], "--out", []),
    ("sl-out-is-spec", 2, ["solve-lengths", "--spec", "{i}/spec_iter1.toml", "--out",
                           "{i}/spec_iter1.toml"], "--out", []),
    ("sl-out-under-file", 2, ["solve-lengths", "--out", "{i}/afile/l.json"], "afile", []),
    ("sl-out-folder", 2, ["solve-lengths", "--out", "{i}/sub"], "folder", []),
    ("sl-plot-format", 2, ["solve-lengths", "--out", "{o}/l.json", "--plot", "{o}/m.docx"],
     ".docx", []),
    ("sl-out-is-plot", 2, ["solve-lengths", "--out", "{o}/l.png", "--plot", "{o}/l.png"],
     "--plot", []),
    ("sl-fails", 3, ["solve-lengths", "--spec", "{i}/spec_iter1.toml", "--out", "{o}/l.json"],
     "no start", []),
    # ---- solve-topology ------------------------------------------------
    ("st-k-neg", 2, TOPO_FAST + ["--k", "-1", "--out", "{o}/t.json"], "--k", []),
    ("st-k-nan", 2, TOPO_FAST + ["--k", "nan", "--out", "{o}/t.json"], "--k", []),
    ("st-k-inf", 2, TOPO_FAST + ["--k", "inf", "--out", "{o}/t.json"], "--k", []),
    ("st-k-huge", 2, TOPO_FAST + ["--k", "1e300", "--out", "{o}/t.json"], "--k", []),
    ("st-k-commas", 2, TOPO_FAST + ["--k", ",,", "--out", "{o}/t.json"], "--k", []),
    ("st-k-empty", 2, TOPO_FAST + ["--k", "", "--out", "{o}/t.json"], "--k", []),
    ("st-k-hole", 2, TOPO_FAST + ["--k", "2,,4", "--out", "{o}/t.json"], "--k", []),
    ("st-k-text", 2, TOPO_FAST + ["--k", "three", "--out", "{o}/t.json"], "--k", []),
    ("st-k-dup", 2, TOPO_FAST + ["--k", "3,3", "--out", "{o}/t.json"], "--k", []),
    ("st-k-near-dup", 2, TOPO_FAST + ["--k", "3,3.0000001", "--out", "{o}/t.json"], "--k", []),
    ("st-p-zero", 2, TOPO_FAST + ["--p-fail", "0", "--out", "{o}/t.json"], "--p-fail", []),
    ("st-p-one", 2, TOPO_FAST + ["--p-fail", "1", "--out", "{o}/t.json"], "--p-fail", []),
    ("st-p-neg", 2, TOPO_FAST + ["--p-fail", "-1e-3", "--out", "{o}/t.json"], "--p-fail", []),
    ("st-p-nan", 2, TOPO_FAST + ["--p-fail", "nan", "--out", "{o}/t.json"], "--p-fail", []),
    ("st-p-text", 2, TOPO_FAST + ["--p-fail", "rare", "--out", "{o}/t.json"], "--p-fail", []),
    ("st-p-dup", 2, TOPO_FAST + ["--p-fail", "1e-3,0.001", "--out", "{o}/t.json"], "--p-fail",
     []),
    ("st-p-and-k", 2, TOPO_FAST + ["--p-fail", "1e-3", "--k", "3", "--out", "{o}/t.json"],
     "--k and --p-fail", []),
    ("st-h-zero", 2, ["solve-topology", "--element-size", "0", "--out", "{o}/t.json"],
     "--element-size", []),
    ("st-h-neg", 2, ["solve-topology", "--element-size", "-0.004", "--out", "{o}/t.json"],
     "--element-size", []),
    ("st-h-nan", 2, ["solve-topology", "--element-size", "nan", "--out", "{o}/t.json"],
     "--element-size", []),
    ("st-h-huge", 2, ["solve-topology", "--element-size", "5", "--out", "{o}/t.json"],
     "--element-size", []),
    ("st-h-text", 2, ["solve-topology", "--element-size", "4mm", "--out", "{o}/t.json"],
     "--element-size", []),
    ("st-h-memory", 2, ["solve-topology", "--element-size", "1e-4", "--out", "{o}/t.json"],
     "--element-size", []),
    ("st-out-npz", 2, TOPO_FAST + ["--out", "{o}/t.npz"], "--out", []),
    ("st-out-is-lengths", 2, TOPO_FAST + ["--lengths", L, "--out", L], "--out", []),
    ("st-out-is-spec", 2, TOPO_FAST + ["--spec", "{i}/spec_umax_tiny.toml", "--out",
                                       "{i}/spec_umax_tiny.toml"], "--out", []),
    ("st-out-under-file", 2, TOPO_FAST + ["--out", "{i}/afile/t.json"], "afile", []),
    ("st-out-folder", 2, TOPO_FAST + ["--out", "{i}/sub"], "folder", []),
    ("st-plot-is-out", 2, TOPO_FAST + ["--out", "{o}/t.png", "--plot", "{o}/t.png"], "--plot", []),
    ("st-plot-is-npz", 2, TOPO_FAST + ["--out", "{o}/t.json", "--plot", "{o}/t.npz"], "--plot",
     []),
    ("st-plot-format", 2, TOPO_FAST + ["--out", "{o}/t.json", "--plot", "{o}/t.jpeg2"], ".jpeg2",
     []),
    ("st-lengths-missing", 2, TOPO_FAST + ["--lengths", "{i}/nope.json", "--out", "{o}/t.json"],
     "nope.json", []),
    ("st-lengths-empty", 2, TOPO_FAST + ["--lengths", "{i}/empty.json", "--out", "{o}/t.json"],
     "empty", []),
    ("st-lengths-topology", 2, TOPO_FAST + ["--lengths", T, "--out", "{o}/t.json"], "lengths", []),
    ("st-lengths-nofit", 2, TOPO_FAST + ["--lengths", "{i}/l_nofit.json", "--out", "{o}/t.json"],
     "rectangle", []),
    ("st-solver-lengths-only", 2, ["solve-topology", "--solver", "sqpmethod", "--out",
                                   "{o}/t.json"], "'topology'", []),
    ("st-solver-missing", 2, ["solve-topology", "--solver", "{i}/nope.toml", "--out",
                              "{o}/t.json"], "nope.toml", []),
    ("st-zero-loads", 2, TOPO_FAST + ["--spec", "{i}/spec_zero_loads.toml", "--out",
                                      "{o}/t.json"], "loads_N", []),
    ("st-spec-value", 2, TOPO_FAST + ["--spec", "{i}/spec_umax_neg.toml", "--out", "{o}/t.json"],
     "u_max_m", []),
    # ---- montecarlo ----------------------------------------------------
    ("mc-ok", 0, MC + ["--json", "{o}/mc.json", "--plot", "{o}/mc.png"], "", ["mc.json",
                                                                               "mc.png"]),
    ("mc-ok-no-spread", 0, ["montecarlo", "--design", "{i}/t_std_zero.json", "--samples", "50",
                            "--json", "{o}/mc.json"], "", ["mc.json"]),
    ("mc-ok-1e3", 0, ["montecarlo", "--design", T, "--samples", "1e3", "--grid", "5", "3"], "",
     []),
    ("mc-samples-0", 2, MC + ["--samples", "0"], "--samples", []),
    ("mc-samples-auto-text", 2, MC + ["--samples", "automatic"], "--samples", []),
    ("mc-compliance-bad", 2, MC + ["--compliance", "eroded"], "--compliance", []),
    ("mc-samples-1", 2, MC + ["--samples", "1"], "--samples", []),
    ("mc-samples-neg", 2, MC + ["--samples", "-5"], "--samples", []),
    ("mc-samples-huge", 2, MC + ["--samples", "1e9"], "--samples", []),
    ("mc-samples-frac", 2, MC + ["--samples", "2.5"], "--samples", []),
    ("mc-samples-text", 2, MC + ["--samples", "many"], "--samples", []),
    ("mc-samples-nan", 2, MC + ["--samples", "nan"], "--samples", []),
    ("mc-grid-0", 2, MC + ["--grid", "0", "0"], "--grid", []),
    ("mc-grid-1", 2, MC + ["--grid", "1", "11"], "--grid", []),
    ("mc-grid-neg", 2, MC + ["--grid", "41", "-11"], "--grid", []),
    ("mc-grid-text", 2, MC + ["--grid", "a", "b"], "--grid", []),
    ("mc-grid-huge", 2, MC + ["--grid", "1000", "1000"], "--grid", []),
    ("mc-grid-one-value", 2, MC + ["--grid", "41"], "--grid", []),
    ("mc-budget", 2, ["montecarlo", "--design", T, "--samples", "10000000", "--grid", "100",
                      "40"], "--samples", []),
    ("mc-plot-blank", 2, MC + ["--plot", ""], "--plot", []),
    ("mc-json-dot", 2, MC + ["--json", "."], "--json", []),
    ("mc-seed-neg", 2, MC + ["--seed", "-1"], "--seed", []),
    ("mc-seed-text", 2, MC + ["--seed", "abc"], "--seed", []),
    ("mc-json-is-design", 2, MC + ["--json", T], "--json", []),
    ("mc-plot-is-design", 2, MC + ["--plot", T], "--plot", []),
    ("mc-json-is-plot", 2, MC + ["--json", "{o}/x.png", "--plot", "{o}/x.png"], "--plot", []),
    ("mc-json-folder", 2, MC + ["--json", "{i}/sub"], "folder", []),
    ("mc-json-under-file", 2, MC + ["--json", "{i}/afile/mc.json"], "afile", []),
    ("mc-no-design", 2, ["montecarlo"], "--design", []),
    ("mc-design-missing", 2, ["montecarlo", "--design", "{i}/nope.json"], "nope.json", []),
    ("mc-design-folder", 2, ["montecarlo", "--design", "{i}/folder.json"], "folder", []),
    ("mc-design-empty", 2, ["montecarlo", "--design", "{i}/empty.json"], "empty", []),
    ("mc-design-truncated", 2, ["montecarlo", "--design", "{i}/truncated.json"], "JSON", []),
    ("mc-design-list", 2, ["montecarlo", "--design", "{i}/list.json"], "list", []),
    ("mc-design-binary", 2, ["montecarlo", "--design", "{i}/binary.json"], "binary.json", []),
    ("mc-design-lengths", 2, ["montecarlo", "--design", L], "not a solve-topology", []),
    ("mc-design-relabelled", 2, ["montecarlo", "--design", "{i}/t_lengths_kind.json"],
     "not a solve-topology", []),
    ("mc-design-keys", 2, ["montecarlo", "--design", "{i}/topology_problem_only.json"],
     "missing", []),
    ("mc-nan-compliance", 2, ["montecarlo", "--design", "{i}/t_nan.json"], "NaN", []),
    ("mc-l2-zero", 2, ["montecarlo", "--design", "{i}/t_l2zero.json"], "l2", []),
    ("mc-zero-loads", 2, ["montecarlo", "--design", "{i}/t_zero_loads.json"], "loads_N", []),
    ("mc-negative-mean", 2, ["montecarlo", "--design", "{i}/t_neg_mean.json"], "E_mean_Pa", []),
    ("mc-negative-std", 2, ["montecarlo", "--design", "{i}/t_neg_std.json"], "E_std_Pa", []),
    ("mc-k-inf", 2, ["montecarlo", "--design", "{i}/t_k_inf.json"], "k", []),
    ("mc-k-huge", 2, ["montecarlo", "--design", "{i}/t_k_huge.json"], "k", []),
    ("mc-k-text", 2, ["montecarlo", "--design", "{i}/t_k_text.json"], "k", []),
    ("mc-k-missing", 2, ["montecarlo", "--design", "{i}/t_no_k.json"], "k", []),
    ("mc-out-of-reach", 2, ["montecarlo", "--design", "{i}/t_far.json"], "out of reach", []),
    ("mc-empty-rectangle", 2, ["montecarlo", "--design", "{i}/t_empty_rect.json"], "y_min", []),
    ("mc-critical-out-of-reach", 2, ["montecarlo", "--design", "{i}/t_crit_far.json"],
     "critical_configurations", []),
    ("mc-indefinite", 2, ["montecarlo", "--design", "{i}/t_indefinite.json"],
     "positive definite", []),
    ("mc-asymmetric", 2, ["montecarlo", "--design", "{i}/t_asymmetric.json"], "symmetric", []),
    ("mc-modulus", 2, ["montecarlo", "--design", "{i}/t_modulus.json"], "modulus_Pa", []),
    ("mc-diameter", 2, ["montecarlo", "--design", "{i}/t_diameter.json"], "diameter_m", []),
    ("mc-mode", 2, ["montecarlo", "--design", "{i}/t_mode.json"], "working_mode", []),
    ("mc-part-indefinite", 2, ["montecarlo", "--design", "{i}/p_indefinite.json"],
     "part.link_compliance", []),
    ("mc-part-modulus", 2, ["montecarlo", "--design", "{i}/p_modulus.json"], "modulus_Pa", []),
    ("mc-part-nan", 2, ["montecarlo", "--design", "{i}/p_nan.json"], "NaN", []),
    ("mc-nan-deflection", 3, ["montecarlo", "--design", "{i}/t_huge_loads.json", "--samples",
                              "100", "--json", "{o}/mc.json"], "NaN", []),
    # ---- run (everything refused before stage 1: the folder is not even created) ----
    ("run-samples-0", 2, ["run", "--quick", "--out", "{o}/r", "--samples", "0"], "--samples", []),
    ("run-p-fail-bad", 2, ["run", "--quick", "--out", "{o}/r", "--p-fail", "0.5"], "--p-fail",
     []),
    ("run-samples-1", 2, ["run", "--quick", "--out", "{o}/r", "--samples", "1"], "--samples", []),
    ("run-samples-text", 2, ["run", "--quick", "--out", "{o}/r", "--samples", "lots"],
     "--samples", []),
    ("run-samples-budget", 2, ["run", "--quick", "--out", "{o}/r", "--samples", "9000000"],
     "--samples", []),
    ("run-topology-solver-missing", 2, ["run", "--quick", "--out", "{o}/r", "--topology-solver",
                                        "{i}/nope.toml"], "nope.toml", []),
    ("run-topology-solver-lengths-only", 2, ["run", "--quick", "--out", "{o}/r",
                                             "--topology-solver", "sqpmethod"], "'topology'", []),
    ("run-solver-topology-only", 2, ["run", "--quick", "--out", "{o}/r", "--solver", "mma"],
     "'lengths'", []),
    ("run-solver-bad", 2, ["run", "--quick", "--out", "{o}/r", "--solver",
                           "{i}/solver_bad.toml"], "solver.plugin", []),
    ("run-out-is-file", 2, ["run", "--quick", "--out", "{i}/afile"], "not a folder", []),
    ("run-out-under-file", 2, ["run", "--quick", "--out", "{i}/afile/r"], "afile", []),
    ("run-topology-lengths", 2, ["run", "--quick", "--out", "{o}/r", "--topology-lengths",
                                 "best"], "--topology-lengths", []),
    ("run-spec-dup-k", 2, ["run", "--quick", "--out", "{o}/r", "--spec", "{i}/spec_dup_k.toml"],
     "k_values", []),
    ("run-spec-near-dup-k", 2, ["run", "--quick", "--out", "{o}/r", "--spec",
                                "{i}/spec_near_dup_k.toml"], "k_values", []),
    ("run-spec-k-huge", 2, ["run", "--quick", "--out", "{o}/r", "--spec",
                            "{i}/spec_k_huge.toml"], "k_values", []),
    ("run-spec-zero-loads", 2, ["run", "--quick", "--out", "{o}/r", "--spec",
                                "{i}/spec_zero_loads.toml"], "loads_N", []),
    ("run-spec-bad", 2, ["run", "--quick", "--out", "{o}/r", "--spec", "{i}/spec_umax_neg.toml"],
     "u_max_m", []),
    ("run-spec-step-memory", 2, ["run", "--out", "{o}/r", "--spec", "{i}/spec_step_fine.toml"],
     "verify_step_m", []),
    ("run-spec-in-out", 2, ["run", "--quick", "--out", "{i}/runspec", "--spec",
                            "{i}/runspec/lengths.json"], "inside --out", []),
]

#: slower than ~5 s (a solve that runs)
SLOW_CASES = [
    ("st-ok", 0, TOPO_FAST + ["--k", "3", "--out", "{o}/t.json", "--plot", "{o}/t.png"], "",
     ["t.json", "t.npz", "t.png"]),
    ("st-not-satisfied", 3, TOPO_FAST + ["--spec", "{i}/spec_umax_tiny.toml", "--k", "3", "--out",
                                         "{o}/t.json"], "not satisfied", []),
]


def _snapshot(*folders):
    out = {}
    for folder in folders:
        for p in sorted(Path(folder).rglob("*")):
            if p.is_file():
                out[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
            elif p.is_dir():
                out[str(p)] = "folder"
    return out


class _Hang(BaseException):
    pass


def _alarm(signum, frame):
    raise _Hang()


def attempt(argv, capsys):
    """(exit code or an outcome string, stdout, stderr) of main(argv), under a time limit."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(TIME_LIMIT_S)
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 2
    except _Hang:
        code = "hang"
    except BaseException as exc:   # noqa: BLE001 - anything escaping main is a traceback
        code = f"traceback: {type(exc).__name__}: {exc}"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    out, err = capsys.readouterr()
    return code, out, err


def classify(case, code, err, before, after, out_dir):
    _, expected, _, mention, produced = case
    if code == "hang":
        return "hang"
    if isinstance(code, str) or "Traceback" in err:
        return "traceback"
    if before != {k: v for k, v in after.items() if not k.startswith(str(out_dir))}:
        return "data lost"
    if expected == 0:
        if code != 0:
            return "other"
        return "result" if all((out_dir / f).exists() for f in produced) else "other"
    if code == 0:
        return "silent"
    lines = [ln for ln in err.splitlines() if ln.strip()]
    created = [k for k in after if k.startswith(str(out_dir) + os.sep)]
    if code != expected or len(lines) != 1 or mention not in lines[0] or created:
        return "other"
    return "clean"


def _run_case(case, inputs, tmp_path, capsys):
    name, expected, argv, mention, produced = case
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    argv = [a.format(i=inputs, o=out_dir) for a in argv]
    before = _snapshot(inputs)
    code, out, err = attempt(argv, capsys)
    after = _snapshot(inputs, out_dir)
    outcome = classify(case, code, err, before, after, out_dir)
    OUTCOMES[name] = (argv[0] if argv and argv[0] in COMMANDS else "(command line)", outcome)
    assert outcome in ("result", "clean"), \
        f"{name}: {outcome}; exit {code!r}; stderr {err[-1500:]!r}; argv {argv}"


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_input(case, inputs, tmp_path, capsys):
    _run_case(case, inputs, tmp_path, capsys)


@pytest.mark.slow
@pytest.mark.parametrize("case", SLOW_CASES, ids=[c[0] for c in SLOW_CASES])
def test_input_solving(case, inputs, tmp_path, capsys):
    _run_case(case, inputs, tmp_path, capsys)


def test_output_modes_follow_the_umask(tmp_path, capsys):
    old = os.umask(0o027)
    try:
        code, _, err = attempt(["montecarlo", "--design", str(TOPO), "--samples", "20",
                                "--json", str(tmp_path / "mc.json")], capsys)
    finally:
        os.umask(old)
    assert code == 0, err
    assert (tmp_path / "mc.json").stat().st_mode & 0o777 == 0o640
    OUTCOMES["mc-umask"] = ("montecarlo", "result")


def test_run_refusals_leave_no_folder(inputs, tmp_path, capsys):
    """A bad --topology-solver is found before stage 1, not after stages 1-2."""
    out = tmp_path / "r"
    t0 = time.perf_counter()
    code, _, err = attempt(["run", "--quick", "--out", str(out), "--topology-solver",
                            "lengths-only.toml"], capsys)
    assert code == 2 and "lengths-only.toml" in err and not out.exists()
    assert time.perf_counter() - t0 < 5


# --------------------------------------------------------------------------
# signals: a real SIGINT / SIGTERM to a subprocess
# --------------------------------------------------------------------------

def _default_signals():
    """A suite started in the background (``cmd &`` in a non-interactive shell) passes
    SIGINT ignored to its children, and a program rightly keeps an ignored SIGINT: the
    child under test gets the default dispositions, as from a terminal."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _interrupt(argv, sig, after, tmp_path, timeout=120):
    """Start the CLI, send ``sig`` once stdout shows the text ``after`` (or after ``after``
    seconds); (exit code, stdout, stderr)."""
    env = {k: v for k, v in os.environ.items() if k != "DASK_SCHEDULER_ADDRESS"}
    proc = subprocess.Popen([sys.executable, "-u", "-m", "robecolo_nlp", *argv], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=_default_signals)
    lines = []
    if isinstance(after, (int, float)):
        time.sleep(after)
        proc.send_signal(sig)
    else:
        for line in proc.stdout:
            lines.append(line)
            if after in line:
                time.sleep(0.5)
                proc.send_signal(sig)
                break
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        return "hang", "".join(lines) + out, err
    return proc.returncode, "".join(lines) + out, err


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_a_topology_solve(sig, code, tmp_path):
    """IPOPT inside a CasADi Callback: one line, no solver-failure misreport, nothing written."""
    out = tmp_path / "t.json"
    rc, stdout, err = _interrupt(["solve-topology", "--element-size", "0.003", "--k", "3",
                                  "--out", str(out)], sig, "link mesh", tmp_path)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    name = f"st-{signal.Signals(sig).name}"
    ok = rc == code and len(lines) == 1 and lines[0].startswith("interrupted during")
    OUTCOMES[name] = ("solve-topology", "clean" if ok else ("hang" if rc == "hang" else "other"))
    assert ok, (rc, err[-2000:])
    assert "Traceback" not in err and "Invalid_Number" not in err and "solve failed" not in err
    assert not out.exists() and not out.with_suffix(".npz").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.slow
def test_sigint_during_the_judge(tmp_path):
    out = tmp_path / "r.json"
    rc, stdout, err = _interrupt(["check-lengths", "--step", "0.001", "--fov-sweep",
                                  "40,45,50,55,60,65,70", "--json", str(out)],
                                 signal.SIGINT, 4.0, tmp_path)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    ok = rc == 130 and len(lines) == 1 and "interrupted during" in lines[0]
    OUTCOMES["cl-SIGINT"] = ("check-lengths", "clean" if ok else "other")
    assert ok, (rc, err[-2000:])
    assert not out.exists()


# --------------------------------------------------------------------------
# run --resume
# --------------------------------------------------------------------------

@pytest.mark.slow
def test_killed_run_resumes_without_recomputing_finished_stages(tmp_path):
    """SIGINT during stage 3 of ``run --quick``, then ``--resume``: stages 1-2 reused,
    3-4 computed; the summary lists this run's stages and hashes; then a changed
    --samples recomputes Monte Carlo only."""
    out = tmp_path / "r"
    rc, stdout, err = _interrupt(["run", "--quick", "--out", str(out)], signal.SIGINT, "[3]",
                                 tmp_path)
    assert rc == 130 and err.strip().startswith("interrupted during stage 3"), err[-2000:]
    OUTCOMES["run-SIGINT"] = ("run", "clean")
    manifest = json.loads((out / "manifest.json").read_text())
    assert [(s["name"], s["status"]) for s in manifest["stages"]] == \
        [("check_paper", "done"), ("lengths", "done"), ("topology", "incomplete")]
    assert not (out / "summary.json").exists()
    env = {k: v for k, v in os.environ.items() if k != "DASK_SCHEDULER_ADDRESS"}
    proc = subprocess.run([sys.executable, "-m", "robecolo_nlp", "run", "--quick", "--resume",
                           "--out", str(out)], capture_output=True, text=True, env=env,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert {k: v["status"] for k, v in summary["stages"].items()} == {
        "check_paper": "reused", "lengths": "reused", "topology": "computed",
        "montecarlo": "computed"}
    OUTCOMES["run-resume-after-kill"] = ("run", "result")
    manifest = json.loads((out / "manifest.json").read_text())
    for s in manifest["stages"]:
        assert summary["stages"][s["name"]]["input_hash"] == s["input_hash"]
        for name in s["files"]:
            assert (out / name).is_file(), name
    assert "| lengths | reused |" in (out / "summary.md").read_text()
    before = {s["name"]: s["input_hash"] for s in manifest["stages"]}

    proc = subprocess.run([sys.executable, "-m", "robecolo_nlp", "run", "--quick", "--resume",
                           "--samples", "2000", "--out", str(out)], capture_output=True,
                          text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert {k: v["status"] for k, v in summary["stages"].items()} == {
        "check_paper": "reused", "lengths": "reused", "topology": "reused",
        "montecarlo": "computed"}
    assert summary["stages"]["topology"]["input_hash"] == before["topology"]
    assert summary["stages"]["montecarlo"]["input_hash"] != before["montecarlo"]
    assert json.loads((out / "montecarlo_k2.json").read_text())["samples"] == 2000
    OUTCOMES["run-resume-changed-samples"] = ("run", "result")


def test_stage_runner_removes_stale_files_and_resumes(tmp_path):
    """The manifest machinery on its own: reuse by hash, downstream reruns, stale files go."""
    from robecolo_nlp.app.stages import StageRunner

    calls = []

    def stage(name, files):
        def compute():
            calls.append(name)
            for f in files:
                (tmp_path / f).write_text(json.dumps({"stage": name, "file": f}))
            return name
        return compute

    def cascade(resume, a_input, b_files=("b1.json", "b2.json")):
        calls.clear()
        runner = StageRunner(tmp_path, resume=resume, log=lambda *a: None)
        runner.run("a", {"x": a_input}, stage("a", ["a.json"]), lambda: "a")
        runner.run("b", {"up": runner.digest_of("a")}, stage("b", list(b_files)), lambda: "b")
        return runner

    cascade(False, 1)
    assert calls == ["a", "b"]
    cascade(True, 1)
    assert calls == []                                   # nothing changed: all reused
    (tmp_path / "b2.json").write_text('{"edited": "by hand"}')
    cascade(True, 1)
    assert calls == ["b"]                                # b's file changed: b reruns
    cascade(True, 2, b_files=("b1.json",))
    assert calls == ["a", "b"]                           # a's input changed: a and b rerun
    assert not (tmp_path / "b2.json").exists()           # b's stale file from the old run went
    (tmp_path / "mine.txt").write_text("not the cascade's")
    cascade(False, 2, b_files=())
    assert calls == ["a", "b"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "manifest.json", "mine.txt"]


def test_dask_runner_ignores_the_environment_unless_asked(monkeypatch):
    from robecolo_nlp.app.runner import FROM_ENVIRONMENT, scheduler_address
    from robecolo_nlp.errors import SpecError

    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://10.255.255.1:8786")
    assert scheduler_address(None) is None
    assert scheduler_address(FROM_ENVIRONMENT) == "tcp://10.255.255.1:8786"
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS")
    with pytest.raises(SpecError, match="DASK_SCHEDULER_ADDRESS"):
        scheduler_address(FROM_ENVIRONMENT)


# --------------------------------------------------------------------------
# the count table
# --------------------------------------------------------------------------

COLUMNS = ("inputs tried", "correct results", "clean errors", "tracebacks", "silent", "hangs",
           "data lost", "other")
_KEY = {"result": "correct results", "clean": "clean errors", "traceback": "tracebacks",
        "silent": "silent", "hang": "hangs", "data lost": "data lost", "other": "other"}


def count_table(outcomes):
    rows = {}
    for command, outcome in outcomes.values():
        row = rows.setdefault(command, dict.fromkeys(COLUMNS, 0))
        row["inputs tried"] += 1
        row[_KEY[outcome]] += 1
    total = dict.fromkeys(COLUMNS, 0)
    for row in rows.values():
        for c in COLUMNS:
            total[c] += row[c]
    lines = ["| command | " + " | ".join(COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
    for command in sorted(rows):
        lines.append(f"| {command} | " + " | ".join(str(rows[command][c]) for c in COLUMNS) + " |")
    lines.append("| **all** | " + " | ".join(f"**{total[c]}**" for c in COLUMNS) + " |")
    return total, "\n".join(lines)


@pytest.fixture(scope="module", autouse=True)
def robustness_table():
    """After the module's cases: the table of every case that ran (``-s`` prints it;
    ``ROBUSTNESS_TABLE=path`` writes it as Markdown).  Each case asserts its own outcome."""
    yield
    if OUTCOMES:
        _, table = count_table(OUTCOMES)
        print("\n" + table)
        if os.environ.get("ROBUSTNESS_TABLE"):
            Path(os.environ["ROBUSTNESS_TABLE"]).write_text(table + "\n")


def test_the_count_table_puts_each_outcome_in_its_column():
    total, table = count_table({"a": ("run", "result"), "b": ("run", "clean"),
                                "c": ("montecarlo", "traceback"), "d": ("run", "hang")})
    assert total == {"inputs tried": 4, "correct results": 1, "clean errors": 1,
                     "tracebacks": 1, "silent": 0, "hangs": 1, "data lost": 0, "other": 0}
    rows = table.splitlines()
    assert rows[2] == "| montecarlo | 1 | 0 | 0 | 1 | 0 | 0 | 0 | 0 |"
    assert rows[3] == "| run | 3 | 1 | 1 | 0 | 0 | 1 | 0 | 0 |"
    assert rows[4].startswith("| **all** | **4** |")
