"""``cgx play``, ``cgx demo`` and ``cgx report goals``: the commands that roll a policy out for a
person to look at (a video, an exported policy, the goals figure) or run the whole pipeline small.

The rollout modules are imported inside the commands, not here: this module is loaded on every
``cgx`` start, and torch with rsl_rl costs about 2 s there (``cgx --help`` must stay under 1 s);
and ``cgx play --video`` must choose MUJOCO_GL before anything imports mujoco.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

from cgx.console import console, err_console, user_errors
from cgx.errors import CgxError
from cgx.play import demo
from cgx.report.cli import CHECKPOINT, DB, METHOD, OUT, PROFILE, TASK, VARIANT, _emit, _paths, _selection, report_app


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

    @user_errors
    def go() -> None:
        from cgx.sim import render  # numpy and Pillow only: no mujoco before the GL backend is chosen

        if video is None and export is None:
            raise CgxError("nothing to do: give --video FILE.gif|.mp4 and/or --export DIR")
        if video is not None:
            render.check_video_path(video)
            backend = render.select_gl_backend()  # before mujoco is imported
            err_console.print(f"rendering with MUJOCO_GL={backend}", highlight=False, soft_wrap=True)
        import torch
        from rich.progress import Progress

        from cgx.experiments import rollout
        from cgx.play import playback
        from cgx.play.export import export_policy, roundtrip_error

        db_ = db or Path(_paths(ctx, None, Path("."))[0])
        handle = rollout.open_run(run, db_)
        torch.set_num_threads(1)
        cfg = handle.config()
        env_seed = seed if seed is not None else handle.seed + cfg.evaluation.seed_offset
        kwargs = {}
        if assets is not None:
            kwargs["assets_root"] = assets
        if episode_length is not None:
            kwargs["episode_length_s"] = episode_length
        torch.manual_seed(env_seed)
        env, policy, k = rollout.load_env_and_policy(handle, checkpoint, 1, env_seed, kwargs)
        console.print(escape(f"{handle.label}: {handle.task} {handle.method}{(' [' + handle.variant + ']') if handle.variant else ''} "
                             f"seed {handle.seed}, checkpoint {k}"), highlight=False, soft_wrap=True)
        if video is not None:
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
            paths = export_policy(policy, export, obs_history=getattr(env, "obs_history", 1))
            obs = playback.sample_observations(env, policy, 50)
            err = roundtrip_error(policy, paths, obs)
            worst = max(err.values())
            if worst > 1e-4:
                raise CgxError(f"exported policy disagrees with the checkpoint (max |action diff| {worst:.2e})")
            console.print(f"exported: {paths['torchscript']}, {paths['onnx']} (max |action diff| over 50 steps: "
                          f"TorchScript {err['torchscript']:.1e}, ONNX {err['onnx']:.1e})", highlight=False, soft_wrap=True)
        rollout.close_env(env)

    go()


def demo_cmd(
    ctx: typer.Context,
    out: Path = typer.Option(Path("cgx-demo"), "--out", help="Folder for the demo's assets, runs, store and reports."),
    jobs: Optional[int] = typer.Option(None, "--jobs", "-j", min=1, help="Runs in parallel (default: min(2, CPUs))."),
) -> None:
    """The whole pipeline in minutes: a small box set, the smoke profile for every method on box pushing with 2 seeds, evaluation, fig5 and the table. Smoke numbers show the pipeline, not the paper's result."""

    @user_errors
    def go() -> None:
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

    @user_errors
    def run() -> None:
        import torch

        from cgx.play import goals as goals_mod
        from cgx.store import Store

        torch.set_num_threads(1)
        db_, out_ = _paths(ctx, db, out)
        sel = _selection(task, method, variant, profile, False, checkpoint)
        kwargs = {"assets_root": assets} if assets is not None else None
        with Store(db_, readonly=True) as store:
            report = goals_mod.build_goals(store, sel, n_goals=goals, radius=radius, seed=seed, env_kwargs=kwargs)
        _emit(report, out_)

    run()


def register(app: typer.Typer) -> None:
    app.command("play")(play_cmd)
    app.command("demo")(demo_cmd)
    report_app.command("goals")(goals_cmd)
    # listed before `all`, where `cgx report --help` has always shown it
    commands = report_app.registered_commands
    commands.insert(next(i for i, c in enumerate(commands) if c.name == "all"), commands.pop())
