"""Reset-time sampling: pure functions of a seeded ``torch.Generator`` (vectorised over envs)."""

from __future__ import annotations

import math

import torch


def uniform(lo: float, hi: float, n: int, gen: torch.Generator) -> torch.Tensor:
    return lo + (hi - lo) * torch.rand(n, generator=gen, dtype=torch.float64)


def goals_in_disk(centre: torch.Tensor, radius: float, gen: torch.Generator) -> torch.Tensor:
    """Goals uniform (by area) in a disk of ``radius`` around ``centre`` (n, 2) -> (n, 2)."""
    n = centre.shape[0]
    r = radius * torch.sqrt(torch.rand(n, generator=gen, dtype=torch.float64))
    a = 2 * math.pi * torch.rand(n, generator=gen, dtype=torch.float64)
    return centre + torch.stack([r * torch.cos(a), r * torch.sin(a)], dim=1)


def robot_near_object(n: int, clearance: torch.Tensor, gen: torch.Generator, spread: float = 0.4,
                      yaw_noise: float = 0.5, bearing: tuple[float, float] = (-math.pi, math.pi),
                      bearing_centre: torch.Tensor | None = None):
    """Base (x, y, yaw) around an object at the origin.

    The base centre is ``clearance`` (n,) + U(0, spread) from the object's centre at a bearing in
    ``bearing`` (offset per env by ``bearing_centre`` (n,), if given), facing the object within
    +-``yaw_noise``. The clearance is chosen by the caller so the base starts clear of the object
    (its radius + the base's half-diagonal + margin).
    """
    dist = clearance + spread * torch.rand(n, generator=gen, dtype=torch.float64)
    bear = bearing[0] + (bearing[1] - bearing[0]) * torch.rand(n, generator=gen, dtype=torch.float64)
    if bearing_centre is not None:
        bear = bear + bearing_centre
    x, y = dist * torch.cos(bear), dist * torch.sin(bear)
    yaw = bear + math.pi + yaw_noise * (2 * torch.rand(n, generator=gen, dtype=torch.float64) - 1)
    return x, y, torch.atan2(torch.sin(yaw), torch.cos(yaw))


def choose(k: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    """One index uniformly in [0, k_i) per env (k: (n,) counts)."""
    return (torch.rand(k.shape[0], generator=gen, dtype=torch.float64) * k).long().clamp_max(k - 1)
