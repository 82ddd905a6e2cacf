"""Outcome of a finished episode: one class from ``cgx.contracts.OUTCOMES``, by the precedence
``cgx.contracts.OUTCOME_PRECEDENCE`` (first that applies wins), with this simulation's thresholds:

1. ``collision``: the base touched the object (this ends the episode at once). First because it
   breaks the task's rule (only the arm may manipulate) whatever else happened.
2. ``tipover``: the object tilted more than 35 degrees at some point (this ends the episode at
   once). A failure even when the fallen object lies within the goal radius.
3. ``success``: the object (tracked point) ends the episode within ``success_radius`` (0.2 m) of the
   goal. Success is judged at the episode's end -- the episode is NOT terminated on entering the
   goal radius, so the policy must also stop the object there. The completion time is the first
   entry into the radius.
4. ``missed_contact``: the object moved less than 0.2 m from where it started.
5. ``timeout``: none of the above when the time ran out.
"""

from __future__ import annotations

from cgx.contracts import COLLISION, MISSED_CONTACT, SUCCESS, TIMEOUT, TIPOVER

__all__ = ["SUCCESS", "COLLISION", "TIPOVER", "MISSED_CONTACT", "TIMEOUT", "classify"]


def classify(final_distance, collided, tipped, displacement, success_radius: float = 0.2,
             min_displacement: float = 0.2):
    """(E,) int64 outcome indices into OUTCOMES for E finished episodes: numpy arrays in, numpy out
    (the CPU env's bookkeeping), torch tensors in, torch out (a device env's), the same rules."""
    out = (final_distance < 0) * 0 + TIMEOUT  # int64 of the inputs' kind (and device)
    out[displacement < min_displacement] = MISSED_CONTACT
    out[final_distance < success_radius] = SUCCESS
    out[tipped] = TIPOVER
    out[collided] = COLLISION
    return out
