"""Independent tasks split over MPI ranks (mpi4py), with a progress line on rank 0.

A sweep is a list of tasks and a function of one task returning plain data. Rank r does the tasks
i = r, r + size, ...; every rank gets all results back, in task order. Without a communicator (or with
one rank) it runs serially and needs no MPI.
"""
from __future__ import annotations

import sys
import time


def world():
    """mpi4py's COMM_WORLD, or None where mpi4py is missing (serial run)."""
    try:
        from mpi4py import MPI
    except ImportError:
        return None
    return MPI.COMM_WORLD


def run(func, tasks: list, comm=None, label: str = "sweep", progress: bool = True) -> list:
    """[func(t) for t in tasks], the tasks dealt round-robin over the ranks of `comm`."""
    size, rank = (comm.Get_size(), comm.Get_rank()) if comm is not None else (1, 0)
    mine = list(range(rank, len(tasks), size))
    start = time.perf_counter()
    done = {}
    for count, i in enumerate(mine, 1):
        done[i] = func(tasks[i])
        if progress and rank == 0:
            elapsed = time.perf_counter() - start
            eta = elapsed / count * (len(mine) - count)
            print(f"{label}: {count}/{len(mine)} tasks of rank 0 done ({len(tasks)} on {size} rank(s)), "
                  f"{elapsed:.0f} s elapsed, ~{eta:.0f} s to go", file=sys.stderr, flush=True)
    if size > 1:
        merged = {}
        for part in comm.allgather(done):
            merged.update(part)
        done = merged
    return [done[i] for i in range(len(tasks))]


def on_root(func, comm=None):
    """func() computed on rank 0 only and broadcast (pickled) to every rank of `comm`; an exception raised on
    rank 0 is raised on every rank. Serial without a communicator."""
    if comm is None or comm.Get_size() == 1:
        return func()
    result, error = None, None
    if comm.Get_rank() == 0:
        try:
            result = func()
        except Exception as exc:  # re-raised on every rank below
            error = exc
    result, error = comm.bcast((result, error), root=0)
    if error is not None:
        raise error
    return result


def mapper(comm=None, progress: bool = True):
    """A map(func, tasks, label) over the ranks of `comm`, the form the atlas takes."""
    def map_tasks(func, tasks, label="sweep"):
        return run(func, tasks, comm=comm, label=label, progress=progress)
    return map_tasks
