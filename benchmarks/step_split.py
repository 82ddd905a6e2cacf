"""Where a step's time goes beyond the physics (issue 3): run under the heavy-job lock, idle cores.

    python benchmarks/step_split.py [--tasks box_push dishwasher_open] [--num-envs 256] [--steps 200]

For each task: a random-policy env step split into its physics call and the rest, the same
physics replayed bare from the recorded states and controls, and the rest measured with the
physics replaced by a no-op that only advances the clock (hot caches). Measured on 2 idle cores,
N = 256 (box, dishwasher; two runs each): the rest costs ~0.5 ms alone but 0.9-1.0 ms between
physics calls, and the physics call ran 8-11 % slower inside the step than replayed bare in 3 of
the 4 runs.
"""

from __future__ import annotations

import argparse
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", nargs="+", default=["box_push", "chair_transport", "dishwasher_open"])
    ap.add_argument("--num-envs", type=int, default=256)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--assets", default=None, help="asset root (default: the config's assets.out)")
    args = ap.parse_args(argv)

    import torch

    from cgx.config import default_config
    from cgx.sim.tasks import make_env

    torch.set_num_threads(1)
    n, k = args.num_envs, args.steps
    for task in args.tasks:
        kw = {"assets_root": args.assets} if args.assets else {}
        env = make_env(task, default_config(), n, 0, sim_threads=args.threads, **kw)
        g = torch.Generator().manual_seed(0)
        acts = [torch.rand(n, env.num_actions, generator=g) * 2 - 1 for _ in range(k + 20)]
        for a in acts[:20]:  # warm-up
            env.step(a)
        physics, t_phys = env._physics, [0.0]

        def timed_physics():
            t = time.perf_counter()
            physics()
            t_phys[0] += time.perf_counter() - t

        env._physics = timed_physics
        t_step, inputs = 0.0, []
        for a in acts[20:]:
            state0 = env.state.copy()
            t = time.perf_counter()
            env.step(a)
            t_step += time.perf_counter() - t
            inputs.append((state0, env.ctrl.copy()))
        env._physics = physics
        t_replay = env.raw_replay_seconds(inputs)

        def no_physics():  # the state stands still, the clock advances (so no divergence reset)
            env.state_out[:, -1] = env.state
            env.state_out[:, -1, 0] += env.dt

        env._physics = no_physics
        t = time.perf_counter()
        for a in acts[20:]:
            env.step(a)
        t_alone = time.perf_counter() - t
        env._physics = physics
        env.close()
        ms = lambda x: x / k * 1e3  # noqa: E731
        print(f"{task:16s} N={n}: step {ms(t_step):.3f} ms = physics {ms(t_phys[0]):.3f} + rest {ms(t_step - t_phys[0]):.3f}; "
              f"bare replay {ms(t_replay):.3f} ms; rest without physics {ms(t_alone):.3f} ms", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
