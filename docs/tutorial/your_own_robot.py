"""Your own robot: another workspace, another wood, another load.

Loads the shipped RobEcolo problem, changes some of its fields, and runs the
whole cascade on it with the quick settings of ``run --quick`` (4 mm mesh and
judge grid, one start for the link lengths, 10 000 Monte Carlo robots):

    python docs/tutorial/your_own_robot.py [OUT_DIR]     # default: results/your_own_robot
"""
import json
import sys
from dataclasses import replace
from pathlib import Path

import robecolo_nlp as rn

rn.show_progress()                         # the stages' progress lines on stdout
out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/your_own_robot")


def mm(length_m):
    """A measured feature size in mm (None: wider than three times the request)."""
    return "> 3 x request" if length_m is None else f"{1e3 * length_m:.0f}"


spec = rn.load_spec()                      # the shipped problems/robecolo.toml
spec = replace(
    spec,
    # a 600 x 150 mm rectangle; a heavier tool: 80 N in the plane (along x, then y), 80 N vertically
    requirements=replace(spec.requirements, workspace_width_m=0.60, workspace_height_m=0.15,
                         loads_N=((80.0, 0.0, 0.0), (0.0, 80.0, 0.0)),
                         vertical_load_N=80.0),
    # Norway spruce, strength class C24 (EN 338): E0,mean 11 000 MPa, 420 kg/m^3;
    # coefficient of variation of the modulus 0.13 (JCSS Probabilistic Model Code)
    material=replace(spec.material, E_mean_Pa=11.0e9, E_std_Pa=0.13 * 11.0e9,
                     density_kg_m3=420.0),
    # the sweep: three reliability factors instead of four
    reliability=replace(spec.reliability, k_values=(2.0, 3.0, 4.0)),
)

summary = rn.run_cascade(spec, out, quick=True)   # what `run --quick` does, on this spec

print()
print("| k | zz1R of the part [kg m^2] | link mass [kg] | utilisation in-plane / vertical "
      "| what sizes the part | min member / hole [mm] (requested) | Monte Carlo failures |")
print("|---|---|---|---|---|---|---|")
for k in spec.reliability.k_values:
    topo = json.loads((out / f"topology_k{k:g}.json").read_text())
    mc = json.loads((out / f"montecarlo_k{k:g}.json").read_text())
    part = topo["part"]
    use = part["utilisation"]
    print(f"| {k:g} | {part['zz1R_kgm2']:.5f} | {topo['link_mass_kg']:.3f} "
          f"| {use['in_plane']:.2f} / {use['vertical']:.2f} | {', '.join(part['binding'])} "
          f"| {mm(part['min_member_m'])} / {mm(part['min_hole_m'])} "
          f"({1e3 * part['requested_min_member_m']:.1f}) "
          f"| {mc['unacceptable']} of {mc['samples']} |")
