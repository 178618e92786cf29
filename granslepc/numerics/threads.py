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

from ..errors import InputError

log = logging.getLogger(__name__)


ENVIRONMENT = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def for_cli(requested: int | None, environ) -> dict:
    """The CLI's choice: `requested` threads, else those the environment sets (left to the libraries), else 1.
    A variable set to anything but a positive integer is ignored with a warning naming it; the libraries may have
    read it their own way, so the count is then set explicitly (the first valid variable's, else 1)."""
    valid, invalid = environment_threads(environ)
    for name in invalid:
        log.warning("ignoring %s=%r: not a positive integer (BLAS threads per process)", name, environ[name])
    if requested is None and valid and not invalid:
        return current()
    return limit(requested or next(iter(valid.values()), 1))


def environment_threads(environ) -> tuple:
    """({name: threads} of the ENVIRONMENT variables set to a positive integer, [names of those set otherwise]);
    an empty variable counts as unset."""
    valid, invalid = {}, []
    for name in ENVIRONMENT:
        value = environ.get(name, "").strip()
        if value.isascii() and value.isdigit() and int(value) >= 1:
            valid[name] = int(value)
        elif value:
            invalid.append(name)
    return valid, invalid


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
