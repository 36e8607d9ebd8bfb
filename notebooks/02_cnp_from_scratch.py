# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # A Conditional Neural Process from scratch
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * build a CNP's encoder, masked mean and query network by hand and train it on the Gaussian
#   negative log-likelihood;
# * check a hand-built network against `lfdbook.models.cnp.CNMP`, weight for weight;
# * condition a trained CNMP on a few points and read off a trajectory with its uncertainty;
# * force an executed motion through a via point with a PID controller.
#
# **Prerequisites**: [01](01_movement_primitives.ipynb) (movement primitives, via points). Concepts:
# a multi-layer perceptron in PyTorch, gradient descent, the log-likelihood of a Gaussian.
#
# **Time**: `quick` about 3.5 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# Every model in this book — the navigation controllers of Chapter 3, CNEP in Chapter 4, PEMP in
# Chapter 5 — is a variation of one network: the **Conditional Neural Process** (CNP), called a
# Conditional Neural *Movement Primitive* (CNMP) when its input is time. This notebook builds it
# in small pieces, trains it, shows that `lfdbook.models.cnp.CNMP` is exactly the same model, and
# then uses it the way a robot would: condition on a few points, read off a trajectory with its
# uncertainty, and force the executed motion through a via point with a PID controller.
#
# The recipe (thesis Section 4.2.2):
#
# 1. pick a demonstration and split some of its points into **observations** $(t_j, y_j)$ and
#    others into **targets** $t_q$;
# 2. an **encoder** maps each observation to a latent vector, and their **mean** $r$ summarises
#    the trajectory — whatever the number of observations;
# 3. a **query network** maps $[r, t_q]$ to a Gaussian $\mathcal N(\mu_q, \sigma_q^2)$;
# 4. train by minimising the negative log-likelihood of the true $y(t_q)$.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import matplotlib.pyplot as plt
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from lfdbook.chapters.cnp_from_scratch import bimodal_setup, run_bimodal
from lfdbook.control import pid
from lfdbook.data import toy_data
from lfdbook.data.demonstrations import Demonstrations
from lfdbook.models.cnp import CNMP
from lfdbook.profiles import by_profile
from lfdbook.seeding import seed_everything
from lfdbook.training import fit

rng = seed_everything(SEED)
scratch_iters = by_profile(PROFILE, smoke=300, quick=1500, full=3000)
package_iters = by_profile(PROFILE, smoke=5000, quick=20000, full=50000)
print(f"profile {PROFILE}: {scratch_iters} iterations from scratch, {package_iters} with fit()")

# %% [markdown]
# ## Data
#
# One period of a sine per demonstration, $y = a \sin(2\pi t + \varphi)$, with a random
# amplitude $a \in [0.5, 1.5]$ and phase $\varphi \in [0, \pi]$ (`lfdbook.data.toy_data.
# sine_demonstrations`): 64 demonstrations of 100 steps over normalised time $[0, 1]$. One
# observed point cannot separate amplitude from phase; two or three can — a good stage for
# watching a CNP's uncertainty shrink. The container `lfdbook.data.demonstrations.Demonstrations`
# holds them as `(n_demos, n_steps, d_y)` and splits them, under a seed, into training and
# validation sets.

# %%
t, Y = toy_data.sine_demonstrations(64, 100, rng)
demos = Demonstrations(Y, t)
train, val = demos.split(val_fraction=0.25, seed=SEED)
print(train, val, sep="\n")

# %% [markdown]
# ## 1. The encoder
#
# Each observation is the pair $[t_j, y_j]$ (2 numbers). An MLP maps it to a latent vector of
# size 64. Our convention for widths: `(64, 64)` means two hidden layers of 64 units.

# %%
latent = 64
encoder = nn.Sequential(
    nn.Linear(2, 64), nn.ReLU(),
    nn.Linear(64, 64), nn.ReLU(),
    nn.Linear(64, latent),
)
print(encoder)

# %% [markdown]
# ## 2. Aggregation: a mean that ignores padding
#
# Different trajectories in a batch get different numbers of observations. We pad every batch
# to the same size `n_max` and carry a boolean mask; the mean must only count the real slots, so
# padding can never change $r$.

# %%
def masked_mean(h, mask):
    """Mean over dim 1 of h (B, N, D) where mask (B, N) is True."""
    w = mask.float().unsqueeze(-1)
    return (h * w).sum(1) / w.sum(1).clamp_min(1.0)


h = torch.tensor([[[1.0], [3.0], [1000.0]]])
print("mean of 1 and 3, with a padded 1000:", masked_mean(h, torch.tensor([[True, True, False]])))

# %% [markdown]
# ## 3. The query network and the Gaussian head
#
# The query network sees $[r, t_q]$ and outputs two numbers per output dimension: the mean and a
# raw value turned into a standard deviation by $\mathrm{softplus}(\cdot) + 10^{-4}$. The softplus
# keeps $\sigma$ positive and smooth; the floor keeps the likelihood finite when the model becomes
# very sure (the thesis author's log-std and exp variants produced NaNs).

# %%
decoder = nn.Sequential(
    nn.Linear(latent + 1, 64), nn.ReLU(),
    nn.Linear(64, 64), nn.ReLU(),
    nn.Linear(64, 2),
)


def predict_gaussian(encoder, decoder, obs_t, obs_y, obs_mask, query_t):
    r = masked_mean(encoder(torch.cat([obs_t, obs_y], -1)), obs_mask)  # (B, latent)
    x = torch.cat([r.unsqueeze(1).expand(-1, query_t.shape[1], -1), query_t], -1)
    mean, raw_std = decoder(x).split(1, dim=-1)
    return mean, F.softplus(raw_std) + 1e-4

# %% [markdown]
# ## 4. The loss
#
# The negative log-likelihood of the true value under the predicted Gaussian (thesis Eq. 4.1),
# averaged over each trajectory's valid targets and then over the batch. A model that is wrong
# *and* confident pays the most.

# %%
def nll_loss(mean, std, y, target_mask):
    nll = 0.5 * np.log(2 * np.pi) + torch.log(std) + 0.5 * ((y - mean) / std) ** 2
    w = target_mask.float()
    return ((nll.mean(-1) * w).sum(1) / w.sum(1)).mean()

# %% [markdown]
# ## 5. Sampling observations and targets
#
# For each of `batch` random demonstrations: shuffle its time steps; the first `n_max` become
# observation slots and the next `m_max` target slots (so they never overlap); draw how many of
# each are real, $n \in [1, n_{max}]$ and $m \in [1, m_{max}]$, and mask the rest. Everything is
# one tensor operation — no loop over samples.

# %%
Y_train = torch.tensor(train.Y, dtype=torch.float32)
T_train = torch.tensor(train.t, dtype=torch.float32)


def sample(batch, n_max, m_max, gen):
    traj = torch.randint(len(Y_train), (batch,), generator=gen)
    perm = torch.rand(batch, Y_train.shape[1], generator=gen).argsort(1)
    obs, tgt = perm[:, :n_max], perm[:, n_max:n_max + m_max]
    n = torch.randint(1, n_max + 1, (batch, 1), generator=gen)
    m = torch.randint(1, m_max + 1, (batch, 1), generator=gen)
    rows = traj[:, None]
    return (T_train[obs].unsqueeze(-1), Y_train[rows, obs], torch.arange(n_max) < n,
            T_train[tgt].unsqueeze(-1), Y_train[rows, tgt], torch.arange(m_max) < m)


obs_t, obs_y, obs_mask, q_t, q_y, q_mask = sample(4, 10, 10, torch.Generator().manual_seed(0))
print("observations per sample:", obs_mask.sum(1).tolist(), " targets:", q_mask.sum(1).tolist())

# %% [markdown]
# ## Training the pieces
#
# Adam, batches of 32, up to 10 observations and 10 targets.

# %%
torch.manual_seed(SEED)
scratch = nn.ModuleDict({"encoder": encoder, "decoder": decoder})
for layer in scratch.modules():  # a fresh, seeded initialisation for both networks
    if isinstance(layer, nn.Linear):
        layer.reset_parameters()
opt = torch.optim.Adam(scratch.parameters(), lr=1e-3)
gen = torch.Generator().manual_seed(SEED)
losses = []
for _ in range(scratch_iters):
    o_t, o_y, o_m, t_q, y_q, m_q = sample(32, 10, 10, gen)
    loss = nll_loss(*predict_gaussian(encoder, decoder, o_t, o_y, o_m, t_q), y_q, m_q)
    opt.zero_grad()
    loss.backward()
    opt.step()
    losses.append(loss.item())

smooth = np.convolve(losses, np.ones(25) / 25, mode="valid")
fig, ax = plt.subplots(figsize=(6, 2.8))
ax.plot(smooth)
ax.set(xlabel="iteration", ylabel="NLL (running mean of 25)", title="Training from scratch")
plt.show()
print(f"NLL: first 25 iterations {np.mean(losses[:25]):.3f}, last 25 {np.mean(losses[-25:]):.3f}")
assert np.mean(losses[-25:]) < np.mean(losses[:25]) - 0.5

# %% [markdown]
# ## The package's CNMP is the same model
#
# `lfdbook.models.cnp.CNMP` is built from exactly these parts (an encoder, the masked mean, a query
# network, the softplus head). With the same widths its parameters have the same names and
# shapes, so we can load our weights into it and compare outputs on the same inputs.

# %%
package = CNMP(d_y=1, encoder_widths=(64, 64), latent_dim=64, decoder_widths=(64, 64))
package.load_state_dict(scratch.state_dict())
with torch.no_grad():
    ours = predict_gaussian(encoder, decoder, obs_t, obs_y, obs_mask, q_t)
    theirs = package(obs_t, obs_y, obs_mask, q_t)
gap = max(float((a - b).abs().max()) for a, b in zip(ours, theirs, strict=True))
print(f"largest difference between the two models' means and stds: {gap:.2e}")
assert gap < 1e-6

# %% [markdown]
# From here on we use the package: `lfdbook.training.fit` adds periodic validation (keeping the
# best weights), a progress bar, a history for plotting, checkpoints and exact resume.

# %%
seed_everything(SEED)
model = CNMP(d_y=1, encoder_widths=(64, 64), latent_dim=64, decoder_widths=(64, 64))
history = fit(model, train, val, n_iters=package_iters, batch_size=32, n_max=10, m_max=10,
              lr=1e-3, seed=SEED, val_every=max(package_iters // 10, 1), log_every=50)

fig, ax = plt.subplots(1, 2, figsize=(10, 2.8))
ax[0].plot(history.iters, history.loss)
ax[0].set(xlabel="iteration", ylabel="training NLL")
ax[1].semilogy(history.val_iters, history.val_mse, "o-")
ax[1].set(xlabel="iteration", ylabel="validation MSE")
plt.show()
print(f"best validation MSE {history.best_val_mse:.2e} at iteration {history.best_iter}")

# %% [markdown]
# ## The prediction as the context grows
#
# Condition the trained model on 1, 2, 5 and 10 points of a held-out demonstration. With one
# point the model can only say "some sine through here", and its band is wide away from the
# point; every extra point narrows the band towards the demonstration.

# %%
demo = val.Y[0, :, 0]
order = np.random.default_rng(SEED + 1).permutation(val.n_steps)
sizes = [1, 2, 5, 10]
fig, axes = plt.subplots(1, 4, figsize=(13, 2.8), sharey=True)
mean_std = []
for ax, n in zip(axes, sizes, strict=True):
    idx = np.sort(order[:n])
    p = model.predict(val.t[idx], val.Y[0, idx], val.t)
    mu, sd = p.mean[:, 0], p.std[:, 0]
    mean_std.append(sd.mean())
    ax.plot(val.t, demo, color="0.5", lw=1, label="held-out demo")
    ax.fill_between(val.t, mu - 2 * sd, mu + 2 * sd, color="C0", alpha=0.25)
    ax.plot(val.t, mu, color="C0", label="mean ± 2σ")
    ax.plot(val.t[idx], val.Y[0, idx, 0], "kx", ms=7, mew=2)
    ax.set(title=f"{n} observation{'s' * (n > 1)}", xlabel="t")
axes[0].set_ylabel("y")
axes[0].legend(loc="lower center", fontsize=8)
plt.show()
print("average predicted std:", dict(zip(sizes, np.round(mean_std, 4), strict=True)))
assert mean_std[-1] < mean_std[0]

# %% [markdown]
# ## Conditioning through via points, and the PID correction
#
# A robot often needs to *pass through* a point: grasp here, clear that edge. Conditioning on
# $(t^*, y^*)$ bends the prediction towards it, but a Gaussian model does not promise to hit it.
# The thesis (Section 4.2.3.3) therefore runs the generated trajectory through a PID controller
# whose error is the distance to the conditioning point, with a decay so that the correction
# fades a few steps away. `lfdbook.control.pid.pid_via_points` does that.

# %%
via_t = np.array([0.0, 0.5, 1.0])
via_y = np.array([[0.4], [-0.2], [0.4]])
p = model.predict(via_t, via_y, val.t)
executed = pid.pid_via_points(p.mean, val.t, via_t, via_y, decay_steps=15, kp=30.0, ki=2.0)

fig, ax = plt.subplots(figsize=(6, 3))
ax.fill_between(val.t, p.mean[:, 0] - 2 * p.std[:, 0], p.mean[:, 0] + 2 * p.std[:, 0],
                color="C0", alpha=0.2)
ax.plot(val.t, p.mean[:, 0], "C0", label="CNMP mean ± 2σ")
ax.plot(val.t, executed[:, 0], "C3--", label="after the PID via-point controller")
ax.plot(via_t, via_y[:, 0], "kx", ms=9, mew=2, label="via points")
ax.set(xlabel="t", ylabel="y")
ax.legend(loc="lower left", fontsize=8)
plt.show()

steps = np.abs(val.t[None, :] - via_t[:, None]).argmin(1)
print("model mean at the via points:  ", np.round(p.mean[steps, 0], 4))
print("executed at the via points:    ", np.round(executed[steps, 0], 4))
assert np.abs(executed[steps] - via_y).max() < 1e-6

# %% [markdown]
# ## A look ahead: two modes, two experts
#
# Chapter 4's model, CNEP, keeps this encoder and mean but gives the query network $K$ copies
# (*experts*) and a **gate**, a softmax over $r$ that picks one expert per trajectory. On the
# thesis' bimodal toy — two sinusoid families, $1.5\sin 2\pi t$ and $\cos 5\pi t$, each with a
# small random offset — the gate should learn to send each family to its own expert. The test is
# the thesis' Table 4.1 protocol: condition on a point where the two modes come close plus the
# end point, and measure the mean absolute deviation (MAD) of the generated trajectory from the
# nearest training demonstration.
#
# Two choices differ from the thesis, both for reasons measured in this book
# (`benchmarks/bimodal_phase_study.py`):
#
# * **Time input.** With the linear time $t$, neither model at the thesis' sizes learns this set
#   within CPU minutes (MAD 0.6–0.8 after 20k–45k iterations; the author trained for millions of
#   iterations on a GPU). Both models here get the positional encoding of PEMP (Chapter 5)
#   instead, which learns it in seconds.
# * **Context sampling.** If every trajectory in a batch gets its own context size, the gate can
#   keep its experts equally busy by splitting on *how many* points it sees rather than on the
#   mode, and then sends every 2-point test context to the same expert. Drawing one set of context
#   times per batch (`shared_times=True`) removes that shortcut. CNMP keeps per-sample contexts,
#   its faster setting.

# %%
bimodal_iters = by_profile(PROFILE, smoke=1500, quick=15000, full=15000)
runs = {kind: run_bimodal(kind, n_iters=bimodal_iters, seed=SEED) for kind in ("CNEP", "CNMP")}
train_bi, val_bi, tests_bi = bimodal_setup()
print(f"{bimodal_iters} iterations each (batch 32, n_max = m_max = 10, Adam 3e-4)")
print(f"{'model':6s} {'params':>7s} {'MAD':>7s} {'MSE':>8s} {'routing':>8s} {'train s':>8s}")
for kind, run in runs.items():
    params = sum(p.numel() for p in run["model"].parameters())
    routing = f"{run['routing']:.3f}" if "routing" in run else "-"
    print(f"{kind:6s} {params:7d} {run['mad']:7.4f} {run['mse']:8.5f} {routing:>8s} "
          f"{run['wall_s']:8.1f}")

# %% [markdown]
# *Routing* is how often the gate's choice agrees with the mode label on held-out trajectories
# conditioned on 3 random points. Below, one via-point test per mode: the grey lines are the
# training demonstrations, the crosses the two conditioning points.

# %%
cnep, cnmp = runs["CNEP"]["model"], runs["CNMP"]["model"]
picks = [next(i for i, te in enumerate(tests_bi) if train_bi.labels[te.demo] == mode)
         for mode in (0, 1)]
fig, axes = plt.subplots(1, 2, figsize=(11, 3), sharey=True)
for ax, i in zip(axes, picks, strict=True):
    te = tests_bi[i]
    for mode, colour in ((0, "0.75"), (1, "0.55")):
        ax.plot(train_bi.t, train_bi.Y[train_bi.labels == mode, :, 0][:20].T, color=colour,
                lw=0.5)
    p_cnep = cnep.predict(te.obs_t, te.obs_y, train_bi.t)
    p_cnmp = cnmp.predict(te.obs_t, te.obs_y, train_bi.t)
    ax.plot(train_bi.t, p_cnep.mean[:, 0], f"C{p_cnep.expert + 1}", lw=2,
            label=f"CNEP (expert {p_cnep.expert}, gate {p_cnep.gate.max():.2f})")
    ax.plot(train_bi.t, p_cnmp.mean[:, 0], "k--", lw=1.2, label="CNMP")
    ax.plot(te.obs_t, te.obs_y[:, 0], "kx", ms=9, mew=2)
    ax.set(title=f"a mode-{train_bi.labels[te.demo]} test", xlabel="t")
    ax.legend(loc="lower left", fontsize=8)
axes[0].set_ylabel("y")
plt.show()

assert all(np.isfinite(run["mad"]) for run in runs.values())
if PROFILE != "smoke":
    # bands from real runs (seeds 0-2 at 15k iterations: routing 1.0, MAD 0.025-0.029)
    assert runs["CNEP"]["routing"] >= 0.95, runs["CNEP"]["routing"]
    assert runs["CNEP"]["mad"] < 0.04, runs["CNEP"]["mad"]

# %% [markdown]
# With this budget CNEP routes the modes cleanly and follows the right family. The CNMP result
# above is one seed; CNMP's accuracy at this budget varies much more from seed to seed than
# CNEP's, so compare the two over several seeds with `benchmarks/bimodal_cnep_vs_cnmp.py` (the
# Chapter 2 page lists its numbers next to the thesis' 0.013 for CNEP and 0.043 for CNMP).
# Chapter 4 builds CNEP, its loss terms and the full benchmark step by step.

# %% [markdown]
# ## Summary
#
# * A CNP is an encoder, a masked mean and a query network with a Gaussian head, trained by
#   negative log-likelihood on random observation/target splits of the demonstrations.
# * The masked mean makes the representation independent of how many points are observed —
#   and of padding, which is what lets one batch mix context sizes.
# * `lfdbook.models.cnp.CNMP` is the same model; `lfdbook.training.fit` adds validation, checkpoints
#   and resume; `model.predict(obs_t, obs_y, query_t)` conditions on any points.
# * More observations narrow the predictive band; via points bend the trajectory, and the PID
#   controller makes the executed motion pass exactly through them.
# * CNEP adds a gate and several experts; on two modes the gate learns to route each to its own
#   expert, provided the time input is rich enough and the batch does not offer it a shortcut.
#
# ## Exercises
#
# 1. **explore** Remove the `1e-4` floor from the softplus and train with a learning rate of `1e-2`.
#    What happens to the loss, and why does the floor prevent it?
# 2. **check** Replace the masked mean by a masked *sum*. Which figure above changes, and why is the
#    mean the better choice when the number of observations varies?
# 3. **check** Condition on a point far outside the demonstrations (e.g. $y^* = 3$ at $t^* = 0.25$).
#    Compare the predicted σ there with the σ at a typical point: does the model know it is
#    extrapolating?
# 4. **check** Give the encoder only $y_j$ (no $t_j$). Can the model still tell *where* in time an
#    observation lies? Test it with the 1-point panel.
# 5. **explore** Train the bimodal CNEP with `run_bimodal("CNEP", ..., shared_times=False)` and look
#    at which expert answers the 2-point tests. Then try `phase="linear"`: how many iterations does
#    it need?
