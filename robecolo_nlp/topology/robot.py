"""The robot around the link: lengths, workspace grid, robot stiffness and u_d.

The topology problem sees the robot through the link's three compliance
numbers c = (cxx, cxy, cyy) at unit modulus: at every configuration the leg
terms a_i are linear in c (``model.stiffness.leg_geometry``), and u_d = E|u| +
k sigma|u| follows from the Taylor moments (``model.stiffness``).

Optional joint and drive springs (``model.joints``, ``RobotData.joints``; None: the ideal
joints) add a series compliance s_i to each leg that the wood's moduli do not scale; with
them off every number is the one of the ideal-joint model, computed by the same code.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import SolveError
from ..model.joints import JointReliabilityModel, JointStiffness
from ..model.joints import deflection as joint_deflection
from ..model.kinematics import posture
from ..model.stiffness import DistalLink, ReliabilityModel, deflection, leg_geometry
from ..model.vertical import VerticalRobot
from ..model.vertical import geometry as vertical_geometry


@dataclass
class Lengths:
    l0: float
    l1: float
    l2: float
    rectangle: dict          # x_min, x_max, y_min, y_max (m): the workspace to guarantee
    source: str = "paper"    # where the lengths came from (reported only)


@dataclass
class WorkspaceGrid:
    """Configurations at which u_d is evaluated (NumPy arrays, one per point)."""

    x: np.ndarray
    y: np.ndarray
    units: np.ndarray        # (4, n): u1x, u1y, u2x, u2y
    coef: np.ndarray         # (2, 3, n): a_i = coef[i] . (cxx, cxy, cyy)
    posture: object

    @classmethod
    def build(cls, lengths: Lengths, grid, working_mode, mirrored):
        r = lengths.rectangle
        gx, gy = np.meshgrid(np.linspace(r["x_min"], r["x_max"], grid[0]),
                             np.linspace(r["y_min"], r["y_max"], grid[1]))
        return cls.at(lengths, gx.ravel(), gy.ravel(), working_mode, mirrored)

    @classmethod
    def at(cls, lengths, x, y, working_mode, mirrored):
        x, y = np.asarray(x, float), np.asarray(y, float)
        p = posture(x, y, lengths.l0, lengths.l1, lengths.l2, working_mode)
        if np.any(p.reach1 <= 0) or np.any(p.reach2 <= 0):
            raise SolveError("topology: a workspace configuration is out of reach of the legs; "
                             "check the lengths and the rectangle")
        coef = np.stack([np.stack(leg_geometry(p, c, mirrored)) for c in np.eye(3)], axis=1)
        units = np.vstack([p.u1x, p.u1y, p.u2x, p.u2y])
        return cls(x, y, units, coef, p)

    @property
    def n(self):
        return self.x.size

    @cached_property
    def vertical_geometry(self):
        """(8, n): the numbers ``model.vertical.GEOMETRY`` of each configuration, from the
        grid's own posture."""
        return np.vstack(vertical_geometry(self.posture))

    def leg_terms(self, c1):
        """(a1, a2) arrays for link compliance entries c1 = (cxx, cxy, cyy)."""
        a = np.einsum("ikn,k->in", self.coef, np.asarray(c1, float))
        return a[0], a[1]


@dataclass
class RobotData:
    lengths: Lengths
    distal: DistalLink
    b: float                     # l2 / A_distal
    m2: float                    # distal link mass (kg)
    loads: tuple                 # ((fx, fy), ...)
    u_max: float
    reliability: ReliabilityModel
    working_mode: tuple
    mirrored: bool
    #: the vertical requirement (``model.vertical``): its rows follow the in-plane loads'
    #: (load index len(loads)) and read the plate's six numbers c[3:9]; None: in-plane only
    vertical: VerticalRobot | None = None
    #: joint and drive springs in series with the legs (``model.joints``); None: ideal joints
    joints: JointStiffness | None = None

    def joint_series(self, grid: WorkspaceGrid):
        """(s_1, s_2) (m/N) of the joint springs at the grid's configurations (None: ideal
        joints)."""
        if self.joints is None:
            return None
        return self.joints.leg_series(grid.posture, self.lengths.l1)

    @property
    def joint_reliability(self):
        """The Taylor moments with the springs' share (built once; None: ideal joints)."""
        if self.joints is None:
            return None
        if "_joint_reliability" not in self.__dict__:
            r = self.reliability
            self.__dict__["_joint_reliability"] = JointReliabilityModel(r.e_mean, r.e_std,
                                                                        r.route)
        return self.__dict__["_joint_reliability"]

    def nominal_deflection(self, grid: WorkspaceGrid, c1, force, moduli=None):
        """(u_x, u_y) (m) at the grid's configurations for the force (f_x, f_y) at C, every
        modulus at its mean (or ``moduli``, four numbers); c1 = (cxx, cxy, cyy) at unit E."""
        a = grid.leg_terms(np.asarray(c1, float)[:3])
        e = (self.reliability.e_mean,) * 4 if moduli is None else tuple(moduli)
        if self.joints is None:
            return deflection(grid.posture, a, self.b, e, force)
        return joint_deflection(grid.posture, a, self.b, self.joint_series(grid), e, force)

    @property
    def load_labels(self):
        """The rows of ``ud_grid``: f1, f2, ... (in-plane), then fz (vertical)."""
        return [f"f{i + 1}" for i in range(len(self.loads))] + \
            (["fz"] if self.vertical is not None else [])

    @property
    def limits(self):
        """u_max of each row of ``ud_grid`` (m)."""
        return np.array([self.u_max] * len(self.loads) +
                        ([self.vertical.u_max] if self.vertical is not None else []))

    def ud_grid(self, grid: WorkspaceGrid, c1, k):
        """u_d (m) for each load (rows: ``load_labels``) at each grid configuration
        (columns); c1 = (cxx, cxy, cyy) and, with the vertical requirement, the plate's six
        numbers after them."""
        a1, a2 = grid.leg_terms(np.asarray(c1, float)[:3])
        series = self.joint_series(grid)
        out = []
        for f in self.loads:
            if series is None:
                mean, std = self.reliability.evaluate(a1, a2, self.b, grid.units, f)
            else:
                mean, std = self.joint_reliability.evaluate(a1, a2, self.b, grid.units, f,
                                                            series)
            out.append(mean + k * std)
        if self.vertical is not None:
            out.append(self.vertical.ud_grid(np.asarray(c1, float)[3:9],
                                             grid.vertical_geometry, k))
        return np.array(out)

    def constraint_function(self, grid, critical, k, margin):
        """c -> (g (m,), dg/dc (m, n_c)) at every (config, load) of q*, NumPy in and out;
        c = (cxx, cxy, cyy) at unit E, and with the vertical requirement the plate's six
        numbers after them (its rows, load index len(loads), read only those).

        The paper's g = (u_d^2 - u_lim^2) / u_lim^2 with u_max tightened by the relative
        ``margin``, so that IPOPT's feasibility tolerance and the stopping rule cannot
        leave u_d above the true limit.  One CasADi row function of the leg terms a (2),
        mapped over q*, and the chain rule through a = coef . c (docs/MODEL.md section
        10.0.1)."""
        n_in = len(self.loads)
        n_c = 3 if self.vertical is None else 9
        rows_in = [r for r, (_, li) in enumerate(critical) if li < n_in]
        rows_v = [r for r, (_, li) in enumerate(critical) if li >= n_in]
        inplane = self._inplane_rows(grid, [critical[r] for r in rows_in], k, margin)
        vertical = None if not rows_v else self.vertical.constraint_function(
            grid.vertical_geometry, [critical[r][0] for r in rows_v], k, margin)
        m = len(critical)

        def evaluate(c):
            c = np.asarray(c, float).ravel()
            g, dg = np.zeros(m), np.zeros((m, n_c))
            if rows_in:
                g[rows_in], dg[rows_in, :3] = inplane(c[:3])
            if rows_v:
                g[rows_v], dg[rows_v, 3:] = vertical(c[3:9])
            return g, dg

        return evaluate

    def _inplane_rows(self, grid, critical, k, margin):
        cols = np.array([i for i, _ in critical], int)
        coef = grid.coef[:, :, cols]                                  # (2, 3, m)
        units = grid.units[:, cols]                                   # (4, m)
        forces = np.array([self.loads[li] for _, li in critical], float).T.reshape(2, -1)
        m = cols.size
        rows = self.row_function(k, margin).map(max(m, 1))
        series = self.joint_series(grid)
        extra = () if series is None else (np.vstack([series[0][cols], series[1][cols]]),)

        def evaluate(c):
            if m == 0:
                return np.zeros(0), np.zeros((0, 3))
            a = np.einsum("ikq,k->iq", coef, np.asarray(c, float).ravel())
            g, dg_da = rows(a, units, forces, *extra)
            dg_da = np.asarray(dg_da).reshape(m, 2)
            return (np.asarray(g).ravel(),
                    dg_da[:, :1] * coef[0].T + dg_da[:, 1:] * coef[1].T)

        return evaluate

    def u_limit(self, margin):
        """The limit the constraints hold u_d to: u_max tightened by the relative ``margin``
        (so that the solver's feasibility tolerance cannot leave u_d above u_max)."""
        return self.u_max * (1.0 - margin)

    def row_function(self, k, margin):
        """CasADi (a (2), u (4), f (2)) -> (g, dg/da (1 x 2)) of one configuration and
        load: g = (u_d^2 - u_lim^2) / u_lim^2, u_d = E|u| + k sigma|u| (Taylor moments),
        u_lim = ``u_limit(margin)``; built once per (k, margin), common subexpressions
        merged.  With joint springs a fourth input, s (2): the legs' series share."""
        cache = self.__dict__.setdefault("_row_functions", {})
        key = (float(k), float(margin))
        if key not in cache:
            a, u, f = ca.SX.sym("a", 2), ca.SX.sym("u", 4), ca.SX.sym("f", 2)
            u_lim = self.u_limit(margin)
            if self.joints is None:
                inputs, names = [a, u, f], ["a", "u", "f"]
                mean, std = self.reliability.moments(a, self.b, u, f)
            else:
                s = ca.SX.sym("s", 2)
                inputs, names = [a, u, f, s], ["a", "u", "f", "s"]
                mean, std = self.joint_reliability.moments(a, self.b, u, f, s)
            ud = mean + k * std
            g = ca.cse((ud ** 2 - u_lim ** 2) / u_lim ** 2)
            cache[key] = ca.Function("g_row", inputs, [g, ca.cse(ca.jacobian(g, a))],
                                     names, ["g", "dg_da"])
        return cache[key]

    def __getstate__(self):
        # the row functions (and the springs' moments) are rebuilt where they are needed
        # (process runners)
        state = dict(self.__dict__)
        state.pop("_row_functions", None)
        state.pop("_joint_reliability", None)
        return state
