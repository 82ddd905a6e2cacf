"""``cgx env check`` and ``cgx env render``: inspect a task's env without training."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from cgx.console import console, get_config, print_json, user_errors

env_app = typer.Typer(help="The MuJoCo envs: dimensions, a random rollout, throughput, one rendered frame.", no_args_is_help=True)


def _build(ctx, task, num_envs, seed, threads):
    from cgx.sim.tasks import make_env

    cfg = get_config(ctx)
    kw = {"sim_threads": threads} if threads is not None else {}
    return make_env(task, cfg, num_envs, seed, **kw)


@env_app.command("check")
@user_errors
def check(ctx: typer.Context, task: str = typer.Argument(..., help="box_push, chair_transport, dishwasher_open, "
                                                       "toy_push or a task of your own (tasks.NAME.factory)."),
          num_envs: int = typer.Option(64, "--num-envs", "-n", min=1), steps: int = typer.Option(200, "--steps", "-k", min=1),
          seed: int = typer.Option(0, "--seed"),
          threads: Optional[int] = typer.Option(None, "--threads", min=1, help="MuJoCo threads (default: the profile's sim_threads)."),
          as_json: bool = typer.Option(False, "--json", help="Print one JSON object.")) -> None:
    """Dimensions, a random-policy rollout's reward-group means and outcome counts, and throughput
    (env steps/s and its ratio to bare mujoco.rollout on the same models, in this process: held
    controls, and the env's own states and controls replayed, the stricter of the two)."""
    import torch
    from rich.progress import Progress

    from cgx.sim.check import random_rollout

    torch.set_num_threads(1)
    env = _build(ctx, task, num_envs, seed, threads)
    try:
        if as_json:
            res = random_rollout(env, steps, seed, task=task)
        else:
            with Progress(console=console, transient=True) as prog:
                bar = prog.add_task(f"{task}: {num_envs} envs x {steps} steps", total=steps)
                res = random_rollout(env, steps, seed, progress=lambda k: prog.advance(bar, k), task=task)
    finally:
        env.close()
    if as_json:
        print_json(res)
        return
    physics = res["raw_steps_per_s"] is not None  # a MuJoCo env (a torch-only one has no bare-physics baseline)
    objects = f"{res['objects']} objects in {res['structure_groups']} structure groups, " if physics else ""
    console.print(f"[bold]{task}[/]: {res['num_envs']} envs, {objects}actions {res['num_actions']}, "
                  f"obs {res['obs_dims']}, episode {res['max_episode_length']} steps")
    console.print("reward group means per step: " + ", ".join(f"{k} {v:+.4f}" for k, v in res["reward_group_means"].items()))
    resets = f"; physics resets {res['physics_resets']}" if physics else ""
    console.print("outcomes: " + ", ".join(f"{k} {v}" for k, v in res["outcomes"].items()) + resets)
    if not physics:
        console.print(f"throughput: {res['env_steps_per_s']:.0f} env steps/s (no MuJoCo physics to compare with)")
        return
    console.print(f"throughput: {res['env_steps_per_s']:.0f} env steps/s, raw mujoco.rollout {res['raw_steps_per_s']:.0f}/s, "
                  f"ratio {res['ratio']:.3f}; replaying the env's own states and controls "
                  f"{res['raw_replay_steps_per_s']:.0f}/s, ratio {res['ratio_replay']:.3f} ({res['sim_threads']} MuJoCo thread(s))")


@env_app.command("render")
@user_errors
def render(ctx: typer.Context, task: str = typer.Argument(...), out: Path = typer.Option(..., "--out", "-o", help="PNG file."),
           seed: int = typer.Option(0, "--seed"), steps: int = typer.Option(0, "--steps", help="Zero-action steps before the frame."),
           width: int = typer.Option(960, "--width"), height: int = typer.Option(720, "--height")) -> None:
    """Render one frame offscreen (needs MUJOCO_GL=egl or osmesa; says so when neither works)."""
    from cgx.sim.render import select_gl_backend

    backend = select_gl_backend()  # before mujoco is imported; CgxError names the packages to install
    import torch
    from PIL import Image

    env = _build(ctx, task, 1, seed, 1)
    try:
        for _ in range(steps):
            env.step(torch.zeros(1, env.num_actions))
        from cgx.sim.render import SceneRenderer

        r = SceneRenderer(env, 0, width, height)
        img = r.frame(0.0)[:-4]  # without the progress strip
        r.close()
    finally:
        env.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(img).save(out)
    console.print(f"wrote {out} ({img.shape[1]}x{img.shape[0]}, MUJOCO_GL={backend})")


def register(app: typer.Typer) -> None:
    app.add_typer(env_app, name="env")
