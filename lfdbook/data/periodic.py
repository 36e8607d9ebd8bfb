"""Periodic demonstration sets and the conditioning test of Table 5.1 (thesis Section 5.3.1).

Both synthetic sets of Section 5.3.1 are one shape repeated a random number of times:

    y_i(t_k) = A * s(c_i * t_k + phi_i) + noise_std * eps_ik,     t_k = k / (n_steps - 1),

where ``s`` is a *cycle shape* with period 1 in its argument (the phase, counted in cycles),
``c_i`` is the number of cycles of trajectory ``i`` (an integer drawn uniformly from
``1 .. max_cycles``), ``phi_i`` a phase offset drawn uniformly from [0, 1) (one cycle), ``eps``
independent standard normal noise at every step, and ``A = 0.98``.

* Simple set (Section 5.3.1.1): ``s(u) = sin(2 pi u)``, ``noise_std = 0.02``.
* Complex set (Section 5.3.1.2): the fixed sum ``f(x) = 0.6 sin x + 0.3 sin 2.5x + 0.1 sin 5x``.
  Its terms have angular frequencies 1, 2.5 and 5, so ``f`` first repeats after ``x = 4 pi``
  (the least common multiple of the periods ``2 pi``, ``0.8 pi`` and ``0.4 pi``).  One cycle is
  that whole period mapped onto the phase interval [0, 1):
  ``s(u) = f(4 pi u) = 0.6 sin(4 pi u) + 0.3 sin(10 pi u) + 0.1 sin(20 pi u)``,
  ``noise_std = 0.01``.  Within one cycle the three terms oscillate 2, 5 and 10 times, so the
  strongest spectral line of a trajectory with ``c`` cycles sits at ``2 c`` oscillations per
  trajectory, not at ``c``.

The frequency context is ``g = c / max_cycles`` (``c / 5`` with the default), one value per
trajectory (``context`` of shape ``(n, 1)``); ``labels`` hold ``c``.

The test protocol (Section 5.3.1.3, "MSE ... over 1000 tests"): each test picks a held-out
trajectory and a random set of its time steps as observations; a model conditioned on those
points (and on ``g``) predicts the whole trajectory.  :func:`score_periodic_tests` reports the
mean squared error over every step (the number of Table 5.1) and, more tellingly, over the steps
that were not observed.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.validation import check_generator, check_positive_float, check_positive_int

__all__ = [
    "PeriodicScores", "PeriodicTests", "complex_cycle", "complex_periodic_set", "periodic_tests",
    "score_periodic_tests", "simple_cycle", "simple_periodic_set",
]

#: Amplitude ``A`` of both sets.
PERIODIC_AMPLITUDE = 0.98

#: ``(amplitude, angular frequency)`` of the three terms of the complex sum ``f(x)``.
COMPLEX_TERMS = ((0.6, 1.0), (0.3, 2.5), (0.1, 5.0))

#: The period of ``f(x)`` in ``x``: one cycle of the complex set.
COMPLEX_PERIOD = 4 * np.pi


def simple_cycle(u) -> np.ndarray:
    """Cycle shape of the simple set, ``s(u) = sin(2 pi u)`` (period 1 in the phase ``u``)."""
    return np.sin(2 * np.pi * np.asarray(u, float))


def complex_cycle(u) -> np.ndarray:
    """Cycle shape of the complex set, ``s(u) = f(4 pi u)`` (see the module docstring)."""
    x = COMPLEX_PERIOD * np.asarray(u, float)
    return sum(a * np.sin(w * x) for a, w in COMPLEX_TERMS)


def _periodic_set(shape: Callable, n, n_steps, rng, noise_std, max_cycles,
                  amplitude) -> Demonstrations:
    n = check_positive_int("n", n)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    rng = check_generator("rng", rng)
    noise_std = check_positive_float("noise_std", noise_std, allow_zero=True)
    max_cycles = check_positive_int("max_cycles", max_cycles)
    amplitude = check_positive_float("amplitude", amplitude)
    t = np.linspace(0.0, 1.0, n_steps)
    # The documented draw order: cycles, then phases, then noise.
    cycles = rng.integers(1, max_cycles + 1, size=n)
    phases = rng.random(n)
    noise = rng.standard_normal((n, n_steps))
    y = amplitude * shape(cycles[:, None] * t[None, :] + phases[:, None]) + noise_std * noise
    context = (cycles / max_cycles)[:, None]
    return Demonstrations(y[:, :, None], t, context=context, labels=cycles)


def simple_periodic_set(n: int = 200, n_steps: int = 1200, *, rng: np.random.Generator,
                        noise_std: float = 0.02, max_cycles: int = 5,
                        amplitude: float = PERIODIC_AMPLITUDE) -> Demonstrations:
    """The simple sinusoid set of thesis Section 5.3.1.1.

    ``y_i(t) = amplitude * sin(2 pi (c_i t + phi_i)) + noise_std * eps``, with ``t`` evenly
    spaced over [0, 1] in ``n_steps`` steps, ``c_i`` uniform on ``1 .. max_cycles`` and
    ``phi_i`` uniform on [0, 1).  The thesis used 200 trajectories of 1200 steps (180 for
    training, 20 for testing).

    Parameters
    ----------
    n, n_steps
        Number of trajectories and of time steps.
    rng
        The generator; it is drawn from in this order: ``rng.integers`` for the ``n`` cycle
        counts, ``rng.random`` for the ``n`` phases, ``rng.standard_normal((n, n_steps))`` for
        the noise.
    noise_std
        Standard deviation of the per-step Gaussian noise (0 gives the noise-free curves).
    max_cycles
        Largest number of cycles.
    amplitude
        ``A`` of the module docstring.

    Returns
    -------
    Demonstrations
        ``Y`` of shape ``(n, n_steps, 1)``, ``context = c / max_cycles`` of shape ``(n, 1)``,
        ``labels = c``.
    """
    return _periodic_set(simple_cycle, n, n_steps, rng, noise_std, max_cycles, amplitude)


def complex_periodic_set(n: int = 200, n_steps: int = 1200, *, rng: np.random.Generator,
                         noise_std: float = 0.01, max_cycles: int = 5,
                         amplitude: float = PERIODIC_AMPLITUDE) -> Demonstrations:
    """The complex set of thesis Section 5.3.1.2: the sum of three sines, repeated.

    ``y_i(t) = amplitude * s(c_i t + phi_i) + noise_std * eps`` with the cycle shape
    ``s(u) = 0.6 sin(4 pi u) + 0.3 sin(10 pi u) + 0.1 sin(20 pi u)`` (:func:`complex_cycle`:
    one full period of ``0.6 sin x + 0.3 sin 2.5x + 0.1 sin 5x`` per cycle).  Everything else,
    including the order of the random draws, is as in :func:`simple_periodic_set`.
    """
    return _periodic_set(complex_cycle, n, n_steps, rng, noise_std, max_cycles, amplitude)


# -- the conditioning test -------------------------------------------------------------------

@dataclass(frozen=True)
class PeriodicTests:
    """A fixed list of conditioning tests on one :class:`Demonstrations` set.

    Attributes
    ----------
    traj
        ``(n_tests,)`` index of the trajectory each test uses.
    obs
        One sorted array of distinct observed step indices per test.
    n_demos, n_steps
        Size of the set the tests were drawn for (checked when scoring).
    """

    traj: np.ndarray
    obs: tuple[np.ndarray, ...]
    n_demos: int
    n_steps: int

    def __len__(self) -> int:
        return len(self.traj)

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:
        return ((int(i), o) for i, o in zip(self.traj, self.obs, strict=True))

    @property
    def n_obs(self) -> np.ndarray:
        """Number of observed points of every test."""
        return np.array([len(o) for o in self.obs])


def periodic_tests(demos: Demonstrations, n_tests: int = 1000, *, rng: np.random.Generator,
                   min_obs: int = 1, max_obs: int = 100) -> PeriodicTests:
    """Draw ``n_tests`` seeded conditioning tests on (held-out) ``demos`` (Section 5.3.1.3).

    * Trajectory: the tests cycle through all trajectories in a random order, so each is used
      ``n_tests // n_demos`` or one more times (``rng.permutation`` of the repeated indices).
    * Number of observations: uniform on the integers ``min_obs .. max_obs`` (both included),
      independently per test (``rng.integers``); the defaults 1 .. 100 are the range the
      thesis' models were trained and tested with.
    * Observed steps: that many distinct steps drawn uniformly without replacement from all
      ``n_steps`` steps (``rng.choice``), sorted.

    Raises
    ------
    ValueError
        If ``max_obs < min_obs`` or ``max_obs`` leaves no step unobserved.
    """
    if not isinstance(demos, Demonstrations):
        raise TypeError(f"demos must be a Demonstrations, got {type(demos).__name__}")
    n_tests = check_positive_int("n_tests", n_tests)
    rng = check_generator("rng", rng)
    min_obs = check_positive_int("min_obs", min_obs)
    max_obs = check_positive_int("max_obs", max_obs)
    if max_obs < min_obs:
        raise ValueError(f"max_obs ({max_obs}) must be at least min_obs ({min_obs})")
    if max_obs >= demos.n_steps:
        raise ValueError(f"max_obs must be below n_steps ({demos.n_steps}) so that some steps "
                         f"stay unobserved, got {max_obs}")
    traj = rng.permutation(np.resize(np.arange(demos.n_demos), n_tests))
    counts = rng.integers(min_obs, max_obs + 1, size=n_tests)
    obs = tuple(np.sort(rng.choice(demos.n_steps, size=int(m), replace=False)) for m in counts)
    return PeriodicTests(traj, obs, demos.n_demos, demos.n_steps)


class PeriodicScores(NamedTuple):
    """Per-test mean squared errors (averaged over steps and output dimensions)."""

    #: Over the steps that were not observed.
    unobserved: np.ndarray
    #: Over every step of the trajectory (the number of thesis Table 5.1).
    full: np.ndarray


def score_periodic_tests(predict: Callable, demos: Demonstrations,
                         tests: PeriodicTests) -> PeriodicScores:
    """Run every test through ``predict`` and score it against the stored trajectory.

    Parameters
    ----------
    predict
        ``predict(obs_t, obs_y, query_t, context) -> (len(query_t), d_y)``: observed times
        ``(n,)`` and values ``(n, d_y)``, the query times (all of ``demos.t``) and the
        trajectory's context (``demos.context[i]``, or ``None`` without context).
    demos
        The set the tests were drawn for.
    tests
        From :func:`periodic_tests`.

    Returns
    -------
    PeriodicScores
        ``unobserved`` and ``full`` MSE, one value per test.  Targets are the stored (noisy)
        trajectories, as in the thesis.
    """
    if not callable(predict):
        raise TypeError(f"predict must be callable, got {type(predict).__name__}")
    if not isinstance(demos, Demonstrations):
        raise TypeError(f"demos must be a Demonstrations, got {type(demos).__name__}")
    if not isinstance(tests, PeriodicTests):
        raise TypeError(f"tests must be a PeriodicTests, got {type(tests).__name__}")
    if (tests.n_demos, tests.n_steps) != (demos.n_demos, demos.n_steps):
        raise ValueError(f"tests were drawn for {tests.n_demos} trajectories of {tests.n_steps} "
                         f"steps, but demos has {demos.n_demos} of {demos.n_steps}")
    want = (demos.n_steps, demos.d_y)
    unobserved = np.empty(len(tests))
    full = np.empty(len(tests))
    for k, (i, obs) in enumerate(tests):
        y = demos.Y[i]
        context = None if demos.context is None else demos.context[i]
        pred = np.asarray(predict(demos.t[obs], y[obs], demos.t, context), float)
        if pred.shape != want:
            raise ValueError(f"predict must return shape {want}, got {pred.shape} (test {k})")
        if not np.all(np.isfinite(pred)):
            raise ValueError(f"predict returned NaN or infinite values (test {k})")
        sq = ((pred - y) ** 2).mean(axis=1)
        full[k] = sq.mean()
        mask = np.ones(demos.n_steps, bool)
        mask[obs] = False
        unobserved[k] = sq[mask].mean()
    return PeriodicScores(unobserved, full)

