"""The model registry: a model's ``config()`` dictionary back into the model.

Every model of the book (:class:`~lfdbook.models.cnp.CNMP`, :class:`~lfdbook.models.cnp.FFNN`,
:class:`~lfdbook.models.pemp.PEMP`, :class:`~lfdbook.models.cnep.CNEP`) describes itself with a
JSON-able ``config()``; checkpoints store it beside the weights, and :func:`build_model` is the
one place that turns it into a fresh, untrained model again.
"""

from __future__ import annotations

from torch import nn

from lfdbook.models.cnep import CNEP, LossWeights
from lfdbook.models.cnp import CNMP, FFNN
from lfdbook.models.pemp import PEMP
from lfdbook.models.phases import make_phase

__all__ = ["build_model"]


def build_model(config: dict) -> nn.Module:
    """Construct a model from its ``config()`` dictionary."""
    if not isinstance(config, dict) or "class" not in config:
        raise ValueError(f"a model config is a dict with a 'class' entry, got {config!r}")
    cfg = dict(config)
    kind = cfg.pop("class")
    try:
        if kind == "FFNN":
            return FFNN(**cfg)
        phase_cfg = cfg.pop("phase", None)
        if kind == "CNMP":
            return CNMP(**cfg, phase=make_phase(phase_cfg))
        if kind == "PEMP":
            return PEMP(**cfg, pe_dim=phase_cfg["dim"], pe_scale=phase_cfg["scale"],
                        pe_base=phase_cfg["base"])
        if kind == "CNEP":
            weights = LossWeights(*cfg.pop("loss_weights"))
            return CNEP(**cfg, phase=make_phase(phase_cfg), loss_weights=weights)
    except TypeError as exc:
        raise ValueError(f"model config does not fit {kind}: {exc}") from None
    raise ValueError(f"unknown model class {kind!r} in config")
