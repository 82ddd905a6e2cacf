"""``cgx report NAME``: the paper's figures, tables and statistics from the results store."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from rich.markup import escape

import typer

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
    from cgx.console import get_config

    if db is not None and out is not None:
        return db, out
    cfg = get_config(ctx)
    return db or Path(cfg.paths.db), out or Path(cfg.paths.reports)


def _selection(task, method, variant, profile, stochastic, checkpoint):
    from cgx.report.data import Selection

    return Selection(tasks=tuple(task), methods=tuple(method), variants=tuple(variant) if variant else None,
                     profile=profile, deterministic=not stochastic, checkpoint=checkpoint)


def _emit(report, out: Path) -> None:
    from cgx.console import console, err_console
    from cgx.report.reports import write

    paths = write(report, out)
    for note in report.notes:
        err_console.print(f"[yellow]note:[/] {escape(note)}", highlight=False, soft_wrap=True)
    console.print(f"[bold]{report.name}[/]: " + ", ".join(str(p) for p in paths), highlight=False, soft_wrap=True)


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
        from cgx.console import user_errors

        @user_errors
        def run() -> None:
            from cgx.report import reports
            from cgx.report.data import Store

            db_, out_ = _paths(ctx, db, out)
            sel = _selection(task, method, variant, profile, stochastic, checkpoint)
            with Store(db_) as store:
                report = getattr(reports, f"build_{name}")(store, sel)
            _emit(report, out_)

        run()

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
    from cgx.console import user_errors

    @user_errors
    def run() -> None:
        from cgx.report import reports
        from cgx.report.data import Store

        db_, out_ = _paths(ctx, db, out)
        sel = _selection(task, method, variant, profile, stochastic, checkpoint)
        with Store(db_) as store:
            report = reports.build_stats(store, sel, reps=reps, seed=seed)
        _emit(report, out_)

    run()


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
    from cgx.console import user_errors

    @user_errors
    def run() -> None:
        from cgx.report import reports
        from cgx.report.data import Store

        db_, out_ = _paths(ctx, db, out)
        sel = _selection(task, method, variant, profile, stochastic, checkpoint)
        with Store(db_) as store:
            report = reports.build_fig5(store, sel, stacked=stacked)
        _emit(report, out_)

    run()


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
    from cgx.console import user_errors

    @user_errors
    def run() -> None:
        from cgx.report.course import build_course
        from cgx.report.data import Store

        db_, out_ = _paths(ctx, db, out)
        with Store(db_) as store:
            report = build_course(store, run_id, deterministic=not stochastic, bin_updates=bin_updates)
        _emit(report, out_)

    run()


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
    from cgx.console import user_errors

    @user_errors
    def run() -> None:
        from cgx.console import get_config
        from cgx.report import reports
        from cgx.report.data import Store

        cfg = get_config(ctx)
        db_, out_ = _paths(ctx, db, out)
        sel = _selection(task, method, variant, profile, False, None)
        prof = cfg.profiles.get(profile or cfg.profile)
        total = updates or (prof.updates if prof else None)
        methods = list(method) or list(cfg.methods)
        if presets:
            report = reports.build_schedule(None, sel, methods, total)
        else:
            with Store(db_) as store:
                report = reports.build_schedule(store, sel, methods, total)
        _emit(report, out_)

    run()


@report_app.command("goals")
def goals_cmd(
    ctx: typer.Context,
    db: Optional[Path] = DB,
    out: Optional[Path] = OUT,
    task: list[str] = TASK,
    method: list[str] = METHOD,
    variant: Optional[list[str]] = VARIANT,
    profile: Optional[str] = PROFILE,
    checkpoint: Optional[int] = CHECKPOINT,
    seed: Optional[int] = typer.Option(None, "--seed", help="Which seed's run (default: the lowest)."),
    goals: int = typer.Option(8, "--goals", min=1, help="Goals on the circle."),
    radius: float = typer.Option(1.5, "--radius", min=0.1, help="Circle radius (m) around the object."),
    assets: Optional[Path] = typer.Option(None, "--assets", help="Assets folder (default: the run's assets.out)."),
) -> None:
    """Qualitative top view: robot and object fixed, goals on a circle around the object, the object's and base's paths of one episode per goal (MC+WS by default; needs the run's checkpoint and assets)."""
    from cgx.console import user_errors

    @user_errors
    def run() -> None:
        import torch

        from cgx.report import reports
        from cgx.report.data import Store

        torch.set_num_threads(1)
        db_, out_ = _paths(ctx, db, out)
        sel = _selection(task, method, variant, profile, False, checkpoint)
        kwargs = {"assets_root": assets} if assets is not None else None
        with Store(db_) as store:
            report = reports.build_goals(store, sel, n_goals=goals, radius=radius, seed=seed, env_kwargs=kwargs)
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
    from cgx.console import err_console, get_config, user_errors

    @user_errors
    def run() -> None:
        from cgx.errors import CgxError
        from cgx.report import reports, selections
        from cgx.report.data import Store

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
        with Store(db_) as store:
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


def play_cmd(
    ctx: typer.Context,
    run: str = typer.Argument(..., help="Run id in the store (see `cgx status`) or a run folder."),
    db: Optional[Path] = DB,
    checkpoint: Optional[int] = typer.Option(None, "--checkpoint", help="Checkpoint (updates done; default: the newest)."),
    episodes: int = typer.Option(1, "--episodes", min=1, help="Episodes to roll out."),
    video: Optional[Path] = typer.Option(None, "--video", help="Write the rollout to FILE.gif or FILE.mp4."),
    fps: float = typer.Option(25.0, "--fps", min=1.0, help="Video frames per second (every k-th control step)."),
    width: int = typer.Option(640, "--width", min=16),
    height: int = typer.Option(480, "--height", min=16),
    stochastic: bool = typer.Option(False, "--stochastic", help="Sample actions instead of the mean action."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Env seed (default: the run's seed + evaluation.seed_offset)."),
    assets: Optional[Path] = typer.Option(None, "--assets", help="Assets folder (default: the run's assets.out)."),
    episode_length: Optional[float] = typer.Option(None, "--episode-length", help="Episode length (s) override."),
    export: Optional[Path] = typer.Option(None, "--export", help="Also export the policy to DIR/policy.pt (TorchScript) and DIR/policy.onnx."),
) -> None:
    """Roll out a trained checkpoint, render it offscreen (MUJOCO_GL=egl or osmesa) to a video, and/or export the policy to TorchScript and ONNX."""
    from cgx.console import user_errors

    @user_errors
    def go() -> None:
        from cgx.console import console, err_console
        from cgx.errors import CgxError
        from cgx.report import playback

        if video is None and export is None:
            raise CgxError("nothing to do: give --video FILE.gif|.mp4 and/or --export DIR")
        if video is not None:
            playback.check_video_path(video)
            backend = playback.select_gl_backend()  # before mujoco is imported
            err_console.print(f"rendering with MUJOCO_GL={backend}", highlight=False, soft_wrap=True)
        db_ = db or Path(_paths(ctx, None, Path("."))[0])
        handle = playback.open_run(run, db_)
        import torch

        torch.set_num_threads(1)
        cfg = handle.config()
        env_seed = seed if seed is not None else handle.seed + cfg.evaluation.seed_offset
        kwargs = {}
        if assets is not None:
            kwargs["assets_root"] = assets
        if episode_length is not None:
            kwargs["episode_length_s"] = episode_length
        torch.manual_seed(env_seed)
        env, policy, k = playback.load_env_and_policy(handle, checkpoint, 1, env_seed, kwargs)
        console.print(escape(f"{handle.label}: {handle.task} {handle.method}{(' [' + handle.variant + ']') if handle.variant else ''} "
                             f"seed {handle.seed}, checkpoint {k}"), highlight=False, soft_wrap=True)
        if video is not None:
            from rich.progress import Progress

            total = episodes * int(env.max_episode_length)
            with Progress(console=err_console, transient=True) as bar:
                task = bar.add_task("rolling out", total=total)
                summary = playback.play(env, policy, video=video, episodes=episodes, fps=fps, width=width,
                                        height=height, deterministic=not stochastic,
                                        progress=lambda step: bar.update(task, completed=min(step, total)))
            for i, e in enumerate(summary["episodes"]):
                console.print(f"episode {i}: {e.get('outcome', '?')} after {e['steps']} steps", highlight=False, soft_wrap=True)
            console.print(f"video: {summary['video']} ({summary['frames']} frames at {summary['fps']:g} fps)",
                          highlight=False, soft_wrap=True)
        if export is not None:
            from cgx.report.export import export_policy, roundtrip_error

            paths = export_policy(policy, export, obs_history=getattr(env, "obs_history", 1))
            obs = playback.sample_observations(env, policy, 50)
            err = roundtrip_error(policy, paths, obs)
            worst = max(err.values())
            if worst > 1e-4:
                raise CgxError(f"exported policy disagrees with the checkpoint (max |action diff| {worst:.2e})")
            console.print(f"exported: {paths['torchscript']}, {paths['onnx']} (max |action diff| over 50 steps: "
                          f"TorchScript {err['torchscript']:.1e}, ONNX {err['onnx']:.1e})", highlight=False, soft_wrap=True)
        close = getattr(env, "close", None)
        if callable(close):
            close()

    go()


def demo_cmd(
    ctx: typer.Context,
    out: Path = typer.Option(Path("cgx-demo"), "--out", help="Folder for the demo's assets, runs, store and reports."),
    jobs: Optional[int] = typer.Option(None, "--jobs", "-j", min=1, help="Runs in parallel (default: min(2, CPUs))."),
) -> None:
    """The whole pipeline in minutes: a small box set, the smoke profile for every method on box pushing with 2 seeds, evaluation, fig5 and the table. Smoke numbers show the pipeline, not the paper's result."""
    from cgx.console import user_errors

    @user_errors
    def go() -> None:
        import os

        from cgx.console import console
        from cgx.report import demo

        obj = ctx.find_root().obj or {}
        n = jobs or max(1, min(2, os.cpu_count() or 1))
        console.print(f"[bold]cgx demo[/] -> {out}/  ({demo.PROFILE} profile, {len(demo.METHODS)} methods x "
                      f"{demo.SEEDS} seeds on {demo.TASK})", highlight=False, soft_wrap=True)
        result = demo.run_demo(out, obj.get("config"), list(obj.get("set", []) or []), n,
                               echo=lambda line: console.print(f"[dim]{line}[/]", highlight=False, soft_wrap=True))
        times = ", ".join(f"{k} {v:.0f} s" for k, v in result["seconds"].items())
        console.print(f"\n[bold]done in {result['total']:.0f} s[/] ({times})", highlight=False, soft_wrap=True)
        rep = result["reports"]
        console.print(f"figures: {rep / 'fig5.png'}, {rep / 'table.md'}", highlight=False, soft_wrap=True)
        console.print(f"[yellow]{demo.NOTICE}[/]", highlight=False, soft_wrap=True)
        console.print("The real experiment:\n  " + "\n  ".join(demo.REAL_COMMANDS), highlight=False, soft_wrap=True)

    go()


def register(app: typer.Typer) -> None:
    app.add_typer(report_app, name="report")
    app.command("play")(play_cmd)
    app.command("demo")(demo_cmd)
