"""Named report selections (experiments.yaml ``selections:``): which runs each committed report shows.

Why named: a report is only as honest as the runs it picks. Written down as data, the choice
("chairs: the multi-critic methods at chair-sharp-no-failure-bootstrap, PPO and PPO+WS from
chair-sharp-contact") is reviewed with the config, shown by ``cgx config``, and ``cgx report all``
rebuilds every committed report from the store with no script to keep in step. ``headline`` is the
selection the results page opens with.
"""

from __future__ import annotations

from pathlib import Path

from cgx.errors import CgxError
from cgx.report import reports
from cgx.report.course import build_course
from cgx.report.names import method_name, short_labels, task_name
from cgx.store import Selection, Store
from cgx.store.reader import split_variants

HEADLINE = "headline"


def selection_of(sel_cfg, profile: str | None = None) -> Selection:
    """The report :class:`Selection` a ``ReportSelectionConfig`` names."""
    return Selection(tasks=tuple(sel_cfg.tasks), methods=tuple(sel_cfg.methods),
                     variants=tuple(sel_cfg.variants) if sel_cfg.variants else None, profile=profile,
                     deterministic=not sel_cfg.stochastic)


def folder_of(name: str, sel_cfg) -> str:
    return sel_cfg.folder if sel_cfg.folder is not None else ("." if name == HEADLINE else name)


def missing_groups(store: Store, name: str, sel_cfg, methods: list[str], profile: str | None = None) -> list[str]:
    """One note per (task, method, variant) the selection names that has no evaluated run in the
    store: a figure would otherwise silently show fewer methods than the selection says."""
    every, own = split_variants(tuple(sel_cfg.variants)) if sel_cfg.variants else (set(), {})
    runs = store.all_runs()
    runs = runs[runs["status"].fillna("") != "failed"]
    if profile is not None:
        runs = runs[runs["profile"] == profile]
    if any(r != "course" for r in sel_cfg.reports):  # a course needs training metrics, not an evaluation
        have = store.episodes_of(runs["run_id"], not sel_cfg.stochastic)["run_id"].unique()
        runs = runs[runs["run_id"].isin(have)]
    present = set(zip(runs["task"], runs["method"], runs["variant"]))
    notes = []
    for task in sel_cfg.tasks:
        for method in sel_cfg.methods or methods:
            for variant in sorted(own.get(method, every) or {""}):
                if (task, method, variant) not in present:
                    rule = "sampled-action" if sel_cfg.stochastic else "mean-action"
                    notes.append(f"selection {name}: no {rule} evaluation of {method_name(method)} at "
                                 f"{variant or 'the plain method'} on {task_name(task)} in the store")
    return notes


def build_selection(store: Store, name: str, sel_cfg, methods: list[str], profile: str | None = None):
    """The selection's reports as ``[(report or None, note)]``: a report that cannot be made (no
    rows for it) comes back as ``(None, why)``, so one missing report does not stop the others."""
    sel = selection_of(sel_cfg, profile)
    out = []
    with short_labels(sel_cfg.labels):
        for report in sel_cfg.reports:
            try:
                if report == "schedule":
                    built = reports.build_schedule(store, sel, list(sel_cfg.methods or methods), None)
                elif report == "fig5-stacked":
                    built = reports.build_fig5(store, sel, stacked=True)
                elif report == "course":  # one figure per run the selection holds
                    for rid in store.runs(sel, need="metrics")["run_id"]:
                        one = build_course(store, int(rid), deterministic=sel.deterministic)
                        one.name = f"course-run{int(rid)}"
                        out.append((one, ""))
                    continue
                else:
                    built = getattr(reports, f"build_{report}")(store, sel)
            except CgxError as err:
                out.append((None, f"selection {name}: {report} skipped: {err}"))
                continue
            out.append((built, ""))
    return out


def selection_out(root: Path, name: str, sel_cfg) -> Path:
    return Path(root) / folder_of(name, sel_cfg)
