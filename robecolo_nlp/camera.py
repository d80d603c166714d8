"""Pinhole camera above the plane of motion, and the visual-servo error models.

World frame: x0, y0 in the plane of motion (z = 0), z0 upwards.  The camera
frame is R = Rz(phi) Ry(theta) Rz(psi) (ZYZ Euler angles) at (xc, yc, zc); a
point P has camera coordinates Pc = R^T (P - c) and projects to
u = u0 + f_px Xc / Zc, v = v0 + f_px Yc / Zc (square pixels, principal point
at the image centre).  Everything is component-wise (see ``backend``).
"""
from __future__ import annotations

from dataclasses import dataclass

from .backend import cross, dot, ops

#: image-frame edges, in the order used by ``EDGE_*`` codes
EDGE_LEFT, EDGE_RIGHT, EDGE_TOP, EDGE_BOTTOM = 0, 1, 2, 3


@dataclass(frozen=True)
class Pose:
    xc: object
    yc: object
    zc: object
    phi: object
    theta: object
    psi: object

    @classmethod
    def from_sequence(cls, values):
        return cls(*values)

    def as_tuple(self):
        return (self.xc, self.yc, self.zc, self.phi, self.theta, self.psi)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels."""

    width_px: int
    height_px: int
    f_px: float

    @property
    def u0(self):
        return 0.5 * self.width_px

    @property
    def v0(self):
        return 0.5 * self.height_px


def rotation_zyz(phi, theta, psi):
    """Rz(phi) Ry(theta) Rz(psi) as a 3x3 nested tuple (columns = camera axes)."""
    xp = ops(phi, theta, psi)
    c1, s1 = xp.cos(phi), xp.sin(phi)
    c2, s2 = xp.cos(theta), xp.sin(theta)
    c3, s3 = xp.cos(psi), xp.sin(psi)
    return (
        (c1 * c2 * c3 - s1 * s3, -c1 * c2 * s3 - s1 * c3, c1 * s2),
        (s1 * c2 * c3 + c1 * s3, -s1 * c2 * s3 + c1 * c3, s1 * s2),
        (-s2 * c3, s2 * s3, c2),
    )


def to_camera(pose: Pose, x, y, z=0.0):
    """Camera-frame coordinates (Xc, Yc, Zc) of a world point."""
    r = rotation_zyz(pose.phi, pose.theta, pose.psi)
    dx, dy, dz = x - pose.xc, y - pose.yc, z - pose.zc
    return tuple(r[0][k] * dx + r[1][k] * dy + r[2][k] * dz for k in range(3))


def project(pose: Pose, cam: Intrinsics, x, y, z=0.0):
    """Pixel coordinates (u, v) and depth Zc of a world point."""
    xc, yc, zc = to_camera(pose, x, y, z)
    return cam.u0 + cam.f_px * xc / zc, cam.v0 + cam.f_px * yc / zc, zc


def backproject(pose: Pose, cam: Intrinsics, u, v):
    """Point (x, y) of the plane z = 0 seen at pixel (u, v), with its derivatives.

    Returns x, y, dx/du, dy/du, dx/dv, dy/dv.  The viewing ray is
    c + lam * R d with d = ((u-u0)/f, (v-v0)/f, 1) and lam = -zc / (R d)_z.
    """
    r = rotation_zyz(pose.phi, pose.theta, pose.psi)
    du = (u - cam.u0) / cam.f_px
    dv = (v - cam.v0) / cam.f_px
    wx = r[0][0] * du + r[0][1] * dv + r[0][2]
    wy = r[1][0] * du + r[1][1] * dv + r[1][2]
    wz = r[2][0] * du + r[2][1] * dv + r[2][2]
    x = pose.xc - pose.zc * wx / wz
    y = pose.yc - pose.zc * wy / wz
    inv_f = 1.0 / cam.f_px
    # d/du of -zc * w_xy / w_z with dw/du = R[:, 0] / f (likewise v with R[:, 1])
    dxdu = -pose.zc * inv_f * (r[0][0] * wz - wx * r[2][0]) / (wz * wz)
    dydu = -pose.zc * inv_f * (r[1][0] * wz - wy * r[2][0]) / (wz * wz)
    dxdv = -pose.zc * inv_f * (r[0][1] * wz - wx * r[2][1]) / (wz * wz)
    dydv = -pose.zc * inv_f * (r[1][1] * wz - wy * r[2][1]) / (wz * wz)
    return x, y, dxdu, dydu, dxdv, dydv


# --------------------------------------------------------------------------
# visibility (C3)
# --------------------------------------------------------------------------

def cylinder_outline_points(bx, by, cx, cy, radius, n_circle=8, axis_height=0.0):
    """World points whose convex hull contains a cylinder of axis B -> C.

    The cylinder is the convex hull of its two end discs; each disc is
    replaced by the circumscribed regular n-gon (radius / cos(pi/n)) in the
    vertical plane normal to the axis, so the hull of these 2n points contains
    the cylinder and, perspective projection preserving convex hulls in front
    of the camera, "all points inside the image" implies "cylinder inside".
    """
    import math

    xp = ops(bx, by, cx, cy)
    ex, ey = cx - bx, cy - by
    length = xp.sqrt(ex * ex + ey * ey)
    nx, ny = -ey / length, ex / length  # horizontal normal to the axis
    rho = radius / math.cos(math.pi / n_circle)
    points = []
    for k in range(n_circle):
        ang = 2.0 * math.pi * (k + 0.5) / n_circle
        ch, cz = rho * math.cos(ang), rho * math.sin(ang)
        for px, py in ((bx, by), (cx, cy)):
            points.append((px + ch * nx, py + ch * ny, axis_height + cz))
    return points


def image_margins(pose: Pose, cam: Intrinsics, points):
    """Signed distances (px) of projected points to the four image edges.

    Non-negative entries mean inside.  Returns a list of 4 * len(points) values.
    """
    margins = []
    for (x, y, z) in points:
        u, v, _ = project(pose, cam, x, y, z)
        margins.extend((u, cam.width_px - u, v, cam.height_px - v))
    return margins


# --------------------------------------------------------------------------
# error models (C4)
# --------------------------------------------------------------------------

def _edge_point(cam: Intrinsics, edge, pu, pv, tu, tv):
    """Intersection of the image line p + tau t with one frame edge.

    Returns (u, v, eu, ev): the point and the unit tangent of the edge.
    """
    if edge == EDGE_LEFT:
        tau = (0.0 - pu) / tu
        return 0.0 * tau, pv + tau * tv, 0.0, 1.0
    if edge == EDGE_RIGHT:
        tau = (cam.width_px - pu) / tu
        return cam.width_px + 0.0 * tau, pv + tau * tv, 0.0, 1.0
    if edge == EDGE_TOP:
        tau = (0.0 - pv) / tv
        return pu + tau * tu, 0.0 * tau, 1.0, 0.0
    tau = (cam.height_px - pv) / tv
    return pu + tau * tu, cam.height_px + 0.0 * tau, 1.0, 0.0


def _edge_point_any(cam, edge, pu, pv, tu, tv):
    """``_edge_point`` for a fixed edge code or, in NumPy, an array of codes."""
    if isinstance(edge, (int,)):
        return _edge_point(cam, edge, pu, pv, tu, tv)
    import numpy as np

    with np.errstate(divide="ignore", invalid="ignore"):
        cands = [_edge_point(cam, e, pu, pv, tu, tv) for e in range(4)]
    edge = np.asarray(edge)
    return tuple(np.choose(edge, [np.broadcast_to(c[k], np.shape(edge)) for c in cands])
                 for k in range(4))


def frame_edges_crossed(pose: Pose, cam: Intrinsics, bx, by, cx, cy):
    """NumPy only: the two frame edges crossed by the image of line B -> C.

    Returns (edge_a, edge_b, valid) arrays; ``valid`` is False where the image
    line misses the frame.
    """
    import numpy as np

    pbu, pbv, _ = project(pose, cam, bx, by)
    pcu, pcv, _ = project(pose, cam, cx, cy)
    tu, tv = pbu - pcu, pbv - pcv
    inside = []
    with np.errstate(divide="ignore", invalid="ignore"):
        for edge in (EDGE_LEFT, EDGE_RIGHT, EDGE_TOP, EDGE_BOTTOM):
            u, v, _, _ = _edge_point(cam, edge, pcu, pcv, tu, tv)
            ok = ((u >= -1e-9) & (u <= cam.width_px + 1e-9)
                  & (v >= -1e-9) & (v <= cam.height_px + 1e-9))
            inside.append(np.asarray(ok & np.isfinite(u) & np.isfinite(v)))
    inside = np.stack(np.broadcast_arrays(*inside))
    count = inside.sum(axis=0)
    first = np.argmax(inside, axis=0)
    # the last True edge: argmax over the reversed stack
    last = 3 - np.argmax(inside[::-1], axis=0)
    return first, last, count >= 2


def leg_line_error_gains(pose: Pose, cam: Intrinsics, bx, by, cx, cy, ex, ey, edges):
    """Sensitivities of one leg line, for the case-B error model.

    The image of the leg axis B -> C (in the plane z = 0) meets the frame at
    two points; shifting point k by delta_k pixels along its edge moves the
    back-projected line, at the end-effector C, by eps = a_1 delta_1 + a_2 delta_2
    along the line normal n = S e (e the unit leg direction B -> C).  Returns
    (a_1, a_2).  ``edges`` is the pair of frame edges crossed (fixed codes).
    """
    pbu, pbv, _ = project(pose, cam, bx, by)
    pcu, pcv, _ = project(pose, cam, cx, cy)
    tu, tv = pbu - pcu, pbv - pcv
    nx, ny = -ey, ex
    pts = []
    for edge in edges:
        u, v, eu, ev = _edge_point_any(cam, edge, pcu, pcv, tu, tv)
        wx, wy, dxdu, dydu, dxdv, dydv = backproject(pose, cam, u, v)
        gx = dxdu * eu + dxdv * ev
        gy = dydu * eu + dydv * ev
        pts.append((wx, wy, dot(nx, ny, gx, gy)))
    (w1x, w1y, g1), (w2x, w2y, g2) = pts
    # C = W2 + t (W1 - W2); the line pivots about the unshifted point
    lx, ly = w1x - w2x, w1y - w2y
    t = dot(cx - w2x, cy - w2y, lx, ly) / dot(lx, ly, lx, ly)
    return t * g1, (1.0 - t) * g2


SIGN_COMBINATIONS_4 = tuple(
    (1, s2, s3, s4) for s2 in (1, -1) for s3 in (1, -1) for s4 in (1, -1)
)


def case_b_error_squares(pose, cam, p, edges1, edges2, noise_px):
    """|dp|^2 for each of the 8 sign patterns of the four +-noise shifts.

    dp = N^-1 (eps_1, eps_2), N = [n_1^T; n_2^T], n_i = S u_i: the estimate of
    C is the intersection of the two back-projected leg lines.  The worst case
    of the box |delta| <= noise is at a vertex; sigma and -sigma give the same
    norm, hence 8 patterns.  Returns a list of 8 expressions (m^2).
    """
    a11, a12 = leg_line_error_gains(pose, cam, p.b1x, p.b1y, p.x, p.y,
                                    p.u1x, p.u1y, edges1)
    a21, a22 = leg_line_error_gains(pose, cam, p.b2x, p.b2y, p.x, p.y,
                                    p.u2x, p.u2y, edges2)
    n1x, n1y = -p.u1y, p.u1x
    n2x, n2y = -p.u2y, p.u2x
    det = cross(n1x, n1y, n2x, n2y)
    out = []
    for s1, s2, s3, s4 in SIGN_COMBINATIONS_4:
        e1 = noise_px * (s1 * a11 + s2 * a12)
        e2 = noise_px * (s3 * a21 + s4 * a22)
        dpx = (n2y * e1 - n1y * e2) / det
        dpy = (-n2x * e1 + n1x * e2) / det
        out.append(dpx * dpx + dpy * dpy)
    return out


def case_a_error_squares(pose, cam, x, y, noise_px):
    """|dp|^2 for the direct observation of the end-effector point (case A).

    dp = (dW/du) du + (dW/dv) dv with |du|, |dv| <= noise; 2 sign patterns.
    """
    u, v, _ = project(pose, cam, x, y)
    _, _, dxdu, dydu, dxdv, dydv = backproject(pose, cam, u, v)
    out = []
    for sv in (1, -1):
        dpx = noise_px * (dxdu + sv * dxdv)
        dpy = noise_px * (dydu + sv * dydv)
        out.append(dpx * dpx + dpy * dpy)
    return out
