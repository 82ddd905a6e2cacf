"""SIGTERM stops a sweep the way ``--time-limit`` does: each training run finishes its update,
saves a checkpoint there and stops (resumable), runs not started stay so, evaluations under way
finish; ``cgx run`` then exits 143 (128 + SIGTERM).

Why: SIGTERM is how work is stopped on purpose: ``kill PID``, ``timeout``, Slurm at a job's time
limit or preemption, a container stopping. Its default action kills the process mid-update, and
the run resumes from its last periodic checkpoint, losing up to ``save_interval`` updates (50 in
the cpu profile: minutes of a chair run). SIGINT is no substitute: a sweep started in the
background with ``&`` ignores it. A second SIGTERM kills at once (checkpoint writes are atomic, so
the run still resumes from its last saved one).

The flag is per process. Pool workers get a shared event from the parent (the parent's handler
sets it, so ``kill PARENT`` reaches runs in the workers) and their own handler (a SIGTERM sent to a
worker directly, or to the whole process group, stops that worker's run the same way).
"""

from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager
from typing import Any, Iterator

_requested = threading.Event()
_shared: Any = None  # a multiprocessing Event shared with pool workers, or None


def requested() -> bool:
    """Whether a SIGTERM (here, or in the pool's parent) asked this process to stop."""
    return _requested.is_set() or (_shared is not None and _shared.is_set())


def request(signum: int | None = None, frame: Any = None) -> None:
    """The SIGTERM handler: ask for a stop; a second request kills the process at once."""
    if _requested.is_set() and signum is not None:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        return
    _requested.set()
    if _shared is not None:
        _shared.set()


@contextmanager
def stop_on_sigterm(shared: Any = None) -> Iterator[None]:
    """Within: SIGTERM requests a stop instead of killing the process. Clears an earlier request
    on entry and restores the previous handler on exit. ``shared``: an event pool workers watch.
    Off the main thread (where Python cannot install handlers) it only clears and watches."""
    global _shared
    _requested.clear()
    _shared = shared
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, request) if main else None
    try:
        yield
    finally:
        if main:  # None: the previous handler was not installed from Python (a C extension's)
            signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)
        _shared = None


def install_in_worker(shared: Any) -> None:
    """A pool worker's initialiser: watch the parent's event and handle SIGTERM for the worker's
    lifetime."""
    global _shared
    _shared = shared
    signal.signal(signal.SIGTERM, request)


class TimeLimitReached(Exception):
    """The sweep's ``--time-limit`` passed, or a SIGTERM asked it to stop (this module):
    the run saved a checkpoint at its last update and stopped. ``by``: "time limit" or "SIGTERM"."""

    def __init__(self, message: str, by: str = "time limit"):
        super().__init__(message)
        self.by = by
