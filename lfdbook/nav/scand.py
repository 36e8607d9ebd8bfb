"""A SCAND-like **synthetic** demonstrator, trajectory traits, and a loader for real SCAND clips.

The thesis trained its controllers on 30 encounters cut from SCAND (Appendix A.1): a teleoperated
robot meets a pedestrian and steers around them.  The authors annotated the pedestrians by hand at
a few time stamps, took the robot's positions from GPS, interpolated both into continuous
trajectories, converted them to a robot-centric (egocentric) frame and multiplied them by
rotations.  SCAND's bags are far too large to ship or download here, so this module provides:

* :func:`scand_like_set`: **synthetic** encounter clips from a scripted human-like driver, run
  through the same processing (sparse noisy annotation, interpolation, egocentric frame, rotation
  augmentation).  Nothing in it comes from SCAND; its driver is built to show the traits the
  thesis reports for the human demonstrations (Section 3.3.3): lower speeds around people, fewer
  speed changes than the SFM controller, and a gradual lateral divergence (the thesis reads the
  SCAND controller's extra personal-zone intrusions of Table 3.1 as humans "slowly diverging"
  from people's paths).  Here the divergence starts early and stays modest; on average the
  clips do not pass closer than the SFM demonstrations do (see the test of these traits).
* :func:`trajectory_traits`: measurable versions of those traits, to compare any two sets.
* :func:`load_scand_csv` / :func:`save_scand_csv`: a documented CSV format for real
  SCAND-derived trajectories, so a reader who has processed SCAND can use it instead.

The synthetic driver (all numbers are this book's choices)
----------------------------------------------------------
In a path frame (x along the straight line from start to goal, y to its left) the driver
starts 6.5-8.5 m before the encounter and ends 4-6 m after it.  It cruises at ``v_cruise``
(0.6-0.85 m/s); as the pedestrian comes within 5-6.5 m it lowers its speed smoothly towards
``v_near`` (25-40 % of the cruise speed, the full reduction at 2-3 m) through a first-order lag
of 1.2-1.6 s, and speeds up again once past: one slow-down and one speed-up per encounter.
Laterally it moves towards a passing offset (0.9-1.3 m of lateral separation from the
pedestrian's line) weighted by a smooth bump of the longitudinal gap that rises from 4-6 m
ahead and falls within 2-3 m behind, through critically damped dynamics (a 3.5-4.5 s period):
the divergence is early and gradual, and modest in size.  The pedestrian walks straight at
0.8-1.3 m/s, towards the robot (45 %, slightly off its line), across its path (30 %; the driver
then drifts towards the side the pedestrian came from, i.e. behind them), or stands near the
line (25 %).  Clips whose true closest approach is under 0.6 m are redrawn.

The processing pipeline (thesis Appendix A.1, Figure A.1)
---------------------------------------------------------
1. The clip is placed at a random pose in a campus-sized world frame.
2. *Annotation*: robot "GPS fixes" every ``gps_period`` (1 s) with Gaussian noise
   ``gps_noise`` (0.02 m); pedestrian positions annotated every ``annotation_period`` (1 s, each
   stamp jittered by up to 0.1 s, as picking video frames) with noise ``annotation_noise``
   (0.05 m).
3. *Interpolation* back to a dense ``dt`` grid over the span both cover: a cubic smoothing spline
   for the noisy GPS track (:func:`scipy.interpolate.make_smoothing_spline`, penalty
   ``gps_smoothing`` = 1) and an interpolating cubic spline for the annotations.
4. *Egocentric frame*: origin at the robot's first position, +x along its initial heading (the
   direction of its first second of motion), +y to the left.
5. *Rotation augmentation*: copies rotated about the origin.
"""

from __future__ import annotations

import csv
import math
import numbers
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.interpolate import make_interp_spline, make_smoothing_spline

from lfdbook.nav import frames
from lfdbook.nav.demonstrations import NavEpisodes
from lfdbook.nav.metrics import nearest_pedestrian_distance
from lfdbook.seeding import check_seed
from lfdbook.validation import as_array, check_positive_float, check_positive_int

__all__ = [
    "CSV_COLUMNS",
    "egocentric",
    "load_scand_csv",
    "rotate_episodes",
    "save_scand_csv",
    "scand_like_set",
    "set_traits",
    "trajectory_traits",
]

#: Required columns of the SCAND CSV format (see :func:`load_scand_csv`).
CSV_COLUMNS = ("clip_id", "t", "agent", "x", "y")
_PED_NAME = re.compile(r"^ped_(\d+)$")
#: Speed-change threshold of :func:`trajectory_traits` [m/s^2].
DEFAULT_ACCEL_THRESHOLD = 0.05


# ---------------------------------------------------------------------------------------------
# the synthetic driver
# ---------------------------------------------------------------------------------------------

def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _encounter(rng: np.random.Generator, sim_dt: float):
    """One true encounter in the path frame: robot (T, 2), pedestrian (T, 2), sim_dt."""
    v_cruise = rng.uniform(0.6, 0.85)
    v_near = v_cruise * rng.uniform(0.25, 0.4)
    d_in, d_out = rng.uniform(2.0, 3.0), rng.uniform(5.0, 6.5)
    tau_v = rng.uniform(1.2, 1.6)
    clearance = rng.uniform(0.9, 1.3)
    reach_ahead, reach_behind = rng.uniform(4.0, 6.0), rng.uniform(2.0, 3.0)
    omega = 2.0 * math.pi / rng.uniform(3.5, 4.5)
    kind = rng.choice(3, p=(0.45, 0.30, 0.25))  # head-on, crossing, standing
    x_meet = rng.uniform(6.5, 8.5)           # the lead-in: longer than reach_ahead
    length = x_meet + rng.uniform(4.0, 6.0)
    t_meet = x_meet / (0.5 * (v_cruise + v_near))
    if kind == 2:
        ped_speed = 0.0
    else:
        ped_speed = rng.uniform(0.8, 1.3)
    if kind == 0:      # head-on, slightly off the line and slightly angled
        y0 = rng.uniform(-0.5, 0.5)
        heading = math.pi + rng.uniform(-0.08, 0.08)
        direction = np.array([math.cos(heading), math.sin(heading)])
        q0 = np.array([x_meet, y0]) - direction * ped_speed * t_meet
        side = 1.0 if y0 <= -0.1 else -1.0  # pass on the free side; keep right if unclear
        offset = max(0.0, clearance - abs(y0))
    elif kind == 1:    # crossing from the left or the right
        from_left = rng.random() < 0.5
        direction = np.array([rng.uniform(-0.15, 0.15), -1.0 if from_left else 1.0])
        direction /= np.linalg.norm(direction)
        q0 = np.array([x_meet + rng.uniform(-0.5, 0.5), 0.0]) - direction * ped_speed * t_meet
        side = 1.0 if from_left else -1.0   # pass behind: drift towards where they came from
        offset = rng.uniform(0.3, 0.6)
    else:              # standing near the line
        y0 = rng.uniform(-0.6, 0.6)
        direction = np.zeros(2)
        q0 = np.array([x_meet, y0])
        side = -1.0 if y0 >= 0.0 else 1.0
        offset = max(0.2, clearance - abs(y0))
    max_steps = int(4.0 * length / v_near / sim_dt)
    robot = np.empty((max_steps, 2))
    ped = q0 + np.arange(max_steps)[:, None] * sim_dt * ped_speed * direction
    x = y = yv = 0.0
    v = v_cruise
    for k in range(max_steps):
        robot[k] = (x, y)
        if x >= length:
            return robot[:k + 1], ped[:k + 1]
        dx, dy = ped[k, 0] - x, ped[k, 1] - y
        dist = math.hypot(dx, dy)
        v_target = v_cruise - (v_cruise - v_near) * float(_smoothstep((d_out - dist)
                                                                      / (d_out - d_in)))
        v += (v_target - v) * sim_dt / tau_v
        if dx > 0:  # a smooth bump of the longitudinal gap, 0 beyond reach_ahead / behind
            weight = _smoothstep((reach_ahead - dx) / (reach_ahead - 0.5))
        else:
            weight = _smoothstep((reach_behind + dx) / reach_behind)
        y_target = side * offset * float(weight)
        ya = omega * omega * (y_target - y) - 2.0 * omega * yv
        yv += ya * sim_dt
        x += v * sim_dt
        y += yv * sim_dt
    raise RuntimeError("synthetic encounter did not finish")  # pragma: no cover


def _rotation_matrix(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def egocentric(robot, peds, *, heading_time: float = 1.0, dt: float = 0.1
               ) -> tuple[np.ndarray, np.ndarray]:
    """Convert a clip to the robot-centric frame of thesis Appendix A.1.

    Parameters
    ----------
    robot, peds
        (T, 2) and (T, P, 2) in any fixed frame.
    heading_time
        The initial heading is the direction of the robot's displacement over this many seconds.
    dt
        Sample period [s].

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The clip with its origin at the robot's first position and +x along its initial heading.
    """
    robot = as_array("robot", robot, ndim=2, last_dim=2)
    peds = np.asarray(peds, dtype=np.float64).reshape(robot.shape[0], -1, 2)
    k = min(robot.shape[0] - 1, max(1, int(round(heading_time / dt))))
    d = robot[k] - robot[0]
    if math.hypot(d[0], d[1]) < 1e-9:
        raise ValueError("the robot does not move at the start of the clip: heading undefined")
    rot = _rotation_matrix(-math.atan2(d[1], d[0]))
    return frames.to_frame(robot, robot[0], rot), frames.to_frame(peds, robot[0], rot)


def _annotate_and_interpolate(rng, robot, ped, sim_dt, dt, gps_period, gps_noise, gps_smoothing,
                              annotation_period, annotation_noise):
    """Sparse noisy samples of a true clip, interpolated back onto a dense ``dt`` grid."""
    t_true = np.arange(robot.shape[0]) * sim_dt
    end = t_true[-1]
    fixes = np.arange(0.0, end + 1e-9, gps_period)
    stamps = np.arange(0.0, end + 1e-9, annotation_period)
    if fixes.shape[0] < 5 or stamps.shape[0] < 4:
        raise ValueError(f"gps_period and annotation_period must leave at least 5 fixes and 4 "
                         f"annotations in a {end:.1f} s clip")
    jitter = min(0.1, 0.4 * annotation_period)
    stamps[1:-1] += rng.uniform(-jitter, jitter, stamps.shape[0] - 2)
    span = min(fixes[-1], stamps[-1])
    grid = np.arange(0.0, span + 1e-9, dt)

    def sample(track, times, noise):
        clean = np.stack([np.interp(times, t_true, track[:, j]) for j in range(2)], axis=-1)
        return clean + rng.normal(0.0, noise, clean.shape)

    r_obs = sample(robot, fixes, gps_noise)
    p_obs = sample(ped, stamps, annotation_noise)
    r_dense = np.stack([make_smoothing_spline(fixes, r_obs[:, j], lam=gps_smoothing)(grid)
                        for j in range(2)], -1)
    p_dense = make_interp_spline(stamps, p_obs, k=3)(grid)
    return r_dense, p_dense[:, None, :]


def scand_like_set(n_clips: int = 30, seed: int = 0, *, augment_rotations=0, dt: float = 0.1,
                   gps_period: float = 1.0, gps_noise: float = 0.02,
                   gps_smoothing: float | None = 1.0, annotation_period: float = 1.0,
                   annotation_noise: float = 0.05) -> NavEpisodes:
    """Synthetic SCAND-like encounter clips, processed as in thesis Appendix A.1.

    **Synthetic**: a scripted human-like driver (module docstring), not SCAND data.

    Parameters
    ----------
    n_clips
        Encounters (the thesis extracted 30 from SCAND).
    seed
        Seed of everything (drivers, pedestrians, poses, annotation noise).
    augment_rotations
        ``0``: no augmentation; an integer ``k``: each clip plus ``k`` copies rotated by
        ``360 j / (k + 1)`` degrees, ``j = 1..k``; or a sequence of angles in degrees for the
        extra copies.  Rotations are about the egocentric origin (the robot's start).
    dt
        Sample period of the dense trajectories [s].
    gps_period, gps_noise
        Robot position fixes: period [s] and noise standard deviation [m].
    gps_smoothing
        Penalty ``lam`` of the cubic smoothing spline through the fixes
        (:func:`scipy.interpolate.make_smoothing_spline`); ``None`` picks it by generalised
        cross-validation, which follows the noise more closely (and adds speed changes).
    annotation_period, annotation_noise
        Pedestrian annotations: period [s] and noise standard deviation [m].

    Returns
    -------
    NavEpisodes
        ``source="scand-like-synthetic"``; egocentric trajectories, one pedestrian each, start and
        goal the first and last robot position; ``clip_ids`` like ``"7"`` and ``"7/rot90"``;
        ``info["synthetic"] = True`` and ``info["rotation_deg"]`` per trajectory.
    """
    n_clips = check_positive_int("n_clips", n_clips)
    seed = check_seed(seed)
    dt = check_positive_float("dt", dt)
    for name, value in (("gps_period", gps_period), ("annotation_period", annotation_period)):
        check_positive_float(name, value)
        if value < dt:
            raise ValueError(f"{name} ({value}) must be at least dt ({dt})")
    gps_noise = check_positive_float("gps_noise", gps_noise, allow_zero=True)
    if gps_smoothing is not None:
        gps_smoothing = check_positive_float("gps_smoothing", gps_smoothing, allow_zero=True)
    annotation_noise = check_positive_float("annotation_noise", annotation_noise,
                                            allow_zero=True)
    angles = _augment_angles(augment_rotations)
    rng = np.random.default_rng(seed)
    sim_dt = 0.05
    robots, peds, ids, rot_deg = [], [], [], []
    redrawn = clip = 0
    while clip < n_clips:
        robot, ped = _encounter(rng, sim_dt)
        if np.min(np.linalg.norm(robot - ped, axis=1)) < 0.6:
            redrawn += 1
            continue
        pose = _rotation_matrix(rng.uniform(0.0, 2.0 * math.pi))
        shift = rng.uniform(-100.0, 100.0, 2)
        robot_w, ped_w = robot @ pose.T + shift, ped @ pose.T + shift
        r_dense, p_dense = _annotate_and_interpolate(
            rng, robot_w, ped_w, sim_dt, dt, gps_period, gps_noise, gps_smoothing,
            annotation_period, annotation_noise)
        r_ego, p_ego = egocentric(r_dense, p_dense, dt=dt)
        robots.append(r_ego)
        peds.append(p_ego)
        ids.append(str(clip))
        rot_deg.append(0.0)
        for a in angles:
            rot = _rotation_matrix(math.radians(a))
            robots.append(r_ego @ rot.T)
            peds.append(p_ego @ rot.T)
            ids.append(f"{clip}/rot{a:g}")
            rot_deg.append(float(a))
        clip += 1
    info = {"synthetic": True, "seed": seed, "n_clips": n_clips, "redrawn": redrawn,
            "rotation_deg": rot_deg, "gps_period": gps_period, "gps_noise": gps_noise,
            "annotation_period": annotation_period, "annotation_noise": annotation_noise}
    return NavEpisodes.from_positions(robots, peds, dt, clip_ids=ids,
                                      source="scand-like-synthetic", info=info)


def _augment_angles(augment_rotations) -> list[float]:
    if isinstance(augment_rotations, numbers.Integral) and not isinstance(augment_rotations,
                                                                           bool):
        k = check_positive_int("augment_rotations", augment_rotations, minimum=0)
        return [360.0 * j / (k + 1) for j in range(1, k + 1)]
    if isinstance(augment_rotations, Sequence) and not isinstance(augment_rotations, str):
        return [float(a) for a in as_array("augment_rotations", augment_rotations, ndim=1)]
    raise TypeError(f"augment_rotations must be an integer or a sequence of angles in degrees, "
                    f"got {augment_rotations!r}")


def rotate_episodes(episodes: NavEpisodes, angle_deg: float) -> NavEpisodes:
    """A copy of a set rotated by ``angle_deg`` about the origin (rotation augmentation)."""
    rot = _rotation_matrix(math.radians(float(angle_deg)))
    return NavEpisodes(robot=[r @ rot.T for r in episodes.robot],
                       robot_vel=[v @ rot.T for v in episodes.robot_vel],
                       peds=[p @ rot.T for p in episodes.peds],
                       ped_vel=[v @ rot.T for v in episodes.ped_vel], dt=episodes.dt,
                       start=episodes.start @ rot.T, goal=episodes.goal @ rot.T,
                       ped_static=episodes.ped_static, clip_ids=episodes.clip_ids,
                       source=episodes.source, info=dict(episodes.info))


# ---------------------------------------------------------------------------------------------
# traits
# ---------------------------------------------------------------------------------------------

def trajectory_traits(robot, peds, dt, *, near_radius: float = 2.0,
                      accel_threshold: float = DEFAULT_ACCEL_THRESHOLD,
                      divergence_threshold: float = 0.2, start=None, goal=None) -> dict:
    """Measurable versions of the behaviour the thesis reports (Section 3.3.3, Table 3.1).

    Speeds are ``|p_{t+1} - p_t| / dt`` and the speed's rate of change
    ``a_t = (s_{t+1} - s_t) / dt`` (tangential acceleration).  A step counts as *near people*
    when the nearest pedestrian is closer than ``near_radius`` (centre to centre) at its start.

    Parameters
    ----------
    robot, peds, dt
        (T, 2), (T, P, 2) and the sample period [s], as in :mod:`lfdbook.nav.metrics`.
    near_radius
        [m]; 2 m by default (inside the thesis' social zone of Figure 3.8).
    accel_threshold
        [m/s^2]; speed changes smaller than this are "steady".
    divergence_threshold
        [m] of lateral deviation from the straight start-goal line that marks the onset of a
        lateral divergence.
    start, goal
        The line's ends; default the first and the last robot position.

    Returns
    -------
    dict
        ``mean_speed``; ``mean_speed_near`` and ``mean_speed_far`` (``nan`` when no step is
        near / far); ``near_far_speed_ratio``; ``speed_changes``: how often the robot switches
        between speeding up and slowing down, i.e. the sign changes of ``a_t`` once the steps
        with ``|a_t| <= accel_threshold`` are dropped; ``mean_abs_speed_change``: mean ``|a_t|``
        [m/s^2]; ``divergence_onset_distance``: the nearest pedestrian's distance when the
        lateral deviation first exceeds ``divergence_threshold`` (``nan`` if it never does or
        there is nobody; larger = earlier divergence); ``max_lateral_deviation`` [m];
        ``path_length_ratio`` (path length over the straight distance); ``closest_distance``
        [m]; ``near_fraction``: the fraction of steps near people.
    """
    p = as_array("robot", robot, ndim=2, last_dim=2)
    if p.shape[0] < 3:
        raise ValueError(f"robot must have at least 3 samples, got shape {p.shape}")
    dt = check_positive_float("dt", dt)
    near_radius = check_positive_float("near_radius", near_radius)
    accel_threshold = check_positive_float("accel_threshold", accel_threshold, allow_zero=True)
    divergence_threshold = check_positive_float("divergence_threshold", divergence_threshold)
    s = p[0] if start is None else as_array("start", start, ndim=1, last_dim=2)
    g = p[-1] if goal is None else as_array("goal", goal, ndim=1, last_dim=2)
    dist = nearest_pedestrian_distance(p, peds)
    step = np.diff(p, axis=0)
    speed = np.hypot(step[:, 0], step[:, 1]) / dt
    near = dist[:-1] < near_radius
    accel = np.diff(speed) / dt
    signs = np.sign(accel[np.abs(accel) > accel_threshold])
    line = g - s
    length = math.hypot(line[0], line[1])
    if length < 1e-9:
        raise ValueError("start and goal coincide: the straight line is undefined")
    lateral = ((p[:, 0] - s[0]) * line[1] - (p[:, 1] - s[1]) * line[0]) / length
    beyond = np.flatnonzero(np.abs(lateral) > divergence_threshold)
    onset = math.nan
    if beyond.size and np.isfinite(dist[beyond[0]]):
        onset = float(dist[beyond[0]])
    speed_near = float(speed[near].mean()) if near.any() else math.nan
    speed_far = float(speed[~near].mean()) if (~near).any() else math.nan
    return {
        "mean_speed": float(speed.mean()),
        "mean_speed_near": speed_near,
        "mean_speed_far": speed_far,
        "near_far_speed_ratio": speed_near / speed_far if speed_far > 0 else math.nan,
        "speed_changes": int(np.count_nonzero(signs[1:] != signs[:-1])),
        "mean_abs_speed_change": float(np.abs(accel).mean()),
        "divergence_onset_distance": onset,
        "max_lateral_deviation": float(np.abs(lateral).max()),
        "path_length_ratio": float(np.hypot(step[:, 0], step[:, 1]).sum() / length),
        "closest_distance": float(dist.min()),
        "near_fraction": float(near.mean()),
    }


def set_traits(episodes: NavEpisodes, **kwargs) -> dict[str, np.ndarray]:
    """:func:`trajectory_traits` of every trajectory of a set, as arrays keyed by trait.

    The straight line of each trajectory runs from its first to its last robot position, so
    simulated runs (which end within the goal radius) and clips are measured alike.
    """
    rows = [trajectory_traits(tr.robot, tr.peds, tr.dt, **kwargs) for tr in episodes]
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


# ---------------------------------------------------------------------------------------------
# the CSV format
# ---------------------------------------------------------------------------------------------

def save_scand_csv(path: str | Path, episodes: NavEpisodes) -> Path:
    """Write a set in the CSV format of :func:`load_scand_csv` (robot first, then ped_0, ...).

    Numbers are written with ``repr`` so a round trip is exact; ``t`` is ``k * dt``.
    """
    if not isinstance(episodes, NavEpisodes):
        raise TypeError(f"episodes must be a NavEpisodes, got {type(episodes).__name__}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(CSV_COLUMNS)
        for clip, tr in zip(episodes.clip_ids, episodes, strict=True):
            times = [repr(k * episodes.dt) for k in range(tr.robot.shape[0])]
            tracks = [("robot", tr.robot)] + [(f"ped_{j}", tr.peds[:, j])
                                              for j in range(tr.peds.shape[1])]
            for name, xy in tracks:
                for t, (x, y) in zip(times, xy.tolist(), strict=True):
                    writer.writerow((clip, t, name, repr(x), repr(y)))
    return path


def _parse_float(value: str | None, column: str, line: int) -> float:
    if value is None:
        raise ValueError(f"line {line}: no value in column {column!r} (short row)")
    try:
        out = float(value)
    except ValueError:
        raise ValueError(f"line {line}: column {column!r} is not a number: {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"line {line}: column {column!r} is NaN or infinite ({value!r})")
    return out


def load_scand_csv(path: str | Path, *, dt: float | None = None,
                   source: str = "csv") -> NavEpisodes:
    """Load timed robot and pedestrian positions from a CSV file (real SCAND-derived clips).

    Format
    ------
    A header row with at least the columns ``clip_id, t, agent, x, y`` (any order; further
    columns are ignored), then one row per agent and time stamp:

    ``clip_id``
        Any text naming the clip (e.g. the SCAND bag and a counter); rows of a clip need not be
        adjacent.  Clips keep the order in which they first appear.
    ``t``
        Time [s], any origin; strictly increasing within each (clip, agent).
    ``agent``
        ``robot`` or ``ped_<i>`` (``i`` a non-negative integer; pedestrians are ordered by ``i``).
        Every clip needs a robot track.
    ``x``, ``y``
        Position [m] in one fixed frame per clip (a world frame or the egocentric one).

    Without ``dt`` every track of every clip must share its clip's robot time stamps, evenly
    spaced, with one spacing for the whole file.  With ``dt`` each track is linearly
    interpolated onto ``t0, t0 + dt, ...`` over the robot's span, and the pedestrians' tracks
    must cover that span.

    Returns
    -------
    NavEpisodes
        Positions as given (times shifted to start at 0); start and goal the first and the last
        robot position; velocities by central differences.

    Raises
    ------
    ValueError
        Missing column, empty file, a non-numeric, NaN or infinite value, an unknown agent name,
        a clip without robot, time stamps that are not strictly increasing, tracks whose time
        stamps differ from the robot's, or uneven spacing (without ``dt``), naming the problem.
    """
    path = Path(path)
    if dt is not None:
        dt = check_positive_float("dt", dt)
    try:
        f = path.open(newline="", encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot open ({exc})") from None
    with f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None:
            raise ValueError(f"{path}: empty file (no header row)")
        missing = [c for c in CSV_COLUMNS if c not in reader.fieldnames]
        if missing:
            raise ValueError(f"{path}: missing column(s) {missing}; the header must contain "
                             f"{list(CSV_COLUMNS)}")
        clips: dict[str, dict[str, tuple[list[float], list[float], list[float]]]] = {}
        for line, row in enumerate(reader, start=2):
            if row["clip_id"] is None or row["agent"] is None:
                raise ValueError(f"{path}: line {line}: short row (fewer fields than the "
                                 f"header)")
            clip, agent = row["clip_id"], row["agent"].strip()
            if agent != "robot" and not _PED_NAME.match(agent):
                raise ValueError(f"{path}: line {line}: unknown agent {agent!r} (expected "
                                 f"'robot' or 'ped_<i>')")
            try:
                t, x, y = (_parse_float(row[c], c, line) for c in ("t", "x", "y"))
            except ValueError as exc:
                raise ValueError(f"{path}: {exc}") from None
            ts, xs, ys = clips.setdefault(clip, {}).setdefault(agent, ([], [], []))
            if ts and t <= ts[-1]:
                raise ValueError(f"{path}: line {line}: time stamps of clip {clip!r}, agent "
                                 f"{agent!r} are not strictly increasing ({ts[-1]} then {t})")
            ts.append(t)
            xs.append(x)
            ys.append(y)
    if not clips:
        raise ValueError(f"{path}: no data rows")
    robots, peds, spacings = [], [], []
    for clip, tracks in clips.items():
        if "robot" not in tracks:
            raise ValueError(f"{path}: clip {clip!r} has no 'robot' track")
        t_r = np.array(tracks["robot"][0])
        if t_r.shape[0] < 3:
            raise ValueError(f"{path}: clip {clip!r}: the robot track needs at least 3 samples")
        names = sorted((a for a in tracks if a != "robot"),
                       key=lambda a: int(_PED_NAME.match(a).group(1)))
        if dt is None:
            steps = np.diff(t_r)
            if np.max(np.abs(steps - steps.mean())) > 1e-6 * max(1.0, steps.mean()):
                raise ValueError(f"{path}: clip {clip!r}: robot time stamps are not evenly "
                                 f"spaced (pass dt= to resample)")
            spacings.append(float(steps.mean()))
            grid = t_r
        else:
            grid = t_r[0] + np.arange(int(np.floor((t_r[-1] - t_r[0]) / dt + 1e-9)) + 1) * dt
        robots.append(_track(tracks["robot"], grid, dt is not None))
        block = np.zeros((grid.shape[0], len(names), 2))
        for j, name in enumerate(names):
            ts = np.array(tracks[name][0])
            if dt is None and (ts.shape != t_r.shape
                               or np.max(np.abs(ts - t_r)) > 1e-6 * max(1.0, spacings[-1])):
                raise ValueError(f"{path}: clip {clip!r}: track {name!r} does not have the "
                                 f"robot's time stamps (pass dt= to resample)")
            if dt is not None and (ts[0] > grid[0] + 1e-9 or ts[-1] < grid[-1] - 1e-9):
                raise ValueError(f"{path}: clip {clip!r}: track {name!r} covers "
                                 f"[{ts[0]}, {ts[-1]}] s, not the robot's span "
                                 f"[{grid[0]}, {grid[-1]}] s")
            block[:, j] = _track(tracks[name], grid, dt is not None)
        peds.append(block)
    if dt is None:
        spread = max(spacings) - min(spacings)
        if spread > 1e-6 * max(1.0, max(spacings)):
            raise ValueError(f"{path}: clips have different time steps {sorted(set(spacings))} "
                             f"(pass dt= to resample)")
        dt = float(np.mean(spacings))
    return NavEpisodes.from_positions(robots, peds, dt, clip_ids=list(clips), source=source,
                                      info={"path": str(path)})


def _track(track, grid, resample: bool) -> np.ndarray:
    ts, xs, ys = (np.asarray(v) for v in track)
    if not resample:
        return np.stack([xs, ys], axis=-1)
    return np.stack([np.interp(grid, ts, xs), np.interp(grid, ts, ys)], axis=-1)
