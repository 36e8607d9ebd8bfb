"""Seeding: the same seed gives the same numbers on the same machine."""

from __future__ import annotations

import importlib.util
import os
import random

import numpy as np

__all__ = ["check_seed", "seed_everything"]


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
