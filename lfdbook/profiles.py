"""Run profiles: every notebook takes a papermill parameter ``PROFILE``.

=========  =====================================  ==========================
profile    used by                                budget per notebook (2 CPU)
=========  =====================================  ==========================
``smoke``  ``make test`` (papermill)              60 s: every cell runs
``quick``  a reader opening a notebook, the book  5 min: the effect shows
``full``   ``make reproduce``                     30 min: the report numbers
=========  =====================================  ==========================

What each profile checks: ``smoke`` runs every cell with tiny budgets, so its asserts are the
structural ones (shapes, a model built by hand equals the package's, a loss term equals its value
worked on paper, a file round-trips); the effects are asserted under ``quick`` (what holds for
seeds 0, 1 and 2, recorded in ``results/robustness.json``) and ``full``, and by the effect tests
(``tests/*_effect.py``) on reduced settings.

Use :func:`by_profile` to pick a setting per profile, e.g.
``num_iters = by_profile(PROFILE, smoke=20, quick=2_000, full=50_000)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

__all__ = ["DEFAULT_PROFILE", "PROFILES", "Profile", "by_profile", "get_profile"]

T = TypeVar("T")


@dataclass(frozen=True)
class Profile:
    """A run profile and its wall-clock budget per notebook on a 2-core CPU."""

    name: str
    budget_s: float
    purpose: str


PROFILES: dict[str, Profile] = {
    "smoke": Profile("smoke", 60.0, "every cell runs and every structural check holds (make test)"),
    "quick": Profile("quick", 300.0, "results that already show the thesis' effect (make book)"),
    "full": Profile("full", 1800.0, "the numbers in the reproduction report (make reproduce)"),
}

#: The profile a notebook uses when a reader opens it.
DEFAULT_PROFILE = "quick"


def get_profile(name: object) -> Profile:
    """Return the :class:`Profile` called ``name``.

    Raises
    ------
    TypeError
        If ``name`` is not a string.
    ValueError
        If ``name`` is not one of ``smoke``, ``quick``, ``full``.
    """
    if not isinstance(name, str):
        raise TypeError(f"PROFILE must be a string, one of {sorted(PROFILES)}; got {name!r}")
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(
            f"unknown PROFILE {name!r}: expected one of 'smoke', 'quick', 'full'"
        ) from None


def by_profile(profile: object, *, smoke: T, quick: T, full: T) -> T:
    """Pick the value for ``profile`` (validated with :func:`get_profile`)."""
    name = get_profile(profile).name
    return {"smoke": smoke, "quick": quick, "full": full}[name]
