"""Fixtures of the report tests: synthetic stores (see report_synth.py), written by each writer."""

from __future__ import annotations

from pathlib import Path

import pytest

from report_synth import write_sql, write_with_store


def _writers():
    out = ["sql"]
    try:
        from cgx.store import Store  # noqa: F401

        out.append("store")
    except ImportError:
        pass
    return out


@pytest.fixture(params=_writers())
def synth_db(request, tmp_path) -> Path:
    """The MAIN + dishwasher store, written by each available writer."""
    path = tmp_path / "results.sqlite"
    if request.param == "sql":
        return write_sql(path)
    return write_with_store(path)


@pytest.fixture
def sql_db(tmp_path) -> Path:
    return write_sql(tmp_path / "results.sqlite")
