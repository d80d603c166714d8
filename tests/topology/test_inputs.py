"""The spec taken apart for problem 2 (``topology.inputs``): what it keeps, what the models
built from it are, checked against closed forms and against the spec's own numbers."""
import math
import pickle
from dataclasses import replace

import numpy as np
import pytest

from robecolo_nlp.model.joints import JointStiffness
from robecolo_nlp.topology.design import MIN_FEATURE_ELEMENTS
from robecolo_nlp.topology.inputs import (TopologyInputs, with_element_size, with_thickness)
from robecolo_nlp.topology.robot import Lengths
from robecolo_nlp.topology.targets import KTarget, ProbabilityTarget

PAPER = Lengths(0.1372, 0.28, 0.40, {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286,
                                      "y_max": 0.486}, "paper")


def test_the_camera_the_length_problem_and_the_reference_do_not_reach_problem_2(spec):
    other = replace(spec, camera=replace(spec.camera, focal_length_m=0.012),
                    length_problem=replace(spec.length_problem, verify_step_m=0.02),
                    reference=None, name="another")
    assert TopologyInputs.of(other) == TopologyInputs.of(spec)
    moved = replace(spec, material=replace(spec.material, E_std_Pa=1e9))
    assert TopologyInputs.of(moved) != TopologyInputs.of(spec)


def test_inputs_are_their_own_inputs_and_survive_pickling(spec):
    """A process runner sends the inputs, not the spec, to its workers."""
    inputs = TopologyInputs.of(spec)
    assert TopologyInputs.of(inputs) is inputs
    assert pickle.loads(pickle.dumps(inputs)) == inputs


def test_the_robot_around_the_link_from_closed_forms(spec):
    """Solid legs: A = pi d^2 / 4, b = l2 / A, m2 = rho l2 A; the loads and limits are the
    requirements'; the vertical robot carries the vertical load and limit."""
    inputs = TopologyInputs.of(spec)
    robot = inputs.robot_data(PAPER, vertical=True)
    d = spec.robot.distal_diameter_m
    assert spec.robot.distal_wall_thickness_m is None     # the shipped legs are solid
    area = math.pi * d * d / 4.0
    assert robot.b == pytest.approx(PAPER.l2 / area, rel=1e-14)
    assert robot.m2 == pytest.approx(spec.material.density_kg_m3 * PAPER.l2 * area, rel=1e-14)
    # the in-plane model reads (f_x, f_y) of each load
    assert robot.loads == tuple(tuple(f[:2]) for f in spec.requirements.loads_N)
    assert robot.u_max == spec.requirements.u_max_m
    assert robot.vertical.fz == spec.requirements.vertical_load_N
    assert robot.vertical.u_max == spec.requirements.u_z_max_m
    assert robot.working_mode == (1, -1) and spec.robot.working_mode == "outer"
    assert inputs.robot_data(PAPER).vertical is None


def test_the_joint_springs_reach_both_robot_models_or_none(spec):
    on = replace(spec, joints=replace(spec.joints, enabled=True, drive_torsion_Nm_per_rad=3e4))
    inputs = TopologyInputs.of(on)
    assert inputs.joints == JointStiffness(3e4, spec.joints.drive_tilt_Nm_per_rad,
                                           spec.joints.bearing_radial_N_per_m,
                                           spec.joints.bearing_tilt_Nm_per_rad)
    robot = inputs.robot_data(PAPER, vertical=True)
    assert robot.joints == inputs.joints and robot.vertical.joints == inputs.joints
    ideal = inputs.robot_data(PAPER, vertical=True, joints=None)
    assert ideal.joints is None and ideal.vertical.joints is None
    assert TopologyInputs.of(replace(spec, joints=replace(spec.joints, enabled=False))).joints \
        is None


def test_targets_follow_the_reliability_table(spec):
    inputs = TopologyInputs.of(spec)
    ks = [t.k for t in inputs.targets()]
    assert all(isinstance(t, KTarget) for t in inputs.targets())
    assert ks == list(spec.reliability.k_values)
    prob = TopologyInputs.of(replace(spec, reliability=replace(
        spec.reliability, target="probability", p_fail_values=(2e-4, 3.2e-3, 1.1e-3))))
    targets = prob.targets()
    assert all(isinstance(t, ProbabilityTarget) for t in targets)
    # loosest first: each warm-starts the next, stricter one
    assert [t.p_fail for t in targets] == [3.2e-3, 1.1e-3, 2e-4]
    assert targets[0].p_design == pytest.approx(spec.topology.probability.design_fraction * 3.2e-3)
    with pytest.raises(ValueError):
        from robecolo_nlp.topology.targets import make_target
        make_target("probability", 1e-3)


def test_a_coarse_mesh_raises_the_feature_sizes_it_cannot_resolve(spec):
    fine = with_element_size(spec, 0.001)
    assert fine.link.min_member_m == spec.link.min_member_m == 0.006
    coarse = with_element_size(TopologyInputs.of(spec), 0.004)
    assert isinstance(coarse, TopologyInputs)
    assert coarse.topology.element_size_m == 0.004
    assert coarse.link.min_member_m == pytest.approx(MIN_FEATURE_ELEMENTS * 0.004)
    assert coarse.link.min_hole_m == pytest.approx(MIN_FEATURE_ELEMENTS * 0.004)


def test_the_link_model_reads_the_material_and_the_link_table(spec):
    """Element mass rho t h^2; the board thickness scales the in-plane stiffness linearly
    (an isotropic plate: the compliance of a 2x thicker link is half)."""
    s = with_element_size(spec, 0.004)
    thin = TopologyInputs.of(with_thickness(s, 0.025)).link_model(0.2)
    thick = TopologyInputs.of(with_thickness(s, 0.05)).link_model(0.2)
    assert thin.element_mass[0] == pytest.approx(spec.material.density_kg_m3 * 0.025 * 0.004 ** 2,
                                                 rel=1e-14)
    x = np.ones(thin.n_design)
    c_thin = thin.compliance(x, 3.0, 8.0, sensitivities=False)[2]
    c_thick = thick.compliance(x, 3.0, 8.0, sensitivities=False)[2]
    np.testing.assert_allclose(c_thin, 2.0 * c_thick, rtol=1e-10)
