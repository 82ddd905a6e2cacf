"""``cgx report NAME``: the paper's figures, tables and statistics from the results store.

The reports and the store are imported inside the commands: this module is loaded on every ``cgx``
start, and pandas with matplotlib cost about 1-2 s there (``cgx --help`` stays under 1 s).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from rich.markup import escape

import typer

from cgx.console import console, err_console, get_config, user_errors
from cgx.errors import CgxError

report_app = typer.Typer(
    help=(
        "Figures, tables and statistics from the results store. Each report writes "
        "OUT/NAME.png, .pdf and .csv (the plotted numbers); `table` also writes .md and .tex; "
        "`runs` (one row per run) writes .csv and .md."
    ),
    no_args_is_help=True,
)

DB = typer.Option(None, "--db", help="Results store (default: paths.db of the config, results.sqlite).")
OUT = typer.Option(None, "--out", help="Output folder (default: paths.reports of the config, reports/).")
TASK = typer.Option([], "--task", help="Only this task (repeatable).")
METHOD = typer.Option([], "--method", help="Only this method, e.g. mc+ws (repeatable).")
VARIANT = typer.Option(None, "--variant", help="Only this ablation variant; 'none' is the plain method (repeatable). "
                       "METHOD=VARIANT takes that method from VARIANT alone, e.g. "
                       "--variant chair-sharp-no-failure-bootstrap --variant ppo=chair-sharp-contact.")
PROFILE = typer.Option(None, "--profile", help="Profile of the runs (needed when the store mixes profiles).")
STOCHASTIC = typer.Option(False, "--stochastic", help="Use the stochastic (sampled-action) evaluation episodes.")
CHECKPOINT = typer.Option(None, "--checkpoint", help="Evaluation checkpoint (default: each run's last one).")


def _paths(ctx: typer.Context, db: Optional[Path], out: Optional[Path]) -> tuple[Path, Path]:
    if db is not None and out is not None:
        return db, out
    cfg = get_config(ctx)
    return db or Path(cfg.paths.db), out or Path(cfg.paths.reports)


def _selection(task, method, variant, profile, stochastic, checkpoint):
    from cgx.store import Selection

    return Selection(tasks=tuple(task), methods=tuple(method), variants=tuple(variant) if variant else None,
                     profile=profile, deterministic=not stochastic, checkpoint=checkpoint)


def _emit(report, out: Path) -> None:
    from cgx.report.reports import write

    paths = write(report, out)
    for note in report.notes:
        err_console.print(f"[yellow]note:[/] {escape(note)}", highlight=False, soft_wrap=True)
    console.print(f"[bold]{report.name}[/]: " + ", ".join(str(p) for p in paths), highlight=False, soft_wrap=True)


def _build_and_emit(ctx: typer.Context, db: Optional[Path], out: Optional[Path], build) -> None:
    """Open the store read-only, ``build(store)`` one report and write it: one clear line and exit
    code 2 on a bad store or selection."""

    @user_errors
    def run() -> None:
        from cgx.store import Store

        db_, out_ = _paths(ctx, db, out)
        with Store(db_, readonly=True) as store:
            report = build(store)
        _emit(report, out_)

    run()


def _store_report(name: str):
    """A command that opens the store, builds report ``name`` and writes it."""

    def command(
        ctx: typer.Context,
        db: Optional[Path] = DB,
        out: Optional[Path] = OUT,
        task: list[str] = TASK,
        method: list[str] = METHOD,
        variant: Optional[list[str]] = VARIANT,
        profile: Optional[str] = PROFILE,
        stochastic: bool = STOCHASTIC,
        checkpoint: Optional[int] = CHECKPOINT,
    ) -> None:
        from cgx.report import reports

        sel = _selection(task, method, variant, profile, stochastic, checkpoint)
        _build_and_emit(ctx, db, out, lambda store: getattr(reports, f"build_{name}")(store, sel))

    return command


_DOCS = {
    "table": "Success and each failure mode (mean ± std over seeds) and completion time per task and method: "
             "CSV, Markdown and LaTeX (booktabs).",
    "runs": "One row per run (seed): its id, updates, training minutes, every outcome's rate and the other "
            "evaluation rule's success (sampled actions beside the mean action): CSV and Markdown.",
    "curves": "Training curves: success and each reward group's return against samples, mean ± std over seeds.",
    "dishwasher": "Fraction of steps with an arm joint within 10 % of its limit per method, and the change "
                  "against PPO (the paper reports -59 %).",
}

for _name, _doc in _DOCS.items():
    _fn = _store_report(_name)
    _fn.__doc__ = _doc
    report_app.command(_name)(_fn)


@report_app.command("stats")
def stats_cmd(
    ctx: typer.Context,
    db: Optional[Path] = DB,
    out: Optional[Path] = OUT,
    task: list[str] = TASK,
    method: list[str] = METHOD,
    variant: Optional[list[str]] = VARIANT,
    profile: Optional[str] = PROFILE,
    stochastic: bool = STOCHASTIC,
    checkpoint: Optional[int] = CHECKPOINT,
    reps: int = typer.Option(50_000, "--reps", min=100, help="Bootstrap replicates."),
    seed: int = typer.Option(0, "--seed", help="Bootstrap seed (the CIs are repeatable)."),
) -> None:
    """IQM of success with 95 % stratified-bootstrap CIs per method, and the probability of improvement of MC+WS over each baseline (rliable's methods, Agarwal et al. 2021)."""
    from cgx.report import reports

    sel = _selection(task, method, variant, profile, stochastic, checkpoint)
    _build_and_emit(ctx, db, out, lambda store: reports.build_stats(store, sel, reps=reps, seed=seed))


@report_app.command("fig5")
def fig5_cmd(
    ctx: typer.Context,
    db: Optional[Path] = DB,
    out: Optional[Path] = OUT,
    task: list[str] = TASK,
    method: list[str] = METHOD,
    variant: Optional[list[str]] = VARIANT,
    profile: Optional[str] = PROFILE,
    stochastic: bool = STOCHASTIC,
    checkpoint: Optional[int] = CHECKPOINT,
    stacked: bool = typer.Option(False, "--stacked", help="One bar per method, its outcomes stacked to 100 % "
                                 "(writes fig5-stacked.*)."),
) -> None:
    """Outcome rates (success, missed contact, tipover, timeout; collision where any) per method, one panel per task; mean over seeds with the seed std (the paper's Fig. 5)."""
    from cgx.report import reports

    sel = _selection(task, method, variant, profile, stochastic, checkpoint)
    _build_and_emit(ctx, db, out, lambda store: reports.build_fig5(store, sel, stacked=stacked))


@report_app.command("course")
def course_cmd(
    ctx: typer.Context,
    run_id: int = typer.Option(..., "--run", help="Run id (see `cgx status`)."),
    db: Optional[Path] = DB,
    out: Optional[Path] = OUT,
    stochastic: bool = STOCHASTIC,
    bin_updates: int = typer.Option(100, "--bin", min=1, help="Average the training metrics over this many updates."),
) -> None:
    """One run's course against updates: the outcome mix of every evaluated checkpoint (`cgx eval --run ID --checkpoint U` adds one), the hook-to-target distance, each head's advantage spread and the group weights, with the schedule's window shaded."""
    from cgx.report.course import build_course

    _build_and_emit(ctx, db, out, lambda store: build_course(store, run_id, deterministic=not stochastic,
                                                              bin_updates=bin_updates))


@report_app.command("schedule")
def schedule_cmd(
    ctx: typer.Context,
    db: Optional[Path] = DB,
    out: Optional[Path] = OUT,
    task: list[str] = TASK,
    method: list[str] = METHOD,
    variant: Optional[list[str]] = VARIANT,
    profile: Optional[str] = PROFILE,
    presets: bool = typer.Option(False, "--presets", help="Plot the method presets' schedules; no store needed."),
    updates: Optional[int] = typer.Option(None, "--updates", help="Run length for --presets (default: the profile's updates)."),
) -> None:
    """Group weights (task, exploration, regularisation) against updates for each method: the logged weight/* metrics (what ran), or the presets' schedules (--presets)."""
    @user_errors
    def run() -> None:
        from cgx.report import reports
        from cgx.store import Store

        cfg = get_config(ctx)
        db_, out_ = _paths(ctx, db, out)
        sel = _selection(task, method, variant, profile, False, None)
        prof = cfg.profiles.get(profile or cfg.profile)
        total = updates or (prof.updates if prof else None)
        methods = list(method) or list(cfg.methods)
        if presets:
            report = reports.build_schedule(None, sel, methods, total)
        else:
            with Store(db_, readonly=True) as store:
                report = reports.build_schedule(store, sel, methods, total)
        _emit(report, out_)

    run()


@report_app.command("all")
def all_cmd(
    ctx: typer.Context,
    db: Optional[Path] = DB,
    out: Optional[Path] = OUT,
    selection: list[str] = typer.Option([], "--selection", help="Only this named selection of experiments.yaml "
                                        "(repeatable; default: every one)."),
    task: list[str] = TASK,
    method: list[str] = METHOD,
    variant: Optional[list[str]] = VARIANT,
    profile: Optional[str] = PROFILE,
    stochastic: bool = STOCHASTIC,
) -> None:
    """Every named report selection of experiments.yaml (`selections:`), each into OUT/<its folder>: the committed reports, rebuilt from the store. With --task/--method/--variant instead: every report the store has data for, for those runs, into OUT. Says which were skipped and why."""
    @user_errors
    def run() -> None:
        from cgx.report import reports, selections
        from cgx.store import Store

        db_, out_ = _paths(ctx, db, out)
        cfg = get_config(ctx)
        adhoc = bool(task or method or variant or stochastic) or not cfg.selections
        if adhoc and selection:
            raise CgxError("--selection names a selection of experiments.yaml; it does not combine with "
                           "--task/--method/--variant/--stochastic")
        unknown = [s for s in selection if s not in cfg.selections]
        if unknown:
            raise CgxError(f"unknown selection {unknown[0]!r} (known: {', '.join(cfg.selections) or 'none defined'}; "
                           "see experiments.yaml selections:)")

        def warn(text: str) -> None:
            err_console.print(f"[yellow]{escape(text)}[/]", highlight=False, soft_wrap=True)

        made = 0
        with Store(db_, readonly=True) as store:
            if not adhoc:
                store.runs(_selection([], [], None, profile, False, None), need=None)  # an empty store: one error
                for name in selection or list(cfg.selections):
                    sel_cfg = cfg.selections[name]
                    for note in selections.missing_groups(store, name, sel_cfg, list(cfg.methods), profile):
                        warn(f"warning: {note}")
                    for report, note in selections.build_selection(store, name, sel_cfg, list(cfg.methods), profile):
                        if report is None:
                            warn(note)
                            continue
                        _emit(report, selections.selection_out(out_, name, sel_cfg))
                        made += 1
            else:
                sel = _selection(task, method, variant, profile, stochastic, None)
                store.runs(sel, need=None)  # an empty store or selection: one clear error, exit 2
                for name in ("fig5", "table", "runs", "curves", "stats", "dishwasher"):
                    try:
                        report = getattr(reports, f"build_{name}")(store, sel)
                    except CgxError as err:
                        warn(f"skipped {name}: {err}")
                        continue
                    _emit(report, out_)
                    made += 1
                try:
                    report = reports.build_schedule(store, sel, [], None)
                    _emit(report, out_)
                    made += 1
                except CgxError as err:
                    warn(f"skipped schedule: {err}")
        if not made:
            raise CgxError(f"{db_}: no report could be made from the selected runs")

    run()


def register(app: typer.Typer) -> None:
    app.add_typer(report_app, name="report")
