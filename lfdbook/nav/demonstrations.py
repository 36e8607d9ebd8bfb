"""Navigation demonstrations: the simulated SFM set of thesis Appendix A.2 and its two datasets.

The thesis trains its Data-Driven Global Controller (Section 3.2.1) and its Data-Driven Local
Controller (Section 3.2.2) on 1500 trajectories of a robot driven by the Social Force Model among
random pedestrians (Appendix A.2).  This module

1. records such a set in :class:`lfdbook.nav.world.SocialNavEnv` with the robot's hand-crafted
   SFM controller (:func:`simulate_sfm_demonstrations`), keeping successful runs only;
2. turns recorded episodes into the **global** dataset, time -> robot position given the scene
   configuration (:func:`global_dataset`, a :class:`lfdbook.data.demonstrations.Demonstrations`);
3. turns them into the **local** dataset, (relative goal, relative pedestrians) -> velocity
   (:func:`local_dataset`, a :class:`LocalDataset`, with :meth:`LocalDataset.to_demonstrations`
   for the CNP).

All three work on :class:`NavEpisodes`, a light container of variable-length trajectories that
the SCAND-like set and the CSV loader of :mod:`lfdbook.nav.scand` return as well.

Velocities used as training targets
    The local dataset's target for step ``t`` is the velocity the robot actually realised over the
    next step, ``(p_{t+1} - p_t) / dt``.  In the simulator this equals the world's velocity state
    after the step (semi-implicit Euler), and it is also what positions-only real data (SCAND)
    give, so both sources are processed the same way.
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.jsonfile import dumps_versioned, loads_versioned
from lfdbook.nav import frames
from lfdbook.nav.sfm import ROBOT_SFM, SFMController, SFMParams
from lfdbook.nav.world import (
    OBS_PED_FIELDS,
    Episode,
    Scenario,
    ScenarioConfig,
    SocialNavEnv,
    random_scenario,
    rollout,
    split_observation,
)
from lfdbook.seeding import check_seed
from lfdbook.validation import as_array, check_positive_float, check_positive_int

__all__ = [
    "DEMO_SCENARIO_CONFIG",
    "GLOBAL_FRAMES",
    "LocalDataset",
    "NavEpisodes",
    "NavTrajectory",
    "from_global_frame",
    "global_context",
    "global_context_layout",
    "global_dataset",
    "local_dataset",
    "local_features_from_observation",
    "local_layout",
    "resample_path",
    "simulate_sfm_demonstrations",
    "to_global_frame",
]

#: Scenario distribution of the simulated demonstrations (thesis Appendix A.2: random start, goal
#: and pedestrians; single and multiple, stationary and walking).  This book's choices: 1 to 5
#: pedestrians (every demonstration has at least one, so every one shows an interaction), each
#: standing with probability 0.5; the rest of :class:`~lfdbook.nav.world.ScenarioConfig`'s
#: defaults (12 m x 12 m arena, tasks of at least 6 m).
DEMO_SCENARIO_CONFIG = ScenarioConfig(min_peds=1, max_peds=5, p_static=0.5)

#: Coordinate frames of the global dataset (see :func:`to_global_frame`).
GLOBAL_FRAMES = ("start", "egocentric", "world")


# ---------------------------------------------------------------------------------------------
# the container
# ---------------------------------------------------------------------------------------------

class NavTrajectory(NamedTuple):
    """One recorded trajectory of a :class:`NavEpisodes` set (``episodes[i]``)."""

    robot: np.ndarray       # (T, 2)
    robot_vel: np.ndarray   # (T, 2)
    peds: np.ndarray        # (T, P, 2)
    ped_vel: np.ndarray     # (T, P, 2)
    start: np.ndarray       # (2,)
    goal: np.ndarray        # (2,)
    dt: float


def _gradient(pos: np.ndarray, dt: float) -> np.ndarray:
    """Velocities of sampled positions (T, ...) by second-order central differences."""
    if pos.shape[0] < 2:
        return np.zeros_like(pos)
    return np.gradient(pos, dt, axis=0, edge_order=1)


@dataclass(eq=False)
class NavEpisodes:
    """A set of recorded navigation trajectories of different lengths (thesis Appendix A).

    Attributes
    ----------
    robot, robot_vel
        Lists of (T_i, 2) arrays: positions [m] and velocities [m/s] at ``t = 0, dt, ...``.
    peds, ped_vel
        Lists of (T_i, P_i, 2) arrays (``P_i`` may be 0).
    dt
        Sample period [s], shared by all trajectories.
    start, goal
        (n, 2): the task's start and goal.  Simulated runs keep the scenario's; clips cut from
        real (or SCAND-like) driving use the first and the last robot position.
    ped_static
        Optional list of (P_i,) booleans (known in simulation only).
    scenarios
        Optional list of the :class:`~lfdbook.nav.world.Scenario` each run was recorded in.
    clip_ids
        One string per trajectory (e.g. ``"12"`` or ``"12/rot90"`` for an augmented copy).
    source
        Where the set comes from: ``"sfm-simulation"``, ``"scand-like-synthetic"``, ``"csv"``...
    info
        Free-form JSON-able facts about the set (seed, discarded runs, timing, ...).

    Velocities of sets built from positions only (SCAND-like, CSV) are central differences of
    the positions (``numpy.gradient``); simulated sets carry the world's velocity state.
    """

    robot: list[np.ndarray]
    robot_vel: list[np.ndarray]
    peds: list[np.ndarray]
    ped_vel: list[np.ndarray]
    dt: float
    start: np.ndarray
    goal: np.ndarray
    ped_static: list[np.ndarray] | None = None
    scenarios: list[Scenario] | None = None
    clip_ids: list[str] | None = None
    source: str = "unknown"
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        self.dt = check_positive_float("dt", self.dt)
        n = len(self.robot)
        for name in ("robot_vel", "peds", "ped_vel"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name} must hold {n} arrays (one per trajectory), got "
                                 f"{len(getattr(self, name))}")
        self.robot = [as_array(f"robot[{i}]", r, ndim=2, last_dim=2) for i, r in
                      enumerate(self.robot)]
        self.robot_vel = [as_array(f"robot_vel[{i}]", v, ndim=2, last_dim=2) for i, v in
                          enumerate(self.robot_vel)]
        self.peds = [_ped_block(f"peds[{i}]", p, r.shape[0]) for i, (p, r) in
                     enumerate(zip(self.peds, self.robot, strict=True))]
        self.ped_vel = [_ped_block(f"ped_vel[{i}]", v, r.shape[0]) for i, (v, r) in
                        enumerate(zip(self.ped_vel, self.robot, strict=True))]
        for i in range(n):
            if self.robot_vel[i].shape != self.robot[i].shape:
                raise ValueError(f"robot_vel[{i}] must have shape {self.robot[i].shape}")
            if self.ped_vel[i].shape != self.peds[i].shape:
                raise ValueError(f"ped_vel[{i}] must have shape {self.peds[i].shape}")
            if self.robot[i].shape[0] < 2:
                raise ValueError(f"robot[{i}] must have at least 2 samples")
        self.start = _points("start", self.start, n)
        self.goal = _points("goal", self.goal, n)
        if self.ped_static is not None:
            if len(self.ped_static) != n:
                raise ValueError(f"ped_static must hold {n} arrays")
            self.ped_static = [np.asarray(s, bool).reshape(p.shape[1]) for s, p in
                               zip(self.ped_static, self.peds, strict=True)]
        if self.scenarios is not None and len(self.scenarios) != n:
            raise ValueError(f"scenarios must hold {n} scenarios")
        if self.clip_ids is None:
            self.clip_ids = [str(i) for i in range(n)]
        elif len(self.clip_ids) != n:
            raise ValueError(f"clip_ids must hold {n} names")
        self.clip_ids = [str(c) for c in self.clip_ids]

    # -- construction ---------------------------------------------------------------------------

    @classmethod
    def from_episodes(cls, episodes: Sequence[Episode], *, source: str = "sfm-simulation",
                      info: dict | None = None) -> NavEpisodes:
        """Collect :class:`lfdbook.nav.world.Episode` records (all with the same ``dt``)."""
        episodes = list(episodes)
        if not episodes:
            raise ValueError("episodes is empty")
        if not all(isinstance(e, Episode) for e in episodes):
            raise TypeError("episodes must be lfdbook.nav.world.Episode records")
        dts = {e.dt for e in episodes}
        if len(dts) != 1:
            raise ValueError(f"all episodes must share one dt, got {sorted(dts)}")
        return cls(robot=[e.robot for e in episodes], robot_vel=[e.robot_vel for e in episodes],
                   peds=[e.peds for e in episodes], ped_vel=[e.ped_vel for e in episodes],
                   dt=episodes[0].dt, start=np.stack([e.scenario.start for e in episodes]),
                   goal=np.stack([e.goal for e in episodes]),
                   ped_static=[e.scenario.ped_static for e in episodes],
                   scenarios=[e.scenario for e in episodes], source=source,
                   info=dict(info or {}))

    @classmethod
    def from_positions(cls, robot: Sequence, peds: Sequence, dt: float, *, start=None,
                       goal=None, clip_ids=None, source: str = "positions",
                       info: dict | None = None) -> NavEpisodes:
        """Build a set from positions only; velocities are central differences.

        ``start`` and ``goal`` default to each trajectory's first and last robot position.
        """
        dt = check_positive_float("dt", dt)
        robot = [as_array(f"robot[{i}]", r, ndim=2, last_dim=2) for i, r in enumerate(robot)]
        if not robot:
            raise ValueError("robot is empty (no trajectories)")
        if len(peds) != len(robot):
            raise ValueError(f"peds must hold {len(robot)} arrays, got {len(peds)}")
        peds = [_ped_block(f"peds[{i}]", p, r.shape[0]) for i, (p, r) in
                enumerate(zip(peds, robot, strict=True))]
        start = np.stack([r[0] for r in robot]) if start is None else start
        goal = np.stack([r[-1] for r in robot]) if goal is None else goal
        return cls(robot=robot, robot_vel=[_gradient(r, dt) for r in robot], peds=peds,
                   ped_vel=[_gradient(p, dt) for p in peds], dt=dt, start=start, goal=goal,
                   clip_ids=clip_ids, source=source, info=dict(info or {}))

    # -- access ---------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.robot)

    def __getitem__(self, i: int) -> NavTrajectory:
        if isinstance(i, bool) or not isinstance(i, numbers.Integral):
            raise TypeError(f"index must be an integer, got {i!r} (use subset() for many)")
        return NavTrajectory(self.robot[i], self.robot_vel[i], self.peds[i], self.ped_vel[i],
                             self.start[i], self.goal[i], self.dt)

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    def __repr__(self) -> str:
        return (f"NavEpisodes(n={len(self)}, source={self.source!r}, dt={self.dt}, "
                f"steps {self.lengths.min()}-{self.lengths.max()}, "
                f"pedestrians {self.num_peds.min()}-{self.num_peds.max()})")

    @property
    def lengths(self) -> np.ndarray:
        """(n,) samples per trajectory, ``T_i``."""
        return np.array([r.shape[0] for r in self.robot])

    @property
    def num_peds(self) -> np.ndarray:
        """(n,) pedestrians per trajectory, ``P_i``."""
        return np.array([p.shape[1] for p in self.peds])

    @property
    def durations(self) -> np.ndarray:
        """(n,) durations [s], ``(T_i - 1) dt``."""
        return (self.lengths - 1) * self.dt

    def subset(self, idx) -> NavEpisodes:
        """The trajectories at indices ``idx`` (a new set sharing the arrays)."""
        idx = [int(i) for i in np.arange(len(self))[np.asarray(idx)].ravel()]

        def pick(xs):
            return None if xs is None else [xs[i] for i in idx]

        return NavEpisodes(robot=pick(self.robot), robot_vel=pick(self.robot_vel),
                           peds=pick(self.peds), ped_vel=pick(self.ped_vel), dt=self.dt,
                           start=self.start[idx], goal=self.goal[idx],
                           ped_static=pick(self.ped_static), scenarios=pick(self.scenarios),
                           clip_ids=pick(self.clip_ids), source=self.source,
                           info=dict(self.info))

    # -- persistence ----------------------------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Save to one compressed ``.npz`` (trajectories concatenated, pedestrians NaN-padded)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        lengths, num_peds = self.lengths, self.num_peds
        p_max = int(num_peds.max(initial=0))
        total = int(lengths.sum())
        peds = np.full((total, p_max, 2), np.nan)
        ped_vel = np.full((total, p_max, 2), np.nan)
        static = np.zeros((len(self), p_max), bool)
        offsets = np.concatenate([[0], np.cumsum(lengths)])
        for i, (a, b) in enumerate(zip(offsets[:-1], offsets[1:], strict=True)):
            peds[a:b, :num_peds[i]] = self.peds[i]
            ped_vel[a:b, :num_peds[i]] = self.ped_vel[i]
            if self.ped_static is not None:
                static[i, :num_peds[i]] = self.ped_static[i]
        meta = {"dt": self.dt,
                "source": self.source, "info": self.info, "clip_ids": self.clip_ids,
                "has_ped_static": self.ped_static is not None,
                "scenarios": None if self.scenarios is None
                else [s.to_dict() for s in self.scenarios]}
        np.savez_compressed(path, robot=np.concatenate(self.robot),
                            robot_vel=np.concatenate(self.robot_vel), peds=peds,
                            ped_vel=ped_vel, ped_static=static, lengths=lengths,
                            num_peds=num_peds, start=self.start, goal=self.goal,
                            meta=np.array(dumps_versioned("lfdbook.nav.NavEpisodes", 1, meta)))
        return path

    @classmethod
    def load(cls, path: str | Path) -> NavEpisodes:
        """Inverse of :meth:`save`."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as f:
                data = {k: f[k] for k in f.files}
            meta = str(data["meta"])
        except (OSError, ValueError, KeyError) as exc:
            raise ValueError(f"{path}: not a readable NavEpisodes file ({exc})") from None
        meta = loads_versioned(meta, "lfdbook.nav.NavEpisodes", 1, where=str(path))
        offsets = np.concatenate([[0], np.cumsum(data["lengths"])])
        spans = list(zip(offsets[:-1], offsets[1:], data["num_peds"], strict=True))
        scenarios = meta["scenarios"]
        return cls(robot=[data["robot"][a:b] for a, b, _ in spans],
                   robot_vel=[data["robot_vel"][a:b] for a, b, _ in spans],
                   peds=[data["peds"][a:b, :p] for a, b, p in spans],
                   ped_vel=[data["ped_vel"][a:b, :p] for a, b, p in spans],
                   dt=meta["dt"], start=data["start"], goal=data["goal"],
                   ped_static=([data["ped_static"][i, :p] for i, (_, _, p) in enumerate(spans)]
                               if meta["has_ped_static"] else None),
                   scenarios=None if scenarios is None
                   else [Scenario.from_dict(s) for s in scenarios],
                   clip_ids=meta["clip_ids"], source=meta["source"], info=meta["info"])


def _ped_block(name: str, x, n_steps: int) -> np.ndarray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((n_steps, 0, 2))
    arr = as_array(name, arr, ndim=3, last_dim=2)
    if arr.shape[0] != n_steps:
        raise ValueError(f"{name} must have {n_steps} samples (as the robot), got {arr.shape}")
    return arr


def _points(name: str, x, n: int) -> np.ndarray:
    arr = as_array(name, x, ndim=2, last_dim=2, allow_empty=n == 0).reshape(-1, 2)
    if arr.shape[0] != n:
        raise ValueError(f"{name} must have shape ({n}, 2), got {arr.shape}")
    return arr


def _as_episodes(episodes) -> NavEpisodes:
    if isinstance(episodes, NavEpisodes):
        if len(episodes) == 0:
            raise ValueError("episodes is empty")
        return episodes
    if isinstance(episodes, Sequence) and episodes and isinstance(episodes[0], Episode):
        return NavEpisodes.from_episodes(episodes)
    raise TypeError(f"episodes must be a NavEpisodes or a non-empty list of Episode, got "
                    f"{type(episodes).__name__}")


# ---------------------------------------------------------------------------------------------
# simulation (thesis Appendix A.2)
# ---------------------------------------------------------------------------------------------

def simulate_sfm_demonstrations(n: int = 1500, seed: int = 0, *,
                                config: ScenarioConfig = DEMO_SCENARIO_CONFIG,
                                params: SFMParams = ROBOT_SFM, env_kwargs: dict | None = None,
                                max_attempts: int | None = None) -> NavEpisodes:
    """Record ``n`` successful SFM-driven runs among random pedestrians (thesis Appendix A.2).

    Scenarios are drawn one after the other from ``numpy.random.default_rng(seed)`` with
    :func:`lfdbook.nav.world.random_scenario`; each is run with
    :class:`lfdbook.nav.sfm.SFMController` in a :class:`~lfdbook.nav.world.SocialNavEnv`.  A run
    that collides or hits the time limit is discarded and the next scenario of the stream takes
    its place, so the result depends on ``seed`` only, and the first ``k`` runs of a set of ``n``
    are the set of ``k`` (a small ``n`` is a prefix of the full set).

    Parameters
    ----------
    n
        Successful runs to keep; the thesis recorded 1500.
    seed
        Seed of the scenario stream.
    config
        Scenario distribution; default :data:`DEMO_SCENARIO_CONFIG`.
    params
        The robot controller's SFM parameters; default :data:`lfdbook.nav.sfm.ROBOT_SFM`.
    env_kwargs
        Keyword arguments of :class:`~lfdbook.nav.world.SocialNavEnv` (default world).
    max_attempts
        Give up (``RuntimeError``) after this many runs; default ``2 n + 100``.

    Returns
    -------
    NavEpisodes
        ``source="sfm-simulation"``; ``info`` holds ``seed``, ``n_attempts``, ``n_discarded``,
        ``discarded_collision``, ``discarded_timeout``, counts of runs with one / several and with
        walking pedestrians, and ``wall_seconds`` (the only entry that varies between runs).
        About 60 ms per run on one core (1500 runs in about 90 s).
    """
    n = check_positive_int("n", n)
    seed = check_seed(seed)
    if not isinstance(config, ScenarioConfig):
        raise TypeError(f"config must be a ScenarioConfig, got {type(config).__name__}")
    limit = 2 * n + 100 if max_attempts is None else check_positive_int("max_attempts",
                                                                        max_attempts)
    env = SocialNavEnv(**(env_kwargs or {}), scenario_config=config)
    controller = SFMController.for_env(env, params)
    rng = np.random.default_rng(seed)
    kept: list[Episode] = []
    attempts = collided = timed_out = 0
    t0 = time.perf_counter()
    while len(kept) < n:
        if attempts >= limit:
            raise RuntimeError(f"only {len(kept)} of {n} runs succeeded in {attempts} attempts")
        attempts += 1
        episode = rollout(env, controller, random_scenario(rng, config, ped_radius=env.ped_radius))
        if episode.success:
            kept.append(episode)
        elif episode.collision:
            collided += 1
        else:
            timed_out += 1
    wall = time.perf_counter() - t0
    num_peds = np.array([e.scenario.num_peds for e in kept])
    walking = np.array([not e.scenario.ped_static.all() for e in kept])
    info = {"seed": seed, "n": n, "n_attempts": attempts, "n_discarded": attempts - n,
            "discarded_collision": collided, "discarded_timeout": timed_out,
            "single_pedestrian": int(np.sum(num_peds == 1)),
            "several_pedestrians": int(np.sum(num_peds > 1)),
            "with_walking_pedestrians": int(walking.sum()),
            "controller": params.to_dict(), "wall_seconds": round(wall, 3)}
    return NavEpisodes.from_episodes(kept, source="sfm-simulation", info=info)


# ---------------------------------------------------------------------------------------------
# global dataset (thesis Section 3.2.1)
# ---------------------------------------------------------------------------------------------

def _frame(frame: str) -> str:
    if frame not in GLOBAL_FRAMES:
        raise ValueError(f"frame must be one of {GLOBAL_FRAMES}, got {frame!r}")
    return frame


def to_global_frame(points, start, goal, frame: str = "start", *, vectors: bool = False
                    ) -> np.ndarray:
    """Express world points (..., 2) in the frame of the global dataset.

    ``"start"``: origin at the robot's start, world axes; ``"egocentric"``: origin at the start,
    +x towards the goal (+y to its left; :func:`lfdbook.nav.frames.to_frame`); ``"world"``:
    unchanged.  With ``vectors=True`` the input is directions or velocities (rotated, not
    shifted).
    """
    frame = _frame(frame)
    p = np.asarray(points, dtype=np.float64)
    start = as_array("start", start, ndim=1, last_dim=2)
    goal = as_array("goal", goal, ndim=1, last_dim=2)
    if frame == "world":
        return p.copy()
    if frame == "egocentric":
        return np.array(frames.to_frame(p, start, frames.rotation(start, goal), vectors=vectors))
    return np.array(p if vectors else p - start)


def from_global_frame(points, start, goal, frame: str = "start", *, vectors: bool = False
                      ) -> np.ndarray:
    """Inverse of :func:`to_global_frame`: back to world coordinates (e.g. CNP predictions)."""
    frame = _frame(frame)
    p = np.asarray(points, dtype=np.float64)
    start = as_array("start", start, ndim=1, last_dim=2)
    goal = as_array("goal", goal, ndim=1, last_dim=2)
    if frame == "world":
        return p.copy()
    if frame == "egocentric":
        return np.array(frames.from_frame(p, start, frames.rotation(start, goal),
                                          vectors=vectors))
    return np.array(p if vectors else p + start)


def global_context_layout(k_peds: int = 5, include_ped_velocity: bool = False
                          ) -> dict[str, slice]:
    """Where each part sits in the global context vector gamma (thesis Section 3.2.1.1).

    ``start (2), goal (2)`` then ``k_peds`` slots of ``x, y[, vx, vy], mask``; ``"peds"``
    covers all slots (reshape to ``(k_peds, 3 or 5)``).  Size ``4 + 3 k`` (``4 + 5 k`` with
    velocities).
    """
    k = check_positive_int("k_peds", k_peds)
    slot = 5 if include_ped_velocity else 3
    return {"start": slice(0, 2), "goal": slice(2, 4), "peds": slice(4, 4 + slot * k)}


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    s = np.clip((points - a) @ ab / max(float(ab @ ab), 1e-18), 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * ab), axis=1)


def global_context(start, goal, ped_pos, ped_vel=None, *, k_peds: int = 5,
                   frame: str = "start", include_ped_velocity: bool = False) -> np.ndarray:
    """The global controller's context gamma = C of one scene (thesis Section 3.2.1.1).

    The thesis' configuration is the robot's start, the goal and the pedestrians' positions.  To
    make it a fixed-size vector, the ``k_peds`` pedestrians **nearest to the straight start-goal
    segment** fill the slots (nearest first, ties in input order); unused slots are zeros with
    mask 0 and pedestrians beyond ``k_peds`` are left out.  Everything is expressed in ``frame``
    (:func:`to_global_frame`).  The thesis' model saw positions only (its Section 3.4 names the
    missing pedestrian velocities as a limitation); ``include_ped_velocity`` adds them.

    Parameters
    ----------
    start, goal
        (2,) world coordinates.
    ped_pos, ped_vel
        (P, 2) pedestrians at the start of the run; ``ped_vel`` only with
        ``include_ped_velocity`` (default zeros).
    k_peds, frame, include_ped_velocity
        See above; layout in :func:`global_context_layout`.
    """
    start = as_array("start", start, ndim=1, last_dim=2)
    goal = as_array("goal", goal, ndim=1, last_dim=2)
    peds = np.zeros((0, 2)) if np.size(ped_pos) == 0 else as_array("ped_pos", ped_pos, ndim=2,
                                                                    last_dim=2)
    layout = global_context_layout(k_peds, include_ped_velocity)
    gamma = np.zeros(layout["peds"].stop)
    gamma[layout["start"]] = to_global_frame(start, start, goal, frame)
    gamma[layout["goal"]] = to_global_frame(goal, start, goal, frame)
    if peds.shape[0]:
        order = np.argsort(_segment_distance(peds, start, goal), kind="stable")[:k_peds]
        slot = 5 if include_ped_velocity else 3
        block = gamma[layout["peds"]].reshape(k_peds, slot)
        m = order.shape[0]
        block[:m, 0:2] = to_global_frame(peds[order], start, goal, frame)
        if include_ped_velocity:
            vel = (np.zeros_like(peds) if ped_vel is None
                   else as_array("ped_vel", ped_vel, ndim=2, last_dim=2))
            if vel.shape != peds.shape:
                raise ValueError(f"ped_vel must have shape {peds.shape}, got {vel.shape}")
            block[:m, 2:4] = to_global_frame(vel[order], start, goal, frame, vectors=True)
        block[:m, -1] = 1.0
        gamma[layout["peds"]] = block.ravel()
    return gamma


def resample_path(pos: np.ndarray, n_steps: int) -> np.ndarray:
    """Linear interpolation of (T, d) samples onto ``n_steps`` evenly spaced normalised times."""
    src = np.linspace(0.0, 1.0, pos.shape[0])
    dst = np.linspace(0.0, 1.0, n_steps)
    return np.stack([np.interp(dst, src, pos[:, j]) for j in range(pos.shape[1])], axis=-1)


def global_dataset(episodes, n_steps: int = 100, *, k_peds: int = 5, frame: str = "start",
                   include_ped_velocity: bool = False) -> Demonstrations:
    """The Data-Driven Global Controller's training set (thesis Section 3.2.1.1).

    Each trajectory becomes a function of **normalised time**: its samples, evenly spaced in
    time, are stretched onto [0, 1] and linearly interpolated at ``n_steps`` evenly spaced
    times (so, as the thesis' Section 3.4 notes, the timing of a demonstration is lost: a slow
    and a fast run along the same path give the same Y).

    Parameters
    ----------
    episodes
        :class:`NavEpisodes` (or a list of world :class:`~lfdbook.nav.world.Episode`).
    n_steps
        Samples per trajectory after resampling.
    k_peds, frame, include_ped_velocity
        The context layout (:func:`global_context`); pedestrians are taken at the first sample.

    Returns
    -------
    lfdbook.data.demonstrations.Demonstrations
        ``Y`` (n, n_steps, 2): robot positions in ``frame`` (default: metres from the start,
        world axes, so ``Y[:, 0] == 0``); ``t = linspace(0, 1, n_steps)``; ``context``
        (n, d_gamma) per demonstration, laid out as :func:`global_context_layout`.
    """
    eps = _as_episodes(episodes)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    frame = _frame(frame)
    Y = np.empty((len(eps), n_steps, 2))
    context = []
    for i, tr in enumerate(eps):
        Y[i] = to_global_frame(resample_path(tr.robot, n_steps), tr.start, tr.goal, frame)
        context.append(global_context(tr.start, tr.goal, tr.peds[0], tr.ped_vel[0],
                                      k_peds=k_peds, frame=frame,
                                      include_ped_velocity=include_ped_velocity))
    return Demonstrations(Y, np.linspace(0.0, 1.0, n_steps), np.stack(context))


# ---------------------------------------------------------------------------------------------
# local dataset (thesis Section 3.2.2)
# ---------------------------------------------------------------------------------------------

def local_layout(k_peds: int = 1, include_ped_velocity: bool = True) -> dict[str, slice]:
    """Where each part sits in a local-controller input row X (thesis Section 3.2.2.1).

    ``goal_rel (2)`` (the thesis' d_goal, the thesis' X) then ``k_peds`` slots (the thesis'
    [d_ped], its gamma(X)) of ``dx, dy, dvx, dvy, mask`` (``dx, dy, mask`` without velocities):
    the same fields, order and conventions as the pedestrian slots of the world's observation
    (:func:`lfdbook.nav.world.observation_layout`).
    """
    k = check_positive_int("k_peds", k_peds)
    slot = len(OBS_PED_FIELDS) if include_ped_velocity else 3
    return {"goal_rel": slice(0, 2), "peds": slice(2, 2 + slot * k)}


def _ped_slots(rel_pos, rel_vel, k, include_ped_velocity, sensor_range):
    """Nearest-first slots (T, k, slot) from relative positions/velocities (T, P, 2)."""
    n_steps, num = rel_pos.shape[:2]
    slot = len(OBS_PED_FIELDS) if include_ped_velocity else 3
    out = np.zeros((n_steps, k, slot))
    if num == 0:
        return out
    dist = np.hypot(rel_pos[..., 0], rel_pos[..., 1])
    order = np.argsort(dist, axis=1, kind="stable")[:, :k]
    m = order.shape[1]
    take = np.take_along_axis
    out[:, :m, 0:2] = take(rel_pos, order[..., None], axis=1)
    if include_ped_velocity:
        out[:, :m, 2:4] = take(rel_vel, order[..., None], axis=1)
    seen = take(dist, order, axis=1) <= sensor_range
    out[:, :m, -1] = seen
    out[:, :m, :] *= seen[..., None]
    return out


@dataclass(eq=False)
class LocalDataset:
    """Per-step samples for the Data-Driven Local Controller (thesis Section 3.2.2.1).

    Attributes
    ----------
    X
        (N, d_x) inputs, laid out as :attr:`layout` (:func:`local_layout`).
    Y
        (N, 2) the velocity the robot realised over the next step, ``(p_{t+1} - p_t) / dt``.
    episode, step
        (N,) which trajectory and which sample each row comes from.
    t
        (N,) the sample's normalised time ``step / (T_i - 1)`` within its trajectory.
    layout, k_peds, include_ped_velocity, dt
        How X was built.
    """

    X: np.ndarray
    Y: np.ndarray
    episode: np.ndarray
    step: np.ndarray
    t: np.ndarray
    layout: dict[str, slice]
    k_peds: int
    include_ped_velocity: bool
    dt: float

    def __len__(self) -> int:
        return self.X.shape[0]

    def describe(self) -> str:
        """A one-line description of the columns of X and Y."""
        slot = "dx, dy, dvx, dvy, mask" if self.include_ped_velocity else "dx, dy, mask"
        return (f"X[:, 0:2] = goal - robot [m]; X[:, 2:] = {self.k_peds} nearest pedestrian "
                f"slot(s) of ({slot}), relative to the robot, nearest first, zero with mask 0 "
                f"when empty; Y = robot velocity over the next step [m/s]")

    def split_x(self) -> dict[str, np.ndarray]:
        """``{"goal_rel": (N, 2), "peds": (N, k, slot)}``."""
        peds = self.X[:, self.layout["peds"]]
        return {"goal_rel": self.X[:, self.layout["goal_rel"]],
                "peds": peds.reshape(len(self), self.k_peds, -1)}

    def to_demonstrations(self, n_steps: int = 50) -> Demonstrations:
        """The local set in the form :mod:`lfdbook.models.cnp` trains on.

        One demonstration per trajectory: ``n_steps`` of its samples at evenly spaced normalised
        times (each the nearest recorded step; no interpolation, so masks stay 0/1, and a
        trajectory shorter than ``n_steps`` repeats samples).  ``Y`` (n, n_steps, 2) is the
        velocity and the **per-step context** (n, n_steps, d_x) is the whole input row X.

        How this matches the thesis: its local CNP takes d_goal as the query input and [d_ped]
        as the task parameter.  The book's CNMP takes ``(phase(t), gamma)``, so d_goal travels
        inside gamma together with [d_ped]; the model sees the same information plus the
        progress ``t``, and at control time one queries it with the current row X as gamma
        (the author's code conditioned on one "at the goal, zero velocity" observation, which
        is the row ``goal_rel = 0``, ``Y = 0``).
        """
        n_steps = check_positive_int("n_steps", n_steps, minimum=2)
        grid = np.linspace(0.0, 1.0, n_steps)
        episodes = np.unique(self.episode)
        Y = np.empty((episodes.shape[0], n_steps, 2))
        ctx = np.empty((episodes.shape[0], n_steps, self.X.shape[1]))
        bounds = np.searchsorted(self.episode, np.append(episodes, episodes[-1] + 1))
        for j in range(episodes.shape[0]):
            a, b = bounds[j], bounds[j + 1]
            idx = a + np.rint(grid * (b - a - 1)).astype(int)
            Y[j], ctx[j] = self.Y[idx], self.X[idx]
        return Demonstrations(Y, grid, ctx)


def local_dataset(episodes, k_peds: int = 1, *, include_ped_velocity: bool = True,
                  goal_horizon: float | None = None, sensor_range: float | None = None
                  ) -> LocalDataset:
    """Per-step (relative goal, relative pedestrians) -> velocity samples (thesis 3.2.2.1).

    For every sample ``t < T - 1`` of every trajectory: ``X_t = [g_t - p_t, slots]`` with the
    ``k_peds`` nearest pedestrians (by centre distance; the thesis' controller uses the nearest
    one, hence the default 1) relative to the robot, and ``Y_t = (p_{t+1} - p_t) / dt``.

    Parameters
    ----------
    episodes
        :class:`NavEpisodes` (or a list of world episodes).
    k_peds
        Pedestrian slots.
    include_ped_velocity
        Add ``ped_vel - robot_vel`` to each slot (the layout of the world's observation).
    goal_horizon
        ``None``: ``g_t`` is the task's goal.  A number of seconds: ``g_t`` is where the
        demonstration was that much later (clipped at its end), i.e. a via-point on the
        demonstrated path, as the global controller hands them to the local one (Section 3.2).
    sensor_range
        Pedestrians farther than this [m] are left out (mask 0), as the world's ``sensor_range``.
    """
    eps = _as_episodes(episodes)
    layout = local_layout(k_peds, include_ped_velocity)
    horizon = None if goal_horizon is None else check_positive_float("goal_horizon",
                                                                     goal_horizon)
    rng_lim = math.inf if sensor_range is None else check_positive_float("sensor_range",
                                                                         sensor_range)
    xs, ys, ep_idx, steps, ts = [], [], [], [], []
    for i, tr in enumerate(eps):
        n_steps = tr.robot.shape[0] - 1
        p = tr.robot[:-1]
        if horizon is None:
            target = np.broadcast_to(tr.goal, p.shape)
        else:
            ahead = np.minimum(np.arange(n_steps) + int(round(horizon / eps.dt)), n_steps)
            target = tr.robot[ahead]
        rel_pos = tr.peds[:-1] - p[:, None, :]
        rel_vel = tr.ped_vel[:-1] - tr.robot_vel[:-1, None, :]
        slots = _ped_slots(rel_pos, rel_vel, k_peds, include_ped_velocity, rng_lim)
        xs.append(np.concatenate([target - p, slots.reshape(n_steps, -1)], axis=1))
        ys.append(np.diff(tr.robot, axis=0) / eps.dt)
        ep_idx.append(np.full(n_steps, i))
        steps.append(np.arange(n_steps))
        ts.append(np.arange(n_steps) / n_steps)
    return LocalDataset(X=np.concatenate(xs), Y=np.concatenate(ys),
                        episode=np.concatenate(ep_idx), step=np.concatenate(steps),
                        t=np.concatenate(ts), layout=layout, k_peds=int(k_peds),
                        include_ped_velocity=bool(include_ped_velocity), dt=eps.dt)


def local_features_from_observation(obs, k_peds: int = 1, *, num_peds_observed: int = 5,
                                    include_ped_velocity: bool = True, goal=None) -> np.ndarray:
    """A local-controller input row (or rows) from :class:`SocialNavEnv` observations.

    Gives the rows :func:`local_dataset` builds, so a controller trained on them can drive the
    world: ``goal_rel`` from the observation (or ``goal - robot_pos`` for a via-point ``goal``)
    and the first ``k_peds`` of its nearest-first pedestrian slots.

    Parameters
    ----------
    obs
        (..., 8 + 5 K) observations.
    k_peds
        Slots to keep, at most ``num_peds_observed``.
    num_peds_observed
        K of the world.
    include_ped_velocity
        As in :func:`local_dataset`.
    goal
        Optional (2,) or (..., 2) current via-point in world coordinates.
    """
    k = check_positive_int("k_peds", k_peds)
    if k > num_peds_observed:
        raise ValueError(f"k_peds ({k}) must not exceed num_peds_observed ({num_peds_observed})")
    parts = split_observation(obs, num_peds_observed)
    goal_rel = parts["goal_rel"] if goal is None else np.asarray(goal) - parts["robot_pos"]
    slots = parts["peds"][..., :k, :].astype(np.float64)
    if not include_ped_velocity:
        slots = slots[..., [0, 1, 4]]
    flat = slots.reshape(*slots.shape[:-2], -1)
    return np.concatenate([np.asarray(goal_rel, np.float64), flat], axis=-1)
