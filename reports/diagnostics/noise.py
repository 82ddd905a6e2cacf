"""How much action noise does a policy need? One checkpoint, 200 episodes with actions sampled at
the action std s (the actor's std replaced by s for all 10 actions; s = 0: the mean action).
In the capped ablations the std sits at 0.2 for the whole run (init 0.3 above the clamp's 0.2,
where the clamp passes no gradient), so 0.2 is the noise the policy was trained with.

    python reports/diagnostics/noise.py RUN_ID_OR_DIR [CKPT] [--std 0 0.05 0.1 0.2 0.3] [--db results.sqlite]
        [--envs 100]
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
ap.add_argument("--std", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.2, 0.3])
args = ap.parse_args()
torch.set_num_threads(1)
h = open_run(args.run, args.db)
for s in args.std:
    env, pol, k = load_env_and_policy(h, args.checkpoint, args.envs, args.seed, {"sim_threads": 1})
    dist = pol.distribution
    trained = dist.std_param.detach().clamp(*dist.std_range)
    if s > 0:
        with torch.no_grad():
            dist.std_range = [s, s]
            dist.std_param.fill_(s)
    torch.manual_seed(args.seed)
    rows = collect_episodes(env, pol, args.episodes, deterministic=(s == 0))
    env.close()
    oc = Counter(r["outcome"] for r in rows)
    print(f"checkpoint {k} (trained std {trained.mean():.2f}) action std {s:.2f}: "
          + ", ".join(f"{o} {100 * c / len(rows):.1f} %" for o, c in sorted(oc.items())), flush=True)
