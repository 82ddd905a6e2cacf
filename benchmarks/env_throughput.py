"""Env throughput against bare ``mujoco.rollout``: N = 64, 256, 1024 (run under the heavy-job lock).

    flock /tmp/cgx-heavy.lock python benchmarks/env_throughput.py [--tasks box_push chair_transport]
        [--threads 2] [--steps 200] [--assets DIR] [--json]

For each task and N: env steps/s of a random-policy rollout, raw steps/s of ``Rollout.rollout`` on
the same models and buffers in the same process (timed in alternating blocks), and their ratio;
then the same for the bare physics replaying the env's own states and controls (``replay``: the
same physics work as the env's, the stricter ratio; see cgx.sim.check).
Target (issue 3): ratio >= 0.85 at N = 256 on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import sys


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", nargs="+", default=["box_push", "chair_transport", "dishwasher_open"])
    ap.add_argument("--num-envs", nargs="+", type=int, default=[64, 256, 1024])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--assets", default=None, help="asset root (default: the config's assets.out)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    import torch

    from cgx.config import default_config
    from cgx.sim.check import random_rollout
    from cgx.sim.tasks import make_env

    torch.set_num_threads(1)
    cfg = default_config()
    rows = []
    for task in args.tasks:
        for n in args.num_envs:
            kw = {"assets_root": args.assets} if args.assets else {}
            env = make_env(task, cfg, n, 0, sim_threads=args.threads, **kw)
            random_rollout(env, 20, seed=1)  # warm-up
            r = random_rollout(env, args.steps, seed=0)
            env.close()
            rows.append({k: r[k] for k in ("task", "num_envs", "sim_threads", "structure_groups", "env_steps_per_s", "raw_steps_per_s",
                                           "ratio", "raw_replay_steps_per_s", "ratio_replay")})
            if not args.json:
                print(f"{task:16s} N={n:5d} threads={args.threads} groups={r['structure_groups']:2d}  "
                      f"env {r['env_steps_per_s']:9.0f}/s  raw {r['raw_steps_per_s']:9.0f}/s  ratio {r['ratio']:.3f}  "
                      f"replay {r['raw_replay_steps_per_s']:9.0f}/s  ratio {r['ratio_replay']:.3f}", flush=True)
    if args.json:
        json.dump(rows, sys.stdout, indent=2)
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
