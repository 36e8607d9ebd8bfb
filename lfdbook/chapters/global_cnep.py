"""A CNEP as the navigation global planner, on demonstrations that pass on either side.

Thesis Section 6.2 leaves open how well the experts of Chapter 4 model navigation; here a
Conditional Neural Expert Process (:class:`lfdbook.models.cnep.CNEP`) takes the place of the global
CNP of Section 3.2.1, so that demonstrations which pass a pedestrian on different sides are
no longer averaged into a path through the pedestrian.  The SFM demonstrations of notebook
03a hardly test that: the demonstrator's side is almost a deterministic function of the scene
(it flips with the sign of the pedestrian's lateral offset).  This module

* records a **bimodal** demonstration set (:func:`bimodal_demonstrations`): the scenes are
  drawn exactly like the Figure 3.9 suite (:func:`lfdbook.nav.scenarios.random_static_suite`,
  standing pedestrians near the start-goal line), and a scripted demonstrator
  (:func:`detour_path`) passes every pedestrian in its way on a side drawn by a fair coin,
  independently of the scene, so the side is genuinely 50/50 given start, goal and pedestrians;
* trains the global CNP (thesis Table B.2; with the thesis recipe :func:`train_global_model`
  is :func:`lfdbook.nav.global_controller.train_cnp` step for step) and a global CNEP with the
  same encoder, experts of the query network's shape, and the same data, recipe, budget and
  seeds (:func:`train_global_model`, :func:`trained_planner`, cached on disk);
* plans with either (:class:`CNEPPlanner` wraps a CNEP the way
  :class:`~lfdbook.nav.global_controller.GlobalPlanner` wraps a CNP: same egocentric frame,
  same context, conditioned on the start and the goal, winner-take-all at planning time);
* scores the plans with the Figure 3.9 protocol (:func:`lfdbook.nav.global_controller.score_plans`)
  plus the side each plan passes on (:func:`passing_side`) and, on held-out bimodal scenes, the
  distance to the nearer of the two demonstrated modes (:func:`nearest_mode_error`), with paired
  tests (:func:`paired_tests`: Wilcoxon signed-rank, exact McNemar).

The scripted demonstrator
-------------------------
In the task's egocentric frame (start at the origin, goal on +x at ``L``) the path is
``y(x) = s * max_j b_j * bump_j(x)``: for every pedestrian ``j`` in the way, a raised-cosine
bump of half-width ``h_j = min(h, x_j, L - x_j)`` centred on the pedestrian's station ``x_j``
and of height ``b_j = s * y_j + c`` (so that the path passes ``c`` metres to side ``s`` of its
centre).  A pedestrian is "in the way" when the current path passes within ``c`` of it at its
station; the set grows until no pedestrian is (detouring round one can put the path in front of
another).  ``c`` (clearance, 1.1-1.4 m, lateral, outside the 1 m personal zone at the
pedestrian's station) and ``h`` (1.5-2.5 m) are drawn per demonstration; the side ``s = +1``
(left: the path passes on the pedestrian's +y side, the pedestrian on the robot's right) or
``-1`` (right) with probability 1/2.  The path is then resampled by arc length, i.e. the robot
drives it at constant speed, onto ``N_STEPS`` normalised times.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.evaluation.stats import mcnemar_exact, paired_wilcoxon
from lfdbook.models.cnep import CNEP
from lfdbook.nav import frames
from lfdbook.nav import global_controller as gc
from lfdbook.nav.demonstrations import global_context
from lfdbook.nav.learning import CACHE_DIR
from lfdbook.nav.world import Scenario, ScenarioConfig, random_scenario
from lfdbook.seeding import check_seed, seed_everything
from lfdbook.training import cached_model
from lfdbook.validation import as_array, check_positive_float, check_positive_int

__all__ = [
    "BIMODAL_CONFIG",
    "CLEARANCE_RANGE",
    "GLOBAL_CNEP_PROFILES",
    "HALF_WIDTH_RANGE",
    "METHODS",
    "RECIPES",
    "BimodalSet",
    "CNEPPlanner",
    "bimodal_demonstrations",
    "detour_path",
    "evaluate_plans",
    "mode_separation",
    "nearest_mode_error",
    "paired_tests",
    "passing_side",
    "plan_suite",
    "side_hint",
    "train_global_model",
    "trained_planner",
]

#: Scenes of the bimodal set: those of ``random_static_suite`` (1-5 standing pedestrians).
BIMODAL_CONFIG = ScenarioConfig(min_peds=1, max_peds=5, p_static=1.0)
#: Range of the demonstrator's clearance ``c`` [m] (centre of the pedestrian to the path).
CLEARANCE_RANGE = (1.1, 1.4)
#: Range of the half-width ``h`` [m] of a detour bump along the task.
HALF_WIDTH_RANGE = (1.5, 2.5)
#: Training recipes: the thesis' (1-10 random observations, NLL) and start+goal observations.
RECIPES = ("random", "endpoints")
#: Methods of :func:`trained_planner`: the global CNP and the CNEP with 2 or 4 experts.
METHODS = {"CNP": ("cnp", 0), "CNEP": ("cnep", 2), "CNEP-4": ("cnep", 4),
           "CNP-shared": ("cnp", 0)}
#: Methods that draw one set of observation times per batch (``shared_times``) under the
#: random recipe: the CNEPs (the sampler that makes their gate split a batch) and the control
#: CNP "CNP-shared", which separates the effect of the sampler from that of the experts.
SHARED_TIMES_METHODS = ("CNEP", "CNEP-4", "CNP-shared")

#: Budgets per run profile; the CNP and CNEP of a profile get the same data and iterations.
#: ``seeds`` train the main pair, ``k4_seeds`` the 4-expert CNEP, ``endpoint_seeds`` the pair
#: of the start+goal recipe.
#: ``demo_seed`` / ``heldout_seed`` are the scene streams of the training and held-out sets
#: (the Figure 3.9 suite is stream 0 of ``random_static_suite``).
GLOBAL_CNEP_PROFILES: dict[str, dict] = {
    "smoke": {"n_demos": 120, "iters": 40, "seeds": (0,), "n_heldout": 40, "n_eval": 40,
              "k4_seeds": (0,), "endpoint_seeds": (0,)},
    "quick": {"n_demos": 1500, "iters": 1500, "seeds": (0,), "n_heldout": 300, "n_eval": 1000,
              "k4_seeds": (), "endpoint_seeds": (0,)},
    "full": {"n_demos": 1500, "iters": 3000, "seeds": (0, 1, 2), "n_heldout": 500,
             "n_eval": 1000, "k4_seeds": (0, 1, 2), "endpoint_seeds": (0, 1, 2)},
}
for _p in GLOBAL_CNEP_PROFILES.values():
    _p.update(demo_seed=101, heldout_seed=202, lr=1e-3, batch=32)


# ---------------------------------------------------------------------------------------------
# the bimodal demonstrations
# ---------------------------------------------------------------------------------------------

def _rotation(start, goal) -> np.ndarray:
    """The task's rotation as the planners compute it (the batch form of
    :func:`lfdbook.nav.frames.rotation`, whose norm is ``numpy.hypot``)."""
    return frames.rotation(start[None], goal[None])[0]


def _check_side(side) -> int:
    if isinstance(side, bool) or side not in (-1, 1):
        raise ValueError(f"side must be +1 (left) or -1 (right), got {side!r}")
    return int(side)


def detour_path(start, goal, ped_pos, side: int, *, clearance: float = 1.15,
                half_width: float = 2.0, n_steps: int = gc.N_STEPS) -> np.ndarray:
    """The scripted demonstrator's path (see the module docstring), in world coordinates.

    Parameters
    ----------
    start, goal
        (2,) world coordinates, distinct.
    ped_pos
        (P, 2) standing pedestrians (P may be 0: the straight line).
    side
        ``+1``: pass every pedestrian in the way on its left (+y of the egocentric frame, the
        pedestrian on the robot's right); ``-1``: on its right.
    clearance, half_width
        ``c`` and ``h`` [m] of the module docstring.
    n_steps
        Samples of the returned path, evenly spaced in arc length (constant speed).

    Returns
    -------
    numpy.ndarray
        (n_steps, 2), from ``start`` to ``goal``.
    """
    start = as_array("start", start, ndim=1, last_dim=2)
    goal = as_array("goal", goal, ndim=1, last_dim=2)
    peds = (np.zeros((0, 2)) if np.size(ped_pos) == 0
            else as_array("ped_pos", ped_pos, ndim=2, last_dim=2))
    s = _check_side(side)
    c = check_positive_float("clearance", clearance)
    h = check_positive_float("half_width", half_width)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    rot = _rotation(start, goal)
    length = float(np.linalg.norm(goal - start))
    local = frames.to_frame(peds, start, rot)  # (P, 2) egocentric
    x = np.linspace(0.0, length, 600)
    inside = (local[:, 0] > 0.0) & (local[:, 0] < length)
    hw = np.minimum(h, np.minimum(local[:, 0], length - local[:, 0])).clip(min=1e-6)
    u = (x[None, :] - local[:, :1]) / hw[:, None]  # (P, X)
    bumps = np.where(np.abs(u) < 1.0, 0.5 * (1.0 + np.cos(np.pi * u)), 0.0)
    height = s * local[:, 1] + c  # (P,) lateral displacement that clears pedestrian j by c
    active = np.zeros(len(local), bool)
    y = np.zeros_like(x)
    for _ in range(len(local) + 1):  # the set of pedestrians in the way only grows
        at_ped = np.interp(local[:, 0], x, y)
        new = inside & ~active & (np.abs(at_ped - local[:, 1]) < c)
        if not new.any():
            break
        active |= new
        y = s * np.max(np.where(active[:, None], height[:, None] * bumps, 0.0), axis=0,
                       initial=0.0)
    pts = np.stack([x, y], axis=-1)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    grid = np.linspace(0.0, arc[-1], n_steps)
    pts = np.stack([np.interp(grid, arc, pts[:, 0]), np.interp(grid, arc, pts[:, 1])], -1)
    return frames.from_frame(pts, start, rot)


@dataclass
class BimodalSet:
    """Scenes demonstrated on a random side (:func:`bimodal_demonstrations`).

    Attributes
    ----------
    scenes
        n :class:`~lfdbook.nav.world.Scenario` (standing pedestrians).
    side
        (n,) the demonstrated side, +1 (left) or -1 (right).
    modes
        (n, 2, n_steps, 2) world paths of both sides with the same clearance and width:
        ``modes[:, 0]`` right (-1), ``modes[:, 1]`` left (+1).
    demos
        The training set of the demonstrated sides in the egocentric frame, the layout of
        :func:`lfdbook.nav.global_controller.global_training_set` (Y (n, n_steps, 2),
        context (n, 4 + 3 k_peds)).
    """

    scenes: list[Scenario]
    side: np.ndarray
    modes: np.ndarray
    demos: Demonstrations

    def __len__(self) -> int:
        return len(self.scenes)

    @property
    def paths(self) -> np.ndarray:
        """(n, n_steps, 2) the demonstrated world paths."""
        return self.modes[np.arange(len(self)), (self.side > 0).astype(int)]


def bimodal_demonstrations(n: int = 1500, seed: int = 0, *, n_steps: int = gc.N_STEPS,
                           k_peds: int = gc.K_PEDS, p_left: float = 0.5) -> BimodalSet:
    """``n`` scenes of :data:`BIMODAL_CONFIG`, each demonstrated on a coin-flip side.

    The scenes come from ``random_scenario(rng, BIMODAL_CONFIG)`` of stream ``seed`` (the
    generator of the Figure 3.9 suite); per scene the side (+1 with probability ``p_left``),
    the clearance (uniform in :data:`CLEARANCE_RANGE`) and the bump half-width (uniform in
    :data:`HALF_WIDTH_RANGE`) come from a second stream of the same seed, so the side does not
    depend on the scene.  Same seed, same set.
    """
    n = check_positive_int("n", n)
    seed = check_seed(seed)
    n_steps = check_positive_int("n_steps", n_steps, minimum=2)
    k_peds = check_positive_int("k_peds", k_peds)
    if isinstance(p_left, bool) or not isinstance(p_left, int | float) or not 0 <= p_left <= 1:
        raise ValueError(f"p_left must be a probability in [0, 1], got {p_left!r}")
    scene_rng = np.random.default_rng([seed, 0])
    demo_rng = np.random.default_rng([seed, 1])
    scenes = [random_scenario(scene_rng, BIMODAL_CONFIG) for _ in range(n)]
    side = np.where(demo_rng.random(n) < p_left, 1, -1)
    c = demo_rng.uniform(*CLEARANCE_RANGE, size=n)
    h = demo_rng.uniform(*HALF_WIDTH_RANGE, size=n)
    modes = np.stack([np.stack([detour_path(sc.start, sc.goal, sc.ped_pos, s, clearance=ci,
                                            half_width=hi, n_steps=n_steps) for s in (-1, 1)])
                      for sc, ci, hi in zip(scenes, c, h, strict=True)])
    shown = modes[np.arange(n), (side > 0).astype(int)]
    starts = np.stack([sc.start for sc in scenes])
    goals = np.stack([sc.goal for sc in scenes])
    Y = frames.to_frame(shown, starts, frames.rotation(starts, goals))
    ctx = np.stack([global_context(sc.start, sc.goal, sc.ped_pos, k_peds=k_peds,
                                   frame="egocentric") for sc in scenes])
    return BimodalSet(scenes, side, modes, Demonstrations(Y, np.linspace(0, 1, n_steps), ctx))


# ---------------------------------------------------------------------------------------------
# metrics
# ---------------------------------------------------------------------------------------------

def _suite(suite) -> list[Scenario]:
    if not isinstance(suite, Sequence) or not suite:
        raise TypeError("suite must be a non-empty sequence of Scenario")
    for sc in suite:
        if not isinstance(sc, Scenario):
            raise TypeError(f"suite must hold Scenario objects, got {type(sc).__name__}")
    return list(suite)


def passing_side(paths, suite) -> tuple[np.ndarray, np.ndarray]:
    """Which side each path passes the pedestrian nearest to its start-goal segment.

    In the task's egocentric frame, the point of the path nearest to that pedestrian is
    compared with the pedestrian: ``side`` is +1 when it lies at larger y (the path passes on
    the pedestrian's left, the pedestrian on the robot's right), -1 otherwise, and 0 for a
    scene without pedestrians; ``gap`` is the signed lateral difference [m] (y of the path
    point minus y of the pedestrian).

    Parameters
    ----------
    paths
        (B, T, 2) world paths, one per scene.
    suite
        B scenes.
    """
    paths = as_array("paths", paths, ndim=3, last_dim=2)
    suite = _suite(suite)
    if len(suite) != paths.shape[0]:
        raise ValueError(f"suite must hold {paths.shape[0]} scenes (one per path), got "
                         f"{len(suite)}")
    side = np.zeros(len(suite), int)
    gap = np.zeros(len(suite))
    for i, (p, sc) in enumerate(zip(paths, suite, strict=True)):
        if len(sc.ped_pos) == 0:
            continue
        ctx = global_context(sc.start, sc.goal, sc.ped_pos, k_peds=1, frame="egocentric")
        ped = ctx[4:6]  # the first slot: nearest to the segment
        local = frames.to_frame(p, sc.start, _rotation(sc.start, sc.goal))
        k = int(np.argmin(np.linalg.norm(local - ped, axis=1)))
        gap[i] = local[k, 1] - ped[1]
        side[i] = 1 if gap[i] > 0 else -1
    return side, gap


def nearest_mode_error(plans, modes) -> np.ndarray:
    """Mean distance [m] between each plan and the nearer of its scene's demonstrated modes.

    ``plans`` (B, T, 2), ``modes`` (B, M, T, 2): per scene, the point-wise distance averaged
    over time to each of the M modes, then the smallest.  A plan that follows one of the two
    sides scores near 0; the average of both sides scores about half their separation.
    """
    plans = as_array("plans", plans, ndim=3, last_dim=2)
    modes = as_array("modes", modes, ndim=4, last_dim=2)
    if modes.shape[0] != plans.shape[0] or modes.shape[2] != plans.shape[1]:
        raise ValueError(f"modes must have shape ({plans.shape[0]}, M, {plans.shape[1]}, 2) "
                         f"for plans {plans.shape}, got {modes.shape}")
    return np.linalg.norm(modes - plans[:, None], axis=-1).mean(axis=-1).min(axis=1)


def evaluate_plans(plans, suite, modes=None) -> dict[str, np.ndarray]:
    """:func:`lfdbook.nav.global_controller.score_plans` plus ``side``, ``gap`` and, when the
    demonstrated ``modes`` (B, M, T, 2) are given, ``nearest_mode_error``."""
    suite = _suite(suite)
    out = gc.score_plans(plans, suite)
    out["side"], out["gap"] = passing_side(plans, suite)
    if modes is not None:
        out["nearest_mode_error"] = nearest_mode_error(plans, modes)
    return out


def paired_tests(a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray]) -> dict[str, dict]:
    """Paired tests of method ``a`` against ``b`` on the same scenes.

    * ``closest_distance`` (and ``nearest_mode_error`` when both have it): the Wilcoxon
      signed-rank test (two-sided, ``scipy.stats.wilcoxon``); effect: mean of ``a - b``;
    * ``through_ped``: the exact McNemar test on the discordant scenes (a two-sided binomial
      test of ``n_ab`` successes in ``n_ab + n_ba``,
      :func:`lfdbook.evaluation.stats.mcnemar_exact`); effect: difference of the rates.

    Returns ``{metric: {"test", "statistic", "pvalue", "effect", "a", "b"}}``.
    """
    if not isinstance(a, Mapping) or not isinstance(b, Mapping):
        raise TypeError("a and b must be per-scene score mappings (evaluate_plans)")
    out = {}
    for key in ("closest_distance", "nearest_mode_error"):
        if key not in a or key not in b:
            continue
        xa, xb = np.asarray(a[key], float), np.asarray(b[key], float)
        if xa.shape != xb.shape:
            raise ValueError(f"{key}: a and b score different numbers of scenes")
        w = paired_wilcoxon(xa, xb)
        out[key] = {"test": "wilcoxon", "statistic": w.statistic, "pvalue": w.pvalue,
                    "effect": float((xa - xb).mean()), "a": float(xa.mean()),
                    "b": float(xb.mean())}
    ta, tb = np.asarray(a["through_ped"]) > 0, np.asarray(b["through_ped"]) > 0
    if ta.shape != tb.shape:
        raise ValueError("through_ped: a and b score different numbers of scenes")
    mc = mcnemar_exact(ta, tb)  # two-sided
    n_ab, n_ba = mc.a_only, mc.b_only
    out["through_ped"] = {"test": "mcnemar_exact", "statistic": float(min(n_ab, n_ba)),
                          "pvalue": mc.pvalue, "effect": float(ta.mean() - tb.mean()),
                          "a": float(ta.mean()), "b": float(tb.mean()),
                          "discordant": (n_ab, n_ba)}
    return out


# ---------------------------------------------------------------------------------------------
# training and planning
# ---------------------------------------------------------------------------------------------

def _build(kind: str, n_experts: int, d_gamma: int, sizes: dict):
    from lfdbook.models.cnp import CNMP

    if kind == "cnp":
        return CNMP(d_y=2, d_gamma=d_gamma, **sizes)
    return CNEP(d_y=2, d_gamma=d_gamma, n_experts=n_experts, **sizes)


def _endpoint_batches(demos: Demonstrations, batch_size: int, m: int, gen: torch.Generator):
    """Batches conditioned on exactly the start and the goal, ``m`` random inner targets."""
    from lfdbook.models.cnp import Batch

    y = torch.tensor(demos.Y, dtype=torch.float32)
    t = torch.tensor(demos.t, dtype=torch.float32)
    ctx = torch.tensor(demos.context, dtype=torch.float32)
    n_demos, n_steps = y.shape[:2]
    obs = torch.tensor([0, n_steps - 1]).expand(batch_size, 2)
    while True:
        traj = torch.randint(n_demos, (batch_size,), generator=gen)
        qry = torch.randint(1, n_steps - 1, (batch_size, m), generator=gen)
        rows, g = traj[:, None], ctx[traj][:, None]
        yield Batch(obs_t=t[obs].unsqueeze(-1), obs_y=y[rows, obs],
                    obs_mask=torch.ones(batch_size, 2, dtype=torch.bool),
                    query_t=t[qry].unsqueeze(-1), query_y=y[rows, qry],
                    query_mask=torch.ones(batch_size, m, dtype=torch.bool),
                    obs_gamma=g.expand(-1, 2, -1), query_gamma=g.expand(-1, m, -1), traj=traj)


def train_global_model(demos: Demonstrations, *, kind: str, n_experts: int = 2,
                       recipe: str = "random", n_iters: int, seed: int = 0, lr: float = 1e-3,
                       batch_size: int = 32, n_max: int = gc.CNP_N_MAX,
                       shared_times: bool | None = None, encoder_widths=gc.CNP_ENCODER,
                       latent_dim: int = gc.CNP_LATENT, decoder_widths=gc.CNP_QUERY):
    """Train the global CNP or CNEP on ``demos`` with one of two conditioning recipes.

    Parameters
    ----------
    demos
        A :class:`lfdbook.data.demonstrations.Demonstrations` with a context (``BimodalSet.demos``
        or
        :func:`lfdbook.nav.global_controller.global_training_set`).
    kind
        ``"cnp"``: the CNMP of thesis Table B.2 (encoder and query networks 256-256-256,
        latent 256); ``"cnep"``: a :class:`lfdbook.models.cnep.CNEP` with the same encoder and
        latent and ``n_experts`` experts of the query network's shape, a linear gate, and the loss
        of Eq. 4.2 with the author's coefficients.
    recipe
        ``"random"`` (the thesis' recipe, :func:`lfdbook.training.fit`: 1 to ``n_max`` random
        observations and targets per sample, the model's own NLL loss) or ``"endpoints"``
        (every sample conditioned on the start and the goal, ``n_max`` random inner targets,
        the same loss) -- the conditioning the planner uses.
    shared_times
        With ``recipe="random"``: one set of observation and target times per batch
        (:func:`lfdbook.training.fit`).  Default as everywhere in the book
        (:func:`lfdbook.chapters.cnp_from_scratch.run_bimodal`): True for the CNEP, whose gate needs
        it to route by the observed values, False for the CNP (its better setting).
    encoder_widths, latent_dim, decoder_widths
        The network sizes (default Table B.2's; smaller ones for tests).
    n_iters, seed, lr, batch_size
        Adam at ``lr`` with the half-cosine decay to 5 %
        (:func:`lfdbook.training.cosine_schedule`), as :func:`~lfdbook.nav.global_controller.
        train_cnp`; ``seed`` sets the initial weights and the batches.
    """
    from lfdbook.training import cosine_schedule, fit

    if not isinstance(demos, Demonstrations) or demos.context is None:
        raise TypeError("demos must be a Demonstrations with a context (BimodalSet.demos)")
    if kind not in ("cnp", "cnep"):
        raise ValueError(f"kind must be 'cnp' or 'cnep', got {kind!r}")
    if recipe not in RECIPES:
        raise ValueError(f"recipe must be one of {RECIPES}, got {recipe!r}")
    n_experts = check_positive_int("n_experts", n_experts)
    n_iters = check_positive_int("n_iters", n_iters)
    lr = check_positive_float("lr", lr)
    batch_size = check_positive_int("batch_size", batch_size)
    n_max = check_positive_int("n_max", n_max)
    seed = check_seed(seed)
    if shared_times is None:
        shared_times = kind == "cnep"
    if not isinstance(shared_times, bool):
        raise TypeError(f"shared_times must be a bool or None, got {shared_times!r}")
    seed_everything(seed)
    model = _build(kind, n_experts, demos.d_gamma,
                   {"encoder_widths": encoder_widths, "latent_dim": latent_dim,
                    "decoder_widths": decoder_widths})
    if recipe == "random":
        fit(model, demos, n_iters=n_iters, batch_size=batch_size, n_max=n_max, m_max=n_max,
            lr=lr, seed=seed, lr_schedule=cosine_schedule(), shared_times=shared_times,
            progress=False)
        return model.eval()
    schedule = cosine_schedule()
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    batches = _endpoint_batches(demos, batch_size, n_max, torch.Generator().manual_seed(seed))
    model.train()
    for i in range(n_iters):
        for group in opt.param_groups:
            group["lr"] = lr * schedule(i, n_iters)
        loss = model.loss(next(batches))[0]
        if not torch.isfinite(loss):
            raise FloatingPointError(f"the loss became {float(loss)} at iteration {i}")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return model.eval()


def _predict(model, frame: gc.PlanningFrame, t, starts, goals, ped_pos, hint=None):
    """Every expert's mean (B, K, T, 2) in world coordinates and the gate (B, K); K = 1 and
    a gate of ones for a CNP.  Observations: the start (t = 0), the goal (t = 1) and, with
    ``hint = (hint_t (B,), hint_xy (B, 2))``, one more world point at time ``hint_t``;
    ``frame`` (the planner) checks the tasks, builds the contexts and maps the frames."""
    starts, goals, rot, ctx = frame.inputs(starts, goals, ped_pos)
    b = starts.shape[0]
    pts, obs_t = np.stack([starts, goals], axis=1), np.tile([0.0, 1.0], (b, 1))
    if hint is not None:
        hint_t = as_array("hint_t", hint[0], ndim=1)
        hint_xy = as_array("hint_xy", hint[1], ndim=2, last_dim=2)
        if hint_t.shape[0] != b or hint_xy.shape[0] != b:
            raise ValueError(f"hint must give one time and one point per task ({b})")
        if np.any((hint_t < 0) | (hint_t > 1)):
            raise ValueError("hint times must lie in [0, 1]")
        pts = np.concatenate([pts, hint_xy[:, None]], axis=1)
        obs_t = np.concatenate([obs_t, hint_t[:, None]], axis=1)
    obs_y = frame.to_frame(pts, starts, rot)
    query_t = np.tile(t, (b, 1))
    if isinstance(model, CNEP):
        pred = model.predict_experts(obs_t, obs_y, query_t, context=ctx)
        mean, gate = pred.mean, pred.gate
    else:
        mean = model.predict(obs_t, obs_y, query_t, context=ctx).mean[:, None]
        gate = np.ones((b, 1))
    k = mean.shape[1]
    mean = mean.reshape(b * k, len(t), 2)
    rep = np.repeat(np.arange(b), k)
    return frame.from_frame(mean, starts[rep], rot[rep]).reshape(b, k, len(t), 2), gate


class CNEPPlanner(gc.PlanningFrame):
    """A trained global CNEP that plans in world coordinates, as ``GlobalPlanner`` a CNP.

    The scene becomes the context of :func:`lfdbook.nav.demonstrations.global_context` in the
    egocentric frame (the input checks, context and frame maps are
    :class:`lfdbook.nav.global_controller.PlanningFrame`'s); the CNEP is conditioned on the
    start (t = 0) and the goal (t = 1) and queried on ``n_steps`` times.  :meth:`plan_batch`
    returns the winner-take-all plan (the expert of largest gate probability answers alone);
    :meth:`experts` every expert's plan and the gate.
    """

    def __init__(self, model, *, k_peds: int = gc.K_PEDS, n_steps: int = gc.N_STEPS,
                 name: str = "CNEP"):
        if not isinstance(model, CNEP):
            raise TypeError(f"model must be a lfdbook.models.cnep.CNEP, got {type(model).__name__}")
        self.model = model.eval()
        super().__init__(frame=gc.FRAME, k_peds=k_peds)
        self.n_steps = check_positive_int("n_steps", n_steps, minimum=2)
        if model.d_gamma != 4 + 3 * self.k_peds:
            raise ValueError(f"model takes {model.d_gamma} context values, but k_peds="
                             f"{self.k_peds} gives {4 + 3 * self.k_peds}")
        if not isinstance(name, str) or not name:
            raise ValueError(f"name must be a non-empty string, got {name!r}")
        self.name = name
        self.t = np.linspace(0.0, 1.0, self.n_steps)

    def __repr__(self) -> str:
        return (f"CNEPPlanner({self.name!r}, n_experts={self.model.n_experts}, "
                f"k_peds={self.k_peds}, n_steps={self.n_steps})")

    def experts(self, starts, goals, ped_pos, hint=None) -> tuple[np.ndarray, np.ndarray]:
        """Every expert's plan (B, K, n_steps, 2) in world coordinates and the gate (B, K).

        ``starts``, ``goals`` (B, 2); ``ped_pos`` a list of B (P_i, 2) arrays; ``hint``
        optionally ``(times (B,), world points (B, 2))``, one more observation per task.
        """
        return _predict(self.model, self, self.t, starts, goals, ped_pos, hint)

    def plan_batch(self, starts, goals, ped_pos, hint=None) -> tuple[np.ndarray, np.ndarray]:
        """Winner-take-all plans (B, n_steps, 2) and the chosen expert (B,)."""
        means, gate = self.experts(starts, goals, ped_pos, hint)
        chosen = gate.argmax(axis=1)
        return means[np.arange(len(chosen)), chosen], chosen


def side_hint(suite, side, *, clearance: float = 1.25, half_width: float = 2.0, modes=None
              ) -> tuple[np.ndarray, np.ndarray]:
    """One extra observation per scene that tells a planner which side to pass on.

    The point of a side-``side[i]`` detour (:func:`detour_path` with ``clearance`` and
    ``half_width``, or the given demonstrated ``modes`` (B, 2, T, 2)) nearest to the scene's key
    pedestrian (the one nearest to the start-goal segment), with its normalised time.  Scenes
    without pedestrians get the start at t = 0.  Returns ``(times (B,), points (B, 2))``.
    """
    suite = _suite(suite)
    side = np.asarray(side)
    if side.shape != (len(suite),) or not np.all(np.isin(side, (-1, 1))):
        raise ValueError(f"side must be ({len(suite)},) values in {{-1, +1}}")
    if modes is not None:
        modes = as_array("modes", modes, ndim=4, last_dim=2)
        if modes.shape[:2] != (len(suite), 2):
            raise ValueError(f"modes must have shape ({len(suite)}, 2, T, 2), got {modes.shape}")
    times, points = np.zeros(len(suite)), np.zeros((len(suite), 2))
    for i, sc in enumerate(suite):
        if len(sc.ped_pos) == 0:
            points[i] = sc.start
            continue
        path = (modes[i, int(side[i] > 0)] if modes is not None
                else detour_path(sc.start, sc.goal, sc.ped_pos, int(side[i]),
                                 clearance=clearance, half_width=half_width))
        ctx = global_context(sc.start, sc.goal, sc.ped_pos, k_peds=1, frame="egocentric")
        ped = frames.from_frame(ctx[4:6], sc.start, _rotation(sc.start, sc.goal))
        k = int(np.argmin(np.linalg.norm(path - ped, axis=1)))
        times[i], points[i] = k / (len(path) - 1), path[k]
    return times, points


def plan_suite(planner, suite, hint=None) -> dict[str, np.ndarray]:
    """Plans of ``planner`` (a CNP ``GlobalPlanner`` or a :class:`CNEPPlanner`) for ``suite``.

    Conditioned on the start and the goal, plus the extra observation ``hint``
    (:func:`side_hint`) when given.  Returns ``{"plans": (B, T, 2)}`` plus, for a CNEP,
    ``"expert"`` (B,) (the winner-take-all choice), ``"experts"`` (B, K, T, 2) and ``"gate"``
    (B, K).
    """
    suite = _suite(suite)
    starts = np.stack([sc.start for sc in suite])
    goals = np.stack([sc.goal for sc in suite])
    peds = [np.asarray(sc.ped_pos, float) for sc in suite]
    if isinstance(planner, CNEPPlanner):
        means, gate = planner.experts(starts, goals, peds, hint)
        chosen = gate.argmax(axis=1)
        return {"plans": means[np.arange(len(suite)), chosen], "expert": chosen,
                "experts": means, "gate": gate}
    if isinstance(planner, gc.GlobalPlanner) and planner.kind == "cnp":
        if hint is None:
            return {"plans": planner.plan_batch(starts, goals, peds)[0]}
        means, _ = _predict(planner.model, planner, planner.t, starts, goals, peds, hint)
        return {"plans": means[:, 0]}
    raise TypeError(f"planner must be a CNP GlobalPlanner or a CNEPPlanner, got {planner!r}")


@functools.lru_cache(maxsize=32)
def _bimodal(n: int, seed: int) -> BimodalSet:
    return bimodal_demonstrations(n, seed)


def trained_planner(method: str, profile: str, seed: int = 0, *, recipe: str = "random",
                    n_iters: int | None = None):
    """The planner of ``method`` (a key of :data:`METHODS`) for run profile ``profile``.

    Trained by :func:`train_global_model` on ``bimodal_demonstrations(n_demos, demo_seed)`` of
    :data:`GLOBAL_CNEP_PROFILES` with ``recipe``, training seed ``seed`` and the profile's
    iterations (or ``n_iters``, for a study of the training length); the checkpoint is
    kept under ``build/cache/nav`` (:func:`lfdbook.training.cached_model`), so a second
    call in any process loads it.  Returns a ``GlobalPlanner`` for the CNP, a
    :class:`CNEPPlanner` for a CNEP.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {tuple(METHODS)}, got {method!r}")
    if profile not in GLOBAL_CNEP_PROFILES:
        raise ValueError(f"profile must be one of {tuple(GLOBAL_CNEP_PROFILES)}, got "
                         f"{profile!r}")
    if recipe not in RECIPES:
        raise ValueError(f"recipe must be one of {RECIPES}, got {recipe!r}")
    seed = check_seed(seed)
    cfg = dict(GLOBAL_CNEP_PROFILES[profile])
    if n_iters is not None:
        cfg["iters"] = check_positive_int("n_iters", n_iters)
    kind, k = METHODS[method]
    shared = method in SHARED_TIMES_METHODS and recipe == "random"
    spec = {"kind": kind, "n_experts": k, "recipe": recipe, "n_demos": cfg["n_demos"],
            "demo_seed": cfg["demo_seed"], "demonstrator": "detour-v1",
            "clearance": list(CLEARANCE_RANGE), "half_width": list(HALF_WIDTH_RANGE),
            "n_steps": gc.N_STEPS, "k_peds": gc.K_PEDS, "n_iters": cfg["iters"],
            "lr": cfg["lr"], "batch": cfg["batch"], "seed": seed,
            "encoder": list(gc.CNP_ENCODER), "query": list(gc.CNP_QUERY),
            "latent": gc.CNP_LATENT, "n_max": gc.CNP_N_MAX,
            "shared_times": shared}

    def train():
        demos = _bimodal(cfg["n_demos"], cfg["demo_seed"]).demos
        return train_global_model(demos, kind=kind, n_experts=max(k, 1), recipe=recipe,
                                  n_iters=cfg["iters"], seed=seed, lr=cfg["lr"],
                                  batch_size=cfg["batch"],
                                  shared_times=shared if recipe == "random" else None)

    suffix = "-shared" if method == "CNP-shared" else ""
    model = cached_model(f"bimodal-{kind}{k or ''}-{recipe}{suffix}", spec, train,
                         cache_dir=CACHE_DIR)
    if kind == "cnp":
        return gc.GlobalPlanner(model, "cnp", name=method)
    return CNEPPlanner(model, name=method)


def mode_separation(modes) -> np.ndarray:
    """Mean distance [m] between the two demonstrated modes of each scene (B, 2, T, 2) -> (B,)."""
    modes = as_array("modes", modes, ndim=4, last_dim=2)
    if modes.shape[1] != 2:
        raise ValueError(f"modes must hold 2 modes per scene, got shape {modes.shape}")
    return np.linalg.norm(modes[:, 0] - modes[:, 1], axis=-1).mean(axis=-1)
