"""Constraints C1-C5 of the link-length problem at end-effector positions.

``evaluate`` returns, for every constraint family, a list of *margins*:
dimensionless expressions that are >= 0 where the constraint holds.  The same
code gives NumPy arrays over a grid (verification map) and CasADi expressions
(the NLP), so the optimiser and the judge cannot disagree on the model.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..model import camera as cam_model
from ..model.backend import ops
from ..model.kinematics import base_points, posture, sin_xi, type1_sines

#: order in which a failing point is attributed to a constraint (map colours)
FAMILIES = ("reach", "type1", "C1", "C2", "C5", "C3", "C4")

DESCRIPTIONS = {
    "reach": "out of reach of a leg, or inside the motor clearance",
    "type1": "too close to a Type-1 (serial) singularity",
    "C1": "Type-2 singularity / other assembly branch",
    "C2": "singularity of the leg-observing controller",
    "C5": "sin(xi) below its minimum",
    "C3": "end-effector or a leg outside the image",
    "C4": "end-effector error from pixel noise too large",
}

#: C2 declares the controller singular when the smallest singular value of
#: its line-intersection matrix N falls below this (docs/MODEL.md, C2)
C2_SIGMA_MIN = 1e-3


@dataclass(frozen=True)
class ModelParameters:
    """Everything in the spec that the constraint formulas need, as numbers."""

    working_mode: tuple
    assembly_sign: int
    distal_radius: float
    leg_axis_height: float
    intrinsics: cam_model.Intrinsics
    outline_sides: int
    noise_px: float
    max_error: float
    controller: str
    sin_xi_min: float
    type1_sin_min: float
    base_clearance: float = 0.1
    noise_model: str = cam_model.NOISE_ALONG_FRAME
    # NLP-only smooth conservative bounds (0 in the judge): KS aggregation of
    # C3 per image edge, and sqrt(a^2 + s^2) for |a| in the C4 bound (m/px)
    aggregate_ks: float = 0.0
    smooth_abs: float = 0.0
    smooth_corner_px: float = 0.0
    # the noise of the end-effector point (case A); None: ``noise_px``, which is then the
    # noise of every observed feature (``noise_px`` is always the leg edges', case B)
    end_effector_noise_px: float | None = None

    @classmethod
    def from_spec(cls, spec):
        r, q = spec.robot, spec.requirements
        return cls(
            working_mode=r.mode_signs, assembly_sign=r.assembly_sign,
            distal_radius=0.5 * r.distal_diameter_m, leg_axis_height=r.leg_axis_height_m,
            intrinsics=cam_model.Intrinsics.from_spec(spec.camera), outline_sides=spec.camera.outline_polygon_sides,
            noise_px=q.pixel_noise_px, max_error=q.max_position_error_m,
            controller=q.controller, sin_xi_min=q.sin_xi_min, type1_sin_min=q.type1_sin_min,
            base_clearance=r.base_clearance_m, noise_model=q.leg_noise_model,
            end_effector_noise_px=getattr(q, "end_effector_noise_px", None),
        )

    @property
    def leg_edge_noise_px(self):
        """The noise on the leg edges' frame crossings (case B)."""
        return self.noise_px

    @property
    def point_noise_px(self):
        """The noise on the end-effector point (case A)."""
        return self.noise_px if self.end_effector_noise_px is None else self.end_effector_noise_px

    @property
    def c4_noise_px(self):
        """The noise of the feature the C4 controller observes."""
        return self.leg_edge_noise_px if self.controller == "B" else self.point_noise_px

    @property
    def c4_feature(self):
        return "leg_edges" if self.controller == "B" else "end_effector_point"


def evaluate(params: ModelParameters, design_values, x, y):
    """Margins of every constraint family at end-effector position(s) (x, y).

    ``design_values`` = (l0, l1, l2, Pose).  Returns ``{family: [margin, ...]}`` plus the
    raw ``error_m`` (worst end-effector error) and ``sin_xi``.
    """
    l0, l1, l2, pose = design_values
    xp = ops(x, y, l0, l1, l2, *pose.as_tuple())
    intr = params.intrinsics
    s_a = params.assembly_sign
    p = posture(x, y, l0, l1, l2, params.working_mode)
    a1x, a2x = base_points(l0)
    sx = sin_xi(p)
    t1, t2 = type1_sines(p, params.working_mode)

    out = {
        # reachable, and clear of the motor housings at A1, A2
        "reach": [p.reach1, p.reach2,
                  ((x - a1x) ** 2 + y * y) / params.base_clearance ** 2 - 1.0,
                  ((x - a2x) ** 2 + y * y) / params.base_clearance ** 2 - 1.0],
        "type1": [t1 - params.type1_sin_min, t2 - params.type1_sin_min],
        "C1": [s_a * sx],
        "C5": [s_a * sx - params.sin_xi_min],
    }
    # singular values of N = [n1^T; n2^T] (unit rows) are sqrt(1 +- cos xi)
    cos_xi = p.u1x * p.u2x + p.u1y * p.u2y
    sigma_min_sq = 1.0 - xp.fabs(cos_xi)
    out["C2"] = [sigma_min_sq - C2_SIGMA_MIN ** 2]

    # C3: end-effector and both legs inside the image (margins in image widths)
    points = [(p.x, p.y, params.leg_axis_height)]
    for bx, by in ((p.b1x, p.b1y), (p.b2x, p.b2y)):
        points += cam_model.cylinder_outline_points(
            bx, by, p.x, p.y, params.distal_radius, params.outline_sides,
            params.leg_axis_height)
    scale = 1.0 / max(intr.width_px, intr.height_px)
    margins = [m * scale for m in cam_model.image_margins(pose, intr, points)]
    if params.aggregate_ks > 0:
        # one conservative row per image edge: KS(m) <= min(m)
        margins = [ks_min(margins[k::4], params.aggregate_ks) for k in range(4)]
    out["C3"] = margins
    depth = cam_model.to_camera(pose, x, y, 0.0)[2]
    out["C3"].append(depth - 0.05)  # in front of the camera, 5 cm at least

    # C4: worst end-effector error from +-noise pixel shifts of the observed feature
    if params.controller == "B":
        err2 = cam_model.case_b_error_squares(pose, intr, p, params.leg_edge_noise_px,
                                              params.noise_model, params.smooth_abs,
                                              params.smooth_corner_px)
    else:
        err2 = cam_model.case_a_error_squares(pose, intr, x, y, params.point_noise_px)
    emax2 = params.max_error ** 2
    out["C4"] = [1.0 - e2 / emax2 for e2 in err2]
    if not xp.symbolic:
        import numpy as np

        out["error_m"] = np.sqrt(np.max(np.stack(np.broadcast_arrays(*err2)), axis=0))
    out["sin_xi"] = sx
    return out


def admissible_noise(params: ModelParameters, error_m):
    """The pixel noise at which C4's error reaches ``max_error``, for a worst error
    ``error_m`` at the C4 feature's noise (``c4_noise_px``).

    The error models are linear in the noise: case B's line shifts are the noise times
    bounds that do not depend on it (``camera.leg_line_offset_bound``, smoothed or not), and
    dp = N^-1 eps is linear in them; case A's dp is the noise times the back-projection's
    derivatives.  So the error at noise sigma is sigma / sigma_0 times the error at
    sigma_0, and the admissible noise sigma_0 max_error / error_m (no search needed)."""
    noise = params.c4_noise_px
    return {"controller": params.controller, "feature": params.c4_feature,
            "noise_px": noise, "max_error_m": float(error_m),
            "limit_m": params.max_error,
            "admissible_noise_px": float(noise * params.max_error / error_m)
            if error_m > 0 else None,
            "rule": "linear in the noise: admissible = noise_px x limit_m / max_error_m"}


def ks_min(values, rho):
    """Kreisselmeier-Steinhauser lower bound of min(values), within log(n)/rho.

    KS = m* - log(sum exp(-rho (v - m*))) / rho with the shift m* = min(v) for
    overflow safety; the value (and, analytically, the gradient) does not
    depend on the shift.
    """
    xp = ops(*values)
    shift = values[0]
    for v in values[1:]:
        shift = xp.fmin(shift, v)
    total = 0.0
    for v in values:
        total = total + xp.exp(-rho * (v - shift))
    return shift - xp.log(total) / rho


def worst_margins(margins):
    """NumPy: the smallest margin of each family (NaN counts as violated)."""
    import numpy as np

    worst = {}
    for fam in FAMILIES:
        stack = np.stack(np.broadcast_arrays(*margins[fam]))
        stack = np.where(np.isnan(stack), -np.inf, stack)
        worst[fam] = stack.min(axis=0)
    return worst
