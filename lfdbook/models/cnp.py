"""Conditional Neural (Movement) Processes: the encoder -> masked mean -> query core.

Thesis Sections 3.2.1 (CNP for navigation), 4.2.2 (CNMP) and 5.2 (PEMP) use one model family:

1. an **encoder** MLP maps each observation ``[phase(t), gamma, y]`` to a latent vector,
2. a **masked mean** over the observations gives one representation ``r`` of the trajectory
   (padding slots, marked by the mask, never change it),
3. a **query network** (decoder) maps ``[r, phase(t_q), gamma_q]`` to a Gaussian over
   ``y(t_q)``: a mean and a standard deviation ``softplus(raw) + std_floor``.

``phase`` is the identity on normalised time for CNMP (:class:`LinearPhase`) and the
positional encoding of Eq. 5.1 for PEMP (:mod:`lfdbook.models.pemp`).  CNEP
(:mod:`lfdbook.models.cnep`) swaps the single query network for a gate and several experts.

Layer-width convention: ``widths=(128, 128)`` means *two hidden layers* of 128 units, i.e.
``Linear(in, 128) -> ReLU -> Linear(128, 128) -> ReLU -> Linear(128, out)``.  (The thesis
author's builder made one hidden layer fewer than its list suggested; we count them plainly.)

Shapes (training): observations ``(B, N, .)`` with a mask ``(B, N)``, queries ``(B, M, .)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from lfdbook.models.phases import LinearPhase
from lfdbook.validation import (
    as_tensor,
    check_positive_float,
    check_positive_int,
    check_unit_interval,
    check_widths,
)

__all__ = [
    "CNMP", "FFNN", "Batch", "ConditionalCore", "Prediction", "PreparedInputs", "beta_nll",
    "gaussian_nll", "masked_mean", "masked_target_mean", "mlp",
]

LOG_2PI = float(np.log(2 * np.pi))


def mlp(in_dim: int, widths, out_dim: int) -> nn.Sequential:
    """``Linear -> ReLU`` for each hidden width, then a linear output layer."""
    dims = [in_dim, *widths]
    layers: list[nn.Module] = []
    for d_in, d_out in zip(dims[:-1], dims[1:], strict=True):
        layers += [nn.Linear(d_in, d_out), nn.ReLU()]
    layers.append(nn.Linear(dims[-1], out_dim))
    return nn.Sequential(*layers)


def masked_mean(h: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean of ``h`` (B, N, D) over the N slots where ``mask`` (B, N) is true.

    Rows with no valid slot would divide by zero; the models reject an empty context before this.
    """
    w = mask.to(h.dtype).unsqueeze(-1)
    return (h * w).sum(dim=1) / w.sum(dim=1).clamp_min(1.0)


def gaussian_nll(mean: torch.Tensor, std: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Elementwise ``-log N(y; mean, std^2)``."""
    return 0.5 * LOG_2PI + torch.log(std) + 0.5 * ((y - mean) / std) ** 2


def beta_nll(mean: torch.Tensor, std: torch.Tensor, y: torch.Tensor,
             beta: float) -> torch.Tensor:
    """Elementwise Gaussian NLL weighted by ``stopgrad(std) ** (2 beta)`` (Seitzer et al. 2022).

    ``beta = 0`` is the plain NLL.  With the plain NLL the mean's gradient at a target is
    ``(mean - y) / std**2``: targets the network already predicts with a tiny ``std`` (the
    constant stretches of a demonstration) get gradients thousands of times larger than the
    uncertain ones, and the shared layers learn the hard parts very slowly.  ``beta = 1`` gives
    every target the mean gradient of the squared error; the std is still fitted (its optimum
    per target is unchanged).
    """
    nll = gaussian_nll(mean, std, y)
    return nll if beta == 0 else nll * std.detach() ** (2.0 * beta)


def masked_target_mean(values: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Average ``values`` (..., M, D) over valid targets (mask (B, M)) and output dims.

    Extra expert dimensions between B and M are allowed: (B, K, M, D) -> (B, K).
    """
    w = mask.to(values.dtype)
    while w.ndim < values.ndim - 1:
        w = w.unsqueeze(1)
    per_target = values.mean(dim=-1)
    return (per_target * w).sum(dim=-1) / w.sum(dim=-1).clamp_min(1.0)


@dataclass
class Batch:
    """One training batch (see :func:`lfdbook.training.sample_batch`).

    Shapes: ``obs_t (B, N, 1)``, ``obs_y (B, N, d_y)``, ``obs_mask (B, N)`` (bool),
    ``query_t (B, M, 1)``, ``query_y (B, M, d_y)``, ``query_mask (B, M)``; the task parameters
    ``obs_gamma (B, N, d_gamma)`` / ``query_gamma (B, M, d_gamma)`` or ``None``; ``traj`` are
    the demonstration indices (B,).
    """

    obs_t: torch.Tensor
    obs_y: torch.Tensor
    obs_mask: torch.Tensor
    query_t: torch.Tensor
    query_y: torch.Tensor
    query_mask: torch.Tensor
    obs_gamma: torch.Tensor | None = None
    query_gamma: torch.Tensor | None = None
    traj: torch.Tensor | None = None


@dataclass
class Prediction:
    """What :meth:`predict` returns (NumPy arrays).

    ``mean`` and ``std`` are ``(M, d_y)`` for one trajectory or ``(B, M, d_y)`` for a batch.
    CNEP also fills ``gate`` (``(K,)`` / ``(B, K)``) and ``expert`` (the argmax, int / ``(B,)``).
    """

    mean: np.ndarray
    std: np.ndarray
    gate: np.ndarray | None = None
    expert: np.ndarray | int | None = None


class PreparedInputs(NamedTuple):
    """The inputs of a prediction checked and batched: what :meth:`ConditionalCore.prepare`
    returns, in the order the model's ``forward`` takes them (then ``single``).

    Shapes: ``obs_t (B, N, 1)``, ``obs_y (B, N, d_y)``, ``obs_mask (B, N)`` (bool),
    ``query_t (B, M, 1)``; ``obs_gamma (B, N, d_gamma)`` and ``query_gamma (B, M, d_gamma)``,
    or ``None`` for a model without task parameters.  ``single`` says the inputs were one
    trajectory (``B = 1`` was added).
    """

    obs_t: torch.Tensor
    obs_y: torch.Tensor
    obs_mask: torch.Tensor
    query_t: torch.Tensor
    obs_gamma: torch.Tensor | None
    query_gamma: torch.Tensor | None
    single: bool


class ConditionalCore(nn.Module):
    """Encoder + masked mean shared by CNMP, PEMP and CNEP; subclasses define the decoder."""

    def __init__(self, d_y: int, d_gamma: int = 0, encoder_widths=(128, 128),
                 latent_dim: int = 128, std_floor: float = 1e-4, phase: nn.Module | None = None,
                 gamma_to_encoder: bool = True):
        super().__init__()
        if not isinstance(gamma_to_encoder, bool):
            raise TypeError(f"gamma_to_encoder must be a bool, got {gamma_to_encoder!r}")
        #: whether the encoder sees gamma too (default) or only the decoder does
        self.gamma_to_encoder = gamma_to_encoder
        self.d_y = check_positive_int("d_y", d_y)
        self.d_gamma = check_positive_int("d_gamma", d_gamma, minimum=0)
        self.encoder_widths = check_widths("encoder_widths", encoder_widths)
        self.latent_dim = check_positive_int("latent_dim", latent_dim)
        self.std_floor = check_positive_float("std_floor", std_floor)
        self.phase = phase if phase is not None else LinearPhase()
        self.d_phase = int(self.phase.out_dim)
        if self.d_phase + self.d_gamma == 0:
            raise ValueError("a model without a phase (NoPhase) needs task parameters: "
                             "d_gamma must be at least 1")
        d_enc_gamma = self.d_gamma if self.gamma_to_encoder else 0
        self.encoder = mlp(self.d_phase + d_enc_gamma + self.d_y, self.encoder_widths,
                           self.latent_dim)

    # -- the pieces -----------------------------------------------------------------------
    def _features(self, t: torch.Tensor, gamma: torch.Tensor | None) -> torch.Tensor:
        feats = [self.phase(t)]
        if self.d_gamma:
            feats.append(gamma)
        return torch.cat(feats, dim=-1) if len(feats) > 1 else feats[0]

    def encode(self, obs_t, obs_y, obs_mask, obs_gamma=None) -> torch.Tensor:
        """Observations -> one latent representation per trajectory, ``r`` (B, latent)."""
        feats = (self._features(obs_t, obs_gamma) if self.gamma_to_encoder
                 else self.phase(obs_t))
        x = torch.cat([feats, obs_y], dim=-1)
        return masked_mean(self.encoder(x), obs_mask)

    def query_input(self, r, query_t, query_gamma=None) -> torch.Tensor:
        """``[r, phase(t_q), gamma_q]`` for every query: (B, M, latent + d_phase + d_gamma)."""
        feats = self._features(query_t, query_gamma)
        return torch.cat([r.unsqueeze(1).expand(-1, feats.shape[1], -1), feats], dim=-1)

    def gaussian(self, raw: torch.Tensor):
        """Split the decoder output into a mean and ``softplus(raw_std) + std_floor``."""
        mean, raw_std = raw.split(self.d_y, dim=-1)
        return mean, F.softplus(raw_std) + self.std_floor

    def _base_config(self) -> dict:
        return {"d_y": self.d_y, "d_gamma": self.d_gamma,
                "encoder_widths": list(self.encoder_widths), "latent_dim": self.latent_dim,
                "std_floor": self.std_floor, "phase": self.phase.config()}

    # -- conditioning API -----------------------------------------------------------------
    def prepare(self, obs_t, obs_y, query_t, context=None, *, obs_context=None,
                query_context=None, obs_mask=None) -> PreparedInputs:
        """Check and batch the inputs of ``predict`` for a direct call of the model.

        ``predict`` does this before it runs the model; code that needs more than ``predict``
        returns (e.g. every expert of a CNEP) calls ``model(*inputs[:-1])`` on the result.

        Parameters
        ----------
        obs_t, obs_y, query_t, context, obs_context, query_context, obs_mask
            As in :meth:`CNMP.predict`: one trajectory (``obs_y (N, d_y)``) or a batch
            (``obs_y (B, N, d_y)``), NumPy or torch.

        Returns
        -------
        PreparedInputs
            The tensors in the order ``forward`` takes them, then ``single``.

        Raises
        ------
        ValueError, TypeError
            Naming the argument whose shape, range or type is wrong.
        """
        return PreparedInputs(*self._prepare(obs_t, obs_y, query_t, context, obs_context,
                                             query_context, obs_mask))

    def _prepare(self, obs_t, obs_y, query_t, context, obs_context, query_context, obs_mask):
        """Validate and batch the inputs of :meth:`predict`; returns tensors and ``single``."""
        obs_y = as_tensor("obs_y", obs_y, ndim=(2, 3), last_dim=self.d_y)
        single = obs_y.ndim == 2
        if single:
            obs_y = obs_y.unsqueeze(0)
        b, n = obs_y.shape[:2]
        if n == 0:
            raise ValueError("the context is empty: give at least one observation (obs_y)")
        obs_t = check_unit_interval("obs_t", as_tensor("obs_t", obs_t, ndim=1 if single else 2))
        query_t = check_unit_interval("query_t",
                                      as_tensor("query_t", query_t, ndim=1 if single else 2))
        if single:
            obs_t, query_t = obs_t.unsqueeze(0), query_t.unsqueeze(0)
        if obs_t.shape != (b, n):
            want = (n,) if single else (b, n)
            raise ValueError(f"obs_t must have shape {want} to match obs_y, "
                             f"got {tuple(obs_t.shape[1:] if single else obs_t.shape)}")
        if query_t.shape[0] != b:
            raise ValueError(f"query_t has {query_t.shape[0]} rows but obs_y has {b}")
        m = query_t.shape[1]
        if obs_mask is None:
            mask = torch.ones(b, n, dtype=torch.bool)
        else:
            mask = as_tensor("obs_mask", obs_mask, ndim=2).bool()
            if mask.shape != (b, n):
                raise ValueError(f"obs_mask must have shape {(b, n)}, got {tuple(mask.shape)}")
            if not mask.any(dim=1).all():
                raise ValueError("obs_mask leaves a trajectory with an empty context")
        obs_g = query_g = None
        if self.d_gamma:
            if context is not None:
                g = as_tensor("context", context, ndim=1 if single else 2, last_dim=self.d_gamma)
                g = g.reshape(b, 1, self.d_gamma)
                obs_g, query_g = g.expand(b, n, -1), g.expand(b, m, -1)
            if obs_context is not None:
                obs_g = as_tensor("obs_context", obs_context, ndim=2 if single else 3,
                                  last_dim=self.d_gamma).reshape(b, -1, self.d_gamma)
            if query_context is not None:
                query_g = as_tensor("query_context", query_context, ndim=2 if single else 3,
                                    last_dim=self.d_gamma).reshape(b, -1, self.d_gamma)
            if obs_g is None or query_g is None:
                raise ValueError(f"this model takes task parameters (d_gamma={self.d_gamma}): "
                                 "pass context=... (or obs_context and query_context)")
            if obs_g.shape[1] != n or query_g.shape[1] != m:
                raise ValueError(f"obs_context/query_context must have {n}/{m} rows per "
                                 f"trajectory, got {obs_g.shape[1]}/{query_g.shape[1]}")
        elif context is not None or obs_context is not None or query_context is not None:
            raise ValueError("context given, but this model was built with d_gamma=0")
        return (obs_t.unsqueeze(-1), obs_y, mask, query_t.unsqueeze(-1), obs_g, query_g,
                single)

    def _to_numpy(self, t: torch.Tensor, single: bool) -> np.ndarray:
        a = t.detach().cpu().numpy().astype(np.float64)
        return a[0] if single else a


class CNMP(ConditionalCore):
    """Conditional Neural Movement Primitive (a CNP over time), thesis Eq. 4.1.

    Parameters
    ----------
    d_y
        Output dimension (sensorimotor values per time step).
    d_gamma
        Number of task parameters gamma appended to observations and queries (0 for none).
    encoder_widths, decoder_widths
        Hidden-layer widths (see the module docstring for the convention).
    latent_dim
        Size of the representation ``r``.
    std_floor
        Lower bound of the predicted standard deviation (keeps the NLL finite).
    phase
        Time features; :class:`LinearPhase` (default) or a
        :class:`lfdbook.models.phases.PositionalEncoding` (that is PEMP).
    nll_beta
        0 (default, the thesis' loss) trains on the Gaussian NLL; a value in (0, 1] weights
        it by the detached ``std ** (2 nll_beta)`` (:func:`beta_nll`), for demonstrations
        with long exactly repeated stretches (Chapter 5b/5c).
    """

    def __init__(self, d_y: int = 1, d_gamma: int = 0, encoder_widths=(128, 128),
                 latent_dim: int = 128, decoder_widths=(128, 128), std_floor: float = 1e-4,
                 phase: nn.Module | None = None, nll_beta: float = 0.0):
        super().__init__(d_y, d_gamma, encoder_widths, latent_dim, std_floor, phase)
        if isinstance(nll_beta, bool) or not isinstance(nll_beta, int | float):
            raise TypeError(f"nll_beta must be a number in [0, 1], got {nll_beta!r}")
        if not 0.0 <= float(nll_beta) <= 1.0:
            raise ValueError(f"nll_beta must lie in [0, 1], got {nll_beta}")
        self.nll_beta = float(nll_beta)
        self.decoder_widths = check_widths("decoder_widths", decoder_widths)
        self.decoder = mlp(self.latent_dim + self.d_phase + self.d_gamma, self.decoder_widths,
                           2 * self.d_y)

    def forward(self, obs_t, obs_y, obs_mask, query_t, obs_gamma=None, query_gamma=None):
        """Mean and std at the queries, each (B, M, d_y)."""
        r = self.encode(obs_t, obs_y, obs_mask, obs_gamma)
        return self.gaussian(self.decoder(self.query_input(r, query_t, query_gamma)))

    def loss(self, batch: Batch):
        """Gaussian NLL averaged over each sample's valid targets and dims, then the batch."""
        mean, std = self(batch.obs_t, batch.obs_y, batch.obs_mask, batch.query_t,
                         batch.obs_gamma, batch.query_gamma)
        if self.nll_beta:
            total = masked_target_mean(beta_nll(mean, std, batch.query_y, self.nll_beta),
                                       batch.query_mask).mean()
            nll = masked_target_mean(gaussian_nll(mean.detach(), std.detach(), batch.query_y),
                                     batch.query_mask).mean()
            return total, {"nll": float(nll)}
        nll = masked_target_mean(gaussian_nll(mean, std, batch.query_y), batch.query_mask)
        total = nll.mean()
        return total, {"nll": float(total.detach())}

    def predict_batch(self, batch: Batch) -> torch.Tensor:
        """Predicted means at the batch's queries (used for validation)."""
        return self(batch.obs_t, batch.obs_y, batch.obs_mask, batch.query_t,
                    batch.obs_gamma, batch.query_gamma)[0]

    @torch.no_grad()
    def predict(self, obs_t, obs_y, query_t, context=None, *, obs_context=None,
                query_context=None, obs_mask=None) -> Prediction:
        """Condition on observations and predict at ``query_t``.

        Parameters
        ----------
        obs_t, obs_y
            Observation times in [0, 1], shape ``(N,)``, and values ``(N, d_y)`` for one
            trajectory; ``(B, N)`` and ``(B, N, d_y)`` for a batch.  NumPy or torch.
        query_t
            Query times in [0, 1], ``(M,)`` or ``(B, M)``.
        context
            Task parameters constant over the trajectory, ``(d_gamma,)`` or ``(B, d_gamma)``;
            or give per-step ``obs_context (N, d_gamma)`` and ``query_context (M, d_gamma)``.
        obs_mask
            ``(B, N)`` booleans marking valid observations when a batch has padding.
        """
        was_training = self.training
        self.eval()
        try:
            obs_t, obs_y, mask, query_t, og, qg, single = self._prepare(
                obs_t, obs_y, query_t, context, obs_context, query_context, obs_mask)
            mean, std = self(obs_t, obs_y, mask, query_t, og, qg)
        finally:
            self.train(was_training)
        return Prediction(self._to_numpy(mean, single), self._to_numpy(std, single))

    def config(self) -> dict:
        cfg = {"class": "CNMP", **self._base_config(),
               "decoder_widths": list(self.decoder_widths)}
        if self.nll_beta:  # absent (0) in the configs written before it existed
            cfg["nll_beta"] = self.nll_beta
        return cfg


class FFNN(nn.Module):
    """A plain feed-forward regressor (the navigation baselines, thesis Table B.4).

    ``FFNN(d_in, d_out, widths)`` maps ``(..., d_in)`` to ``(..., d_out)`` with ReLU hidden layers.
    """

    def __init__(self, d_in: int, d_out: int, widths=(128, 128, 128, 128)):
        super().__init__()
        self.d_in = check_positive_int("d_in", d_in)
        self.d_out = check_positive_int("d_out", d_out)
        self.widths = check_widths("widths", widths)
        self.net = mlp(self.d_in, self.widths, self.d_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)

    @torch.no_grad()
    def predict(self, x) -> np.ndarray:
        x = as_tensor("x", x, ndim=(1, 2, 3), last_dim=self.d_in)
        was_training = self.training
        self.eval()
        try:
            return self(x).numpy().astype(np.float64)
        finally:
            self.train(was_training)

    def config(self) -> dict:
        return {"class": "FFNN", "d_in": self.d_in, "d_out": self.d_out,
                "widths": list(self.widths)}
