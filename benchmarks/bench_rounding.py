"""Benchmark: do the designs hinge on rounding?

The shipped spec and two copies whose workspace size, mean modulus and limits are moved by
1 and 2 ulp (``numpy.nextafter``), through (a) the link-length problem (and once more with
``OMP_NUM_THREADS=1`` in a child process), (b) the cold k = 3 topology solve at 1 mm on the
paper's lengths, (c) the ``make run`` sweep k = 2...5 on each copy's own optimised lengths.
Prints per run the footprint or zz1R, iterations, converged and verified, and the spread
(max - min) / min of each quantity.  ``python benchmarks/run_all.py rounding``
(``BENCH_ROUNDING_PARTS=lengths,cold`` to run only some parts).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np

from robecolo_nlp.app.inputs import lengths_of
from robecolo_nlp.lengths import constraints as cons
from robecolo_nlp.lengths.solve import solve_lengths
from robecolo_nlp.solvers.config import load_solver_config
from robecolo_nlp.spec import load_spec
from robecolo_nlp.topology.robot import Lengths
from robecolo_nlp.topology.solve import solve_topology
from robecolo_nlp.topology.sweep import solve_k_values

PAPER_RECTANGLE = {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286, "y_max": 0.486}


def ulps(value, n):
    for _ in range(n):
        value = float(np.nextafter(value, np.inf))
    return value


def perturbed(spec, n):
    """The spec with its workspace, mean modulus and limits n ulp up."""
    if n == 0:
        return spec
    r, m = spec.requirements, spec.material
    return replace(spec, requirements=replace(
        r, workspace_width_m=ulps(r.workspace_width_m, n),
        workspace_height_m=ulps(r.workspace_height_m, n), u_max_m=ulps(r.u_max_m, n),
        max_position_error_m=ulps(r.max_position_error_m, n)),
        material=replace(m, E_mean_Pa=ulps(m.E_mean_Pa, n)))


def spread(values):
    values = [v for v in values if v is not None]
    return (max(values) - min(values)) / min(values) if values else float("nan")


def lengths_run(spec):
    params = cons.ModelParameters.from_spec(spec)
    t0 = time.perf_counter()
    res = solve_lengths(spec, params, load_solver_config("ipopt.toml"), log=lambda *a: None)
    return res, {"footprint_m2": res.footprint_m2, "l": [res.design.l0, res.design.l1,
                                                          res.design.l2],
                 "iterations": sum(s["iterations"] for s in res.solver["starts"]),
                 "verified": bool(res.success), "wall_s": time.perf_counter() - t0}


def topo_row(res):
    return {"zz1R_kgm2": res.zz1R_kgm2, "iterations": res.solver["iterations"],
            "converged": bool(res.solver.get("converged", True)),
            "verified": bool(res.verification["satisfied"] and res.extra["part"]["satisfied"])}


def main():
    parts = os.environ.get("BENCH_ROUNDING_PARTS", "lengths,cold,sweep").split(",")
    base = load_spec()
    cfg = load_solver_config("ipopt.toml")
    specs = {f"+{n} ulp" if n else "shipped": perturbed(base, n) for n in (0, 1, 2)}
    lengths = {}
    if "lengths" in parts or "sweep" in parts:
        rows = {}
        for name, spec in specs.items():
            res, rows[name] = lengths_run(spec)
            lengths[name] = lengths_of(res, "optimised")
            print(f"rounding/lengths {name:9s} A = {rows[name]['footprint_m2']:.8f} m^2, "
                  f"l = {np.round(rows[name]['l'], 6).tolist()}, {rows[name]['iterations']} it, "
                  f"verified {rows[name]['verified']}", flush=True)
        child = subprocess.run(
            [sys.executable, "-c", "import json, sys; sys.path.insert(0, %r); "
             "from bench_rounding import lengths_run; from robecolo_nlp.spec import load_spec; "
             "print(json.dumps(lengths_run(load_spec())[1]))" % os.path.dirname(__file__)],
            env={**os.environ, "OMP_NUM_THREADS": "1"}, capture_output=True, text=True,
            check=True)
        rows["OMP=1"] = json.loads(child.stdout.strip().splitlines()[-1])
        print(f"rounding/lengths OMP=1     A = {rows['OMP=1']['footprint_m2']:.8f} m^2, "
              f"{rows['OMP=1']['iterations']} it, verified {rows['OMP=1']['verified']}")
        print(f"rounding/lengths spread of A: {spread([r['footprint_m2'] for r in rows.values()]):.2e}")
    if "cold" in parts:
        paper = Lengths(0.125, 0.28, 0.4, dict(PAPER_RECTANGLE), "paper")
        zz = []
        for name, spec in specs.items():
            t0 = time.perf_counter()
            row = topo_row(solve_topology(spec, paper, 3.0, cfg, log=lambda *a: None))
            zz.append(row["zz1R_kgm2"])
            print(f"rounding/cold k=3 {name:9s} zz1R {row['zz1R_kgm2']:.6f} kg m^2, "
                  f"{row['iterations']} it, converged {row['converged']}, verified "
                  f"{row['verified']}, {time.perf_counter() - t0:.1f} s", flush=True)
        print(f"rounding/cold k=3 spread of zz1R: {spread(zz):.2e}")
    if "sweep" in parts:
        per_k = {}
        for name, spec in specs.items():
            t0 = time.perf_counter()
            _, results = solve_k_values(spec, lengths[name], list(spec.reliability.k_values), cfg,
                                        log=lambda *a: None)
            rows = [topo_row(r) for r in results]
            for k, row in zip(spec.reliability.k_values, rows):
                per_k.setdefault(k, []).append(row["zz1R_kgm2"])
            print(f"rounding/sweep {name:9s} zz1R " + " / ".join(
                f"{r['zz1R_kgm2']:.6f}" for r in rows) + ", it " + " / ".join(
                str(r["iterations"]) for r in rows) + ", converged " + " / ".join(
                str(r["converged"]) for r in rows) + ", verified " + " / ".join(
                str(r["verified"]) for r in rows) + f", {time.perf_counter() - t0:.1f} s",
                flush=True)
        print("rounding/sweep spread of zz1R per k: " + ", ".join(
            f"k = {k:g}: {spread(v):.2e}" for k, v in per_k.items()))


if __name__ == "__main__":
    main()
