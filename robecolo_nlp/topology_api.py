"""Problem 2 at user level: lengths in, JSON + NPZ + plots out."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from .errors import SpecError
from .results import read_json, write_json, write_npz
from .topology import LinkDesignModel, Lengths, solve_topology


def lengths_from(spec, which):
    """``paper``: Table 2 lengths and the rectangle our judge finds for them;
    or a solve-lengths / check-lengths JSON file."""
    if which in ("paper", "reference"):
        from .lengths_api import check_design

        d = spec.reference_design
        rep, _, _ = check_design(spec, d)
        if not rep["rectangle_fits"]:
            raise SpecError("--lengths paper: the paper's design has no 800 x 200 mm regular "
                            "workspace under the current camera model (check-lengths)")
        return Lengths(d.l0, d.l1, d.l2, rep["rectangle"], "paper")
    path = Path(which)
    if not path.exists():
        raise SpecError(f"--lengths: {which!r} is neither 'paper' nor an existing JSON file")
    data = read_json(path)
    try:
        d = data["design"]
        rect = data.get("rectangle") or data["verification"]["rectangle"]
        if rect is None:
            raise KeyError("rectangle")
        return Lengths(float(d["l0"]), float(d["l1"]), float(d["l2"]), rect, str(path))
    except (KeyError, TypeError) as exc:
        raise SpecError(f"{path}: expected a link-length result with design.l0/l1/l2 and a "
                        f"verified rectangle (missing {exc})") from None


def with_element_size(spec, h):
    """The spec at another mesh size, the filter radius scaled with it."""
    t = spec.topology
    ratio = t.filter_radius_m / t.element_size_m
    return replace(spec, topology=replace(t, element_size_m=h, filter_radius_m=ratio * h))


def result_dict(spec, lengths, res, model: LinkDesignModel):
    t, m = spec.topology, spec.material
    comp_mean = res.compliance_unit / m.E_mean_Pa
    rt = res.rho_physical
    return {
        "problem": "topology",
        "k": res.k,
        "n_elements": int(model.n),
        "n_design_variables": int(model.n_design),
        "element_size_m": t.element_size_m,
        "zz1R_kgm2": res.zz1R,
        "zz1_kgm2": res.zz1,
        "m2_l1_sq_kgm2": res.zz1R - res.zz1,
        "link_mass_kg": res.link_mass,
        "critical_configurations": res.critical,
        "verification": res.verification,
        "discreteness": float(np.mean((rt > 0.1) & (rt < 0.9))),
        "solver": res.solver,
        "history": res.history,
        "link_compliance": {
            "matrix": comp_mean.tolist(),
            "dofs": ["u_x", "u_y", "theta"], "frame": "link: x from A to B",
            "units": "m/N, 1/N, rad/(N m)", "modulus_Pa": m.E_mean_Pa,
            "boundary": "A clamped, load at B through the rigid joint tie"},
        "distal_link": {"diameter_m": spec.robot.distal_diameter_m,
                        "wall_thickness_m": t.distal_wall_thickness_m,
                        "beam_theory": "pinned two-force member: axial compliance l2/(E A) "
                                       "only (no transverse load, so no bending)"},
        "material": {"E_mean_Pa": m.E_mean_Pa, "E_std_Pa": m.E_std_Pa, "poisson": m.poisson,
                     "density_kg_m3": m.density_kg_m3},
        "lengths": {"l0": lengths.l0, "l1": lengths.l1, "l2": lengths.l2,
                    "source": lengths.source},
        "working_mode": spec.robot.working_mode,
        "workspace_rectangle": lengths.rectangle,
        "proximal_2_mirrored": t.proximal_2_mirrored,
        "simp": {"penalty": t.continuation[-1], "continuation": list(t.continuation),
                 "rho_min": t.rho_min, "filter_radius_m": t.filter_radius_m},
        "moments": t.moments,
        "link_domain": {"shape": "stadium", "width_m": t.link_width_m,
                        "hole_diameter_m": t.hole_diameter_m, "ring_width_m": t.ring_width_m,
                        "thickness_m": t.thickness_m},
    }


def write_topology(out_json, spec, lengths, res, model):
    data = result_dict(spec, lengths, res, model)
    mesh = model.mesh
    npz = Path(out_json).with_suffix(".npz")
    iy, ix = mesh._grid_index
    write_npz(npz, rho=res.rho, rho_physical=res.rho_physical, grid_iy=iy, grid_ix=ix,
              grid_shape=np.array([mesh.ny, mesh.nx]), h=mesh.h,
              origin=np.array([mesh.x0, mesh.y0]), passive=mesh.passive)
    data["densities_file"] = npz.name
    write_json(out_json, data)
    return data


def solve_k_values(spec, lengths, k_values, solver_config, log=print):
    """k sweep on one link model, each k warm-started from the previous design."""
    model = LinkDesignModel(spec, lengths.l1)
    log(f"  link mesh: {model.n} Q4 elements ({model.n_design} design variables), "
        f"{model.fe.n_reduced} DOFs, built in {model.build_s:.1f} s")
    results, rho = [], None
    for k in k_values:
        res = solve_topology(spec, lengths, k, solver_config, model=model, rho0=rho, log=log)
        rho = res.rho
        results.append(res)
    return model, results
