"""The training engine: context/target sampling, ``fit``, validation, checkpoints and resume.

Each iteration draws ``batch_size`` demonstrations; for each one a random permutation of its time
steps gives ``n`` observations and ``m`` targets, disjoint, with ``n`` uniform in ``[1, n_max]``
and ``m`` uniform in ``[1, m_max]`` *per sample*.  Batches are padded to ``n_max`` / ``m_max`` and
masks mark the valid slots, so one batch mixes context sizes without Python loops.

``fit`` runs Adam, shows a progress bar with the loss, validates every ``val_every`` iterations
on fixed validation batches (MSE of the predicted mean; the argmax expert for CNEP), keeps the
best weights, records a :class:`History`, and writes checkpoints from which a later call with
``resume=True`` continues *exactly* (model, optimiser and sampler state are all saved).

Checkpoints are two files: ``<name>.pt`` (tensors only, loaded with ``weights_only=True``) and
``<name>.json`` (the model's constructor arguments).
"""

from __future__ import annotations

import copy
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from torch import nn

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.jsonfile import read_versioned, write_versioned
from lfdbook.models.cnp import Batch
from lfdbook.models.registry import build_model
from lfdbook.seeding import check_seed
from lfdbook.validation import check_positive_float, check_positive_int

__all__ = [
    "ContextTargetSampler", "History", "cosine_schedule", "fit", "load_model", "save_checkpoint",
]


class ContextTargetSampler:
    """Draws :class:`~lfdbook.models.cnp.Batch` es from a :class:`Demonstrations` set (see the
    module doc)."""

    def __init__(self, demos: Demonstrations, *, batch_size: int, n_max: int, m_max: int,
                 shared_times: bool = False, sizes_per_batch: bool = False, obs_noise=None):
        if not isinstance(demos, Demonstrations):
            raise TypeError(f"demos must be a Demonstrations, got {type(demos).__name__}")
        self.batch_size = check_positive_int("batch_size", batch_size)
        self.n_max = check_positive_int("n_max", n_max)
        self.m_max = check_positive_int("m_max", m_max)
        if self.n_max + self.m_max > demos.n_steps:
            raise ValueError(f"n_max + m_max = {self.n_max + self.m_max} exceeds the "
                             f"{demos.n_steps} time steps: observations and targets are disjoint")
        self.Y = torch.from_numpy(demos.Y).float()
        self.t = torch.from_numpy(demos.t).float()
        self.context = None if demos.context is None else torch.from_numpy(demos.context).float()
        self.n_demos, self.n_steps = demos.n_demos, demos.n_steps
        self.shared_times = bool(shared_times)
        self.sizes_per_batch = bool(sizes_per_batch) or self.shared_times
        self.obs_noise = None
        if obs_noise is not None:  # per-dimension std of Gaussian noise on the observations only
            noise = torch.as_tensor(obs_noise, dtype=torch.float32).reshape(-1)
            if noise.numel() == 1:
                noise = noise.expand(demos.d_y).clone()
            if noise.numel() != demos.d_y or not torch.isfinite(noise).all() or \
                    (noise < 0).any():
                raise ValueError(f"obs_noise must be one non-negative std or {demos.d_y} of "
                                 f"them, got {obs_noise!r}")
            self.obs_noise = noise if (noise > 0).any() else None

    def _gamma(self, traj, idx):
        if self.context is None:
            return None
        if self.context.ndim == 2:
            return self.context[traj][:, None, :].expand(-1, idx.shape[1], -1)
        return self.context[traj[:, None], idx]

    def sample(self, generator: torch.Generator) -> Batch:
        b, n_max, m_max = self.batch_size, self.n_max, self.m_max
        traj = torch.randint(self.n_demos, (b,), generator=generator)
        perm = torch.rand(1 if self.shared_times else b, self.n_steps,
                          generator=generator).argsort(dim=1).expand(b, -1)
        sizes = 1 if self.sizes_per_batch else b
        n = torch.randint(1, n_max + 1, (sizes,), generator=generator).expand(b)
        m = torch.randint(1, m_max + 1, (sizes,), generator=generator).expand(b)
        obs_idx, tgt_idx = perm[:, :n_max], perm[:, n_max:n_max + m_max]
        rows = traj[:, None]
        obs_y = self.Y[rows, obs_idx]
        if self.obs_noise is not None:  # the targets stay clean: learn to steer back
            obs_y = obs_y + self.obs_noise * torch.randn(obs_y.shape, generator=generator)
        return Batch(
            obs_t=self.t[obs_idx].unsqueeze(-1), obs_y=obs_y,
            obs_mask=torch.arange(n_max) < n[:, None],
            query_t=self.t[tgt_idx].unsqueeze(-1), query_y=self.Y[rows, tgt_idx],
            query_mask=torch.arange(m_max) < m[:, None],
            obs_gamma=self._gamma(traj, obs_idx), query_gamma=self._gamma(traj, tgt_idx),
            traj=traj,
        )


@dataclass
class History:
    """What :func:`fit` recorded; plain lists so it saves as JSON and in checkpoints."""

    iters: list[int] = field(default_factory=list)
    loss: list[float] = field(default_factory=list)
    parts: dict[str, list[float]] = field(default_factory=dict)
    wall_s: list[float] = field(default_factory=list)
    val_iters: list[int] = field(default_factory=list)
    val_mse: list[float] = field(default_factory=list)
    best_iter: int = -1
    best_val_mse: float = math.inf

    def to_dict(self) -> dict:
        return asdict(self)


def _validation_mse(model, batches) -> float:
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            total, count = 0.0, 0.0
            for batch in batches:
                err = (model.predict_batch(batch) - batch.query_y) ** 2
                w = batch.query_mask.to(err.dtype).unsqueeze(-1)
                total += float((err * w).sum())
                count += float(w.sum()) * err.shape[-1]
    finally:
        model.train(was_training)
    return total / count


def cosine_schedule(final_fraction: float = 0.05) -> Callable[[int, int], float]:
    """Learning-rate factor decaying from 1 to ``final_fraction`` along a half cosine."""
    def factor(i: int, n_iters: int) -> float:
        return final_fraction + (1 - final_fraction) * 0.5 * (1 + math.cos(math.pi * i / n_iters))
    return factor


def fit(
    model: nn.Module,
    train: Demonstrations,
    val: Demonstrations | None = None,
    *,
    n_iters: int,
    batch_size: int = 32,
    n_max: int = 10,
    m_max: int = 10,
    shared_times: bool = False,
    sizes_per_batch: bool = False,
    lr: float = 3e-4,
    seed: int = 0,
    lr_schedule: Callable[[int, int], float] | None = None,
    val_every: int = 500,
    val_batches: int = 8,
    log_every: int = 25,
    checkpoint: str | Path | None = None,
    checkpoint_every: int | None = None,
    resume: bool = False,
    restore_best: bool = True,
    callback: Callable[[int, nn.Module, History], bool] | None = None,
    callback_every: int = 100,
    progress: bool = True,
    obs_noise=None,
) -> History:
    """Train ``model`` (a CNMP, PEMP or CNEP) on ``train`` with Adam.

    Parameters
    ----------
    n_iters
        Total number of iterations (with ``resume``, including those already done).
    batch_size, n_max, m_max
        Trajectories per batch and the largest numbers of observations / targets per sample.
    shared_times
        Draw one set of observation/target times (and one n, m) for the whole batch instead of
        independent ones per sample.  Each batch then shows fewer distinct contexts, which
        slows a CNMP down (off by default), but a CNEP's gate can no longer balance its experts
        by context size or position and has to split the batch by the values: on the bimodal
        set this is what makes the gate route by mode (see
        :mod:`lfdbook.chapters.cnp_from_scratch`).
    sizes_per_batch
        Draw one ``n`` and one ``m`` per batch (times still per sample), as the thesis author's
        sampler did, instead of one per sample.
    lr, lr_schedule
        Adam's learning rate and an optional factor ``f(i, n_iters)`` (e.g.
        :func:`cosine_schedule`); stateless, so resuming is exact.
    seed
        Seeds the batch sampler (the model's initial weights are the caller's: seed before
        constructing it, e.g. with :func:`lfdbook.seeding.seed_everything`).
    val, val_every, val_batches
        Validation set, how often to validate, and how many fixed batches to use.
    checkpoint, checkpoint_every, resume
        Where to write checkpoints (``<name>.pt`` + ``<name>.json``), how often (and always at
        the end), and whether to continue from an existing checkpoint.
    restore_best
        Finish with the weights of the best validation score (when ``val`` is given).
    callback
        ``callback(i, model, history)`` every ``callback_every`` iterations; return True to stop.
    obs_noise
        Standard deviation (one, or one per output dimension) of Gaussian noise added to the
        observations of every training sample, not to its targets: the model learns to predict
        the demonstrated future from slightly wrong current states, which is what a controller
        that conditions on its own state needs (notebook 04d).  ``None`` (default): no noise,
        and the sampler's random stream is exactly as without the option.
    """
    n_iters = check_positive_int("n_iters", n_iters)
    check_positive_float("lr", lr)
    seed = check_seed(seed)
    val_every = check_positive_int("val_every", val_every)
    log_every = check_positive_int("log_every", log_every)
    sampler = ContextTargetSampler(train, batch_size=batch_size, n_max=n_max, m_max=m_max,
                                   shared_times=shared_times, sizes_per_batch=sizes_per_batch,
                                   obs_noise=obs_noise)
    if train.d_y != model.d_y or train.d_gamma != model.d_gamma:
        raise ValueError(f"the model expects d_y={model.d_y}, d_gamma={model.d_gamma}; the "
                         f"demonstrations have d_y={train.d_y}, d_gamma={train.d_gamma}")
    generator = torch.Generator().manual_seed(seed)
    # the fused kernel updates all parameters in one call: ~15% faster steps for these small nets
    optimizer = torch.optim.Adam(model.parameters(), lr=lr, fused=True)
    history = History()
    best_state = None
    start = 0

    val_set = []
    if val is not None:
        vs = ContextTargetSampler(val, batch_size=max(batch_size, 32), n_max=n_max, m_max=m_max)
        vgen = torch.Generator().manual_seed(seed + 1)
        val_set = [vs.sample(vgen) for _ in range(check_positive_int("val_batches",
                                                                     val_batches))]
    if resume:
        if checkpoint is None:
            raise ValueError("resume=True needs checkpoint=<path>")
        if Path(_pt(checkpoint)).exists():
            state = _load_state(checkpoint)
            _check_config(model, checkpoint)
            model.load_state_dict(state["model"])
            optimizer.load_state_dict(state["optimizer"])
            generator.set_state(state["generator"])
            history = History(**_read_meta(checkpoint)["history"])
            best_state = state.get("best_model")
            start = int(state["iteration"])
    if checkpoint is not None and checkpoint_every is not None:
        checkpoint_every = check_positive_int("checkpoint_every", checkpoint_every)

    from tqdm import tqdm

    bar = tqdm(total=n_iters, initial=start, disable=not progress, desc=type(model).__name__,
               mininterval=float(os.environ.get("TQDM_MININTERVAL", 1)), file=sys.stdout,
               dynamic_ncols=False, ncols=100)
    t0 = time.perf_counter() - (history.wall_s[-1] if history.wall_s else 0.0)
    model.train()
    i = start
    for i in range(start, n_iters):
        if lr_schedule is not None:
            for group in optimizer.param_groups:
                group["lr"] = lr * lr_schedule(i, n_iters)
        batch = sampler.sample(generator)
        loss, parts = model.loss(batch)
        if not torch.isfinite(loss):
            raise FloatingPointError(f"the loss became {float(loss)} at iteration {i}; "
                                     "lower the learning rate or check the data")
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        done = i + 1
        if done % log_every == 0 or done == n_iters:
            history.iters.append(done)
            history.loss.append(float(loss.detach()))
            history.wall_s.append(time.perf_counter() - t0)
            for k, v in parts.items():
                history.parts.setdefault(k, []).append(v)
            bar.set_postfix(loss=f"{float(loss.detach()):.4f}", refresh=False)
        if val_set and (done % val_every == 0 or done == n_iters):
            mse = _validation_mse(model, val_set)
            history.val_iters.append(done)
            history.val_mse.append(mse)
            if mse < history.best_val_mse:
                history.best_val_mse, history.best_iter = mse, done
                best_state = copy.deepcopy(model.state_dict())
        bar.update(1)
        if checkpoint is not None and checkpoint_every and done % checkpoint_every == 0:
            _save_training_state(checkpoint, model, optimizer, generator, history, best_state,
                                 done)
        if callback is not None and done % callback_every == 0 and callback(done, model,
                                                                            history):
            break
    bar.close()
    if checkpoint is not None:
        _save_training_state(checkpoint, model, optimizer, generator, history, best_state,
                             i + 1 if n_iters > start else start)
    if restore_best and best_state is not None:
        model.load_state_dict(best_state)
    return history


# -- checkpoints --------------------------------------------------------------------------------
#: The format of a checkpoint's ``.json`` (header ``"format": "lfdbook.checkpoint/1"``).
_CHECKPOINT_FORMAT = "lfdbook.checkpoint"


def _pt(path) -> Path:
    p = Path(path)
    return p if p.suffix == ".pt" else p.with_name(p.name + ".pt")


def _json(path) -> Path:
    p = _pt(path)
    return p.with_suffix(".json")


def _save_training_state(path, model, optimizer, generator, history, best_state, iteration):
    state = {"model": model.state_dict(), "optimizer": optimizer.state_dict(),
             "generator": generator.get_state(), "iteration": int(iteration)}
    if best_state is not None:
        state["best_model"] = best_state
    _write(path, state, model, history)


def _write(path, state: dict, model, history: History | None):
    pt, js = _pt(path), _json(path)
    pt.parent.mkdir(parents=True, exist_ok=True)
    tmp = pt.with_name(pt.name + ".tmp")
    torch.save(state, tmp)
    tmp.replace(pt)  # never leave a half-written checkpoint behind
    meta = {"config": model.config()}
    if history is not None:
        meta["history"] = history.to_dict()
    write_versioned(js, _CHECKPOINT_FORMAT, 1, meta, version_key=None, indent=1)


def save_checkpoint(path: str | Path, model: nn.Module, history: History | None = None) -> Path:
    """Save ``model`` (state dict) and its constructor config; returns the ``.pt`` path."""
    _write(path, {"model": model.state_dict()}, model, history)
    return _pt(path)


def _load_state(path) -> dict:
    pt = _pt(path)
    if not pt.exists():
        raise FileNotFoundError(f"no checkpoint at {pt}")
    try:
        state = torch.load(pt, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for truncated or foreign files
        raise ValueError(f"checkpoint {pt} is corrupt or not an lfdbook checkpoint: "
                         f"{type(exc).__name__}: {exc}") from None
    if not isinstance(state, dict) or "model" not in state:
        raise ValueError(f"checkpoint {pt} has no model state")
    return state


def _read_meta(path) -> dict:
    """The body of a checkpoint's ``.json`` (config and, when saved, history)."""
    js = _json(path)
    if not js.exists():
        raise FileNotFoundError(f"no checkpoint config at {js}")
    try:
        return read_versioned(js, _CHECKPOINT_FORMAT, 1, version_key=None)
    except ValueError as exc:
        raise ValueError(f"checkpoint config {js} is corrupt: {exc}") from None


def _read_config(path) -> dict:
    meta = _read_meta(path)
    if not isinstance(meta.get("config"), dict):
        raise ValueError(f"checkpoint config {_json(path)} is corrupt: it holds no config")
    return meta["config"]


def _check_config(model, path) -> None:
    cfg = _read_config(path)
    if cfg != model.config():
        raise ValueError(f"checkpoint {_pt(path)} was written by a different model: "
                         f"{cfg} vs {model.config()}")


def load_model(path: str | Path, *, best: bool = False) -> nn.Module:
    """Rebuild a model from a checkpoint (``best=True``: the best-validation weights)."""
    model = build_model(_read_config(path))
    state = _load_state(path)
    weights = state.get("best_model") if best else state["model"]
    if weights is None:
        raise ValueError(f"checkpoint {_pt(path)} holds no best-validation weights")
    try:
        model.load_state_dict(weights)
    except RuntimeError as exc:
        raise ValueError(f"checkpoint {_pt(path)} does not match its config: {exc}") from None
    return model.eval()


# -- the model cache ----------------------------------------------------------------------------
#: The checkpoint's name inside a cache entry of :func:`cached_model` (``model.pt``,
#: ``model.json``).
MODEL_FILE = "model"

#: The modules whose source joins every :func:`cached_model` key (the trainer and, through the
#: registry, every model).
MODEL_SOURCES = ("lfdbook.training", "lfdbook.models.registry")


def model_sources(train: Callable, sources=()) -> list[str]:
    """:data:`MODEL_SOURCES`, ``sources`` and the module that defines ``train`` (when it is an
    ``lfdbook`` module): what :func:`cached_model` digests."""
    if isinstance(sources, str):
        raise TypeError(f"sources must be a sequence of module names, got {sources!r}")
    out = [*MODEL_SOURCES, *sources]
    module = getattr(train, "__module__", None) or ""
    if module == "lfdbook" or module.startswith("lfdbook."):
        out.append(module)
    return sorted(set(out))


def cached_model(name: str, key_parts: dict, train: Callable[[], nn.Module], *, sources=(),
                 cache_dir: str | Path | None) -> nn.Module:
    """``train()`` once for ``key_parts`` and keep the checkpoint; later calls load it.

    Built on :func:`lfdbook.cache.train_or_load`: the entry is the folder
    ``<cache_dir>/<name>-<key>`` holding ``model.pt``/``model.json`` (:func:`save_checkpoint`)
    and ``key.json``.

    Parameters
    ----------
    name
        A readable prefix of the entry's name (e.g. ``"global-cnp"``).
    key_parts
        Everything that determines the trained weights (model config, recipe, iterations, seed,
        a :func:`lfdbook.cache.data_digest` of the data or the arguments that make it...).
    train
        Returns the trained model; it must have a ``config()`` that
        :func:`lfdbook.models.registry.build_model` rebuilds (CNMP, CNEP, PEMP, FFNN).
    sources
        ``lfdbook`` modules whose source (and that of everything they import) joins the key,
        besides :data:`MODEL_SOURCES` and the module that defines ``train``
        (:func:`model_sources`).
    cache_dir
        Where the entry lives; ``None`` trains without caching.
    """
    from lfdbook.cache import train_or_load

    if not callable(train):
        raise TypeError(f"train must be callable, got {type(train).__name__}")
    model = train_or_load(name, key_parts, train,
                          save=lambda folder, m: save_checkpoint(folder / MODEL_FILE, m),
                          load=lambda folder: load_model(folder / MODEL_FILE),
                          sources=model_sources(train, sources), cache_dir=cache_dir)
    return model.eval()
