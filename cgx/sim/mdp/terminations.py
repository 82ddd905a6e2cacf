"""Termination terms: pure functions ``func(env, **params) -> (N,)`` bool tensors."""

from __future__ import annotations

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
