"""The results store: one SQLite file that training writes and the reports read.

- :mod:`cgx.store.schema`: the three tables (runs, metrics, episodes);
- :mod:`cgx.store.store`: :class:`Store`, the one class over the file (writes, and read-only
  opening for the reports);
- :mod:`cgx.store.reader`: :class:`Selection` and the reads the reports make;
- :mod:`cgx.store.transfer`: CSV export (``cgx db export``) and import (``cgx db import``);
- :mod:`cgx.store.carry`: the unfinished runs' checkpoints that travel with an export.

No SQL is written outside this package.
"""

from cgx.store.reader import Selection
from cgx.store.schema import STATUSES, now
from cgx.store.store import Store

__all__ = ["STATUSES", "Selection", "Store", "now"]
