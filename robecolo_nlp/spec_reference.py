"""The spec reference: every declared field of ``robecolo_nlp.spec`` as Markdown.

``markdown()`` lists each field once, physical inputs (the robot, its camera,
its material, its requirements, the paper's values) before solver settings,
by TOML table: dotted name, type, default, unit, range, kind, description.
A table used at several places (a design in ``reference_design``,
``length_problem.starts`` and ``reference.design``) is listed at its first
place; the others refer to it.

``python -m robecolo_nlp.spec_reference [FILE]`` writes it (default: stdout).
"""
import math
import sys

from . import spec as S


def _toml(value):
    """A default as it would be written in the TOML file."""
    if value is None:
        return "(absent)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and math.isfinite(value):
        return S._fmt(value)
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f'"{_toml(k).strip(chr(34))}" = {_toml(v)}'
                               for k, v in value.items()) + "}"
    return str(value)


def _default(decl):
    if decl.required:
        return "required"
    if decl.type_text in ("table",):
        return ""
    if decl.keys:
        return "{" + ", ".join(f"{k} = {_toml(v)}"
                               for k, v in zip(decl.keys, decl.default_value())) + "}"
    return _toml(decl.default_value())


def _cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def rows():
    """(dotted name, table path, Decl, note) for every field, each declared class once."""
    seen, out = {}, []

    def walk(cls, prefix):
        for name, decl in cls.__spec_decls__.items():
            if not decl.is_input:
                continue
            dotted = f"{prefix}.{name}" if prefix else name
            sub = decl.table
            if sub is not None and sub in seen:
                out.append((dotted, prefix, decl, f"a table like `{seen[sub]}`"))
                continue
            if sub is not None:
                seen[sub] = dotted
            out.append((dotted, prefix, decl, ""))
            if sub is not None:
                walk(sub, dotted + ("[]" if decl.type_text.endswith("tables") else ""))

    walk(S.Spec, "")
    return out


def declared_names():
    """The dotted name of every field the reference lists."""
    return [r[0] for r in rows()]


_HEAD = ("| Field | Type | Default | Unit | Range | Kind | Description |\n"
         "|---|---|---|---|---|---|---|")


def markdown():
    """The Markdown reference of the spec (a string)."""
    parts = [
        "# Problem spec reference",
        "",
        "Every key of a problem spec (`problems/robecolo.toml`), generated from its "
        "declaration in `robecolo_nlp/spec.py`.  Units are SI unless the key says "
        "otherwise; a range `(a, b]` excludes a and includes b.  Unknown keys are refused, "
        "and so is a value outside its range, with one line naming the dotted field.",
    ]
    titles = {S.PHYSICAL: "Physical inputs", S.SOLVER: "Solver settings"}
    all_rows = rows()
    docs = {dotted + ("[]" if decl.type_text.endswith("tables") else ""): decl.doc
            for dotted, _, decl, note in all_rows if decl.table is not None and not note}
    for kind in S.KINDS:
        parts += ["", f"## {titles[kind]}"]
        tables = {}
        for dotted, parent, decl, note in all_rows:
            if decl.kind != kind or (decl.type_text == "table" and not note):
                continue
            tables.setdefault(parent, []).append((dotted, decl, note))
        for parent, entries in tables.items():
            parts += ["", f"### `[{parent}]`" if parent else "### top level", ""]
            if parent in docs:
                parts += [docs[parent], ""]
            parts.append(_HEAD)
            for dotted, decl, note in entries:
                rng = decl.range.text() if decl.range is not None else ""
                doc = decl.doc + (f" ({note})" if note else "")
                parts.append("| " + " | ".join(_cell(c) for c in (
                    f"`{dotted}`", decl.type_text, _default(decl), decl.unit, rng, decl.kind,
                    doc)) + " |")
    derived = [(cls, d) for cls in _classes() for d in cls.__spec_decls__.values() if d.derived]
    if derived:
        parts += ["", "## Derived attributes", "",
                  "Attributes of the loaded spec computed from the keys above; giving one "
                  "in the file is refused with what to give instead.", ""]
        for cls, d in derived:
            parts.append(f"- `{cls.__name__}.{d.name}`: {d.doc}")
    parts += ["", "## Kept as given", "",
              "- `[montecarlo]`: a table read by later stages, kept as given in "
              "`spec.extra[\"montecarlo\"]`."]
    return "\n".join(parts) + "\n"


def _classes():
    out, todo = [], [S.Spec]
    while todo:
        cls = todo.pop(0)
        if cls in out:
            continue
        out.append(cls)
        todo += [d.table for d in cls.__spec_decls__.values() if d.table is not None]
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    text = markdown()
    if argv:
        with open(argv[0], "w", encoding="utf-8") as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
