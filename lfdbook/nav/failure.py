"""The Failure Prediction Module and the hand-over to the SFM fallback (thesis 3.2.3, 3.2.4).

A learned controller interpolates inside the range of its demonstrations and extrapolates,
often badly, outside it.  The thesis watches every input of its Data-Driven Local Controller
with an out-of-distribution (OOD) detector and hands the robot to the Hand-Crafted Reactive
Controller (the Social Force Model) while the detector says "unknown"; control returns when the
inputs look familiar again.  This module provides

* two detectors trained on the local controller's input rows (:data:`ROW_FIELDS`):

  - :class:`RNDDetector`, Random Network Distillation (Burda et al. 2018; thesis Table B.6): a
    fixed random *target* MLP and a trained *predictor* MLP, 3 hidden layers of 512, ELU, Adam;
    the novelty of a row is the squared prediction error;
  - :class:`GANDetector`, a standard GAN (thesis Eq. 3.2, Table B.5): generator and
    discriminator with 2 hidden layers of 128, ReLU, 64-D diagonal Gaussian noise, Adam 1e-4;
    the OOD score of a row is ``-log D(x)``;

  both with the input standardisation of their training rows stored with them, and a threshold
  calibrated as a quantile of held-out in-distribution scores (:meth:`Detector.calibrate`);
* :func:`trained_detector`, the cached detector the pipeline uses, :func:`save_detector` and
  :func:`load_detector`;
* :func:`roc_auc` and :func:`roc_curve` to measure detection quality, and the OOD evaluation
  sets of the book (:func:`held_out_rows`, :func:`close_pedestrian_rows`,
  :func:`far_goal_rows`, :func:`cluttered_rows`);
* :class:`SafeController`, the learned controller watched by a detector with the fallback at
  hand; the hand-over itself (hysteresis, switch counting) is :mod:`lfdbook.nav.arbiter`'s.

Input rows
    A row is ``[goal_dx, goal_dy, ped_dx, ped_dy, ped_mask]`` (:data:`ROW_FIELDS`), the layout of
    ``lfdbook.nav.demonstrations.local_dataset(eps, k_peds=1, include_ped_velocity=False).X``:
    the goal (or via-point) and the nearest pedestrian relative to the robot [m], and 1 when the
    pedestrian slot is filled.

Departures from the thesis (each measured in notebook ``03d_failure_prediction``)
    * **RND inputs in polar form.**  The thesis feeds ``[d_goal, d_ped]`` as they are.  In the
      simulated demonstrations no pedestrian ever comes closer than about 0.74 m, so a pedestrian
      at 0.5 m is *inside* the cloud of training rows in Cartesian coordinates (a hole of radius
      ~0.6 standard deviations around the origin), and an RND on raw rows hardly notices it
      (ROC AUC 0.6-0.75 in our runs).  The default ``inputs="polar"`` gives the detector the
      same information as ``[goal_dx, goal_dy, cos(theta), sin(theta), log r]`` for the
      pedestrian at distance ``r`` and bearing ``theta``; the hole becomes the edge of the data
      in ``log r`` and the RND sees it.  ``inputs="raw"`` is the thesis' literal version.
    * **The GAN sees the pedestrian only** (``[d_ped]``, as the thesis says), raw by default.  It
      cannot, by construction, notice a goal outside the training range.
    * **Non-saturating generator loss** (Goodfellow et al. 2014, Sec. 3): the generator minimises
      ``-log D(G(z))`` instead of ``log(1 - D(G(z)))``; same fixed point as Eq. 3.2, better
      gradients early on.  Adam uses ``betas=(0.5, 0.999)``, the usual GAN setting (the thesis
      gives only the learning rate).
    * **Empty pedestrian slot.**  The local controller fills its pedestrian slot only within
      4 m (:data:`SENSOR_RANGE`, mask 0 and zeros beyond), so its rows hold "nobody near" rows
      too.  The RND sees the mask as one more input (and the pedestrian features times the
      mask), so such rows are judged by their goal.  The GAN models ``[d_ped]`` of rows with a
      pedestrian; an empty row scores ``empty_slot_score``: 0 (nothing unusual) when its
      training rows held empty rows, ``inf`` when they did not (the controller never saw one).
    * The thesis gives no RND learning rate or output size, no training lengths and no
      threshold; ours: Adam 3e-4, 64 outputs, a 1 % false-alarm rate on held-out rows.

Speed
    :meth:`Detector.score` of one row runs under ``torch.inference_mode`` with the
    standardisation kept as tensors; the RND's inference path multiplies with cached transposed
    weights.  At Table B.6's size the RND reads 4.5 MB of weights per call, so at batch 1 it is
    bound by memory traffic: about 0.3 ms per row on the book's shared 2-core machine (0.1 ms
    for 3 x 256, 0.05 ms for the GAN), far below a 10 Hz control step.
"""

from __future__ import annotations

import math
import numbers
import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from lfdbook.jsonfile import read_versioned, write_versioned
from lfdbook.nav.arbiter import Arbiter
from lfdbook.nav.local_controller import (
    D_X,
    SENSOR_RANGE,  # re-exported: the detectors watch the local controller's rows
    default_n_demos,
    input_row,
    rows_of,
)
from lfdbook.nav.metrics import DEFAULT_PED_RADIUS, DEFAULT_ROBOT_RADIUS, THESIS_ZONES
from lfdbook.profiles import by_profile, get_profile
from lfdbook.seeding import check_seed
from lfdbook.validation import check_name, check_positive_float, check_positive_int, numeric_array

__all__ = [
    "COLLISION_DISTANCE",
    "DEFAULT_FALSE_ALARM",
    "KINDS",
    "ROW_FIELDS",
    "SENSOR_RANGE",
    "Detector",
    "GANDetector",
    "RNDDetector",
    "SafeController",
    "StraightLineController",
    "build_detector",
    "close_pedestrian_rows",
    "cluttered_rows",
    "default_training_rows",
    "feature_names",
    "far_goal_rows",
    "held_out_rows",
    "load_detector",
    "roc_auc",
    "roc_curve",
    "row_from_observation",
    "save_detector",
    "train_settings",
    "trained_detector",
]

#: The local controller's input row (:func:`lfdbook.nav.local_controller.input_row`).
ROW_FIELDS: tuple[str, ...] = ("goal_dx", "goal_dy", "ped_dx", "ped_dy", "ped_mask")
ROW_SIZE = D_X
#: The two detectors of thesis Section 3.2.3.
KINDS: tuple[str, ...] = ("rnd", "gan")
#: Input representations (see the module docstring).
INPUTS: tuple[str, ...] = ("raw", "polar")
#: Fraction of in-distribution rows a calibrated threshold flags (per step).
DEFAULT_FALSE_ALARM = 0.01
#: Centre distance at which robot and pedestrian touch (the world's default radii) [m].
COLLISION_DISTANCE = DEFAULT_ROBOT_RADIUS + DEFAULT_PED_RADIUS
_FORMAT = "lfdbook.failure"  # version 1, header "format": "lfdbook.failure/1"
_LOG_EPS = 1e-3  # floor of r in log r [m]


# ---------------------------------------------------------------------------------------------
# rows and features
# ---------------------------------------------------------------------------------------------

def _check_rows(name: str, rows) -> tuple[np.ndarray, bool]:
    """Rows as a float64 (N, 5) array and whether a single (5,) row was given."""
    arr = numeric_array(name, rows)
    single = arr.ndim == 1
    if single:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != ROW_SIZE:
        raise ValueError(f"{name} must have shape (N, {ROW_SIZE}) or ({ROW_SIZE},) laid out as "
                         f"{list(ROW_FIELDS)}, got shape {np.shape(rows)}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} is empty (shape {arr.shape})")
    arr = arr.astype(np.float64, copy=False)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr, single


def _features(rows: np.ndarray, part: str, inputs: str) -> np.ndarray:
    """Detector inputs (N, d) of rows (N, 5) (see :func:`feature_names`).

    ``part="ped"``: the pedestrian only (rows with mask 1).  ``part="goal+ped"``: the goal, the
    pedestrian features times the mask (zero for an empty slot) and the mask itself.
    """
    ped = rows[:, 2:4]
    if inputs == "polar":
        r = np.maximum(np.hypot(ped[:, 0], ped[:, 1]), _LOG_EPS)[:, None]
        ped = np.concatenate([ped / r, np.log(r)], axis=1)
    if part == "ped":
        return ped
    mask = rows[:, 4:5]
    return np.concatenate([rows[:, 0:2], ped * mask, mask], axis=1)


def feature_names(part: str, inputs: str) -> list[str]:
    """Names of the detector's input columns for ``part`` and ``inputs``."""
    ped = ["ped_dx", "ped_dy"] if inputs == "raw" else ["cos_bearing", "sin_bearing", "log_r"]
    return ped if part == "ped" else ["goal_dx", "goal_dy", *ped, "ped_mask"]


def row_from_observation(obs, sensor_range: float = SENSOR_RANGE) -> np.ndarray:
    """The (5,) input row of a :class:`lfdbook.nav.world.SocialNavEnv` observation.

    ``[goal_rel, nearest pedestrian dx, dy, mask]`` with the slot emptied (zeros, mask 0) when
    that pedestrian is beyond ``sensor_range`` [m], as the local controller's rows; the number
    of pedestrian slots K is read off the observation's length ``8 + 5 K``.
    """
    obs = np.asarray(obs, dtype=np.float64)
    if obs.ndim != 1 or obs.shape[0] < 13 or (obs.shape[0] - 8) % 5:
        raise ValueError(f"obs must be a world observation of length 8 + 5 K, got shape "
                         f"{obs.shape}")
    return input_row(obs, num_peds_observed=(obs.shape[0] - 8) // 5, sensor_range=sensor_range)


# ---------------------------------------------------------------------------------------------
# detectors
# ---------------------------------------------------------------------------------------------

def _mlp(sizes: list[int], act: type[nn.Module]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-2], sizes[1:-1], strict=True):
        layers += [nn.Linear(a, b), act()]
    layers.append(nn.Linear(sizes[-2], sizes[-1]))
    return nn.Sequential(*layers)


def _progress_bar(total: int, progress: bool, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, disable=not progress, desc=desc,
                mininterval=float(os.environ.get("TQDM_MININTERVAL", 1)), file=sys.stdout,
                dynamic_ncols=False, ncols=100)


class Detector(nn.Module):
    """Common part of the OOD detectors: standardisation, scoring, threshold, fitting.

    Subclasses define the networks (built in ``__init__`` from ``seed``), ``_score_tensor``
    (standardised inputs -> scores, higher = more out of distribution) and ``_train_step``.

    Attributes
    ----------
    threshold
        Scores above it are out of distribution (:meth:`is_ood`); ``inf`` until
        :meth:`calibrate` (or :meth:`fit` with calibration rows) sets it.
    false_alarm
        The fraction of calibration rows above :attr:`threshold`, as requested.
    history
        Training losses, one entry per logged iteration (``{"iters": [...], ...}``).
    """

    kind = "base"
    part = "goal+ped"

    def __init__(self, *, inputs: str, seed: int):
        super().__init__()
        if not isinstance(inputs, str) or inputs not in INPUTS:
            raise ValueError(f"inputs must be one of {INPUTS}, got {inputs!r}")
        self.inputs = inputs
        self.seed = check_seed(seed)
        self.d_in = len(feature_names(self.part, inputs))
        self.register_buffer("mean", torch.zeros(self.d_in))
        self.register_buffer("std", torch.ones(self.d_in))
        self.threshold = math.inf
        self.false_alarm = float("nan")
        self.history: dict[str, list] = {"iters": [], "loss": []}
        self.fitted = False

    # -- configuration ------------------------------------------------------------------------
    def config(self) -> dict:
        """Everything that rebuilds the detector's networks (JSON-able)."""
        return {"kind": self.kind, "inputs": self.inputs, "seed": self.seed}

    # -- scoring --------------------------------------------------------------------------------
    def _standardised(self, rows: np.ndarray) -> torch.Tensor:
        x = torch.from_numpy(_features(rows, self.part, self.inputs).astype(np.float32))
        return (x - self.mean) / self.std

    def _score_tensor(self, x: torch.Tensor) -> torch.Tensor:  # pragma: no cover - abstract
        raise NotImplementedError

    def _score_array(self, arr: np.ndarray) -> np.ndarray:
        return self._score_tensor(self._standardised(arr)).numpy().astype(np.float64)

    def _fit_rows(self, arr: np.ndarray) -> np.ndarray:
        return arr

    def score(self, rows):
        """OOD score of rows (N, 5) -> (N,) array, or of one row (5,) -> float.

        Higher means farther from the training rows.
        """
        arr, single = _check_rows("rows", rows)
        with torch.inference_mode():
            out = self._score_array(arr)
        return float(out[0]) if single else out

    def is_ood(self, rows):
        """``score(rows) > threshold``: a bool array (N,), or a bool for one row."""
        s = self.score(rows)
        return bool(s > self.threshold) if np.ndim(s) == 0 else s > self.threshold

    def calibrate(self, rows, false_alarm: float = DEFAULT_FALSE_ALARM) -> float:
        """Set :attr:`threshold` to the ``1 - false_alarm`` quantile of the scores of ``rows``.

        ``rows`` must be in-distribution rows the detector was **not** trained on (e.g. whole
        held-out demonstrations); then about ``false_alarm`` of such rows (per step) raise an
        alarm.  Returns the threshold.
        """
        fa = check_positive_float("false_alarm", false_alarm)
        if fa >= 1:
            raise ValueError(f"false_alarm must lie in (0, 1), got {fa}")
        scores = self.score(_check_rows("rows", rows)[0])
        self.threshold = float(np.quantile(scores, 1.0 - fa, method="higher"))
        self.false_alarm = fa
        return self.threshold

    # -- training ---------------------------------------------------------------------------------
    def _train_step(self, x: torch.Tensor, gen: torch.Generator) -> dict[str, float]:
        raise NotImplementedError  # pragma: no cover - abstract

    def _optimisers(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def fit(self, rows, n_iters: int, *, batch_size: int = 256, calibration_rows=None,
            false_alarm: float = DEFAULT_FALSE_ALARM, progress: bool = True,
            log_every: int = 50, callback: Callable | None = None) -> Detector:
        """Fit the standardisation on ``rows`` and train (the GAN: on rows with a pedestrian).

        Mini-batches of ``batch_size`` rows drawn with replacement from a generator seeded with
        :attr:`seed`, so the same rows and seed give the same detector.  With
        ``calibration_rows`` the threshold is calibrated afterwards (:meth:`calibrate`).
        ``callback(iteration, detector)`` runs every ``log_every`` iterations (e.g. to follow
        the detection quality during training; the detector is in training mode then).
        """
        arr, _ = _check_rows("rows", rows)
        n_iters = check_positive_int("n_iters", n_iters)
        batch_size = check_positive_int("batch_size", batch_size)
        log_every = check_positive_int("log_every", log_every)
        if callback is not None and not callable(callback):
            raise TypeError(f"callback must be callable, got {type(callback).__name__}")
        arr = self._fit_rows(arr)
        if arr.shape[0] < 2:
            raise ValueError(f"rows must hold at least 2 usable rows, got {arr.shape[0]}")
        feats = _features(arr, self.part, self.inputs)
        mean, std = feats.mean(axis=0), feats.std(axis=0)
        # a column constant in training (e.g. the mask when every row has a pedestrian) keeps a
        # small scale, so that any other value is far out of distribution
        self.mean.copy_(torch.from_numpy(mean.astype(np.float32)))
        self.std.copy_(torch.from_numpy(np.maximum(std, 1e-3).astype(np.float32)))
        data = (torch.from_numpy(feats.astype(np.float32)) - self.mean) / self.std
        gen = torch.Generator().manual_seed(self.seed + 1)
        self._optimisers()
        self.train()
        bar = _progress_bar(n_iters, progress, f"{self.kind.upper()} detector")
        for i in range(n_iters):
            idx = torch.randint(data.shape[0], (batch_size,), generator=gen)
            parts = self._train_step(data[idx], gen)
            if not all(math.isfinite(v) for v in parts.values()):
                raise FloatingPointError(f"the {self.kind} loss became {parts} at iteration {i}")
            if (i + 1) % log_every == 0 or i + 1 == n_iters:
                self.history["iters"].append(i + 1)
                for k, v in parts.items():
                    self.history.setdefault(k, []).append(v)
                bar.set_postfix({k: f"{v:.3g}" for k, v in parts.items()}, refresh=False)
                if callback is not None:
                    callback(i + 1, self)
            bar.update(1)
        bar.close()
        self.eval()
        self.fitted = True
        if calibration_rows is not None:
            self.calibrate(calibration_rows, false_alarm)
        return self


class RNDDetector(Detector):
    """Random Network Distillation novelty (Burda et al. 2018; thesis Section 3.2.3, Table B.6).

    Parameters
    ----------
    inputs
        ``"polar"`` (default) or ``"raw"``; see the module docstring.
    hidden
        Hidden widths of both MLPs (thesis: 512, 512, 512), ELU between layers.
    out_dim
        Size of the random embedding the predictor learns (ours: 64).
    lr
        Adam learning rate of the predictor (ours: 3e-4).
    seed
        Seeds both networks' initial weights and the training batches.

    The novelty of a row is the mean squared difference of predictor and target outputs over the
    ``out_dim`` outputs.  The target network is never trained (its parameters do not require
    gradients).
    """

    kind = "rnd"
    part = "goal+ped"

    def __init__(self, *, inputs: str = "polar", hidden=(512, 512, 512), out_dim: int = 64,
                 lr: float = 3e-4, seed: int = 0):
        super().__init__(inputs=inputs, seed=seed)
        self.hidden = [check_positive_int("hidden", h) for h in hidden]
        if not self.hidden:
            raise ValueError("hidden must list at least one width")
        self.out_dim = check_positive_int("out_dim", out_dim)
        self.lr = check_positive_float("lr", lr)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            sizes = [self.d_in, *self.hidden, self.out_dim]
            self.target = _mlp(sizes, nn.ELU)
            self.predictor = _mlp(sizes, nn.ELU)
        self.target.requires_grad_(False)
        self._stacked: list | None = None

    def config(self) -> dict:
        return {**super().config(), "hidden": self.hidden, "out_dim": self.out_dim, "lr": self.lr}

    def _score_tensor(self, x):
        if self.training or torch.is_grad_enabled():
            return (self.predictor(x) - self.target(x)).square().mean(dim=1)
        # inference: cached transposed weights and addmm (about twice as fast at batch 1)
        if self._stacked is None:
            self._stacked = [[(m.weight.T.contiguous(), m.bias.detach().clone())
                              for m in net if isinstance(m, nn.Linear)]
                             for net in (self.target, self.predictor)]
        out = []
        for layers in self._stacked:
            h = x
            for w, b in layers[:-1]:
                h = F.elu(torch.addmm(b, h, w))
            out.append(torch.addmm(layers[-1][1], h, layers[-1][0]))
        return (out[1] - out[0]).square().mean(dim=1)

    def train(self, mode: bool = True):
        self._stacked = None  # weights may change: rebuild the inference copy when scoring
        return super().train(mode)

    def load_state_dict(self, state_dict, strict: bool = True, assign: bool = False):
        self._stacked = None
        return super().load_state_dict(state_dict, strict=strict, assign=assign)

    def _optimisers(self):
        self._opt = torch.optim.Adam(self.predictor.parameters(), lr=self.lr)

    def _train_step(self, x, gen):
        loss = self._score_tensor(x).mean()
        self._opt.zero_grad(set_to_none=True)
        loss.backward()
        self._opt.step()
        return {"loss": float(loss.detach())}


class GANDetector(Detector):
    """Discriminator of a standard GAN as the OOD detector (thesis Eq. 3.2, Table B.5).

    Parameters
    ----------
    inputs
        ``"raw"`` (default, the thesis' ``[d_ped]``) or ``"polar"``; the GAN sees the pedestrian
        only.
    hidden
        Hidden widths of generator and discriminator (thesis: 128, 128), ReLU.
    noise_dim
        Size of the diagonal standard Gaussian noise of the generator (thesis: 64).
    lr
        Adam learning rate of both networks (thesis: 1e-4), ``betas=(0.5, 0.999)``.
    seed
        Seeds the networks, the batches and the noise.

    Rows with an empty pedestrian slot are left out of training and score
    ``empty_slot_score`` (None: decided by :meth:`fit`, 0 when the training rows held empty rows
    and ``inf`` when they did not).

    Training alternates one discriminator step on ``-log D(x) - log(1 - D(G(z)))`` and one
    generator step on ``-log D(G(z))`` (the non-saturating form of Eq. 3.2).  The OOD score of a
    row is ``-log D(x)`` (0 for a row the discriminator is sure is real).
    """

    kind = "gan"
    part = "ped"

    def __init__(self, *, inputs: str = "raw", hidden=(128, 128), noise_dim: int = 64,
                 lr: float = 1e-4, seed: int = 0, empty_slot_score: float | None = None):
        super().__init__(inputs=inputs, seed=seed)
        if empty_slot_score is not None and (isinstance(empty_slot_score, bool) or not isinstance(
                empty_slot_score, numbers.Real) or math.isnan(empty_slot_score)):
            raise TypeError(f"empty_slot_score must be a number or None, got "
                            f"{empty_slot_score!r}")
        self.empty_slot_score = None if empty_slot_score is None else float(empty_slot_score)
        self.hidden = [check_positive_int("hidden", h) for h in hidden]
        if not self.hidden:
            raise ValueError("hidden must list at least one width")
        self.noise_dim = check_positive_int("noise_dim", noise_dim)
        self.lr = check_positive_float("lr", lr)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            self.generator = _mlp([self.noise_dim, *self.hidden, self.d_in], nn.ReLU)
            self.discriminator = _mlp([self.d_in, *self.hidden, 1], nn.ReLU)

    def config(self) -> dict:
        return {**super().config(), "hidden": self.hidden, "noise_dim": self.noise_dim,
                "lr": self.lr, "empty_slot_score": self.empty_slot_score}

    def _fit_rows(self, arr):
        filled = arr[:, 4] > 0.5
        if self.empty_slot_score is None:
            self.empty_slot_score = 0.0 if not filled.all() else math.inf
        return arr[filled]

    def _score_array(self, arr):
        filled = arr[:, 4] > 0.5
        if filled.all():
            return super()._score_array(arr)
        empty = math.inf if self.empty_slot_score is None else self.empty_slot_score
        out = np.full(arr.shape[0], empty)
        if filled.any():
            out[filled] = super()._score_array(arr[filled])
        return out

    def _score_tensor(self, x):
        return F.softplus(-self.discriminator(x)).squeeze(1)  # -log sigmoid(logit)

    def discriminator_probability(self, rows) -> np.ndarray:
        """D(x), the discriminator's probability that rows (N, 5) are training data."""
        arr, _ = _check_rows("rows", rows)
        with torch.inference_mode():
            return torch.sigmoid(self.discriminator(self._standardised(arr))).squeeze(1).numpy()

    def sample(self, n: int, seed: int = 0) -> np.ndarray:
        """``n`` generated detector inputs, de-standardised (N, d) (see :func:`feature_names`)."""
        n = check_positive_int("n", n)
        gen = torch.Generator().manual_seed(check_seed(seed))
        with torch.inference_mode():
            z = torch.randn(n, self.noise_dim, generator=gen)
            return (self.generator(z) * self.std + self.mean).numpy().astype(np.float64)

    def _optimisers(self):
        self._opt_d = torch.optim.Adam(self.discriminator.parameters(), lr=self.lr,
                                       betas=(0.5, 0.999))
        self._opt_g = torch.optim.Adam(self.generator.parameters(), lr=self.lr,
                                       betas=(0.5, 0.999))

    def _train_step(self, x, gen):
        z = torch.randn(x.shape[0], self.noise_dim, generator=gen)
        fake = self.generator(z)
        loss_d = (F.softplus(-self.discriminator(x)).mean()
                  + F.softplus(self.discriminator(fake.detach())).mean())
        self._opt_d.zero_grad(set_to_none=True)
        loss_d.backward()
        self._opt_d.step()
        loss_g = F.softplus(-self.discriminator(fake)).mean()
        self._opt_g.zero_grad(set_to_none=True)
        loss_g.backward()
        self._opt_g.step()
        return {"loss": float(loss_d.detach()), "loss_g": float(loss_g.detach())}


_CLASSES = {"rnd": RNDDetector, "gan": GANDetector}


def build_detector(kind: str, **kwargs) -> Detector:
    """A fresh (untrained) detector: ``build_detector("rnd", seed=1)``; keywords as the class."""
    return _CLASSES[check_name("kind", kind, KINDS)](**kwargs)


# ---------------------------------------------------------------------------------------------
# persistence
# ---------------------------------------------------------------------------------------------

def _paths(path) -> tuple[Path, Path]:
    p = Path(path)
    if p.suffix in (".pt", ".json"):
        p = p.with_suffix("")
    return p.with_name(p.name + ".pt"), p.with_name(p.name + ".json")


def save_detector(path: str | Path, detector: Detector) -> Path:
    """Save ``detector``: state dict to ``<path>.pt``, config and threshold to ``<path>.json``."""
    if not isinstance(detector, Detector):
        raise TypeError(f"detector must be an RNDDetector or GANDetector, got "
                        f"{type(detector).__name__}")
    pt, js = _paths(path)
    pt.parent.mkdir(parents=True, exist_ok=True)
    tmp = pt.with_name(pt.name + ".tmp")
    torch.save(detector.state_dict(), tmp)
    tmp.replace(pt)
    meta = {"config": detector.config(),
            "threshold": None if math.isinf(detector.threshold) else detector.threshold,
            "false_alarm": None if math.isnan(detector.false_alarm) else detector.false_alarm,
            "fitted": detector.fitted, "history": detector.history}
    write_versioned(js, _FORMAT, 1, meta, version_key=None, indent=1)
    return pt


def load_detector(path: str | Path) -> Detector:
    """Inverse of :func:`save_detector` (weights read with ``weights_only=True``).

    Raises ``FileNotFoundError`` for missing files and ``ValueError`` for a corrupt file or
    weights that do not match the config.
    """
    pt, js = _paths(path)
    for p in (js, pt):
        if not p.exists():
            raise FileNotFoundError(f"no detector file at {p}")
    try:
        meta = read_versioned(js, _FORMAT, 1, version_key=None)
        config = dict(meta["config"])
        kind = config.pop("kind")
        detector = build_detector(kind, **config)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ValueError(f"detector config {js} is corrupt: {exc}") from None
    try:
        state = torch.load(pt, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for truncated or foreign files
        raise ValueError(f"detector weights {pt} are corrupt: {type(exc).__name__}: "
                         f"{exc}") from None
    try:
        detector.load_state_dict(state)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise ValueError(f"detector weights {pt} do not match the config in {js}: "
                         f"{exc}") from None
    detector.threshold = math.inf if meta.get("threshold") is None else float(meta["threshold"])
    detector.false_alarm = (float("nan") if meta.get("false_alarm") is None
                            else float(meta["false_alarm"]))
    detector.fitted = bool(meta.get("fitted", True))
    detector.history = meta.get("history") or {"iters": [], "loss": []}
    return detector.eval()


# ---------------------------------------------------------------------------------------------
# the pipeline's detector
# ---------------------------------------------------------------------------------------------

def train_settings(kind: str, profile: str) -> dict:
    """Training length and batch of the book's detectors for ``profile``.

    RND: 60 / 800 / 2000 iterations of 256 rows (smoke / quick / full); GAN: 200 / 8000 / 16000
    (each GAN iteration is one discriminator and one generator step; below ~6000 the GAN has
    not yet noticed the hole the demonstrations leave around the robot).
    """
    kind = check_name("kind", kind, KINDS)
    if kind == "rnd":
        n_iters = by_profile(profile, smoke=60, quick=800, full=2000)
    else:
        n_iters = by_profile(profile, smoke=200, quick=8000, full=16000)
    return {"n_iters": n_iters, "batch_size": 256}


def _local_rows(n_demos: int, seed: int) -> np.ndarray:
    from lfdbook.nav.learning import sfm_demonstrations

    return rows_of(sfm_demonstrations(n_demos, seed=seed)).X


def default_training_rows(profile: str) -> np.ndarray:
    """The simulated local-controller rows of stream 0, whole runs.

    ``lfdbook.nav.local_controller.rows_of`` of the local controller's demonstrations
    (``default_n_demos("sim", profile)``), keeping the first seconds of each run that
    ``local_training_set`` leaves out: the detectors also see the start from rest.
    """
    return _local_rows(default_n_demos("sim", get_profile(profile).name), 0)


def trained_detector(kind: str, profile: str, seed: int = 0, rows=None, *,
                     false_alarm: float = DEFAULT_FALSE_ALARM,
                     calibration_fraction: float = 0.1, progress: bool = True,
                     cache_dir: str | Path | None = "default", **detector_kwargs) -> Detector:
    """The Failure Prediction Module's detector, trained once and cached (thesis 3.2.3).

    Parameters
    ----------
    kind
        ``"rnd"`` or ``"gan"``.
    profile
        ``"smoke" | "quick" | "full"``: training length (:func:`train_settings`) and, when
        ``rows`` is None, how many demonstrations (``default_n_demos("sim", profile)``).
    seed
        Seeds the networks and the training batches.
    rows
        (N, 5) training rows (:data:`ROW_FIELDS`), in episode order; default
        :func:`default_training_rows`.  The last ``calibration_fraction`` of them (whole episodes
        for rows from ``local_dataset``) is held back and calibrates :attr:`Detector.threshold`
        at ``false_alarm``; the detector trains on the rest.
    cache_dir
        Where the checkpoint is kept (default :data:`lfdbook.nav.learning.CACHE_DIR`, entry
        ``failure-<kind>-<key>`` of :func:`lfdbook.cache.train_or_load`, keyed by the detector's
        config, the settings, the rows' bytes and this module's source); ``None`` trains
        without caching.
    detector_kwargs
        Passed to the detector class (``inputs``, ``out_dim``, ``lr``, ...).
    """
    from lfdbook.cache import data_digest, train_or_load
    from lfdbook.nav.learning import CACHE_DIR

    kind = check_name("kind", kind, KINDS)
    profile = get_profile(profile).name
    seed = check_seed(seed)
    frac = check_positive_float("calibration_fraction", calibration_fraction)
    if frac >= 1:
        raise ValueError(f"calibration_fraction must lie in (0, 1), got {frac}")
    arr = default_training_rows(profile) if rows is None else _check_rows("rows", rows)[0]
    n_cal = max(1, int(round(frac * arr.shape[0])))
    if arr.shape[0] - n_cal < 2:
        raise ValueError(f"rows must hold more rows than the calibration share, got "
                         f"{arr.shape[0]}")
    train_rows, cal_rows = arr[:-n_cal], arr[-n_cal:]
    detector = build_detector(kind, seed=seed, **detector_kwargs)
    settings = train_settings(kind, profile)
    spec = {"what": "failure-detector", "config": detector.config(), **settings,
            "false_alarm": float(false_alarm), "calibration_fraction": frac,
            "rows": data_digest(arr)}

    def train():
        detector.fit(train_rows, calibration_rows=cal_rows, false_alarm=false_alarm,
                     progress=progress, **settings)
        return detector

    return train_or_load(f"failure-{kind}", spec, train,
                         save=lambda folder, det: save_detector(folder / "detector", det),
                         load=lambda folder: load_detector(folder / "detector"),
                         sources=["lfdbook.nav.failure"],
                         cache_dir=CACHE_DIR if cache_dir == "default" else cache_dir)


# ---------------------------------------------------------------------------------------------
# detection quality
# ---------------------------------------------------------------------------------------------

def _scores(name: str, x) -> np.ndarray:
    arr = numeric_array(name, x).astype(np.float64).ravel()
    if arr.size == 0:
        raise ValueError(f"{name} is empty")
    if np.isnan(arr).any():
        raise ValueError(f"{name} contains NaN")
    return arr


def _average_ranks(x: np.ndarray) -> np.ndarray:
    """1-based ranks of ``x`` with ties sharing their average rank."""
    order = np.argsort(x, kind="mergesort")
    sx = x[order]
    new_group = np.concatenate([[True], sx[1:] != sx[:-1]])
    starts = np.flatnonzero(new_group)
    ends = np.append(starts[1:], sx.size)           # exclusive
    avg = (starts + ends + 1) / 2.0                 # mean of ranks starts+1 .. ends
    ranks = np.empty(x.size)
    ranks[order] = np.repeat(avg, ends - starts)
    return ranks


def roc_auc(scores_in, scores_out) -> float:
    """Area under the ROC curve of telling ``scores_out`` (positives) from ``scores_in``.

    The probability that an out-of-distribution row scores higher than an in-distribution one,
    ties counting one half (the Mann-Whitney U statistic over ``n_in * n_out``), from average
    ranks.  1: perfect, 0.5: chance, 0: inverted.  Infinite scores are allowed, NaN is not.
    """
    a, b = _scores("scores_in", scores_in), _scores("scores_out", scores_out)
    ranks = _average_ranks(np.concatenate([a, b]))
    u = ranks[a.size:].sum() - b.size * (b.size + 1) / 2.0
    return float(u / (a.size * b.size))


def roc_curve(scores_in, scores_out) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """False- and true-positive rates over all thresholds: ``(fpr, tpr, thresholds)``.

    Row ``k`` flags every score ``>= thresholds[k]``; the curve runs from (0, 0) to (1, 1) and
    tied scores make a diagonal step, so ``np.trapezoid(tpr, fpr)`` equals :func:`roc_auc`.
    """
    a, b = _scores("scores_in", scores_in), _scores("scores_out", scores_out)
    values = np.unique(np.concatenate([a, b]))[::-1]
    sa, sb = np.sort(a), np.sort(b)
    fp = a.size - np.searchsorted(sa, values, side="left")
    tp = b.size - np.searchsorted(sb, values, side="left")
    fpr = np.concatenate([[0.0], fp / a.size])
    tpr = np.concatenate([[0.0], tp / b.size])
    return fpr, tpr, np.concatenate([[np.inf], values])


# ---------------------------------------------------------------------------------------------
# evaluation sets
# ---------------------------------------------------------------------------------------------

def held_out_rows(n_demos: int = 300, seed: int = 1, *, max_rows: int | None = 20000,
                  sample_seed: int = 0) -> np.ndarray:
    """In-distribution rows the detectors never saw: SFM demonstrations of stream ``seed``.

    The same simulator, scenario distribution, demonstrator and row layout (with
    :data:`SENSOR_RANGE`) as the training rows (stream 0), other scenes.
    At most ``max_rows`` rows, drawn without replacement with ``sample_seed``.
    """
    seed = check_seed(seed)
    if seed == 0:
        raise ValueError("seed must not be 0: stream 0 holds the training demonstrations")
    X = _local_rows(check_positive_int("n_demos", n_demos), seed)
    if max_rows is not None and X.shape[0] > check_positive_int("max_rows", max_rows):
        idx = np.random.default_rng(check_seed(sample_seed)).choice(X.shape[0], max_rows,
                                                                    replace=False)
        X = X[np.sort(idx)]
    return X


def _reference(reference) -> np.ndarray:
    ref, _ = _check_rows("reference", reference)
    ref = ref[ref[:, 4] > 0.5]
    if ref.shape[0] == 0:
        raise ValueError("reference has no row with a pedestrian (mask 1)")
    return ref


def _range(name: str, value) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a pair of numbers (low, high), got {value!r}") from None
    if not (0 <= lo < hi < math.inf):
        raise ValueError(f"{name} must satisfy 0 <= low < high < inf, got {value!r}")
    return lo, hi


def close_pedestrian_rows(reference, n: int = 5000, seed: int = 0, *,
                          distance=(COLLISION_DISTANCE, 0.6)) -> np.ndarray:
    """Rows with the nearest pedestrian closer than in any demonstration.

    Each row takes the goal of a random ``reference`` row (in-distribution) and puts the
    pedestrian at a distance uniform in ``distance`` [m] (default: from touching, 0.43 m, to
    0.6 m; no simulated demonstration comes closer than about 0.74 m) at a uniform bearing.
    """
    ref = _reference(reference)
    n = check_positive_int("n", n)
    lo, hi = _range("distance", distance)
    rng = np.random.default_rng(check_seed(seed))
    out = ref[rng.integers(ref.shape[0], size=n)].copy()
    r, a = rng.uniform(lo, hi, n), rng.uniform(0.0, 2.0 * np.pi, n)
    out[:, 2], out[:, 3] = r * np.cos(a), r * np.sin(a)
    return out


def far_goal_rows(reference, n: int = 5000, seed: int = 0, *, distance=(15.0, 25.0)
                  ) -> np.ndarray:
    """Rows whose goal is farther than the training range (default 15-25 m).

    Each row is a random ``reference`` row (its pedestrian unchanged) whose goal vector is
    stretched to a length uniform in ``distance`` [m], same direction.  The simulated tasks are
    at most ~12.6 m long; a global controller that hands the local one a far via-point, or a
    larger arena, produces such rows.
    """
    ref = _reference(reference)
    n = check_positive_int("n", n)
    lo, hi = _range("distance", distance)
    rng = np.random.default_rng(check_seed(seed))
    out = ref[rng.integers(ref.shape[0], size=n)].copy()
    g = np.maximum(np.hypot(out[:, 0], out[:, 1]), 1e-9)
    scale = rng.uniform(lo, hi, n) / g
    out[:, 0] *= scale
    out[:, 1] *= scale
    return out


class StraightLineController:
    """Drives straight at the goal at ``speed`` [m/s], ignoring everyone (a failing controller).

    Stands in for a learned controller that has lost its ability to avoid people: the states it
    meets in a cluttered scene (pedestrians within reach) are those the Failure Prediction
    Module must flag.  Stops inside ``goal_radius``.
    """

    def __init__(self, speed: float = 1.0):
        self.speed = check_positive_float("speed", speed)

    def __call__(self, obs, info) -> np.ndarray:
        d = np.asarray(info["goal"], float) - np.asarray(info["robot_pos"], float)
        norm = float(np.hypot(d[0], d[1]))
        return np.zeros(2) if norm < 1e-9 else d * (min(self.speed, norm / 0.1) / norm)

    def reset(self) -> None:
        """Stateless."""


def cluttered_rows(controller, scenarios, *, radius: float = THESIS_ZONES[0],
                   env_kwargs: Mapping | None = None, max_steps: int | None = None
                   ) -> tuple[np.ndarray, list]:
    """States inside the intimate zone met by ``controller`` in ``scenarios`` (thesis 3.3.5).

    Every scenario is rolled out (:func:`lfdbook.nav.world.rollout`); the input rows of the
    steps whose nearest pedestrian is closer than ``radius`` [m] (default the thesis' intimate
    zone, 0.5 m) are kept.  Returns ``(rows (N, 5), episodes)``.  With
    ``book_suite("cluttered_50.json")`` and :class:`StraightLineController` these are the states
    of a robot about to run into a person.
    """
    from lfdbook.nav.world import SocialNavEnv, rollout

    if not callable(controller):
        raise TypeError(f"controller must be callable (obs, info) -> action, got "
                        f"{type(controller).__name__}")
    radius = check_positive_float("radius", radius)
    scenarios = list(scenarios)
    if not scenarios:
        raise ValueError("scenarios is empty")
    env = SocialNavEnv(**dict(env_kwargs or {}))
    rows, episodes = [], []
    for sc in scenarios:
        ep = rollout(env, controller, sc, max_steps=max_steps)
        episodes.append(ep)
        if ep.peds.shape[1] == 0:
            continue
        rel = ep.peds[:-1] - ep.robot[:-1, None, :]
        dist = np.hypot(rel[..., 0], rel[..., 1])
        j = np.argmin(dist, axis=1)
        t = np.arange(rel.shape[0])
        near = dist[t, j] < radius
        goal_rel = ep.goal[None] - ep.robot[:-1]
        block = np.concatenate([goal_rel, rel[t, j], np.ones((rel.shape[0], 1))], axis=1)
        rows.append(block[near])
    out = np.concatenate(rows) if rows else np.zeros((0, ROW_SIZE))
    return out, episodes


# ---------------------------------------------------------------------------------------------
# the watched controller (thesis Section 3.2.4; the hand-over is lfdbook.nav.arbiter's)
# ---------------------------------------------------------------------------------------------

class SafeController:
    """The learned controller watched by a detector, with a fallback (thesis 3.2.3-3.2.4).

    Each step the input row ``features(obs)`` is scored by ``detector``; an
    :class:`~lfdbook.nav.arbiter.Arbiter` (the one of the navigation pipeline) decides whether
    ``fallback`` (the Hand-Crafted Reactive Controller, e.g.
    :class:`lfdbook.nav.sfm.SFMController`) or ``primary`` (the Data-Driven Local Controller)
    computes the action.  Only the acting controller is called.

    Parameters
    ----------
    primary, fallback
        World controllers ``(obs, info) -> action`` (``reset()`` is called when present).
    detector
        Anything with ``score(row) -> float`` and a ``threshold`` (a :class:`Detector`).
    hysteresis
        Default :func:`lfdbook.nav.arbiter.default_hysteresis` of the threshold:
        ``Hysteresis(on=threshold, off=threshold / 2, hold_steps=10)`` (``off = threshold``
        when the threshold is not positive), the book's setting: release after 1 s at 10 Hz
        with scores below half the threshold.  Any object with ``update(score) -> bool``.
    features
        ``obs -> (5,) row``; default ``primary.features`` if the primary has one, otherwise
        :func:`row_from_observation` (goal and nearest pedestrian of the observation).

    Attributes
    ----------
    arbiter
        The :class:`~lfdbook.nav.arbiter.Arbiter` and its record since :meth:`reset`;
        :attr:`log`, :attr:`scores`, :attr:`active`, :attr:`fallback_steps` and
        :attr:`switches` summarise it.
    """

    def __init__(self, primary, fallback, detector, *, hysteresis=None,
                 features: Callable | None = None):
        for name, c in (("primary", primary), ("fallback", fallback)):
            if not callable(c):
                raise TypeError(f"{name} must be callable (obs, info) -> action, got "
                                f"{type(c).__name__}")
        if not callable(getattr(detector, "score", None)) or not hasattr(detector, "threshold"):
            raise TypeError(f"detector must have score(rows) and threshold, got "
                            f"{type(detector).__name__}")
        self.arbiter = Arbiter(detector, hysteresis)
        if features is None:
            features = getattr(primary, "features", None)
            features = features if callable(features) else row_from_observation
        if not callable(features):
            raise TypeError(f"features must be callable obs -> row, got "
                            f"{type(features).__name__}")
        self.primary, self.fallback, self.detector = primary, fallback, detector
        self.features = features

    @property
    def hysteresis(self):
        """The arbiter's switch (a :class:`~lfdbook.nav.arbiter.Hysteresis` by default)."""
        return self.arbiter.hysteresis

    def reset(self) -> None:
        """New episode: clear the record and the switch, reset both controllers."""
        self.arbiter.reset()
        for c in (self.primary, self.fallback):
            if callable(getattr(c, "reset", None)):
                c.reset()

    def __call__(self, obs, info):
        active = self.arbiter.decide(self.features(obs))
        return (self.fallback if active else self.primary)(obs, info)

    @property
    def log(self) -> list[tuple[float, bool]]:
        """One ``(score, fallback_active)`` pair per step since :meth:`reset`."""
        return list(zip(self.arbiter.scores, self.arbiter.fallback, strict=True))

    @property
    def scores(self) -> np.ndarray:
        """(steps,) detector score of every step."""
        return np.array(self.arbiter.scores)

    @property
    def active(self) -> np.ndarray:
        """(steps,) True where the fallback drove."""
        return np.array(self.arbiter.fallback, dtype=bool)

    @property
    def fallback_steps(self) -> int:
        """Steps the fallback drove since :meth:`reset`."""
        return self.arbiter.fallback_steps

    @property
    def switches(self) -> int:
        """How many times control changed hands since :meth:`reset`
        (:func:`lfdbook.nav.arbiter.count_switches`)."""
        return self.arbiter.switches
