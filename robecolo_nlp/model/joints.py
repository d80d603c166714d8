"""Joint and drive compliance of the five-bar as built: optional linear springs in series.

The robot models (``model.stiffness`` in the plane, ``model.vertical`` out of it) treat the
joints as ideal: the motor shaft clamps the proximal link at A_i, the passive revolute
joints at B_i and C are rigid pins.  The prototype (paper Section 5.1) has direct-drive
servomotors (SIMOTICS S-1FL6) at A_i and angular-contact ball bearings on 20 mm shafts at
B_i and C; this module adds their elastic compliance as linear springs.

Springs (each ``math.inf``: absent)
-----------------------------------
At A_i (the drive)
    ``drive_torsion``  k_t (N m/rad) about z: motor shaft, its hub and the position loop;
    ``drive_tilt``     k_a (N m/rad) about any in-plane axis: the motor's bearings, its
                       flange and the chassis it is bolted to.
At B_i and at C (each a preloaded angular-contact pair)
    ``bearing_radial`` k_r (N/m), isotropic in the plane of motion;
    ``bearing_tilt``   k_b (N m/rad) about any in-plane axis.

At C each distal link is assumed to carry its own bearing pair on the end-effector's shaft
(the paper does not describe the end-effector joint), so each leg's force crosses one pair
at B_i and one at C.

In the plane (``leg_series``): a leg is a spring along u_i = unit(B_i -> C); the drive's
rotation q_i = tau_i / k_t with tau_i = l1 N_i cross(w_i, u_i) moves B_i by l1 q_i S w_i,
so the drive adds l1^2 cross(w_i, u_i)^2 / k_t to the leg's compliance along u_i (in the
link frame: l1^2 / k_t on c_yy, the translational image of the rotation compliance 1 / k_t
at A); each bearing adds 1 / k_r (the radial compliance adds to the joint's translational
compliance, seen along the leg's force).  The leg compliance becomes

    c_i = a_i / E_p,i + b / E_d,i + s_i,   s_i = l1^2 cross(w_i, u_i)^2 / k_t + 2 / k_r,

the springs' share not scaled by the wood's random moduli.

Out of the plane (``vertical_leg_compliance``): a tilt spring of compliance c at a point P,
seen at C through the rigid transport w_C = w_P + th_x (y_C - y_P) - th_y (x_C - x_P),
th_C = th_P, adds T diag(0, c, c) T^T on (w, th_x, th_y) at C, r = C - P:

    [[c |r|^2, c r_y, -c r_x], [c r_y, c, 0], [-c r_x, 0, c]];

with r = l1 w_i + l2 u_i at A_i (the drive tilt), r = l2 u_i at B_i, r = 0 at C.  The sum
J_i joins leg i's compliance at C: C_leg,i = P_i / E_p,i + D_i / E_d,i + J_i.  The in-plane
and out-of-plane springs do not couple (the joints' axes are along z).

Defaults and their sources (the spec's ``[joints]`` table carries the same numbers)
-------------------------------------------------------------------------------------
``bearing_radial`` = 1e8 N/m: the catalogue (NSK) formula for angular-contact ball bearings,
the normal approach of a ball delta_n = 0.00044 (Q^2 / D_w)^(1/3) mm (Q in N, D_w in mm),
linearised at the preload (``angular_contact_pair``).  For a 7004 C pair (20 mm bore,
assumed: 12 balls of 6.35 mm, pitch diameter 31 mm, contact angle 15 deg) at a light axial
preload of 15 N it gives 1.19e8 N/m; 1e8 rounds it down for the fits of the pair in the
wooden parts.  The working loads (the leg forces, 20-100 N under the 20 N loads) stiffen
the contacts (the Hertz law), so the preload's value is the soft end.
``bearing_tilt`` = 5e4 N m/rad: the same formula for the pair's two rows placed at the two
faces of the 49 mm link (rows 37 mm apart): 6.1e4 N m/rad, rounded down.  A pair mounted
back to back (rows 12 mm apart) would give 1.2e4 N m/rad: the mounting is not in the paper,
this is the least certain bearing number.
``drive_torsion`` = 2e4 N m/rad: the torsion of the motor's shaft end, G pi d^4 / (32 L),
for a 19 mm x 40 mm steel shaft (G = 80 GPa; the S-1FL6 of shaft height 65, assumed: the
paper does not give the motor size) is 2.6e4 N m/rad; with the link's hub 2e4.  The
position loop is assumed to hold the motor angle in the static test (integral action), so
that the servo adds no compliance of its own.
``drive_tilt`` = 5e4 N m/rad: assumed.  The motor's own bearings are stiffer (two deep-groove
bearings ~80 mm apart, ~1e5 N m/rad); what dominates is the flange on the acetylated pine
chassis, which the paper does not describe.

Everything is component-wise: NumPy arrays and CasADi symbols alike.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .backend import cross
from .stiffness import MOMENT_ROUTES, norm_moments

#: defaults (see the module docstring for their sources)
DRIVE_TORSION_NM_PER_RAD = 2e4
DRIVE_TILT_NM_PER_RAD = 5e4
BEARING_RADIAL_N_PER_M = 1e8
BEARING_TILT_NM_PER_RAD = 5e4

#: the bearing assumed at B_i and C: a 7004 C pair (20 mm shaft, paper Section 5.1)
BEARING_7004C = {"balls": 12, "ball_diameter_m": 0.00635, "pitch_diameter_m": 0.031,
                 "contact_angle_deg": 15.0, "preload_N": 15.0}

#: where each default comes from (written beside the numbers by ``compare-prototype``)
SOURCES = {
    "drive_torsion_Nm_per_rad": "motor shaft end in torsion, G pi d^4/(32 L), 19 x 40 mm steel "
                                "(2.6e4), with the link's hub: 2e4; position loop assumed to "
                                "hold the angle statically (motor size assumed)",
    "drive_tilt_Nm_per_rad": "assumed: the motor flange on the pine chassis (not described in "
                             "the paper); the motor's bearings alone ~1e5",
    "bearing_radial_N_per_m": "NSK formula delta_n = 0.00044 (Q^2/D_w)^(1/3) mm at a 15 N light "
                              "preload, 7004 C pair (12 x 6.35 mm balls, 15 deg): 1.19e8, "
                              "rounded down to 1e8",
    "bearing_tilt_Nm_per_rad": "the same pair, rows at the faces of the 49 mm link (37 mm "
                               "apart): 6.1e4, rounded down to 5e4 (rows 12 mm apart: 1.2e4)",
}


def angular_contact_pair(preload_N, balls, ball_diameter_m, pitch_diameter_m,
                         contact_angle_deg, row_spacing_m):
    """Linearised stiffness of a preloaded pair of angular-contact ball bearings.

    The catalogue (NSK) formula for the elastic approach of one ball along its contact
    normal, delta_n = 0.00044 (Q^2 / D_w)^(1/3) mm (Q the ball load in N, D_w in mm; inner
    and outer contacts of steel together), at the preload's ball load
    Q_0 = F_a0 / (Z sin alpha): each ball is a spring k_n = dQ/d delta_n = 1.5 Q_0 / delta_n
    along its contact line.  A radial displacement d of the shaft moves ball j (azimuth
    psi_j) by d cos(alpha) cos(psi_j) along its line, so a row carries k_n cos^2(alpha) Z / 2
    and the pair (two rows) k_r = Z k_n cos^2(alpha).  A tilt theta moves ball j by
    theta l cos(psi_j), l = (d_m / 2) sin(alpha) + (s / 2) cos(alpha) the lever of a back-to-
    back pair whose rows are s apart (contact lines diverging outwards), so
    k_tilt = Z k_n l^2; an axial displacement loads one row and unloads the other, both by
    d sin(alpha), so k_a = 2 Z k_n sin^2(alpha).  Returns a dict: radial_N_per_m,
    tilt_Nm_per_rad, axial_N_per_m, ball_load_N, ball_stiffness_N_per_m."""
    alpha = math.radians(contact_angle_deg)
    q0 = preload_N / (balls * math.sin(alpha))
    dw_mm = ball_diameter_m * 1e3
    delta_mm = 0.00044 * (q0 * q0 / dw_mm) ** (1.0 / 3.0)
    k_n = 1.5 * q0 / (delta_mm * 1e-3)                       # N/m along the contact line
    lever = 0.5 * pitch_diameter_m * math.sin(alpha) + 0.5 * row_spacing_m * math.cos(alpha)
    return {"radial_N_per_m": balls * k_n * math.cos(alpha) ** 2,
            "tilt_Nm_per_rad": balls * k_n * lever ** 2,
            "axial_N_per_m": 2.0 * balls * k_n * math.sin(alpha) ** 2,
            "ball_load_N": q0, "ball_stiffness_N_per_m": k_n}


def _compliance(k):
    """1 / k, and 0 for an absent (infinitely stiff) spring."""
    k = float(k)
    if not (k > 0.0):
        raise ValueError(f"a joint stiffness must be positive (math.inf: rigid), got {k!r}")
    return 0.0 if math.isinf(k) else 1.0 / k


@dataclass(frozen=True)
class JointStiffness:
    """The four springs of the module docstring (SI; ``math.inf``: that spring absent)."""

    drive_torsion: float = DRIVE_TORSION_NM_PER_RAD     # N m/rad about z at A_i
    drive_tilt: float = DRIVE_TILT_NM_PER_RAD           # N m/rad about in-plane axes at A_i
    bearing_radial: float = BEARING_RADIAL_N_PER_M      # N/m at B_i and at C (each leg)
    bearing_tilt: float = BEARING_TILT_NM_PER_RAD       # N m/rad at B_i and at C (each leg)

    def __post_init__(self):
        for name in ("drive_torsion", "drive_tilt", "bearing_radial", "bearing_tilt"):
            value = getattr(self, name)
            try:
                _compliance(value)
            except (TypeError, ValueError):
                raise ValueError(f"JointStiffness.{name} must be a positive number "
                                 f"(math.inf: rigid), got {value!r}") from None

    @classmethod
    def rigid(cls):
        """Every spring absent: the ideal joints of the robot models."""
        return cls(math.inf, math.inf, math.inf, math.inf)

    @classmethod
    def from_table(cls, table):
        """The springs of a spec's ``[joints]`` table (its ``enabled`` flag not read)."""
        return cls(float(table.drive_torsion_Nm_per_rad), float(table.drive_tilt_Nm_per_rad),
                   float(table.bearing_radial_N_per_m), float(table.bearing_tilt_Nm_per_rad))

    @classmethod
    def enabled_in(cls, table):
        """The springs of a ``[joints]`` table where it is enabled; None (ideal joints)
        where it is off."""
        return cls.from_table(table) if table.enabled else None

    def to_dict(self):
        """The spec's names and values (None: an absent spring)."""
        def v(x):
            return None if math.isinf(x) else float(x)
        return {"drive_torsion_Nm_per_rad": v(self.drive_torsion),
                "drive_tilt_Nm_per_rad": v(self.drive_tilt),
                "bearing_radial_N_per_m": v(self.bearing_radial),
                "bearing_tilt_Nm_per_rad": v(self.bearing_tilt)}

    # ------------------------------------------------------------------ in the plane
    @property
    def compliances(self):
        """(1/k_t, 1/k_a, 1/k_r, 1/k_b), 0 for an absent spring."""
        return tuple(_compliance(k) for k in (self.drive_torsion, self.drive_tilt,
                                              self.bearing_radial, self.bearing_tilt))

    def link_compliance_at_b(self, l1):
        """The drive torsion and the bearing at B_i seen as the proximal link's compliance at
        B (3 x 3 on (u_x, u_y, theta), link frame, m/N ...): the rotation compliance 1/k_t at
        A mapped to B by g = (0, l1, 1), plus 1/k_r on the translations."""
        c_t, _, c_r, _ = self.compliances
        g = np.array([0.0, l1, 1.0])
        return c_t * np.outer(g, g) + c_r * np.diag([1.0, 1.0, 0.0])

    def leg_series(self, p, l1):
        """(s_1, s_2) (m/N): each leg's series compliance along u_i from the springs, for the
        posture ``p`` (``model.kinematics.Posture``): l1^2 cross(w_i, u_i)^2 / k_t + 2 / k_r."""
        c_t, _, c_r, _ = self.compliances
        out = []
        for wx, wy, ux, uy in ((p.w1x, p.w1y, p.u1x, p.u1y), (p.w2x, p.w2y, p.u2x, p.u2y)):
            ly = cross(wx, wy, ux, uy)
            out.append(c_t * l1 * l1 * ly * ly + 2.0 * c_r + 0.0 * ly)
        return tuple(out)

    # ------------------------------------------------------------------ out of the plane
    def vertical_terms(self, l1):
        """(l1, c_A, c_B, c_C): what ``vertical_leg_compliance`` reads (tilt compliances,
        rad/(N m), at A_i, B_i and C)."""
        _, c_a, _, c_b = self.compliances
        return (float(l1), c_a, c_b, c_b)


def tilt_at_c(c, rx, ry):
    """The six entries (``model.vertical.ENTRIES``) at C of a tilt spring of compliance ``c``
    at a point P, r = C - P."""
    return (c * (rx * rx + ry * ry), c * ry, -c * rx, c + 0.0 * rx, 0.0 * rx, c + 0.0 * rx)


def vertical_leg_compliance(terms, l2, wx, wy, ex, ey):
    """J_i: the six entries at C of one leg's tilt springs (drive at A_i, bearings at B_i and
    at C), ``terms`` = ``JointStiffness.vertical_terms(l1)``, w_i and e = u_i unit vectors."""
    l1, c_a, c_b, c_c = terms
    ra = tilt_at_c(c_a, l1 * wx + l2 * ex, l1 * wy + l2 * ey)
    rb = tilt_at_c(c_b, l2 * ex, l2 * ey)
    return (ra[0] + rb[0], ra[1] + rb[1], ra[2] + rb[2],
            ra[3] + rb[3] + c_c, ra[4] + rb[4], ra[5] + rb[5] + c_c)


# --------------------------------------------------------------------------
# the in-plane robot with the springs: deflection and Taylor moments
# --------------------------------------------------------------------------

def deflection(p, a, b, s, moduli, force):
    """End-effector translation (u_x, u_y) for the force (f_x, f_y) at C, each leg of
    compliance a_i / E_p,i + b / E_d,i + s_i (``model.stiffness.deflection`` with the
    springs' series share s_i)."""
    e_p1, e_p2, e_d1, e_d2 = moduli
    k1 = 1.0 / (a[0] / e_p1 + b / e_d1 + s[0])
    k2 = 1.0 / (a[1] / e_p2 + b / e_d2 + s[1])
    kxx = k1 * p.u1x * p.u1x + k2 * p.u2x * p.u2x
    kxy = k1 * p.u1x * p.u1y + k2 * p.u2x * p.u2y
    kyy = k1 * p.u1y * p.u1y + k2 * p.u2y * p.u2y
    det = kxx * kyy - kxy * kxy
    fx, fy = force
    return (kyy * fx - kxy * fy) / det, (kxx * fy - kxy * fx) / det


def _moments_function(e_mean, e_std, route):
    """CasADi (a (2), b, u (4), f (2), s (2)) -> (E|u|, sigma|u|): the Taylor moments of
    ``model.stiffness`` (the same two routes) with the springs' share s_i in each leg."""
    a, b = ca.SX.sym("a", 2), ca.SX.sym("b")
    u, f = ca.SX.sym("u", 4), ca.SX.sym("f", 2)
    s, e = ca.SX.sym("s", 2), ca.SX.sym("E", 4)

    class _P:
        u1x, u1y, u2x, u2y = u[0], u[1], u[2], u[3]

    ux, uy = deflection(_P, [a[0], a[1]], b, [s[0], s[1]], [e[i] for i in range(4)],
                        [f[0], f[1]])
    s2 = e_std ** 2
    vec = ca.vertcat(ux, uy)
    e_norm, s_norm = norm_moments(vec, e, s2, route)
    at_mean = ca.DM.ones(4) * e_mean
    e_norm, s_norm = ca.substitute([e_norm, s_norm], [e], [at_mean])
    return ca.Function("moments_joints", [a, b, u, f, s], [e_norm, s_norm],
                       ["a", "b", "u", "f", "s"], ["mean_norm", "std_norm"])


class JointReliabilityModel:
    """``model.stiffness.ReliabilityModel`` with the springs' series share s_i in each leg:
    ``moments(a, b, u, f, s)`` and ``evaluate(a1, a2, b, units, force, s)``."""

    def __init__(self, e_mean, e_std, route="vector"):
        if route not in MOMENT_ROUTES:
            raise ValueError(f"moment route {route!r}: choose one of {MOMENT_ROUTES}")
        self.e_mean, self.e_std, self.route = e_mean, e_std, route
        self.moments = _moments_function(e_mean, e_std, route)

    def evaluate(self, a1, a2, b, units, force, s):
        """NumPy: mean and std of |u| at many configurations; s = (s_1, s_2) arrays."""
        a1 = np.atleast_1d(a1)
        n = a1.size
        m, sd = self.moments.map(n)(np.vstack([a1, np.atleast_1d(a2)]), b,
                                    np.asarray(units).reshape(4, n),
                                    np.asarray(force, float).reshape(2, 1),
                                    np.vstack([np.broadcast_to(s[0], (n,)),
                                               np.broadcast_to(s[1], (n,))]))
        return np.asarray(m).ravel(), np.asarray(sd).ravel()

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "moments"}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.moments = _moments_function(self.e_mean, self.e_std, self.route)
