"""What the commands read: a design to judge, and the lengths the topology problem needs.

The application layer is where problem 1's results become problem 2's input:
the topology problem never imports the link-length problem.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import SpecError
from ..lengths.report import check_design
from ..lengths.result import LengthsResult
from ..topology.robot import Lengths

PAPER = ("paper", "reference")


def load_design(spec, which):
    """``paper`` (the spec's reference design) or a link-length result file."""
    if which in PAPER:
        if spec.reference_design is None:
            raise SpecError("--design paper: the spec has no reference_design (a "
                            "[reference_design] table: l0, l1, l2 and its camera)")
        return spec.reference_design
    path = Path(which)
    if not path.exists():
        raise SpecError(f"--design: {which!r} is neither 'paper' nor an existing file")
    return LengthsResult.from_file(path).design


def topology_lengths(spec, which):
    """Lengths and workspace rectangle for problem 2.

    ``paper``: Table 2 lengths and the rectangle our judge finds for them; or a
    check-lengths / solve-lengths result whose rectangle the judge verified.
    """
    if which in PAPER:
        d = spec.reference_design
        if d is None:
            raise SpecError("--lengths paper: the spec has no reference_design (a "
                            "[reference_design] table: l0, l1, l2 and its camera)")
        report = check_design(spec, d)
        if not report.verification["rectangle_fits"]:
            raise SpecError("--lengths paper: the paper's design has no "
                            f"{spec.requirements.workspace_width_m * 1e3:.0f} x "
                            f"{spec.requirements.workspace_height_m * 1e3:.0f} mm regular "
                            "workspace under the current camera model (check-lengths)")
        return Lengths(d.l0, d.l1, d.l2, report.rectangle, "paper")
    path = Path(which)
    if not path.exists():
        raise SpecError(f"--lengths: {which!r} is neither 'paper' nor an existing file")
    result = LengthsResult.from_file(path)
    if result.rectangle is None:
        raise SpecError(f"{path}: the judge found no {spec.requirements.workspace_width_m:g} x "
                        f"{spec.requirements.workspace_height_m:g} m rectangle for this design "
                        f"(rectangle_fits false): nothing to guarantee stiffness over")
    d = result.design
    return Lengths(d.l0, d.l1, d.l2, result.rectangle, str(path))


def lengths_of(result: LengthsResult, source):
    """Problem 2's input from a link-length result held in memory."""
    if result.rectangle is None:
        raise SpecError(f"{source}: no verified rectangle to design the links for")
    d = result.design
    return Lengths(d.l0, d.l1, d.l2, result.rectangle, source)

