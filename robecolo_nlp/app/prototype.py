"""``compare-prototype``: the paper's robot as built, against its measurements.

The robot: the paper's lengths (``spec.reference_design``, Table 2) and its k = 3 proximal
link, either a solve-topology result (``--design``) or solved here as ``solve-topology
--k 3`` does (the spec's topology problem, ideal joints as in the paper, at
``--element-size``).  The part (the 0.5 level set of the result's blueprint) is analysed
as ``topology.part`` does, from its outline on a mesh of half the element size, in the
plane (``fe.link``) and out of it (``fe.plate``), three ways:

- ``isotropic``: one board of E_mean_Pa and poisson, the design's thickness (the model the
  link was designed with);
- ``laminate``: the prototype's glued beech plies (``material.model = "laminate"``, the
  spec's ply angles, 7 x 7 mm = 49 mm; ``model.laminate``);
- ``laminate_joints``: the laminate with the drive and bearing springs of ``model.joints``
  (the spec's ``joints`` values, enabled or not; their defaults without the table);

and ``laminate_fitted``, the one model that reads the measurements: the laminate link
(ideal joints) with its compliance divided by a factor fitted to Table 4 (in its plane) and
one fitted to Table 5 (out of it) on the points ``FIT_POINTS`` only, the other points
reported as residuals.  The output's ``fit`` section gives beside it the same factors
fitted with the catalogue springs, and the drive's torsion and tilt fitted instead of the
factors on the laminate link (the springs can only add compliance).

At the five test points of Section 5.3 (``prototype_points``) each model gives the nominal
(every modulus at its mean) in-plane |u| under 20 N along x0 and along y0, and the vertical
|w| under 20 N along z0; the accuracy of the leg-observing controller (case B) is C4's error
model at the measured leg-edge noise (0.4 px, Section 5.2), with the Table 3 camera; it
does not depend on the links' stiffness, so every model carries the same numbers.  Case A
(the end-effector point at 0.025 px, the camera of Section 5.2) is reported beside it.
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..progress import info

#: the prototype's measurements, paper Section 5.3 (points A-E)
MEASURED = {
    "inplane_x_mm": [0.04, 0.16, 0.09, 0.16, 0.07],   # Table 4, 20 N along x0
    "inplane_y_mm": [0.03, 0.08, 0.09, 0.09, 0.12],   # Table 4, 20 N along y0
    "vertical_mm": [0.33, 0.40, 0.32, 0.40, 0.21],    # Table 5, 20 N along z0
    "accuracy_caseB_um": [273.0, 858.0, 76.0, 978.0, 398.0],   # Table 7, case B
}
#: Table 7 case A, and Table 6 (repeatability), for the report's context
MEASURED_ACCURACY_CASE_A_UM = [38.0, 27.0, 21.0, 22.0, 28.0]
MEASURED_REPEATABILITY_UM = {"case_A": [58.0, 49.0, 54.0, 40.0, 61.0],
                             "case_B": [480.0, 598.0, 167.0, 270.0, 456.0]}
#: the measured camera noise (Section 5.2, maxima over 20 s at 50 Hz)
MEASURED_NOISE_PX = {"leg_edges": 0.4, "end_effector_point": 0.025}
#: the camera pose of the case-A experiments (Section 5.2): xc, yc, zc, phi, theta, psi
CASE_A_CAMERA = (0.0, 0.35, 0.8, 0.0, math.pi, 0.0)
#: the loads of Tables 4 and 5 (N)
LOAD_N = 20.0
LETTERS = ("A", "B", "C", "D", "E")
QUANTITIES = ("inplane_x_mm", "inplane_y_mm", "vertical_mm", "accuracy_caseB_um")
MODEL_NAMES = ("isotropic", "laminate", "laminate_joints")
FITTED = "laminate_fitted"
#: the points the fitted springs are fitted on (a far corner and the centre); the others
#: (both near corners and the far corner's mirror image) are the residuals
FIT_POINTS = ("B", "E")
#: the part is re-analysed on a mesh this many times finer (as ``topology.part``)
REFINE = 2

POINT_MAPPING = (
    "A-D are the corners of the judged rectangle and E its centre: Section 5.3.1 measures "
    "'five points located at the extremities of the rectangular workspace and at the center' "
    "(points A-E of Fig. 4), E listed last.  Which corner is which is read from the "
    "measurements.  Table 7's case-B accuracy depends only on the geometry and the camera, "
    "not on stiffness: its B (858 um) and D (978 um) match C4's error at the far corners "
    "(y_max, about 850 um at 0.4 px) and its A (273) and C (76) lie below the near corners' "
    "(y_min); Tables 4 and 5 give B and D the same values (0.16 mm along x0, 0.40 mm along "
    "z0), as the robot's mirror symmetry x0 -> -x0 requires of mirror-image points.  So B, D "
    "are the far corners and A, C the near ones, the letters running column by column.  "
    "Left (x_min) before right is a choice: the mirror-symmetric model gives both points of a "
    "pair the same value, so no ratio depends on it.")


def prototype_points(rect):
    """The five test points of Section 5.3 on the rectangle ``rect`` (``POINT_MAPPING``)."""
    x0, x1, y0, y1 = rect["x_min"], rect["x_max"], rect["y_min"], rect["y_max"]
    where = [("A", x0, y0, "x_min, y_min: near corner, left"),
             ("B", x0, y1, "x_min, y_max: far corner, left"),
             ("C", x1, y0, "x_max, y_min: near corner, right"),
             ("D", x1, y1, "x_max, y_max: far corner, right"),
             ("E", 0.5 * (x0 + x1), 0.5 * (y0 + y1), "centre")]
    return [{"letter": k, "x_m": float(x), "y_m": float(y), "position": w}
            for k, x, y, w in where]


def _replaced(obj, **changes):
    """A copy of a spec section with ``changes`` (dataclass or pydantic model)."""
    if dataclasses.is_dataclass(obj):
        return dataclasses.replace(obj, **changes)
    if hasattr(obj, "model_copy"):
        return obj.model_copy(update=changes)
    raise TypeError(f"cannot copy a {type(obj).__name__} with changes")


# --------------------------------------------------------------------------
# the part
# --------------------------------------------------------------------------

@dataclass
class PartShape:
    """The k = 3 part: its outline (the 0.5 level set of the blueprint), its design mesh, where
    it came from."""

    domain: object               # topology.fe.mesh.LinkDomain (the design's thickness)
    element_size_m: float
    outline_mm: list             # closed polylines (mm)
    lengths: object              # topology.robot.Lengths: the paper's, the judged rectangle
    k: float | None
    source: str
    part: dict | None = None     # the result's own ``part`` section (its analysis)
    solve: dict | None = None    # how the part was solved here (None: read from --design)


def _ideal_joints(spec):
    """The spec with its joint springs off (the paper designed the links without them)."""
    js = getattr(spec, "joints", None)
    if js is None or not getattr(js, "enabled", False):
        return spec
    return _replaced(spec, joints=_replaced(js, enabled=False))


def solve_part(spec, element_size, solver, log=info):
    """Solve the k = 3 link for the paper's lengths (``solve-topology --k 3``)."""
    from ..solvers.config import load_solver_config
    from ..topology.inputs import TopologyInputs, with_element_size
    from ..topology.solve import solve_topology
    from ..topology.targets import KTarget
    from .inputs import topology_lengths
    from .validate import check_mesh_size

    s = _ideal_joints(spec)
    if element_size is not None:
        s = with_element_size(s, element_size)
    check_mesh_size(s, spec.reference_design.l1,
                    "--element-size" if element_size is not None else "topology.element_size_m")
    cfg = load_solver_config(solver)
    cfg.check_problem("topology")
    lengths = topology_lengths(s, "paper")
    model = TopologyInputs.of(s).link_model(lengths.l1)
    t0 = time.perf_counter()
    res = solve_topology(s, lengths, KTarget(3.0), cfg, model=model, log=log)
    wall = time.perf_counter() - t0
    return PartShape(model.domain, s.topology.element_size_m, res.outline_mm, lengths, 3.0, "solved (solve-topology --k 3)",
                     res.extra.get("part"),
                     {"element_size_m": s.topology.element_size_m, "wall_s": wall,
                      "solver_status": res.solver.get("status"),
                      "converged": bool(res.solver.get("converged")),
                      "part_satisfied": bool(res.extra["part"]["satisfied"]),
                      "zz1R_kgm2": res.zz1R_kgm2})


def load_part(spec, path):
    """The part of a solve-topology result (its JSON and the NPZ beside it), checked to be
    for the paper's lengths and on the mesh its ``link_domain`` and element size make."""
    from ..topology.fe.mesh import LinkDomain
    from ..topology.outline import outlines_mm
    from ..topology.result import TopologyResult

    path = Path(path)
    if not path.is_file():
        raise SpecError(f"--design: {path} is not a file (expected a solve-topology result)")
    try:
        res = TopologyResult.from_file(path)
    except SpecError as exc:
        raise SpecError(f"--design: {exc}") from None
    d = spec.reference_design
    ln = res.lengths
    if any(abs(a - b) > 1e-9 for a, b in ((ln.l0, d.l0), (ln.l1, d.l1), (ln.l2, d.l2))):
        raise SpecError(f"--design: {path} is for l = ({ln.l0:g}, {ln.l1:g}, {ln.l2:g}) m, not "
                        f"the paper's reference_design ({d.l0:g}, {d.l1:g}, {d.l2:g}) m")
    data = json.loads(path.read_text())
    npz = path.with_name(str(data.get("densities_file") or path.with_suffix(".npz").name))
    if not npz.is_file():
        raise SpecError(f"--design: {npz.name}, the densities beside {path.name}, is missing")
    try:
        with np.load(npz) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # a damaged archive
        raise SpecError(f"--design: {npz} cannot be read ({type(exc).__name__})") from None
    if "rho_physical" not in arrays:
        raise SpecError(f"--design: {npz.name} has no rho_physical (the blueprint)")
    dom, h = res.link_domain, res.mesh.get("element_size_m")
    try:
        domain = LinkDomain(ln.l1, float(dom["width_m"]), float(dom["hole_diameter_m"]),
                            float(dom["ring_width_m"]), float(dom["thickness_m"]))
        h = float(h)
    except (KeyError, TypeError, ValueError):
        raise SpecError(f"--design: {path} lacks link_domain (width_m, hole_diameter_m, "
                        f"ring_width_m, thickness_m) or element_size_m") from None
    mesh = domain.mesh(h)
    blueprint = np.asarray(arrays["rho_physical"], float)
    same = blueprint.shape == (mesh.n_elements,)
    if same and "grid_iy" in arrays:
        iy, ix = mesh.grid_index
        same = (np.array_equal(arrays["grid_iy"], iy) and np.array_equal(arrays["grid_ix"], ix))
    if not same:
        raise SpecError(f"--design: {npz.name}'s densities do not lie on the {h * 1e3:g} mm "
                        f"mesh of the result's link_domain")
    return PartShape(domain, h, outlines_mm(mesh, blueprint), res.lengths, res.k, str(path),
                     res.extra.get("part"))


# --------------------------------------------------------------------------
# the models
# --------------------------------------------------------------------------

def laminate_of(material):
    """The spec's laminate (``model.laminate.Laminate``: beech, its angles and plies)."""
    from ..model.laminate import BEECH, Laminate

    return Laminate(BEECH, material.ply_angles_deg, material.ply_thickness_m,
                    material.ply_plane)


def link_compliances(spec, shape: PartShape, material_model):
    """(c3 (3 x 3 in-plane compliance at B at unit modulus), c6 (the plate's six entries,
    ``model.vertical.ENTRIES``), thickness) of the part for ``material_model`` "isotropic"
    (the design's thickness) or "laminate" (the stack's thickness), analysed from the
    outline on the mesh ``REFINE`` times finer (``topology.part``, analysis (b))."""
    from ..topology.design import section_of
    from ..topology.fe.link import link_model
    from ..topology.fe.plate import plate_link_model
    from ..topology.outline import rasterise

    m, t = spec.material, spec.topology
    if material_model == "isotropic":
        material = _replaced(m, model="isotropic")
        thickness = shape.domain.thickness
    else:
        material = _replaced(m, model="laminate")
        thickness = laminate_of(m).thickness
    domain = dataclasses.replace(shape.domain, thickness=thickness)
    section = section_of(material, thickness)
    plane_stress = None if material_model == "isotropic" else section.plane_stress
    h = shape.element_size_m / REFINE
    fe = link_model(domain, h, m.poisson, t.linear_solver, plane_stress)
    solid = rasterise(shape.outline_mm, fe.mesh)
    weights = t.rho_min + (1.0 - t.rho_min) * solid
    c3, _ = fe.analyse(weights, sensitivities=False)
    plate = plate_link_model(domain, section, h, t.linear_solver)
    cv, _ = plate.analyse(weights, sensitivities=False)
    c6 = np.array([cv[0, 0], cv[0, 1], cv[0, 2], cv[1, 1], cv[1, 2], cv[2, 2]])
    return np.asarray(c3, float), c6, thickness


def predict(spec, lengths, points, c3, c6, joints):
    """Nominal in-plane |u| (mm) under 20 N along x0 and y0 and vertical |w| (mm) under
    20 N along z0 at the points, for link compliances c3, c6 (unit modulus) and the springs
    ``joints`` (a ``model.joints.JointStiffness`` or None)."""
    from ..topology.inputs import TopologyInputs
    from ..topology.robot import WorkspaceGrid

    xs = np.array([p["x_m"] for p in points])
    ys = np.array([p["y_m"] for p in points])
    problem = TopologyInputs.of(spec)
    robot = problem.robot_data(lengths, joints=joints)
    grid = WorkspaceGrid.at(lengths, xs, ys, robot.working_mode, robot.mirrored)
    c = (c3[0, 0], c3[0, 1], c3[1, 1])
    out = {}
    for key, force in (("inplane_x_mm", (LOAD_N, 0.0)), ("inplane_y_mm", (0.0, LOAD_N))):
        ux, uy = robot.nominal_deflection(grid, c, force)
        out[key] = (np.hypot(ux, uy) * 1e3).tolist()
    vr = problem.vertical_robot(lengths, fz=LOAD_N, joints=joints)
    w = vr.deflection_grid(c6, vr.geometry_at(xs, ys))
    out["vertical_mm"] = (np.abs(np.asarray(w, float)).ravel() * 1e3).tolist()
    return out


def accuracy(spec, points):
    """C4's error model at the measured noise: case B (leg lines, 0.4 px, the Table 3
    camera, ``spec.reference_design``) and case A (the end-effector point, 0.025 px, the
    camera of Section 5.2), in um at the points."""
    from ..lengths import constraints as cons
    from ..spec import Pose

    d = spec.reference_design
    xs = np.array([p["x_m"] for p in points])
    ys = np.array([p["y_m"] for p in points])
    params = _replaced(cons.ModelParameters.from_spec(spec),
                       noise_px=MEASURED_NOISE_PX["leg_edges"],
                       end_effector_noise_px=MEASURED_NOISE_PX["end_effector_point"])
    out = {}
    for case, pose in (("B", d.camera), ("A", Pose(*CASE_A_CAMERA))):
        p = _replaced(params, controller=case)
        with np.errstate(all="ignore"):
            err = cons.evaluate(p, (d.l0, d.l1, d.l2, pose), xs, ys)["error_m"]
        out[case] = (np.asarray(err, float) * 1e6).tolist()
    return out


def _ratios(model, measured):
    return {q: [float(m) / float(v) for m, v in zip(model[q], measured[q])]
            for q in QUANTITIES}


def _fit_log(cost, lo, hi):
    """The minimiser of ``cost`` over the exponent e in [lo, hi] (value 10^e), and whether
    it lies at a bound."""
    from scipy.optimize import minimize_scalar

    r = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-5})
    return 10.0 ** float(r.x), bool(min(abs(r.x - lo), abs(r.x - hi)) < 1e-2)


def _log_misfit(pred, keys, idx):
    return sum(math.log(pred[q][j] / MEASURED[q][i]) ** 2
               for q in keys for j, i in enumerate(idx))


IN_PLANE = ("inplane_x_mm", "inplane_y_mm")
OUT_OF_PLANE = ("vertical_mm",)


def fit_drive_springs(spec, lengths, points, c3, c6, joints, fit_letters=FIT_POINTS):
    """The drive's torsion fitted to Table 4 (both loads) and its tilt to Table 5 on the
    points ``fit_letters`` (least squares of log(model / measured), each over 1e2-1e9
    N m/rad), the bearings at ``joints``'.  Returns the record (values, at a bound?)."""
    idx = [LETTERS.index(k) for k in fit_letters]
    pts = [points[i] for i in idx]
    out = {}
    for name, keys in (("drive_torsion", IN_PLANE), ("drive_tilt", OUT_OF_PLANE)):
        value, at_bound = _fit_log(
            lambda e, n=name, k=keys: _log_misfit(
                predict(spec, lengths, pts, c3, c6, dataclasses.replace(joints, **{n: 10 ** e})),
                k, idx),
            2.0, 9.0)
        out[f"{name}_Nm_per_rad"] = value
        out[f"{name}_at_bound"] = at_bound
    return out


def fit_link_factor(spec, lengths, points, c3, c6, joints, fit_letters=FIT_POINTS):
    """The factor on the link's moduli (its compliance / factor) fitted to Table 4 (both
    loads: in the plane) and, separately, to Table 5 (out of it) on ``fit_letters``, with
    the springs ``joints``; each over 0.1-10.  Returns (in-plane factor, out-of-plane
    factor, record)."""
    idx = [LETTERS.index(k) for k in fit_letters]
    pts = [points[i] for i in idx]
    f_in, b_in = _fit_log(lambda e: _log_misfit(
        predict(spec, lengths, pts, c3 / 10 ** e, c6, joints), IN_PLANE, idx), -1.0, 1.0)
    f_out, b_out = _fit_log(lambda e: _log_misfit(
        predict(spec, lengths, pts, c3, c6 / 10 ** e, joints), OUT_OF_PLANE, idx), -1.0, 1.0)
    return f_in, f_out, {"link_modulus_factor_in_plane": f_in,
                         "link_modulus_factor_in_plane_at_bound": b_in,
                         "link_modulus_factor_out_of_plane": f_out,
                         "link_modulus_factor_out_of_plane_at_bound": b_out}


def compare(spec, shape: PartShape, log=info):
    """The report of ``compare-prototype`` (a JSON-ready dict)."""
    from ..model.joints import SOURCES, JointStiffness

    lengths = shape.lengths
    points = prototype_points(lengths.rectangle)
    acc = accuracy(spec, points)
    joints = JointStiffness.from_table(spec.joints)
    compliances = {}
    for material in ("isotropic", "laminate"):
        t0 = time.perf_counter()
        compliances[material] = link_compliances(spec, shape, material)
        log(f"  {material} link: analysed in {time.perf_counter() - t0:.1f} s "
            f"({compliances[material][2] * 1e3:g} mm plate)")
    models = {}
    for name, material, springs in (("isotropic", "isotropic", None),
                                    ("laminate", "laminate", None),
                                    ("laminate_joints", "laminate", joints)):
        c3, c6, _ = compliances[material]
        pred = predict(spec, lengths, points, c3, c6, springs)
        models[name] = {"material": material, "joints": springs is not None, **pred,
                        "accuracy_caseB_um": list(acc["B"])}
    c3, c6, _ = compliances["laminate"]
    # what the measurements say, fitted on FIT_POINTS only: the laminate link's stiffness
    # (the model FITTED, ideal joints), the same with the catalogue springs, and the drive
    # springs alone on the laminate link (they can only add compliance)
    f_in, f_out, fit = fit_link_factor(spec, lengths, points, c3, c6, None)
    pred = predict(spec, lengths, points, c3 / f_in, c6 / f_out, None)
    models[FITTED] = {"material": "laminate", "joints": False, **pred,
                      "accuracy_caseB_um": list(acc["B"])}
    fit.update(points=list(FIT_POINTS), objective="sum of log(model / measured)^2 on the "
               "fit points; in the plane: Table 4 (both loads), out of it: Table 5",
               fitted="the laminate link's compliance divided by a factor (one in its plane, "
                      "one out of it), ideal joints",
               with_catalogue_springs=fit_link_factor(spec, lengths, points, c3, c6,
                                                      joints)[2],
               drive_springs_alone=fit_drive_springs(spec, lengths, points, c3, c6, joints))
    ratios = {name: _ratios(m, MEASURED) for name, m in models.items()}
    held_out = [k for k in LETTERS if k not in FIT_POINTS]
    fit["residuals"] = {
        q: {k: ratios[FITTED][q][LETTERS.index(k)] for k in held_out}
        for q in ("inplane_x_mm", "inplane_y_mm", "vertical_mm")}
    fit["residuals_are"] = "model / measured at the points not fitted on"
    fit["on_fit_points"] = {
        q: {k: ratios[FITTED][q][LETTERS.index(k)] for k in FIT_POINTS}
        for q in ("inplane_x_mm", "inplane_y_mm", "vertical_mm")}
    lam = laminate_of(spec.material)
    ply = lam.ply
    iso_c3 = compliances["isotropic"][0]
    own = None
    if shape.part is not None:
        rec = shape.part["link_compliance"]
        mat = np.asarray(rec["matrix"], float) * float(rec["modulus_Pa"])
        own = float(np.max(np.abs(mat[:2, :2] - iso_c3[:2, :2])) / np.max(np.abs(mat[:2, :2])))
    report = {
        "problem": "compare-prototype",
        "measured": {q: list(MEASURED[q]) for q in QUANTITIES},
        "models": models,
        "ratios": ratios,
        "fit": {**fit, "model": FITTED,
                "note": f"{FITTED} is fitted to the measurements at {', '.join(FIT_POINTS)} "
                        "only (its residuals: the other points); drive_springs_alone: the "
                        "drive's torsion and tilt fitted instead, on the same points; every "
                        "other model uses no measurement"},
        "laminate": {
            "ply": {"E_L_Pa": ply.E_L, "E_R_Pa": ply.E_R, "E_T_Pa": ply.E_T,
                    "G_LR_Pa": ply.G_LR, "G_LT_Pa": ply.G_LT, "G_RT_Pa": ply.G_RT,
                    "nu_LR": ply.nu_LR, "nu_LT": ply.nu_LT, "nu_RT": ply.nu_RT},
            "plane": lam.plane, "angles_deg": list(lam.angles_deg),
            "ply_thickness_m": lam.ply_thickness,
            "A_Pa_m": lam.A().tolist(), "D_Pa_m3": lam.D().tolist()},
        "laminate_moduli": {"in_plane": lam.in_plane_moduli(),
                            "flexural": lam.flexural_moduli(),
                            "thickness_m": lam.thickness, "source": ply.source},
        "points": points,
        "point_mapping": POINT_MAPPING,
        "accuracy_caseA": {"measured_um": list(MEASURED_ACCURACY_CASE_A_UM),
                           "model_um": list(acc["A"]),
                           "noise_px": MEASURED_NOISE_PX["end_effector_point"],
                           "camera": dict(zip(("xc", "yc", "zc", "phi", "theta", "psi"),
                                              CASE_A_CAMERA))},
        "measured_repeatability_um": MEASURED_REPEATABILITY_UM,
        "noise_px": dict(MEASURED_NOISE_PX),
        "loads_N": LOAD_N,
        "joints": {"values": joints.to_dict(), "sources": SOURCES,
                   "enabled_in_spec": bool(spec.joints.enabled),
                   "assumption": "each leg's force crosses one bearing pair at B_i and one at "
                                 "C (each distal link on its own pair on the end-effector "
                                 "shaft); no axial (vertical) bearing compliance"},
        "design": {"source": shape.source, "k": shape.k,
                   "element_size_m": shape.element_size_m,
                   "analysis_element_size_m": shape.element_size_m / REFINE,
                   "design_thickness_m": shape.domain.thickness,
                   "lengths": {"l0": lengths.l0, "l1": lengths.l1, "l2": lengths.l2},
                   "rectangle": lengths.rectangle, "solve": shape.solve,
                   "isotropic_vs_own_part_analysis_rel": own},
        "link_compliance_unit": {
            material: {"inplane_matrix": c[0].tolist(), "plate_entries": c[1].tolist(),
                       "thickness_m": c[2]} for material, c in compliances.items()},
        "notes": [
            "in-plane and vertical values are nominal: every modulus at E_mean_Pa",
            "the case-B accuracy is C4's worst-case error bound at 0.4 px on the leg edges; "
            "it does not depend on the link model",
            "ratios are model / measured",
        ],
    }
    if shape.k != 3.0:
        report["notes"].append(f"the design is for k = {shape.k}, not the prototype's k = 3")
    return report


# --------------------------------------------------------------------------
# the figure
# --------------------------------------------------------------------------

def plot_comparison(report, path):
    """Four panels (in-plane x, in-plane y, vertical, case-B accuracy): measured and each
    model at the points A-E, grouped bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..files import save_figure

    titles = {"inplane_x_mm": "in-plane |u|, 20 N along x0 [mm]",
              "inplane_y_mm": "in-plane |u|, 20 N along y0 [mm]",
              "vertical_mm": "vertical |w|, 20 N along z0 [mm]",
              "accuracy_caseB_um": "accuracy, case B (0.4 px) [um]"}
    series = [("measured", report["measured"])] + list(report["models"].items())
    colours = ["black", "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    x = np.arange(len(LETTERS))
    width = 0.8 / len(series)
    for ax, q in zip(axes.ravel(), QUANTITIES):
        for j, (name, data) in enumerate(series):
            ax.bar(x - 0.4 + width * (j + 0.5), data[q], width, label=name,
                   color=colours[j % len(colours)])
        ax.set_xticks(x, LETTERS)
        ax.set_title(titles[q], fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fit = report.get("fit", {})
    fig.suptitle(f"RobEcolo prototype: measured (Tables 4, 5, 7) and models "
                 f"({fit.get('model', FITTED)} fitted on {', '.join(fit.get('points', []))}; "
                 f"nominal moduli)", fontsize=11)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


# --------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------

def add_arguments(sp):
    from ..solvers.config import DEFAULT_TOPOLOGY_SOLVER

    sp.add_argument("--design", default=None,
                    help="a solve-topology result for the paper's lengths (its NPZ beside it); "
                         "default: solve the k = 3 link here")
    sp.add_argument("--json", required=True, help="write the comparison here")
    sp.add_argument("--plot", default=None, help="write the four-panel figure (PNG) here")
    sp.add_argument("--element-size", default=None,
                    help="without --design: the solve's mesh size in m (default: spec, 1 mm)")
    sp.add_argument("--solver", default=DEFAULT_TOPOLOGY_SOLVER,
                    help="without --design: topology solver settings (default: %(default)s)")


def command(args, load_spec, log=info):
    """Run ``compare-prototype`` (``load_spec(args)``: the CLI's spec reader)."""
    from ..files import write_json
    from ..solvers.config import resolve_solver_path
    from . import validate

    if args.design is not None and args.element_size is not None:
        raise SpecError("--element-size: only without --design (a result has its own mesh)")
    h = None if args.element_size is None else validate.element_size(args.element_size)
    if args.plot:
        validate.check_plot("--plot", args.plot)
    inputs = [("--spec", args.spec)] if getattr(args, "spec", None) else []
    if args.design is not None:
        inputs += [("--design", args.design),
                   ("--design (densities)", str(Path(args.design).with_suffix(".npz")))]
    else:
        inputs.append(("--solver", str(resolve_solver_path(args.solver))))
    validate.check_outputs([("--json", args.json), ("--plot", args.plot)], inputs)
    spec = load_spec(args)
    t0 = time.perf_counter()
    if args.design is not None:
        shape = load_part(spec, args.design)
        log(f"part: {args.design} (k = {shape.k}, {shape.element_size_m * 1e3:g} mm mesh)"
            + ("" if shape.k == 3.0 else "; note: the prototype is the k = 3 design"))
    else:
        log("solving the k = 3 link for the paper's lengths (solve-topology --k 3)")
        shape = solve_part(spec, h, args.solver, log=lambda m: log("  " + m))
        log(f"  solved in {shape.solve['wall_s']:.1f} s ({shape.solve['solver_status']}); "
            f"part satisfied: {shape.solve['part_satisfied']}")
    report = compare(spec, shape, log=log)
    report["wall_s"] = time.perf_counter() - t0
    log("model / measured at A-E:")
    for name in report["models"]:
        r = report["ratios"][name]
        log(f"  {name:23s} " + "; ".join(
            f"{q.rsplit('_', 1)[0]} " + " ".join(f"{v:.2f}" for v in r[q])
            for q in QUANTITIES[:3]))
    log(f"  case-B accuracy (every model) " + " ".join(
        f"{v:.2f}" for v in report["ratios"]["isotropic"]["accuracy_caseB_um"]))
    f = report["fit"]
    d = f["drive_springs_alone"]
    w = f["with_catalogue_springs"]

    def bound(flag):
        return " (at its bound)" if flag else ""

    log(f"{FITTED}: fitted on {', '.join(f['points'])} (residuals on "
        f"{', '.join(k for k in LETTERS if k not in f['points'])}): the laminate link "
        f"{f['link_modulus_factor_in_plane']:.2f} x stiffer in its plane"
        f"{bound(f['link_modulus_factor_in_plane_at_bound'])}, "
        f"{f['link_modulus_factor_out_of_plane']:.2f} x out of it"
        f"{bound(f['link_modulus_factor_out_of_plane_at_bound'])}; with the catalogue "
        f"springs {w['link_modulus_factor_in_plane']:.2f}"
        f"{bound(w['link_modulus_factor_in_plane_at_bound'])} and "
        f"{w['link_modulus_factor_out_of_plane']:.2f}"
        f"{bound(w['link_modulus_factor_out_of_plane_at_bound'])}; the drive springs fitted "
        f"instead: torsion {d['drive_torsion_Nm_per_rad']:.3g}"
        f"{bound(d['drive_torsion_at_bound'])}, tilt {d['drive_tilt_Nm_per_rad']:.3g} N m/rad"
        f"{bound(d['drive_tilt_at_bound'])}")
    write_json(args.json, report)
    log(f"wrote {args.json}")
    if args.plot:
        plot_comparison(report, args.plot)
        log(f"wrote {args.plot}")
    return 0
