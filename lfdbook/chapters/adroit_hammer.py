"""Thesis Section 5.3.2 (Figures 5.5, 5.6): ProMP, CNMP and PEMP hammering in Adroit Hammer.

Every model learns the expert's 26-D action trajectories (200 steps) with two task parameters,
the strike count and the nail height (:func:`lfdbook.sim.adroit.context_of`).  At test time each is
conditioned, as in the thesis, on the first action at ``t = 0`` together with the context of a
new episode (a fresh seed, hence a new board height, and a strike count from 3 to 6), and its
mean trajectory is executed open loop in the environment.  :func:`evaluate_models` measures
nail depth, success, strikes and grasp from the simulator (:func:`lfdbook.sim.adroit.rollout`).

The networks share everything but the phase input: CNMP gets ``t``, PEMP the 27-D positional
encoding of the step index (the author's 0.2 scale).  The contextual ProMP (one GMM over
context and ProMP weights, :class:`lfdbook.baselines.promp.ProMP` with ``contextual=True``)
picks its basis count on validation demonstrations.
"""

from __future__ import annotations

import time

import numpy as np

from lfdbook.baselines.base import sweep_sizes
from lfdbook.baselines.promp import ProMP
from lfdbook.chapters.common import make_periodic_model
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.results import ResultRow
from lfdbook.seeding import check_seed, seed_everything
from lfdbook.sim import adroit
from lfdbook.training import cosine_schedule, fit
from lfdbook.validation import check_positive_int

METHODS = ("ProMP", "CNMP", "PEMP")

#: Loss and training recipe (both networks alike, thesis sizes).  ``NLL_BETA = 1``: the
#: demonstrations hold most joints constant for long stretches, and with the plain NLL those
#: confident targets swamp the gradient so that neither network learns the swing (measured:
#: PEMP's swing-phase RMSE 0.45 with the plain NLL against 0.05 with beta = 1 after 3000
#: iterations; see :func:`lfdbook.models.cnp.beta_nll` and the notebook).
NLL_BETA = 1.0
RECIPE = {"batch_size": 32, "n_max": 5, "m_max": 100, "lr": 1e-3}

#: Frequency scale of PEMP's encoding per step.  The author's 0.2 suits 1200-step
#: trajectories with at most 5 cycles (the fastest rhythm is 8x slower than the fastest
#: encoding column); a 6-strike swing repeats every 18 steps, faster than 0.2's fastest
#: column (a period of 31 steps), so this chapter scales it up (see the notebook).
PE_FREQ_SCALE = 1.0
AUTHOR_PE_FREQ_SCALE = 0.2

#: What each profile runs.  ``n_per_count`` demonstrations per strike count (3-6) train;
#: ``n_val_per_count`` more choose the ProMP basis count; ``n_rollouts`` test episodes per
#: model and training seed.
ADROIT_PROFILES = {
    "smoke": {"n_per_count": 2, "n_val_per_count": 1, "n_iters": 40, "seeds": (0,),
              "n_rollouts": 4, "counts": (8,)},
    "quick": {"n_per_count": 10, "n_val_per_count": 2, "n_iters": 2000, "seeds": (0,),
              "n_rollouts": 50, "counts": (8, 15, 25)},
    "full": {"n_per_count": 20, "n_val_per_count": 2, "n_iters": 6000, "seeds": (0, 1, 2),
             "n_rollouts": 60, "counts": (8, 12, 15, 20, 25, 30)},
}

#: Environment seeds of the test episodes start here (the demonstrations use 1000-3999).
TEST_SEED_BASE = 50_000


def profile_settings(profile: str, seed: int = 0) -> dict:
    """A copy of :data:`ADROIT_PROFILES` for ``profile`` (ValueError for an unknown one), its
    training seeds shifted by the notebook's ``seed`` (:func:`lfdbook.seeding.shifted_seeds`)."""
    from lfdbook.profiles import get_profile
    from lfdbook.seeding import shifted_seeds

    cfg = dict(ADROIT_PROFILES[get_profile(profile).name])
    cfg["seeds"] = shifted_seeds(cfg["seeds"], seed)
    return cfg


def demonstrations_of(demo_set: adroit.DemoSet) -> Demonstrations:
    """The recorded actions as :class:`Demonstrations` with the 2-D context."""
    return Demonstrations(demo_set.actions, context=demo_set.context,
                          labels=demo_set.strikes_planned.astype(int))


def make_network(kind: str, pe_freq_scale: float = PE_FREQ_SCALE, nll_beta: float = NLL_BETA):
    """A CNMP (linear time) or a PEMP (encoded step index), 26 outputs, 2 task parameters."""
    return make_periodic_model(kind, "thesis", adroit.N_STEPS, d_y=adroit.N_ACTIONS, d_gamma=2,
                               freq_scale=pe_freq_scale, nll_beta=nll_beta)


def train_network(kind: str, train: Demonstrations, *, n_iters: int, seed: int = 0,
                  pe_freq_scale: float = PE_FREQ_SCALE, nll_beta: float = NLL_BETA,
                  progress: bool = False) -> dict:
    """Train one CNMP or PEMP on the hammering actions; returns model, history and time.

    Adam with :data:`RECIPE` and a cosine-decayed learning rate; ``nll_beta`` overrides
    :data:`NLL_BETA` (0 is the thesis' plain NLL).
    """
    n_iters = check_positive_int("n_iters", n_iters)
    seed_everything(check_seed(seed))
    model = make_network(kind, pe_freq_scale, nll_beta)
    start = time.perf_counter()
    history = fit(model, train, None, n_iters=n_iters, seed=seed, log_every=max(1, n_iters // 100),
                  lr_schedule=cosine_schedule(), progress=progress, **RECIPE)
    model.eval()
    return {"kind": kind, "seed": seed, "model": model, "history": history,
            "wall_s": time.perf_counter() - start, "n_iters": n_iters}


def swing_rmse(env, plans, episodes) -> np.ndarray:
    """RMSE per action dimension over the swing phase between ``plans`` and the expert's plans
    (unjittered) for the same episodes, ``(26,)``."""
    swing = adroit.ExpertParams().swing_start
    expert = np.stack([adroit.targets_to_actions(env, adroit.expert_targets(h, int(n)))
                       for h, n in zip(episodes["nail_height"], episodes["strikes"],
                                       strict=True)])
    err = np.asarray(plans)[:, swing:] - expert[:, swing:]
    return np.sqrt((err ** 2).mean(axis=(0, 1)))


def closure_rise_steps(plan, joint: int = 5) -> float:
    """Steps a plan takes to close a finger (10 % to 90 % of the way from its value before the
    closing to its value after it); the expert closes in one step."""
    p = adroit.ExpertParams()
    start = p.settle + p.lowering
    before, after = plan[start - 8, joint], plan[start + p.closing - 1, joint]
    if abs(after - before) < 1e-6:
        return float("inf")
    frac = (np.asarray(plan)[:, joint] - before) / (after - before)
    k = np.arange(len(frac))
    window = (k >= start - 8) & (k < start + p.closing)
    lo = k[window & (frac >= 0.1)]
    hi = k[window & (frac >= 0.9)]
    if not len(lo) or not len(hi):
        return float("inf")
    return float(hi[0] - lo[0] + 1)


def _start_observation(first_action: np.ndarray):
    return np.zeros(1), np.asarray(first_action, float)[None, :]


def network_plan(model, first_action, context) -> np.ndarray:
    """A trained network's mean actions ``(200, 26)``, given the first action and the context."""
    ot, oy = _start_observation(first_action)
    t = np.linspace(0.0, 1.0, adroit.N_STEPS)
    return model.predict(ot, oy, t, context=np.asarray(context, float)).mean


def promp_plan(promp: ProMP, first_action, context) -> np.ndarray:
    """The contextual ProMP's mean actions, conditioned on the context and the first action."""
    ot, oy = _start_observation(first_action)
    return promp.predict(ot, oy, np.linspace(0.0, 1.0, adroit.N_STEPS),
                         np.asarray(context, float))


def fit_promp(train: Demonstrations, val: Demonstrations, counts, seed: int = 0) -> dict:
    """Fit contextual ProMPs for each basis count; keep the best on ``val`` (action MSE)."""
    counts = [check_positive_int("counts", k) for k in counts]
    if not counts:
        raise ValueError("counts must name at least one basis count")
    n_comp = min(len(adroit.STRIKES), train.n_demos)

    def val_mse(p: ProMP) -> float:
        return float(np.mean([np.mean((promp_plan(p, y[0], c) - y) ** 2)
                              for y, c in zip(val.Y, val.context, strict=True)]))

    sweep = sweep_sizes(lambda k: ProMP(k, contextual=True, n_components=n_comp,
                                        random_state=seed), counts, train, val_mse)
    return {"model": sweep.model, "n_weights": sweep.best, "counts": counts,
            "val_mse": [float(v) for v in sweep.score]}


def test_episodes(n: int, seed: int = 0, env=None) -> dict:
    """``n`` test episodes: environment seeds, their nail heights, and strike counts 3-6."""
    n = check_positive_int("n", n)
    seed = check_seed(seed)
    env = env or adroit.make_env()
    seeds = TEST_SEED_BASE + 1000 * seed + np.arange(n)
    heights = np.array([adroit.nail_height_of(adroit.reset(env, int(s))) for s in seeds])
    strikes = np.resize(np.asarray(adroit.STRIKES), n)
    return {"seeds": seeds, "nail_height": heights, "strikes": strikes,
            "context": adroit.context_of(strikes, heights)}


def run_plans(env, plans, episodes) -> list[adroit.Rollout]:
    """Execute one action plan per test episode (plans are clipped to [-1, 1] by the env)."""
    return [adroit.rollout(env, np.clip(p, -1.0, 1.0), int(s))
            for p, s in zip(plans, episodes["seeds"], strict=True)]


def evaluate_models(models: dict, episodes: dict, first_action, env=None) -> dict:
    """Roll every model out on the test episodes: ``{name: [Rollout]}`` plus the expert's."""
    env = env or adroit.make_env()
    out = {}
    for name, planner in models.items():
        plans = [planner(first_action, c) for c in episodes["context"]]
        out[name] = run_plans(env, plans, episodes)
    out["expert"] = [adroit.expert_rollout(env, int(s), int(n))
                     for s, n in zip(episodes["seeds"], episodes["strikes"], strict=True)]
    return out


def summarise(rollouts: list[adroit.Rollout], planned_strikes) -> dict:
    """Per-episode arrays and their means for one model's rollouts."""
    depth = np.array([r.final_depth for r in rollouts])
    strikes = np.array([r.strikes for r in rollouts])
    planned = np.asarray(planned_strikes)
    return {"depth": depth, "max_depth": np.array([r.depth.max() for r in rollouts]),
            "success": np.array([r.success for r in rollouts], float),
            "strikes": strikes, "strike_error": np.abs(strikes - planned),
            "held": np.array([r.held for r in rollouts], float),
            "held_fraction": np.array([r.held_fraction for r in rollouts])}


def depth_test(a, b) -> dict:
    """Are depths ``a`` larger than ``b``?  Two one-sided tests over the rollouts.

    ``welch_p`` (Welch's t-test on the means) is the one the claims use: the mean depth is
    what "drives the nail deeper" means.  ``mannwhitney_p`` (ranks) is reported beside it, and
    shows why it cannot be the criterion here: when both drive the nail home, sub-millimetre
    differences in where it stops decide every rank.
    """
    from scipy import stats

    a, b = np.asarray(a, float), np.asarray(b, float)
    out = {"difference": float(a.mean() - b.mean()), "welch_p": 1.0, "mannwhitney_p": 1.0}
    if np.ptp(np.concatenate([a, b])) < 1e-12:
        return out  # identical constants: no evidence either way
    if a.std() + b.std() > 0:
        out["welch_p"] = float(stats.ttest_ind(a, b, equal_var=False,
                                               alternative="greater").pvalue)
    elif a[0] > b[0]:
        out["welch_p"] = 0.0
    out["mannwhitney_p"] = float(stats.mannwhitneyu(a, b, alternative="greater").pvalue)
    return out


METRICS = ("depth", "max_depth", "success", "strikes", "strike_error", "held", "held_fraction")


def table_rows(per_seed: list[dict], dataset: str = adroit.ENV_ID) -> list[ResultRow]:
    """Mean ± std over training seeds of each method's per-seed means (``per_seed``: one
    ``{method: summarise(...)}`` dict per training seed)."""
    rows = []
    for method in (*METHODS, "expert"):
        for metric in METRICS:
            vals = [float(np.mean(s[method][metric])) for s in per_seed if method in s]
            if vals:
                rows.append(ResultRow.over_seeds(method, dataset, f"nail_{metric}"
                                                 if metric in ("depth", "max_depth")
                                                 else metric, vals))
    return rows
