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

from lfdbook.models.cnp import CNMP
from lfdbook.models.phases import PositionalEncoding

__all__ = ["PEMP"]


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
