"""The judge's report on a link-length design: footprint, model summary, verdict, and the
pixel noise the design admits (``verification.admissible_noise``)."""
from __future__ import annotations

from dataclasses import replace

from ..model.camera import Intrinsics
from ..model.footprint import FOOTPRINT_KINDS, footprint
from . import constraints as cons
from .judge import verify
from .result import LengthsResult


def model_summary(spec):
    """The spec values the judge's verdict depends on (written beside it)."""
    hfov, vfov = spec.camera.field_of_view_deg
    r = spec.requirements
    return {
        "working_mode": spec.robot.working_mode, "assembly_mode": spec.robot.assembly_mode,
        "controller": r.controller, "leg_noise_model": r.leg_noise_model,
        "camera_fov_deg": [hfov, vfov], "f_px": spec.camera.focal_length_px,
        "pixel_noise_px": r.pixel_noise_px,
        "end_effector_noise_px": getattr(r, "end_effector_noise_px", r.pixel_noise_px),
        "max_position_error_m": r.max_position_error_m,
        "sin_xi_min": r.sin_xi_min, "type1_sin_min": r.type1_sin_min,
        "base_clearance_m": spec.robot.base_clearance_m,
        "distal_diameter_m": spec.robot.distal_diameter_m,
    }


def design_summary(spec, design):
    """Footprint under the chosen reading (and all readings) and the model summary."""
    return {
        "footprint_m2": float(footprint(spec.length_problem.footprint, design.l0, design.l1,
                                        design.l2)),
        "footprint_kind": spec.length_problem.footprint,
        "footprints_all_readings_m2": {k: float(footprint(k, design.l0, design.l1, design.l2))
                                       for k in FOOTPRINT_KINDS},
        "model": model_summary(spec),
    }


def check_design(spec, design, step=None, fov_sweep=()):
    """The judge's verdict on one design, as a LengthsResult of kind ``check``.

    ``fov_sweep``: vertical fields of view (deg) at which to judge it again,
    the sensor and lens kept (the pixel pitch changes).
    """
    params = cons.ModelParameters.from_spec(spec)
    req = spec.requirements
    dv = (design.l0, design.l1, design.l2, design.camera)
    step = step or spec.length_problem.verify_step_m
    ver, fmap = verify(params, dv, req.workspace_width_m, req.workspace_height_m, step=step)
    if ver.get("max_error_in_rectangle_m") is not None:
        # the pixel noise at which C4 reaches its limit in the judged rectangle
        ver["admissible_noise"] = cons.admissible_noise(params, ver["max_error_in_rectangle_m"])
    sweep = None
    if fov_sweep:
        sweep = []
        for fov in fov_sweep:
            cam = spec.camera.with_vertical_fov(fov)
            v2, _ = verify(replace(params, intrinsics=Intrinsics.from_spec(cam)), dv,
                           req.workspace_width_m, req.workspace_height_m, step=step)
            sweep.append({
                "vertical_fov_deg": fov, "horizontal_fov_deg": cam.field_of_view_deg[0],
                "pixel_pitch_um": cam.pixel_pitch_m * 1e6, "rectangle_fits": v2["rectangle_fits"],
                "largest_scale": v2["largest_scale"], "limiting_by_side": v2["limiting_by_side"]})
    return LengthsResult(kind="check", design=design, verification=ver,
                         success=bool(ver["rectangle_fits"]), fov_sensitivity=sweep,
                         spec=spec.source, feasibility_map=fmap, **design_summary(spec, design))
