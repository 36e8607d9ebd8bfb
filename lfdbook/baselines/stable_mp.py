"""Stable Motion Primitives, a compact re-implementation of the Table 4.1 baseline.

Thesis Section 4.4.3 compares CNEP with Stable MP (Pérez-Dattari & Kober, "Stable Motion
Primitives via Imitation and Contrastive Learning", IEEE T-RO 2023; reference [93] of the
thesis), which the thesis author ran from its authors' public code.  This module is our own short
PyTorch version of the same idea, written to plug into
:func:`lfdbook.evaluation.protocols.evaluate_via_point_tests`.

The model
---------
A first-order discrete-time dynamical system on a state ``x`` is built from three parts:

* an **encoder** ``psi(x, e_k)`` (an MLP; ``e_k`` is the one-hot code of skill ``k``) maps the
  state to a latent vector ``z``;
* a fixed, stable **latent system** ``z_{n+1} = z_n + alpha (z*_k - z_n)`` with
  ``0 < alpha < 1`` and the latent goal ``z*_k = psi(x_goal, e_k)``: every latent trajectory
  contracts to ``z*_k`` by the factor ``(1 - alpha)`` per step;
* a **decoder** ``phi(z)`` (an MLP) maps the latent vector to a state velocity, and the task
  system steps ``x_{n+1} = clip_box(x_n + sigma_v * (phi(psi(x_n, e_k)) - phi(z*_k)))``; the
  clipping to a box around the data (as the original's "saturated" transitions) makes the box
  a set the system never leaves.

Training combines two losses, as the original does.

* **Imitation** (multi-step behavioural cloning): from a state ``x_0`` of a demonstration the
  task system is rolled out ``H`` steps and compared with the next ``H`` demonstrated states,
  ``L_im = mean_{b, j, d} (x_hat_j - x_j)^2``.
* **Stability** (contrastive): for states ``x_0`` drawn uniformly from the box, with one task
  step ``x_1``, the encoding of ``x_1`` is pulled towards where the latent system would be,
  ``z_L = psi(x_0) + alpha (z* - psi(x_0))``, and pushed at least a margin ``m`` away from
  ``psi(x_0)`` (where it came from):
  ``L_st = mean_b [1/2 ||psi(x_1) - z_L||^2 + 1/2 max(0, m - ||psi(x_1) - psi(x_0)||)^2]``.
  When the encoded task trajectories follow the contracting latent system, the task system
  converges to the goal; the push term keeps the encoder from collapsing every state onto one
  latent point, which would satisfy the pull term trivially.

The total loss is ``L_im + w_st L_st``, minimised with Adam (cosine-decayed learning rate,
gradient norm clipped) on batches of demonstration windows and box samples drawn by a seeded
``torch.Generator``; every loss is computed for the whole batch in tensor operations (the only
Python loop is over the ``H`` steps of a rollout).  ``w_st = 0.5`` matches the original's
default weight 0.93, whose contrastive loss averages pull and push terms over twice the batch.

Budget: the defaults (2 hidden layers of 64 with LayerNorm and GELU, latent size 64,
``H = 10``, batch 128, 3000 iterations, model selection every 250) take about a minute of one
CPU thread for 128 trajectories of 200 steps (55 s measured; the cost of an iteration hardly
depends on the data size); :meth:`StableMP.fit` records the wall time in
``history_["wall_s"]``.  On the bimodal protocol of Table 4.1 (128 training trajectories, 50
via-point tests) seeds 0, 1 and 2 give a mean absolute deviation of 0.014, 0.015 and 0.014
(the thesis reports 0.017).

Stability is learned, not guaranteed: it holds as far as the contrastive loss is met on the
box.  At this budget some seeds leave spurious attractors for starts far from the data (seed 1
of the bimodal set: about a quarter of uniform box starts of one skill stall near ``t = 0.2``,
while seed 0 brings every such start to the goal).  The model selection looks at the
demonstrations' rollouts only, not at attractors elsewhere in the box.

Deviations from the original (all deliberate)
---------------------------------------------
1. **State.**  The original learns positions (and velocities, for its second-order variant) in
   a 2-D/3-D workspace.  Table 4.1 has time-indexed 1-D trajectories ``y(t)``, so the state here
   is ``s = (t, y)``: the phase is an ordinary, learned coordinate of a first-order system and
   each demonstration becomes a path in the ``(t, y)`` plane that ends at its goal
   ``(t_end, y(t_end))``.
2. **Goal-relative coordinates.**  The original learns one goal per skill (the end point of its
   demonstrations) in a state space normalised to a box.  Here the encoder sees the normalised
   goal-relative state ``x = (s - g) / sigma_s`` (``sigma_s``: the largest ``|s - g|`` of the
   training data, per dimension), so the goal is an input: any end point, e.g. a conditioning
   point, is a valid goal, and ``z*_k = psi(0, e_k)``.  The box is the range of ``x`` over the
   data, widened by ``box_margin`` of that range on each side.
3. **Exact equilibrium.**  The velocity subtracts ``phi(z*_k)``, so it is zero at the goal by
   construction; in the original the goal is an equilibrium only as far as the losses make it
   one.  ``sigma_v`` is the largest step of the demonstrations per dimension (the original
   scales velocities by their min/max over the data).
4. **Rest at the goal.**  The demonstrations here end in motion (a sinusoid at ``t = 1``), while
   a first-order system must come to rest at its goal, so each training demonstration is
   extended by ``H`` copies of its last state before windows are drawn.
5. **Latent gain.**  A fixed scalar ``alpha`` (the simplest stable latent system); the
   original's default learns state-dependent gains in ``[0, alpha_max]``.
6. **Smaller and simpler.**  Two hidden layers of 64 (the original: three of 300), Adam with a
   cosine schedule and gradient clipping (the original: AdamW with weight decay at a constant
   rate), a stability window of one step (as the original's multi-skill defaults), no samples of
   interpolated skill codes, and a few thousand iterations (the original: tens of thousands on
   a GPU).  Model selection: every ``select_every`` iterations all training demonstrations are
   rolled out from their starts to their goals and the weights with the lowest mean absolute
   deviation are kept (the original also keeps its best model by periodic evaluation, with
   demonstration errors and spurious attractors as its criteria).
7. **Skills and conditioning.**  The skill input is the mode label of each demonstration in
   training (``demos.labels``; one skill when there are none).  At test time the label is
   unknown, so :meth:`StableMP.predict` rolls out *every* skill and keeps the one whose path
   passes closest (summed squared distance in ``y``) to the conditioning points.  The goal is
   the conditioning point at the final training time ``t_end`` (when there is one, else the
   skill's mean end point) and the start is the point at the first training time (when there is
   one, else the goal plus the skill's mean goal-relative start).  An intermediate via point thus
   only chooses the skill; the original has no other way to condition on it either.
8. **Read-out.**  The output is the rollout's path in the ``(t, y)`` plane read at the query
   times (linear interpolation in the learned time coordinate, made non-decreasing), so a
   rollout that runs slightly slower or faster than the demonstrations is still read where it
   is in time.  The rollout runs ``rollout_factor`` times the demonstration length.

Shapes: demonstrations ``(n_demos, n_steps, d_y)``; the state has ``d_s = 1 + d_y``
coordinates; :meth:`StableMP.rollout` returns ``(n_steps + 1, batch, d_s)`` absolute states.
"""

from __future__ import annotations

import copy
import math
import time

import numpy as np
import torch
from torch import nn

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.seeding import check_seed
from lfdbook.validation import (
    as_array,
    check_positive_float,
    check_positive_int,
    check_unit_interval,
)

__all__ = ["StableMP"]


def _mlp(n_in: int, width: int, n_hidden: int, n_out: int) -> nn.Sequential:
    """``n_hidden`` hidden layers ``Linear -> LayerNorm -> GELU`` and a linear output layer."""
    layers: list[nn.Module] = []
    for i in range(n_hidden):
        layers += [nn.Linear(n_in if i == 0 else width, width), nn.LayerNorm(width), nn.GELU()]
    layers.append(nn.Linear(width if n_hidden else n_in, n_out))
    return nn.Sequential(*layers)


class _LatentDynamics(nn.Module):
    """Encoder ``psi`` and decoder ``phi`` of the neural dynamical system (module docstring).

    The encoder's first layer on ``[x, e_k]`` is split into ``W_x x + b_k`` with ``b_k`` the
    column of ``W_e`` that the one-hot code picks: the same function, without rebuilding the
    concatenated input at every step of a rollout.
    """

    def __init__(self, d_state: int, n_skills: int, width: int, n_hidden: int, latent_dim: int):
        super().__init__()
        self.d_state, self.n_skills = d_state, n_skills
        mlp = _mlp(d_state, width, n_hidden, latent_dim)
        self.encoder_in, self.encoder_rest = mlp[0], mlp[1:]
        self.skill_bias = nn.Embedding(n_skills, mlp[0].out_features)
        nn.init.zeros_(self.skill_bias.weight)
        self.decoder = _mlp(latent_dim, width, n_hidden, d_state)

    def encode(self, x: torch.Tensor, skill_bias: torch.Tensor) -> torch.Tensor:
        """``psi(x, e_k)`` for states ``x`` (B, d_s) and ``skill_bias = self.skill_bias(k)``."""
        return self.encoder_rest(self.encoder_in(x) + skill_bias)

    def goals(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Latent goals ``z*_k = psi(0, e_k)`` (K, L) and their decodings ``phi(z*_k)`` (K, d_s)."""
        bias = self.skill_bias(torch.arange(self.n_skills))
        z_goal = self.encode(torch.zeros(self.n_skills, self.d_state), bias)
        return z_goal, self.decoder(z_goal)


class StableMP:
    """Stable Motion Primitives on time-indexed trajectories (thesis Section 4.4.3, Table 4.1).

    Parameters
    ----------
    width, n_hidden, latent_dim
        Hidden-layer width and count of the encoder and the decoder, and the latent size.
    alpha
        Gain of the latent system ``z <- z + alpha (z* - z)``, in (0, 1).
    window
        ``H``: steps of each imitation rollout.
    batch_size
        Demonstration windows (and, as many, box samples) per iteration.
    stability_weight, margin
        ``w_st`` and the push margin ``m`` of the contrastive stability loss.
    box_margin
        The box (where stability samples are drawn and every step is clipped) widens the range
        of the normalised goal-relative data by this fraction on each side.
    lr, lr_final_fraction
        Adam's learning rate, decayed along a cosine to ``lr * lr_final_fraction`` at the last
        iteration.
    grad_clip
        Largest gradient norm per step (``None``: no clipping); long rollouts can give rare
        large gradients.
    rollout_factor
        Prediction rolls out ``rollout_factor * (n_steps - 1)`` steps (module docstring, 8).
    select_every
        Every ``select_every`` iterations (and at the end) the whole training set is rolled
        out from its starts to its goals and scored by mean absolute deviation; the best
        weights are kept.  ``None`` keeps the final weights.

    Attributes (after :meth:`fit`)
    ------------------------------
    skill_labels_
        The label of each skill index (``[0]`` for unlabelled demonstrations).
    history_
        ``{"imitation", "stability"}`` losses per iteration, the training ``"wall_s"``, and
        the model selection's ``"rollout_iters"``, ``"rollout_mad"`` and ``"best_iter"``.
    """

    def __init__(self, *, width: int = 64, n_hidden: int = 2, latent_dim: int = 64,
                 alpha: float = 0.02, window: int = 10, batch_size: int = 128,
                 stability_weight: float = 0.5, margin: float = 0.01, box_margin: float = 0.3,
                 lr: float = 1e-3, lr_final_fraction: float = 0.05,
                 grad_clip: float | None = 1.0, rollout_factor: float = 2.0,
                 select_every: int | None = 250):
        self.width = check_positive_int("width", width)
        self.n_hidden = check_positive_int("n_hidden", n_hidden, minimum=0)
        self.latent_dim = check_positive_int("latent_dim", latent_dim)
        self.alpha = check_positive_float("alpha", alpha)
        if self.alpha >= 1:
            raise ValueError(f"alpha must lie in (0, 1) for a contracting latent system, "
                             f"got {alpha}")
        self.window = check_positive_int("window", window)
        self.batch_size = check_positive_int("batch_size", batch_size)
        self.stability_weight = check_positive_float("stability_weight", stability_weight,
                                                     allow_zero=True)
        self.margin = check_positive_float("margin", margin, allow_zero=True)
        self.box_margin = check_positive_float("box_margin", box_margin, allow_zero=True)
        self.lr = check_positive_float("lr", lr)
        self.lr_final_fraction = check_positive_float("lr_final_fraction", lr_final_fraction,
                                                      allow_zero=True)
        self.grad_clip = None if grad_clip is None else check_positive_float("grad_clip",
                                                                             grad_clip)
        self.rollout_factor = check_positive_float("rollout_factor", rollout_factor)
        if self.rollout_factor < 1:
            raise ValueError(f"rollout_factor must be at least 1, got {rollout_factor}")
        self.select_every = (None if select_every is None
                             else check_positive_int("select_every", select_every))
        self.net_: _LatentDynamics | None = None

    # -- training --------------------------------------------------------------------------
    def _prepare(self, demos: Demonstrations) -> None:
        """Skills, normalisation and the per-skill start/end statistics of ``demos``."""
        labels = np.zeros(demos.n_demos, int) if demos.labels is None else demos.labels
        self.skill_labels_, skill = np.unique(labels, return_inverse=True)
        self.t_ = demos.t.copy()
        self.d_y_ = demos.d_y
        states = np.concatenate(
            [np.broadcast_to(demos.t[None, :, None], (demos.n_demos, demos.n_steps, 1)),
             demos.Y], axis=-1)                                      # (N, T, d_s)
        rel = states - states[:, -1:]                                # goal-relative
        scale = np.abs(rel).max(axis=(0, 1))
        self.state_scale_ = np.where(scale > 1e-8, scale, 1.0)
        x = rel / self.state_scale_
        # rest at the goal (deviation 4): H copies of the last (all-zero) relative state
        x = np.concatenate([x, np.repeat(x[:, -1:], self.window, axis=1)], axis=1)
        step = np.abs(np.diff(x, axis=1)).max(axis=(0, 1))
        self.vel_scale_ = np.where(step > 1e-8, step, 1.0)
        lo, hi = x.min(axis=(0, 1)), x.max(axis=(0, 1))
        pad = self.box_margin * (hi - lo)
        self.box_ = np.stack([lo - pad, hi + pad])
        k = len(self.skill_labels_)
        counts = np.bincount(skill, minlength=k)[:, None]
        self.mean_rel_start_ = np.stack(                             # (K, d_y), absolute units
            [np.bincount(skill, rel[:, 0, 1 + d], minlength=k) for d in range(demos.d_y)],
            axis=1) / counts
        self.mean_end_ = np.stack(
            [np.bincount(skill, demos.Y[:, -1, d], minlength=k) for d in range(demos.d_y)],
            axis=1) / counts
        self._starts, self._goals, self._Y = states[:, 0], states[:, -1], demos.Y
        self._skill_np = skill
        self._windows = torch.as_tensor(x, dtype=torch.float32)
        self._skill = torch.as_tensor(skill, dtype=torch.long)
        self._vel_scale = torch.as_tensor(self.vel_scale_, dtype=torch.float32)
        self._box = torch.as_tensor(self.box_, dtype=torch.float32)

    def _step(self, x: torch.Tensor, bias: torch.Tensor,
              dec_goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One task-system step from normalised states ``x`` (B, d_s); returns (z, x_next).

        ``bias`` is the skill term of the encoder, ``dec_goal`` the skill's ``phi(z*_k)``; the
        next state is clipped to the box, which the system thus never leaves.
        """
        z = self.net_.encode(x, bias)
        x_next = x + self._vel_scale * (self.net_.decoder(z) - dec_goal)
        return z, torch.clamp(x_next, self._box[0], self._box[1])

    def _losses(self, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
        """Imitation and stability losses of one batch.

        Draw order from ``generator``: demonstration indices, window starts, box samples, box
        skills.
        """
        n_demos, n_padded, d_s = self._windows.shape
        n_steps = n_padded - self.window
        z_goal, dec_goal = self.net_.goals()

        # imitation: H-step rollouts from random demonstration states
        demo = torch.randint(n_demos, (self.batch_size,), generator=generator)
        start = torch.randint(n_steps, (self.batch_size,), generator=generator)
        steps = start[:, None] + torch.arange(self.window + 1)[None, :]
        target = self._windows[demo[:, None], steps]                 # (B, H + 1, d_s)
        skill = self._skill[demo]
        bias, goal_velocity = self.net_.skill_bias(skill), dec_goal[skill]
        x = target[:, 0]
        imitation = x.new_zeros(())
        for j in range(1, self.window + 1):
            _, x = self._step(x, bias, goal_velocity)
            imitation = imitation + ((x - target[:, j]) ** 2).mean()
        imitation = imitation / self.window

        # stability: one task step from box samples must follow the contracting latent system
        u = torch.rand(self.batch_size, d_s, generator=generator)
        x0 = self._box[0] + u * (self._box[1] - self._box[0])
        skill0 = torch.randint(self.net_.n_skills, (self.batch_size,), generator=generator)
        bias0 = self.net_.skill_bias(skill0)
        z0, x1 = self._step(x0, bias0, dec_goal[skill0])
        z1 = self.net_.encode(x1, bias0)
        z_latent = z0 + self.alpha * (z_goal[skill0] - z0)
        pull = 0.5 * ((z1 - z_latent) ** 2).sum(-1)
        push = 0.5 * torch.relu(self.margin - (z1 - z0).norm(dim=-1)) ** 2
        return imitation, (pull + push).mean()

    def fit(self, demos: Demonstrations, n_iters: int = 3000, seed: int = 0,
            progress: bool = False) -> StableMP:
        """Train on ``demos`` (labels, when present, are the skills).

        Parameters
        ----------
        demos
            Training demonstrations without context.
        n_iters
            Adam iterations.
        seed
            Seeds the initial weights and the batch sampler (global RNG state is left alone;
            the sampler's draw order is that of ``_losses``).
        progress
            Show a tqdm bar.
        """
        if not isinstance(demos, Demonstrations):
            raise TypeError(f"demos must be a Demonstrations, got {type(demos).__name__}")
        if demos.context is not None:
            raise ValueError("StableMP takes no task context; pass demonstrations without one")
        n_iters = check_positive_int("n_iters", n_iters)
        seed = check_seed(seed)
        self._prepare(demos)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.net_ = _LatentDynamics(1 + demos.d_y, len(self.skill_labels_), self.width,
                                        self.n_hidden, self.latent_dim)
        generator = torch.Generator().manual_seed(seed)
        optimizer = torch.optim.Adam(self.net_.parameters(), lr=self.lr)
        final = self.lr_final_fraction
        schedule = torch.optim.lr_scheduler.LambdaLR(
            optimizer, lambda i: final + (1 - final) * 0.5 * (1 + math.cos(math.pi * i / n_iters)))
        history: dict[str, list] = {"imitation": [], "stability": [], "rollout_iters": [],
                                    "rollout_mad": []}
        best_mad, best_iter, best_state = np.inf, n_iters, None

        from tqdm import tqdm

        t0 = time.perf_counter()
        for i in tqdm(range(n_iters), disable=not progress, desc="StableMP", ncols=100):
            imitation, stability = self._losses(generator)
            loss = imitation + self.stability_weight * stability
            if not torch.isfinite(loss):
                raise FloatingPointError(f"the loss became {float(loss)} at iteration {i}; "
                                         "lower the learning rate")
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if self.grad_clip is not None:
                nn.utils.clip_grad_norm_(self.net_.parameters(), self.grad_clip)
            optimizer.step()
            schedule.step()
            history["imitation"].append(float(imitation.detach()))
            history["stability"].append(float(stability.detach()))
            done = i + 1
            if self.select_every and (done % self.select_every == 0 or done == n_iters):
                mad = self._training_rollout_mad()
                history["rollout_iters"].append(done)
                history["rollout_mad"].append(mad)
                if mad < best_mad:
                    best_mad, best_iter = mad, done
                    best_state = copy.deepcopy(self.net_.state_dict())
        if best_state is not None:
            self.net_.load_state_dict(best_state)
        self.history_ = {**history, "best_iter": best_iter, "wall_s": time.perf_counter() - t0}
        return self

    def _training_rollout_mad(self) -> float:
        """Mean absolute deviation of full rollouts of the training demonstrations.

        Each demonstration is rolled out from its own start to its own goal with its skill and
        read at the training times, as :meth:`predict` reads a rollout.
        """
        n_steps = int(np.ceil(self.rollout_factor * (len(self.t_) - 1)))
        paths = self._rollout_indexed(self._starts, self._goals, self._skill_np, n_steps)
        return float(np.abs(self._read_paths(paths, self.t_) - self._Y).mean())

    # -- generation ------------------------------------------------------------------------
    def _check_fitted(self) -> None:
        if self.net_ is None:
            raise RuntimeError("call fit(demos) before rollout or predict")

    def _skill_index(self, skill) -> np.ndarray:
        """Skill labels (scalar or (B,)) -> skill indices, with an error for unknown labels."""
        labels = np.atleast_1d(np.asarray(skill))
        if labels.ndim != 1 or not np.issubdtype(labels.dtype, np.integer):
            raise TypeError(f"skill must be an integer label or a 1-D array of them, got "
                            f"{skill!r}")
        idx = np.searchsorted(self.skill_labels_, labels)
        idx = np.clip(idx, 0, len(self.skill_labels_) - 1)
        if np.any(self.skill_labels_[idx] != labels):
            raise ValueError(f"skill must be one of the training labels "
                             f"{self.skill_labels_.tolist()}, got {labels.tolist()}")
        return idx

    def rollout(self, start, goal, skill, n_steps: int) -> np.ndarray:
        """Run the learned system ``n_steps`` steps from absolute states ``(t, y)``.

        Parameters
        ----------
        start, goal
            ``(B, 1 + d_y)`` start and goal states (time first).
        skill
            A label or ``(B,)`` labels of the training skills.
        n_steps
            Number of steps.

        Returns
        -------
        numpy.ndarray
            ``(n_steps + 1, B, 1 + d_y)`` states, the start first.
        """
        self._check_fitted()
        d_s = 1 + self.d_y_
        start = as_array("start", start, ndim=2, last_dim=d_s)
        goal = as_array("goal", goal, ndim=2, last_dim=d_s)
        if goal.shape != start.shape:
            raise ValueError(f"goal must have the shape of start {start.shape}, got {goal.shape}")
        n_steps = check_positive_int("n_steps", n_steps)
        idx = self._skill_index(skill)
        if len(idx) == 1:
            idx = np.repeat(idx, len(start))
        if len(idx) != len(start):
            raise ValueError(f"skill must be one label or {len(start)} labels, got {len(idx)}")
        return self._rollout_indexed(start, goal, idx, n_steps)

    def _rollout_indexed(self, start: np.ndarray, goal: np.ndarray, idx: np.ndarray,
                         n_steps: int) -> np.ndarray:
        """:meth:`rollout` for checked ``(B, d_s)`` arrays and skill indices ``idx`` (B,)."""
        skill_t = torch.as_tensor(idx, dtype=torch.long)
        x = torch.as_tensor((start - goal) / self.state_scale_, dtype=torch.float32)
        path = [x]
        with torch.no_grad():
            _, dec_goal = self.net_.goals()
            bias, goal_velocity = self.net_.skill_bias(skill_t), dec_goal[skill_t]
            for _ in range(n_steps):
                _, x = self._step(x, bias, goal_velocity)
                path.append(x)
        states = torch.stack(path).double().numpy() * self.state_scale_ + goal[None]
        states[0] = start  # exactly, without the float32 round trip
        return states

    @staticmethod
    def _read_paths(paths: np.ndarray, times: np.ndarray) -> np.ndarray:
        """``y`` of ``(S + 1, B, d_s)`` paths at ``times`` (Q,), along their own time: (B, Q, d_y).
        """
        tp = np.maximum.accumulate(paths[:, :, 0], axis=0).T        # (B, S + 1), non-decreasing
        yp = paths[:, :, 1:].transpose(1, 0, 2)                      # (B, S + 1, d_y)
        n = tp.shape[1]
        # first step at or after each query time (searchsorted for every path at once)
        j = np.clip((tp[:, :, None] < times[None, None, :]).sum(axis=1), 1, n - 1)  # (B, Q)
        rows = np.arange(len(tp))[:, None]
        t0, t1 = tp[rows, j - 1], tp[rows, j]
        gap = t1 - t0
        w = np.clip((times[None, :] - t0) / np.where(gap > 0, gap, 1.0), 0.0, 1.0)
        w = np.where(gap > 0, w, 1.0)[:, :, None]
        return yp[rows, j - 1] * (1 - w) + yp[rows, j] * w

    def _checked_points(self, obs_t, obs_y) -> tuple[np.ndarray, np.ndarray]:
        obs_t = check_unit_interval("obs_t", as_array("obs_t", obs_t, ndim=1))
        obs_y = as_array("obs_y", obs_y, ndim=2, last_dim=self.d_y_)
        if len(obs_y) != len(obs_t):
            raise ValueError(f"obs_y must have one row per time of obs_t ({len(obs_t)}), got "
                             f"{len(obs_y)}")
        return obs_t, obs_y

    def _endpoints(self, obs_t: np.ndarray, obs_y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The ``(K, 1 + d_y)`` start and goal of every skill's rollout for checked points."""
        k = len(self.skill_labels_)
        half_step = 0.5 * np.diff(self.t_).min()
        at_end = np.flatnonzero(np.abs(obs_t - self.t_[-1]) <= half_step)
        at_start = np.flatnonzero(np.abs(obs_t - self.t_[0]) <= half_step)
        goal_y = (np.repeat(obs_y[at_end[-1]][None], k, axis=0) if len(at_end)
                  else self.mean_end_)
        start_y = (np.repeat(obs_y[at_start[0]][None], k, axis=0) if len(at_start)
                   else goal_y + self.mean_rel_start_)
        goal = np.column_stack([np.full(k, self.t_[-1]), goal_y])
        start = np.column_stack([np.full(k, self.t_[0]), start_y])
        return start, goal

    @property
    def _rollout_steps(self) -> int:
        return int(np.ceil(self.rollout_factor * (len(self.t_) - 1)))

    def candidate_paths(self, obs_t, obs_y) -> tuple[np.ndarray, np.ndarray]:
        """Rollouts of every skill for the conditioning points (module docstring, 7).

        Returns
        -------
        paths
            ``(S + 1, K, 1 + d_y)`` absolute states, one column per skill.
        cost
            ``(K,)`` summed squared distance of each path to the conditioning points.
        """
        self._check_fitted()
        obs_t, obs_y = self._checked_points(obs_t, obs_y)
        start, goal = self._endpoints(obs_t, obs_y)
        paths = self.rollout(start, goal, self.skill_labels_, self._rollout_steps)
        at_obs = self._read_paths(paths, obs_t)                      # (K, P, d_y)
        return paths, ((at_obs - obs_y[None]) ** 2).sum(axis=(1, 2))

    def predict_many(self, points, query_t) -> np.ndarray:
        """:meth:`predict` (closest skill) for many conditioning sets at once: every skill's
        rollout for every set runs as one batch, so ``N`` tests cost one rollout, not ``N``.

        Parameters
        ----------
        points
            A sequence of ``(obs_t, obs_y)`` pairs, as :meth:`predict` takes them.
        query_t
            ``(Q,)`` times in [0, 1].

        Returns
        -------
        numpy.ndarray
            ``(N, Q, d_y)``, row ``i`` equal to ``predict(*points[i], query_t)``.
        """
        self._check_fitted()
        query_t = check_unit_interval("query_t", as_array("query_t", query_t, ndim=1))
        if isinstance(points, str | bytes) or not hasattr(points, "__len__") or not len(points):
            raise TypeError(f"points must be a non-empty sequence of (obs_t, obs_y) pairs, got "
                            f"{points!r}")
        checked = [self._checked_points(*p) for p in points]
        ends = [self._endpoints(t, y) for t, y in checked]
        k = len(self.skill_labels_)
        start = np.concatenate([s for s, _ in ends])                   # (N K, 1 + d_y)
        goal = np.concatenate([g for _, g in ends])
        idx = np.tile(np.arange(k), len(points))
        paths = self._rollout_indexed(start, goal, idx, self._rollout_steps)  # (S+1, N K, .)
        out = np.empty((len(points), len(query_t), self.d_y_))
        for i, (obs_t, obs_y) in enumerate(checked):
            own = paths[:, i * k:(i + 1) * k]
            cost = ((self._read_paths(own, obs_t) - obs_y[None]) ** 2).sum(axis=(1, 2))
            best = int(np.argmin(cost))
            out[i] = self._read_paths(own[:, best:best + 1], query_t)[0]
        return out

    def choose_skill(self, obs_t, obs_y):
        """The label of the skill whose rollout passes closest to the conditioning points."""
        _, cost = self.candidate_paths(obs_t, obs_y)
        return self.skill_labels_[int(np.argmin(cost))]

    def predict(self, obs_t, obs_y, query_t, skill=None) -> np.ndarray:
        """Generate ``y`` at ``query_t`` given conditioning points ``(obs_t, obs_y)``.

        Parameters
        ----------
        obs_t, obs_y
            ``(P,)`` times in [0, 1] and ``(P, d_y)`` values; the point at the last training
            time is the goal, the one at the first training time the start (module docstring).
        query_t
            ``(Q,)`` times in [0, 1].
        skill
            A training label to force that skill; by default the closest skill is chosen.

        Returns
        -------
        numpy.ndarray
            ``(Q, d_y)``.
        """
        self._check_fitted()
        query_t = check_unit_interval("query_t", as_array("query_t", query_t, ndim=1))
        if skill is not None and np.ndim(skill) != 0:
            raise TypeError(f"skill must be one integer label, got {skill!r}")
        paths, cost = self.candidate_paths(obs_t, obs_y)
        k = int(np.argmin(cost)) if skill is None else int(self._skill_index(skill)[0])
        return self._read_paths(paths[:, k:k + 1], query_t)[0]
