"""Input validation shared by the models, the data container and the training engine.

Every public entry point turns its array arguments into float32 tensors through
:func:`as_tensor`, so a wrong rank, a NaN or a non-numeric input fails early with an error that
names the argument and what was expected, instead of silently producing NaN later.
"""

from __future__ import annotations

import numpy as np
import torch

from lfdbook._validation import (  # noqa: F401  (the scalar checks are re-exported)
    check_layout,
    check_positive_float,
    check_positive_int,
    numeric_array,
)


def as_tensor(name: str, x, *, ndim: int | tuple[int, ...], last_dim: int | None = None,
              allow_empty: bool = False, dtype=torch.float32) -> torch.Tensor:
    """Convert ``x`` (numpy array, tensor or nested list) into a finite float tensor.

    Raises
    ------
    TypeError
        If ``x`` is not numeric.
    ValueError
        Wrong number of dimensions, wrong last dimension, empty, NaN or infinite values.
    """
    if isinstance(x, torch.Tensor):
        t = x
        if t.is_complex() or t.dtype == torch.bool:
            raise TypeError(f"{name} must be a real-valued array, got a {t.dtype} tensor")
    else:
        arr = numeric_array(name, x)
        t = torch.from_numpy(np.ascontiguousarray(arr, dtype=np.float64))
    t = t.to(dtype)
    check_layout(name, tuple(t.shape), ndim=ndim, last_dim=last_dim, allow_empty=allow_empty)
    if not torch.isfinite(t).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return t


def check_unit_interval(name: str, t: torch.Tensor) -> torch.Tensor:
    """Times and phases live in [0, 1]; anything else is a unit mistake (seconds, steps)."""
    if t.numel() and (t.min() < 0 or t.max() > 1):
        raise ValueError(
            f"{name} must lie in [0, 1] (normalised time), got values in "
            f"[{float(t.min()):.4g}, {float(t.max()):.4g}]"
        )
    return t


def check_widths(name: str, widths) -> tuple[int, ...]:
    """Hidden-layer widths: a sequence of positive integers (may be empty)."""
    if isinstance(widths, int | str) or not hasattr(widths, "__iter__"):
        raise TypeError(f"{name} must be a sequence of layer widths, got {widths!r}")
    return tuple(check_positive_int(f"{name}[{i}]", w) for i, w in enumerate(widths))
