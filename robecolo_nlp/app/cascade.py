"""The full RobEcolo cascade: one results folder, a line per stage, resumable.

Stages: (1) ``check_paper`` judge the paper's design, (2) ``lengths`` solve
the link-length/camera NLP and judge it, (3) ``topology`` the proximal links
for every k, thresholded, outlined and re-analysed, (4) ``montecarlo`` the
Monte Carlo check of every design.

Every file is written atomically, so an interrupted run leaves only complete
files.  ``manifest.json`` in the folder records, after each stage, the
stage's *input hash* (spec content, solver file content, the options that
matter to it, and the content of the upstream stages' files) and every file
it wrote with its SHA-256.  ``run(..., resume=True)`` skips a stage whose
input hash is unchanged and whose files are all present and unchanged;
otherwise that stage and every later one are recomputed, after the files the
old manifest lists for them are removed.  A run without ``resume`` starts by
removing every file the old manifest lists (and the old summary), so a folder
never mixes stages of two runs.  Files the manifest does not list are never
touched.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ..checks.montecarlo import RobotDescription, run_montecarlo, samples_for
from ..errors import SolveError, SpecError, set_stage
from ..files import write_json, write_text
from ..progress import info
from ..lengths import constraints as cons
from ..lengths.report import check_design
from ..lengths.result import LengthsResult
from ..lengths.solve import solve_lengths
from ..model.stiffness import ReliabilityModel
from ..solvers.config import (DEFAULT_SOLVER, DEFAULT_TOPOLOGY_SOLVER, load_solver_config,
                              resolve_solver_path)
from ..topology.inputs import TopologyInputs, with_element_size
from ..topology.part import binding_text
from ..topology.result import TopologyResult
from ..topology.sweep import solve_k_values
from ..topology.targets import in_plane_max_ud, target_of, target_tag, target_text
from . import validate
from .inputs import lengths_of
from .plots import (link_shapes, mc_histogram, sag_maps, workspace_map,
                    zz1_versus_k_per_thickness, zz1r_versus_k)
from .stages import MANIFEST, StageRunner, content_hash

SUMMARY_FILES = ("summary.md", "summary.json")
#: the Monte Carlo grid of the cascade (the checker's default, 41 x 11)
MC_GRID = (41, 11)
MC_SEED = 0


def _input_file(label, path):
    return (label, str(path)) if path else None


def preflight(spec, out, quick, solver_path, topology_solver_path, samples, spec_path=None):
    """Everything checkable before stage 1: solver files, sizes, the folder, inputs vs outputs.

    Returns (lengths solver, topology solver, topology spec, Monte Carlo robots).
    """
    validate.check_outputs([], folders=[("--out", out)])
    if spec.reference_design is None:
        raise SpecError("reference_design: missing; the link-length solve starts from it "
                        "(a [reference_design] table: l0, l1, l2 and [reference_design.camera])")
    cfg = load_solver_config(solver_path)
    cfg.check_problem("lengths")
    tcfg = load_solver_config(topology_solver_path or DEFAULT_TOPOLOGY_SOLVER)
    tcfg.check_problem("topology")
    tspec = with_element_size(spec, 0.004) if quick else spec
    validate.check_distinct_k(tspec.reliability.k_values)
    validate.check_loads(tspec)
    step = 0.004 if quick else spec.length_problem.verify_step_m
    validate.check_judge_size(spec.reference_design, step, "length_problem.verify_step_m")
    # the optimised l1 is not known yet: its upper bound is
    l1_max = max(spec.length_problem.upper[1], spec.reference_design.l1)
    validate.check_mesh_size(tspec, l1_max, "topology.element_size_m")
    n_samples = samples if samples is not None else (10_000 if quick else 50_000)
    validate.check_montecarlo_size(n_samples, MC_GRID, "--samples (41 x 11 grid)")
    inputs = [i for i in (_input_file("--spec", spec_path or spec.source),
                          _input_file("--solver", resolve_solver_path(solver_path)),
                          _input_file("--topology-solver",
                                      resolve_solver_path(topology_solver_path or DEFAULT_TOPOLOGY_SOLVER)))
              if i]
    for label, path in inputs:
        p = Path(path).resolve()
        if p.parent == Path(out).resolve() and (p.name in (MANIFEST, *SUMMARY_FILES)
                                                or _cascade_name(p.name)):
            raise SpecError(f"{label}: {path} is inside --out {out} under a name the cascade "
                            f"writes; move it out of the results folder")
    return cfg, tcfg, tspec, n_samples


def _cascade_name(name):
    prefixes = ("check_paper", "lengths", "workspace_", "topology_k", "topology_p", "link",
                "zz1r_vs_k", "montecarlo_k", "montecarlo_p", "vertical_sag")
    return name.startswith(prefixes)


def run(spec, out_dir, quick=False, solver_path=DEFAULT_SOLVER, log=info,
        topology_solver_path=None, topology_lengths="optimised", samples=None, resume=False,
        spec_path=None, runner=None):
    """The cascade; returns the summary dict.  Raises SpecError before any work on bad
    input, SolveError when a stage fails or a design is not satisfied.

    ``runner`` (``app.runner``): the k values become independent cold solves sent
    through it; without one they are a warm-started sweep on one link model."""
    if topology_lengths not in ("optimised", "paper"):
        raise SpecError(f"--topology-lengths: {topology_lengths!r} is not allowed; choose "
                        f"'optimised' or 'paper'")
    if topology_lengths == "paper" and spec.reference is None:
        raise SpecError("--topology-lengths paper: the spec has no [reference] table (the "
                        "published design to take the lengths from)")
    out = Path(out_dir)
    cfg, tcfg, tspec, n_samples = preflight(spec, out, quick, solver_path,
                                            topology_solver_path, samples, spec_path)
    out.mkdir(parents=True, exist_ok=True)
    for name in SUMMARY_FILES:          # the old summary would be stale until the end
        if (out / name).is_file():
            (out / name).unlink()
    stages = StageRunner(out, resume=resume, log=log, protected=SUMMARY_FILES)
    t_all = time.perf_counter()
    spec_hash = content_hash(spec)
    summary = {"spec": spec.source, "spec_hash": spec_hash, "quick": quick, "resume": resume,
               "stages": {}}
    params = cons.ModelParameters.from_spec(spec)

    # [1] ------------------------------------------------------------------
    reference = spec.reference   # the published robot's values (None: nothing to compare)
    step = 0.004 if quick else None
    fov = () if quick else (47.0, 55.0, 58.0, 59.0, 60.0, 65.0)

    def check_paper():
        paper_result = check_design(spec, reference.design, step=step, fov_sweep=fov)
        paper = paper_result.to_dict()
        d = reference.design
        write_json(out / "check_paper.json", paper)
        workspace_map(paper_result.feasibility_map, params, (d.l0, d.l1, d.l2, d.camera),
                      paper["verification"], out / "workspace_paper.png",
                      title="Paper design (Tables 2-3) under our model")
        return paper_result, paper

    def load_paper():
        return LengthsResult.from_file(out / "check_paper.json"), \
            json.loads((out / "check_paper.json").read_text())

    paper_result = paper = None
    if reference is not None:
        log("[1] judge the reference design (the spec's [reference]) on the fine grid")
        set_stage("stage 1 check_paper (judge the reference design)")
        paper_result, paper = stages.run("check_paper", {"spec": spec_hash, "step": step,
                                                         "fov_sweep": list(fov)},
                                         check_paper, load_paper)
        log(f"    fits: {paper['rectangle_fits']}, largest scale "
            f"{paper['largest_scale']:.4f}, A = {paper['footprint_m2']:.4f} m^2")
    else:
        log("[1] the spec has no [reference] table: no reference design to judge")

    # [2] ------------------------------------------------------------------
    log("[2] link lengths and camera pose: CasADi NLP, IPOPT, fine-grid judge")
    starts = [spec.reference_design] if quick else None

    def lengths_stage():
        res = solve_lengths(spec, params, cfg, starts=starts, log=lambda m: log("    " + m))
        lengths = res.to_dict()
        write_json(out / "lengths.json", lengths)
        rd = res.design
        workspace_map(res.feasibility_map, params, (rd.l0, rd.l1, rd.l2, rd.camera),
                      lengths["verification"], out / "workspace_optimised.png",
                      title="Optimised link lengths and camera")
        return res, lengths

    def load_lengths():
        return LengthsResult.from_file(out / "lengths.json"), \
            json.loads((out / "lengths.json").read_text())

    set_stage("stage 2 lengths (the link-length solve)")
    res, lengths = stages.run("lengths", {"spec": spec_hash, "solver": content_hash(cfg),
                                          "quick": quick}, lengths_stage, load_lengths)
    log(f"    verified A = {lengths['footprint_m2']:.5f} m^2" + (
        f" (reference design under the same model: {paper['footprint_m2']:.4f} m^2)"
        if paper is not None else ""))

    # [3] ------------------------------------------------------------------
    problem2 = TopologyInputs.of(tspec)   # what the topology stage reads of the spec
    targets = problem2.targets()
    k_values = targets      # solved in this order, each warm-started from the previous
    what = ", ".join(target_text(t) for t in targets)
    tl = lengths_of(paper_result, "paper") if topology_lengths == "paper" \
        else lengths_of(res, "optimised")
    validate.check_mesh_size(tspec, tl.l1, "topology.element_size_m")
    log(f"[3] topology of the proximal links, {what} "
        f"({tl.source} lengths l = ({tl.l0:.4f}, {tl.l1:.4f}, {tl.l2:.4f}) m)")
    upstream = "check_paper" if topology_lengths == "paper" else "lengths"

    def topology_stage():
        if runner is None:
            model, topo = solve_k_values(problem2, tl, k_values, tcfg,
                                         log=lambda m: log("    " + m))
        else:
            from .runner import solve_k_independently

            log(f"    {len(k_values)} independent solves through the "
                f"{getattr(runner, 'name', type(runner).__name__)} runner")
            model = problem2.link_model(tl.l1)   # the monotone pass, the files and plots
            topo = solve_k_independently(runner, problem2, tl, k_values, tcfg, model=model,
                                         log=lambda m: log("    " + m))
        for r in topo:
            data = r.to_dict()
            log(f"    {target_text(r)}: zz1R = {data['zz1R_kgm2']:.5f} kg m^2 (zz1 = "
                f"{data['zz1_kgm2']:.5f}), satisfied on {data['verification']['grid_points']} "
                f"configurations: {data['verification']['satisfied']}")
        failed = [r for r in topo if not r.verification.get("satisfied", False)]
        if failed:
            raise SolveError(
                "topology: design not satisfied on the verification grid for " + ", ".join(
                    f"{target_text(r)} (max u_d "
                    f"{in_plane_max_ud(r.verification) * 1e3:.4f}"
                    f" mm > {r.verification['u_max_m'] * 1e3:g} mm)" for r in failed))
        topo_data = write_topology(out, tspec, tl, model, topo, log)
        unmade = [r for r in topo if not r.extra["part"]["satisfied"]]
        if unmade:   # the files stay for inspection; the run does not pass
            raise SolveError(
                "topology: the part (0.5 level set) misses its requirements for " + ", ".join(
                    f"{target_text(r)} ({binding_text(r.extra['part'])})" for r in unmade))
        return topo, topo_data

    def load_topology():
        topo, topo_data = [], []
        for k in k_values:
            path = out / f"topology_{target_tag(k)}.json"
            topo.append(TopologyResult.from_file(path))
            topo_data.append(json.loads(path.read_text()))
        return topo, topo_data

    set_stage(f"stage 3 topology ({what})")
    topo, topo_data = stages.run(
        "topology", {"spec": content_hash(tspec), "solver": content_hash(tcfg),
                     "lengths": topology_lengths, "upstream": stages.digest_of(upstream),
                     "k_solves": "warm sweep" if runner is None else "independent"},
        topology_stage, load_topology)

    # [4] ------------------------------------------------------------------
    log(f"[4] Monte Carlo: {n_samples} robots per design, whole workspace grid, both loads")

    def montecarlo_stage():
        mc_data = []
        for r, data in zip(topo, topo_data):
            tag, text = target_tag(r), target_text(r)
            set_stage(f"stage 4 montecarlo ({text})")
            robot = RobotDescription.from_result(r)
            rel = ReliabilityModel(robot.e_mean, robot.e_std, r.moments) if robot.e_std > 0 \
                else None
            # a probability design is checked with enough robots for ~200 failures at p_fail
            n_r = n_samples if robot.p_fail is None else \
                max(n_samples, samples_for(robot.p_fail))
            with np.errstate(all="ignore"):   # non-finite deflections are refused below
                mc = run_montecarlo(robot, n_r, seed=MC_SEED, grid=MC_GRID,
                                    reliability=rel, reference=spec.reference)
            worst = mc.pop("_worst")
            validate.check_montecarlo_finite(mc, worst, f"topology_{tag}.json")
            mc["design"] = f"topology_{tag}.json"
            if robot.p_fail is not None and robot.source == "part":
                # the design the constraint holds for, checked on the same robots
                with np.errstate(all="ignore"):
                    own = run_montecarlo(RobotDescription.from_result(r, use_part=False), n_r,
                                         seed=MC_SEED, grid=MC_GRID)
                own.pop("_worst")
                mc["constraint_design_check"] = {
                    key: own[key] for key in ("link_compliance_of", "unacceptable", "fraction",
                                              "ci95", "target")}
                log(f"    {text}: the {r.verification['design']} design (the constraints'): "
                    f"{own['unacceptable']} / {n_r} ({own['fraction'] / robot.p_fail:.2f} "
                    f"p_fail, 95 % upper bound {own['ci95'][1] / robot.p_fail:.2f} p_fail)")
            write_json(out / f"montecarlo_{tag}.json", mc)
            mc_histogram(worst, robot.u_max, out / f"montecarlo_{tag}.png", title=text,
                         p_fail=robot.p_fail)
            mc_data.append(mc)
            taylor = mc.get("taylor_vs_mc")
            log(f"    {text}: {mc['unacceptable']} / {n_r} unacceptable ({robot.source}) "
                f"({100 * mc['fraction']:.3f} %)" + (
                    f"; Taylor std error {100 * taylor['std_rel_err']:.1f} %" if taylor else ""))
        return mc_data

    def load_montecarlo():
        mc_data = [json.loads((out / f"montecarlo_{target_tag(r)}.json").read_text())
                   for r in topo]
        for r, mc in zip(topo, mc_data):
            log(f"    {target_text(r)}: {mc['unacceptable']} / {mc['samples']} unacceptable "
                f"({100 * mc['fraction']:.3f} %)")
        return mc_data

    set_stage("stage 4 montecarlo")
    mc_data = stages.run("montecarlo", {"samples": n_samples, "seed": MC_SEED,
                                        "grid": list(MC_GRID),
                                        "upstream": stages.digest_of("topology")},
                         montecarlo_stage, load_montecarlo)

    set_stage("writing the summary")
    summary["stages"] = dict(stages.summary)
    # verified but not converged topology solves: the run completes, and does not pass
    summary["unconverged"] = [f"{target_text(r)} ({r.solver['status']})" for r in topo
                              if not r.solver.get("converged", True)]
    summary["wall_s"] = time.perf_counter() - t_all
    req = spec.requirements
    write_text(out / "summary.md", _markdown(paper, lengths, summary, topo_data, mc_data,
                                             reference, (req.workspace_width_m,
                                                         req.workspace_height_m), spec.name))
    write_json(out / "summary.json", summary)
    reused = [n for n, s in stages.summary.items() if s["status"] == "reused"]
    log(f"done in {summary['wall_s']:.1f} s; results in {out}/"
        + (f" (reused: {', '.join(reused)})" if reused else ""))
    return summary


def write_topology(out, spec, lengths, model, topo, log=info):
    """Stage 3's files for the solved designs ``topo``; returns their result dicts.

    ``topology_k<k>.json`` must be among them (stage 4 and ``--resume`` read
    it back); anything else written into ``out`` here is recorded in the
    manifest as the stage's files without further bookkeeping.  Each result
    carries its part (``topology.part``): the JSON, the NPZ and the outline
    (``topology_k<k>.dxf`` / ``.svg``) are written together.
    """
    topo_data = []
    for r in topo:
        topo_data.append(r.write(out / f"topology_{target_tag(r)}.json", model.mesh))
        pt = r.extra["part"]
        ud = pt["max_ud_m"]
        log(f"    {target_text(r)}: part (0.5 level set) -> {', '.join(pt['files'])}; max u_d "
            f"{max(ud['same_mesh'].values()) * 1e3:.4f} mm (same mesh), "
            f"{max(ud['refined_mesh'].values()) * 1e3:.4f} mm (mesh / 2); min member "
            f"{_mm(pt['min_member_m'])}, min hole {_mm(pt['min_hole_m'])}; "
            + binding_text(pt))
    link_shapes(model.mesh, [(target_text(r), r.rho_physical, r.part, r.outline_mm)
                             for r in topo], out / "links.png")
    sag_maps([(target_text(r), *part_sag(spec, lengths, r)) for r in topo],
             spec.requirements.u_z_max_m, out / "vertical_sag.png")
    if all(target_of(r)[0] == "k" for r in topo):
        # the monotone pass acts on the objective; the part's own zz1R is drawn beside it
        zz1r_versus_k([r.k for r in topo],
                      {"design (dilated: the objective)": [r.zz1R_kgm2 for r in topo],
                       "part as cut (0.5 level set)": [r.extra["part"]["zz1R_kgm2"]
                                                       for r in topo]},
                      out / "zz1r_vs_k.png")
        if all(r.extra.get("thickness") for r in topo):
            zz1_versus_k_per_thickness([r.k for r in topo],
                                       [r.extra["thickness"] for r in topo],
                                       out / "zz1_vs_k_per_thickness.png")
    return topo_data


def part_sag(spec, lengths, result, grid=(81, 21)):
    """(x, y, |w_C| (ny, nx)) of a result's part over its workspace at nominal moduli, from
    the part's plate compliance (``part.vertical``)."""
    from ..model.vertical import ENTRIES

    robot = TopologyInputs.of(spec).vertical_robot(lengths)
    entries = result.extra["part"]["vertical"]["link_compliance"]["entries"]
    r = lengths.rectangle
    x = np.linspace(r["x_min"], r["x_max"], grid[0])
    y = np.linspace(r["y_min"], r["y_max"], grid[1])
    gx, gy = np.meshgrid(x, y)
    w = robot.deflection_grid(np.array([entries[e] for e in ENTRIES]),
                              robot.geometry_at(gx.ravel(), gy.ravel()))
    return x, y, np.abs(np.asarray(w, float)).reshape(gy.shape)


def _target_cell(t):
    rel = t.get("reliability") or {}
    return f"p_fail = {rel['p_fail']:g}" if rel.get("target") == "probability" \
        else f"{t['k']:g}"


def _vertical_cells(part):
    v, use = part.get("vertical"), part.get("utilisation")
    if not v:
        return "- | -"
    ud = "-" if v["max_ud_m"] is None else f"{v['max_ud_m'] * 1e3:.3f}"
    vert = "-" if use["vertical"] is None else f"{use['vertical']:.2f}"
    return f"{v['max_nominal_m'] * 1e3:.3f} / {ud} | {use['in_plane']:.2f} / {vert}"


def _mm(value):
    return "> 3x request" if value is None else f"{value * 1e3:.0f} mm"


def _mc_counts(m):
    """'in-plane / vertical / either' failures of a Monte Carlo report."""
    if m is None:
        return "-"
    req = m.get("requirements") or {}
    vert = req.get("vertical")
    return (f"{req['in_plane']['unacceptable'] if req.get('in_plane') else '-'} / "
            f"{vert['unacceptable'] if vert else '-'} / {m['unacceptable']} of {m['samples']}")


def _design_table(topo, mc):
    """One row per target: what the part is and what sizes it."""
    checks = {(m.get("k"), (m.get("target") or {}).get("p_fail")): m for m in mc}
    rows = ["## The parts per target: what sizes them", "",
            "| target | thickness [mm] | zz1 part [kg m^2] | zz1R part [kg m^2] | "
            "utilisation in-plane / vertical | binding | Monte Carlo failures in-plane / "
            "vertical / either | min member / hole | iterations | wall [s] |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for t in topo:
        pt = t.get("part")
        if not pt:
            continue
        rel = t.get("reliability") or {}
        key = (t["k"], rel.get("p_fail") if rel.get("target") == "probability" else None)
        use = pt["utilisation"]
        vert = "-" if use.get("vertical") is None else f"{use['vertical']:.2f}"
        chosen = (t.get("thickness") or {}).get("chosen_m", t["link_domain"]["thickness_m"])
        rows.append(
            f"| {_target_cell(t)} | {chosen * 1e3:g} | {pt['zz1_kgm2']:.5f} | "
            f"{pt['zz1R_kgm2']:.5f} | {use['in_plane']:.2f} / {vert} | "
            f"{', '.join(pt['binding']) or '-'} | {_mc_counts(checks.get(key))} | "
            f"{_mm(pt['min_member_m'])} / {_mm(pt['min_hole_m'])} | "
            f"{t['solver']['iterations']} | {t['solver']['wall_s']:.1f} |")
    rows.append("")
    tables = [(t, t["thickness"]) for t in topo if t.get("thickness")]
    if tables:
        widths = sorted({r["thickness_m"] for _, tab in tables for r in tab["candidates"]})
        rows += ["zz1 of the part [kg m^2] per candidate thickness (* kept; (x) misses a "
                 "requirement):", "",
                 "| target | " + " | ".join(f"{w * 1e3:g} mm" for w in widths) + " |",
                 "|---|" + "---|" * len(widths)]
        for t, tab in tables:
            cells = []
            for w in widths:
                r = next((r for r in tab["candidates"] if r["thickness_m"] == w), None)
                cells.append("-" if r is None or r["zz1_part_kgm2"] is None else
                             f"{r['zz1_part_kgm2']:.5f}"
                             + ("*" if w == tab["chosen_m"] else "")
                             + ("" if r["satisfied"] else " (x)"))
            rows.append(f"| {_target_cell(t)} | " + " | ".join(cells) + " |")
        rows.append("")
    return rows


def _length_rows(lengths, paper, reference, workspace):
    """The link-length table: the optimised design, and where the spec has a [reference],
    the published values and the reference design under our model beside it."""
    d, v = lengths["design"], lengths["verification"]
    c = d["camera"]
    fits = f"{workspace[0] * 1e3:g} x {workspace[1] * 1e3:g} mm fits (judge)"
    if paper is None:
        return [
            "## Link lengths and camera", "",
            "| quantity | optimised, our model |", "|---|---|",
            f"| footprint A [m^2] | {lengths['footprint_m2']:.4f} |",
            f"| l0, l1, l2 [m] | {d['l0']:.4f}, {d['l1']:.4f}, {d['l2']:.4f} |",
            f"| camera (xc, yc, zc) [m] | ({c['xc']:.3f}, {c['yc']:.3f}, {c['zc']:.3f}) |",
            f"| camera ZYZ (phi, theta, psi) [rad] | ({c['phi']:.3f}, {c['theta']:.3f}, "
            f"{c['psi']:.3f}) |",
            f"| {fits} | {v['rectangle_fits']} |",
            f"| largest scale | {v['largest_scale']:.4f} |",
            f"| limiting constraint | {v['limiting_constraint']} |", ""]
    p, pc = paper["design"], paper["design"]["camera"]
    r, rc = reference.design, reference.design.camera
    return [
        "## Link lengths and camera (the reference design beside the optimised one)", "",
        "| quantity | published | reference design, our model | optimised, our model |",
        "|---|---|---|---|",
        f"| footprint A [m^2] | {reference.footprint_m2:g} | {paper['footprint_m2']:.4f} | "
        f"{lengths['footprint_m2']:.4f} |",
        f"| l0 [m] | {r.l0:g} | {p['l0']:.4f} | {d['l0']:.4f} |",
        f"| l1 [m] | {r.l1:g} | {p['l1']:.4f} | {d['l1']:.4f} |",
        f"| l2 [m] | {r.l2:g} | {p['l2']:.4f} | {d['l2']:.4f} |",
        f"| camera (xc, yc, zc) [m] | ({rc.xc:g}, {rc.yc:g}, {rc.zc:g}) | ({pc['xc']:.3f}, "
        f"{pc['yc']:.3f}, {pc['zc']:.3f}) | ({c['xc']:.3f}, {c['yc']:.3f}, {c['zc']:.3f}) |",
        f"| camera ZYZ (phi, theta, psi) [rad] | ({rc.phi:.3f}, {rc.theta:.3f}, {rc.psi:.3f}) | "
        f"({pc['phi']:.3f}, {pc['theta']:.3f}, {pc['psi']:.3f}) | ({c['phi']:.3f}, "
        f"{c['theta']:.3f}, {c['psi']:.3f}) |",
        f"| {fits} | yes ({reference.workspace_label}) | {paper['rectangle_fits']} | "
        f"{v['rectangle_fits']} |",
        f"| largest scale | - | {paper['largest_scale']:.4f} | {v['largest_scale']:.4f} |",
        f"| limiting constraint | - | {paper['limiting_constraint']} | "
        f"{v['limiting_constraint']} |", ""]


def _markdown(paper, lengths, summary, topo=(), mc=(), reference=None, workspace=(0.8, 0.2),
              name="robecolo"):
    rows = [f"# {name} cascade: summary", ""] + _length_rows(lengths, paper, reference,
                                                             workspace)
    rows += [
        f"Solver: {lengths['solver']['backend']}/{lengths['solver']['plugin']} "
        f"({lengths['solver']['status']}), {lengths['solver']['iterations']} iterations.",
        "",
    ]
    if topo:
        z2 = topo[0]["zz1R_kgm2"]
        rows += [
            "## Topology of the proximal links",
            "",
            f"Lengths: {topo[0]['lengths']['source']}; {topo[0]['n_elements']} Q4 elements.",
            "",
            "| k | zz1R [kg m^2] | zz1R / zz1R(k=2) | zz1 [kg m^2] | link mass [kg] | max u_d [mm] "
            "| satisfied | discreteness | iterations | wall [s] |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for t in topo:
            rows.append(
                f"| {_target_cell(t)} | {t['zz1R_kgm2']:.5f} | {t['zz1R_kgm2'] / z2:.3f} | "
                f"{t['zz1_kgm2']:.5f} | {t['link_mass_kg']:.3f} | "
                f"{in_plane_max_ud(t['verification']) * 1e3:.4f} | "
                f"{t['verification']['satisfied']} | {t['discreteness']:.3f} | "
                f"{t['solver']['iterations']} | {t['solver']['wall_s']:.1f} |")
        rows += ["", "The parts (0.5 level set of the blueprint, outline as DXF/SVG in mm), "
                 "re-analysed on the same mesh and on a mesh of half the element size:", "",
                 "| k | M_nd [%] | zz1R part [kg m^2] | max u_d same mesh [mm] | "
                 "max u_d mesh/2 [mm] | min member [mm] | min hole [mm] | "
                 "vertical sag nominal / u_d [mm] | utilisation in-plane / vertical | "
                 "what sizes it | files |",
                 "|---|---|---|---|---|---|---|---|---|---|---|"]
        for t in topo:
            pt = t.get("part")
            if pt:
                ud = pt["max_ud_m"]
                rows.append(f"| {_target_cell(t)} | {t.get('grayness_pct', math.nan):.2f} | "
                            f"{pt['zz1R_kgm2']:.5f} | "
                            f"{max(ud['same_mesh'].values()) * 1e3:.4f} | "
                            f"{max(ud['refined_mesh'].values()) * 1e3:.4f} | "
                            f"{_mm(pt['min_member_m'])} | {_mm(pt['min_hole_m'])} | "
                            f"{_vertical_cells(pt)} | {binding_text(pt)} | "
                            f"{', '.join(pt['files'])} |")
        rows.append("")
    if topo:
        rows += _design_table(topo, mc)
    if mc:
        published = reference.montecarlo_failures if reference is not None else {}
        n_published = reference.montecarlo_samples if reference is not None else None
        rows += [
            "## Monte Carlo",
            "",
            "| k | samples | unacceptable | fraction [%] | 95 % CI [%] | "
            + (f"published of {n_published} | published [%] | " if published else "")
            + "Chebyshev 1/k^2 [%] | Taylor mean err [%] | Taylor std err [%] |",
            "|---|---|---|---|---|" + ("---|---|" if published else "") + "---|---|---|",
        ]
        for m in mc:
            if m.get("k") is None:   # a probability design: no published row, no k bound
                tg = m["target"]
                rows.append(
                    f"| p_fail = {tg['p_fail']:g} | {m['samples']} | {m['unacceptable']} | "
                    f"{100 * m['fraction']:.4f} | [{100 * m['ci95'][0]:.4f}, "
                    f"{100 * m['ci95'][1]:.4f}] | " + ("- | - | " if published else "")
                    + "- | - | - |")
                continue
            t = m.get("taylor_vs_mc", {"mean_rel_err": math.nan, "std_rel_err": math.nan})
            count = published.get(float(m["k"]))
            cells = ""
            if published:
                cells = ("- | - | " if count is None else
                         f"{count} | {100 * count / n_published:.2f} | ")
            rows.append(
                f"| {m['k']:g} | {m['samples']} | {m['unacceptable']} | {100 * m['fraction']:.3f} | "
                f"[{100 * m['ci95'][0]:.3f}, {100 * m['ci95'][1]:.3f}] | {cells}"
                f"{100 * m['bounds_implied_by_k']['chebyshev_two_sided']:.1f} | "
                f"{100 * t['mean_rel_err']:.2f} | {100 * t['std_rel_err']:.1f} |")
        rows.append("")
    stages = ", ".join(f"{k} {v['wall_s']:.1f} s" for k, v in summary["stages"].items())
    rows += [f"Total wall time {summary['wall_s']:.1f} s ({stages}).", "",
             "| stage | this run | input hash |", "|---|---|---|"]
    rows += [f"| {k} | {v['status']} | `{v['input_hash'][:16]}` |"
             for k, v in summary["stages"].items()]
    rows.append("")
    return "\n".join(rows)
