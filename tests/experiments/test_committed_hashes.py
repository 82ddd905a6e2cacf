"""The committed results stay valid: every finished run in ``reports/export`` keeps its config hash.

Why a test: a refactor of the config, a task option or the learner presets silently renames every
stored run (``cgx run`` would then train them again and reports would split one setting in two). The
hash is planned exactly as ``cgx run --dry-run`` plans it, from the repository's experiments.yaml.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from cgx.config import resolve_raw
from cgx.experiments.sweep import plan_runs

ROOT = Path(__file__).resolve().parents[2]
EXPORT = ROOT / "reports" / "export" / "runs.csv"


def _finished_runs() -> list[dict]:
    with EXPORT.open(newline="") as f:
        return [r for r in csv.DictReader(f) if r["status"] == "finished"]


def test_every_finished_run_keeps_its_hash(tmp_path):
    raw, source = resolve_raw(ROOT / "experiments.yaml")
    runs = _finished_runs()
    assert len(runs) >= 70  # the committed store; a smaller number means the export was cut
    wrong = []
    for r in runs:
        specs = plan_runs(raw, source, tasks=[r["task"]], methods=[r["method"]],
                          ablations=[r["variant"]] if r["variant"] else None, seeds=[int(r["seed"])],
                          profile=r["profile"], grid=[], runs_root=tmp_path)
        assert len(specs) == 1, (r["id"], [s.key for s in specs])
        if specs[0].config_hash != r["config_hash"]:
            wrong.append((r["id"], r["variant"], r["config_hash"], specs[0].config_hash))
    assert not wrong, f"runs whose planned hash moved (id, variant, stored, planned): {wrong}"


@pytest.mark.parametrize("option", ["base_contact=penalise", "substeps=2"])
def test_a_task_option_changes_the_hash_only_when_set(tmp_path, option):
    raw, source = resolve_raw(ROOT / "experiments.yaml")
    plan = lambda grid: plan_runs(raw, source, tasks=["box_push"], methods=["mc+ws"], ablations=None,  # noqa: E731
                                  seeds=[0], profile="cpu", grid=grid, runs_root=tmp_path)[0].config_hash
    assert plan([f"tasks.box_push.{option}"]) != plan([])
