"""The link-length NLP (paper Section 3.3, eq. 5): variables, sampled constraints, objective.

Decision z = (l0, l1, l2, xc, yc, zc, tilt_x, tilt_y, yaw, rx, ry): the link
lengths, the camera pose in the downward-regular chart of ``model.camera``
(``ChartPose``; results are reported as ZYZ angles), and the centre (rx, ry)
of the W x H rectangle.  The constraints C3, C4, C5, reachability and the
Type-1 margin are imposed at an nx x ny grid of sample points covering the
rectangle (edges and corners included); C1 and C2 follow from C5 (sin xi >= 0.1
keeps the mechanism and the case-B controller away from their common singular
set).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..model.camera import ChartPose, chart_pose
from ..model.footprint import footprint
from ..solvers.drivers import Problem
from ..spec import LengthDesign
from . import constraints as cons

#: families imposed in the NLP (C1, C2 are implied by C5, see module doc)
NLP_FAMILIES = ("reach", "type1", "C5", "C3", "C4")


@dataclass
class LengthNLP:
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    offsets: np.ndarray      # (n, 2) sample offsets from the rectangle centre
    point_function: ca.Function = None      # (design[9], x, y) -> margins at one point
    objective_function: ca.Function = None  # z[11] -> objective

    def margins(self, z):
        """All constraint rows at z (NumPy), in the order of ``families``."""
        n = len(self.offsets)
        out = self.point_function.map(n)(np.repeat(np.asarray(z)[:9, None], n, axis=1),
                                         z[9] + self.offsets[:, 0], z[10] + self.offsets[:, 1])
        return np.asarray(out).ravel(order="F")

    def as_problem(self):
        """The NLP in the forms the solver drivers read (CasADi symbols, a Pyomo builder)."""
        from .pyomo_model import build_model

        def pyomo(z0, share_threshold, branches, sharing):
            return build_model(self, z0, share_threshold, branches, sharing)

        return Problem("lengths", self.lbx, self.ubx, self.lbg, self.ubg, casadi=self.nlp,
                       pyomo=pyomo)


def sample_offsets(width, height, sampling):
    nx, ny = sampling
    gx, gy = np.meshgrid(np.linspace(-0.5 * width, 0.5 * width, nx),
                         np.linspace(-0.5 * height, 0.5 * height, ny))
    return np.column_stack([gx.ravel(), gy.ravel()])


def _design_symbols(z):
    return (z[0], z[1], z[2], ChartPose(z[3], z[4], z[5], z[6], z[7], z[8]))


def design_to_z(design: LengthDesign):
    """NLP coordinates of a design (camera orientation in the regular chart)."""
    return np.r_[design.l0, design.l1, design.l2, chart_pose(design.camera).as_tuple()]


def design_from_z(z) -> LengthDesign:
    z = [float(v) for v in z]
    return LengthDesign(z[0], z[1], z[2], ChartPose(*z[3:9]).to_zyz())


def margin_function(params):
    """CasADi Function (design[9], x, y) -> stacked margins at one point."""
    d = ca.SX.sym("d", 9)
    x = ca.SX.sym("x")
    y = ca.SX.sym("y")
    m = cons.evaluate(params, _design_symbols(d), x, y)
    rows, names = [], []
    for fam in NLP_FAMILIES:
        rows += m[fam]
        names += [fam] * len(m[fam])
    return ca.Function("margins", [d, x, y], [ca.vertcat(*rows)]), names


def nlp_parameters(length_problem, params):
    """The judge's model with the NLP's smooth conservative bounds (``length_problem``: the
    spec's ``[length_problem]`` table) switched on."""
    lp = length_problem
    return replace(params, noise_model="box", aggregate_ks=lp.ks_aggregation,
                   smooth_abs=lp.smooth_abs_m_per_px, smooth_corner_px=lp.smooth_corner_px)


def build(length_problem, params, offsets, footprint_kind=None, point_function=None):
    """The NLP for the given sample offsets (relative to the rectangle centre), on the
    judge's model ``params`` (``constraints.ModelParameters``) with the bounds, footprint and
    smoothing of ``length_problem`` (the spec's ``[length_problem]`` table).

    MX graph over a mapped SX point function: construction is ~30x faster
    than expanding everything to SX, for a similar cost per iteration.
    """
    lp = length_problem
    z = ca.MX.sym("z", 11)
    n = offsets.shape[0]
    fun, _ = point_function or margin_function(nlp_parameters(lp, params))
    out = fun.map(n)(ca.repmat(z[:9], 1, n), z[9] + ca.DM(offsets[:, 0]).T,
                     z[10] + ca.DM(offsets[:, 1]).T)  # (rows, n)
    g = ca.vec(out)
    zs = ca.SX.sym("z", 11)
    fs = footprint(footprint_kind or lp.footprint, zs[0], zs[1], zs[2])
    # the camera does not enter the footprint, so optimal poses form a
    # continuum that leaves an exact Hessian singular; a small preference for
    # a low, level camera picks one (docs/MODEL.md, "camera regularisation")
    fs = fs + lp.camera_regularization * (zs[5] + zs[6] ** 2 + zs[7] ** 2)
    objective = ca.Function("objective", [zs], [fs])
    return LengthNLP(
        nlp={"x": z, "f": objective(z), "g": g},
        lbx=np.r_[lp.lower, -5.0, -5.0], ubx=np.r_[lp.upper, 5.0, 5.0],
        lbg=np.zeros(g.shape[0]), ubg=np.full(g.shape[0], np.inf),
        offsets=offsets,
        point_function=fun, objective_function=objective,
    )


