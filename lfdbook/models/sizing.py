"""Parameter counts and parameter-matched widths.

The book compares networks of equal size: a CNMP whose query network is widened until it has as
many parameters as the CNEP it is compared with (Chapter 4), the encodings of Chapter 6 at equal
parameter counts.  :func:`n_params` counts; :func:`one_layer_width` solves for the width of a
one-hidden-layer network in closed form; :func:`nearest_width` searches the width of any network
that grows with its width.
"""

from __future__ import annotations

from collections.abc import Callable

from lfdbook.validation import check_positive_int

__all__ = ["n_params", "nearest_width", "one_layer_width"]


def n_params(module) -> int:
    """Number of parameters of a ``torch.nn.Module`` (every tensor of ``module.parameters()``)."""
    if not hasattr(module, "parameters"):
        raise TypeError(f"module must be a torch.nn.Module, got {type(module).__name__}")
    return sum(p.numel() for p in module.parameters())


def one_layer_width(target: int, n_in: int, n_out: int) -> int:
    """Width ``h`` of a one-hidden-layer network with about ``target`` parameters.

    Such a network on ``n_in`` inputs with ``n_out`` outputs has
    ``(n_in + 1) h + (h + 1) n_out = (n_in + 1 + n_out) h + n_out`` parameters, so ``h`` is the
    nearest integer to ``(target - n_out) / (n_in + 1 + n_out)`` (at least 1).
    """
    target = check_positive_int("target", target)
    n_in = check_positive_int("n_in", n_in)
    n_out = check_positive_int("n_out", n_out)
    return max(1, round((target - n_out) / (n_in + 1 + n_out)))


def nearest_width(build: Callable[[int], object], target: int, max_width: int) -> int:
    """The width in ``[1, max_width]`` whose network ``build(width)`` has the parameter count
    nearest to ``target``.

    The count must grow with the width; a bisection finds the crossing and its neighbours are
    checked.
    """
    target = check_positive_int("target", target)
    max_width = check_positive_int("max_width", max_width)
    best, best_gap = 1, float("inf")
    lo, hi = 1, max_width
    while lo <= hi:
        mid = (lo + hi) // 2
        count = n_params(build(mid))
        if abs(count - target) < best_gap:
            best, best_gap = mid, abs(count - target)
        if count < target:
            lo = mid + 1
        else:
            hi = mid - 1
    for w in (best - 1, best + 1):  # the neighbours of the last probe
        if w >= 1 and abs(n_params(build(w)) - target) < best_gap:
            best, best_gap = w, abs(n_params(build(w)) - target)
    return best
