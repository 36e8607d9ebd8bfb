"""A classical navigation baseline: A* on an occupancy grid plus Elastic Bands.

Thesis Section 3.3.4 compares the learned social-navigation pipeline with a "traditional"
planner: A* as the global planner (Hart, Nilsson & Raphael, 1968) and Elastic Bands as the
local planner (Quinlan & Khatib, 1993).  This module is a self-contained, numpy-only version of
that baseline.  It knows nothing about the simulator: every input is a plain array.

The three layers are

* :class:`OccupancyGrid` -- a boolean grid rasterised from circles (pedestrians, obstacles)
  and wall segments, each grown by an inflation distance so that the robot can be planned as a
  point;
* :func:`astar` -- grid search with an octile heuristic and optional line-of-sight shortening;
* :class:`ElasticBand` -- the A* path turned into a chain of overlapping free-space "bubbles"
  that contracts like a rubber band and is pushed away from obstacles (and walls) as they move;

and :class:`AStarElasticBandsController` ties them together as a velocity controller.

References
----------
.. [1] P. E. Hart, N. J. Nilsson and B. Raphael, "A formal basis for the heuristic determination
   of minimum cost paths", IEEE Transactions on Systems Science and Cybernetics 4(2),
   pp. 100-107, 1968.
.. [2] S. Quinlan and O. Khatib, "Elastic bands: connecting path planning and control",
   Proc. IEEE International Conference on Robotics and Automation, pp. 802-807, 1993.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from lfdbook.nav.geometry import segment_offsets
from lfdbook.nav.sfm import check_walls
from lfdbook.validation import as_array, check_bool, check_positive_float, check_positive_int

__all__ = [
    "AStarElasticBandsController",
    "ElasticBand",
    "NoPathError",
    "OccupancyGrid",
    "astar",
    "path_length",
]

_SQRT2 = math.sqrt(2.0)


class NoPathError(RuntimeError):
    """Raised by :func:`astar` when the goal cell cannot be reached from the start cell."""


# ---------------------------------------------------------------------------------------------
# small helpers
# ---------------------------------------------------------------------------------------------

def _check_bounds(name: str, bounds) -> tuple[float, float, float, float]:
    b = as_array(name, bounds, ndim=1)
    if b.shape != (4,):
        raise ValueError(f"{name} must be (xmin, xmax, ymin, ymax), got shape {b.shape}")
    xmin, xmax, ymin, ymax = (float(v) for v in b)
    if not (xmax > xmin and ymax > ymin):
        raise ValueError(f"{name} must satisfy xmin < xmax and ymin < ymax, got {_fmt(b)}")
    return xmin, xmax, ymin, ymax


def _check_circles(centres_name: str, centres, radii_name: str, radii):
    """Centres (P, 2) and radii (P,) (a scalar radius is broadcast); P may be 0."""
    c = as_array(centres_name, centres, ndim=2, last_dim=2, allow_empty=True)
    r = as_array(radii_name, radii, ndim=(0, 1), allow_empty=True)
    if r.ndim == 0:
        r = np.full(len(c), float(r))
    if r.shape != (len(c),):
        raise ValueError(f"{radii_name} must have shape ({len(c)},) to match {centres_name}, "
                         f"got {r.shape}")
    if np.any(r < 0):
        raise ValueError(f"{radii_name} must be >= 0")
    return c, r


def _fmt(p) -> str:
    return "(" + ", ".join(f"{float(v):g}" for v in p) + ")"


def _row_norms(a: np.ndarray) -> np.ndarray:
    return np.hypot(a[:, 0], a[:, 1])


def path_length(path) -> float:
    """Total Euclidean length of a polyline.

    Parameters
    ----------
    path : array_like, shape (N, 2)
        Way-points; a single point has length 0.

    Returns
    -------
    float
    """
    p = as_array("path", path, ndim=2, last_dim=2)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _circle_terms(points: np.ndarray, centres: np.ndarray, reach: np.ndarray,
                  influence: float) -> tuple[np.ndarray, np.ndarray]:
    """Clearance of each point and the summed repulsion direction, vectorised over both axes.

    ``reach`` is the centre distance at which a point touches each circle (obstacle radius plus
    robot radius), so clearance 0 means contact.  The repulsion of Quinlan & Khatib [2] is
    ``(influence - clearance) * grad(clearance)`` for every circle within the influence zone.
    """
    n = len(points)
    if len(centres) == 0:
        return np.full(n, np.inf), np.zeros((n, 2))
    diff = points[:, None, :] - centres[None, :, :]
    dist = np.hypot(diff[..., 0], diff[..., 1])
    gap = dist - reach[None, :]
    clearance = gap.min(axis=1)
    weight = np.maximum(influence - gap, 0.0) / np.maximum(dist, 1e-9)
    repulsion = np.einsum("np,npk->nk", weight, diff)
    return clearance, repulsion


def _wall_terms(points: np.ndarray, walls: np.ndarray, robot_radius: float,
                influence: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_circle_terms` for wall segments: the clearance of a robot disc at each point is
    its distance to the nearest segment minus ``robot_radius``, and each segment within the
    influence zone pushes along the line from its nearest point."""
    diff, dist = segment_offsets(points, walls)                 # (N, W, 2), (N, W)
    gap = dist - robot_radius
    weight = np.maximum(influence - gap, 0.0) / np.maximum(dist, 1e-9)
    return gap.min(axis=1), np.einsum("nw,nwk->nk", weight, diff)


# ---------------------------------------------------------------------------------------------
# occupancy grid
# ---------------------------------------------------------------------------------------------

class OccupancyGrid:
    """A 2-D boolean occupancy grid over a rectangular arena.

    Cell ``(i, j)`` covers ``[xmin + i*res, xmin + (i+1)*res) x [ymin + j*res, ymin + (j+1)*res)``
    and is stored at ``occupied[i, j]`` (first index along x).  A cell counts as occupied when
    its centre is occupied, which is how :meth:`from_circles` rasterises.

    Parameters
    ----------
    bounds : sequence of 4 floats
        ``(xmin, xmax, ymin, ymax)`` in metres.
    resolution : float
        Cell side in metres.  The grid has ``ceil((xmax - xmin) / resolution)`` columns (and
        likewise rows), so it may overhang ``xmax``/``ymax`` by less than one cell.
    occupied : array_like of bool, shape (nx, ny), optional
        Initial occupancy; all free when omitted.

    Notes
    -----
    In thesis Section 3.3.4 the baseline's global planner runs on such a map; here obstacles
    are grown by the robot radius (plus a safety margin) so that A* can treat the robot as a
    point (configuration space).
    """

    def __init__(self, bounds, resolution, occupied=None):
        self.bounds = _check_bounds("bounds", bounds)
        self.resolution = check_positive_float("resolution", resolution)
        xmin, xmax, ymin, ymax = self.bounds
        nx = max(1, int(math.ceil((xmax - xmin) / self.resolution - 1e-9)))
        ny = max(1, int(math.ceil((ymax - ymin) / self.resolution - 1e-9)))
        if occupied is None:
            self.occupied = np.zeros((nx, ny), dtype=bool)
        else:
            occ = np.asarray(occupied)
            if occ.dtype != np.bool_:
                raise TypeError(f"occupied must be a boolean array, got dtype {occ.dtype}")
            if occ.shape != (nx, ny):
                raise ValueError(f"occupied must have shape {(nx, ny)} for these bounds and "
                                 f"resolution, got {occ.shape}")
            self.occupied = occ.copy()

    @property
    def shape(self) -> tuple[int, int]:
        """``(nx, ny)``: the number of cells along x and along y."""
        return self.occupied.shape

    @classmethod
    def from_circles(cls, bounds, resolution, centres, radii, inflation=0.0, *,
                     border=0.0, walls=None) -> OccupancyGrid:
        """Rasterise discs and wall segments, each grown by ``inflation``.

        A cell is occupied when its centre lies within ``radius + inflation`` of some centre
        (closed disc), or within ``inflation`` of some wall segment.  The work is vectorised
        over cells (circles and walls are processed in blocks so memory stays bounded).

        Parameters
        ----------
        bounds : sequence of 4 floats
            ``(xmin, xmax, ymin, ymax)``.
        resolution : float
            Cell side in metres.
        centres : array_like, shape (P, 2)
            Circle centres; ``P`` may be 0.
        radii : array_like, shape (P,) or scalar
            Circle radii (>= 0).
        inflation : float, default 0
            Extra distance added to every radius, typically the robot radius plus a margin.
        border : float, default 0
            Cells whose centre is closer than this to the arena boundary are occupied too
            (use it when the arena walls are physical).
        walls : array_like, shape (W, 4), optional
            Wall segments ``[x0, y0, x1, y1]`` (zero thickness), grown by ``inflation``.

        Returns
        -------
        OccupancyGrid
        """
        grid = cls(bounds, resolution)
        c, r = _check_circles("centres", centres, "radii", radii)
        inflation = check_positive_float("inflation", inflation, allow_zero=True)
        border = check_positive_float("border", border, allow_zero=True)
        w = check_walls(walls)
        xs, ys = grid.cell_centres_x, grid.cell_centres_y
        reach2 = (r + inflation) ** 2
        block = max(1, 2_000_000 // max(1, xs.size * ys.size))
        occ = grid.occupied
        for k in range(0, len(c), block):  # blocks of circles; each block vectorised over cells
            dx2 = (xs[None, :] - c[k:k + block, 0:1]) ** 2          # (B, nx)
            dy2 = (ys[None, :] - c[k:k + block, 1:2]) ** 2          # (B, ny)
            inside = dx2[:, :, None] + dy2[:, None, :] <= reach2[k:k + block, None, None]
            occ |= inside.any(axis=0)
        if w.shape[0]:
            cells = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
            block = max(1, 2_000_000 // max(1, cells.shape[0]))
            near = np.zeros(cells.shape[0], dtype=bool)
            for k in range(0, w.shape[0], block):
                near |= (segment_offsets(cells, w[k:k + block])[1] <= inflation).any(axis=1)
            occ |= near.reshape(occ.shape)
        if border > 0:
            xmin, xmax, ymin, ymax = grid.bounds
            near_x = np.minimum(xs - xmin, xmax - xs) < border
            near_y = np.minimum(ys - ymin, ymax - ys) < border
            occ |= near_x[:, None] | near_y[None, :]
        return grid

    @property
    def cell_centres_x(self) -> np.ndarray:
        """x coordinates of the cell centres, shape (nx,)."""
        return self.bounds[0] + (np.arange(self.shape[0]) + 0.5) * self.resolution

    @property
    def cell_centres_y(self) -> np.ndarray:
        """y coordinates of the cell centres, shape (ny,)."""
        return self.bounds[2] + (np.arange(self.shape[1]) + 0.5) * self.resolution

    def world_to_cell(self, xy) -> np.ndarray:
        """Integer cell indices ``(i, j)`` of world points.

        Parameters
        ----------
        xy : array_like, shape (2,) or (N, 2)

        Returns
        -------
        ndarray of int, same shape as ``xy``
            Not clipped: points outside the grid give indices outside ``[0, nx) x [0, ny)``
            (use :meth:`contains`).  Points exactly on ``xmax``/``ymax`` map to the last cell.
        """
        p = as_array("xy", xy, ndim=(1, 2), last_dim=2)
        idx = np.floor((p - np.array([self.bounds[0], self.bounds[2]])) / self.resolution)
        idx = idx.astype(np.int64)
        on_edge = (p[..., 0] == self.bounds[1]) & (idx[..., 0] == self.shape[0])
        idx[..., 0] = np.where(on_edge, self.shape[0] - 1, idx[..., 0])
        on_edge = (p[..., 1] == self.bounds[3]) & (idx[..., 1] == self.shape[1])
        idx[..., 1] = np.where(on_edge, self.shape[1] - 1, idx[..., 1])
        return idx

    def cell_to_world(self, ij) -> np.ndarray:
        """World coordinates of cell centres.

        Parameters
        ----------
        ij : array_like of int, shape (2,) or (N, 2)

        Returns
        -------
        ndarray, shape like ``ij``
        """
        c = as_array("ij", ij, ndim=(1, 2), last_dim=2)
        if np.any(c != np.round(c)):
            raise ValueError("ij must hold integer cell indices")
        return np.array([self.bounds[0], self.bounds[2]]) + (c + 0.5) * self.resolution

    def contains(self, xy) -> np.ndarray | bool:
        """Whether world points fall inside the grid (a bool, or a bool array for (N, 2))."""
        idx = self.world_to_cell(xy)
        inside = ((idx[..., 0] >= 0) & (idx[..., 0] < self.shape[0])
                  & (idx[..., 1] >= 0) & (idx[..., 1] < self.shape[1]))
        return bool(inside) if inside.ndim == 0 else inside

    def is_free(self, xy) -> np.ndarray | bool:
        """Whether world points lie in free cells; points outside the grid are not free.

        Parameters
        ----------
        xy : array_like, shape (2,) or (N, 2)

        Returns
        -------
        bool or ndarray of bool, shape (N,)
        """
        idx = self.world_to_cell(xy)
        return self._free_idx(idx)

    def _free_idx(self, idx: np.ndarray):
        nx, ny = self.shape
        inside = (idx[..., 0] >= 0) & (idx[..., 0] < nx) & (idx[..., 1] >= 0) & (idx[..., 1] < ny)
        i = np.clip(idx[..., 0], 0, nx - 1)
        j = np.clip(idx[..., 1], 0, ny - 1)
        free = inside & ~self.occupied[i, j]
        return bool(free) if free.ndim == 0 else free

    def segment_is_free(self, p, q) -> bool:
        """Whether the straight segment from ``p`` to ``q`` crosses only free cells.

        The segment is sampled every quarter cell, which is the line-of-sight test used to
        shorten A* paths.
        """
        p = as_array("p", p, ndim=1, last_dim=2)
        q = as_array("q", q, ndim=1, last_dim=2)
        return bool(self._visible(p, q[None, :])[0])

    def _visible(self, p: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """Line of sight from one point ``p`` to each of ``qs`` (M, 2), vectorised."""
        lengths = np.linalg.norm(qs - p, axis=1)
        n = int(math.ceil(lengths.max() / (0.25 * self.resolution))) + 1 if len(qs) else 1
        t = np.linspace(0.0, 1.0, max(n, 2))
        pts = p + t[None, :, None] * (qs - p)[:, None, :]           # (M, n, 2)
        origin = np.array([self.bounds[0], self.bounds[2]])
        idx = np.floor((pts - origin) / self.resolution).astype(np.int64)
        return self._free_idx(idx).all(axis=1)


# ---------------------------------------------------------------------------------------------
# A*
# ---------------------------------------------------------------------------------------------

def _snap(grid: OccupancyGrid, name: str, xy: np.ndarray, snap_radius: float | None):
    """The cell of ``xy``, or the nearest free cell within ``snap_radius`` when it is occupied."""
    if not grid.contains(xy):
        raise ValueError(f"{name} {_fmt(xy)} lies outside the grid bounds {_fmt(grid.bounds)}")
    cell = grid.world_to_cell(xy)
    if not grid.occupied[cell[0], cell[1]]:
        return cell
    if snap_radius is None:
        raise ValueError(f"{name} {_fmt(xy)} lies in an occupied (inflated) cell; pass "
                         f"snap_radius to move it to the nearest free cell")
    k = int(math.ceil(snap_radius / grid.resolution)) + 1
    nx, ny = grid.shape
    i0, i1 = max(cell[0] - k, 0), min(cell[0] + k + 1, nx)
    j0, j1 = max(cell[1] - k, 0), min(cell[1] + k + 1, ny)
    free = ~grid.occupied[i0:i1, j0:j1]
    d2 = ((grid.cell_centres_x[i0:i1, None] - xy[0]) ** 2
          + (grid.cell_centres_y[None, j0:j1] - xy[1]) ** 2)
    d2 = np.where(free & (d2 <= snap_radius ** 2), d2, np.inf)
    flat = int(np.argmin(d2))
    if not np.isfinite(d2.flat[flat]):
        raise ValueError(f"{name} {_fmt(xy)} is occupied and no free cell lies within "
                         f"snap_radius={snap_radius}")
    a, b = np.unravel_index(flat, d2.shape)
    return np.array([i0 + a, j0 + b])


def _shorten(grid: OccupancyGrid, pts: np.ndarray) -> np.ndarray:
    """Greedy line-of-sight pruning ("string pulling"): from each kept point jump to the
    farthest later point it can see; a point that sees nothing keeps its successor."""
    keep = [0]
    i, n = 0, len(pts)
    while i < n - 1:
        vis = grid._visible(pts[i], pts[i + 1:])
        later = np.flatnonzero(vis)
        i = i + 1 + (int(later[-1]) if later.size else 0)
        keep.append(i)
    return pts[keep]


def astar(grid: OccupancyGrid, start_xy, goal_xy, *, connectivity: int = 8, shorten: bool = True,
          snap_radius: float | None = None) -> np.ndarray:
    """Shortest grid path between two world points with A* (Hart, Nilsson & Raphael 1968).

    The global planner of the thesis baseline (Section 3.3.4).  Nodes are the free cells of
    ``grid``; moves go to the 4 or 8 neighbouring cells with cost equal to the distance between
    cell centres.  Diagonal moves may not cut the corner of an occupied cell.  The heuristic is
    the octile distance for 8-connectivity and the Manhattan distance for 4-connectivity, both
    admissible and consistent, so the grid path is optimal; ties are broken towards the goal.

    Parameters
    ----------
    grid : OccupancyGrid
        Occupancy in configuration space (obstacles already inflated by the robot radius).
    start_xy, goal_xy : array_like, shape (2,)
        World points inside the grid bounds.
    connectivity : {4, 8}, default 8
    shorten : bool, default True
        Prune the cell path by line of sight (greedy string pulling on the grid): the result
        keeps only the corners needed to stay in free cells.
    snap_radius : float, optional
        What to do when the start or the goal lies in an occupied cell.  ``None`` (default):
        raise ``ValueError``.  A distance: search from the nearest free cell within that
        distance instead (``ValueError`` if there is none).  The returned path still begins at
        ``start_xy`` and ends at ``goal_xy``, so its first or last segment then crosses the
        inflated zone -- which is acceptable when the inflation includes a safety margin, as in
        :class:`AStarElasticBandsController`.

    Returns
    -------
    ndarray, shape (N, 2)
        World way-points from ``start_xy`` to ``goal_xy`` (cell centres in between).

    Raises
    ------
    NoPathError
        If the goal's cell is not reachable from the start's cell.
    ValueError
        Bad arguments, start/goal outside the grid, or occupied without snapping.
    """
    if not isinstance(grid, OccupancyGrid):
        raise TypeError(f"grid must be an OccupancyGrid, got {type(grid).__name__}")
    start = as_array("start_xy", start_xy, ndim=1, last_dim=2)
    goal = as_array("goal_xy", goal_xy, ndim=1, last_dim=2)
    if isinstance(connectivity, bool) or connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity!r}")
    shorten = check_bool("shorten", shorten)
    if snap_radius is not None:
        snap_radius = check_positive_float("snap_radius", snap_radius, allow_zero=True)
    s_cell = _snap(grid, "start_xy", start, snap_radius)
    g_cell = _snap(grid, "goal_xy", goal, snap_radius)

    nx, ny = grid.shape
    w = ny + 2                                   # padded row length: flat index = (i+1)*w + j+1
    padded = np.zeros((nx + 2, ny + 2), dtype=bool)
    padded[1:-1, 1:-1] = ~grid.occupied
    free = padded.ravel().tolist()
    res = grid.resolution
    s = (int(s_cell[0]) + 1) * w + int(s_cell[1]) + 1
    g = (int(g_cell[0]) + 1) * w + int(g_cell[1]) + 1
    gi, gj = divmod(g, w)
    straight = [(w, 0, res), (-w, 0, res), (1, 0, res), (-1, 0, res)]
    moves = [(d, 0, 0, c) for d, _, c in straight]
    if connectivity == 8:
        moves += [(sx * w + sy, sx * w, sy, res * _SQRT2) for sx in (1, -1) for sy in (1, -1)]
    diag_w = res * (_SQRT2 - 2.0)                # octile: res * (dmax + (sqrt2 - 1) dmin)

    di = np.abs(np.arange(nx + 2) - gi)[:, None]
    dj = np.abs(np.arange(ny + 2) - gj)[None, :]
    h_table = res * (di + dj) + (diag_w * np.minimum(di, dj) if connectivity == 8 else 0.0)
    heuristic = h_table.ravel().tolist()

    inf = math.inf
    cost = [inf] * len(free)
    parent = [-1] * len(free)
    closed = bytearray(len(free))
    cost[s] = 0.0
    heap = [(heuristic[s], heuristic[s], s)]
    while heap:
        _, _, n = heapq.heappop(heap)
        if closed[n]:
            continue
        if n == g:
            break
        closed[n] = 1
        cn = cost[n]
        for d, ci, cj, step in moves:
            m = n + d
            if not free[m] or closed[m]:
                continue
            if ci and not (free[n + ci] and free[n + cj]):
                continue                         # no corner cutting past an occupied cell
            cm = cn + step
            if cm < cost[m]:
                cost[m] = cm
                parent[m] = n
                hm = heuristic[m]
                heapq.heappush(heap, (cm + hm, hm, m))
    else:
        raise NoPathError(f"no collision-free grid path from {_fmt(start)} to {_fmt(goal)}")

    cells = []
    n = g
    while n != -1:
        cells.append(divmod(n, w))
        n = parent[n]
    ij = np.array(cells[::-1], dtype=float) - 1.0
    mid = grid.cell_to_world(ij)
    # The exact end points replace their cells' centres; a snapped end keeps the centre of the
    # free cell it was moved to, followed (or preceded) by the exact point.
    if np.array_equal(s_cell, grid.world_to_cell(start)):
        mid = mid[1:]
    if len(mid) and np.array_equal(g_cell, grid.world_to_cell(goal)):
        mid = mid[:-1]
    pts = np.vstack([start[None, :], mid, goal[None, :]])
    if shorten and len(pts) > 2:
        pts = _shorten(grid, pts)
    return pts


# ---------------------------------------------------------------------------------------------
# Elastic band
# ---------------------------------------------------------------------------------------------

def _resample(path: np.ndarray, spacing: float) -> np.ndarray:
    """Points along a polyline at most ``spacing`` apart, keeping all its vertices."""
    seg = np.diff(path, axis=0)
    length = np.linalg.norm(seg, axis=1)
    k = np.maximum(np.ceil(length / spacing).astype(np.int64), 1)   # pieces per segment
    idx = np.repeat(np.arange(len(seg)), k)
    frac = (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)) / np.repeat(k, k)
    pts = path[idx] + frac[:, None] * seg[idx]
    return np.vstack([pts, path[-1:]])


class ElasticBand:
    """An elastic band of overlapping free-space bubbles (Quinlan & Khatib 1993).

    The local planner of the thesis baseline (Section 3.3.4).  The band is a chain of bubble
    centres ``b_0 .. b_{N-1}`` from the robot to the goal.  Each bubble's radius is the clearance
    of the robot disc at that centre (distance to the nearest obstacle surface minus the robot
    radius), capped at ``max_bubble_radius``; a disc of that radius is collision-free, so a band
    whose consecutive bubbles overlap is a collision-free path.

    Every iteration moves the interior bubbles along the sum of

    * the internal *contraction* force ``contraction_gain * (u_prev + u_next)``, with ``u`` the
      unit vectors to the two neighbours (the normalised contraction of Quinlan & Khatib, which
      straightens the band whatever the bubble spacing), and
    * the external *repulsion* ``repulsion_gain * sum_k max(0, influence - rho_k) * grad rho_k``,
      ``rho_k`` being the clearance to obstacle ``k``,

    after removing the component tangent to the band (as Quinlan & Khatib do, so that bubbles
    do not slide along it).  All of this is vectorised over bubbles and obstacles.

    Safety bookkeeping: a bubble moves at most half its radius per iteration, so it stays inside
    its own free disc and can never jump across an obstacle; a move that would make two
    neighbours stop overlapping is halved (and finally undone).  At the end of every
    construction or :meth:`update`, interior bubbles whose neighbours already overlap by a wide
    margin are deleted and bubbles are inserted where neighbours overlap too little.  Iteration
    stops early once no bubble moves by more than a millimetre.

    Parameters
    ----------
    path : array_like, shape (N, 2), N >= 2
        Initial collision-free path, e.g. from :func:`astar`; its end points are the band's.
    obstacle_centres : array_like, shape (P, 2)
        Circle obstacles (pedestrians included); ``P`` may be 0.
    obstacle_radii : array_like, shape (P,) or scalar
    robot_radius : float, default 0.3
    influence : float, default 1.0
        Clearance (m) below which an obstacle repels a bubble.
    contraction_gain : float, default 0.2
        Metres per iteration per unit of normalised contraction force.
    repulsion_gain : float, default 0.6
        Metres per iteration per metre of intrusion into the influence zone.
    max_bubble_radius : float, default 1.0
        Cap on bubble radii in open space, which sets the coarsest bubble spacing.
    min_bubble_radius : float, default 0.02
        Interior bubbles with less clearance make the band invalid (blocked).
    max_bubbles : int, default 400
    bounds : sequence of 4 floats, optional
        ``(xmin, xmax, ymin, ymax)``: interior bubbles are clipped into this box.
    iterations : int, default 20
        Deformation iterations run by the constructor.
    walls : array_like, shape (W, 4), optional
        Static wall segments ``[x0, y0, x1, y1]``: they bound the bubbles' clearance and repel
        the band like the circles (the repulsion along the line from a wall's nearest point).

    Attributes
    ----------
    bubbles : ndarray, shape (N, 2)
    radii : ndarray, shape (N,)
    clearance : ndarray, shape (N,)
        Uncapped clearance of each bubble centre (``inf`` without obstacles).
    valid : bool
        Consecutive bubbles overlap, interior clearance >= ``min_bubble_radius`` and the bubble
        count is within ``max_bubbles``.  The two end bubbles are exempt from the clearance
        test: they are fixed to the robot and to the goal.
    """

    _OVERLAP_INSERT = 0.9   # insert bubbles when |b_i - b_i+1| > 0.9 (r_i + r_i+1)
    _OVERLAP_DELETE = 0.5   # delete b_i when |b_i-1 - b_i+1| < 0.5 (r_i-1 + r_i+1)
    _SETTLED = 1e-3         # stop iterating early once no bubble moves more than this (m)

    def __init__(self, path, obstacle_centres, obstacle_radii, *, robot_radius=0.3,
                 influence=1.0, contraction_gain=0.2, repulsion_gain=0.6, max_bubble_radius=1.0,
                 min_bubble_radius=0.02, max_bubbles=400, bounds=None, iterations=20,
                 walls=None):
        p = as_array("path", path, ndim=2, last_dim=2)
        if len(p) < 2:
            raise ValueError(f"path must hold at least 2 points, got shape {p.shape}")
        self.robot_radius = check_positive_float("robot_radius", robot_radius, allow_zero=True)
        self.influence = check_positive_float("influence", influence)
        self.contraction_gain = check_positive_float("contraction_gain", contraction_gain,
                                                     allow_zero=True)
        self.repulsion_gain = check_positive_float("repulsion_gain", repulsion_gain,
                                                   allow_zero=True)
        self.max_bubble_radius = check_positive_float("max_bubble_radius", max_bubble_radius)
        self.min_bubble_radius = check_positive_float("min_bubble_radius", min_bubble_radius)
        if self.min_bubble_radius >= self.max_bubble_radius:
            raise ValueError("min_bubble_radius must be smaller than max_bubble_radius")
        self.max_bubbles = check_positive_int("max_bubbles", max_bubbles, minimum=2)
        self.bounds = None if bounds is None else _check_bounds("bounds", bounds)
        iterations = check_positive_int("iterations", iterations, minimum=0)
        self._walls = check_walls(walls)
        self._set_obstacles(obstacle_centres, obstacle_radii)
        b = _resample(p, self.max_bubble_radius)
        self._b = b
        self._clr, self._rep = self._terms(b)
        self._valid = True
        self._insert()
        self._iterate(iterations)

    # -- state ---------------------------------------------------------------------------------
    @property
    def bubbles(self) -> np.ndarray:
        """Bubble centres, shape (N, 2) (a copy)."""
        return self._b.copy()

    @property
    def clearance(self) -> np.ndarray:
        """Clearance of the robot disc at each bubble centre, shape (N,) (a copy)."""
        return self._clr.copy()

    @property
    def radii(self) -> np.ndarray:
        """Bubble radii: clearance capped at ``max_bubble_radius`` and floored at 0."""
        return np.minimum(np.maximum(self._clr, 0.0), self.max_bubble_radius)

    @property
    def valid(self) -> bool:
        """Whether the band is a collision-free chain of overlapping bubbles."""
        return self._valid

    @property
    def length(self) -> float:
        """Length of the polyline through the bubble centres."""
        return float(_row_norms(np.diff(self._b, axis=0)).sum())

    # -- obstacle terms ------------------------------------------------------------------------
    def _set_obstacles(self, centres, radii):
        c, r = _check_circles("obstacle_centres", centres, "obstacle_radii", radii)
        self._centres = c
        self._reach = r + self.robot_radius

    def _terms(self, pts):
        clr, rep = _circle_terms(pts, self._centres, self._reach, self.influence)
        if self._walls.shape[0]:
            w_clr, w_rep = _wall_terms(pts, self._walls, self.robot_radius, self.influence)
            clr, rep = np.minimum(clr, w_clr), rep + w_rep
        return clr, rep

    def _eff_radii(self) -> np.ndarray:
        r = np.minimum(np.maximum(self._clr, 0.0), self.max_bubble_radius)
        r[0] = max(r[0], self.min_bubble_radius)
        r[-1] = max(r[-1], self.min_bubble_radius)
        return r

    # -- bubble management ---------------------------------------------------------------------
    def _delete(self):
        if len(self._b) < 3:
            return
        r = self._eff_radii()
        span = _row_norms(self._b[2:] - self._b[:-2])
        cand = span < self._OVERLAP_DELETE * (r[:-2] + r[2:])     # for bubbles 1 .. N-2
        if not cand.any():
            return
        # Delete every other bubble of each run of candidates: deletions are then independent.
        idx = np.arange(len(cand))
        run_start = np.maximum.accumulate(np.where(cand & ~np.r_[False, cand[:-1]], idx, 0))
        drop = 1 + idx[cand & ((idx - run_start) % 2 == 0)]
        self._b = np.delete(self._b, drop, axis=0)
        self._clr = np.delete(self._clr, drop)
        self._rep = np.delete(self._rep, drop, axis=0)

    def _insert(self, passes: int = 6) -> bool:
        """Insert bubbles until consecutive ones overlap enough; False if that needs more than
        ``max_bubbles``."""
        for _ in range(passes):
            r = self._eff_radii()
            seg = np.diff(self._b, axis=0)
            d = _row_norms(seg)
            thr = self._OVERLAP_INSERT * (r[:-1] + r[1:])
            short = d > thr
            if not short.any():
                return True
            k = np.where(short, np.maximum(np.ceil(d / np.maximum(thr, 1e-9)) - 1, 1), 0)
            k = k.astype(np.int64)
            total = int(k.sum())
            if len(self._b) + total > self.max_bubbles:
                return False
            where = np.repeat(np.arange(len(seg)), k)
            frac = ((np.arange(total) - np.repeat(np.cumsum(k) - k, k) + 1)
                    / np.repeat(k + 1, k))
            new = self._b[where] + frac[:, None] * seg[where]
            clr, rep = self._terms(new)
            self._b = np.insert(self._b, where + 1, new, axis=0)
            self._clr = np.insert(self._clr, where + 1, clr)
            self._rep = np.insert(self._rep, where + 1, rep, axis=0)
        return True

    def _manage(self):
        """Delete redundant bubbles, restore overlap and set :attr:`valid`."""
        self._delete()
        fits = self._insert()
        r = self._eff_radii()
        d = _row_norms(np.diff(self._b, axis=0))
        self._valid = bool(fits and len(self._b) <= self.max_bubbles
                           and np.all(self._clr[1:-1] >= self.min_bubble_radius)
                           and np.all(d <= r[:-1] + r[1:]))

    # -- deformation ---------------------------------------------------------------------------
    def _iterate(self, iterations: int):
        """Up to ``iterations`` deformation steps (fewer once the band has settled), then bubble
        deletion/insertion and the validity check."""
        kc, kr = self.contraction_gain, self.repulsion_gain
        for _ in range(iterations):
            b = self._b
            if len(b) < 3:
                break
            seg = b[1:] - b[:-1]
            u = seg / np.maximum(_row_norms(seg), 1e-12)[:, None]   # unit vectors along the band
            f = kc * (u[1:] - u[:-1]) + kr * self._rep[1:-1]          # contraction + repulsion
            t = u[1:] + u[:-1]                                        # tangent at each bubble
            t /= np.maximum(_row_norms(t), 1e-12)[:, None]
            f -= (f[:, 0] * t[:, 0] + f[:, 1] * t[:, 1])[:, None] * t
            mag = _row_norms(f)
            limit = 0.5 * np.minimum(np.maximum(self._clr[1:-1], 0.0), self.max_bubble_radius)
            scale = np.minimum(1.0, limit / np.maximum(mag, 1e-12))
            new = b.copy()
            new[1:-1] += f * scale[:, None]
            if self.bounds is not None:
                xmin, xmax, ymin, ymax = self.bounds
                new[1:-1] = np.minimum(np.maximum(new[1:-1], (xmin, ymin)), (xmax, ymax))
            clr, rep = self._terms(new)
            self._keep_overlap(b, new, clr, rep)
            self._b, self._clr, self._rep = new, clr, rep
            if float((mag * scale).max()) < self._SETTLED:
                break
        self._manage()

    def _keep_overlap(self, old, new, clr, rep):
        """Shorten (in place) the moves of bubbles that lost overlap with a neighbour.

        A step of at most half a bubble's radius keeps that bubble in free space, but two
        neighbours moving apart can stop overlapping, and the straight segment between them is
        then no longer known to be free.  The moves of both are halved, up to three times, and
        then undone, which restores the previous overlapping pair; each pass is vectorised.
        """
        for attempt in range(4 + len(new)):
            r = np.minimum(np.maximum(clr, 0.0), self.max_bubble_radius)
            r[0] = max(r[0], self.min_bubble_radius)
            r[-1] = max(r[-1], self.min_bubble_radius)
            seg = new[1:] - new[:-1]
            broken = np.hypot(seg[:, 0], seg[:, 1]) > r[:-1] + r[1:]
            if not broken.any():
                return
            fix = np.zeros(len(new), dtype=bool)
            fix[:-1] |= broken
            fix[1:] |= broken
            fix[[0, -1]] = False
            fix &= np.any(new != old, axis=1)
            if not fix.any():
                return              # broken next to an end point: left to bubble insertion
            if attempt < 3:
                new[fix] = 0.5 * (old[fix] + new[fix])
                clr[fix], rep[fix] = self._terms(new[fix])
            else:
                new[fix] = old[fix]
                clr[fix], rep[fix] = self._clr[fix], self._rep[fix]

    def update(self, obstacle_centres, obstacle_radii, *, start=None, goal=None,
               iterations: int = 5) -> bool:
        """Re-deform the band for new obstacle positions (moving pedestrians).

        Parameters
        ----------
        obstacle_centres : array_like, shape (P, 2)
        obstacle_radii : array_like, shape (P,) or scalar
        start : array_like, shape (2,), optional
            New first bubble (the robot's position).  Bubbles the robot has already passed --
            those before the band segment nearest to ``start`` -- are dropped.
        goal : array_like, shape (2,), optional
            New last bubble.
        iterations : int, default 5

        Returns
        -------
        bool
            :attr:`valid` after the update; an invalid band should be re-planned.
        """
        iterations = check_positive_int("iterations", iterations, minimum=0)
        c, r = _check_circles("obstacle_centres", obstacle_centres, "obstacle_radii",
                              obstacle_radii)
        s = None if start is None else as_array("start", start, ndim=1, last_dim=2)
        g = None if goal is None else as_array("goal", goal, ndim=1, last_dim=2)
        return self._update(c, r, s, g, iterations)

    def _update(self, centres: np.ndarray, radii: np.ndarray, start: np.ndarray | None,
                goal: np.ndarray | None, iterations: int) -> bool:
        """:meth:`update` on validated arrays (the controller's per-step path)."""
        self._centres = centres
        self._reach = radii + self.robot_radius
        b = self._b
        if start is not None:
            seg = np.diff(b, axis=0)
            rel = start - b[:-1]
            t = np.einsum("ij,ij->i", rel, seg) / np.maximum(np.einsum("ij,ij->i", seg, seg),
                                                             1e-12)
            t = np.minimum(np.maximum(t, 0.0), 1.0)
            d2 = np.einsum("ij,ij->i", rel - t[:, None] * seg, rel - t[:, None] * seg)
            near = int(np.flatnonzero(d2 <= d2.min() + 1e-12)[-1])   # ties: the later segment
            b = np.vstack([start[None, :], b[near + 1:]])
        if goal is not None:
            b = b.copy() if b is self._b else b
            b[-1] = goal
        if len(b) < 2:
            b = np.vstack([b, b])
        self._b = b
        self._clr, self._rep = self._terms(b)
        self._insert()
        self._iterate(iterations)
        return self._valid

    def point_at(self, distance: float) -> np.ndarray:
        """The point at arc length ``distance`` along the band from its first bubble (clipped
        to the last bubble)."""
        distance = check_positive_float("distance", distance, allow_zero=True)
        return self._points_at(np.array([distance]))[0]

    def _points_at(self, distances: np.ndarray) -> np.ndarray:
        seg = np.diff(self._b, axis=0)
        lengths = _row_norms(seg)
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        d = np.minimum(distances, cum[-1])
        k = np.minimum(np.searchsorted(cum, d, side="right") - 1, len(seg) - 1)
        frac = (d - cum[k]) / np.maximum(lengths[k], 1e-12)
        return self._b[k] + frac[:, None] * seg[k]


# ---------------------------------------------------------------------------------------------
# controller
# ---------------------------------------------------------------------------------------------

class AStarElasticBandsController:
    """The "A* + Elastic Bands" baseline of thesis Section 3.3.4 as a velocity controller.

    On every call the controller

    1. builds obstacle circles from the static obstacles and the pedestrians (optionally
       displaced along their velocity by ``prediction_time``);
    2. (re)plans when needed: an :class:`OccupancyGrid` with every circle and wall segment
       inflated by ``robot_radius + inflation`` and :func:`astar` (Hart, Nilsson & Raphael
       1968) from the robot to the goal, then a fresh :class:`ElasticBand` (Quinlan & Khatib
       1993) whose clearance and repulsion include the walls;
    3. otherwise updates the existing band: its first bubble moves to the robot, bubbles behind
       the robot are dropped and it deforms for ``band_iterations`` iterations;
    4. follows the band pure-pursuit style: it heads for the band point ``lookahead`` metres
       ahead, at ``max_speed * min(1, distance_to_target / slowdown_distance)``, which slows the
       robot down on the approach to the goal (the target is then the goal itself).  The
       straight line to the target must keep a clearance of at least the smaller of the
       robot's current clearance and ``min(inflation / 2, band clearance ahead)`` (but 1 cm at
       least); otherwise 3/4, 1/2 and 1/4 of the look-ahead and then the next bubble are
       tried, and if none qualifies the command is zero.  So the robot never cuts a corner
       into an obstacle, even when it follows a blocked band.

    Replanning rule: A* runs when there is no band yet, when the goal changed, when the band
    became invalid (a bubble squeezed below ``min_bubble_radius`` of clearance, overlap that
    could not be restored, or a pedestrian stepping onto the band), and every
    ``replan_every`` calls.  The periodic plan replaces a valid band only when it is more than
    ``replan_gain`` (relative) shorter, which keeps the robot from switching back and forth
    between two equally good sides of an obstacle.  A plan that fails, or that yields a band
    already invalid, is retried only at the next periodic replan (so a blocked robot does not
    run A* at every call).

    Inflation and snapping: every circle is grown by ``robot_radius + inflation`` for A*.  The
    robot may stand inside that margin (it is not a collision), so A* starts from the nearest
    free cell within ``robot_radius + inflation + resolution``, and the goal is treated the same
    way (:func:`astar` ``snap_radius``).  If no path exists with the margin, A* is retried with
    a margin of half a cell; if that fails too the robot stops (zero command) until the next
    periodic replan.  Gaps narrower than about ``2 (robot_radius + ped_radius) + resolution``
    may therefore be missed, as with any grid planner.

    Parameters
    ----------
    bounds : sequence of 4 floats
        Arena ``(xmin, xmax, ymin, ymax)``.
    resolution : float, default 0.1
        Grid cell size (m).
    robot_radius, ped_radius : float, default 0.3
    inflation : float, default 0.2
        Safety margin (m) added to ``robot_radius`` when rasterising obstacles for A*.
    max_speed : float, default 1.0
    obstacle_centres : array_like, shape (K, 2), optional
        Static circular obstacles.
    obstacle_radii : array_like, shape (K,) or scalar, optional
    lookahead : float, default 1.0
    slowdown_distance : float, default 0.5
    replan_every : int, default 20
    replan_gain : float, default 0.1
    band_iterations : int, default 3
        Elastic-band iterations per call (20 after a replan).
    influence : float, default 1.0
        Elastic-band repulsion range (clearance, m).
    prediction_time : float, default 0.0
        Pedestrians are placed at ``ped_pos + prediction_time * ped_vel``; 0 reproduces the
        classical, purely reactive band.
    wall_clearance : float, default 0.0
        When > 0, grid cells closer than this to the arena boundary are occupied.
    walls : array_like, shape (W, 4), optional
        Static wall segments ``[x0, y0, x1, y1]``: rasterised into the A* grid grown by
        ``robot_radius + inflation`` like the circles, part of the band's clearance and
        repulsion, and of the clearance test of the path follower.

    Notes
    -----
    The controller is stateful; call :meth:`reset` between episodes.  The command is a
    velocity for a holonomic robot, integrated by the caller (``pos += cmd * dt``); for the
    slow-down to avoid overshooting, ``dt`` must stay below ``slowdown_distance / max_speed``.
    """

    def __init__(self, bounds, *, resolution=0.1, robot_radius=0.3, ped_radius=0.3,
                 inflation=0.2, max_speed=1.0, obstacle_centres=None, obstacle_radii=None,
                 lookahead=1.0, slowdown_distance=0.5, replan_every=20, replan_gain=0.1,
                 band_iterations=3, influence=1.0, prediction_time=0.0, wall_clearance=0.0,
                 walls=None):
        self.bounds = _check_bounds("bounds", bounds)
        self.walls = check_walls(walls)
        self.resolution = check_positive_float("resolution", resolution)
        self.robot_radius = check_positive_float("robot_radius", robot_radius)
        self.ped_radius = check_positive_float("ped_radius", ped_radius)
        self.inflation = check_positive_float("inflation", inflation, allow_zero=True)
        self.max_speed = check_positive_float("max_speed", max_speed)
        if obstacle_centres is None:
            if obstacle_radii is not None:
                raise ValueError("obstacle_radii given without obstacle_centres")
            obstacle_centres, obstacle_radii = np.zeros((0, 2)), np.zeros(0)
        elif obstacle_radii is None:
            raise ValueError("obstacle_centres given without obstacle_radii")
        self._static_c, self._static_r = _check_circles("obstacle_centres", obstacle_centres,
                                                        "obstacle_radii", obstacle_radii)
        self.lookahead = check_positive_float("lookahead", lookahead)
        self.slowdown_distance = check_positive_float("slowdown_distance", slowdown_distance)
        self.replan_every = check_positive_int("replan_every", replan_every)
        self.replan_gain = check_positive_float("replan_gain", replan_gain, allow_zero=True)
        if self.replan_gain >= 1:
            raise ValueError(f"replan_gain must be < 1, got {self.replan_gain}")
        self.band_iterations = check_positive_int("band_iterations", band_iterations, minimum=0)
        self.influence = check_positive_float("influence", influence)
        self.prediction_time = check_positive_float("prediction_time", prediction_time,
                                                    allow_zero=True)
        self.wall_clearance = check_positive_float("wall_clearance", wall_clearance,
                                                   allow_zero=True)
        self.reset()

    def reset(self) -> None:
        """Forget the band, the goal and the counters (start of a new episode)."""
        self.band: ElasticBand | None = None
        self._goal: np.ndarray | None = None
        self._since_plan = 0
        self._stuck = False
        #: Number of A* runs so far (diagnostics).
        self.n_plans = 0

    # -- planning ------------------------------------------------------------------------------
    def _plan(self, start, goal, centres, radii) -> np.ndarray | None:
        snap = self.robot_radius + self.inflation + self.resolution
        fallback = min(self.inflation, 0.5 * self.resolution)
        for margin in dict.fromkeys((self.inflation, fallback)):
            grid = OccupancyGrid.from_circles(self.bounds, self.resolution, centres, radii,
                                              self.robot_radius + margin,
                                              border=self.wall_clearance, walls=self.walls)
            self.n_plans += 1
            try:
                return astar(grid, start, goal, snap_radius=snap)
            except (NoPathError, ValueError):     # unreachable, or an end point too deep inside
                continue
        return None

    def _new_band(self, path, centres, radii) -> ElasticBand:
        return ElasticBand(path, centres, radii, robot_radius=self.robot_radius,
                           influence=self.influence, bounds=self._band_bounds(), iterations=20,
                           walls=self.walls)

    def _band_bounds(self):
        xmin, xmax, ymin, ymax = self.bounds
        m = self.wall_clearance
        return (xmin + m, xmax - m, ymin + m, ymax - m) if m > 0 else self.bounds

    # -- control -------------------------------------------------------------------------------
    def __call__(self, robot_pos, robot_vel, goal, ped_pos, ped_vel) -> np.ndarray:
        """One control step.

        Parameters
        ----------
        robot_pos, robot_vel, goal : array_like, shape (2,)
            ``robot_vel`` is accepted for interface compatibility and is not used.
        ped_pos, ped_vel : array_like, shape (P, 2)
            Pedestrian positions and velocities; ``P`` may be 0.

        Returns
        -------
        ndarray, shape (2,)
            Velocity command, norm at most ``max_speed``.
        """
        pos = as_array("robot_pos", robot_pos, ndim=1, last_dim=2)
        as_array("robot_vel", robot_vel, ndim=1, last_dim=2)
        goal = as_array("goal", goal, ndim=1, last_dim=2)
        peds = as_array("ped_pos", ped_pos, ndim=2, last_dim=2, allow_empty=True)
        vels = as_array("ped_vel", ped_vel, ndim=2, last_dim=2, allow_empty=True)
        if vels.shape != peds.shape:
            raise ValueError(f"ped_vel must have the shape of ped_pos {peds.shape}, "
                             f"got {vels.shape}")
        xmin, xmax, ymin, ymax = self.bounds
        for name, p in (("robot_pos", pos), ("goal", goal)):
            if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
                raise ValueError(f"{name} {_fmt(p)} lies outside the arena bounds "
                                 f"{_fmt(self.bounds)}")
        if self.prediction_time > 0:
            peds = peds + self.prediction_time * vels
        centres = np.vstack([self._static_c, peds])
        radii = np.concatenate([self._static_r, np.full(len(peds), self.ped_radius)])

        goal_changed = self._goal is None or not np.array_equal(goal, self._goal)
        self._since_plan += 1
        periodic = self._since_plan >= self.replan_every
        if self.band is not None and not goal_changed:
            self.band._update(centres, radii, pos, goal, self.band_iterations)
            if self.band.valid:
                self._stuck = False
        blocked = self.band is None or not self.band.valid
        if goal_changed or periodic or (blocked and not self._stuck):
            self._since_plan = 0
            self._goal = goal.copy()
            path = self._plan(pos, goal, centres, radii)
            if path is not None:
                keep = (not goal_changed and not blocked
                        and path_length(path) > (1 - self.replan_gain) * self.band.length)
                if not keep:
                    self.band = self._new_band(path, centres, radii)
            elif goal_changed:
                self.band = None
            # A plan that failed, or gave an already blocked band, is retried only periodically.
            self._stuck = self.band is None or not self.band.valid
        if self.band is None:
            return np.zeros(2)
        return self._follow(pos, centres, radii)

    _FRACTIONS = np.array([1.0, 0.75, 0.5, 0.25])   # look-ahead fractions, tried in order
    _SAMPLES = np.linspace(0.0, 1.0, 12)             # along each robot-to-target segment

    def _follow(self, pos, centres, radii) -> np.ndarray:
        band = self.band
        targets = np.vstack([band._points_at(self.lookahead * self._FRACTIONS), band._b[1:2]])
        samples = pos + self._SAMPLES[None, :, None] * (targets - pos)[:, None, :]  # (5, 12, 2)
        if len(centres) or self.walls.shape[0]:
            clr = np.full(samples.shape[:2], np.inf)                              # (5, 12)
            if len(centres):
                diff = samples[:, :, None, :] - centres                           # (5, 12, P, 2)
                gap = np.hypot(diff[..., 0], diff[..., 1]) - (radii + self.robot_radius)
                clr = gap.min(axis=2)
            if self.walls.shape[0]:
                wall_gap = segment_offsets(samples.reshape(-1, 2), self.walls)[1].min(axis=1)
                clr = np.minimum(clr, wall_gap.reshape(clr.shape) - self.robot_radius)
            # Do not go closer than the robot already is, than half the margin, or than the band
            # itself goes within the look-ahead (never closer than 1 cm).
            ahead = band._clr[1:][np.cumsum(_row_norms(np.diff(band._b, axis=0))) <= self.lookahead]
            floor = min(0.5 * self.inflation, float(ahead.min()) if ahead.size else np.inf)
            need = min(float(clr[0, 0]), max(floor, 0.01))       # clr[:, 0]: at the robot
            ok = np.flatnonzero(clr.min(axis=1) >= need - 1e-9)
        else:
            ok = np.array([0])
        if not ok.size:
            return np.zeros(2)      # nothing safe to head for: wait for the band or a re-plan
        target = targets[ok[0]]
        delta = target - pos
        dist = math.hypot(delta[0], delta[1])
        if dist < 1e-9:
            return np.zeros(2)
        speed = self.max_speed * min(1.0, dist / self.slowdown_distance)
        return delta * (speed / dist)
