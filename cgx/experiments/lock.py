"""One process per run: an exclusive lock on ``<run_dir>/.lock`` while a run trains or evaluates.

Why a file lock (flock) rather than the store's ``running`` status: a killed process leaves its
row ``running``, but the OS releases its lock, so ``cgx status`` can tell an interrupted run from a
live one and a second ``cgx run`` cannot train the same run at once.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

from cgx.errors import CgxError


class RunBusy(CgxError):
    """Another process holds this run's lock (it is being trained right now)."""


@contextlib.contextmanager
def run_lock(run_dir: str | Path):
    """An exclusive, non-blocking lock on ``<run_dir>/.lock``; released by the OS if we die."""
    path = Path(run_dir) / ".lock"
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunBusy(f"{run_dir} is locked by another process (a run in progress)") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        os.close(fd)


def is_locked(run_dir: str | Path) -> bool:
    """Whether some live process holds the run's lock (used by ``cgx status`` to spot stale runs)."""
    path = Path(run_dir) / ".lock"
    if not path.exists():
        return False
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False
