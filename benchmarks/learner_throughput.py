"""Learner throughput: MultiCriticPPO (3 heads, mc+ws) vs rsl_rl's stock PPO, update samples/s.

Why: the paper reports negligible overhead for the multi-critic; on a 2-core machine the learner,
not the physics, dominates, so any overhead here is wall-clock for every run.

What is timed: one learning phase on a full rollout, ``compute_returns`` + ``update`` (5 epochs x
4 mini-batches), on the same rollout data for both algorithms, alternating stock / multi-critic
repetitions so that machine noise hits both. Samples/s = num_envs * steps / time. The rollout is
collected from a synthetic env with the real task's sizes (10 actions; obs dims as given), with
occasional episode ends so the LSTM's trajectory padding is exercised. Both learners are the
``cpu`` profile's mc+ws learner at the given sizes: the same actor and critic networks, rollout
length, epochs, mini-batches and PPO settings; stock PPO gets only the keys its constructor takes,
so the multi-critic's own settings (heads, schedules, terminal bootstrap) are what the ratio prices.

    flock /tmp/cgx-heavy.lock python benchmarks/learner_throughput.py            # MLP and LSTM, 1 and 2 threads
    python benchmarks/learner_throughput.py --networks mlp --threads 1 --reps 3 --json
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import inspect
import io
import json
import statistics
import sys
import time
from pathlib import Path

import torch
from tensordict import TensorDict

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cgx.config import default_config  # noqa: E402
from cgx.rl.methods import GROUP_NAMES, build_train_cfg  # noqa: E402

TARGET_RATIO = 0.9


class SyntheticEnv:
    """Just enough of a VecEnv to fill a rollout: random observations, groups and episode ends."""

    group_names = GROUP_NAMES

    def __init__(self, num_envs: int, policy_dim: int, critic_dim: int, num_actions: int = 10, seed: int = 0) -> None:
        self.num_envs, self.num_actions, self.device, self.cfg = num_envs, num_actions, "cpu", {}
        self.max_episode_length = 1000
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long)
        self.g = torch.Generator().manual_seed(seed)
        self.policy_dim, self.critic_dim = policy_dim, critic_dim

    def set_group_weights(self, w: torch.Tensor) -> None:
        self.w = w

    def get_observations(self) -> TensorDict:
        n = self.num_envs
        return TensorDict({"policy": torch.randn(n, self.policy_dim, generator=self.g),
                           "critic": torch.randn(n, self.critic_dim, generator=self.g)}, batch_size=[n])

    def step(self, actions):
        n = self.num_envs
        groups = torch.randn(n, 3, generator=self.g)
        dones = (torch.rand(n, generator=self.g) < 0.02).long()
        time_outs = dones.bool() & (torch.rand(n, generator=self.g) < 0.5)
        return self.get_observations(), groups.sum(-1), dones, {"reward_groups": groups, "time_outs": time_outs}


def _stock_cfg(cfg: dict) -> dict:
    """``cfg`` for rsl_rl's stock PPO: the algorithm keys its constructor takes, everything else
    (networks, rollout length, epochs, mini-batches, PPO settings) as the multi-critic has it."""
    from rsl_rl.algorithms import PPO

    takes = set(inspect.signature(PPO.__init__).parameters) - {"self", "actor", "critic", "storage", "device",
                                                                   "multi_gpu_cfg"}
    alg = {k: v for k, v in cfg["algorithm"].items() if k in takes}
    alg["class_name"] = "rsl_rl.algorithms:PPO"
    return dict(cfg, algorithm=alg, obs_groups=dict(cfg["obs_groups"]))


def _build(cfg: dict, env: SyntheticEnv):
    from rsl_rl.utils import resolve_callable

    cfg = dict(cfg, multi_gpu=None)
    torch.manual_seed(0)
    with contextlib.redirect_stdout(io.StringIO()):
        return resolve_callable(cfg["algorithm"]["class_name"]).construct_algorithm(env.get_observations(), env, cfg, "cpu")


def _fill(alg, env: SyntheticEnv, steps: int) -> TensorDict:
    """One rollout into the algorithm's storage; returns the final observation."""
    env.g.manual_seed(1)
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(steps):
            actions = alg.act(obs)
            obs, rew, dones, extras = env.step(actions)
            alg.process_env_step(obs, rew, dones, extras)
    return obs


def _time_learn(alg, env: SyntheticEnv, steps: int) -> tuple[float, float]:
    """(wall seconds, process CPU seconds) of compute_returns + update on a fresh rollout."""
    obs = _fill(alg, env, steps)
    torch.manual_seed(2)
    t0, c0 = time.perf_counter(), time.process_time()
    with torch.inference_mode():
        alg.compute_returns(obs)
    alg.update()
    return time.perf_counter() - t0, time.process_time() - c0


def measure(network: str, threads: int, num_envs: int, steps: int, reps: int, policy_dim: int, critic_dim: int) -> dict:
    torch.set_num_threads(threads)
    profile = dataclasses.replace(default_config().profiles["cpu"], num_envs=num_envs, num_steps_per_env=steps,
                                  network=network)
    cfg = build_train_cfg("mc+ws", profile)
    env = SyntheticEnv(num_envs, policy_dim, critic_dim)
    algs = {"stock": _build(_stock_cfg(cfg), env), "multi_critic": _build(cfg, env)}
    wall: dict[str, list[float]] = {k: [] for k in algs}
    cpu: dict[str, list[float]] = {k: [] for k in algs}
    for k, alg in algs.items():  # warm-up
        _time_learn(alg, env, steps)
    for _ in range(reps):
        for k, alg in algs.items():
            w, c = _time_learn(alg, env, steps)
            wall[k].append(w)
            cpu[k].append(c)
    samples = num_envs * steps
    out = {"network": network, "threads": threads, "num_envs": num_envs, "steps": steps, "reps": reps}
    for k in algs:
        out[f"{k}_s"] = statistics.median(wall[k])
        out[f"{k}_cpu_s"] = statistics.median(cpu[k])
        out[f"{k}_samples_per_s"] = samples / statistics.median(wall[k])
    out["ratio"] = out["multi_critic_samples_per_s"] / out["stock_samples_per_s"]
    # CPU-time ratio: less sensitive to other processes on a shared machine.
    out["ratio_cpu"] = out["stock_cpu_s"] / out["multi_critic_cpu_s"]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--networks", default="mlp,lstm")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--envs", type=int, default=256)
    ap.add_argument("--steps", type=int, default=24)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--policy-dim", type=int, default=64)
    ap.add_argument("--critic-dim", type=int, default=80)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args(argv)
    rows = [measure(net, int(th), args.envs, args.steps, args.reps, args.policy_dim, args.critic_dim)
            for net in args.networks.split(",") for th in args.threads.split(",")]
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"learner update throughput, {args.envs} envs x {args.steps} steps, median of {args.reps} "
              f"(target multi-critic / stock >= {TARGET_RATIO})")
        print(f"{'network':8} {'threads':>7} {'stock samples/s':>16} {'multi-critic samples/s':>23} {'ratio':>6} "
              f"{'cpu-time ratio':>15}")
        for r in rows:
            flag = "" if r["ratio"] >= TARGET_RATIO else "  below target"
            print(f"{r['network']:8} {r['threads']:>7} {r['stock_samples_per_s']:>16.0f} "
                  f"{r['multi_critic_samples_per_s']:>23.0f} {r['ratio']:>6.3f} {r['ratio_cpu']:>15.3f}{flag}")
    return 0 if all(r["ratio"] >= TARGET_RATIO for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
