"""Scripted feasibility of chair transport: the tests' push policy (hook low ahead, drive towards the goal)
on every chair, robot behind the chair, goal 1.5 m ahead. Outcome counts by object yaw."""
import sys, math, numpy as np, torch
sys.path.insert(0, "tests/sim")
from collections import Counter
from cgx.config import load_config
from cgx.sim.tasks import chair_transport, OUTCOMES
from cgx.sim import robot as R
P = R.DEFAULT_PARAMS
from test_sim_env import push_policy, run, first_outcomes
torch.set_num_threads(1)
cfg = load_config("experiments.yaml")
env = chair_transport.make_env(cfg, 115, 0, assets_root="assets", sim_threads=1, episode_length_s=8.0)
n = env.num_envs
for yaw in [0.0, math.pi / 2, math.pi, float(sys.argv[1]) if len(sys.argv) > 1 else 0.3]:
    env.reset_with(None, goals=torch.tensor([[1.5, 0.0]] * n), robot_pose=torch.stack([-env.obj_radius - 1.0, torch.zeros(n, dtype=torch.float64), torch.zeros(n, dtype=torch.float64)], 1),
                   object_yaw=torch.full((n,), yaw), arm_q=torch.tensor([P.default_arm] * n), friction=torch.full((n,), 0.4), mass=torch.full((n,), 3.0))
    ended = run(env, push_policy(None), 400)
    oc = first_outcomes(ended, n)
    print(f"yaw {yaw:.2f}", Counter(oc))
