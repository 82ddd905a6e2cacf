"""Does a policy trained at 4 physics substeps (0.005 s) act the same at fewer (0.01 s at 2)?

One checkpoint, 200 mean-action episodes per substep count, from the same evaluation seed as
`cgx run`'s (the run's seed + evaluation.seed_offset), with nothing written to the store. If the
outcomes at 2 substeps match those at 4, the coarser step (half the physics cost,
benchmarks/policy_physics.py --options) simulates the task the policy learnt closely enough to
train on; if they do not, runs at 2 substeps are another simulation, not a faster one.

    python reports/diagnostics/substeps.py RUN_ID_OR_DIR [CKPT] [--substeps 4 2] [--db results.sqlite]
"""
import argparse
import copy
import statistics
from collections import Counter

import torch

from cgx.experiments.evaluate import collect_episodes
from cgx.experiments.rollout import load_env_and_policy, open_run

ap = argparse.ArgumentParser()
ap.add_argument("run")
ap.add_argument("checkpoint", nargs="?", type=int)
ap.add_argument("--db", default="results.sqlite")
ap.add_argument("--episodes", type=int, default=200)
ap.add_argument("--substeps", type=int, nargs="+", default=[4, 2])
ap.add_argument("--threads", type=int, default=1)
args = ap.parse_args()
torch.set_num_threads(args.threads)
h = open_run(args.run, args.db)
seed = h.seed + int(h.config().evaluation.seed_offset)
for n in args.substeps:
    hn = copy.copy(h)
    hn.raw_config = copy.deepcopy(h.raw_config)
    hn.raw_config.setdefault("tasks", {}).setdefault(h.task, {})["substeps"] = n
    torch.manual_seed(seed)
    env, pol, k = load_env_and_policy(hn, args.checkpoint, min(args.episodes, 512), seed,
                                      {"sim_threads": args.threads})
    rows = collect_episodes(env, pol, args.episodes, deterministic=True)
    env.close()
    oc = Counter(r["outcome"] for r in rows)
    times = [r["completion_time"] for r in rows if r["success"] and r.get("completion_time") is not None]
    print(f"{h.label} checkpoint {k}, {n} substeps ({0.02 / n:.4f} s): "
          + ", ".join(f"{o} {100 * c / len(rows):.1f} %" for o, c in sorted(oc.items()))
          + (f"; successes in {statistics.mean(times):.2f} s" if times else ""), flush=True)
