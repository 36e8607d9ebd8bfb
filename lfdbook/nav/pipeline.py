"""The complete data-driven navigation system of thesis Section 3.2 as one controller.

Figure 3.1 of the thesis wires four modules together; :class:`NavigationPipeline` does the same
in the world's controller protocol (``controller(obs, info) -> action``, ``reset()``):

1. **Global controller** (Section 3.2.1): at the start, and whenever the robot is blocked, a
   planner (e.g. :class:`lfdbook.nav.global_controller.GlobalPlanner`) generates a whole path
   from the robot's position to the goal given the pedestrians' current positions (all of
   them, from ``info``: a global planner works on the map of the scene, not on the sensor).
2. **Via points**: points evenly spaced *in arc length* along that path (``via_spacing`` metres
   apart, the last one the goal itself; the thesis samples them "uniformly").
3. **Local controller** (Section 3.2.2): a velocity from the relative position of the current via
   point and of the nearest pedestrian (e.g.
   :class:`lfdbook.nav.local_controller.LocalCNPController`).  The via point advances as soon as
   the robot is within ``reach_radius`` of it, or when a later via point is already closer.
4. **Failure prediction and fallback** (Sections 3.2.3, 3.2.4): an out-of-distribution detector
   (e.g. RND, :mod:`lfdbook.nav.failure`) scores the local controller's input row at every step;
   an :class:`~lfdbook.nav.arbiter.Arbiter` (the one :class:`lfdbook.nav.failure.SafeController`
   uses) decides with a hysteresis when the Social Force Model fallback drives instead, so that
   control does not chatter between the two near the threshold.

Replanning ("the global controller can be called again", Section 3.2): the pipeline calls the
planner again when the robot has made no progress towards its via point for ``stall_time``
seconds, or when a pedestrian stands on the current via point (closer than ``block_radius``),
at most once every ``replan_cooldown`` seconds and ``max_replans`` times per episode.

What the thesis leaves open and this module chooses: the spacing of the via points (1.5 m),
the reach radius (0.6 m), the blocked test, and what the fallback aims at (the current via
point, so that control can return to the local controller on the same path).

Static geometry (walls and circular obstacles; the thesis' scenes have none, and none of the
learned modules saw any): two geometric additions of this book, both inactive in a scene
without walls or obstacles, so the thesis' experiments are unchanged.

* **Via points clear of the geometry.**  When the scene has walls or obstacles, the via points
  are pushed out to ``robot_radius + static_margin`` from every surface
  (:func:`lfdbook.nav.geometry.push_clear`), and if the polyline robot -> via points still
  passes through the geometry (a global CNP that never saw a wall plans straight through
  one), the via points are taken instead along the shortest route on the static map: A*
  (:func:`lfdbook.nav.planners.astar`) on the walls and obstacles grown by the same distance,
  people left to the local controller.  :func:`static_via_points` does both.
* **A reach test** (``static_reach``): while the robot's clearance to the nearest wall or
  obstacle is below ``static_reach`` the fallback (the SFM, which models walls) drives,
  through its own :class:`~lfdbook.nav.arbiter.Hysteresis` (on below ``static_reach``, off
  after :data:`~lfdbook.nav.arbiter.HOLD_STEPS` steps above 1.5 ``static_reach``).  The local
  CNP's input row holds the via point and the nearest person only, so its failure predictor
  cannot see a wall: this layer does what the failure predictor does for people.  With it
  comes a **braking limit**: whoever drives, the commanded speed towards the nearest surface
  is capped at ``BRAKE_FRACTION * sqrt(2 brake_accel c)`` for a clearance ``c``, the speed
  from which the robot can still stop before touching it (the SFM's wall force alone grows
  only within a few of its ranges of the wall, too late at the speed the local CNP hands over
  with).

Every component is duck-typed, so the pipeline runs with any planner that has
``plan(start, goal, ped_pos) -> plan`` with a ``mean`` (T, 2), any local controller with
``set_goal``, ``features(obs)`` and ``velocity(row)``, and any detector with ``score(row)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lfdbook.nav.arbiter import HOLD_STEPS, Arbiter, Hysteresis, count_switches
from lfdbook.nav.geometry import push_clear, segment_offsets, static_clearance
from lfdbook.nav.metrics import DEFAULT_ROBOT_RADIUS
from lfdbook.nav.planners import NoPathError, OccupancyGrid, astar
from lfdbook.nav.sfm import check_obstacles, check_walls
from lfdbook.validation import check_positive_float, check_positive_int

__all__ = ["BRAKE_FRACTION", "NavigationPipeline", "PipelineLog", "path_is_clear",
           "static_via_points", "via_points"]

#: Share of the stopping speed ``sqrt(2 a c)`` the braking limit allows towards a surface (the
#: rest is the margin for the 0.1 s control period and the world's acceleration limit).
BRAKE_FRACTION = 0.7


def _nearest_surface(pos: np.ndarray, obstacles: np.ndarray, walls: np.ndarray
                     ) -> tuple[float, np.ndarray]:
    """Distance from ``pos`` to the nearest obstacle surface or wall, and the unit vector
    pointing from that surface to ``pos``."""
    best, away = math.inf, np.zeros(2)
    if obstacles.shape[0]:
        d = pos - obstacles[:, :2]
        dist = np.hypot(d[:, 0], d[:, 1])
        k = int(np.argmin(dist - obstacles[:, 2]))
        best, away = float(dist[k] - obstacles[k, 2]), d[k] / max(float(dist[k]), 1e-9)
    if walls.shape[0]:
        off, dist = segment_offsets(pos[None], walls)
        k = int(np.argmin(dist[0]))
        if dist[0, k] < best:
            best, away = float(dist[0, k]), off[0, k] / max(float(dist[0, k]), 1e-9)
    return best, away


def via_points(path, spacing: float, goal=None) -> np.ndarray:
    """Points every ``spacing`` metres of arc length along ``path`` (T, 2), ending at the goal.

    The first sample (the robot's own position) is not a via point.  ``goal`` (default: the
    path's last sample) is always the last via point, so a planner whose path stops short of
    the goal still leads the robot there.
    """
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
        raise ValueError(f"path must have shape (T, 2) with T >= 2, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("path contains NaN or infinite values")
    spacing = check_positive_float("spacing", spacing)
    g = p[-1] if goal is None else np.asarray(goal, dtype=np.float64).reshape(2)
    seg = np.hypot(*np.diff(p, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    marks = np.arange(spacing, arc[-1], spacing)
    pts = np.stack([np.interp(marks, arc, p[:, 0]), np.interp(marks, arc, p[:, 1])], axis=-1)
    # drop a last mark that sits almost on the goal
    if pts.shape[0] and np.hypot(*(pts[-1] - g)) < 0.5 * spacing:
        pts = pts[:-1]
    return np.vstack([pts.reshape(-1, 2), g[None]])


def path_is_clear(path, obstacles, walls, clearance: float, step: float = 0.05) -> bool:
    """Whether a disc of radius ``clearance`` moved along the polyline ``path`` (T, 2) touches
    no obstacle or wall (checked every ``step`` metres, end points included)."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    step = check_positive_float("step", step)
    if p.shape[0] == 1:
        pts = p
    else:
        seg = np.diff(p, axis=0)
        k = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step).astype(np.int64), 1)
        idx = np.repeat(np.arange(seg.shape[0]), k)
        frac = (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)) / np.repeat(k, k)
        pts = np.vstack([p[idx] + frac[:, None] * seg[idx], p[-1:]])
    return bool(np.all(static_clearance(pts, obstacles, walls, clearance)[0] >= 0.0))


def _static_route(start, goal, obstacles, walls, clearance: float, resolution: float = 0.1):
    """The shortest route from ``start`` to ``goal`` on the static map (A*, geometry grown by
    ``clearance``), or ``None`` when there is none."""
    pts = np.vstack([start, goal, walls[:, :2], walls[:, 2:],
                     obstacles[:, :2] - obstacles[:, 2:3], obstacles[:, :2] + obstacles[:, 2:3]])
    lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    grid = OccupancyGrid.from_circles((lo[0], hi[0], lo[1], hi[1]), resolution,
                                      obstacles[:, :2], obstacles[:, 2], clearance, walls=walls)
    try:
        return astar(grid, start, goal, snap_radius=clearance + resolution)
    except (NoPathError, ValueError):
        return None


def static_via_points(path, spacing: float, goal, obstacles, walls, radius: float,
                      margin: float) -> tuple[np.ndarray, bool]:
    """:func:`via_points` of ``path`` kept clear of static geometry (module docstring).

    Parameters
    ----------
    path
        (T, 2): the robot's position followed by the global plan.
    spacing, goal
        As in :func:`via_points`.
    obstacles, walls
        The scene's circles (K, 3) and segments (W, 4).
    radius, margin
        [m] Every via point keeps ``radius + margin`` from every surface; the polyline from
        the robot through the via points counts as clear when a disc of ``radius`` moved along
        it touches nothing (:func:`path_is_clear`), so a chain that only cuts into the margin
        is kept.  The A* route keeps ``radius + margin``.

    Returns
    -------
    vias : ndarray, shape (M, 2)
        The via points; the last is the goal (never moved).
    routed : bool
        True when the plan passed through the geometry and the via points follow the static
        map's A* route instead: its corners, and points at most ``spacing`` apart between.
    """
    obst, w = check_obstacles(obstacles), check_walls(walls)
    radius = check_positive_float("radius", radius)
    clearance = radius + check_positive_float("margin", margin, allow_zero=True)
    p = np.asarray(path, dtype=np.float64)
    g = np.asarray(goal, dtype=np.float64).reshape(2)
    vias = via_points(p, spacing, goal=g)
    if obst.shape[0] == 0 and w.shape[0] == 0:
        return vias, False
    vias[:-1] = push_clear(vias[:-1], obst, w, clearance)[0]
    if path_is_clear(np.vstack([p[:1], vias]), obst, w, radius):
        return vias, False
    route = _static_route(p[0], g, obst, w, clearance)
    if route is None:
        return vias, False
    # every corner of the route is a via point (chords between arc-length samples would cut
    # the corners), with points at most ``spacing`` apart on the straight pieces between
    route = np.vstack([p[:1], route[1:-1], g[None]])
    seg = np.diff(route, axis=0)
    k = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing).astype(np.int64), 1)
    idx = np.repeat(np.arange(seg.shape[0]), k)
    frac = (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k) + 1) / np.repeat(k, k)
    vias = route[idx] + frac[:, None] * seg[idx]
    vias[:-1] = push_clear(vias[:-1], obst, w, clearance)[0]
    return vias, True


@dataclass
class PipelineLog:
    """What the pipeline did during one episode (filled step by step).

    ``mode`` per step: ``"local"`` or ``"fallback"``; ``score`` per step (``nan`` without a
    detector); ``via`` the index of the via point aimed at; ``plans`` every generated path
    (world frame) and ``plan_steps`` the step each was made at; ``replans`` the number of
    re-plans after the first; ``flagged`` per step whether the detector called the state
    unfamiliar (also with ``monitor_only``, when it never takes control); ``near_static`` per
    step whether the reach test handed control to the fallback (static geometry within
    ``static_reach``); ``routed`` per plan whether its via points follow the static map's
    route (:func:`static_via_points`).
    """

    mode: list[str] = field(default_factory=list)
    score: list[float] = field(default_factory=list)
    flagged: list[bool] = field(default_factory=list)
    via: list[int] = field(default_factory=list)
    plans: list[np.ndarray] = field(default_factory=list)
    plan_steps: list[int] = field(default_factory=list)
    vias: list[np.ndarray] = field(default_factory=list)
    near_static: list[bool] = field(default_factory=list)
    routed: list[bool] = field(default_factory=list)

    @property
    def replans(self) -> int:
        return max(len(self.plans) - 1, 0)

    @property
    def fallback_steps(self) -> int:
        return sum(m == "fallback" for m in self.mode)

    @property
    def fallback_fraction(self) -> float:
        return self.fallback_steps / len(self.mode) if self.mode else 0.0

    @property
    def extrapolated(self) -> bool:
        """Whether the detector flagged any step of the episode."""
        return any(self.flagged)

    @property
    def switches(self) -> int:
        """How many times control changed hands (local -> fallback or back), counted as
        :func:`lfdbook.nav.arbiter.count_switches` does (the local controller holds control
        before the first step)."""
        return count_switches([m == "fallback" for m in self.mode])


class NavigationPipeline:
    """Global planner -> via points -> local controller, with failure prediction (Section 3.2).

    Parameters
    ----------
    planner
        ``plan(start, goal, ped_pos) -> plan`` with ``plan.mean`` (T, 2) in world coordinates.
    local
        The local controller: ``set_goal(xy)``, ``features(obs) -> row``, ``velocity(row)``,
        ``reset()``.
    detector
        Optional out-of-distribution detector with ``score(row) -> float`` (higher = less
        familiar) and a finite ``threshold`` (needed unless ``hysteresis`` is given).
    fallback
        The hand-crafted reactive controller (e.g. :class:`lfdbook.nav.sfm.SFMController`), a
        world controller; it is given an ``info`` whose goal is the current via point.
        Required with a detector.
    hysteresis
        Optional object with ``update(score) -> bool`` (True = fallback drives) and ``reset()``,
        e.g. a :class:`lfdbook.nav.arbiter.Hysteresis`.  Default with a detector:
        :func:`lfdbook.nav.arbiter.default_hysteresis` of its threshold (as
        :class:`~lfdbook.nav.failure.SafeController`); ``Hysteresis(t, t, 1)`` is a plain
        threshold ``t``.
    via_spacing, reach_radius
        [m] Via-point spacing along the plan, and how close counts as reached.
    stall_time, block_radius, replan_cooldown, max_replans
        When to call the planner again (see the module docstring); times in seconds.
    dt
        Control period [s] (the world's ``dt``).
    monitor_only
        Score every step with the detector but never hand over control: counts how often a
        system *without* failure prediction meets states the detector would flag (thesis
        Section 3.3.5, "extrapolation occurred in 14 tests").
    static_reach
        [m] The reach test of the module docstring: the fallback drives while the robot's
        clearance to a wall or obstacle is below this; ``None`` (default) switches it off.
        Needs a fallback; with ``monitor_only`` it only records.
    robot_radius, static_margin
        [m] Via points keep ``robot_radius + static_margin`` from walls and obstacles.
    brake_accel
        [m/s^2] The deceleration the braking limit (with ``static_reach``) counts on: the
        world's ``max_accel``.
    """

    def __init__(self, planner, local, *, detector=None, fallback=None, hysteresis=None,
                 via_spacing: float = 1.5, reach_radius: float = 0.6, stall_time: float = 3.0,
                 block_radius: float = 0.5, replan_cooldown: float = 2.0, max_replans: int = 10,
                 dt: float = 0.1, monitor_only: bool = False, static_reach: float | None = None,
                 robot_radius: float = DEFAULT_ROBOT_RADIUS, static_margin: float = 0.2,
                 brake_accel: float = 1.5):
        if not callable(getattr(planner, "plan", None)):
            raise TypeError(f"planner must have a plan(start, goal, ped_pos) method, got "
                            f"{type(planner).__name__}")
        for name in ("set_goal", "features", "velocity"):
            if not callable(getattr(local, name, None)):
                raise TypeError(f"local must have a {name}() method, got {type(local).__name__}")
        #: the hand-over logic (None without a detector: the local controller always drives)
        self.arbiter = (None if detector is None
                        else Arbiter(detector, hysteresis, monitor_only=bool(monitor_only)))
        if detector is not None and not monitor_only and fallback is None:
            raise ValueError("a detector needs a fallback controller to hand control to")
        if fallback is not None and not callable(fallback):
            raise TypeError(f"fallback must be a controller (obs, info) -> action, got "
                            f"{type(fallback).__name__}")
        if detector is not None and hasattr(detector, "threshold") and not math.isfinite(
                float(detector.threshold)):
            raise ValueError(f"detector threshold is {detector.threshold}: calibrate the "
                             "detector first (an infinite threshold never flags anything)")
        self.planner, self.local, self.detector = planner, local, detector
        self.fallback = fallback
        self.via_spacing = check_positive_float("via_spacing", via_spacing)
        self.reach_radius = check_positive_float("reach_radius", reach_radius)
        self.dt = check_positive_float("dt", dt)
        self.stall_steps = max(1, round(check_positive_float("stall_time", stall_time) / self.dt))
        self.block_radius = check_positive_float("block_radius", block_radius, allow_zero=True)
        self.cooldown_steps = round(check_positive_float("replan_cooldown", replan_cooldown,
                                                         allow_zero=True) / self.dt)
        self.max_replans = check_positive_int("max_replans", max_replans, minimum=0)
        self.monitor_only = bool(monitor_only)
        self.static_reach = (None if static_reach is None
                             else check_positive_float("static_reach", static_reach))
        if self.static_reach is not None and not monitor_only and fallback is None:
            raise ValueError("static_reach needs a fallback controller to hand control to")
        self.robot_radius = check_positive_float("robot_radius", robot_radius)
        self.static_margin = check_positive_float("static_margin", static_margin,
                                                  allow_zero=True)
        self.brake_accel = check_positive_float("brake_accel", brake_accel)
        self.reach_hysteresis = (None if self.static_reach is None else Hysteresis(
            -self.static_reach, -1.5 * self.static_reach, HOLD_STEPS))
        self.reset()

    # -- episode state --------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the plan and the log (called by :func:`lfdbook.nav.world.rollout`)."""
        self.log = PipelineLog()
        self._vias: np.ndarray | None = None
        self._k = 0
        self._step = 0
        self._best = math.inf
        self._since_progress = 0
        self._last_plan = -10**9
        self._fallback_on = False
        for part in (self.local, self.fallback, self.arbiter, self.reach_hysteresis):
            if part is not None and callable(getattr(part, "reset", None)):
                part.reset()

    def _plan(self, info) -> None:
        plan = self.planner.plan(info["robot_pos"], info["goal"], info["ped_pos"])
        mean = np.asarray(plan.mean, dtype=np.float64)
        path = np.vstack([info["robot_pos"][None], mean])
        obstacles, walls = info.get("obstacles"), info.get("walls")
        if obstacles is None or walls is None:
            self._vias, routed = via_points(path, self.via_spacing, goal=info["goal"]), False
        else:
            self._vias, routed = static_via_points(
                path, self.via_spacing, info["goal"], obstacles, walls, self.robot_radius,
                self.static_margin)
        self.log.routed.append(routed)
        self._k = 0
        self._best = math.inf
        self._since_progress = 0
        self._last_plan = self._step
        self.log.plans.append(mean)
        self.log.plan_steps.append(self._step)
        self.log.vias.append(self._vias)

    def _advance(self, pos: np.ndarray, info) -> None:
        vias, k = self._vias, self._k
        d = np.hypot(vias[k:, 0] - pos[0], vias[k:, 1] - pos[1])
        # skip to the farthest via point that is reached, or to a later one that is nearer
        j = int(np.argmin(d))
        reached = np.flatnonzero(d < self.reach_radius)
        if reached.size:
            j = max(j, int(reached[-1]) + 1)
        j = min(k + j, vias.shape[0] - 1)
        obstacles, walls = info.get("obstacles"), info.get("walls")
        if j > k and obstacles is not None and walls is not None and (
                obstacles.shape[0] or walls.shape[0]):
            # never skip to a via point behind a wall: back off to the last one in sight (a
            # line of sight half the robot's width, so that a robot already close to a wall
            # still sees along it)
            while j > k and not path_is_clear(np.vstack([pos, vias[j]]), obstacles, walls,
                                              0.5 * self.robot_radius):
                j -= 1
        if j != k:
            self._k, self._best, self._since_progress = j, math.inf, 0

    def _blocked(self, pos: np.ndarray, info) -> bool:
        target = self._vias[self._k]
        d = float(np.hypot(*(target - pos)))
        if d < self._best - 0.05:
            self._best, self._since_progress = d, 0
        else:
            self._since_progress += 1
        stalled = self._since_progress >= self.stall_steps
        peds = info["ped_pos"]
        occupied = bool(peds.shape[0]) and self._k < self._vias.shape[0] - 1 and bool(
            np.any(np.hypot(peds[:, 0] - target[0], peds[:, 1] - target[1]) < self.block_radius))
        return stalled or occupied

    # -- control --------------------------------------------------------------------------------
    def __call__(self, obs, info) -> np.ndarray:
        pos = np.asarray(info["robot_pos"], dtype=np.float64)
        if self._vias is None:
            self._plan(info)
        else:
            self._advance(pos, info)
            if (self._blocked(pos, info) and self.log.replans < self.max_replans
                    and self._step - self._last_plan >= self.cooldown_steps):
                self._plan(info)
                self._advance(pos, info)
        target = self._vias[self._k]
        self.local.set_goal(target)
        row = self.local.features(obs)
        score = math.nan
        flag = use_fallback = False
        if self.arbiter is not None:
            use_fallback = self.arbiter.decide(row)
            score, flag = self.arbiter.scores[-1], self.arbiter.flagged[-1]
        near = False
        away = None
        if self.reach_hysteresis is not None:
            clr = math.inf
            if info["obstacles"].shape[0] or info["walls"].shape[0]:
                gap, away = _nearest_surface(pos, info["obstacles"], info["walls"])
                clr = gap - self.robot_radius
            near = bool(self.reach_hysteresis.update(-clr)) and not self.monitor_only
            use_fallback = use_fallback or near
        if use_fallback:
            aimed = dict(info)
            aimed["goal"] = target
            action = np.asarray(self.fallback(obs, aimed), dtype=np.float64)
        else:
            action = np.asarray(self.local.velocity(row), dtype=np.float64)
            cap = getattr(self.local, "max_speed", None)
            speed = math.hypot(action[0], action[1])
            if cap is not None and speed > cap:  # velocity() is the raw CNP mean
                action = action * (cap / speed)
        if away is not None and not self.monitor_only:   # the braking limit
            limit = BRAKE_FRACTION * math.sqrt(2.0 * self.brake_accel * max(clr, 0.0))
            towards = -float(action @ away)
            if towards > limit:
                action = action + (towards - limit) * away
        self.log.mode.append("fallback" if use_fallback else "local")
        self.log.score.append(score)
        self.log.flagged.append(flag)
        self.log.near_static.append(near)
        self.log.via.append(self._k)
        self._step += 1
        return action.astype(np.float32)
