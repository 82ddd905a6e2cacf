"""Where are the targets of the chair episodes that fail? For a checkpoint, 128 envs, mean action, at the
start of each episode: the target's side (cos of the angle between target-chair and robot-chair in xy),
its height; at the end: hook-target distance, hook-chair distance. python side.py RUN_DIR CKPT DB"""
import sys, math, torch, numpy as np, statistics as stt
from collections import Counter, defaultdict
from cgx.report.playback import open_run, load_env_and_policy
from cgx.sim.tasks import OUTCOMES
torch.set_num_threads(1)
h = open_run(sys.argv[1], sys.argv[3])
N = 128
env, pol, k = load_env_and_policy(h, int(sys.argv[2]), N, 321, {"sim_threads": 1})
obs = env.get_observations()
o0 = env.obj_pos[:, :2].clone(); b0 = env.base_pos[:, :2].clone(); t0 = env.target_pos.clone()
u = t0[:, :2] - o0; v = b0 - o0
side = (u * v).sum(1) / (u.norm(dim=1) * v.norm(dim=1) + 1e-9)
tz = t0[:, 2].clone()
alive = torch.ones(N, dtype=torch.bool); res = {}
mind = torch.full((N,), 9.0, dtype=torch.float64)
last = {}
for t in range(1000):
    with torch.inference_mode():
        a = pol(obs)
    dee = (env.ee_pos - env.target_pos).norm(dim=1)
    mind = torch.minimum(mind, dee)
    cur = dict(dee=dee.clone(), eeo=(env.ee_pos[:, :2] - env.obj_pos[:, :2]).norm(dim=1).clone(), ez=env.ee_pos[:, 2].clone(),
               bo=(env.base_pos[:, :2] - env.obj_pos[:, :2]).norm(dim=1).clone())
    obs, _, d, ex = env.step(a)
    for i, o in zip(ex["episodes"]["env_ids"].tolist(), ex["episodes"]["outcome"].tolist()):
        if alive[i]:
            alive[i] = False; res[i] = (OUTCOMES[o], t, {kk: float(vv[i]) for kk, vv in cur.items()})
    if not alive.any(): break
print("checkpoint", k, Counter(r[0] for r in res.values()))
by = defaultdict(list)
for i, (o, t, c) in res.items():
    by[o].append((float(side[i]), float(tz[i]), float(mind[i]), c["dee"], c["eeo"], c["ez"], c["bo"], t))
for o, rows in by.items():
    a = np.array(rows)
    far = (a[:, 0] < 0).mean()
    print(f"{o:15s} n={len(rows):3d} target far side {far:.2f} | median: side {np.median(a[:,0]):.2f} target z {np.median(a[:,1]):.2f} "
          f"min d_ee {np.median(a[:,2]):.2f} end d_ee {np.median(a[:,3]):.2f} ee-chair {np.median(a[:,4]):.2f} ee z {np.median(a[:,5]):.2f} base-chair {np.median(a[:,6]):.2f} t {np.median(a[:,7]):.0f}")
a = np.array([(float(side[i]), r[0] == "missed_contact", r[0] == "success") for i, r in res.items()])
for lo, hi in ((-1, -0.5), (-0.5, 0), (0, 0.5), (0.5, 1.01)):
    s = (a[:, 0] >= lo) & (a[:, 0] < hi)
    print(f"side in [{lo}, {hi}): n {s.sum()}, missed {a[s,1].mean():.2f}, success {a[s,2].mean():.2f}")
