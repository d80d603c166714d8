"""numpy's BLAS runs on the spec's number of threads inside a topology solve, and the
setting is restored after it."""
import numpy as np
import pytest

threadpoolctl = pytest.importorskip("threadpoolctl")

from robecolo_nlp.threads import blas_threads, casadi_blas_threads  # noqa: E402


def _blas_threads():
    return [i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]


def test_blas_threads_limits_and_restores():
    np.ones((4, 4)) @ np.ones((4, 4))        # numpy's BLAS is loaded
    before = _blas_threads()
    with blas_threads(1):
        assert _blas_threads() and all(n == 1 for n in _blas_threads())
    assert _blas_threads() == before
    with blas_threads(0):                    # 0: the library's own setting
        assert _blas_threads() == before


def test_solve_topology_runs_with_the_spec_setting(monkeypatch, spec):
    from robecolo_nlp.topology import solve

    seen = {}

    def fake(*args):
        seen["threads"] = _blas_threads()
        return "result"

    monkeypatch.setattr(solve, "_solve_topology", fake)
    assert solve.solve_topology(spec, None, 3.0, None) == "result"
    assert seen["threads"] and all(n == spec.topology.blas_threads for n in seen["threads"])


def test_casadi_openblas_is_limited_and_restored():
    """casadi's bundled OpenBLAS (MUMPS's, inside IPOPT), which threadpoolctl cannot see."""
    before = casadi_blas_threads()
    if before is None:
        pytest.skip("this casadi bundles no OpenBLAS")
    with blas_threads(1):
        assert casadi_blas_threads() == 1
    assert casadi_blas_threads() == before
