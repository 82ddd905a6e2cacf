"""Termination terms: pure functions ``func(env, **params) -> (N,)`` bool tensors."""

from __future__ import annotations

import numpy as np
import torch


def base_object_contact(env) -> torch.Tensor:
    """The base (torso or legs) touched the object in any substep of this control step."""
    return env.contact


def object_tipped(env, max_tilt_deg: float = 35.0) -> torch.Tensor:
    """The object's z axis is more than ``max_tilt_deg`` from vertical (free objects only)."""
    return env.obj_tilt > max_tilt_deg


def time_out(env) -> torch.Tensor:
    """Episode length reached (a truncation: the learner bootstraps from it)."""
    return env.episode_length_buf >= env.max_episode_length


def truncated(time_out: np.ndarray, terminated: np.ndarray, physics_failed: np.ndarray) -> np.ndarray:
    """Which ended episodes the learner bootstraps: the time limit, unless the same step was a real
    terminal (collision, tipover: nothing follows it), and physics failures (the simulator's fault,
    not a terminal state of the task)."""
    return (time_out & ~terminated) | physics_failed
