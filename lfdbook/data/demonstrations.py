"""The demonstrations container: what every model in the book trains on.

``Demonstrations(Y, t=None, context=None, labels=None)`` holds

* ``Y``: ``(n_demos, n_steps, d_y)`` float values,
* ``t``: ``(n_steps,)`` times in [0, 1] shared by all demonstrations (default: evenly spaced),
* ``context``: optional task parameters, ``(n_demos, d_gamma)`` (constant per demonstration) or
  ``(n_demos, n_steps, d_gamma)`` (one per time step),
* ``labels``: optional integer mode labels ``(n_demos,)`` for evaluation (never used in training).

It normalises per output dimension (:class:`Normaliser`, with its inverse), splits into
training and validation sets under a seed, and saves to / loads from one ``.npz`` file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from lfdbook.seeding import check_seed
from lfdbook.validation import as_tensor, check_unit_interval

__all__ = ["Demonstrations", "Normaliser"]


@dataclass(frozen=True)
class Normaliser:
    """Per-dimension affine map ``(y - mean) / scale`` and its inverse."""

    mean: np.ndarray
    scale: np.ndarray

    @classmethod
    def fit(cls, Y: np.ndarray, min_scale: float = 1e-8) -> Normaliser:
        """Mean and std of every output dimension over all demonstrations and steps."""
        flat = np.asarray(Y, float).reshape(-1, np.shape(Y)[-1])
        std = flat.std(axis=0)
        return cls(flat.mean(axis=0), np.where(std < min_scale, 1.0, std))

    def transform(self, y) -> np.ndarray:
        return (np.asarray(y, float) - self.mean) / self.scale

    def inverse(self, y) -> np.ndarray:
        return np.asarray(y, float) * self.scale + self.mean

    def inverse_std(self, std) -> np.ndarray:
        """Standard deviations scale without the shift."""
        return np.asarray(std, float) * self.scale


class Demonstrations:
    """A set of demonstrations (see the module docstring)."""

    def __init__(self, Y, t=None, context=None, labels=None):
        y = as_tensor("Y", Y, ndim=3, dtype=torch.float64).numpy()
        n_demos, n_steps, _ = y.shape
        if n_steps < 2:
            raise ValueError(f"Y must have at least 2 time steps, got shape {y.shape}")
        if t is None:
            t = np.linspace(0.0, 1.0, n_steps)
        tt = check_unit_interval("t", as_tensor("t", t, ndim=1, dtype=torch.float64)).numpy()
        if len(tt) != n_steps:
            raise ValueError(f"t has {len(tt)} times but Y has {n_steps} steps")
        if np.any(np.diff(tt) <= 0):
            raise ValueError("t must be strictly increasing")
        ctx = None
        if context is not None:
            ctx = as_tensor("context", context, ndim=(2, 3), dtype=torch.float64).numpy()
            if len(ctx) != n_demos or (ctx.ndim == 3 and ctx.shape[1] != n_steps):
                raise ValueError(
                    f"context must have shape ({n_demos}, d_gamma) or ({n_demos}, {n_steps}, "
                    f"d_gamma) to match Y, got {ctx.shape}"
                )
        lab = None
        if labels is not None:
            lab = np.asarray(labels)
            if lab.shape != (n_demos,) or not np.issubdtype(lab.dtype, np.integer):
                raise ValueError(f"labels must be {n_demos} integers, got {lab.dtype} {lab.shape}")
        self.Y, self.t, self.context, self.labels = y, tt, ctx, lab

    # -- sizes ----------------------------------------------------------------------------
    @property
    def n_demos(self) -> int:
        return self.Y.shape[0]

    @property
    def n_steps(self) -> int:
        return self.Y.shape[1]

    @property
    def d_y(self) -> int:
        return self.Y.shape[2]

    @property
    def d_gamma(self) -> int:
        return 0 if self.context is None else self.context.shape[-1]

    def __len__(self) -> int:
        return self.n_demos

    def __repr__(self) -> str:
        return (f"Demonstrations(n_demos={self.n_demos}, n_steps={self.n_steps}, d_y={self.d_y}"
                f", d_gamma={self.d_gamma}, labels={self.labels is not None})")

    # -- transformations ------------------------------------------------------------------
    def subset(self, idx) -> Demonstrations:
        idx = np.asarray(idx)
        return Demonstrations(
            self.Y[idx], self.t,
            None if self.context is None else self.context[idx],
            None if self.labels is None else self.labels[idx],
        )

    def split(self, val_fraction: float = 0.2, seed: int = 0):
        """Seeded random ``(train, validation)`` split (stratified by label when labelled)."""
        if not 0 < val_fraction < 1:
            raise ValueError(f"val_fraction must lie in (0, 1), got {val_fraction}")
        rng = np.random.default_rng(check_seed(seed))
        groups = ([np.arange(self.n_demos)] if self.labels is None
                  else [np.flatnonzero(self.labels == k) for k in np.unique(self.labels)])
        val = []
        for g in groups:
            n_val = int(round(val_fraction * len(g)))
            val.extend(rng.permutation(g)[:n_val])
        val = np.sort(np.array(val, dtype=int))
        train = np.setdiff1d(np.arange(self.n_demos), val)
        if len(train) == 0 or len(val) == 0:
            raise ValueError(f"a split of {self.n_demos} demonstrations with val_fraction="
                             f"{val_fraction} leaves one side empty")
        return self.subset(train), self.subset(val)

    def normaliser(self) -> Normaliser:
        """Fit a per-dimension :class:`Normaliser` on these demonstrations."""
        return Normaliser.fit(self.Y)

    def normalised(self, normaliser: Normaliser) -> Demonstrations:
        return Demonstrations(normaliser.transform(self.Y), self.t, self.context, self.labels)

    # -- persistence ----------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {"Y": self.Y, "t": self.t}
        if self.context is not None:
            arrays["context"] = self.context
        if self.labels is not None:
            arrays["labels"] = self.labels
        np.savez_compressed(path, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Demonstrations:
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as f:
                data = {k: f[k] for k in f.files}
        except (OSError, ValueError) as exc:
            raise ValueError(f"{path}: not a readable demonstrations file ({exc})") from None
        if "Y" not in data:
            raise ValueError(f"{path}: no 'Y' array in the file")
        return cls(data["Y"], data.get("t"), data.get("context"), data.get("labels"))
