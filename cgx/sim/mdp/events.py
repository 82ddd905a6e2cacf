"""Reset-time sampling: the task's events as pure functions of uniforms in [0, 1) (vectorised
over the envs being reset).

Why uniforms in, not a generator: a reset takes every uniform it needs from the env's seeded torch
generator in one call (:func:`draws`: torch's CPU generator fills a float64 tensor serially, so one
``torch.rand(a + b)`` is ``torch.rand(a)`` then ``torch.rand(b)``), and each function here turns
its share into the sample. +, -, *, / round alike in numpy and torch; sqrt, cos, sin and atan2
stay torch's (torch's vectorised sqrt is not numpy's correctly rounded one, nor are its cos/sin
numpy's), the values every stored run was trained on. Torch's cos and sin give an element the same
value whatever else is in the tensor, so a reset gathers its angles for one call of each
(:func:`cos_sin`); atan2 does not, so its tensors stay as the reset forms them.
"""

from __future__ import annotations

import math

import numpy as np
import torch


def draws(gen: torch.Generator, sizes: dict[str, int]) -> dict[str, np.ndarray]:
    """Uniforms in [0, 1) for each name in ``sizes`` (in its order), taken from ``gen`` in one call:
    the numbers that same-sized torch.rand calls, made in that order, would give."""
    u = torch.rand(sum(sizes.values()), generator=gen, dtype=torch.float64).numpy()
    return dict(zip(sizes, _split(u, sizes.values())))


def uniform(lo: float, hi: float, u: np.ndarray) -> np.ndarray:
    """Uniform in [lo, hi) from uniforms ``u`` in [0, 1)."""
    return lo + (hi - lo) * u


def goal_in_disk(u_radius: np.ndarray, u_angle: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(distance, angle) of goals uniform by area in a disk of ``radius`` (the caller adds the
    centre: distance * (cos, sin) of the angle)."""
    return radius * torch.sqrt(torch.from_numpy(u_radius)).numpy(), 2 * math.pi * u_angle


def robot_near_object(u_dist: np.ndarray, u_bearing: np.ndarray, u_yaw: np.ndarray, clearance: np.ndarray,
                      spread: float = 0.4, yaw_noise: float = 0.5, bearing: tuple[float, float] = (-math.pi, math.pi),
                      bearing_centre: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distance, bearing, yaw) of a base around an object at the origin: ``clearance`` (n,) +
    U(0, spread) from the object's centre, at a bearing in ``bearing`` (offset per env by
    ``bearing_centre``, if given), facing the object within +-``yaw_noise`` (the yaw not yet wrapped
    to [-pi, pi]: the caller wraps it with atan2 of its cos and sin). The clearance is chosen by the
    caller so the base starts clear of the object (its radius + the base's half-diagonal + margin)."""
    dist = clearance + spread * u_dist
    bear = bearing[0] + (bearing[1] - bearing[0]) * u_bearing
    if bearing_centre is not None:
        bear = bear + bearing_centre
    return dist, bear, bear + math.pi + yaw_noise * (2 * u_yaw - 1)


def choose(u: np.ndarray, k: np.ndarray) -> np.ndarray:
    """One index uniformly in [0, k_i) per env (k: (n,) counts)."""
    return np.minimum((u * k).astype(np.int64), k - 1)


def cos_sin(angles: list[np.ndarray]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """torch's cos and sin of each array in ``angles``, in one call each."""
    if not angles:
        return [], []
    x = torch.from_numpy(np.concatenate(angles))
    sizes = [len(a) for a in angles]
    return _split(torch.cos(x).numpy(), sizes), _split(torch.sin(x).numpy(), sizes)


def _split(x: np.ndarray, sizes) -> list[np.ndarray]:
    out, at = [], 0
    for k in sizes:
        out.append(x[at:at + k])
        at += k
    return out
