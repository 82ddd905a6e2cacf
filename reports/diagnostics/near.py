"""Does the hook sit on the chair? For a checkpoint, 128 envs, mean action, 1000 steps: per step, the
hook's distance to the NEAREST candidate of its chair (not the sampled one) and to the sampled one;
medians over steps 100-999 of envs still running. python near.py RUN_DIR CKPT DB"""
import sys, torch, numpy as np
from collections import Counter
from cgx.report.playback import open_run, load_env_and_policy
from cgx.sim.kinematics import quat_rotate
from cgx.sim.tasks import OUTCOMES
torch.set_num_threads(1)
h = open_run(sys.argv[1], sys.argv[3])
N = 128
env, pol, k = load_env_and_policy(h, int(sys.argv[2]), N, 321, {"sim_threads": 1})
obs = env.get_observations()
P = [torch.as_tensor(env.objects[v].points) for v in env.env_variant.tolist()]
K = max(len(p) for p in P)
pts = torch.stack([torch.cat([p, p[-1:].expand(K - len(p), 3)]) for p in P])  # (N, K, 3)
alive = torch.ones(N, dtype=torch.bool); near, samp, res = [], [], Counter()
for t in range(1000):
    with torch.inference_mode():
        a = pol(obs)
    q = env.obj_pos.clone(), env.obj_quat.clone()
    w = q[0][:, None] + quat_rotate(q[1][:, None].expand(N, K, 4).reshape(-1, 4), pts.reshape(-1, 3)).reshape(N, K, 3)
    dn = (w - env.ee_pos[:, None]).norm(dim=2).min(dim=1).values
    ds = (env.ee_pos - env.target_pos).norm(dim=1)
    if t >= 100:
        near.append(dn[alive]); samp.append(ds[alive])
    obs, _, d, ex = env.step(a)
    for i, o in zip(ex["episodes"]["env_ids"].tolist(), ex["episodes"]["outcome"].tolist()):
        if alive[i]:
            alive[i] = False; res[OUTCOMES[o]] += 1
    if not alive.any(): break
near, samp = torch.cat(near), torch.cat(samp)
print(f"checkpoint {k}: {dict(res)}; hook to nearest candidate median {near.median():.3f} m (within 5 cm {float((near < 0.05).double().mean()):.2f}), to the sampled one {samp.median():.3f} m")
