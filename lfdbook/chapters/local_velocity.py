"""A local controller that also sees the nearest pedestrian's velocity (beyond Section 3.2.2).

The thesis' local CNP (Section 3.2.2, :mod:`lfdbook.nav.local_controller`) conditions on the
nearest pedestrian's relative *position* only, and Section 3.4 names the missing pedestrian
velocity as a limitation.  From a position alone the CNP cannot tell a person walking at the
robot from one walking away, so in the training rows both situations share one input and the
CNP learns their average.  This module adds the velocity and nothing else:

The input row (7 numbers)
    ``X = [goal_rel x, goal_rel y, ped dx, ped dy, ped dvx, ped dvy, mask]``: the position-only
    row of :func:`lfdbook.nav.local_controller.input_row` with the nearest pedestrian's velocity
    inserted after its position, in the same frame (world-aligned axes centred on the robot;
    the robot is holonomic and has no heading).  Two choices of the velocity
    (:data:`PED_VELOCITY_FRAMES`):

    * ``"relative"`` (default): ``ped_vel - robot_vel``, exactly the ``dvx, dvy`` fields of the
      world's observation (:data:`lfdbook.nav.world.OBS_PED_FIELDS`) and of
      :func:`lfdbook.nav.demonstrations.local_dataset` with ``include_ped_velocity=True``.  It
      tells how fast the gap closes, but it also carries the robot's own velocity: for a
      standing person it is ``-robot_vel``, and the target (the velocity over the next step)
      is nearly the same number.
    * ``"ground"``: the pedestrian's own velocity ``ped_vel`` (how the person walks, whatever
      the robot does), which does not leak the robot's state.

    Everything else is as the position-only controller: the task's goal as ``goal_rel``, the
    slot zeroed (mask 0) beyond :data:`~lfdbook.nav.local_controller.SENSOR_RANGE`, the first
    :data:`~lfdbook.nav.local_controller.SIM_STARTUP_S` seconds of every run left out, the same
    SFM demonstrations (same count, same stream seed), the same NoPhase CNMP size and training
    recipe (:data:`~lfdbook.nav.local_controller.RECIPES`), pooled training blocks and the
    author's "at the goal, at rest" conditioning observation.

What is here
    :func:`velocity_row` (one observation), :func:`velocity_rows_of` and
    :func:`velocity_training_set` (training rows), :func:`build_velocity_cnp`,
    :func:`train_velocity_cnp`, :class:`VelocityCNPController` (works with
    :func:`~lfdbook.nav.local_controller.evaluate` and
    :func:`~lfdbook.nav.local_controller.table_3_1`), :func:`study_controller` (either arm of the
    study, trained with a training seed on the demonstrations of one demonstration seed,
    cached), :func:`per_task_metrics`, :func:`paired_wilcoxon` and :func:`approach_probe` (what
    the velocity input changes: the command for a person at one place walking towards or away).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from lfdbook.evaluation.stats import PairedTest, paired_wilcoxon
from lfdbook.nav import local_controller as lc
from lfdbook.nav import metrics
from lfdbook.nav.demonstrations import (
    LocalDataset,
    NavEpisodes,
    local_dataset,
    local_features_from_observation,
)
from lfdbook.nav.world import DEFAULT_NUM_PEDS_OBSERVED, Episode, SocialNavEnv, split_observation
from lfdbook.profiles import get_profile
from lfdbook.seeding import check_seed
from lfdbook.validation import as_array, check_name, check_positive_float, check_positive_int

__all__ = [
    "ARMS",
    "D_X_VEL",
    "GOAL_OBSERVATION_VEL",
    "PED_VELOCITY_FRAMES",
    "STUDY_METRICS",
    "PairedTest",
    "VelocityCNPController",
    "approach_probe",
    "build_velocity_cnp",
    "evaluate_arms",
    "paired_wilcoxon",
    "per_task_metrics",
    "study_controller",
    "train_velocity_cnp",
    "velocity_row",
    "velocity_rows_of",
    "velocity_training_set",
]

#: Size of a velocity-aware row: goal_rel (2), nearest pedestrian dx, dy, dvx, dvy, mask (5).
D_X_VEL = 7
#: What the velocity columns hold: ``ped_vel - robot_vel`` or the pedestrian's own ``ped_vel``.
PED_VELOCITY_FRAMES = ("relative", "ground")
#: The conditioning observation: at the goal, no pedestrian, at rest (the author's choice).
GOAL_OBSERVATION_VEL = (np.zeros(D_X_VEL), np.zeros(2))
#: The arms of the study: ``name -> (row kind, velocity frame)``.
ARMS = {"CNP-position": ("position", None), "CNP-velocity": ("velocity", "relative"),
        "CNP-ground-velocity": ("velocity", "ground")}
#: Per-episode metrics the study reports: Table 3.1's plus collisions and closest distance.
STUDY_METRICS = ("ade", "path_length", "time_to_goal", "avg_acceleration", "pzic", "izic",
                 "collisions", "closest_distance", "success")

_DV = slice(4, 6)  # the velocity columns of a velocity-aware row


# ---------------------------------------------------------------------------------------------
# rows
# ---------------------------------------------------------------------------------------------

def velocity_row(obs, goal=None, *, frame: str = "relative",
                 num_peds_observed: int = DEFAULT_NUM_PEDS_OBSERVED,
                 sensor_range: float = lc.SENSOR_RANGE) -> np.ndarray:
    """The velocity-aware input row (7,) of one :class:`SocialNavEnv` observation.

    ``[goal_rel (2), dx, dy, dvx, dvy, mask]`` of the nearest pedestrian, all zero with mask 0
    beyond ``sensor_range`` [m]; ``dvx, dvy`` as ``frame`` says (module docstring).  ``goal``
    is an optional via point in world coordinates (None: the task's goal).  Columns 0-1, 2-3
    and 6 equal the position-only row of :func:`lfdbook.nav.local_controller.input_row`.
    """
    frame = check_name("frame", frame, list(PED_VELOCITY_FRAMES))
    range_ = check_positive_float("sensor_range", sensor_range)
    obs = np.asarray(obs)
    if obs.ndim != 1:
        raise ValueError(f"obs must be one observation (1-D), got shape {obs.shape}")
    if goal is not None:
        goal = np.asarray(goal, float)
        if goal.shape != (2,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"goal must be a finite (x, y) point, got {goal!r}")
    row = local_features_from_observation(obs, 1, num_peds_observed=num_peds_observed,
                                          include_ped_velocity=True, goal=goal)
    if row[6] and math.hypot(row[2], row[3]) > range_:
        row[2:] = 0.0
    elif row[6] and frame == "ground":
        row[_DV] += split_observation(obs, num_peds_observed)["robot_vel"]
    return row


def _skip(rows: LocalDataset, keep: np.ndarray) -> LocalDataset:
    return LocalDataset(X=rows.X[keep], Y=rows.Y[keep], episode=rows.episode[keep],
                        step=rows.step[keep], t=rows.t[keep], layout=rows.layout,
                        k_peds=rows.k_peds, include_ped_velocity=rows.include_ped_velocity,
                        dt=rows.dt)


def velocity_rows_of(episodes, skip_start: float = 0.0, *, frame: str = "relative"
                     ) -> LocalDataset:
    """The velocity-aware rows (N, 7) of a set of episodes; the twin of ``lc.rows_of``.

    :func:`~lfdbook.nav.demonstrations.local_dataset` with one slot, velocities, the task's
    goal and :data:`~lfdbook.nav.local_controller.SENSOR_RANGE`; in the ``"ground"`` frame the
    robot's velocity is added back to the slots in range.  Rows of the first ``skip_start``
    seconds of every run are left out.  Row ``i`` is the position-only row ``i`` of
    ``lc.rows_of(episodes, skip_start)`` with ``dvx, dvy`` inserted at columns 4-5.
    """
    frame = check_name("frame", frame, list(PED_VELOCITY_FRAMES))
    skip = check_positive_float("skip_start", skip_start, allow_zero=True)
    if not isinstance(episodes, NavEpisodes):
        episodes = NavEpisodes.from_episodes(episodes)
    rows = local_dataset(episodes, k_peds=1, include_ped_velocity=True, goal_horizon=None,
                         sensor_range=lc.SENSOR_RANGE)
    if frame == "ground":
        robot_vel = np.concatenate([tr.robot_vel[:-1] for tr in episodes])
        rows.X[:, _DV] += robot_vel * rows.X[:, 6:7]
    if skip == 0.0:
        return rows
    keep = rows.step * rows.dt >= skip - 1e-9
    if not keep.any():
        raise ValueError(f"skip_start={skip} s leaves no rows")
    return _skip(rows, keep)


def velocity_training_set(profile: str, n_demos: int | None = None, seed: int = 0, *,
                          frame: str = "relative") -> LocalDataset:
    """The velocity-aware rows of the simulated demonstrations the position-only CNP uses.

    Same runs as ``lc.local_training_set("sim", profile, n_demos, seed)`` (the first
    ``n_demos`` SFM demonstrations of stream ``seed``, default
    :func:`~lfdbook.nav.local_controller.default_n_demos`), same rows, the first
    :data:`~lfdbook.nav.local_controller.SIM_STARTUP_S` seconds of each run left out.
    """
    from lfdbook.nav.learning import sfm_demonstrations

    n = (lc.default_n_demos("sim", profile) if n_demos is None
         else check_positive_int("n_demos", n_demos))
    eps = sfm_demonstrations(n, check_seed(seed))
    return velocity_rows_of(eps, skip_start=lc.SIM_STARTUP_S, frame=frame)


# ---------------------------------------------------------------------------------------------
# model and training
# ---------------------------------------------------------------------------------------------

def build_velocity_cnp(recipe: lc.LocalRecipe):
    """An untrained velocity-aware CNP: ``lc.build_local_cnp`` with ``d_gamma = 7``."""
    from lfdbook.models.cnp import CNMP
    from lfdbook.models.phases import NoPhase

    if not isinstance(recipe, lc.LocalRecipe):
        raise TypeError(f"recipe must be a LocalRecipe, got {type(recipe).__name__}")
    return CNMP(d_y=2, d_gamma=D_X_VEL, encoder_widths=recipe.encoder_widths,
                latent_dim=recipe.latent_dim, decoder_widths=recipe.decoder_widths,
                phase=NoPhase(), nll_beta=recipe.nll_beta)


def train_velocity_cnp(rows: LocalDataset, recipe: lc.LocalRecipe, seed: int = 0):
    """Train a velocity-aware CNP on ``rows`` (N, 7) as ``lc.train_local_cnp`` trains on (N, 5).

    Same seeding, pooled blocks (:func:`lfdbook.nav.local_controller.pooled_rows`), sampler,
    optimiser and schedule; only the input width differs.  Returns the model in eval mode.
    """
    from lfdbook.seeding import seed_everything
    from lfdbook.training import cosine_schedule, fit

    if not isinstance(rows, LocalDataset):
        raise TypeError(f"rows must be a LocalDataset, got {type(rows).__name__}")
    if rows.X.shape[1] != D_X_VEL:
        raise ValueError(f"rows must have {D_X_VEL} columns (one slot with velocity), got "
                         f"{rows.X.shape[1]}")
    if not isinstance(recipe, lc.LocalRecipe):
        raise TypeError(f"recipe must be a LocalRecipe, got {type(recipe).__name__}")
    seed = check_seed(seed)
    seed_everything(seed)
    model = build_velocity_cnp(recipe)
    demos = (lc.pooled_rows(rows, recipe.n_steps, seed) if recipe.pooled else rows
             ).to_demonstrations(recipe.n_steps)
    fit(model, demos, n_iters=recipe.n_iters, batch_size=recipe.batch_size, n_max=recipe.n_max,
        m_max=recipe.m_max, lr=recipe.lr, seed=seed, lr_schedule=cosine_schedule(),
        progress=False)
    return model.eval()


# ---------------------------------------------------------------------------------------------
# the controller
# ---------------------------------------------------------------------------------------------

class VelocityCNPController(lc.LocalCNPController):
    """The local controller with the velocity-aware row (7,); otherwise ``LocalCNPController``.

    Parameters
    ----------
    model
        A trained velocity-aware CNP (``CNMP`` with ``NoPhase``, ``d_gamma = 7``, ``d_y = 2``).
    frame
        What the velocity columns hold, as in training (:data:`PED_VELOCITY_FRAMES`).
    max_speed, sensor_range, num_peds_observed, name
        As :class:`~lfdbook.nav.local_controller.LocalCNPController`.
    condition
        ``(rows (N, 7), velocities (N, 2))``; default :data:`GOAL_OBSERVATION_VEL`.

    Notes
    -----
    Everything but :meth:`features` is inherited; :meth:`velocity` and :meth:`predict_rows`
    take 7-column rows (:attr:`row_width`).
    """

    row_width = D_X_VEL
    default_condition = GOAL_OBSERVATION_VEL

    def __init__(self, model, *, frame: str = "relative", max_speed: float = 1.0,
                 sensor_range: float = lc.SENSOR_RANGE,
                 num_peds_observed: int = DEFAULT_NUM_PEDS_OBSERVED, condition=None,
                 name: str = "CNP-velocity"):
        self.frame = check_name("frame", frame, list(PED_VELOCITY_FRAMES))
        super().__init__(model, max_speed=max_speed, sensor_range=sensor_range,
                         num_peds_observed=num_peds_observed, condition=condition, name=name)

    def features(self, obs) -> np.ndarray:
        """The velocity-aware row (7,) of ``obs`` for the current goal (:func:`velocity_row`)."""
        return velocity_row(obs, self._goal, frame=self.frame,
                            num_peds_observed=self.num_peds_observed,
                            sensor_range=self.sensor_range)

    def __repr__(self) -> str:
        return (f"VelocityCNPController({self.name!r}, frame={self.frame!r}, "
                f"max_speed={self.max_speed})")


def study_controller(arm: str, profile: str, train_seed: int = 0, *, demo_seed: int = 0,
                     n_demos: int | None = None, **kwargs):
    """One arm of the study: a local CNP trained with ``train_seed`` on stream ``demo_seed``.

    Parameters
    ----------
    arm
        A key of :data:`ARMS`: ``"CNP-position"`` (the thesis' row),
        ``"CNP-velocity"`` (relative velocity) or ``"CNP-ground-velocity"``.
    profile
        ``"smoke"``, ``"quick"`` or ``"full"``: the recipe (``lc.RECIPES``) and default size.
    train_seed
        Seed of the weights, the pooling and the sampler.
    demo_seed
        Seed of the SFM demonstration stream (the same for every arm and training seed).
    n_demos
        SFM runs; default ``lc.default_n_demos("sim", profile)``.
    **kwargs
        Passed to the controller (``max_speed``, ...).

    Returns
    -------
    LocalCNPController or VelocityCNPController
        Cached under ``build/cache/nav`` (:func:`lfdbook.training.cached_model`).  The
        position-only arm with ``train_seed == demo_seed`` and the default size is
        ``lc.trained_local_controller("sim", profile, seed)`` itself (same cache entry).
    """
    from lfdbook.nav.learning import CACHE_DIR
    from lfdbook.training import cached_model

    if not isinstance(arm, str) or arm not in ARMS:
        raise ValueError(f"arm must be one of {list(ARMS)}, got {arm!r}")
    profile = get_profile(profile).name
    train_seed, demo_seed = check_seed(train_seed), check_seed(demo_seed)
    n = (lc.default_n_demos("sim", profile) if n_demos is None
         else check_positive_int("n_demos", n_demos))
    recipe = lc.RECIPES[profile]
    kind, frame = ARMS[arm]
    kwargs.setdefault("name", arm)
    if kind == "position" and train_seed == demo_seed and n_demos is None:
        return lc.trained_local_controller("sim", profile, seed=demo_seed, **kwargs)
    spec = {"arm": arm, "n_demos": n, "demo_seed": demo_seed, "train_seed": train_seed,
            "sensor_range": lc.SENSOR_RANGE, "skip_start": lc.SIM_STARTUP_S, **recipe.spec()}
    if kind == "position":
        model = cached_model("local-vel-study-position", spec, lambda: lc.train_local_cnp(
            lc.local_training_set("sim", profile, n, demo_seed), recipe, train_seed),
            cache_dir=CACHE_DIR)
        return lc.LocalCNPController(model, **kwargs)
    model = cached_model(f"local-vel-study-{frame}", spec, lambda: train_velocity_cnp(
        velocity_training_set(profile, n, demo_seed, frame=frame), recipe, train_seed),
        cache_dir=CACHE_DIR)
    return VelocityCNPController(model, frame=frame, **kwargs)


# ---------------------------------------------------------------------------------------------
# evaluation
# ---------------------------------------------------------------------------------------------

def per_task_metrics(episodes: Sequence[Episode], keys=STUDY_METRICS) -> dict[str, np.ndarray]:
    """``metric -> (n_tasks,)`` per-episode values (:func:`lfdbook.nav.metrics.
    metrics_of_episode`); ``time_to_goal`` is NaN where the goal was not reached."""
    if isinstance(episodes, Episode) or not isinstance(episodes, Sequence) or not episodes:
        raise TypeError("episodes must be a non-empty sequence of Episode")
    if not all(isinstance(e, Episode) for e in episodes):
        raise TypeError("episodes must hold lfdbook.nav.world.Episode records")
    keys = tuple(keys)
    bad = [k for k in keys if k not in metrics.METRIC_KEYS]
    if bad:
        raise ValueError(f"keys must be metric names of lfdbook.nav.metrics, got {bad}")
    rows = [metrics.metrics_of_episode(e).as_dict() for e in episodes]
    return {k: np.array([float(r[k]) for r in rows]) for k in keys}


def approach_probe(controller, ped_rel, *, ped_speed: float = 1.0, robot_vel=(0.6, 0.0),
                   goal_rel=(8.0, 0.0)) -> dict[str, np.ndarray]:
    """What the CNP commands for a person at ``ped_rel`` walking towards vs away from the robot.

    Parameters
    ----------
    controller
        A :class:`VelocityCNPController` or a position-only ``LocalCNPController`` (then both
        answers are the same: it cannot see the difference).
    ped_rel
        (M, 2) or (2,) pedestrian positions relative to the robot [m], each within the sensor
        range and not at the robot.
    ped_speed
        The person's walking speed [m/s], along the line to the robot.
    robot_vel
        The robot's velocity (2,) [m/s], used for the ``"relative"`` frame.
    goal_rel
        The goal relative to the robot (2,) [m].

    Returns
    -------
    dict
        ``{"towards": (M, 2), "away": (M, 2)}`` commanded velocities [m/s] (batched
        ``predict_rows``).
    """
    if not isinstance(controller, lc.LocalCNPController):
        raise TypeError(f"controller must be a LocalCNPController, got "
                        f"{type(controller).__name__}")
    rel = as_array("ped_rel", ped_rel, ndim=(1, 2), last_dim=2).reshape(-1, 2)
    dist = np.hypot(rel[:, 0], rel[:, 1])
    if np.any(dist <= 0) or np.any(dist > controller.sensor_range):
        raise ValueError(f"ped_rel must lie within (0, {controller.sensor_range}] m of the "
                         f"robot")
    speed = check_positive_float("ped_speed", ped_speed)
    v_robot = as_array("robot_vel", robot_vel, ndim=1, last_dim=2)
    goal = as_array("goal_rel", goal_rel, ndim=1, last_dim=2)
    unit = rel / dist[:, None]  # from the robot to the person
    out = {}
    for name, sign in (("towards", -1.0), ("away", 1.0)):
        ped_vel = sign * speed * unit
        goal_cols = np.broadcast_to(goal, rel.shape)
        mask = np.ones((rel.shape[0], 1))
        if isinstance(controller, VelocityCNPController):
            dv = ped_vel - v_robot if controller.frame == "relative" else ped_vel
            rows = np.concatenate([goal_cols, rel, dv, mask], axis=1)
        else:
            rows = np.concatenate([goal_cols, rel, mask], axis=1)
        out[name] = controller.predict_rows(rows)
    return out


def evaluate_arms(controllers: Mapping[str, object], suites: Mapping[str, Sequence], *,
                  env: SocialNavEnv | None = None) -> dict[tuple[str, str], list[Episode]]:
    """``(suite, arm) -> episodes`` of every controller on every suite (``lc.evaluate``)."""
    if not isinstance(controllers, Mapping) or not controllers:
        raise TypeError("controllers must be a non-empty dict name -> controller")
    if not isinstance(suites, Mapping) or not suites:
        raise TypeError("suites must be a non-empty dict name -> scenarios")
    world = SocialNavEnv() if env is None else env
    return {(s, a): lc.evaluate(c, tasks, env=world)[0]
            for s, tasks in suites.items() for a, c in controllers.items()}
