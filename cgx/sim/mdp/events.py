"""Reset-time sampling: pure functions of a seeded ``torch.Generator`` (vectorised over envs)."""

from __future__ import annotations

import math

import numpy as np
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


# ---------------------------------------------------------------------------------------------
# The env's reset path: the same draws and maths as above, batched. torch's CPU generator fills a
# float64 tensor serially, so one torch.rand(a + b) is torch.rand(a) followed by torch.rand(b);
# +, -, *, / are IEEE (numpy and torch round alike); sqrt, cos, sin and atan2 stay torch (torch's
# vectorised sqrt is not numpy's correctly rounded one, nor are its cos/sin numpy's); its cos and sin
# give an element the same value whatever else is in the tensor (atan2 does not: keep its tensors).
# ---------------------------------------------------------------------------------------------


def draws(gen: torch.Generator, sizes: dict[str, int]) -> dict[str, np.ndarray]:
    """Uniforms in [0, 1) for each name in ``sizes`` (in its order), taken from ``gen`` in one call:
    the numbers that same-sized torch.rand calls, made in that order, would give."""
    u = torch.rand(sum(sizes.values()), generator=gen, dtype=torch.float64).numpy()
    return dict(zip(sizes, _split(u, sizes.values())))


def uniform_np(lo: float, hi: float, u: np.ndarray) -> np.ndarray:
    """:func:`uniform` from its uniforms ``u``."""
    return lo + (hi - lo) * u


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
