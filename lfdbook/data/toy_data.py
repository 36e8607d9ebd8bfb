"""Seeded 1-D demonstration generators for the tour (Chapter 0).

Arrays follow the house convention: times ``t`` of shape ``(n_steps,)`` in [0, 1] and
demonstrations ``Y`` of shape ``(n_demos, n_steps, d_y)``.
"""

from __future__ import annotations

import numpy as np

from lfdbook.validation import check_generator, check_positive_float, check_positive_int

__all__ = ["lift_demonstrations", "sine_demonstrations"]


def _check_generator_args(n_demos, n_steps, rng, noise_std) -> tuple[int, int]:
    """The arguments both generators share (the checks live in :mod:`lfdbook.validation`)."""
    n_demos = check_positive_int("n_demos", n_demos, 1)
    n_steps = check_positive_int("n_steps", n_steps, 2)
    check_generator("rng", rng)
    check_positive_float("noise_std", noise_std, allow_zero=True)
    return n_demos, n_steps


def lift_demonstrations(n_demos: int, n_steps: int, rng: np.random.Generator,
                        noise_std: float = 0.002):
    """Heights of a gripper that lifts over something on its way: one smooth bump per demo.

    Demonstration ``i`` is

    .. math::

        y_i(t) = h^0_i + (h^1_i - h^0_i)\\,t + A_i \\sin(\\pi t)
                 + \\sigma\\,\\varepsilon_{i,t}

    with start height :math:`h^0_i \\sim U(0.33, 0.37)`, end height
    :math:`h^1_i \\sim U(0.38, 0.42)`, bump amplitude :math:`A_i \\sim U(0.10, 0.25)` (metres) and
    white noise :math:`\\varepsilon \\sim N(0, 1)` scaled by ``noise_std``.

    Returns
    -------
    t : ndarray (n_steps,)
        Times in [0, 1].
    Y : ndarray (n_demos, n_steps, 1)
        Heights in metres.
    """
    n_demos, n_steps = _check_generator_args(n_demos, n_steps, rng, noise_std)
    t = np.linspace(0.0, 1.0, n_steps)
    h0 = rng.uniform(0.33, 0.37, size=(n_demos, 1))
    h1 = rng.uniform(0.38, 0.42, size=(n_demos, 1))
    amp = rng.uniform(0.10, 0.25, size=(n_demos, 1))
    y = h0 + (h1 - h0) * t + amp * np.sin(np.pi * t)
    y = y + noise_std * rng.standard_normal(y.shape)
    return t, y[:, :, None]


def sine_demonstrations(n_demos: int, n_steps: int, rng: np.random.Generator,
                        noise_std: float = 0.01):
    """One period of a sine with a random amplitude and phase per demonstration.

    .. math:: y_i(t) = a_i \\sin(2\\pi t + \\varphi_i) + \\sigma\\,\\varepsilon_{i,t}

    with :math:`a_i \\sim U(0.5, 1.5)`, :math:`\\varphi_i \\sim U(0, \\pi)` and white noise of
    std ``noise_std``.  One observed point cannot tell amplitude from phase, two or three can:
    the set shows how a CNP's uncertainty shrinks as its context grows (Chapter 2).

    Returns ``t (n_steps,)`` and ``Y (n_demos, n_steps, 1)``.
    """
    n_demos, n_steps = _check_generator_args(n_demos, n_steps, rng, noise_std)
    t = np.linspace(0.0, 1.0, n_steps)
    amp = rng.uniform(0.5, 1.5, size=(n_demos, 1))
    phase = rng.uniform(0.0, np.pi, size=(n_demos, 1))
    y = amp * np.sin(2 * np.pi * t + phase) + noise_std * rng.standard_normal((n_demos, n_steps))
    return t, y[:, :, None]
