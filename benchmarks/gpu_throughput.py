"""Physics and training throughput at the paper's scale, per backend, on whatever device is there.

    python benchmarks/gpu_throughput.py [--tasks box_push chair_transport dishwasher_open]
        [--num-envs 1024 4096 8192] [--networks [mlp lstm]] [--backends warp rollout] [--device cuda]
        [--steps 20] [--updates 3] [--assets DIR] [--json | --jsonl]

For each task, backend and env count: ``physics`` is control steps/s of the bare backend (every env
through one control step's substeps, envs x steps / s), ``env`` the full env (terms, resets) on
random actions, ``host`` the env's own work in those same steps with its physics calls' time taken
out (what the env's bookkeeping alone allows: on a GPU, where the physics is fast, whether the
host side is the limit; ``warp``'s host-device copies count as physics), and for each network ``train`` the samples/s of rsl_rl's runner with the mc+ws
learner of the ``paper`` profile (MLP: [256, 128, 64]; LSTM: 256 units, then the MLP), the first
update left out. On a CPU ``warp`` runs on Warp's CPU device, and each ``warp`` row gives its
physics ratio to ``rollout`` at the same size (``rollout`` must be among the backends); each
``rollout`` row gives ``limit``, the sequential limit 1 / (1 / env + 1 / learn) from the env alone
and the learning phase alone (how close training comes to it: benchmarks/training_throughput.py).

Defaults: the GPU's sizes. On a CPU give small ones (``--num-envs 64 256``): Warp's CPU device
steps about 40x slower than ``mujoco.rollout``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import torch

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from cgx.config import default_config  # noqa: E402
from cgx.rl.methods import build_train_cfg  # noqa: E402
from cgx.sim.tasks import make_env  # noqa: E402
from training_throughput import training  # noqa: E402


def physics_only(env, steps: int) -> float:
    """Control steps/s (x envs) of the bare backend from where the env stands."""
    env.raw_rollout_seconds(1)  # warm-up (kernel loads)
    return steps * env.num_envs / env.raw_rollout_seconds(steps)


def env_and_host(env, steps: int) -> tuple[float, float]:
    """Control steps/s (x envs) of ``env.step`` on random actions, and of its steps' time outside
    the physics backend's ``step`` (timed around each call, in the same steps)."""
    physics, spent = env.physics, [0.0]
    bare = physics.step

    def timed() -> None:
        t = time.perf_counter()
        bare()
        spent[0] += time.perf_counter() - t

    g = torch.Generator().manual_seed(0)
    actions = [torch.rand(env.num_envs, env.num_actions, generator=g) * 2 - 1 for _ in range(steps)]
    env.step(actions[0])  # warm-up
    physics.step = timed
    try:
        t = time.perf_counter()
        for a in actions:
            env.step(a)
        total = time.perf_counter() - t
    finally:
        del physics.step  # the class's method again
    samples = steps * env.num_envs
    return samples / total, samples / max(total - spent[0], 1e-9)


def measure(task: str, backend: str, n: int, networks: list[str], device: str, steps: int, updates: int,
            assets: str | None) -> dict:
    cfg = default_config()
    if assets:
        cfg.assets.out = assets
    row = {"task": task, "backend": backend, "num_envs": n, "device": device if backend == "warp" else "cpu"}
    env = make_env(task, cfg, n, 0, device=row["device"], sim_threads=1, backend=backend)
    try:
        row["physics_sps"] = physics_only(env, steps)
        row["env_sps"], row["host_sps"] = env_and_host(env, steps)
        for net in networks:
            profile = dataclasses.replace(cfg.profiles["paper"], num_envs=n, num_steps_per_env=24, updates=updates,
                                          network=net, device=row["device"])
            torch.manual_seed(0)
            t = training(env, build_train_cfg("mc+ws", profile), updates, device=row["device"])
            row[f"train_sps_{net}"] = n * 24 / (t["collect_s"] + t["learn_s"])
            row[f"learn_sps_{net}"] = n * 24 / t["learn_s"]
    finally:
        env.close()
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", nargs="+", default=["box_push", "chair_transport", "dishwasher_open"])
    ap.add_argument("--num-envs", nargs="+", type=int, default=[1024, 4096, 8192])
    ap.add_argument("--networks", nargs="*", default=["mlp", "lstm"], choices=["mlp", "lstm"],
                    help="the learners timed (none: physics, env and host only)")
    gpu = torch.cuda.is_available()
    ap.add_argument("--backends", nargs="+", default=["warp"] if gpu else ["warp", "rollout"],
                    choices=["warp", "rollout"])
    ap.add_argument("--device", default="cuda" if gpu else "cpu", help="where warp and its learner run")
    ap.add_argument("--steps", type=int, default=20, help="control steps timed for physics and env")
    ap.add_argument("--updates", type=int, default=3, help="runner updates per network (the first is left out)")
    ap.add_argument("--assets", default=None, help="asset root (default: the config's assets.out)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--jsonl", action="store_true", help="one JSON line per row as it is measured (no ratios)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for t in args.tasks:
        for n in args.num_envs:
            for b in args.backends:
                rows.append(measure(t, b, n, args.networks, args.device, args.steps, args.updates, args.assets))
                if args.jsonl:  # each row as it is measured: a run killed at its time limit keeps the rows before
                    print(json.dumps(rows[-1]), flush=True)
    if args.jsonl:
        return 0
    by = {(r["task"], r["num_envs"], r["backend"]): r for r in rows}
    for r in rows:
        ref = by.get((r["task"], r["num_envs"], "rollout"))
        if r["backend"] == "warp" and ref is not None:
            r["physics_over_rollout"] = r["physics_sps"] / ref["physics_sps"]
        if r["backend"] == "rollout":
            for net in args.networks:
                r[f"limit_sps_{net}"] = 1.0 / (1.0 / r["env_sps"] + 1.0 / r[f"learn_sps_{net}"])
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    dev = torch.cuda.get_device_name() if args.device.startswith("cuda") and gpu else "CPU"
    nets = "".join(f" {'train ' + n:>11s}" for n in args.networks)
    print(f"{'task':16s} {'backend':8s} {'N':>5s} {'physics':>10s} {'env':>10s} {'host':>10s}{nets}  ratio/limit   "
          f"(control steps/s x envs, samples/s; warp on {args.device}: {dev})")
    for r in rows:
        extra = ""
        if "physics_over_rollout" in r:
            extra = f"physics/rollout {r['physics_over_rollout']:.3f}"
        elif r["backend"] == "rollout":
            extra = " ".join(f"limit {n} {r[f'limit_sps_{n}']:.0f}" for n in args.networks)
        cells = "".join(f" {r[f'train_sps_{n}']:11.0f}" for n in args.networks)
        print(f"{r['task']:16s} {r['backend']:8s} {r['num_envs']:5d} {r['physics_sps']:10.0f} {r['env_sps']:10.0f} {r['host_sps']:10.0f}"
              f"{cells}  {extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
