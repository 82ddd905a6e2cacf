"""Are the chair timeouts slow pushes or stalls? One checkpoint, 200 episodes at the task's episode
length and at twice it, mean action and sampled actions (the same goals and chairs: same seed).
Success at 2x that is not success at 1x means the policy was getting there, only too slowly.

    python reports/diagnostics/horizon.py RUN_ID_OR_DIR [CKPT] [--db results.sqlite] [--envs 100]
"""
import argparse
from collections import Counter

import torch

from cgx.experiments.evaluate import collect_episodes
from cgx.experiments.rollout import load_env_and_policy, open_run

ap = argparse.ArgumentParser()
ap.add_argument("run")
ap.add_argument("checkpoint", nargs="?", type=int)
ap.add_argument("--db", default="results.sqlite")
ap.add_argument("--episodes", type=int, default=200)
ap.add_argument("--seed", type=int, default=10000)
ap.add_argument("--envs", type=int, default=100, help="envs the episodes are spread over")
args = ap.parse_args()
torch.set_num_threads(1)
h = open_run(args.run, args.db)
base = h.config().tasks[h.task].episode_length_s
for det in (True, False):
    for length in (base, 2 * base):
        env, pol, k = load_env_and_policy(h, args.checkpoint, args.envs, args.seed,
                                          {"sim_threads": 1, "episode_length_s": length})
        torch.manual_seed(args.seed)
        rows = collect_episodes(env, pol, args.episodes, deterministic=det)
        env.close()
        oc = Counter(r["outcome"] for r in rows)
        t = [r["completion_time"] for r in rows if r["outcome"] == "success"]
        late = sum(1 for x in t if x > base)
        print(f"checkpoint {k} {'mean action' if det else 'sampled':11s} episode {length:4g} s: "
              + ", ".join(f"{o} {100 * c / len(rows):.1f} %" for o, c in sorted(oc.items()))
              + (f"; successes after {base:g} s: {late}" if length > base else ""), flush=True)
