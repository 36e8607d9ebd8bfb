"""Argument checks without heavy imports, shared by the torch modules (via
:mod:`lfdbook.checks`) and the numpy ones (:mod:`lfdbook.nav`).

Errors name the argument and say what was expected.
"""

from __future__ import annotations

import math
import numbers

import numpy as np


def check_positive_int(name: str, value, minimum: int = 1) -> int:
    """An integer (not a bool) of at least ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {value}")
    return int(value)


def check_positive_float(name: str, value, *, allow_zero: bool = False) -> float:
    """A finite real number > 0 (or >= 0)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be a finite number {bound}, got {value}")
    return value


def numeric_array(name: str, x) -> np.ndarray:
    """``x`` as a real numeric numpy array (no copy when possible), or a TypeError naming it."""
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array, got {type(x).__name__}") from exc
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_):
        raise TypeError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise TypeError(f"{name} must be real-valued, got dtype {arr.dtype}")
    return arr


def check_layout(name: str, shape: tuple[int, ...], *, ndim: int | tuple[int, ...],
                 last_dim: int | None = None, allow_empty: bool = False) -> None:
    """Rank, last dimension and non-emptiness of an array of ``shape``."""
    allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
    if len(shape) not in allowed:
        want = " or ".join(str(a) for a in allowed)
        raise ValueError(f"{name} must have {want} dimensions, got shape {shape}")
    if last_dim is not None and shape[-1] != last_dim:
        raise ValueError(f"{name} must have size {last_dim} in its last dimension, "
                         f"got shape {shape}")
    if not allow_empty and math.prod(shape) == 0:
        raise ValueError(f"{name} is empty (shape {shape})")


def as_array(name: str, x, *, ndim: int | tuple[int, ...], last_dim: int | None = None,
             allow_empty: bool = False) -> np.ndarray:
    """Convert ``x`` into a finite float64 numpy array, or raise an error naming ``name``.

    Raises
    ------
    TypeError
        If ``x`` is not numeric.
    ValueError
        Wrong number of dimensions, wrong last dimension, empty, NaN or infinite values.
    """
    arr = numeric_array(name, x).astype(np.float64)
    check_layout(name, arr.shape, ndim=ndim, last_dim=last_dim, allow_empty=allow_empty)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr
