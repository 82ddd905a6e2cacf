"""``cgx report goals``: the qualitative top view. Robot and object fixed, goals on a circle around
the object; one deterministic episode per goal through :func:`cgx.experiments.rollout.run_policy`,
and the object's and the base's paths drawn by :func:`cgx.report.figures.goals`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import torch

from cgx.errors import CgxError
from cgx.experiments.rollout import close_env, load_env_and_policy, open_run, run_policy
from cgx.report import figures
from cgx.report.names import PROPOSED, label, task_name
from cgx.report.reports import Report
from cgx.sim.tasks.env_outcomes import declared_outcomes, outcome_names
from cgx.store import Selection, Store

GOALS_TASKS = ("chair_transport", "box_push")


def pick_run(store: Store, sel: Selection, seed: int | None = None) -> dict:
    """The run a qualitative figure shows: the selection's first task of (chair transport, box
    pushing), MC+WS unless --method says otherwise, the lowest seed (or ``seed``)."""
    if not sel.methods:
        sel = Selection(**{**sel.__dict__, "methods": (PROPOSED,)})
    runs = store.runs(sel, need=None)
    runs = runs[runs["status"].fillna("") == "finished"] if (runs["status"] == "finished").any() else runs
    order = [t for t in GOALS_TASKS if t in set(runs["task"])] + sorted(set(runs["task"]) - set(GOALS_TASKS))
    runs = runs[runs["task"] == order[0]]
    if seed is not None:
        runs = runs[runs["seed"] == seed]
        if runs.empty:
            raise CgxError(f"{store.path}: no {order[0]} run of seed {seed} in the selection")
    runs = runs.sort_values(["seed", "run_id"])
    return runs.iloc[0].to_dict()


def goal_rollout(env, policy, goals, robot_pose, object_yaw: float = 0.0) -> tuple[pd.DataFrame, list[str]]:
    """One episode per env with fixed robot and object poses and the given goals; the object's and
    the base's xy at every step until the env's episode ended. Returns (paths, outcome per goal)."""
    if not hasattr(env, "reset_with"):
        raise CgxError("the task's env has no reset_with(goals=..., robot_pose=...) hook: no goals figure")
    if getattr(env, "kind", "free") != "free":
        raise CgxError("the goals figure is for free objects (box pushing, chair transport), not the dishwasher")
    n = len(goals)
    obs = env.reset_with(torch.arange(n), goals=torch.as_tensor(goals, dtype=torch.float64),
                         robot_pose=torch.as_tensor(np.repeat(np.asarray(robot_pose, float)[None], n, 0)),
                         object_yaw=torch.full((n,), float(object_yaw), dtype=torch.float64),
                         arm_q=env.arm_q_default.expand(n, -1).clone(), contact_index=torch.zeros(n, dtype=torch.long),
                         friction=torch.full((n,), 0.8, dtype=torch.float64),
                         mass=torch.full((n,), 3.0, dtype=torch.float64))
    alive = torch.ones(n, dtype=torch.bool)
    outcome = ["running"] * n
    names = declared_outcomes(env)
    rows = []
    dt = float(getattr(env, "dt", 0.02))
    limit = int(env.max_episode_length) + 5

    def record(step: int) -> None:
        o, b = env.obj_pos[:, :2].double().numpy(), env.base_pos[:, :2].double().numpy()
        for i in alive.nonzero(as_tuple=True)[0].tolist():
            rows.append((i, step, step * dt, o[i, 0], o[i, 1], b[i, 0], b[i, 1]))

    def until(step: int, obs: Any, dones: Any, extras: dict) -> bool:
        eps = extras.get("episodes") or {}
        for j, i in enumerate(torch.as_tensor(eps.get("env_ids", [])).long().tolist()):
            if alive[i]:
                outcome[i] = outcome_names([eps["outcome"][j]], names)[0]
        alive.logical_and_(~torch.as_tensor(dones).bool().cpu())
        record(step)  # only envs still in their first episode (the ended ones hold a reset state)
        return not bool(alive.any()) or step >= limit

    record(0)
    run_policy(env, policy, until, deterministic=True, obs=obs)
    paths = pd.DataFrame(rows, columns=["goal", "step", "t", "object_x", "object_y", "base_x", "base_y"])
    return paths, outcome


def build_goals(store: Store, sel: Selection, *, n_goals: int = 8, radius: float = 1.5, seed: int | None = None,
                env_kwargs: dict | None = None) -> Report:
    """Robot and object fixed, ``n_goals`` goals on a circle of ``radius`` around the object; the
    object's and the base's paths of one deterministic episode per goal, in a top view."""
    run = pick_run(store, sel, seed)
    handle = open_run(str(int(run["run_id"])), store.path)
    cfg = handle.config()
    env_seed = int(run["seed"]) + cfg.evaluation.seed_offset
    torch.manual_seed(env_seed)
    env, policy, ckpt = load_env_and_policy(handle, sel.checkpoint, n_goals, env_seed, env_kwargs)
    try:
        angles = np.arange(n_goals) * 2 * np.pi / n_goals
        goals = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
        clearance = float(env.obj_radius.max()) + float(env.spec.events["reset_robot"].params["clearance"]) + 0.1
        robot_pose = (-clearance, 0.0, 0.0)  # behind the object (-x), facing it (+x)
        paths, outcomes = goal_rollout(env, policy, goals, robot_pose)
        success_radius = float(env.success_radius)
    finally:
        close_env(env)
    paths["goal_x"] = goals[paths["goal"], 0]
    paths["goal_y"] = goals[paths["goal"], 1]
    paths["outcome"] = [outcomes[g] for g in paths["goal"]]
    paths.insert(0, "run_id", int(run["run_id"]))
    paths.insert(1, "method", run["method"])
    paths.insert(2, "checkpoint", ckpt)
    info = (f"{task_name(run['task'])} · {label(run['method'], run['variant'])} · seed {int(run['seed'])} · "
            f"checkpoint {ckpt} · profile {run['profile']} · mean action")
    fig = figures.goals(paths, goals, robot_pose, success_radius, info)
    wins = sum(o == "success" for o in outcomes)
    return Report("goals", paths, fig, notes=[f"{wins}/{n_goals} goals reached ({', '.join(outcomes)})"])
