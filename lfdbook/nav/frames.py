"""Egocentric frames of navigation tasks: the one set of frame maps of the navigation layer.

A task's egocentric frame has its origin at the start and +x pointing at the goal (+y to its
left).  The global dataset (:func:`lfdbook.nav.demonstrations.to_global_frame`), the global
planners (:class:`lfdbook.nav.global_controller.PlanningFrame`), the bimodal set of
:mod:`lfdbook.chapters.global_cnep` and the robot-centric SCAND clips
(:func:`lfdbook.nav.scand.egocentric`) all map through these functions:

* :func:`rotation` -- the rotation ``R`` that turns ``goal - start`` onto +x, for one task
  ((2,) -> (2, 2)) or a batch ((B, 2) -> (B, 2, 2));
* :func:`to_frame` -- world points into a frame: ``R (p - origin)``;
* :func:`from_frame` -- back to the world: ``R^T q + origin``;
* :func:`std_from_frame` -- per-axis standard deviations of a Gaussian with independent
  frame axes, as world-axis marginals: ``sqrt(sum_j R[j, i]^2 s_j^2)``.

Each map takes one frame (``rot`` (2, 2), ``origin`` (2,), points (..., 2)) or a batch of
frames (``rot`` (B, 2, 2), ``origin`` (B, 2), points (B, N, 2)).  With ``vectors=True`` the
inputs are directions or velocities: rotated, not shifted.

Arithmetic
    The results are exactly those the navigation code computed before these maps were shared,
    bit for bit, so the cached demonstrations and trained planners stay valid: one frame maps
    with a matrix product (``(p - origin) @ R.T``), a batch with ``numpy.einsum``; the norm of
    ``goal - start`` is :func:`math.hypot` for one task and :func:`numpy.hypot` for a batch.
    The two norms can differ in the last bit (for roughly one pair in 200), so
    ``rotation(s, g)`` and ``rotation(s[None], g[None])[0]`` agree to one ulp, not always
    exactly.

The module needs NumPy only.
"""

from __future__ import annotations

import math

import numpy as np

from lfdbook.validation import as_array

__all__ = ["from_frame", "rotation", "std_from_frame", "to_frame"]

#: Start-goal distance [m] below which the egocentric frame is undefined.
MIN_DISTANCE = 1e-12


def rotation(start, goal) -> np.ndarray:
    """The rotation that turns ``goal - start`` onto +x.

    Parameters
    ----------
    start, goal
        (2,) one task, or (B, 2) a batch of tasks (world coordinates).

    Returns
    -------
    numpy.ndarray
        ``[[c, s], [-s, c]]`` with ``(c, s)`` the unit vector from start to goal: (2, 2) for
        one task, (B, 2, 2) for a batch.

    Raises
    ------
    ValueError
        When start and goal coincide (for some task of a batch): the frame is undefined.
    """
    start = as_array("start", start, ndim=(1, 2), last_dim=2)
    goal = as_array("goal", goal, ndim=(1, 2), last_dim=2)
    if goal.shape != start.shape:
        raise ValueError(f"goal must have shape {start.shape} (as start), got {goal.shape}")
    d = goal - start
    if d.ndim == 1:
        norm = math.hypot(d[0], d[1])
        if norm < MIN_DISTANCE:
            raise ValueError("start and goal coincide: the egocentric frame is undefined")
        c, s = d[0] / norm, d[1] / norm
        return np.array([[c, s], [-s, c]])
    norm = np.hypot(d[:, 0], d[:, 1])
    if np.any(norm < MIN_DISTANCE):
        raise ValueError("starts and goals coincide for some task: the egocentric frame is "
                         "undefined")
    c, s = d[:, 0] / norm, d[:, 1] / norm
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], axis=1)


def _frames(points, origin, rot, *, vectors: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if not isinstance(vectors, bool):
        raise TypeError(f"vectors must be a bool, got {vectors!r}")
    rot = as_array("rot", rot, ndim=(2, 3), last_dim=2)
    if rot.shape[-2] != 2:
        raise ValueError(f"rot must have shape (2, 2) or (B, 2, 2), got {rot.shape}")
    p = as_array("points", points, ndim=tuple(range(1, 9)), last_dim=2, allow_empty=True)
    if rot.ndim == 2:
        origin = as_array("origin", origin, ndim=1, last_dim=2)
        return p, origin, rot
    b = rot.shape[0]
    origin = as_array("origin", origin, ndim=2, last_dim=2)
    if origin.shape[0] != b:
        raise ValueError(f"origin must have shape ({b}, 2) for {b} frames, got {origin.shape}")
    if p.ndim != 3 or p.shape[0] != b:
        raise ValueError(f"points must have shape ({b}, N, 2) for {b} frames, got {p.shape}")
    return p, origin, rot


def to_frame(points, origin, rot, *, vectors: bool = False) -> np.ndarray:
    """World points (or vectors) in the frame of ``origin`` and ``rot``: ``R (p - origin)``.

    Parameters
    ----------
    points
        (..., 2) for one frame, (B, N, 2) for a batch of frames.
    origin
        (2,) or (B, 2): the frame's origin in world coordinates (e.g. the start).
    rot
        (2, 2) or (B, 2, 2), e.g. from :func:`rotation`.
    vectors
        Rotate only (directions, velocities).
    """
    p, origin, rot = _frames(points, origin, rot, vectors=vectors)
    if rot.ndim == 2:
        return (p if vectors else p - origin) @ rot.T
    return np.einsum("bij,bnj->bni", rot, p if vectors else p - origin[:, None, :])


def from_frame(points, origin, rot, *, vectors: bool = False) -> np.ndarray:
    """Inverse of :func:`to_frame`: frame points back in world coordinates, ``R^T q + origin``.

    Shapes as :func:`to_frame`.
    """
    p, origin, rot = _frames(points, origin, rot, vectors=vectors)
    if rot.ndim == 2:
        out = p @ rot
        return out if vectors else out + origin
    out = np.einsum("bji,bnj->bni", rot, p)
    return out if vectors else out + origin[:, None, :]


def std_from_frame(std, rot) -> np.ndarray:
    """World-axis standard deviations of independent per-axis ``std`` given in a frame.

    The marginal of world axis ``i`` is ``sqrt(sum_j R[j, i]^2 std_j^2)``.  ``std`` (..., 2)
    with ``rot`` (2, 2), or (B, N, 2) with ``rot`` (B, 2, 2).
    """
    origin = np.zeros(np.shape(rot)[:-2] + (2,))
    s, _, rot = _frames(std, origin, rot, vectors=True)
    if np.any(s < 0):
        raise ValueError("std must not be negative")
    if rot.ndim == 2:
        return np.sqrt(s ** 2 @ rot ** 2)
    return np.sqrt(np.einsum("bji,bnj->bni", rot ** 2, s ** 2))
