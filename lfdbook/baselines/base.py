"""What every via-point baseline shares: argument checks and the choice of a size on validation.

A baseline has ``fit(demos) -> self`` and ``predict(obs_t, obs_y, query_t[, context])``, the mean
trajectory given the observed points (times normalised to [0, 1]).  :class:`ViaPointModel` holds
the checks of those arguments; :func:`sweep_sizes` fits one model per candidate size (basis count,
component count) and keeps the one with the smallest validation score.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.validation import as_array, check_positive_float, check_unit_interval

__all__ = ["SizeSweep", "ViaPointModel", "check_demos", "sweep_sizes"]


def check_demos(demos) -> Demonstrations:
    """``demos`` itself if it is a :class:`~lfdbook.data.demonstrations.Demonstrations`."""
    if not isinstance(demos, Demonstrations):
        raise TypeError(f"demos must be a Demonstrations, got {type(demos).__name__}")
    return demos


class ViaPointModel:
    """Argument checks shared by the baselines (fitted state lives in ``d_y_``)."""

    d_y_: int | None = None

    def _check_fitted(self):
        if self.d_y_ is None:
            raise RuntimeError(f"call {type(self).__name__}.fit(demos) before predicting")

    def _check_obs(self, obs_t, obs_y) -> tuple[np.ndarray, np.ndarray]:
        obs_t = check_unit_interval("obs_t", as_array("obs_t", obs_t, ndim=1, allow_empty=True))
        y = as_array("obs_y", obs_y, ndim=(1, 2), allow_empty=True)
        if y.ndim == 1 and self.d_y_ == 1:
            y = y[:, None]
        if y.shape != (len(obs_t), self.d_y_):
            raise ValueError(f"obs_y must have shape ({len(obs_t)}, {self.d_y_}) to match obs_t, "
                             f"got {y.shape}")
        return obs_t, y

    def _check_query(self, query_t) -> np.ndarray:
        return check_unit_interval("query_t", as_array("query_t", query_t, ndim=1))


class SizeSweep(NamedTuple):
    """The chosen size, every candidate's mean validation score, and the chosen model (fitted)."""

    best: int
    candidates: np.ndarray
    score: np.ndarray
    model: Any


def sweep_sizes(make: Callable[[int], Any], candidates, train: Demonstrations,
                score: Callable[[Any], float], *, tie_rtol: float = 0.0) -> SizeSweep:
    """Fit ``make(size)`` on ``train`` for every candidate and keep the best by ``score``.

    Parameters
    ----------
    make
        ``size -> unfitted model``.
    candidates
        Sizes, smallest first (already checked integers).
    train
        The training demonstrations.
    score
        ``fitted model -> mean validation error`` (smaller is better).
    tie_rtol
        Scores within ``tie_rtol`` (relative) of the best count as equal and the first listed
        (smallest) of them wins, so that differences in the noise do not pick a bigger model;
        ``0`` keeps the first smallest score.

    Returns
    -------
    SizeSweep
    """
    train = check_demos(train)
    tie_rtol = check_positive_float("tie_rtol", tie_rtol, allow_zero=True)
    candidates = np.asarray(candidates)
    models, values = [], np.empty(len(candidates))
    for j, size in enumerate(candidates):
        model = make(int(size)).fit(train)
        values[j] = score(model)
        models.append(model)
    best = int(np.flatnonzero(values <= values.min() * (1 + tie_rtol))[0])
    return SizeSweep(int(candidates[best]), candidates, values, models[best])
