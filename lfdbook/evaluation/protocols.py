"""Evaluation protocols shared by the chapters (thesis Section 4.4.3).

* :func:`via_point_tests` builds the Table 4.1 conditioning sets: an intermediate point where two
  modes come close, plus the end point, both read off a training demonstration.
* :func:`evaluate_via_point_tests` conditions a model on each set, generates the whole
  trajectory and scores it against the training demonstration nearest to the conditioning
  points, with the thesis' metric (mean absolute deviation, "MSE" in its tables) and a true MSE.
* :func:`routing_accuracy` checks that a CNEP sends each mode to its own expert.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.validation import check_positive_float, check_positive_int

__all__ = [
    "ViaPointTest", "close_mode_steps", "evaluate_via_point_tests", "nearest_demo",
    "routing_accuracy", "via_point_tests",
]


@dataclass(frozen=True)
class ViaPointTest:
    """One conditioning set: times ``obs_t`` (P,) and values ``obs_y`` (P, d_y) of ``demo``."""

    demo: int
    obs_t: np.ndarray
    obs_y: np.ndarray


def close_mode_steps(mode_means: np.ndarray, t: np.ndarray, threshold: float = 0.2,
                     margin: float = 0.05) -> np.ndarray:
    """Steps where some pair of mode means is closer than ``threshold`` (away from the ends)."""
    means = np.asarray(mode_means, float)
    if means.ndim == 2:
        means = means[:, :, None]
    if len(means) < 2:
        raise ValueError("mode_means needs at least two modes")
    gaps = np.full(means.shape[1], np.inf)
    for a in range(len(means)):
        for b in range(a + 1, len(means)):
            gaps = np.minimum(gaps, np.linalg.norm(means[a] - means[b], axis=-1))
    t = np.asarray(t, float)
    steps = np.flatnonzero((gaps < threshold) & (t > margin) & (t < 1 - margin))
    if len(steps) == 0:
        raise ValueError(f"no modes come closer than {threshold}: raise the threshold")
    return steps


def via_point_tests(demos: Demonstrations, mode_means: np.ndarray, n_tests: int = 50, *,
                    rng: np.random.Generator, threshold: float = 0.2) -> list[ViaPointTest]:
    """``n_tests`` seeded conditioning sets (intermediate close-mode point + end point)."""
    n_tests = check_positive_int("n_tests", n_tests)
    check_positive_float("threshold", threshold)
    steps = close_mode_steps(mode_means, demos.t, threshold)
    tests = []
    for _ in range(n_tests):
        i = int(rng.integers(demos.n_demos))
        k = int(rng.choice(steps))
        idx = np.array([k, demos.n_steps - 1])
        tests.append(ViaPointTest(i, demos.t[idx], demos.Y[i, idx]))
    return tests


def nearest_demo(demos: Demonstrations, obs_t: np.ndarray, obs_y: np.ndarray) -> int:
    """The demonstration closest (summed squared distance) to the conditioning points."""
    idx = np.abs(demos.t[None, :] - np.asarray(obs_t)[:, None]).argmin(axis=1)
    d = ((demos.Y[:, idx] - np.asarray(obs_y)[None]) ** 2).sum(axis=(1, 2))
    return int(np.argmin(d))


def evaluate_via_point_tests(
    predict: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    demos: Demonstrations,
    tests: list[ViaPointTest],
) -> dict[str, np.ndarray]:
    """Score ``predict(obs_t, obs_y, query_t) -> (T, d_y)`` on each test.

    Returns per-test arrays: ``mad`` (mean absolute deviation from the nearest training
    demonstration, the thesis' Table 4.1 number), ``mse`` (mean squared error to it) and
    ``nearest`` (its index).
    """
    mad, mse, nearest = [], [], []
    for test in tests:
        pred = np.asarray(predict(test.obs_t, test.obs_y, demos.t), float).reshape(
            demos.n_steps, demos.d_y)
        if not np.all(np.isfinite(pred)):
            raise ValueError("the model predicted NaN or infinite values")
        j = nearest_demo(demos, test.obs_t, test.obs_y)
        err = pred - demos.Y[j]
        mad.append(np.abs(err).mean())
        mse.append((err**2).mean())
        nearest.append(j)
    return {"mad": np.array(mad), "mse": np.array(mse), "nearest": np.array(nearest)}


def routing_accuracy(model, demos: Demonstrations, *, n_obs: int = 3,
                     rng: np.random.Generator) -> tuple[float, np.ndarray]:
    """How often a CNEP's argmax expert identifies the mode, given ``n_obs`` random points.

    Each expert is mapped to the label it most often receives (several experts may share a mode
    when K exceeds the number of modes).  Returns the accuracy and the (n_demos,) chosen experts.
    """
    if demos.labels is None:
        raise ValueError("routing_accuracy needs labelled demonstrations")
    n_obs = check_positive_int("n_obs", n_obs)
    idx = np.stack([np.sort(rng.choice(demos.n_steps, n_obs, replace=False))
                    for _ in range(demos.n_demos)])
    rows = np.arange(demos.n_demos)[:, None]
    ctx = None if demos.context is None else demos.context
    pred = model.predict(demos.t[idx], demos.Y[rows, idx], demos.t[idx[:, :1]], context=ctx)
    experts = np.asarray(pred.expert)
    correct = 0
    for k in np.unique(experts):
        labels = demos.labels[experts == k]
        correct += np.bincount(labels).max()
    return correct / demos.n_demos, experts
