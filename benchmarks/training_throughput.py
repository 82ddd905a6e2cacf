"""Training throughput against its parts: how close a training update comes to the sequential limit.

    flock /tmp/cgx-heavy.lock python benchmarks/training_throughput.py [--tasks box_push chair_transport]
        [--envs 512] [--steps 24] [--updates 6] [--threads 1] [--assets DIR] [--json]

A cgx update on a CPU is sequential: collect ``envs x steps`` samples (the policy acts, the env
steps), then learn on them. So training samples/s cannot beat 1 / (1 / sim + 1 / learn), where
``sim`` is the env alone (random actions, no policy) and ``learn`` the learning phase alone. For
each task this builds the ``cpu`` profile's mc+ws learner at the given sizes and measures, in one
process: the env alone (``sim``), then ``--updates`` real updates of rsl_rl's runner, whose own
per-update collection and learning times give ``collect`` (policy + env), ``learn`` and
``train`` samples/s (the first update, which builds the storage, is left out). ``limit`` is the
sequential limit from ``sim`` and ``learn``; ``train / limit`` says how much the policy's inference
and the loop's bookkeeping cost on top (1.0: nothing).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cgx.config import default_config  # noqa: E402
from cgx.rl.methods import build_train_cfg  # noqa: E402
from cgx.sim.tasks import make_env  # noqa: E402


def sim_only(env, steps: int, reps: int) -> float:
    """Samples/s of ``env.step`` on random actions in [-1, 1] (no policy)."""
    g = torch.Generator().manual_seed(0)
    actions = [torch.rand(env.num_envs, env.num_actions, generator=g) * 2 - 1 for _ in range(steps)]
    env.step(actions[0])  # warm-up
    t = time.perf_counter()
    for _ in range(reps):
        for a in actions:
            env.step(a)
    return reps * steps * env.num_envs / (time.perf_counter() - t)


def training(env, cfg: dict, updates: int, device: str = "cpu") -> dict:
    """Per-update collection and learning seconds of ``updates`` updates of rsl_rl's runner."""
    from rsl_rl.runners import OnPolicyRunner

    with contextlib.redirect_stdout(io.StringIO()):
        runner = OnPolicyRunner(env, cfg, log_dir=None, device=device)
    times: list[tuple[float, float]] = []
    log = runner.logger.log

    def record(*args, collect_time: float, learn_time: float, **kw):
        times.append((collect_time, learn_time))
        return log(*args, collect_time=collect_time, learn_time=learn_time, **kw)

    runner.logger.log = record
    with contextlib.redirect_stdout(io.StringIO()):
        runner.learn(num_learning_iterations=updates)
    kept = times[1:] if len(times) > 1 else times
    return {"collect_s": sum(c for c, _ in kept) / len(kept), "learn_s": sum(l for _, l in kept) / len(kept)}


def measure(task: str, envs: int, steps: int, updates: int, threads: int, assets: str | None) -> dict:
    torch.set_num_threads(threads)
    cfg = default_config()
    if assets:
        cfg.assets.out = assets
    profile = dataclasses.replace(cfg.profiles["cpu"], num_envs=envs, num_steps_per_env=steps, updates=updates,
                                  torch_threads=threads, sim_threads=threads)
    cfg.profiles["cpu"] = profile
    samples = envs * steps
    env = make_env(task, cfg, envs, 0, sim_threads=threads)
    sim = sim_only(env, steps, max(1, updates // 2))
    torch.manual_seed(0)
    t = training(env, build_train_cfg("mc+ws", profile), updates)
    env.close()
    learn = samples / t["learn_s"]
    limit = 1.0 / (1.0 / sim + 1.0 / learn)
    train = samples / (t["collect_s"] + t["learn_s"])
    return {"task": task, "num_envs": envs, "steps": steps, "threads": threads, "sim_sps": sim,
            "collect_sps": samples / t["collect_s"], "learn_sps": learn, "limit_sps": limit, "train_sps": train,
            "train_over_limit": train / limit}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", nargs="+", default=["box_push", "chair_transport"])
    ap.add_argument("--envs", type=int, default=512)
    ap.add_argument("--steps", type=int, default=24)
    ap.add_argument("--updates", type=int, default=6, help="updates of the runner (the first is left out)")
    ap.add_argument("--threads", type=int, default=1, help="torch and MuJoCo threads")
    ap.add_argument("--assets", default=None, help="asset root (default: the config's assets.out)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    rows = [measure(t, args.envs, args.steps, args.updates, args.threads, args.assets) for t in args.tasks]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(f"{'task':16s} {'N':>5s} {'sim':>8s} {'collect':>8s} {'learn':>8s} {'limit':>8s} {'train':>8s} "
          f"{'train/limit':>11s}   (samples/s; {args.threads} thread(s))")
    for r in rows:
        print(f"{r['task']:16s} {r['num_envs']:5d} {r['sim_sps']:8.0f} {r['collect_sps']:8.0f} {r['learn_sps']:8.0f} "
              f"{r['limit_sps']:8.0f} {r['train_sps']:8.0f} {r['train_over_limit']:11.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
