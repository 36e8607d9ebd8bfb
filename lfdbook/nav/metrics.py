"""Social-navigation metrics with one documented convention for the whole book (thesis Section 3.3).

The thesis reports ADE, PL, ATG, AA and PZIC for the local controllers (Section 3.3.3, Table 3.1),
closest distance and zone-intrusion counts and durations for the global controller and the complete
system (Sections 3.3.1 and 3.3.4, Figures 3.9 and 3.13), and collisions and IZIC/PZIC for the
failure-prediction and scalability studies (Sections 3.3.5 and 3.3.6, Table 3.2), but it never
writes these metrics down as formulas, and benchmarks differ on the details (radii subtracted or
not, signed or absolute accelerations, counts or time fractions).  This module fixes one definition
for each; the list below summarises them and the docstring of each function states the formula
and which benchmark the convention matches.

* success: within the goal radius before the time limit, no collision (CrowdNav, SocNavBench);
* collisions: entries into ``||p_t - q_it|| - r_robot - r_ped < 0`` (CrowdNav, HuNavSim);
* path length (PL): ``sum_t ||p_{t+1} - p_t||``, and PL over the start-goal distance
  (SocNavBench, arena-rosnav, SEAN);
* time to goal (ATG): the time of the first sample inside the goal radius, averaged over the
  successful runs (CrowdNav, HuNavSim);
* average acceleration (AA): ``mean_t ||v_{t+1} - v_t|| / dt``, a magnitude, and the signed mean
  as well (the thesis' negative AA suggests it used one) (SocNavBench);
* average jerk: ``mean_t ||a_{t+1} - a_t|| / dt`` (SocNavBench, SEAN);
* ADE: ``mean_t ||p_t - s_t||`` with ``s`` the straight start-goal line at the same progress, or a
  demonstration where one exists (thesis Section 3.3.3);
* closest distance: ``min_{t,i} ||p_t - q_it||``, centre to centre (SocNavBench);
* IZIC and PZIC: entries (rising edges) into ``d_t < R`` for the intimate and the personal radius
  (SEAN, HuNavSim);
* intrusion duration: ``sum_t 1[d_t < R] dt`` per zone (SEAN's time in personal space).

The zone radii are parameters: the thesis' 0.5 / 1.0 m (:data:`THESIS_ZONES`, the default) or
Hall's 0.45 / 1.2 m (:data:`HALL_ZONES`).

Conventions used throughout
---------------------------
* ``robot`` has shape ``(T, 2)`` (metres), ``peds`` has shape ``(T, P, 2)`` with ``P`` possibly 0,
  ``dt`` is the sample period in seconds; sample ``t`` happens at time ``t * dt``.
* Velocities, accelerations and jerks are forward finite differences of the positions:
  ``v_t = (p_{t+1} - p_t) / dt`` (``T - 1`` values), ``a_t = (v_{t+1} - v_t) / dt`` (``T - 2``),
  ``j_t = (a_{t+1} - a_t) / dt`` (``T - 3``).
* Every threshold is **strict**: the robot is inside a zone, in collision, or at the goal only when
  the distance is strictly smaller than the radius.  A distance exactly equal to the radius is
  outside.
* Counts are rising edges of the "inside" indicator; a state that already holds at ``t = 0`` counts
  as one entry.
* ``d_t = min_i ||p_t - q_{i,t}||`` is the centre-to-centre distance to the nearest pedestrian;
  it is ``+inf`` when there are no pedestrians, so nothing is ever intruded and the closest
  distance is ``inf``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np

from lfdbook.validation import as_array, check_positive_float

__all__ = [
    "HALL_ZONES",
    "METRIC_KEYS",
    "THESIS_ZONES",
    "EpisodeMetrics",
    "MetricSummary",
    "Summary",
    "ZoneIntrusions",
    "ade_to_reference",
    "ade_to_straight_line",
    "aggregate",
    "average_acceleration",
    "average_jerk",
    "check_zones",
    "closest_distance",
    "collisions",
    "episode_metrics",
    "nearest_pedestrian_distance",
    "path_length",
    "path_length_ratio",
    "reached_goal",
    "signed_average_acceleration",
    "time_to_goal",
    "zone_intrusions",
]

#: (intimate, personal) zone radii in metres used by the thesis (Figure 3.8: 0-0.5 m, 0.5-1 m).
THESIS_ZONES: tuple[float, float] = (0.5, 1.0)
#: (intimate, personal) zone radii in metres after Hall's proxemics, as used by SEAN.
HALL_ZONES: tuple[float, float] = (0.45, 1.2)

#: Default goal radius, robot radius and pedestrian radius (metres): the body sizes of the
#: book's world (:class:`lfdbook.nav.world.SocialNavEnv` uses these constants), so scoring a
#: recorded episode with the defaults applies the world's own collision and success rules.  The
#: two radii sum to 0.43 m, below both intimate radii, so an intimate-zone intrusion is not
#: automatically a collision.
DEFAULT_GOAL_RADIUS = 0.3
DEFAULT_ROBOT_RADIUS = 0.25
DEFAULT_PED_RADIUS = 0.18


# --------------------------------------------------------------------------------------------
# input checking


def _robot(robot, *, min_steps: int = 1) -> np.ndarray:
    arr = as_array("robot", robot, ndim=2, last_dim=2)
    if arr.shape[0] < min_steps:
        raise ValueError(f"robot needs at least {min_steps} time steps for this metric, "
                         f"got shape {arr.shape}")
    return arr


def _point(name: str, x) -> np.ndarray:
    return as_array(name, x, ndim=1, last_dim=2)


def _peds(peds, n_steps: int) -> np.ndarray:
    arr = as_array("peds", peds, ndim=3, last_dim=2, allow_empty=True)
    if arr.shape[0] != n_steps:
        raise ValueError(f"peds must have the same number of time steps as robot ({n_steps}), "
                         f"got shape {arr.shape}")
    return arr


def check_zones(zones) -> tuple[float, float]:
    """``(intimate, personal)`` radii [m] from ``zones``; a clear error unless 0 < a < b."""
    try:
        intimate, personal = zones
    except (TypeError, ValueError) as exc:
        raise TypeError(f"zones must be a pair (intimate_radius, personal_radius), "
                        f"got {zones!r}") from exc
    intimate = check_positive_float("zones[0] (intimate radius)", intimate)
    personal = check_positive_float("zones[1] (personal radius)", personal)
    if intimate >= personal:
        raise ValueError(f"zones: the intimate radius ({intimate}) must be smaller than the "
                         f"personal radius ({personal})")
    return intimate, personal


def _entries(inside: np.ndarray) -> int:
    """Rising edges of a boolean series; ``inside[0]`` counts as an entry."""
    if inside.size == 0:
        return 0
    return int(inside[0]) + int(np.count_nonzero(inside[1:] & ~inside[:-1]))


def _velocities(p: np.ndarray, dt: float) -> np.ndarray:
    return np.diff(p, axis=0) / dt


# --------------------------------------------------------------------------------------------
# path and timing


def path_length(robot) -> float:
    """Length of the robot's polyline, ``PL = sum_t ||p_{t+1} - p_t||`` (thesis Section 3.3.3).

    Matches SocNavBench, arena-rosnav and SEAN.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres, ``T >= 2``.

    Returns
    -------
    float
        Path length in metres; 0 for a robot that never moves.
    """
    p = _robot(robot, min_steps=2)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def path_length_ratio(robot, start, goal) -> float:
    """Path length divided by the straight start-goal distance (thesis Section 3.3.3).

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres, ``T >= 2``.
    start, goal : array_like, shape (2,)
        Task start and goal; they must differ.

    Returns
    -------
    float
        ``PL / ||goal - start||``: 1 for a straight run that ends at the goal, larger for detours.
    """
    s, g = _point("start", start), _point("goal", goal)
    straight = float(np.linalg.norm(g - s))
    if straight == 0.0:
        raise ValueError("start and goal must differ: the straight-line distance is zero")
    return path_length(robot) / straight


def time_to_goal(robot, goal, dt, goal_radius: float = DEFAULT_GOAL_RADIUS) -> float:
    """Time of the first sample strictly inside the goal radius (ATG, thesis Section 3.3.3).

    The clock starts at the first sample, so a robot that starts inside the goal radius has
    time 0.  Matches CrowdNav's ``||p - goal|| < radius`` test.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres.
    goal : array_like, shape (2,)
        Goal position.
    dt : float
        Sample period in seconds, > 0.
    goal_radius : float
        Radius in metres, > 0.  A distance exactly equal to it does not count as reached.

    Returns
    -------
    float
        ``t_goal * dt`` in seconds, or ``nan`` when the goal is never reached.  Averages of ATG
        are taken over successful runs only (see :func:`aggregate`).
    """
    p, g = _robot(robot), _point("goal", goal)
    dt = check_positive_float("dt", dt)
    goal_radius = check_positive_float("goal_radius", goal_radius)
    inside = np.linalg.norm(p - g, axis=1) < goal_radius
    if not inside.any():
        return math.nan
    return float(np.argmax(inside)) * dt


def reached_goal(robot, goal, goal_radius: float = DEFAULT_GOAL_RADIUS) -> bool:
    """Whether any sample is strictly inside the goal radius (thesis Section 3.3.3).

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres.
    goal : array_like, shape (2,)
        Goal position.
    goal_radius : float
        Radius in metres, > 0.

    Returns
    -------
    bool
    """
    p, g = _robot(robot), _point("goal", goal)
    goal_radius = check_positive_float("goal_radius", goal_radius)
    return bool(np.any(np.linalg.norm(p - g, axis=1) < goal_radius))


# --------------------------------------------------------------------------------------------
# smoothness


def average_acceleration(robot, dt) -> float:
    """Mean magnitude of the acceleration, ``mean_t ||v_{t+1} - v_t|| / dt`` (thesis 3.3.3).

    This is the SocNavBench definition: it is never negative and grows with every speed or
    heading change.  The thesis' Table 3.1 reports a negative AA for one controller, which only a
    signed mean can produce; :func:`signed_average_acceleration` gives that variant, and the book
    reports both.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres, ``T >= 3``.
    dt : float
        Sample period in seconds, > 0.

    Returns
    -------
    float
        Mean acceleration magnitude in m/s^2.
    """
    p = _robot(robot, min_steps=3)
    dt = check_positive_float("dt", dt)
    acc = np.diff(_velocities(p, dt), axis=0) / dt
    return float(np.linalg.norm(acc, axis=1).mean())


def signed_average_acceleration(robot, dt) -> float:
    """Mean rate of change of the speed, ``mean_t (||v_{t+1}|| - ||v_t||) / dt`` (thesis 3.3.3).

    Speeding up counts positively and slowing down negatively, so the sum telescopes: the result
    equals ``(||v_last|| - ||v_first||) / ((T - 2) dt)`` and depends only on the first and last
    velocities.  A stop-and-go run that ends at the speed it started with scores 0, however
    jerky it was.  This is the reading under which the thesis' negative AA (Table 3.1) makes
    sense; use :func:`average_acceleration` to measure how much the speed actually changes.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres, ``T >= 3``.
    dt : float
        Sample period in seconds, > 0.

    Returns
    -------
    float
        Signed mean speed change in m/s^2.
    """
    p = _robot(robot, min_steps=3)
    dt = check_positive_float("dt", dt)
    speed = np.linalg.norm(_velocities(p, dt), axis=1)
    return float((np.diff(speed) / dt).mean())


def average_jerk(robot, dt) -> float:
    """Mean jerk magnitude, ``mean_t ||a_{t+1} - a_t|| / dt`` (thesis Section 3.3.3).

    Matches SocNavBench and SEAN.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres, ``T >= 4``.
    dt : float
        Sample period in seconds, > 0.

    Returns
    -------
    float
        Mean jerk magnitude in m/s^3.
    """
    p = _robot(robot, min_steps=4)
    dt = check_positive_float("dt", dt)
    acc = np.diff(_velocities(p, dt), axis=0) / dt
    return float(np.linalg.norm(np.diff(acc, axis=0) / dt, axis=1).mean())


# --------------------------------------------------------------------------------------------
# displacement errors


def ade_to_straight_line(robot, start, goal) -> float:
    """Average displacement from the straight start-goal line (ADE, thesis Section 3.3.3).

    The thesis describes ADE as how far the robot strays from the straight line between start
    and goal.  Here the line is sampled at the same **fraction of path length**: with
    ``L_t = sum_{k<t} ||p_{k+1} - p_k||`` the arc length travelled up to sample ``t`` and
    ``L = L_{T-1}``, the reference point is ``s_t = start + (L_t / L) (goal - start)`` and
    ``ADE = mean_t ||p_t - s_t||``.  Because progress is measured along the path and not in time,
    the speed profile does not matter: a robot that drives exactly along the line from start to
    goal scores 0 even if it stops on the way.  A run that ends short of the goal is compared with
    the full line, so the gap to the goal counts.  When the robot never moves (``L = 0``) every
    reference point is ``start``.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres, ``T >= 2``.
    start, goal : array_like, shape (2,)
        Ends of the straight line.

    Returns
    -------
    float
        ADE in metres.
    """
    p = _robot(robot, min_steps=2)
    s, g = _point("start", start), _point("goal", goal)
    arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))))
    total = arc[-1]
    frac = arc / total if total > 0 else np.zeros_like(arc)
    ref = s + frac[:, None] * (g - s)
    return float(np.linalg.norm(p - ref, axis=1).mean())


def ade_to_reference(robot, reference) -> float:
    """Average displacement from a reference trajectory, e.g. a demonstration (thesis 3.3.3).

    Sample ``t`` of the robot is compared with sample ``t`` of the reference:
    ``mean_t ||p_t - r_t||``.  Resample one of them first if their lengths differ.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres.
    reference : array_like, shape (T, 2)
        Reference positions with the same number of samples.

    Returns
    -------
    float
        ADE in metres.
    """
    p = _robot(robot)
    r = as_array("reference", reference, ndim=2, last_dim=2)
    if r.shape != p.shape:
        raise ValueError(f"reference must have the same shape as robot {p.shape}, "
                         f"got shape {r.shape}")
    return float(np.linalg.norm(p - r, axis=1).mean())


# --------------------------------------------------------------------------------------------
# distances to pedestrians


def nearest_pedestrian_distance(robot, peds) -> np.ndarray:
    """Centre-to-centre distance to the nearest pedestrian at each sample (thesis Section 3.3.1).

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres.
    peds : array_like, shape (T, P, 2)
        Pedestrian positions; ``P`` may be 0.

    Returns
    -------
    numpy.ndarray, shape (T,)
        ``d_t = min_i ||p_t - q_{i,t}||``; all ``inf`` when ``P == 0``.
    """
    p = _robot(robot)
    q = _peds(peds, p.shape[0])
    if q.shape[1] == 0:
        return np.full(p.shape[0], np.inf)
    return np.linalg.norm(q - p[:, None, :], axis=2).min(axis=1)


def closest_distance(robot, peds) -> float:
    """Smallest centre-to-centre robot-pedestrian distance over the episode (thesis 3.3.1).

    Matches SocNavBench; no radii are subtracted.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres.
    peds : array_like, shape (T, P, 2)
        Pedestrian positions; ``P`` may be 0.

    Returns
    -------
    float
        ``min_{t,i} ||p_t - q_{i,t}||`` in metres, ``inf`` when there are no pedestrians.
    """
    return float(nearest_pedestrian_distance(robot, peds).min())


class ZoneIntrusions(NamedTuple):
    """Result of :func:`zone_intrusions`: number of entries and total time inside."""

    count: int
    duration: float


def zone_intrusions(robot, peds, radius, dt) -> ZoneIntrusions:
    """Entries into, and time spent inside, a proxemic zone (IZIC/PZIC, thesis 3.3.1 and 3.3.3).

    The robot is inside the zone at sample ``t`` when ``d_t < radius`` (strict; ``d_t`` is the
    distance to the nearest pedestrian, see :func:`nearest_pedestrian_distance`).  The count is
    the number of rising edges of that indicator, with an intrusion already under way at
    ``t = 0`` counted as one entry; leaving one pedestrian's zone straight into another's without
    a sample outside counts once.  The duration is ``sum_t 1[d_t < radius] * dt`` (SEAN's
    TimeInPersonalSpace).  Counts match SEAN and HuNavSim.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres.
    peds : array_like, shape (T, P, 2)
        Pedestrian positions; ``P`` may be 0 (no intrusions).
    radius : float
        Zone radius in metres, > 0, e.g. ``THESIS_ZONES[1]`` for the personal zone.
    dt : float
        Sample period in seconds, > 0.

    Returns
    -------
    ZoneIntrusions
        ``(count, duration)`` with the duration in seconds.
    """
    radius = check_positive_float("radius", radius)
    dt = check_positive_float("dt", dt)
    inside = nearest_pedestrian_distance(robot, peds) < radius
    return ZoneIntrusions(_entries(inside), float(np.count_nonzero(inside)) * dt)


def collisions(robot, peds, r_robot: float = DEFAULT_ROBOT_RADIUS,
               r_ped: float = DEFAULT_PED_RADIUS) -> int:
    """Number of collisions: rising edges of ``d_t - r_robot - r_ped < 0`` (thesis 3.3.5-3.3.6).

    Both bodies are discs; contact at exactly the sum of the radii is not a collision.  A contact
    under way at ``t = 0`` counts once, and so does a contact that passes from one pedestrian to
    another without a free sample in between.  Matches CrowdNav and HuNavSim.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres.
    peds : array_like, shape (T, P, 2)
        Pedestrian positions; ``P`` may be 0 (no collisions).
    r_robot, r_ped : float
        Robot and pedestrian radii in metres, > 0.

    Returns
    -------
    int
    """
    r_robot = check_positive_float("r_robot", r_robot)
    r_ped = check_positive_float("r_ped", r_ped)
    gap = nearest_pedestrian_distance(robot, peds) - (r_robot + r_ped)
    return _entries(gap < 0)


# --------------------------------------------------------------------------------------------
# one episode, many episodes

#: Keys of :meth:`EpisodeMetrics.as_dict`, in order.
METRIC_KEYS: tuple[str, ...] = (
    "success", "collisions", "path_length", "path_length_ratio", "time_to_goal",
    "avg_acceleration", "signed_avg_acceleration", "avg_jerk", "ade", "closest_distance",
    "izic", "pzic", "intimate_duration", "personal_duration",
)


@dataclass(frozen=True)
class EpisodeMetrics:
    """All metrics of one episode (thesis Section 3.3); see :func:`episode_metrics`."""

    success: bool
    collisions: int
    path_length: float
    path_length_ratio: float
    time_to_goal: float
    avg_acceleration: float
    signed_avg_acceleration: float
    avg_jerk: float
    ade: float
    closest_distance: float
    izic: int
    pzic: int
    intimate_duration: float
    personal_duration: float

    def as_dict(self) -> dict[str, float | int | bool]:
        """The metrics as a plain dict keyed by :data:`METRIC_KEYS`."""
        return asdict(self)


def episode_metrics(robot, peds, dt, start, goal, *, goal_radius: float = DEFAULT_GOAL_RADIUS,
                    r_robot: float = DEFAULT_ROBOT_RADIUS, r_ped: float = DEFAULT_PED_RADIUS,
                    zones=THESIS_ZONES, time_limit: float | None = None) -> EpisodeMetrics:
    """Every metric of one recorded episode (thesis Section 3.3, Tables 3.1 and 3.2).

    Success follows CrowdNav and SocNavBench: the robot gets strictly inside ``goal_radius`` no
    later than ``time_limit`` seconds after the first sample (any time when ``time_limit`` is
    None) and has no collision anywhere in the recording.  Truncate the arrays at the goal if
    contacts after arrival should not count.  ``time_to_goal`` is reported whenever the goal is
    reached (``nan`` otherwise), even for failed runs; :func:`aggregate` averages it over
    successful runs only.

    Parameters
    ----------
    robot : array_like, shape (T, 2)
        Robot positions in metres, ``T >= 4`` (jerk needs four samples).
    peds : array_like, shape (T, P, 2)
        Pedestrian positions; ``P`` may be 0.
    dt : float
        Sample period in seconds, > 0.
    start, goal : array_like, shape (2,)
        Task start and goal (they must differ).
    goal_radius, r_robot, r_ped : float
        Goal, robot and pedestrian radii in metres, > 0 (CrowdNav's 0.3 m by default).
    zones : (float, float)
        ``(intimate, personal)`` radii, intimate < personal; :data:`THESIS_ZONES` by default,
        :data:`HALL_ZONES` for Hall's values.
    time_limit : float or None
        Time budget in seconds, > 0.

    Returns
    -------
    EpisodeMetrics
        Call ``.as_dict()`` for a dict keyed by :data:`METRIC_KEYS`.
    """
    p = _robot(robot, min_steps=4)
    q = _peds(peds, p.shape[0])
    dt = check_positive_float("dt", dt)
    intimate, personal = check_zones(zones)
    if time_limit is not None:
        time_limit = check_positive_float("time_limit", time_limit)
    ttg = time_to_goal(p, goal, dt, goal_radius)
    n_coll = collisions(p, q, r_robot, r_ped)
    in_time = not math.isnan(ttg) and (time_limit is None or ttg <= time_limit)
    izone = zone_intrusions(p, q, intimate, dt)
    pzone = zone_intrusions(p, q, personal, dt)
    return EpisodeMetrics(
        success=bool(in_time and n_coll == 0),
        collisions=n_coll,
        path_length=path_length(p),
        path_length_ratio=path_length_ratio(p, start, goal),
        time_to_goal=ttg,
        avg_acceleration=average_acceleration(p, dt),
        signed_avg_acceleration=signed_average_acceleration(p, dt),
        avg_jerk=average_jerk(p, dt),
        ade=ade_to_straight_line(p, start, goal),
        closest_distance=closest_distance(p, q),
        izic=izone.count,
        pzic=pzone.count,
        intimate_duration=izone.duration,
        personal_duration=pzone.duration,
    )


@dataclass(frozen=True)
class MetricSummary:
    """Mean, standard deviation and number of episodes used, for one metric."""

    mean: float
    std: float
    n: int

    def __str__(self) -> str:
        return f"{self.mean:.2f} ± {self.std:.2f}"


@dataclass(frozen=True)
class Summary:
    """Result of :func:`aggregate`: success rate and a :class:`MetricSummary` per metric."""

    n_episodes: int
    n_success: int
    success_rate: float
    metrics: Mapping[str, MetricSummary]

    def __getitem__(self, key: str) -> MetricSummary:
        return self.metrics[key]

    def as_dict(self) -> dict[str, float | int]:
        """Flat dict: ``success_rate``, ``n_episodes``, ``n_success`` and ``<key>_mean``,
        ``<key>_std``, ``<key>_n`` for every metric (handy for a pandas row)."""
        out: dict[str, float | int] = {"success_rate": self.success_rate,
                                       "n_episodes": self.n_episodes,
                                       "n_success": self.n_success}
        for key, s in self.metrics.items():
            out[f"{key}_mean"], out[f"{key}_std"], out[f"{key}_n"] = s.mean, s.std, s.n
        return out


def aggregate(episodes: Iterable[Mapping | EpisodeMetrics], *, ddof: int = 1) -> Summary:
    """Per-episode averages over a set of runs, as in the ``mean ± std`` of Table 3.1.

    Every metric is averaged per episode (not per time step).  ``time_to_goal`` is averaged over
    successful episodes only (CrowdNav, HuNavSim).  Non-finite values are left out of a metric's
    mean and standard deviation, which only happens for ``time_to_goal`` of runs that never reach
    the goal and ``closest_distance`` of runs without pedestrians (``inf``); ``n`` in each
    :class:`MetricSummary` says how many episodes were used.  The standard deviation uses
    ``ddof`` (sample standard deviation by default) and is ``nan`` with too few values.

    Parameters
    ----------
    episodes : iterable of dict or EpisodeMetrics
        Episode results with the same keys, including a boolean ``success``.
    ddof : int
        Delta degrees of freedom of the standard deviation, 0 or 1.

    Returns
    -------
    Summary
    """
    rows = [e.as_dict() if isinstance(e, EpisodeMetrics) else e for e in episodes]
    if not rows:
        raise ValueError("episodes is empty: nothing to aggregate")
    if ddof not in (0, 1):
        raise ValueError(f"ddof must be 0 or 1, got {ddof!r}")
    for i, row in enumerate(rows):
        if not isinstance(row, Mapping):
            raise TypeError(f"episodes[{i}] must be a dict or EpisodeMetrics, "
                            f"got {type(row).__name__}")
        if "success" not in row:
            raise ValueError(f"episodes[{i}] has no 'success' key")
        if set(row) != set(rows[0]):
            raise ValueError(f"episodes[{i}] has keys {sorted(row)}, "
                             f"episodes[0] has {sorted(rows[0])}")
    success = _column(rows, "success")
    if not np.all((success == 0) | (success == 1)):
        raise ValueError("episodes: 'success' must be True/False in every episode")
    ok = success.astype(bool)
    metrics: dict[str, MetricSummary] = {}
    for key in rows[0]:
        if key == "success":
            continue
        values = _column(rows, key)
        keep = np.isfinite(values)
        if key == "time_to_goal":
            keep &= ok
        used = values[keep]
        mean = float(used.mean()) if used.size else math.nan
        std = float(used.std(ddof=ddof)) if used.size > ddof else math.nan
        metrics[key] = MetricSummary(mean, std, int(used.size))
    n = len(rows)
    return Summary(n_episodes=n, n_success=int(ok.sum()), success_rate=float(ok.mean()),
                   metrics=metrics)


def _column(rows: list[Mapping], key: str) -> np.ndarray:
    try:
        values = np.array([row[key] for row in rows], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"episodes: metric {key!r} must be numeric in every episode") from exc
    if values.ndim != 1:
        raise ValueError(f"episodes: metric {key!r} must be a scalar in every episode")
    return values


def metrics_of_episode(episode, *, zones=THESIS_ZONES, time_limit=None) -> EpisodeMetrics:
    """:func:`episode_metrics` of a recorded :class:`lfdbook.nav.world.Episode`.

    The start, goal, goal radius and body radii are read from the episode, so the collision and
    success rules are the world's own.
    """
    for attr in ("robot", "peds", "dt", "goal", "scenario", "robot_radius", "ped_radius",
                 "goal_radius"):
        if not hasattr(episode, attr):
            raise TypeError(f"episode must be a recorded Episode (no attribute {attr!r}), got "
                            f"{type(episode).__name__}")
    return episode_metrics(episode.robot, episode.peds, episode.dt, episode.scenario.start,
                           episode.goal, goal_radius=episode.goal_radius,
                           r_robot=episode.robot_radius, r_ped=episode.ped_radius, zones=zones,
                           time_limit=time_limit)
