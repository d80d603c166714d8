"""The part: the 0.5 level set of the blueprint, and the part re-analysed.

The blueprint (the intermediate projected design) is contoured at 0.5 (``outline``: the
closed polylines in millimetres that the workshop cuts, written as DXF and SVG).  The part is then re-analysed twice with the same robot model and
reliability target:

(a) the 0/1 element field (blueprint >= 0.5) with the FE of the optimisation;
(b) the outline rasterised on a mesh of half the element size and analysed
    there, so that the verdict is not an artefact of the optimisation mesh.

Both must meet u_d <= u_max on the whole verification grid for both loads.
The thinnest member and the smallest hole are measured on the 0/1 image
(``features``).  The part's vertical sag under ``requirements.vertical_load_N`` is
computed on (b) with the plate model of the link (``fe.plate``) and the five-bar out of
its plane (``model.vertical``), and the section says which requirement sizes the part.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..model.vertical import ENTRIES
from .features import min_hole_width, min_member_width
from .outline import outlines_mm, part_elements, rasterise
from .result import compliance_record
from .robot import WorkspaceGrid

#: a requirement "binds" where the part uses at least this fraction of its limit
BINDING_UTILISATION = 0.9


def analyse_part(model, robot, blueprint, target, critical=None, grid=None, refine=2,
                 vertical_constraint=None):
    """The part of a blueprint, re-analysed (a) on the same mesh and (b) from its outline on a
    mesh ``refine`` times finer, for the reliability ``target`` (a k, or a ``targets``
    target), on the workspace ``grid`` (None: ``topology.verify_grid`` of the link model).
    ``robot``: the five-bar around the link with its vertical robot
    (``RobotData.vertical``: the sag is always reported); it is a requirement of the part
    with ``vertical_constraint`` (None: the link model's ``topology.vertical_constraint``;
    a solve passes its own).  Returns (``part`` section dict, 0/1 field, outline)."""
    from .targets import KTarget

    target = target if hasattr(target, "kind") else KTarget(target)
    if robot.vertical is None:
        raise ValueError("analyse_part: the robot needs its vertical model "
                         "(TopologyInputs.robot_data(lengths, vertical=True))")
    t, m, link = model.topology, model.material, model.link
    lengths, sag_robot = robot.lengths, robot.vertical
    vertical_constraint = bool(t.vertical_constraint if vertical_constraint is None
                               else vertical_constraint)
    if grid is None:
        grid = WorkspaceGrid.build(lengths, t.verify_grid, robot.working_mode, robot.mirrored)
    # a probability target counts a robot as failed if either requirement fails: its
    # verdict on the part reads the plate's compliance too
    both_requirements = bool(vertical_constraint and target.kind == "probability")
    if not both_requirements:
        robot = replace(robot, vertical=None)
    solid = part_elements(model, blueprint)
    lines = outlines_mm(model.mesh, blueprint)
    comp_a = model.solid_compliance(solid)
    fine_h = t.element_size_m / refine
    fine_fe = model.refined_fe(refine)
    solid_fine = rasterise(lines, fine_fe.mesh)
    comp_b, _ = fine_fe.analyse(model.simp_weights(solid_fine, 1.0), sensitivities=False)

    # the part's plate compliance on the refined mesh: its sag, and for a probability target
    # the vertical half of its verdict
    plate_b, _ = model.refined_plate(refine).analyse(model.simp_weights(solid_fine, 1.0),
                                                     sensitivities=False)
    verdicts = {}

    def worst(comp, plate_comp=None):
        c = [comp[0, 0], comp[0, 1], comp[1, 1]]
        if both_requirements:
            cp = plate_comp
            c += [cp[0, 0], cp[0, 1], cp[0, 2], cp[1, 1], cp[1, 2], cp[2, 2]]
        out = target.verify(robot, grid, c, critical)
        verdicts[len(verdicts)] = out
        return {key: value for key, value in out["max_ud_m"].items() if key != "fz"}

    plate_a = model.plate().analyse(model.simp_weights(solid, 1.0), sensitivities=False)[0] \
        if both_requirements else None
    ud_a, ud_b = worst(comp_a, plate_a), worst(comp_b, plate_b)
    h = t.element_size_m
    image = model.mesh.to_image(solid, fill=0.0)
    dmax = int(np.ceil(3 * max(link.min_member_m, link.min_hole_m) / h)) + 2
    member = min_member_width(image, dmax=dmax, border="void")
    # the outside of the link is what the router moves in: void, as the filter sees it
    # ("void"); with the normalised filter a void strip at the edge is measured as a slot
    hole = min_hole_width(image, dmax=dmax,
                          border="void" if t.filter_boundary == "void" else "solid")
    vertical = vertical_sag(sag_robot, plate_b, grid, target)
    zz1 = model.inertia(solid)
    fine_mass = m.density_kg_m3 * link.thickness_m * fine_h ** 2 * float(solid_fine.sum())
    section = {
        "level": 0.5, "design": "blueprint",
        "link_compliance": compliance_record(comp_b / m.E_mean_Pa, m.E_mean_Pa),
        "link_compliance_same_mesh": compliance_record(comp_a / m.E_mean_Pa, m.E_mean_Pa),
        "max_ud_m": {"same_mesh": ud_a, "refined_mesh": ud_b},
        "u_max_m": robot.u_max, **target.to_dict(),
        "satisfied": bool(max(ud_a.values()) <= robot.u_max and
                          max(ud_b.values()) <= robot.u_max),
        "mass_kg": float(model.element_mass @ solid), "mass_refined_kg": fine_mass,
        "zz1_kgm2": zz1, "zz1R_kgm2": zz1 + robot.m2 * lengths.l1 ** 2,
        # None: nothing thinner than 3x the request was found
        "min_member_m": None if member is None else member * h,
        "min_hole_m": None if hole is None else hole * h,
        "requested_min_member_m": link.min_member_m, "requested_min_hole_m": link.min_hole_m,
        "refined_element_size_m": fine_h, "refined_elements": int(fine_fe.mesh.n_elements),
        "solid_fraction": float(solid.mean()),
        "vertical": vertical,
    }
    section["utilisation"] = {
        "in_plane": max(max(ud_a.values()), max(ud_b.values())) / robot.u_max,
        "vertical": (None if vertical["max_ud_m"] is None
                     else vertical["max_ud_m"] / vertical["limit_m"])}
    if target.kind == "probability":
        # the optimiser's sample on the part (the refined mesh): the fraction of robots that
        # fail each requirement, over the target failure probability
        fine = verdicts[1]
        n = fine["samples"]
        section["probability"] = {
            "samples": n, "p_fail": target.p_fail, "p_design": target.p_design,
            "quantile": fine["quantile"],
            "failures": fine["sample_failures"],
            "failures_by_requirement": fine["sample_failures_by_requirement"],
            "satisfied_same_mesh": verdicts[0]["satisfied"],
            "satisfied_refined_mesh": fine["satisfied"]}
        failures = fine["sample_failures_by_requirement"]
        # a requirement the target does not count (no vertical rows): None, not 0 %
        section["utilisation"] = {
            name: None if name not in failures else failures[name] / n / target.p_fail
            for name in ("in_plane", "vertical")}
        if both_requirements:
            section["utilisation"]["either"] = fine["sample_failures"] / n / target.p_fail
            vertical["max_ud_m"] = fine["max_ud_m"]["fz"]
            # the vertical requirement alone: its own (1 - p') quantile within its limit
            vertical["satisfied"] = bool(vertical["max_ud_m"] <= vertical["limit_m"])
        section["satisfied"] = bool(verdicts[0]["satisfied"] and fine["satisfied"])
    section["binding"] = binding(section, h)
    if vertical_constraint and vertical["satisfied"] is not None and \
            target.kind == "k":
        # the vertical requirement is a constraint of the design: the part must meet it too
        section["satisfied"] = bool(section["satisfied"] and vertical["satisfied"])
    return section, solid, lines


def vertical_sag(robot, comp, grid, target):
    """The vertical deflection of C over the workspace grid for a part's plate compliance
    ``comp`` (3 x 3 on (w, theta_x, theta_y) at B, unit modulus scale), on the vertical
    robot ``robot`` (``model.vertical.VerticalRobot``: its load and limit): nominal (every
    modulus at its mean) and, for a k target, E|w| + k sigma|w|."""
    c1 = np.array([comp[0, 0], comp[0, 1], comp[0, 2], comp[1, 1], comp[1, 2], comp[2, 2]])
    geom = grid.vertical_geometry
    nominal = np.abs(np.asarray(robot.deflection_grid(c1, geom), float).ravel())
    worst = int(np.argmax(nominal))
    ud = None
    if target.kind == "k":
        ud_grid = robot.ud_grid(c1, geom, target.k)
        ud = float(np.max(ud_grid))
    return {"load_N": robot.fz, "limit_m": robot.u_max,
            "max_nominal_m": float(nominal[worst]), "max_ud_m": ud,
            "argmax": [float(grid.x[worst]), float(grid.y[worst])],
            "satisfied": None if ud is None else bool(ud <= robot.u_max),
            "link_compliance": {"entries": dict(zip(ENTRIES, c1.tolist())),
                                "dofs": ["w", "theta_x", "theta_y"],
                                "units": "m/N, 1/N, rad/(N m) at unit modulus scale"}}


def binding(section, h):
    """The requirements that size the part: a stiffness requirement the part uses to at
    least ``BINDING_UTILISATION`` of its limit, and the member size where the thinnest
    member is within one element of the request."""
    # a probability design holds its sample's failures at p' = design_fraction * p_fail: a
    # requirement binds there when its own failures are most of them
    prob = section.get("probability")
    level = BINDING_UTILISATION * (1.0 if prob is None else prob["p_design"] / prob["p_fail"])
    out = [name for name, value in section["utilisation"].items()
           if value is not None and value >= level and name != "either"]
    member = section["min_member_m"]
    if member is not None and member <= section["requested_min_member_m"] + h + 1e-12:
        out.append("member_size")
    return out


def binding_text(section):
    """One sentence: what sizes the part, and how much of each limit it uses."""
    use = section["utilisation"]
    vertical = section["vertical"]
    sag = (f"vertical sag {vertical['max_ud_m'] * 1e3:.2f} of {vertical['limit_m'] * 1e3:.2f} mm"
           if vertical["max_ud_m"] is not None else
           f"nominal vertical sag {vertical['max_nominal_m'] * 1e3:.2f} mm "
           f"(limit {vertical['limit_m'] * 1e3:.2f} mm)")
    words = {"in_plane": "its in-plane deflection", "vertical": "its vertical sag",
             "member_size": "its minimum member"}
    sized = " and ".join(words[b] for b in section["binding"]) or "no requirement"
    prob = section.get("probability")
    if prob is not None:   # its verdict is the joint quantile's, on the optimiser's sample
        verdict = (f"the part is sized by {sized}" if section["satisfied"] else
                   f"the part misses its failure-probability target (p_fail = "
                   f"{prob['p_fail']:g})")
    else:
        missed = [name.replace("_", "-") for name, value in use.items()
                  if value is not None and value > 1.0]
        verdict = (f"the part misses its {' and '.join(missed)} requirement" if missed else
                   f"the part is sized by {sized}")
    if prob is not None:
        shares = ", ".join(f"{name.replace('_', '-')} {value * 100:.0f} %"
                           for name, value in use.items() if value is not None)
        return (f"{verdict} (failures of the optimiser's {prob['samples']} robots over "
                f"p_fail = {prob['p_fail']:g}: {shares})")
    return f"{verdict} ({sag}; in-plane uses {use['in_plane'] * 100:.0f} %)"

