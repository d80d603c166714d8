"""The design model of a proximal link: densities -> filter -> projection -> SIMP -> FE.

Flow (docs/MODEL.md sections 7, 10 and 12): design densities x (one per non-passive
element, or per cell of c x c of them: ``use_design_cells``, section 10.0.1) -> ``embed``
(each element its cell's value, passive ring elements fixed at 1) -> cone
density filter H -> three smooth Heaviside projections of the one filtered
field (the robust formulation of Wang, Lazarov & Sigmund 2011): the *eroded*
design (threshold eta_e > 1/2, the thinnest part the workshop can make), the
*blueprint* (1/2, the part that is cut) and the *dilated* design (eta_d < 1/2,
the heaviest part).  SIMP weights of the eroded design -> the condensed link
FE (``fe.link``) -> compliance at B (3 x 3 at unit modulus) with its exact
sensitivities; the inertia about A of the dilated design is the objective.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import SpecError
from .fe.grid_filter import FilterOperator
from ..model.material import isotropic_section
from .fe.link import link_model
from .fe.mesh import LinkDomain
from .fe.plate import plate_link_model


def project(rho_tilde, eta, beta):
    """Smooth Heaviside projection and its derivative (Wang, Lazarov & Sigmund 2011, eq. 4).

    P = (tanh(beta eta) + tanh(beta (x - eta))) / (tanh(beta eta) + tanh(beta (1 - eta)));
    P(0) = 0, P(1) = 1, P -> step at eta as beta -> inf, P -> x as beta -> 0.
    """
    if beta <= 0:
        return rho_tilde.copy(), np.ones_like(rho_tilde)
    a, b = np.tanh(beta * eta), np.tanh(beta * (1.0 - eta))
    t = np.tanh(beta * (rho_tilde - eta))
    return (a + t) / (a + b), beta * (1.0 - t * t) / (a + b)


@dataclass(frozen=True)
class LengthScale:
    """Filter radius and the three projection thresholds, derived from the
    minimum solid member and minimum hole of the blueprint (docs/MODEL.md section 12)."""

    radius_m: float
    eta_eroded: float
    eta_blueprint: float
    eta_dilated: float
    min_member_m: float
    min_hole_m: float

    @classmethod
    def of(cls, link, topology):
        """The length scale of a ``[link]`` table's feature sizes on ``[topology]``'s mesh."""
        return length_scale(link.min_member_m, link.min_hole_m, topology.element_size_m,
                            topology.robust_eta_offset)


#: (eta, b / R): the narrowest solid bar of the blueprint (threshold 1/2) whose
#: eroded image (threshold eta) still exists, over the radius R of the 2D cone
#: filter; by symmetry the narrowest hole for the dilated threshold 1 - eta.
#: Computed on a fine 2D grid for a straight bar (docs/MODEL.md section 12); the
#: 1D closed form of Qian & Sigmund (2013) is 2 sqrt(eta - 1/2) for eta <= 3/4.
WIDTH_PER_RADIUS = (
    (0.51, 0.1951), (0.52, 0.2753), (0.53, 0.3364), (0.54, 0.3876), (0.55, 0.4324),
    (0.56, 0.4727), (0.57, 0.5095), (0.58, 0.5435), (0.59, 0.5754), (0.60, 0.6053),
    (0.61, 0.6337), (0.62, 0.6607), (0.63, 0.6865), (0.64, 0.7113), (0.65, 0.7352),
    (0.66, 0.7583), (0.67, 0.7806), (0.68, 0.8023), (0.69, 0.8235), (0.70, 0.8441),
    (0.71, 0.8644), (0.72, 0.8843), (0.73, 0.9039), (0.74, 0.9233), (0.75, 0.9425),
    (0.76, 0.9617), (0.77, 0.9809), (0.78, 1.0003), (0.79, 1.0200), (0.80, 1.0403),
    (0.81, 1.0611), (0.82, 1.0825), (0.83, 1.1045), (0.84, 1.1273), (0.85, 1.1508),
    (0.86, 1.1753), (0.87, 1.2006), (0.88, 1.2271), (0.89, 1.2549), (0.90, 1.2840),
    (0.91, 1.3149), (0.92, 1.3477), (0.93, 1.3830), (0.94, 1.4212), (0.95, 1.4632),
)


def blueprint_width_per_radius(eta):
    """b / R at the eroded threshold eta (or 1 - the dilated one), 2D cone filter."""
    e, b = np.array(WIDTH_PER_RADIUS).T
    if not e[0] <= eta <= e[-1]:
        raise ValueError(f"threshold {eta} outside the tabulated {e[0]}..{e[-1]}")
    return float(np.interp(eta, e, b))


def threshold_for_width(width_per_radius):
    """The eroded threshold eta whose minimum blueprint width is this b / R."""
    e, b = np.array(WIDTH_PER_RADIUS).T
    if not b[0] <= width_per_radius <= b[-1]:
        raise ValueError(f"b / R = {width_per_radius:.3f} outside {b[0]}..{b[-1]}")
    return float(np.interp(width_per_radius, b, e))


def threshold_for_erosion(distance, radius):
    """The threshold whose level set of a filtered straight edge lies ``distance`` inside the
    0.5 level set, for the 2D cone filter of ``radius`` (w = max(0, R - r)): the filtered
    half-plane at signed distance d from its edge is 1/2 + int_0^d p(s) ds / V, p(s) the
    cone's section at s, int_{-sqrt(R^2 - s^2)}^{+} (R - sqrt(s^2 + y^2)) dy, and
    V = pi R^3 / 3 its volume (for small d: 1/2 + 3 d / (pi R))."""
    from scipy.integrate import quad

    if not 0.0 <= distance < radius:
        raise ValueError(f"erosion distance {distance} outside [0, filter radius {radius})")

    def section(x):
        a = np.sqrt(max(radius * radius - x * x, 0.0))
        return quad(lambda y: radius - np.hypot(x, y), -a, a)[0]

    return 0.5 + quad(section, 0.0, distance)[0] / (np.pi * radius ** 3 / 3.0)


def length_scale(min_member, min_hole, h, eta_offset=0.25):
    """Filter radius R and thresholds for the requested blueprint feature sizes.

    The larger request sets R = size / (b/R at 1/2 + offset); the smaller one
    then gets the threshold whose b / R matches it (docs/MODEL.md section 12).
    """
    radius = max(min_member, min_hole) / blueprint_width_per_radius(0.5 + eta_offset)
    if radius < 2.0 * h:
        raise SpecError(f"link.min_member_m / min_hole_m = {min_member:g} / {min_hole:g} m "
                        f"need a filter radius of {radius * 1e3:.2f} mm, below two elements "
                        f"({2e3 * h:.2f} mm): refine topology.element_size_m or ask for "
                        f"larger features")
    try:
        eta_e = threshold_for_width(min_member / radius)
        eta_d = 1.0 - threshold_for_width(min_hole / radius)
    except ValueError:
        raise SpecError(f"link.min_member_m / min_hole_m = {min_member:g} / {min_hole:g} m: "
                        f"the two sizes are too different for one filter radius (ratio at most "
                        f"{WIDTH_PER_RADIUS[-1][1] / WIDTH_PER_RADIUS[0][1]:.1f})") from None
    return LengthScale(radius, eta_e, 0.5, eta_d, min_member, min_hole)


#: coarse meshes resolve no feature below this many elements (filter radius 2.5 elements)
MIN_FEATURE_ELEMENTS = 2.5 * 0.9425


def beta_stages(t):
    """The projection sharpnesses solved: those of ``topology.beta_continuation`` with
    beta x element size <= ``topology.beta_element_limit_m`` (at least the first).

    Why (docs/MODEL.md section 10.0): the fewer elements a filter radius spans, the more
    one element's density moves the eroded design at a given beta; measured with IPOPT's
    full steps on the paper's lengths, a final beta of 128 converged at 1 mm (k = 2...5),
    diverged at 2 mm (a member of the eroded design broke within 1-15 iterations, max g /
    g_scale up to 1e7) and converged there with 64; at 4 mm 64 and 90 diverged and 32
    converged.  The default limit, 0.128 m, keeps 128 at 1 mm, 64 at 2 mm, 32 at 4 mm."""
    cap = t.beta_element_limit_m / t.element_size_m
    kept = tuple(b for b in t.beta_continuation if b <= cap * (1 + 1e-9))
    return kept or tuple(t.beta_continuation[:1])


def design_cell_elements(radius, h, radius_per_cell):
    """Elements along a design cell's side: the largest c with c h <= radius /
    ``radius_per_cell`` (at least 1; ``radius_per_cell`` = 0: 1, a variable per element).

    Used in the continuation stages (the final stage has one variable per element).  Why
    (docs/MODEL.md section 10.0.1): the filter smooths the design over its radius, so a
    design on cells of a third of it makes nearly the same filtered fields, while IPOPT's
    KKT system shrinks 4 times at 1 mm (R = 6.4 mm: 2 x 2 cells), and with it IPOPT's own
    work (MUMPS's analysis is quadratic in the variables beside the three dense rows);
    c = 1 wherever R < 2 ``radius_per_cell`` elements (by default from 2 mm)."""
    if radius_per_cell <= 0:
        return 1
    return max(1, int(np.floor(radius / (radius_per_cell * h) * (1 + 1e-9))))


class DesignCells:
    """Design variables on cells of c x c active elements (c = 1: one per element).

    ``active_values(x)``: each active element's value (its cell's); ``of_active(v)``: the
    cells' means of an active-element field (the inverse on the fields ``active_values``
    makes); ``to_design(g)``: a derivative in the active elements' densities as one in
    the cells' (the sum over each cell, the transpose of ``active_values``)."""

    def __init__(self, mesh, active, c):
        import scipy.sparse as sp

        self.c = int(c)
        iy, ix = (np.asarray(i)[active] for i in mesh.grid_index)
        key = (iy // self.c) * (mesh.nx // self.c + 1) + ix // self.c
        _, cell = np.unique(key, return_inverse=True)
        self.cell_of_active = cell.ravel()
        self.members = sp.csr_matrix((np.ones(active.size),
                                      (self.cell_of_active, np.arange(active.size))),
                                     shape=(int(self.cell_of_active.max()) + 1, active.size))
        self.sizes = np.asarray(self.members.sum(axis=1)).ravel()

    @property
    def n(self):
        return self.members.shape[0]

    def active_values(self, x):
        x = np.asarray(x, float)
        return x.copy() if self.c == 1 else x[self.cell_of_active]

    def of_active(self, values):
        values = np.asarray(values, float)
        return values.copy() if self.c == 1 else self.members @ values / self.sizes

    def to_design(self, g_active):
        return g_active if self.c == 1 else self.members @ g_active


@dataclass
class RobustDesigns:
    """The filtered field and its three projections at one design point."""

    rho_tilde: np.ndarray
    eroded: np.ndarray
    blueprint: np.ndarray
    dilated: np.ndarray
    d_eroded: np.ndarray      # dP/d rho_tilde of each projection
    d_dilated: np.ndarray
    d_blueprint: np.ndarray | None = None
    cut: np.ndarray | None = None          # the blueprint less the cut tolerance
    d_cut: np.ndarray | None = None


def section_of(material, thickness):
    """The link plate's ``SectionStiffness`` for the spec's material section: one isotropic
    board, or glued plies (``model.laminate``: beech, the spec's angles, ply thickness and
    plane), at the reference modulus E_mean_Pa (the mean of the random factor)."""
    if material.model == "isotropic":
        return isotropic_section(thickness, material.poisson, material.E_mean_Pa)
    from ..model.laminate import BEECH, Laminate

    stack = Laminate(BEECH, material.ply_angles_deg, material.ply_thickness_m,
                     material.ply_plane)
    if abs(stack.thickness - thickness) > 1e-9:
        raise SpecError(f"material.ply_angles_deg and ply_thickness_m make a "
                        f"{stack.thickness * 1e3:g} mm laminate, but link.thickness_m is "
                        f"{thickness * 1e3:g} mm: make them agree")
    try:
        return stack.section(material.E_mean_Pa)
    except ValueError as err:
        raise SpecError(f"material.ply_angles_deg: {err}") from None


#: the plate compliance's six unique entries (``model.vertical.ENTRIES``: ww, wx, wy, xx,
#: xy, yy), as indices into its 3 x 3
PLATE_ENTRIES = (np.array([0, 0, 0, 1, 1, 2]), np.array([0, 1, 2, 1, 2, 2]))


class LinkDesignModel:
    """Everything that maps design densities to the link's compliance and inertia.

    ``material``: the links' wood (a ``[material]`` table: moduli, Poisson's ratio,
    density, isotropic board or laminate); ``link``: the link as cut (a ``[link]`` table:
    outline, thickness, smallest features, the cutter's tolerance); ``topology``: the mesh
    and the design's settings (a ``[topology]`` table); ``l1``: the link's length (m)."""

    def __init__(self, material, link, topology, l1):
        t, m = topology, material
        self.material, self.link, self.topology = material, link, topology
        self.domain = LinkDomain(l1, link.width_m, link.hole_diameter_m, link.ring_width_m,
                                 link.thickness_m)
        self.length_scale = LengthScale.of(link, t)
        #: the projection the stiffness constraints hold for (docs/MODEL.md section 12):
        #: "cut" is the blueprint less ``link.cut_tolerance_m`` at every edge
        self.constraint_design = t.constraint_design
        self.eta_cut = threshold_for_erosion(link.cut_tolerance_m, self.length_scale.radius_m)
        t0 = time.perf_counter()
        self.poisson, self.linear_solver = m.poisson, t.linear_solver
        #: the plate's stiffness resultants at unit modulus scale (docs/MODEL.md section 17);
        #: the in-plane element takes its plane-stress matrix for a laminate (the isotropic
        #: board keeps the element of ``poisson``: the same matrix, not rounded anew)
        self.section = section_of(m, link.thickness_m)
        self.plane_stress = None if m.model == "isotropic" else self.section.plane_stress
        self.fe = link_model(self.domain, t.element_size_m, m.poisson, t.linear_solver,
                             self.plane_stress)
        self.mesh = self.fe.mesh
        n = self.mesh.n_elements
        self.passive = self.mesh.passive
        self.active = np.nonzero(~self.passive)[0]   # the non-passive elements
        # the design variables: one per active element, or on cells of c x c of them
        # (``use_design_cells``: the continuation stages, docs/MODEL.md section 10.0.1)
        self._design_cells = {}
        self.use_design_cells(1)
        # the cone filter of fe.link.density_filter as a grid convolution (FFT); passive
        # (solid ring) elements keep filtered density 1; P(1) = 1 in every projection
        self.filter = FilterOperator(self.mesh, self.length_scale.radius_m, t.filter_boundary,
                                     self.passive, self.active)
        self.build_s = time.perf_counter() - t0
        self.rho_min = t.rho_min
        el_mass = m.density_kg_m3 * link.thickness_m * t.element_size_m ** 2
        r2 = np.sum(self.mesh.centres ** 2, axis=1)  # squared distance to A at (0, 0)
        self.element_mass = np.full(n, el_mass)
        self.element_inertia = el_mass * (r2 + t.element_size_m ** 2 / 6.0)

    def continuation_cell_elements(self, radius_per_cell):
        """c of the continuation stages' c x c design cells on this mesh
        (``design_cell_elements`` with the model's filter radius)."""
        return design_cell_elements(self.length_scale.radius_m, self.mesh.h, radius_per_cell)

    def use_design_cells(self, c):
        """Make the design variables those of c x c cells (1: one per active element) for
        every method that takes x: ``n_design``, ``embed``, ``compliance``, ... ."""
        if c not in self._design_cells:
            self._design_cells[c] = DesignCells(self.mesh, self.active, c)
        self.design_cells = self._design_cells[c]
        return self.design_cells

    @property
    def n_design(self):
        return self.design_cells.n

    @property
    def n(self):
        return self.mesh.n_elements

    def embed(self, x):
        """The element field of the design variables x: each active element takes its
        cell's value, the passive (ring) elements 1."""
        rho = np.ones(self.n)
        rho[self.active] = self.design_cells.active_values(x)
        return rho

    def design_of(self, rho):
        """The design variables of an element field (each cell's mean)."""
        return self.design_cells.of_active(np.asarray(rho, float)[self.active])

    def to_design(self, g_active):
        """d/d(active element densities) (n_active,) or (n_active, k) -> d/dx."""
        return self.design_cells.to_design(g_active)

    def designs(self, x, beta):
        """The three projected designs of the design variables x (``embed``).

        The last one is kept: the constraints and the objective of one point need the
        same filtered field, which then costs one filter product, not two.
        """
        def compute():
            ls = self.length_scale
            rt = self.filter.forward(self.embed(x))
            eroded, d_e = project(rt, ls.eta_eroded, beta)
            blueprint, d_b = project(rt, ls.eta_blueprint, beta)
            dilated, d_d = project(rt, ls.eta_dilated, beta)
            cut, d_c = project(rt, self.eta_cut, beta)
            return RobustDesigns(rt, eroded, blueprint, dilated, d_e, d_d, d_b, cut, d_c)

        return self._kept("designs", (x, beta), compute)

    def _kept(self, name, point, compute):
        """``compute()`` at ``point`` = (x, parameters...), the last point kept per ``name``
        (on the design cells in use: the same x means other densities on others)."""
        key = (np.asarray(point[0], float).tobytes(), *map(float, point[1:]),
               self.design_cells.c)
        last = self.__dict__.setdefault("_last_points", {}).get(name)
        if last is None or last[0] != key:
            last = self._last_points[name] = (key, compute())
        return last[1]

    def simp_weights(self, rho_bar, p):
        return self.rho_min + (1.0 - self.rho_min) * np.clip(rho_bar, 0.0, 1.0) ** p

    def plate(self):
        """The plate model of the link on the optimisation mesh (built once, cached)."""
        return self.refined_plate(1)

    def compliance(self, x, p, beta, sensitivities=True, plate=False, design=None):
        """(cxx, cxy, cyy) of the constraint design (``topology.constraint_design``) at unit E
        and d/dx (3, n_design); with ``plate`` followed by the plate's six numbers
        (``PLATE_ENTRIES``: 9 and (9, n_design)), what the vertical requirement's rows read
        (one plate factorisation more); without sensitivities the whole in-plane 3 x 3
        compliance matrix instead of the derivatives.  ``design``: another projection than
        ``constraint_design`` ("eroded", "blueprint", "cut")."""
        design = design or self.constraint_design
        d = self.designs(x, beta)
        rho = getattr(d, design)
        d_rho = getattr(d, f"d_{design}")
        weights = self.simp_weights(rho, p)
        if not sensitivities:   # each model keeps its last factor: back-solves at most
            comp, _ = self.fe.analyse(weights, sensitivities=False)
            c = np.array([comp[0, 0], comp[0, 1], comp[1, 1]])
            if plate:
                cv, _ = self.plate().analyse(weights, sensitivities=False)
                c = np.concatenate([c, cv[PLATE_ENTRIES]])
            return c, None, comp

        def compute():
            c, dc_dw = self.fe.translational(weights)
            if plate:
                cv, dcv = self.plate().analyse(weights)
                c = np.concatenate([c, cv[PLATE_ENTRIES]])
                dc_dw = np.vstack([dc_dw, dcv[(slice(None),) + PLATE_ENTRIES].T])
            dw = p * (1.0 - self.rho_min) * np.clip(rho, 1e-12, 1.0) ** (p - 1.0)
            dc_drt = dc_dw * (dw * d_rho)
            return c, self.to_design(self.filter.adjoint_active(dc_drt.T)).T, None

        # the last point is kept: a solve's first stage starts where its q* was chosen
        return self._kept(f"compliance_{design}", (x, p, beta, plate), compute)

    def inertia(self, rho_bar):
        """zz1 (kg m^2) of a physical density field about the motor axis A."""
        return float(self.element_inertia @ rho_bar)

    def dilated_inertia(self, x, beta):
        """zz1 of the dilated design and its gradient in x (the objective)."""
        d = self.designs(x, beta)
        return self.inertia(d.dilated), self.to_design(
            self.filter.adjoint_active(self.element_inertia * d.d_dilated))

    def refined_fe(self, refine=2):
        """The same link condensed on a mesh ``refine`` times finer (built once, cached)."""
        cache = self.__dict__.setdefault("_refined", {})
        if refine not in cache:
            cache[refine] = link_model(self.domain, self.mesh.h / refine, self.poisson,
                                       self.linear_solver, self.plane_stress)
        return cache[refine]

    def refined_plate(self, refine=2):
        """The link's plate model (out of its plane) on the mesh of ``refined_fe(refine)``
        (built once, cached)."""
        cache = self.__dict__.setdefault("_refined_plate", {})
        if refine not in cache:
            cache[refine] = plate_link_model(self.domain, self.section, self.mesh.h / refine,
                                             self.linear_solver)
        return cache[refine]

    def solid_compliance(self, solid):
        """3 x 3 compliance at unit E of a 0/1 element field (void at rho_min)."""
        comp, _ = self.fe.analyse(self.simp_weights(solid, 1.0), sensitivities=False)
        return comp
