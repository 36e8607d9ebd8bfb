"""Conditional Neural Expert Processes (CNEP), thesis Section 4.2.3.

CNEP keeps the CNMP encoder and masked mean, and replaces the single query network by

* a **gate**: ``softmax(Linear(r))``, one probability per expert for each trajectory, and
* ``K`` **experts**: query networks of identical shape, evaluated together as one batched tensor
  operation (:class:`ExpertMLP`; no Python loop over experts or samples).

Training minimises (Eq. 4.2, with the thesis author's signs)::

    L = a1 * L_rec  -  a2 * L_batch  +  a3 * L_ind

* ``L_rec`` (:func:`gate_weighted_nll`): each expert's Gaussian NLL, weighted by its gate
  probability and averaged over experts and the batch (so it carries a 1/K, as in the text),
* ``L_batch`` (:func:`batch_entropy`): entropy of the batch-averaged gate; *maximised* so that
  all experts are used,
* ``L_ind`` (:func:`individual_entropy`): mean entropy of each trajectory's gate; *minimised* so
  that each trajectory is confidently assigned to one expert.

The thesis writes ``+ a2 * L_batch`` in Eq. 4.2 while the text says batch entropy is maximised;
the author's code subtracts it, and so do we.  At prediction the expert with the largest gate
probability answers alone (winner-take-all); ``mode="moe"`` returns the gate-weighted mixture
instead (CNEP-MoE, Table 4.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from lfdbook.models.cnp import Batch, ConditionalCore, Prediction, gaussian_nll, masked_target_mean
from lfdbook.validation import check_positive_float, check_positive_int, check_widths

__all__ = [
    "CNEP", "ExpertMLP", "LossWeights", "batch_entropy", "cnep_loss", "expert_usage",
    "gate_information", "gate_weighted_nll", "individual_entropy", "rescaled_weights",
]

#: The thesis author's loss coefficients (found by a sweep for K = 2).
AUTHOR_COEFFICIENTS = (16.81, 10.672, 7.553)


@dataclass(frozen=True)
class LossWeights:
    """Coefficients of Eq. 4.2: reconstruction, batch entropy, individual entropy."""

    rec: float = AUTHOR_COEFFICIENTS[0]
    batch: float = AUTHOR_COEFFICIENTS[1]
    ind: float = AUTHOR_COEFFICIENTS[2]

    def __post_init__(self):
        for name in ("rec", "batch", "ind"):
            check_positive_float(f"LossWeights.{name}", getattr(self, name), allow_zero=True)


def rescaled_weights(weights: LossWeights, n_experts: int) -> LossWeights:
    """The author's rescaling by the number of experts ``K`` (every published run used it).

    ``rec * K / 2`` undoes the 1/K in :func:`gate_weighted_nll` relative to K = 2, and the
    entropy weights are divided by ``log K / log 2`` because an entropy over K experts ranges up
    to ``log K``.  For ``K = 1`` the gate is constant: the weights become ``(1, 0, 0)``.
    """
    k = check_positive_int("n_experts", n_experts)
    if k == 1:
        return LossWeights(1.0, 0.0, 0.0)
    ratio = math.log(k) / math.log(2)
    return LossWeights(weights.rec * k / 2, weights.batch / ratio, weights.ind / ratio)


def gate_weighted_nll(mean, std, y, target_mask, gate) -> torch.Tensor:
    """``L_rec``: mean over batch and experts of ``gate[b, k] * NLL[b, k]``.

    ``mean``/``std``: (B, K, M, d_y); ``y``: (B, M, d_y); ``target_mask``: (B, M);
    ``gate``: (B, K).  ``NLL[b, k]`` is expert k's NLL averaged over the valid targets and dims.
    """
    nll = masked_target_mean(gaussian_nll(mean, std, y.unsqueeze(1)), target_mask)  # (B, K)
    return (gate * nll).mean()


def batch_entropy(gate: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """``L_batch``: entropy of the gate averaged over the batch, ``H(mean_b gate[b])``."""
    p = gate.mean(dim=0)
    return -(p * torch.log(p + eps)).sum()


def individual_entropy(gate: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """``L_ind``: the batch mean of each trajectory's gate entropy."""
    return -(gate * torch.log(gate + eps)).sum(dim=1).mean()


def cnep_loss(mean, std, y, target_mask, gate, weights: LossWeights):
    """Eq. 4.2 with the author's signs; returns the total and its three parts."""
    rec = gate_weighted_nll(mean, std, y, target_mask, gate)
    h_batch = batch_entropy(gate)
    h_ind = individual_entropy(gate)
    total = weights.rec * rec - weights.batch * h_batch + weights.ind * h_ind
    return total, {"rec": float(rec.detach()), "batch_entropy": float(h_batch.detach()),
                   "ind_entropy": float(h_ind.detach())}


class ExpertMLP(nn.Module):
    """``K`` MLPs of the same shape evaluated in one batched operation.

    The first layer's input is shared by all experts, so it is one matrix product with the
    experts' weights side by side; the later layers are batched matrix products over K.
    ``forward`` maps (B, M, in) to (B, K, M, out).
    """

    def __init__(self, n_experts: int, in_dim: int, widths, out_dim: int):
        super().__init__()
        self.n_experts = check_positive_int("n_experts", n_experts)
        dims = [in_dim, *check_widths("widths", widths), out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for d_in, d_out in zip(dims[:-1], dims[1:], strict=True):
            # the same initialisation as nn.Linear, drawn per expert
            bound = 1.0 / math.sqrt(d_in)
            self.weights.append(nn.Parameter(torch.empty(n_experts, d_in, d_out).uniform_(
                -bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n_experts, 1, d_out).uniform_(
                -bound, bound)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, m, d_in = x.shape
        k = self.n_experts
        w0, b0 = self.weights[0], self.biases[0]
        flat = x.reshape(b * m, d_in)
        h = (flat @ w0.permute(1, 0, 2).reshape(d_in, -1)).reshape(b * m, k, -1)
        return self._rest(h.transpose(0, 1) + b0, b, m)

    def forward_split(self, r: torch.Tensor, feats: torch.Tensor) -> torch.Tensor:
        """The same as ``forward(cat([r expanded over M, feats], -1))``, computed cheaply.

        The first layer is linear, so ``[r, f] W = r W_r + f W_f``: the part of ``r`` (B, D_r),
        shared by all M queries of a trajectory, is multiplied once per trajectory instead of
        once per query.  For CNEP that halves the experts' work (``r`` is most of the input).
        """
        b, m, d_f = feats.shape
        k = self.n_experts
        d_r = r.shape[-1]
        w0, b0 = self.weights[0], self.biases[0]
        w_r = w0[:, :d_r].permute(1, 0, 2).reshape(d_r, -1)  # (D_r, K*H)
        w_f = w0[:, d_r:].permute(1, 0, 2).reshape(d_f, -1)  # (D_f, K*H)
        h = (r @ w_r).unsqueeze(1) + (feats.reshape(b * m, d_f) @ w_f).reshape(b, m, -1)
        h = h.reshape(b * m, k, -1).transpose(0, 1) + b0  # (K, B*M, H)
        return self._rest(h, b, m)

    def _rest(self, h: torch.Tensor, b: int, m: int) -> torch.Tensor:
        for w, bias in zip(self.weights[1:], self.biases[1:], strict=True):
            h = torch.baddbmm(bias, torch.relu(h), w)
        return h.reshape(self.n_experts, b, m, -1).permute(1, 0, 2, 3)

    def expert(self, k: int) -> nn.Sequential:
        """Expert ``k`` as an ordinary ``nn.Sequential`` (a copy; for tests and benchmarks)."""
        layers: list[nn.Module] = []
        for i, (w, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            lin = nn.Linear(w.shape[1], w.shape[2])
            with torch.no_grad():
                lin.weight.copy_(w[k].T)
                lin.bias.copy_(bias[k, 0])
            layers.append(lin)
            if i < len(self.weights) - 1:
                layers.append(nn.ReLU())
        return nn.Sequential(*layers)


class CNEP(ConditionalCore):
    """Conditional Neural Expert Processes.

    Parameters
    ----------
    n_experts
        Number of experts ``K`` (>= 1).
    loss_weights
        Coefficients of Eq. 4.2 (:class:`LossWeights`); default the author's.
    rescale_by_experts
        Apply :func:`rescaled_weights` (the author did for every run).
    gamma_to_encoder
        ``True`` (default): the task parameters ``gamma`` enter the encoder and the experts, as
        in every model of the thesis; ``False``: only the experts see them, so the latent and
        the gate read the observations alone (used in notebook 04d).
    Others
        As :class:`lfdbook.models.cnp.CNMP`.
    """

    def __init__(self, d_y: int = 1, d_gamma: int = 0, n_experts: int = 2,
                 encoder_widths=(128, 128), latent_dim: int = 128, decoder_widths=(128, 128),
                 std_floor: float = 1e-4, phase: nn.Module | None = None,
                 loss_weights: LossWeights | None = None, rescale_by_experts: bool = True,
                 gamma_to_encoder: bool = True):
        super().__init__(d_y, d_gamma, encoder_widths, latent_dim, std_floor, phase,
                         gamma_to_encoder)
        self.n_experts = check_positive_int("n_experts", n_experts)
        self.decoder_widths = check_widths("decoder_widths", decoder_widths)
        self.gate = nn.Linear(self.latent_dim, self.n_experts)
        self.experts = ExpertMLP(self.n_experts, self.latent_dim + self.d_phase + self.d_gamma,
                                 self.decoder_widths, 2 * self.d_y)
        if loss_weights is None:
            loss_weights = LossWeights()
        if not isinstance(loss_weights, LossWeights):
            raise TypeError(f"loss_weights must be a LossWeights, got {type(loss_weights)}")
        self.base_weights = loss_weights
        self.rescale_by_experts = bool(rescale_by_experts)
        self.loss_weights = (rescaled_weights(loss_weights, self.n_experts)
                             if self.rescale_by_experts else loss_weights)

    def forward(self, obs_t, obs_y, obs_mask, query_t, obs_gamma=None, query_gamma=None):
        """Every expert's mean and std (B, K, M, d_y) and the gate (B, K)."""
        r = self.encode(obs_t, obs_y, obs_mask, obs_gamma)
        gate = torch.softmax(self.gate(r), dim=-1)
        # experts see [r, phase(t_q), gamma_q]; forward_split avoids repeating r per query
        raw = self.experts.forward_split(r, self._features(query_t, query_gamma))
        mean, std = self.gaussian(raw)
        return mean, std, gate

    def loss(self, batch: Batch):
        mean, std, gate = self(batch.obs_t, batch.obs_y, batch.obs_mask, batch.query_t,
                               batch.obs_gamma, batch.query_gamma)
        return cnep_loss(mean, std, batch.query_y, batch.query_mask, gate, self.loss_weights)

    @staticmethod
    def select(mean, std, gate, mode: str = "wta"):
        """Combine experts: ``"wta"`` takes the argmax expert, ``"moe"`` the gate mixture.

        The mixture's std is that of the Gaussian mixture (law of total variance).
        """
        if mode == "wta":
            idx = gate.argmax(dim=1)
            rows = torch.arange(mean.shape[0])
            return mean[rows, idx], std[rows, idx]
        if mode == "moe":
            g = gate[:, :, None, None]
            mix = (g * mean).sum(dim=1)
            second = (g * (std**2 + mean**2)).sum(dim=1)
            return mix, torch.sqrt((second - mix**2).clamp_min(0.0))
        raise ValueError(f"mode must be 'wta' or 'moe', got {mode!r}")

    def predict_batch(self, batch: Batch, mode: str = "wta") -> torch.Tensor:
        mean, std, gate = self(batch.obs_t, batch.obs_y, batch.obs_mask, batch.query_t,
                               batch.obs_gamma, batch.query_gamma)
        return self.select(mean, std, gate, mode)[0]

    @torch.no_grad()
    def predict(self, obs_t, obs_y, query_t, context=None, *, obs_context=None,
                query_context=None, obs_mask=None, mode: str = "wta") -> Prediction:
        """As :meth:`lfdbook.models.cnp.CNMP.predict`, plus the gate and the chosen expert."""
        if mode not in ("wta", "moe"):
            raise ValueError(f"mode must be 'wta' or 'moe', got {mode!r}")
        mean, std, gate, single = self._conditioned(obs_t, obs_y, query_t, context, obs_context,
                                                    query_context, obs_mask)
        m, s = self.select(mean, std, gate, mode)
        return self._prediction(m, s, gate, single)

    @torch.no_grad()
    def predict_experts(self, obs_t, obs_y, query_t, context=None, *, obs_context=None,
                        query_context=None, obs_mask=None) -> Prediction:
        """Every expert's prediction, not only the chosen one.

        Arguments as :meth:`predict`.  The returned ``mean`` and ``std`` hold all ``K``
        experts: ``(K, M, d_y)`` for one trajectory, ``(B, K, M, d_y)`` for a batch; ``gate``
        and ``expert`` (the argmax) as :meth:`predict`.
        """
        mean, std, gate, single = self._conditioned(obs_t, obs_y, query_t, context, obs_context,
                                                    query_context, obs_mask)
        return self._prediction(mean, std, gate, single)

    def _conditioned(self, obs_t, obs_y, query_t, context, obs_context, query_context,
                     obs_mask):
        """Every expert's mean and std and the gate (tensors) in eval mode, and ``single``."""
        was_training = self.training
        self.eval()
        try:
            obs_t, obs_y, mask, query_t, og, qg, single = self._prepare(
                obs_t, obs_y, query_t, context, obs_context, query_context, obs_mask)
            mean, std, gate = self(obs_t, obs_y, mask, query_t, og, qg)
        finally:
            self.train(was_training)
        return mean, std, gate, single

    def _prediction(self, mean, std, gate, single: bool) -> Prediction:
        expert = gate.argmax(dim=1).numpy()
        return Prediction(self._to_numpy(mean, single), self._to_numpy(std, single),
                          gate=self._to_numpy(gate, single),
                          expert=int(expert[0]) if single else expert)

    def config(self) -> dict:
        w = self.base_weights
        out = {"class": "CNEP", **self._base_config(), "n_experts": self.n_experts,
               "decoder_widths": list(self.decoder_widths),
               "loss_weights": [w.rec, w.batch, w.ind],
               "rescale_by_experts": self.rescale_by_experts}
        if not self.gamma_to_encoder:  # (absent by default: earlier checkpoints still match)
            out["gamma_to_encoder"] = False
        return out


def expert_usage(gate: np.ndarray | torch.Tensor) -> np.ndarray:
    """Fraction of trajectories whose argmax expert is each k (gate (B, K) -> (K,))."""
    g = torch.as_tensor(np.asarray(gate))
    counts = torch.bincount(g.argmax(dim=1), minlength=g.shape[1])
    return (counts / counts.sum()).numpy()


def gate_information(gate) -> float:
    """How well the gate splits a set of demonstrations among its experts, in ``[0, 1]``.

    ``gate``: ``(N, T, K)`` gate probabilities, conditioned on each of ``T`` steps of each of
    ``N`` demonstrations.  Returns the mutual information ``I(D; E) / log K`` between the
    demonstration ``D`` (uniform over the ``N``) and the expert ``E`` that the gate picks at a
    random one of its steps: ``H(E) - H(E | D)``, with ``p(e | d)`` the gate averaged over the
    demonstration's steps.  It is 1 when every expert answers an equal share of the
    demonstrations and each demonstration keeps one expert at every step; it drops when an
    expert is left unused (``H(E)`` below ``log K``) or a demonstration's steps are split among
    experts (``H(E | D)`` above 0).  It needs no labels.
    """
    g = np.asarray(gate, dtype=float)
    if g.ndim != 3:
        raise ValueError(f"gate must be (N demonstrations, T steps, K experts), got shape "
                         f"{g.shape}")
    if g.shape[0] < 1 or g.shape[1] < 1 or g.shape[2] < 2:
        raise ValueError(f"gate needs at least one demonstration, one step and two experts, "
                         f"got shape {g.shape}")
    if not np.isfinite(g).all() or (g < 0).any():
        raise ValueError("gate must hold finite, non-negative probabilities")
    if not np.allclose(g.sum(axis=-1), 1.0, atol=1e-4):
        raise ValueError("gate probabilities must sum to 1 over the experts")

    def entropy(p):
        return -(p * np.log(np.where(p > 0, p, 1.0))).sum(axis=-1)

    per_demo = g.mean(axis=1)  # p(e | d)
    info = entropy(per_demo.mean(axis=0)) - entropy(per_demo).mean()
    return float(np.clip(info / np.log(g.shape[2]), 0.0, 1.0))
