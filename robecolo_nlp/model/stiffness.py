"""Robot stiffness: four elastic links, pinned joints, locked actuators.

Model (docs/MODEL.md, section 7).  A distal link is pinned at both ends and
loaded only there, so it is a two-force member: it carries the axial force
N_i along u_i = unit(B_i -> C) and adds the axial compliance l2 / (E_d A).
That force loads the proximal link at B_i with a force (moment-free: the
joint at B_i is a pin), so the proximal link adds u_i^T C_B,i u_i / E_p,i,
C_B,i the translational 2x2 block of its compliance at B (A clamped), rotated
into the world.  Each leg is then a spring along u_i of compliance

    c_i = a_i / E_p,i + b / E_d,i,   a_i = u_i^T R_i C1 R_i^T u_i,   b = l2 / A,

(C1: link compliance at unit modulus) and the end-effector stiffness is
K = sum_i u_i u_i^T / c_i, u_e = K^-1 f for a force f at C (the pin at C
carries no moment; Table 1 loads have M_z = 0).

Moduli are ordered pi_E = (E_prox1, E_prox2, E_dist1, E_dist2).  Written
component-wise: NumPy grids and CasADi symbols alike.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .backend import cross, dot


@dataclass(frozen=True)
class DistalLink:
    diameter: float = 0.08
    wall_thickness: float | None = None  # None: solid cylinder

    @property
    def area(self):
        d = self.diameter
        if self.wall_thickness is None:
            return math.pi * d * d / 4
        di = d - 2 * self.wall_thickness
        return math.pi * (d * d - di * di) / 4

    def mass(self, length, density):
        return density * self.area * length


def leg_geometry(p, link_c1, mirrored=True):
    """(a_1, a_2): proximal-link terms of the leg compliances at unit modulus.

    ``link_c1`` = (cxx, cxy, cyy) at unit E in the link frame (x from A to B).
    Leg 2's link is the same part flipped over when ``mirrored`` (then its
    c_xy changes sign in its own frame) or rotated into place otherwise.
    """
    cxx, cxy, cyy = link_c1
    out = []
    for k, (wx, wy, ux, uy) in enumerate(((p.w1x, p.w1y, p.u1x, p.u1y),
                                          (p.w2x, p.w2y, p.u2x, p.u2y))):
        # u_i in the link frame: (w . u, cross(w, u))
        lx, ly = dot(wx, wy, ux, uy), cross(wx, wy, ux, uy)
        sxy = -cxy if (mirrored and k == 1) else cxy
        out.append(cxx * lx * lx + 2.0 * sxy * lx * ly + cyy * ly * ly)
    return out


def deflection(p, a, b, moduli, force):
    """End-effector translation (u_x, u_y) for the force (f_x, f_y) at C."""
    e_p1, e_p2, e_d1, e_d2 = moduli
    k1 = 1.0 / (a[0] / e_p1 + b / e_d1)
    k2 = 1.0 / (a[1] / e_p2 + b / e_d2)
    kxx = k1 * p.u1x * p.u1x + k2 * p.u2x * p.u2x
    kxy = k1 * p.u1x * p.u1y + k2 * p.u2x * p.u2y
    kyy = k1 * p.u1y * p.u1y + k2 * p.u2y * p.u2y
    det = kxx * kyy - kxy * kxy
    fx, fy = force
    return (kyy * fx - kxy * fy) / det, (kxx * fy - kxy * fx) / det


# --------------------------------------------------------------------------
# Taylor moments (paper eqs. 8-10)
# --------------------------------------------------------------------------

MOMENT_ROUTES = ("vector", "norm")


def norm_moments(vec, e, s2, route):
    """Symbolic (E|u|, sigma|u|) of the 2-vector ``vec``(e) by the second-order expansion in
    the moduli ``e`` (independent, variance ``s2`` each), at the symbols ``e`` (substitute
    the mean after): ``route`` "vector" (moments of u, then the norm by the delta method)
    or "norm" (the expansion of |u| itself)."""
    if route == "vector":
        # eqs. 8-9 with independent normal moduli: sigma_ij = s^2 d_ij,
        # sigma_ijk = 0, sigma_ijkl - sigma_ij sigma_kl = s^4 (d_ik d_jl + d_il d_jk)
        jac = ca.jacobian(vec, e)                              # (2, 4)
        hess = [ca.hessian(vec[r], e)[0] for r in range(2)]     # 2 x (4, 4)
        mean = vec + 0.5 * s2 * ca.vertcat(ca.trace(hess[0]), ca.trace(hess[1]))
        cov = s2 * ca.mtimes(jac, jac.T)
        for r in range(2):
            for c in range(2):
                cov[r, c] += 0.5 * s2 * s2 * ca.sum1(ca.sum2(hess[r] * hess[c]))
        # delta method for the norm: E|u| ~ |m| + (tr S - m'Sm/|m|^2) / (2|m|),
        # sigma|u| ~ sqrt(m'Sm) / |m|
        nm = ca.norm_2(mean)
        msm = ca.mtimes([mean.T, cov, mean])
        e_norm = nm + (ca.trace(cov) - msm / nm ** 2) / (2 * nm)
        s_norm = ca.sqrt(msm) / nm
    else:
        # the same expansion applied to g = |u| itself
        g = ca.norm_2(vec)
        grad = ca.gradient(g, e)
        hg = ca.hessian(g, e)[0]
        e_norm = g + 0.5 * s2 * ca.trace(hg)
        s_norm = ca.sqrt(s2 * ca.sumsqr(grad) + 0.5 * s2 * s2 * ca.sumsqr(hg))
    return e_norm, s_norm


def _taylor_scalars(e_mean, e_std, route):
    """Symbolic E|u| and sigma|u| as functions of the per-configuration data."""
    a = ca.SX.sym("a", 2)        # a_1, a_2 at unit modulus
    b = ca.SX.sym("b")
    u = ca.SX.sym("u", 4)        # u1x, u1y, u2x, u2y
    f = ca.SX.sym("f", 2)
    e = ca.SX.sym("E", 4)

    class _P:  # the posture fields deflection() reads
        u1x, u1y, u2x, u2y = u[0], u[1], u[2], u[3]

    ux, uy = deflection(_P, [a[0], a[1]], b, [e[0], e[1], e[2], e[3]], [f[0], f[1]])
    s2 = e_std ** 2
    at_mean = ca.DM.ones(4) * e_mean
    vec = ca.vertcat(ux, uy)
    e_norm, s_norm = norm_moments(vec, e, s2, route)
    e_norm = ca.substitute(e_norm, e, at_mean)
    s_norm = ca.substitute(s_norm, e, at_mean)
    return ca.Function("moments", [a, b, u, f], [e_norm, s_norm],
                       ["a", "b", "u", "f"], ["mean_norm", "std_norm"])


class ReliabilityModel:
    """u_d = E|u_de| + k sigma|u_de| at configurations, for link compliances.

    ``moments(a, b, u, f)`` is a CasADi Function (symbolic derivatives in the
    four moduli are exact); it is evaluated numerically over grids with
    ``map`` and called on MX symbols inside the topology NLP.
    """

    def __init__(self, e_mean, e_std, route="vector"):
        if route not in MOMENT_ROUTES:
            raise ValueError(f"moment route {route!r}: choose one of {MOMENT_ROUTES}")
        self.e_mean, self.e_std, self.route = e_mean, e_std, route
        self.moments = _taylor_scalars(e_mean, e_std, route)

    def evaluate(self, a1, a2, b, units, force):
        """NumPy: mean and std of |u| at many configurations (arrays)."""
        a1 = np.atleast_1d(a1)
        n = a1.size
        fun = self.moments.map(n)
        m, s = fun(np.vstack([a1, np.atleast_1d(a2)]), b, np.asarray(units).reshape(4, n),
                   np.asarray(force, float).reshape(2, 1))
        return np.asarray(m).ravel(), np.asarray(s).ravel()
