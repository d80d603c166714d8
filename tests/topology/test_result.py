"""A topology result read back is complete (the NPZ's arrays, the typed sections), validated
like a spec, writes the same bytes again, warm-starts a solve and plots."""
import copy
import json
import shutil

import numpy as np
import pytest

from robecolo_nlp.errors import SpecError
from robecolo_nlp.topology.result import (NPZ_ARRAYS, Extra, HistoryStage, PartSection,
                                          PartVertical, Solver, TopologyResult, Verification,
                                          result_files)


@pytest.fixture(scope="module")
def written(topology_coarse, tmp_path_factory):
    """(the solved k = 3 result, the model, the spec, the folder it was written to, the
    result read back from there)."""
    s, model, solved = topology_coarse
    res = copy.deepcopy(solved[3.0])      # writing records the part's files in the result
    folder = tmp_path_factory.mktemp("first")
    res.write(folder / "t.json", model.mesh)
    return res, model, s, folder, TopologyResult.from_file(folder / "t.json")


def test_write_read_write_gives_the_same_bytes(written, tmp_path):
    res, _, _, first, back = written
    back.write(tmp_path / "t.json")          # the element grid: the one read from the NPZ
    names = sorted(p.name for p in first.iterdir())
    assert names == ["t.json", "t.npz", "t_part.dxf", "t_part.svg"]
    assert sorted(p.name for p in tmp_path.iterdir()) == names
    for name in names:
        assert (tmp_path / name).read_bytes() == (first / name).read_bytes(), name
    # and the same once more, from the second copy
    again = TopologyResult.from_file(tmp_path / "t.json")
    again.write(tmp_path / "u" / "t.json")
    for name in names:
        assert (tmp_path / "u" / name).read_bytes() == (first / name).read_bytes(), name


def test_every_array_of_the_npz_is_restored(written):
    res, model, _, first, back = written
    absent = {f"warm_{n}" for n in ("lam_x", "lam_g") if res.warm_start[n] is None}
    with np.load(first / "t.npz") as npz:
        assert list(npz.files) == [n for n in NPZ_ARRAYS if n not in absent]
    for name in ("rho", "rho_physical", "part"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    assert len(back.outline_mm) == len(res.outline_mm)
    for a, b in zip(back.outline_mm, res.outline_mm):
        np.testing.assert_array_equal(a, b)
    mesh = back.grid_mesh
    assert (mesh.nx, mesh.ny, mesh.h, mesh.x0, mesh.y0) == (model.mesh.nx, model.mesh.ny,
                                                             model.mesh.h, model.mesh.x0,
                                                             model.mesh.y0)
    for a, b in zip(mesh.grid_index, model.mesh.grid_index):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(mesh.passive, model.mesh.passive)
    np.testing.assert_array_equal(mesh.centres, model.mesh.centres)
    assert back.warm_start.keys() == res.warm_start.keys()
    assert back.warm_start["beta"] == res.warm_start["beta"]
    assert back.warm_start["critical"] == [tuple(q) for q in res.warm_start["critical"]]
    for name in ("x", "lam_x", "lam_g"):
        if res.warm_start[name] is None:
            assert back.warm_start[name] is None
        else:
            np.testing.assert_array_equal(back.warm_start[name], res.warm_start[name])
    assert back.npz_other == {}


def test_the_sections_are_typed_views_of_the_json(written):
    res, _, _, _, back = written
    assert back.to_dict() == {**res.to_dict(), "densities_file": "t.npz"}
    v, solver, extra = back.verification, back.solver, back.extra
    assert isinstance(v, Verification) and isinstance(solver, Solver)
    assert isinstance(extra, Extra) and all(isinstance(h, HistoryStage) for h in back.history)
    assert v.satisfied is True and v.satisfied == v["satisfied"] == res.verification["satisfied"]
    assert v.grid_points == res.verification["grid_points"] and v.part_satisfied is True
    assert solver.iterations == res.solver["iterations"] and solver.status == res.solver["status"]
    assert [h.beta for h in back.history] == [h["beta"] for h in res.history]
    part = extra.part
    assert isinstance(part, PartSection) and isinstance(part.vertical, PartVertical)
    assert part.zz1R_kgm2 == res.extra["part"]["zz1R_kgm2"] and part.files == ["t_part.dxf",
                                                                                "t_part.svg"]
    assert part.vertical.limit_m == res.extra["part"]["vertical"]["limit_m"]
    # item access gives the stored JSON objects (what Table, json and older callers take)
    assert type(extra["part"]) is dict and extra.get("sweep") is None
    assert extra.densities_file == "t.npz"
    # a declared key the JSON does not have reads as None (a k target has no quantile)
    assert back.verification.quantile is None and "quantile" not in back.verification


def test_a_view_sees_what_the_solver_writes_into_its_objects_later(written):
    other = copy.deepcopy(written[0])
    verification, solver = dict(other.verification), dict(other.solver)
    other.verification, other.solver = verification, solver
    other.__post_init__()
    verification["part_satisfied"] = False          # the solver's own reference
    solver["success"] = False
    assert other.verification.part_satisfied is False and other.solver.success is False
    assert other.to_dict()["verification"]["part_satisfied"] is False
    other.extra["sweep"] = {"pass": "forward"}          # item writes reach the JSON object
    other.extra["sweep"]["resolve"] = {"failed": "x"}
    assert other.to_dict()["sweep"] == {"pass": "forward", "resolve": {"failed": "x"}}
    json.dumps(other.to_dict(), default=lambda o: o.tolist())


def _copy(first, tmp_path, npz_name="t.npz"):
    """The written result copied into ``tmp_path``; returns (json path, npz path, arrays)."""
    for name in ("t.json", "t_part.dxf", "t_part.svg"):
        shutil.copy(first / name, tmp_path / name)
    with np.load(first / "t.npz") as npz:
        arrays = {k: npz[k] for k in npz.files}
    return tmp_path / "t.json", tmp_path / npz_name, arrays


def _with(arrays, name, value=KeyError):
    out = dict(arrays)
    if value is KeyError:
        del out[name]
    else:
        out[name] = value(out[name]) if callable(value) else value
    return out


def _bad(a):
    a = a.astype(float).copy()
    a[0] = np.nan
    return a


@pytest.mark.parametrize("name, value, words", [
    ("rho", KeyError, ["rho: missing"]),
    ("rho", lambda a: a[:-1], ["rho: expected shape", "n_elements"]),
    ("rho", _bad, ["rho: every entry must be finite"]),
    ("rho_physical", lambda a: a + 2.0, ["rho_physical: must be <= 1.0"]),
    ("rho_physical", lambda a: a.astype(str), ["rho_physical: expected numbers"]),
    ("part", lambda a: 0.5 * a, ["part: expected 0 or 1"]),
    ("grid_ix", lambda a: a + 10_000, ["grid_ix: must be <="]),
    ("grid_iy", lambda a: a[::-1], ["grid_iy, grid_ix", "order"]),
    ("h", lambda a: 2 * a, ["h:", "element_size_m"]),
    ("passive", KeyError, ["passive: missing"]),
    ("passive", lambda a: a.astype(float), ["passive: expected true/false"]),
    ("outline_counts", lambda a: a + 1, ["outline_counts", "vertices of outline_xy"]),
    ("outline_xy", lambda a: a[:, :1], ["outline_xy: expected shape (n, 2)"]),
    ("warm_x", lambda a: a[:-1], ["warm_x: expected shape", "active elements"]),
    ("warm_beta", lambda a: -a, ["warm_beta: must be > 0"]),
    ("warm_critical", lambda a: a + 10_000, ["warm_critical", "verification grid"]),
    ("warm_critical", lambda a: a.astype(float), ["warm_critical: expected integers"]),
])
def test_a_bad_npz_names_the_array(written, tmp_path, name, value, words):
    first = written[3]
    path, npz, arrays = _copy(first, tmp_path)
    np.savez(npz, **_with(arrays, name, value))
    with pytest.raises(SpecError) as exc:
        TopologyResult.from_file(path)
    msg = str(exc.value)
    assert msg.startswith(str(npz)) and "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_an_unreadable_or_missing_npz(written, tmp_path):
    first = written[3]
    path, npz, _ = _copy(first, tmp_path)
    npz.write_bytes(b"not a zip file")
    with pytest.raises(SpecError, match="not a readable NPZ"):
        TopologyResult.from_file(path)
    npz.unlink()
    # the JSON alone reads (the Monte Carlo check needs no more); required, it is an error
    alone = TopologyResult.from_file(path)
    assert alone.rho is None and alone.grid_mesh is None and alone.outline_mm is None
    with pytest.raises(SpecError, match="densities_file: .*t.npz does not exist"):
        TopologyResult.from_file(path, arrays=True)
    # written again, it names no NPZ and no outline files it does not write beside itself
    data = alone.write(tmp_path / "again" / "t.json")
    assert "densities_file" not in data and "files" not in data["part"]
    assert sorted(p.name for p in (tmp_path / "again").iterdir()) == ["t.json"]
    assert TopologyResult.from_file(path, arrays=False).rho is None


def test_arrays_under_other_names_are_kept(written, tmp_path):
    first = written[3]
    path, npz, arrays = _copy(first, tmp_path)
    np.savez(npz, **arrays, stress=np.arange(3.0))
    back = TopologyResult.from_file(path)
    np.testing.assert_array_equal(back.npz_other["stress"], np.arange(3.0))
    back.write(tmp_path / "out" / "t.json")
    with np.load(tmp_path / "out" / "t.npz") as again:
        assert again.files[-1] == "stress"


def _json_mutated(first, tmp_path, path, value):
    data = json.loads((first / "t.json").read_text())
    node = data
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    out = tmp_path / "t.json"
    out.write_text(json.dumps(data))
    return out


@pytest.mark.parametrize("path, value, words", [
    (("verification", "satisfied"), "yes", ["verification.satisfied", "true or false"]),
    (("verification", "grid"), [41], ["verification.grid", "list of 2"]),
    (("verification", "max_ud_m", "f1"), "small", ["verification.max_ud_m.f1", "number"]),
    (("solver", "iterations"), -1, ["solver.iterations", ">= 0"]),
    (("solver", "status"), 3, ["solver.status", "string"]),
    (("history", 0, "beta"), 0.0, ["history[0].beta", "> 0"]),
    (("part", "satisfied"), None, ["part.satisfied", "true or false"]),
    (("part", "vertical", "limit_m"), 0.0, ["part.vertical.limit_m", "> 0"]),
    (("part", "files"), ["t_part.dxf", 3], ["part.files.1", "string"]),
    (("part", "link_compliance", "matrix"), [[1, 0], [0, 1]],
     ["part.link_compliance.matrix", "3 x 3"]),
    (("grayness_pct",), 140.0, ["grayness_pct", "<= 100"]),
    (("critical_vertical",), [{"x": 0.1}], ["critical_vertical[0].y", "missing"]),
    (("densities_file",), "../elsewhere.npz", ["densities_file", "beside the result"]),
    (("n_elements",), 2.5, ["n_elements", "integer"]),
])
def test_bad_sections_name_the_field(written, tmp_path, path, value, words):
    f = _json_mutated(written[3], tmp_path, path, value)
    with pytest.raises(SpecError) as exc:
        TopologyResult.from_file(f)
    msg = str(exc.value)
    assert msg.startswith(str(f)) and "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_the_companion_files_never_overwrite_the_result(written, tmp_path):
    res = written[0]
    with pytest.raises(SpecError, match="distinct"):
        res.write(tmp_path / "t.npz")
    assert not any(tmp_path.iterdir())
    files = result_files(tmp_path / "r.v2.json")
    assert [p.name for p in files.values()] == ["r.v2.json", "r.v2.npz", "r.v2_part.dxf",
                                                "r.v2_part.svg"]


def test_a_result_read_back_warm_starts_a_solve_and_plots(written, paper_lengths, tmp_path):
    from robecolo_nlp.app.plots import link_shapes
    from robecolo_nlp.solvers.config import load_solver_config
    from robecolo_nlp.topology.solve import solve_topology
    from robecolo_nlp.topology.sweep import final_design

    res, model, s, _, back = written
    cfg = load_solver_config("ipopt.toml")
    quiet = {"model": model, "log": lambda *a: None}
    # the monotone pass's restart (the final design at the final beta, q*, multipliers)
    # from the file and from memory: the same solve
    from_file = solve_topology(s, paper_lengths, 3.0, cfg, warm=final_design(back, model),
                               **quiet)
    from_memory = solve_topology(s, paper_lengths, 3.0, cfg, warm=final_design(res, model),
                                 **quiet)
    assert from_file.verification["satisfied"] and from_file.extra["part"]["satisfied"]
    assert from_file.zz1R_kgm2 == from_memory.zz1R_kgm2
    assert from_file.solver["iterations"] == from_memory.solver["iterations"]
    assert len(from_file.history) == 1       # the final stage only
    # the sweep's warm start (the design at topology.warm_start_beta) from the file
    warm = solve_topology(s, paper_lengths, 3.0, cfg, warm=back.warm_start, **quiet)
    assert warm.verification["satisfied"]
    assert warm.history[0]["beta"] == back.warm_start["beta"]
    # Fig. 7 from the file alone: its grid, blueprint, part and outline; the same picture
    link_shapes(back.grid_mesh, [("k = 3", back.rho_physical, back.part, back.outline_mm)],
                tmp_path / "file.png")
    link_shapes(model.mesh, [("k = 3", res.rho_physical, res.part, res.outline_mm)],
                tmp_path / "memory.png")
    assert (tmp_path / "file.png").read_bytes() == (tmp_path / "memory.png").read_bytes()
