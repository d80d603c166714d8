"""The architecture as a test: data flows one way through the subpackages.

errors/files/spec -> model -> solvers -> lengths | topology -> checks -> app.
An import from a later layer into an earlier one, or between the two
problems, fails here.
"""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "robecolo_nlp"
LAYER = {"errors": 0, "files": 0, "spec": 0, "threads": 0, "progress": 0, "spec_reference": 0,
         "model": 1, "solvers": 2, "lengths": 3, "topology": 3, "checks": 4, "app": 5,
         "__init__": 6, "__main__": 6}


def _unit(module_path):
    """robecolo_nlp.<unit>... -> unit (subpackage or top-level module)."""
    parts = module_path.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _edges():
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        module = ".".join(rel.parts)
        package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
        package = package.removesuffix(".__init__")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                if node.module:
                    yield module, ".".join(base + [node.module])
                else:   # from . import name: the module "name" of that package
                    for alias in node.names:
                        yield module, ".".join(base + [alias.name])
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("robecolo_nlp"):
                yield module, node.module


def test_no_import_goes_up_a_layer_or_across_problems():
    bad = []
    for source, target in _edges():
        s, t = _unit(source), _unit(target)
        if s == t:
            continue
        if LAYER[t] > LAYER[s] or {s, t} == {"lengths", "topology"}:
            bad.append(f"{source} -> {target}")
    assert not bad, bad


def test_the_graph_is_not_empty():
    units = {(_unit(s), _unit(t)) for s, t in _edges()}
    assert ("app", "lengths") in units and ("topology", "model") in units
    assert ("model", "spec") in units      # models read the spec's names


def test_every_module_says_what_it_is():
    """The module map of the documentation (docs/reference/modules.md) is built from each
    module's docstring: every module has one, and its first paragraph is a sentence."""
    missing = []
    for path in PACKAGE.rglob("*.py"):
        doc = ast.get_docstring(ast.parse(path.read_text()))
        if path.name != "__main__.py" and (not doc or len(doc.split()) < 3):
            missing.append(path.relative_to(PACKAGE).as_posix())
    assert not missing, missing


def _module_edges():
    """(module, imported module) for every relative import, at the top or inside a
    function (an import inside a function only hides a cycle)."""
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        module = ".".join(rel.parts).removesuffix(".__init__")
        package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                names = [node.module] if node.module else [a.name for a in node.names]
                for name in names:
                    yield module, ".".join(base + [name])


def test_no_import_cycle_between_modules():
    """The imports between modules form no cycle (e.g. part -> result -> part)."""
    graph = {}
    modules = {".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts)
               .removesuffix(".__init__") for p in PACKAGE.rglob("*.py")}
    for source, target in _module_edges():
        # "from .x import name": the module x, or a package's submodule x
        if target in modules:
            graph.setdefault(source, set()).add(target)
    state, cycles = {}, []

    def visit(node, path):
        state[node] = "open"
        for nxt in graph.get(node, ()):
            if state.get(nxt) == "open":
                cycles.append(path[path.index(nxt):] + [nxt] if nxt in path else [node, nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, cycles


#: problem 2's entry points: they take a ``Spec`` (or its ``TopologyInputs``) and convert it
#: on entry; nothing below them sees the spec
SPEC_ENTRY_POINTS = {("topology/solve.py", "solve_topology"),
                     ("topology/sweep.py", "solve_k_values")}


#: problem 1's models and its NLP builder (its driver, ``lengths/solve.py``, and its report
#: read the requirements and the labels of the spec)
LENGTHS_LAYERS = ("lengths/constraints.py", "lengths/judge.py", "lengths/nlp.py",
                  "lengths/pyomo_model.py", "lengths/rectangle.py")
#: the functions that take a spec apart: problem 2's inputs, problem 1's model parameters
SPEC_ADAPTERS = {("lengths/constraints.py", "from_spec")}


def spec_readers(package=PACKAGE):
    """(file, function, what) wherever a model, problem-2 module or problem 1's NLP builder
    takes or reads a whole spec: a parameter named ``spec``, or the name ``spec`` used beyond
    the one conversion ``TopologyInputs.of(spec)`` of an entry point.  ``topology/inputs.py``
    and ``ModelParameters.from_spec`` are where the spec is taken apart."""
    found = []
    paths = [p for sub in ("model", "topology") for p in sorted((package / sub).rglob("*.py"))]
    paths += [package / rel for rel in LENGTHS_LAYERS]
    for path in paths:
        rel = path.relative_to(package).as_posix()
        if rel == "topology/inputs.py":
            continue
        for fn in ast.walk(ast.parse(path.read_text())):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            args = [a.arg for a in fn.args.args + fn.args.kwonlyargs]
            if "spec" not in args:
                continue
            uses = [n for n in ast.walk(fn) if isinstance(n, ast.Name) and n.id == "spec"]
            converted = [n for n in ast.walk(fn) if isinstance(n, ast.Call)
                         and ast.unparse(n.func) == "TopologyInputs.of"
                         and [ast.unparse(a) for a in n.args] == ["spec"]]
            if (rel, fn.name) in SPEC_ENTRY_POINTS and len(uses) == 1 and converted:
                continue
            if (rel, fn.name) in SPEC_ADAPTERS:
                continue
            found.append((rel, fn.name, f"takes spec, uses it {len(uses)} time(s)"))
    return found


def test_each_layer_of_problem_2_gets_its_tables_not_the_spec():
    """The link model gets the material, [link] and [topology], the robot models the robot,
    its requirements and the material's moments, the targets the material and
    [topology.probability]: the spec is taken apart once, by
    ``topology.inputs.TopologyInputs``."""
    assert spec_readers() == []
