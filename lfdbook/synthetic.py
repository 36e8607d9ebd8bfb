"""Synthetic demonstration sets with documented formulas (thesis Section 4.4.3).

Chapter 4 extends this module with the unimodal, multimodal and intersecting families; the core
chapter uses the bimodal set.
"""

from __future__ import annotations

import numpy as np

from lfdbook.checks import check_positive_float, check_positive_int
from lfdbook.demos import Demonstrations

#: (amplitude, cycles over [0, 1], phase) of the two bimodal modes.
BIMODAL_MODES = ((1.5, 1.0, 0.0), (1.0, 2.5, np.pi / 2))


def bimodal_mode_means(t) -> np.ndarray:
    """The two noise-free mode functions at times ``t``: shape (2, len(t))."""
    t = np.asarray(t, float)
    return np.stack([a * np.sin(2 * np.pi * f * t + p) for a, f, p in BIMODAL_MODES])


def bimodal_sinusoids(n_per_mode: int = 80, n_steps: int = 200, *,
                      rng: np.random.Generator, offset_std: float = 0.05) -> Demonstrations:
    """Two sinusoid modes, ``y = A_k sin(2 pi f_k t + phi_k) + c``, alternating k.

    ``(A, f, phi)`` are ``(1.5, 1, 0)`` and ``(1, 2.5, pi/2)`` (:data:`BIMODAL_MODES`); ``c`` is
    one constant offset per trajectory, ``c ~ offset_std * N(0, 1)``.  ``t`` is evenly spaced
    over [0, 1] in ``n_steps`` steps; labels give the mode.  The thesis used 160 trajectories
    (128 training, 32 validation) of 200 steps.
    """
    n_per_mode = check_positive_int("n_per_mode", n_per_mode)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    offset_std = check_positive_float("offset_std", offset_std, allow_zero=True)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    t = np.linspace(0.0, 1.0, n_steps)
    labels = np.tile([0, 1], n_per_mode)
    means = bimodal_mode_means(t)
    y = means[labels] + offset_std * rng.standard_normal((len(labels), 1))
    return Demonstrations(y[:, :, None], t, labels=labels)
