"""Shared plumbing of the learned-navigation notebooks (thesis Section 3, Chapters 3b-3e).

Four notebooks train and reuse the same things: the simulated SFM demonstrations (1500 of them
take about 40 s to record), the SCAND-like set, and the trained controllers.  This module
records each once and keeps it on disk under ``build/cache/nav/`` (a build product, never
committed), keyed by everything that determines it, so that a notebook run after another one
reuses its work and a notebook run alone simply computes what it needs.

* :func:`sfm_demonstrations` -- :func:`lfdbook.nav.demonstrations.simulate_sfm_demonstrations`,
  cached (:func:`lfdbook.cache.train_or_load`) as ``.npz``
  (:meth:`~lfdbook.nav.demonstrations.NavEpisodes.save`).
* :func:`scand_like` -- the SCAND-like synthetic set with rotation augmentation.

The trained controllers are cached by :func:`lfdbook.training.cached_model`.

Caching never changes a number: a cached set or model is the one the same call would compute.
Delete ``build/cache/nav`` (or pass ``cache_dir=None``) to recompute everything.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lfdbook import cache, paths
from lfdbook.nav.demonstrations import NavEpisodes, simulate_sfm_demonstrations
from lfdbook.nav.scand import scand_like_set
from lfdbook.validation import check_positive_int

__all__ = ["CACHE_DIR", "SFM_SOURCES", "scand_like", "sfm_demonstrations"]

#: Where recorded sets and trained models are kept between notebook runs.
CACHE_DIR = paths.CACHE_DIR / "nav"

#: The modules that record the SFM demonstrations (the simulator and the world come with them):
#: an edit to any of them records the set again.
SFM_SOURCES = ("lfdbook.nav.demonstrations",)

_EPISODES = "episodes.npz"


def _cached_larger(root: Path, n: int, seed: int) -> NavEpisodes | None:
    """A cached set of the same seed and source with at least ``n`` episodes (the smallest)."""
    best = None
    for key_file in root.glob(f"sfm-seed{seed}-*/{cache.KEY_FILE}"):
        try:
            parts = json.loads(key_file.read_text())["parts"]
            m = int(parts["n"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if m >= n and (best is None or m < best[0]) and \
                parts == cache.entry_parts({"n": m, "seed": seed}, SFM_SOURCES):
            best = (m, key_file.parent)
    if best is None:
        return None
    eps = NavEpisodes.load(best[1] / _EPISODES)
    return eps if len(eps) == n else eps.subset(np.arange(n))


def sfm_demonstrations(n: int = 1500, seed: int = 0, *,
                       cache_dir: str | Path | None = CACHE_DIR) -> NavEpisodes:
    """The first ``n`` SFM demonstrations of stream ``seed`` (thesis Appendix A.2), cached.

    The cache key holds ``n``, ``seed`` and the source digest of :data:`SFM_SOURCES`
    (:func:`lfdbook.sources.source_digest`), so an edit to the simulator records the set again.
    A smaller ``n`` is a prefix of a larger one (see ``simulate_sfm_demonstrations``), so a cached
    larger set of the same seed and source answers a smaller request.
    """
    n = check_positive_int("n", n)
    seed = check_positive_int("seed", seed, minimum=0)
    key = {"n": n, "seed": seed}
    if cache_dir is not None and not cache.is_cached(f"sfm-seed{seed}", key,
                                                     sources=SFM_SOURCES, cache_dir=cache_dir):
        eps = _cached_larger(Path(cache_dir), n, seed)
        if eps is not None:
            return eps
    return cache.train_or_load(f"sfm-seed{seed}", key,
                               lambda: simulate_sfm_demonstrations(n, seed=seed),
                               save=lambda folder, eps: eps.save(folder / _EPISODES),
                               load=lambda folder: NavEpisodes.load(folder / _EPISODES),
                               sources=SFM_SOURCES, cache_dir=cache_dir)


def scand_like(n_clips: int = 30, seed: int = 0, *, augment_rotations=12) -> NavEpisodes:
    """The SCAND-like synthetic set (thesis Appendix A.1), ``n_clips`` encounters.

    ``augment_rotations`` as :func:`lfdbook.nav.scand.scand_like_set` (an int: that many evenly
    spaced rotations of every clip).  Fast (well under a second), so it is not cached.
    """
    return scand_like_set(n_clips, seed=seed, augment_rotations=augment_rotations)
