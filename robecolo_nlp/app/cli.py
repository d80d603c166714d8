"""Command line: ``python -m robecolo_nlp <command> --help``.

Every input is checked before work starts (``app/validate.py``); the outcome
is a result or one line on stderr, with the exit code saying which:
0 done, 1 internal error (a bug: please report), 2 bad input, 3 solve failed,
design not satisfied or a check that could not decide, 130 / 143 interrupted
(SIGINT / SIGTERM).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from ..errors import (Interrupted, SolveError, SpecError, current_stage,
                      install_interrupt_handlers, interrupt_requested, report_interrupt,
                      set_stage, uninstall_interrupt_handlers)
from ..progress import LOGGER, info, show_progress
from ..solvers.config import DEFAULT_SOLVER, DEFAULT_TOPOLOGY_SOLVER
from . import validate

#: exit codes
EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_SOLVE = 0, 1, 2, 3


def _spec(args):
    from ..spec import load_spec

    if args.spec is not None:
        path = Path(args.spec)
        if path.is_dir():
            raise SpecError(f"--spec: {args.spec} is a folder, not a problem spec (TOML)")
        if path.exists() and not path.is_file():
            raise SpecError(f"--spec: {args.spec} is not a regular file")
    try:
        return load_spec(args.spec)
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"--spec: {args.spec} cannot be read ({type(exc).__name__})") from None


def _stage(name):
    set_stage(name)


def _inputs_of(args, *names):
    """(option, path) of the file inputs among ``names`` (``paper`` is not a file)."""
    out = []
    for name in names:
        value = getattr(args, name, None)
        if value is None or value in ("paper", "reference", "optimised"):
            continue
        out.append((f"--{name.replace('_', '-')}", value))
    return out


def _solver_input(option, name):
    """A solver argument as an input path, if it names a file (shipped names are not)."""
    from ..solvers.config import resolve_solver_path

    return (option, str(resolve_solver_path(name)))


def _spec_input(args):
    return ("--spec", args.spec) if getattr(args, "spec", None) else None


def cmd_check_lengths(args):
    from ..files import write_json
    from ..lengths import constraints as cons
    from ..lengths.report import check_design
    from .inputs import load_design
    from .plots import workspace_map

    _stage("reading the inputs")
    step = None if args.step is None else validate.judge_step(args.step)
    fov = () if args.fov_sweep is None else validate.fov_sweep(args.fov_sweep)
    if args.plot:
        validate.check_plot("--plot", args.plot)
    inputs = [i for i in (_spec_input(args), *_inputs_of(args, "design")) if i]
    validate.check_outputs([("--json", args.json), ("--plot", args.plot)], inputs)
    spec = _spec(args)
    design = load_design(spec, args.design)
    validate.check_judge_size(design, step or spec.length_problem.verify_step_m,
                              "--step" if step else "length_problem.verify_step_m")
    _stage("the fine-grid judge (check-lengths)")
    result = check_design(spec, design, step=step, fov_sweep=fov)
    out = result.to_dict()
    v = out["verification"]
    print(f"design {args.design}: l = ({design.l0:.4f}, {design.l1:.4f}, {design.l2:.4f}) m, "
          f"footprint {out['footprint_m2']:.4f} m^2 ({out['footprint_kind']})")
    print(f"  {spec.requirements.workspace_width_m * 1e3:.0f} x "
          f"{spec.requirements.workspace_height_m * 1e3:.0f} mm rectangle fits: "
          f"{out['rectangle_fits']}; largest scale {out['largest_scale']:.4f}; "
          f"limiting: {out['limiting_constraint']} {v['limiting_by_side']}")
    if out["rectangle"]:
        r = out["rectangle"]
        print(f"  rectangle x [{r['x_min']:.3f}, {r['x_max']:.3f}] y [{r['y_min']:.3f}, "
              f"{r['y_max']:.3f}] m; worst error {v['max_error_in_rectangle_m'] * 1e6:.0f} um")
    noise = v.get("admissible_noise") or {}
    if noise.get("admissible_noise_px") is not None:
        print(f"  admissible pixel noise ({noise['feature'].replace('_', ' ')}, case "
              f"{noise['controller']}): {noise['admissible_noise_px']:.3f} px, where C4 reaches "
              f"{noise['limit_m'] * 1e6:.0f} um ({noise['noise_px']:g} px gives "
              f"{noise['max_error_m'] * 1e6:.0f} um)")
    for row in out.get("fov_sensitivity", []):
        print(f"  vertical FOV {row['vertical_fov_deg']:5.1f} deg: scale "
              f"{row['largest_scale']:.4f}, fits {row['rectangle_fits']}")
    d = (design.l0, design.l1, design.l2, design.camera)
    _stage("writing the outputs")
    if args.plot:
        workspace_map(result.feasibility_map, cons.ModelParameters.from_spec(spec), d, v,
                      args.plot, title=f"check-lengths: {args.design}")
    if args.json:
        write_json(args.json, out)
        print(f"wrote {args.json}")
    return EXIT_OK


def cmd_solve_lengths(args):
    from ..files import write_json
    from ..lengths import constraints as cons
    from ..lengths.solve import solve_lengths
    from ..solvers.config import load_solver_config
    from .plots import workspace_map

    _stage("reading the inputs")
    if args.plot:
        validate.check_plot("--plot", args.plot)
    inputs = [i for i in (_spec_input(args), _solver_input("--solver", args.solver)) if i]
    validate.check_outputs([("--out", args.out), ("--plot", args.plot)], inputs)
    spec = _spec(args)
    cfg = load_solver_config(args.solver)
    cfg.check_problem("lengths")
    validate.check_judge_size(spec.reference_design, spec.length_problem.verify_step_m,
                              "length_problem.verify_step_m")
    _stage("the link-length solve (solve-lengths)")
    t0 = time.perf_counter()
    params = cons.ModelParameters.from_spec(spec)
    res = solve_lengths(spec, params, cfg)
    out = res.to_dict()
    d = res.design
    v = out["verification"]
    print(f"solved in {time.perf_counter() - t0:.1f} s: l = ({d.l0:.4f}, {d.l1:.4f}, {d.l2:.4f}) m, "
          f"footprint {out['footprint_m2']:.5f} m^2; judge: fits {v['rectangle_fits']}, "
          f"scale {v['largest_scale']:.4f}, limiting {v['limiting_constraint']}")
    if not v["rectangle_fits"]:
        raise SolveError(f"the solved design does not fit the "
                         f"{spec.requirements.workspace_width_m * 1e3:.0f} x "
                         f"{spec.requirements.workspace_height_m * 1e3:.0f} mm rectangle on the "
                         f"judge's grid (largest scale {v['largest_scale']:.4f}); nothing written")
    _stage("writing the outputs")
    if args.plot:
        workspace_map(res.feasibility_map, params, (d.l0, d.l1, d.l2, d.camera), v, args.plot,
                      title="solve-lengths: optimised design")
    write_json(args.out, out)
    print(f"wrote {args.out}")
    return EXIT_OK


def topology_paths(out, targets):
    """target tag (k3, p0.0002) -> the files solve-topology writes for it: the result JSON,
    its NPZ and the part's DXF and SVG (``topology.result.result_files``)."""
    from ..topology.result import result_files
    from ..topology.targets import target_tag

    out = Path(out)
    paths = {}
    for t in targets:
        tag = target_tag(t)
        json_path = out if len(targets) == 1 else \
            out.with_name(f"{out.stem}_{tag}{out.suffix}")
        files = result_files(json_path)
        paths[tag] = (files["json"], files["npz"], files["dxf"], files["svg"])
    return paths


def cmd_solve_topology(args):
    from ..solvers.config import load_solver_config
    from ..topology.inputs import TopologyInputs, with_element_size
    from ..topology.sweep import solve_k_values
    from ..topology.targets import in_plane_max_ud, target_tag, target_text
    from .inputs import topology_lengths
    from .plots import link_shapes

    _stage("reading the inputs")
    if args.k is not None and args.p_fail is not None:
        raise SpecError("--k and --p-fail: give one reliability target, a reliability factor "
                        "k (eq. 10) or a failure probability, not both")
    if args.p_fail is not None:
        p_values = sorted(validate.p_fail_values(args.p_fail), reverse=True)
        k_values = None
    else:
        k_values, p_values = validate.k_values(args.k if args.k is not None else "3"), None
    h = None if args.element_size is None else validate.element_size(args.element_size)
    if Path(args.out).suffix.lower() == ".npz":
        raise SpecError(f"--out: {args.out} ends in .npz, where the densities go (beside the "
                        f"JSON); give the result JSON, e.g. {Path(args.out).with_suffix('.json')}")
    if args.plot:
        validate.check_plot("--plot", args.plot)
    # the targets are built once the spec is read; their file names are known now
    names = [("k", k) for k in k_values] if k_values is not None else \
        [("probability", p) for p in p_values]
    paths = topology_paths(args.out, names)
    outputs = [(f"--out ({tag})", p) for tag, files in paths.items() for p in files]
    inputs = [i for i in (_spec_input(args), _solver_input("--solver", args.solver),
                          *_inputs_of(args, "lengths")) if i]
    validate.check_outputs(outputs + [("--plot", args.plot)], inputs)
    spec = _spec(args)
    if h is not None:
        spec = with_element_size(spec, h)
    validate.check_loads(spec)
    problem = TopologyInputs.of(spec)      # what the topology solve reads of the spec
    targets = problem.targets(k_values, p_values)
    k_values = targets
    cfg = load_solver_config(args.solver)
    cfg.check_problem("topology")
    if args.lengths in ("paper", "reference"):
        d = spec.reference_design
        validate.check_judge_size(d, spec.length_problem.verify_step_m,
                                  "length_problem.verify_step_m")
        validate.check_mesh_size(spec, d.l1, "--element-size" if h else "topology.element_size_m")
    _stage("judging the lengths (--lengths)")
    lengths = topology_lengths(spec, args.lengths)
    validate.check_mesh_size(spec, lengths.l1, "--element-size" if h else "topology.element_size_m")
    _stage(f"the topology solve (solve-topology, "
           f"{', '.join(target_text(t) for t in targets)})")
    from .runner import runner_from_options, solve_k_independently

    runner = runner_from_options(args.runner, args.scheduler)
    if runner is None:
        model, results = solve_k_values(problem, lengths, k_values, cfg)
    else:
        # the monotone pass, the files and plots
        model = problem.link_model(lengths.l1)
        try:
            results = solve_k_independently(runner, problem, lengths, k_values, cfg, model=model,
                                            log=info)
        finally:
            runner.close()
    _stage("writing the outputs")
    shapes, failed, unconverged = [], [], []
    for res in results:
        tag, text = target_tag(res), target_text(res)
        path = paths[tag][0]
        v = res.verification
        # the in-plane rows (a probability design's verdict has the vertical quantile, fz, too)
        worst = in_plane_max_ud(v)
        if not v.get("satisfied", False):
            failed.append(f"{text} (max u_d {worst * 1e3:.4f} mm > "
                          f"{v['u_max_m'] * 1e3:g} mm)")
            print(f"{text}: NOT satisfied, max u_d {worst * 1e3:.4f} mm on "
                  f"{v['grid_points']} configurations; not written")
            continue
        data = res.write(path, model.mesh)
        part = data["part"]
        part_ud = max(max(u.values()) for u in part["max_ud_m"].values())
        sag = v["max_ud_m"].get("fz")
        print(f"{text}: zz1R = {data['zz1R_kgm2']:.5f} kg m^2, max u_d "
              f"{worst * 1e3:.4f} mm" + ("" if sag is None else f", vertical {sag * 1e3:.4f} mm")
              + f" ({v['design']} design) on {v['grid_points']} configurations; "
              f"part u_d {part_ud * 1e3:.4f} mm, M_nd {data['grayness_pct']:.2f} %; "
              f"{data['solver']['iterations']} iterations, {data['solver']['wall_s']:.1f} s, "
              f"{data['solver']['status']} -> {path}")
        if not part["satisfied"]:
            failed.append(f"{text} (the part: max u_d {part_ud * 1e3:.4f} mm)")
        if not data["solver"]["converged"]:
            unconverged.append(f"{text} ({data['solver']['status']})")
        shapes.append((text, res.rho_physical, res.part, res.outline_mm))
    if args.plot and shapes:
        link_shapes(model.mesh, shapes, args.plot)
    if failed:
        raise SolveError(f"design not satisfied on the verification grid for "
                         f"{', '.join(failed)}; no result written for "
                         f"{'it' if len(failed) == 1 else 'them'}")
    if unconverged:   # verified, written, but the solver did not converge: not a pass
        raise SolveError(f"not converged: {', '.join(unconverged)}; the results (verified "
                         f"on the grid) are written")
    return EXIT_OK


def cmd_montecarlo(args):
    import numpy as np

    from ..checks.montecarlo import RobotDescription, run_montecarlo
    from ..files import write_json
    from ..model.stiffness import ReliabilityModel
    from ..topology.result import TopologyResult
    from .plots import mc_histogram

    from ..checks.montecarlo import samples_for

    _stage("reading the inputs")
    n = validate.samples_or_auto(args.samples)
    seed = validate.seed(args.seed)
    grid = validate.grid(args.grid)
    if n is not None:
        validate.check_montecarlo_size(n, grid)
    if args.plot:
        validate.check_plot("--plot", args.plot)
    validate.check_outputs([("--json", args.json), ("--plot", args.plot)],
                           [("--design", args.design)])
    result = TopologyResult.from_file(args.design)
    robot = RobotDescription.from_result(result, use_part=args.compliance == "part")
    if n is None:   # auto: 50 000, or ~200 expected failures at a probability target
        n = samples_for(robot.p_fail) if robot.p_fail is not None else 50_000
        validate.check_montecarlo_size(n, grid)
    validate.check_robot(result, robot, grid, args.design)
    # no spread, no Taylor comparison (every robot is the mean robot)
    rel = ReliabilityModel(robot.e_mean, robot.e_std, result.moments) if robot.e_std > 0 \
        else None
    _stage(f"the Monte Carlo check ({n} robots)")
    with np.errstate(all="ignore"):      # non-finite results are refused just below
        out = run_montecarlo(robot, n, seed, grid, rel,
                             reference=_spec(args).reference if args.spec else None)
    worst = out.pop("_worst")
    validate.check_montecarlo_finite(out, worst, args.design)
    out["design"] = args.design
    what = f"k = {robot.k:g}" if robot.k is not None else f"p_fail = {robot.p_fail:g}"
    published = out.get("published")
    tail = ("no published count" if not published or published["unacceptable"] is None else
            f"published: {published['unacceptable']} of {published['samples']}") \
        if robot.k is not None else (f"target {'met' if out['target']['met'] else 'MISSED'} (95 % upper bound "
              f"{out['target']['upper95_over_target']:.2f} x p_fail, estimate "
              f"{out['target']['estimate_over_target']:.2f} x p_fail)")
    v = out["requirements"]["vertical"]
    limits = (f"{robot.u_max * 1e3:.1f} mm" if v is None else
              f"{robot.u_max * 1e3:.1f} mm in-plane or {v['limit_m'] * 1e3:.1f} mm vertically")
    print(f"{what} ({robot.source}'s compliance, {robot.law.distribution} moduli): "
          f"{out['unacceptable']} of {out['samples']} robots exceed "
          f"{limits} ({100 * out['fraction']:.4f} %, 95 % CI "
          f"[{100 * out['ci95'][0]:.4f}, {100 * out['ci95'][1]:.4f}] %); {tail}; "
          f"{out['wall_s']:.2f} s")
    print(f"  in-plane {out['requirements']['in_plane']['unacceptable']}, vertical "
          f"{v['unacceptable']} (worst {v['worst_deflection_m']['max'] * 1e3:.3f} mm), both "
          f"{out['unacceptable_both']}" if v is not None
          else f"  vertical not checked: {out['vertical_skipped']}")
    if "taylor_vs_mc" in out:
        t = out["taylor_vs_mc"]
        print(f"  Taylor vs Monte Carlo at q*: mean error {100 * t['mean_rel_err']:.2f} %, "
              f"std error {100 * t['std_rel_err']:.2f} %")
    _stage("writing the outputs")
    if args.plot:
        mc_histogram(worst, robot.u_max, args.plot, title=what, p_fail=robot.p_fail)
    if args.json:
        write_json(args.json, out)
        print(f"wrote {args.json}")
    return EXIT_OK


def cmd_compare_prototype(args):
    from .prototype import command

    _stage("the prototype comparison (compare-prototype)")
    return command(args, _spec)


def cmd_run(args):
    from .cascade import run

    _stage("reading the inputs")
    samples = None if args.samples is None else validate.samples(args.samples)
    spec = _spec(args)
    if args.p_fail is not None:
        from dataclasses import replace

        spec = replace(spec, reliability=replace(
            spec.reliability, target="probability",
            p_fail_values=validate.p_fail_values(args.p_fail)))
    from .runner import runner_from_options

    runner = runner_from_options(args.runner, args.scheduler)
    try:
        summary = run(spec, args.out, quick=args.quick, solver_path=args.solver,
                      topology_solver_path=args.topology_solver,
                      topology_lengths=args.topology_lengths, samples=samples,
                      resume=args.resume, spec_path=args.spec, runner=runner)
    finally:
        if runner is not None:
            runner.close()
    if summary and summary.get("unconverged"):
        raise SolveError(f"topology not converged: {', '.join(summary['unconverged'])}; the "
                         f"cascade's results (verified designs) are written")
    return EXIT_OK if summary else EXIT_SOLVE


class Parser(argparse.ArgumentParser):
    """argparse, with its complaints on one line (exit code 2)."""

    def error(self, message):
        self.exit(EXIT_INPUT, f"error: {self.prog}: {message} (see --help)\n")


def build_parser():
    p = Parser(
        prog="python -m robecolo_nlp",
        description="Optimal design of the RobEcolo wooden five-bar robot (CasADi + IPOPT).",
        epilog="exit codes: 0 done, 2 bad input, 3 solve failed / design not satisfied / "
               "check without verdict, 130 / 143 interrupted, 1 internal error")
    level = p.add_mutually_exclusive_group()
    level.add_argument("-v", "--verbose", action="store_true",
                       help="progress in detail (log level DEBUG)")
    level.add_argument("-q", "--quiet", action="store_true",
                       help="no progress lines, warnings and results only (log level WARNING)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)

    def common(sp):
        sp.add_argument("--spec", default=None,
                        help="problem spec TOML (default: the shipped robecolo.toml)")

    sp = sub.add_parser("check-lengths", help="judge a link-length design on the fine grid")
    common(sp)
    sp.add_argument("--design", default="paper",
                    help="'paper' (Tables 2-3) or a JSON file with a design (e.g. a "
                         "solve-lengths result)")
    sp.add_argument("--json", help="write the report here")
    sp.add_argument("--plot", help="write the workspace map (PNG) here")
    sp.add_argument("--step", default=None,
                    help="grid step in m, 0 < step <= 0.05 (default: spec)")
    sp.add_argument("--fov-sweep", default=None,
                    help="also judge with these vertical fields of view, 0 < deg < 180, "
                         "e.g. 47,55,60")
    sp.set_defaults(func=cmd_check_lengths)

    sp = sub.add_parser("solve-lengths", help="solve the link-length/camera NLP")
    common(sp)
    sp.add_argument("--solver", default=DEFAULT_SOLVER,
                    help="solver settings: a TOML file or a shipped name (default: %(default)s)")
    sp.add_argument("--out", default="results/lengths.json", help="result JSON")
    sp.add_argument("--plot", help="write the workspace map (PNG) here")
    sp.set_defaults(func=cmd_solve_lengths)

    sp = sub.add_parser("solve-topology", help="reliable topology optimisation of the proximal links")
    common(sp)
    sp.add_argument("--lengths", default="paper",
                    help="'paper' (Table 2 and its judged rectangle) or a solve-lengths JSON")
    sp.add_argument("--k", default=None,
                    help="reliability factor(s) >= 0, each once, e.g. 3 or 2,3,4,5 "
                         "(default: 3; exclusive with --p-fail)")
    sp.add_argument("--p-fail", default=None,
                    help="design for failure probabilities instead, 0 < p < 0.5, e.g. 1e-3 "
                         "or 3.2e-3,2e-4 (the worst |u| over the workspace > u_max)")
    sp.add_argument("--solver", default=DEFAULT_TOPOLOGY_SOLVER,
                    help="solver settings: a TOML file or a shipped name (default: %(default)s)")
    sp.add_argument("--out", default="results/topology.json",
                    help="result JSON (densities in the .npz beside it; _k<k> or _p<p> added for sweeps)")
    sp.add_argument("--runner", choices=("serial", "processes", "dask"), default=None,
                    help="solve the k values as independent cold solves through this runner "
                         "(default: one warm-started sweep in this process)")
    sp.add_argument("--scheduler", default=None,
                    help="with --runner dask: the scheduler's address (tcp://host:port); "
                         "without it a local cluster is started")
    sp.add_argument("--element-size", default=None,
                    help="mesh size in m, 1e-4 to 0.02 (default: spec, 1 mm); the feature "
                         "sizes scale with it")
    sp.add_argument("--plot", help="write the link shape(s) (PNG) here")
    sp.set_defaults(func=cmd_solve_topology)

    sp = sub.add_parser("montecarlo", help="NumPy Monte Carlo check of an optimised robot "
                                           "(everything it needs is in the result file)")
    sp.add_argument("--design", required=True, help="a solve-topology result JSON")
    sp.add_argument("--samples", default="auto",
                    help=f"robots, 2 to {validate.MAX_SAMPLES:,}, or auto: 50 000, or for a "
                         f"probability design enough for 200 failures at p_fail "
                         f"(default: %(default)s)")
    sp.add_argument("--compliance", choices=("part", "design"), default="part",
                    help="the link compliance checked: the part as cut (re-analysed, when the "
                         "result has one) or the design the constraints hold for "
                         "(topology.constraint_design) (default: %(default)s)")
    sp.add_argument("--spec", default=None,
                    help="a spec whose [reference] table gives published failure counts to "
                         "compare with (default: none)")
    sp.add_argument("--seed", default="0", help="random seed >= 0")
    sp.add_argument("--grid", nargs=2, default=["41", "11"], metavar=("NX", "NY"),
                    help=f"workspace grid, boundary included, >= 2 each, at most "
                         f"{validate.MAX_GRID_POINTS} points")
    sp.add_argument("--json", help="write the report here")
    sp.add_argument("--plot", help="histogram of the worst deflection (PNG)")
    sp.set_defaults(func=cmd_montecarlo)

    sp = sub.add_parser("compare-prototype", help="the paper's k = 3 robot against the "
                                                  "prototype's measurements (Tables 4, 5, 7)")
    common(sp)
    from .prototype import add_arguments as prototype_arguments

    prototype_arguments(sp)
    sp.set_defaults(func=cmd_compare_prototype)

    sp = sub.add_parser("run", help="the full RobEcolo cascade into one results folder")
    common(sp)
    sp.add_argument("--out", default="results", help="results folder")
    sp.add_argument("--quick", action="store_true", help="coarse version (about a minute)")
    sp.add_argument("--resume", action="store_true",
                    help="reuse the stages of the folder's manifest.json whose inputs are "
                         "unchanged (by content hash); recompute the rest")
    sp.add_argument("--solver", default=DEFAULT_SOLVER,
                    help="solver settings for the NLPs: a TOML file or a shipped name")
    sp.add_argument("--topology-solver", default=None,
                    help=f"solver settings for the topology stage (default: "
                         f"{DEFAULT_TOPOLOGY_SOLVER})")
    sp.add_argument("--runner", choices=("serial", "processes", "dask"), default=None,
                    help="solve the k values as independent cold solves through this runner "
                         "(default: one warm-started sweep in this process)")
    sp.add_argument("--scheduler", default=None,
                    help="with --runner dask: the scheduler's address (tcp://host:port); "
                         "without it a local cluster is started")
    sp.add_argument("--topology-lengths", choices=("optimised", "paper"), default="optimised",
                    help="lengths fed to the topology stage")
    sp.add_argument("--samples", default=None,
                    help="Monte Carlo robots per design, >= 2 (default 50 000; 10 000 with "
                         "--quick; a probability design gets at least 200 / p_fail)")
    sp.add_argument("--p-fail", default=None,
                    help="design for these failure probabilities instead of the spec's k "
                         "values, e.g. 3.2e-3,1.1e-3 (sets reliability.target = probability)")
    sp.set_defaults(func=cmd_run)
    return p


def _one_line(text):
    lines = [ln.strip() for ln in str(text).splitlines() if ln.strip()]
    return " ".join(lines) if len(lines) <= 3 else f"{lines[0]} ... {lines[-1]}"


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    # the progress lines of every stage (logger "robecolo_nlp") on this call's stdout
    level = LOGGER.level
    handler = show_progress("DEBUG" if args.verbose else "WARNING" if args.quiet else "INFO")
    try:
        return _run_command(args)
    finally:   # the process's logging as it was (main may be called from a script)
        LOGGER.removeHandler(handler)
        LOGGER.setLevel(level)


def _run_command(args):
    install_interrupt_handlers()
    try:
        return args.func(args)
    except Interrupted as exc:
        return report_interrupt(exc.signum)
    except KeyboardInterrupt:   # a SIGINT that came before the handler was installed
        return report_interrupt()
    except BaseException as exc:
        if interrupt_requested():    # whatever the solver made of the signal, it was one
            return report_interrupt()
        if isinstance(exc, SystemExit):
            raise
        if isinstance(exc, SpecError):
            print(f"error: {_one_line(exc)}", file=sys.stderr)
            return EXIT_INPUT
        if isinstance(exc, SolveError):
            print(f"solve failed: {_one_line(exc)}", file=sys.stderr)
            return EXIT_SOLVE
        if isinstance(exc, MemoryError):
            print(f"error: out of memory during {current_stage()}; use a coarser "
                  f"input (--element-size, --step, --samples, --grid)", file=sys.stderr)
            return EXIT_INTERNAL
        if isinstance(exc, OSError):
            name = f" {exc.filename}" if getattr(exc, "filename", None) else ""
            print(f"error: cannot read or write{name}: {exc.strerror or exc} "
                  f"(during {current_stage()})", file=sys.stderr)
            return EXIT_INTERNAL
        if os.environ.get("ROBECOLO_DEBUG"):
            raise
        print(f"internal error during {current_stage()}: {type(exc).__name__}: "
              f"{_one_line(exc)} (a bug: please report it; ROBECOLO_DEBUG=1 shows the "
              f"traceback)", file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        uninstall_interrupt_handlers()
