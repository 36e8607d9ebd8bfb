"""Synthetic demonstration sets with documented formulas (thesis Sections 4.4.1-4.4.3).

Every set is one-dimensional, ``y(t)`` over ``t`` evenly spaced in [0, 1], and labelled by its
mode.  Each ``*_mode_means(t)`` function returns the noise-free modes, shape (n_modes, len(t)).

* :func:`bimodal_sinusoids` (Table 4.1 "bimodal", and the core chapter):
  ``y = A_k sin(2 pi f_k t + phi_k) + c`` with ``(A, f, phi)`` = (1.5, 1, 0) and (1, 2.5, pi/2).
* :func:`unimodal_promp_toy` (Table 4.1 "unimodal"): the classic ProMP toy,
  ``y = -(A + 0.02 eps) . [sin 5x, x**2, x, 1]`` with ``A = (0.2, 0.2, 0.01, -0.05)`` and
  ``x = 0.99 t`` (the toy's ``x`` runs over [0, 1) in 100 steps).
* :func:`multimodal_sinusoids` (Table 4.1 "multimodal", Table 4.3): mode ``k`` has
  ``1 + k/2`` cycles and is shifted to end at its own value ``e_k``,
  ``y = sin(2 pi f_k (t - 1) + arcsin e_k) + c``, for 1 to 6 modes.
* :func:`intersecting_trajectories` (Figure 4.6): two ramps ``+-(2t - 1)`` and two waves
  ``+-0.6 cos 2 pi t`` that cross each other at several interior points.
* :func:`two_demo_bimodal` (Figure 4.5): one demonstration above and one below an obstacle,
  ``+-(0.25 (1 - t) + sin pi t)``.

``c`` is one constant offset per trajectory, ``offset_std * N(0, 1)``.  Generators take a
``numpy.random.Generator`` and draw from it once, in the order their docstrings state.  The
author's exact sets were never seeded or published, so these are the book's own, with the
thesis' formulas where known and sizes everywhere.
"""

from __future__ import annotations

import numpy as np

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.validation import as_array, check_generator, check_positive_float, check_positive_int

__all__ = [
    "MULTIMODAL_MODES", "PROMP_TOY_WEIGHTS", "bimodal_mode_means", "bimodal_sinusoids",
    "intersecting_mode_means", "intersecting_trajectories", "multimodal_mode_means",
    "multimodal_sinusoids", "two_demo_bimodal", "two_demo_bimodal_mode_means", "unimodal_promp_toy",
    "unimodal_promp_toy_mode_means",
]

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
    check_generator("rng", rng)
    t = np.linspace(0.0, 1.0, n_steps)
    labels = np.tile([0, 1], n_per_mode)
    means = bimodal_mode_means(t)
    y = means[labels] + offset_std * rng.standard_normal((len(labels), 1))
    return Demonstrations(y[:, :, None], t, labels=labels)


# -- shared pieces ------------------------------------------------------------------------------
def _times(name: str, t) -> np.ndarray:
    """Evaluation times for a ``*_mode_means`` function: a non-empty finite 1-D array."""
    return as_array(name, t, ndim=1)


def _check_n_modes(n_modes, supported: int) -> int:
    n_modes = check_positive_int("n_modes", n_modes)
    if n_modes > supported:
        raise ValueError(f"n_modes must be at most {supported} (the modes this family defines), "
                         f"got {n_modes}")
    return n_modes


# -- unimodal: the classic ProMP toy ------------------------------------------------------------
#: Mean weights ``A`` of the ProMP toy's features ``[sin 5x, x**2, x, 1]``.
PROMP_TOY_WEIGHTS = (0.2, 0.2, 0.01, -0.05)

#: The toy's x runs over [0, 1) in its thesis 100 steps: x = i / 100, so the last x is 0.99.
PROMP_TOY_X_END = 0.99


def _promp_toy_features(t: np.ndarray) -> np.ndarray:
    """Features ``[sin 5x, x**2, x, 1]`` at ``x = 0.99 t``: shape (len(t), 4)."""
    x = PROMP_TOY_X_END * t
    return np.stack([np.sin(5 * x), x**2, x, np.ones_like(x)], axis=-1)


def unimodal_promp_toy_mode_means(t) -> np.ndarray:
    """The toy's noise-free trajectory ``-A . phi(0.99 t)`` at times ``t``: shape (1, len(t))."""
    t = _times("t", t)
    return -(_promp_toy_features(t) @ np.asarray(PROMP_TOY_WEIGHTS))[None]


def unimodal_promp_toy(n: int = 30, n_steps: int = 100, *, rng: np.random.Generator,
                       weight_std: float = 0.02) -> Demonstrations:
    """The classic ProMP toy: one mode, random weights on four fixed features (Section 4.4.3).

    Trajectory ``i`` is

    .. math:: y_i(x) = -(A + \\sigma_w \\varepsilon_i)^\\top [\\sin 5x,\\ x^2,\\ x,\\ 1],
              \\qquad \\varepsilon_i \\sim \\mathcal N(0, I_4),

    with ``A`` = :data:`PROMP_TOY_WEIGHTS` = (0.2, 0.2, 0.01, -0.05) and ``sigma_w = 0.02``.
    The toy samples ``x = 0, 1/100, ..., 99/100`` (``[0, 1)`` in 100 steps); the book stores the
    normalised time ``t = x / 0.99`` (evenly spaced over [0, 1]), so ``y`` is evaluated at
    ``x = 0.99 t`` for any ``n_steps``.  Labels are all 0.

    Parameters
    ----------
    n, n_steps
        Trajectories and time steps; the thesis used 30 (24 training, 6 validation) of 100.
    rng
        Draws ``epsilon`` once, as one ``(n, 4)`` standard-normal array.
    weight_std
        ``sigma_w``; 0 gives ``n`` copies of :func:`unimodal_promp_toy_mode_means`.
    """
    n = check_positive_int("n", n)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    weight_std = check_positive_float("weight_std", weight_std, allow_zero=True)
    check_generator("rng", rng)
    t = np.linspace(0.0, 1.0, n_steps)
    weights = np.asarray(PROMP_TOY_WEIGHTS) + weight_std * rng.standard_normal((n, 4))
    y = -weights @ _promp_toy_features(t).T
    return Demonstrations(y[:, :, None], t, labels=np.zeros(n, dtype=int))


# -- multimodal: shifted sinusoids of increasing frequency --------------------------------------
#: (cycles over [0, 1], end value) of the multimodal modes, in the order they are added.
MULTIMODAL_MODES = ((1.0, 0.9), (1.5, 0.3), (2.0, -0.9), (2.5, -0.3), (3.0, 0.6), (3.5, 0.0))


def multimodal_mode_means(t, n_modes: int = 4) -> np.ndarray:
    """The first ``n_modes`` noise-free multimodal modes at times ``t``: (n_modes, len(t))."""
    n_modes = _check_n_modes(n_modes, len(MULTIMODAL_MODES))
    t = _times("t", t)
    cycles, ends = np.asarray(MULTIMODAL_MODES[:n_modes]).T
    return np.sin(2 * np.pi * cycles[:, None] * (t - 1) + np.arcsin(ends)[:, None])


def multimodal_sinusoids(n_modes: int = 4, n_per_mode: int = 32, n_steps: int = 200, *,
                         rng: np.random.Generator, offset_std: float = 0.05) -> Demonstrations:
    """Sinusoids of increasing frequency, each shifted in time to its own end value.

    Mode ``k`` (``k = 0 .. n_modes - 1``) has ``f_k = 1 + k/2`` cycles over [0, 1] and is the
    unit sine shifted so that it rises through its end value ``e_k`` at ``t = 1``:

    .. math:: y_k(t) = \\sin\\big(2\\pi f_k (t - 1) + \\arcsin e_k\\big) + c,

    with ``e = (0.9, 0.3, -0.9, -0.3, 0.6, 0)`` (:data:`MULTIMODAL_MODES`) and ``c`` one constant
    offset per trajectory, ``c ~ offset_std * N(0, 1)``.  The end values are at least 0.3 apart
    (so the end point of a via-point test tells the modes apart), and so are the start values
    ``y_k(0) = (-1)^{2 f_k} e_k``; every pair of modes crosses in the interior, which is where
    the Table 4.1 intermediate points go.  The 2-, 4- and 6-mode sets of Table 4.3 are the first
    modes of the same family.  Labels alternate ``0, 1, ..., n_modes - 1, 0, 1, ...``.

    The author's generator accumulated the time shift across modes by an in-place update; this
    family is defined per mode instead, so adding modes never changes the earlier ones.

    Parameters
    ----------
    n_modes
        1 to 6; the thesis' multimodal set has 4 (32 per mode).
    n_per_mode, n_steps
        Trajectories per mode and time steps (evenly spaced over [0, 1]).
    rng
        Draws the offsets once, as one ``(n_modes * n_per_mode, 1)`` standard-normal array.
    offset_std
        Standard deviation of the per-trajectory offset ``c``.
    """
    n_modes = _check_n_modes(n_modes, len(MULTIMODAL_MODES))
    n_per_mode = check_positive_int("n_per_mode", n_per_mode)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    offset_std = check_positive_float("offset_std", offset_std, allow_zero=True)
    check_generator("rng", rng)
    t = np.linspace(0.0, 1.0, n_steps)
    labels = np.tile(np.arange(n_modes), n_per_mode)
    y = (multimodal_mode_means(t, n_modes)[labels]
         + offset_std * rng.standard_normal((len(labels), 1)))
    return Demonstrations(y[:, :, None], t, labels=labels)


# -- Figure 4.6: four intersecting trajectories -------------------------------------------------
def intersecting_mode_means(t) -> np.ndarray:
    """The four intersecting trajectories at times ``t``: shape (4, len(t)).

    ``2t - 1``, ``1 - 2t``, ``0.6 cos 2 pi t`` and ``-0.6 cos 2 pi t``.
    """
    t = _times("t", t)
    ramp = 2 * t - 1
    wave = 0.6 * np.cos(2 * np.pi * t)
    return np.stack([ramp, -ramp, wave, -wave])


def intersecting_trajectories(n_per_mode: int = 1, n_steps: int = 200, *,
                              rng: np.random.Generator,
                              offset_std: float = 0.0) -> Demonstrations:
    """Four trajectories that cross one another at several points (thesis Section 4.4.2).

    A rising and a falling ramp, ``y_0 = 2t - 1`` and ``y_1 = 1 - 2t``, and a wave and its
    mirror image, ``y_2 = 0.6 cos 2 pi t`` and ``y_3 = -y_2`` (:func:`intersecting_mode_means`),
    plus a per-trajectory offset ``c ~ offset_std * N(0, 1)``.  Every pair crosses once or twice
    in the interior: the ramps at t = 0.5, the waves at t = 0.25 and 0.75, each ramp with each
    wave once, at t ~ 0.34 or t ~ 0.66.  Starts (-1, 1, 0.6, -0.6) and ends (1, -1, 0.6, -0.6)
    are distinct, so a point near the start or end is unique to one trajectory and a point near
    a crossing is not (the two situations of Figure 4.6(b)).  Labels alternate 0, 1, 2, 3.

    Parameters
    ----------
    n_per_mode
        Trajectories per shape; the figure's data set is the four shapes once each.
    n_steps
        Time steps, evenly spaced over [0, 1].
    rng
        Draws the offsets once, as one ``(4 * n_per_mode, 1)`` standard-normal array.
    offset_std
        Standard deviation of the offset; 0 (the default) gives the exact shapes.
    """
    n_per_mode = check_positive_int("n_per_mode", n_per_mode)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    offset_std = check_positive_float("offset_std", offset_std, allow_zero=True)
    check_generator("rng", rng)
    t = np.linspace(0.0, 1.0, n_steps)
    labels = np.tile(np.arange(4), n_per_mode)
    y = intersecting_mode_means(t)[labels] + offset_std * rng.standard_normal((len(labels), 1))
    return Demonstrations(y[:, :, None], t, labels=labels)


# -- Figure 4.5: two demonstrations, one above and one below ------------------------------------
#: Start offset and bump height of the two-demonstration set.
TWO_DEMO_START, TWO_DEMO_HEIGHT = 0.25, 1.0


def two_demo_bimodal_mode_means(t) -> np.ndarray:
    """The two demonstrations ``+-(0.25 (1 - t) + sin pi t)`` at times ``t``: (2, len(t))."""
    t = _times("t", t)
    above = TWO_DEMO_START * (1 - t) + TWO_DEMO_HEIGHT * np.sin(np.pi * t)
    return np.stack([above, -above])


def two_demo_bimodal(n_steps: int = 200) -> Demonstrations:
    """One demonstration per mode, passing above or below an obstacle (thesis Section 4.4.1).

    ``y_0(t) = 0.25 (1 - t) + sin(pi t)`` goes over the middle and ``y_1 = -y_0`` under it; both
    end at 0, and they start at +-0.25, so the point midway between the two starts, ``(0, 0)``,
    belongs to neither (the "novel starting point" of Figure 4.5, and of the obstacle-avoidance
    task of Section 4.4.5.1).  Their average is ``y = 0`` everywhere: the line through the
    obstacle that a single-Gaussian model predicts there.  No noise, so no generator.
    Labels are ``[0, 1]``.
    """
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    t = np.linspace(0.0, 1.0, n_steps)
    return Demonstrations(two_demo_bimodal_mode_means(t)[:, :, None], t, labels=np.arange(2))
