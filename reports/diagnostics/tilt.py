"""How do the chair episodes that tip over differ from the ones that succeed? For a checkpoint, 128
envs, mean action, one episode each: per outcome, the hook height and the chair's planar speed in the
last 0.5 s before the episode ends (and over the whole episode), which way the chair leans at its
largest tilt (away from the robot: pushed over; towards it: pulled over), and the base-chair
distance at the end. python tilt.py RUN_REF CKPT DB [N]   (RUN_REF: a run id in DB or a run folder)"""
import sys
from collections import Counter, defaultdict

import numpy as np
import torch

from cgx.experiments.rollout import load_env_and_policy, open_run
from cgx.sim.tasks import OUTCOMES

torch.set_num_threads(1)
h = open_run(sys.argv[1], sys.argv[3])
N = int(sys.argv[4]) if len(sys.argv) > 4 else 128
T, LAST = 1000, 25  # LAST steps = 0.5 s at 50 Hz
env, pol, k = load_env_and_policy(h, int(sys.argv[2]), N, 321, {"sim_threads": 1})
obs = env.get_observations()
ez, speed, lean, bo = (np.full((T, N), np.nan) for _ in range(4))
alive = np.ones(N, dtype=bool)
res = {}
for t in range(T):
    with torch.inference_mode():
        a = pol(obs)
    q = env.obj_quat.double().numpy()  # (N, 4) w, x, y, z
    w, x, y, z = q.T
    up = np.stack([2 * (x * z + w * y), 2 * (y * z - w * x)], 1)  # body z axis in world, xy part
    rb = (env.obj_pos[:, :2] - env.base_pos[:, :2]).double().numpy()
    rbn = rb / np.maximum(np.linalg.norm(rb, axis=1, keepdims=True), 1e-9)
    ez[t] = env.ee_pos[:, 2].numpy()
    speed[t] = np.linalg.norm(env.obj_vel[:, :2].numpy(), axis=1)
    lean[t] = (up * rbn).sum(1) / np.maximum(np.linalg.norm(up, axis=1), 1e-9)  # +1: leaning away from the robot
    bo[t] = np.linalg.norm(rb, axis=1)
    tilt = env.obj_tilt.numpy()
    if t == 0:
        maxtilt, lean_at_max = tilt.copy(), lean[t].copy()
    else:
        more = tilt > maxtilt
        maxtilt = np.where(more, tilt, maxtilt)
        lean_at_max = np.where(more, lean[t], lean_at_max)
    obs, _, d, ex = env.step(a)
    for i, o in zip(ex["episodes"]["env_ids"].tolist(), ex["episodes"]["outcome"].tolist()):
        if alive[i]:
            alive[i] = False
            res[i] = (OUTCOMES[o], t)
    if not alive.any():
        break
print("checkpoint", k, dict(Counter(r[0] for r in res.values())))
by = defaultdict(list)
for i, (o, t) in res.items():
    s = slice(max(0, t - LAST + 1), t + 1)
    moving = speed[: t + 1, i] > 0.05
    by[o].append((np.median(ez[s, i]), np.max(speed[s, i]), np.median(ez[: t + 1, i][moving]) if moving.any() else np.nan,
                  np.max(speed[: t + 1, i]), lean_at_max[i], bo[t, i], t / 50))
for o, rows in sorted(by.items()):
    a = np.array(rows)
    print(f"{o:15s} n={len(rows):3d} | last 0.5 s: hook z {np.median(a[:, 0]):.2f} m, max chair speed {np.median(a[:, 1]):.2f} m/s "
          f"| while the chair moves: hook z {np.nanmedian(a[:, 2]):.2f} m | episode max speed {np.median(a[:, 3]):.2f} m/s "
          f"| leans away from the robot at its max tilt: {np.mean(a[:, 4] > 0):.2f} | base-chair at end {np.median(a[:, 5]):.2f} m "
          f"| t {np.median(a[:, 6]):.1f} s")
