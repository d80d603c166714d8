"""Problem 1 at user level: evaluate a design, solve for one, report both."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from . import constraints as cons
from .errors import SpecError
from .footprint import FOOTPRINT_KINDS, footprint
from .lengths_problem import solve_lengths
from .results import read_json
from .spec import LengthDesign
from .workspace import verify


def load_design(spec, which):
    """``paper`` (the spec's reference design) or a JSON file with a design."""
    if which in ("paper", "reference"):
        return spec.reference_design
    path = Path(which)
    if not path.exists():
        raise SpecError(f"--design: {which!r} is neither 'paper' nor an existing JSON file")
    data = read_json(path)
    if "design" in data and isinstance(data["design"], dict):
        data = data["design"]
    if "lengths" in data and "camera" not in data:
        raise SpecError(f"{path}: holds link lengths without a camera pose; "
                        f"a link-length design needs l0, l1, l2 and camera")
    return LengthDesign.from_dict(data, f"{path}:design")


def footprints(design):
    return {k: float(footprint(k, design.l0, design.l1, design.l2)) for k in FOOTPRINT_KINDS}


def check_design(spec, design, step=None, fov_sweep=()):
    """The judge's report on one design (JSON-ready dict) and its map."""
    params = cons.ModelParameters.from_spec(spec)
    req = spec.requirements
    dv = (design.l0, design.l1, design.l2, design.camera)
    ver, fmap = verify(params, dv, req.workspace_width_m, req.workspace_height_m,
                       step=step or spec.length_problem.verify_step_m)
    out = {
        "design": design.to_dict(),
        "footprint_m2": float(footprint(spec.length_problem.footprint, design.l0, design.l1,
                                        design.l2)),
        "footprint_kind": spec.length_problem.footprint,
        "footprints_all_readings_m2": footprints(design),
        **{k: ver[k] for k in ("rectangle_fits", "largest_scale", "rectangle",
                               "limiting_constraint")},
        "verification": ver,
        "model": model_summary(spec),
    }
    if fov_sweep:
        out["fov_sensitivity"] = []
        for fov in fov_sweep:
            cam = spec.camera.with_vertical_fov(fov)
            p2 = replace(params, intrinsics=cam.intrinsics)
            v2, _ = verify(p2, dv, req.workspace_width_m, req.workspace_height_m,
                           step=step or spec.length_problem.verify_step_m)
            out["fov_sensitivity"].append({
                "vertical_fov_deg": fov, "horizontal_fov_deg": cam.field_of_view_deg[0],
                "pixel_pitch_um": cam.pixel_pitch_m * 1e6, "rectangle_fits": v2["rectangle_fits"],
                "largest_scale": v2["largest_scale"], "limiting_by_side": v2["limiting_by_side"]})
    return out, fmap, params


def model_summary(spec):
    hfov, vfov = spec.camera.field_of_view_deg
    r = spec.requirements
    return {
        "working_mode": spec.robot.working_mode, "assembly_mode": spec.robot.assembly_mode,
        "controller": r.controller, "leg_noise_model": r.leg_noise_model,
        "camera_fov_deg": [hfov, vfov], "f_px": spec.camera.intrinsics.f_px,
        "pixel_noise_px": r.pixel_noise_px, "max_position_error_m": r.max_position_error_m,
        "sin_xi_min": r.sin_xi_min, "type1_sin_min": r.type1_sin_min,
        "base_clearance_m": spec.robot.base_clearance_m,
        "distal_diameter_m": spec.robot.distal_diameter_m,
    }


def solve_design(spec, solver_config, log=print, starts=None):
    """Solve problem 1; returns (JSON-ready dict, LengthsResult, params)."""
    params = cons.ModelParameters.from_spec(spec)
    res = solve_lengths(spec, params, solver_config, starts=starts, log=log)
    out = res.to_dict()
    out["footprint_m2"] = float(footprint(spec.length_problem.footprint, res.design.l0,
                                          res.design.l1, res.design.l2))
    out["footprint_kind"] = spec.length_problem.footprint
    out["footprints_all_readings_m2"] = footprints(res.design)
    out["nlp_rectangle_center"] = list(res.center)
    out["nlp_samples"] = res.samples
    out["model"] = model_summary(spec)
    out["spec"] = spec.source
    return out, res, params
