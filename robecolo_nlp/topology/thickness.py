"""The link's thickness as a design choice among candidates (``link.thickness_m`` as a
list, e.g. whole 7 mm plies).

Each candidate is solved as its own topology problem (the same targets, solver and
lengths; the thickness scales the mass, the in-plane stiffness linearly and the bending
stiffness with its cube), and for every target the lightest part (zz1 of the part as cut)
that meets every requirement is kept.  The kept result records the whole table
(``extra.thickness``): each candidate's zz1 and zz1R of the part, whether it met the
requirements and the solver's status.  ``link_domain.thickness_m`` of the kept result is
its own thickness.
"""
from __future__ import annotations

from ..progress import info
from .inputs import with_thickness
from .targets import target_text


def _row(thickness, res):
    part = res.extra.get("part", {})
    return {"thickness_m": thickness, "zz1_part_kgm2": part.get("zz1_kgm2"),
            "zz1R_part_kgm2": part.get("zz1R_kgm2"), "zz1R_kgm2": res.zz1R_kgm2,
            "satisfied": bool(res.verification.get("satisfied", False)
                              and part.get("satisfied", False)),
            "status": res.solver.get("status"), "binding": part.get("binding")}


def choose(candidates):
    """candidates: [(thickness, result)] for one target -> the kept result, with the table.

    The lightest part that meets every requirement; if none does, the one with the
    largest thickness (the stiffest), reported as not satisfied by its own verification."""
    rows = [_row(th, res) for th, res in candidates]
    ok = [i for i, row in enumerate(rows) if row["satisfied"]]
    best = (min(ok, key=lambda i: rows[i]["zz1_part_kgm2"]) if ok else
            max(range(len(rows)), key=lambda i: rows[i]["thickness_m"]))
    kept = candidates[best][1]
    kept.extra["thickness"] = {"chosen_m": candidates[best][0], "candidates": rows}
    return kept


def solve_over_thickness(inputs, lengths, k_values, solver_config, solve_values, log=info):
    """``solve_values(inputs_t, lengths, k_values, solver_config, log)`` -> (model, results)
    for each candidate thickness (``inputs``: a ``TopologyInputs`` or a ``Spec``); returns
    (a model, the kept result per target).

    The models differ only in thickness (the mesh is the same), so the first serves the
    files and plots."""
    candidates = inputs.link.thickness_candidates_m
    per_target, model = [[] for _ in k_values], None
    for th in candidates:
        log(f"  thickness {th * 1e3:g} mm:")
        m, results = solve_values(with_thickness(inputs, th), lengths, k_values, solver_config,
                                  log)
        model = model or m
        for slot, res in zip(per_target, results):
            slot.append((th, res))
    kept = [choose(c) for c in per_target]
    for res in kept:
        table = ", ".join(f"{row['thickness_m'] * 1e3:g} mm: zz1 {row['zz1_part_kgm2']:.5f}"
                          f"{'' if row['satisfied'] else ' (misses)'}"
                          for row in res.extra["thickness"]["candidates"])
        log(f"  {target_text(res)}: thickness {res.extra['thickness']['chosen_m'] * 1e3:g} mm "
            f"kept ({table})")
    return model, kept
