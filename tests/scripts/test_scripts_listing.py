"""Every script in ``benchmarks/`` and ``reports/diagnostics/`` has a smoke test here.

The test of ``<folder>/<name>.py`` is the function ``test_<folder>_<name>`` in one of this
folder's ``test_*.py`` files. Why a listing: a script added without a test is how the learner
benchmark came to break unnoticed (issue 31).
"""

from __future__ import annotations

import ast
from pathlib import Path

from scripts_helpers import ROOT

FOLDERS = ("benchmarks", "reports/diagnostics")


def scripts(root: Path = ROOT) -> list[Path]:
    return sorted(p for folder in FOLDERS for p in (root / folder).glob("*.py"))


def expected_test(script: Path) -> str:
    return f"test_{script.parent.name}_{script.stem}"


def defined_tests(folder: Path = Path(__file__).parent) -> set[str]:
    """Names of the test functions the test files of ``folder`` define at module level."""
    names = set()
    for path in folder.glob("test_*.py"):
        tree = ast.parse(path.read_text())
        names |= {n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name.startswith("test_")}
    return names


def untested(found: list[Path], tests: set[str]) -> list[str]:
    return [str(p.relative_to(ROOT)) for p in found if expected_test(p) not in tests]


def test_every_script_has_a_smoke_test():
    found = scripts()
    assert len(found) >= 4 and {p.parent.name for p in found} == {"benchmarks", "diagnostics"}
    assert untested(found, defined_tests()) == []


def test_the_listing_catches_a_script_without_a_test(tmp_path):
    (tmp_path / "benchmarks").mkdir()
    (tmp_path / "reports" / "diagnostics").mkdir(parents=True)
    for rel in ("benchmarks/env_throughput.py", "benchmarks/new_bench.py", "reports/diagnostics/new_probe.py"):
        (tmp_path / rel).write_text("")
    found = [ROOT / p.relative_to(tmp_path) for p in scripts(tmp_path)]
    assert untested(found, defined_tests()) == ["benchmarks/new_bench.py", "reports/diagnostics/new_probe.py"]
    (tmp_path / "test_more.py").write_text("def test_benchmarks_new_bench():\n    pass\n")
    assert untested(found, defined_tests() | defined_tests(tmp_path)) == ["reports/diagnostics/new_probe.py"]
