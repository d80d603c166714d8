"""What a command line may ask for: values, resource limits and output paths, checked
before any work starts.

Values that override a spec key are checked by that key's rule
(``spec.RULES``, read by the same ``Table.number`` as the spec parser), so
``--k`` obeys ``reliability.k_values`` and ``--element-size`` obeys
``topology.element_size_m``.  Every failure is a ``SpecError`` naming the
option and what is allowed (exit code 2).

Resource limits guard against inputs that are valid but would allocate
far more than a workstation has (a 0.1 mm mesh, a billion Monte Carlo
robots): they are estimates made before allocation, with the number that
was too large and the limit in the message.

Output paths are checked writable (or creatable) and distinct from every
input and from each other before anything is computed, so a long solve is
never lost to a typo in ``--out``.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

from ..errors import SolveError, SpecError
from ..spec import GRID_MIN_POINTS, RULES, Table

#: Monte Carlo robots per run; (robots x grid points) per run; grid points
MAX_SAMPLES = 10_000_000
MAX_GRID_POINTS = 5_000
MAX_SAMPLE_POINTS = 2_000_000_000
#: points of one fine-grid judge map (2 mm on the paper design: 254 045)
MAX_JUDGE_POINTS = 20_000_000
#: vertical fields of view per --fov-sweep (each is one judge map)
MAX_FOV_SWEEP = 20
#: cells of the structured grid a link mesh is cut from (1 mm, paper lengths: 29 241)
MAX_MESH_CELLS = 600_000
#: Monte Carlo seed range (numpy.random.default_rng)
MAX_SEED = 2 ** 63 - 1
#: largest reliability factor k accepted (P(u > E + k sigma) <= 1/k^2 = 1e-6 at k = 1000;
#: beyond, the Chebyshev and Cantelli bounds overflow and no design is feasible)
MAX_K = 1000.0


def _value(option, value, rule_key=None, **rule):
    rule = {**(RULES[rule_key] if rule_key else {}), **rule}
    try:
        return Table({option: value}, "").number(option, **rule)
    except SpecError as exc:
        hint = f" (the rule of {rule_key})" if rule_key else ""
        raise SpecError(f"{exc}{hint}") from None


def parse_number(option, text):
    """A float from the command line, or a SpecError naming the option."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return float(text)
    try:
        return float(str(text).strip())
    except ValueError:
        raise SpecError(f"{option}: expected a number, got {text!r}") from None


def parse_integer(option, text, low=None, high=None):
    if isinstance(text, int) and not isinstance(text, bool):
        value = text
    else:
        raw = str(text).strip()
        try:
            value = int(raw, 10)
        except ValueError:
            try:                       # 1e5 is a whole number too
                as_float = float(raw)
            except ValueError:
                as_float = math.nan
            if not (math.isfinite(as_float) and as_float.is_integer()):
                raise SpecError(f"{option}: expected a whole number, got {text!r}") from None
            value = int(as_float)
    if low is not None and value < low:
        raise SpecError(f"{option}: must be >= {low}, got {value}")
    if high is not None and value > high:
        raise SpecError(f"{option}: must be <= {high:,}, got {value:,}")
    return value


def _number_list(option, text, example):
    if isinstance(text, (list, tuple)):
        return [parse_number(option, v) for v in text]
    parts = [p.strip() for p in str(text).split(",")]
    if not any(parts):
        raise SpecError(f"{option}: expected comma-separated numbers, e.g. {example}; "
                        f"got {text!r}")
    if not all(parts):
        raise SpecError(f"{option}: empty entry in {text!r}; expected comma-separated "
                        f"numbers, e.g. {example}")
    return [parse_number(option, p) for p in parts]


def k_label(k):
    """How a k value names its files (``topology_k3.json``)."""
    return f"{k:g}"


def k_values(text, option="--k"):
    """Reliability factors: the rule of reliability.k_values, no two naming the same file."""
    values = [_value(option, v, "reliability.k_values") for v in _number_list(option, text, "2,3,4")]
    return check_distinct_k(values, option)


def p_fail_values(text, option="--p-fail"):
    """Failure probabilities in (0, 0.5) (the rule of reliability.p_fail_values), each once."""
    values = [_value(option, v, "reliability.p_fail")
              for v in _number_list(option, text, "1e-3,2e-4")]
    seen = set()
    for p in values:
        if f"{p:g}" in seen:
            raise SpecError(f"{option}: p_fail = {p!r} is given twice (to 6 significant "
                            f"digits); give each target once")
        seen.add(f"{p:g}")
    return tuple(values)


def check_distinct_k(values, option="reliability.k_values"):
    """Each k at most MAX_K and naming its own files."""
    seen = {}
    for k in values:
        if k > MAX_K:
            raise SpecError(f"{option}: k = {k!r} is above {MAX_K:g} (a failure probability "
                            f"below 1e-6 by Chebyshev; no design reaches it)")
        label = k_label(k)
        if label in seen:
            same = "is given twice" if seen[label] == k else \
                f"and {seen[label]!r} both name files '_k{label}'"
            raise SpecError(f"{option}: k = {k!r} {same}; give each k once "
                            f"(distinct to 6 significant digits)")
        seen[label] = k
    return tuple(values)


def element_size(text):
    return _value("--element-size", parse_number("--element-size", text),
                  "topology.element_size_m")


def judge_step(text):
    return _value("--step", parse_number("--step", text), "length_problem.verify_step_m")


def fov_sweep(text):
    values = [_value("--fov-sweep", v, low=0.0, low_open=True, high=180.0, high_open=True,
                     unit="deg") for v in _number_list("--fov-sweep", text, "47,55,60")]
    if len(values) > MAX_FOV_SWEEP:
        raise SpecError(f"--fov-sweep: {len(values)} fields of view; at most {MAX_FOV_SWEEP} "
                        f"(each is one fine-grid judge map)")
    return tuple(values)


def samples(text, option="--samples"):
    return parse_integer(option, text, low=2, high=MAX_SAMPLES)


def samples_or_auto(text, option="--samples"):
    """A number of robots, or None for 'auto' (chosen from the design's target)."""
    if isinstance(text, str) and text.strip().lower() == "auto":
        return None
    return samples(text, option)


def seed(text):
    return parse_integer("--seed", text, low=0, high=MAX_SEED)


def grid(values):
    if values is None or len(values) != 2:
        raise SpecError(f"--grid: expected two whole numbers NX NY, got {values!r}")
    nx, ny = (parse_integer("--grid", v, low=GRID_MIN_POINTS) for v in values)
    if nx * ny > MAX_GRID_POINTS:
        raise SpecError(f"--grid: {nx} x {ny} = {nx * ny} configurations; at most "
                        f"{MAX_GRID_POINTS} (e.g. 101 x 41)")
    return nx, ny


# --------------------------------------------------------------------------
# resource limits
# --------------------------------------------------------------------------

def check_montecarlo_size(n_samples, grid_shape, what="--samples x --grid"):
    points = int(grid_shape[0]) * int(grid_shape[1])
    if n_samples * points > MAX_SAMPLE_POINTS:
        raise SpecError(f"{what}: {n_samples} robots x {points} configurations = "
                        f"{n_samples * points:.3g} deflection solves; at most "
                        f"{MAX_SAMPLE_POINTS:.3g} per run")


def judge_points(l0, l1, l2, step):
    """Points of the judge's map (``lengths.judge.default_region`` on a ``step`` grid)."""
    reach = 0.5 * l0 + l1 + l2
    return (math.floor(2 * reach / step) + 2) * (math.floor((l1 + l2) / step) + 2)


def check_judge_size(design, step, what):
    n = judge_points(design.l0, design.l1, design.l2, step)
    if n > MAX_JUDGE_POINTS:
        finest = math.sqrt(n / MAX_JUDGE_POINTS) * step
        raise SpecError(f"{what}: a {step * 1e3:g} mm judge grid on this design has {n:.3g} "
                        f"points; at most {MAX_JUDGE_POINTS:.3g} (step >= {finest * 1e3:.2f} mm)")


def mesh_cells(l1, width, h):
    """Cells of the bounding grid of a link mesh (stadium of length l1, width ``width``)."""
    return math.ceil((l1 + width) / h + 2) * math.ceil(width / h + 2)


def check_mesh_size(spec, l1, what):
    t = spec.topology
    n = mesh_cells(l1, spec.link.width_m, t.element_size_m)
    if n > MAX_MESH_CELLS:
        finest = t.element_size_m * math.sqrt(n / MAX_MESH_CELLS)
        raise SpecError(f"{what}: a {t.element_size_m * 1e3:g} mm mesh of a {l1 * 1e3:.0f} mm "
                        f"link has about {n:.3g} elements; at most {MAX_MESH_CELLS:.3g} "
                        f"(element size >= {finest * 1e3:.2f} mm)")


def check_loads(spec, what="requirements.loads_N"):
    """A deflection requirement needs a load: all-zero loads would pass anything."""
    if all(abs(f[0]) + abs(f[1]) == 0 for f in spec.requirements.loads_N):
        raise SpecError(f"{what}: every load has zero force (f1 = {list(spec.requirements.loads_N[0])}"
                        f", f2 = {list(spec.requirements.loads_N[1])}); a stiffness "
                        f"requirement needs a force")


# --------------------------------------------------------------------------
# results that cannot be trusted
# --------------------------------------------------------------------------

def check_robot(result, robot, grid_shape, path):
    """What the Monte Carlo checker assumes of a topology result and the validating
    reader does not check: a compliance, a distal link with an area, a reachable
    workspace.  Any of these wrong gives numbers that look like a verdict."""
    import numpy as np

    def bad(msg):
        raise SpecError(f"{path}: {msg}")

    if result.k is not None and result.k > MAX_K:
        bad(f"k: {result.k!r} is above {MAX_K:g}")
    # the design's compliance, and the one the checker uses (the part's when there is one)
    compliances = [("link_compliance", result.link_compliance, result.modulus_Pa)]
    source = getattr(robot, "source", "design")
    if source != "design":
        compliances.append((f"{source}.link_compliance", robot.link_compliance,
                            robot.modulus_Pa))
    e_mean = result.material["E_mean_Pa"]
    for which, matrix, modulus in compliances:
        c = np.asarray(matrix, float)
        if c.shape != (3, 3) or not np.all(np.isfinite(c)):
            bad(f"{which}.matrix: expected a finite 3 x 3 compliance")
        eig = np.linalg.eigvalsh(0.5 * (c + c.T))
        if not eig.min() > 0:
            bad(f"{which}.matrix: not positive definite (eigenvalues "
                f"{', '.join(f'{e:.3g}' for e in eig)}); not a compliance")
        if not math.isclose(modulus, e_mean, rel_tol=1e-6):
            bad(f"{which}.modulus_Pa = {modulus!r} differs from material.E_mean_Pa = "
                f"{e_mean!r}: the compliance is given at the mean modulus")
    if not (robot.distal_area > 0 and math.isfinite(robot.l2 / robot.distal_area)):
        bad(f"distal_link: diameter_m = {result.distal_link['diameter_m']!r} gives no "
            f"cross-section area")
    r = robot.rectangle
    xs, ys = np.meshgrid(np.linspace(r["x_min"], r["x_max"], grid_shape[0]),
                         np.linspace(r["y_min"], r["y_max"], grid_shape[1]))
    points = [("workspace_rectangle", xs.ravel(), ys.ravel())]
    if robot.critical:
        points.append(("critical_configurations", np.array([q["x"] for q in robot.critical]),
                       np.array([q["y"] for q in robot.critical])))
    lo, hi = abs(robot.l1 - robot.l2), robot.l1 + robot.l2
    for what, x, y in points:
        out = np.zeros(x.shape, bool)
        for ax in (-0.5 * robot.l0, 0.5 * robot.l0):
            d = np.hypot(x - ax, y)
            out |= (d <= lo) | (d >= hi)
        if out.any():
            bad(f"{what}: {int(out.sum())} of {out.size} configurations are out of reach of "
                f"links l0 = {robot.l0:g}, l1 = {robot.l1:g}, l2 = {robot.l2:g} m "
                f"(|l1 - l2| < |C - A_i| < l1 + l2 needed)")


def check_montecarlo_finite(report, worst, design):
    """A deflection that is NaN or inf compares false with u_max: no verdict, not a pass."""
    import numpy as np

    bad = int(np.count_nonzero(~np.isfinite(worst)))
    if bad:
        raise SolveError(f"montecarlo: {bad} of {worst.size} robots have a NaN or infinite "
                         f"worst deflection for {design} (a workspace the links cannot reach, or "
                         f"a compliance that is not positive definite); no verdict")
    t = report.get("taylor_vs_mc")
    if t and not all(math.isfinite(t[key]) for key in ("mean_rel_err", "std_rel_err")):
        raise SolveError(f"montecarlo: the Taylor check at q* is not finite for {design} "
                         f"(moduli or compliance out of range); no verdict")


# --------------------------------------------------------------------------
# paths
# --------------------------------------------------------------------------

def _key(path):
    p = Path(path).expanduser()
    try:
        return str(p.resolve(strict=False))
    except (OSError, RuntimeError):
        return str(p.absolute())


def _same(a, b):
    if _key(a) == _key(b):
        return True
    try:
        return os.path.exists(a) and os.path.exists(b) and os.path.samefile(a, b)
    except OSError:
        return False


def check_writable(option, path, folder=False):
    """``path`` can be written (an existing file or a new one in a creatable folder)."""
    p = Path(path).expanduser()
    if str(path) == "" or p.name in ("", ".", ".."):
        if not folder:
            raise SpecError(f"{option}: {str(path)!r} is not a file name")
    if p.exists():
        if folder:
            if not p.is_dir():
                raise SpecError(f"{option}: {path} exists and is not a folder")
            if not os.access(p, os.W_OK | os.X_OK):
                raise SpecError(f"{option}: folder {path} is not writable")
            return
        if p.is_dir():
            raise SpecError(f"{option}: {path} is a folder; give a file name")
        if not os.access(p, os.W_OK) or not os.access(p.parent, os.W_OK | os.X_OK):
            raise SpecError(f"{option}: {path} is not writable")
        return
    parent = p if folder else p.parent
    probe = parent if str(parent) else Path(".")
    while not probe.exists():
        if probe.is_symlink():
            raise SpecError(f"{option}: {probe} is a broken link; cannot create {path}")
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise SpecError(f"{option}: cannot create {path}: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise SpecError(f"{option}: cannot write {path}: folder {probe} is not writable")


def plot_formats():
    from matplotlib.figure import Figure

    return tuple(sorted(Figure().canvas.get_supported_filetypes()))


def check_plot(option, path):
    suffix = Path(path).suffix.lstrip(".").lower()
    if suffix:
        formats = plot_formats()
        if suffix not in formats:
            raise SpecError(f"{option}: {path}: .{suffix} is not a figure format; use one of "
                            f"{', '.join('.' + f for f in formats)}")


def check_outputs(outputs, inputs=(), folders=()):
    """Every output writable, none the same as another or as an input.

    ``outputs`` / ``inputs``: (label, path) pairs (None paths are skipped);
    ``folders``: (label, path) of output folders.  Nothing is created.
    """
    outputs = [(o, p) for o, p in outputs if p is not None]
    inputs = [(o, p) for o, p in inputs if p is not None]
    for option, path in folders:
        check_writable(option, path, folder=True)
    for i, (option, path) in enumerate(outputs):
        check_writable(option, path)
        for in_option, in_path in inputs:
            if _same(path, in_path):
                raise SpecError(f"{option}: {path} is also the input {in_option}; writing it "
                                f"would overwrite the input — choose another file")
        for other, other_path in outputs[:i]:
            if _same(path, other_path):
                what = f"{other} and {option}" if other != option else option
                raise SpecError(f"{what} would both write {path}; give distinct files")
