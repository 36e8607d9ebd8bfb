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
# # CNEP from scratch: a gate and several experts
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * explain with a two-line computation why one Gaussian per query averages two modes;
# * build CNEP's gate and batched experts by hand and check them against `lfdbook.models.cnep.CNEP`;
# * evaluate the three loss terms (reconstruction, batch entropy, individual entropy) on hand-made
#   gates and check them against values worked on paper;
# * train a CNEP on a bimodal set, watch its gate split the modes, and see what goes wrong without
#   the entropy terms.
#
# **Prerequisites**: [01](01_movement_primitives.ipynb) (mode averaging) and
# [02](02_cnp_from_scratch.ipynb) (the CNP and its inputs). Concepts: softmax, entropy.
#
# **Time**: `quick` about 3 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# Notebook 02 built a Conditional Neural Process piece by piece and closed with a glimpse of
# Chapter 4's model, the **Conditional Neural Expert Process** (CNEP, thesis Section 4.2.3),
# trained with one call. This notebook opens that box:
#
# 1. why one Gaussian per query is not enough when the demonstrations have several modes;
# 2. the new pieces, written out by hand: the **gate**, $K$ **experts** evaluated as one batched
#    operation, and the two ways to read a prediction out of them; then the check that
#    `lfdbook.models.cnep.CNEP` is the same model;
# 3. the three loss terms, evaluated on hand-made gates against values we can work out on paper;
# 4. a training run on the bimodal set, watching the gate split the two modes, and the same run
#    without the entropy terms;
# 5. Figure 4.5: two demonstrations and a start point that belongs to neither;
# 6. Figure 4.6: four trajectories that cross each other.
#
# As in notebook 02, every network here takes the positional encoding of Eq. 5.1 (16 features) as
# its time input instead of the raw $t$, and CNEP draws one set of context times per batch
# (`shared_times=True`); `lfdbook.chapters.cnp_from_scratch` explains both choices.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import math
import time

import matplotlib.pyplot as plt
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from lfdbook.chapters import cnep_from_scratch as cf
from lfdbook.chapters.common import PE_DIM, VARIANT_WEIGHTS
from lfdbook.evaluation import cnep_protocol
from lfdbook.models.cnep import (
    CNEP,
    LossWeights,
    batch_entropy,
    gate_weighted_nll,
    individual_entropy,
    rescaled_weights,
)
from lfdbook.models.phases import PositionalEncoding, step_index_scale
from lfdbook.profiles import by_profile, get_profile
from lfdbook.seeding import seed_everything
from lfdbook.training import ContextTargetSampler

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
torch.set_num_threads(1)  # small networks: a second thread gains little
trace_iters = by_profile(PROFILE, smoke=60, quick=6000, full=15000)
trace_every = by_profile(PROFILE, smoke=20, quick=200, full=250)
fig45_iters = by_profile(PROFILE, smoke=40, quick=6000, full=6000)
fig46_iters = by_profile(PROFILE, smoke=40, quick=6000, full=6000)
check_effects = PROFILE != "smoke"
print(f"profile {PROFILE}: gate traces {trace_iters} iterations (every {trace_every}), "
      f"Figure 4.5 {fig45_iters}, Figure 4.6 {fig46_iters} iterations per network")
notebook_start = time.perf_counter()

# %% [markdown]
# ## 1. Why one Gaussian per query is not enough
#
# A CNMP answers every query time with one Gaussian $\mathcal N(\mu_q, \sigma_q^2)$. When the
# observations fit two demonstrations equally well — one going up and one going down — the
# negative log-likelihood is smallest for the Gaussian that covers both: its mean is their
# average, a value that *neither* demonstration takes. Notebook 01 showed this for ProMP and
# GMR on the bimodal toy. The arithmetic is two lines: for targets $\pm a$, half each, the
# maximum-likelihood Gaussian has $\mu = 0$ and $\sigma = a$.

# %%
targets = torch.tensor([1.0, -1.0])  # the same context, two demonstrations
mu = torch.zeros(1, requires_grad=True)
log_sigma = torch.zeros(1, requires_grad=True)
opt = torch.optim.Adam([mu, log_sigma], lr=0.05)
mu.data += 0.7  # start near the upper demonstration
for _ in range(500):
    nll = (log_sigma + 0.5 * ((targets - mu) / log_sigma.exp()) ** 2).mean()
    opt.zero_grad()
    nll.backward()
    opt.step()
print(f"best single Gaussian for targets +-1: mu = {mu.item():+.3f}, sigma = "
      f"{log_sigma.exp().item():.3f}")
assert abs(mu.item()) < 0.01 and abs(log_sigma.exp().item() - 1) < 0.01

# %% [markdown]
# CNEP's answer is to keep several query networks, the **experts**, and to let a **gate**
# decide, from the observations alone, which expert speaks for this trajectory. Each expert
# still predicts one Gaussian; but it only has to model the trajectories routed to it.

# %% [markdown]
# ## 2. The pieces
#
# ### The encoder and the representation $r$
#
# Exactly as in notebook 02: each observation $[\mathrm{PE}(t_j), y_j]$ goes through an MLP, and
# a masked mean over the observations gives one vector $r$ per trajectory. Small sizes here so
# that every tensor can be printed: latent size 16, hidden layers of 32, $K = 3$ experts.

# %%
torch.manual_seed(SEED)
phase = PositionalEncoding(PE_DIM, step_index_scale(200))  # 16 features of t
latent, hidden, K = 16, 32, 3
encoder = nn.Sequential(nn.Linear(PE_DIM + 1, hidden), nn.ReLU(), nn.Linear(hidden, latent))


def represent(obs_t, obs_y, obs_mask):
    """Observations (B, N, 1), (B, N, 1) and mask (B, N) -> r (B, latent)."""
    h = encoder(torch.cat([phase(obs_t), obs_y], dim=-1))
    w = obs_mask.float().unsqueeze(-1)
    return (h * w).sum(1) / w.sum(1).clamp_min(1.0)


train_bi, val_bi = cnep_protocol.cnep_dataset("bimodal")
sampler = ContextTargetSampler(train_bi, batch_size=4, n_max=10, m_max=10, shared_times=True)
batch = sampler.sample(torch.Generator().manual_seed(SEED))
r = represent(batch.obs_t, batch.obs_y, batch.obs_mask)
print("observations per trajectory:", batch.obs_mask.sum(1).tolist(), "-> r:", tuple(r.shape))

# %% [markdown]
# ### The gate
#
# One linear layer on $r$ and a softmax (thesis Section 4.2.3.2, step i): a probability
# $p_{i,e}$ for each expert $e$ and trajectory $i$. It sees only $r$, not the query times: the
# choice of expert is made once per trajectory.

# %%
gate_layer = nn.Linear(latent, K)


def gate_probs(r):
    return torch.softmax(gate_layer(r), dim=-1)


p = gate_probs(r)
print("gate probabilities (rows: trajectories):\n", p.detach().numpy().round(3))
assert torch.allclose(p.sum(1), torch.ones(len(p)))

# %% [markdown]
# ### $K$ experts: a loop, and one batched operation
#
# Each expert is a query network of the same shape: $[r, \mathrm{PE}(t_q)] \mapsto$ (mean,
# raw std), with the softplus head of notebook 02. The obvious code loops over the experts.

# %%
experts = nn.ModuleList([
    nn.Sequential(nn.Linear(latent + PE_DIM, hidden), nn.ReLU(), nn.Linear(hidden, 2))
    for _ in range(K)
])


def query_input(r, query_t):
    feats = phase(query_t)  # (B, M, PE_DIM)
    return torch.cat([r.unsqueeze(1).expand(-1, feats.shape[1], -1), feats], dim=-1)


def gaussian_head(raw):
    mean, raw_std = raw.split(1, dim=-1)
    return mean, F.softplus(raw_std) + 1e-4


def experts_loop(r, query_t):
    """Every expert's mean and std, (B, K, M, 1) each, one expert at a time."""
    raw = torch.stack([e(query_input(r, query_t)) for e in experts], dim=1)
    return gaussian_head(raw)


# %% [markdown]
# Since the experts have identical shapes, their weights stack into tensors with a leading
# expert axis, $W_1 \in \mathbb R^{K \times d_{in} \times h}$ and so on. Then all experts are
# two batched matrix products — no Python loop, which matters once $K$ grows (the thesis
# author's code looped).

# %%
W1 = torch.stack([e[0].weight.T for e in experts])  # (K, d_in, hidden)
b1 = torch.stack([e[0].bias for e in experts])[:, None]  # (K, 1, hidden)
W2 = torch.stack([e[2].weight.T for e in experts])  # (K, hidden, 2)
b2 = torch.stack([e[2].bias for e in experts])[:, None]  # (K, 1, 2)


def experts_batched(r, query_t):
    x = query_input(r, query_t).unsqueeze(1)  # (B, 1, M, d_in): broadcast over K
    h = torch.relu(x @ W1 + b1)  # (B, K, M, hidden)
    return gaussian_head(h @ W2 + b2)


with torch.no_grad():
    loop_mean, loop_std = experts_loop(r, batch.query_t)
    bat_mean, bat_std = experts_batched(r, batch.query_t)
gap_batched = max(float((loop_mean - bat_mean).abs().max()),
                  float((loop_std - bat_std).abs().max()))
print("expert outputs:", tuple(bat_mean.shape), " loop vs batched, largest difference:",
      f"{gap_batched:.1e}")
assert gap_batched < 1e-5

# %% [markdown]
# ### Reading out a prediction
#
# After training, CNEP lets the expert with the largest gate probability answer alone
# (**winner-take-all**, Section 4.2.3.1). The alternative, the gate-weighted **mixture** of the
# experts ("CNEP-MoE" in Table 4.2), is a Gaussian mixture; summarised by its mean and variance
# (law of total variance) it is once again an average — the thing we wanted to avoid whenever
# the gate hesitates.

# %%
def read_out(mean, std, gate, mode):
    if mode == "wta":
        k = gate.argmax(1)
        rows = torch.arange(len(k))
        return mean[rows, k], std[rows, k]
    g = gate[:, :, None, None]
    mix = (g * mean).sum(1)
    return mix, ((g * (std**2 + mean**2)).sum(1) - mix**2).clamp_min(0).sqrt()


# two experts that disagree: +1 and -1 everywhere, and a gate that leans 60:40
two_means = torch.tensor([1.0, -1.0]).view(1, 2, 1, 1).expand(1, 2, 5, 1)
two_stds = torch.full((1, 2, 5, 1), 0.1)
hesitant = torch.tensor([[0.6, 0.4]])
for mode in ("wta", "moe"):
    m, s = read_out(two_means, two_stds, hesitant, mode)
    m_pkg, s_pkg = CNEP.select(two_means, two_stds, hesitant, mode)
    assert torch.allclose(m, m_pkg) and torch.allclose(s, s_pkg)
    print(f"{mode}: mean {m[0, 0, 0].item():+.2f}, std {s[0, 0, 0].item():.3f}")

# %% [markdown]
# Winner-take-all gives $+1$ with the expert's own confidence; the mixture gives $0.2$, near
# neither expert, with a std of about 1. (`CNEP.select` agrees with our read-out on both.)
#
# ### The package's CNEP is the same model
#
# `lfdbook.models.cnep.CNEP` is assembled from the same parts: the encoder and masked mean of
# `lfdbook.models.cnp`, `gate = nn.Linear(latent, K)`, and `ExpertMLP`, which holds the stacked
# weights above as parameters. We load our weights into one and compare every output.

# %%
package = CNEP(d_y=1, n_experts=K, encoder_widths=(hidden,), latent_dim=latent,
               decoder_widths=(hidden,), phase=PositionalEncoding(PE_DIM, step_index_scale(200)))
package.encoder.load_state_dict(encoder.state_dict())
package.gate.load_state_dict(gate_layer.state_dict())
with torch.no_grad():
    for param, ours in zip([*package.experts.weights, *package.experts.biases],
                           [W1, W2, b1, b2], strict=True):
        param.copy_(ours)
    ours_out = (*experts_batched(r, batch.query_t), gate_probs(r))
    pkg_out = package(batch.obs_t, batch.obs_y, batch.obs_mask, batch.query_t)
gap_package = max(float((a - b).abs().max()) for a, b in zip(ours_out, pkg_out, strict=True))
# and each of ExpertMLP's experts, taken out as an ordinary nn.Sequential, is one of ours
x = query_input(r, batch.query_t)
with torch.no_grad():
    gap_copies = max(float((package.experts.expert(k)(x) - experts[k](x)).abs().max())
                     for k in range(K))
print(f"our model vs lfdbook.models.cnep.CNEP (means, stds, gate): "
      f"largest difference {gap_package:.1e}")
print(f"ExpertMLP.expert(k) vs our expert k: largest difference {gap_copies:.1e}")
assert gap_package < 1e-5 and gap_copies < 1e-5

# %% [markdown]
# `ExpertMLP` adds one saving: the first layer is linear, so $[r, f]\,W = r\,W_r + f\,W_f$, and
# the $r$ part, identical for all queries of a trajectory, is multiplied once per trajectory
# instead of once per query (`ExpertMLP.forward_split`).
#
# ## 3. The loss, term by term
#
# Eq. 4.2 combines three terms; with the thesis author's signs (see below) it reads
#
# $$\mathcal L = \alpha_1 \mathcal L_{rec} - \alpha_2 \mathcal L_{batch}
#   + \alpha_3 \mathcal L_{ind}.$$
#
# ### The reconstruction term $\mathcal L_{rec}$
#
# Every expert's Gaussian NLL on the targets, weighted by its gate probability, averaged over
# the experts (a factor $1/K$) and the batch. Its gradient with respect to $p_{i,e}$ is
# proportional to expert $e$'s NLL: probability flows to the expert that explains trajectory
# $i$ best, and that expert then trains mostly on it. One trajectory, two experts, one right
# and one off by 1:

# %%
y_true = torch.zeros(1, 5, 1)
means = torch.stack([y_true, y_true + 1.0], dim=1)  # (1, K=2, 5, 1)
stds = torch.full_like(means, 0.1)
mask = torch.ones(1, 5, dtype=torch.bool)
nll_right = 0.5 * math.log(2 * math.pi) + math.log(0.1)  # the right expert: zero error
nll_wrong = nll_right + 0.5 * (1.0 / 0.1) ** 2  # the wrong one: 1 / 0.1 = 10 stds away
for g in ([1.0, 0.0], [0.5, 0.5], [0.0, 1.0]):
    rec = gate_weighted_nll(means, stds, y_true, mask, torch.tensor([g])).item()
    by_hand = (g[0] * nll_right + g[1] * nll_wrong) / 2
    print(f"gate {g}: L_rec = {rec:8.3f}   by hand (p1 NLL1 + p2 NLL2) / K = {by_hand:8.3f}")
    assert abs(rec - by_hand) < 1e-4

# %% [markdown]
# ### The two entropy terms
#
# * **Batch entropy** $\mathcal L_{batch} = H\big(\tfrac1b \sum_i p_i\big)$, the entropy of the
#   batch's *average* gate: large when all experts are used. It is *maximised*, so that no
#   expert is left idle and no single expert takes every trajectory.
# * **Individual entropy** $\mathcal L_{ind} = \tfrac1b \sum_i H(p_i)$, the average entropy of
#   each trajectory's gate: small when every trajectory is assigned confidently. It is
#   *minimised*.
#
# Four hand-made gates for a batch of four trajectories and $K = 2$, with the values worked out
# on paper ($H$ of a fair coin is $\log 2$; $H(0.9, 0.1) \approx 0.325$):

# %%
h_coin = math.log(2)
h_09 = -(0.9 * math.log(0.9) + 0.1 * math.log(0.1))
gates = {
    "uniform": ([[0.5, 0.5]] * 4, h_coin, h_coin),
    "confident, balanced": ([[1, 0], [0, 1], [1, 0], [0, 1]], h_coin, 0.0),
    "leaning, balanced": ([[0.9, 0.1], [0.1, 0.9]] * 2, h_coin, h_09),
    "confident, collapsed": ([[1, 0]] * 4, 0.0, 0.0),
}
w = LossWeights()  # the author's a1, a2, a3 = 16.81, 10.672, 7.553
print(f"{'gate':22s} {'L_batch':>8s} {'by hand':>8s} {'L_ind':>7s} {'by hand':>8s} "
      f"{'-a2 L_batch + a3 L_ind':>23s}")
entropy_part = {}
for name, (g, hb_hand, hi_hand) in gates.items():
    g = torch.tensor(g, dtype=torch.float32)
    hb, hi = batch_entropy(g).item() + 0.0, individual_entropy(g).item() + 0.0  # no "-0.0"
    entropy_part[name] = -w.batch * hb + w.ind * hi
    print(f"{name:22s} {hb:8.4f} {hb_hand:8.4f} {hi:7.4f} {hi_hand:8.4f} "
          f"{entropy_part[name]:23.3f}")
    assert abs(hb - hb_hand) < 1e-5 and abs(hi - hi_hand) < 1e-5
assert min(entropy_part, key=entropy_part.get) == "confident, balanced"

# %% [markdown]
# The entropy part of the loss ranks the gates the way we want: lowest for the confident,
# balanced one (each trajectory to one expert, both experts used), highest for the collapse.
# The uniform gate sits in between, and it is a special point: both entropies are at their
# maximum there, so their gradients vanish. Training starts near it (a fresh gate is almost
# uniform) and leaves it only because the reconstruction term prefers one expert per
# trajectory; the entropy terms then amplify that preference.

# %%
logits = torch.zeros(4, 2, requires_grad=True)
g = torch.softmax(logits, dim=1)
(-w.batch * batch_entropy(g) + w.ind * individual_entropy(g)).backward()
print("gradient of the entropy part at a uniform gate:", float(logits.grad.abs().max()))
assert float(logits.grad.abs().max()) < 1e-6

# %% [markdown]
# ### The signs, and the rescaling by $K$
#
# Eq. 4.2 in the thesis adds $+\alpha_2 \mathcal L_{batch}$, while the text says batch entropy
# is maximised; the author's code *subtracts* it, and so does `lfdbook.models.cnep.cnep_loss`. (With
# a plus sign the loss would reward the collapse.)
#
# The coefficients were tuned for $K = 2$, and every published run rescaled them with $K$
# (`rescaled_weights`): $\alpha_1 K / 2$ undoes the $1/K$ inside $\mathcal L_{rec}$, and the
# entropies, which range up to $\log K$, are divided by $\log K / \log 2$, so that the largest
# possible entropy bonus, $\alpha_2 \log 2$, is the same for every $K$.

# %%
print(f"{'K':>2s} {'a1':>7s} {'a2':>7s} {'a3':>7s} {'a2 * log K':>10s}")
for k in (1, 2, 4, 8):
    rw = rescaled_weights(LossWeights(), k)
    print(f"{k:2d} {rw.rec:7.3f} {rw.batch:7.3f} {rw.ind:7.3f} {rw.batch * math.log(k):10.3f}")
    if k > 1:
        assert abs(rw.batch * math.log(k) - w.batch * math.log(2)) < 1e-9
print("Table 4.2's variants (before rescaling):",
      {name: (v.rec, v.batch, v.ind) for name, v in VARIANT_WEIGHTS.items()})

# %% [markdown]
# ($K = 1$ has a constant gate, so only the reconstruction term is left.)
#
# ## 4. Watching the gate split the modes
#
# We train a CNEP with $K = 2$ experts on the bimodal set of Table 4.1 (128 training and 32
# validation trajectories of two sinusoid families; `lfdbook.evaluation.cnep_protocol.cnep_dataset`)
# with the author's recipe: batch 32, up to 10 observations and 10 targets, Adam $3 \cdot 10^{-4}$.
# Every `trace_every` iterations a callback conditions each *validation* trajectory on the same 3
# random points and averages the gate over each mode (`cnep_experiments.mode_gates`).
# `cnep_figures.gate_trace` does all that and returns the trace.
#
# Next to it, the same network, seed and batches with only the reconstruction term
# (**CNEP-Rec**, $\alpha_2 = \alpha_3 = 0$), to see what the entropy terms contribute.

# %%
traces = {v: cf.gate_trace(v, trace_iters, SEED, trace_every) for v in ("CNEP", "CNEP-Rec")}
print(f"{'variant':9s} {'split':>6s} {'routing':>8s} {'usage':>13s} {'via-point MAD':>14s} "
      f"{'train s':>8s}")
for v, tr in traces.items():
    print(f"{v:9s} {tr['final_split']:6.3f} {tr['routing']:8.3f} "
          f"{str(np.round(tr['usage'], 2)):>13s} {tr['mad']:14.4f} {tr['wall_s']:8.1f}")

# %% [markdown]
# *split* is 1 when each mode goes, with certainty, to its own expert and 0.5 both for a
# uniform gate and for a collapse onto one expert (`cnep_figures.split_score`); *routing* is
# how often the argmax expert agrees with the mode label on validation trajectories; *usage* is
# the share of validation trajectories each expert answers; *MAD* is the Table 4.1 via-point
# error on the 50 saved tests (the thesis recipe trains much longer; see notebook 04b).

# %%
fig, axes = plt.subplots(2, 2, figsize=(11, 5.2), sharex=True)
for col, (v, tr) in enumerate(traces.items()):
    ax = axes[0, col]
    for mode, style in ((0, "-"), (1, "--")):
        ax.plot(tr["iters"], tr["gates"][:, mode, 0], f"C{mode}{style}",
                label=f"mode {mode}: p(expert 0)")
    ax.set(ylim=(-0.03, 1.03), title=f"{v}: mean gate per mode (validation)")
    ax.legend(fontsize=8, loc="center right")
    ax = axes[1, col]
    ax.plot(tr["loss_iters"], tr["batch_entropy"], "C2", lw=0.8, label="batch entropy")
    ax.plot(tr["loss_iters"], tr["ind_entropy"], "C3", lw=0.8, label="individual entropy")
    ax.axhline(math.log(2), color="0.5", ls=":", lw=1, label="log 2")
    ax.set(xlabel="iteration", ylim=(-0.03, 0.75), title="entropies of the training batches")
    ax.legend(fontsize=8, loc="center right")
axes[0, 0].set_ylabel("probability")
axes[1, 0].set_ylabel("nats")
plt.tight_layout()
plt.show()

cnep_tr, rec_tr = traces["CNEP"], traces["CNEP-Rec"]
crossed = cnep_tr["iters"][np.argmax(cnep_tr["split"] >= 0.9)] if (
    cnep_tr["split"] >= 0.9).any() else None
print(f"CNEP: split first >= 0.9 at iteration {crossed}; at the end {cnep_tr['final_split']:.3f}")
print(f"CNEP-Rec: largest split during training {rec_tr['split'].max():.3f}, at the end "
      f"{rec_tr['final_split']:.3f}, usage {np.round(rec_tr['usage'], 2)}")
assert all(np.isfinite(tr["gates"]).all() and np.isfinite(tr["mad"]) for tr in traces.values())
if rec_tr["final_split"] >= 0.9:
    print("CNEP-Rec split the modes as well, without the entropy terms")
elif rec_tr["usage"].max() > 0.9:
    print(f"CNEP-Rec collapsed: expert {int(rec_tr['usage'].argmax())} answers "
          f"{rec_tr['usage'].max():.0%} of the validation trajectories of both modes")
else:
    print("CNEP-Rec ended between a split and a collapse")
if check_effects:
    # bands from real runs (seed 0: the split passes 0.9 within the first half of training)
    assert cnep_tr["final_split"] >= 0.9, cnep_tr["final_split"]
    assert cnep_tr["routing"] >= 0.9, cnep_tr["routing"]

# %% [markdown]
# How the split happens. For the first few hundred iterations both modes sit at 0.5: the two
# experts are still alike, and at a uniform gate the entropy terms exert no force (Section 3).
# As soon as one expert fits one mode slightly better, the reconstruction term tilts that
# mode's gate towards it; the individual-entropy term turns the tilt into a decision (its curve
# falls towards 0), while the batch-entropy term, held near $\log 2$, keeps the other mode from
# following. After that each expert trains almost only on its own mode. The spikes of the
# individual entropy that remain are single batches, most likely those whose context cannot
# tell the modes apart: all trajectories of a batch share their context times, and one or two
# points where the modes come close fit either mode.
#
# The reconstruction term alone has no reason to share the work. Its gradient sends each
# trajectory's probability to whichever expert is currently better for it; if one expert is
# ahead on *both* modes, it takes both, the other one stops receiving gradient and never
# catches up — the printed line above says whether that happened in this run (with seed 0 it
# does: batch and individual entropy fall to zero together, which is exactly a collapse). The
# collapsed model is then a CNMP with a spare expert: one Gaussian per query, with the
# averaging of Section 1 wherever the context leaves the mode open. The via-point errors of
# both still have far to go at this budget (notebook 02 needed 15k iterations for about 0.03);
# notebook 04b measures the Table 4.1 and 4.2 numbers.

# %% [markdown]
# ## 5. Figure 4.5: two demonstrations and a novel start
#
# Thesis Section 4.4.1: a skill demonstrated once passing *above* an obstacle and once *below*
# it, $y = \pm\big(0.25 (1 - t) + \sin \pi t\big)$ (`synthetic.two_demo_bimodal`). Either
# demonstration is a good answer; their average, $y = 0$, runs straight through the obstacle.
# We train a CNEP with 2 experts and a CNMP with the same encoder and a query network widened
# to the same number of parameters (`cnep_figures.matched_cnmp`), then condition both on the
# single point $(t, y) = (0, 0)$, midway between the two starts and on neither demonstration.

# %%
f45 = cf.figure_4_5(fig45_iters, SEED)
t45 = f45["t"]
fig, ax = plt.subplots(figsize=(7, 3.4))
for i, shape in enumerate(f45["demos"]):
    ax.plot(t45, shape, "k--", lw=1, label="demonstrations" if i == 0 else None)
ax.fill_between(t45, f45["cnmp_mean"] - 2 * f45["cnmp_std"], f45["cnmp_mean"] + 2 * f45["cnmp_std"],
                color="C0", alpha=0.15)
ax.plot(t45, f45["cnmp_mean"], "C0", lw=2, label="CNMP mean ± 2σ")
for k, cand in enumerate(f45["cnep_experts"]):
    chosen = k == f45["cnep_expert"]
    ax.plot(t45, cand, "C3" if chosen else "C1", lw=2 if chosen else 1, ls="-" if chosen else ":",
            label=f"CNEP expert {k} (gate {f45['cnep_gate'][k]:.2f})" + (", chosen" * chosen))
ax.plot(f45["obs_t"], f45["obs_y"], "kx", ms=10, mew=2, label="novel start (0, 0)")
ax.set(xlabel="t", ylabel="y",
       title="Figure 4.5: conditioned on a start between the demonstrations")
ax.legend(fontsize=8, loc="lower left")
plt.show()

print(f"parameters: {f45['n_params']}; training s: "
      f"{ {k: round(v, 1) for k, v in f45['wall_s'].items()} }")
print("mean absolute deviation of the prediction from ...")
print(f"{'':6s} {'nearest demo':>13s} {'the average (y = 0)':>20s}")
for name in ("cnep", "cnmp"):
    print(f"{name.upper():6s} {f45[name + '_to_nearest']:13.3f} {f45[name + '_to_average']:20.3f}")
print(f"(the demonstrations are {f45['demo_to_average']:.3f} from their average)")
print(f"CNMP's mean predicted σ from the novel start: {f45['cnmp_std'].mean():.3f}")
print(f"conditioned on each demonstration's own start: CNEP "
      f"{np.round(f45['own_start_cnep'], 3)}, CNMP {np.round(f45['own_start_cnmp'], 3)}")
assert np.isfinite(f45["cnep_mean"]).all() and np.isfinite(f45["cnmp_mean"]).all()
if check_effects:
    # bands from real runs (seed 0, 6000 iterations: CNMP 0.10 from the average, CNEP 0.04
    # from the demonstration it follows and 0.72 from the average; at 3000 iterations seed 0's
    # CNEP was still between the two, 0.47 and 0.32, while seeds 1 and 2 followed one)
    assert f45["cnmp_to_average"] < 0.25 * f45["cnmp_to_nearest"], "CNMP should average"
    assert f45["cnep_to_nearest"] < 0.5 * f45["cnep_to_average"], "CNEP should pick one"
    assert f45["cnep_to_nearest"] < 0.3, f45["cnep_to_nearest"]

# %% [markdown]
# CNMP's prediction from $(0, 0)$ hugs the line $y = 0$: a point between two demonstrations gets a
# Gaussian between them, and its mean runs straight through the obstacle. Nor does its band warn of
# the problem: in this run it is narrow (the mean σ is printed above). The network learnt its σ from
# the contexts it was trained on, and a start at 0 was never one of them — a CNP's uncertainty is
# only as good as its data. CNEP's gate hesitates (it has never seen this start either; the legend
# gives its probabilities), but the winner-take-all read-out commits to one expert, and that expert
# draws one demonstration's shape. Not a perfect copy: an expert reads $r$ as well, and the $r$ of
# the novel point lies between those of the two demonstrations, so the curve comes out somewhat
# flatter than the demonstration. Its distance to the average is still more than twice its distance
# to the demonstration it follows (the table), while CNMP is many times closer to the average than
# to either demonstration. Conditioned on a demonstration's own start, both models reproduce it.
# Which demonstration CNEP follows from the novel start is up to a gate that never saw it, so it can
# change with the seed; the point is that it follows *one*.

# %% [markdown]
# ## 6. Figure 4.6: four trajectories that cross
#
# Thesis Section 4.4.2: a rising and a falling ramp, $\pm(2t - 1)$, and a wave and its mirror
# image, $\pm 0.6 \cos 2\pi t$ (`synthetic.intersecting_trajectories`), one demonstration each.
# They cross at several points. A point near a start or an end belongs to one trajectory; a
# point at a crossing belongs to two. We train a CNEP with 4 experts and a matched CNMP and
# condition both on three single points (`cnep_figures.intersection_contexts`): the start of
# the rising ramp, the crossing of the ramps at $t \approx 0.5$ and the crossing of the waves at
# $t \approx 0.25$.

# %%
f46 = cf.figure_4_6(fig46_iters, SEED)
t46 = f46["t"]
fig, axes = plt.subplots(2, 3, figsize=(13, 5.6), gridspec_kw={"height_ratios": [3, 1.3]})
for col, ctx in enumerate(f46["contexts"]):
    ax = axes[0, col]
    for i, shape in enumerate(f46["demos"]):
        ax.plot(t46, shape, "k--", lw=0.8, label="demonstrations" if i == 0 else None)
    ax.plot(t46, ctx["cnmp_mean"], "C0", lw=2, label="CNMP")
    ax.plot(t46, ctx["cnep_mean"], "C3", lw=2,
            label=f"CNEP (expert {ctx['cnep_expert']}, p = {ctx['cnep_gate'].max():.2f})")
    ax.plot(ctx["obs_t"], ctx["obs_y"], "kx", ms=10, mew=2)
    ax.set(title=ctx["name"], xlabel="t", ylim=(-1.25, 1.25))
    ax.legend(fontsize=7, loc="lower right")
    axes[1, col].bar(np.arange(4), ctx["cnep_gate"], color=[
        "C3" if k == ctx["cnep_expert"] else "0.6" for k in range(4)])
    axes[1, col].set(ylim=(0, 1), xticks=range(4), xlabel="expert", ylabel="gate")
axes[0, 0].set_ylabel("y")
plt.tight_layout()
plt.show()

print(f"parameters: {f46['n_params']}; training s: "
      f"{ {k: round(v, 1) for k, v in f46['wall_s'].items()} }")
print("gate given 3 random points of each trajectory (rows: trajectory, columns: expert):")
print(np.round(f46["train_gates"], 3), f"split {f46['train_split']:.3f}")
print(f"\n{'context':33s} {'CNEP: gate':>10s} {'nearest':>8s} {'average':>8s} "
      f"{'CNMP: nearest':>14s} {'average':>8s}")
for ctx in f46["contexts"]:
    print(f"{ctx['name']:33s} {ctx['cnep_gate'].max():10.2f} {ctx['cnep_to_nearest']:8.3f} "
          f"{ctx['cnep_to_average']:8.3f} {ctx['cnmp_to_nearest']:14.3f} "
          f"{ctx['cnmp_to_average']:8.3f}")
assert all(np.isfinite(c["cnep_mean"]).all() and np.isfinite(c["cnmp_mean"]).all()
           for c in f46["contexts"])
if check_effects:
    # bands from the quick runs with SEED = 0, 1, 2 (6000 iterations): the gate splits the four
    # trajectories 0.97 / 0.71 / 0.71 (seeds 1 and 2 give two trajectories one expert, so three
    # experts are in use); from the unique point both models are within 0.04 of the ramp; at
    # the crossings CNMP is nearer the average than either trajectory; CNEP's gate gives
    # 0.74-0.99 to one expert, and at the ramps' crossing CNEP is 0.12-0.19 from one ramp and
    # 0.34-0.40 from the average
    unique, *crossings = f46["contexts"]
    assert unique["cnep_to_nearest"] < 0.1 and unique["cnmp_to_nearest"] < 0.1
    assert f46["train_split"] >= 0.6, f46["train_split"]
    assert len(set(np.argmax(f46["train_gates"], axis=1))) >= 3, f46["train_gates"]
    for ctx in crossings:
        assert ctx["cnmp_to_average"] < 0.5 * ctx["cnmp_to_nearest"], ctx["name"]
        assert ctx["cnep_gate"].max() > 0.6, ctx["name"]
    ramps = crossings[0]
    assert ramps["cnep_to_nearest"] < 0.6 * ramps["cnep_to_average"], ramps

# %% [markdown]
# From the point unique to the rising ramp both models draw the ramp. At the crossings they part
# ways. CNMP draws the average of the two trajectories through the point — for these mirror-image
# pairs a nearly flat line — because a single Gaussian fitted to "either of two" puts its mean
# between them. CNEP's gate has split the trajectories between its experts (the 4 x 4 gate matrix
# above): with `SEED = 0` each trajectory has its own expert (split 0.97), with seeds 1 and 2 two
# of the four share one (0.71), so how finely the gate splits at this budget depends on the seed;
# at a crossing it gives most of its probability to one expert. That confidence does not come from
# evidence — the point fits both candidates equally — but, as the thesis notes, from the
# individual-entropy term, which trained the gate to be decisive, and from the winner-take-all
# read-out.
#
# Whether the chosen expert then draws *one* trajectory is another matter. At the ramps' crossing
# it does, roughly: with seeds 0, 1 and 2 it came 0.12-0.19 from one ramp and 0.34-0.40 from
# their average. At the waves' crossing the chosen expert drew a flattened average of the two
# waves with seed 0 (0.08 from the average, with a gate of 0.98) and with seed 2 (0.08 again),
# while with seed 1 it followed one wave (0.06 from it). The reason is the one of Section 1,
# one level down: a context exactly at a crossing looks the same whichever trajectory it was
# drawn from, so the gate sends it to the same expert both times, and that expert is trained on
# both continuations of it — for which its single Gaussian's best answer is, again, their
# average. Such contexts are rare in training (a single
# point within a few steps of the crossing), so an expert learns that average late, if at all; a
# second observation away from the crossing removes the ambiguity. So the thesis' picture holds for
# the gate, which committed in every run here, and for the ramps; at an exactly ambiguous point it
# is not something the loss guarantees.

# %%
print(f"notebook wall time: {time.perf_counter() - notebook_start:.1f} s (profile {PROFILE})")

# %% [markdown]
# ## Summary
#
# * CNEP keeps CNMP's encoder and masked mean and replaces the single query network by a gate,
#   $\mathrm{softmax}(\mathrm{Linear}(r))$, and $K$ experts of the same shape, evaluated as
#   one batched operation (`ExpertMLP`). Our hand-written model and `lfdbook.models.cnep.CNEP` give
#   the same outputs from the same weights.
# * The loss is the gate-weighted NLL ($1/K$ included), *minus* the batch entropy (all experts
#   used) *plus* the individual entropy (each trajectory assigned confidently), with the
#   author's coefficients rescaled by $K$. On hand-made gates the entropy part ranks "confident
#   and balanced" best and "collapsed" worst; at a uniform gate its gradient is zero.
# * On the bimodal set the gate leaves its uniform start and splits the modes onto the two
#   experts; with the reconstruction term alone (CNEP-Rec) the same run collapsed onto one
#   expert (seed 0).
# * Figure 4.5: from a start between two demonstrations CNMP predicts their average (with a
#   narrow, misleading band), CNEP the (slightly flattened) shape of one. Figure 4.6: at a
#   crossing CNMP interpolates the two trajectories through the point; CNEP's gate commits to
#   one expert, which usually draws one trajectory — but an exactly ambiguous context trains
#   that expert on both continuations, and with longer training it can learn their average too.
# * Winner-take-all is what makes CNEP commit; the gate-weighted mixture (CNEP-MoE) averages
#   again whenever the gate hesitates.
#
# ## Exercises
#
# 1. **check** Take the thesis' Eq. 4.2 literally, $+\alpha_2 \mathcal L_{batch}$. Recompute the
#    entropy part for the four hand-made gates of Section 3: which gate would training now prefer?
# 2. **check** Run `cf.gate_trace` for `"CNEP-Uni"` (no batch entropy) and `"CNEP-UnSpec"` (no
#    individual entropy). Which term prevents the collapse, and which one makes the gate decisive?
#    Compare the entropy curves with those above.
# 3. **explore** Repeat the CNEP-Rec trace with seeds 1 to 4. How often does it collapse, and does
#    plain CNEP ever fail to split?
# 4. **explore** Give the bimodal CNEP $K = 4$ experts (`cf.gate_trace("CNEP", ..., n_experts=4)`).
#    How many experts does the gate end up using (`usage`), and how does the rescaling of the
#    entropy weights enter?
# 5. **explore** Keep the Figure 4.5 networks (`cf.figure_4_5(..., keep_models=True)`) and read the
#    CNEP out as a mixture, `model.predict(..., mode="moe")`, from the novel start. How far is the
#    mixture mean from the average, and why?
# 6. **explore** In Figure 4.6, move the conditioning point from the ramps' crossing $(0.5, 0)$ up
#    to $(0.5, 0.3)$ in small steps and plot the four gate probabilities. Where does the gate switch
#    experts, and what does CNMP draw along the way?
