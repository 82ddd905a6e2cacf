"""Episode statistics: the record of each finished episode (its outcome by the task's rules,
its distances and times) and the per-step log of the episodes that ended.
"""

from __future__ import annotations

import numpy as np
import torch

from cgx.contracts import GROUP_NAMES
from cgx.sim.kinematics import norm_rows
from cgx.sim.mdp import outcomes, terminations


def episode_records(env, ids: torch.Tensor) -> dict[str, torch.Tensor]:
    if ids.numel() == 0:  # zero-size tensors: nothing can be written into them, so they are shared
        return dict(env._empty_records)
    idn, r, nb = ids.numpy(), env._rows, env._np
    f32 = lambda x: torch.from_numpy(x.astype(np.float32))  # noqa: E731  (= Tensor.float())
    final = norm_rows(r["err"][:, idn])
    disp = r["pos"][:, idn] - nb["obj_start"][idn].T
    disp = norm_rows(disp[:2] if env.kind == "free" else disp)
    oc = outcomes.classify(final, nb["collided"][idn], nb["tipped"][idn], disp, env.success_radius,
                              env.min_displacement)
    rec = {
        "env_ids": ids.clone(), "outcome": torch.from_numpy(oc), "success": torch.from_numpy(oc == outcomes.SUCCESS),
        "completion_time": f32(nb["first_entry"][idn]), "final_distance": f32(final),
        "displacement": f32(disp), "max_tilt": f32(nb["max_tilt"][idn]),
    }
    if env.record_joint_limits:
        steps = np.maximum(env.episode_length_buf.numpy()[idn], 1).astype(np.float64)
        rec["joint_limit_fraction"] = f32(nb["limit_frac_sum"][idn] / steps)  # of the 6 joints, a step's mean
        rec["steps_near_limit"] = f32(nb["near_limit_steps"][idn] / steps)  # steps with any joint near (the paper's)
    if env.kind == "door":
        rec["door_angle_max"] = f32(np.degrees(nb["door_max"][idn]))
        rec["door_angle_final"] = f32(np.degrees(r["door_q"][idn]))
    return rec


def track(env, bad: np.ndarray, ep_len: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """This step's episode statistics (max tilt, first goal entry, arm joints near a limit, the
    collision and tipover flags the outcome reads) and its terminations: (dones, time_outs) as
    numpy bools. ``bad``: envs whose physics failed this step (reset, never an episode end)."""
    nb, r = env._np, env._rows
    tilt = r["tilt"]
    np.maximum(nb["max_tilt"], tilt, out=nb["max_tilt"])
    err = r["err"]
    inside = (err * err).sum(axis=0) < env.success_radius ** 2
    fe = nb["first_entry"]
    newly = inside & np.isnan(fe)
    if newly.any():
        fe[newly] = ep_len[newly] * env.dt
    if env.record_joint_limits:  # joint_limit_fraction() on the rows
        q = r["q"]
        near = (q < env._near_lo) | (q > env._near_hi)
        nb["limit_frac_sum"] += near.sum(axis=0) / 6.0
        nb["near_limit_steps"] += near.any(axis=0)
    if env.kind == "door":
        np.maximum(nb["door_max"], r["door_q"], out=nb["door_max"])
    # the task's terminations (cgx.sim.mdp.terminations); contact and tipover are recorded for the
    # outcome whether or not they end the episode
    contact = terminations.base_object_contact(env)
    tipover = terminations.object_tipped(env, env.max_tilt_deg) if env.kind == "free" else np.zeros_like(contact)
    nb["collided"] |= contact
    nb["tipped"] |= tipover
    terminated = contact.copy() if env.terminate_on_contact else np.zeros_like(contact)
    if env.terminate_on_tipover:
        terminated |= tipover
    terminated &= ~bad
    time_outs_np = terminations.truncated(terminations.time_out(env), terminated, bad)
    dones_np = terminated | time_outs_np
    return dones_np, time_outs_np


def log_finished(env, finished: np.ndarray, records: dict, log: dict[str, float]) -> None:
    """Per-term and per-group episode reward means and the outcome mix of the episodes that
    ended this step (``finished``: their env ids; ``records``: their :func:`episode_records`)
    into ``log``."""
    nb = env._np
    # each mean as torch takes it of a contiguous 1-D tensor (rows of a contiguous 2-D one
    # reduce the same way), so the logged floats are what per-term torch means gave; the
    # T term rows and the 3 group rows are one (T + 3, E) tensor, one mean call. A group's
    # episode sums: torch's sum over the group's term columns gathered into one contiguous
    # (E, k) tensor (index_select: the tensor a boolean column mask gives, without its nonzero)
    sums_np = nb["ep_sums"][finished]  # (E, T), a copy
    sums = torch.from_numpy(sums_np)
    T = sums_np.shape[1]
    rows = np.empty((T + len(GROUP_NAMES), finished.size))
    rows[:T] = sums_np.T
    for g, idx in enumerate(env._group_index):
        rows[T + g] = torch.index_select(sums, 1, idx).sum(1).numpy()
    means = torch.from_numpy(rows).mean(dim=1).tolist()
    for name, v in zip(env.term_names, means[:T]):
        log[f"Episode_Reward/{name}"] = v
    for gname, v in zip(GROUP_NAMES, means[T:]):
        log[f"Episode_Group/{gname}"] = v
    counts = np.bincount(records["outcome"].numpy(), minlength=len(env.outcomes))
    e = np.float32(finished.size)
    for name, c in zip(env.outcomes, counts.tolist()):
        log[f"Episode_Outcome/{name}"] = float(np.float32(c) / e)  # = the float32 mean of oc == k
