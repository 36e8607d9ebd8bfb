"""PE-CNEP: CNEP with a positional-encoding phase, on periodic *and* multimodal skills.

Thesis Section 6.3 (and the end of Section 5.4) proposes two things it never tried: giving the
network the linear and the angular phase together, because only some degrees of freedom of a
rhythmic skill are periodic, and using PEMP's encoding inside CNEP.  This module builds what is
needed to test both (notebook ``06a``; the thesis has no numbers to compare with):

* :func:`periodic_modes_set`: a seeded set whose demonstrations are rhythmic in one dimension
  and slowly drifting in the other, in one of three modes, with a frequency drawn per
  demonstration (no task parameter tells the model the frequency);
* :data:`METHODS` and :func:`make_model`: CNMP (linear phase), PEMP (encoding), CNEP (linear),
  PE-CNEP (encoding) and PE-CNEP-both (``[t, PE(t)]``), parameter-matched;
* :func:`conditioning_tests` and :func:`evaluate`: the held-out protocols and their scores
  (MSE, mode choice by the gate and by the nearest mode template, averaging diagnostics);
* :func:`train_method` / :func:`train_all`: seeded, cached trainings (``build/cache/
  beyond_pe_cnep``), run in one-thread worker processes;
* figure helpers used by the notebook.

Data (all times ``t = k / (n_steps - 1)``), for demonstration ``i`` of mode ``m``::

    u = c_i t                               (phase in cycles, c_i ~ U(2, 3) by default)
    y_0(t) = A_i w_m(u) + noise             (the rhythmic dimension)
    y_1(t) = b_i (3 t^2 - 2 t^3) + noise    (the drift: a smooth step from 0 to b_i)

with the waveforms ``w_0(u) = sin 2 pi u`` ("sine"), ``w_1(u) = -sin 2 pi u`` ("anti-phase")
and ``w_2(u) = 0.6 (cos 2 pi u - cos 4 pi u)`` ("two-harmonic"), amplitudes
``A_i ~ U(0.8, 1.0)`` and drift ends ``b_i = DRIFT_LEVELS[m] + 0.3 U(-1, 1)``.  Every waveform
and the drift are 0 at ``t = 0``: all demonstrations share their start point, so the start
alone says nothing about the mode.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from lfdbook import paths
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.models.cnep import CNEP
from lfdbook.models.cnp import CNMP
from lfdbook.models.phases import LinearAndPositional, LinearPhase, PositionalEncoding
from lfdbook.models.sizing import n_params, nearest_width
from lfdbook.seeding import check_seed, seed_everything
from lfdbook.validation import check_choice, check_positive_float, check_positive_int

#: Names of the three rhythmic modes (index = label).
MODE_NAMES = ("sine", "anti-phase", "two-harmonic")
N_MODES = len(MODE_NAMES)
#: Mean end value of the drift dimension per mode.
DRIFT_LEVELS = (0.8, -0.8, 0.0)
#: Spread of the drift end around its mode's level (uniform, +-).
DRIFT_SPREAD = 0.3
#: Range of the per-demonstration amplitude of the rhythmic dimension.
AMPLITUDE_RANGE = (0.8, 1.0)

#: The five models of the study, in the order of every table.
METHODS = ("CNMP", "PEMP", "CNEP", "PE-CNEP", "PE-CNEP-both")
#: Which phase each method gets.
PHASES = {"CNMP": "linear", "PEMP": "positional", "CNEP": "linear", "PE-CNEP": "positional",
          "PE-CNEP-both": "linear+positional"}
#: The methods with a gate and experts.
EXPERT_METHODS = ("CNEP", "PE-CNEP", "PE-CNEP-both")

#: Positional encoding: 16 features, the fastest oscillation 8 cycles over the trajectory and
#: base 100, so that its 8 frequencies (8, 4.5, 2.5, 1.4, 0.8, 0.45, 0.25, 0.14 cycles) are
#: spread around the demonstrated 2-3 cycles (the notebook compares the author's step-index
#: encoding, whose columns sit mostly far below that band).
PE_DIM = 16
PE_MAX_CYCLES = 8.0
PE_BASE = 100.0

#: Sizes: encoder hidden widths and latent size (shared), and the hidden widths of the CNEP
#: experts; the CNMP/PEMP decoder and the other CNEPs' experts are widened to match the
#: parameter count of PE-CNEP-both (:func:`matched_width`).
ENCODER_WIDTHS = (128, 128)
LATENT_DIM = 128
EXPERT_WIDTH = 96
N_HIDDEN = 2

#: Training recipe (shared by all five models).
RECIPE = {"batch_size": 32, "n_max": 10, "m_max": 20, "lr": 1e-3}

#: Conditioning protocols of the held-out tests (see :func:`conditioning_tests`).
PROTOCOLS = ("random", "first_cycle", "start_only")

#: What notebook 06a runs per profile: the data (:func:`study_split` arguments), iterations
#: per network, seed offsets (added to the notebook's SEED), tests per held-out trajectory
#: and protocol, and worker processes.  ``quick`` is a dry run with half of ``full``'s
#: iterations and one seed.
STUDY_PROFILES = {
    "smoke": {"data": {"n_per_mode": 6, "n_steps": 60, "data_seed": 0}, "n_iters": 20,
              "seeds": (0,), "n_reps": 1, "processes": 1},
    "quick": {"data": {"n_per_mode": 60, "n_steps": 200, "data_seed": 0}, "n_iters": 6000,
              "seeds": (0,), "n_reps": 4, "processes": 2},
    "full": {"data": {"n_per_mode": 60, "n_steps": 200, "data_seed": 0}, "n_iters": 12000,
             "seeds": (0, 1, 2), "n_reps": 4, "processes": 2},
}

#: Where :func:`train_method` caches trained networks.
CACHE_DIR = paths.CACHE_DIR / "beyond_pe_cnep"


# -- data --------------------------------------------------------------------------------------
def mode_waveform(mode: int, u) -> np.ndarray:
    """The rhythmic waveform ``w_mode(u)`` of the module docstring (period 1 in ``u``)."""
    if isinstance(mode, bool) or not isinstance(mode, int | np.integer) or not (
            0 <= mode < N_MODES):
        raise ValueError(f"mode must be an integer in 0 .. {N_MODES - 1}, got {mode!r}")
    x = 2 * np.pi * np.asarray(u, float)
    if mode == 0:
        return np.sin(x)
    if mode == 1:
        return -np.sin(x)
    return 0.6 * (np.cos(x) - np.cos(2 * x))


def smooth_step(t) -> np.ndarray:
    """``3 t^2 - 2 t^3``: 0 at t = 0, 1 at t = 1, flat at both ends."""
    t = np.asarray(t, float)
    return 3 * t**2 - 2 * t**3


def mode_curves(t, cycles, amplitude, drift_end, mode: int) -> np.ndarray:
    """Noise-free ``(n, n_steps, 2)`` curves of ``mode`` for each parameter set."""
    t = np.asarray(t, float)
    cycles, amplitude, drift_end = (np.atleast_1d(np.asarray(a, float))
                                    for a in (cycles, amplitude, drift_end))
    if not len(cycles) == len(amplitude) == len(drift_end):
        raise ValueError(f"cycles, amplitude and drift_end must have one value per curve, got "
                         f"lengths {len(cycles)}, {len(amplitude)}, {len(drift_end)}")
    y0 = amplitude[:, None] * mode_waveform(mode, cycles[:, None] * t[None, :])
    y1 = drift_end[:, None] * smooth_step(t)[None, :]
    return np.stack([y0, y1], axis=-1)


@dataclass(frozen=True)
class PeriodicModes:
    """A labelled set of periodic multimodal demonstrations and their generating parameters.

    ``demos`` holds ``Y (n, n_steps, 2)`` and ``labels`` (the mode); ``cycles``, ``amplitude``
    and ``drift_end`` are ``(n,)`` arrays of each demonstration's parameters.
    """

    demos: Demonstrations
    cycles: np.ndarray
    amplitude: np.ndarray
    drift_end: np.ndarray

    def __len__(self) -> int:
        return self.demos.n_demos

    @property
    def labels(self) -> np.ndarray:
        return self.demos.labels

    def subset(self, idx) -> PeriodicModes:
        idx = np.asarray(idx, int)
        return PeriodicModes(self.demos.subset(idx), self.cycles[idx], self.amplitude[idx],
                             self.drift_end[idx])

    def split(self, fraction: float, seed: int = 0) -> tuple[PeriodicModes, PeriodicModes]:
        """Seeded split stratified by mode: ``(rest, held_out)`` with ``fraction`` held out."""
        if not 0 < fraction < 1:
            raise ValueError(f"fraction must lie in (0, 1), got {fraction}")
        rng = np.random.default_rng(check_seed(seed))
        held = []
        for k in range(N_MODES):
            members = np.flatnonzero(self.labels == k)
            held.extend(rng.permutation(members)[:int(round(fraction * len(members)))])
        held = np.sort(np.array(held, int))
        rest = np.setdiff1d(np.arange(len(self)), held)
        if len(held) == 0 or len(rest) == 0:
            raise ValueError(f"splitting {len(self)} demonstrations with fraction={fraction} "
                             "leaves one side empty")
        return self.subset(rest), self.subset(held)

    def templates(self) -> np.ndarray:
        """``(n, N_MODES, n_steps, 2)``: every mode drawn with each demonstration's own
        frequency, amplitude and drift offset (noise-free); row ``labels[i]`` is its own curve.

        The drift of mode ``m`` ends at ``DRIFT_LEVELS[m]`` plus the demonstration's own offset
        from its mode's level, so the templates differ in both dimensions."""
        t = self.demos.t
        levels = np.asarray(DRIFT_LEVELS)
        offset = self.drift_end - levels[self.labels]
        return np.stack([mode_curves(t, self.cycles, self.amplitude, levels[m] + offset, m)
                         for m in range(N_MODES)], axis=1)


def periodic_modes_set(n_per_mode: int = 60, n_steps: int = 200, *, rng: np.random.Generator,
                       min_cycles: float = 2.0, max_cycles: float = 3.0,
                       cycle_choices=None, noise_std: float = 0.02) -> PeriodicModes:
    """The periodic multimodal set of the module docstring.

    Parameters
    ----------
    n_per_mode, n_steps
        Demonstrations per mode (labels cycle ``0, 1, 2, 0, ...``) and time steps.
    rng
        Drawn from in this order: cycles ``(n,)``, amplitudes ``(n,)``, drift spreads ``(n,)``,
        noise ``(n, n_steps, 2)``.
    min_cycles, max_cycles
        Range of the uniform number of cycles per demonstration (real, not integer).
    noise_std
        Standard deviation of the Gaussian noise added to every value.
    """
    n_per_mode = check_positive_int("n_per_mode", n_per_mode)
    n_steps = check_positive_int("n_steps", n_steps, minimum=8)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    min_cycles = check_positive_float("min_cycles", min_cycles)
    max_cycles = check_positive_float("max_cycles", max_cycles)
    if max_cycles < min_cycles:
        raise ValueError(f"max_cycles ({max_cycles}) must be at least min_cycles ({min_cycles})")
    noise_std = check_positive_float("noise_std", noise_std, allow_zero=True)
    n = N_MODES * n_per_mode
    labels = np.arange(n) % N_MODES
    t = np.linspace(0.0, 1.0, n_steps)
    if cycle_choices is None:
        cycles = rng.uniform(min_cycles, max_cycles, n)
    else:
        choices = np.asarray(cycle_choices, float)
        if choices.ndim != 1 or choices.size == 0 or np.any(choices <= 0):
            raise ValueError(f"cycle_choices must be positive numbers, got {cycle_choices!r}")
        cycles = rng.choice(choices, n)
    amplitude = rng.uniform(*AMPLITUDE_RANGE, n)
    drift_end = np.asarray(DRIFT_LEVELS)[labels] + DRIFT_SPREAD * rng.uniform(-1, 1, n)
    noise = rng.standard_normal((n, n_steps, 2))
    y = np.empty((n, n_steps, 2))
    for m in range(N_MODES):  # three vectorised draws, one per mode
        sel = labels == m
        y[sel] = mode_curves(t, cycles[sel], amplitude[sel], drift_end[sel], m)
    y += noise_std * noise
    return PeriodicModes(Demonstrations(y, t, labels=labels), cycles, amplitude, drift_end)


@dataclass(frozen=True)
class StudySplit:
    """The three parts of the study's set: ``fit`` trains, ``val`` picks the best weights,
    ``test`` is held out for every score."""

    fit: PeriodicModes
    val: PeriodicModes
    test: PeriodicModes


def study_split(n_per_mode: int = 60, n_steps: int = 200, *, data_seed: int = 0,
                test_fraction: float = 0.25, val_fraction: float = 0.15,
                **set_kwargs) -> StudySplit:
    """The set from ``default_rng(data_seed)``, split (stratified) into fit / val / test.

    ``set_kwargs`` go to :func:`periodic_modes_set`."""
    full = periodic_modes_set(n_per_mode, n_steps, rng=np.random.default_rng(check_seed(
        data_seed)), **set_kwargs)
    rest, test = full.split(test_fraction, seed=data_seed)
    fit_part, val = rest.split(val_fraction, seed=data_seed + 1)
    return StudySplit(fit_part, val, test)


# -- models ------------------------------------------------------------------------------------
def make_phase(kind: str, n_steps: int | None = None):
    """``"linear"``, ``"positional"`` or ``"linear+positional"`` phase module (see
    :data:`PE_DIM`; the encoding is defined on normalised time, so ``n_steps`` is unused and
    accepted only for symmetry with the other chapters' builders)."""
    scale = 2 * np.pi * PE_MAX_CYCLES
    if kind == "linear":
        return LinearPhase()
    if kind == "positional":
        return PositionalEncoding(PE_DIM, scale, PE_BASE)
    if kind == "linear+positional":
        return LinearAndPositional(PE_DIM, scale, PE_BASE)
    raise ValueError(f"kind must be 'linear', 'positional' or 'linear+positional', got {kind!r}")


def _build(method: str, width: int, d_y: int, n_experts: int):
    phase = make_phase(PHASES[method])
    hidden = (width,) * N_HIDDEN
    if method in EXPERT_METHODS:
        return CNEP(d_y=d_y, n_experts=n_experts, encoder_widths=ENCODER_WIDTHS,
                    latent_dim=LATENT_DIM, decoder_widths=hidden, phase=phase)
    return CNMP(d_y=d_y, encoder_widths=ENCODER_WIDTHS, latent_dim=LATENT_DIM,
                decoder_widths=hidden, phase=phase)


def matched_width(method: str, d_y: int = 2, n_experts: int = N_MODES) -> int:
    """Hidden width of ``method``'s decoder (or experts) whose parameter count is nearest to
    PE-CNEP-both's with :data:`EXPERT_WIDTH` (the largest of the five at equal widths)."""
    check_choice("method", method, list(METHODS))
    target = n_params(_build("PE-CNEP-both", EXPERT_WIDTH, d_y, n_experts))
    if method == "PE-CNEP-both":
        return EXPERT_WIDTH
    # the count grows monotonically with the width: search the nearest
    return nearest_width(lambda w: _build(method, w, d_y, n_experts), target,
                         4 * EXPERT_WIDTH * n_experts)


def make_model(method: str, *, d_y: int = 2, n_experts: int = N_MODES):
    """The network of ``method`` (one of :data:`METHODS`), parameter-matched.

    CNMP and PEMP are :class:`lfdbook.models.cnp.CNMP` with the linear phase or the encoding (PEMP's
    definition, with this study's encoding); the three CNEPs are :class:`lfdbook.models.cnep.CNEP`
    with ``n_experts`` experts and the author's loss weights.  All share the encoder sizes.
    """
    check_choice("method", method, list(METHODS))
    d_y = check_positive_int("d_y", d_y)
    n_experts = check_positive_int("n_experts", n_experts)
    return _build(method, matched_width(method, d_y, n_experts), d_y, n_experts)


# -- training ----------------------------------------------------------------------------------
def job_spec(method: str, n_iters: int, seed: int, data: dict) -> dict:
    """Everything that determines one training but the data's bytes (:func:`train_method` adds
    their digest and the source digest of this module to the cache key)."""
    return {"method": check_choice("method", method, list(METHODS)),
            "n_iters": check_positive_int("n_iters", n_iters), "seed": check_seed(seed),
            "data": dict(data), "recipe": RECIPE, "pe": [PE_DIM, PE_MAX_CYCLES, PE_BASE],
            "sizes": [list(ENCODER_WIDTHS), LATENT_DIM, EXPERT_WIDTH, N_HIDDEN]}


def _cache_key(method, n_iters, seed, data, split: StudySplit) -> tuple[str, dict]:
    """The cache entry's name and key parts of one training."""
    from lfdbook.cache import data_digest

    spec = job_spec(method, n_iters, seed, data)
    spec["data_digest"] = data_digest(*[(part.demos.Y, part.demos.t, part.demos.labels)
                                        for part in (split.fit, split.val)])
    return f"{spec['method']}-s{spec['seed']}-{spec['n_iters']}", spec


#: The modules whose source keys the cache (with everything they import).
SOURCES = ("lfdbook.chapters.pe_cnep",)


def train_method(method: str, split: StudySplit, *, n_iters: int, seed: int = 0,
                 data: dict | None = None, cache_dir: str | Path | None = CACHE_DIR,
                 progress: bool = False) -> tuple[torch.nn.Module, dict]:
    """Train (or load from the cache) one network; returns ``(model, info)``.

    ``seed`` seeds the initial weights and the batch sampler.  CNEPs draw one set of context
    times per batch (``shared_times``, what makes their gate route by mode, see
    :mod:`lfdbook.chapters.cnep_benchmarks`); CNMP and PEMP draw them per sample.  The best weights
    on ``split.val`` are kept.  ``data`` (the keyword arguments that built ``split``) keys the
    cache with the bytes of ``split``'s fit and validation sets and this module's source
    (:func:`lfdbook.cache.train_or_load`); without it nothing is cached.  ``info`` has
    ``n_params``, ``wall_s`` (the training's wall time, as recorded in the checkpoint when
    loaded), ``cached``, the training ``loss`` at ``iters`` and the validation MSE ``val_mse``
    at ``val_iters`` (read back from the checkpoint when loaded).
    """
    from lfdbook.cache import train_or_load
    from lfdbook.training import MODEL_FILE, fit, load_model, save_checkpoint

    check_choice("method", method, list(METHODS))
    if not isinstance(split, StudySplit):
        raise TypeError(f"split must be a StudySplit, got {type(split).__name__}")
    name, spec = _cache_key(method, n_iters, seed, data or {}, split)

    def build():
        seed_everything(spec["seed"])
        model = make_model(method, d_y=split.fit.demos.d_y)
        start = time.perf_counter()
        history = fit(model, split.fit.demos, split.val.demos, n_iters=spec["n_iters"],
                      seed=spec["seed"], shared_times=method in EXPERT_METHODS,
                      val_every=max(1, min(250, spec["n_iters"] // 4)), progress=progress,
                      **RECIPE)
        wall = time.perf_counter() - start
        return model, {"n_params": n_params(model), "wall_s": wall, "cached": False,
                       "iters": list(history.iters), "loss": list(history.loss),
                       "val_iters": list(history.val_iters),
                       "val_mse": list(history.val_mse)}, history

    def save(folder, product):
        save_checkpoint(folder / MODEL_FILE, product[0], product[2])

    def load(folder):
        model = load_model(folder / MODEL_FILE)
        hist = json.loads((folder / f"{MODEL_FILE}.json").read_text()).get("history", {})
        walls = hist.get("wall_s") or [0.0]
        return model, {"n_params": n_params(model), "wall_s": float(walls[-1]), "cached": True,
                       **{k: hist.get(k, []) for k in ("iters", "loss", "val_iters",
                                                         "val_mse")}}, None

    model, info, _ = train_or_load(name, spec, build, save=save, load=load, sources=SOURCES,
                                   cache_dir=None if data is None else cache_dir)
    return model.eval(), info


def _worker(job):
    method, n_iters, seed, data, cache_dir = job
    split = study_split(**data)
    _, info = train_method(method, split, n_iters=n_iters, seed=seed, data=data,
                           cache_dir=cache_dir)
    return info


def train_all(split: StudySplit, data: dict, *, n_iters: int, seeds, methods=METHODS,
              processes: int = 2, cache_dir: str | Path = CACHE_DIR) -> dict:
    """Train every ``(method, seed)``; returns ``{(method, seed): (model, info)}``.

    With ``processes > 1`` the trainings that are not cached yet run in one-thread ``spawn``
    worker processes (:func:`lfdbook.runner.run_jobs`) that write the cache; the models are then
    loaded from it (so the results are the same as a serial run's).  ``data`` are
    :func:`study_split`'s arguments.
    """
    from lfdbook.cache import is_cached
    from lfdbook.runner import run_jobs

    processes = check_positive_int("processes", processes)
    seeds = [check_seed(s) for s in seeds]
    methods = [check_choice("method", m, list(METHODS)) for m in methods]
    if not seeds or not methods:
        raise ValueError("train_all needs at least one seed and one method")
    jobs = [(m, s) for s in seeds for m in methods]
    walls = {}
    todo = [(m, s) for m, s in jobs
            if not is_cached(*_cache_key(m, n_iters, s, data, split), sources=SOURCES,
                             cache_dir=cache_dir)]
    if processes > 1 and len(todo) > 1:
        infos = run_jobs(_worker, [(m, n_iters, s, dict(data), str(cache_dir)) for m, s in todo],
                         processes=processes, desc="trainings", progress=False)
        for (m, s), info in zip(todo, infos, strict=True):
            walls[(m, s)] = info["wall_s"]
    out = {}
    for m, s in jobs:
        model, info = train_method(m, split, n_iters=n_iters, seed=s, data=data,
                                   cache_dir=cache_dir)
        if (m, s) in walls:  # trained just now by a worker
            info = dict(info, cached=False)
        out[(m, s)] = (model, info)
    return out


# -- the held-out protocols -------------------------------------------------------------------
@dataclass(frozen=True)
class ConditioningTests:
    """Observed step indices for every held-out trajectory: ``obs`` is ``(n, n_reps, n_obs)``
    (step 0, the shared start, first), ``protocol`` the rule that drew them."""

    protocol: str
    obs: np.ndarray

    @property
    def n_reps(self) -> int:
        return self.obs.shape[1]


def conditioning_tests(data: PeriodicModes, protocol: str, *, n_points: int = 4,
                       n_reps: int = 4, rng: np.random.Generator) -> ConditioningTests:
    """Draw the observations of a protocol for every demonstration of ``data``.

    Every test observes the shared start (step 0) plus ``n_points`` distinct other steps:

    * ``"random"``: drawn uniformly from all other steps;
    * ``"first_cycle"``: drawn from the steps of the first cycle only (``0 < t <= 1 / c_i``),
      so the model has to carry the rhythm on from one observed cycle;
    * ``"start_only"``: no other step (``n_points`` is ignored).  The start is the same for
      every mode and frequency, so this is the fully ambiguous case: it shows whether a model
      blends the modes or commits to one.

    ``n_reps`` tests per demonstration; the model then predicts all steps.
    """
    if not isinstance(data, PeriodicModes):
        raise TypeError(f"data must be a PeriodicModes, got {type(data).__name__}")
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    n_points = check_positive_int("n_points", n_points)
    n_reps = check_positive_int("n_reps", n_reps)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    t = data.demos.t
    if protocol == "start_only":
        return ConditioningTests(protocol, np.zeros((len(data), n_reps, 1), int))
    obs = np.zeros((len(data), n_reps, 1 + n_points), int)
    for i in range(len(data)):
        last = len(t) - 1 if protocol == "random" else int(np.searchsorted(
            t, 1.0 / data.cycles[i], side="right") - 1)
        if last < n_points:
            raise ValueError(f"trajectory {i} has only {last} candidate steps for "
                             f"{n_points} points under protocol {protocol!r}")
        for r in range(n_reps):
            obs[i, r, 1:] = np.sort(rng.choice(np.arange(1, last + 1), n_points,
                                               replace=False))
    return ConditioningTests(protocol, obs)


def expert_mode_map(experts, labels, n_experts: int) -> np.ndarray:
    """Map each expert to the mode it is chosen for most often (majority vote).

    ``experts`` and ``labels``: equal-length integer arrays.  Returns ``(n_experts,)``; an
    expert that is never chosen maps to -1 (any answer of it counts as wrong).
    """
    experts = np.asarray(experts)
    labels = np.asarray(labels)
    n_experts = check_positive_int("n_experts", n_experts)
    if experts.shape != labels.shape or experts.ndim != 1:
        raise ValueError(f"experts and labels must be 1-D of equal length, got "
                         f"{experts.shape} and {labels.shape}")
    if experts.size and (experts.min() < 0 or experts.max() >= n_experts):
        raise ValueError(f"experts must lie in 0 .. {n_experts - 1}")
    out = np.full(n_experts, -1)
    for k in range(n_experts):
        chosen = labels[experts == k]
        if chosen.size:
            out[k] = int(np.bincount(chosen).argmax())
    return out


def mode_accuracy(predicted, labels) -> float:
    """Fraction of equal entries of two integer arrays (mode choice vs the true mode)."""
    predicted, labels = np.asarray(predicted), np.asarray(labels)
    if predicted.shape != labels.shape or predicted.size == 0:
        raise ValueError(f"predicted and labels must be non-empty and of equal shape, got "
                         f"{predicted.shape} and {labels.shape}")
    return float(np.mean(predicted == labels))


def predict_tests(model, data: PeriodicModes, tests: ConditioningTests) -> dict:
    """Condition ``model`` on every test and predict every step, in one batched call.

    Returns ``mean`` ``(n, n_reps, n_steps, d_y)`` (CNEP: the winner-take-all expert's) and,
    for a CNEP, ``gate`` ``(n, n_reps, K)``, ``expert`` ``(n, n_reps)`` and every expert's
    mean, ``experts`` ``(n, n_reps, K, n_steps, d_y)``.
    """
    if not isinstance(tests, ConditioningTests):
        raise TypeError(f"tests must be ConditioningTests (conditioning_tests), got "
                        f"{type(tests).__name__}")
    demos = data.demos
    n, r, k = tests.obs.shape
    if n != len(data):
        raise ValueError(f"tests were drawn for {n} trajectories, data has {len(data)}")
    flat = tests.obs.reshape(n * r, k)
    rows = np.repeat(np.arange(n), r)[:, None]
    query = np.broadcast_to(demos.t, (n * r, demos.n_steps))
    pred = model.predict(demos.t[flat], demos.Y[rows, flat], query)
    out = {"mean": pred.mean.reshape(n, r, demos.n_steps, demos.d_y)}
    if pred.gate is not None:
        out["gate"] = pred.gate.reshape(n, r, -1)
        out["expert"] = np.asarray(pred.expert).reshape(n, r)
        model.eval()
        with torch.no_grad():
            means = model(torch.as_tensor(demos.t[flat], dtype=torch.float32)[..., None],
                          torch.as_tensor(demos.Y[rows, flat], dtype=torch.float32),
                          torch.ones(n * r, k, dtype=torch.bool),
                          torch.tensor(query, dtype=torch.float32)[..., None])[0]
        out["experts"] = means.numpy().astype(float).reshape(n, r, *means.shape[1:])
    return out


def evaluate(model, data: PeriodicModes, tests: ConditioningTests, *,
             expert_map: np.ndarray | None = None) -> dict:
    """Score one model on held-out ``data`` under ``tests``.

    Per trajectory (averaged over its ``n_reps`` tests): ``mse`` (all steps, both dimensions,
    against the recorded noisy trajectory), ``mse_periodic`` and ``mse_drift`` (one dimension
    each), ``mse_nearest_mode`` (to the nearest noise-free mode template of that trajectory)
    and ``mse_mode_mean`` (to the mean of its three templates: small for a model that averages
    the modes) and ``drift_end`` (the predicted end value of the drift, ``y_1(1)``).  Scalars:
    ``template_accuracy`` (the prediction's nearest template is the true mode).  For a CNEP
    also ``usage`` (fraction of tests per expert), ``mode_gate`` (mean gate per true mode,
    ``(N_MODES, K)``), ``expert_drift_end`` (every expert's mean predicted drift end, ``(K,)``),
    ``top_gate`` (the largest gate probability of every test) and, with ``expert_map``
    (:func:`expert_mode_map`), ``gate_accuracy`` (the argmax expert's mode is the true one).
    ``examples`` holds the first test's prediction of every trajectory.
    """
    pred = predict_tests(model, data, tests)
    mean = pred["mean"]
    y = data.demos.Y[:, None]
    sq = (mean - y) ** 2
    templates = data.templates()  # (n, M, T, d)
    to_templates = ((mean[:, :, None] - templates[:, None]) ** 2).mean(axis=(-1, -2))
    to_mean = ((mean - templates.mean(axis=1)[:, None]) ** 2).mean(axis=(-1, -2))
    labels = data.labels
    nearest = to_templates.argmin(axis=-1)  # (n, r)
    out = {
        "mse": sq.mean(axis=(1, 2, 3)),
        "mse_periodic": sq[..., 0].mean(axis=(1, 2)),
        "mse_drift": sq[..., 1].mean(axis=(1, 2)),
        "mse_nearest_mode": to_templates.min(axis=-1).mean(axis=1),
        "mse_mode_mean": to_mean.mean(axis=1),
        "template_accuracy": mode_accuracy(nearest, np.broadcast_to(labels[:, None],
                                                                    nearest.shape)),
        "drift_end": mean[:, :, -1, 1].mean(axis=1),
        "examples": mean[:, 0],
    }
    if "gate" in pred:
        k = pred["gate"].shape[-1]
        out["expert_drift_end"] = pred["experts"][:, :, :, -1, 1].mean(axis=(0, 1))
        out["top_gate"] = pred["gate"].max(axis=-1)
        out["usage"] = np.bincount(pred["expert"].ravel(), minlength=k) / pred["expert"].size
        out["mode_gate"] = np.stack([pred["gate"][labels == m].mean(axis=(0, 1))
                                     for m in range(N_MODES)])
        if expert_map is not None:
            expert_map = np.asarray(expert_map)
            if expert_map.shape != (k,) or not np.issubdtype(expert_map.dtype, np.integer):
                raise ValueError(f"expert_map must hold one integer mode per expert, shape "
                                 f"({k},), got {expert_map.dtype} {expert_map.shape}")
            chosen = expert_map[pred["expert"]]
            out["gate_accuracy"] = mode_accuracy(chosen, np.broadcast_to(labels[:, None],
                                                                         chosen.shape))
    return out


def fit_expert_map(model, data: PeriodicModes, *, seed: int = 0) -> np.ndarray:
    """:func:`expert_mode_map` of a CNEP from its gates on ``data`` (the training set) under
    the ``"random"`` protocol with one seeded test per demonstration."""
    tests = conditioning_tests(data, "random", n_reps=1, rng=np.random.default_rng(seed))
    pred = predict_tests(model, data, tests)
    return expert_mode_map(pred["expert"][:, 0], data.labels, pred["gate"].shape[-1])


# -- statistics --------------------------------------------------------------------------------
def paired_wilcoxon(a, b) -> dict:
    """Two-sided Wilcoxon signed-rank test of paired per-trajectory scores ``a`` vs ``b``.

    Returns ``statistic``, ``p``, ``n``, ``median_diff`` (median of ``a - b``) and
    ``a_better`` (fraction of pairs with ``a < b``).
    """
    from lfdbook.evaluation.stats import paired_wilcoxon as wilcoxon

    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.ndim != 1 or a.size < 2:
        raise ValueError(f"a and b must be 1-D, of equal length >= 2; got {a.shape}, {b.shape}")
    res = wilcoxon(a, b)
    return {"statistic": res.statistic, "p": res.pvalue, "n": int(a.size),
            "median_diff": res.median_diff, "a_better": float(np.mean(a < b))}


# -- figures -----------------------------------------------------------------------------------
def plot_dataset(data: PeriodicModes, ax_periodic, ax_drift, *, max_per_mode: int = 12):
    """Draw up to ``max_per_mode`` demonstrations per mode, coloured by mode."""
    t = data.demos.t
    for m in range(N_MODES):
        for j, i in enumerate(np.flatnonzero(data.labels == m)[:max_per_mode]):
            kw = {"label": f"mode {m}: {MODE_NAMES[m]}"} if j == 0 else {}
            ax_periodic.plot(t, data.demos.Y[i, :, 0], color=f"C{m}", lw=0.7, alpha=0.6, **kw)
            ax_drift.plot(t, data.demos.Y[i, :, 1], color=f"C{m}", lw=0.7, alpha=0.6)
    ax_periodic.set_title("rhythmic dimension $y_0$")
    ax_drift.set_title("drift dimension $y_1$")
    for ax in (ax_periodic, ax_drift):
        ax.set_xlabel("t")
    ax_periodic.legend(fontsize=8, loc="lower left")


def plot_mse_bars(ax, per_seed: dict, methods=METHODS, title: str = ""):
    """Bars of the mean over seeds of each method's held-out MSE, the seeds as dots.

    ``per_seed[method]`` is a list of per-seed mean MSEs.
    """
    x = np.arange(len(methods))
    means = [float(np.mean(per_seed[m])) for m in methods]
    ax.bar(x, means, color=[f"C{i}" for i in range(len(methods))], alpha=0.7)
    for i, m in enumerate(methods):
        ax.plot(np.full(len(per_seed[m]), x[i]), per_seed[m], "k.", ms=6)
    ax.set_xticks(x, methods, rotation=20, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("held-out MSE")
    ax.set_title(title)
