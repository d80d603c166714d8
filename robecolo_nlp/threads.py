"""How many threads the BLAS libraries may use while a topology problem is solved.

Measured on this 2-core machine (docs/MODEL.md section 10, `make run` with two other
jobs running): numpy's OpenBLAS (2 threads by default) spends ~19 ms on each 22 231 x 8
by 8 x 8 product of the FE sensitivities instead of 1.5 ms, and its worker threads keep
spinning after every call, on the core CHOLMOD (single-threaded, its own OpenBLAS)
factorises on: one factorisation + solve took 80 ms against 46 ms with one BLAS thread,
and the topology stage 49.2 s against 28.3 s.  casadi bundles a third OpenBLAS (MUMPS's,
inside IPOPT; threadpoolctl does not recognise its file name): at 2 threads its workers
spun for 4.8 s of system time in one 25-iteration stage at 1 mm against 1.2 s at one
thread, the wall time the same on an idle machine.  ``topology.blas_threads``
(default 1; 0 leaves the libraries' own settings).
"""
from __future__ import annotations

import ctypes
import os
from contextlib import contextmanager
from functools import lru_cache


@lru_cache(maxsize=1)
def _casadi_openblas():
    """casadi's bundled OpenBLAS (ctypes), or None where casadi has none.

    Opened by its soname's file (``.so.0``), the one IPOPT and MUMPS link to: the wheel's
    ``.so`` is a separate copy, which, opened after IPOPT is loaded, would be a second
    library with its own threads (found in review: the limit then missed MUMPS)."""
    try:
        import casadi
    except ImportError:   # pragma: no cover - casadi is a dependency
        return None
    folder = os.path.dirname(casadi.__file__)
    path = next((os.path.join(folder, name) for name in
                 ("libcasadi-tp-openblas.so.0", "libcasadi-tp-openblas.so")
                 if os.path.exists(os.path.join(folder, name))), None)
    if path is None:
        return None
    try:
        lib = ctypes.CDLL(path)
        lib.openblas_get_num_threads.restype = ctypes.c_int
        lib.openblas_set_num_threads.argtypes = [ctypes.c_int]
        return lib
    except (OSError, AttributeError):
        return None


@contextmanager
def _limit_casadi_openblas(n):
    lib = _casadi_openblas()
    if lib is None:
        yield
        return
    before = lib.openblas_get_num_threads()
    lib.openblas_set_num_threads(int(n))
    try:
        yield
    finally:
        lib.openblas_set_num_threads(before)


def casadi_blas_threads():
    """Threads of casadi's bundled OpenBLAS now (None where there is none)."""
    lib = _casadi_openblas()
    return None if lib is None else lib.openblas_get_num_threads()


@contextmanager
def blas_threads(n: int):
    """A context limiting every loaded BLAS (numpy's, cvxopt's, casadi's) to ``n``
    threads (n = 0: no limit set)."""
    if not n:
        yield
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=int(n), user_api="blas"), _limit_casadi_openblas(n):
        yield
