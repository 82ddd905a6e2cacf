"""`cgx report all`: the named selections of experiments.yaml, byte for byte from an export round trip."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import yaml
from typer.testing import CliRunner

from cgx.cli import app
from cgx.config import default_config_path, read_yaml
from report_synth import write_with_store

runner = CliRunner()

SELECTIONS = {
    "headline": {"tasks": ["box_push"], "variants": ["none"],
                 "reports": ["fig5", "fig5-stacked", "table", "runs", "stats", "schedule"]},
    "raw": {"tasks": ["box_push", "chair_transport"], "variants": ["rawmix", "ppo=none"], "labels": {"rawmix": "raw"},
            "reports": ["fig5", "table"]},
    "sampled": {"tasks": ["chair_transport"], "variants": ["none"], "methods": ["ppo", "mc+ws"], "stochastic": True,
                "reports": ["fig5"]},
}


def _config(tmp_path: Path) -> Path:
    raw = read_yaml(default_config_path())
    raw["ablations"]["rawmix"] = {"method": "mc+ws", "set": {"method.algorithm.advantage_mix": "raw"}}
    raw["selections"] = SELECTIONS
    path = tmp_path / "experiments.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def _all(cfg: Path, db: Path, out: Path, *args: str):
    return runner.invoke(app, ["-c", str(cfg), "report", "all", "--db", str(db), "--out", str(out), *args])


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_report_all_writes_each_selection_into_its_folder_with_its_labels(tmp_path):
    cfg, db = _config(tmp_path), write_with_store(tmp_path / "r.sqlite")
    r = _all(cfg, db, tmp_path / "out")
    assert r.exit_code == 0, r.output + r.stderr
    files = _files(tmp_path / "out")
    assert {"fig5.csv", "table.md", "runs.md", "stats.png", "schedule.csv", "raw/fig5.png", "raw/table.tex"} <= set(files)
    head = pd.read_csv(tmp_path / "out" / "fig5.csv")
    assert set(head["variant"].fillna("")) == {""} and set(head["task"]) == {"box_push"}
    stacked = pd.read_csv(tmp_path / "out" / "fig5-stacked.csv")  # the same numbers, drawn stacked
    assert stacked.equals(head) and "fig5-stacked.png" in files
    assert ((head.groupby("label")["mean"].sum() - 1).abs() < 1e-9).all()  # every outcome: a bar adds to 100 %
    raw = pd.read_csv(tmp_path / "out" / "raw" / "fig5.csv")
    assert set(raw["label"]) == {"MC+WS [raw]", "PPO"}  # the short label; ppo=none from the plain runs
    # the store has no sampled-action episodes: the selection warns per missing group and skips the report
    text = " ".join(r.stderr.split())
    assert "selection sampled: no sampled-action evaluation of PPO at the plain method on Chair transport" in text
    assert "selection sampled: fig5 skipped" in text and not (tmp_path / "out" / "sampled").exists()


def test_report_all_from_an_export_round_trip_is_byte_for_byte(tmp_path):
    cfg, db = _config(tmp_path), write_with_store(tmp_path / "r.sqlite")
    assert _all(cfg, db, tmp_path / "a").exit_code == 0
    exp = runner.invoke(app, ["db", "export", "--db", str(db), "--csv", str(tmp_path / "export"), "--for-reports"])
    assert exp.exit_code == 0, exp.output
    imp = runner.invoke(app, ["db", "import", "--csv", str(tmp_path / "export"), "--db", str(tmp_path / "b.sqlite")])
    assert imp.exit_code == 0, imp.output
    assert _all(cfg, tmp_path / "b.sqlite", tmp_path / "b").exit_code == 0
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert a.keys() == b.keys() and len(a) >= 20
    assert [k for k in a if a[k] != b[k]] == []  # PNG and PDF too: no dates or versions in them


def test_report_all_selection_errors_are_one_line_exit_2(tmp_path):
    cfg, db = _config(tmp_path), write_with_store(tmp_path / "r.sqlite")
    r = _all(cfg, db, tmp_path / "o", "--selection", "nope")
    assert r.exit_code == 2 and "unknown selection 'nope'" in r.stderr and "headline" in r.stderr
    assert not (tmp_path / "o").exists()
    raw = read_yaml(cfg)
    raw["selections"]["raw"]["reports"] = ["fig5", "fig6"]
    cfg.write_text(yaml.safe_dump(raw, sort_keys=False))
    r = _all(cfg, db, tmp_path / "o")
    assert r.exit_code == 2 and "selections.raw.reports[1]" in r.stderr and "fig6" in r.stderr


def test_a_selection_orders_its_labelled_variants_as_it_lists_them():
    """A sweep reads 5, 25, 100 as its labels list them, not by variant name; variants without a
    short label (a comparison's methods) keep the method order, ahead of the labelled ones."""
    from cgx.report.names import short_labels
    from cgx.report.reports import _ordered

    rows = pd.DataFrame({"task": "chair_transport",
                         "method": ["mc+ws", "mc+ws", "mc+ws", "ppo", "mc"],
                         "variant": ["contacts-100", "contacts-5", "base", "plain", "plain"]})
    with short_labels({"contacts-5": "5", "base": "25", "contacts-100": "100", "plain": ""}):
        assert list(_ordered(rows)["label"]) == ["PPO", "MC", "MC+WS [5]", "MC+WS [25]", "MC+WS [100]"]
    assert list(_ordered(rows)["variant"]) == ["base", "contacts-100", "contacts-5", "plain", "plain"]  # by name
