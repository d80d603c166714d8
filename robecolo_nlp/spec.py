"""The problem specification: TOML file -> validated, frozen dataclasses.

Each field of the spec is declared once, in the class bodies below: its
default, unit, allowed range, kind (``physical``: the robot, its camera, its
material and its requirements; ``solver``: how the problems are solved) and a
description.  A declaration (``number``, ``integer``, ``choice``, ...) becomes
the dataclass field and the pydantic type that validates it; ``parse_spec``
validates a whole TOML document with pydantic and turns the first error into
a one-line ``SpecError`` that names the dotted field, the value given and what
is allowed, e.g.::

    spec field topology.element_size_m = 1e+308: must be in [0.0001, 0.02] m

The classes are frozen standard-library dataclasses (``dataclasses.replace``
and ``dataclasses.asdict`` work on them; constructing or replacing one in code
does not validate, reading a spec does).  ``fields()`` lists every declared
field by dotted name; ``spec_reference.markdown()`` renders them.

``Table`` is the field-by-field reader of the result files (JSON) and of the
command-line options that override a spec key (``RULES``, taken from the same
declarations).
"""
import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, Optional, Union

from pydantic import (AfterValidator, BeforeValidator, ConfigDict, Discriminator, Field, Strict,
                      Tag, TypeAdapter, ValidationError)
from pydantic_core import PydanticCustomError

from .errors import SpecError
from .files import shipped_file

#: working-mode name -> (s1, s2): s_i = +1 puts elbow B_i left of A_i -> C
WORKING_MODES = {
    "outer": (1, -1),
    "inner": (-1, 1),
    "same_left": (1, 1),
    "same_right": (-1, -1),
}
#: assembly-mode name -> s_a: +1 puts C left of B1 -> B2
ASSEMBLY_MODES = {"up": 1, "down": -1}
#: readings of the paper's footprint A = L H (docs/MODEL.md section 4)
FOOTPRINT_KINDS = ("paper_half_span", "pentagon", "bounding_box")
CONTROLLERS = ("A", "B")
LEG_NOISE_MODELS = ("along_frame", "box")
#: the reliability targets of problem 2 (docs/MODEL.md section 15)
RELIABILITY_TARGETS = ("k", "probability")
E_DISTRIBUTIONS = ("normal", "lognormal")
#: NLP variables; the camera orientation uses the downward-regular chart of
#: camera.ChartPose (results are reported as ZYZ angles)
DESIGN_VARIABLES = ("l0", "l1", "l2", "xc", "yc", "zc", "tilt_x", "tilt_y", "yaw")
#: topology.verify_grid (and the Monte Carlo grid): points along x and y, at least this many
GRID_MIN_POINTS = 2
#: the largest reliability factor k (P(u > E + k sigma) <= 1/k^2 = 1e-6 by Chebyshev)
K_MAX = 1000.0

PHYSICAL, SOLVER = "physical", "solver"
KINDS = (PHYSICAL, SOLVER)


# --------------------------------------------------------------------------
# Table: the field-by-field reader of result files and command-line values
# --------------------------------------------------------------------------

class Table:
    """A TOML/JSON table being consumed; every reader names the field it checks.

    ``done()`` reports leftover keys as unknown; result files are read without
    it, so that newer results with more keys still read.
    """

    def __init__(self, data, path):
        if not isinstance(data, dict):
            raise SpecError(f"{path or 'spec'}: expected a table, got {type(data).__name__}")
        self.data = dict(data)
        self.path = path
        self.seen = set()

    def _name(self, key):
        return f"{self.path}.{key}" if self.path else key

    def raw(self, key, default=KeyError):
        self.seen.add(key)
        if key not in self.data:
            if default is KeyError:
                raise SpecError(f"{self._name(key)}: missing (required)")
            return default
        return self.data[key]

    def table(self, key, default=KeyError):
        value = self.raw(key, default)
        return Table(value if value is not None else {}, self._name(key))

    def number(self, key, default=KeyError, *, low=None, high=None,
               low_open=False, high_open=False, unit=""):
        value = self.raw(key, default)
        name = self._name(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpecError(f"{name}: expected a number{_unit(unit)}, got {value!r}")
        try:
            value = float(value)
        except OverflowError:
            raise SpecError(f"{name}: must be finite, got {value!r}") from None
        if not math.isfinite(value):
            raise SpecError(f"{name}: must be finite, got {value!r}")
        if low is not None and (value < low or (low_open and value <= low)):
            rel = ">" if low_open else ">="
            raise SpecError(f"{name}: must be {rel} {low}{_unit(unit)}, got {value!r}")
        if high is not None and (value > high or (high_open and value >= high)):
            rel = "<" if high_open else "<="
            raise SpecError(f"{name}: must be {rel} {high}{_unit(unit)}, got {value!r}")
        return value

    def integer(self, key, default=KeyError, *, low=None, high=None):
        value = self.raw(key, default)
        name = self._name(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise SpecError(f"{name}: expected an integer, got {value!r}")
        if low is not None and value < low:
            raise SpecError(f"{name}: must be >= {low}, got {value!r}")
        if high is not None and value > high:
            raise SpecError(f"{name}: must be <= {high}, got {value!r}")
        return value

    def choice(self, key, allowed, default=KeyError):
        value = self.raw(key, default)
        if value not in allowed:
            raise SpecError(f"{self._name(key)}: {value!r} is not allowed; "
                            f"choose one of {', '.join(map(repr, allowed))}")
        return value

    def boolean(self, key, default=KeyError):
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise SpecError(f"{self._name(key)}: expected true or false, got {value!r}")
        return value

    def number_list(self, key, length, default=KeyError, **kw):
        value = self.raw(key, default)
        name = self._name(key)
        if not isinstance(value, list) or len(value) != length:
            raise SpecError(f"{name}: expected a list of {length} numbers, got {value!r}")
        sub = Table({str(i): v for i, v in enumerate(value)}, name)
        return tuple(sub.number(str(i), **kw) for i in range(length))

    def text(self, key, default=KeyError):
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise SpecError(f"{self._name(key)}: expected a string, got {value!r}")
        return value

    def list_of_tables(self, key, default=KeyError):
        value = self.raw(key, default)
        if not isinstance(value, list):
            raise SpecError(f"{self._name(key)}: expected a list, got {type(value).__name__}")
        return [Table(v, f"{self._name(key)}[{i}]") for i, v in enumerate(value)]

    def matrix(self, key, shape, **kw):
        """A nested list of finite numbers of the given shape, as a NumPy array."""
        import numpy as np

        value = self.raw(key)
        name = self._name(key)
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise SpecError(f"{name}: expected a {shape[0]} x {shape[1]} table of numbers") from None
        if arr.shape != tuple(shape) or isinstance(value, (str, bytes)):
            raise SpecError(f"{name}: expected a {shape[0]} x {shape[1]} table of numbers, "
                            f"got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise SpecError(f"{name}: every entry must be finite (got NaN or inf)")
        if any(isinstance(v, bool) for row in value for v in (row if isinstance(row, list) else [row])):
            raise SpecError(f"{name}: expected numbers, got true/false")
        return arr

    def rectangle(self, key, optional=False):
        """A rectangle {x_min, x_max, y_min, y_max} (m), finite and non-empty, or None."""
        if optional and self.raw(key, None) is None:
            return None
        r = self.table(key)
        values = {k: r.number(k, unit="m") for k in ("x_min", "x_max", "y_min", "y_max")}
        for lo, hi in (("x_min", "x_max"), ("y_min", "y_max")):
            if not values[lo] < values[hi]:
                raise SpecError(f"{r.path}: {lo} = {values[lo]} must be below {hi} = "
                                f"{values[hi]}")
        return values

    def done(self):
        unknown = sorted(set(self.data) - self.seen)
        if unknown:
            allowed = ", ".join(sorted(self.seen))
            raise SpecError(f"{self.path or 'spec'}: unknown key(s) {', '.join(unknown)}; "
                            f"allowed keys are: {allowed}")


def _unit(unit):
    return f" ({unit})" if unit else ""


# --------------------------------------------------------------------------
# declarations
# --------------------------------------------------------------------------

def _fmt(x):
    """A number as short as it reads back exactly (0.0001, 1e+08, 2.5)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            return repr(x)
        short = f"{x:g}"
        return short if float(short) == x else repr(x)
    return repr(x)


def _shown(value, limit=60):
    """A value as the message quotes it: numbers short, strings and containers as repr
    (a tuple, validated from a TOML list, as that list)."""
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(value, float):
        text = _fmt(value)
        if text.lstrip("-").isdigit():     # 3.0 is not the integer 3
            text = repr(value)
    else:
        text = _fmt(value) if isinstance(value, bool) else repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


@dataclass(frozen=True)
class Range:
    """An interval of numbers: ``ge``/``gt`` below, ``le``/``lt`` above (pydantic's names)."""

    ge: float = None
    gt: float = None
    le: float = None
    lt: float = None
    label: str = None            # how the interval reads when its ends are not round numbers

    @property
    def low(self):
        return self.gt if self.gt is not None else self.ge

    @property
    def high(self):
        return self.lt if self.lt is not None else self.le

    def contains(self, x):
        return ((self.ge is None or x >= self.ge) and (self.gt is None or x > self.gt)
                and (self.le is None or x <= self.le) and (self.lt is None or x < self.lt))

    def constraints(self):
        return {k: getattr(self, k) for k in ("ge", "gt", "le", "lt")
                if getattr(self, k) is not None}

    def text(self, unit=""):
        """``[0.0001, 0.02] m``, ``(0, 0.5)``."""
        if self.label:
            return self.label + (f" {unit}" if unit else "")
        lo = "(" if self.gt is not None or self.low is None else "["
        hi = ")" if self.lt is not None or self.high is None else "]"
        low = "-inf" if self.low is None else _fmt(self.low)
        high = "inf" if self.high is None else _fmt(self.high)
        return f"{lo}{low}, {high}{hi}" + (f" {unit}" if unit else "")

    def table_rule(self, unit=""):
        """The same interval as keyword arguments of ``Table.number``."""
        rule = {}
        if self.low is not None:
            rule.update(low=self.low, low_open=self.gt is not None)
        if self.high is not None:
            rule.update(high=self.high, high_open=self.lt is not None)
        if unit:
            rule["unit"] = unit
        return rule


class _NoDefault:
    def __repr__(self):
        return "NO_DEFAULT"


#: the default of a field that has none in Python either (LengthDesign, Pose)
NO_DEFAULT = _NoDefault()


@dataclass(eq=False)
class Decl:
    """One declared field: everything the parser, the reference and the tests know of it.

    ``annotation`` is the pydantic type that validates the TOML value;
    ``allowed`` says what is allowed at each depth (the field, an entry of its
    list, an entry of that entry).
    """

    kind: str
    doc: str
    annotation: object
    type_text: str
    allowed: tuple
    default: object = NO_DEFAULT
    factory: object = None
    unit: str = ""
    range: Range = None          # of the number, or of each number of a list or table
    required: bool = False       # the TOML must give it (the Python default still exists)
    table: type = None           # the declared class of a nested table (or list of tables)
    keys: tuple = ()             # names of the entries of a fixed list given as a table
    options: tuple = ()          # the allowed strings of a choice
    derived: str = ""            # not an input: why, and what to give instead
    internal: bool = False       # not an input and not documented (source, extra)
    name: str = ""
    owner: type = None

    @property
    def is_input(self):
        return not (self.derived or self.internal)

    def default_value(self):
        return self.factory() if self.factory is not None else self.default


def _fail(text, key=None, value=dataclasses.MISSING):
    """A validation error with our own one-line text (``key``: the field inside the table)."""
    ctx = {"text": text}
    if key is not None:
        ctx["key"] = key
    if value is not dataclasses.MISSING:
        ctx["value"] = _shown(value)
    return PydanticCustomError("spec", "{text}", ctx)


def _num_type(r, integer=False, checks=()):
    if integer:
        base = Annotated[int, Strict(), Field(**r.constraints())]
    else:
        base = Annotated[float, Strict(), Field(allow_inf_nan=False, **r.constraints())]
    for check in checks:
        base = Annotated[base, AfterValidator(check)]
    return base


def _number_text(r, unit, integer=False):
    return f"{'a whole number' if integer else 'a number'} in {r.text(unit)}"


def _length_text(length):
    lo, hi = length
    return f"{lo}" if lo == hi else f"{lo} to {hi}"


def _check(fn):
    """An AfterValidator body from ``fn(value) -> error text | None``."""
    def run(value):
        text = fn(value)
        if text:
            raise _fail(text, value=value)
        return value
    return run


def number(default, kind, unit="", *, ge=None, gt=None, le=None, lt=None, label=None, doc,
           required=False, checks=(), optional=False):
    """A real number in a range (``optional``: or absent, None)."""
    r = Range(ge=ge, gt=gt, le=le, lt=lt, label=label)
    ann = _num_type(r, checks=[_check(c) for c in checks])
    text = _number_text(r, unit)
    if optional:
        ann = Optional[ann]
    return Decl(kind, doc, ann, "number", (text,), default=default, unit=unit, range=r,
                required=required)


def integer(default, kind, *, ge, le, doc, required=False, unit=""):
    r = Range(ge=ge, le=le)
    return Decl(kind, doc, _num_type(r, integer=True), "integer",
                (_number_text(r, unit, integer=True),), default=default, unit=unit, range=r,
                required=required)


def flag(default, kind, *, doc):
    return Decl(kind, doc, Annotated[bool, Strict()], "true/false", ("true or false",),
                default=default)


def choice(default, options, kind, *, doc):
    options = tuple(options)
    return Decl(kind, doc, Literal[options], "one of " + ", ".join(options),
                ("one of " + ", ".join(map(repr, options)),), default=default, options=options)


def text(default, kind, *, doc):
    return Decl(kind, doc, Annotated[str, Strict()], "string", ("a string",), default=default)


def numbers(default, kind, unit="", *, ge=None, gt=None, le=None, lt=None, label=None,
            length, doc, integer_items=False, checks=(), required=False):
    """A list of numbers (a tuple in Python); ``length`` = (fewest, most) entries."""
    r = Range(ge=ge, gt=gt, le=le, lt=lt, label=label)
    item = _num_type(r, integer=integer_items)
    ann = Annotated[tuple[item, ...], Field(min_length=length[0], max_length=length[1])]
    for c in checks:
        ann = Annotated[ann, AfterValidator(_check(c))]
    what = "whole numbers" if integer_items else "numbers"
    each = _number_text(r, unit, integer_items)
    return Decl(kind, doc, ann, f"list of {_length_text(length)} {what}",
                (f"a list of {_length_text(length)} {what}, each {each}", each),
                default=tuple(default), unit=unit, range=r, required=required)


def _table_hooks(cls):
    """The pydantic type of a declared table: its class between our before and after hooks."""
    return Annotated[cls, BeforeValidator(cls.__spec_pre__), AfterValidator(cls.__spec_post__)]


def table(cls, kind, *, doc, required=False, optional=False, bare=False):
    """A nested table of declared fields: by default the class's defaults (``optional``:
    None when absent; ``bare``: no default in Python either)."""
    ann = _table_hooks(cls)
    if optional:
        return Decl(kind, doc, Optional[ann], "table", ("a table",), default=None,
                    required=required, table=cls)
    return Decl(kind, doc, ann, "table", ("a table",), factory=None if bare else cls,
                required=required, table=cls)


def tables(cls, kind, *, length, doc):
    """A list of tables of one declared class (a tuple in Python)."""
    ann = Annotated[tuple[_table_hooks(cls), ...],
                    Field(min_length=length[0], max_length=length[1])]
    return Decl(kind, doc, ann, f"list of {_length_text(length)} tables",
                (f"a list of {_length_text(length)} tables", "a table"), default=(),
                table=cls)


def derived(default, *, doc, instead, annotation=object):
    """An attribute computed from other fields; giving it in the TOML is refused."""
    return Decl(SOLVER, doc, annotation, "derived", ("",), default=default, derived=instead)


def internal(default=NO_DEFAULT, *, factory=None, annotation=object):
    return Decl(SOLVER, "", annotation, "", ("",), default=default, factory=factory,
                internal=True)


def spec_table(*, moved=None, pre=None, post=None, passthrough=()):
    """Make a class of declarations a frozen dataclass that pydantic validates.

    ``moved``: old key -> what became of it (a one-line refusal); ``pre(data) -> data``
    reshapes the TOML table before validation, ``post(obj) -> obj`` checks or
    completes the validated object; ``passthrough``: keys kept for ``pre``.
    """
    def wrap(cls):
        decls = {}
        for name in list(cls.__dict__.get("__annotations__", {})):
            decl = cls.__dict__.get(name)
            if not isinstance(decl, Decl):
                continue
            decl.name, decl.owner = name, cls
            decls[name] = decl
            cls.__annotations__[name] = decl.annotation
            if decl.factory is not None:
                setattr(cls, name, dataclasses.field(default_factory=decl.factory))
            elif decl.default is not NO_DEFAULT:
                setattr(cls, name, dataclasses.field(default=decl.default))
            else:
                delattr(cls, name)
        cls.__pydantic_config__ = ConfigDict(extra="forbid", frozen=True)
        cls = dataclass(frozen=True)(cls)
        cls.__spec_decls__ = decls
        cls.__spec_moved__ = dict(moved or {})
        inputs = tuple(sorted([n for n, d in decls.items() if d.is_input] + list(passthrough)))

        def before(data):
            if not isinstance(data, dict):
                return data           # pydantic says "expected a table"
            for key in data:
                if key in cls.__spec_moved__:
                    raise _fail(cls.__spec_moved__[key], key=key)
                d = decls.get(key)
                if d is not None and d.derived:
                    raise _fail(f"not an input; {d.derived}", key=key)
            unknown = sorted(str(k) for k in data if k not in inputs)
            if unknown:
                raise _fail(f"unknown key(s) {', '.join(unknown)}; "
                            f"allowed keys are: {', '.join(inputs)}")
            for name, d in decls.items():
                if d.required and name not in data:
                    raise _fail("missing (required); expected {allowed}", key=name)
            return pre(dict(data)) if pre else data

        def after(obj):
            return post(obj) if post else obj

        cls.__spec_pre__ = staticmethod(before)
        cls.__spec_post__ = staticmethod(after)
        return cls
    return wrap


def _set(obj, **values):
    """Complete a freshly validated (frozen) object."""
    for k, v in values.items():
        object.__setattr__(obj, k, v)
    return obj


# --------------------------------------------------------------------------
# the spec, field by field
# --------------------------------------------------------------------------

P, S = PHYSICAL, SOLVER
_LENGTH = dict(gt=0.0, le=10.0)                 # a robot length: above 0, at most 10 m
_ANGLE = dict(ge=-2 * math.pi, le=2 * math.pi,  # an angle: at most one turn either way
              label="[-2 pi, 2 pi]")
_NOISE = dict(ge=1e-3, le=10.0)                 # image noise of a feature (px)
_STIFFNESS = dict(ge=1e2, le=1e12)              # a joint stiffness (N m/rad or N/m)
_BETA = dict(ge=0.0, le=1024.0)                 # a projection sharpness


@spec_table()
class RobotSpec:
    working_mode: str = choice("outer", WORKING_MODES, P, doc=(
        "Working mode of the two legs: s_i = +1 puts elbow B_i left of A_i -> C; outer = "
        "(+1, -1), inner = (-1, +1), same_left = (+1, +1), same_right = (-1, -1)."))
    assembly_mode: str = choice("up", ASSEMBLY_MODES, P, doc=(
        "Assembly mode: up puts C left of B1 -> B2 (above the elbows), down below them."))
    distal_diameter_m: float = number(0.08, P, "m", ge=1e-3, le=1.0, required=True, doc=(
        "Diameter of the cylindrical distal legs (paper Section 3.3: 80 mm); from a 1 mm rod "
        "to a 1 m tube."))
    distal_wall_thickness_m: Optional[float] = number(None, P, "m", ge=1e-4, le=0.5,
                                                      optional=True, doc=(
        "Wall thickness of hollow distal legs; absent: solid legs."))
    leg_axis_height_m: float = number(0.0, P, "m", ge=-1.0, le=1.0, doc=(
        "Height of the leg axes above the plane of the end-effector (0: coplanar); within "
        "1 m either way."))
    base_clearance_m: float = number(0.1, P, "m", ge=0.0, le=10.0, doc=(
        "Smallest distance kept between C and the motor axes A1, A2 (ours); 0 keeps none, "
        "10 m is the largest robot considered."))

    @property
    def mode_signs(self):
        return WORKING_MODES[self.working_mode]

    @property
    def assembly_sign(self):
        return ASSEMBLY_MODES[self.assembly_mode]


@spec_table()
class CameraSpec:
    width_px: int = integer(1920, P, ge=1, le=100_000, unit="px", required=True, doc=(
        "Sensor width (Toshiba BU238M: 1920 px); at most 100 000 px."))
    height_px: int = integer(1200, P, ge=1, le=100_000, unit="px", required=True, doc=(
        "Sensor height (1200 px)."))
    focal_length_m: float = number(0.008, P, "m", ge=1e-3, le=1.0, required=True, doc=(
        "Lens focal length (8 mm); from 1 mm to 1 m."))
    pixel_pitch_m: float = number(7.698e-6, P, "m", ge=1e-7, le=1e-3, required=True, doc=(
        "Pixel pitch (ours: 7.698 um gives the paper's 60 deg vertical field with the 8 mm "
        "lens); from 0.1 um to 1 mm."))
    outline_polygon_sides: int = integer(8, S, ge=3, le=64, doc=(
        "Sides of the polygon that stands for a distal leg's circular outline in the image."))

    @property
    def focal_length_px(self):
        return self.focal_length_m / self.pixel_pitch_m

    @property
    def field_of_view_deg(self):
        f = self.focal_length_m / self.pixel_pitch_m
        return (2 * math.degrees(math.atan(0.5 * self.width_px / f)),
                2 * math.degrees(math.atan(0.5 * self.height_px / f)))

    def with_vertical_fov(self, fov_deg):
        """Same sensor and lens, pixel pitch changed to give this vertical field."""
        f_px = 0.5 * self.height_px / math.tan(math.radians(fov_deg) / 2)
        return dataclasses.replace(self, pixel_pitch_m=self.focal_length_m / f_px)


@spec_table()
class Pose:
    """Camera pose: position (m) and ZYZ Euler angles (rad), R = Rz(phi) Ry(theta) Rz(psi).

    Entries may be floats or CasADi symbols; ``model.camera`` turns a pose into
    a rotation.
    """

    xc: float = number(NO_DEFAULT, P, "m", ge=-10.0, le=10.0, required=True,
                       doc="Camera centre x in the base frame; within 10 m of the origin.")
    yc: float = number(NO_DEFAULT, P, "m", ge=-10.0, le=10.0, required=True,
                       doc="Camera centre y in the base frame; within 10 m of the origin.")
    zc: float = number(NO_DEFAULT, P, "m", **_LENGTH, required=True,
                       doc="Camera height above the plane of the robot: above 0, at most 10 m.")
    phi: float = number(NO_DEFAULT, P, "rad", **_ANGLE, required=True,
                        doc="First ZYZ Euler angle (about z), at most one turn either way.")
    theta: float = number(NO_DEFAULT, P, "rad", **_ANGLE, required=True,
                          doc="Second ZYZ Euler angle (about y); pi looks straight down.")
    psi: float = number(NO_DEFAULT, P, "rad", **_ANGLE, required=True,
                        doc="Third ZYZ Euler angle (about z), at most one turn either way.")

    def as_tuple(self):
        return (self.xc, self.yc, self.zc, self.phi, self.theta, self.psi)


@spec_table()
class LengthDesign:
    """Decision of the link-length problem: lengths (m) and camera pose."""

    l0: float = number(NO_DEFAULT, P, "m", **_LENGTH, required=True,
                       doc="Base length A1A2 (paper Table 2: 0.125 m); above 0, at most 10 m.")
    l1: float = number(NO_DEFAULT, P, "m", **_LENGTH, required=True,
                       doc="Proximal link length (Table 2: 0.280 m); above 0, at most 10 m.")
    l2: float = number(NO_DEFAULT, P, "m", **_LENGTH, required=True,
                       doc="Distal link length (Table 2: 0.400 m); above 0, at most 10 m.")
    camera: Pose = table(Pose, P, required=True, bare=True,
                         doc="Camera pose (paper Table 3).")

    def to_dict(self):
        c = self.camera
        return {"l0": self.l0, "l1": self.l1, "l2": self.l2,
                "camera": {"xc": c.xc, "yc": c.yc, "zc": c.zc,
                           "phi": c.phi, "theta": c.theta, "psi": c.psi}}

    @classmethod
    def from_dict(cls, data, path="design"):
        """A design read field by field (result files, runner cases), by the declared ranges."""
        t = Table(data, path)
        lengths = {k: t.number(k, **_rule(cls, k)) for k in ("l0", "l1", "l2")}
        cam = t.table("camera")
        pose = Pose(*(cam.number(k, **_rule(Pose, k))
                      for k in ("xc", "yc", "zc", "phi", "theta", "psi")))
        cam.done()
        t.done()
        return cls(camera=pose, **lengths)


@spec_table()
class PixelNoise:
    """Image noise given per feature (the table form of requirements.pixel_noise_px)."""

    leg_edges: float = number(0.1, P, "px", **_NOISE, required=True, doc=(
        "Noise of the detected leg edges (controller B's features)."))
    end_effector: float = number(0.1, P, "px", **_NOISE, required=True, doc=(
        "Noise of the detected end-effector point (controller A's feature)."))


def _pixel_noise_type():
    plain = number(0.1, P, "px", **_NOISE, doc="").annotation
    return Annotated[Union[Annotated[plain, Tag("<number>")],
                           Annotated[_table_hooks(PixelNoise), Tag("<table>")]],
                     Discriminator(lambda v: "<table>" if isinstance(v, (dict, PixelNoise))
                                   else "<number>")]


def _loads_from_table(value):
    """requirements.loads_N = {f1 = [...], f2 = [...]} -> [f1, f2]."""
    if isinstance(value, (tuple, list)):
        return value
    if not isinstance(value, dict):
        raise _fail("expected {allowed}", value=value)
    unknown = sorted(str(k) for k in value if k not in ("f1", "f2"))
    if unknown:
        raise _fail(f"unknown key(s) {', '.join(unknown)}; allowed keys are: f1, f2")
    for k in ("f1", "f2"):
        if k not in value:
            raise _fail("missing (required); expected {allowed}", key=k)
    return [value["f1"], value["f2"]]


def _loads():
    r = Range(ge=-1e5, le=1e5)
    one = Annotated[tuple[_num_type(r), ...], Field(min_length=3, max_length=3)]
    ann = Annotated[tuple[one, one], BeforeValidator(_loads_from_table)]
    each = _number_text(r, "N or N m")
    return Decl(P, (
        "The two in-plane load cases at C, f1 and f2, each [Fx (N), Fy (N), Mz (N m)] "
        "(paper Table 1: 20 N along x0, 20 N along y0); every entry within 1e5 N (N m)."),
        ann, "table {f1, f2} of 3 numbers",
        (f"a table {{f1 = [Fx, Fy, Mz], f2 = [Fx, Fy, Mz]}} of numbers in {r.text('N or N m')}",
         f"a list of 3 numbers [Fx, Fy, Mz], each {each}", each),
        default=((20.0, 0.0, 0.0), (0.0, 20.0, 0.0)), unit="N or N m", range=r, required=True,
        keys=("f1", "f2"))


def _requirements_post(r):
    if isinstance(r.pixel_noise_px, PixelNoise):
        return _set(r, pixel_noise_px=r.pixel_noise_px.leg_edges,
                    end_effector_noise_override_px=r.pixel_noise_px.end_effector)
    return r


@spec_table(post=_requirements_post)
class Requirements:
    workspace_width_m: float = number(0.8, P, "m", ge=1e-3, le=10.0, required=True, doc=(
        "Width (along x0) of the rectangular workspace the robot must cover (Table 1: 800 mm)."))
    workspace_height_m: float = number(0.2, P, "m", ge=1e-3, le=10.0, required=True, doc=(
        "Height (along y0) of the workspace rectangle (Table 1: 200 mm)."))
    pixel_noise_px: float = Decl(
        P, ("Image noise of the features: one number for all, or a table {leg_edges, "
            "end_effector} (the attribute is the leg-edge value, `end_effector_noise_px` "
            "the other); from 0.001 px to 10 px (Table 1: 0.1 px)."),
        _pixel_noise_type(), "number or table {leg_edges, end_effector}",
        (f"a number in {Range(**_NOISE).text('px')} or a table {{leg_edges, end_effector}}",),
        default=0.1, unit="px", range=Range(**_NOISE), required=True, table=PixelNoise)
    max_position_error_m: float = number(0.0005, P, "m", ge=1e-6, le=1.0, required=True, doc=(
        "Largest end-effector position error from the image noise (C4; Table 1: 0.5 mm); "
        "from 1 um to 1 m."))
    controller: str = choice("B", CONTROLLERS, P, doc=(
        "Error model of C4: B observes the leg lines, A the end-effector point."))
    leg_noise_model: str = choice("along_frame", LEG_NOISE_MODELS, P, doc=(
        "How the pixel noise moves a leg line: along_frame (paper Fig. 3) or box "
        "(+-noise in u and v)."))
    sin_xi_min: float = number(0.1, P, gt=0.0, le=1.0, required=True, doc=(
        "Smallest sine of the angle between the legs seen by the camera (C5)."))
    type1_sin_min: float = number(0.05, P, ge=0.0, le=1.0, doc=(
        "Smallest sine kept from Type-1 singularities (ours: 0.05, 2.9 deg); 0 keeps none."))
    loads_N: tuple = _loads()
    u_max_m: float = number(0.0002, P, "m", ge=1e-6, le=1.0, required=True, doc=(
        "Largest in-plane deflection of C under a load case (Table 1: 0.2 mm); from 1 um to "
        "1 m."))
    vertical_load_N: float = number(20.0, P, "N", ge=1e-3, le=1e5, doc=(
        "Vertical load F_z at C along z0 (Section 2.3: 20 N); from 1 mN to 1e5 N."))
    u_z_max_m: float = number(0.0005, P, "m", ge=1e-6, le=0.1, doc=(
        "Largest vertical sag |w_C| under vertical_load_N (Section 2.3: about 500 um); "
        "from 1 um to 10 cm."))
    end_effector_noise_override_px: Optional[float] = derived(None, doc=(
        "The end-effector noise when requirements.pixel_noise_px is a table (None: the same "
        "as pixel_noise_px)."), instead=(
        "give requirements.pixel_noise_px = {leg_edges = ..., end_effector = ...}"))

    @property
    def end_effector_noise_px(self):
        """Image noise of the end-effector point (px): pixel_noise_px unless given apart."""
        if self.end_effector_noise_override_px is None:
            return self.pixel_noise_px
        return self.end_effector_noise_override_px


def _ordered_pair(pair):
    if pair[0] > pair[1]:
        return f"lower bound {_fmt(pair[0])} exceeds upper bound {_fmt(pair[1])}"
    return None


def _bound(default, unit, rng, doc):
    d = numbers(default, S, unit, length=(2, 2), checks=(_ordered_pair,), doc=doc, **rng)
    d.type_text = "[lower, upper]"
    d.allowed = (f"a list [lower, upper] of numbers in {d.range.text(unit)}",) + d.allowed[1:]
    return d


_TILT = dict(gt=-math.pi / 2, lt=math.pi / 2, label="(-pi/2, pi/2)")


@spec_table()
class DesignBounds:
    """Bounds [lower, upper] of the NLP variables of the link-length problem."""

    l0: tuple = _bound((0.1, 1.0), "m", _LENGTH, "Base length l0 (ours: at least two motor "
                       "housings side by side, 0.1 m).")
    l1: tuple = _bound((0.05, 1.0), "m", _LENGTH, "Proximal link length l1.")
    l2: tuple = _bound((0.05, 1.5), "m", _LENGTH, "Distal link length l2.")
    xc: tuple = _bound((-0.5, 0.5), "m", dict(ge=-10.0, le=10.0), "Camera centre x.")
    yc: tuple = _bound((-0.5, 1.5), "m", dict(ge=-10.0, le=10.0), "Camera centre y.")
    zc: tuple = _bound((0.2, 3.0), "m", _LENGTH, "Camera height.")
    tilt_x: tuple = _bound((-0.6, 0.6), "rad", _TILT, (
        "Camera tilt about x in the downward-regular chart (singular at 90 deg)."))
    tilt_y: tuple = _bound((-0.6, 0.6), "rad", _TILT, "Camera tilt about y in the same chart.")
    yaw: tuple = _bound((-math.pi, math.pi), "rad", _ANGLE, "Camera yaw about its axis.")


@spec_table()
class LengthProblemSpec:
    footprint: str = choice("paper_half_span", FOOTPRINT_KINDS, S, doc=(
        "Reading of the paper's footprint A = L H (docs/MODEL.md section 4); paper_half_span "
        "(l0 + 2 l1) l2 / 2 gives Table 2's 0.1372 m^2."))
    sampling: tuple = numbers((9, 3), S, ge=2, le=1000, length=(2, 2), integer_items=True,
                              doc="Constraint samples along x and y of the workspace rectangle.")
    max_iter: int = integer(1000, S, ge=1, le=1_000_000, doc="NLP iterations per solve.")
    max_refinements: int = integer(3, S, ge=0, le=20, doc=(
        "Exchange rounds against the fine-grid judge (points it finds infeasible are added)."))
    verify_step_m: float = number(0.002, S, "m", gt=0.0, le=0.05, doc=(
        "Grid step of the fine-grid judge that verifies a design; above 0, at most 5 cm."))
    ks_aggregation: float = number(2000.0, S, ge=0.0, le=1e6, doc=(
        "KS aggregation sharpness of the NLP's smooth maxima."))
    camera_regularization: float = number(0.0, S, "m^2/m", ge=0.0, le=1e3, doc=(
        "Weight of the preference for a low, level camera added to the footprint "
        "(docs/MODEL.md, camera regularisation); 0: none."))
    smooth_abs_m_per_px: float = number(1e-5, S, "m/px", ge=0.0, le=1.0, doc=(
        "Smoothing of |.| in the NLP's error bound; 0: the exact |.|."))
    smooth_corner_px: float = number(5.0, S, "px", ge=0.0, le=1000.0, doc=(
        "Smoothing of the image-outline corners in the NLP; 0: sharp."))
    bounds: DesignBounds = table(DesignBounds, S, doc=(
        "Bounds of the NLP variables; a variable not listed keeps its default bounds."))
    starts: tuple = tables(LengthDesign, S, length=(0, 100), doc=(
        "Start designs of the NLP, each a table like reference_design (none: the built-in "
        "starts)."))

    @property
    def lower(self):
        """Lower bounds of the NLP variables, in the order of DESIGN_VARIABLES."""
        return tuple(getattr(self.bounds, v)[0] for v in DESIGN_VARIABLES)

    @property
    def upper(self):
        return tuple(getattr(self.bounds, v)[1] for v in DESIGN_VARIABLES)


@spec_table()
class MaterialSpec:
    """Acetylated beech (paper Section 4.2); density is our choice."""

    E_mean_Pa: float = number(12772e6, P, "Pa", ge=1e8, le=1e12, required=True, doc=(
        "Mean Young's modulus of the links (Section 4.2: 12 772 MPa); from 0.1 GPa (soft "
        "polymers, foams) to 1 TPa (diamond)."))
    E_std_Pa: float = number(2043.5e6, P, "Pa", ge=0.0, le=1e12, required=True, doc=(
        "Standard deviation of each modulus (Section 4.2: 2043.5 MPa); 0: deterministic."))
    poisson: float = number(0.3, P, ge=0.0, lt=0.5, required=True, doc=(
        "Poisson's ratio of the isotropic board; from 0 up to (not including) 0.5 "
        "(incompressible)."))
    density_kg_m3: float = number(720.0, P, "kg/m^3", ge=50.0, le=20000.0, required=True,
                                  doc=("Density (ours: beech at 12 % moisture); from 50 kg/m^3 "
                                       "(foams) to 20 000 kg/m^3 (tungsten)."))
    E_distribution: str = choice("normal", E_DISTRIBUTIONS, P, doc=(
        "Law of each of the four moduli (independent, same mean and sd): normal (the paper; "
        "redrawn at or below E_floor_fraction * mean) or lognormal (JCSS)."))
    E_floor_fraction: float = number(0.05, P, ge=0.0, le=0.5, doc=(
        "Normal draws at or below this fraction of the mean are redrawn (a truncated normal)."))
    distal_shear_ratio: float = number(1.0 / 16.0, P, ge=0.01, le=0.5, doc=(
        "G / E of the distal legs along the grain, for their torsion (EN 338: 1/16; "
        "docs/MODEL.md 18)."))
    model: str = choice("isotropic", ("isotropic", "laminate"), P, doc=(
        "Make-up of the proximal links: isotropic (one board: E_mean_Pa, poisson) or laminate "
        "(glued beech plies, docs/MODEL.md 17; E_mean_Pa the mean of the factor that scales "
        "all their moduli)."))
    ply_angles_deg: tuple = numbers((0.0, 45.0, -45.0, 0.0, -45.0, 45.0, 0.0), P, "deg",
                                    ge=-90.0, le=90.0, length=(1, 40), doc=(
        "Laminate: grain angle of each ply to the link's axis, bottom to top (paper "
        "Section 5.1)."))
    ply_thickness_m: float = number(0.007, P, "m", ge=5e-4, le=0.1, doc=(
        "Laminate: thickness of one ply (7 plies x 7 mm = 49 mm; link.thickness_m must "
        "agree)."))
    ply_plane: str = choice("LT", ("LT", "LR"), P, doc=(
        "Laminate: the plies' plane, LT (flat-sawn) or LR (quarter-sawn)."))


def _increasing(values):
    if any(b1 > b2 for b1, b2 in zip(values, values[1:])):
        return "must not decrease"
    return None


def _distinct(values):
    return "each candidate once" if len(set(values)) != len(values) else None


def _cell_ratio(value):
    if 0.0 < value < 1.0:
        return ("must be 0 (one design variable per element) or >= 1 (cells at most a "
                "filter radius wide)")
    return None


_THICKNESS = Range(ge=0.001, le=0.5)


def _thickness_type():
    one = _num_type(_THICKNESS)
    many = Annotated[tuple[one, ...], Field(min_length=1, max_length=12),
                     AfterValidator(_check(_distinct))]
    return Annotated[Union[Annotated[one, Tag("<number>")], Annotated[many, Tag("<list>")]],
                     Discriminator(lambda v: "<list>" if isinstance(v, (list, tuple))
                                   else "<number>")]


def _link_post(link):
    if link.hole_diameter_m >= link.width_m:
        raise _fail(f"must be smaller than link.width_m = {_fmt(link.width_m)}",
                    key="hole_diameter_m", value=link.hole_diameter_m)
    if isinstance(link.thickness_m, tuple):
        return _set(link, thickness_m=link.thickness_m[0],
                    thickness_candidates_m=link.thickness_m if len(link.thickness_m) > 1 else ())
    return link


@spec_table(post=_link_post)
class LinkSpec:
    """The proximal links as the workshop cuts them: their outline, board, smallest features
    and the cutter's tolerance (paper Section 4.3; ours where the paper is silent)."""

    width_m: float = number(0.081, P, "m", ge=1e-3, le=1.0, doc=(
        "Width of the stadium outline of a proximal link (ours)."))
    hole_diameter_m: float = number(0.06, P, "m", ge=1e-3, le=1.0, doc=(
        "Diameter of the joint holes; smaller than width_m."))
    ring_width_m: float = number(0.006, P, "m", ge=0.0, le=0.5, doc=(
        "Width of the solid ring kept around each joint hole (ours: >= min_member_m)."))
    thickness_m: float = Decl(
        P, ("Board thickness of the links, or a list of 1 to 12 candidates (each solved, the "
            "lightest part that meets every requirement kept; the attribute is the first, "
            "`thickness_candidates_m` all of them)."),
        _thickness_type(), "number or list of 1 to 12 numbers",
        (f"a number in {_THICKNESS.text('m')} or a list of 1 to 12 such numbers",
         _number_text(_THICKNESS, "m")),
        default=0.05, unit="m", range=_THICKNESS)
    thickness_candidates_m: tuple = derived((), doc=(
        "The candidate thicknesses when link.thickness_m is a list of two or more."),
        instead="give link.thickness_m = [..] (a list of candidates)")
    min_member_m: float = number(0.006, P, "m", ge=1e-4, le=0.5, doc=(
        "Smallest member width the part may have (ours: a 6 mm router bit); the filter "
        "radius and projection thresholds follow (docs/MODEL.md section 12)."))
    min_hole_m: float = number(0.006, P, "m", ge=1e-4, le=0.5, doc=(
        "Smallest hole the part may have (the same router bit)."))
    cut_tolerance_m: float = number(0.0002, P, "m", ge=0.0, le=0.002, doc=(
        "A router's or laser's deviation per edge (ours: 0.2 mm)."))
    proximal_2_mirrored: bool = flag(True, P, doc=(
        "The second proximal link is the mirror image of the first."))


@spec_table()
class ProbabilitySampleSpec:
    """How a failure-probability target is solved: the optimiser's sample of robots and its
    smoothed quantile (docs/MODEL.md section 15)."""

    design_fraction: float = number(0.85, S, ge=0.1, le=1.0, doc=(
        "The NLP designs for design_fraction * p_fail, so that its own sampling error leaves "
        "the true probability below p_fail."))
    samples_per_failure: int = integer(1000, S, ge=10, le=100_000, doc=(
        "Optimiser's sample: samples_per_failure / (design_fraction * p_fail) robots."))
    seed: int = integer(20261213, S, ge=0, le=2 ** 63 - 1, doc=(
        "Seed of the optimiser's sample (the checker refuses it)."))
    bandwidth_fraction: float = number(0.002, S, gt=0.0, le=0.1, doc=(
        "Kernel bandwidth of the smoothed quantile of W, as a fraction of the limit."))
    screen_factor: float = number(10.0, S, ge=2.0, le=1000.0, doc=(
        "Robots carried through a stage: this many times the expected tail count."))


def _topology_post(t):
    return _set(t, penalty=t.continuation[-1])


#: the [topology] keys that moved to [link], [robot] and [reliability] (physical inputs
#: apart from the solver's settings)
_MOVED_FROM_TOPOLOGY = {
    "link_width_m": "link.width_m", "hole_diameter_m": "link.hole_diameter_m",
    "ring_width_m": "link.ring_width_m", "thickness_m": "link.thickness_m",
    "min_member_m": "link.min_member_m", "min_hole_m": "link.min_hole_m",
    "cut_tolerance_m": "link.cut_tolerance_m", "proximal_2_mirrored": "link.proximal_2_mirrored",
    "distal_wall_thickness_m": "robot.distal_wall_thickness_m",
    "k_values": "reliability.k_values"}


@spec_table(post=_topology_post, moved={
    "filter_radius_m": ("removed; the filter radius follows from link.min_member_m and "
                        "link.min_hole_m (docs/MODEL.md section 12)"),
    **{old: f"moved to [{new.split('.')[0]}] as {new}"
       for old, new in _MOVED_FROM_TOPOLOGY.items()}})
class TopologySpec:
    """How problem 2 is solved: the mesh, the continuation, the projection, IPOPT's settings,
    the stopping rule and the verification grid (paper Section 4.3; docs/MODEL.md 10)."""

    element_size_m: float = number(0.001, S, "m", ge=1e-4, le=0.02, doc=(
        "Side of the square Q4 elements of the link mesh (1 mm: 22 231 elements for "
        "l1 = 0.28 m)."))
    penalty: float = derived(3.0, doc="The SIMP penalty: the last entry of continuation.",
                             instead="the penalty is the last entry of topology.continuation")
    continuation: tuple = numbers((3.0,), S, ge=1.0, le=6.0, length=(1, 20), doc=(
        "SIMP penalty steps; the last is the penalty of the design."))
    rho_min: float = number(1e-6, S, gt=0.0, le=0.1, doc="Smallest element density (void).")
    robust_eta_offset: float = number(0.25, S, ge=0.05, le=0.45, doc=(
        "Eroded / blueprint / dilated thresholds 0.5 +- this offset."))
    constraint_design: str = choice("cut", ("eroded", "blueprint", "cut"), S, doc=(
        "The design the stiffness constraints hold for: cut (the blueprint less "
        "link.cut_tolerance_m), eroded or blueprint (docs/MODEL.md 19)."))
    geometric_beta_min: float = number(16.0, S, **_BETA, doc=(
        "From this projection sharpness on, geometric rows hold the blueprint's member and "
        "hole sizes (Zhou et al. 2015)."))
    vertical_constraint: bool = flag(True, S, doc=(
        "The vertical sag (requirements.u_z_max_m) is a constraint of the design."))
    filter_boundary: str = choice("void", ("void", "normalised"), S, doc=(
        "The density filter sees the outside of the link as void, or normalised "
        "(mirror-like; docs/MODEL.md 12)."))
    beta_continuation: tuple = numbers((1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0), S,
                                       gt=0.0, le=1024.0, length=(1, 64),
                                       checks=(_increasing,), doc=(
        "Projection sharpness of each continuation stage, not decreasing (docs/MODEL.md 10)."))
    beta_element_limit_m: float = number(0.128, S, "m", gt=0.0, le=100.0, doc=(
        "Only the listed beta with beta x element_size_m <= this (128 at 1 mm, 32 at 4 mm)."))
    filter_radius_per_design_cell: float = number(3.0, S, ge=0.0, le=100.0,
                                                  checks=(_cell_ratio,), doc=(
        "Design variables on cells of c x c elements, c = floor(filter radius / (this many "
        "element sizes)); 0: one per element, else >= 1 (docs/MODEL.md 10.0.1)."))
    hessian: str = choice("adaptive", ("adaptive", "diagonal", "lbfgs"), S, doc=(
        "IPOPT's Hessian: diagonal MMA curvature with adapted asymptotes, diagonal (fixed "
        "asymptotes) or lbfgs."))
    formulation: str = choice("lifted", ("lifted", "direct"), S, doc=(
        "IPOPT: the compliance numbers as variables (lifted) or direct."))
    warm_start_multipliers: bool = flag(False, S, doc=(
        "Restart IPOPT from the last multipliers."))
    warm_start_beta: float = number(32.0, S, **_BETA, doc=(
        "A k sweep restarts each k from the previous design at this beta."))
    monotone_k: bool = flag(True, S, doc=(
        "A lower k heavier than a higher k is solved again from the lighter design."))
    monotone_tolerance: float = number(1e-4, S, ge=0.0, le=0.1, doc=(
        "Relative zz1R differences below this are ties."))
    feasible_start_beta: float = number(2.0, S, **_BETA, doc=(
        "Stages from this beta start feasible: an infeasible start is lifted."))
    initial_density: float = number(0.5, S, gt=0.0, le=1.0, doc="Start density of the design.")
    verify_grid: tuple = numbers((41, 11), S, ge=GRID_MIN_POINTS, le=1000, length=(2, 2),
                                 integer_items=True, doc=(
        "Workspace grid (points along x and y) the designs are verified on."))
    max_iter_per_stage: int = integer(200, S, ge=1, le=100_000, doc=(
        "Iterations of the last continuation stage and of each exchange round."))
    max_iter_continuation_stage: int = integer(25, S, ge=1, le=100_000, doc=(
        "Iterations of every earlier continuation stage."))
    max_exchange_rounds: int = integer(4, S, ge=0, le=1000, doc=(
        "Rounds that add the workspace points a design violates."))
    constraint_margin: float = number(2e-3, S, ge=0.0, le=0.2, doc=(
        "The NLP limit is u_max (1 - margin), so the solver's tolerance cannot leave "
        "u > u_max."))
    divergence_max_g: float = number(10.0, S, ge=0.0, le=1e6, doc=(
        "A stage whose max g / g_scale exceeds this ends at its best feasible iterate; 0: off."))
    critical_band: float = number(0.02, S, ge=0.0, le=0.5, doc=(
        "Workspace points within this relative band of the worst are carried as constraints."))
    critical_per_round: int = integer(4, S, ge=1, le=10_000, doc=(
        "Points added per exchange round."))
    stop_rel_change: float = number(1e-3, S, ge=0.0, le=1.0, doc=(
        "Stop when feasible and zz1 moved less than this over stop_window iterations."))
    stop_window: int = integer(10, S, ge=1, le=10_000, doc="Iterations of the stopping rule.")
    moments: str = choice("vector", ("vector", "norm"), S, doc=(
        "Moments of |u|: vector (eqs. 8-9, then the delta method) or norm (expand |u|)."))
    linear_solver: str = choice("auto", ("auto", "cholmod", "superlu"), S, doc=(
        "Sparse factorisation: auto (CHOLMOD if cvxopt is installed), cholmod or superlu."))
    blas_threads: int = integer(1, S, ge=0, le=1024, doc=(
        "NumPy BLAS threads in the topology solve; 0: the library default."))
    probability: ProbabilitySampleSpec = table(ProbabilitySampleSpec, S, doc=(
        "The optimiser's sample for a failure-probability target (reliability.target = "
        "\"probability\")."))


@spec_table(moved={key: f"moved to [topology.probability] as topology.probability.{key}"
                   for key in ("design_fraction", "samples_per_failure", "seed",
                               "bandwidth_fraction", "screen_factor")})
class ReliabilitySpec:
    """Which reliability the links are designed for: E|u| + k sigma|u| <= u_max (paper eq. 10)
    or P(a robot fails a requirement somewhere in the workspace) <= p_fail (a sample quantile
    constraint)."""

    target: str = choice("k", RELIABILITY_TARGETS, P, doc=(
        "The reliability required: k, E|u| + k sigma|u| <= u_max (eq. 10, k_values), "
        "or probability, P(W > 1) <= p_fail with W the worst deflection over its limit, "
        "in-plane and (topology.vertical_constraint) vertical (p_fail_values)."))
    k_values: tuple = numbers((2.0, 3.0, 4.0, 5.0), P, ge=0.0, le=K_MAX, length=(1, 20), doc=(
        "Reliability factors k of E|u| + k sigma|u| <= u_max (paper eq. 10), one design "
        "each; at most 1000 (a failure probability below 1e-6 by Chebyshev)."))
    p_fail_values: tuple = numbers((3.2e-3, 1.1e-3, 5.8e-4, 2e-4), P, gt=0.0, lt=0.5,
                                   length=(1, 20), doc=(
        "Failure probabilities P(W > 1) (a robot fails either requirement), one design each "
        "(paper Table 8's levels); strictly between 0 and 0.5."))


@spec_table()
class JointSpec:
    """Compliance of the drives and bearings at the joints (off: rigid joints)."""

    enabled: bool = flag(False, P, doc="Count the joint compliances below in the stiffness.")
    drive_torsion_Nm_per_rad: float = number(2.0e4, P, "N m/rad", **_STIFFNESS, doc=(
        "Torsional stiffness of each motor drive about its axis; from 1e2 to 1e12."))
    drive_tilt_Nm_per_rad: float = number(5.0e4, P, "N m/rad", **_STIFFNESS, doc=(
        "Tilting stiffness of each motor drive about an axis in the base plane."))
    bearing_radial_N_per_m: float = number(1.0e8, P, "N/m", **_STIFFNESS, doc=(
        "Radial stiffness of each passive joint's bearing."))
    bearing_tilt_Nm_per_rad: float = number(5.0e4, P, "N m/rad", **_STIFFNESS, doc=(
        "Tilting stiffness of each passive joint's bearing."))


def _failures():
    key = Annotated[float, Field(ge=0.0, le=K_MAX, allow_inf_nan=False)]
    count = Annotated[int, Strict(), Field(ge=0, le=10 ** 9)]
    r = Range(ge=0, le=10 ** 9)
    return Decl(P, (
        "Robots out of montecarlo_samples whose deflection exceeded u_max, per reliability "
        "factor k (paper Table 8: 160, 53, 29, 10 of 50 000 for k = 2, 3, 4, 5); keys are "
        "k values in [0, 1000]."),
        dict[key, count], "table k -> integer",
        ('a table {"k" = count}: k a number in [0, 1000], count a whole number in '
         '[0, 1000000000]',

         "a whole number in [0, 1000000000]"),
        factory=lambda: {2.0: 160, 3.0: 53, 4.0: 29, 5.0: 10}, range=r)


def _reference_post(r):
    for k, n in r.montecarlo_failures.items():
        if n > r.montecarlo_samples:
            raise _fail(f"{n} failures of {r.montecarlo_samples} samples "
                        f"(reference.montecarlo_samples)", key="montecarlo_failures",
                        value={_fmt(k): n})
    return r


@spec_table(post=_reference_post)
class ReferenceSpec:
    """The paper's published values, for the comparison columns of the reports."""

    footprint_m2: float = number(0.1372, P, "m^2", ge=1e-6, le=100.0, doc=(
        "Footprint of the paper's design (Table 2: 0.1372 m^2)."))
    workspace_label: str = text("800 x 200 mm", P, doc="The paper's workspace, as printed.")
    montecarlo_failures: dict = _failures()
    montecarlo_samples: int = integer(50_000, P, ge=1, le=10 ** 9, doc=(
        "Robots of the paper's Monte Carlo simulation (Table 8: 50 000)."))
    design: Optional[LengthDesign] = table(LengthDesign, P, optional=True, doc=(
        "The paper's design; absent: [reference_design]."))


def _spec_pre(data):
    if "montecarlo" in data:
        value = data.pop("montecarlo")
        if not isinstance(value, dict):
            raise _fail("expected a table", key="montecarlo", value=value)
        data["extra"] = {"montecarlo": value}
    return data


def _spec_post(s):
    ref = s.reference
    if ref is None:
        return s
    if ref.design is None:
        return _set(s, reference=_set(ref, design=s.reference_design))
    if s.reference_design is None:
        return _set(s, reference_design=ref.design)
    if ref.design != s.reference_design:
        raise _fail("differs from [reference_design]; give the paper's design once",
                    key=("reference", "design"))
    return s


@spec_table(pre=_spec_pre, post=_spec_post, passthrough=("montecarlo",))
class Spec:
    name: str = text("unnamed", P, doc="Name of the problem.")
    robot: RobotSpec = table(RobotSpec, P, required=True, doc="The five-bar robot.")
    camera: CameraSpec = table(CameraSpec, P, required=True, doc=(
        "The camera that observes the robot (paper Section 2.3)."))
    requirements: Requirements = table(Requirements, P, required=True, doc=(
        "What the robot must do (paper Table 1 and Section 3.3)."))
    reference_design: Optional[LengthDesign] = table(LengthDesign, P, optional=True, doc=(
        "The paper's design (Tables 2 and 3), judged by stage 1; absent: None."))
    length_problem: LengthProblemSpec = table(LengthProblemSpec, S, doc=(
        "The link-length problem (problem 1)."))
    material: MaterialSpec = table(MaterialSpec, P, required=True, doc="The links' wood.")
    link: LinkSpec = table(LinkSpec, P, doc=(
        "The proximal links as cut: outline, board thickness, smallest features (problem 2)."))
    topology: TopologySpec = table(TopologySpec, S, doc=(
        "The proximal links' topology problem (problem 2; paper Section 4.3)."))
    reliability: ReliabilitySpec = table(ReliabilitySpec, P, doc=(
        "The reliability the links are designed for (docs/MODEL.md section 15)."))
    joints: JointSpec = table(JointSpec, P, doc="Compliance of drives and bearings.")
    reference: Optional[ReferenceSpec] = table(ReferenceSpec, P, optional=True, doc=(
        "The paper's values for the comparison columns; absent: None."))
    source: str = internal("", annotation=str)
    extra: dict = internal(factory=dict, annotation=dict)


# --------------------------------------------------------------------------
# reading a spec
# --------------------------------------------------------------------------

def _is_tag(part):
    return isinstance(part, str) and part.startswith("<") and part.endswith(">")


def _locate(loc):
    """(declaration, depth below it, dotted path) of a pydantic error location."""
    cls, decl, depth, path = Spec, None, 0, ""
    for part in loc:
        if _is_tag(part):
            continue
        if part == "[key]":          # the error is about a key of the table above
            depth = 0
            continue
        if isinstance(part, str) and cls is not None and part in cls.__spec_decls__:
            decl = cls.__spec_decls__[part]
            cls, depth = decl.table, 0
            path = f"{path}.{part}" if path else part
        elif isinstance(part, int) and decl is not None and depth == 0 and decl.keys:
            path += "." + decl.keys[part] if part < len(decl.keys) else f"[{part}]"
            depth += 1
        elif isinstance(part, int):
            path += f"[{part}]"
            if not (decl is not None and decl.type_text.endswith("tables") and depth == 0):
                depth += 1
        else:
            path = f"{path}.{part}" if path else str(part)
            cls, depth = None, depth + 1
    return decl, depth, path


def _allowed(decl, depth):
    if decl is None:
        return "a table"
    return decl.allowed[min(depth, len(decl.allowed) - 1)]


_RANGE_ERRORS = {"greater_than", "greater_than_equal", "less_than", "less_than_equal",
                 "finite_number"}


def _message(err):
    """One line for one pydantic error: the dotted field, the value given, what is allowed."""
    kind, ctx, loc = err["type"], err.get("ctx") or {}, list(err["loc"])
    if kind == "spec" and "key" in ctx:
        key = ctx["key"]
        loc += list(key) if isinstance(key, tuple) else [key]
    decl, depth, path = _locate(loc)
    given = ctx.get("value") if kind == "spec" else _shown(err.get("input"))
    where = f"spec field {path}" if path else "spec"
    if kind == "spec":
        body = ctx["text"].replace("{allowed}", _allowed(decl, depth))
        if body.startswith("unknown key") or body.startswith("expected a table"):
            where = f"spec table {path}" if path else "spec"
        if body.startswith("missing") and decl is not None and decl.type_text == "table":
            return f"spec table {path}: missing (required)"
        if body.startswith("missing") or given is None:
            return f"{where}: {body}"
        return f"{where} = {given}: {body}"
    if kind in _RANGE_ERRORS and decl is not None and decl.range is not None:
        finite = "a finite number " if kind == "finite_number" else ""
        return f"{where} = {given}: must be {finite}in {decl.range.text(decl.unit)}"
    if kind in ("dataclass_type", "dataclass_args_type", "dict_type", "model_type"):
        return f"spec table {path or '(top level)'} = {given}: expected a table"
    if kind == "unexpected_keyword_argument":
        decl, depth, parent = _locate(loc[:-1])
        return f"spec table {parent or '(top level)'}: unknown key {loc[-1]!r}"
    return f"{where} = {given}: expected {_allowed(decl, depth)}"


def spec_error(exc: ValidationError) -> SpecError:
    """The first error of a validation, one line; how many more there were, if any."""
    errors = exc.errors()
    # a list with a bad entry is also reported too short (the bad entry not counted)
    errors = [e for e in errors if not (
        e["type"] in ("too_short", "too_long")
        and any(len(o["loc"]) > len(e["loc"]) and o["loc"][:len(e["loc"])] == e["loc"]
                for o in errors))] or errors
    text = _message(errors[0])
    if len(errors) > 1:
        text += f" (and {len(errors) - 1} more)"
    return SpecError(text)


_ADAPTER = None


def _adapter():
    global _ADAPTER
    if _ADAPTER is None:
        _ADAPTER = TypeAdapter(_table_hooks(Spec))
    return _ADAPTER


def parse_spec(data: dict, source: str = "") -> Spec:
    """A validated Spec from a TOML document (a dict); ``SpecError`` names what is wrong."""
    try:
        spec = _adapter().validate_python(data)
    except ValidationError as exc:
        raise spec_error(exc) from None
    return _set(spec, source=source)


def load_spec(path=None) -> Spec:
    path = Path(path) if path else shipped_file("problems", "robecolo.toml")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise SpecError(f"spec file not found: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    return parse_spec(data, str(path))


# --------------------------------------------------------------------------
# the declarations, listed
# --------------------------------------------------------------------------

def fields(cls=None, prefix=""):
    """Every declared input field below ``cls`` (default: the whole spec) as
    (dotted name, Decl), tables before their fields, in declaration order."""
    cls = Spec if cls is None else cls
    for name, decl in cls.__spec_decls__.items():
        if not decl.is_input:
            continue
        dotted = f"{prefix}.{name}" if prefix else name
        yield dotted, decl
        if decl.table is not None and decl.table is not cls:
            yield from fields(decl.table, dotted + ("[]" if decl.type_text.endswith("tables")
                                                    else ""))


def attributes(cls):
    """Every declared field of ``cls``, inputs and derived ones: name -> Decl."""
    return dict(cls.__spec_decls__)


def _rule(cls, name):
    """The declared range of a number field as ``Table.number`` keyword arguments."""
    decl = cls.__spec_decls__[name]
    return decl.range.table_rule(decl.unit)


#: rules of the spec keys a command-line option overrides: the command line
#: (``app/validate.py``) checks them with ``Table.number``, from the declarations above
RULES = {
    "topology.element_size_m": _rule(TopologySpec, "element_size_m"),
    "reliability.k_values": {k: v for k, v in _rule(ReliabilitySpec, "k_values").items()
                             if k != "unit"},
    "reliability.p_fail": _rule(ReliabilitySpec, "p_fail_values"),
    "length_problem.verify_step_m": _rule(LengthProblemSpec, "verify_step_m"),
}
