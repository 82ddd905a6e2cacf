"""The array operations a term uses, for the arrays its env holds: numpy rows on the CPU, torch
tensors on a device. A term is written once, against ``env.ops``, and runs on either.

Why ``NUMPY`` routes tanh, exp and row sums through torch: numpy and torch round these differently
in the last bit, and every stored run was trained on torch's values, so the CPU path keeps them bit
for bit (the stored runs' training resumes identically). Everything else (+, -, *, /, min, max,
abs) rounds alike in both.
"""

from __future__ import annotations

import numpy as np
import torch


class NumpyOps:
    """numpy arrays (the ``rollout`` env's rows)."""

    name = "numpy"

    @staticmethod
    def tanh(x: np.ndarray) -> np.ndarray:
        return torch.tanh(torch.from_numpy(np.ascontiguousarray(x))).numpy()

    @staticmethod
    def exp(x: np.ndarray) -> np.ndarray:
        return torch.exp(torch.from_numpy(np.ascontiguousarray(x))).numpy()

    @staticmethod
    def sum_cols(x: np.ndarray) -> np.ndarray:
        """(N, k) -> (N,): the sum over each row's k values (torch's, over a contiguous copy)."""
        return torch.from_numpy(np.ascontiguousarray(x)).sum(dim=1).numpy()

    @staticmethod
    def clip(x: np.ndarray, lo: float | None = None, hi: float | None = None) -> np.ndarray:
        """``x`` clamped to [lo, hi] (either bound None: none)."""
        if lo is not None:
            x = np.maximum(x, lo)
        if hi is not None:
            x = np.minimum(x, hi)
        return x

    abs = staticmethod(np.abs)

    @staticmethod
    def as_float(x: np.ndarray) -> np.ndarray:
        return x.astype(np.float64)


class TorchOps:
    """torch tensors on any device (the same maths; a device's own rounding)."""

    name = "torch"
    tanh = staticmethod(torch.tanh)
    exp = staticmethod(torch.exp)
    abs = staticmethod(torch.abs)

    @staticmethod
    def sum_cols(x: torch.Tensor) -> torch.Tensor:
        return x.sum(dim=1)

    @staticmethod
    def clip(x: torch.Tensor, lo: float | None = None, hi: float | None = None) -> torch.Tensor:
        return torch.clamp(x, min=lo, max=hi)

    @staticmethod
    def as_float(x: torch.Tensor) -> torch.Tensor:
        return x.to(torch.float64)


NUMPY, TORCH = NumpyOps(), TorchOps()
