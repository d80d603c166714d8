"""Benchmark: design for a failure probability against the k route.

On the paper's lengths at the spec's mesh (1 mm): the probability sweep
p_fail = 3.2e-3, 1.1e-3, 5.8e-4, 2e-4 (paper Table 8's levels for k = 2..5),
warm-started from the loosest, each checked by the Monte Carlo checker with a
seed the optimiser did not use and 200 / p_fail robots (about 200 expected
failures), on the eroded design (the one the constraint holds for) and on the
part as cut.  Then, per level, the k whose design the same checker finds
failing as often (k by bisection on log(fraction), each k warm-started from the
nearest solved k), and the zz1R of both.  ``BENCH_P`` selects the levels,
``BENCH_H`` the mesh size, ``BENCH_SOLVER`` the solver file (default: the default topology solver file), ``BENCH_DESIGN`` the
design the constraints hold for (``BENCH_K_ROUTE=0``: the probability route only) (``topology.constraint_design``: eroded | blueprint);
the table is also written to ``BENCH_OUT`` (JSON, and a PNG of zz1R against the
checked fraction) when set.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import replace

import numpy as np

from robecolo_nlp.checks.montecarlo import RobotDescription, run_montecarlo, samples_for
from robecolo_nlp.solvers.config import DEFAULT_TOPOLOGY_SOLVER, load_solver_config
from robecolo_nlp.spec import load_spec
from robecolo_nlp.topology.inputs import TopologyInputs, with_element_size
from robecolo_nlp.topology.robot import Lengths
from robecolo_nlp.topology.solve import solve_topology
from robecolo_nlp.topology.targets import KTarget

PAPER = Lengths(0.125, 0.28, 0.4, {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286, "y_max": 0.486},
                "paper")
CHECK_SEED = 0
QUIET = {"log": lambda *a: None}


def check(res, samples, use_part):
    robot = RobotDescription.from_result(res, use_part=use_part)
    with np.errstate(all="ignore"):
        out = run_montecarlo(robot, samples, seed=CHECK_SEED)
    return out["unacceptable"], out["fraction"], out["ci95"]


def main():
    levels = [float(p) for p in os.environ.get("BENCH_P", "3.2e-3,1.1e-3,5.8e-4,2e-4").split(",")]
    spec = load_spec()
    h = float(os.environ.get("BENCH_H", spec.topology.element_size_m))
    if h != spec.topology.element_size_m:
        spec = with_element_size(spec, h)
    spec = replace(spec, reliability=replace(spec.reliability, target="probability"),
                   topology=replace(spec.topology, constraint_design=os.environ.get(
                       "BENCH_DESIGN", spec.topology.constraint_design)))
    cfg = load_solver_config(os.environ.get("BENCH_SOLVER", DEFAULT_TOPOLOGY_SOLVER))
    model = TopologyInputs.of(spec).link_model(PAPER.l1)
    print(f"mesh {model.n} elements ({h * 1e3:g} mm); constraints on the "
          f"{model.constraint_design} design; solver {cfg.source}; checker seed "
          f"{CHECK_SEED}, optimiser seed {spec.topology.probability.seed}")
    rows, warm = [], None
    for p in sorted(levels, reverse=True):
        t0 = time.perf_counter()
        res = solve_topology(spec, PAPER, TopologyInputs.of(spec).target(p, "probability"), cfg, model=model,
                             warm=warm, **QUIET)
        wall = time.perf_counter() - t0
        warm = res.warm_start
        n = samples_for(p)
        bad_d, f_d, ci_d = check(res, n, use_part=False)
        bad_p, f_p, ci_p = check(res, n, use_part=True)
        rows.append({"p_fail": p, "wall_s": wall, "iterations": res.solver["iterations"],
                     "zz1R_kgm2": res.zz1R_kgm2, "part_zz1R_kgm2": res.extra["part"]["zz1R_kgm2"],
                     "grayness_pct": res.extra["grayness_pct"], "samples": n,
                     "sample_fraction_optimiser": res.verification["sample_failure_fraction"],
                     "eroded": {"failures": bad_d, "fraction": f_d, "ci95": ci_d},
                     "part": {"failures": bad_p, "fraction": f_p, "ci95": ci_p},
                     "satisfied": res.verification["satisfied"],
                     "part_satisfied": res.extra["part"]["satisfied"]})
        print(f"p = {p:g}: {wall:.1f} s, {res.solver['iterations']} it, zz1R {res.zz1R_kgm2:.5f}; "
              f"eroded {bad_d}/{n} = {f_d / p:.2f} p (upper {ci_d[1] / p:.2f} p); part "
              f"{bad_p}/{n} = {f_p / p:.3f} p", flush=True)

    if os.environ.get("BENCH_K_ROUTE", "1") == "0":   # the probability route only
        for r in rows:
            print(f"| {r['p_fail']:g} | eroded {r['eroded']['fraction'] / r['p_fail']:.2f} "
                  f"(upper {r['eroded']['ci95'][1] / r['p_fail']:.2f}) | part "
                  f"{r['part']['fraction'] / r['p_fail']:.2f} (upper "
                  f"{r['part']['ci95'][1] / r['p_fail']:.2f}) | {r['zz1R_kgm2']:.5f} | "
                  f"part zz1R {r['part_zz1R_kgm2']:.5f} | {r['wall_s']:.1f} s |")
        return

    # the k route: k designs, warm-started from the nearest solved k
    solved = {}

    def k_design(k, n):
        k = round(k, 3)
        if k not in solved:
            near = min(solved, key=lambda kk: abs(kk - k)) if solved else None
            t0 = time.perf_counter()
            res = solve_topology(spec, PAPER, KTarget(k), cfg, model=model,
                                 warm=None if near is None else solved[near][0].warm_start,
                                 **QUIET)
            solved[k] = (res, time.perf_counter() - t0, {})
        res, wall, checks = solved[k]
        if n not in checks:
            checks[n] = check(res, n, use_part=False)
        return res, wall, checks[n]

    for r in rows:
        target, n = r["eroded"]["fraction"], r["samples"]
        lo, hi = 1.0, 8.0
        pts = []
        for k in (2.0, 3.0, 4.0, 5.0, 6.0, 8.0):   # a bracket first, on the warm chain
            res, wall, (bad, f, ci) = k_design(k, n)
            pts.append((k, f, res.zz1R_kgm2, wall))
            if f <= target:
                hi = k
                break
            lo = k
        for _ in range(6):   # regula falsi on log(fraction) within the bracket
            if not (any(t[0] == lo for t in pts) and any(t[0] == hi for t in pts)):
                break   # no bracket: k = 2 already meets the fraction, or k = 8 does not
            (k0, f0), (k1, f1) = [(k, f) for k, f, _, _ in pts if k == lo][0], \
                [(k, f) for k, f, _, _ in pts if k == hi][0]
            if f0 <= 0 or (f1 > 0 and abs(math.log(f1 / target)) < 0.1):
                break
            if f1 > 0 and f1 != f0:
                k = k0 + (k1 - k0) * (math.log(f0) - math.log(target)) / \
                    (math.log(f0) - math.log(f1))
                k = min(max(k, lo + 0.05 * (hi - lo)), hi - 0.05 * (hi - lo))
            else:   # no failure seen at hi, or the same fraction at both ends: halve it
                k = 0.5 * (lo + hi)
            res, wall, (bad, f, ci) = k_design(k, n)
            pts.append((k, f, res.zz1R_kgm2, wall))
            if abs(math.log(max(f, 1e-12) / target)) < 0.1:
                lo = hi = k
                break
            if f > target:
                lo = k
            else:
                hi = k
        best = min(pts, key=lambda t: abs(math.log(max(t[1], 1e-12) / target)))
        # zz1R of the k route at exactly the target fraction: linear in log(fraction)
        # between the closest k designs on either side (the nearest one if not bracketed)
        above = [t for t in pts if t[1] > target]
        below = [t for t in pts if 0 < t[1] <= target]
        z_interp = best[2]
        if above and below:
            a = min(above, key=lambda t: t[1])
            b = max(below, key=lambda t: t[1])
            w = (math.log(a[1]) - math.log(target)) / (math.log(a[1]) - math.log(b[1]))
            z_interp = a[2] + w * (b[2] - a[2])
        r["k_route"] = {"k": best[0], "fraction": best[1], "zz1R_kgm2": best[2],
                        "zz1R_at_target_fraction_kgm2": z_interp,
                        "wall_s": best[3], "bracket": [lo, hi],
                        "tried": [{"k": k, "fraction": f, "zz1R_kgm2": z} for k, f, z, _ in pts]}
    print("| p_fail | checked (eroded) / p | 95 % upper / p | part / p | zz1R p-route | k with "
          "same fraction | its fraction / p | zz1R k-route | zz1R k-route at the same fraction "
          "(interpolated) | p-route wall | k wall |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        p, kr = r["p_fail"], r["k_route"]
        print(f"| {p:g} | {r['eroded']['fraction'] / p:.2f} | {r['eroded']['ci95'][1] / p:.2f} | "
              f"{r['part']['fraction'] / p:.3f} | {r['zz1R_kgm2']:.5f} | {kr['k']:.3f} | "
              f"{kr['fraction'] / p:.2f} | {kr['zz1R_kgm2']:.5f} | "
              f"{kr['zz1R_at_target_fraction_kgm2']:.5f} | {r['wall_s']:.1f} s | "
              f"{kr['wall_s']:.1f} s |")
    if os.environ.get("BENCH_OUT"):
        with open(os.environ["BENCH_OUT"], "w") as fh:
            json.dump(rows, fh, indent=1)
        figure(rows, os.path.splitext(os.environ["BENCH_OUT"])[0] + ".png")


def figure(rows, path):
    """zz1R against the checked failure fraction (eroded design), both routes."""
    from robecolo_nlp.app.plots import zz1r_versus_probability
    from robecolo_nlp.checks.montecarlo import wilson_interval

    def point(fraction, n, z):
        return (fraction, wilson_interval(int(round(fraction * n)), n), z)

    k_points = {}
    n = max(r["samples"] for r in rows)
    for r in rows:   # each k once, with the largest check it had
        if r["samples"] != n:
            continue
        for t in r["k_route"]["tried"]:
            k_points[t["k"]] = point(t["fraction"], n, t["zz1R_kgm2"]) + (f"k={t['k']:.3g}",)
    zz1r_versus_probability({
        "probability route (p_fail = 3.2e-3 ... 2e-4)":
            [point(r["eroded"]["fraction"], r["samples"], r["zz1R_kgm2"]) for r in rows],
        "k route (k designs)": list(k_points.values())}, path)
    return path


if __name__ == "__main__":
    import sys

    if len(sys.argv) == 3 and sys.argv[1] == "--figure":   # redraw from a BENCH_OUT file
        with open(sys.argv[2]) as fh:
            print(figure(json.load(fh), os.path.splitext(sys.argv[2])[0] + ".png"))
    else:
        main()
