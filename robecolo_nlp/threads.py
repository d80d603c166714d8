"""How many threads numpy's BLAS may use while a topology problem is solved.

Measured on this 2-core machine (docs/MODEL.md section 10, `make run` with two other
jobs running): numpy's OpenBLAS (2 threads by default) spends ~19 ms on each 22 231 x 8
by 8 x 8 product of the FE sensitivities instead of 1.5 ms, and its worker threads keep
spinning after every call, on the core CHOLMOD (single-threaded, its own OpenBLAS)
factorises on: one factorisation + solve took 80 ms against 46 ms with one BLAS thread,
and the topology stage 49.2 s against 28.3 s.  ``topology.blas_threads`` (default 1;
0 leaves the library's own setting).
"""
from __future__ import annotations

from contextlib import nullcontext


def blas_threads(n: int):
    """A context limiting every loaded BLAS to ``n`` threads (n = 0: no limit set)."""
    if not n:
        return nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=int(n), user_api="blas")
