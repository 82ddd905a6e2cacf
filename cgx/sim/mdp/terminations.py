"""Termination terms: ``func(env, **params) -> (N,)`` bool arrays (numpy rows on the CPU env,
torch on a device; see cgx.sim.mdp.rewards for what a term reads)."""

from __future__ import annotations


def base_object_contact(env):
    """The base (torso or legs) touched the object in any substep of this control step."""
    return env.contact_row


def object_tipped(env, max_tilt_deg: float = 35.0):
    """The object's z axis is more than ``max_tilt_deg`` from vertical (free objects only)."""
    return env.rows["tilt"] > max_tilt_deg


def time_out(env):
    """Episode length reached (a truncation: the learner bootstraps from it)."""
    return env.episode_length_row >= env.max_episode_length


def truncated(time_out, terminated, physics_failed):
    """Which ended episodes the learner bootstraps: the time limit, unless the same step was a real
    terminal (collision, tipover: nothing follows it), and physics failures (the simulator's fault,
    not a terminal state of the task)."""
    return (time_out & ~terminated) | physics_failed
