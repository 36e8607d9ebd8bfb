"""Input validation shared by the models, the data container and the training engine.

Every public entry point turns its array arguments into float32 tensors through
:func:`as_tensor`, so a wrong rank, a NaN or a non-numeric input fails early with an error that
names the argument and what was expected, instead of silently producing NaN later.
"""

from __future__ import annotations

import numpy as np
import torch

from lfdbook._scalars import check_positive_float, check_positive_int  # noqa: F401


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
        try:
            arr = np.asarray(x)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{name} must be a numeric array, got {type(x).__name__}") from exc
        if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number)
                                       or arr.dtype == np.bool_):
            raise TypeError(f"{name} must be a numeric array, got dtype {arr.dtype}")
        if np.iscomplexobj(arr):
            raise TypeError(f"{name} must be real-valued, got dtype {arr.dtype}")
        t = torch.from_numpy(np.ascontiguousarray(arr, dtype=np.float64))
    t = t.to(dtype)
    allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
    if t.ndim not in allowed:
        want = " or ".join(str(a) for a in allowed)
        raise ValueError(f"{name} must have {want} dimensions, got shape {tuple(t.shape)}")
    if last_dim is not None and t.shape[-1] != last_dim:
        raise ValueError(
            f"{name} must have size {last_dim} in its last dimension, got shape {tuple(t.shape)}"
        )
    if not allow_empty and t.numel() == 0:
        raise ValueError(f"{name} is empty (shape {tuple(t.shape)})")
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
