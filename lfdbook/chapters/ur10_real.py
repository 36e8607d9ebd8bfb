"""Chapter 5d: PEMP, CNMP and the contextual ProMP on the real UR10's recordings (thesis 5.3.3).

* :func:`real_dataset` turns the 24 recordings of :mod:`lfdbook.data.ur10_real` into a
  :class:`RealDataset`: each recording's turning phase resampled to ``n_steps``, all seven
  columns (six joints and the gripper), the turn count ``c`` read from wrist 3 as label and
  ``g = c / 6`` as context, and a split stratified by ``c`` (two held-out recordings per count);
* the networks are trained by :func:`lfdbook.chapters.common.train_periodic_grid` (the code of
  Chapter 5c), predictions come from :func:`lfdbook.chapters.common.start_predictions`
  (conditioned on the start point and ``g``) and :func:`heldout_errors` scores them;
* :func:`fit_promp` and :func:`promp_predictions`: the contextual ProMP, conditioned on ``g``
  and then on the start point;
* :func:`fk_check` compares the forward kinematics of the MuJoCo UR10
  (:mod:`lfdbook.sim.ur10`) at the recorded joints with the recorded end-effector poses;
* :func:`replay` plays a turning phase (recorded or generated) in the simulated bottle scene;
* :func:`figure_5_8` and :func:`figure_5_9` draw the thesis figures on the real data.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from lfdbook.chapters.common import start_predictions
from lfdbook.data import ur10_real
from lfdbook.data.demonstrations import Demonstrations, Normaliser
from lfdbook.seeding import check_seed
from lfdbook.validation import check_positive_float, check_positive_int

#: The data set's name in :mod:`lfdbook.book.targets` and ``results/``.
DATASET = "ur10_real_bottle_opening"
#: Largest turn count; the context is ``g = c / MAX_TURNS``.
MAX_TURNS = 6
#: Index of wrist 3 in the seven columns.
WRIST3 = ur10_real.WRIST3
#: The six joint columns (the seventh is the gripper).
JOINT_COLUMNS = slice(0, 6)
#: Held-out recordings per turn count.
TEST_PER_COUNT = 2
#: Smallest scale of the normaliser (rad): a column whose spread over the training set is below
#: it is only centred.  The five held joints spread by about 1e-4 rad (sensor noise and the
#: grasp's mrad-level differences); scaled to unit variance, that noise would become targets as
#: large as wrist 3's strokes and the networks would hardly learn wrist 3 (shown in notebook
#: 05d).  Notebook 05c's held joints are exactly constant and get the same treatment.
MIN_SCALE = 1e-2
#: Basis functions per dimension of the contextual ProMP (about 5 per twist at 6 twists, 7 at 4).
PROMP_WEIGHTS = 30

#: What each notebook profile runs.  ``seeds`` are offsets added to the notebook's ``SEED``;
#: ``n_replay`` held-out recordings are replayed in simulation per source.
PROFILES = {
    "smoke": {"n_steps": 200, "n_iters": 100, "size": "small", "seeds": (0,), "n_replay": 1,
              "recipe": {"batch_size": 6, "n_max": 10, "m_max": 40}},
    "quick": {"n_steps": 400, "n_iters": 1800, "size": "medium", "seeds": (0, 1, 2),
              "n_replay": 2, "recipe": {}},
    "full": {"n_steps": 400, "n_iters": 6000, "size": "thesis", "seeds": (0, 1, 2),
             "n_replay": 8, "recipe": {}},
}


@dataclass(frozen=True)
class RealDataset:
    """The recordings' turning phases and their split.

    ``demos`` holds all of them in physical units (``Y (n, n_steps, 7)``, ``context = c / 6``,
    ``labels = c``); ``phases (n, 2)`` the sample ranges of the turning phases,
    ``durations (n,)`` their lengths in seconds and ``names`` the recordings;
    ``train_idx`` / ``test_idx`` the split; ``normaliser`` is fitted on the training part.
    """

    demos: Demonstrations
    phases: np.ndarray
    durations: np.ndarray
    names: tuple
    train_idx: np.ndarray
    test_idx: np.ndarray
    normaliser: Normaliser

    @property
    def train(self) -> Demonstrations:
        """The normalised training recordings (what the networks and the ProMP see)."""
        return self.demos.subset(self.train_idx).normalised(self.normaliser)

    @property
    def test(self) -> Demonstrations:
        """The held-out recordings in physical units."""
        return self.demos.subset(self.test_idx)

    def duration_for(self, count: int) -> float:
        """Mean turning-phase duration (s) of the training recordings with ``count`` twists."""
        labels = self.demos.labels[self.train_idx]
        if not np.any(labels == count):
            raise ValueError(f"no training recording has {count} twists")
        return float(self.durations[self.train_idx][labels == count].mean())


def real_dataset(n_steps: int = 400, *, split_seed: int = 0, recordings=None,
                 test_per_count: int = TEST_PER_COUNT, min_scale: float = MIN_SCALE
                 ) -> RealDataset:
    """All recordings' turning phases at ``n_steps`` steps, split stratified by turn count.

    ``recordings`` defaults to :func:`lfdbook.data.ur10_real.load_recordings`.  From each turn
    count ``test_per_count`` recordings are held out, drawn with ``split_seed``; every count
    must keep at least one training recording.  The normaliser is fitted on the training part
    with ``min_scale`` (:data:`MIN_SCALE`; a tiny value such as 1e-8 scales every column to
    unit variance).
    """
    min_scale = check_positive_float("min_scale", min_scale)
    n_steps = check_positive_int("n_steps", n_steps, minimum=20)
    split_seed = check_seed(split_seed)
    test_per_count = check_positive_int("test_per_count", test_per_count)
    recs = ur10_real.load_recordings() if recordings is None else list(recordings)
    if not recs:
        raise ValueError("recordings is empty")
    phases = np.array([ur10_real.turning_phase(r) for r in recs])
    counts = np.array([ur10_real.turn_count(r, tuple(p)) for r, p in zip(recs, phases,
                                                                          strict=True)])
    if counts.min() < 1 or counts.max() > MAX_TURNS:
        raise ValueError(f"turn counts must lie in 1..{MAX_TURNS}, got {sorted(set(counts))}")
    Y = np.stack([ur10_real.resample(r, n_steps, tuple(p))[1] for r, p in zip(recs, phases,
                                                                               strict=True)])
    durations = np.array([r.time[b - 1] - r.time[a] for r, (a, b) in zip(recs, phases,
                                                                          strict=True)])
    demos = Demonstrations(Y, context=(counts / MAX_TURNS)[:, None], labels=counts)
    rng = np.random.default_rng(split_seed)
    test = []
    for c in np.unique(counts):
        members = np.flatnonzero(counts == c)
        if len(members) <= test_per_count:
            raise ValueError(f"{len(members)} recordings have {c} twists: too few to hold out "
                             f"{test_per_count} and train on the rest")
        test.extend(rng.choice(members, test_per_count, replace=False))
    test_idx = np.sort(np.array(test, int))
    train_idx = np.setdiff1d(np.arange(len(recs)), test_idx)
    return RealDataset(demos, phases, durations, tuple(r.name for r in recs), train_idx,
                       test_idx, Normaliser.fit(Y[train_idx], min_scale=min_scale))


def _check_data(data) -> RealDataset:
    if not isinstance(data, RealDataset):
        raise TypeError(f"data must be a RealDataset, got {type(data).__name__}")
    return data


def network_predictions(model, data: RealDataset, tests=None) -> np.ndarray:
    """A network's held-out predictions ``(n, n_steps, 7)``, conditioned on the start and g.

    ``tests`` picks held-out recordings by their position in ``data.test_idx`` (default all).
    """
    test = _check_data(data).test
    if tests is not None:
        test = test.subset(np.asarray(tests, int))
    return start_predictions(model, test, data.normaliser)


def snapshot_fn(data: RealDataset, tests):
    """A picklable ``model -> predictions`` for ``tests`` (for the snapshots of Figure 5.9)."""
    test = _check_data(data).test.subset(np.asarray(tests, int))
    return functools.partial(start_predictions, test=test, normaliser=data.normaliser)


def heldout_errors(pred, data: RealDataset) -> dict:
    """Per held-out recording: ``wrist3`` and ``joints`` mean squared errors (rad^2).

    ``wrist3[i] = mean_k (pred[i, k, 5] - y_i[k, 5])^2`` over all steps ``k``; ``joints[i]``
    averages the squared error over the six joints as well (the gripper column is left out:
    it is a command, not an angle).
    """
    truth = _check_data(data).test.Y
    pred = np.asarray(pred, float)
    if pred.shape != truth.shape:
        raise ValueError(f"pred must have shape {truth.shape}, got {pred.shape}")
    sq = (pred - truth) ** 2
    return {"wrist3": sq[..., WRIST3].mean(axis=1),
            "joints": sq[..., JOINT_COLUMNS].mean(axis=(1, 2))}


# -- the contextual ProMP ------------------------------------------------------------------------

def fit_promp(data: RealDataset, n_weights: int = PROMP_WEIGHTS, seed: int = 0):
    """The contextual ProMP (a GMM over ``[g, w]``, one component per turn count) on the
    normalised training recordings."""
    from lfdbook.baselines.promp import ProMP

    data = _check_data(data)
    n_comp = len(np.unique(data.demos.labels[data.train_idx]))
    return ProMP(check_positive_int("n_weights", n_weights), contextual=True,
                 n_components=n_comp, random_state=check_seed(seed)).fit(data.train)


def promp_predictions(promp, data: RealDataset) -> np.ndarray:
    """The ProMP's held-out predictions ``(n_test, n_steps, 7)`` in physical units.

    For each held-out recording the GMM is conditioned on its ``g`` (the weight prior), then the
    weight Gaussian on the recording's normalised start point at ``t = 0``.
    """
    test = _check_data(data).test
    y0 = data.normaliser.transform(test.Y[:, 0])
    pred = np.stack([promp.predict(np.zeros(1), y[None], test.t, g)
                     for y, g in zip(y0, test.context, strict=True)])
    return data.normaliser.inverse(pred)


# -- simulation against reality --------------------------------------------------------------------

def _quat_angle_deg(q_wxyz: np.ndarray, q_xyzw: np.ndarray) -> np.ndarray:
    a = np.asarray(q_wxyz, float)
    b = np.asarray(q_xyzw, float)[:, [3, 0, 1, 2]]
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    dot = np.clip(np.abs(np.sum(a * b, axis=1)), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(dot))


def forward_kinematics(joints, body: str = "tool0") -> tuple[np.ndarray, np.ndarray]:
    """Position ``(n, 3)`` (m) and quaternion ``(n, 4)`` (w-x-y-z) of ``body`` of the MuJoCo UR10
    (:func:`lfdbook.sim.ur10.load_model`, in its base frame) at each row of ``joints (n, 6)``."""
    import mujoco

    from lfdbook.sim import ur10

    q = np.asarray(joints, float)
    if q.ndim != 2 or q.shape[1] != 6 or not np.all(np.isfinite(q)):
        raise ValueError(f"joints must be a finite (n, 6) array, got shape {q.shape}")
    model = ur10.load_model()
    data = mujoco.MjData(model)
    adr = ur10.indices(model).arm_qpos
    bid = model.body(body).id
    pos, quat = np.empty((len(q), 3)), np.empty((len(q), 4))
    for i, row in enumerate(q):
        data.qpos[adr] = row
        mujoco.mj_kinematics(model, data)
        pos[i], quat[i] = data.xpos[bid], data.xquat[bid]
    return pos, quat


def fk_check(recordings, body: str = "tool0") -> dict:
    """Forward kinematics of the recorded joints against the recorded end-effector poses.

    Returns per-sample ``pos_mm`` (position error, mm) and ``rot_deg`` (angle of the relative
    rotation, degrees) over all samples of all recordings, ``moving`` (whether any joint turns
    faster than 0.05 rad/s at that sample), and ``summary``: mean, median, 95th percentile and
    maximum of both, over all samples and over the samples where the arm is still (a joint
    reading and a pose message are not stamped at the same instant, so moving samples carry a
    timing error on top of the model error).
    """
    recs = list(recordings)
    if not recs or not all(isinstance(r, ur10_real.Recording) for r in recs):
        raise TypeError("recordings must be a non-empty list of ur10_real.Recording")
    pos_err, rot_err, moving = [], [], []
    for r in recs:
        pos, quat = forward_kinematics(r.joints, body)
        pos_err.append(1000.0 * np.linalg.norm(pos - r.ee_pose[:, :3], axis=1))
        rot_err.append(_quat_angle_deg(quat, r.ee_pose[:, 3:]))
        speed = np.abs(np.gradient(r.joints, r.time, axis=0)).max(axis=1)
        moving.append(speed > 0.05)
    out = {"pos_mm": np.concatenate(pos_err), "rot_deg": np.concatenate(rot_err),
           "moving": np.concatenate(moving)}

    def stats(x):
        return {"mean": float(x.mean()), "median": float(np.median(x)),
                "p95": float(np.percentile(x, 95)), "max": float(x.max()), "n": int(x.size)}

    still = ~out["moving"]
    out["summary"] = {f"{k}_{part}": stats(out[k][mask]) for k in ("pos_mm", "rot_deg")
                      for part, mask in (("all", slice(None)), ("still", still))}
    return out


def sim_targets(Y) -> np.ndarray:
    """A turning phase ``(n, 7)`` moved onto the simulated scene's grasp pose.

    The simulated thermos stands where :data:`lfdbook.sim.ur10.Q_GRASP` puts the gripper, not
    where the real one stood, so the five held joints are set to ``Q_GRASP``'s; wrist 3 and the
    gripper (clipped to [0, 1]) are kept as given.
    """
    from lfdbook.sim import ur10

    Y = np.asarray(Y, float)
    if Y.ndim != 2 or Y.shape[1] != 7:
        raise ValueError(f"Y must have shape (n_steps, 7), got {Y.shape}")
    out = Y.copy()
    out[:, :WRIST3] = ur10.Q_GRASP[:WRIST3]
    out[:, 6] = np.clip(out[:, 6], 0.0, 1.0)
    return out


def closed_travel(Y) -> float:
    """Wrist-3 travel (rad) while the gripper is closed (command > 0.5): how far a cap that
    does not slip would turn."""
    Y = np.asarray(Y, float)
    closed = 0.5 * (Y[1:, 6] + Y[:-1, 6]) > 0.5
    return float(np.abs(np.diff(Y[:, WRIST3]))[closed].sum())


def replay(Y, duration: float):
    """Play a turning phase ``(n, 7)`` in the simulated bottle scene (:func:`sim_targets`,
    :func:`lfdbook.sim.ur10.execute`); returns the rollout, the absolute cap turn (rad) and the
    closed-gripper wrist-3 travel of the targets."""
    from lfdbook.sim import ur10

    targets = sim_targets(Y)
    roll = ur10.execute(targets, float(duration))
    return {"rollout": roll, "turn": abs(roll.total_turn), "travel": closed_travel(targets)}


# -- figures -----------------------------------------------------------------------------------

def _count_colours(counts):
    import matplotlib.pyplot as plt

    values = sorted(set(int(c) for c in counts))
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(values)))
    return {c: colours[i] for i, c in enumerate(values)}


def figure_5_8(recordings, data: RealDataset, ax=None):
    """Wrist 3 of every recording over its time stamps (turning phase thick), coloured by c."""
    import matplotlib.pyplot as plt

    data = _check_data(data)
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 3.4))
    colours = _count_colours(data.demos.labels)
    handles = {}
    for r, (a, b), c in zip(recordings, data.phases, data.demos.labels, strict=True):
        c = int(c)
        ax.plot(r.time, r.joints[:, WRIST3], color=colours[c], lw=0.5, alpha=0.5)
        (handles[c],) = ax.plot(r.time[a:b], r.joints[a:b, WRIST3], color=colours[c], lw=1.1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("wrist 3 (rad)")
    ax.set_title("Figure 5.8 (real UR10): wrist 3 in all recordings (thick: the turning phase)")
    ax.legend([handles[c] for c in sorted(handles)], [f"c = {c}" for c in sorted(handles)],
              ncol=4, fontsize=8, loc="lower right")
    return ax


def figure_5_9(runs: dict, data: RealDataset, tests, iterations):
    """Wrist-3 predictions for held-out recordings ``tests`` at several training iterations.

    ``runs`` maps ``"CNMP"`` / ``"PEMP"`` to a run of
    :func:`lfdbook.chapters.common.train_periodic` whose ``snapshots`` hold the predictions of
    :func:`snapshot_fn` for the same ``tests``; one row per test, one column per iteration.
    """
    import matplotlib.pyplot as plt

    data = _check_data(data)
    tests, iterations = list(tests), list(iterations)
    fig, axes = plt.subplots(len(tests), len(iterations), figsize=(3.3 * len(iterations),
                                                                   2.2 * len(tests)),
                             sharex=True, sharey="row", squeeze=False)
    truth = data.test.Y
    for row, k in enumerate(tests):
        for col, it in enumerate(iterations):
            ax = axes[row, col]
            ax.plot(data.demos.t, truth[k, :, WRIST3], color="k", lw=2.2, alpha=0.35,
                    label="held-out recording")
            for kind, style in (("CNMP", "C1"), ("PEMP", "C0")):
                if kind in runs:
                    ax.plot(data.demos.t, runs[kind]["snapshots"][it][row, :, WRIST3],
                            color=style, lw=1.0, label=kind)
            if row == 0:
                ax.set_title(f"iteration {it}")
            if col == 0:
                ax.set_ylabel(f"c = {int(data.test.labels[k])}\nwrist 3 (rad)")
    for ax in axes[-1]:
        ax.set_xlabel("normalised time t")
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Figure 5.9 (real UR10): held-out wrist 3 during training, conditioned on "
                 "the start point and g", fontsize=10)
    fig.tight_layout()
    return fig


def figure_fk(check: dict):
    """Histograms of the FK position and orientation errors (still samples and all)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 2.8))
    still = ~check["moving"]
    for ax, key, unit in ((axes[0], "pos_mm", "position error (mm)"),
                          (axes[1], "rot_deg", "orientation error (deg)")):
        x = check[key]
        bins = np.linspace(0, np.percentile(x, 99.5), 60)
        ax.hist(x[still], bins=bins, alpha=0.7, label="arm still")
        ax.hist(x[~still], bins=bins, alpha=0.7, label="arm moving")
        ax.set_xlabel(unit)
        ax.set_yscale("log")
    axes[0].set_ylabel("samples")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig

