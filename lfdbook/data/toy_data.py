"""Seeded 1-D demonstration generators for the tour (Chapter 0).

Arrays follow the house convention: times ``t`` of shape ``(n_steps,)`` in [0, 1] and
demonstrations ``Y`` of shape ``(n_demos, n_steps, d_y)``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["lift_demonstrations", "sine_demonstrations"]


def _check_count(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {value}")
    return int(value)


def _check_generator_args(n_demos, n_steps, rng, noise_std) -> tuple[int, int]:
    n_demos = _check_count("n_demos", n_demos, 1)
    n_steps = _check_count("n_steps", n_steps, 2)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if not np.isfinite(noise_std) or noise_std < 0:
        raise ValueError(f"noise_std must be a non-negative number, got {noise_std!r}")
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
