"""Solver settings files: validated choice of backend/plugin plus pass-through options.

A solver file is TOML (read with the standard library, so ``tol = 1e-8`` stays
a float)::

    [solver]
    backend = "casadi"          # casadi | nlopt | mma | pyomo
    plugin = "ipopt"            # e.g. ipopt, sqpmethod; LD_MMA; svanberg (mma); auto (pyomo)
    problems = ["lengths", "topology"]
    [options]                   # handed to the solver untouched, for every problem
    ipopt = { tol = 1e-8 }
    [topology.options.ipopt]    # only for the topology problem (merged over [options])
    acceptable_iter = 5

What a problem asks of the solver by default (an iteration limit per stage from
the spec, say) goes in *under* the file's options: the file always wins
(``solvers.drivers``).
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import SpecError
from ..files import shipped_file, shipped_names

PROBLEM_KINDS = ("lengths", "topology")

#: backend -> plugins this library knows how to drive
PLUGINS = {
    "casadi": ("ipopt", "sqpmethod"),
    "nlopt": ("LD_MMA", "LD_CCSAQ"),
    "mma": ("svanberg",),
    "pyomo": ("auto", "ipopt", "ripopt", "casadi"),
}

#: which backend/plugin pairs can solve which problem kind
SUPPORTS = {
    ("casadi", "ipopt"): ("lengths", "topology"),
    ("casadi", "sqpmethod"): ("lengths",),
    ("nlopt", "LD_MMA"): ("topology",),
    ("nlopt", "LD_CCSAQ"): ("topology",),
    ("mma", "svanberg"): ("topology",),
    ("pyomo", "auto"): ("lengths",),
    ("pyomo", "ipopt"): ("lengths",),
    ("pyomo", "ripopt"): ("lengths",),
    ("pyomo", "casadi"): ("lengths",),
}



def merged(base, over):
    """Nested dicts: ``over`` wins leaf by leaf; neither input is changed."""
    out = {k: (merged(v, {}) if isinstance(v, dict) else v) for k, v in base.items()}
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merged(out[key], value)
        else:
            out[key] = merged(value, {}) if isinstance(value, dict) else value
    return out


@dataclass(frozen=True)
class SolverConfig:
    backend: str
    plugin: str
    problems: tuple
    options: dict = field(default_factory=dict)
    source: str = ""
    problem_options: dict = field(default_factory=dict)   # kind -> options for that problem only

    def options_for(self, kind):
        """The options as written for one problem: [options] with [<kind>.options] over it."""
        return merged(self.options, self.problem_options.get(kind, {}))

    def check_problem(self, kind):
        if kind not in self.problems:
            raise SpecError(
                f"{self.source or 'solver'}: solver.problems = {list(self.problems)} does not "
                f"include {kind!r}; solvers shipped for {kind!r}: "
                f"{', '.join(f'{b}/{p}' for (b, p), ks in SUPPORTS.items() if kind in ks)}")



def _check_options(options, where):
    """Options may nest tables; every leaf must be a TOML scalar or list."""
    for key, value in options.items():
        name = f"{where}.{key}"
        if isinstance(value, dict):
            _check_options(value, name)
        elif isinstance(value, list):
            if not all(isinstance(v, (bool, int, float, str)) for v in value):
                raise SpecError(f"{name}: list entries must be numbers, strings or booleans")
        elif not isinstance(value, (bool, int, float, str)):
            raise SpecError(f"{name}: unsupported value {value!r}")


def parse_solver_config(data, source=""):
    where = source or "solver file"
    if "solver" not in data:
        raise SpecError(f"{where}: missing [solver] table (keys: backend, plugin, problems)")
    unknown_top = sorted(set(data) - {"solver", "options", *PROBLEM_KINDS})
    if unknown_top:
        raise SpecError(f"{where}: unknown table(s) {unknown_top}; allowed: [solver], [options], "
                        f"{', '.join(f'[{k}.options]' for k in PROBLEM_KINDS)}")
    solver = data["solver"]
    unknown = sorted(set(solver) - {"backend", "plugin", "problems"})
    if unknown:
        raise SpecError(f"{where}: solver: unknown key(s) {unknown}; allowed: backend, plugin, problems")
    backend = solver.get("backend")
    if backend not in PLUGINS:
        raise SpecError(f"{where}: solver.backend = {backend!r} is not allowed; "
                        f"choose one of {', '.join(map(repr, PLUGINS))}")
    plugin = solver.get("plugin")
    if plugin not in PLUGINS[backend]:
        raise SpecError(f"{where}: solver.plugin = {plugin!r} is not available for backend "
                        f"{backend!r}; choose one of {', '.join(map(repr, PLUGINS[backend]))}")
    supported = SUPPORTS[(backend, plugin)]
    problems = solver.get("problems", list(supported))
    if not isinstance(problems, list) or not all(isinstance(p, str) for p in problems):
        raise SpecError(f"{where}: solver.problems must be a list of strings from {PROBLEM_KINDS}")
    for p in problems:
        if p not in supported:
            raise SpecError(f"{where}: solver.problems: {backend}/{plugin} cannot solve {p!r}; "
                            f"it supports {list(supported)}")
    options = data.get("options", {})
    if not isinstance(options, dict):
        raise SpecError(f"{where}: [options] must be a table")
    _check_options(options, "options")
    problem_options = {}
    for kind in PROBLEM_KINDS:
        if kind not in data:
            continue
        table = data[kind]
        if not isinstance(table, dict) or set(table) - {"options"}:
            raise SpecError(f"{where}: [{kind}] may hold only an [{kind}.options] table")
        if kind not in problems:
            raise SpecError(f"{where}: [{kind}.options] given, but solver.problems = "
                            f"{list(problems)} does not include {kind!r}")
        if not isinstance(table.get("options", {}), dict):
            raise SpecError(f"{where}: [{kind}.options] must be a table")
        _check_options(table.get("options", {}), f"{kind}.options")
        problem_options[kind] = table.get("options", {})
    return SolverConfig(backend, plugin, tuple(problems), options, source, problem_options)


NLOPT_OPTIONS = {"maxeval": int, "ftol_rel": float, "xtol_rel": float, "ftol_abs": float,
                 "maxtime": float, "inner_maxeval": float, "verbosity": float,
                 # MMA / CCSAQ's dual subproblem (NLopt's set_param names)
                 "dual_ftol_rel": float, "dual_xtol_rel": float, "dual_maxeval": float}


#: [options.mma] of our MMA (solvers/mma.py, MMADriver): name -> (kind, lowest, highest,
#: whether the ends are allowed, what it is); kind int or float
MMA_OPTIONS = {
    "max_iter": (int, 0, None, True, "iteration limit (outer iterations)"),
    "move": (float, 0.0, 1.0, False, "move limit in box widths, in (0, 1]"),
    "asy_init": (float, 0.01, 10.0, True, "first asymptote distance in box widths"),
    "asy_incr": (float, 1.0, None, True, "asymptote widening factor, >= 1"),
    "asy_decr": (float, 0.0, 1.0, False, "asymptote narrowing factor, in (0, 1]"),
    "c": (float, 0.0, None, False, "linear cost of the artificial variables, > 0"),
    "d": (float, 0.0, None, False, "quadratic cost of the artificial variables, > 0"),
    "sub_tol": (float, 0.0, 1.0, False, "final barrier parameter of the dual solve"),
    "sub_max_iter": (int, 1, None, True, "Newton steps per dual solve"),
    "rel_change": (float, 0.0, None, True, "stagnation test: relative change of f"),
    "window": (int, 1, None, True, "stagnation test: over this many iterations"),
    "feas_tol": (float, 0.0, None, True, "feasible: max g / g_scale <= feas_tol"),
    "kkt_tol": (float, 0.0, None, True, "KKT residual test (0: off)"),
}


def _validate_mma(options, where):
    unknown = sorted(set(options) - {"mma"})
    if unknown:
        raise SpecError(f"{where}: [options] for mma go in [options.mma]; unexpected {unknown}")
    for key, value in options.get("mma", {}).items():
        rule = MMA_OPTIONS.get(key)
        if rule is None:
            raise SpecError(f"{where}: options.mma.{key} is not supported; allowed: "
                            f"{', '.join(sorted(MMA_OPTIONS))}")
        kind, low, high, closed, what = rule
        number = not isinstance(value, bool) and (isinstance(value, int) if kind is int
                                                  else isinstance(value, (int, float)))
        inside = number and (value >= low if closed else value > low) and \
            (high is None or value <= high)
        if not inside:
            bounds = f"{'[' if closed else '('}{low:g}, {'inf)' if high is None else f'{high:g}]'}"
            raise SpecError(f"{where}: options.mma.{key} must be "
                            f"{'an integer' if kind is int else 'a number'} in {bounds} "
                            f"({what}), got {value!r}")


def solver_message(exc):
    """The last non-empty line of a solver's error text: the part that explains it."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return lines[-1] if lines else type(exc).__name__


def validate_options(cfg: SolverConfig):
    """Let the solver itself check the pass-through options, early and clearly,
    for every problem the file is meant for."""
    for kind in cfg.problems:
        _validate_problem_options(cfg, cfg.options_for(kind),
                                  (cfg.source or "solver file") +
                                  (f" [{kind}]" if kind in cfg.problem_options else ""))


def _validate_problem_options(cfg, options, where):
    """CasADi validates names and types when a solver is constructed: build one on
    a one-variable NLP and turn its complaint into a SpecError that names the
    file.  NLopt options are checked against the ones this library forwards; our MMA's
    against ``MMA_OPTIONS`` (names, types and ranges).
    """
    if cfg.backend == "casadi":
        import casadi as ca

        x = ca.MX.sym("x")
        try:
            ca.nlpsol("validate_options", cfg.plugin, {"x": x, "f": x * x}, options)
        except RuntimeError as exc:
            raise SpecError(f"{where}: [options] rejected by casadi/{cfg.plugin}: "
                            f"{solver_message(exc)} "
                            f"(list them with: python -c \"import casadi; "
                            f"casadi.nlpsol_options('{cfg.plugin}')\")") from None
    elif cfg.backend == "pyomo":
        _validate_pyomo(cfg, options, where)
    elif cfg.backend == "mma":
        _validate_mma(options, where)
    elif cfg.backend == "nlopt":
        opts = options.get("nlopt", {})
        unknown = sorted(set(options) - {"nlopt"})
        if unknown:
            raise SpecError(f"{where}: [options] for nlopt go in [options.nlopt]; "
                            f"unexpected {unknown}")
        for key, value in opts.items():
            kind = NLOPT_OPTIONS.get(key)
            if kind is None:
                raise SpecError(f"{where}: options.nlopt.{key} is not supported; allowed: "
                                f"{', '.join(sorted(NLOPT_OPTIONS))}")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    (kind is int and not isinstance(value, int)):
                raise SpecError(f"{where}: options.nlopt.{key} must be "
                                f"{'an integer' if kind is int else 'a number'}, got {value!r}")


PYOMO_MODEL_OPTIONS = {"share_threshold": int, "branches": ("if", "frozen"),
                       "sharing": ("expression", "variable")}


def _validate_pyomo(cfg, options, where):
    unknown = sorted(set(options) - {"model", "solver", "nlpsol"})
    if unknown:
        raise SpecError(f"{where}: [options] for pyomo go in [options.model] "
                        f"(share_threshold, branches, sharing), [options.solver] (NL solver "
                        f"options) and [options.nlpsol] (casadi.nlpsol options of the casadi "
                        f"NL route); unexpected {unknown}")
    for key, value in options.get("model", {}).items():
        kind = PYOMO_MODEL_OPTIONS.get(key)
        if kind is None:
            raise SpecError(f"{where}: options.model.{key} is not supported; allowed: "
                            f"{', '.join(PYOMO_MODEL_OPTIONS)}")
        if kind is int and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise SpecError(f"{where}: options.model.{key} must be a positive integer, "
                            f"got {value!r}")
        if isinstance(kind, tuple) and value not in kind:
            raise SpecError(f"{where}: options.model.{key} = {value!r}; allowed: {list(kind)}")
    if options.get("model", {}).get("branches") == "if" and cfg.plugin == "casadi":
        raise SpecError(f"{where}: options.model.branches = 'if' cannot be read by "
                        f"casadi's NL importer (it refuses if-then-else); use 'frozen'")
    solver_opts = options.get("solver", {})
    if any(isinstance(v, dict) for v in solver_opts.values()):
        raise SpecError(f"{where}: options.solver entries must be numbers, strings or booleans")
    if cfg.plugin in ("casadi", "auto"):
        import shutil

        if cfg.plugin == "casadi" or not shutil.which("ipopt"):
            import casadi as ca

            x = ca.MX.sym("x")
            try:
                ca.nlpsol("validate_options", "ipopt", {"x": x, "f": x * x},
                          {**options.get("nlpsol", {}), "ipopt": dict(solver_opts)})
            except RuntimeError as exc:
                raise SpecError(f"{where}: options.solver / options.nlpsol rejected by "
                                f"casadi/IPOPT: {solver_message(exc)}") from None


#: the solver file used when none is named, for both problems: IPOPT (the topology problem
#: with its adaptive diagonal Hessian and every trial step accepted: docs/MODEL.md section 10)
DEFAULT_SOLVER = "ipopt.toml"
DEFAULT_TOPOLOGY_SOLVER = "ipopt.toml"


def resolve_solver_path(name_or_path):
    """A path that exists, or the bare name of a shipped file (``ipopt`` or ``ipopt.toml``).

    A path with a folder in it must exist: it never falls back to a shipped
    file of the same name.
    """
    text = str(name_or_path)
    path = Path(text)
    if path.is_file():
        return path
    if path.exists():
        raise SpecError(f"solver file {text!r} is not a file")
    if path.parent == Path(".") and text not in ("", ".", ".."):
        name = text if text.endswith(".toml") else f"{text}.toml"
        candidate = shipped_file("solvers_config", name)
        if candidate.is_file():
            return candidate
    raise SpecError(f"solver file not found: {text!r}; give a path to a TOML file or one of "
                    f"the shipped names {shipped_names('solvers_config')}")


def load_solver_config(name_or_path=DEFAULT_SOLVER):
    path = resolve_solver_path(name_or_path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: cannot be read ({exc.__class__.__name__})") from None
    cfg = parse_solver_config(data, str(path))
    validate_options(cfg)
    return cfg
