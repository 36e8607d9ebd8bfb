"""Positional-Encoding Movement Primitives (PEMP), thesis Section 5.2.

PEMP is a CNMP whose phase input is the positional encoding of Eq. 5.1 instead of the linear
time ``t``: column ``j`` of the encoding is

    PE_j(pos) = sin(pos * w_j)  for even j,   cos(pos * w_j)  for odd j,
    w_j = 1 / base ** (2 * floor(j / 2) / dim)

so the network receives a bank of oscillators (a sine and a cosine at each of ``dim / 2``
geometrically spaced frequencies) and can combine them into any rhythm.

What ``pos`` is.  The transformer of Vaswani et al. (and the thesis author's code) feeds the
integer *step index*.  Here the input is normalised time ``t`` in [0, 1] and
``pos = scale * t``.  With ``scale = freq_scale * (n_steps - 1)`` this is exactly the author's
step-index encoding (they used ``freq_scale = 0.2`` and ``dim = 27``), while the model keeps the
same interface as CNMP: it can be queried at any real time, between samples or for trajectories
resampled to another length, without knowing the step count.
"""

from __future__ import annotations

import torch
from torch import nn

from lfdbook.checks import check_positive_float, check_positive_int
from lfdbook.cnp import CNMP


class PositionalEncoding(nn.Module):
    """Eq. 5.1 over ``pos = scale * t``; maps ``(..., 1)`` times to ``(..., dim)`` features."""

    def __init__(self, dim: int = 27, scale: float = 0.2 * 1199, base: float = 10000.0):
        super().__init__()
        self.dim = check_positive_int("dim", dim)
        self.scale = check_positive_float("scale", scale)
        self.base = check_positive_float("base", base)
        j = torch.arange(self.dim)
        freqs = 1.0 / self.base ** ((2 * (j // 2)).double() / self.dim)
        self.register_buffer("freqs", (freqs * self.scale).float(), persistent=False)
        self.register_buffer("is_cos", (j % 2 == 1), persistent=False)

    @property
    def out_dim(self) -> int:
        return self.dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        angle = t * self.freqs  # (..., 1) * (dim,) -> (..., dim)
        return torch.where(self.is_cos, torch.cos(angle), torch.sin(angle))

    def config(self) -> dict:
        return {"kind": "positional", "dim": self.dim, "scale": self.scale, "base": self.base}


class LinearAndPositional(nn.Module):
    """Both phases side by side: ``[t, PE(t)]`` (``1 + dim`` features).

    The thesis (Section 6.3) suggests giving the network the linear and the angular phase
    together so that it can use the linear one for the non-periodic dimensions of a skill and
    the encoding for the rhythmic ones. Arguments as :class:`PositionalEncoding`.
    """

    def __init__(self, dim: int = 27, scale: float = 0.2 * 1199, base: float = 10000.0):
        super().__init__()
        self.encoding = PositionalEncoding(dim, scale, base)

    @property
    def out_dim(self) -> int:
        return 1 + self.encoding.dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        return torch.cat([t, self.encoding(t)], dim=-1)

    def config(self) -> dict:
        return {**self.encoding.config(), "kind": "linear+positional"}


def step_index_scale(n_steps: int, freq_scale: float = 0.2) -> float:
    """The ``scale`` that reproduces the author's encoding of step indices ``0 .. n_steps-1``."""
    return check_positive_float("freq_scale", freq_scale) * (
        check_positive_int("n_steps", n_steps, minimum=2) - 1)


class PEMP(CNMP):
    """A CNMP with the positional-encoding phase (all other arguments as :class:`CNMP`).

    Parameters
    ----------
    pe_dim, pe_scale, pe_base
        Dimension, position scale and base of :class:`PositionalEncoding`.
    """

    def __init__(self, d_y: int = 1, d_gamma: int = 0, encoder_widths=(256, 256),
                 latent_dim: int = 256, decoder_widths=(256, 256), std_floor: float = 1e-4,
                 pe_dim: int = 27, pe_scale: float = 0.2 * 1199, pe_base: float = 10000.0,
                 nll_beta: float = 0.0):
        super().__init__(d_y, d_gamma, encoder_widths, latent_dim, decoder_widths, std_floor,
                         phase=PositionalEncoding(pe_dim, pe_scale, pe_base), nll_beta=nll_beta)

    def config(self) -> dict:
        cfg = super().config()
        cfg["class"] = "PEMP"
        return cfg
