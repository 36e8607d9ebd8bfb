"""The Adroit Hammer task of thesis Section 5.3.2: a scripted expert and measured rollouts.

``AdroitHandHammer-v1`` (gymnasium-robotics) is a 24-DoF Shadow-like hand on a 2-DoF arm that
must pick a hammer up from the table and drive a nail into a vertical board.  Its action is 26
joint-position targets scaled to [-1, 1]; one step is 5 physics steps (0.01 s); an episode has
200 steps; only the board height changes between seeds (0.10-0.25 m).

The thesis trained on snippets of a reinforcement-learning policy that cannot be installed here
(Minari and D4RL download their data).  This module writes its own demonstrator instead:

:func:`expert_targets`
    An open-loop plan computed from the nail height seen at the first step and a chosen number
    of strikes: lower the open hand over the handle, close it, lift to the nail's height, then
    swing the wrist (and the arm's yaw) through ``n_strikes`` cosine cycles.  The grasp and the
    swing were tuned by a random search followed by a cross-entropy search over a few seeds;
    the values are :class:`ExpertParams`' defaults.
:func:`rollout`
    Runs 200 actions in the environment and measures what the book reports, all from the
    simulator's state: nail depth (the nail's slide joint ``qpos[26]``), success (the nail
    head within 1 cm of its goal, the environment's own criterion), strikes (separate contacts
    between the hammer head and the nail), and whether the hand still holds the hammer.

The environment's dense reward has a wrong-signed term (the library warns at import), so the
book never uses it.
"""

from __future__ import annotations

import numbers
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lfdbook.seeding import check_seed
from lfdbook.validation import check_positive_int

__all__ = [
    "ENV_ID", "NAIL_QPOS", "N_ACTIONS", "N_STEPS", "STRIKES", "DemoSet", "ExpertParams", "Rollout",
    "context_of", "expert_rollout", "expert_targets", "make_env", "nail_height_of",
    "record_demonstrations", "reset", "rollout", "targets_to_actions",
]

ENV_ID = "AdroitHandHammer-v1"
N_STEPS = 200
N_ACTIONS = 26
#: Index of the nail's slide joint in ``qpos`` (its depth in metres).
NAIL_QPOS = 26
#: The observation's nail-head position (``target_pos``) occupies ``obs[42:45]``.
OBS_NAIL = slice(42, 45)
#: Board heights that ``reset`` draws (uniform), for normalising the context.
BOARD_HEIGHTS = (0.10, 0.25)
#: Strike counts of the demonstrations (the thesis' 3-6 cycles).
STRIKES = (3, 4, 5, 6)

# actuator indices of the hand (see the environment's XML: A_FFJ3 ... A_THJ0)
_ARM_PITCH, _ARM_YAW, _WRIST_SWING, _WRIST_FLEX = 0, 1, 2, 3
_FINGER_BASE = [5, 9, 13, 18]            # FF/MF/RF/LF J2
_FINGER_TIPS = [6, 7, 10, 11, 14, 15, 19, 20]
_THUMB = {21: "t4", 22: "t3", 24: "t1", 25: "t0"}


@dataclass(frozen=True)
class ExpertParams:
    """Joint targets (radians) and timing of the scripted hammering expert.

    Grasp: the arm pitches down to ``lower`` with the wrist at (``grasp_swing``,
    ``grasp_flex``); the fingers close to ``close_base`` / ``close_tips`` and the thumb to
    ``t0``-``t4``.  Swing: the arm pitch follows the nail height ``z`` as
    ``pitch0 + pitch_gain * (z - 0.175)``; the wrist swing, arm yaw and wrist flex rest at
    ``swing0``, ``yaw0``, ``flex0`` and add ``swing_amp``/``yaw_amp`` times a raised cosine.
    """

    lower: float = 0.109
    grasp_swing: float = -0.018
    grasp_flex: float = 0.261
    close_base: float = 0.844
    close_tips: float = 1.126
    t4: float = -0.151
    t3: float = 0.857
    t1: float = 0.433
    t0: float = -1.015
    pitch0: float = -0.063
    pitch_gain: float = -0.601
    flex0: float = -0.271
    yaw0: float = -0.110
    yaw_amp: float = -0.219
    swing0: float = -0.038
    swing_amp: float = -0.462
    # steps: open-hand settle, lowering, closing, lifting (the rest of the 200 is the swing)
    settle: int = 8
    lowering: int = 22
    closing: int = 25
    lifting: int = 35
    ramp: int = 1

    @property
    def swing_start(self) -> int:
        return self.settle + self.lowering + self.closing + self.lifting


def make_env():
    """A fresh ``AdroitHandHammer-v1`` (the library's reward warning silenced: no reward used)."""
    import gymnasium as gym

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import gymnasium_robotics

        gym.register_envs(gymnasium_robotics)
        return gym.make(ENV_ID)


def _act_scale(env) -> tuple[np.ndarray, np.ndarray]:
    u = env.unwrapped
    return np.asarray(u.act_mean, float), np.asarray(u.act_rng, float)


def targets_to_actions(env, targets) -> np.ndarray:
    """Joint targets ``(..., 26)`` -> the environment's actions in [-1, 1] (clipped)."""
    mean, rng = _act_scale(env)
    return np.clip((np.asarray(targets, float) - mean) / rng, -1.0, 1.0)


def _check_strikes(n_strikes) -> int:
    n = check_positive_int("n_strikes", n_strikes)
    if n > 12:
        raise ValueError(f"n_strikes must be at most 12 in 200 steps, got {n}")
    return n


def _check_height(nail_height) -> float:
    if isinstance(nail_height, bool) or not isinstance(nail_height, numbers.Real):
        raise TypeError(f"nail_height must be a number (metres), got {nail_height!r}")
    z = float(nail_height)
    if not np.isfinite(z) or not 0.0 < z < 0.5:
        raise ValueError(f"nail_height must be a finite height in (0, 0.5) m, got {z}")
    return z


def _ramp(k: np.ndarray, start: int, length: int) -> np.ndarray:
    """0 before ``start``, a raised cosine to 1 over ``length`` steps, then 1."""
    s = np.clip((k - start + 1) / max(length, 1), 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * s))


def expert_targets(nail_height: float, n_strikes: int, params: ExpertParams | None = None,
                   jitter: np.ndarray | None = None) -> np.ndarray:
    """The expert's 200 joint-target vectors, ``(200, 26)``, for one episode.

    Parameters
    ----------
    nail_height
        Height of the nail head (``obs[44]`` after reset), in metres.
    n_strikes
        Swing cycles in the swing phase (steps ``params.swing_start`` to 200).
    params
        :class:`ExpertParams`; the tuned defaults when ``None``.
    jitter
        Optional ``(3,)`` relative changes of the swing amplitude, the yaw amplitude and the
        pitch offset (a demonstrator that does not repeat itself exactly).
    """
    p = params or ExpertParams()
    z = _check_height(nail_height)
    n_strikes = _check_strikes(n_strikes)
    j = np.zeros(3) if jitter is None else np.asarray(jitter, float)
    if j.shape != (3,) or not np.all(np.isfinite(j)):
        raise ValueError(f"jitter must be 3 finite numbers, got {jitter!r}")
    q = np.zeros((N_STEPS, N_ACTIONS))
    k = np.arange(N_STEPS)
    t_lower = p.settle
    t_close = p.settle + p.lowering
    t_lift = t_close + p.closing
    t_swing = p.swing_start
    if t_swing >= N_STEPS:
        raise ValueError("the expert's phases leave no steps to swing")
    q[:, _WRIST_SWING] = p.grasp_swing
    q[:, _WRIST_FLEX] = p.grasp_flex
    # lowering and closing ramp over ``ramp`` steps; 1 (a step) holds the hammer best: with
    # a 3-7 step ramp the hand drops it in 30-100 % of episodes (measured when tuning)
    q[:, _ARM_PITCH] = p.lower * _ramp(k, t_lower, p.ramp)
    close = _ramp(k, t_close, p.ramp)
    q[:, _FINGER_BASE] = p.close_base * close[:, None]
    q[:, _FINGER_TIPS] = p.close_tips * close[:, None]
    for i, name in _THUMB.items():
        q[:, i] = getattr(p, name) * close
    # lift and swing: a smooth ramp s from the grasp pose to the swing's rest pose
    after = k >= t_lift
    s = np.clip((k[after] - t_lift + 1) / p.lifting, 0.0, 1.0)
    s = 0.5 * (1.0 - np.cos(np.pi * s))
    pitch = p.pitch0 * (1.0 + j[2]) + p.pitch_gain * (z - 0.175)
    q[after, _ARM_PITCH] = (1 - s) * p.lower + s * pitch
    q[after, _WRIST_FLEX] = (1 - s) * p.grasp_flex + s * p.flex0
    phase = np.clip((k[after] - t_swing) / (N_STEPS - t_swing), 0.0, 1.0)
    cycle = np.where(k[after] >= t_swing, 0.5 * (1.0 - np.cos(2 * np.pi * n_strikes * phase)),
                     0.0)
    q[after, _ARM_YAW] = s * p.yaw0 + cycle * p.yaw_amp * (1.0 + j[1])
    q[after, _WRIST_SWING] = ((1 - s) * p.grasp_swing + s * p.swing0
                              + cycle * p.swing_amp * (1.0 + j[0]))
    return q


class Rollout(NamedTuple):
    """What one 200-step episode did, measured in the simulator."""

    seed: int
    nail_height: float
    depth: np.ndarray          # (201,) nail depth after reset and after each step, metres
    success: bool              # nail head within 1 cm of the goal at the end (the env's test)
    ever_success: bool         # ... at any step
    strikes: int               # separate hammer-head/nail contact episodes
    strike_steps: np.ndarray   # steps at which each strike began
    held: bool                 # the hammer is in the hand at the end
    held_fraction: float       # fraction of the swing phase with the hammer in the hand
    qpos: np.ndarray           # (201, nq) for animation
    actions: np.ndarray        # (200, 26) what was sent
    observations: np.ndarray   # (201, 46)

    @property
    def final_depth(self) -> float:
        return float(self.depth[-1])


class _Ids(NamedTuple):
    head: np.ndarray
    nail: np.ndarray
    hammer_body: int
    grasp_site: int
    goal_site: int
    nail_site: int


def _ids(env) -> _Ids:
    import mujoco

    u = env.unwrapped
    m = u.model
    nail_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "nail")
    head = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "head")]
    nail = np.flatnonzero(m.geom_bodyid == nail_body)
    return _Ids(np.asarray(head), nail, int(u.obj_body_id), int(u.S_grasp_site_id),
                int(u.goal_site_id), int(u.target_obj_site_id))


def _check_actions(actions) -> np.ndarray:
    if not hasattr(actions, "shape"):
        raise TypeError(f"actions must be an array of shape ({N_STEPS}, {N_ACTIONS}), got "
                        f"{type(actions).__name__}")
    a = np.asarray(actions, float)
    if a.shape != (N_STEPS, N_ACTIONS):
        raise ValueError(f"actions must have shape ({N_STEPS}, {N_ACTIONS}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("actions contain NaN or infinite values")
    return a


def reset(env, seed: int) -> np.ndarray:
    """Reset with ``seed`` (which sets the board height) and return the first observation."""
    obs, _ = env.reset(seed=check_seed(seed))
    return obs


def nail_height_of(obs) -> float:
    """The nail head's height in an observation (what the expert and the models are given)."""
    return float(np.asarray(obs)[OBS_NAIL][2])


def rollout(env, actions, seed: int) -> Rollout:
    """Reset with ``seed`` and execute ``actions`` (``(200, 26)`` in [-1, 1]); measure.

    Actions outside [-1, 1] are clipped, as the environment does.
    """
    a = _check_actions(actions)
    ids = _ids(env)
    u = env.unwrapped
    m, d = u.model, u.data
    obs = reset(env, seed)
    height = nail_height_of(obs)
    depth = np.empty(N_STEPS + 1)
    qpos = np.empty((N_STEPS + 1, m.nq))
    observations = np.empty((N_STEPS + 1, obs.shape[0]))
    touching = np.zeros(N_STEPS + 1, bool)
    in_hand = np.zeros(N_STEPS + 1, bool)
    at_goal = np.zeros(N_STEPS + 1, bool)

    def record(i, o):
        depth[i] = d.qpos[NAIL_QPOS]
        qpos[i] = d.qpos
        observations[i] = o
        geoms = np.asarray(d.contact.geom[: d.ncon]) if d.ncon else np.zeros((0, 2), int)
        head = np.isin(geoms, ids.head)
        nail = np.isin(geoms, ids.nail)
        touching[i] = bool(np.any((head[:, 0] & nail[:, 1]) | (head[:, 1] & nail[:, 0])))
        hammer = d.xpos[ids.hammer_body]
        in_hand[i] = (hammer[2] > 0.06
                      and np.linalg.norm(hammer - d.site_xpos[ids.grasp_site]) < 0.1)
        at_goal[i] = np.linalg.norm(d.site_xpos[ids.nail_site] - d.site_xpos[ids.goal_site]) \
            < 0.01

    record(0, obs)
    for i in range(N_STEPS):
        obs, *_ = env.step(a[i])
        record(i + 1, obs)
    starts = np.flatnonzero(touching[1:] & ~touching[:-1]) + 1
    swing = ExpertParams().swing_start
    return Rollout(int(seed), height, depth, bool(at_goal[-1]), bool(at_goal.any()),
                   int(starts.size), starts, bool(in_hand[-1]),
                   float(in_hand[swing:].mean()), qpos, a.copy(), observations)


def expert_rollout(env, seed: int, n_strikes: int, params: ExpertParams | None = None,
                   jitter=None) -> Rollout:
    """Reset with ``seed``, plan from the seen nail height, and run the expert's plan."""
    height = nail_height_of(reset(env, seed))
    plan = expert_targets(height, n_strikes, params, jitter)
    return rollout(env, targets_to_actions(env, plan), seed)


def context_of(n_strikes, nail_height) -> np.ndarray:
    """The models' task parameters: strike count and nail height, each scaled to [0, 1]."""
    n = np.asarray(n_strikes, float)
    z = np.asarray(nail_height, float)
    lo, hi = STRIKES[0], STRIKES[-1]
    return np.stack([(n - lo) / (hi - lo), (z - BOARD_HEIGHTS[0])
                     / (BOARD_HEIGHTS[1] - BOARD_HEIGHTS[0])], axis=-1)


class DemoSet(NamedTuple):
    """Recorded expert episodes: actions ``(N, 200, 26)``, their context and measurements."""

    actions: np.ndarray
    observations: np.ndarray
    strikes_planned: np.ndarray
    nail_height: np.ndarray
    context: np.ndarray
    rollouts: list

    @property
    def success_rate(self) -> float:
        return float(np.mean([r.success for r in self.rollouts]))


def record_demonstrations(n_per_count: int = 10, *, seed: int = 0,
                          strikes=STRIKES, jitter: float = 0.03,
                          params: ExpertParams | None = None, env=None) -> DemoSet:
    """Run the expert ``n_per_count`` times for each strike count and keep every episode.

    Environment seeds are ``1000 * (seed + 1) + i``; the jitter (uniform, relative, see
    :func:`expert_targets`) comes from ``numpy.random.default_rng(seed)``.  Failed episodes
    are kept and flagged in ``rollouts`` (the caller decides whether to train on them).
    """
    n_per_count = check_positive_int("n_per_count", n_per_count)
    seed = check_seed(seed)
    strikes = [_check_strikes(n) for n in strikes]
    if not strikes:
        raise ValueError("strikes must name at least one strike count")
    env = env or make_env()
    rng = np.random.default_rng(seed)
    plans = [n for n in strikes for _ in range(n_per_count)]
    runs = []
    for i, n in enumerate(plans):
        runs.append(expert_rollout(env, 1000 * (seed + 1) + i, n, params,
                                   rng.uniform(-jitter, jitter, 3)))
    heights = np.array([r.nail_height for r in runs])
    planned = np.array(plans)
    return DemoSet(np.stack([r.actions for r in runs]), np.stack([r.observations for r in runs]),
                   planned, heights, context_of(planned, heights), runs)
