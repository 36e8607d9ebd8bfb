"""Seeding: the same seed gives the same numbers on the same machine."""

from __future__ import annotations

import importlib.util
import os
import random

import numpy as np

__all__ = ["check_seed", "seed_everything", "shifted_seeds"]


def shifted_seeds(seeds, base: int) -> tuple[int, ...]:
    """The training seeds of a profile for a notebook whose ``SEED`` is ``base``: each of
    ``seeds`` (offsets from 0) plus ``base``, so that ``SEED = 0`` keeps the profile's own seeds
    and another ``SEED`` trains on seeds no other ``SEED`` uses first.

    >>> shifted_seeds((0, 1, 2), 1)
    (1, 2, 3)
    """
    base = check_seed(base)
    if isinstance(seeds, str | bytes) or not hasattr(seeds, "__iter__"):
        raise TypeError(f"seeds must be a sequence of integers, got {seeds!r}")
    return tuple(check_seed(base + check_seed(s)) for s in seeds)


def check_seed(seed: object) -> int:
    """Validate ``seed``: a non-negative integer below 2**32 (what NumPy and PyTorch accept)."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise TypeError(f"seed must be an integer, got {type(seed).__name__} {seed!r}")
    seed = int(seed)
    if not 0 <= seed < 2**32:
        raise ValueError(f"seed must lie in [0, 2**32), got {seed}")
    return seed


def seed_everything(seed: int, *, deterministic_torch: bool = True) -> np.random.Generator:
    """Seed Python's ``random``, NumPy's global state and PyTorch (if installed).

    Parameters
    ----------
    seed
        A non-negative integer below 2**32.
    deterministic_torch
        Ask PyTorch for deterministic kernels (a no-op cost on the CPU for the models here).

    Returns
    -------
    numpy.random.Generator
        A fresh generator seeded with ``seed``; prefer passing it around over the global state.
    """
    seed = check_seed(seed)
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 - third-party code still reads the legacy global state
    os.environ["PYTHONHASHSEED"] = str(seed)  # inherited by subprocesses started from here
    if importlib.util.find_spec("torch") is not None:
        import torch

        torch.manual_seed(seed)
        if deterministic_torch:
            torch.use_deterministic_algorithms(True, warn_only=True)
    return np.random.default_rng(seed)
