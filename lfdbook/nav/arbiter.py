"""The hand-over between the learned controller and the fallback (thesis Section 3.2.4).

The thesis watches the Data-Driven Local Controller with an out-of-distribution detector and
lets the Hand-Crafted Reactive Controller (the Social Force Model) drive while the detector
says "unknown".  Both controllers of the book that do this, the bare watchman
:class:`lfdbook.nav.failure.SafeController` and the complete
:class:`lfdbook.nav.pipeline.NavigationPipeline`, decide with one :class:`Arbiter`:

* every step the detector scores the learned controller's input row;
* a :class:`Hysteresis` turns the scores into "the fallback drives" or not, so that control does
  not chatter between the two when the score hovers near the threshold;
* the arbiter records, per step, the score, whether the hysteresis flagged the state, and who
  drove, and the steps at which control changed hands.

One default
    Without a hysteresis of its own, an arbiter uses :func:`default_hysteresis` of the
    detector's threshold: the fallback takes over as soon as a score exceeds the threshold
    and hands back after :data:`HOLD_STEPS` (10, one second at 10 Hz) consecutive scores below
    half of it.  ``Hysteresis(t, t, 1)`` is a plain threshold (take over above ``t``, hand
    back at the first step below it).

One way of counting switches
    A *switch* (a hand-over) is a step at which a different controller drives than at the step
    before; the learned controller holds control before the first step, so a fallback that
    drives from the first step is a switch at step 0.  :func:`switch_steps` finds them in a
    record of who drove and :func:`count_switches` counts them; :attr:`Arbiter.switches` and
    the ``switches`` of both controllers above are this count.  With that convention the
    count is even exactly when the learned controller drives at the end; it is the convention
    of the zone-entry counts of :mod:`lfdbook.nav.metrics` (a state that holds at ``t = 0``
    counts as one entry).

The module needs NumPy only.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from lfdbook.validation import check_positive_int

__all__ = [
    "HOLD_STEPS",
    "OFF_FRACTION",
    "Arbiter",
    "Hysteresis",
    "count_switches",
    "default_hysteresis",
    "switch_steps",
]

#: Consecutive calm steps before the default hysteresis hands control back (1 s at 10 Hz).
HOLD_STEPS = 10
#: The default hysteresis hands back below this fraction of a positive threshold.
OFF_FRACTION = 0.5


class Hysteresis:
    """Two-threshold switch with a hold time: when the fallback takes over and gives back.

    Parameters
    ----------
    on
        The fallback becomes active as soon as a score exceeds ``on``.
    off
        While active, the fallback is released only after ``hold_steps`` consecutive scores
        below ``off`` (``off <= on``); any score at or above ``off`` restarts the count.
    hold_steps
        Consecutive calm steps before release (at 10 Hz, 10 steps = 1 s).

    Notes
    -----
    A NaN score counts as out of distribution (above ``on``).  :meth:`update` returns True
    while the fallback is active.  ``Hysteresis(t, t, 1)`` is a plain threshold.
    """

    def __init__(self, on: float, off: float, hold_steps: int = HOLD_STEPS):
        for name, v in (("on", on), ("off", off)):
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or math.isnan(v):
                raise TypeError(f"{name} must be a number, got {v!r}")
        if off > on:
            raise ValueError(f"off must not exceed on, got on={on}, off={off}")
        self.on, self.off = float(on), float(off)
        self.hold_steps = check_positive_int("hold_steps", hold_steps)
        self.reset()

    def reset(self) -> None:
        """Back to the primary controller."""
        self.active = False
        self._calm = 0

    def update(self, score: float) -> bool:
        """Feed one score; True while the fallback should drive."""
        s = float(score)
        if math.isnan(s):
            s = math.inf
        if not self.active:
            if s > self.on:
                self.active, self._calm = True, 0
        elif s < self.off:
            self._calm += 1
            if self._calm >= self.hold_steps:
                self.active, self._calm = False, 0
        else:
            self._calm = 0
        return self.active

    def __repr__(self) -> str:
        return f"Hysteresis(on={self.on:.4g}, off={self.off:.4g}, hold_steps={self.hold_steps})"


def default_hysteresis(threshold) -> Hysteresis:
    """The book's hysteresis for a detector ``threshold``.

    ``Hysteresis(on=threshold, off=threshold / 2, hold_steps=HOLD_STEPS)``; ``off = threshold``
    when the threshold is not positive (half of a negative threshold would lie above it).
    """
    if isinstance(threshold, bool) or not isinstance(threshold, numbers.Real):
        raise TypeError(f"threshold must be a number, got {threshold!r}")
    on = float(threshold)
    return Hysteresis(on, on * OFF_FRACTION if on > 0 else on, hold_steps=HOLD_STEPS)


def _driven(fallback) -> np.ndarray:
    a = np.asarray(fallback)
    if a.ndim != 1:
        raise ValueError(f"fallback must be a 1-D record of who drove, got shape {a.shape}")
    if a.size and a.dtype != bool and not np.isin(a, (0, 1)).all():
        raise ValueError("fallback must hold booleans (True where the fallback drove)")
    return a.astype(bool)


def switch_steps(fallback) -> np.ndarray:
    """Steps at which control changed hands, from ``fallback`` (steps,) (True: fallback drove).

    The learned controller holds control before the first step, so a fallback that drives at
    step 0 is a switch at step 0.
    """
    a = _driven(fallback)
    before = np.concatenate([[False], a[:-1]])
    return np.flatnonzero(a != before)


def count_switches(fallback) -> int:
    """How many times control changed hands (:func:`switch_steps`, the one definition)."""
    return int(switch_steps(fallback).size)


class Arbiter:
    """Decides each step whether the learned controller or the fallback drives.

    Parameters
    ----------
    detector
        Anything with ``score(row) -> float`` (higher = less familiar); with the default
        hysteresis also a finite ``threshold`` (e.g. a calibrated
        :class:`lfdbook.nav.failure.Detector`).
    hysteresis
        Object with ``update(score) -> bool`` (True = the fallback drives) and optionally
        ``reset()``, e.g. a :class:`Hysteresis`; default :func:`default_hysteresis` of
        ``detector.threshold``.
    monitor_only
        Score and flag every step but never hand over: the record of what a system *without*
        failure prediction meets (thesis Section 3.3.5).

    Attributes
    ----------
    scores, flagged, fallback
        Per step since :meth:`reset`: the detector's score, whether the hysteresis called the
        state unfamiliar, and whether the fallback drove (``flagged`` and not ``monitor_only``).
    switch_steps
        The steps at which control changed hands (see the module docstring).
    """

    def __init__(self, detector, hysteresis=None, *, monitor_only: bool = False):
        if not callable(getattr(detector, "score", None)):
            raise TypeError(f"detector must have a score(row) method, got "
                            f"{type(detector).__name__}")
        if hysteresis is None:
            if not hasattr(detector, "threshold"):
                raise ValueError("detector has no threshold: give a hysteresis")
            hysteresis = default_hysteresis(detector.threshold)
        if not callable(getattr(hysteresis, "update", None)):
            raise TypeError(f"hysteresis must have an update(score) -> bool method, got "
                            f"{type(hysteresis).__name__}")
        if not isinstance(monitor_only, bool):
            raise TypeError(f"monitor_only must be a bool, got {monitor_only!r}")
        self.detector, self.hysteresis, self.monitor_only = detector, hysteresis, monitor_only
        self.reset()

    def reset(self) -> None:
        """New episode: the learned controller drives, the record is empty."""
        self.scores: list[float] = []
        self.flagged: list[bool] = []
        self.fallback: list[bool] = []
        self.switch_steps: list[int] = []
        if callable(getattr(self.hysteresis, "reset", None)):
            self.hysteresis.reset()

    def decide(self, row) -> bool:
        """Score one input row; True when the fallback drives this step."""
        score = float(self.detector.score(row))
        flag = bool(self.hysteresis.update(score))
        drive = flag and not self.monitor_only
        if drive != (self.fallback[-1] if self.fallback else False):
            self.switch_steps.append(len(self.fallback))
        self.scores.append(score)
        self.flagged.append(flag)
        self.fallback.append(drive)
        return drive

    @property
    def fallback_steps(self) -> int:
        """Steps the fallback drove since :meth:`reset`."""
        return int(sum(self.fallback))

    @property
    def switches(self) -> int:
        """How many times control changed hands since :meth:`reset`."""
        return len(self.switch_steps)

    def __repr__(self) -> str:
        return (f"Arbiter({type(self.detector).__name__}, {self.hysteresis!r}, "
                f"monitor_only={self.monitor_only})")
