"""Distances to the world's static geometry: circular obstacles and wall segments.

The world (:mod:`lfdbook.nav.world`) has two kinds of static geometry, circles
``[cx, cy, radius]`` (K, 3) and segments ``[x0, y0, x1, y1]`` (W, 4).  The controllers that must
keep clear of them (A* + Elastic Bands, the pipeline's via points and its reach test, the
suites' feasibility checks) measure with the functions here, all vectorised over points and
over geometry:

* :func:`segment_offsets` -- for every point and wall, the vector from the wall's nearest point
  to the point, and its length;
* :func:`static_clearance` -- the free distance from a disc of radius ``radius`` at each point to
  the nearest obstacle or wall surface (negative inside), and which kind is nearest;
* :func:`push_clear` -- points moved straight away from the geometry until they have a given
  clearance (a few projection passes; points that cannot be freed are reported).

A segment is a wall of zero thickness: a disc of radius ``r`` touches it when its centre is
closer than ``r`` to the segment, the world's collision rule.
"""

from __future__ import annotations

import numpy as np

from lfdbook.nav.sfm import check_obstacles, check_walls
from lfdbook.validation import as_array, check_positive_float, check_positive_int

__all__ = ["push_clear", "segment_offsets", "static_clearance"]

_EPS = 1e-12


def _points(points) -> np.ndarray:
    return as_array("points", points, ndim=(1, 2), last_dim=2, allow_empty=True).reshape(-1, 2)


def segment_offsets(points, walls) -> tuple[np.ndarray, np.ndarray]:
    """Vectors from each wall's nearest point to each point, and their lengths.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (2,)
    walls : array_like, shape (W, 4)
        Segments ``[x0, y0, x1, y1]``; ``W`` may be 0.

    Returns
    -------
    offsets : ndarray, shape (N, W, 2)
    distances : ndarray, shape (N, W)
    """
    p = _points(points)
    w = check_walls(walls)
    return _segment_offsets(p, w)


def _segment_offsets(p: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, ab = w[:, :2], w[:, 2:] - w[:, :2]
    len2 = np.maximum(np.einsum("jk,jk->j", ab, ab), _EPS)
    ap = p[:, None, :] - a[None, :, :]
    s = np.clip(np.einsum("ijk,jk->ij", ap, ab) / len2, 0.0, 1.0)
    d = ap - s[:, :, None] * ab[None, :, :]
    return d, np.sqrt(np.einsum("ijk,ijk->ij", d, d))


def static_clearance(points, obstacles=None, walls=None, radius: float = 0.0
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Free distance from a disc at each point to the nearest static surface.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (2,)
        Disc centres [m].
    obstacles : array_like, shape (K, 3), optional
        Circles ``[cx, cy, radius]``.
    walls : array_like, shape (W, 4), optional
        Segments ``[x0, y0, x1, y1]``.
    radius : float, default 0
        The disc's radius (the robot's, for the world's collision rule).

    Returns
    -------
    clearance : ndarray, shape (N,)
        ``min(centre distance to a circle - its radius, distance to a segment) - radius``;
        negative means overlap (a collision in the world), ``inf`` without any geometry.
    kind : ndarray of str, shape (N,)
        ``"obstacle"`` or ``"wall"``: which kind is nearest (``""`` without any geometry).
    """
    p = _points(points)
    obst, w = check_obstacles(obstacles), check_walls(walls)
    radius = check_positive_float("radius", radius, allow_zero=True)
    return _clearance(p, obst, w, radius)


def _clearance(p, obst, w, radius):
    n = p.shape[0]
    c_obst = np.full(n, np.inf)
    c_wall = np.full(n, np.inf)
    if obst.shape[0]:
        d = np.hypot(p[:, None, 0] - obst[None, :, 0], p[:, None, 1] - obst[None, :, 1])
        c_obst = (d - obst[None, :, 2]).min(axis=1)
    if w.shape[0]:
        c_wall = _segment_offsets(p, w)[1].min(axis=1)
    kind = np.where(c_wall <= c_obst, "wall", "obstacle")
    kind = np.where(np.isfinite(np.minimum(c_obst, c_wall)), kind, "")
    return np.minimum(c_obst, c_wall) - radius, kind


def push_clear(points, obstacles=None, walls=None, clearance: float = 0.0, *,
               passes: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Move points away from the geometry until a disc of ``clearance`` there touches nothing.

    Each pass moves every point that is too close straight away from its nearest surface by
    the missing distance (along the line from the nearest point of the wall or from the
    circle's centre); a point pushed into another surface is treated again in the next pass.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (2,)
    obstacles, walls
        As in :func:`static_clearance`.
    clearance : float
        Wanted distance from each point to every surface [m] (e.g. the robot's radius plus a
        margin).
    passes : int, default 8

    Returns
    -------
    moved : ndarray, shape (N, 2)
        The points, moved where needed (the others unchanged).
    ok : ndarray of bool, shape (N,)
        Whether each point has the clearance at the end (False e.g. in a gap narrower than
        ``2 * clearance``).
    """
    p = _points(points).copy()
    obst, w = check_obstacles(obstacles), check_walls(walls)
    need = check_positive_float("clearance", clearance, allow_zero=True)
    passes = check_positive_int("passes", passes)
    for _ in range(passes):
        gap = np.full(p.shape[0], np.inf)
        away = np.zeros_like(p)
        if obst.shape[0]:
            d = p[:, None, :] - obst[None, :, :2]
            dist = np.hypot(d[..., 0], d[..., 1])
            g = dist - obst[None, :, 2]
            k = np.argmin(g, axis=1)
            rows = np.arange(p.shape[0])
            gap = g[rows, k]
            dk = d[rows, k]
            nk = np.maximum(dist[rows, k], _EPS)[:, None]
            away = np.where(dist[rows, k, None] > _EPS, dk / nk, (1.0, 0.0))
        if w.shape[0]:
            d, dist = _segment_offsets(p, w)
            k = np.argmin(dist, axis=1)
            rows = np.arange(p.shape[0])
            g = dist[rows, k]
            ab = w[k, 2:] - w[k, :2]
            normal = np.stack([-ab[:, 1], ab[:, 0]], axis=-1)
            normal /= np.maximum(np.hypot(normal[:, 0], normal[:, 1]), _EPS)[:, None]
            dirs = np.where(g[:, None] > _EPS, d[rows, k] / np.maximum(g, _EPS)[:, None],
                            normal)
            closer = g < gap
            gap = np.where(closer, g, gap)
            away = np.where(closer[:, None], dirs, away)
        short = gap < need - 1e-9
        if not short.any():
            break
        p[short] += away[short] * (need - gap[short])[:, None]
    ok = _clearance(p, obst, w, 0.0)[0] >= need - 1e-6
    return p, ok
