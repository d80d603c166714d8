"""The link's thickness as a design choice: each candidate solved for each k, the lightest
part that meets both requirements kept (``link.thickness_m`` as a list).

    python examples/thickness_study.py OUT_DIR [--lengths paper] [--element-size 0.001]
        [--thickness 0.042,0.049,0.056] [--k 2,3,4,5]
    python examples/thickness_study.py OUT_DIR --from OUT_DIR     # tables and figure only

Writes ``OUT_DIR/topology_k<k>.json`` (each with its ``thickness`` table),
``OUT_DIR/zz1_vs_k_per_thickness.png`` and ``OUT_DIR/thickness_study.md``: per k and
candidate, zz1 of the part and whether it meets the requirements; per k, the kept part's
utilisation, what binds, members, iterations and wall time.
"""
import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import robecolo_nlp as rn
from robecolo_nlp.app.plots import zz1_versus_k_per_thickness
from robecolo_nlp.files import write_text
from robecolo_nlp.topology.targets import target_tag


def numbers(text):
    return [float(v) for v in text.split(",")]


def solve(args):
    spec = rn.load_spec(args.spec)
    spec = replace(spec, topology=replace(spec.topology, element_size_m=args.element_size),
                   link=replace(spec.link, thickness_m=args.thickness[0],
                                thickness_candidates_m=tuple(args.thickness)))
    results = rn.sweep(spec, args.lengths, k_values=args.k)
    for res in results:
        res.write(args.out / f"topology_{target_tag(res)}.json")


def table(out):
    rows = sorted((json.loads(p.read_text()) for p in out.glob("topology_k*.json")),
                  key=lambda d: d["k"])
    if not rows or any("thickness" not in d for d in rows):
        sys.exit(f"{out}: no topology_k*.json with a thickness table")
    ks = [d["k"] for d in rows]
    tables = [d["thickness"] for d in rows]
    zz1_versus_k_per_thickness(ks, tables, out / "zz1_vs_k_per_thickness.png")
    widths = sorted({r["thickness_m"] for t in tables for r in t["candidates"]})
    lines = ["| k | " + " | ".join(f"{w * 1e3:g} mm" for w in widths) + " | kept |",
             "|---|" + "---|" * (len(widths) + 1)]
    for d, t in zip(rows, tables):
        cells = []
        for w in widths:
            r = next((r for r in t["candidates"] if r["thickness_m"] == w), None)
            cells.append("-" if r is None or r["zz1_part_kgm2"] is None else
                         f"{r['zz1_part_kgm2']:.5f}" + ("" if r["satisfied"] else " (misses)"))
        lines.append(f"| {d['k']:g} | " + " | ".join(cells) + f" | {t['chosen_m'] * 1e3:g} mm |")
    lines += ["", "| k | thickness | zz1 part | zz1R part | utilisation in-plane / vertical "
              "| binding | min member / hole | iterations | wall [s] |",
              "|---|---|---|---|---|---|---|---|---|"]
    for d in rows:
        p, use = d["part"], d["part"]["utilisation"]

        def mm(v):
            return "> 3x request" if v is None else f"{v * 1e3:.0f} mm"

        vertical = "-" if use["vertical"] is None else f"{use['vertical']:.2f}"
        lines.append(f"| {d['k']:g} | {d['link_domain']['thickness_m'] * 1e3:g} mm | "
                     f"{p['zz1_kgm2']:.5f} | {p['zz1R_kgm2']:.5f} | {use['in_plane']:.2f} / "
                     f"{vertical} | {', '.join(p['binding']) or '-'} | "
                     f"{mm(p['min_member_m'])} / {mm(p['min_hole_m'])} | "
                     f"{d['solver']['iterations']} | {d['solver']['wall_s']:.0f} |")
    text = "\n".join(lines) + "\n"
    write_text(out / "thickness_study.md", text)
    print(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--from", dest="source", type=Path, default=None,
                    help="tables and figure from this folder's results (no solves)")
    ap.add_argument("--spec", default=None)
    ap.add_argument("--lengths", default="paper")
    ap.add_argument("--element-size", type=float, default=0.001)
    ap.add_argument("--thickness", type=numbers, default=[0.042, 0.049, 0.056])
    ap.add_argument("--k", type=numbers, default=[2.0, 3.0, 4.0, 5.0])
    args = ap.parse_args()
    if args.source is None:
        rn.show_progress()
        args.out.mkdir(parents=True, exist_ok=True)
        solve(args)
    table(args.source or args.out)


if __name__ == "__main__":
    main()
