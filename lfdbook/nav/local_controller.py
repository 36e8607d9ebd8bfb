"""The Data-Driven Local Controller (thesis Section 3.2.2): a CNP from (d_goal, d_ped) to v.

The thesis' local controller is a Conditional Neural Process whose query input is the relative
position of the current goal, ``d_goal``, whose task parameter is the relative position of the
nearest pedestrian, ``d_ped``, and whose output is the base's velocity command (Sections 3.2.2.1
and 3.2.2.2, hyperparameters in Table B.3).  It is trained on the simulated SFM demonstrations
(Appendix A.2) or on SCAND encounters (Appendix A.1; here the SCAND-like synthetic set of
:mod:`lfdbook.nav.scand`) and compared with the SFM in Table 3.1 (Section 3.3.3), shown in
evasive manoeuvres (Figures 3.10-3.12, Section 3.3.2) and trained on growing sets in Table 3.2
(Section 3.3.6).

The input row (fixed: the failure-prediction detectors rely on it)
    ``X = [goal_rel x, goal_rel y, ped dx, ped dy, mask]`` -- :func:`lfdbook.nav.demonstrations.
    local_dataset` with ``k_peds=1, include_ped_velocity=False`` (positions only, as the thesis),
    the nearest pedestrian by centre distance.  Two choices of this book:

    * ``goal_rel`` is the **task's goal** (``goal_horizon=None``), not a via point a few seconds
      ahead on the demonstrated path.  A via point taken from the demonstration already bends
      around the pedestrian, so a model trained on it learns to head for the via point and
      hardly needs ``d_ped``; at test time (Table 3.1, Figures 3.10-3.12: the local controller
      alone, the goal 13 m ahead) there is no such bent via point and it would not evade.  With
      the task's goal the pedestrian is the only reason to leave the straight line, so the
      avoidance has to be learned from ``d_ped``.  The pipeline's via points (a few metres
      ahead) lie inside the training range too: every demonstration ends with ``|goal_rel|``
      shrinking to zero.
    * The pedestrian slot is filled only within :data:`SENSOR_RANGE` (4 m) of the robot (mask 0
      beyond).  Every simulated demonstration has a pedestrian somewhere, so without a range the
      "no pedestrian" row (mask 0) would never be seen in training; with it the far stretches of
      each run teach the goal-directed part, and the same range applies at control time
      (:meth:`LocalCNPController.features`).  At 4 m the SFM demonstrator's repulsion is below
      1e-5 m/s^2 (force range 0.25 m), so nothing it reacted to is hidden.
    * The first :data:`SIM_STARTUP_S` (4 s) of every **simulated** run are left out.  Every SFM
      run starts at rest and the SFM robot (relaxation time 2.3 s) needs seconds to reach its
      speed; a controller that sees positions only cannot know how long it has been moving, and
      from those rows it learns to crawl whenever the goal is far.  The SCAND-like clips are cut
      from continuous driving and keep all their rows.

The model
    :class:`lfdbook.models.cnp.CNMP` with :class:`~lfdbook.models.cnp.NoPhase` and ``d_gamma = 5``:
    an observation is ``[X, v]`` and a query is ``X`` (the book's CNMP carries the thesis' X and
    gamma(X) together in gamma; see :meth:`lfdbook.nav.demonstrations.LocalDataset.
    to_demonstrations`).  ``n_max = 20`` as Table B.3; the network is smaller (128-unit layers
    instead of Table B.3's 256-384-512 / 512-384-256, :data:`THESIS_RECIPE`) and Adam runs at 1e-3
    with a cosine decay instead of 1e-4, so that a CPU budget of a few thousand iterations suffices
    (:data:`RECIPES`).

Conditioning at control time, and why the training blocks are pooled
    The author's code conditioned the CNP on one observation "at the goal with zero velocity"
    and then queried it with the current row at 10 Hz.  The book does the same by default: the
    conditioning observation is ``X = 0`` (goal reached, no pedestrian) with ``v = 0``
    (:data:`GOAL_OBSERVATION`); its latent is computed once and cached, so a control step is
    one pass through the query network.  Any other set of observations can be given instead
    (``condition=``).  A CNP trained the usual way, context and targets from one demonstration,
    learns to recognise the run from its context (the other pedestrians, the walkers' motion,
    the progress along the task), and a context from no run at all, such as the goal
    observation, then gives poor commands (notebook 03c measures it).  The training
    demonstrations are therefore **pooled** (:func:`pooled_rows`): the rows of all runs are
    shuffled and cut into blocks, so the CNP learns the velocity as a function of the row and
    the choice of conditioning observations hardly matters.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from lfdbook.nav import metrics
from lfdbook.nav.demonstrations import (
    LocalDataset,
    NavEpisodes,
    local_dataset,
    local_features_from_observation,
)
from lfdbook.nav.world import DEFAULT_NUM_PEDS_OBSERVED, Episode, SocialNavEnv, rollout
from lfdbook.profiles import by_profile, get_profile
from lfdbook.results import ResultRow
from lfdbook.seeding import check_seed
from lfdbook.validation import as_array, check_positive_float, check_positive_int

__all__ = [
    "D_X",
    "GOAL_OBSERVATION",
    "LOCAL_DATA",
    "RECIPES",
    "SENSOR_RANGE",
    "SIM_STARTUP_S",
    "TABLE_3_1_METRICS",
    "TABLE_3_2_METRICS",
    "THESIS_RECIPE",
    "THESIS_TABLE_3_1",
    "THESIS_TABLE_3_2",
    "LocalCNPController",
    "LocalRecipe",
    "TableResult",
    "build_local_cnp",
    "default_n_demos",
    "evaluate",
    "local_training_set",
    "pooled_rows",
    "rows_of",
    "table_3_1",
    "table_3_2",
    "train_local_cnp",
    "trained_local_controller",
]

#: Size of an input row: goal_rel (2), nearest pedestrian dx, dy, mask (3).
D_X = 5
#: Pedestrians farther than this [m] are left out of the row (mask 0), in training and control.
SENSOR_RANGE = 4.0
#: Seconds of every simulated run left out of the training rows: the SFM robot's start from rest.
SIM_STARTUP_S = 4.0
#: The two training sets of Table 3.1.
LOCAL_DATA = ("sim", "scand")
#: The author's conditioning observation: at the goal (goal_rel = 0), no pedestrian, at rest.
GOAL_OBSERVATION = (np.zeros(D_X), np.zeros(2))

#: Thesis Table 3.1 (Section 3.3.3), mean and std per controller; AA as printed (its sign
#: convention is not defined; the SCAND value is negative).
THESIS_TABLE_3_1 = {
    "SFM": {"ade": (0.43, 0.01), "path_length": (13.18, 0.01), "time_to_goal": (22.83, 0.08),
            "avg_acceleration": (5.24, 1.51), "pzic": (0.0, 0.0)},
    "CNP-sim": {"ade": (0.53, 0.01), "path_length": (13.49, 0.03),
                "time_to_goal": (34.83, 0.38), "avg_acceleration": (6.51, 0.07),
                "pzic": (0.0, 0.0)},
    "CNP-SCAND-like": {"ade": (0.72, 0.02), "path_length": (13.10, 0.01),
                       "time_to_goal": (69.86, 0.80), "avg_acceleration": (-0.06, 0.07),
                       "pzic": (3.0, 0.0)},
}
#: Thesis Table 3.2 (Section 3.3.6): collisions, ADE (mean, std), IZIC, PZIC per set size D.
THESIS_TABLE_3_2 = {
    50: {"collisions": 5, "ade": (0.17, 0.02), "izic": 5, "pzic": 5},
    250: {"collisions": 4, "ade": (0.30, 0.03), "izic": 5, "pzic": 6},
    500: {"collisions": 0, "ade": (1.12, 0.02), "izic": 5, "pzic": 10},
    1000: {"collisions": 0, "ade": (0.25, 0.02), "izic": 4, "pzic": 7},
    1500: {"collisions": 0, "ade": (0.96, 0.02), "izic": 0, "pzic": 0},
}
#: Metrics of the Table 3.1 rows (the names of :mod:`lfdbook.nav.metrics`).
TABLE_3_1_METRICS = ("ade", "path_length", "time_to_goal", "avg_acceleration",
                     "signed_avg_acceleration", "pzic", "collisions")
#: Metrics of the Table 3.2 rows.
TABLE_3_2_METRICS = ("collisions", "ade", "izic", "pzic")


# ---------------------------------------------------------------------------------------------
# data
# ---------------------------------------------------------------------------------------------

def _check_data(data) -> str:
    if not isinstance(data, str):
        raise TypeError(f"data must be a string, one of {list(LOCAL_DATA)}; got {data!r}")
    if data not in LOCAL_DATA:
        raise ValueError(f"data must be one of {list(LOCAL_DATA)}, got {data!r}")
    return data


def default_n_demos(data: str, profile: str) -> int:
    """Demonstrations used when ``n_demos`` is None.

    ``"sim"``: SFM runs, 1500 as the thesis in quick and full (40 in smoke).  ``"scand"``:
    encounter clips before the 12-fold rotation augmentation, 30 as the thesis' SCAND set.
    """
    data = _check_data(data)
    if data == "scand":
        return by_profile(profile, smoke=10, quick=30, full=30)
    return by_profile(profile, smoke=40, quick=1500, full=1500)


def _episodes(data: str, n_demos: int, seed: int) -> NavEpisodes:
    from lfdbook.nav.learning import scand_like, sfm_demonstrations

    if data == "sim":
        return sfm_demonstrations(n_demos, seed)
    return scand_like(n_demos, seed, augment_rotations=12)


def rows_of(episodes, skip_start: float = 0.0) -> LocalDataset:
    """The controller's rows of a set of episodes (:func:`local_dataset`, this module's layout).

    ``skip_start`` [s]: leave out the rows of the first seconds of every run
    (:data:`SIM_STARTUP_S` for the simulated set, see the module docstring).
    """
    skip = check_positive_float("skip_start", skip_start, allow_zero=True)
    rows = local_dataset(episodes, k_peds=1, include_ped_velocity=False, goal_horizon=None,
                         sensor_range=SENSOR_RANGE)
    if skip == 0.0:
        return rows
    keep = rows.step * rows.dt >= skip - 1e-9
    if not keep.any():
        raise ValueError(f"skip_start={skip} s leaves no rows")
    return LocalDataset(X=rows.X[keep], Y=rows.Y[keep], episode=rows.episode[keep],
                        step=rows.step[keep], t=rows.t[keep], layout=rows.layout,
                        k_peds=rows.k_peds, include_ped_velocity=rows.include_ped_velocity,
                        dt=rows.dt)


def local_training_set(data: str, profile: str, n_demos: int | None = None, seed: int = 0, *,
                       skip_start: float | None = None) -> LocalDataset:
    """The rows the controller of :func:`trained_local_controller` was trained on.

    Parameters
    ----------
    data
        ``"sim"`` (SFM demonstrations, thesis Appendix A.2) or ``"scand"`` (the SCAND-like
        synthetic set with 12 rotations of every clip, Appendix A.1).
    profile
        ``"smoke"``, ``"quick"`` or ``"full"`` (sets the default ``n_demos``).
    n_demos
        SFM runs or SCAND-like clips (before augmentation); default :func:`default_n_demos`.
    seed
        Seed of the demonstration stream.
    skip_start
        Seconds left out at the start of every run; default (None) the controller's own,
        :data:`SIM_STARTUP_S` for ``"sim"`` and 0 for ``"scand"``.

    Returns
    -------
    lfdbook.nav.demonstrations.LocalDataset
        Rows ``X`` (N, 5) laid out as the module docstring says, ``Y`` (N, 2) velocities.
    """
    data = _check_data(data)
    n = default_n_demos(data, profile) if n_demos is None else check_positive_int("n_demos",
                                                                                   n_demos)
    if skip_start is None:
        skip_start = SIM_STARTUP_S if data == "sim" else 0.0
    return rows_of(_episodes(data, n, check_seed(seed)), skip_start=skip_start)


# ---------------------------------------------------------------------------------------------
# model and training
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LocalRecipe:
    """How the local CNP is built and trained (thesis Table B.3 where it gives a value).

    ``encoder_widths``/``latent_dim``/``decoder_widths``: ours 128, 128 -> 128 and 128, 128;
    Table B.3's encoder 256, 384, 512 (the last is the latent) and query network 512, 384, 256
    (:data:`THESIS_RECIPE`) take six times longer per iteration on the book's CPU, and at equal
    time the small network fits the rows better.  ``n_max`` 20 (Table B.3), ``m_max`` 10
    targets per sample, ``n_steps`` rows kept per demonstration
    (:meth:`~lfdbook.nav.demonstrations.LocalDataset.to_demonstrations`), Adam with ``lr`` and a
    cosine decay to 5 % (Table B.3: 1e-4 constant; ours is faster on a CPU budget).
    """

    n_iters: int
    encoder_widths: tuple[int, ...] = (128, 128)
    latent_dim: int = 128
    decoder_widths: tuple[int, ...] = (128, 128)
    n_max: int = 20
    m_max: int = 10
    n_steps: int = 60
    batch_size: int = 32
    lr: float = 1e-3
    nll_beta: float = 0.0
    pooled: bool = True

    def spec(self) -> dict:
        return {"n_iters": self.n_iters, "encoder_widths": list(self.encoder_widths),
                "latent_dim": self.latent_dim, "decoder_widths": list(self.decoder_widths),
                "n_max": self.n_max, "m_max": self.m_max, "n_steps": self.n_steps,
                "batch_size": self.batch_size, "lr": self.lr, "nll_beta": self.nll_beta,
                "pooled": self.pooled}


#: Table B.3's network and learning rate (for comparison; the profiles use smaller nets).
THESIS_RECIPE = LocalRecipe(n_iters=6000, encoder_widths=(256, 384), latent_dim=512,
                            decoder_widths=(512, 384, 256), lr=1e-4)

#: Training budget per profile (iterations; everything else as :class:`LocalRecipe`).
RECIPES = {"smoke": LocalRecipe(n_iters=300, encoder_widths=(64, 64), latent_dim=64,
                                decoder_widths=(64, 64), n_steps=40),
           "quick": LocalRecipe(n_iters=3000),
           "full": LocalRecipe(n_iters=6000)}


def build_local_cnp(recipe: LocalRecipe):
    """An untrained local CNP (``CNMP(d_y=2, d_gamma=5, phase=NoPhase())``)."""
    from lfdbook.models.cnp import CNMP
    from lfdbook.models.phases import NoPhase

    return CNMP(d_y=2, d_gamma=D_X, encoder_widths=recipe.encoder_widths,
                latent_dim=recipe.latent_dim, decoder_widths=recipe.decoder_widths,
                phase=NoPhase(), nll_beta=recipe.nll_beta)


def pooled_rows(rows: LocalDataset, n_steps: int, seed: int = 0) -> LocalDataset:
    """``rows`` regrouped into pseudo-demonstrations of ``n_steps`` rows drawn from all runs.

    A seeded permutation of all rows cut into consecutive blocks; each block gets its own
    ``episode`` label (``step``/``t`` renumbered), so that
    :meth:`~lfdbook.nav.demonstrations.LocalDataset.to_demonstrations` keeps every row of it.
    A CNP trained on such blocks cannot read the run it is in from its context and learns
    the velocity as a function of the row alone (see the notebook for why this matters).
    """
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    order = np.random.default_rng(check_seed(seed)).permutation(len(rows))
    n_blocks = len(rows) // n_steps
    if n_blocks == 0:
        raise ValueError(f"rows holds {len(rows)} rows, fewer than n_steps={n_steps}")
    order = order[:n_blocks * n_steps]
    step = np.tile(np.arange(n_steps), n_blocks)
    return LocalDataset(X=rows.X[order], Y=rows.Y[order],
                        episode=np.repeat(np.arange(n_blocks), n_steps), step=step,
                        t=step / (n_steps - 1), layout=rows.layout, k_peds=rows.k_peds,
                        include_ped_velocity=rows.include_ped_velocity, dt=rows.dt)


def train_local_cnp(rows: LocalDataset, recipe: LocalRecipe, seed: int = 0):
    """Train a local CNP on ``rows`` (thesis Section 3.2.2.1); returns the model in eval mode.

    Each demonstration becomes ``recipe.n_steps`` of its rows (per-step context = the whole row
    X, target = the velocity); :func:`lfdbook.training.fit` samples 1 to ``n_max`` observations
    and 1 to ``m_max`` targets from one demonstration per batch entry.
    """
    from lfdbook.seeding import seed_everything
    from lfdbook.training import cosine_schedule, fit

    if not isinstance(rows, LocalDataset):
        raise TypeError(f"rows must be a LocalDataset, got {type(rows).__name__}")
    if rows.X.shape[1] != D_X:
        raise ValueError(f"rows must have {D_X} columns (k_peds=1, positions only), got "
                         f"{rows.X.shape[1]}")
    if not isinstance(recipe, LocalRecipe):
        raise TypeError(f"recipe must be a LocalRecipe, got {type(recipe).__name__}")
    seed_everything(check_seed(seed))
    model = build_local_cnp(recipe)
    demos = (pooled_rows(rows, recipe.n_steps, seed) if recipe.pooled else rows
             ).to_demonstrations(recipe.n_steps)
    fit(model, demos, n_iters=recipe.n_iters, batch_size=recipe.batch_size, n_max=recipe.n_max,
        m_max=recipe.m_max, lr=recipe.lr, seed=seed, lr_schedule=cosine_schedule(),
        progress=False)
    return model.eval()


# ---------------------------------------------------------------------------------------------
# the controller
# ---------------------------------------------------------------------------------------------

def input_row(obs, goal=None, *, num_peds_observed: int = DEFAULT_NUM_PEDS_OBSERVED,
              sensor_range: float = SENSOR_RANGE) -> np.ndarray:
    """The input row (5,) of one world observation: the rows of :func:`local_training_set`.

    ``[goal_rel (2), nearest pedestrian dx, dy, mask]``
    (:func:`~lfdbook.nav.demonstrations.local_features_from_observation`) with ``goal`` (a via
    point in world coordinates; None: the task's goal), the pedestrian slot zeroed with mask 0
    when that pedestrian is beyond ``sensor_range`` [m].
    """
    obs = np.asarray(obs)
    if obs.ndim != 1:
        raise ValueError(f"obs must be one observation (1-D), got shape {obs.shape}")
    row = local_features_from_observation(obs, 1, num_peds_observed=num_peds_observed,
                                          include_ped_velocity=False, goal=goal)
    if row[4] and math.hypot(row[2], row[3]) > sensor_range:
        row[2:] = 0.0
    return row


class LocalCNPController:
    """The Data-Driven Local Controller (thesis Sections 3.2.2.2 and 3.3.2) for :func:`rollout`.

    Parameters
    ----------
    model
        A trained local CNP (``CNMP`` with ``NoPhase`` and ``d_gamma = 5``, ``d_y = 2``).
    max_speed
        The command is scaled down to this speed [m/s] (the world's limit, 1.0 by default).
    sensor_range
        Pedestrians farther than this [m] are left out of the row; must match training
        (:data:`SENSOR_RANGE`).
    num_peds_observed
        K of the world's observation.
    condition
        ``(rows (N, 5), velocities (N, 2))`` to condition the CNP on; default the author's
        single "at the goal, at rest" observation (:data:`GOAL_OBSERVATION`).
    name
        A label for tables and plots.

    Notes
    -----
    The controller protocol: :meth:`reset`, :meth:`set_goal` (a via point in world coordinates,
    or None for the task's goal), ``__call__(obs, info) -> action`` with the action the world's
    desired velocity ``(vx, vy)`` in the world frame (:meth:`SocialNavEnv.step` then limits speed
    and acceleration).  :meth:`features` gives the input row of an observation and
    :meth:`velocity` the CNP's mean velocity for a row, one batch-1 pass through the query
    network with the latent of the conditioning observations cached (its first layer's share of
    the latent folded into the bias).

    A subclass with another input row sets :attr:`row_width` and :attr:`default_condition`
    and overrides :meth:`features` (e.g. :class:`lfdbook.chapters.local_velocity.
    VelocityCNPController`).
    """

    #: Width of the input row (the model's ``d_gamma``).
    row_width = D_X
    #: The conditioning ``(rows, velocities)`` used when ``condition`` is None.
    default_condition = GOAL_OBSERVATION

    def __init__(self, model, *, max_speed: float = 1.0, sensor_range: float = SENSOR_RANGE,
                 num_peds_observed: int = DEFAULT_NUM_PEDS_OBSERVED, condition=None,
                 name: str = "CNP"):
        from lfdbook.models.cnp import CNMP
        from lfdbook.models.phases import NoPhase

        if not isinstance(model, CNMP) or not isinstance(model.phase, NoPhase):
            raise TypeError(f"model must be a CNMP with NoPhase (the local CNP), got "
                            f"{type(model).__name__}")
        width = self.row_width
        if model.d_gamma != width or model.d_y != 2:
            raise ValueError(f"model must have d_gamma={width} and d_y=2, got "
                             f"d_gamma={model.d_gamma}, d_y={model.d_y}")
        self.model = model.eval()
        self.max_speed = check_positive_float("max_speed", max_speed)
        self.sensor_range = check_positive_float("sensor_range", sensor_range)
        self.num_peds_observed = check_positive_int("num_peds_observed", num_peds_observed)
        if not isinstance(name, str) or not name:
            raise TypeError(f"name must be a non-empty string, got {name!r}")
        self.name = name
        rows, vels = self.default_condition if condition is None else condition
        rows = as_array("condition rows", rows, ndim=(1, 2), last_dim=width).reshape(-1, width)
        vels = as_array("condition velocities", vels, ndim=(1, 2), last_dim=2).reshape(-1, 2)
        if rows.shape[0] != vels.shape[0]:
            raise ValueError(f"condition must hold as many rows as velocities, got "
                             f"{rows.shape[0]} and {vels.shape[0]}")
        self.condition = (rows, vels)
        with torch.inference_mode():
            obs = torch.cat([torch.as_tensor(rows, dtype=torch.float32),
                             torch.as_tensor(vels, dtype=torch.float32)], dim=-1)[None]
            mask = torch.ones(1, rows.shape[0], dtype=torch.bool)
            self._r = model.encoder(obs).mul(mask[..., None]).sum(1) / mask.sum(1, keepdim=True)
            layers = list(model.decoder)
            first = layers[0]
            latent = model.latent_dim
            # [r, x] @ W.T + b == x @ W[:, latent:].T + (r @ W[:, :latent].T + b)
            self._w0 = first.weight[:, latent:].T.contiguous().clone()
            self._b0 = (self._r @ first.weight[:, :latent].T + first.bias).clone()
            self._rest = torch.nn.Sequential(*layers[1:])
        self._goal: np.ndarray | None = None
        self._buf = np.zeros(width, np.float32)

    @classmethod
    def for_env(cls, env, model, **kwargs) -> LocalCNPController:
        """A controller with the speed limit and K of a :class:`SocialNavEnv`."""
        base = getattr(env, "unwrapped", env)
        if not isinstance(base, SocialNavEnv):
            raise TypeError(f"env must be a SocialNavEnv, got {type(base).__name__}")
        kwargs = {"max_speed": base.max_speed, "num_peds_observed": base.num_peds_observed,
                  **kwargs}
        return cls(model, **kwargs)

    # -- protocol -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the via point (back to the task's goal)."""
        self._goal = None

    def set_goal(self, xy) -> None:
        """Drive to ``xy`` (a via point in world coordinates, (2,)); ``None``: the task's goal."""
        self._goal = None if xy is None else as_array("xy", xy, ndim=1, last_dim=2).copy()

    @property
    def goal(self) -> np.ndarray | None:
        """The current via point (None: the task's goal)."""
        return None if self._goal is None else self._goal.copy()

    def features(self, obs) -> np.ndarray:
        """The input row (5,) of observation ``obs`` for the current goal.

        ``[goal_rel (2), nearest pedestrian dx, dy, mask]``
        (:func:`~lfdbook.nav.demonstrations.local_features_from_observation`), the slot zeroed
        with mask 0 when that pedestrian is beyond ``sensor_range``: the rows of
        :func:`local_training_set`.
        """
        return input_row(obs, self._goal, num_peds_observed=self.num_peds_observed,
                         sensor_range=self.sensor_range)

    def velocity(self, row) -> np.ndarray:
        """The CNP's mean velocity (2,) [m/s] for an input row: one batch-1 query."""
        x = np.asarray(row)
        if x.shape != (self.row_width,):
            raise ValueError(f"row must have shape ({self.row_width},), got {x.shape}")
        buf = self._buf
        buf[:] = x
        with torch.inference_mode():
            h = torch.relu(torch.addmm(self._b0, torch.from_numpy(buf)[None], self._w0))
            out = self._rest(h)
        return out[0, :2].numpy().astype(np.float64)

    def conditioning(self) -> dict[str, np.ndarray]:
        """The conditioning observations as :meth:`lfdbook.models.cnp.CNMP.predict` takes them.

        ``{"obs_t": (N,) zeros (NoPhase ignores time), "obs_y": (N, 2) velocities,
        "obs_context": (N, 5) rows}``; ``model.predict(c["obs_t"], c["obs_y"], np.zeros(M),
        obs_context=c["obs_context"], query_context=rows)`` is the general (slow) path that
        :meth:`velocity` shortcuts.
        """
        rows, vels = self.condition
        return {"obs_t": np.zeros(rows.shape[0]), "obs_y": vels.copy(),
                "obs_context": rows.copy()}

    def predict_rows(self, rows) -> np.ndarray:
        """Mean velocities (N, 2) of many rows at once (the model's batched prediction)."""
        rows = as_array("rows", rows, ndim=2, last_dim=self.row_width)
        c = self.conditioning()
        pred = self.model.predict(c["obs_t"], c["obs_y"], np.zeros(rows.shape[0]),
                                  obs_context=c["obs_context"], query_context=rows)
        return pred.mean

    def __call__(self, obs, info=None) -> np.ndarray:
        """``(obs, info) -> action``: the CNP's velocity, scaled down to ``max_speed``."""
        v = self.velocity(self.features(obs))
        s = math.hypot(v[0], v[1])
        if s > self.max_speed:
            v *= self.max_speed / s
        return v

    def __repr__(self) -> str:
        return f"LocalCNPController({self.name!r}, max_speed={self.max_speed})"


def trained_local_controller(data: str, profile: str, seed: int = 0, n_demos: int | None = None,
                             **kwargs) -> LocalCNPController:
    """The local CNP trained on ``data`` with the ``profile``'s budget, cached (Section 3.2.2).

    Parameters
    ----------
    data
        ``"sim"`` (SFM demonstrations) or ``"scand"`` (SCAND-like synthetic set).
    profile
        ``"smoke"``, ``"quick"`` or ``"full"`` (:data:`RECIPES` and :func:`default_n_demos`).
    seed
        Seed of the demonstrations and of the training.
    n_demos
        SFM runs or SCAND-like clips; default :func:`default_n_demos`.
    **kwargs
        Passed to :class:`LocalCNPController` (``max_speed``, ``condition``, ...).

    Returns
    -------
    LocalCNPController
        Trained once per (data, recipe, n_demos, seed) and kept under ``build/cache/nav``
        (:func:`lfdbook.training.cached_model`).
    """
    from lfdbook.nav.learning import CACHE_DIR
    from lfdbook.training import cached_model

    data = _check_data(data)
    profile = get_profile(profile).name
    seed = check_seed(seed)
    n = default_n_demos(data, profile) if n_demos is None else check_positive_int("n_demos",
                                                                                   n_demos)
    recipe = RECIPES[profile]
    spec = {"data": data, "n_demos": n, "seed": seed, "sensor_range": SENSOR_RANGE,
            "skip_start": SIM_STARTUP_S if data == "sim" else 0.0,
            "augment_rotations": 12 if data == "scand" else 0, **recipe.spec()}
    model = cached_model(f"local-cnp-{data}", spec,
                         lambda: train_local_cnp(local_training_set(data, profile, n, seed),
                                                 recipe, seed), cache_dir=CACHE_DIR)
    label = {"sim": "CNP-sim", "scand": "CNP-SCAND-like"}[data]
    kwargs.setdefault("name", label if n_demos is None else f"{label}-D{n}")
    return LocalCNPController(model, **kwargs)


# ---------------------------------------------------------------------------------------------
# evaluation: Tables 3.1 and 3.2
# ---------------------------------------------------------------------------------------------

@dataclass
class TableResult:
    """What :func:`table_3_1` and :func:`table_3_2` return.

    Attributes
    ----------
    rows
        Tidy :class:`lfdbook.results.ResultRow` records, one per (method, metric): the mean and
        standard deviation over the suite's episodes (``n`` = episodes used), ready for
        :class:`lfdbook.results.ExperimentResult`.
    summaries
        ``method -> lfdbook.nav.metrics.Summary``.
    episodes
        ``method -> list of recorded Episode``.
    dataset
        The dataset name of the rows.
    wall_s
        Seconds spent.
    """

    rows: list[ResultRow]
    summaries: dict[str, metrics.Summary]
    episodes: dict[str, list[Episode]]
    dataset: str
    wall_s: float = 0.0
    extra: dict = field(default_factory=dict)

    def value(self, method: str, metric: str) -> float:
        """The mean of one row."""
        for r in self.rows:
            if r.method == method and r.metric == metric:
                return r.mean
        raise KeyError(f"no row for method {method!r}, metric {metric!r}")

    def format(self, reference: Mapping | None = None) -> str:
        """A plain-text table, metrics down, methods across (thesis values beside when given)."""
        methods = list(self.summaries)
        keys = list(dict.fromkeys(r.metric for r in self.rows))
        head = f"{'metric':24s}" + "".join(f"{m:>22s}" for m in methods)
        lines = [head, "-" * len(head)]
        for key in keys:
            cells = []
            for m in methods:
                s = self.summaries[m][key]
                text = f"{s.mean:.2f} ± {s.std:.2f}" if math.isfinite(s.std) else f"{s.mean:.2f}"
                ref = (reference or {}).get(m, {}).get(key)
                if ref is not None:
                    ref = ref[0] if isinstance(ref, tuple) else ref
                    text += f" ({ref:g})"
                cells.append(f"{text:>22s}")
            lines.append(f"{key:24s}" + "".join(cells))
        return "\n".join(lines)


def _check_suite(suite) -> list:
    from lfdbook.nav.world import Scenario

    if isinstance(suite, Scenario) or not isinstance(suite, Sequence) or not suite:
        raise TypeError(f"suite must be a non-empty sequence of Scenario, got "
                        f"{type(suite).__name__}")
    if not all(isinstance(s, Scenario) for s in suite):
        raise TypeError("suite must hold lfdbook.nav.world.Scenario objects")
    return list(suite)


def evaluate(controller, suite, *, env: SocialNavEnv | None = None,
             zones=metrics.THESIS_ZONES) -> tuple[list[Episode], metrics.Summary]:
    """Run ``controller`` on every scenario of ``suite`` and aggregate the metrics.

    Parameters
    ----------
    controller
        Any ``(obs, info) -> action`` controller (SFM, local CNP, ...).
    suite
        Scenarios (e.g. :func:`lfdbook.nav.scenarios.book_suite`).
    env
        The world; default ``SocialNavEnv()``.
    zones
        Zone radii of the intrusion counts (thesis 0.5 / 1.0 m).

    Returns
    -------
    (episodes, summary)
        The recorded episodes and :func:`lfdbook.nav.metrics.aggregate` of their
        :func:`~lfdbook.nav.metrics.metrics_of_episode` (per-episode means; ``time_to_goal``
        over successful runs).
    """
    if not callable(controller):
        raise TypeError(f"controller must be callable (obs, info) -> action, got "
                        f"{type(controller).__name__}")
    scenarios = _check_suite(suite)
    world = SocialNavEnv() if env is None else env
    episodes = [rollout(world, controller, sc) for sc in scenarios]
    summary = metrics.aggregate([metrics.metrics_of_episode(ep, zones=zones) for ep in episodes])
    return episodes, summary


def _rows(method: str, dataset: str, summary: metrics.Summary, keys) -> list[ResultRow]:
    out = []
    for key in keys:
        s = summary[key]
        if s.n == 0 or not math.isfinite(s.mean):
            continue
        spread = math.isfinite(s.std)
        out.append(ResultRow(method, dataset, key, s.mean, s.std if spread else 0.0, s.n,
                             statistic="mean",
                             spread_kind="std_over_tests" if spread else "none"))
    return out


def table_3_1(controllers: Mapping, suite, *, env: SocialNavEnv | None = None,
              dataset: str = "table_3_1_tests", keys=TABLE_3_1_METRICS) -> TableResult:
    """Thesis Table 3.1: each local controller on the same tests (Section 3.3.3).

    Parameters
    ----------
    controllers
        ``name -> controller``, e.g. ``{"SFM": SFMController.for_env(env), "CNP-sim": ...}``.
    suite
        The tests, ``book_suite("table_3_1.json")`` (25 walks of 13 m past one standing person).
    env, dataset, keys
        The world, the rows' dataset name and the metrics reported (:data:`TABLE_3_1_METRICS`:
        ADE, PL, ATG, AA as magnitude and signed, PZIC, collisions).

    Returns
    -------
    TableResult
    """
    import time

    if not isinstance(controllers, Mapping) or not controllers:
        raise TypeError("controllers must be a non-empty dict name -> controller")
    scenarios = _check_suite(suite)
    t0 = time.perf_counter()
    rows, summaries, episodes = [], {}, {}
    for name, controller in controllers.items():
        if not isinstance(name, str) or not name:
            raise TypeError(f"controllers' keys must be non-empty strings, got {name!r}")
        eps, summary = evaluate(controller, scenarios, env=env)
        episodes[name], summaries[name] = eps, summary
        rows += _rows(name, dataset, summary, keys)
    return TableResult(rows, summaries, episodes, dataset, time.perf_counter() - t0)


def table_3_2(profile: str, sizes: Sequence[int] = (50, 250, 500, 1000, 1500), *, suite=None,
              seed: int = 0, env: SocialNavEnv | None = None, dataset: str = "crowd_50",
              keys=TABLE_3_2_METRICS) -> TableResult:
    """Thesis Table 3.2: the local CNP trained on ``D`` simulated demonstrations (Section 3.3.6).

    Parameters
    ----------
    profile
        Training budget (:data:`RECIPES`); every size gets the same iterations.
    sizes
        The set sizes D (SFM runs; the first D of one stream, so the sets are nested).
    suite
        The tests; default ``book_suite("crowd_50.json")`` (50 walks among 6-10 walking people:
        where collisions and intrusions can happen at all).
    seed, env, dataset, keys
        Training seed, world, the rows' dataset name, the metrics (:data:`TABLE_3_2_METRICS`).

    Returns
    -------
    TableResult
        Methods ``"CNP-D50"``, ``"CNP-D250"``, ...; ``collisions`` is the number of tests that
        ended in a collision (the thesis' "Collision Count"; also in
        ``extra["collision_count"]``), the other metrics are per-test means.
    """
    import time

    from lfdbook.nav.scenarios import book_suite

    profile = get_profile(profile).name
    if isinstance(sizes, numbers.Integral) or not isinstance(sizes, Sequence) or not sizes:
        raise TypeError(f"sizes must be a non-empty sequence of integers, got {sizes!r}")
    sizes = [check_positive_int("sizes", s) for s in sizes]
    scenarios = _check_suite(book_suite("crowd_50.json") if suite is None else suite)
    t0 = time.perf_counter()
    rows, summaries, episodes, counts = [], {}, {}, {}
    for d in sizes:
        name = f"CNP-D{d}"
        controller = trained_local_controller("sim", profile, seed=seed, n_demos=d)
        eps, summary = evaluate(controller, scenarios, env=env)
        episodes[name], summaries[name] = eps, summary
        counts[name] = int(sum(ep.collision for ep in eps))
        # the thesis' "Collision Count", IZIC and PZIC are totals over the tests (integers),
        # not per-test means: collisions counts the tests that ended in one
        totals = {"collisions": float(counts[name]),
                  **{k: float(round(summary[k].mean * summary[k].n))
                     for k in ("izic", "pzic") if k in keys}}
        rows += [ResultRow(r.method, r.dataset, r.metric, totals[r.metric], 0.0, len(eps),
                           statistic="total", spread_kind="none")
                 if r.metric in totals else r for r in _rows(name, dataset, summary, keys)]
    return TableResult(rows, summaries, episodes, dataset, time.perf_counter() - t0,
                       {"collision_count": counts, "sizes": sizes})
