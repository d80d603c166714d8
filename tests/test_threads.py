"""numpy's BLAS runs on the spec's number of threads inside a topology solve, and the
setting is restored after it."""
import numpy as np
import pytest

threadpoolctl = pytest.importorskip("threadpoolctl")

from robecolo_nlp.threads import blas_threads, casadi_blas_threads  # noqa: E402


def _blas_threads():
    return [i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]


def _another_count(before):
    """A thread count that differs from every library's current one, so that a limit that
    does nothing is seen (1 where BLAS runs several threads, else 2)."""
    return 1 if any(n != 1 for n in before) else 2


def _limited_to(n):
    """The BLAS thread counts inside ``blas_threads(n)``; skips where this BLAS cannot run
    n threads (a single-threaded build)."""
    with blas_threads(n):
        now = _blas_threads()
    if n > 1 and all(x == 1 for x in now):
        pytest.skip(f"this BLAS does not run {n} threads")
    return now


def test_blas_threads_limits_and_restores():
    np.ones((4, 4)) @ np.ones((4, 4))        # numpy's BLAS is loaded
    before = _blas_threads()
    n = _another_count(before)
    now = _limited_to(n)
    assert now and all(x == n for x in now) and now != before
    assert _blas_threads() == before
    with blas_threads(0):                    # 0: the library's own setting
        assert _blas_threads() == before


def test_solve_topology_runs_with_the_spec_setting(monkeypatch, spec):
    from dataclasses import replace

    from robecolo_nlp.topology import solve

    np.ones((4, 4)) @ np.ones((4, 4))
    before = _blas_threads()
    n = _another_count(before)
    _limited_to(n)
    seen = {}

    def fake(*args):
        seen["threads"] = _blas_threads()
        return "result"

    monkeypatch.setattr(solve, "_solve_topology", fake)
    other = replace(spec, topology=replace(spec.topology, blas_threads=n))
    solve.solve_topology(other, None, 3.0, None)
    assert seen["threads"] and all(x == n for x in seen["threads"])
    assert _blas_threads() == before


CHECK_AFTER_IPOPT = """
import casadi as ca
x = ca.MX.sym("x", 2)
ca.nlpsol("s", "ipopt", {"x": x, "f": ca.sumsqr(x - 1)},
          {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False})(x0=[0, 0])
from robecolo_nlp.threads import blas_threads, casadi_blas_threads
before = casadi_blas_threads()
with blas_threads(1):
    inside = casadi_blas_threads()
with open("/proc/self/maps") as fh:
    copies = {line.split()[-1] for line in fh if "libcasadi-tp-openblas" in line}
print(before, inside, casadi_blas_threads(), len(copies))
"""


def test_casadi_openblas_is_limited_and_restored():
    """casadi's bundled OpenBLAS (MUMPS's, inside IPOPT), which threadpoolctl cannot see:
    in a fresh process where IPOPT has already run, the limit reaches the copy IPOPT uses
    (one copy mapped), and is restored."""
    import os
    import subprocess
    import sys

    if casadi_blas_threads() is None:
        pytest.skip("this casadi bundles no OpenBLAS")
    if not os.path.exists("/proc/self/maps"):
        pytest.skip("needs /proc/self/maps")
    out = subprocess.run([sys.executable, "-c", CHECK_AFTER_IPOPT], capture_output=True,
                         text=True, check=True).stdout.split()
    before, inside, after, copies = (int(v) for v in out[-4:])
    assert inside == 1 and after == before and copies == 1
