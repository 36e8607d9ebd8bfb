"""The phase inputs of the conditional models: what a network sees of time.

* :class:`LinearPhase` -- normalised time ``t`` itself (CNMP, CNEP; thesis Sections 2, 4).
* :class:`NoPhase` -- no time at all (the navigation local controller, Section 3.2.2).
* :class:`PositionalEncoding` -- the sinusoidal encoding of Eq. 5.1 (PEMP, Section 5.2).
* :class:`LinearAndPositional` -- both side by side (thesis Section 6.3).

Each module maps ``(..., 1)`` times to ``(..., out_dim)`` features and has a ``config()`` that
:func:`make_phase` turns back into the module (checkpoints store it).
"""

from __future__ import annotations

import torch
from torch import nn

from lfdbook.validation import check_positive_float, check_positive_int

__all__ = ["LinearAndPositional", "LinearPhase", "NoPhase", "PositionalEncoding", "make_phase",
           "step_index_scale"]


class LinearPhase(nn.Module):
    """The linear phase of CNMP: normalised time ``t`` itself (one feature)."""

    out_dim = 1

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        return t

    def config(self) -> dict:
        return {"kind": "linear"}


class NoPhase(nn.Module):
    """No time input at all (zero features): the model sees only its task parameters.

    For CNPs whose input is not time, e.g. the navigation local controller (thesis Section
    3.2.2), whose input X (the relative goal) and task parameter gamma(X) (the relative
    pedestrians) both travel in ``gamma``; the times given to the model are then ignored (they
    must still lie in [0, 1]).
    """

    out_dim = 0

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        return t[..., :0]

    def config(self) -> dict:
        return {"kind": "none"}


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


def make_phase(config: dict | None) -> nn.Module:
    """Rebuild a phase module from its :meth:`config` (used when loading checkpoints)."""
    if config is None or config.get("kind") == "linear":
        return LinearPhase()
    if config.get("kind") == "none":
        return NoPhase()
    if config.get("kind") == "positional":
        return PositionalEncoding(dim=config["dim"], scale=config["scale"],
                                  base=config.get("base", 10000.0))
    if config.get("kind") == "linear+positional":
        return LinearAndPositional(dim=config["dim"], scale=config["scale"],
                                   base=config.get("base", 10000.0))
    raise ValueError(f"unknown phase config {config!r}")
