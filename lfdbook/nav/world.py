"""The 2-D social-navigation world of thesis Section 3 as a Gymnasium environment.

The thesis verified its system in CoppeliaSim with an omnidirectional Robotino among pedestrians
that walk by the Social Force Model (Section 3.3), and recorded its 1500 demonstrations with
random start, goal and pedestrian positions, single or several, static or walking (Appendix A.2).
This module is a light stand-in for that simulator: a holonomic disc robot, SFM pedestrians
(:mod:`lfdbook.nav.sfm`), optional circular obstacles and wall segments, and a goal.

Robot dynamics (one step of ``dt``)
    The action is the **desired velocity** ``(vx, vy)`` [m/s] in the world frame.  It is scaled
    down to the speed limit ``max_speed`` (a disc, not the box of the action space), then the
    change from the current velocity is scaled down to ``max_accel * dt``; the robot then moves
    by ``v dt`` (semi-implicit Euler).  So ``|v| <= max_speed`` and ``|v_{t+1} - v_t| / dt <=
    max_accel`` hold for every action.  Pedestrians are stepped simultaneously from the state at
    the start of the step.

Episode end
    ``terminated`` when the robot centre is within ``goal_radius`` of the goal
    (``info["success"]``) or when the robot overlaps a pedestrian, obstacle or wall
    (``info["collision"]``, centre distance < sum of radii, the convention of
    ``social-nav-metrics``); ``truncated`` after ``max_steps`` steps.

Reward (only for reinforcement-learning experiments; the book learns from demonstrations)
    Progress towards the goal in metres, -0.01 per step, +10 on success, -10 on collision.

Defaults that are this book's choices (the thesis gives none): robot radius 0.25 m and pedestrian
radius 0.18 m (summed 0.43 m, the summed radii of the author's SFM code, which leaves room for
intimate-zone intrusions without collision as in thesis Table 3.2), ``max_speed`` 1.0 m/s,
``max_accel`` 1.5 m/s^2, goal radius 0.3 m, ``dt`` 0.1 s (the 10 Hz of the author's local
controller), 600 steps (60 s), a 12 m x 12 m arena (long enough for the ~13 m paths of Table 3.1).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, fields

import gymnasium as gym
import numpy as np

from lfdbook.nav.metrics import DEFAULT_GOAL_RADIUS, DEFAULT_PED_RADIUS, DEFAULT_ROBOT_RADIUS
from lfdbook.nav.sfm import (
    PEDESTRIAN_SFM,
    SELF_PAD,
    SFMParams,
    cap_speed,
    check_obstacles,
    check_walls,
    driving_acceleration,
    obstacle_repulsion,
    pair_fallback,
    pair_repulsion,
)
from lfdbook.validation import (
    as_array,
    check_bool,
    check_generator,
    check_instance,
    check_positive_float,
    check_positive_int,
)

__all__ = [
    "DEFAULT_NUM_PEDS_OBSERVED",
    "Episode",
    "OBS_PED_FIELDS",
    "OBS_ROBOT_FIELDS",
    "Scenario",
    "ScenarioConfig",
    "SocialNavEnv",
    "check_episode",
    "observation_layout",
    "random_scenario",
    "rollout",
    "split_observation",
]

# ---------------------------------------------------------------------------------------------
# observation layout
# ---------------------------------------------------------------------------------------------

#: The robot part of the observation, in order: (name, size).  World frame, SI units.
OBS_ROBOT_FIELDS: tuple[tuple[str, int], ...] = (
    ("robot_pos", 2),  # robot centre [m]
    ("robot_vel", 2),  # robot velocity [m/s]
    ("goal", 2),       # goal position [m]
    ("goal_rel", 2),   # goal - robot_pos, the thesis' d_goal [m]
)
#: One pedestrian slot: position and velocity relative to the robot, and 1 = slot in use.
OBS_PED_FIELDS: tuple[str, ...] = ("dx", "dy", "dvx", "dvy", "mask")
#: K, the number of nearest pedestrians in the observation.
DEFAULT_NUM_PEDS_OBSERVED = 5
_ROBOT_SIZE = sum(n for _, n in OBS_ROBOT_FIELDS)


def observation_layout(num_peds_observed: int = DEFAULT_NUM_PEDS_OBSERVED) -> dict[str, slice]:
    """Where each part sits in the flat observation vector of :class:`SocialNavEnv`.

    The vector is ``robot_pos (2), robot_vel (2), goal (2), goal_rel (2)`` followed by ``K``
    pedestrian slots of ``dx, dy, dvx, dvy, mask`` (:data:`OBS_PED_FIELDS`): the K nearest
    pedestrians by centre distance, nearest first, positions and velocities relative to the
    robot's, and unused slots all zero (mask 0).  ``"peds"`` covers all slots; reshape it to
    ``(K, 5)``.  Size: ``8 + 5 K`` (33 for the default K = 5).
    """
    k = check_positive_int("num_peds_observed", num_peds_observed)
    layout, start = {}, 0
    for name, size in OBS_ROBOT_FIELDS:
        layout[name] = slice(start, start + size)
        start += size
    layout["peds"] = slice(start, start + len(OBS_PED_FIELDS) * k)
    return layout


def split_observation(obs, num_peds_observed: int = DEFAULT_NUM_PEDS_OBSERVED
                      ) -> dict[str, np.ndarray]:
    """Split observations (..., 8 + 5K) into named arrays; ``"peds"`` is (..., K, 5)."""
    layout = observation_layout(num_peds_observed)
    obs = np.asarray(obs)
    if obs.shape[-1:] != (layout["peds"].stop,):
        raise ValueError(f"obs must have {layout['peds'].stop} entries in its last dimension for "
                         f"num_peds_observed={num_peds_observed}, got shape {obs.shape}")
    parts = {name: obs[..., sl] for name, sl in layout.items()}
    parts["peds"] = parts["peds"].reshape(*obs.shape[:-1], num_peds_observed,
                                          len(OBS_PED_FIELDS))
    return parts


# ---------------------------------------------------------------------------------------------
# scenarios
# ---------------------------------------------------------------------------------------------

_DEFAULT_BOUNDS = ((-6.0, -6.0), (6.0, 6.0))


def _vec2(name, x) -> np.ndarray:
    return as_array(name, x, ndim=1, last_dim=2)


def _rows(name, x, width, num=None) -> np.ndarray:
    if x is None or np.size(x) == 0:
        if x is not None:
            as_array(name, x, ndim=(1, 2), allow_empty=True)
        arr = np.zeros((0, width))
    else:
        arr = as_array(name, x, ndim=2, last_dim=width)
    if num is not None and arr.shape[0] != num:
        raise ValueError(f"{name} must have {num} rows (one per pedestrian), got {arr.shape}")
    return arr


def _check_bounds(bounds) -> np.ndarray:
    b = as_array("bounds", bounds, ndim=2)
    if b.shape != (2, 2) or np.any(b[1] <= b[0]):
        raise ValueError(f"bounds must be [[xmin, ymin], [xmax, ymax]] with max > min, got {b}")
    return b


@dataclass(eq=False)
class Scenario:
    """One navigation task: robot start and goal, pedestrians, obstacles, walls and arena.

    Parameters
    ----------
    start, goal
        Robot start and goal [m], shape (2,).
    ped_pos
        Initial pedestrian positions, (P, 2); P may be 0.
    ped_goals
        Pedestrian goals, (P, 2); defaults to ``ped_pos`` (everyone stands).
    ped_static
        (P,) booleans; static pedestrians never move.  Defaults to "goal == position".
    ped_speed
        Desired walking speeds [m/s], (P,); default ``PEDESTRIAN_SFM.desired_speed`` for walkers
        and 0 for static pedestrians.
    ped_vel
        Initial velocities, (P, 2); default: walkers already walk towards their goals at their
        desired speed (so a scenario's encounter happens where it was placed), static ones 0.
    obstacles
        Circles (K, 3) ``[cx, cy, radius]``.
    walls
        Segments (W, 4) ``[x0, y0, x1, y1]``.
    bounds
        Arena ``[[xmin, ymin], [xmax, ymax]]`` [m]; used to generate scenarios and to draw them
        (the robot is not confined to it: add walls for that).
    """

    start: np.ndarray
    goal: np.ndarray
    ped_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    ped_goals: np.ndarray | None = None
    ped_static: np.ndarray | None = None
    ped_speed: np.ndarray | None = None
    ped_vel: np.ndarray | None = None
    obstacles: np.ndarray | None = None
    walls: np.ndarray | None = None
    bounds: np.ndarray = field(default_factory=lambda: np.array(_DEFAULT_BOUNDS))

    def __post_init__(self):
        self.start = _vec2("start", self.start)
        self.goal = _vec2("goal", self.goal)
        self.ped_pos = _rows("ped_pos", self.ped_pos, 2)
        num = self.ped_pos.shape[0]
        self.ped_goals = (self.ped_pos.copy() if self.ped_goals is None
                          else _rows("ped_goals", self.ped_goals, 2, num))
        if self.ped_static is None:
            self.ped_static = np.all(self.ped_goals == self.ped_pos, axis=1)
        else:
            static = np.asarray(self.ped_static)
            if static.dtype != np.bool_:
                static = as_array("ped_static", static, ndim=1, allow_empty=True)
                if not np.all((static == 0) | (static == 1)):
                    raise ValueError("ped_static must hold booleans (or 0/1)")
            if static.shape != (num,):
                raise ValueError(f"ped_static must have shape ({num},), got {static.shape}")
            self.ped_static = static.astype(bool)
        moving = ~self.ped_static
        if self.ped_speed is None:
            self.ped_speed = np.where(moving, PEDESTRIAN_SFM.desired_speed, 0.0)
        else:
            speed = as_array("ped_speed", self.ped_speed, ndim=1, allow_empty=True)
            if speed.shape != (num,) or np.any(speed < 0):
                raise ValueError(f"ped_speed must be >= 0 with shape ({num},), got {speed}")
            self.ped_speed = np.where(moving, speed, 0.0)
        if self.ped_vel is None:
            to_goal = self.ped_goals - self.ped_pos
            dist = np.linalg.norm(to_goal, axis=1, keepdims=True)
            self.ped_vel = np.where(dist > 1e-9, to_goal / np.maximum(dist, 1e-9), 0.0) \
                * self.ped_speed[:, None]
        else:
            self.ped_vel = _rows("ped_vel", self.ped_vel, 2, num)
            if np.any(self.ped_vel[self.ped_static] != 0):
                raise ValueError("ped_vel must be zero for static pedestrians (ped_static)")
        self.obstacles = check_obstacles(self.obstacles)
        self.walls = check_walls(self.walls)
        self.bounds = _check_bounds(self.bounds)

    @property
    def num_peds(self) -> int:
        """P, the number of pedestrians."""
        return self.ped_pos.shape[0]

    def to_dict(self) -> dict:
        """A JSON-able dict (lists of floats); :meth:`from_dict` inverts it exactly."""
        out = {"version": 1}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict) -> Scenario:
        """Build a scenario from :meth:`to_dict` output (unknown keys raise ``ValueError``)."""
        if not isinstance(data, dict):
            raise TypeError(f"scenario data must be a dict, got {type(data).__name__}")
        data = dict(data)
        version = data.pop("version", 1)
        if version != 1:
            raise ValueError(f"scenario version {version!r} is not supported (expected 1)")
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"scenario has unknown keys {sorted(unknown)}")
        for key in ("ped_pos", "ped_goals", "ped_vel", "obstacles", "walls"):
            if key in data and data[key] is not None and len(data[key]) == 0:
                data[key] = None if key != "ped_pos" else np.zeros((0, 2))
        return cls(**data)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name))
                   for f in fields(self))

    __hash__ = None


@dataclass(frozen=True)
class ScenarioConfig:
    """How :func:`random_scenario` draws tasks (thesis Appendix A.2: random start, goal and
    pedestrians; single or several; static or walking).  All values are this book's choices.

    Parameters
    ----------
    bounds
        Arena ``[[xmin, ymin], [xmax, ymax]]`` [m]: 12 m x 12 m centred on the origin.
    min_peds, max_peds
        The number of pedestrians is uniform in ``[min_peds, max_peds]``: 0 to 5.
    p_static
        Probability that a pedestrian stands still: 0.5.
    margin
        Start, goal and pedestrians keep this far from the arena edge [m]: 1.0.
    min_start_goal_distance
        [m]: 6.0 (tasks of 6 to ~14 m; the thesis' Table 3.1 paths are ~13 m).
    clearance
        Pedestrians start at least this far from the robot start and goal [m]: 1.0.
    goal_clearance
        Where pedestrians end up (a static one's place, a walker's goal) keeps at least this far
        from the robot's goal [m]: 2.0.  The SFM robot stops where the goal's pull (at most
        ``v0 / tau``, 0.26 m/s^2) balances a pedestrian's push, about 1.2 m from a standing
        pedestrian, so a pedestrian parked on the goal would make the task unsolvable.
    lateral_spread
        Standard deviation [m] of a static pedestrian's offset from the start-goal line: 1.0
        (static pedestrians are placed near the path so that they matter).
    ped_speed_range
        Walking speeds are uniform in this range [m/s]: (0.6, 1.2).
    """

    bounds: tuple[tuple[float, float], tuple[float, float]] = _DEFAULT_BOUNDS
    min_peds: int = 0
    max_peds: int = 5
    p_static: float = 0.5
    margin: float = 1.0
    min_start_goal_distance: float = 6.0
    clearance: float = 1.0
    goal_clearance: float = 2.0
    lateral_spread: float = 1.0
    ped_speed_range: tuple[float, float] = (0.6, 1.2)

    def __post_init__(self):
        b = _check_bounds(self.bounds)
        object.__setattr__(self, "bounds", tuple(map(tuple, b.tolist())))
        check_positive_int("min_peds", self.min_peds, minimum=0)
        check_positive_int("max_peds", self.max_peds, minimum=self.min_peds)
        check_positive_float("p_static", self.p_static, allow_zero=True)
        if self.p_static > 1:
            raise ValueError(f"p_static must lie in [0, 1], got {self.p_static}")
        for name in ("margin", "clearance", "goal_clearance", "lateral_spread",
                     "min_start_goal_distance"):
            check_positive_float(name, getattr(self, name), allow_zero=True)
        if np.any(b[1] - b[0] <= 2 * self.margin):
            raise ValueError(f"margin {self.margin} leaves no room inside bounds {b.tolist()}")
        lo, hi = (check_positive_float("ped_speed_range", v) for v in self.ped_speed_range)
        if hi < lo:
            raise ValueError(f"ped_speed_range must be (low, high), got {self.ped_speed_range}")


def random_scenario(rng: np.random.Generator, config: ScenarioConfig | None = None, *,
                    ped_radius: float = DEFAULT_PED_RADIUS, max_tries: int = 200) -> Scenario:
    """Draw a random task from ``rng`` (thesis Appendix A.2).

    Start and goal are uniform inside the arena (less ``margin``) and at least
    ``min_start_goal_distance`` apart.  Each static pedestrian stands near a random point of the
    start-goal segment (20-80 % of the way, Gaussian lateral offset); each walking pedestrian
    starts at a uniform point of the arena and walks through such a point of the robot's path to
    its mirror image, so the encounters the controllers must handle actually happen.  Positions
    that would overlap another pedestrian, start within ``clearance`` of the robot's start or
    goal, or end within ``goal_clearance`` of the robot's goal are redrawn (a pedestrian that
    cannot be placed in ``max_tries`` draws is left out).
    """
    check_generator("rng", rng)
    cfg = ScenarioConfig() if config is None else config
    if not isinstance(cfg, ScenarioConfig):
        raise TypeError(f"config must be a ScenarioConfig, got {type(cfg).__name__}")
    bounds = np.array(cfg.bounds)
    lo, hi = bounds[0] + cfg.margin, bounds[1] - cfg.margin
    if np.linalg.norm(hi - lo) < cfg.min_start_goal_distance:
        raise ValueError(f"min_start_goal_distance {cfg.min_start_goal_distance} does not fit in "
                         f"the arena {bounds.tolist()} with margin {cfg.margin}")
    start = rng.uniform(lo, hi)
    for _ in range(10 * max_tries):
        goal = rng.uniform(lo, hi)
        if np.linalg.norm(goal - start) >= cfg.min_start_goal_distance:
            break
    else:  # pragma: no cover - only for configs that barely fit
        raise ValueError("could not draw a goal far enough from the start; lower "
                         "min_start_goal_distance")
    path = goal - start
    normal = np.array([-path[1], path[0]]) / np.linalg.norm(path)
    num = int(rng.integers(cfg.min_peds, cfg.max_peds + 1))
    pos, goals, static = [], [], []
    for _ in range(num):
        is_static = bool(rng.random() < cfg.p_static)
        for _ in range(max_tries):
            crossing = start + rng.uniform(0.2, 0.8) * path
            if is_static:
                p = crossing + normal * rng.normal(0.0, cfg.lateral_spread)
                g = p
            else:
                p = rng.uniform(lo, hi)
                g = np.clip(2 * crossing - p, lo, hi)
            ok = (np.all(p >= lo) and np.all(p <= hi)
                  and np.linalg.norm(p - start) >= cfg.clearance
                  and np.linalg.norm(p - goal) >= cfg.clearance
                  and np.linalg.norm(g - goal) >= cfg.goal_clearance
                  and all(np.linalg.norm(p - q) >= 2 * ped_radius + 0.2 for q in pos)
                  and (is_static or np.linalg.norm(g - p) > 1.0))
            if ok:
                pos.append(p)
                goals.append(g)
                static.append(is_static)
                break
    count = len(pos)
    speed = rng.uniform(*cfg.ped_speed_range, size=count)
    return Scenario(start=start, goal=goal, ped_pos=np.reshape(pos, (count, 2)),
                    ped_goals=np.reshape(goals, (count, 2)), ped_static=np.array(static, bool),
                    ped_speed=speed, bounds=bounds)


# ---------------------------------------------------------------------------------------------
# the environment
# ---------------------------------------------------------------------------------------------

def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=np.float64)
    arr.flags.writeable = False
    return arr


class SocialNavEnv(gym.Env):
    """Holonomic disc robot among Social-Force pedestrians (thesis Section 3, Appendix A.2).

    Parameters
    ----------
    dt
        Step [s]; 0.1.
    max_steps
        Time limit in steps (``truncated`` afterwards); 600 (60 s).
    robot_radius, ped_radius
        [m]; 0.25 and 0.18.
    max_speed, max_accel
        Robot limits [m/s], [m/s^2]; 1.0 and 1.5 (see the module docstring for how actions are
        clipped).
    goal_radius
        [m]; 0.3.
    num_peds_observed
        K, pedestrian slots in the observation (:func:`observation_layout`); 5.
    sensor_range
        Pedestrians farther than this [m] are left out of the observation; ``None`` = no limit.
        ``info`` always has all of them.
    peds_react_to_robot
        If True (default) the robot is one more agent in the pedestrians' Social Force Model and
        they evade it; if False they walk as if it were not there (the harder, "invisible
        robot" test of CrowdNav-style benchmarks).
    ped_params
        :class:`lfdbook.nav.sfm.SFMParams` of the pedestrians; default thesis Table B.1.  Its
        ``desired_speed`` is not used: every scenario carries per-pedestrian speeds.
    scenario_config
        :class:`ScenarioConfig` for the scenarios :meth:`reset` draws when none is given.
    render_mode
        Only ``None`` (plot recorded episodes instead, e.g. with matplotlib).

    Notes
    -----
    ``reset(seed=s)`` draws the scenario from ``self.np_random`` (same seed, same scenario and,
    since stepping is deterministic, same trajectory for the same actions);
    ``reset(options={"scenario": sc})`` runs a given :class:`Scenario` (or its ``to_dict``).

    ``info`` (after ``reset`` and every ``step``) holds the full state, as fresh copies:
    ``robot_pos``, ``robot_vel``, ``goal``, ``ped_pos`` (P, 2), ``ped_vel`` (P, 2),
    ``ped_static`` (P,), ``obstacles``, ``walls``, ``distance_to_goal``, ``min_ped_distance``
    (centre to centre, ``inf`` without pedestrians), ``collision`` (bool), ``collision_with``
    (``"pedestrian"``, ``"obstacle"``, ``"wall"`` or ``None``), ``success``, ``time`` [s] and
    ``step``.
    """

    metadata = {"render_modes": [], "render_fps": 10}

    def __init__(self, *, dt: float = 0.1, max_steps: int = 600,
                 robot_radius: float = DEFAULT_ROBOT_RADIUS,
                 ped_radius: float = DEFAULT_PED_RADIUS, max_speed: float = 1.0,
                 max_accel: float = 1.5, goal_radius: float = DEFAULT_GOAL_RADIUS,
                 num_peds_observed: int = DEFAULT_NUM_PEDS_OBSERVED,
                 sensor_range: float | None = None, peds_react_to_robot: bool = True,
                 ped_params: SFMParams = PEDESTRIAN_SFM,
                 scenario_config: ScenarioConfig | None = None, render_mode: str | None = None):
        super().__init__()
        self.dt = check_positive_float("dt", dt)
        self.max_steps = check_positive_int("max_steps", max_steps)
        self.robot_radius = check_positive_float("robot_radius", robot_radius)
        self.ped_radius = check_positive_float("ped_radius", ped_radius)
        self.max_speed = check_positive_float("max_speed", max_speed)
        self.max_accel = check_positive_float("max_accel", max_accel)
        self.goal_radius = check_positive_float("goal_radius", goal_radius)
        self.num_peds_observed = check_positive_int("num_peds_observed", num_peds_observed)
        self.sensor_range = (math.inf if sensor_range is None
                             else check_positive_float("sensor_range", sensor_range))
        self.peds_react_to_robot = check_bool("peds_react_to_robot", peds_react_to_robot)
        self.ped_params = check_instance("ped_params", ped_params, SFMParams, "an SFMParams")
        if scenario_config is not None and not isinstance(scenario_config, ScenarioConfig):
            raise TypeError("scenario_config must be a ScenarioConfig, got "
                            f"{type(scenario_config).__name__}")
        self.scenario_config = scenario_config or ScenarioConfig()
        if render_mode is not None:
            raise ValueError(f"render_mode must be None (no built-in renderer), got "
                             f"{render_mode!r}")
        self.render_mode = None

        self.action_space = gym.spaces.Box(-self.max_speed, self.max_speed, (2,), np.float32)
        layout = observation_layout(self.num_peds_observed)
        size = layout["peds"].stop
        low = np.full(size, -np.inf, np.float32)
        high = np.full(size, np.inf, np.float32)
        mask_idx = np.arange(layout["peds"].start + 4, size, len(OBS_PED_FIELDS))
        low[mask_idx], high[mask_idx] = 0.0, 1.0
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.scenario: Scenario | None = None

    # -- reset ----------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode: a given scenario (``options={"scenario": ...}``) or a random one."""
        super().reset(seed=seed)
        options = {} if options is None else options
        if not isinstance(options, dict):
            raise TypeError(f"options must be a dict, got {type(options).__name__}")
        unknown = set(options) - {"scenario"}
        if unknown:
            raise ValueError(f"options has unknown keys {sorted(unknown)}; known: ['scenario']")
        scenario = options.get("scenario")
        if scenario is None:
            scenario = random_scenario(self.np_random, self.scenario_config,
                                       ped_radius=self.ped_radius)
        elif isinstance(scenario, dict):
            scenario = Scenario.from_dict(scenario)
        elif not isinstance(scenario, Scenario):
            raise TypeError(f"options['scenario'] must be a Scenario or a dict, got "
                            f"{type(scenario).__name__}")
        self._load(scenario)
        obs, dist = self._observe()
        return obs, self._info(dist, False, None, False)

    def _load(self, sc: Scenario) -> None:
        """Copy the scenario into preallocated state buffers (nothing is allocated per step)."""
        self.scenario = sc
        num = sc.num_peds
        self._num = num
        # Rows 0..P-1 are the pedestrians, row P the robot: the pedestrians' SFM sources are a
        # view of the first P (+1 when they react to the robot) rows, so no concatenation.
        self._pos = np.empty((num + 1, 2))
        self._vel = np.zeros((num + 1, 2))
        self._pos[:num] = sc.ped_pos
        self._vel[:num] = sc.ped_vel
        self._pos[num] = sc.start
        self._ped_pos, self._ped_vel = self._pos[:num], self._vel[:num]
        n_src = num + 1 if self.peds_react_to_robot else num
        self._src_pos, self._src_vel = self._pos[:n_src], self._vel[:n_src]
        self._ped_goals = sc.ped_goals.copy()
        self._ped_speed = sc.ped_speed.copy()
        self._moving = (~sc.ped_static).astype(np.float64)[:, None]
        self._ped_static = sc.ped_static.copy()
        self._ped_static.flags.writeable = False
        self._radius_sum = np.full((num, n_src), 2 * self.ped_radius)
        if self.peds_react_to_robot:
            self._radius_sum[:, num] = self.ped_radius + self.robot_radius
        self._self_pad = np.zeros((num, n_src))
        self._self_pad[:, :num] = np.eye(num) * SELF_PAD
        self._fallback = pair_fallback(num, n_src, np.zeros((num, 2)))
        self._ped_radius_arr = np.full(num, self.ped_radius)
        self._rx, self._ry = float(sc.start[0]), float(sc.start[1])
        self._rvx = self._rvy = 0.0
        self._goal = _readonly(sc.goal)
        self._gx, self._gy = float(sc.goal[0]), float(sc.goal[1])
        self._obstacles = _readonly(sc.obstacles)
        self._walls = _readonly(sc.walls)
        self._has_static_geometry = bool(sc.obstacles.shape[0] or sc.walls.shape[0])
        self._steps = 0
        self._prev_goal_dist = math.hypot(self._gx - self._rx, self._gy - self._ry)

    # -- step -----------------------------------------------------------------------------------

    def step(self, action):
        """Advance ``dt``: clip the action to the limits, move robot and pedestrians, check."""
        if self.scenario is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) (desired vx, vy), got {a.shape}")
        if a.dtype.kind not in "fiu":
            raise TypeError(f"action must be real numbers, got dtype {a.dtype}")
        ax, ay = float(a[0]), float(a[1])
        if not (math.isfinite(ax) and math.isfinite(ay)):
            raise ValueError(f"action contains NaN or infinite values: {a}")
        dt = self.dt
        p = self.ped_params

        # Pedestrians: accelerations from the state at the start of the step.
        num = self._num
        if num:
            ped_pos, ped_vel = self._ped_pos, self._ped_vel
            acc, e = driving_acceleration(ped_pos, ped_vel, self._ped_goals, self._ped_speed, p)
            acc += pair_repulsion(ped_pos, ped_vel, e, self._src_pos, self._src_vel,
                                   self._radius_sum, self._self_pad, self._fallback, p)
            if self._has_static_geometry:
                acc += obstacle_repulsion(ped_pos, self._ped_radius_arr, self._obstacles,
                                           self._walls, p)
            acc *= self._moving
            acc *= dt
            ped_vel += acc
            cap_speed(ped_vel, p.max_speed)

        # Robot: the desired velocity, limited in speed and then in acceleration.
        speed = math.hypot(ax, ay)
        if speed > self.max_speed:
            ax, ay = ax * (self.max_speed / speed), ay * (self.max_speed / speed)
        dvx, dvy = ax - self._rvx, ay - self._rvy
        dv = math.hypot(dvx, dvy)
        dv_max = self.max_accel * dt
        if dv > dv_max:
            dvx, dvy = dvx * (dv_max / dv), dvy * (dv_max / dv)
        self._rvx += dvx
        self._rvy += dvy
        self._rx += self._rvx * dt
        self._ry += self._rvy * dt
        self._vel[num, 0], self._vel[num, 1] = self._rvx, self._rvy
        self._pos[num, 0], self._pos[num, 1] = self._rx, self._ry
        if num:
            ped_pos += ped_vel * dt
        self._steps += 1

        obs, dist = self._observe()
        collision_with = None
        if num and dist.min() < self.robot_radius + self.ped_radius:
            collision_with = "pedestrian"
        elif self._has_static_geometry:
            collision_with = self._static_collision()
        collision = collision_with is not None
        goal_dist = math.hypot(self._gx - self._rx, self._gy - self._ry)
        success = (not collision) and goal_dist < self.goal_radius
        terminated = collision or success
        truncated = (not terminated) and self._steps >= self.max_steps
        reward = self._prev_goal_dist - goal_dist - 0.01
        reward += 10.0 if success else (-10.0 if collision else 0.0)
        self._prev_goal_dist = goal_dist
        return obs, reward, terminated, truncated, self._info(dist, collision, collision_with,
                                                              success, goal_dist)

    def _static_collision(self) -> str | None:
        r = self.robot_radius
        pos = self._pos[self._num]
        obst = self._obstacles
        if obst.shape[0]:
            d = obst[:, :2] - pos
            if np.any(np.einsum("ij,ij->i", d, d) < (obst[:, 2] + r) ** 2):
                return "obstacle"
        walls = self._walls
        if walls.shape[0]:
            a, ab = walls[:, :2], walls[:, 2:] - walls[:, :2]
            ap = pos - a
            s = np.clip(np.einsum("ij,ij->i", ap, ab)
                        / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18), 0.0, 1.0)
            d = ap - s[:, None] * ab
            if np.any(np.einsum("ij,ij->i", d, d) < r * r):
                return "wall"
        return None

    # -- observation and info -------------------------------------------------------------------

    def _observe(self) -> tuple[np.ndarray, np.ndarray]:
        """The observation (a fresh float32 array) and the robot-pedestrian distances (P,)."""
        k = self.num_peds_observed
        obs = np.zeros(_ROBOT_SIZE + len(OBS_PED_FIELDS) * k, np.float32)
        rx, ry, gx, gy = self._rx, self._ry, self._gx, self._gy
        obs[0], obs[1], obs[2], obs[3] = rx, ry, self._rvx, self._rvy
        obs[4], obs[5], obs[6], obs[7] = gx, gy, gx - rx, gy - ry
        num = self._num
        if not num:
            return obs, np.zeros(0)
        rel = self._ped_pos - self._pos[num]
        dist = np.hypot(rel[:, 0], rel[:, 1])
        if num > k:
            idx = np.argpartition(dist, k - 1)[:k]
            idx = idx[np.argsort(dist[idx], kind="stable")]
        else:
            idx = np.argsort(dist, kind="stable")
        if self.sensor_range < math.inf:
            idx = idx[dist[idx] <= self.sensor_range]
        n = idx.shape[0]
        block = obs[_ROBOT_SIZE:].reshape(k, len(OBS_PED_FIELDS))
        block[:n, 0:2] = rel[idx]
        block[:n, 2:4] = self._ped_vel[idx] - self._vel[num]
        block[:n, 4] = 1.0
        return obs, dist

    def _info(self, dist, collision, collision_with, success, goal_dist=None) -> dict:
        if goal_dist is None:
            goal_dist = math.hypot(self._gx - self._rx, self._gy - self._ry)
        return {
            "robot_pos": np.array((self._rx, self._ry)),
            "robot_vel": np.array((self._rvx, self._rvy)),
            "goal": self._goal.copy(),
            "ped_pos": self._ped_pos.copy(),
            "ped_vel": self._ped_vel.copy(),
            "ped_static": self._ped_static.copy(),
            "obstacles": self._obstacles.copy(),
            "walls": self._walls.copy(),
            "distance_to_goal": goal_dist,
            "min_ped_distance": float(dist.min()) if dist.shape[0] else math.inf,
            "collision": bool(collision),
            "collision_with": collision_with,
            "success": bool(success),
            "time": self._steps * self.dt,
            "step": self._steps,
        }

    def render(self):
        """No built-in renderer (``render_mode`` is always ``None``): plot an :class:`Episode`."""
        return None


# ---------------------------------------------------------------------------------------------
# recorded episodes
# ---------------------------------------------------------------------------------------------

@dataclass(eq=False)
class Episode:
    """A recorded episode, ready for :mod:`lfdbook.nav.metrics` (``robot``, ``peds``, ``dt``).

    Attributes
    ----------
    robot, robot_vel
        (T, 2): robot positions and velocities at ``t = 0, dt, ..., (T-1) dt`` (the initial
        state included, so ``T = steps + 1``).
    peds, ped_vel
        (T, P, 2).
    actions
        (T-1, 2) the actions as given (before the world's clipping); ``rewards`` (T-1,).
    dt
        Sample period [s].
    success, collision, truncated
        How the episode ended; ``truncated`` is True when the world's time limit or the
        ``max_steps`` of :func:`rollout` stopped it before the goal or a collision.
    goal, robot_radius, ped_radius, goal_radius, scenario
        What the metrics need besides the trajectories.
    collision_with
        What the robot hit: ``"pedestrian"``, ``"obstacle"`` or ``"wall"`` (the world's
        ``info["collision_with"]`` at the last step); ``None`` without a collision.
    """

    robot: np.ndarray
    robot_vel: np.ndarray
    peds: np.ndarray
    ped_vel: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    dt: float
    success: bool
    collision: bool
    truncated: bool
    goal: np.ndarray
    robot_radius: float
    ped_radius: float
    goal_radius: float
    scenario: Scenario
    collision_with: str | None = None

    @property
    def outcome(self) -> str:
        """How the episode ended, in words: "success in 12.3 s", "collision at ...", ..."""
        t_end = self.num_steps * self.dt
        if self.collision:
            kind = f" with a {self.collision_with}" if self.collision_with else ""
            return f"collision{kind} at {t_end:.1f} s"
        if self.success:
            return f"success in {t_end:.1f} s"
        return f"time-out after {t_end:.1f} s"

    @property
    def num_steps(self) -> int:
        """Steps taken (``T - 1``)."""
        return self.actions.shape[0]

    @property
    def times(self) -> np.ndarray:
        """(T,) sample times [s]."""
        return np.arange(self.robot.shape[0]) * self.dt


def check_episode(name: str, episode) -> Episode:
    """``episode`` if it is an :class:`Episode`, else a TypeError naming ``name``.

    Parameters
    ----------
    name : str
        The argument's name, for the message.
    episode : object
        The value to check.

    Returns
    -------
    Episode
        ``episode``, unchanged.

    Raises
    ------
    TypeError
        If ``episode`` is not an :class:`Episode` (from :func:`rollout`).
    """
    return check_instance(name, episode, Episode, "an lfdbook.nav.world.Episode (from rollout)")


def rollout(env, controller, scenario: Scenario | dict | None = None,
            max_steps: int | None = None, *, seed: int | None = None) -> Episode:
    """Run ``controller`` in ``env`` for one episode and record it (thesis Section 3.3).

    Parameters
    ----------
    env
        A :class:`SocialNavEnv`, raw or wrapped (e.g. from ``gymnasium.make``).
    controller
        A callable ``(obs, info) -> action``; e.g. :class:`lfdbook.nav.sfm.SFMController`, a
        trained policy, or ``lambda obs, info: env.action_space.sample()``.  A ``reset()``
        method, if it has one, is called first.
    scenario
        The task; ``None`` draws one from ``seed``.
    max_steps
        Stop after this many steps even if the world's own limit is longer (counted as
        ``truncated``); default: the world's ``max_steps``.
    seed
        Passed to ``env.reset``.
    """
    base = getattr(env, "unwrapped", env)
    if not isinstance(base, SocialNavEnv):
        raise TypeError(f"env must be a SocialNavEnv (or wrap one), got {type(base).__name__}")
    if not callable(controller):
        raise TypeError(f"controller must be callable (obs, info) -> action, got "
                        f"{type(controller).__name__}")
    limit = base.max_steps if max_steps is None else check_positive_int("max_steps", max_steps)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral)):
        raise TypeError(f"seed must be an integer or None, got {seed!r}")
    options = None if scenario is None else {"scenario": scenario}
    obs, info = env.reset(seed=seed, options=options)
    if callable(getattr(controller, "reset", None)):
        controller.reset()
    robot, robot_vel = [info["robot_pos"]], [info["robot_vel"]]
    peds, ped_vel = [info["ped_pos"]], [info["ped_vel"]]
    actions, rewards = [], []
    terminated = truncated = False
    for _ in range(limit):
        action = np.asarray(controller(obs, info), dtype=np.float64)
        obs, reward, terminated, truncated, info = env.step(action)
        actions.append(action)
        rewards.append(reward)
        robot.append(info["robot_pos"])
        robot_vel.append(info["robot_vel"])
        peds.append(info["ped_pos"])
        ped_vel.append(info["ped_vel"])
        if terminated or truncated:
            break
    num = base.scenario.num_peds
    return Episode(
        robot=np.stack(robot), robot_vel=np.stack(robot_vel),
        peds=np.stack(peds).reshape(len(peds), num, 2),
        ped_vel=np.stack(ped_vel).reshape(len(peds), num, 2),
        actions=np.reshape(actions, (len(actions), 2)), rewards=np.asarray(rewards, float),
        dt=base.dt, success=bool(info["success"]), collision=bool(info["collision"]),
        truncated=bool(truncated or not terminated), goal=np.array(info["goal"]),
        robot_radius=base.robot_radius, ped_radius=base.ped_radius,
        goal_radius=base.goal_radius, scenario=base.scenario,
        collision_with=info["collision_with"] if info["collision"] else None)
