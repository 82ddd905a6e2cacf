"""Anatomy of failures: for a checkpoint, N envs (default 128), mean action, the state in the last
0.5 s of each episode. python coll.py RUN_REF CHECKPOINT DB [N]   (RUN_REF: a run id in DB, or a run folder)"""
import sys, math, torch, numpy as np, statistics as stt
from collections import Counter, defaultdict
from cgx.experiments.rollout import open_run, load_env_and_policy
from cgx.sim.tasks import OUTCOMES
torch.set_num_threads(2)
h = open_run(sys.argv[1], sys.argv[3])
N = int(sys.argv[4]) if len(sys.argv) > 4 else 128
env, pol, k = load_env_and_policy(h, int(sys.argv[2]), N, 321, {"sim_threads": 2})
obs = env.get_observations()
alive = torch.ones(N, dtype=torch.bool); hist = [[] for _ in range(N)]; res = []
start = env.obj_pos[:, :2].clone(); goal0 = env.goal_err[:, :2].norm(dim=1).clone()
for t in range(1000):
    with torch.inference_mode():
        a = pol(obs)
    ee, ob, bp, yaw = env.ee_pos.clone(), env.obj_pos.clone(), env.base_pos.clone(), env.base_yaw.clone()
    bv = env.base_lin_vel.clone(); ge = env.goal_err.clone(); ov = env.obj_vel.clone()
    obs, _, d, ex = env.step(a)
    for i in range(N):
        if alive[i]:
            rel = ob[i, :2] - bp[i, :2]
            bearing = math.degrees(math.atan2(float(rel[1]), float(rel[0])) - float(yaw[i]))
            bearing = (bearing + 180) % 360 - 180
            fwd = float(bv[i, 0] * math.cos(yaw[i]) + bv[i, 1] * math.sin(yaw[i]))
            hist[i].append(dict(t=t, ee_z=float(ee[i, 2]), base_obj=float(rel.norm()), bearing=bearing,
                                fwd=fwd, speed=float(bv[i, :2].norm()), goal=float(ge[i, :2].norm()),
                                ee_obj=float((ee[i, :2] - ob[i, :2]).norm()), ovel=float(ov[i, :2].norm()),
                                moved=float((ob[i, :2] - start[i]).norm())))
    for i, o in zip(ex["episodes"]["env_ids"].tolist(), ex["episodes"]["outcome"].tolist()):
        if alive[i]:
            alive[i] = False; res.append((i, OUTCOMES[o], t))
    if not alive.any(): break
print("checkpoint", k, Counter(o for _, o, _ in res))
by = defaultdict(list)
for i, o, t in res:
    last = hist[i][-1]; lastk = hist[i][-25:]
    by[o].append(dict(t=t, goal0=float(goal0[i]), **{f"end_{k}": v for k, v in last.items() if k != "t"},
                      push_ee_z=stt.median([r["ee_z"] for r in hist[i] if r["ovel"] > 0.1] or [float("nan")]),
                      ee_obj_last25=stt.mean(r["ee_obj"] for r in lastk)))
for o, rows in by.items():
    keys = rows[0].keys()
    print(f"{o:15s} n={len(rows):3d} " + " ".join(f"{k}={stt.median([r[k] for r in rows]):.2f}" for k in keys))
