"""What problem 2 reads from a spec, taken apart once, and the models built from it.

``TopologyInputs.of(spec)`` keeps the seven tables the topology problem reads (the robot,
its requirements, the wood, the link as cut (``[link]``), the solver's settings
(``[topology]``), ``[reliability]`` and the joint springs) and drops the rest (the camera, the
length problem, the paper's reference).  It is the only module of problem 2 that knows
the spec's layout: the layers below get what they need from it, not the spec:

- ``link_model(l1)``: the link's FE, filter and inertia (``design.LinkDesignModel``) from
  the material, ``[link]`` and the mesh and projection settings of ``[topology]``;
- ``robot_data(lengths)`` and ``vertical_robot(lengths)``: the five-bar around the link
  (``robot.RobotData``, ``model.vertical.VerticalRobot``) from the robot, the requirements,
  the material's moments and the joint springs;
- ``target(value)`` and ``targets()``: the reliability targets (``targets``) from
  ``[reliability]``, the optimiser's sample of ``[topology.probability]`` and the material's
  law.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from ..model.joints import JointStiffness
from ..model.stiffness import DistalLink, ReliabilityModel
from ..model.vertical import VerticalRobot
from .design import MIN_FEATURE_ELEMENTS, LinkDesignModel
from .robot import Lengths, RobotData
from .targets import KTarget, make_target

#: ``joints`` left to the inputs' own springs
SPEC_JOINTS = object()


@dataclass(frozen=True)
class TopologyInputs:
    """The spec's tables that the topology problem reads (``of``), and nothing else."""

    robot: object          # spec.RobotSpec: the legs' diameter, the working mode
    requirements: object   # spec.Requirements: loads, in-plane and vertical limits
    material: object       # spec.MaterialSpec: moduli, their law, density, make-up
    link: object           # spec.LinkSpec: outline, thickness, smallest features, tolerance
    topology: object       # spec.TopologySpec: the mesh, the continuation, the solver
    reliability: object    # spec.ReliabilitySpec: k or a failure probability
    #: the joint and drive springs (``model.joints``); None: ideal joints
    joints: JointStiffness | None = None

    @classmethod
    def of(cls, source):
        """The inputs of a ``Spec`` (or ``source`` itself when it is already inputs)."""
        if isinstance(source, cls):
            return source
        table = getattr(source, "joints", None)
        return cls(source.robot, source.requirements, source.material, source.link,
                   source.topology, source.reliability,
                   None if table is None else JointStiffness.enabled_in(table))

    # ---- the models -------------------------------------------------------------

    def link_model(self, l1):
        """The link design model of a proximal link of length ``l1`` (m)."""
        return LinkDesignModel(self.material, self.link, self.topology, l1)

    @property
    def distal(self):
        """The distal legs' cross-section."""
        return DistalLink(self.robot.distal_diameter_m, self.robot.distal_wall_thickness_m)

    def robot_data(self, lengths: Lengths, vertical=False, joints=SPEC_JOINTS):
        """The five-bar around the link: in-plane loads and limit, the Taylor moments of the
        material's moduli, and with ``vertical`` the vertical requirement's robot.
        ``joints``: the inputs' springs (``SPEC_JOINTS``), None (ideal joints) or a
        ``JointStiffness``."""
        joints = self.joints if joints is SPEC_JOINTS else joints
        m, t, req = self.material, self.topology, self.requirements
        distal = self.distal
        return RobotData(lengths, distal, lengths.l2 / distal.area,
                         distal.mass(lengths.l2, m.density_kg_m3),
                         tuple((f[0], f[1]) for f in req.loads_N), req.u_max_m,
                         ReliabilityModel(m.E_mean_Pa, m.E_std_Pa, t.moments),
                         self.robot.mode_signs, self.link.proximal_2_mirrored,
                         self.vertical_robot(lengths, joints=joints) if vertical else None,
                         joints)

    def vertical_robot(self, lengths: Lengths, fz=None, joints=SPEC_JOINTS,
                       shear_factor=None):
        """The five-bar out of its plane under ``fz`` (N; None: the vertical requirement's
        load) against the vertical limit ``requirements.u_z_max_m``."""
        joints = self.joints if joints is SPEC_JOINTS else joints
        m, req = self.material, self.requirements
        return VerticalRobot.of(lengths, self.distal, m.E_mean_Pa, m.E_std_Pa,
                                self.robot.mode_signs, self.link.proximal_2_mirrored,
                                req.vertical_load_N if fz is None else fz, req.u_z_max_m,
                                m.distal_shear_ratio, shear_factor, joints)

    # ---- the targets ------------------------------------------------------------

    def target(self, value, kind=None):
        """The target of one solve: ``kind`` "k" (value = k) or "probability" (value =
        p_fail); by default ``reliability.target``."""
        return make_target(kind or self.reliability.target, value, self.topology.probability,
                           self.material)

    def targets(self, k_values=None, p_fail_values=None):
        """The targets of a sweep: ``k_values``, or ``p_fail_values`` from the loosest to
        the tightest (each warm-started from the previous design); neither given: the
        spec's, as ``reliability.target`` says."""
        if k_values is None and p_fail_values is None:
            if self.reliability.target == "k":
                k_values = self.reliability.k_values
            else:
                p_fail_values = self.reliability.p_fail_values
        if p_fail_values is None:
            return [KTarget(k) for k in k_values]
        return [self.target(p, "probability") for p in sorted(p_fail_values, reverse=True)]


def _with(source, table, **changes):
    """``source`` with some fields of one table changed: fields that no table check derives
    from another (``dataclasses.replace`` does not run the spec's checks)."""
    return replace(source, **{table: replace(getattr(source, table), **changes)})


def with_element_size(source, h):
    """A spec (or inputs) at another mesh size; feature sizes the mesh cannot resolve are
    raised to ``design.MIN_FEATURE_ELEMENTS`` elements (quick runs and tests on coarse
    meshes)."""
    link = source.link
    floor = MIN_FEATURE_ELEMENTS * h
    return _with(_with(source, "topology", element_size_m=h), "link",
                 min_member_m=max(link.min_member_m, floor),
                 min_hole_m=max(link.min_hole_m, floor))


def with_thickness(source, thickness):
    """A spec (or inputs) with one link thickness (no candidates left)."""
    return _with(source, "link", thickness_m=float(thickness), thickness_candidates_m=())
