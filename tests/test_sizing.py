"""Parameter counts and matched widths (lfdbook.models.sizing)."""

from __future__ import annotations

import pytest
import torch

from lfdbook.models.sizing import n_params, nearest_width, one_layer_width


def _net(n_in: int, width: int, n_out: int) -> torch.nn.Module:
    return torch.nn.Sequential(torch.nn.Linear(n_in, width), torch.nn.ReLU(),
                               torch.nn.Linear(width, n_out))


def test_n_params_counts_every_tensor():
    assert n_params(_net(3, 5, 2)) == (3 + 1) * 5 + (5 + 1) * 2
    with pytest.raises(TypeError, match="module"):
        n_params([1, 2])


@pytest.mark.parametrize("target", [100, 1234, 51_000])
def test_one_layer_width_is_the_nearest_and_agrees_with_the_search(target):
    h = one_layer_width(target, 144, 2)
    gaps = [abs(n_params(_net(144, w, 2)) - target) for w in (max(1, h - 1), h, h + 1)]
    assert gaps[1] == min(gaps)
    assert nearest_width(lambda w: _net(144, w, 2), target, 4 * target) == h
    with pytest.raises(ValueError, match="n_in"):
        one_layer_width(target, 0, 2)
    with pytest.raises(ValueError, match="max_width"):
        nearest_width(lambda w: _net(144, w, 2), target, 0)
