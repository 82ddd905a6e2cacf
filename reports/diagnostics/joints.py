"""Which arm joint sits near its limit, and where? For a checkpoint, N envs, mean action, one
episode each: per joint, the fraction of steps within 10 % of its range from the lower and from the
upper limit (the margin of the dishwasher's steps_near_limit), its median position, and the
fraction of steps with any joint near a limit (steps_near_limit itself, over these episodes).
python joints.py RUN_REF CKPT DB [N]   (RUN_REF: a run id in DB or a run folder)"""
import sys

import numpy as np
import torch

from cgx.experiments.rollout import load_env_and_policy, open_run

JOINTS = ("shoulder yaw", "shoulder pitch", "elbow pitch", "forearm roll", "wrist pitch", "wrist roll")

torch.set_num_threads(1)
h = open_run(sys.argv[1], sys.argv[3])
N = int(sys.argv[4]) if len(sys.argv) > 4 else 64
env, pol, k = load_env_and_policy(h, int(sys.argv[2]), N, 321, {"sim_threads": 1})
lo, hi = env.arm_range[:, 0].numpy(), env.arm_range[:, 1].numpy()
margin = 0.1 * (hi - lo)
obs = env.get_observations()
alive = np.ones(N, dtype=bool)
qs, masks = [], []
for t in range(int(round(env.max_episode_length))):
    with torch.inference_mode():
        a = pol(obs)
    qs.append(env.arm_q.double().numpy())
    masks.append(alive.copy())
    obs, _, d, ex = env.step(a)
    alive[ex["episodes"]["env_ids"].tolist()] = False
    if not alive.any():
        break
q = np.stack(qs)[np.stack(masks)]  # (steps of live episodes, 6)
near_lo, near_hi = q < lo + margin, q > hi - margin
print(f"checkpoint {k}: {len(q)} steps of {N} episodes; any joint near a limit in {np.mean((near_lo | near_hi).any(1)):.1%} of them")
for j, name in enumerate(JOINTS):
    print(f"{name:15s} range [{lo[j]:+.2f}, {hi[j]:+.2f}] rad | near lower {near_lo[:, j].mean():6.1%} | "
          f"near upper {near_hi[:, j].mean():6.1%} | median {np.median(q[:, j]):+.2f} rad")
