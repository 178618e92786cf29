"""Threads per process of the BLAS libraries (OpenBLAS: numpy's, LAPACK's and PETSc/SLEPc's, one shared library).

These eigenproblems are banded systems and Krylov bases of a few thousand unknowns: a threaded BLAS only adds
synchronisation, and under MPI (one process per core) or beside other jobs it oversubscribes the cores.
Measured on the 2-core development machine with other jobs running (point B, n 400, one SLEPc solve at a
complex target): 0.49-1.0 s with OpenBLAS's default 2 threads, 0.08-0.16 s with one. The CLI therefore
runs one thread per process unless told otherwise (``granslepc --threads N``, or OPENBLAS_NUM_THREADS /
OMP_NUM_THREADS in the environment, e.g. a batch script's); Python users call :func:`limit` themselves. Needs threadpoolctl (Debian python3-threadpoolctl); without it nothing is changed
and the caller is told to set OPENBLAS_NUM_THREADS=1 in the environment instead.
"""
from __future__ import annotations

import logging

from .errors import InputError

log = logging.getLogger(__name__)


ENVIRONMENT = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def for_cli(requested: int | None, environ) -> dict:
    """The CLI's choice: `requested` threads, else those the environment sets (left to the libraries), else 1."""
    if requested is None and any(environ.get(name) for name in ENVIRONMENT):
        return current()
    return limit(requested or 1)


def limit(n: int) -> dict:
    """Set the BLAS and OpenMP libraries loaded in this process to n threads; {library: threads} as set
    (empty without threadpoolctl)."""
    if not (isinstance(n, int) and n >= 1):
        raise InputError(f"threads must be an integer >= 1, got {n!r}")
    try:
        import threadpoolctl
    except ImportError:
        log.warning("threadpoolctl is not installed: BLAS threads left as they are (set OPENBLAS_NUM_THREADS=1, "
                    "or install python3-threadpoolctl / threadpoolctl)")
        return {}
    threadpoolctl.threadpool_limits(limits=n)
    return current()


def current() -> dict:
    """{library (internal API, e.g. openblas): threads} of the BLAS and OpenMP libraries loaded now."""
    try:
        import threadpoolctl
    except ImportError:
        return {}
    return {info["internal_api"]: info["num_threads"] for info in threadpoolctl.threadpool_info()}
