"""Sweeps through the injectable runner: a 2-worker dask cluster gives the
serial results."""
import pytest

from robecolo_nlp.errors import SpecError
from robecolo_nlp.app.runner import SerialRunner, make_runner, topology_case

RECT = {"x_min": -0.4, "x_max": 0.4, "y_min": 0.286, "y_max": 0.486}
# the default solver file (NLopt's MMA ends k = 2 infeasible at 6 mm, where the geometric
# rows hold 14 mm features on 6 mm elements)
CASES = [{"lengths": (0.125, 0.28, 0.4, RECT), "k": k, "element_size": 0.006,
          "solver": "ipopt.toml"} for k in (2.0, 4.0)]


@pytest.mark.slow
def test_dask_local_cluster_matches_serial():
    pytest.importorskip("distributed")
    serial = SerialRunner().map(topology_case, CASES)
    with make_runner("dask", workers=2) as runner:
        assert len(runner.client.scheduler_info()["workers"]) == 2
        parallel = runner.map(topology_case, CASES)
    assert parallel == serial
    assert all(r["satisfied"] for r in serial) and serial[0]["k"] == 2.0


def test_unknown_runner_is_refused():
    with pytest.raises(SpecError, match="'dask'"):
        make_runner("mpi")


def test_independent_solves_go_through_the_monotone_pass(monkeypatch, spec):
    """Cold solves through a runner can come out heavier at a lower k: the monotone pass
    then runs in this process on the runner's results, as after a warm sweep."""
    from dataclasses import replace
    from types import SimpleNamespace

    from robecolo_nlp.app import runner as runner_module
    from robecolo_nlp.topology import sweep

    def cold(case):
        return SimpleNamespace(k=case["k"], extra={})

    seen = {}

    def monotone(results, k_values, s, lengths, cfg, model, log):
        seen.update(ks=k_values, model=model, passes=[r.extra["sweep"]["pass"] for r in results])
        return results[::-1]

    monkeypatch.setattr(runner_module, "topology_solve", cold)
    monkeypatch.setattr(sweep, "monotone_pass", monotone)
    on = replace(spec, topology=replace(spec.topology, monotone_k=True))
    out = runner_module.solve_k_independently(SerialRunner(), on, None, [2.0, 3.0], None,
                                              model="the model")
    assert [r.k for r in out] == [3.0, 2.0]           # what the pass returned
    assert seen == {"ks": [2.0, 3.0], "model": "the model",
                    "passes": ["independent (serial runner)"] * 2}
    off = replace(spec, topology=replace(spec.topology, monotone_k=False))
    seen.clear()
    out = runner_module.solve_k_independently(SerialRunner(), off, None, [2.0, 3.0], None,
                                              model="the model")
    assert [r.k for r in out] == [2.0, 3.0] and not seen
