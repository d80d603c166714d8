"""The result of problem 2: one optimised proximal link for one reliability target.

``TopologyResult.write(path)`` writes the JSON and, beside it, the NPZ of its arrays
(``NPZ_ARRAYS``: the design and blueprint densities, the part, the element grid, the
outline, the warm start) and the part's outline as DXF and SVG.
``TopologyResult.from_file`` reads the JSON back and validates every field a downstream
tool uses (Monte Carlo, plots, the part), naming the field, and restores the arrays from
the NPZ, each checked against the JSON (shapes, values); a result read back writes the
same bytes again.  The nested sections (``verification``, ``solver``, ``history``,
``extra`` and its ``part``) are typed views of their JSON objects (``Section``).
"""
from __future__ import annotations

import sys
import types
import typing
import zipfile
from collections.abc import MutableMapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..files import _atomic, read_result, write_json
from ..model.stiffness import MOMENT_ROUTES
from ..spec import E_DISTRIBUTIONS, RULES, WORKING_MODES, Table
from .outline import export_outline
from .robot import Lengths

WHAT = "a solve-topology result"


def compliance_record(matrix, modulus):
    """The JSON layout of a link compliance (3 x 3, SI, at ``modulus``)."""
    return {"matrix": np.asarray(matrix).tolist(), "dofs": ["u_x", "u_y", "theta"],
            "frame": "link: x from A to B", "units": "m/N, 1/N, rad/(N m)",
            "modulus_Pa": modulus, "boundary": "A clamped, load at B through the rigid joint tie"}


# --------------------------------------------------------------------------
# typed sections: the stable keys of a result's JSON objects
# --------------------------------------------------------------------------
#
# A section class declares its stable keys like a dataclass declares fields, by
# annotations (``satisfied: bool``, ``u_max_m: float = key(low=0.0, low_open=True)``,
# ``vertical: PartVertical | None``).  Each key is an attribute that reads and writes the
# JSON object; ``check(data, path)`` validates the keys that are present (``required``
# ones must be) with the spec's readers (``spec.Table``), naming the field; keys nobody
# declared are kept as they are, so a result written by a newer version reads, and
# writes back, unchanged.
#
# Two storages:
#
# * ``Section``: a view of a JSON object held by reference (a MutableMapping).  The
#   solver fills a result's ``verification`` and ``solver`` objects in after the result
#   is built, through its own references to them; the view sees those writes.  Item
#   access returns the stored values (plain dicts); attribute access to a declared
#   section key returns a view of the nested object.
# * ``Record``: a JSON object that is itself a ``dict`` (a Monte Carlo report): every
#   dict operation and ``json.dumps`` work on it unchanged.  Declared nested records are
#   stored as their record type.

def key(*, required=False, **rules):
    """A declared key with its rules: ``required``; ``low``/``high``/``low_open``/
    ``high_open``/``unit`` (numbers), ``choices`` (text), ``length`` and ``items`` (a
    list: its length, the type of each item), ``values`` (a dict: the type of each value)."""
    return Key(required=required, **rules)


class Key:
    """One declared key of a section: attribute access to it and its check."""

    NUMBER_RULES = ("low", "high", "low_open", "high_open", "unit")

    def __init__(self, required=False, **rules):
        unknown = set(rules) - set(self.NUMBER_RULES) - {"choices", "length", "items",
                                                          "values"}
        if unknown:
            raise TypeError(f"unknown rule(s) {sorted(unknown)}")
        self.required, self.rules = required, rules
        self.name, self.kind, self.nullable = None, None, False

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        value = obj._store().get(self.name)
        if value is not None and _is_section_type(self.kind):
            return self.kind._nested(value, obj, self.name)
        return value

    def __set__(self, obj, value):
        obj[self.name] = value

    def check(self, table):
        """Validate ``table``'s value of this key (present, or required)."""
        name = self.name
        if name not in table.data:
            if self.required:
                table.raw(name)        # "<path>.<name>: missing (required)"
            return
        value = table.data[name]
        if value is None and self.nullable:
            return
        _check_kind(table, name, self.kind, self.rules)


def _numeric(rules):
    return {r: rules[r] for r in Key.NUMBER_RULES if r in rules}


def _check_kind(table, name, kind, rules):
    full = table._name(name)
    if kind is bool:
        table.boolean(name)
    elif kind is int:
        table.integer(name, low=rules.get("low"), high=rules.get("high"))
    elif kind is float:
        table.number(name, **_numeric(rules))
    elif kind is str:
        if "choices" in rules:
            table.choice(name, tuple(rules["choices"]))
        else:
            table.text(name)
    elif kind is list:
        value = table.raw(name)
        if not isinstance(value, list):
            raise SpecError(f"{full}: expected a list, got {_type_name(value)}")
        if "length" in rules and len(value) != rules["length"]:
            raise SpecError(f"{full}: expected a list of {rules['length']}, got {len(value)}")
        if "items" in rules:
            _check_items(full, value, rules["items"])
    elif kind is dict:
        value = table.raw(name)
        if not isinstance(value, dict):
            raise SpecError(f"{full}: expected a table, got {_type_name(value)}")
        if "values" in rules:
            sub = Table(value, full)
            for k in value:
                _check_kind(sub, k, rules["values"], {})
    elif _is_section_type(kind):
        kind.check(table.raw(name), full)
    else:   # pragma: no cover - a declaration error
        raise TypeError(f"{full}: no check for {kind!r}")


def _check_items(full, items, kind):
    if _is_section_type(kind):
        for i, item in enumerate(items):
            kind.check(item, f"{full}[{i}]")
        return
    sub = Table({str(i): v for i, v in enumerate(items)}, full)
    for i in range(len(items)):
        _check_kind(sub, str(i), kind, {})


def _type_name(value):
    return "null" if value is None else type(value).__name__


def _is_section_type(kind):
    return isinstance(kind, type) and issubclass(kind, _Typed)


def _parse_annotation(text, namespace):
    """(kind, nullable) of an annotation such as ``float``, ``list`` or ``PartVertical | None``."""
    hint = eval(text, namespace)   # noqa: S307 - the module's own annotations
    args = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
    kinds = [a for a in args if a is not type(None)]
    if len(kinds) != 1:
        raise TypeError(f"annotation {text!r}: one type, optionally | None")
    return kinds[0], len(kinds) < len(args)


class _Typed:
    """Declared keys (``_keys``, in declaration order) and their checks."""

    _keys: dict = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        keys = dict(cls._keys)
        namespace = vars(sys.modules[cls.__module__])
        reserved = {n for base in cls.__mro__[1:] for n, v in vars(base).items()
                    if not isinstance(v, Key)}
        for name, text in cls.__dict__.get("__annotations__", {}).items():
            if name.startswith("_"):
                continue
            if name in reserved:
                raise TypeError(f"{cls.__name__}.{name}: the name of a method of the mapping")
            declared = cls.__dict__.get(name)
            k = declared if isinstance(declared, Key) else Key()
            k.name = name
            k.kind, k.nullable = _parse_annotation(text, namespace)
            setattr(cls, name, k)
            keys[name] = k
        cls._keys = keys

    @classmethod
    def check(cls, data, path=""):
        """``data`` validated (unchanged): every declared key present, and every required one,
        checked; a SpecError names the first field that is wrong."""
        table = Table(data, path)
        for k in cls._keys.values():
            k.check(table)
        cls._check_more(table)
        return data

    @classmethod
    def _check_more(cls, table):
        """Checks across keys or of the values' meaning (a section's own)."""

    @classmethod
    def from_dict(cls, data, path=""):
        return cls(cls.check(data, path))


class Section(_Typed, MutableMapping):
    """A typed view of a JSON object held by reference (``data``)."""

    def __init__(self, data=None):
        self.data = {} if data is None else data.data if isinstance(data, Section) else data
        if not isinstance(self.data, dict):
            raise TypeError(f"{type(self).__name__}: expected a dict, got "
                            f"{type(self.data).__name__}")

    def _store(self):
        return self.data

    @classmethod
    def _nested(cls, value, parent, name):
        return cls(value)

    def __getitem__(self, name):
        return self.data[name]

    def __setitem__(self, name, value):
        self.data[name] = raw(value)

    def __delitem__(self, name):
        del self.data[name]

    def __iter__(self):
        return iter(self.data)

    def __len__(self):
        return len(self.data)

    def __repr__(self):
        return f"{type(self).__name__}({self.data!r})"

    def to_dict(self):
        """The JSON object itself (shared, not copied)."""
        return self.data


class Record(_Typed, dict):
    """A typed JSON object that is a ``dict``; declared nested records have their type."""

    def __init__(self, data=(), **kwargs):
        super().__init__(data, **kwargs)
        for name, k in self._keys.items():
            value = dict.get(self, name)
            if value is not None and _is_section_type(k.kind):
                k.kind._nested(value, self, name)
            elif isinstance(value, list) and _is_section_type(k.rules.get("items")):
                item = k.rules["items"]
                dict.__setitem__(self, name, [v if isinstance(v, item) or not isinstance(v, dict)
                                              else item(v) for v in value])

    def _store(self):
        return self

    @classmethod
    def _nested(cls, value, parent, name):
        if not isinstance(value, cls) and isinstance(value, dict):
            value = cls(value)
            dict.__setitem__(parent, name, value)
        return value

    def to_dict(self):
        """A plain copy (dicts and lists all the way down)."""
        return _plain(self)


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def raw(value):
    """The JSON object of a section view; anything else as it is."""
    return value.data if isinstance(value, Section) else value


# --------------------------------------------------------------------------
# the sections of a topology result
# --------------------------------------------------------------------------

class VerticalRow(Section):
    """``verification.vertical``: the vertical requirement's row (a k target with
    ``topology.vertical_constraint``)."""

    max_ud_m: float = key(low=0.0, unit="m")
    argmax: list = key(length=2, items=float)
    u_z_max_m: float = key(low=0.0, low_open=True, unit="m")
    load_N: float = key(unit="N")
    satisfied: bool


class Verification(Section):
    """``verification``: the optimiser's design checked on the whole workspace grid."""

    design: str
    grid: list = key(length=2, items=int)
    grid_points: int = key(low=1)
    u_max_m: float = key(low=0.0, low_open=True, unit="m")
    measure: str
    max_ud_m: dict = key(values=float)
    argmax: dict = key(values=list)
    satisfied: bool
    vertical: VerticalRow | None
    nlp_margin_rel: float = key(low=0.0)
    part_satisfied: bool
    # a failure-probability target's verdict on its sample
    quantile: float = key(low=0.0)   # of W, the worst deflection / its limit
    sample_failures: int = key(low=0)
    sample_failures_by_requirement: dict = key(values=int)
    sample_failure_fraction: float = key(low=0.0, high=1.0)
    p_design: float = key(low=0.0, high=1.0)
    samples: int = key(low=1)
    screened_samples: int = key(low=0)
    screening_configurations: int = key(low=0)
    screening_complete: bool
    dropped_above_quantile: int = key(low=0)


class Solver(Section):
    """``solver``: what ran, how it ended, and where the time went."""

    backend: str
    plugin: str
    status: str
    success: bool
    converged: bool
    iterations: int = key(low=0)
    fe_solves: int = key(low=0)
    wall_s: float = key(low=0.0, unit="s")
    factorisations: int = key(low=0)
    source: str
    options: dict
    options_sent: dict
    casadi_version: str
    linear_solver: str
    profile: dict


class HistoryStage(Section):
    """One entry of ``history``: a (penalty, beta) stage of one exchange round."""

    round: int = key(low=0)
    penalty: float = key(low=0.0)
    beta: float = key(low=0.0, low_open=True)
    status: str
    iterations: int = key(low=0)
    solver_calls: list = key(items=int)
    wall_s: float = key(low=0.0, unit="s")
    zz1R_kgm2: float = key(low=0.0, unit="kg m^2")
    zz1R_dilated_kgm2: float = key(low=0.0, unit="kg m^2")
    grayness_pct: float = key(low=0.0, high=100.0)
    max_g: float
    n_critical: int = key(low=0)
    fe_solves: int = key(low=0)
    start_fe_solves: int = key(low=0)
    start_lift: float | None = key(low=0.0, high=1.0)
    design_cell_elements: int = key(low=1)
    n_design: int = key(low=1)


class PartVertical(Section):
    """``part.vertical``: the part's sag under the vertical load (its plate model)."""

    load_N: float = key(low=0.0, low_open=True, unit="N")
    limit_m: float = key(low=0.0, low_open=True, unit="m")
    max_nominal_m: float = key(low=0.0, unit="m")
    max_ud_m: float | None = key(low=0.0, unit="m")
    argmax: list = key(length=2, items=float)
    satisfied: bool | None
    link_compliance: dict


class PartSection(Section):
    """``part``: the 0.5 level set of the blueprint as cut, re-analysed (``topology.part``)."""

    level: float = key(low=0.0, high=1.0)
    design: str
    link_compliance: dict = key(required=True)
    link_compliance_same_mesh: dict
    max_ud_m: dict = key(values=dict)
    u_max_m: float = key(low=0.0, low_open=True, unit="m")
    target: str = key(choices=("k", "probability"))
    k: float = key(low=0.0)
    p_fail: float = key(low=0.0, low_open=True, high=1.0, high_open=True)
    satisfied: bool
    mass_kg: float = key(low=0.0, unit="kg")
    mass_refined_kg: float = key(low=0.0, unit="kg")
    zz1_kgm2: float = key(low=0.0, unit="kg m^2")
    zz1R_kgm2: float = key(low=0.0, low_open=True, unit="kg m^2")
    min_member_m: float | None = key(low=0.0, unit="m")
    min_hole_m: float | None = key(low=0.0, unit="m")
    requested_min_member_m: float = key(low=0.0, unit="m")
    requested_min_hole_m: float = key(low=0.0, unit="m")
    refined_element_size_m: float = key(low=0.0, low_open=True, unit="m")
    refined_elements: int = key(low=1)
    solid_fraction: float = key(low=0.0, high=1.0)
    vertical: PartVertical | None
    utilisation: dict
    binding: list = key(items=str)
    files: list = key(items=str)

    @classmethod
    def _check_more(cls, table):
        for name in ("link_compliance", "link_compliance_same_mesh"):
            if name in table.data:
                lc = table.table(name)
                _check_compliance(lc.matrix("matrix", (3, 3)), f"{lc.path}.matrix")
                lc.number("modulus_Pa", low=0.0, low_open=True, unit="Pa")


class Point(Section):
    """A configuration of the workspace (m)."""

    x: float = key(required=True, unit="m")
    y: float = key(required=True, unit="m")


class Extra(Section):
    """The keys of a result beyond the solve's own: the later stages' sections (the part,
    the sweep, the thickness) and any key a newer writer added (kept as it is)."""

    robust: dict
    grayness_pct: float = key(low=0.0, high=100.0)
    reliability: dict
    critical_vertical: list = key(items=Point)
    part: PartSection | None
    thickness: dict
    sweep: dict
    densities_file: str

    @classmethod
    def _check_more(cls, table):
        name = table.data.get("densities_file")
        if name is not None and (Path(name).name != name or not name):
            raise SpecError(f"{table._name('densities_file')}: expected the name of a file "
                            f"beside the result, got {name!r}")


#: the keys of a result JSON that are ``TopologyResult``'s own fields; the others are
#: ``extra``
MAIN_KEYS = ("problem", "k", "n_elements", "n_design_variables", "element_size_m",
             "zz1R_kgm2", "zz1_kgm2", "m2_l1_sq_kgm2", "link_mass_kg",
             "critical_configurations", "verification", "discreteness", "solver", "history",
             "link_compliance", "distal_link", "material", "lengths", "working_mode",
             "workspace_rectangle", "proximal_2_mirrored", "loads_N", "u_max_m", "simp",
             "moments", "link_domain")

#: the arrays of the NPZ beside a result JSON, in the order they are written:
#: ``rho`` (the design densities on the elements) and ``rho_physical`` (the blueprint);
#: ``part`` (the 0/1 part); the element grid (``grid_iy``, ``grid_ix``: each element's
#: row and column, ``grid_shape`` (ny, nx), ``h``, ``origin`` (x0, y0) in m, ``passive``);
#: the outline (``outline_xy`` (m, 2) in mm, all loops one after the other, and
#: ``outline_counts``, the vertices of each); the warm start (``warm_x``: the design of
#: the active elements at ``warm_beta``, ``warm_critical`` (q, 2): q* as (grid point,
#: load), ``warm_lam_x``, ``warm_lam_g``: the solver's multipliers).  Arrays under other
#: names are kept and written back.
NPZ_ARRAYS = ("rho", "rho_physical", "part", "grid_iy", "grid_ix", "grid_shape", "h",
              "origin", "passive", "outline_xy", "outline_counts", "warm_x", "warm_beta",
              "warm_critical", "warm_lam_x", "warm_lam_g")
_GRID = ("grid_iy", "grid_ix", "grid_shape", "h", "origin", "passive")
_OUTLINE = ("outline_xy", "outline_counts")
_WARM = ("warm_x", "warm_beta", "warm_critical")

#: the time stamp of every member of the NPZ: the same arrays give the same bytes
NPZ_DATE_TIME = (1980, 1, 1, 0, 0, 0)


def result_files(path):
    """The files ``TopologyResult.write(path)`` writes: {"json", "npz", "dxf", "svg"}."""
    path = Path(path)
    stem = path.with_name(f"{path.stem}_part")
    return {"json": path, "npz": path.with_suffix(".npz"),
            "dxf": stem.with_name(stem.name + ".dxf"), "svg": stem.with_name(stem.name + ".svg")}


@dataclass
class TopologyResult:
    k: float | None                  # None: designed for a failure probability (extra.reliability)
    lengths: Lengths
    zz1R_kgm2: float
    zz1_kgm2: float
    link_mass_kg: float
    link_compliance: np.ndarray      # 3 x 3 at modulus_Pa, link frame, SI
    modulus_Pa: float
    material: dict                   # E_mean_Pa, E_std_Pa, poisson, density_kg_m3
    distal_link: dict                # diameter_m, wall_thickness_m (None: solid)
    working_mode: str
    proximal_2_mirrored: bool
    loads_N: list                    # [[fx, fy, mz], ...] at the end-effector
    u_max_m: float
    moments: str
    critical: list = field(default_factory=list)
    verification: Verification = field(default_factory=dict)
    solver: Solver = field(default_factory=dict)
    history: list = field(default_factory=list)    # of HistoryStage
    mesh: dict = field(default_factory=dict)       # n_elements, n_design_variables, element_size_m
    simp: dict = field(default_factory=dict)
    link_domain: dict = field(default_factory=dict)
    discreteness: float | None = None
    extra: Extra = field(default_factory=dict)     # later stages' sections (e.g. the part)
    rho: np.ndarray | None = field(default=None, repr=False)           # design densities
    rho_physical: np.ndarray | None = field(default=None, repr=False)  # blueprint densities
    warm_start: dict | None = field(default=None, repr=False)  # design, q* and multipliers
    part: np.ndarray | None = field(default=None, repr=False)    # 0/1 part (topology.part)
    outline_mm: list | None = field(default=None, repr=False)    # the part's outline
    #: the element grid the arrays live on (``fe.mesh.GridMesh``), when read from an NPZ
    grid_mesh: object = field(default=None, repr=False, compare=False)
    #: NPZ arrays under names this version does not know (written back as they are)
    npz_other: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        # views of the given objects, not copies: the solver completes its verification
        # and solver objects after the result is built
        self.verification = Verification(self.verification)
        self.solver = Solver(self.solver)
        self.history = [h if isinstance(h, HistoryStage) else HistoryStage(h)
                        for h in self.history]
        self.extra = Extra(self.extra)

    @property
    def link_compliance_unit(self):
        """3 x 3 compliance at unit modulus (C1 = C(E) E)."""
        return self.link_compliance * self.modulus_Pa

    def to_dict(self):
        return {
            "problem": "topology",
            "k": self.k,
            "n_elements": self.mesh.get("n_elements"),
            "n_design_variables": self.mesh.get("n_design_variables"),
            "element_size_m": self.mesh.get("element_size_m"),
            "zz1R_kgm2": self.zz1R_kgm2,
            "zz1_kgm2": self.zz1_kgm2,
            "m2_l1_sq_kgm2": self.zz1R_kgm2 - self.zz1_kgm2,
            "link_mass_kg": self.link_mass_kg,
            "critical_configurations": self.critical,
            "verification": raw(self.verification),
            "discreteness": self.discreteness,
            "solver": raw(self.solver),
            "history": [raw(h) for h in self.history],
            "link_compliance": compliance_record(self.link_compliance, self.modulus_Pa),
            "distal_link": {**self.distal_link,
                            "beam_theory": "pinned two-force member: axial compliance l2/(E A) "
                                           "only (no transverse load, so no bending)"},
            "material": self.material,
            "lengths": {"l0": self.lengths.l0, "l1": self.lengths.l1, "l2": self.lengths.l2,
                        "source": self.lengths.source},
            "working_mode": self.working_mode,
            "workspace_rectangle": self.lengths.rectangle,
            "proximal_2_mirrored": self.proximal_2_mirrored,
            "loads_N": self.loads_N,
            "u_max_m": self.u_max_m,
            "simp": self.simp,
            "moments": self.moments,
            "link_domain": self.link_domain,
            **raw(self.extra),
        }

    def write(self, path, grid_mesh=None):
        """JSON at ``path``; the arrays (``NPZ_ARRAYS``; the element grid from ``grid_mesh``,
        or the one the result was read with) in the NPZ beside it, and the part's outline as
        ``<stem>_part.dxf`` / ``.svg`` (``result_files``).  Every file is written atomically,
        the JSON last; returns the JSON's dict."""
        files = result_files(path)
        names = [f.resolve() for f in files.values()]
        if len(set(names)) < len(names):
            raise SpecError(f"{path}: the result and its companion files "
                            f"({', '.join(f.name for f in files.values())}) must be distinct "
                            f"files; give the result a .json name")
        data = self.to_dict()
        if self.rho is not None:
            write_npz_fixed(files["npz"], self.npz_arrays(grid_mesh))
            data["densities_file"] = files["npz"].name
        else:   # no NPZ beside this JSON
            data.pop("densities_file", None)
        part = data.get("part")
        if part is not None and self.outline_mm is not None:

            # recorded in the result's own part section too
            part["files"] = export_outline(self.outline_mm, files["dxf"].with_suffix(""))
        elif part is not None and "files" in part:   # no outline beside this JSON
            data["part"] = {k: v for k, v in part.items() if k != "files"}
        write_json(files["json"], data)
        return data

    def npz_arrays(self, grid_mesh=None):
        """The arrays of the NPZ (``NPZ_ARRAYS``, then ``npz_other``)."""
        arrays = {"rho": np.asarray(self.rho, float),
                  "rho_physical": np.asarray(self.rho_physical, float)}
        if self.part is not None:
            arrays["part"] = np.asarray(self.part, float)
        mesh = grid_mesh if grid_mesh is not None else self.grid_mesh
        if mesh is not None:
            iy, ix = mesh.grid_index
            arrays.update(grid_iy=iy, grid_ix=ix, grid_shape=np.array([mesh.ny, mesh.nx]),
                          h=np.asarray(mesh.h, float), origin=np.array([mesh.x0, mesh.y0]),
                          passive=np.asarray(mesh.passive, bool))
        if self.outline_mm is not None:
            loops = [np.asarray(line, float).reshape(-1, 2) for line in self.outline_mm]
            arrays.update(outline_xy=np.concatenate(loops) if loops else np.zeros((0, 2)),
                          outline_counts=np.array([len(p) for p in loops], dtype=np.int64))
        warm = self.warm_start or {}
        if warm.get("x") is not None:
            arrays.update(warm_x=np.asarray(warm["x"], float),
                          warm_beta=np.asarray(float(warm["beta"])),
                          warm_critical=np.array([[int(i), int(j)] for i, j in
                                                  warm.get("critical", [])],
                                                 dtype=np.int64).reshape(-1, 2))
            for name in ("lam_x", "lam_g"):
                if warm.get(name) is not None:
                    arrays[f"warm_{name}"] = np.asarray(warm[name], float).ravel()
        for name, value in self.npz_other.items():
            arrays.setdefault(name, value)
        return arrays

    @classmethod
    def from_dict(cls, data, source=WHAT):
        t = Table(data, "")
        target = t.table("reliability", {})
        kind = target.choice("target", ("k", "probability"), "k")
        if kind == "probability":
            target.number("p_fail", **RULES["reliability.p_fail"])
            k = None if data.get("k") is None else t.number("k", low=0.0)
        else:
            k = t.number("k", low=0.0)
        ln = t.table("lengths")
        rect = t.rectangle("workspace_rectangle")
        lengths = Lengths(*(ln.number(n, low=0.0, low_open=True, unit="m")
                            for n in ("l0", "l1", "l2")), rect, str(ln.raw("source", "file")))
        lc = t.table("link_compliance")
        matrix = lc.matrix("matrix", (3, 3))
        _check_compliance(matrix, "link_compliance.matrix")
        mat = t.table("material")
        material = {"E_mean_Pa": mat.number("E_mean_Pa", low=0.0, low_open=True, unit="Pa"),
                    "E_std_Pa": mat.number("E_std_Pa", low=0.0, unit="Pa"),
                    "poisson": mat.number("poisson", 0.3),
                    "density_kg_m3": mat.number("density_kg_m3", low=0.0, low_open=True),
                    "E_distribution": mat.choice("E_distribution", E_DISTRIBUTIONS, "normal"),
                    "E_floor_fraction": mat.number("E_floor_fraction", 0.05, low=0.0,
                                                   high=0.5),
                    "distal_shear_ratio": mat.number("distal_shear_ratio", 1.0 / 16.0,
                                                     low=0.01, high=0.5)}
        dl = t.table("distal_link")
        diameter = dl.number("diameter_m", low=0.0, low_open=True, unit="m")
        wall = dl.raw("wall_thickness_m", None)
        if wall is not None:
            wall = dl.number("wall_thickness_m", low=0.0, low_open=True, high=diameter / 2,
                             unit="m")
        loads = t.raw("loads_N")
        if not isinstance(loads, list) or not loads:
            raise SpecError("loads_N: expected a list of loads [fx, fy, mz] (N, N m)")
        loads_t = Table({str(i): v for i, v in enumerate(loads)}, "loads_N")
        loads_n = [list(loads_t.number_list(str(i), 3, unit="N")) for i in range(len(loads))]
        if all(abs(f[0]) + abs(f[1]) == 0 for f in loads_n):
            raise SpecError("loads_N: every load has zero force; a deflection check needs one")
        critical = [{"x": q.number("x", unit="m"), "y": q.number("y", unit="m"),
                     "load": q.text("load"), "force_N": list(q.number_list("force_N", 2))}
                    for q in t.list_of_tables("critical_configurations", [])]
        history = t.raw("history", [])
        if not isinstance(history, list):
            raise SpecError(f"history: expected a list, got {type(history).__name__}")
        mesh = {"n_elements": t.raw("n_elements", None),
                "n_design_variables": t.raw("n_design_variables", None),
                "element_size_m": t.raw("element_size_m", None)}
        for name, low in (("n_elements", 1), ("n_design_variables", 1)):
            if mesh[name] is not None:
                t.integer(name, low=low)
        if mesh["element_size_m"] is not None:
            t.number("element_size_m", low=0.0, low_open=True, unit="m")
        return cls(
            k=k, lengths=lengths,
            zz1R_kgm2=t.number("zz1R_kgm2", low=0.0, low_open=True, unit="kg m^2"),
            zz1_kgm2=t.number("zz1_kgm2", low=0.0, unit="kg m^2"),
            link_mass_kg=t.number("link_mass_kg", low=0.0, unit="kg"),
            link_compliance=matrix,
            modulus_Pa=lc.number("modulus_Pa", low=0.0, low_open=True, unit="Pa"),
            material=material, distal_link={"diameter_m": diameter, "wall_thickness_m": wall},
            working_mode=t.choice("working_mode", tuple(WORKING_MODES)),
            proximal_2_mirrored=t.boolean("proximal_2_mirrored"),
            loads_N=loads_n,
            u_max_m=t.number("u_max_m", low=0.0, low_open=True, unit="m"),
            moments=t.choice("moments", MOMENT_ROUTES, "vector"),
            critical=critical,
            verification=Verification.from_dict(t.raw("verification", {}), "verification"),
            solver=Solver.from_dict(t.raw("solver", {}), "solver"),
            history=[HistoryStage.from_dict(h, f"history[{i}]") for i, h in enumerate(history)],
            mesh=mesh, simp=t.raw("simp", {}), link_domain=t.raw("link_domain", {}),
            discreteness=t.raw("discreteness", None),
            extra=Extra.from_dict({k_: v for k_, v in data.items() if k_ not in MAIN_KEYS}))

    @classmethod
    def load(cls, path):
        """The result at ``path`` with every array of its NPZ (the design, the physical
        field, the part, the outline, the grid and the warm start), validated; a SpecError
        names the file and the field when the NPZ is missing or wrong."""
        return cls.from_file(path, arrays=True)

    @classmethod
    def from_file(cls, path, arrays=None):
        """The result at ``path`` (validated), with the arrays of the NPZ its
        ``densities_file`` names (validated against the JSON): read when that file exists
        (``arrays=None``), required (``True``: a SpecError without it), or not read
        (``False``: the JSON alone, e.g. for the Monte Carlo check)."""
        result = read_result(path, "topology", WHAT, cls.from_dict)
        if arrays is False:
            return result
        name = result.extra.get("densities_file")
        if name is None:
            if arrays:
                raise SpecError(f"{path}: densities_file: missing (the result names no NPZ "
                                f"of its arrays)")
            return result
        npz = Path(path).with_name(name)
        if not npz.is_file():
            if arrays:
                raise SpecError(f"{path}: densities_file: {npz} does not exist")
            return result
        result.restore_arrays(read_npz(npz), str(npz))
        return result

    def restore_arrays(self, arrays, where="npz"):
        """Take the NPZ's ``arrays`` (a dict of name -> array) after checking each against
        this result (a SpecError ``<where>: <array>: ...`` names the first that is wrong)."""
        a = _Arrays(arrays, where)
        n = self.mesh.get("n_elements")
        rho = a.vector("rho", n, low=0.0, high=1.0, what="n_elements")
        n = rho.size
        rho_physical = a.vector("rho_physical", n, low=0.0, high=1.0, what="n_elements")
        part = a.vector("part", n, required=False, what="n_elements")
        if part is not None and not np.all((part == 0.0) | (part == 1.0)):
            raise SpecError(f"{where}: part: expected 0 or 1 per element")
        grid_mesh = self._grid_from(a, n, where) if a.has_any(_GRID) else None
        outline = self._outline_from(a, where) if a.has_any(_OUTLINE) else None
        n_active = None if grid_mesh is None else int(n - grid_mesh.passive.sum())
        warm = self._warm_from(a, n_active, where) if a.has_any(_WARM) else None
        self.rho, self.rho_physical, self.part = rho, rho_physical, part
        self.grid_mesh, self.outline_mm, self.warm_start = grid_mesh, outline, warm
        self.npz_other = {k: v for k, v in arrays.items() if k not in NPZ_ARRAYS}

    def _grid_from(self, a, n, where):
        from .fe.mesh import GridMesh

        shape = a.array("grid_shape", (2,), kind="i", low=1)
        ny, nx = (int(v) for v in shape)
        iy = a.vector("grid_iy", n, kind="i", low=0, high=ny - 1, what="n_elements")
        ix = a.vector("grid_ix", n, kind="i", low=0, high=nx - 1, what="n_elements")
        if np.any(np.diff(iy * nx + ix) <= 0):
            raise SpecError(f"{where}: grid_iy, grid_ix: the elements are not in the grid's "
                            f"row-major order (each once)")
        h = float(a.array("h", (), low=0.0, low_open=True))
        size = self.mesh.get("element_size_m")
        if size is not None and not np.isclose(h, size, rtol=1e-9, atol=0.0):
            raise SpecError(f"{where}: h: {h!r} m is not the result's element_size_m "
                            f"{size!r} m")
        origin = a.array("origin", (2,))
        passive = a.vector("passive", n, kind="b", what="n_elements")
        mask = np.zeros((ny, nx), bool)
        mask[iy, ix] = True
        ring = np.zeros((ny, nx), bool)
        ring[iy, ix] = passive
        return GridMesh(h, float(origin[0]), float(origin[1]), nx, ny, mask, ring)

    def _outline_from(self, a, where):
        xy = a.array("outline_xy", (None, 2))
        counts = a.array("outline_counts", (None,), kind="i", low=2)
        if int(counts.sum()) != xy.shape[0]:
            raise SpecError(f"{where}: outline_counts: its sum {int(counts.sum())} is not the "
                            f"{xy.shape[0]} vertices of outline_xy")
        return np.split(xy, np.cumsum(counts)[:-1]) if counts.size else []

    def _warm_from(self, a, n_active, where):
        x = a.vector("warm_x", n_active, low=0.0, high=1.0, what="active elements")
        beta = float(a.array("warm_beta", (), low=0.0, low_open=True))
        critical = a.array("warm_critical", (None, 2), kind="i", low=0)
        points = self.verification.get("grid_points")
        if points is not None and critical.size and int(critical[:, 0].max()) >= points:
            raise SpecError(f"{where}: warm_critical: grid point {int(critical[:, 0].max())} "
                            f"is beyond the verification grid's {points}")
        lam_x, lam_g = (a.array(f"warm_{name}", (None,), required=False)
                        for name in ("lam_x", "lam_g"))
        return {"x": x, "beta": beta, "lam_x": lam_x, "lam_g": lam_g,
                "critical": [(int(i), int(j)) for i, j in critical]}


def _check_compliance(matrix, name):
    """A compliance: symmetric, and its translational block (what the robot model
    and the checker use) positive definite."""
    if not np.allclose(matrix, matrix.T, rtol=1e-6, atol=1e-12 * np.abs(matrix).max()):
        raise SpecError(f"{name}: must be symmetric (a compliance)")
    if np.any(np.linalg.eigvalsh(matrix[:2, :2]) <= 0) or matrix[2, 2] <= 0:
        raise SpecError(f"{name}: must be positive definite (a compliance)")


# --------------------------------------------------------------------------
# the NPZ
# --------------------------------------------------------------------------

def write_npz_fixed(path, arrays):
    """The arrays as a compressed NPZ (what ``numpy.load`` reads), written atomically, every
    member stamped ``NPZ_DATE_TIME``: the same arrays give the same bytes."""
    def write(fh):
        with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED,
                             allowZip64=True) as zf:
            for name, value in arrays.items():
                info = zipfile.ZipInfo(f"{name}.npy", date_time=NPZ_DATE_TIME)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o600 << 16      # as numpy.savez
                with zf.open(info, "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, np.asanyarray(value),
                                              allow_pickle=False)

    return _atomic(path, write)


def read_npz(path):
    """{name: array} of an NPZ, or a SpecError naming the file."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {name: npz[name] for name in npz.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise SpecError(f"{path}: not a readable NPZ of arrays "
                        f"({exc.__class__.__name__}: {exc})") from None


class _Arrays:
    """The arrays of an NPZ being checked; every message names the array."""

    KINDS = {"f": ("fiu", "numbers"), "i": ("iu", "integers"), "b": ("b", "true/false")}

    def __init__(self, arrays, where):
        self.arrays, self.where = arrays, where

    def has_any(self, names):
        return any(n in self.arrays for n in names)

    def array(self, name, shape, kind="f", low=None, high=None, low_open=False,
              required=True, what=""):
        if name not in self.arrays:
            if required:
                raise SpecError(f"{self.where}: {name}: missing (required)")
            return None
        value = np.asarray(self.arrays[name])
        kinds, words = self.KINDS[kind]
        if value.dtype.kind not in kinds:
            raise SpecError(f"{self.where}: {name}: expected {words}, got dtype {value.dtype}")
        if len(value.shape) != len(shape) or any(s is not None and s != v
                                                 for s, v in zip(shape, value.shape)):
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + \
                ("," if len(shape) == 1 else "") + ")"
            raise SpecError(f"{self.where}: {name}: expected shape {want}"
                            f"{f' ({what})' if what else ''}, got {value.shape}")
        if kind == "f" and not np.all(np.isfinite(value)):
            raise SpecError(f"{self.where}: {name}: every entry must be finite (got NaN or inf)")
        if value.size and low is not None and (value.min() < low or
                                               (low_open and value.min() <= low)):
            raise SpecError(f"{self.where}: {name}: must be {'>' if low_open else '>='} {low}, "
                            f"got {value.min()!r}")
        if value.size and high is not None and value.max() > high:
            raise SpecError(f"{self.where}: {name}: must be <= {high}, got {value.max()!r}")
        return value

    def vector(self, name, n, what="", **kw):
        return self.array(name, (n,), what=what, **kw)
