"""A feasible start for the stages with beta >= ``topology.feasible_start_beta``.

A design solved at one projection sharpness beta can be far from feasible at
the next: its eroded design loses the members whose filtered density sits
just above the eroded threshold (measured: max g / g_scale = +1.58 at the
start of the beta = 32 stage of k = 4 on the paper's lengths, 1 mm).  NLopt's
MMA accepts, from an infeasible start, any point that lowers the objective
however infeasible (mma.c: ``fcur < minf && (... || !feasible)``): it removed
material until the eroded design fell apart (max g ~ 1e7) and then filled the
domain (u_d = 0.0135 mm, zz1R + 8 %).  From a feasible start every accepted
point stays feasible.  So an infeasible start is lifted first: x + t (1 - x)
with the smallest t (doubling from ``T0``, then bisection) that makes the
eroded design feasible; void stays void under a sharp projection for small t,
so the lift acts on the elements near the thresholds.

Used from beta = 45 (docs/MODEL.md section 10): at 4 mm without it the k = 2
beta = 64 stage collapsed the same way (zz1 0.00935 against 0.00820 with it).
Lifting from beta = 32 as well removes the paper-length collapse at 1 mm but
changes the designs (measured, not kept: MODEL.md section 10).
"""
from __future__ import annotations

import numpy as np

T0 = 1.0 / 64.0
BISECTIONS = 3


def feasible_start(nlp, x, g_scale):
    """(x lifted to a feasible start, t); t = 0 when x is already feasible (max g <= 0).

    ``nlp.constraints(x)[0]`` are the stage's constraints (g <= 0 feasible,
    scaled by ``g_scale``).  If even the full design (t = 1) is infeasible, x
    is returned unchanged with t = None (the solver reports what it can).
    """
    def gmax(t):
        return float(np.max(nlp.constraints(x + t * (1.0 - x))[0])) / g_scale

    if gmax(0.0) <= 0.0:
        return x, 0.0
    lo, hi = 0.0, T0
    while gmax(hi) > 0.0:
        if hi >= 1.0:
            return x, None
        lo, hi = hi, min(2.0 * hi, 1.0)
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        if gmax(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return x + hi * (1.0 - x), hi
