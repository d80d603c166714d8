"""Sphinx configuration of the robecolo_nlp documentation (``make docs``).

Pages are Markdown (MyST).  Before the pages are read, ``_generate`` writes into
``docs/_generated/`` (not a source folder: the pages include from it):

- ``cli.md``: every subcommand's ``--help``, from the argparse parser itself;
- ``spec_reference.md``: the reference of every spec field, from
  ``robecolo_nlp.spec_reference.markdown()`` when that module exists, otherwise from
  the spec's dataclasses (their fields and defaults) and the comments of the shipped
  ``problems/robecolo.toml``;
- ``api_example.py`` / ``api_example_output.txt``: the README's Python example (the block
  between ``<!-- api-example-start -->`` and ``<!-- api-example-end -->``), run as written
  (about half a minute on two cores);
- ``tutorial/``: the output and figures of ``docs/tutorial/your_own_robot.py``, which
  is run here (the quick settings: about 20 s on two cores).

A script that fails fails the build.  ``ROBECOLO_DOCS_REUSE=1`` keeps the two scripts' output
of the previous build (for editing pages).

Build: ``make docs`` (``sphinx-build -W --keep-going``: every warning is an error).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"
sys.path.insert(0, str(ROOT))

import robecolo_nlp  # noqa: E402

# -- project -----------------------------------------------------------------

project = "robecolo_nlp"
author = "the RobEcolo team"
copyright = "2026, the RobEcolo team"
release = robecolo_nlp.__version__
version = release

# -- general -----------------------------------------------------------------

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
]
source_suffix = {".md": "markdown"}
root_doc = "index"
# _generated is included by the pages, never read as pages itself;
# benchmark_lengths_solvers.md (written by a benchmark) is included by benchmarks.md
exclude_patterns = ["_build", "_generated", "benchmark_lengths_solvers.md",
                    "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 4

autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_default_options = {"members": True, "show-inheritance": False}
napoleon_google_docstring = True
napoleon_numpy_docstring = True

nitpicky = False

# -- HTML --------------------------------------------------------------------

html_theme = "furo"
html_title = f"robecolo_nlp {release}"
html_static_path: list[str] = []


# -- generated pages ---------------------------------------------------------

def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.is_file() or path.read_text() != text:
        path.write_text(text)


def _cli_reference() -> str:
    """Every subcommand's help, as argparse formats it."""
    os.environ["COLUMNS"] = "100"   # argparse wraps at $COLUMNS: a fixed width
    from robecolo_nlp.app.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = ["# Command line", "",
           "`python -m robecolo_nlp COMMAND ...` (or the `robecolo` script the package "
           "installs). This page is generated from the command line's own parser when the "
           "documentation is built.", "",
           "```text", parser.format_help().rstrip(), "```", ""]
    for name, sp in sub.choices.items():
        out += [f"## `{name}`", "", "```text", sp.format_help().rstrip(), "```", ""]
    return "\n".join(out)


def module_map() -> str:
    """Every module of the package with the first sentence of its docstring, by layer."""
    import ast

    package = ROOT / "robecolo_nlp"
    out = ["# Module map", "",
           "Every module of the package and what it is, from the first line of its own "
           "docstring (generated when the documentation is built). Data flows one way: spec "
           "→ models → problem builders → solver drivers → results → verification and "
           "application (`tests/test_layout.py`).", ""]
    folder = None
    for path in sorted(package.rglob("*.py"), key=lambda p: (p.parent.as_posix(), p.name)):
        rel = path.relative_to(package.parent)
        if rel.parent.as_posix() != folder:
            folder = rel.parent.as_posix()
            out += ["", f"## `{folder.replace('/', '.')}`", "", "| module | what it is |",
                    "|---|---|"]
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        first = " ".join(doc.strip().split("\n\n")[0].split())
        out.append(f"| `{path.name}` | {first.replace('|', '&#124;')} |")
    return "\n".join(out) + "\n"


# .. spec reference: the fallback ............................................

def _toml_comments(path: Path) -> dict[str, str]:
    """``section.key`` -> the comment on the key's line in the shipped spec file (and
    ``section`` -> the comment on the table's header line)."""
    comments, section = {}, ""
    for line in path.read_text().splitlines():
        stripped = line.strip()
        header = re.match(r"^\[([^\]]+)\]\s*(#\s*(.*))?$", stripped)
        if header:
            section = header.group(1).strip()
            if header.group(3):
                comments[section] = header.group(3).strip()
            continue
        item = re.match(r"^([A-Za-z0-9_]+)\s*=\s*(.*?)\s+#\s*(.*)$", stripped)
        if item:
            key = f"{section}.{item.group(1)}" if section else item.group(1)
            comments[key] = item.group(3).strip()
    return comments


def _fields(obj):
    """(name, default) of a spec section: dataclass fields or pydantic model fields."""
    if dataclasses.is_dataclass(obj):
        out = []
        for f in dataclasses.fields(obj):
            if f.default is not dataclasses.MISSING:
                default = f.default
            elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
                default = f.default_factory()                   # type: ignore[misc]
            else:
                default = dataclasses.MISSING
            out.append((f.name, default))
        return out
    model_fields = getattr(type(obj), "model_fields", None)
    if isinstance(model_fields, dict):
        out = []
        for name, info in model_fields.items():
            default = getattr(info, "default", dataclasses.MISSING)
            if type(default).__name__ == "PydanticUndefinedType":
                default = dataclasses.MISSING
            out.append((name, default))
        return out
    return None


def _value(v) -> str:
    if v is dataclasses.MISSING:
        return "(required)"
    if dataclasses.is_dataclass(v) or hasattr(type(v), "model_fields"):
        return "(table)"
    if isinstance(v, float):
        return f"`{v:g}`"
    if isinstance(v, tuple):
        v = list(v)
    text = repr(v).replace("|", "\\|")
    return f"`{text}`"


def _spec_reference_fallback() -> str:
    from robecolo_nlp.spec import load_spec

    spec = load_spec()
    toml_path = Path(spec.source)
    comments = _toml_comments(toml_path) if toml_path.is_file() else {}
    with open(toml_path, "rb") as fh:
        shipped = tomllib.load(fh) if toml_path.is_file() else {}
    out = ["# Spec reference", "",
           "The problem is one TOML file, read by `robecolo_nlp.load_spec(path)` (or "
           "`--spec FILE` on the command line) into frozen, validated objects; the shipped "
           "file is `problems/robecolo.toml`. This page is generated when the documentation "
           "is built, from the spec's declarations (`robecolo_nlp/spec.py`: every field and "
           "its default) and the comments of the shipped file. Units are SI unless the key "
           "says otherwise. A key that is not listed is refused; a key that is left out "
           "takes its default.", ""]
    for section, sub in _fields(spec) or []:
        value = getattr(spec, section, None)
        fields = _fields(value) if value is not None else None
        if fields is None:
            continue
        out += [f"## `[{section}]`", ""]
        if comments.get(section):
            out += [comments[section], ""]
        out += ["| key | default | shipped file | notes |", "|---|---|---|---|"]
        table = shipped.get(section, {}) if isinstance(shipped, dict) else {}
        names = [name for name, _ in fields]
        for name, default in fields:
            current = getattr(value, name, dataclasses.MISSING)
            in_file = "-" if name not in table else _value(current)
            note = comments.get(f"{section}.{name}", "").replace("|", "\\|")
            out.append(f"| `{name}` | {_value(default)} | {in_file} | {note} |")
        # keys of the shipped file that the parser maps onto other fields (e.g. a table)
        for name, raw in table.items():
            if name in names:
                continue
            note = (comments.get(f"{section}.{name}")
                    or comments.get(f"{section}.{name}".rstrip(".")) or "").replace("|", "\\|")
            shown = "(table)" if isinstance(raw, dict) else _value(raw)
            out.append(f"| `{name}` | - | {shown} | {note} |")
        out.append("")
    return "\n".join(out)


def _spec_reference() -> tuple[str, str]:
    try:
        from robecolo_nlp.spec_reference import markdown
    except ImportError:
        return _spec_reference_fallback(), "the spec's dataclasses (fallback)"
    text = markdown()
    if not text.lstrip().startswith("# "):
        text = "# Spec reference\n\n" + text
    return text, "robecolo_nlp.spec_reference.markdown()"


# .. the tutorial, executed ..................................................

TUTORIAL = DOCS / "tutorial" / "your_own_robot.py"
TUTORIAL_OUT = GENERATED / "tutorial"


def _run_tutorial() -> None:
    results = TUTORIAL_OUT / "results"
    if results.exists():
        shutil.rmtree(results)
    TUTORIAL_OUT.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, str(TUTORIAL), str(results)], cwd=ROOT, env=env,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"docs/tutorial/your_own_robot.py failed (exit {proc.returncode}):\n"
                           f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    # the results folder's absolute path would differ from machine to machine
    output = proc.stdout.replace(str(results), "results/your_own_robot")
    _write(TUTORIAL_OUT / "output.txt", output)
    _write(TUTORIAL_OUT / "wall.txt", f"{wall:.0f}\n")
    print(f"[robecolo docs] tutorial ran in {wall:.1f} s")


API_EXAMPLE = re.compile(r"<!-- api-example-start -->\s*```python\n(.*?)```\s*"
                         r"<!-- api-example-end -->", re.S)


def _run_api_example() -> None:
    """The README's Python example, run as it is written there."""
    match = API_EXAMPLE.search((ROOT / "README.md").read_text())
    if not match:
        raise RuntimeError("README.md: no ```python block between <!-- api-example-start --> "
                           "and <!-- api-example-end -->")
    script = GENERATED / "api_example.py"
    _write(script, match.group(1))
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, str(script)], cwd=GENERATED, env=env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"the README's Python example failed (exit {proc.returncode}):\n"
                           f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    _write(GENERATED / "api_example_output.txt", proc.stdout)
    print(f"[robecolo docs] README example ran in {time.perf_counter() - t0:.1f} s")


def _generate(app) -> None:
    GENERATED.mkdir(exist_ok=True)
    _write(GENERATED / "cli.md", _cli_reference())
    _write(GENERATED / "modules.md", module_map())
    text, origin = _spec_reference()
    _write(GENERATED / "spec_reference.md", text)
    print(f"[robecolo docs] spec reference from {origin}")
    # ROBECOLO_DOCS_REUSE=1 keeps the scripts' output of the previous build (editing pages)
    reuse = os.environ.get("ROBECOLO_DOCS_REUSE") == "1"
    if reuse and (GENERATED / "api_example_output.txt").is_file():
        print("[robecolo docs] README example not re-run (ROBECOLO_DOCS_REUSE=1)")
    else:
        _run_api_example()
    if reuse and (TUTORIAL_OUT / "output.txt").is_file():
        print("[robecolo docs] tutorial not re-run (ROBECOLO_DOCS_REUSE=1)")
    else:
        _run_tutorial()


_BAR = re.compile(r"(?<!\\)\|")


def _plain_bars(app, what, name, obj, options, lines) -> None:
    """The docstrings write norms as |u| (plain text); reStructuredText would read
    |u| as a substitution, so bars are escaped (table rows, which start and end with a bar,
    and grid-table borders are left alone)."""
    for i, line in enumerate(lines):
        text = line.strip()
        table_row = len(text) > 1 and text.startswith("|") and text.endswith("|") \
            and text.count("|") > 2
        border = text.startswith(("+-", "+="))
        if not (table_row or border):
            lines[i] = _BAR.sub(r"\\|", line)


def _prose_attribute_docstring(self) -> list[str]:
    """napoleon reads an attribute's docstring ``x: y`` as "type x, description y"; this
    package's attribute comments (``#: ...``) are prose, so they are kept as written."""
    return self._consume_to_end()


def setup(app):
    from sphinx.ext.napoleon import docstring as napoleon_docstring

    napoleon_docstring.GoogleDocstring._parse_attribute_docstring = _prose_attribute_docstring
    app.connect("builder-inited", _generate)
    app.connect("autodoc-process-docstring", _plain_bars)
    return {"parallel_read_safe": True}

