"""The shipped spec mutated thousands of times: each mutation loads with every number in its
declared range, or is refused by a one-line SpecError that names the dotted field.

A mutation replaces one value (a number, a table, a list or an entry of a list) by a
huge, tiny, negative, zero, NaN or infinite number, a value of another type, a string,
a list or a table; or drops a key; or adds an unknown key.  No other exception may come
out of ``parse_spec``.
"""
import copy
import dataclasses
import datetime
import math
import random
import re
import time
import tomllib

import pytest

from robecolo_nlp import spec as S
from robecolo_nlp.errors import SpecError
from robecolo_nlp.files import shipped_file
from robecolo_nlp.spec import parse_spec

MUTATIONS = 3000
SEED = 20260517
#: the message names a dotted field (or the top level: "spec: unknown key(s) ...")
NAMED = re.compile(r"^spec (field|table) [A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+|\[\d+\])*"
                   r"( = |: )|^spec: ")

FIXED = [
    1e308, -1e308, 1e-300, -1e-300, 0, 0.0, -0.0, -1, -1.0, 1, 1.0, 2, 3.5, 0.5, 1e9, -1e9,
    2 ** 63 - 1, -(2 ** 63), 10 ** 30, math.nan, math.inf, -math.inf, True, False,
    "", "abc", "0.1", "1e-3", "outer", "laminate", None, datetime.date(2026, 1, 1),
    [], [1], [1.0, 2.0], [1, 2, 3], [0.5, 0.1], ["a"], [math.nan], [[1, 2, 3], [4, 5, 6]],
    {}, {"x": 1}, {"f1": [1, 2, 3]}, {"leg_edges": 0.4, "end_effector": 0.025},
    {"leg_edges": 0.4}, list(range(50)),
]


def _raw():
    with open(shipped_file("problems", "robecolo.toml"), "rb") as fh:
        return tomllib.load(fh)


def _paths(node, path=()):
    """Every place of a value in the TOML document: (path, value)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield path + (k,), v
            yield from _paths(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield path + (i,), v
            yield from _paths(v, path + (i,))


def _tables(node, path=()):
    if isinstance(node, dict):
        yield path, node
        for k, v in node.items():
            yield from _tables(v, path + (k,))


def _get(data, path):
    for p in path:
        data = data[p]
    return data


def _value(rng, old):
    """A replacement: a fixed awkward value, or a number near or far from the old one."""
    r = rng.random()
    if r < 0.55 or not isinstance(old, (int, float)) or isinstance(old, bool):
        return copy.deepcopy(rng.choice(FIXED))
    if r < 0.75:
        return old * 10.0 ** rng.uniform(-12, 12)
    if r < 0.85:
        return -old if old else -1.0
    if r < 0.95:
        return rng.uniform(-1e6, 1e6)
    return rng.randint(-10 ** 6, 10 ** 6)


def _dotted(path):
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def mutate(raw, rng):
    """(mutated copy, what was done, the path of the table or list that holds the change)."""
    data = copy.deepcopy(raw)
    op = rng.random()
    if op < 0.12:                      # add an unknown key to a table
        path, table = rng.choice(list(_tables(data)))
        key = f"zz_unknown_{rng.randint(0, 999)}"
        table[key] = rng.choice(FIXED)
        return data, ("add", path, key), path
    paths = list(_paths(data))
    path, old = rng.choice(paths)
    parent = _get(data, path[:-1])
    if op < 0.27:                      # drop the key, or an entry of a list
        del parent[path[-1]]
        return data, ("drop", path), path[:-1]
    if op < 0.33 and isinstance(parent, list):   # grow a list
        parent.insert(rng.randint(0, len(parent)), _value(rng, old))
        return data, ("insert", path), path[:-1]
    parent[path[-1]] = _value(rng, old)
    return data, ("set", path, parent[path[-1]]), path[:-1]


def out_of_range(obj, prefix=""):
    """Every declared number of a loaded spec outside its declared range: [(field, value)]."""
    bad = []
    if obj is None:
        return bad
    for name, decl in S.attributes(type(obj)).items():
        value = getattr(obj, name)
        where = f"{prefix}.{name}" if prefix else name
        if decl.table is not None and dataclasses.is_dataclass(value):
            bad += out_of_range(value, where)
        elif decl.table is not None and isinstance(value, tuple):
            for i, v in enumerate(value):
                if dataclasses.is_dataclass(v):
                    bad += out_of_range(v, f"{where}[{i}]")
        if decl.options and value not in decl.options:
            bad.append((where, value))
        if decl.range is None or value is None:
            continue
        if isinstance(value, dict):
            numbers = list(value.values())
        elif isinstance(value, tuple):
            numbers = [x for v in value for x in (v if isinstance(v, tuple) else (v,))]
        else:
            numbers = [value]
        for x in numbers:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not (
                    math.isfinite(x) and decl.range.contains(x)):
                bad.append((where, x))
    return bad


def test_every_mutation_loads_in_range_or_is_refused_in_one_line():
    raw = _raw()
    rng = random.Random(SEED)
    start = time.perf_counter()
    loaded = refused = 0
    problems = []
    for n in range(MUTATIONS):
        data, what, holder = mutate(raw, rng)
        try:
            spec = parse_spec(data)
        except SpecError as exc:
            refused += 1
            msg = str(exc)
            section = _dotted(holder) or (what[2] if what[0] == "add" else _dotted(what[1]))
            if "\n" in msg or not NAMED.match(msg) or section not in msg:
                problems.append((n, what, f"message: {msg!r}"))
        except Exception as exc:       # anything but a SpecError is a bug
            problems.append((n, what, f"{type(exc).__name__}: {exc}"))
        else:
            loaded += 1
            bad = out_of_range(spec)
            if what[0] == "add":
                bad.append(("unknown key accepted", what))
            if spec.topology.penalty != spec.topology.continuation[-1]:
                bad.append(("penalty", spec.topology.penalty))
            if bad:
                problems.append((n, what, f"loaded with {bad}"))
    elapsed = time.perf_counter() - start
    assert not problems, f"{len(problems)} of {MUTATIONS}, first: {problems[:5]}"
    # both outcomes are exercised, and the run stays short
    assert loaded > 0.05 * MUTATIONS and refused > 0.5 * MUTATIONS, (loaded, refused)
    assert elapsed < 30.0, elapsed


@pytest.mark.parametrize("value", [1e308, -1e308, math.nan, math.inf, 10 ** 30, "1", [1.0],
                                   {"x": 1}, None, True])
def test_every_number_of_the_shipped_spec_refuses_nonsense(value):
    """Each numeric leaf in turn, the same awkward value: refused, naming that leaf."""
    raw = _raw()
    for path, old in _paths(raw):
        if isinstance(old, bool) or not isinstance(old, (int, float)):
            continue
        data = copy.deepcopy(raw)
        _get(data, path[:-1])[path[-1]] = value
        with pytest.raises(SpecError) as exc:
            parse_spec(data)
        msg = str(exc.value)
        assert "\n" not in msg and _dotted(path[:-1]) in msg, (path, msg)
