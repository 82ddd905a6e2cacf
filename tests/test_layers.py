"""The package's layers, held by its imports.

Every ``import`` and ``from ... import`` in cgx/ (at module level and inside functions), every
``importlib.import_module("cgx....")`` and every ``"cgx.module:function"`` factory string (the task
registry's) is an arrow from the importing module's layer to the imported one's. Allowed arrows:

- ground (``cgx``, ``cgx.errors``, ``cgx.contracts``): imported by everyone, imports no other layer;
- config (``cgx.config``): over ground;
- assets over ground; sim over assets; rl over ground only (and rsl_rl, never mujoco);
- store over ground (no torch, mujoco or rsl_rl: it holds numbers, it runs nothing);
- experiments over config, assets, sim, rl and store;
- report over store only (no torch, mujoco or rsl_rl: it reads the store and draws);
- play (rollouts for people: videos, policy export, the goals figure, the demo) over experiments and report;
- cli (``cgx.cli``, ``cgx.console``, ``cgx.__main__``) over everything.

An area's own command module (``cgx.<area>.cli``) belongs to its area and may also use the
command-line toolkit (``cgx.console``) and the settings (``cgx.config``).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "cgx"

LAYERS = {  # layer -> the layers it may import (besides itself)
    "ground": set(),
    "config": {"ground"},
    "assets": {"ground"},
    "sim": {"ground", "assets"},
    "rl": {"ground"},
    "store": {"ground"},
    "experiments": {"ground", "config", "assets", "sim", "rl", "store"},
    "report": {"ground", "store"},
    "play": {"ground", "config", "assets", "sim", "rl", "store", "experiments", "report"},
    "cli": {"ground", "config", "assets", "sim", "rl", "store", "experiments", "report", "play", "cli_toolkit"},
}
AREA_CLI_EXTRA = {"cli_toolkit", "config"}  # what cgx.<area>.cli may import beyond its area's layers
FORBIDDEN_EXTERNAL = {
    "rl": {"mujoco"},
    "store": {"torch", "mujoco", "rsl_rl"},
    "report": {"torch", "mujoco", "rsl_rl"},
}
FACTORY = re.compile(r"^(cgx(?:\.\w+)+):\w+$")


def layer_of(module: str) -> str:
    parts = module.split(".")
    if module in ("cgx", "cgx.errors") or parts[:2] == ["cgx", "contracts"]:
        return "ground"
    if module in ("cgx.cli", "cgx.__main__"):
        return "cli"
    if module == "cgx.console":
        return "cli_toolkit"
    if module == "cgx.config":
        return "config"
    if len(parts) >= 2 and parts[1] in LAYERS:
        return parts[1]
    raise AssertionError(f"{module}: in no layer; add it to tests/test_layers.py")


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(source: str, module: str, is_package: bool = False) -> list[tuple[int, str]]:
    """(line, imported module) for every import in ``source``, wherever it sits in the file."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                base = module.split(".")
                base = base[: len(base) - node.level + (1 if is_package else 0)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.startswith("cgx"):  # "from cgx.sim import tasks" imports cgx.sim.tasks (a name in a module: that module)
                found += [(node.lineno, f"{name}.{a.name}") for a in node.names]
            else:
                found.append((node.lineno, name))
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module":
            if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
                found.append((node.lineno, node.args[0].value))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and (m := FACTORY.match(node.value)):
            found.append((node.lineno, m.group(1)))
    return found


def _known(name: str, modules: set[str]) -> str | None:
    """The cgx module ``name`` refers to (a module, or a name inside one), None if outside cgx."""
    while name and name.startswith("cgx"):
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def violations(sources: dict[str, tuple[str, bool]]) -> list[str]:
    """Every arrow against the rules among ``sources`` ({module: (source, is_package)})."""
    modules = set(sources)
    bad: list[str] = []
    for module, (source, is_package) in sorted(sources.items()):
        here = layer_of(module)
        allowed = LAYERS.get(here, set()) | {here}
        if here == "cli_toolkit":
            allowed = {"ground", "config", "cli_toolkit"}
        if module.endswith(".cli") and here not in ("cli", "cli_toolkit"):
            allowed |= AREA_CLI_EXTRA
        for line, name in imports_of(source, module, is_package):
            top = name.split(".")[0]
            if top in FORBIDDEN_EXTERNAL.get(here, set()):
                bad.append(f"{module}:{line} ({here}) imports {name}")
                continue
            target = _known(name, modules)
            if target is None:
                continue
            there = layer_of(target)
            if there not in allowed:
                bad.append(f"{module}:{line} ({here}) imports {target} ({there})")
    return list(dict.fromkeys(bad))


def package_sources() -> dict[str, tuple[str, bool]]:
    return {module_name(p): (p.read_text(), p.name == "__init__.py") for p in sorted(ROOT.rglob("*.py"))}


def test_every_import_keeps_the_layers():
    bad = violations(package_sources())
    assert not bad, "imports against the layers (tests/test_layers.py's docstring):\n" + "\n".join(bad)


# The five arrows issue 28 found, as they were written; each, put back, must fail the test.
TODAYS_VIOLATIONS = [
    ("cgx.rl.methods", "from cgx.sim.tasks import GROUP_NAMES\n"),
    ("cgx.sim.tasks", 'TASKS = {"toy_push": "cgx.rl.methods:make_env"}\n'),
    ("cgx.report.reports", "def f():\n    from cgx.rl.methods import group_weights\n"),
    ("cgx.report.names", "from cgx.sim.tasks import OUTCOMES\n"),
    ("cgx.report.reports", "import torch\n"),
    ("cgx.sim.cli", "def f():\n    from cgx.report.figures import fig5\n"),
    ("cgx.experiments.cli", "def f():\n    from cgx.report.reports import write\n"),
    ("cgx.config", "def f():\n    from cgx.rl import methods\n"),
]


@pytest.mark.parametrize("module,line", TODAYS_VIOLATIONS, ids=[f"{m}:{i}" for i, (m, _) in enumerate(TODAYS_VIOLATIONS)])
def test_a_violation_put_back_fails(module, line):
    sources = package_sources()
    before = set(violations(sources))
    source, is_package = sources[module]
    sources[module] = (source + "\n" + line, is_package)
    new = [b for b in violations(sources) if b not in before]
    assert len(new) == 1 and new[0].startswith(f"{module}:"), new


def test_relative_and_dynamic_imports_are_seen():
    found = dict((name, line) for line, name in imports_of(
        "from . import scene\nfrom ..rl import methods\nimportlib.import_module('cgx.report.figures')\n",
        "cgx.sim.check"))
    assert {"cgx.sim.scene", "cgx.rl.methods", "cgx.report.figures"} <= set(found)



# SQL as this code base writes it: upper-case keywords (prose says "select ... from" in lower case)
SQL = re.compile(r"\b(SELECT\b.+\bFROM|INSERT\s+INTO|DELETE\s+FROM|UPDATE\s+\w+\s+SET|CREATE\s+TABLE|PRAGMA)\b",
                 re.DOTALL)


def sql_outside_the_store(sources: dict[str, tuple[str, bool]]) -> list[str]:
    """SQL text, sqlite modules and classes named Store outside cgx/store."""
    bad = []
    for module, (source, is_package) in sources.items():
        if module.startswith("cgx.store"):
            continue
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and SQL.search(node.value):
                bad.append(f"{module}:{node.lineno}: SQL {node.value.strip()[:40]!r}")
            elif isinstance(node, ast.ClassDef) and node.name == "Store":
                bad.append(f"{module}:{node.lineno}: class Store")
        for line, name in imports_of(source, module, is_package):
            if name.split(".")[0] in ("sqlite3", "sqlite_utils"):
                bad.append(f"{module}:{line}: imports {name}")
    return bad


def test_no_sql_and_no_second_store_outside_the_store_package():
    bad = sql_outside_the_store(package_sources())
    assert not bad, "\n".join(bad)


def test_the_sql_check_sees_a_query_a_second_store_and_sqlite():
    sources = package_sources()
    source, is_package = sources["cgx.experiments.cli"]
    sources["cgx.experiments.cli"] = (source + '\nQ = "SELECT COUNT(*) FROM episodes WHERE run_id = ?"\n'
                                      "class Store:\n    pass\nimport sqlite3\n", is_package)
    assert len(sql_outside_the_store(sources)) == 3
    assert not SQL.search("select the runs from the store")
