"""The result of problem 1: one type for a judged design (check) and a solved one (solve).

``LengthsResult.to_dict`` is what ``check-lengths --json`` and
``solve-lengths --out`` write (``LengthsResult.write``); ``LengthsResult.from_file``
reads it back and validates it like a spec (every field named in the message), every
key ``to_dict`` writes included: a result read back writes the same bytes again.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import SpecError
from ..files import read_result, write_json
from ..spec import LengthDesign, Table

RESULT_KINDS = ("check", "solve")
WHAT = "a check-lengths or solve-lengths result"


@dataclass
class LengthsResult:
    kind: str                        # check | solve
    design: LengthDesign
    footprint_m2: float
    footprint_kind: str
    footprints_all_readings_m2: dict
    verification: dict               # the judge's verdict (lengths.judge.verify)
    model: dict                      # the model parameters the verdict depends on
    success: bool
    solver: dict | None = None       # solve only
    history: list = field(default_factory=list)
    sampling: tuple | None = None
    nlp_rectangle_center: tuple | None = None
    nlp_samples: int | None = None
    fov_sensitivity: list | None = None
    spec: str = ""
    feasibility_map: object = field(default=None, repr=False, compare=False)  # not written

    @property
    def rectangle(self):
        """The verified W x H rectangle (x_min, x_max, y_min, y_max in m), or None."""
        return self.verification.get("rectangle")

    @property
    def rectangle_fits(self):
        return bool(self.verification.get("rectangle_fits"))

    @property
    def largest_scale(self):
        """Largest s such that an (s W) x (s H) rectangle fits (the judge's bisection)."""
        return self.verification.get("largest_scale")

    def to_dict(self):
        v = self.verification
        out = {
            "problem": "lengths", "kind": self.kind, "success": self.success,
            "design": self.design.to_dict(),
            "footprint_m2": self.footprint_m2, "footprint_kind": self.footprint_kind,
            "footprints_all_readings_m2": self.footprints_all_readings_m2,
            "rectangle_fits": v["rectangle_fits"], "largest_scale": v["largest_scale"],
            "rectangle": v["rectangle"], "limiting_constraint": v["limiting_constraint"],
            "verification": v, "model": self.model, "spec": self.spec,
        }
        if self.kind == "solve":
            out.update(solver=self.solver, history=self.history, sampling=list(self.sampling),
                       nlp_rectangle_center=list(self.nlp_rectangle_center),
                       nlp_samples=self.nlp_samples)
        if self.fov_sensitivity is not None:
            out["fov_sensitivity"] = self.fov_sensitivity
        return out

    def write(self, path):
        """The result as JSON at ``path`` (atomically); returns the dict written."""
        data = self.to_dict()
        write_json(path, data)
        return data

    @classmethod
    def from_dict(cls, data, source="lengths result"):
        t = Table(data, "")
        kind = t.choice("kind", RESULT_KINDS)
        design = LengthDesign.from_dict(t.raw("design"), "design")
        ver = t.table("verification")
        rect = ver.rectangle("rectangle", optional=True)
        fits = ver.boolean("rectangle_fits")
        if fits != (rect is not None):
            raise SpecError(f"{source}: verification.rectangle_fits = {fits} but the rectangle "
                            f"is {'missing' if rect is None else 'given'}")
        ver.number("largest_scale", low=0.0)
        if ver.raw("limiting_constraint") is not None:
            ver.text("limiting_constraint")
        solver = sampling = center = samples = None
        history = t.raw("history", [])
        if kind == "solve":
            solver = t.table("solver").data
            Table(solver, "solver").text("status")
            sampling = t.raw("sampling")
            if not (isinstance(sampling, list) and len(sampling) == 2 and
                    all(isinstance(v, int) and not isinstance(v, bool) and v >= 1
                        for v in sampling)):
                raise SpecError(f"sampling: expected 2 integers >= 1 (samples across the "
                                f"rectangle's width and height), got {sampling!r}")
            t.number_list("nlp_rectangle_center", 2, unit="m")
            center = t.raw("nlp_rectangle_center")
            samples = t.integer("nlp_samples", low=1)
            if not isinstance(history, list):
                raise SpecError(f"history: expected a list, got {type(history).__name__}")
        readings = t.table("footprints_all_readings_m2", {})
        for name in readings.data:
            readings.number(name, low=0.0, unit="m^2")
        fov = t.raw("fov_sensitivity", None)
        if fov is not None:
            t.list_of_tables("fov_sensitivity")
        return cls(kind=kind, design=design,
                   footprint_m2=t.number("footprint_m2", low=0.0, low_open=True, unit="m^2"),
                   footprint_kind=t.text("footprint_kind"),
                   footprints_all_readings_m2=t.raw("footprints_all_readings_m2", {}),
                   verification=ver.data, model=t.table("model", {}).data,
                   success=t.boolean("success"), solver=solver,
                   history=history, sampling=sampling, nlp_rectangle_center=center,
                   nlp_samples=samples, fov_sensitivity=fov, spec=t.text("spec", ""))

    @classmethod
    def from_file(cls, path):
        return read_result(path, "lengths", WHAT, cls.from_dict)
