"""Independent tasks split over MPI ranks (mpi4py), with progress on rank 0.

:func:`run`: a list of tasks and a function of one task returning plain data; rank r does the tasks
i = r, r + size, ...; every rank gets all results back, in task order (the atlas).
:func:`handed`: the same, each task handed to whichever rank is free, the costliest first (the critical search).
:func:`dynamic`: tasks of unequal cost handed out one at a time to groups of ranks, each group on its own
sub-communicator (batch jobs). Without a communicator (or with one rank) both run serially and need no MPI.
"""
from __future__ import annotations

import logging
import time

import numpy as np

from .errors import InputError

log = logging.getLogger(__name__)


def world():
    """mpi4py's COMM_WORLD, or None where mpi4py is missing (serial run)."""
    try:
        from mpi4py import MPI
    except ImportError:
        return None
    return MPI.COMM_WORLD


def node_share(comm=None) -> float:
    """The fraction of the ranks of `comm` (mpi4py) that run on this machine, 1 serially: the share of a
    distributed object (an LU's factors) that this machine's memory holds. Collective."""
    if comm is None or comm.Get_size() == 1:
        return 1.0
    from mpi4py import MPI
    local = comm.Split_type(MPI.COMM_TYPE_SHARED)
    share = local.Get_size() / comm.Get_size()
    local.Free()
    return share


def run(func, tasks: list, comm=None, label: str = "sweep", progress: bool = True) -> list:
    """[func(t) for t in tasks], the tasks dealt round-robin over the ranks of `comm` (mpi4py); an exception
    raised by a task on one rank is raised on every rank once each has done its tasks (none left waiting)."""
    size, rank = (comm.Get_size(), comm.Get_rank()) if comm is not None else (1, 0)
    mine = list(range(rank, len(tasks), size))
    start = time.perf_counter()
    done, error = {}, None
    for count, i in enumerate(mine, 1):
        try:
            done[i] = func(tasks[i])
        except Exception as exc:  # under MPI re-raised on every rank below
            if size == 1:
                raise
            error = exc
            break
        if progress and rank == 0:
            elapsed = time.perf_counter() - start
            eta = elapsed / count * (len(mine) - count)
            log.info("%s: %d/%d tasks of rank 0 done (%d on %d rank(s)), %.0f s elapsed, ~%.0f s to go", label,
                     count, len(mine), len(tasks), size, elapsed, eta)
    return _gathered(comm, done, error, len(tasks))


def handed(func, tasks: list, comm=None, costs=None) -> list:
    """[func(t) for t in tasks], the tasks handed out one at a time, the costliest first (`costs`, estimates;
    else in order), to whichever rank of `comm` (mpi4py) is free (a shared counter: tasks of unequal cost,
    whose results must not depend on where they ran); every rank gets all results, in task order; an
    exception raised by a task is raised on every rank once the others are done."""
    order = sorted(range(len(tasks)), key=lambda i: -costs[i]) if costs is not None else list(range(len(tasks)))
    if comm is None or comm.Get_size() == 1:
        done = {i: func(tasks[i]) for i in order}
        return [done[i] for i in range(len(tasks))]
    counter = _Counter(comm)
    done, error = {}, None
    while error is None and (j := counter.add(0)) < len(order):
        try:
            done[order[j]] = func(tasks[order[j]])
        except Exception as exc:  # re-raised on every rank by _gathered
            error = exc
    comm.Barrier()
    counter.free()
    return _gathered(comm, done, error, len(tasks))


def _gathered(comm, done: dict, error, count: int) -> list:
    """The results {task index: result} of every rank of `comm` in task order, on every rank; the first
    rank's exception (error: this rank's, or None) raised on every rank."""
    if comm is not None and comm.Get_size() > 1:
        merged, errors = {}, []
        for part, failed in comm.allgather((done, error)):
            merged.update(part)
            errors += [failed] if failed is not None else []
        if errors:
            raise errors[0]
        done = merged
    return [done[i] for i in range(count)]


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


class _Counter:
    """Two integers on rank 0 (next task, tasks done) that any rank increments atomically (MPI one-sided
    fetch-and-add, passive target: rank 0 need not take part)."""

    def __init__(self, comm):
        from mpi4py import MPI
        self.MPI = MPI
        self.win = MPI.Win.Allocate(2 * 8 if comm.Get_rank() == 0 else 0, 8, comm=comm)
        if comm.Get_rank() == 0:
            np.frombuffer(self.win.tomemory(), dtype=np.int64)[:] = 0
        comm.Barrier()

    def add(self, slot: int, value: int = 1) -> int:
        """The value before adding."""
        out = np.zeros(1, dtype=np.int64)
        self.win.Lock(0)
        self.win.Fetch_and_op(np.array([value], dtype=np.int64), out, 0, target_disp=slot, op=self.MPI.SUM)
        self.win.Unlock(0)
        return int(out[0])

    def free(self):
        self.win.Free()


class Progress:
    """'label: done/total tasks, rate, ETA' lines on logging, at most every `every` seconds."""

    def __init__(self, total: int, label: str, every: float = 2.0):
        self.total, self.label, self.every = total, label, every
        self.start = self.last = time.perf_counter()

    def update(self, done: int, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - self.last < self.every:
            return
        self.last = now
        elapsed = now - self.start
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else float("nan")
        log.info("%s: %d/%d tasks done, %.3g tasks/min, %.0f s elapsed, ETA %.0f s", self.label, done, self.total,
                 60 * rate, elapsed, eta)


def dynamic(func, tasks: list, comm=None, ranks_per_task: int = 1, on_done=None, label: str = "sweep") -> None:
    """func(task, group) for every task; tasks go one at a time to the next free group of `ranks_per_task`
    ranks (group: that group's mpi4py sub-communicator, None when serial). on_done(task, result) runs on the
    group's first rank as each task finishes (e.g. to write it). func must not raise: record failures in its
    result (a group whose rank raises ends the job rather than leaving the others waiting)."""
    size = comm.Get_size() if comm is not None else 1
    if not (isinstance(ranks_per_task, int) and ranks_per_task >= 1 and size % ranks_per_task == 0):
        raise InputError(f"ranks-per-task must divide the {size} rank(s), got {ranks_per_task!r}")
    progress = Progress(len(tasks), label)
    if size == 1:
        for count, task in enumerate(tasks, 1):
            result = func(task, None)
            if on_done is not None:
                on_done(task, result)
            progress.update(count, force=count == len(tasks))
        return
    rank = comm.Get_rank()
    group = comm.Split(rank // ranks_per_task, rank)
    counter = _Counter(comm)
    leader = group.Get_rank() == 0
    while True:
        i = counter.add(0) if leader else None
        i = group.bcast(i, root=0)
        if i >= len(tasks):
            break
        result = func(tasks[i], group)
        if leader:
            if on_done is not None:
                on_done(tasks[i], result)
            done = counter.add(1) + 1
            if rank == 0:
                progress.update(done)
    comm.Barrier()
    if rank == 0:
        progress.update(counter.add(1, 0), force=True)
    counter.free()   # collective: not on an error path, where the other ranks may not get here
    group.Free()
