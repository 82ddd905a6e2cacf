"""What a trained policy's episodes cost the physics, at each thread count (run on idle cores).

    python benchmarks/policy_physics.py RUN [--checkpoint K] [--threads 1 2] [--steps 48] [--db results.sqlite]
    python benchmarks/policy_physics.py RUN --stages    # where a physics step's time goes
    python benchmarks/policy_physics.py RUN --options   # what other solver settings would save

RUN is a run id in the store or a run folder. The env starts from the episodes in progress that
the checkpoint carries (``loop.env``: the training state distribution, chairs mid-push and tipped
ones included), and the checkpoint's actor drives it: the mean action plus Gaussian noise of the
trained std (``--noise``, the ``cpu`` profile's clamp 0.2). A random policy from reset (as in
``env_throughput.py``) hardly touches the object, so it under-counts a trained run's contacts.
For each thread count T (MuJoCo's rollout threads and torch's, as the ``cpu`` profile sets them
together): seconds per update's worth of steps (24), the physics call's share, and env samples/s.
``--stages``: MuJoCo's own stage timers (``mjData.timer``) over one control step (4 substeps,
``mj_step``) from every 4th env's carried state, with contacts, constraint rows and solver
iterations: what a faster physics step would have to cut. ``--options``: one control step from
every 2nd env's carried state, timed (best of 3) with the scene's solver settings and with one
setting changed at a time, and with a 0.01 s time step in 2 substeps instead of 0.005 s in 4 (the
same 50 Hz control). Each changes the physics, so a setting that pays needs its own runs.

Measured (session 17: run 82, chair PPO+WS at update 2350, 512 envs, the sweep beside it paused): see
reports/tuning.md, seventeenth pass.
"""

from __future__ import annotations

import argparse
import time


def _carried_env(handle, checkpoint: int | None, threads: int = 1):
    """(env, policy, checkpoint number, num_envs): the run's env at the episodes in progress that
    the checkpoint carries, one control step on (so its state and control buffers are filled)."""
    import torch

    from cgx.experiments.rollout import load_env_and_policy

    torch.set_num_threads(threads)
    loaded = torch.load(handle.checkpoint(checkpoint)[1], weights_only=False, map_location="cpu")
    env_state = (loaded.get("loop") or {}).get("env")
    if env_state is None:
        raise SystemExit(f"{handle.label}: its checkpoint carries no env state (from before cgx saved it)")
    n = int(env_state["obs"]["policy"].shape[0])
    env, policy, k = load_env_and_policy(handle, checkpoint, n, handle.seed, {"sim_threads": threads})
    env.load_state_dict(env_state)
    with torch.inference_mode():
        action = policy(env.get_observations())
    env.step(action)  # outside inference mode: the env updates its own tensors in place later
    return env, policy, k, n


def measure(handle, checkpoint: int | None, threads: int, steps: int, noise: float, warmup: int) -> dict:
    import torch

    env, policy, k, n = _carried_env(handle, checkpoint, threads)
    gen = torch.Generator().manual_seed(0)
    physics, t_phys = env._physics, [0.0]

    def timed_physics():
        t = time.perf_counter()
        physics()
        t_phys[0] += time.perf_counter() - t

    env._physics = timed_physics
    obs = env.get_observations()

    def run(count: int):
        nonlocal obs
        for _ in range(count):
            with torch.inference_mode():
                a = policy(obs) + noise * torch.randn(n, env.num_actions, generator=gen)
            obs, *_ = env.step(a)

    run(warmup)
    t_phys[0] = 0.0
    t = time.perf_counter()
    run(steps)
    dt = time.perf_counter() - t
    close = getattr(env, "close", None)
    if callable(close):
        close()
    return {"checkpoint": k, "threads": threads, "num_envs": n, "s_per_24_steps": dt / steps * 24,
            "physics_share": t_phys[0] / dt, "samples_per_s": n * steps / dt}


def stages(handle, checkpoint: int | None, every: int = 4) -> None:
    import mujoco
    import numpy as np

    from cgx.sim.scene import SUBSTEPS

    env, _, _, n = _carried_env(handle, checkpoint)
    timers = [t for t in dir(mujoco.mjtTimer) if t.startswith("mjTIMER_")]
    total = dict.fromkeys(timers, 0.0)
    ncon, nefc, niter = [], [], []
    sig = mujoco.mjtState.mjSTATE_FULLPHYSICS
    for i in range(0, n, every):
        m = env.models[i]
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, env.state[i], sig)
        d.ctrl[:] = env.ctrl[i, 0]
        for _ in range(SUBSTEPS):
            mujoco.mj_step(m, d)
        ncon.append(d.ncon)
        nefc.append(d.nefc)
        niter.append(int(d.solver_niter[0]))
        for t in timers:
            total[t] += d.timer[getattr(mujoco.mjtTimer, t)].duration
    m, steps = env.models[0], len(ncon) * SUBSTEPS
    print(f"{handle.label}: {len(ncon)} envs x {SUBSTEPS} mj_step, {total['mjTIMER_STEP'] / steps * 1e6:.1f} us a step; "
          f"contacts {np.mean(ncon):.1f} (max {max(ncon)}), constraint rows {np.mean(nefc):.1f}, "
          f"solver iterations {np.mean(niter):.1f} (max {max(niter)}); opt: iterations {m.opt.iterations}, "
          f"tolerance {m.opt.tolerance:g}, cone {mujoco.mjtCone(m.opt.cone).name}, solver {mujoco.mjtSolver(m.opt.solver).name}")
    for t in timers:
        if total[t] > 0:
            print(f"  {t[8:].lower():16s} {total[t] / steps * 1e6:7.1f} us  {total[t] / total['mjTIMER_STEP']:6.1%}")


def options(handle, checkpoint: int | None, every: int = 2) -> None:
    import copy

    import mujoco

    from cgx.sim.scene import SUBSTEPS

    env, _, _, n = _carried_env(handle, checkpoint)
    sig, ids = mujoco.mjtState.mjSTATE_FULLPHYSICS, range(0, n, every)

    def timed(change, substeps: int = SUBSTEPS) -> float:
        models = []
        for i in ids:
            m = copy.deepcopy(env.models[i])
            change(m.opt)
            models.append(m)
        datas = [mujoco.MjData(m) for m in models]
        best = float("inf")
        for _ in range(3):
            t = time.perf_counter()
            for m, d, i in zip(models, datas, ids):
                mujoco.mj_setState(m, d, env.state[i], sig)
                d.ctrl[:] = env.ctrl[i, 0]
                for _ in range(substeps):
                    mujoco.mj_step(m, d)
            best = min(best, time.perf_counter() - t)
        return best / len(models) * 1e6

    def setter(name, value):
        return lambda opt: setattr(opt, name, value)

    def coarser(opt):
        opt.timestep *= SUBSTEPS // 2

    base = timed(lambda opt: None)
    print(f"{handle.label}: {base:.0f} us a control step ({SUBSTEPS} x mj_step), the scene's settings")
    trials = [("ls_iterations 10", setter("ls_iterations", 10), SUBSTEPS),
              ("iterations 10", setter("iterations", 10), SUBSTEPS),
              ("tolerance 1e-6", setter("tolerance", 1e-6), SUBSTEPS),
              ("solver CG", setter("solver", mujoco.mjtSolver.mjSOL_CG), SUBSTEPS),
              ("cone elliptic", setter("cone", mujoco.mjtCone.mjCONE_ELLIPTIC), SUBSTEPS),
              ("2 substeps of 2x dt", coarser, 2)]
    for name, change, substeps in trials:
        t = timed(change, substeps)
        print(f"  {name:20s} {t:6.0f} us  {base / t:.2f}x")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", help="run id in the store, or a run folder")
    ap.add_argument("--db", default="results.sqlite")
    ap.add_argument("--checkpoint", type=int, default=None, help="default: the newest")
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--steps", type=int, default=48, help="timed control steps (24 = one cpu-profile update)")
    ap.add_argument("--warmup", type=int, default=4)
    ap.add_argument("--noise", type=float, default=0.2, help="action noise std added to the mean action")
    ap.add_argument("--stages", action="store_true", help="MuJoCo stage timers instead of the thread timing")
    ap.add_argument("--options", action="store_true", help="other solver settings and time steps, timed")
    args = ap.parse_args(argv)

    from cgx.experiments.rollout import open_run

    handle = open_run(args.run, args.db)
    if args.stages:
        stages(handle, args.checkpoint)
        return 0
    if args.options:
        options(handle, args.checkpoint)
        return 0
    rows = [measure(handle, args.checkpoint, t, args.steps, args.noise, args.warmup) for t in args.threads]
    base = rows[0]["s_per_24_steps"]
    for r in rows:
        print(f"{handle.label} checkpoint {r['checkpoint']}, {r['num_envs']} envs, {r['threads']} thread(s): "
              f"{r['s_per_24_steps']:.3f} s per 24 steps, physics {r['physics_share']:.0%}, "
              f"{r['samples_per_s']:,.0f} samples/s, {base / r['s_per_24_steps']:.2f}x the first")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
