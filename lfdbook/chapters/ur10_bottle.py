"""Chapter 5c experiments: CNMP and PEMP on simulated UR10 bottle opening (thesis 5.3.3).

* :func:`ur10_dataset` records the seeded demonstrations of :func:`lfdbook.sim.ur10.demonstrate`
  (``c`` in 3..6 twist cycles, context ``g = c / 6``) and splits them into a fixed training
  and held-out set (one held-out demonstration per cycle count);
* :func:`train_ur10` trains one CNMP or PEMP on the normalised training set, :func:`train_grid`
  several over seeds, and :func:`over_seeds` tests PEMP against CNMP over them (the training,
  prediction and test code is shared with Chapter 5d in :mod:`lfdbook.chapters.common`);
* :func:`heldout_predictions` conditions a model on the start point of each held-out
  demonstration plus its context and predicts the whole ``(n_steps, 7)`` trajectory;
* :func:`heldout_wrist3_mse` is the held-out error on wrist 3 (definition in its docstring);
* :func:`execute_predictions` runs the predicted targets on the simulated robot and measures
  the cap turn as a fraction of the held-out demonstration's;
* :func:`figure_5_8` and :func:`figure_5_9` draw the thesis figures.

The two networks get identical sizes, loss, learning rate, sampler, seed and number of
iterations; only the phase input differs (``t`` for CNMP, the 27-dimensional step-index
encoding of Eq. 5.1 with the author's scale 0.2 for PEMP).  Both model all seven columns and
train on the beta-NLL (beta = 1, Seitzer et al. 2022) instead of the thesis' Gaussian NLL,
because five of the columns are exactly constant (:data:`NLL_BETA`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from lfdbook.chapters.common import (
    UR10_NLL_BETA,
    UR10_RECIPE,  # noqa: F401  (re-exported: the recipe of this chapter)
    compare_over_seeds,
    make_periodic_model,
    start_predictions,
    train_periodic,
    train_periodic_grid,
)
from lfdbook.data.demonstrations import Demonstrations, Normaliser
from lfdbook.seeding import check_seed
from lfdbook.sim import ur10
from lfdbook.validation import check_positive_int

#: The data set's name in :mod:`lfdbook.book.targets` and ``results/``.
DATASET = "ur10_bottle_opening"
#: Largest cycle count; the context is ``g = c / MAX_CYCLES``.
MAX_CYCLES = 6
#: Cycle counts of the demonstrations (the thesis sampled the frequency from 3 to 6).
CYCLE_COUNTS = (3, 4, 5, 6)
#: Index of wrist 3 in the 7-D trajectory.
WRIST3 = 5

#: The loss of both networks: the beta-NLL of Seitzer et al. (2022) with beta = 1
#: (:data:`lfdbook.chapters.common.UR10_NLL_BETA`).  With the thesis' plain NLL (beta = 0) the
#: five exactly constant joint columns get std at the floor and mean gradients ~ 1/std^2, which
#: swamp the shared weights; neither network then learns wrist 3 (shown in the notebook).
NLL_BETA = UR10_NLL_BETA

#: What each notebook profile runs.
UR10_PROFILES = {
    "smoke": {"n_demos": 8, "n_steps": 200, "n_iters": 150, "size": "small", "seeds": (0,),
              "recipe": {"batch_size": 6, "n_max": 10, "m_max": 40}},
    "quick": {"n_demos": 20, "n_steps": 400, "n_iters": 3500, "size": "thesis", "seeds": (0,),
              "recipe": {}},
    "full": {"n_demos": 20, "n_steps": 400, "n_iters": 8000, "size": "thesis",
             "seeds": (0, 1, 2), "recipe": {}},
}
#: ``seeds`` are offsets: the training seeds of a run are ``SEED + s`` (the data seed is
#: ``SEED``), so the first training seed is always the notebook's ``SEED``.


@dataclass(frozen=True)
class UR10Dataset:
    """Recorded demonstrations and their fixed split.

    ``demos`` holds all of them in physical units (``Y (n, n_steps, 7)``: six joint targets
    in rad and the gripper command, ``context (n, 1) = c / 6``, ``labels = c``);
    ``cap_angle (n, n_steps)`` is the recorded cap angle (rad), ``params`` the per-demo
    :class:`lfdbook.sim.ur10.DemoParams`; ``train_idx`` / ``test_idx`` the split; ``normaliser``
    is fitted on the training part.
    """

    demos: Demonstrations
    cap_angle: np.ndarray
    params: tuple
    train_idx: np.ndarray
    test_idx: np.ndarray
    normaliser: Normaliser
    wall_s: float

    @property
    def train(self) -> Demonstrations:
        """The normalised training demonstrations, all seven columns (what the networks see).

        Five of them (the held joints) are one constant in every demonstration; the
        normaliser maps them to 0.
        """
        return self.demos.subset(self.train_idx).normalised(self.normaliser)

    @property
    def test(self) -> Demonstrations:
        """The held-out demonstrations in physical units."""
        return self.demos.subset(self.test_idx)

    def duration(self, i: int) -> float:
        return self.params[i].duration


def ur10_dataset(n_demos: int = 20, n_steps: int = 400, *, data_seed: int = 0) -> UR10Dataset:
    """``n_demos`` seeded demonstrations, cycle counts 3..6 in equal shares.

    Demonstration ``i`` has ``c = CYCLE_COUNTS[i % 4]`` cycles and draws its variation from
    ``numpy.random.default_rng([data_seed, i])``, so a demonstration does not depend on how
    many others are recorded.  The held-out set is one demonstration of each cycle count,
    chosen with ``data_seed`` (:meth:`lfdbook.data.demonstrations.Demonstrations.split`, stratified
    by ``c``): 16 train / 4 test for 20 demonstrations.
    """
    n_demos = check_positive_int("n_demos", n_demos, minimum=2 * len(CYCLE_COUNTS))
    n_steps = check_positive_int("n_steps", n_steps, minimum=50)
    data_seed = check_seed(data_seed)
    start = time.perf_counter()
    counts = np.array([CYCLE_COUNTS[i % len(CYCLE_COUNTS)] for i in range(n_demos)])
    params = tuple(ur10.sample_params(int(c), np.random.default_rng([data_seed, i]))
                   for i, c in enumerate(counts))
    rolls = [ur10.demonstrate(p.n_cycles, n_steps=n_steps, params=p) for p in params]
    Y = np.stack([r.targets for r in rolls])
    demos = Demonstrations(Y, context=(counts / MAX_CYCLES)[:, None], labels=counts)
    rng = np.random.default_rng(data_seed)
    test_idx = np.sort([int(rng.choice(np.flatnonzero(counts == c))) for c in CYCLE_COUNTS])
    train_idx = np.setdiff1d(np.arange(n_demos), test_idx)
    norm = Normaliser.fit(Y[train_idx])
    return UR10Dataset(demos, np.stack([r.cap_angle for r in rolls]), params, train_idx,
                       test_idx, norm, time.perf_counter() - start)


def make_ur10_model(kind: str, size: str = "medium", n_steps: int = 400, d_y: int = 7, *,
                    nll_beta: float = NLL_BETA):
    """A PEMP or CNMP with the context ``g`` and ``d_y`` outputs (sizes as in 5a).

    ``nll_beta`` selects the loss (:func:`lfdbook.models.cnp.beta_nll`): 0 is the thesis' Gaussian
    NLL, 1 (default, :data:`NLL_BETA`) the beta-NLL of Seitzer et al. (2022).
    """
    return make_periodic_model(kind, size, n_steps, d_y=d_y, nll_beta=nll_beta)


def train_ur10(kind: str, data: UR10Dataset, *, n_iters: int, size: str = "medium",
               seed: int = 0, **kwargs) -> dict:
    """Train one model on ``data.train``; returns ``model, history, wall_s, n_params``.

    :func:`lfdbook.chapters.common.train_periodic` on the normalised training set: all seven
    columns, the initial weights and the batch sampler seeded with ``seed``, ``kwargs`` its
    settings (``nll_beta``: 0 = the thesis' plain NLL, which fails here, see the notebook;
    ``cosine``; recipe overrides of :data:`UR10_RECIPE`).
    """
    if not isinstance(data, UR10Dataset):
        raise TypeError(f"data must be a UR10Dataset, got {type(data).__name__}")
    return train_periodic(kind, data.train, n_iters=n_iters, size=size, seed=seed, **kwargs)


def train_grid(data: UR10Dataset, kinds, seeds, *, n_iters: int, size: str = "medium",
               processes: int = 1, **kwargs) -> dict:
    """Train every kind for every seed (:func:`lfdbook.chapters.common.train_periodic_grid`).

    Returns ``{(seed, kind): run}`` with the runs of :func:`train_ur10`.
    """
    if not isinstance(data, UR10Dataset):
        raise TypeError(f"data must be a UR10Dataset, got {type(data).__name__}")
    return train_periodic_grid(data.train, kinds, seeds, n_iters=n_iters, size=size,
                               processes=processes, **kwargs)


def over_seeds(per_seed: dict, a: str = "PEMP", b: str = "CNMP") -> dict:
    """Held-out wrist-3 errors over seeds (:func:`lfdbook.chapters.common.compare_over_seeds`)."""
    return compare_over_seeds(per_seed, a, b)


def heldout_predictions(model, data: UR10Dataset, obs_steps=(0,)) -> np.ndarray:
    """Predicted mean trajectories ``(n_test, n_steps, 7)`` in physical units.

    Each held-out demonstration is observed at the step indices ``obs_steps`` (default: only
    its start point) and its context ``g``; the model is queried at every step and predicts
    all seven columns (the held joints too); :func:`lfdbook.chapters.common.start_predictions`.
    """
    return start_predictions(model, data.test, data.normaliser, obs_steps)


def heldout_wrist3_mse(pred: np.ndarray, data: UR10Dataset) -> np.ndarray:
    """Held-out error on wrist 3, one number per held-out demonstration (rad^2).

    ``mean_k (pred[i, k, 5] - y_i[k, 5])^2`` over all ``n_steps`` steps ``k`` of held-out
    demonstration ``i``, with the prediction conditioned on the start point and ``g``
    (:func:`heldout_predictions`).  The table reports the mean over the held-out set.
    """
    pred = np.asarray(pred, float)
    truth = data.test.Y
    if pred.shape != truth.shape:
        raise ValueError(f"pred must have shape {truth.shape}, got {pred.shape}")
    return ((pred[..., WRIST3] - truth[..., WRIST3]) ** 2).mean(axis=1)


def execute_predictions(pred: np.ndarray, data: UR10Dataset) -> dict:
    """Run each predicted trajectory on the simulated UR10.

    Returns ``rollouts`` (:class:`lfdbook.sim.ur10.Rollout` per held-out demo), ``turn`` (the
    executed total cap angle, rad), ``demo_turn`` (the held-out demonstration's) and
    ``fraction = turn / demo_turn``.  The duration is the demonstration's ``c * CYCLE_S``,
    which the context ``g`` determines.
    """
    pred = np.asarray(pred, float)
    if pred.shape != data.test.Y.shape:
        raise ValueError(f"pred must have shape {data.test.Y.shape}, got {pred.shape}")
    rolls = [ur10.execute(p, data.duration(int(i))) for p, i in zip(pred, data.test_idx,
                                                                     strict=True)]
    turn = np.array([r.total_turn for r in rolls])
    demo_turn = data.cap_angle[data.test_idx, -1]
    return {"rollouts": rolls, "turn": turn, "demo_turn": demo_turn,
            "fraction": turn / demo_turn}


def results_table(runs: dict, data: UR10Dataset) -> list[dict]:
    """One row per model: held-out wrist-3 MSE (mean, per test) and the cap-turn fractions.

    ``runs`` maps a kind to a dict with ``pred`` and ``execution``
    (:func:`execute_predictions`) and ``wall_s``.
    """
    rows = []
    for kind, run in runs.items():
        mse = heldout_wrist3_mse(run["pred"], data)
        frac = run["execution"]["fraction"]
        rows.append({"method": kind, "heldout_wrist3_mse": float(mse.mean()),
                     "mse_per_test": mse.round(5).tolist(),
                     "cap_turn_fraction": float(frac.mean()),
                     "min_turn_fraction": float(frac.min()),
                     "fraction_per_test": frac.round(3).tolist(),
                     "train_s": float(run["wall_s"])})
    return rows


# -- figures ------------------------------------------------------------------------------------

def figure_5_8(data: UR10Dataset, ax=None):
    """Wrist-3 targets of every demonstration over normalised time, coloured by ``c``."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(9, 3.2))
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(CYCLE_COUNTS)))
    for i in range(data.demos.n_demos):
        c = int(data.demos.labels[i])
        ax.plot(data.demos.t, data.demos.Y[i, :, WRIST3], lw=0.9,
                color=colours[CYCLE_COUNTS.index(c)],
                label=f"c = {c}" if i < len(CYCLE_COUNTS) else None)
    ax.set_xlabel("normalised time t")
    ax.set_ylabel("wrist 3 target (rad)")
    ax.set_title("Figure 5.8 (simulated): wrist-3 values of all demonstrations")
    ax.legend(ncol=4, fontsize=8, loc="upper right")
    return ax


def figure_5_9(runs: dict, data: UR10Dataset, tests=None):
    """CNMP and PEMP wrist-3 predictions against the held-out demonstrations."""
    import matplotlib.pyplot as plt

    tests = range(len(data.test_idx)) if tests is None else tests
    tests = list(tests)
    fig, axes = plt.subplots(len(tests), 1, figsize=(9, 1.9 * len(tests)), sharex=True,
                             squeeze=False)
    truth = data.test.Y
    for ax, k in zip(axes[:, 0], tests, strict=True):
        ax.plot(data.demos.t, truth[k, :, WRIST3], color="k", lw=2.2, alpha=0.35,
                label="held-out demonstration")
        for kind, style in (("CNMP", "C1"), ("PEMP", "C0")):
            if kind in runs:
                ax.plot(data.demos.t, runs[kind]["pred"][k, :, WRIST3], color=style, lw=1.1,
                        label=kind)
        ax.set_ylabel(f"c = {int(data.test.labels[k])}")
    axes[0, 0].legend(ncol=3, fontsize=8, loc="upper right")
    axes[0, 0].set_title("Figure 5.9 (simulated): wrist 3, conditioned on the start point and g")
    axes[-1, 0].set_xlabel("normalised time t")
    fig.tight_layout()
    return fig


def figure_cap_angles(runs: dict, data: UR10Dataset):
    """Executed cap angle over time for each model against the held-out demonstration's."""
    import matplotlib.pyplot as plt

    n = len(data.test_idx)
    fig, axes = plt.subplots(1, n, figsize=(3.0 * n, 2.8), sharey=True, squeeze=False)
    for k, ax in enumerate(axes[0]):
        i = int(data.test_idx[k])
        ax.plot(data.demos.t, data.cap_angle[i], color="k", lw=2.2, alpha=0.35,
                label="demonstration")
        for kind, style in (("CNMP", "C1"), ("PEMP", "C0")):
            if kind in runs:
                ax.plot(data.demos.t, runs[kind]["execution"]["rollouts"][k].cap_angle,
                        color=style, lw=1.1, label=kind)
        ax.set_title(f"c = {int(data.demos.labels[i])}")
        ax.set_xlabel("t")
    axes[0, 0].set_ylabel("cap angle (rad)")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return fig
