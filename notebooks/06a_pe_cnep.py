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
# # Beyond the thesis: PE-CNEP on rhythmic skills with several modes
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * build a data set that is rhythmic and multimodal at once, with one drifting dimension;
# * give CNEP's experts PEMP's positional encoding, and feed $t$ and $\mathrm{PE}(t)$ together;
# * compare five parameter-matched networks on the same held-out trajectories;
# * say when the linear phase is worth its extra input beside the encoding.
#
# **Prerequisites**: [04a](04a_cnep_from_scratch.ipynb) (CNEP) and
# [05a](05a_pemp_from_scratch.ipynb) (PEMP, the positional encoding).
#
# **Time**: `quick` about 3 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# Chapter 4 gave CNMP a gate and a team of experts (CNEP) so that it stops averaging the modes
# of a multimodal skill; Chapter 5 gave it an oscillating phase (PEMP) so that it stops
# drawing every wave of a rhythm point by point. Thesis Section 6.3 closes with two proposals
# that were never implemented:
#
# * put PEMP's positional encoding *inside* CNEP, so that each expert gets the oscillators;
# * feed the linear phase $t$ and the encoding $\mathrm{PE}(t)$ **together**, because in a real
#   rhythmic skill some joints oscillate while others move once, and the network can then
#   pick, output by output, the time feature that suits it.
#
# The thesis reports no experiment for either, so there is no number to reproduce here: this
# notebook is a small study of its own. It builds a data set that is rhythmic and multimodal
# at the same time, with one drifting (non-periodic) dimension, and compares five
# parameter-matched networks on the same held-out trajectories:
#
# | model | phase input | decoder |
# |---|---|---|
# | CNMP | $t$ | one query network |
# | PEMP | $\mathrm{PE}(t)$ | one query network |
# | CNEP | $t$ | gate + 3 experts |
# | PE-CNEP | $\mathrm{PE}(t)$ | gate + 3 experts |
# | PE-CNEP-both | $[t, \mathrm{PE}(t)]$ | gate + 3 experts |
#
# Everything lives in `lfdbook.chapters.pe_cnep`; the models are the package's `CNMP` and `CNEP`
# with a different `phase` module (`LinearPhase`, `PositionalEncoding`, `LinearAndPositional`).

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np

import lfdbook
from lfdbook.chapters import pe_cnep as bp
from lfdbook.models.sizing import n_params
from lfdbook.profiles import get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
cfg = bp.STUDY_PROFILES[PROFILE]
seeds = [SEED + s for s in cfg["seeds"]]
print(f"profile {PROFILE}: {cfg['n_iters']} iterations per network, seeds {seeds}, "
      f"data {cfg['data']}, {cfg['n_reps']} tests per held-out trajectory and protocol")
notebook_start = time.perf_counter()

# %% [markdown]
# ## A rhythmic skill with three modes and a drift
#
# Each demonstration has two dimensions. The first, $y_0$, oscillates with $c$ cycles over the
# movement, $c$ drawn uniformly from $[2, 3]$ for every demonstration (a real number, and
# no task parameter tells the model what it is: the network has to read the frequency off the
# observations). Its waveform depends on the mode:
#
# * mode 0, *sine*: $\sin 2\pi c t$;
# * mode 1, *anti-phase*: $-\sin 2\pi c t$;
# * mode 2, *two-harmonic*: $0.6\,(\cos 2\pi c t - \cos 4\pi c t)$,
#
# scaled by an amplitude $A \sim U(0.8, 1)$. The second dimension, $y_1$, does not repeat: it
# moves smoothly ($3t^2 - 2t^3$) from 0 to an end value around $+0.8$, $-0.8$ or $0$ depending
# on the mode ($\pm 0.3$ per demonstration). This is the case Section 6.3 has in mind:
# one output repeats, the other does not. Every demonstration starts at $(0, 0)$,
# so the start point says nothing about the mode. Noise $\sigma = 0.02$ on every value.
#
# A quarter of each mode is held out for every score below; of the rest, 15 % pick each
# network's best weights during training (validation) and the others train it.

# %%
split = bp.study_split(**cfg["data"])
print(f"{len(split.fit)} training / {len(split.val)} validation / {len(split.test)} held-out "
      f"demonstrations of {split.fit.demos.n_steps} steps; held-out per mode: "
      f"{np.bincount(split.test.labels).tolist()}")
fig, axes = plt.subplots(1, 2, figsize=(12, 3.4))
bp.plot_dataset(split.fit, *axes)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Five parameter-matched networks
#
# All five share the encoder (two hidden layers of 128, latent size 128) and the recipe (Adam
# at 1e-3, batches of 32, up to 10 observations and 20 targets per sample, best validation
# weights kept). PE-CNEP-both, with three experts of two hidden layers of 96, sets the
# parameter budget; the query network of CNMP and PEMP and the experts of the other two CNEPs
# get the hidden width that comes nearest to it (`bp.matched_width`). The CNEPs use the
# author's loss weights and draw one set of context times per batch, which Chapter 4 found is
# what makes the gate split the batch by mode; CNMP and PEMP draw them per sample (their
# better setting).
#
# The encoding is Eq. 5.1 on normalised time with 16 features, the fastest column at 8 cycles
# per trajectory and base 100, so that its eight frequencies (each 1.78 times the next) are
# spread around the demonstrated 2-3 cycles. The author's step-index encoding of Chapter 5
# (base 10000, 0.2 rad per step) is printed beside it for comparison: over 200 steps its
# frequencies fall off by a factor of 3.16 per pair, so most of its columns barely move
# within one trajectory.

# %%
from lfdbook.models.phases import PositionalEncoding, step_index_scale

for name, enc in [("this study", bp.make_phase("positional")),
                  ("step index", PositionalEncoding(bp.PE_DIM, step_index_scale(200)))]:
    cycles = enc.freqs[::2].numpy() / (2 * np.pi)
    print(f"{name:10s}: cycles per trajectory of its {len(cycles)} frequencies: "
          f"{np.array2string(cycles, precision=2)}")

# %%
counts = {m: n_params(bp.make_model(m)) for m in bp.METHODS}
for m in bp.METHODS:
    print(f"{m:13s} phase {bp.PHASES[m]:18s} hidden width {bp.matched_width(m):3d}   "
          f"{counts[m]:,} parameters")
spread = (max(counts.values()) - min(counts.values())) / max(counts.values())
print(f"check: parameter counts within 2% of each other: {spread < 0.02} "
      f"({100 * spread:.2f}%)")

# %% [markdown]
# ## Training
#
# Every (model, seed) pair trains once; the checkpoints are cached under
# `build/cache/beyond_pe_cnep`, keyed by a hash of everything that determines them, so a
# second run of this notebook (or the `full` profile after `quick`) only loads them.

# %%
start = time.perf_counter()
runs = bp.train_all(split, cfg["data"], n_iters=cfg["n_iters"], seeds=seeds,
                    processes=cfg["processes"])
print(f"{len(runs)} trainings ready in {time.perf_counter() - start:.1f} s "
      f"({sum(info['cached'] for _, info in runs.values())} from the cache)")
for (m, s), (_, info) in runs.items():
    print(f"  {m:13s} seed {s}: training took {info['wall_s']:.1f} s"
          + (" (recorded when it was trained; loaded from the cache)" if info["cached"] else ""))
train_walls = {m: [runs[(m, s)][1]["wall_s"] for s in seeds] for m in bp.METHODS}

# %% [markdown]
# Is the budget enough? The validation error (random contexts of 1 to 10 points, so it never
# reaches zero) along the training of every network, first seed; a curve that still falls
# steeply at the end means that model would gain from a longer run.

# %%
fig, ax = plt.subplots(figsize=(7, 3.4))
for j, m in enumerate(bp.METHODS):
    info = runs[(m, seeds[0])][1]
    ax.plot(info["val_iters"], info["val_mse"], color=f"C{j}", label=m)
ax.set_xlabel("iteration")
ax.set_ylabel("validation MSE")
ax.set_yscale("log")
ax.legend(fontsize=8)
plt.show()
for m in bp.METHODS:
    late = []
    for s in seeds:
        info = runs[(m, s)][1]
        v, it = np.array(info["val_mse"]), np.array(info["val_iters"])
        # relative gain of the best score over the last quarter of the training
        early = v[it <= 0.75 * it[-1]].min()
        late.append((early - v.min()) / early)
    print(f"{m:13s} validation MSE improved by {100 * np.mean(late):4.1f}% in the last "
          f"quarter of training (mean over seeds)")

# %% [markdown]
# ## The held-out protocols
#
# Every held-out trajectory is scored under three conditioning protocols, each with the same
# seeded observations for all five models:
#
# * **random**: the shared start point plus 4 steps drawn from the whole trajectory;
# * **first cycle**: the start plus 4 steps from the first cycle only ($0 < t \le 1/c$), so
#   the model has to continue the rhythm, and the drift, from one observed cycle;
# * **start only**: nothing but the shared start. It is the same point for every mode and
#   every frequency, so no model can know the answer; the protocol is there to show *how*
#   each model deals with that (blend the modes, or commit to one), not to rank them.
#
# The model predicts every step; the score is the mean squared error over all steps and both
# dimensions against the recorded trajectory, averaged over the tests of a trajectory (one
# number per trajectory, so that the five models are compared on the same items).
#
# Mode choice is measured two ways. For the CNEPs, the argmax of the gate, with each expert
# mapped to the mode it is chosen for most often on the *training* set (same protocol,
# `bp.fit_expert_map`). For all five, the mode whose noise-free curve (drawn with the
# trajectory's own frequency, amplitude and drift) is nearest to the prediction (CNEP: the
# winner-take-all expert's).

# %%
test_rngs = {p: np.random.default_rng(1000 + i) for i, p in enumerate(bp.PROTOCOLS)}
tests = {p: bp.conditioning_tests(split.test, p, n_reps=cfg["n_reps"], rng=test_rngs[p])
         for p in bp.PROTOCOLS}
scores = {}  # (method, seed, protocol) -> evaluate() output
for (m, s), (model, _) in runs.items():
    emap = bp.fit_expert_map(model, split.fit, seed=s) if m in bp.EXPERT_METHODS else None
    for p in bp.PROTOCOLS:
        scores[(m, s, p)] = bp.evaluate(model, split.test, tests[p], expert_map=emap)


def seed_means(metric, method, protocol):
    """One number per seed: the mean over held-out trajectories (or the scalar metric)."""
    return [float(np.mean(scores[(method, s, protocol)][metric])) for s in seeds]


for p in bp.PROTOCOLS:
    print(f"\nprotocol {p}: held-out MSE per seed (mean over {len(split.test)} trajectories)")
    print(f"{'model':13s} " + " ".join(f"seed {s:<5d}" for s in seeds)
          + "   mean ± std   periodic   drift")
    for m in bp.METHODS:
        v = seed_means("mse", m, p)
        print(f"{m:13s} " + " ".join(f"{x:10.4f}" for x in v)
              + f"   {np.mean(v):.4f} ± {np.std(v, ddof=1) if len(v) > 1 else 0:.4f}"
              + f"   {np.mean(seed_means('mse_periodic', m, p)):.4f}"
              + f"   {np.mean(seed_means('mse_drift', m, p)):.4f}")

fig, axes = plt.subplots(1, len(bp.PROTOCOLS), figsize=(15, 3.6))
for ax, p in zip(axes, bp.PROTOCOLS, strict=True):
    bp.plot_mse_bars(ax, {m: seed_means("mse", m, p) for m in bp.METHODS},
                     title=f"protocol: {p} (bars: mean over seeds, dots: seeds)")
plt.tight_layout()
plt.show()

# %% [markdown]
# Two ingredients can be read off the per-dimension columns. The encoding should help the
# rhythmic dimension: compare each linear-phase model with its encoded twin (CNMP with PEMP,
# CNEP with PE-CNEP). The linear phase should help the drift, the one dimension that does not
# repeat: compare PE-CNEP with PE-CNEP-both on $y_1$, above all under the first-cycle
# protocol, where the drift has to be extrapolated from the first third to half of the
# movement (one cycle).

# %%
rhythm_wins = {}
for p in ("random", "first_cycle"):
    for lin, enc in (("CNMP", "PEMP"), ("CNEP", "PE-CNEP")):
        wins = [a < b for a, b in zip(seed_means("mse_periodic", enc, p),
                                      seed_means("mse_periodic", lin, p), strict=True)]
        rhythm_wins[p, enc] = all(wins)
        print(f"check: {enc} draws the rhythm (y0) better than {lin} ({p}), every seed: "
              f"{all(wins)} ({sum(wins)} of {len(seeds)})")
    wins = [a < b for a, b in zip(seed_means("mse_drift", "PE-CNEP-both", p),
                                  seed_means("mse_drift", "PE-CNEP", p), strict=True)]
    print(f"check: PE-CNEP-both follows the drift (y1) better than PE-CNEP ({p}), every "
          f"seed: {all(wins)} ({sum(wins)} of {len(seeds)})")

# %% [markdown]
# ## Do the models choose a mode?
#
# A CNMP or PEMP has no way to commit to one mode: where the observations leave the mode
# open, the answer with the least squared error is a blend of the modes' curves. A CNEP's
# gate picks one expert instead. The first table asks how the predictions relate to the
# modes when there *are* informative observations: `to nearest mode` is the MSE of the
# prediction to the nearest noise-free mode curve of the trajectory (each mode drawn with the
# trajectory's own frequency, amplitude and drift offset), `to mode mean` the MSE to the
# average of its three mode curves; a model that commits is near one curve and far from
# their average. `nearest = true` is how often the nearest curve belongs to the true mode,
# `gate = true` how often the gate's expert does.

# %%
for p in ("random", "first_cycle"):
    print(f"\nprotocol {p} (means over seeds)")
    print(f"{'model':13s} {'to nearest mode':>16s} {'to mode mean':>13s} {'nearest = true':>15s}"
          f" {'gate = true':>12s}")
    for m in bp.METHODS:
        gate = (f"{np.mean(seed_means('gate_accuracy', m, p)):12.3f}"
                if m in bp.EXPERT_METHODS else f"{'-':>12s}")
        print(f"{m:13s} {np.mean(seed_means('mse_nearest_mode', m, p)):16.4f} "
              f"{np.mean(seed_means('mse_mode_mean', m, p)):13.4f} "
              f"{np.mean(seed_means('template_accuracy', m, p)):15.3f} {gate}")
    for m in bp.METHODS:
        near = np.mean(seed_means("mse_nearest_mode", m, p))
        blend = np.mean(seed_means("mse_mode_mean", m, p))
        print(f"check: {m} ({p}) commits to a mode (nearer one mode than their mean): "
              f"{near < blend}")
    pemp_acc = np.mean(seed_means("template_accuracy", "PEMP", p))
    pe_acc = max(np.mean(seed_means("template_accuracy", m, p)) for m in bp.EXPERT_METHODS)
    print(f"check: PEMP's prediction is nearest the true mode's curve at least as often as the "
          f"best CNEP's ({p}): {pemp_acc >= pe_acc} ({pemp_acc:.3f} vs {pe_acc:.3f})")

# %% [markdown]
# The start-only protocol is the clean test of blending, but the rhythmic dimension cannot
# show it: the start does not reveal the frequency either, so every model's $y_0$ is smeared
# over frequencies. The drift dimension does not depend on the frequency. Its end value is
# about +0.8, -0.8 or 0 depending on the mode, so a model that blends predicts an end near
# the mean of those levels, while each expert of a CNEP that has split the modes should hold
# one of the levels, and the gate then picks one of them (with the probability shown as
# `top gate`). Means over the held-out trajectories and seeds:

# %%
levels = np.array(bp.DRIFT_LEVELS)
print(f"mode levels of the drift end: {levels.tolist()}, their mean {levels.mean():+.2f}")
print(f"{'model':13s} {'predicted end':>14s} {'experts (sorted)':>24s} {'top gate':>9s}")
for m in bp.METHODS:
    end = np.mean(seed_means("drift_end", m, "start_only"))
    if m in bp.EXPERT_METHODS:
        ex = np.mean([np.sort(scores[(m, s, "start_only")]["expert_drift_end"])
                      for s in seeds], axis=0)
        top = np.mean(seed_means("top_gate", m, "start_only"))
        print(f"{m:13s} {end:+14.3f} {np.array2string(ex, precision=2, sign='+'):>24s} "
              f"{top:9.2f}")
    else:
        print(f"{m:13s} {end:+14.3f} {'-':>24s} {'-':>9s}")
for m in ("CNMP", "PEMP"):
    end = np.mean(seed_means("drift_end", m, "start_only"))
    print(f"check: from the start alone, {m}'s drift end is within 0.2 of the modes' mean "
          f"(it blends): {abs(end - levels.mean()) < 0.2}")
for m in bp.EXPERT_METHODS:
    split_modes = all(np.all(np.abs(np.sort(scores[(m, s, "start_only")]["expert_drift_end"])
                                    - np.sort(levels)) < 0.25) for s in seeds)
    print(f"check: from the start alone, {m}'s experts hold the three levels (each within "
          f"0.25), every seed: {split_modes}")

# %% [markdown]
# ## How the gate uses its experts
#
# Rows are the true modes of the held-out trajectories, columns the experts; each cell is the
# mean gate probability (first seed, random protocol). A gate that routes by mode shows one
# bright cell per row, in a different column for each row.

# %%
fig, axes = plt.subplots(1, len(bp.EXPERT_METHODS), figsize=(12, 3.2))
for ax, m in zip(axes, bp.EXPERT_METHODS, strict=True):
    g = scores[(m, seeds[0], "random")]["mode_gate"]
    ax.imshow(g, vmin=0, vmax=1, cmap="viridis")
    for (r, c), v in np.ndenumerate(g):
        ax.text(c, r, f"{v:.2f}", ha="center", va="center",
                color="w" if v < 0.5 else "k", fontsize=8)
    ax.set_xticks(range(g.shape[1]), [f"expert {k}" for k in range(g.shape[1])], fontsize=8)
    ax.set_yticks(range(bp.N_MODES), bp.MODE_NAMES, fontsize=8)
    ax.set_title(f"{m}: gate accuracy "
                 f"{scores[(m, seeds[0], 'random')]['gate_accuracy']:.2f}", fontsize=9)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## What the predictions look like
#
# One held-out trajectory per mode (first seed, first test of each protocol): the recorded
# trajectory in grey, the observed points in black, each model's prediction in colour. The
# first three rows show the rhythmic dimension under the three protocols, the last one the
# drift under the first-cycle protocol, where it has to be extrapolated.

# %%
examples = [int(np.flatnonzero(split.test.labels == k)[0]) for k in range(bp.N_MODES)]
t = split.test.demos.t
panels = [(p, 0) for p in bp.PROTOCOLS] + [("first_cycle", 1)]
fig, axes = plt.subplots(len(panels), len(examples), figsize=(14, 11), sharex=True)
for r, (p, dim) in enumerate(panels):
    for c, i in enumerate(examples):
        ax = axes[r, c]
        ax.plot(t, split.test.demos.Y[i, :, dim], color="0.6", lw=3, label="recorded")
        obs = tests[p].obs[i, 0]
        ax.plot(t[obs], split.test.demos.Y[i, obs, dim], "ko", ms=4, label="observed")
        for j, m in enumerate(bp.METHODS):
            ax.plot(t, scores[(m, seeds[0], p)]["examples"][i, :, dim], color=f"C{j}",
                    lw=1, label=m)
        ax.set_title(f"{p}, $y_{dim}$, mode {bp.MODE_NAMES[split.test.labels[i]]}",
                     fontsize=9)
axes[0, 0].legend(fontsize=7, ncol=2)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Is the difference real?
#
# The main comparison: the better of the two PE-CNEPs against the best of the other three
# models, on the random protocol, where "better" and "best" are chosen by the **validation**
# error of the trainings (best validation MSE, averaged over the seeds), never by the held-out
# scores that the test then compares. The CNEPs draw one set of context times per batch and
# CNMP and PEMP one per sample (see the model cell), so the comparison is of the two models
# each with its own sampler, not of the gate alone. Each held-out
# trajectory gives one paired item (its MSE averaged over the seeds, for each of the two
# models); the two-sided [Wilcoxon signed-rank
# test](00s_statistics.ipynb#wilcoxon-signed-rank-test) asks whether one model is lower on the
# same trajectories more often and by more than chance would give. The same test is then run for
# the first-cycle protocol and for PE-CNEP-both against PE-CNEP (does adding $t$ help?). The
# start-only protocol is left out: there every answer is a guess. With a single seed (`quick`)
# the test still runs, but it only speaks for that seed.


# %%
def trajectory_scores(method, protocol):
    """Per held-out trajectory MSE, averaged over the seeds."""
    return np.mean([scores[(method, s, protocol)]["mse"] for s in seeds], axis=0)


def seed_mean(method, protocol):
    return float(np.mean(seed_means("mse", method, protocol)))


def validation_score(method):
    """Best validation MSE of the method's trainings, averaged over the seeds."""
    return float(np.mean([min(runs[(method, s)][1]["val_mse"]) for s in seeds]))


pe_variants = ("PE-CNEP", "PE-CNEP-both")
best_pe = min(pe_variants, key=validation_score)
best_other = min(("CNMP", "PEMP", "CNEP"), key=validation_score)
print(f"chosen on validation: {best_pe} (validation MSE {validation_score(best_pe):.4f}) "
      f"against {best_other} ({validation_score(best_other):.4f})")


tests_done = {}
compared = ("random", "first_cycle")
for p in compared:
    res = bp.paired_wilcoxon(trajectory_scores(best_pe, p), trajectory_scores(best_other, p))
    tests_done[p] = (best_pe, best_other, res)
    print(f"{p}: {best_pe} ({seed_mean(best_pe, p):.4f}) vs {best_other} "
          f"({seed_mean(best_other, p):.4f}): W = {res['statistic']:.1f}, p = {res['p']:.3g}, "
          f"n = {res['n']}, {best_pe} lower on {100 * res['a_better']:.0f}% of trajectories")
    both = bp.paired_wilcoxon(trajectory_scores("PE-CNEP-both", p),
                              trajectory_scores("PE-CNEP", p))
    tests_done[(p, "both")] = both
    print(f"   PE-CNEP-both vs PE-CNEP: p = {both['p']:.3g}, both lower on "
          f"{100 * both['a_better']:.0f}% of trajectories")

best_pe, best_other, main = tests_done["random"]
helped = seed_mean(best_pe, "random") < seed_mean(best_other, "random") and main["p"] < 0.05
hurt = seed_mean(best_pe, "random") > seed_mean(best_other, "random") and main["p"] < 0.05
print(f"\ncheck: a PE-CNEP ({best_pe}) beats the best other model ({best_other}) on held-out "
      f"MSE (random protocol, p < 0.05): {helped}")
print(f"check: the best other model ({best_other}) beats the better PE-CNEP ({best_pe}) "
      f"(random protocol, p < 0.05): {hurt}")
per_seed_wins = [a < b for a, b in zip(seed_means("mse", best_pe, "random"),
                                       seed_means("mse", best_other, "random"), strict=True)]
print(f"check: {best_pe} is lower than {best_other} for every seed: {all(per_seed_wins)} "
      f"({sum(per_seed_wins)} of {len(seeds)})")
fc_pe, fc_other, fc = tests_done["first_cycle"]
print(f"check: a PE-CNEP ({fc_pe}) beats the best other ({fc_other}) under the first-cycle "
      f"protocol (p < 0.05): "
      f"{seed_mean(fc_pe, 'first_cycle') < seed_mean(fc_other, 'first_cycle') and fc['p'] < 0.05}")
both_helps = (seed_mean("PE-CNEP-both", "random") < seed_mean("PE-CNEP", "random")
              and tests_done[("random", "both")]["p"] < 0.05)
print(f"check: adding the linear phase to PE-CNEP helps (random protocol, p < 0.05): "
      f"{both_helps}")
both_helps_fc = (seed_mean("PE-CNEP-both", "first_cycle") < seed_mean("PE-CNEP", "first_cycle")
                 and tests_done[("first_cycle", "both")]["p"] < 0.05)
print(f"check: adding the linear phase to PE-CNEP helps (first-cycle protocol, p < 0.05): "
      f"{both_helps_fc}")
if helped:
    verdict = f"PE-CNEP helped: {best_pe} has the lowest held-out MSE of all five"
elif hurt:
    verdict = (f"PE-CNEP did not help: {best_other} is better than {best_pe} on the same "
               "held-out trajectories")
else:
    verdict = f"no detectable difference between {best_pe} and {best_other}"
print(f"\nverdict ({PROFILE}, {len(seeds)} seed(s)): {verdict}")
if PROFILE != "smoke":
    # the encoding's own effect, on the rhythm, in both protocols (every seed)
    assert all(rhythm_wins.values()), rhythm_wins
    # the verdict: under `full` the best other model (PEMP) is significantly better than the
    # better PE-CNEP; under `quick` (one seed, half the training) that PE-CNEP at least does not
    # beat it, which held in every recorded quick run (results/robustness.json)
    assert (hurt if PROFILE == "full" else not helped), verdict

# %% [markdown]
# How to read the checks: the first two lines are the study's verdict on Section 6.3's
# proposal (in either direction), the third asks whether the sign holds seed by seed and not
# only on average, the fourth whether the result carries over to the harder protocol, the
# last two isolate the second proposal (linear and angular phase together). Under `quick` all
# of this rests on one seed and half the training; the numbers of record are those of the
# `full` profile, in `results/beyond_pe_cnep.json`.

# %% [markdown]
# The result rows are built under every profile (so that `smoke` checks them too) and written
# to `results/beyond_pe_cnep.json` only under `full`.

# %%
from pathlib import Path

from lfdbook.results import ExperimentResult, ResultRow

rows = []
metrics = ("mse", "mse_periodic", "mse_drift", "mse_nearest_mode", "mse_mode_mean",
           "template_accuracy")
for p in bp.PROTOCOLS:
    dataset = f"periodic_modes/{p}"
    for m in bp.METHODS:
        for metric in metrics + (("gate_accuracy",) if m in bp.EXPERT_METHODS else ()):
            rows.append(ResultRow.over_seeds(m, dataset, metric, seed_means(metric, m, p)))
    if p in compared:
        a, b, res = tests_done[p]
        rows.append(ResultRow.single(f"{a} vs {b}", dataset, "p_wilcoxon_vs_best_other",
                                     res["p"], statistic="p_value", n=res["n"]))
        rows.append(ResultRow.single("PE-CNEP-both vs PE-CNEP", dataset, "p_wilcoxon",
                                     tests_done[(p, "both")]["p"], statistic="p_value",
                                     n=tests_done[(p, "both")]["n"]))
for m in bp.METHODS:
    rows.append(ResultRow.single(m, "periodic_modes", "n_params", counts[m], statistic="value"))
    rows.append(ResultRow.over_seeds(m, "periodic_modes", "training_wall_s", train_walls[m]))
# the report reads the study's verdict from this row: 1 when the main test favours the
# better PE-CNEP over the best other model
rows.append(ResultRow.single(best_pe, "periodic_modes/random", "helped", helped,
                             statistic="claim"))
result = ExperimentResult("beyond_pe_cnep", PROFILE, seeds, rows,
                          time.perf_counter() - notebook_start,
                          "make reproduce (notebooks/06a_pe_cnep.py)")
print(f"{len(rows)} result rows; notebook wall time so far {result.wall_time_s:.0f} s")
if PROFILE == "full":
    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    print("wrote", result.save(out))

# %% [markdown]
# ## Summary
#
# * Section 6.3's two proposals are cheap to build with the package: PE-CNEP is `CNEP` with
#   `phase=PositionalEncoding(...)`, PE-CNEP-both is `CNEP` with
#   `phase=LinearAndPositional(...)`, i.e. $[t, \mathrm{PE}(t)]$; nothing else changes.
# * The study's set is rhythmic in one dimension (frequency drawn per demonstration and not
#   given to the model), multimodal (three waveforms from a shared start) and drifting in the
#   other; five parameter-matched networks are scored on the same held-out trajectories with
#   the same seeded observations, and the main comparison is a paired Wilcoxon test.
# * What to read off the checks (they are printed by the code above; the numbers of record
#   come from the `full` profile, three seeds, and `quick`'s shorter training can tip some of
#   them):
#   * the encoding: each linear-phase model against its encoded twin on the rhythmic
#     dimension. This is the part of PEMP that carries over to CNEP;
#   * the gate: its accuracy in the mode tables, and the check beside it whether PEMP,
#     without a gate, already lands on the true mode as often. Where it does, the
#     observations pin the mode down and a single network does not blend; the gate then has
#     nothing to fix, while each expert trains on a third of the data;
#   * the verdict line: whether the better PE-CNEP beats the best other model on held-out
#     MSE, or the other way round. In the `full` run recorded in
#     `results/beyond_pe_cnep.json`, the `helped` row says which;
#   * the linear phase: the two PE-CNEP-both checks and the drift checks. The drift is the
#     only dimension that has to be *extrapolated* under the first-cycle protocol, which is
#     where a phase that keeps growing, rather than repeating, has a reason to help;
#   * from the start alone, nobody knows the mode: the drift-end table shows that a CNEP's
#     gate, a function of the same uninformative observation, cannot route it, and whether
#     its experts still keep the modes apart.
# * A plain reading, for this data set: Section 6.3 is right that the encoding is what a
#   rhythmic skill needs, but a gate only pays where the observations leave several modes
#   open. A data set whose modes agree over the observed part (Exercise 4) is where
#   PE-CNEP would have to prove itself.
#
# ## Exercises
#
# 1. **explore** Widen the frequency range to 1.5-3.5 cycles (`bp.study_split(min_cycles=1.5,
#    max_cycles=3.5)`) and retrain two of the models. What happens to the rhythmic
#    dimension, and why is inferring a frequency from 5 points harder over a wider range?
# 2. **explore** Give the models the author's step-index encoding instead (`PositionalEncoding(16,
#    step_index_scale(200))`). Which of its columns oscillate between 2 and 3 cycles, and
#    what happens to PEMP and PE-CNEP?
# 3. **explore** Remove the drift (or make it periodic too). Does PE-CNEP-both still differ from
#    PE-CNEP? When is the linear phase worth its extra input?
# 4. **research** Make the modes harder to tell apart from a few points: e.g. let modes 0 and 1
#    differ only after the first cycle. Does the gate start to pay off against PEMP?
# 5. **explore** Use 2 or 5 experts for three modes (`bp.make_model(m, n_experts=...)`). Which
#    experts share a mode, and do the gate accuracy and the MSE change?
