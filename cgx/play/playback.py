"""``cgx play``: roll out a trained checkpoint, render it offscreen to a video (``cgx.sim.render``),
export the policy (:mod:`cgx.play.export`).

The run's env and policy come from :mod:`cgx.experiments.rollout`, whose loop every rollout here
uses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import torch

from cgx.experiments.rollout import max_episode_steps, run_policy
from cgx.sim.render import SceneRenderer, write_video
from cgx.sim.tasks.env_outcomes import declared_outcomes, outcome_names


def rollout(env: Any, policy: Any, episodes: int, deterministic: bool = True,
            on_step: Callable[[int, float], None] | None = None, max_steps: int | None = None) -> dict:
    """Step env 0 with ``policy`` until ``episodes`` of its episodes end; ``on_step(step, progress)``
    is called before the first and after every step (progress: time within the episode, 0..1).

    Returns {"steps", "episodes": [per-episode dicts from extras["episodes"]]}.
    """
    max_len = max_episode_steps(env)
    max_steps = max_steps or (episodes + 1) * max_len + 10
    done_eps: list[dict] = []
    outcomes = declared_outcomes(env)

    def until(steps: int, obs: Any, dones: Any, extras: dict) -> bool:
        eps = extras.get("episodes") or {}
        ids = eps.get("env_ids")
        ended = ids is not None and bool((torch.as_tensor(ids) == 0).any())
        if ended:
            j = int((torch.as_tensor(ids) == 0).nonzero()[0, 0])
            rec = {k: torch.as_tensor(v)[j].item() for k, v in eps.items() if k != "env_ids"}
            if "outcome" in rec:
                rec["outcome"] = outcome_names([rec["outcome"]], outcomes)[0]
            rec["steps"] = steps - sum(e["steps"] for e in done_eps)
            done_eps.append(rec)
        if len(done_eps) >= episodes:
            return True
        if on_step:
            on_step(steps, 0.0 if ended else float(env.episode_length_buf[0]) / max_len)
        return False

    if on_step:
        on_step(0, 0.0)
    steps = run_policy(env, policy, until, deterministic=deterministic, max_steps=max_steps,
                       stuck=lambda steps: f"only {len(done_eps)} of {episodes} episodes ended in {steps} steps")
    return {"steps": steps, "episodes": done_eps}


def play(env: Any, policy: Any, *, video: str | Path | None, episodes: int = 1, fps: float = 25.0,
         width: int = 640, height: int = 480, deterministic: bool = True, progress: Any = None) -> dict:
    """Roll out ``episodes`` episodes of env 0; with ``video``, render every k-th control step
    (k = round(control rate / fps)) and write the file. Returns the rollout's summary plus
    "frames", "frame_every" and "video"."""
    control_hz = 1.0 / float(getattr(env, "dt", 0.02))
    every = max(1, int(round(control_hz / fps)))
    frames: list = []
    renderer = SceneRenderer(env, 0, width, height) if video is not None else None

    def on_step(step: int, prog: float) -> None:
        if renderer is not None and step % every == 0:
            frames.append(renderer.frame(prog))
        if progress is not None:
            progress(step)

    try:
        summary = rollout(env, policy, episodes, deterministic, on_step)
    finally:
        if renderer is not None:
            renderer.close()
    summary.update(frames=len(frames), frame_every=every, fps=control_hz / every, video=None)
    if video is not None:
        summary["video"] = str(write_video(frames, video, control_hz / every))
    return summary


def sample_observations(env: Any, policy: Any, steps: int = 50) -> list:
    """A sequence of env-0 observations (batch 1) from the policy's own rollout, to check exports:
    the observation before each of ``steps`` steps."""
    obs = env.get_observations()
    seq = [obs[0:1].clone()]

    def until(step: int, obs: Any, dones: Any, extras: dict) -> bool:
        if step >= steps:
            return True
        seq.append(obs[0:1].clone())
        return False

    if steps > 0:
        run_policy(env, policy, until, deterministic=True, obs=obs)
    return seq[:steps]
