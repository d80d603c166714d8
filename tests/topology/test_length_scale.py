"""The length scale holds on a small cantilever: a short link (A clamped, B loaded)
designed for 4 mm members and holes at 1 mm has a part whose measured thinnest member is
at least 4 mm and smallest hole at least 3 mm (the request minus one element)."""
from dataclasses import replace

import numpy as np
import pytest

from robecolo_nlp.topology.inputs import TopologyInputs
from robecolo_nlp.topology.features import min_hole_width, min_member_width
from robecolo_nlp.topology.outline import part_elements


@pytest.mark.slow
def test_measured_features_of_a_small_cantilever_meet_the_request(spec):
    nlopt = pytest.importorskip("nlopt")
    # the robust formulation keeps the length scale by itself: constraints on the eroded design
    t = replace(spec.topology, element_size_m=0.001, constraint_design="eroded")
    link = replace(spec.link, width_m=0.04, hole_diameter_m=0.016, ring_width_m=0.004,
                   min_member_m=0.004, min_hole_m=0.004)
    model = TopologyInputs.of(replace(spec, topology=t, link=link)).link_model(0.12)
    assert model.length_scale.radius_m == pytest.approx(0.004 / 0.9425, rel=1e-3)
    n = model.n_design
    c_solid, _, _ = model.compliance(np.ones(n), 3.0, 1.0, sensitivities=False)
    limit = 3.0 * (c_solid[0] + c_solid[2])      # three times the solid link's compliance
    total = model.element_inertia.sum()
    x = np.full(n, 0.5)
    for beta in (1, 2, 4, 8, 16, 32):
        opt = nlopt.opt(nlopt.LD_MMA, n)
        opt.set_lower_bounds(np.zeros(n))
        opt.set_upper_bounds(np.ones(n))

        def objective(x, grad, beta=beta):
            value, d = model.dilated_inertia(x, beta)
            if grad.size:
                grad[:] = d / total
            return value / total

        def constraint(x, grad, beta=beta):
            c, dc, _ = model.compliance(x, 3.0, beta)
            if grad.size:
                grad[:] = (dc[0] + dc[2]) / limit
            return (c[0] + c[2]) / limit - 1.0

        opt.set_min_objective(objective)
        opt.add_inequality_constraint(constraint, 1e-8)
        opt.set_maxeval(60)
        opt.set_ftol_rel(1e-4)
        x = opt.optimize(x)
        assert constraint(x, np.empty(0)) <= 1e-3
    solid = part_elements(model, model.designs(x, 32.0).blueprint)
    assert 0.2 < solid.mean() < 0.9              # a real topology, not a solid block
    image = model.mesh.to_image(solid, fill=0.0)
    assert min_member_width(image, dmax=14, border="void") >= 4
    assert min_hole_width(image, dmax=14, border="void") >= 3
