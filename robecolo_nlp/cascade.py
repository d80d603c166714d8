"""The full RobEcolo cascade: one results folder, a line per stage.

Stages: (1) judge the paper's design, (2) solve the link-length/camera NLP and
judge it, then the later stages as they are available.  Every file is written
atomically, so an interrupted run leaves only complete files.
"""
from __future__ import annotations

import time
from pathlib import Path

from .lengths_api import check_design, solve_design
from .plots import workspace_map
from .results import write_json, write_text
from .solvers import load_solver_config


def run(spec, out_dir, quick=False, solver_path="solvers_config/ipopt.toml", log=print):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    summary = {"spec": spec.source, "quick": quick, "stages": {}}

    t0 = time.perf_counter()
    log("[1] judge the paper's design (Tables 2-3) on the fine grid")
    step = 0.004 if quick else None
    paper, fmap, params = check_design(spec, spec.reference_design, step=step,
                                       fov_sweep=() if quick else (47.0, 55.0, 58.0, 59.0, 60.0, 65.0))
    d = spec.reference_design
    write_json(out / "check_paper.json", paper)
    workspace_map(fmap, params, (d.l0, d.l1, d.l2, d.camera), paper["verification"],
                  out / "workspace_paper.png", title="Paper design (Tables 2-3) under our model")
    summary["stages"]["check_paper"] = {"wall_s": time.perf_counter() - t0}
    log(f"    fits: {paper['rectangle_fits']}, largest scale {paper['largest_scale']:.4f}, "
        f"A = {paper['footprint_m2']:.4f} m^2")

    t0 = time.perf_counter()
    log("[2] link lengths and camera pose: CasADi NLP, IPOPT, fine-grid judge")
    cfg = load_solver_config(solver_path)
    starts = [spec.reference_design] if quick else None
    lengths, res, params = solve_design(spec, cfg, log=lambda m: log("    " + m), starts=starts)
    write_json(out / "lengths.json", lengths)
    rd = res.design
    workspace_map(res.fmap, params, (rd.l0, rd.l1, rd.l2, rd.camera), lengths["verification"],
                  out / "workspace_optimised.png", title="Optimised link lengths and camera")
    summary["stages"]["lengths"] = {"wall_s": time.perf_counter() - t0}
    log(f"    verified A = {lengths['footprint_m2']:.5f} m^2 "
        f"(paper design under the same model: {paper['footprint_m2']:.4f} m^2)")

    summary["wall_s"] = time.perf_counter() - t_all
    write_text(out / "summary.md", _markdown(paper, lengths, summary))
    write_json(out / "summary.json", summary)
    log(f"done in {summary['wall_s']:.1f} s; results in {out}/")
    return summary


def _markdown(paper, lengths, summary):
    d, p = lengths["design"], paper["design"]
    c, pc = d["camera"], p["camera"]
    rows = [
        "# RobEcolo cascade — summary",
        "",
        "## Link lengths and camera (paper Tables 2-3)",
        "",
        "| quantity | paper | paper design, our model | optimised, our model |",
        "|---|---|---|---|",
        f"| footprint A [m^2] | 0.1372 | {paper['footprint_m2']:.4f} | {lengths['footprint_m2']:.4f} |",
        f"| l0 [m] | 0.125 | {p['l0']:.4f} | {d['l0']:.4f} |",
        f"| l1 [m] | 0.280 | {p['l1']:.4f} | {d['l1']:.4f} |",
        f"| l2 [m] | 0.400 | {p['l2']:.4f} | {d['l2']:.4f} |",
        f"| camera (xc, yc, zc) [m] | (0, 0.38, 0.9) | ({pc['xc']:.3f}, {pc['yc']:.3f}, {pc['zc']:.3f}) "
        f"| ({c['xc']:.3f}, {c['yc']:.3f}, {c['zc']:.3f}) |",
        f"| camera ZYZ (phi, theta, psi) [rad] | (0, pi, 0) | ({pc['phi']:.3f}, {pc['theta']:.3f}, "
        f"{pc['psi']:.3f}) | ({c['phi']:.3f}, {c['theta']:.3f}, {c['psi']:.3f}) |",
        f"| 800 x 200 mm fits (2 mm judge) | yes | {paper['rectangle_fits']} "
        f"| {lengths['verification']['rectangle_fits']} |",
        f"| largest scale | - | {paper['largest_scale']:.4f} | "
        f"{lengths['verification']['largest_scale']:.4f} |",
        f"| limiting constraint | - | {paper['limiting_constraint']} | "
        f"{lengths['verification']['limiting_constraint']} |",
        "",
        f"Solver: {lengths['solver']['backend']}/{lengths['solver']['plugin']} "
        f"({lengths['solver']['status']}), {lengths['solver']['iterations']} iterations.",
        "",
        f"Total wall time {summary['wall_s']:.1f} s.",
        "",
    ]
    return "\n".join(rows)
