"""Argument checks, one module for the whole package.

Every public entry point checks its arguments here, so a wrong type, rank, NaN or unit fails
early with an error that names the argument and says what was expected (a ``TypeError`` for
the wrong kind of thing, a ``ValueError`` for a wrong value) instead of silently producing NaN
later.  The module imports only numpy; :func:`as_tensor` imports torch when it is called, so the
numpy-only layers (navigation, statistics, simulators) load without torch.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["as_array", "as_tensor", "check_bool", "check_choice", "check_fraction",
           "check_generator", "check_instance", "check_layout", "check_name",
           "check_positive_float", "check_positive_int", "check_unit_interval", "check_widths",
           "numeric_array"]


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


def as_tensor(name: str, x, *, ndim: int | tuple[int, ...], last_dim: int | None = None,
              allow_empty: bool = False, dtype=None):
    """Convert ``x`` (numpy array, tensor or nested list) into a finite float tensor
    (``dtype``: ``torch.float32`` unless given; torch is imported only here).

    Raises
    ------
    TypeError
        If ``x`` is not numeric.
    ValueError
        Wrong number of dimensions, wrong last dimension, empty, NaN or infinite values.
    """
    import torch

    if dtype is None:
        dtype = torch.float32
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


def check_unit_interval(name: str, t):
    """Times and phases live in [0, 1]; anything else is a unit mistake (seconds, steps)."""
    n = t.numel() if hasattr(t, "numel") else np.size(t)  # a tensor or a numpy array
    if n and (t.min() < 0 or t.max() > 1):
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


def check_choice(name: str, value, choices):
    """``value`` if it is one of ``choices``, else a ValueError naming ``name``.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        The value to check.
    choices : sequence
        The allowed values; the message shows ``choices`` as given (pass ``list(mapping)`` or
        ``sorted(mapping)`` for the keys of a dict).

    Returns
    -------
    object
        ``value``, unchanged.

    Raises
    ------
    ValueError
        ``"<name> must be one of <choices>, got <value!r>"``.
    """
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def check_name(name: str, value, choices) -> str:
    """``value`` if it is a string among ``choices``: a TypeError for a non-string, else as
    :func:`check_choice`."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, one of {choices}, got {value!r}")
    return check_choice(name, value, choices)


def check_fraction(name: str, value) -> float:
    """A number in (0, 1] (a share, a threshold on a share), as a float."""
    value = check_positive_float(name, value)
    if value > 1:
        raise ValueError(f"{name} must lie in (0, 1], got {value}")
    return value


def check_instance(name: str, value, types, description: str):
    """``value`` if it is an instance of ``types``, else a TypeError naming ``name``.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    value : object
        The value to check.
    types : type or tuple of type
        What ``value`` must be an instance of.
    description : str
        The expected kind of thing, with its article (``"an SFMParams"``).

    Returns
    -------
    object
        ``value``, unchanged.

    Raises
    ------
    TypeError
        ``"<name> must be <description>, got <type name>"``.
    """
    if not isinstance(value, types):
        raise TypeError(f"{name} must be {description}, got {type(value).__name__}")
    return value


def check_generator(name: str, rng) -> np.random.Generator:
    """``rng`` if it is a :class:`numpy.random.Generator`, else a TypeError naming ``name``."""
    return check_instance(name, rng, np.random.Generator, "a numpy.random.Generator")


def check_bool(name: str, value) -> bool:
    """``value`` as a Python bool if it is one (or a numpy bool), else a TypeError naming
    ``name`` (integers such as 0 and 1 are refused)."""
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)
