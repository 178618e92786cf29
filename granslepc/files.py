"""Atomic file writes: a temporary file in the target's folder, then rename (a reader, a killed job or a
concurrent MPI rank never sees half a file)."""
from __future__ import annotations

import contextlib
import os
import tempfile


@contextlib.contextmanager
def atomic_path(path: str):
    """A temporary path in the folder of `path` (created; an unpredictable name, created exclusively),
    flushed to disk and renamed to `path` when the block completes; removed where it raises or is interrupted
    (SIGTERM too, where the command line turns it into SystemExit)."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(path)}.tmp-")
    os.close(fd)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write(path: str, data: bytes) -> None:
    """Write `data` to `path` atomically; OSError where that fails."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
