"""Numpy input validation for the navigation modules (the torch models use lfdbook.checks)."""

from __future__ import annotations

import numpy as np

from lfdbook._scalars import check_positive_float, check_positive_int  # noqa: F401  (re-exported)


def as_array(name: str, x, *, ndim: int | tuple[int, ...], last_dim: int | None = None,
             allow_empty: bool = False) -> np.ndarray:
    """Convert ``x`` into a finite float64 array, or raise an error naming ``name``.

    Raises
    ------
    TypeError
        If ``x`` is not numeric.
    ValueError
        Wrong number of dimensions, wrong last dimension, empty, NaN or infinite values.
    """
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array, got {type(x).__name__}") from exc
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_):
        raise TypeError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise TypeError(f"{name} must be real-valued, got dtype {arr.dtype}")
    arr = arr.astype(np.float64)
    allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
    if arr.ndim not in allowed:
        want = " or ".join(str(a) for a in allowed)
        raise ValueError(f"{name} must have {want} dimensions, got shape {arr.shape}")
    if last_dim is not None and arr.shape[-1] != last_dim:
        raise ValueError(f"{name} must have size {last_dim} in its last dimension, "
                         f"got shape {arr.shape}")
    if not allow_empty and arr.size == 0:
        raise ValueError(f"{name} is empty (shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr
