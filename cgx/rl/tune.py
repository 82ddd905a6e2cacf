"""Tuning driver for issue 7: one box-pushing training run with diagnostic prints, no store.

``python -m cgx.rl.tune [flags]`` (run it from the repository root: it reads experiments.yaml and
assets/). Every ``--every`` updates it prints the outcome fractions of the episodes that ended, the
per-step reward of each group, the mean hook-to-contact-target distance ``d_ee``, the action std,
the adaptive learning rate and the per-head advantage stds. Flags switch on the modelling options
being compared in reports/tuning.md (``--relative``, ``--fail``, ``--friction``) and any train-cfg
override (``--set key=json``, as cgx.rl.methods.build_train_cfg takes them). The numbers in
reports/tuning.md were printed by this script. A diagnostic tool, not the experiment path
(``cgx run`` is that).
"""


def main() -> None:
    import argparse, json, time, math, sys
    import torch, numpy as np
    p = argparse.ArgumentParser()
    p.add_argument("--method", default="mc")
    p.add_argument("--updates", type=int, default=300)
    p.add_argument("--total", type=int, default=None, help="schedule length (default = updates)")
    p.add_argument("--envs", type=int, default=256)
    p.add_argument("--ep", type=float, default=10.0)
    p.add_argument("--weights", default=None, help="fixed weights task,exp,reg")
    p.add_argument("--set", action="append", default=[], help="train cfg override key=json")
    p.add_argument("--every", type=int, default=25)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--hidden", default="256,128,64")
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--relative", type=int, default=-1)
    p.add_argument("--fail", type=float, default=0.0)
    p.add_argument("--fail-group", default="task")
    p.add_argument("--friction", default=None)
    p.add_argument("--vel-min", type=float, default=None, help="lower clip of object_velocity_to_goal")
    a = p.parse_args()
    torch.set_num_threads(2)
    torch.manual_seed(a.seed); np.random.seed(a.seed)
    from cgx.config import load_config
    from cgx.sim.tasks import make_env, OUTCOMES
    from cgx.rl.methods import build_train_cfg
    from rsl_rl.runners import OnPolicyRunner
    cfg = load_config("experiments.yaml")
    prof = cfg.profiles["cpu"]
    prof.num_envs = a.envs; prof.updates = a.total or a.updates; prof.hidden_dims = [int(x) for x in a.hidden.split(",")]
    prof.learning_rate = a.lr
    ov = {}
    for s in a.set:
        k, v = s.split("=", 1); ov[k] = json.loads(v)
    if a.weights:
        w = [float(x) for x in a.weights.split(",")]
        for g, x in zip(("task", "exploration", "regularisation"), w):
            ov[f"algorithm.group_schedules.{g}"] = {"kind": "constant", "value": x}
    tc = build_train_cfg(a.method, prof, ov)
    tc["logger"] = "tensorboard"
    env = make_env("box_push", cfg, a.envs, a.seed, assets_root="assets", sim_threads=2, episode_length_s=a.ep)
    for t in env.spec.rewards:
        if t.name == "object_velocity_to_goal" and a.vel_min is not None:
            t.params["min_speed"] = a.vel_min
        if t.name == "object_position_tracking" and a.relative >= 0:
            t.params["relative"] = bool(a.relative)
    if a.fail:
        from cgx.sim.vec_env import RewardTerm
        from cgx.sim.mdp import rewards as RR
        env.spec.rewards.append(RewardTerm("failure_termination", RR.failure_termination, -a.fail, a.fail_group))
        env.__init__(env.spec, env.objects, a.envs, seed=a.seed, sim_threads=2, episode_length_s=a.ep)
    if a.friction:
        env.spec.friction_range = tuple(float(x) for x in a.friction.split(","))
        env.reset()
    print("terms", [(t.name, t.params) for t in env.spec.rewards], flush=True)
    st = dict(steps=0, grp=torch.zeros(3), d=0.0, outs=torch.zeros(5), eps=0, succ=0, mind=0.0, epd=0)
    orig = env.step
    def step(act):
        o, r, dn, ex = orig(act)
        st["steps"] += 1; st["grp"] += ex["reward_groups"].mean(0)
        st["d"] += float((env.ee_pos - env.target_pos).norm(dim=1).mean())
        e = ex["episodes"]
        for k in e["outcome"].tolist(): st["outs"][k] += 1
        st["eps"] += len(e["outcome"])
        return o, r, dn, ex
    env.step = step
    runner = OnPolicyRunner(env, tc, log_dir=f"/tmp/t7/tb_{int(time.time())}", device="cpu")
    t0 = time.time(); last = [t0]
    ol = runner.logger.log
    def log(**kw):
        it = kw["it"] + 1
        if it % a.every == 0 or it == a.updates:
            n = max(st["steps"], 1); E = max(st["eps"], 1)
            now = time.time(); sps = a.every * a.envs * tc["num_steps_per_env"] / (now - last[0]); last[0] = now
            ld = kw["loss_dict"]
            adv = " ".join(f"{k.split('/')[1][:3]}={v:.3f}" for k, v in ld.items() if k.startswith("adv_std"))
            oc = " ".join(f"{OUTCOMES[i][:4]}={float(st['outs'][i])/E:.2f}" for i in range(5))
            g = (st["grp"] / n).tolist()
            print(f"u{it:4d} t={now-t0:5.0f}s sps={sps:6.0f} eps={st['eps']:5d} {oc} | r/step task={g[0]:.4f} exp={g[1]:.4f} reg={g[2]:.4f}"
                  f" | d_ee={st['d']/n:.3f} std={float(kw['action_std'].detach().mean()):.2f} lr={kw['learning_rate']:.1e} {adv}", flush=True)
            st.update(steps=0, grp=torch.zeros(3), d=0.0, outs=torch.zeros(5), eps=0)
    runner.logger.log = log
    runner.learn(num_learning_iterations=a.updates)


if __name__ == "__main__":
    main()
