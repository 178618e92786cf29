"""The command line's process: logging from the first rank, signals (exit 128 + number; under MPI the job is
aborted), exit codes, and failures reported once per job."""
from __future__ import annotations

import logging
import os
import signal
import sys
import time

from .. import parallel

SECOND_SAY = 2.0   # s a rank other than 0 waits before it reports an internal error (rank 0 may report it first)


def configure_logging(quiet: bool) -> None:
    """Progress and information on stderr from the first MPI rank only (MPI starts here, before PETSc, which
    joins it), warnings from every rank. NumExpr's "defaulting to N threads" note (logged at
    INFO whenever xarray imports it) is not ours: its logger keeps warnings only."""
    rank = world_rank()
    level = logging.WARNING if quiet or rank != 0 else logging.INFO
    logging.basicConfig(level=level, format=f"granslepc[{rank}] %(levelname)s %(name)s: %(message)s")
    logging.getLogger("granslepc").setLevel(level)
    logging.getLogger("numexpr.utils").setLevel(logging.WARNING)


SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)   # exit 128 + number: 130, 143, 129, 131


def signalled(signum, frame):
    """A signal ends the run with 128 + its number. Serially it unwinds (SIGINT as Ctrl-C, KeyboardInterrupt):
    temporary files are removed on the way out. Under MPI it reached this rank only (a scheduler's or a user's
    kill) and the others would wait for it in their next collective call: the job is aborted, every rank ends
    and mpirun returns 128 + signum."""
    name = signal.Signals(signum).name
    if world_size() > 1:
        _line(f"rank {world_rank()} terminated by {name}: aborting every rank")
        abort(128 + signum)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    _line(f"terminated by {name}")
    raise SystemExit(128 + signum)


def abort(code: int) -> None:
    """End every rank of the MPI job now with `code` (MPI_Abort: mpirun returns it)."""
    parallel.world().Abort(code)


EXIT_CODES = {0: "done", 1: "internal error (one line; the traceback with --debug), or a full disk",
              2: "bad input, nothing written",
              3: "no steady flow: (h, nubar) or (theta, nu_wall) outside the steady-flow domain (a physical answer)",
              4: "the solver did not converge what was asked (no physical mode)",
              5: "sweep: every task failed (the file records each task's message)",
              129: "hung up (SIGHUP)", 130: "interrupted (Ctrl-C, SIGINT)", 131: "quit (SIGQUIT)",
              141: "the reader of the output went away (`| head`: the rest is not printed)",
              143: "terminated (SIGTERM)"}


def say(message: str) -> None:
    """One line on stderr, from the first MPI rank only (every rank meets the same error and exits with the
    same code)."""
    if world_rank() == 0:
        _line(message)


def _line(message: str) -> None:
    """'granslepc: message' and its newline in one write (print writes them apart: under mpirun another process's
    output, e.g. MPI_ABORT's banner, could land between them)."""
    sys.stderr.write(f"granslepc: {message}\n")
    sys.stderr.flush()


def world_rank() -> int:
    """This process's rank in the MPI job (parallel.world(): 0 serially, or without mpi4py)."""
    comm = parallel.world()
    return comm.Get_rank() if comm is not None else 0


def world_size() -> int:
    """Ranks of the MPI job (1 serially, or without mpi4py)."""
    comm = parallel.world()
    return comm.Get_size() if comm is not None else 1


def fail(message: str) -> int:
    """One line for a failure that may meet one rank only, once per job: serially, or under MPI from rank 0, or
    from the failing rank where rank 0 did not fail (another rank waits SECOND_SAY s for rank 0 to end the job
    first); exit code 1, under MPI by aborting the job (the other ranks would wait for this one)."""
    if world_size() > 1 and world_rank() != 0:
        time.sleep(SECOND_SAY)
    _line(message)
    if world_size() > 1:
        abort(1)
    return 1


def closed_output() -> int:
    """The reader of stdout went away (`granslepc spectrum | head`): stop quietly, as a pipe's writer does, with
    128 + SIGPIPE; stdout goes to /dev/null first (the interpreter's last flush would fail again). Under MPI every
    rank ends (the others would wait for this one)."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    if world_size() > 1:
        abort(128 + signal.SIGPIPE)
    return 128 + signal.SIGPIPE


def internal_error(exc) -> int:
    return fail(f"internal error on rank {world_rank()}: {type(exc).__name__}: {exc} (--debug shows the traceback)")
