"""``cgx env check`` and ``cgx env render``: inspect a task's env without training."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from cgx.console import console, get_config, print_json, user_errors

env_app = typer.Typer(help="The MuJoCo envs: dimensions, a random rollout, throughput, one rendered frame.", no_args_is_help=True)


def _build(ctx, task, num_envs, seed, threads, backend=None, device=None):
    from cgx.sim.tasks import make_env

    cfg = get_config(ctx)
    kw = {"sim_threads": threads} if threads is not None else {}
    if backend is not None:
        kw["backend"] = backend
    prof = cfg.profiles.get(cfg.profile)
    dev = device or (prof.device if prof is not None else "cpu")
    return make_env(task, cfg, num_envs, seed, device=dev, **kw)


@env_app.command("check")
@user_errors
def check(ctx: typer.Context, task: str = typer.Argument(..., help="box_push, chair_transport, dishwasher_open, "
                                                       "toy_push or a task of your own (tasks.NAME.factory)."),
          num_envs: int = typer.Option(64, "--num-envs", "-n", min=1), steps: int = typer.Option(200, "--steps", "-k", min=1),
          seed: int = typer.Option(0, "--seed"),
          threads: Optional[int] = typer.Option(None, "--threads", min=1, help="MuJoCo threads (default: the profile's sim_threads)."),
          backend: Optional[str] = typer.Option(None, "--backend", help="rollout | warp (default: the profile's). "
                                                "warp also steps a rollout env with the same actions and reports the "
                                                "largest state difference (max_state_error_vs_rollout)."),
          device: Optional[str] = typer.Option(None, "--device", help="Where warp runs: cpu, cuda, cuda:N (default: the profile's)."),
          as_json: bool = typer.Option(False, "--json", help="Print one JSON object.")) -> None:
    """Dimensions, a random-policy rollout's reward-group means and outcome counts, and throughput
    (env steps/s and its ratio to the bare backend physics on the same models, in this process:
    held controls, and the env's own states and controls replayed, the stricter of the two)."""
    import torch
    from rich.progress import Progress

    from cgx.sim.check import random_rollout

    torch.set_num_threads(1)
    env = _build(ctx, task, num_envs, seed, threads, backend, device)
    name = getattr(getattr(env, "physics", None), "name", None)
    ref = _build(ctx, task, num_envs, seed, threads, "rollout", "cpu") if name not in (None, "rollout") else None
    try:
        if as_json:
            res = random_rollout(env, steps, seed, task=task, reference=ref)
        else:
            with Progress(console=console, transient=True) as prog:
                bar = prog.add_task(f"{task}: {num_envs} envs x {steps} steps", total=steps)
                res = random_rollout(env, steps, seed, progress=lambda k: prog.advance(bar, k), task=task, reference=ref)
    finally:
        env.close()
        if ref is not None:
            ref.close()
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
    if res["max_state_error_vs_rollout"] is not None:
        console.print(f"largest state difference from rollout over the same actions: {res['max_state_error_vs_rollout']:.3g}")
    console.print(f"throughput ({res['backend']}): {res['env_steps_per_s']:.0f} env steps/s, raw physics {res['raw_steps_per_s']:.0f}/s, "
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
