"""The main job, coarse: ``run --quick`` end to end, and its numbers against the
stored reference (the layout change must not move them)."""
import json
import sys
from pathlib import Path

import pytest

from robecolo_nlp.app.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from regression import differences, numbers  # noqa: E402

REFERENCE = Path(__file__).resolve().parents[1] / "data" / "quick_reference.json"


@pytest.fixture(scope="session")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick")
    assert main(["run", "--quick", "--out", str(out)]) == 0
    return out


@pytest.mark.slow
def test_quick_run_numbers_equal_the_stored_reference(quick_run):
    """Every number to 1e-9 relative, timings aside, against ``tests/data/quick_reference.json``.

    The restructuring into subpackages was checked against ``run --quick`` of
    commit 44d73ee (555 numbers, none moved); the reference was regenerated
    when the model changed on purpose (filter self-weight, rim ties, robust
    projection: see docs/MODEL.md) and must be regenerated only then."""
    reference = json.loads(REFERENCE.read_text())
    bad = differences(reference, numbers(quick_run))
    assert not bad, f"{len(bad)} of {len(reference)} numbers moved, e.g. {bad[:5]}"


@pytest.mark.slow
def test_quick_run_writes_every_stage(quick_run):
    summary = json.loads((quick_run / "summary.json").read_text())
    assert set(summary["stages"]) == {"check_paper", "lengths", "topology", "montecarlo"}
    for k in (2, 3, 4, 5):
        for name in (f"topology_k{k}.json", f"topology_k{k}.npz", f"montecarlo_k{k}.json",
                     f"topology_k{k}_part.dxf", f"topology_k{k}_part.svg"):
            assert (quick_run / name).stat().st_size > 0, name
        data = json.loads((quick_run / f"topology_k{k}.json").read_text())
        assert data["part"]["satisfied"] and data["part"]["files"] == [
            f"topology_k{k}_part.dxf", f"topology_k{k}_part.svg"]
        mc = json.loads((quick_run / f"montecarlo_k{k}.json").read_text())
        assert mc["link_compliance_of"] == "part"
    assert "## Monte Carlo" in (quick_run / "summary.md").read_text()


@pytest.mark.slow
def test_quick_run_zz1r_is_non_decreasing_in_k(quick_run):
    """The sweep's monotone pass (a design for a higher k satisfies every lower k): the
    kept zz1R never falls as k grows."""
    zz1r = [json.loads((quick_run / f"topology_k{k}.json").read_text())["zz1R_kgm2"]
            for k in (2, 3, 4, 5)]
    assert all(a <= b for a, b in zip(zz1r, zz1r[1:])), zz1r
