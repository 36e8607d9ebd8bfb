"""The Data-Driven Global Controller (thesis Sections 3.2.1 and 3.3.1) and its FFNN baseline.

The thesis' global controller is a CNP over **normalised time**: given the scene configuration
``C = (start, goal, pedestrian positions)`` as its task parameter gamma, it returns a Gaussian
over the robot's position at any time ``t in [0, 1]``, so one forward pass over a grid of times
gives a whole path with a band of uncertainty (Figure 3.4).  Section 3.3.1 compares it with a
plain feed-forward network that maps ``(t, C)`` to a position (Table B.4) on 1000 random scenes
with standing pedestrians (Figures 3.7 and 3.9).

This module

* builds the training set from the simulated SFM demonstrations
  (:func:`global_training_set`, :func:`lfdbook.nav.demonstrations.global_dataset`);
* trains both networks (:func:`train_cnp`, :func:`train_ffnn`) and caches them through
  :func:`lfdbook.training.cached_model` (:func:`trained_global_planner`);
* wraps a trained network as a :class:`GlobalPlanner` whose plans are in **world coordinates**
  (the task checks, scene context and frame maps are :class:`PlanningFrame`'s, shared with the
  CNEP planner of :mod:`lfdbook.chapters.global_cnep`);
* scores plans on a suite of scenes (:func:`score_plans`, :func:`figure_3_9`).

Choices where the thesis says nothing (explained at length in ``notebooks/03b_global_controller``)
--------------------------------------------------------------------------------------------------
Frame
    The training set is expressed in the **egocentric** frame of each task (origin at the start,
    +x towards the goal; :func:`lfdbook.nav.demonstrations.to_global_frame`).  The book's world
    has no walls and the demonstrator (the SFM) treats every direction alike, so a path depends
    on the scene only through the positions of the goal and the pedestrians *relative to the
    start and the heading*.  In this frame every task's goal lies on the +x axis and a
    pedestrian "in the way" always sits near that axis, so 1500 demonstrations cover the
    space of scenes more densely than in the start frame, where the same situation appears
    under every rotation.  (Measured in notebook 03b, full profile: the start-frame CNP keeps
    about the same closest distances, and its plans end twice as far from the goal.)
Conditioning at query time
    The CNP is conditioned on two observations, the start at ``t = 0`` and the goal at
    ``t = 1`` (in the frame: ``(0, 0)`` and ``(|goal - start|, 0)``), each carrying the scene
    context gamma.  These are the only points of the path known before it is planned; they
    are also the two ends of every training trajectory, so the model has seen such contexts.
    (A demonstration stops within the world's 0.3 m goal radius, so its last sample is near,
    not exactly at, the goal.)
Time axis of a plan
    A plan is a sequence of positions in normalised time.  To measure how *long* it intrudes
    on a zone we drive it at the robot's nominal speed
    (:data:`lfdbook.nav.scenarios.NOMINAL_ROBOT_SPEED`, 0.6 m/s, the SFM controller's desired
    speed) and sample it every ``dt = 0.1`` s (the world's step): :func:`timed_path` places
    samples every ``v dt`` metres of arc length (plus the end point), and a sample inside a
    zone counts ``dt`` seconds.  Counts and closest distances are those of
    :mod:`lfdbook.nav.metrics` on the same samples.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation import stats
from lfdbook.models.cnp import CNMP, FFNN
from lfdbook.nav import frames, metrics
from lfdbook.nav.demonstrations import GLOBAL_FRAMES, global_context, global_dataset
from lfdbook.nav.learning import CACHE_DIR, sfm_demonstrations
from lfdbook.nav.scenarios import NOMINAL_ROBOT_SPEED
from lfdbook.seeding import check_seed, seed_everything
from lfdbook.training import cached_model
from lfdbook.validation import as_array, check_choice, check_positive_float, check_positive_int

__all__ = [
    "FRAME",
    "GLOBAL_PROFILES",
    "K_PEDS",
    "KINDS",
    "KIND_NAMES",
    "N_STEPS",
    "PLAN_DT",
    "THROUGH_PED_DISTANCE",
    "GlobalPlan",
    "GlobalPlanner",
    "PlanningFrame",
    "demonstrator_plans",
    "figure_3_9",
    "train_cnp_variant",
    "global_training_set",
    "plan_distance_series",
    "score_plans",
    "straight_line_plans",
    "timed_path",
    "train_cnp",
    "train_ffnn",
    "trained_global_planner",
    "trained_variant_planner",
]

#: Samples per plan (and per resampled demonstration).
N_STEPS = 100
#: Pedestrian slots of the context (the demonstrations have 1 to 5 pedestrians).
K_PEDS = 5
#: Frame of the training set (see the module docstring).
FRAME = "egocentric"
#: Sample period [s] of the time axis put on a plan (:func:`timed_path`), the world's step.
PLAN_DT = 0.1
#: A mean path closer than this to a pedestrian's centre goes *through* the pedestrian: the
#: robot's and a pedestrian's radii summed (0.25 m + 0.18 m).
THROUGH_PED_DISTANCE = metrics.DEFAULT_ROBOT_RADIUS + metrics.DEFAULT_PED_RADIUS

#: Kinds of :func:`trained_global_planner`: the CNP (Table B.2), the FFNN as the thesis trained
#: it (Table B.4, SGD) and the same FFNN trained with Adam (a fairness check of the optimiser).
KINDS = ("cnp", "ffnn", "ffnn-adam")

#: Training settings per run profile.  The architectures are Tables B.2 and B.4.  Learning
#: rates: the FFNN keeps Table B.4's plain SGD at 1e-3; the CNP uses Adam at 1e-3 with a cosine
#: decay to 5 % instead of Table B.2's constant 1e-4 (too slow for the book's budget: at 1e-4 the
#: CNP's plans still end about a metre from the goal after 2000 iterations); the Adam FFNN uses
#: the CNP's recipe.  The iteration counts are the book's (the thesis gives none).
GLOBAL_PROFILES: dict[str, dict] = {
    "smoke": {"n_demos": 100, "iters": 150, "seeds": (0,)},
    "quick": {"n_demos": 1500, "iters": 3000, "seeds": (0,)},
    "full": {"n_demos": 1500, "iters": 4000, "seeds": (0, 1, 2)},
}
_COMMON = {"demo_seed": 0, "cnp_lr": 1e-3, "cnp_batch": 32, "ffnn_lr": 1e-3,
           "ffnn_adam_lr": 1e-3, "ffnn_batch": 32, "ffnn_times": 5}
for _p in GLOBAL_PROFILES.values():
    _p.update(_COMMON)

CNP_ENCODER = (256, 256, 256)
CNP_QUERY = (256, 256, 256)
CNP_LATENT = 256
CNP_N_MAX = 10
FFNN_WIDTHS = (256, 512, 1024)


# ---------------------------------------------------------------------------------------------
# data and training
# ---------------------------------------------------------------------------------------------

def _frame(frame) -> str:
    if frame not in GLOBAL_FRAMES or frame == "world":
        raise ValueError(f"frame must be 'start' or 'egocentric', got {frame!r}")
    return frame


def global_training_set(n_demos: int = 1500, *, demo_seed: int = 0, frame: str = FRAME,
                        n_steps: int = N_STEPS, k_peds: int = K_PEDS) -> Demonstrations:
    """The global controller's training set from the cached SFM demonstrations (thesis 3.2.1.1).

    ``global_dataset(sfm_demonstrations(n_demos, demo_seed), n_steps, k_peds=k_peds,
    frame=frame)``: Y (n, n_steps, 2) positions in ``frame``, t = linspace(0, 1), context
    (n, 4 + 3 k_peds) = (start, goal, k pedestrian slots of x, y, mask) at the first sample.
    """
    n_demos = check_positive_int("n_demos", n_demos)
    eps = sfm_demonstrations(n_demos, check_seed(demo_seed))
    return global_dataset(eps, n_steps=n_steps, k_peds=k_peds, frame=_frame(frame))


def train_cnp(demos: Demonstrations, *, n_iters: int, seed: int = 0, lr: float = 1e-3,
              cosine: bool = True, batch_size: int = 32, n_max: int = CNP_N_MAX,
              progress: bool = False) -> CNMP:
    """Train the global CNP of thesis Table B.2 with :func:`lfdbook.training.fit`.

    ``CNMP(d_y=2, d_gamma=context dim)`` with encoder and query networks of three hidden layers
    of 256 (latent 256), up to ``n_max = 10`` observations (and 10 targets) per sample, Adam at
    ``lr`` (Table B.2: 1e-4; the book: 1e-3) decayed along a half cosine to 5 % when ``cosine``
    (:func:`lfdbook.training.cosine_schedule`), the Gaussian NLL of Eq. 3.1.  Seeded with ``seed``
    (:func:`lfdbook.seeding.seed_everything`), and so is the batch sampler.
    """
    from lfdbook.training import cosine_schedule, fit

    if not isinstance(demos, Demonstrations) or demos.context is None:
        raise TypeError("demos must be a Demonstrations with a context (global_training_set)")
    seed_everything(check_seed(seed))
    model = CNMP(d_y=2, d_gamma=demos.d_gamma, encoder_widths=CNP_ENCODER,
                 latent_dim=CNP_LATENT, decoder_widths=CNP_QUERY)
    fit(model, demos, n_iters=n_iters, batch_size=batch_size, n_max=n_max, m_max=n_max, lr=lr,
        seed=seed, lr_schedule=cosine_schedule() if cosine else None, progress=progress)
    return model.eval()


def train_cnp_variant(demos: Demonstrations, *, endpoints: bool, mse: bool, n_iters: int,
                      seed: int = 0, batch_size: int = 32, n_max: int = CNP_N_MAX,
                      m: int = CNP_N_MAX) -> CNMP:
    """The global CNP trained with two changes to its recipe, for the study of notebook 3b.

    ``endpoints``: condition every training sample on exactly the start (t = 0) and the goal
    (t = 1) observations, as at planning time, instead of 1 to ``n_max`` random points of the
    demonstrated path (which tell the model how the path bends).  ``mse``: train the mean with
    the squared error, as the FFNN, instead of the Gaussian NLL of Eq. 3.1 (which can explain
    a hard stretch of a path by a larger spread instead of a better mean).  Same network,
    Adam 1e-3 with the cosine decay of :func:`train_cnp`, ``m`` targets per sample, seeded.
    """
    from lfdbook.models.cnp import Batch

    if not isinstance(demos, Demonstrations) or demos.context is None:
        raise TypeError("demos must be a Demonstrations with a context (global_training_set)")
    n_iters = check_positive_int("n_iters", n_iters)
    seed_everything(check_seed(seed))
    model = CNMP(d_y=2, d_gamma=demos.d_gamma, encoder_widths=CNP_ENCODER,
                 latent_dim=CNP_LATENT, decoder_widths=CNP_QUERY)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    y = torch.tensor(demos.Y, dtype=torch.float32)
    t = torch.tensor(demos.t, dtype=torch.float32)
    ctx = torch.tensor(demos.context, dtype=torch.float32)
    gen = torch.Generator().manual_seed(seed)
    n_demos, n_steps = y.shape[:2]
    for i in range(n_iters):
        for group in opt.param_groups:  # cosine decay to 5 %, as cosine_schedule
            group["lr"] = 1e-3 * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * i / n_iters)))
        traj = torch.randint(n_demos, (batch_size,), generator=gen)
        if endpoints:
            obs = torch.tensor([0, n_steps - 1]).expand(batch_size, 2)
            qry = torch.randint(1, n_steps - 1, (batch_size, m), generator=gen)
            mask = torch.ones(batch_size, 2, dtype=torch.bool)
        else:
            perm = torch.rand(batch_size, n_steps, generator=gen).argsort(dim=1)
            obs, qry = perm[:, :n_max], perm[:, n_max:n_max + m]
            n = torch.randint(1, n_max + 1, (batch_size,), generator=gen)
            mask = torch.arange(n_max) < n[:, None]
        rows = traj[:, None]
        g = ctx[traj][:, None]
        b = Batch(obs_t=t[obs].unsqueeze(-1), obs_y=y[rows, obs], obs_mask=mask,
                  query_t=t[qry].unsqueeze(-1), query_y=y[rows, qry],
                  query_mask=torch.ones(batch_size, m, dtype=torch.bool),
                  obs_gamma=g.expand(-1, obs.shape[1], -1), query_gamma=g.expand(-1, m, -1),
                  traj=traj)
        if mse:
            mean, _ = model(b.obs_t, b.obs_y, b.obs_mask, b.query_t, b.obs_gamma, b.query_gamma)
            loss = (mean - b.query_y).square().mean()
        else:
            loss = model.loss(b)
            loss = loss[0] if isinstance(loss, tuple) else loss
        opt.zero_grad()
        loss.backward()
        opt.step()
    return model.eval()


def train_ffnn(demos: Demonstrations, *, n_iters: int, seed: int = 0, optimizer: str = "sgd",
               lr: float = 1e-3, cosine: bool = False, batch_size: int = 32,
               times_per_demo: int = 5) -> FFNN:
    """Train the FFNN baseline of thesis Table B.4: ``(t, C) -> position``, MSE.

    ``FFNN(d_in=1 + context dim, d_out=2, widths=(256, 512, 1024))`` (three hidden layers, five
    layers counting input and output, as Section 3.3.1 says).  Each iteration draws
    ``batch_size`` demonstrations and ``times_per_demo`` of their time steps (default 5, a little
    under the CNP's 1 to 10 targets, 5.5 on average, so the FFNN sees no more data per
    iteration than the CNP), and takes one step of plain SGD
    (``optimizer="sgd"``, Table B.4, lr 1e-3) or Adam (``optimizer="adam"``, the fairness
    check) on the mean squared error, optionally with the CNP's cosine decay (``cosine``).
    Seeded like :func:`train_cnp`.
    """
    from lfdbook.training import cosine_schedule

    if not isinstance(demos, Demonstrations) or demos.context is None:
        raise TypeError("demos must be a Demonstrations with a context (global_training_set)")
    if optimizer not in ("sgd", "adam"):
        raise ValueError(f"optimizer must be 'sgd' or 'adam', got {optimizer!r}")
    n_iters = check_positive_int("n_iters", n_iters)
    lr = check_positive_float("lr", lr)
    batch_size = check_positive_int("batch_size", batch_size)
    times_per_demo = check_positive_int("times_per_demo", times_per_demo)
    seed = check_seed(seed)
    seed_everything(seed)
    model = FFNN(d_in=1 + demos.d_gamma, d_out=2, widths=FFNN_WIDTHS)
    Y = torch.from_numpy(demos.Y).float()
    t = torch.from_numpy(demos.t).float()
    ctx = torch.from_numpy(demos.context).float()
    opt = (torch.optim.SGD(model.parameters(), lr=lr) if optimizer == "sgd"
           else torch.optim.Adam(model.parameters(), lr=lr))
    gen = torch.Generator().manual_seed(seed)
    schedule = cosine_schedule() if cosine else None
    model.train()
    for i in range(n_iters):
        if schedule is not None:
            for group in opt.param_groups:
                group["lr"] = lr * schedule(i, n_iters)
        traj = torch.randint(demos.n_demos, (batch_size,), generator=gen)
        idx = torch.randint(demos.n_steps, (batch_size, times_per_demo), generator=gen)
        x = torch.cat([t[idx].unsqueeze(-1),
                       ctx[traj][:, None, :].expand(-1, times_per_demo, -1)], dim=-1)
        loss = torch.mean((model(x) - Y[traj[:, None], idx]) ** 2)
        if not torch.isfinite(loss):
            raise FloatingPointError(f"the FFNN loss became {float(loss)}; lower lr")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return model.eval()


# ---------------------------------------------------------------------------------------------
# planning
# ---------------------------------------------------------------------------------------------

@dataclass
class GlobalPlan:
    """One global plan (thesis Figure 3.4).

    Attributes
    ----------
    mean
        (n_steps, 2) mean positions in world coordinates [m].
    std
        (n_steps, 2) standard deviation of each world coordinate [m] (the marginals of the
        CNP's Gaussian rotated back from the egocentric frame), or ``None`` for the FFNN.
    t
        (n_steps,) normalised times in [0, 1].
    """

    mean: np.ndarray
    std: np.ndarray | None
    t: np.ndarray


class PlanningFrame:
    """The plumbing around a global planner's network: tasks in, scene context, frame maps.

    A global planner takes a batch of tasks in world coordinates, gives its network each task's
    scene context (:func:`lfdbook.nav.demonstrations.global_context`) and points in the frame
    of its training set, and returns plans in world coordinates.  :class:`GlobalPlanner` (a CNP
    or an FFNN) and :class:`lfdbook.chapters.global_cnep.CNEPPlanner` (a CNEP) share this part.

    Parameters
    ----------
    frame
        ``"egocentric"`` (origin at the start, +x towards the goal, :mod:`lfdbook.nav.frames`)
        or ``"start"`` (origin at the start, world axes): the frame of the training set.
    k_peds
        Pedestrian slots of the context.
    """

    def __init__(self, *, frame: str = FRAME, k_peds: int = K_PEDS):
        self.frame = _frame(frame)
        self.k_peds = check_positive_int("k_peds", k_peds)

    def inputs(self, starts, goals, ped_pos
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Checked tasks, their rotations and their contexts.

        Parameters
        ----------
        starts, goals
            (B, 2) world coordinates.
        ped_pos
            A list of B arrays (P_i, 2) of standing pedestrians (P_i may be 0).

        Returns
        -------
        starts, goals, rot, ctx
            ``starts`` and ``goals`` (B, 2) as float arrays, ``rot`` (B, 2, 2) from
            :func:`lfdbook.nav.frames.rotation` and ``ctx`` (B, 4 + 3 k_peds) in :attr:`frame`.
        """
        starts = as_array("starts", starts, ndim=2, last_dim=2)
        goals = as_array("goals", goals, ndim=2, last_dim=2)
        if goals.shape != starts.shape:
            raise ValueError(f"goals must have shape {starts.shape} (as starts), got "
                             f"{goals.shape}")
        if starts.shape[0] == 0:
            raise ValueError("starts is empty: give at least one task")
        if isinstance(ped_pos, np.ndarray) or not isinstance(ped_pos, Sequence):
            raise TypeError("ped_pos must be a list with one (P_i, 2) array per task, got "
                            f"{type(ped_pos).__name__}")
        if len(ped_pos) != starts.shape[0]:
            raise ValueError(f"ped_pos must hold {starts.shape[0]} arrays (one per task), got "
                             f"{len(ped_pos)}")
        rot = frames.rotation(starts, goals)
        ctx = np.stack([global_context(s, g, p, k_peds=self.k_peds, frame=self.frame)
                        for s, g, p in zip(starts, goals, ped_pos, strict=True)])
        return starts, goals, rot, ctx

    def to_frame(self, pts, starts, rot) -> np.ndarray:
        """World points (B, N, 2) in each task's frame (``rot`` is ignored in the start frame)."""
        if self.frame == "egocentric":
            return frames.to_frame(pts, starts, rot)
        return pts - starts[:, None, :]

    def from_frame(self, pts, starts, rot) -> np.ndarray:
        """Points (B, N, 2) of each task's frame back in world coordinates."""
        if self.frame == "egocentric":
            return frames.from_frame(pts, starts, rot)
        return pts + starts[:, None, :]

    def std_from_frame(self, std, rot) -> np.ndarray:
        """Per-axis std (B, N, 2) of the frame as world-axis marginals
        (:func:`lfdbook.nav.frames.std_from_frame`; a copy in the start frame)."""
        if self.frame == "egocentric":
            return frames.std_from_frame(std, rot)
        return std.copy()


class GlobalPlanner(PlanningFrame):
    """A trained global controller that plans in world coordinates (thesis Section 3.2.1.2).

    Parameters
    ----------
    model
        A trained :class:`lfdbook.models.cnp.CNMP` (``kind="cnp"``) or
        :class:`lfdbook.models.cnp.FFNN` (``kind="ffnn"``) on a :func:`global_training_set` of the
        same ``frame`` and ``k_peds``.
    kind
        ``"cnp"`` or ``"ffnn"``.
    frame, k_peds, n_steps
        The training set's frame and pedestrian slots, and the samples per plan.
    name
        A label for tables and figures (default ``"CNP"`` / ``"FFNN"``).

    Notes
    -----
    Pedestrians beyond ``k_peds`` are handled as :func:`lfdbook.nav.demonstrations.global_context`
    does: the ``k_peds`` nearest to the straight start-goal segment fill the slots.  The CNP is
    conditioned on the start (t = 0) and the goal (t = 1), each with the scene context; the
    FFNN takes ``(t, context)``.
    """

    def __init__(self, model, kind: str, *, frame: str = FRAME, k_peds: int = K_PEDS,
                 n_steps: int = N_STEPS, name: str | None = None):
        if kind not in ("cnp", "ffnn"):
            raise ValueError(f"kind must be 'cnp' or 'ffnn', got {kind!r}")
        want = CNMP if kind == "cnp" else FFNN
        if not isinstance(model, want):
            raise TypeError(f"model must be a {want.__name__} for kind={kind!r}, got "
                            f"{type(model).__name__}")
        self.model = model.eval()
        self.kind = kind
        super().__init__(frame=frame, k_peds=k_peds)
        self.n_steps = check_positive_int("n_steps", n_steps, minimum=2)
        self.d_gamma = 4 + 3 * self.k_peds
        got = model.d_gamma if kind == "cnp" else model.d_in - 1
        if got != self.d_gamma:
            raise ValueError(f"model takes {got} context values, but k_peds={self.k_peds} "
                             f"gives {self.d_gamma}")
        self.name = name or ("CNP" if kind == "cnp" else "FFNN")
        self.t = np.linspace(0.0, 1.0, self.n_steps)

    def __repr__(self) -> str:
        return (f"GlobalPlanner({self.name!r}, kind={self.kind!r}, frame={self.frame!r}, "
                f"k_peds={self.k_peds}, n_steps={self.n_steps})")

    def plan_batch(self, starts, goals, ped_pos) -> tuple[np.ndarray, np.ndarray | None]:
        """Plans for ``B`` tasks in one forward pass.

        Parameters
        ----------
        starts, goals
            (B, 2) world coordinates.
        ped_pos
            A list of B arrays (P_i, 2) of standing pedestrians (P_i may be 0).

        Returns
        -------
        means, stds
            (B, n_steps, 2) world coordinates; ``stds`` is ``None`` for the FFNN.
        """
        starts, goals, rot, ctx = self.inputs(starts, goals, ped_pos)
        b = starts.shape[0]
        if self.kind == "cnp":
            ends = np.stack([starts, goals], axis=1)  # (B, 2, 2): t = 0 and t = 1
            obs_y = self.to_frame(ends, starts, rot)
            obs_t = np.tile([0.0, 1.0], (b, 1))
            pred = self.model.predict(obs_t, obs_y, np.tile(self.t, (b, 1)), context=ctx)
            mean_f, std_f = pred.mean, pred.std
            return self.from_frame(mean_f, starts, rot), self.std_from_frame(std_f, rot)
        x = np.concatenate([np.broadcast_to(self.t[None, :, None], (b, self.n_steps, 1)),
                            np.broadcast_to(ctx[:, None, :], (b, self.n_steps, ctx.shape[1]))],
                           axis=-1)
        return self.from_frame(self.model.predict(x), starts, rot), None

    def plan(self, start, goal, ped_pos) -> GlobalPlan:
        """One plan (thesis Figure 3.4): ``start``, ``goal`` (2,), ``ped_pos`` (P, 2), P >= 0."""
        start = as_array("start", start, ndim=1, last_dim=2)
        goal = as_array("goal", goal, ndim=1, last_dim=2)
        peds = (np.zeros((0, 2)) if np.size(ped_pos) == 0
                else as_array("ped_pos", ped_pos, ndim=2, last_dim=2))
        means, stds = self.plan_batch(start[None], goal[None], [peds])
        return GlobalPlan(means[0], None if stds is None else stds[0], self.t.copy())


def _model_spec(kind: str, cfg: dict, seed: int, frame: str) -> dict:
    spec = {"kind": kind, "n_demos": cfg["n_demos"], "demo_seed": cfg["demo_seed"],
            "frame": frame, "k_peds": K_PEDS, "n_steps": N_STEPS, "seed": seed,
            "n_iters": cfg["iters"]}
    if kind == "cnp":
        spec.update(lr=cfg["cnp_lr"], cosine=True, batch=cfg["cnp_batch"],
                    encoder=list(CNP_ENCODER), query=list(CNP_QUERY), latent=CNP_LATENT,
                    n_max=CNP_N_MAX)
    else:
        spec.update(batch=cfg["ffnn_batch"], times=cfg["ffnn_times"], widths=list(FFNN_WIDTHS),
                    optimizer="sgd" if kind == "ffnn" else "adam", cosine=kind != "ffnn",
                    lr=cfg["ffnn_lr"] if kind == "ffnn" else cfg["ffnn_adam_lr"])
    return spec


#: Display names of the kinds.
KIND_NAMES = {"cnp": "CNP", "ffnn": "FFNN", "ffnn-adam": "FFNN-Adam"}


@functools.lru_cache(maxsize=64)
def _trained(kind: str, profile: str, seed: int, frame: str) -> GlobalPlanner:
    cfg = GLOBAL_PROFILES[profile]
    spec = _model_spec(kind, cfg, seed, frame)

    def train():
        demos = global_training_set(cfg["n_demos"], demo_seed=cfg["demo_seed"], frame=frame)
        if kind == "cnp":
            return train_cnp(demos, n_iters=spec["n_iters"], seed=seed, lr=spec["lr"],
                             cosine=spec["cosine"], batch_size=spec["batch"])
        return train_ffnn(demos, n_iters=spec["n_iters"], seed=seed, optimizer=spec["optimizer"],
                          lr=spec["lr"], cosine=spec["cosine"], batch_size=spec["batch"],
                          times_per_demo=spec["times"])

    model = cached_model(f"global-{kind}", spec, train, cache_dir=CACHE_DIR)
    name = KIND_NAMES[kind] + ("" if frame == FRAME else f" ({frame} frame)")
    return GlobalPlanner(model, "cnp" if kind == "cnp" else "ffnn", frame=frame, name=name)


def trained_variant_planner(kind: str, profile: str, seed: int = 0, *, frame: str
                            ) -> GlobalPlanner:
    """:func:`trained_global_planner` with the training set in another ``frame`` (ablation)."""
    check_choice("kind", kind, KINDS)
    check_choice("profile", profile, tuple(GLOBAL_PROFILES))
    return _trained(kind, profile, check_seed(seed), _frame(frame))


def trained_global_planner(kind: str, profile: str, seed: int = 0) -> GlobalPlanner:
    """The global planner of ``kind`` trained for run profile ``profile``, cached on disk.

    Parameters
    ----------
    kind
        ``"cnp"`` (thesis Table B.2), ``"ffnn"`` (Table B.4, SGD) or ``"ffnn-adam"`` (the same
        FFNN trained with the CNP's Adam recipe).
    profile
        ``"smoke"``, ``"quick"`` or ``"full"``: the training budget of :data:`GLOBAL_PROFILES`.
    seed
        Training seed (initial weights and batches); the demonstrations are always stream 0.

    The first call trains (and records the demonstrations if needed) and keeps the checkpoint
    under ``build/cache/nav``; later calls in any process load it.
    """
    check_choice("kind", kind, KINDS)
    check_choice("profile", profile, tuple(GLOBAL_PROFILES))
    return _trained(kind, profile, check_seed(seed), FRAME)


# ---------------------------------------------------------------------------------------------
# evaluation (thesis Section 3.3.1, Figure 3.9)
# ---------------------------------------------------------------------------------------------

def timed_path(path, speed: float = NOMINAL_ROBOT_SPEED, dt: float = PLAN_DT) -> np.ndarray:
    """Samples of a planned path driven at constant ``speed``, every ``dt`` seconds.

    The path (T, 2) is taken as a polyline; samples sit at arc lengths ``0, v dt, 2 v dt, ...``
    up to its length, and the end point is appended when the last one falls short of it.  A
    sample therefore stands for ``dt`` seconds (the last one for less; it still counts ``dt``).

    Returns
    -------
    numpy.ndarray
        (K, 2) with ``K = floor(L / (v dt)) + 1`` (+ 1 for the end point).
    """
    p = as_array("path", path, ndim=2, last_dim=2)
    if p.shape[0] < 2:
        raise ValueError(f"path needs at least 2 points, got shape {p.shape}")
    step = check_positive_float("speed", speed) * check_positive_float("dt", dt)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    total = s[-1]
    grid = np.arange(int(math.floor(total / step + 1e-9)) + 1) * step
    if total - grid[-1] > 1e-9:
        grid = np.append(grid, total)
    return np.stack([np.interp(grid, s, p[:, 0]), np.interp(grid, s, p[:, 1])], axis=-1)


def plan_distance_series(path, ped_pos, speed: float = NOMINAL_ROBOT_SPEED,
                         dt: float = PLAN_DT) -> np.ndarray:
    """Distance to the nearest standing pedestrian along a :func:`timed_path` (K,)."""
    timed = timed_path(path, speed, dt)
    peds = (np.zeros((0, 2)) if np.size(ped_pos) == 0
            else as_array("ped_pos", ped_pos, ndim=2, last_dim=2))
    return metrics.nearest_pedestrian_distance(timed, np.broadcast_to(peds, (len(timed),
                                                                             *peds.shape)))


#: Per-scene metrics of :func:`score_plans`.
SCORE_KEYS = ("closest_distance", "intimate_count", "personal_count", "intimate_duration",
              "personal_duration", "hall_intimate_count", "hall_personal_count",
              "hall_intimate_duration", "hall_personal_duration", "through_ped",
              "goal_error", "path_length")


def score_plans(means, suite, *, speed: float = NOMINAL_ROBOT_SPEED, dt: float = PLAN_DT,
                zones=metrics.THESIS_ZONES, hall_zones=metrics.HALL_ZONES
                ) -> dict[str, np.ndarray]:
    """Per-scene social metrics of plans among standing pedestrians (thesis Figure 3.9).

    Each plan is driven along its mean at ``speed`` and sampled every ``dt``
    (:func:`timed_path`); then, with :mod:`lfdbook.nav.metrics` on those samples,
    ``closest_distance`` (centre to centre), ``intimate_count`` / ``personal_count`` (entries
    into ``d < zones[0]`` / ``d < zones[1]``) and ``*_duration`` [s], the same with Hall's radii
    (``hall_*``), ``through_ped`` (1.0 when the closest distance is below
    :data:`THROUGH_PED_DISTANCE`, the summed radii), ``goal_error`` (end of the plan to the goal
    [m]) and ``path_length`` [m].

    Parameters
    ----------
    means
        (B, T, 2) plans in world coordinates, one per scene of ``suite``.
    suite
        A sequence of B :class:`lfdbook.nav.world.Scenario` (their pedestrians at ``ped_pos``
        are taken as standing).
    """
    means = as_array("means", means, ndim=3, last_dim=2)
    if not isinstance(suite, Sequence) or len(suite) != means.shape[0]:
        raise ValueError(f"suite must be a sequence of {means.shape[0]} scenarios (one per plan)")
    intimate, personal = metrics.check_zones(zones)
    h_intimate, h_personal = metrics.check_zones(hall_zones)
    out = {k: np.empty(means.shape[0]) for k in SCORE_KEYS}
    for i, (path, sc) in enumerate(zip(means, suite, strict=True)):
        timed = timed_path(path, speed, dt)
        peds = np.broadcast_to(sc.ped_pos, (len(timed), *np.shape(sc.ped_pos)))
        out["closest_distance"][i] = metrics.closest_distance(timed, peds)
        for prefix, (r_i, r_p) in (("", (intimate, personal)), ("hall_", (h_intimate,
                                                                             h_personal))):
            zi = metrics.zone_intrusions(timed, peds, r_i, dt)
            zp = metrics.zone_intrusions(timed, peds, r_p, dt)
            out[prefix + "intimate_count"][i] = zi.count
            out[prefix + "intimate_duration"][i] = zi.duration
            out[prefix + "personal_count"][i] = zp.count
            out[prefix + "personal_duration"][i] = zp.duration
        out["goal_error"][i] = float(np.linalg.norm(path[-1] - sc.goal))
        out["path_length"][i] = metrics.path_length(path)
    out["through_ped"] = (out["closest_distance"] < THROUGH_PED_DISTANCE).astype(float)
    return out


def _suite_arrays(suite):
    starts = np.stack([sc.start for sc in suite])
    goals = np.stack([sc.goal for sc in suite])
    return starts, goals, [np.asarray(sc.ped_pos, float) for sc in suite]


def figure_3_9(planners: Mapping[str, GlobalPlanner | np.ndarray], suite, *,
               compare: tuple[str, str] = ("CNP", "FFNN"), speed: float = NOMINAL_ROBOT_SPEED,
               dt: float = PLAN_DT, alpha: float = 0.05) -> dict:
    """Thesis Figure 3.9: closest distances and zone intrusions of global plans, with tests.

    Parameters
    ----------
    planners
        ``{method name: GlobalPlanner}`` (or a (B, T, 2) array of precomputed plans, e.g. the
        straight line).  Each plans every scene of ``suite`` in one batch.
    suite
        Scenes with standing pedestrians, e.g.
        ``lfdbook.nav.scenarios.book_suite("random_static_1000.json")``.
    compare
        The two methods to test against each other (``a``, ``b``); effect sizes are ``a - b``.
    speed, dt
        The time axis put on the plans (:func:`timed_path`).
    alpha
        Significance level of the claim (the thesis: a 0.95 confidence level).

    Returns
    -------
    dict
        ``"per_scene"``: ``{method: {metric: (B,) array}}`` (:func:`score_plans`);
        ``"plans"``: ``{method: (B, T, 2)}``;
        ``"summary"``: rows ``{"method", "metric", "mean", "std", "n", "total"}``;
        ``"tests"``: rows ``{"metric", "test", "statistic", "pvalue", "effect", "a", "b"}`` --
        Welch's t-test (effect: Hedges' g) on closest distance, per-scene counts and durations,
        and the two-proportion z-test (effect: difference of proportions) on the share of
        scenes with an intimate / personal intrusion and with a plan through a pedestrian;
        ``"claim"``: ``{"holds": bool, "parts": {...}}`` -- ``a`` keeps a larger closest distance
        and has fewer intimate and personal intrusions than ``b``, each at p < ``alpha``.
    """
    if not isinstance(planners, Mapping) or not planners:
        raise TypeError("planners must be a non-empty mapping {name: GlobalPlanner}")
    a_name, b_name = compare
    for name in compare:
        if name not in planners:
            raise ValueError(f"compare names {name!r}, which is not in planners "
                             f"{list(planners)}")
    starts, goals, peds = _suite_arrays(suite)
    plans, per_scene = {}, {}
    for name, planner in planners.items():
        if isinstance(planner, GlobalPlanner):
            means, _ = planner.plan_batch(starts, goals, peds)
        else:
            means = as_array(f"planners[{name!r}]", planner, ndim=3, last_dim=2)
        plans[name] = means
        per_scene[name] = score_plans(means, suite, speed=speed, dt=dt)
    n = len(suite)
    summary = []
    for name, scores in per_scene.items():
        for key, vals in scores.items():
            summary.append({"method": name, "metric": key, "mean": float(vals.mean()),
                            "std": float(vals.std(ddof=1)) if n > 1 else 0.0, "n": n,
                            "total": float(vals.sum())})
    a, b = per_scene[a_name], per_scene[b_name]
    tests = []
    for key in ("closest_distance", "intimate_count", "personal_count", "intimate_duration",
                "personal_duration"):
        t = stats.welch_t_test(a[key], b[key])
        tests.append({"metric": key, "test": "welch_t", "statistic": t.statistic,
                      "pvalue": t.pvalue, "effect": t.hedges_g, "a": t.mean_a, "b": t.mean_b})
    for key, vals in (("any_intimate", (a["intimate_count"] > 0, b["intimate_count"] > 0)),
                      ("any_personal", (a["personal_count"] > 0, b["personal_count"] > 0)),
                      ("through_ped", (a["through_ped"] > 0, b["through_ped"] > 0))):
        z = stats.two_proportion_z_test(int(vals[0].sum()), n, int(vals[1].sum()), n)
        tests.append({"metric": key, "test": "two_proportion_z", "statistic": z.z,
                      "pvalue": z.pvalue, "effect": z.difference, "a": z.p_a, "b": z.p_b})
    by = {(r["metric"], r["test"]): r for r in tests}
    parts = {
        "closest_distance_larger": (by["closest_distance", "welch_t"]["effect"] > 0
                                    and by["closest_distance", "welch_t"]["pvalue"] < alpha),
        "fewer_intimate": (by["any_intimate", "two_proportion_z"]["effect"] < 0
                           and by["any_intimate", "two_proportion_z"]["pvalue"] < alpha),
        "fewer_personal": (by["any_personal", "two_proportion_z"]["effect"] < 0
                           and by["any_personal", "two_proportion_z"]["pvalue"] < alpha),
    }
    return {"per_scene": per_scene, "plans": plans, "summary": summary, "tests": tests,
            "claim": {"holds": bool(all(parts.values())), "parts": parts,
                      "compare": (a_name, b_name), "alpha": alpha}, "n": n}


def demonstrator_plans(suite, n_steps: int = N_STEPS) -> np.ndarray:
    """(B, n_steps, 2) the paths the SFM demonstrator drives in each scene (reference).

    Each scene is run with :class:`lfdbook.nav.sfm.SFMController` in the default world (as the
    demonstrations were recorded) and the robot's path is resampled onto ``n_steps`` evenly
    spaced normalised times, the form of a plan, so :func:`score_plans` treats it like one.
    About 60 ms per scene.
    """
    from lfdbook.nav.demonstrations import resample_path
    from lfdbook.nav.sfm import ROBOT_SFM, SFMController
    from lfdbook.nav.world import SocialNavEnv, rollout

    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    env = SocialNavEnv()
    controller = SFMController.for_env(env, ROBOT_SFM)
    return np.stack([resample_path(rollout(env, controller, sc).robot, n_steps) for sc in suite])


def straight_line_plans(suite, n_steps: int = N_STEPS) -> np.ndarray:
    """(B, n_steps, 2) straight start-goal lines: the plan that ignores everybody (reference)."""
    starts, goals, _ = _suite_arrays(suite)
    s = np.linspace(0.0, 1.0, check_positive_int("n_steps", n_steps, minimum=2))
    return starts[:, None, :] + s[None, :, None] * (goals - starts)[:, None, :]
