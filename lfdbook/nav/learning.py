"""Shared plumbing of the learned-navigation notebooks (thesis Section 3, Chapters 3b-3e).

Four notebooks train and reuse the same things: the simulated SFM demonstrations (1500 of them
take about 40 s to record), the SCAND-like set, and the trained controllers.  This module
records each once and keeps it on disk under ``build/cache/nav/`` (a build product, never
committed), keyed by everything that determines it, so that a notebook run after another one
reuses its work and a notebook run alone simply computes what it needs.

* :func:`sfm_demonstrations` -- :func:`lfdbook.nav.demonstrations.simulate_sfm_demonstrations`,
  cached as ``.npz`` (:meth:`~lfdbook.nav.demonstrations.NavEpisodes.save`).
* :func:`scand_like` -- the SCAND-like synthetic set with rotation augmentation.
* :func:`cached_model` -- train a model once for a given specification and load it back from its
  checkpoint (state dict plus JSON config, read with ``weights_only=True``).

Caching never changes a number: a cached set or model is the one the same call would compute.
Delete ``build/cache/nav`` (or pass ``cache_dir=None``) to recompute everything.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
from torch import nn

from lfdbook import paths
from lfdbook.nav.demonstrations import NavEpisodes, simulate_sfm_demonstrations
from lfdbook.nav.scand import scand_like_set
from lfdbook.validation import check_positive_int

__all__ = ["CACHE_DIR", "cache_path", "cached_model", "scand_like", "sfm_demonstrations",
           "spec_key"]

#: Where recorded sets and trained models are kept between notebook runs.
CACHE_DIR = paths.CACHE_DIR / "nav"

#: Bump when a change to the simulator or the trainers makes old cache entries wrong.
CACHE_VERSION = 1


def spec_key(spec: dict) -> str:
    """A short stable hash of a JSON-able specification (with :data:`CACHE_VERSION`)."""
    if not isinstance(spec, dict):
        raise TypeError(f"spec must be a dict, got {type(spec).__name__}")
    try:
        text = json.dumps({"v": CACHE_VERSION, **spec}, sort_keys=True)
    except TypeError as exc:
        raise TypeError(f"spec must be JSON-serialisable: {exc}") from None
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def _dir(cache_dir) -> Path | None:
    return None if cache_dir is None else Path(cache_dir)


def cache_path(name: str, spec: dict, cache_dir) -> Path | None:
    """Where :func:`cached_model` keeps the checkpoint of ``spec`` (without the ``.pt``/``.json``
    suffix), or ``None`` without a cache; files kept beside it add their own suffix."""
    root = _dir(cache_dir)
    return None if root is None else root / f"{name}-{spec_key(spec)}"


def sfm_demonstrations(n: int = 1500, seed: int = 0, *,
                       cache_dir: str | Path | None = CACHE_DIR) -> NavEpisodes:
    """The first ``n`` SFM demonstrations of stream ``seed`` (thesis Appendix A.2), cached.

    A smaller ``n`` is a prefix of a larger one (see ``simulate_sfm_demonstrations``), so a cached
    larger set answers a smaller request.
    """
    n = check_positive_int("n", n)
    seed = check_positive_int("seed", seed, minimum=0)
    root = _dir(cache_dir)
    if root is not None:
        larger = sorted(root.glob(f"sfm-seed{seed}-n*.npz"),
                        key=lambda p: int(p.stem.rsplit("-n", 1)[1]))
        for path in larger:
            if int(path.stem.rsplit("-n", 1)[1]) >= n:
                eps = NavEpisodes.load(path)
                return eps if len(eps) == n else eps.subset(np.arange(n))
    eps = simulate_sfm_demonstrations(n, seed=seed)
    if root is not None:
        eps.save(root / f"sfm-seed{seed}-n{n}.npz")
    return eps


def scand_like(n_clips: int = 30, seed: int = 0, *, augment_rotations=12) -> NavEpisodes:
    """The SCAND-like synthetic set (thesis Appendix A.1), ``n_clips`` encounters.

    ``augment_rotations`` as :func:`lfdbook.nav.scand.scand_like_set` (an int: that many evenly
    spaced rotations of every clip).  Fast (well under a second), so it is not cached.
    """
    return scand_like_set(n_clips, seed=seed, augment_rotations=augment_rotations)


def cached_model(name: str, spec: dict, train: Callable[[], nn.Module], *,
                 cache_dir: str | Path | None = CACHE_DIR) -> nn.Module:
    """``train()`` once for ``spec`` and keep the checkpoint; later calls load it.

    Parameters
    ----------
    name
        A readable prefix of the file name (e.g. ``"global-cnp"``).
    spec
        Everything that determines the trained weights (data size and seed, sizes, iterations,
        learning rate, training seed...): its hash names the checkpoint.
    train
        Returns the trained model; it must have a ``config()`` that
        :func:`lfdbook.training.build_model` rebuilds (CNMP, CNEP, PEMP, FFNN).
    """
    from lfdbook.training import load_model, save_checkpoint

    if not isinstance(name, str) or not name or "/" in name:
        raise ValueError(f"name must be a non-empty file-name prefix, got {name!r}")
    path = cache_path(name, spec, cache_dir)
    if path is not None and path.with_name(path.name + ".pt").exists():
        return load_model(path)
    model = train()
    if path is not None:
        save_checkpoint(path, model)
    return model.eval()
