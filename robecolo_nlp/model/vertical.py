"""Vertical (out-of-plane) stiffness of the five-bar: deflection of C under a load F_z.

Model (the out-of-plane counterpart of ``model.stiffness``; conventions of the
modelling notes, "Out-of-plane five-bar").  Every node carries q = (w, th_x, th_y):
vertical displacement and the in-plane components of the rotation vector, with
generalised forces (F_z, M_x, M_y).  The revolute joints (axes along z) at A_i, B_i
and C pass all three, so:

* proximal link i: its compliance at B_i with A_i clamped (the motor shaft) is
  C1 / E_p,i, C1 the link's 3x3 at unit modulus in the link frame (x along
  A_i -> B_i).  The mirrored link 2 (link 1 flipped over) is M C1 M with
  M = diag(1, -1, 1); into the world by Q = diag(1, R(w_i)), R the rotation that
  takes the link x axis to w_i:  C_B,i = Q (M) C1 (M) Q^T.
* distal link i along e = u_i (B_i -> C), length l2: a cantilever clamped on B_i
  (the joint at B_i passes M_x, M_y).  In its frame (w, phi, t) with the bending
  slope phi = dw/ds = th . (e_y, -e_x) and the twist t = th . e, its tip
  compliance at unit E_d is [[l2^3/3I (+ l2/(kappa (G/E) A)), l2^2/2I, 0],
  [l2^2/2I, l2/I, 0], [0, 0, l2/((G/E) J)]], J = 2I (solid circle or tube);
  into the world by phi, t above:  D_i.
* leg i in series, the distal link carrying B_i's motion rigidly to C
  (w_C = w_B + l2 (e_y th_x - e_x th_y), th_C = th_B): with g = (1, l2 e_y, -l2 e_x),
  the leg compliance at C is  C_leg,i = G^T C_B,i G / E_p,i + D_i / E_d,i,
  G = [g | e_2 | e_3].  This is the static condensation onto C of the proximal
  spring at B and the 6x6 distal beam on (q_B, q_C), written in closed form.
* legs in parallel at C:  K_C = C_leg,1^-1 + C_leg,2^-1,  w_C = F_z (K_C^-1)_ww.

Each leg's compliance is linear in C1 (P_i = G^T C_B,i G, six entries per leg
and configuration) and in 1/E; only the final inversions are non-linear.  K_C is
symmetric positive definite for positive moduli, so w_C has the sign of F_z and
|w_C| = |F_z| (K_C^-1)_ww exactly: the Taylor moments below expand that smooth
function, and the "vector" and "norm" routes of ``model.stiffness`` coincide for a
scalar.

Optional joint and drive springs (``model.joints``: the drive's tilt at A_i, the bearings'
tilt at B_i and C) add to each leg a compliance J_i at C that the moduli do not scale:
C_leg,i = P_i / E_p,i + D_i / E_d,i + J_i; a leg is then the triple (P_i, D_i, J_i)
instead of the pair (P_i, D_i).  Without them (``joints`` None) every function computes
exactly what it computes for the ideal joints.

Moduli are ordered pi_E = (E_prox1, E_prox2, E_dist1, E_dist2), the distal shear
modulus G_d = ``shear_ratio`` E_d (one random factor per link scales both).  The
formulas are component-wise: NumPy arrays broadcast (configurations x sampled
robots) and CasADi symbols alike.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..threads import blas_threads
from .joints import JointStiffness, vertical_leg_compliance
from .kinematics import posture as _posture
from .stiffness import DistalLink

#: the 6 unique entries of a symmetric 3x3 on (w, th_x, th_y): the upper triangle by rows
ENTRIES = ("ww", "wx", "wy", "xx", "xy", "yy")
#: the per-configuration numbers the functions read (``geometry``)
GEOMETRY = ("w1x", "w1y", "w2x", "w2y", "u1x", "u1y", "u2x", "u2y")

#: G_d / E_d of the distal links: wood's longitudinal shear moduli are 1/14-1/20 of E_L,
#: far below the isotropic E / (2 (1 + nu)) = E / 2.6.  EN 338's strength classes tabulate
#: G_mean = E_0,mean / 16.  Beech (E_L 12 205, G_LR 899, G_LT 595 MPa; J. Wood Sci. 2019,
#: doi:10.1186/s10086-019-1794-4, Table 1) gives 1/13.6 and 1/20.5; a round bar with
#: rectilinear orthotropy in its section twists with their harmonic mean whatever the ring
#: orientation (Lekhnitskii), 716 MPa = E_L / 17.  w_C moves by < 1 % over 1/13.6-1/20.5.
DEFAULT_SHEAR_RATIO = 1.0 / 16.0


@dataclass(frozen=True)
class DistalBeam:
    """A distal link as a beam: bending E_d I, torsion G_d J, optional shear."""

    length: float
    link: DistalLink = field(default_factory=DistalLink)
    shear_ratio: float = DEFAULT_SHEAR_RATIO   # G_d / E_d
    # Timoshenko shear coefficient; None: Euler-Bernoulli (the shear term left out)
    shear_factor: float | None = None

    @property
    def second_moment(self):
        d = self.link.diameter
        di = 0.0 if self.link.wall_thickness is None else d - 2 * self.link.wall_thickness
        return math.pi * (d ** 4 - di ** 4) / 64

    @property
    def torsion_constant(self):
        return 2.0 * self.second_moment   # polar moment: exact for a circle or a tube

    def terms(self):
        """(l2, d_ww, d_wp, d_pp, d_tt): the length (the lever that carries B's rotation
        to C) and the tip compliance of the cantilever at unit E_d on (w, phi, t), see
        the module docstring."""
        L, i = self.length, self.second_moment
        d_ww = L ** 3 / (3 * i)
        if self.shear_factor is not None:
            d_ww += L / (self.shear_factor * self.shear_ratio * self.link.area)
        return (L, d_ww, L * L / (2 * i), L / i, L / (self.shear_ratio * self.torsion_constant))


# --------------------------------------------------------------------------
# component-wise formulas (NumPy and CasADi)
# --------------------------------------------------------------------------

def entries(m):
    """The six ``ENTRIES`` of a symmetric 3x3 array (e.g. the plate model's C1)."""
    m = np.asarray(m, float)
    if m.shape != (3, 3) or not np.allclose(m, m.T, rtol=1e-12, atol=0.0):
        raise ValueError("entries: expected a symmetric 3x3 compliance on (w, th_x, th_y)")
    return (m[0, 0], m[0, 1], m[0, 2], m[1, 1], m[1, 2], m[2, 2])


def geometry(p):
    """The eight per-configuration numbers of ``GEOMETRY`` from a ``Posture``."""
    return tuple(getattr(p, name) for name in GEOMETRY)


def proximal_at_c(c1, wx, wy, ex, ey, l2, flipped):
    """P = G^T C_B G at unit E_p: the proximal link's compliance seen at C (6 entries)."""
    ww, wtx, wty, xx, xy, yy = c1
    if flipped:
        wtx, xy = -wtx, -xy
    # C_B = Q S Q^T, theta_world = R(w) theta_link
    b0 = ww
    b1 = wx * wtx - wy * wty
    b2 = wy * wtx + wx * wty
    b11 = wx * wx * xx - 2.0 * wx * wy * xy + wy * wy * yy
    b12 = wx * wy * (xx - yy) + (wx * wx - wy * wy) * xy
    b22 = wy * wy * xx + 2.0 * wx * wy * xy + wx * wx * yy
    # transport to C: w_C = w_B + l2 (e_y th_x - e_x th_y)
    gy, gx = l2 * ey, -l2 * ex
    r1 = gy * b11 + gx * b12
    r2 = gy * b12 + gx * b22
    return (b0 + 2.0 * (gy * b1 + gx * b2) + gy * r1 + gx * r2,
            b1 + r1, b2 + r2, b11, b12, b22)


def distal_at_c(terms, ex, ey):
    """D = T^T C_loc T at unit E_d: the distal cantilever's tip compliance (6 entries)."""
    _, d_ww, d_wp, d_pp, d_tt = terms
    # phi = th . (e_y, -e_x), t = th . e
    return (d_ww + 0.0 * ex, d_wp * ey, -d_wp * ex,
            d_pp * ey * ey + d_tt * ex * ex,
            (d_tt - d_pp) * ex * ey,
            d_pp * ex * ex + d_tt * ey * ey)


def leg_compliances(geom, c1, terms, mirrored=True, joints=None):
    """((P_1, D_1), (P_2, D_2)): each leg's compliance at C is P_i / E_p,i + D_i / E_d,i.

    ``geom`` the eight numbers of ``GEOMETRY``; ``c1`` the link's six entries (``ENTRIES``)
    at unit modulus in the link frame; ``terms`` ``DistalBeam.terms()``.  ``joints``
    (``JointStiffness.vertical_terms(l1)``): each leg the triple (P_i, D_i, J_i), J_i the
    joint springs' compliance at C (``model.joints.vertical_leg_compliance``)."""
    l2 = terms[0]
    w1x, w1y, w2x, w2y, u1x, u1y, u2x, u2y = geom
    legs = ((proximal_at_c(c1, w1x, w1y, u1x, u1y, l2, False), distal_at_c(terms, u1x, u1y)),
            (proximal_at_c(c1, w2x, w2y, u2x, u2y, l2, mirrored), distal_at_c(terms, u2x, u2y)))
    if joints is None:
        return legs
    return ((*legs[0], vertical_leg_compliance(joints, l2, w1x, w1y, u1x, u1y)),
            (*legs[1], vertical_leg_compliance(joints, l2, w2x, w2y, u2x, u2y)))


def combine(p, d, inv_ep, inv_ed):
    """The six entries of P / E_p + D / E_d (``inv_*``: 1 / modulus)."""
    return tuple(pk * inv_ep + dk * inv_ed for pk, dk in zip(p, d))


def leg_total(leg, inv_ep, inv_ed):
    """The six entries of a leg's compliance at C: ``combine`` of its (P, D), plus its
    joint springs' J where the leg carries them."""
    c = combine(leg[0], leg[1], inv_ep, inv_ed)
    if len(leg) > 2:
        c = tuple(ck + jk for ck, jk in zip(c, leg[2]))
    return c


def adjugate(m):
    """(adj(m) entries, det m) of a symmetric 3x3 given by its six entries."""
    a, b, c, d, e, f = m
    a00 = d * f - e * e
    a01 = c * e - b * f
    a02 = b * e - c * d
    return (a00, a01, a02, a * f - c * c, b * c - a * e, a * d - b * b), \
        a * a00 + b * a01 + c * a02


def inverse(m):
    adj, det = adjugate(m)
    return tuple(x / det for x in adj)


def leg_stiffness(leg, e_p, e_d):
    """K_leg = (P / E_p + D / E_d (+ J))^-1: the leg's 3x3 stiffness at C (six entries)."""
    return inverse(leg_total(leg, 1.0 / e_p, 1.0 / e_d))


def end_effector_stiffness(legs, moduli):
    """K_C = K_leg,1 + K_leg,2 (six entries)."""
    e_p1, e_p2, e_d1, e_d2 = moduli
    return tuple(a + b for a, b in zip(leg_stiffness(legs[0], e_p1, e_d1),
                                       leg_stiffness(legs[1], e_p2, e_d2)))


def compliance_ww(legs, moduli):
    """(K_C^-1)_ww: vertical compliance of C (m/N) for the four moduli.

    (C_1^-1 + C_2^-1)^-1 = C_1 (C_1 + C_2)^-1 C_2: one 3x3 inverse instead of three, and
    no difference of large numbers when one leg is much softer than the other."""
    e_p1, e_p2, e_d1, e_d2 = moduli
    c1 = leg_total(legs[0], 1.0 / e_p1, 1.0 / e_d1)
    c2 = leg_total(legs[1], 1.0 / e_p2, 1.0 / e_d2)
    adj, det = adjugate(tuple(a + b for a, b in zip(c1, c2)))
    return _form_ww(c1, adj, c2) / det


def _form_ww(x, a, y):
    """x[:, 0]^T A y[:, 0] for symmetric x, A, y given by their six entries."""
    return (x[0] * (a[0] * y[0] + a[1] * y[1] + a[2] * y[2])
            + x[1] * (a[1] * y[0] + a[3] * y[1] + a[4] * y[2])
            + x[2] * (a[2] * y[0] + a[4] * y[1] + a[5] * y[2]))


def deflection(geom, c1, terms, moduli, fz, mirrored=True, joints=None):
    """w_C (m, signed like F_z) for the vertical load ``fz`` (N) at C (``joints``:
    ``JointStiffness.vertical_terms(l1)`` or None)."""
    return fz * compliance_ww(leg_compliances(geom, c1, terms, mirrored, joints), moduli)


# --------------------------------------------------------------------------
# NumPy: many configurations x many sampled robots (Monte Carlo)
# --------------------------------------------------------------------------

def _grid_legs(geom, c1, terms, mirrored, joints=None):
    geom = [np.asarray(g, float).ravel() for g in geom]
    return leg_compliances(geom, tuple(float(x) for x in np.ravel(c1)),
                           tuple(float(x) for x in terms), mirrored, joints)


#: numbers per array in one block of samples.  Measured for 50 000 robots x 451
#: configurations on this 2-core machine (1 MB L2): 0.80 s at 2^13, 0.71 s at 2^14,
#: 0.68 s at 1.5 x 2^14, 3.4 s at 2^15 (the block's temporaries no longer stay in
#: cache); the default keeps a factor 2 from that cliff.
BLOCK = 2 ** 14


def _sample_coefficients(legs):
    """(4, 9, n): the entries that ``compliance_ww`` reads, as linear forms in the inverse
    moduli (1/E_p1, 1/E_p2, 1/E_d1, 1/E_d2): C_1[:, 0], C_2[:, 0] and the (th, th) block
    of C_1 + C_2 (its first column is the sum of the first two).  Legs with joint springs
    give (5, 9, n): the fifth form is the springs' constant share (its factor 1)."""
    (p1, d1), (p2, d2) = (leg[:2] for leg in legs)
    n = p1[0].size
    springs = len(legs[0]) > 2
    coef = np.zeros((5 if springs else 4, 9, n))
    for k in range(3):
        coef[0, k], coef[2, k] = p1[k], d1[k]
        coef[1, 3 + k], coef[3, 3 + k] = p2[k], d2[k]
        coef[0, 6 + k], coef[1, 6 + k] = p1[3 + k], p2[3 + k]
        coef[2, 6 + k], coef[3, 6 + k] = d1[3 + k], d2[3 + k]
    if springs:
        j1, j2 = legs[0][2], legs[1][2]
        for k in range(3):
            coef[4, k], coef[4, 3 + k] = j1[k], j2[k]
            coef[4, 6 + k] = j1[3 + k] + j2[3 + k]
    return coef


def _block_compliance(coef, inv_e, out):
    """(K_C^-1)_ww into ``out`` (s, n) for a block of samples ``inv_e`` (s, 4).

    The linear part is one matrix product (the moduli enter only through it); what
    follows is ``compliance_ww``'s adjugate and product, on arrays of one block so that
    they stay in cache."""
    n = coef.shape[2]
    t = (inv_e @ coef.reshape(coef.shape[0], 9 * n)).reshape(-1, 9, n)
    x = [t[:, k] for k in range(3)]
    y = [t[:, 3 + k] for k in range(3)]
    s = [x[k] + y[k] for k in range(3)] + [t[:, 6 + k] for k in range(3)]
    adj, det = adjugate(s)
    np.divide(_form_ww(x, adj, y), det, out=out)
    return out


def compliance_samples(geom, c1, terms, moduli, mirrored=True, block=BLOCK, reduce=None,
                       joints=None):
    """(K_C^-1)_ww for every sampled robot (rows) at every configuration (columns).

    ``moduli`` (4, s): the four moduli of s robots.  ``reduce``: None returns (s, n);
    ``"max"`` returns the per-robot maximum over the configurations (s,), without
    holding the (s, n) array.  The samples are taken in blocks of about ``block``
    numbers per array (a loop over blocks, not samples; see ``BLOCK``).  ``joints``:
    ``JointStiffness.vertical_terms(l1)`` or None (ideal joints)."""
    if reduce not in (None, "max"):
        raise ValueError(f"reduce: None or 'max', got {reduce!r}")
    coef = _sample_coefficients(_grid_legs(geom, c1, terms, mirrored, joints))
    n = coef.shape[2]
    inv = 1.0 / np.asarray(moduli, float).reshape(4, -1).T        # (s, 4)
    if joints is not None:     # the springs' share: a fifth factor, 1 for every robot
        inv = np.hstack([inv, np.ones((inv.shape[0], 1))])
    s = inv.shape[0]
    rows = max(1, block // max(n, 1))
    full = np.empty((s, n)) if reduce is None else None
    worst = np.empty(s) if reduce == "max" else None
    tmp = np.empty((rows, n))
    # one BLAS thread: the (rows x 4) by (4 x 9n) products are too small to share, and
    # OpenBLAS's spinning workers made blocks 3-10 x slower beside other jobs
    with blas_threads(1):
        for s0 in range(0, s, rows):
            s1 = min(s, s0 + rows)
            out = full[s0:s1] if full is not None else tmp[:s1 - s0]
            _block_compliance(coef, inv[s0:s1], out)
            if worst is not None:
                worst[s0:s1] = out.max(axis=1)
    return full if reduce is None else worst


def worst_deflection(geom, c1, terms, moduli, fz, mirrored=True, block=BLOCK, joints=None):
    """Worst |w_C| over the configurations, per sampled robot (s,)."""
    return abs(fz) * compliance_samples(geom, c1, terms, moduli, mirrored, block, "max",
                                        joints)


# --------------------------------------------------------------------------
# Taylor moments (paper eqs. 8-9) and the constraint rows
# --------------------------------------------------------------------------

def _moments_function(e_mean, e_std, mirrored, joints=None):
    c = ca.SX.sym("c", 6)
    g = ca.SX.sym("geom", 8)
    d = ca.SX.sym("d", 5)
    fz = ca.SX.sym("fz")
    e = ca.SX.sym("E", 4)
    legs = leg_compliances([g[i] for i in range(8)], [c[i] for i in range(6)],
                           [d[i] for i in range(5)], mirrored, joints)
    w = ca.fabs(fz) * compliance_ww(legs, [e[i] for i in range(4)])   # |w_C|, smooth in E
    # independent normal moduli: sigma_ij = s^2 d_ij, sigma_ijk = 0,
    # sigma_ijkl - sigma_ij sigma_kl = s^4 (d_ik d_jl + d_il d_jk)
    s2 = e_std ** 2
    grad = ca.gradient(w, e)
    hess = ca.hessian(w, e)[0]
    mean = w + 0.5 * s2 * ca.trace(hess)
    std = ca.sqrt(s2 * ca.sumsqr(grad) + 0.5 * s2 * s2 * ca.sumsqr(hess))
    at_mean = ca.DM.ones(4) * e_mean
    mean, std = ca.substitute([mean, std], [e], [at_mean])
    moments = ca.Function("vertical_moments", [c, g, d, fz], [ca.cse(mean), ca.cse(std)],
                          ["c", "geom", "d", "fz"], ["mean_abs_w", "std_abs_w"])
    defl = ca.Function("vertical_deflection", [c, g, d, e, fz],
                       [fz * compliance_ww(legs, [e[i] for i in range(4)])],
                       ["c", "geom", "d", "E", "fz"], ["w"])
    return moments, defl


class VerticalReliabilityModel:
    """E|w_C| and sigma|w_C| by the second-order expansion in the four moduli at their mean.

    ``moments(c, geom, d, fz)``: CasADi Function of one configuration (c: the link's six
    entries, geom: ``GEOMETRY``, d: ``DistalBeam.terms()``); derivatives in the moduli
    are exact (symbolic).  ``mirrored`` and the joint springs (``joints``:
    ``JointStiffness.vertical_terms(l1)`` or None) are part of the model.
    """

    def __init__(self, e_mean, e_std, mirrored=True, joints=None):
        self.e_mean, self.e_std, self.mirrored = e_mean, e_std, mirrored
        self.joints = None if joints is None else tuple(float(v) for v in joints)
        self.moments, self.deflection = _moments_function(e_mean, e_std, mirrored,
                                                          self.joints)

    def evaluate(self, c1, geom, terms, fz):
        """NumPy: (mean, std) of |w_C| at many configurations (geom: (8, n))."""
        geom = np.asarray(geom, float).reshape(8, -1)
        n = geom.shape[1]
        m, s = self.moments.map(n)(np.asarray(c1, float).reshape(6, 1), geom,
                                   np.asarray(terms, float).reshape(5, 1), float(fz))
        return np.asarray(m).ravel(), np.asarray(s).ravel()

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k not in ("moments", "deflection")}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.joints = state.get("joints")
        self.moments, self.deflection = _moments_function(self.e_mean, self.e_std,
                                                          self.mirrored, self.joints)


@dataclass
class VerticalRobot:
    """The vertical requirement u_d = E|w_C| + k sigma|w_C| <= u_max over the workspace,
    as a function of the proximal link's six compliance numbers (unit modulus)."""

    l0: float
    l1: float
    l2: float
    beam: DistalBeam
    fz: float
    u_max: float
    reliability: VerticalReliabilityModel
    working_mode: tuple
    mirrored: bool
    #: the joint and drive springs (``model.joints``); None: ideal joints
    joints: JointStiffness | None = None

    @classmethod
    def of(cls, lengths, distal, e_mean, e_std, mode_signs, mirrored, fz, u_max,
           shear_ratio=DEFAULT_SHEAR_RATIO, shear_factor=None, joints=None):
        """The five-bar out of its plane: the legs' ``DistalLink``, the moduli's mean and
        standard deviation (Pa), the working mode's signs and the mirroring, the vertical
        load ``fz`` (N) and limit ``u_max`` (m), the legs' G / E ``shear_ratio``, and the
        joint springs (a ``JointStiffness``; None: ideal joints).  A spec's robot:
        ``topology.inputs.TopologyInputs.vertical_robot``."""
        beam = DistalBeam(lengths.l2, distal, shear_ratio, shear_factor)
        terms = None if joints is None else joints.vertical_terms(lengths.l1)
        return cls(lengths.l0, lengths.l1, lengths.l2, beam, float(fz), float(u_max),
                   VerticalReliabilityModel(e_mean, e_std, mirrored, terms),
                   tuple(mode_signs), bool(mirrored), joints)

    def __post_init__(self):
        if getattr(self.reliability, "joints", None) != self.joint_terms:
            raise ValueError("VerticalRobot: its reliability model was built for other joint "
                             "springs (VerticalRobot.of builds both)")

    @property
    def joint_terms(self):
        """``JointStiffness.vertical_terms(l1)``, or None for ideal joints."""
        return None if self.joints is None else self.joints.vertical_terms(self.l1)

    def geometry_at(self, x, y):
        """(8, n) ``GEOMETRY`` at the end-effector positions (x, y)."""
        p = _posture(np.asarray(x, float).ravel(), np.asarray(y, float).ravel(),
                     self.l0, self.l1, self.l2, self.working_mode)
        if np.any(p.reach1 <= 0) or np.any(p.reach2 <= 0):
            raise ValueError("vertical: a configuration is out of reach of the legs")
        return np.vstack(geometry(p))

    @property
    def terms(self):
        return self.beam.terms()

    def deflection_grid(self, c1, geom, moduli=None):
        """w_C (m) at every configuration (moduli None: all at their mean); moduli of shape
        (4, s, 1) broadcast to (s, n)."""
        e = (self.reliability.e_mean,) * 4 if moduli is None else moduli
        if self.joints is None:
            return deflection(np.asarray(geom, float), c1, self.terms, e, self.fz,
                              self.mirrored)
        return deflection(np.asarray(geom, float), c1, self.terms, e, self.fz, self.mirrored,
                          self.joint_terms)

    def ud_grid(self, c1, geom, k):
        mean, std = self.reliability.evaluate(c1, geom, self.terms, self.fz)
        return mean + k * std

    def u_limit(self, margin):
        return self.u_max * (1.0 - margin)

    def row_function(self, k, margin):
        """CasADi (c (6), geom (8), fz) -> (g, dg/dc (1 x 6)) of one configuration:
        g = (u_d^2 - u_lim^2) / u_lim^2, u_d = E|w| + k sigma|w|."""
        cache = self.__dict__.setdefault("_row_functions", {})
        key = (float(k), float(margin))
        if key not in cache:
            c, g, fz = ca.SX.sym("c", 6), ca.SX.sym("geom", 8), ca.SX.sym("fz")
            u_lim = self.u_limit(margin)
            mean, std = self.reliability.moments(c, g, ca.DM(self.terms), fz)
            ud = mean + k * std
            row = ca.cse((ud ** 2 - u_lim ** 2) / u_lim ** 2)
            cache[key] = ca.Function("g_vertical_row", [c, g, fz],
                                     [row, ca.cse(ca.jacobian(row, c))],
                                     ["c", "geom", "fz"], ["g", "dg_dc"])
        return cache[key]

    def constraint_function(self, geom, critical, k, margin):
        """c (6) -> (g (m,), dg/dc (m, 6)) at the configurations ``critical`` (column
        indices of ``geom``), NumPy in and out: one row function mapped over them."""
        cols = np.asarray(list(critical), int)
        m = cols.size
        sub = np.asarray(geom, float).reshape(8, -1)[:, cols]
        rows = self.row_function(k, margin).map(max(m, 1))

        def evaluate(c):
            if m == 0:
                return np.zeros(0), np.zeros((0, 6))
            g, dg = rows(np.asarray(c, float).reshape(6, 1), sub, self.fz)
            return np.asarray(g).ravel(), np.asarray(dg).reshape(m, 6)

        return evaluate

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_row_functions", None)
        return state
