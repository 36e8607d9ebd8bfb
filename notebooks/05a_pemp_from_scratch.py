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
# # PEMP: a phase that oscillates
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * build the positional encoding of Eq. 5.1 by hand and say what each of its columns contributes;
# * turn a CNMP into a PEMP by swapping its phase input and nothing else;
# * reproduce Table 5.1 (ProMP, CNMP and PEMP on two periodic sets) with a contextual ProMP that is
#   really conditioned on the observations;
# * read training curves (Figure 5.4) and compare PEMPs of several sizes.
#
# **Prerequisites**: [01](01_movement_primitives.ipynb) (ProMP) and [02](02_cnp_from_scratch.ipynb)
# (CNMP). Concepts: sines and cosines of several frequencies, least squares.
#
# **Time**: `quick` about 7 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# A CNMP (notebook 02) receives time as a single number $t \in [0, 1]$ that grows from the start
# of a movement to its end. That suits a reach; it suits a rhythm badly: to draw five waves, the
# network has to bend a straight line into ten turns with its ReLUs. Thesis Section 5 replaces
# $t$ by a **positional encoding** (Eq. 5.1), the bank of sines and cosines that transformers use
# to tell positions apart, and calls the result PEMP (Positional-Encoding Movement Primitives).
#
# This notebook
#
# 1. builds the encoding by hand and shows what each column contributes;
# 2. builds PEMP from the package's CNMP by swapping the phase input, nothing else;
# 3. reproduces Table 5.1 (held-out error of ProMP, CNMP and PEMP on two periodic sets) with a
#    contextual ProMP that is, unlike the thesis author's, really conditioned on the observations;
# 4. reproduces Figure 5.4 (training curves), including smaller PEMPs.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
import torch

import lfdbook
from lfdbook.baselines.promp import ProMP
from lfdbook.chapters import pemp_from_scratch as px
from lfdbook.chapters.common import MODEL_SIZES, make_periodic_model
from lfdbook.models.cnp import CNMP
from lfdbook.models.pemp import PEMP
from lfdbook.models.phases import PositionalEncoding, step_index_scale
from lfdbook.profiles import get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
cfg = px.profile_settings(PROFILE, SEED)
print(f"profile {PROFILE}: sets {cfg['sets']}, seeds {cfg['seeds']}, {cfg['n_iters']} "
      f"iterations per training, {len(cfg['counts'])} ProMP basis counts")
notebook_start = time.perf_counter()

# %% [markdown]
# ## The periodic sets
#
# Both sets of Section 5.3.1 repeat one cycle shape $s$ a random number of times
# $c \in \{1, \dots, 5\}$ with a random phase offset $\varphi \in [0, 1)$:
#
# $$y(t) = 0.98\, s(c\, t + \varphi) + \sigma \varepsilon,
#   \qquad t = k / 1199,\ k = 0, \dots, 1199.$$
#
# The *simple* set uses $s(u) = \sin 2\pi u$ and $\sigma = 0.02$; the *complex* one repeats a full
# period of $0.6 \sin x + 0.3 \sin 2.5x + 0.1 \sin 5x$ (which first repeats at $x = 4\pi$) with
# $\sigma = 0.01$. Each trajectory carries its frequency as a task parameter $g = c / 5$; the
# models receive $g$ with every observation and query. As in the thesis, 180 trajectories train
# and 20 are held out for the tests.

# %%
setups = {name: px.periodic_setup(name, **cfg["setup"]) for name in px.PERIODIC_SETS}
fig, axes = plt.subplots(1, 2, figsize=(11, 3), sharey=True)
for ax, (name, s) in zip(axes, setups.items(), strict=True):
    for c in range(1, 6):
        i = np.flatnonzero(s.train.labels == c)[0]
        ax.plot(s.train.t, s.train.Y[i, :, 0] + 2.2 * (c - 1), lw=0.8)
    ax.set_title(f"{name} set: one trajectory per cycle count (offset for clarity)")
    ax.set_xlabel("t")
    ax.set_yticks([])
plt.show()
print({name: (s.train.n_demos, s.test.n_demos, len(s.tests)) for name, s in setups.items()},
      "(train, held-out trajectories, tests)")

# %% [markdown]
# ## The positional encoding, by hand
#
# Eq. 5.1 maps a position $p$ to $d$ features: column $j$ is $\sin(p\,\omega_j)$ for even $j$
# and $\cos(p\,\omega_j)$ for odd $j$, with $\omega_j = 10000^{-2\lfloor j/2 \rfloor / d}$. The
# thesis author fed the step index, scaled by 0.2, with $d = 27$. The package's
# `PositionalEncoding` takes normalised time instead, $p = 0.2 \cdot 1199\, t$, which gives the same
# numbers on the sampled steps and can also be queried between them.

# %%
def positional_encoding_by_hand(step, dim=27, freq_scale=0.2, base=10000.0):
    """Eq. 5.1 on integer steps, straight from the formula."""
    j = np.arange(dim)
    omega = freq_scale / base ** (2 * (j // 2) / dim)
    angle = np.asarray(step, float)[:, None] * omega[None, :]
    return np.where(j % 2 == 0, np.sin(angle), np.cos(angle))


n_steps = 1200
t = np.linspace(0, 1, n_steps)
pe_hand = positional_encoding_by_hand(np.arange(n_steps))
encoding = PositionalEncoding(27, step_index_scale(n_steps))
pe_pkg = encoding(torch.tensor(t, dtype=torch.float32)[:, None]).numpy()
print(f"largest difference, by hand vs lfdbook: {np.abs(pe_hand - pe_pkg).max():.1e}")

cycles_per_traj = encoding.freqs.numpy()[::2] / (2 * np.pi)
print("oscillations over the whole trajectory, per sine/cosine pair:",
      np.round(cycles_per_traj, 2))

fig, ax = plt.subplots(figsize=(11, 3.2))
ax.imshow(pe_pkg.T, aspect="auto", cmap="RdBu", extent=(0, 1, 26.5, -0.5))
ax.set_xlabel("t")
ax.set_ylabel("column j")
ax.set_title("the 27 columns of the encoding over one trajectory")
plt.show()

# %% [markdown]
# The first pairs oscillate 38, 19, 10, 5 and 2.5 times over a trajectory, the next ones 1.3,
# 0.6, ... times, and the last columns are almost constant, so together they say both *where in a
# cycle* and *where in the movement* a query lies. The network receives ready-made oscillators in
# the range of the demonstrated rhythms (1 to 5 cycles, 2 to 10 for the complex set).
#
# How much that helps shows already without any network. The cell below fits each of the five
# simple rhythms by least squares on three kinds of features: the linear time $t$ that a CNMP
# receives; an 11th-degree polynomial of $t$ (roughly what a ReLU network has to build from $t$);
# the 27 encoding columns; and the encoding with all products of two columns, which a hidden
# layer can form ($\sin a \cos b = \frac12[\sin(a+b) + \sin(a-b)]$ creates every sum and
# difference frequency).

# %%
def least_squares_mse(features, y):
    features = np.hstack([features, np.ones((len(features), 1))])
    coef, *_ = np.linalg.lstsq(features, y, rcond=None)
    return float(np.mean((features @ coef - y) ** 2))


upper = np.triu_indices(27)
products = np.hstack([pe_pkg, pe_pkg[:, upper[0]] * pe_pkg[:, upper[1]]])
feature_sets = {"t": t[:, None], "polynomial(t), degree 11": np.vander(t, 12)[:, :-1],
                "encoding (27)": pe_pkg, "encoding + products": products}
print(f"{'cycles':>6s} " + " ".join(f"{k:>26s}" for k in feature_sets))
fit_errors = {}
for c in range(1, 6):
    y = 0.98 * np.sin(2 * np.pi * (c * t + 0.3))
    fit_errors[c] = {k: least_squares_mse(f, y) for k, f in feature_sets.items()}
    print(f"{c:6d} " + " ".join(f"{fit_errors[c][k]:26.5f}" for k in feature_sets))
# the teaching point of this section, checked: a linear readout of the encoding fits every
# rhythm well, a polynomial of t fails from four cycles on
assert all(fit_errors[c]["encoding (27)"] < 0.02 for c in fit_errors)
assert fit_errors[5]["polynomial(t), degree 11"] > 10 * fit_errors[5]["encoding (27)"]

# %% [markdown]
# ## PEMP is a CNMP with another phase
#
# Everything else stays: the encoder reads $[\phi(t), g, y]$ for every observation, the mean of
# the encodings is the representation $r$, and the decoder maps $[r, \phi(t_q), g]$ to the mean
# and standard deviation of $y(t_q)$. Only $\phi$ changes: $\phi(t) = t$ in CNMP, the 27-column
# encoding in PEMP. The package builds PEMP exactly that way, by handing the encoding to CNMP's
# constructor, so the two models below differ only in the first layers' input width.
#
# Sizes: two hidden layers of 256 in the encoder and the decoder, latent size 256. The thesis
# author's sizes were one hidden layer of 256; with it, PEMP learns about four times more slowly
# here (`benchmarks/periodic_probe.py`), so both models get two. The training recipe is the
# author's (batch 20, up to 100 observations and 100 targets per trajectory) except for Adam's
# learning rate, 1e-3 instead of 3e-4, for the same reason: CPU minutes instead of GPU days.

# %%
sizes = dict(d_y=1, d_gamma=1, encoder_widths=(256, 256), latent_dim=256,
             decoder_widths=(256, 256))
seed_everything(SEED)
pemp_by_hand = CNMP(**sizes, phase=PositionalEncoding(27, step_index_scale(n_steps)))
seed_everything(SEED)
pemp_pkg = PEMP(**sizes, pe_dim=27, pe_scale=step_index_scale(n_steps))
query = torch.rand(3, 7, 1)
obs = (torch.rand(3, 5, 1), torch.rand(3, 5, 1), torch.ones(3, 5, dtype=torch.bool))
gamma_o, gamma_q = torch.rand(3, 5, 1), torch.rand(3, 7, 1)
same = torch.equal(pemp_by_hand(*obs, query, gamma_o, gamma_q)[0],
                   pemp_pkg(*obs, query, gamma_o, gamma_q)[0])
print(f"CNMP with the encoding as phase == lfdbook.models.pemp.PEMP: {same}")
assert same
for kind in ("CNMP", "PEMP"):
    model = make_periodic_model(kind)
    print(f"{kind}: {sum(p.numel() for p in model.parameters()):,} parameters")
n_params = {size: sum(p.numel() for p in make_periodic_model("PEMP", size).parameters())
            for size in MODEL_SIZES}
n_cnmp = sum(p.numel() for p in make_periodic_model("CNMP").parameters())
for size in px.SMALLER_SIZES:
    print(f"{size} PEMP (widths {MODEL_SIZES[size][1]}): {n_params[size]:,} parameters, "
          f"{100 * n_params[size] / n_cnmp:.0f} % of CNMP's")

# %% [markdown]
# ## The contextual ProMP, conditioned properly
#
# The thesis' baseline is a ProMP per basis count whose weight distribution depends on the
# frequency through a Gaussian mixture over $[g, w]$ (Section 5.3; `lfdbook.baselines.promp`):
# conditioning the mixture on $g$ gives the weight prior of that frequency, and conditioning the
# ProMP on the observed points gives the prediction. Two things about the thesis' numbers:
#
# * the author's test dropped the ProMP that `condition_position` returns, so their ProMP never
#   saw the observations, only $g$; with a random phase, the frequency alone predicts a flat line;
# * the thesis reports the best of 30 basis counts *on the test set*. Here the count is chosen on
#   validation trajectories (held out of the training set, not the test set); the test-set
#   optimum is reported as an *oracle* next to it.

# %%
promp_start = time.perf_counter()
promps = {name: px.promp_baseline(setups[name], cfg["counts"]) for name in cfg["sets"]}
for name, p in promps.items():
    sweep = p["sweeps"]["validation"]
    print(f"{name}: validation picks {sweep.best} bases, the oracle {p['sweeps']['oracle'].best}"
          f" ({p['wall_s']:.0f} s)")
fig, axes = plt.subplots(1, len(promps), figsize=(5.5 * len(promps), 3), squeeze=False)
for ax, (name, p) in zip(axes[0], promps.items(), strict=True):
    for label, sw in (("validation tests", p["sweeps"]["validation"]),
                      ("test set (oracle)", p["sweeps"]["oracle"])):
        ax.semilogy(sw.candidates, sw.score, "o-", ms=3, label=label)
    ax.set_xlabel("basis functions")
    ax.set_ylabel("whole-trajectory MSE")
    ax.set_title(f"ProMP basis sweep, {name} set")
    ax.legend()
plt.show()

# %% [markdown]
# ## Training PEMP and CNMP
#
# The next cell trains every network of this profile: PEMP and CNMP on each set and seed, and
# two smaller PEMPs on the simple set. The trainings run in two processes with one thread each
# (`px.run_periodic_grid`), which on two cores is about twice as fast as one after the other.
# Every 1/12 of the run, 200 of the tests are scored for a held-out learning curve.

# %%
examples = {name: px.example_test_indices(setups[name]) for name in cfg["sets"]}
jobs = px.periodic_jobs(PROFILE, examples, seed=SEED)
train_start = time.perf_counter()
runs = px.run_periodic_grid(jobs, processes=2)
train_wall = time.perf_counter() - train_start
for r in runs:
    print(f"{r['kind']:4s} {r['size']:6s} {r['set']:7s} seed {r['seed']}: "
          f"{r['n_params']:7,d} parameters, {r['wall_s']:5.0f} s, held-out MSE "
          f"{np.mean(r['unobserved']):.4f} (unobserved points)")
print(f"all trainings: {train_wall:.0f} s")

# %% [markdown]
# Conditioned on a handful of points, the three models on one held-out trajectory per cycle
# count (the right-hand panels of the thesis' Figures 5.2 and 5.3):

# %%
for name in cfg["sets"]:
    s = setups[name]
    chosen = ProMP(promps[name]["ProMP"]["count"], contextual=True).fit(s.train)
    nets = {kind: next(r for r in runs if r["kind"] == kind and r["set"] == name
                       and r["size"] == "thesis" and r["seed"] == cfg["seeds"][0])
            for kind in ("PEMP", "CNMP")}
    idx = examples[name]
    fig, axes = plt.subplots(1, len(idx), figsize=(3.2 * len(idx), 2.6), sharey=True,
                             squeeze=False)
    for ax, (k, test_i) in zip(axes[0], enumerate(idx), strict=True):
        traj, obs_steps = s.tests.traj[test_i], s.tests.obs[test_i]
        y = s.test.Y[traj, :, 0]
        ax.plot(s.test.t, y, color="0.6", lw=2, label="held-out truth")
        ax.plot(s.test.t, chosen.predict(s.test.t[obs_steps], s.test.Y[traj][obs_steps],
                                         s.test.t, s.test.context[traj])[:, 0], lw=1,
                label="ProMP")
        for kind, r in nets.items():
            ax.plot(s.test.t, np.asarray(r["examples"][k])[:, 0], lw=1, label=kind)
        ax.plot(s.test.t[obs_steps], y[obs_steps], "k.", ms=5, label="observed")
        ax.set_title(f"{s.test.labels[traj]} cycles, {len(obs_steps)} points", fontsize=9)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{name} set", y=1.02)
    plt.show()

# %% [markdown]
# ## Table 5.1
#
# Two numbers per model, both mean squared errors against the held-out trajectory, averaged over
# the tests and then over training seeds (± the standard deviation over seeds):
#
# * `whole_trajectory_error`: over every step, observed ones included: what Table 5.1 says it
#   reports (the author's code computed an L2 norm with masking bugs; we do not repeat them);
# * `unobserved_mse`: over the steps that were *not* observed, the honest measure of
#   conditioning, since a model could score well on the observed steps by copying them.
#
# Below the table, PEMP is tested against each other model one-sided: with the
# [Wilcoxon signed-rank test](00s_statistics.ipynb#wilcoxon-signed-rank-test) over the test
# trajectories and with Welch's t-test over the seeds' mean errors.

# %%
table = px.table_5_1(runs, promps)
thesis = {("ProMP", "simple"): 0.015, ("CNMP", "simple"): 0.015, ("PEMP", "simple"): 0.007,
          ("ProMP", "complex"): 0.010, ("CNMP", "complex"): 0.013, ("PEMP", "complex"): 0.006}
print(f"{'method':24s} {'set':8s} {'seeds':>5s} {'whole trajectory':>18s} "
      f"{'unobserved points':>18s} {'thesis':>7s}")
for e in table["table"]:
    ref = thesis.get((e["method"], e["set"]))
    print(f"{e['method']:24s} {e['set']:8s} {e['n']:5d} "
          f"{e['whole_trajectory_error']:9.4f} ± {e['whole_trajectory_error_std']:.4f} "
          f"{e['unobserved_mse']:9.4f} ± {e['unobserved_mse_std']:.4f} "
          f"{'' if ref is None else f'{ref:7.3f}'}")
print()
for name, versus in table["tests"].items():
    for other, res in versus.items():
        welch = "n/a" if res["welch_p"] is None else f"{res['welch_p']:.3g}"
        print(f"{name}: PEMP vs {other}: ratio {res['ratio']:.3f}, PEMP better on "
              f"{100 * res['tests_won']:.0f} % of tests, Wilcoxon p = {res['wilcoxon_p']:.2g}, "
              f"Welch over seeds p = {welch}")

# %% [markdown]
# What to read from it (the `full` numbers are in the reproduction report):
#
# * **PEMP against CNMP** is the thesis' effect, and it is large: with the same network, data,
#   recipe and number of iterations, the positional encoding brings the held-out error down by
#   a factor of several on both sets (`full`, 3 seeds: about 12 times on the simple set and 3.5
#   times on the complex one). The assertion below fails if that disappears.
# * **ProMP, conditioned properly, is the best model on these sets.** A sinusoid of known
#   frequency and unknown phase is, to a ProMP, a Gaussian over a two-dimensional subspace of
#   its weights, and Gaussian conditioning on the observed points recovers the phase exactly
#   from one or two points; the networks have to learn that inference. The thesis' ProMP
#   number (0.015) is neither this nor the frequency-only ProMP its code measured (row
#   *ProMP (frequency only)*: a flat mean, error about $0.98^2 / 2$), so the pattern
#   "PEMP beats ProMP" of Table 5.1 does not hold once the baseline sees the observations.
# * The thesis' absolute numbers are not comparable with ours: their metric was a norm with
#   masking bugs and their networks trained for far longer.

# %%
if PROFILE != "smoke":
    # the thesis' main effect, with margins from real runs: PEMP's held-out error is at most
    # half of CNMP's on every set trained (measured ratios: 0.13 quick; 0.08 simple and 0.29
    # complex in full)
    for name, versus in table["tests"].items():
        assert versus["CNMP"]["ratio"] < 0.5, (name, versus["CNMP"])
        assert versus["CNMP"]["tests_won"] > 0.75, (name, versus["CNMP"])

# %% [markdown]
# ## Figure 5.4: training curves
#
# The thesis plots the training losses of several PEMP and CNMP trainings on the simple set and
# notes that PEMP converges faster "even with considerably smaller model sizes". Below: the
# negative log-likelihood (moving average over 250 iterations) against iterations and against
# training time, and the held-out error on 200 tests along the way. The *medium* PEMP (widths
# 128) has 28 % of CNMP's parameters, the *small* one (widths 64) 8 %.

# %%
fig54 = px.figure_5_4(runs, "simple")
colours = {("PEMP", "thesis"): "C0", ("CNMP", "thesis"): "C1", ("PEMP", "medium"): "C2",
           ("PEMP", "small"): "C3"}
fig, axes = plt.subplots(1, 3, figsize=(15, 3.4))
for c in fig54["curves"]:
    label = (f"{c['kind']} {c['size']} ({c['n_params']:,} parameters)"
             if c["seed"] == cfg["seeds"][0] else None)
    colour = colours[(c["kind"], c["size"])]
    axes[0].plot(c["iters"], c["loss"], color=colour, lw=1, label=label)
    axes[1].plot(c["wall_s"], c["loss"], color=colour, lw=1, label=label)
    axes[2].semilogy(c["heldout_iters"], c["heldout_unobserved"], "o-", ms=3, color=colour,
                     label=label)
axes[0].set_xlabel("iteration")
axes[1].set_xlabel("training time, one thread [s]")
for ax in axes[:2]:
    ax.set_ylabel("training NLL (smoothed)")
axes[2].set_xlabel("iteration")
axes[2].set_ylabel("held-out MSE, unobserved points")
axes[0].legend(fontsize=8)
fig.suptitle(f"simple set, seeds {list(cfg['seeds'])}")
plt.show()

print(f"{'seed':>4s} {'PEMP size':>9s} {'CNMP final NLL':>15s} "
      f"{'PEMP reaches it at':>19s} {'fraction':>9s} {'seconds (PEMP / CNMP)':>22s}")
for c in fig54["convergence"]:
    reach = c["pemp_iters_to_cnmp_final"]
    frac = "never" if reach is None else f"{c['fraction']:.2f}"
    secs = ("" if reach is None
            else f"{c['pemp_seconds_to_cnmp_final']:.0f} / {c['cnmp_seconds']:.0f}")
    print(f"{c['seed']:4d} {c['pemp_size']:>9s} {c['cnmp_final_loss']:15.3f} "
          f"{str(reach):>19s} {frac:>9s} {secs:>22s}")

# %%
if PROFILE != "smoke":
    # Figure 5.4's claim as the text above states it: PEMP reaches CNMP's final training loss in at
    # most half the iterations, for every seed (measured: 0.31 quick; 0.11-0.23 full)
    fractions = [c["fraction"] for c in fig54["convergence"] if c["pemp_size"] == "thesis"]
    assert all(f is not None and f <= 0.5 for f in fractions), fractions

# %% [markdown]
# ## Saving the results (`full` profile)

# %%
if PROFILE == "full":
    import json
    from pathlib import Path

    from lfdbook.results import ExperimentResult, ResultRow

    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    wall = time.perf_counter() - notebook_start
    command = "make reproduce (notebooks/05a_pemp_from_scratch.py, PROFILE=full)"
    ExperimentResult("table_5_1", PROFILE, list(cfg["seeds"]), table["rows"], wall,
                     command).save(out)
    thesis_size = [c for c in fig54["convergence"] if c["pemp_size"] == "thesis"]
    supported = all(c["fraction"] is not None and c["fraction"] <= 0.5 for c in thesis_size)
    rows54 = [ResultRow.single("PEMP vs CNMP", "simple", "claim", supported,
                               statistic="claim", n=len(thesis_size))]
    for size in ("thesis", *px.SMALLER_SIZES):
        group = [c for c in fig54["convergence"] if c["pemp_size"] == size]
        label = "PEMP" if size == "thesis" else f"PEMP-{size}"
        fr = [c["fraction"] for c in group if c["fraction"] is not None]
        if group:
            rows54.append(ResultRow.single(label, "simple", "seeds_reaching_cnmp_final",
                                           len(fr) / len(group), statistic="rate",
                                           n=len(group)))
        if fr:  # one fraction per seed that reached it
            rows54.append(ResultRow.over_seeds(label, "simple",
                                               "iterations_to_cnmp_final_fraction", fr))
    ExperimentResult("figure_5_4", PROFILE, list(cfg["seeds"]), rows54, wall, command).save(out)
    # the curves themselves, for the report's figure (rounded: a plot needs no more digits)
    curves = out / "curves"
    curves.mkdir(exist_ok=True)
    (curves / "figure_5_4.json").write_text(json.dumps(px.rounded(fig54, 5)) + "\n")
    print("wrote", sorted(p.name for p in out.glob("*5_*.json")), "and curves/figure_5_4.json")

# %% [markdown]
# ## Summary
#
# * The positional encoding of Eq. 5.1 hands the network a bank of oscillators; a linear readout
#   of it already fits every demonstrated rhythm, where a polynomial of $t$ fails from four
#   cycles on.
# * PEMP is CNMP with that encoding as its phase input. With everything else equal it reaches
#   CNMP's final training loss in a fraction of the iterations and a held-out error several
#   times lower than CNMP's, on both sets. A PEMP with 28 % of CNMP's parameters is about as
#   good as the full-size one; at 8 % it still reaches CNMP's final loss sooner than CNMP in
#   every `full` run (after 27-80 % of the iterations), but its held-out error varies a lot
#   between seeds (0.10-0.25 against CNMP's 0.24-0.29).
# * A contextual ProMP that is conditioned on the observations (which the thesis' was not) is
#   better than both networks on these idealised sinusoids: the thesis' ProMP row does not
#   survive a fair baseline, its PEMP-versus-CNMP result does.
#
# ## Exercises
#
# 1. **check** Replace the encoding's base 10000 by 100 (`PositionalEncoding(27, scale, base=100)`).
#    Which columns change, and what happens to the least-squares fits and to PEMP's training curve?
# 2. **explore** Give CNMP the author's learning rate 3e-4 and PEMP 1e-3 (or the other way round)
#    with `px.train_periodic(..., lr=...)`. How much of the gap is the learning rate?
# 3. **explore** Make the rhythm irregular: draw a different frequency for each half of a
#    trajectory. Which model degrades first, and why does the ProMP's Gaussian weight prior suffer
#    most?
# 4. **explore** Query a trained PEMP at `t` beyond 1 (extrapolating the rhythm). Why does CNMP fail
#    there and PEMP not entirely? Which encoding columns are to blame for what remains?
#    `predict` accepts only query times in $[0, 1]$: call the model itself, `model(obs_t, obs_y,
#    obs_mask, query_t)` (the `forward` that `predict` wraps), on tensors shaped as `predict` shapes
#    them, which does not check the range.
