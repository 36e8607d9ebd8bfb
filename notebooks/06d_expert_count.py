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
# # How many experts? Reading K off a trained CNEP
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * train a CNEP with more experts than modes and read how its gate uses them;
# * prune experts by a usage rule and by a validation rule;
# * compare the recovered number of experts with the number of modes, and the pruned model with an
#   oracle CNEP;
# * measure what the batch-entropy term does to the count.
#
# **Prerequisites**: [04a](04a_cnep_from_scratch.ipynb) (CNEP and its loss) and
# [04b](04b_cnep_benchmarks.ipynb) (the via-point protocol, Table 4.3).
#
# **Time**: `quick` about 4.5 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# A CNEP has to be told how many experts to build. The thesis chooses `K` by hand for each
# data set and, in its discussion (Sections 4.5 and 6.2), leaves a number of experts that
# adjusts itself as an open question. This notebook tries the simplest answer one could give:
#
# 1. give the CNEP more experts than any data set has modes (`K = 8`),
# 2. train it as usual, with the thesis' loss (reconstruction, batch entropy, individual
#    entropy),
# 3. look at how the trained gate spreads trajectories over the experts, and
# 4. prune the experts the gate hardly uses.
#
# If the number of experts that survive equals the number of modes, and the pruned model is as
# accurate as a CNEP that was given the right `K` from the start (the *oracle*), then `K` does
# not need to be set by hand on data like these. We test this on the multimodal sinusoid
# family of Chapter 4 with 2, 3, 4, 5 and 6 modes, and we look at what the batch-entropy term,
# whose job is to make the gate use *all* experts, does to the count.
#
# Everything reusable lives in `lfdbook.chapters.expert_count`; trainings are cached in
# `build/cache/expert_count` (`python -m lfdbook.chapters.expert_count --profile full` runs them
# ahead).

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

import lfdbook
from lfdbook.chapters import expert_count as ec
from lfdbook.profiles import get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
cfg = ec.profile_settings(PROFILE, SEED)
MODES = cfg["mode_counts"]
SEEDS = cfg["seeds"]
print(f"profile {PROFILE}: {cfg['n_iters']} iterations per network, seeds {SEEDS}, "
      f"mode counts {MODES}, K = {ec.N_EXPERTS}, fine-tune {cfg['finetune_iters']} iterations")
notebook_start = time.perf_counter()

# %% [markdown]
# ## The data sets
#
# Mode $k$ of the family is a sine with $1 + k/2$ cycles, shifted in time so that it ends at
# its own value; each trajectory adds one random constant offset. The 2-, 4- and 6-mode sets
# are exactly the Table 4.3 sets of notebook 04b (same seeds, same 50 saved via-point tests);
# the 3- and 5-mode sets are built and tested the same way. Each set has three kinds of
# via-point tests (an intermediate point where two modes come close, plus the end point):
#
# * **train**: the protocol's 50 tests on training trajectories (what Table 4.3 reports);
# * **val**: 40 tests on the validation split, the only data the pruning rule looks at;
# * **held-out**: 60 tests on fresh draws of the same family that no training or model
#   selection has seen; the main error comparison uses these. The family is deterministic up
#   to one offset per trajectory, so a fresh draw lies close to some training trajectory of
#   its mode: these are new *tests*, not new kinds of trajectories.

# %%
fig, axes = plt.subplots(1, len(MODES), figsize=(3.2 * len(MODES), 2.8), sharey=True)
for ax, n in zip(np.atleast_1d(axes), MODES, strict=True):
    train, val = ec.mode_split(n)
    held = ec.heldout_demos(n)
    for i in range(train.n_demos):
        ax.plot(train.t, train.Y[i, :, 0], color=f"C{train.labels[i]}", lw=0.4, alpha=0.4)
    tests = ec.mode_tests(n, "heldout")
    ax.plot([s.obs_t[0] for s in tests], [s.obs_y[0, 0] for s in tests], "kx", ms=4)
    ax.set_title(f"{n} modes: {train.n_demos}/{val.n_demos}/{held.n_demos} "
                 "train/val/held-out", fontsize=8)
    ax.set_xlabel("t")
np.atleast_1d(axes)[0].set_ylabel("y")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Counting experts from a gate
#
# Condition the CNEP on each test's two points and collect its gate, one row of `K`
# probabilities per test. Three summaries of that `(B, K)` matrix:
#
# * the **usage** $u = \frac1B\sum_b g_b$, the mean gate. The batch-entropy loss term maximises
#   $H(u)$, so training pushes it towards uniform. Its **perplexity** $e^{H(u)}$ is an
#   effective count: `K` for uniform usage, 1 for a single expert;
# * the number of experts whose usage is at least a threshold $\tau$;
# * the **win shares**: for each expert, the fraction of trajectories on which it has the
#   largest gate probability. At prediction the winner answers alone, so the win shares say
#   which experts actually produce trajectories; an expert that never wins never answers.
#
# A hand-made gate shows the difference: four trajectories, four experts, two of which always
# get some probability but never win.

# %%
gate_example = np.array([[0.60, 0.00, 0.20, 0.20],
                         [0.55, 0.05, 0.20, 0.20],
                         [0.00, 0.60, 0.20, 0.20],
                         [0.05, 0.55, 0.20, 0.20]])
example = ec.effective_experts(gate_example, tau=0.1)
print("usage:", np.round(example["usage"], 3), f"perplexity {example['usage_perplexity']:.2f}, "
      f"{example['usage_above']} experts with usage >= 0.1")
print("win shares:", example["win_shares"], f"perplexity {example['win_perplexity']:.2f}, "
      f"{example['winners_above']} experts with win share >= 0.1")
assert example["usage_above"] == 4 and example["winners_above"] == 2

# %% [markdown]
# The pruning rule is: **keep the experts whose win share on the validation tests is at least
# $\tau$**, drop the others (`lfdbook.chapters.expert_count.prune_experts`). Dropping an expert
# removes its network and its row of the gate; the softmax over the remaining logits is the old gate
# restricted to the kept experts and renormalised, and the kept experts compute exactly what they
# computed before. So a trajectory whose winner survives gets the same prediction as before pruning;
# only trajectories won by a pruned expert change hands. Optionally, the pruned model is trained a
# little more (a short fine-tune at a tenth of the learning rate).
#
# ## Training
#
# Per set and seed: a CNEP with `K = 8` and the thesis' loss weights (rescaled by `K`, as the
# author did), the same with the batch-entropy term switched off, and the oracle CNEP with `K`
# equal to the number of modes. All use the Table 4.3 sizes (one hidden layer of 128 in the
# encoder and in each expert, latent 128, positional-encoding phase), batch 32, up to 10
# observations and targets, Adam at $10^{-3}$ with a cosine decay, and keep the weights that
# score best on the validation split.

# %%
groups = ec.profile_specs(PROFILE, SEED)
start = time.perf_counter()
specs = sorted((s for g in groups.values() for s in g), key=lambda s: s["seed"])
models = dict(zip([ec.spec_id(s) for s in specs],
                  ec.run_trainings(specs, processes=cfg["processes"]), strict=True))
train_s = time.perf_counter() - start
print(f"{len(specs)} trainings ready in {train_s:.1f} s (cached ones are only loaded)")


def model_of(spec):
    return models[ec.spec_id(spec)]


start = time.perf_counter()
evals = {role: [ec.evaluate(model_of(s), s["n_modes"]) for s in group]
         for role, group in groups.items()}
print(f"scored every model on {len(ec.SPLITS)} test sets in {time.perf_counter() - start:.1f} s")

# %% [markdown]
# ## How the trained gates use 8 experts
#
# The measures below use the gates on the held-out tests. First the whole picture: for each
# set, the usage and the win share of each expert, experts sorted from most to least used and
# averaged over seeds.

# %%
def sorted_profile(role, n, field):
    rows = [np.sort(ec.effective_experts(e["heldout"]["gate"], 0.1)[field])[::-1]
            for s, e in zip(groups[role], evals[role], strict=True) if s["n_modes"] == n]
    return np.mean(rows, axis=0)


fig, axes = plt.subplots(1, 2, figsize=(11, 3.2))
for ax, field, title in zip(axes, ("usage", "win_shares"),
                            ("usage (mean gate)", "win share (argmax)"), strict=True):
    heat = np.stack([sorted_profile("over", n, field) for n in MODES])
    im = ax.imshow(heat, cmap="viridis", vmin=0, vmax=max(0.5, heat.max()), aspect="auto")
    for i, n in enumerate(MODES):
        ax.axvline(n - 0.5, ymin=1 - (i + 1) / len(MODES), ymax=1 - i / len(MODES),
                   color="w", lw=2)
    ax.set_yticks(range(len(MODES)), [f"{n} modes" for n in MODES])
    ax.set_xticks(range(ec.N_EXPERTS), [str(r + 1) for r in range(ec.N_EXPERTS)])
    ax.set_xlabel("expert, by rank")
    ax.set_title(f"K = {ec.N_EXPERTS}: {title}")
    fig.colorbar(im, ax=ax, fraction=0.04)
plt.tight_layout()
plt.show()

# %% [markdown]
# The white bars mark the number of modes. Compare the two panels: the mean gate gives every
# expert a visible share on every set, which is what the batch-entropy term rewards, while
# the wins, which decide the predictions, are concentrated on fewer experts. The effective
# counts per set and seed:

# %%
def measures(role, split="heldout", tau=0.1):
    return ec.run_measures(groups[role], evals[role], split, tau)


over_measures = measures("over")
print(f"{'modes':>5} {'seed':>4} {'usage perplexity':>16} {'usage>=0.1':>10} "
      f"{'win perplexity':>14} {'winners':>7}  argmax counts")
for m, e in zip(over_measures, evals["over"], strict=True):
    counts = ec.argmax_counts(e["heldout"]["gate"])
    print(f"{m['n_modes']:5d} {m['seed']:4d} {m['usage_perplexity']:16.2f} "
          f"{m['usage_above']:10d} {m['win_perplexity']:14.2f} {m['winners']:7d}  {counts}")

# %% [markdown]
# Does either count follow the number of modes? Spearman's rank correlation over all runs:

# %%
n_runs = np.array([m["n_modes"] for m in over_measures])
trend = {}
for field in ("usage_perplexity", "win_perplexity"):
    values = np.array([m[field] for m in over_measures])
    res = stats.spearmanr(n_runs, values)
    trend[field] = (float(res.statistic), float(res.pvalue))
    means = ", ".join(f"{n}: {values[n_runs == n].mean():.2f}" for n in MODES)
    print(f"{field}: mean by mode count {means}; Spearman rho {res.statistic:+.2f} "
          f"(p = {res.pvalue:.2g})")

# %% [markdown]
# ## Choosing the threshold
#
# The threshold $\tau$ is chosen once, on one set, and then applied unchanged to every set:
# on the validation tests of the **4-mode set** (every seed), each $\tau$ from 0.01 to 0.30
# is scored by how far the number of experts it keeps is from 4, and the middle of the best
# range is taken. The 4-mode set is the thesis' main multimodal set; the other four sets are
# then an honest test of the rule. (Under the smoke profile there is no 4-mode set and the
# first set is used.)

# %%
tune_modes = 4 if 4 in MODES else MODES[0]
tune_shares = [ec.win_shares(e["val"]["gate"])
               for s, e in zip(groups["over"], evals["over"], strict=True)
               if s["n_modes"] == tune_modes]
TAU, tau_err = ec.choose_tau(tune_shares, tune_modes)
ok = np.array(ec.TAU_GRID)[np.isclose(tau_err, tau_err.min())]
print(f"tuned on {tune_modes} modes ({len(tune_shares)} seeds): tau = {TAU:.2f}; "
      f"thresholds with the smallest error {tau_err.min():.2f}: {ok.min():.2f} to {ok.max():.2f}")

fig, ax = plt.subplots(figsize=(5, 2.6))
ax.plot(ec.TAU_GRID, tau_err, "o-", ms=3)
ax.axvline(TAU, color="k", ls="--", lw=1, label=f"chosen tau = {TAU:.2f}")
ax.set_xlabel("tau (win share)")
ax.set_ylabel(f"mean |kept - {tune_modes}|")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## Rule 1: prune by win share
#
# Every `K = 8` model is pruned with that $\tau$, using only its validation gates.

# %%
def share_keeps(role):
    return [[int(k) for k in ec.keep_by_share(ec.win_shares(e["val"]["gate"]), TAU)]
            for e in evals[role]]


keeps_share = {role: share_keeps(role) for role in ("over", "variant")}
true_k = {role: np.array([s["n_modes"] for s in groups[role]]) for role in keeps_share}
n_of = true_k["over"]


def print_recovered(keeps, label):
    print("\n".join(ec.recovered_lines(keeps, n_of, SEEDS, MODES, label)))


print_recovered(keeps_share["over"], "rule 1")

# %% [markdown]
# ## Rule 2: then merge experts that duplicate each other
#
# A win share cannot tell a mode of its own from *half* of a mode: when two experts split one
# mode between them, both win often and both survive rule 1. Whether an expert is needed is a
# question about the error, so rule 2 asks it on the validation tests: starting from rule 1's
# experts, remove the expert whose removal gives the lowest validation MAD (its trajectories go
# to their next-best expert), and repeat while the MAD rises by at most a fraction `tol` of
# rule 1's (`lfdbook.chapters.expert_count.merge_path`). The tolerance is tuned like $\tau$, once,
# on the 4-mode set. Removing a duplicate costs nothing; removing the only expert of a mode costs a
# lot, which is what makes the choice of `tol` easy if the rule works.

# %%
start = time.perf_counter()
paths = {role: [ec.merge_path(model_of(s), keep, ec.split_demos(s["n_modes"], "val"),
                              ec.mode_tests(s["n_modes"], "val"))
                for s, keep in zip(groups[role], keeps_share[role], strict=True)]
         for role in keeps_share}
print(f"merge paths in {time.perf_counter() - start:.1f} s")
tune_idx = [i for i, s in enumerate(groups["over"]) if s["n_modes"] == tune_modes]
TOL, tol_err = ec.choose_tol([keeps_share["over"][i] for i in tune_idx],
                             [paths["over"][i] for i in tune_idx], tune_modes)
print(f"tuned on {tune_modes} modes: tol = {TOL:g} (mean |kept - {tune_modes}| by tol: "
      + ", ".join(f"{t:g}: {e:.2f}" for t, e in zip(ec.TOL_GRID, tol_err, strict=True)) + ")")
for s, keep, path in zip(groups["over"], keeps_share["over"], paths["over"], strict=True):
    steps = ", ".join(f"-{k}: {100 * r:+.0f}%" for k, r in path[:3])
    print(f"{s['n_modes']} modes, seed {s['seed']}: rule 1 keeps {len(keep)}; "
          f"first removals (validation MAD change) {steps}")
keeps_merge = {role: [ec.keep_after_merge(k, p, TOL)
                      for k, p in zip(keeps_share[role], paths[role], strict=True)]
               for role in keeps_share}
print_recovered(keeps_merge["over"], "rule 2")

# %% [markdown]
# Read the tuning lines with care: where the errors by tolerance are (nearly) flat, the tuning
# set cannot tell tolerances apart (if rule 1 already keeps too few experts there, merging can
# only make it worse), and the rule falls back on the middle of the best range. The removal
# costs listed per run show the gap the rule relies on: where a run has a clear jump, any
# tolerance below it gives the same count.

# %% [markdown]
# Both pruned models are also fine-tuned for a few hundred iterations at a tenth of the
# learning rate, and every model is scored on the held-out and the protocol's tests. Extra
# training helps by itself, so the unpruned `K = 8` model gets the same fine-tune as a
# control (`CNEP-K8-ft`): comparing with it isolates what pruning costs.

# %%
def tune_specs(role, keeps):
    return [dict(s, keep=k, finetune_iters=cfg["finetune_iters"])
            for s, k in zip(groups[role], keeps[role], strict=True)]


start = time.perf_counter()
ft_specs = {(rule, role): tune_specs(role, keeps)
            for rule, keeps in (("share", keeps_share), ("merge", keeps_merge))
            for role in keeps}
ft_specs["none", "over"] = tune_specs("over", {"over": [list(range(ec.N_EXPERTS))]
                                               * len(groups["over"])})
flat = [s for g in ft_specs.values() for s in g]
ft_models = dict(zip([ec.spec_id(s) for s in flat],
                     ec.run_trainings(flat, processes=cfg["processes"]), strict=True))
pruned_eval, ft_eval = {}, {}
for (rule, role), group in ft_specs.items():
    pruned_eval[rule, role] = [ec.evaluate(ec.prune_experts(model_of(s), t["keep"]),
                                           s["n_modes"])
                               for s, t in zip(groups[role], group, strict=True)]
    ft_eval[rule, role] = [ec.evaluate(ft_models[ec.spec_id(t)], t["n_modes"]) for t in group]
print(f"pruned, fine-tuned and scored in {time.perf_counter() - start:.1f} s; a fine-tuned "
      f"model trains {cfg['finetune_iters']} iterations more than the oracle's "
      f"{cfg['n_iters']}")
recovered = {(rule, role): np.array([len(k) for k in keeps[role]])
             for rule, keeps in (("share", keeps_share), ("merge", keeps_merge))
             for role in keeps}
# held-out tests whose winner-take-all expert was pruned (only these predictions change)
moved = {rule: float(np.mean(np.concatenate([
    ~np.isin(e["heldout"]["gate"].argmax(axis=1), keep)
    for e, keep in zip(evals["over"], keeps, strict=True)])))
    for rule, keeps in (("share", keeps_share["over"]), ("merge", keeps_merge["over"]))}
for rule, frac in moved.items():
    print(f"rule {1 if rule == 'share' else 2}: the winner of {100 * frac:.1f}% of the held-out "
          "tests was pruned (every other prediction is unchanged before fine-tuning)")

# %% [markdown]
# Recovered `K` against the true number of modes, with the perplexities for comparison (each
# dot one seed):

# %%
fig, ax = plt.subplots(figsize=(8, 4))
rng = np.random.default_rng(SEED)
series = [("usage perplexity", [m["usage_perplexity"] for m in over_measures], "C0"),
          ("win-share perplexity", [m["win_perplexity"] for m in over_measures], "C1"),
          (f"rule 1 (win share >= {TAU:.2f})", recovered["share", "over"], "C2"),
          (f"rule 2 (then merge, tol {TOL:g})", recovered["merge", "over"], "C3")]
for i, (label, values, color) in enumerate(series):
    x = n_of + (i - 1.5) * 0.15 + rng.uniform(-0.03, 0.03, len(n_of))
    ax.plot(x, values, "o", color=color, ms=5, alpha=0.8, label=label)
ax.plot([1.5, 6.5], [1.5, 6.5], "k--", lw=1, label="= number of modes")
ax.axhline(ec.N_EXPERTS, color="grey", lw=1, ls=":", label=f"K = {ec.N_EXPERTS}")
ax.set_xlabel("true number of modes")
ax.set_ylabel("effective number of experts")
ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
plt.show()

# %% [markdown]
# How often each rule is exactly right, against three references: "always keep all 8" (never
# right here), a guess uniform over 1 to 8 (right with probability 1/8; an exact binomial test
# asks whether a rule beats it) and the best *constant* answer in hindsight (the one value of
# K that is right most often over these runs), a stronger reference than the guess. The
# 4-mode set tuned $\tau$ and `tol`, so the runs on the other sets are also counted
# separately.

# %%
others = n_of != tune_modes
mae_all8 = float(np.abs(ec.N_EXPERTS - n_of).mean())
recovery = {}
for rule in ("share", "merge"):
    rec = recovered[rule, "over"]
    hits = rec == n_of
    r = {"hits": int(hits.sum()), "n": int(hits.size), "hits_out": int(hits[others].sum()),
         "n_out": int(others.sum()), "mae": float(np.abs(rec - n_of).mean()),
         "over": int((rec > n_of).sum()), "under": int((rec < n_of).sum())}
    r["p"] = stats.binomtest(r["hits"], r["n"], 1 / ec.N_EXPERTS, alternative="greater").pvalue
    r["p_out"] = (stats.binomtest(r["hits_out"], r["n_out"], 1 / ec.N_EXPERTS,
                                  alternative="greater").pvalue if r["n_out"] else float("nan"))
    recovery[rule] = r
    print(f"rule {1 if rule == 'share' else 2}: exact {r['hits']}/{r['n']} runs "
          f"(binomial p vs 1/8 = {r['p']:.2g}); on the untuned sets {r['hits_out']}/"
          f"{r['n_out']} (p = {r['p_out']:.2g}); mean |K - modes| {r['mae']:.2f}; "
          f"{r['over']} over-, {r['under']} under-counts")
print(f"always 8: exact 0/{len(n_of)}, mean |K - modes| {mae_all8:.2f}")
const_hits = {k: int((n_of == k).sum()) for k in range(1, ec.N_EXPERTS + 1)}
best_const = max(const_hits, key=lambda k: (const_hits[k], -np.abs(k - n_of).mean()))
const = {"k": best_const, "hits": const_hits[best_const],
         "mae": float(np.abs(best_const - n_of).mean())}
print(f"best constant answer (always {const['k']}): exact {const['hits']}/{len(n_of)}, "
      f"mean |K - modes| {const['mae']:.2f}")
for rule in ("share", "merge"):
    r = recovery[rule]
    r["beats_constant"] = r["hits"] > const["hits"] and r["mae"] < const["mae"]
    print(f"check: rule {1 if rule == 'share' else 2} beats the best constant answer on both "
          f"exact hits and mean error: {r['beats_constant']}")
for rule in ("share", "merge"):
    rec = recovered[rule, "over"]
    by_mode = ", ".join(f"{n}: {int((rec[n_of == n] == n).sum())}/{int((n_of == n).sum())}"
                        for n in MODES)
    res = stats.spearmanr(n_of, rec)
    trend[rule] = (float(res.statistic), float(res.pvalue))
    print(f"rule {1 if rule == 'share' else 2}: exact by mode count {by_mode}; Spearman rho of "
          f"recovered K with the mode count {res.statistic:+.2f} (p = {res.pvalue:.2g})")

# %% [markdown]
# ## Does pruning cost accuracy?
#
# Per set and seed: the `K = 8` CNEP, rule 1's model without and with fine-tuning, rule 2's
# likewise, the fine-tuned but unpruned control, and the oracle. The error is the protocol's
# mean absolute deviation from the nearest trajectory, on the held-out tests (and, second
# table, on the protocol's tests on training trajectories, the Table 4.3 number).

# %%
def errors(evaluations, split):
    return np.array([e[split]["mad"] for e in evaluations])  # (runs, tests)


METHODS = {"CNEP-K8": evals["over"],
           "CNEP-K8-pruned": pruned_eval["share", "over"],
           "CNEP-K8-pruned-ft": ft_eval["share", "over"],
           "CNEP-K8-merged": pruned_eval["merge", "over"],
           "CNEP-K8-merged-ft": ft_eval["merge", "over"],
           "CNEP-K8-ft": ft_eval["none", "over"],
           "CNEP-oracle": evals["oracle"]}
assert all(s["n_modes"] == o["n_modes"] and s["seed"] == o["seed"]
           for s, o in zip(groups["over"], groups["oracle"], strict=True))
table = {}
for split, title in (("heldout", "held-out MAD"), ("train", "protocol-test MAD")):
    print(f"{'method':18s} " + " ".join(f"{n} modes".rjust(16) for n in MODES)
          + f"   ({title}, mean ± std over seeds)")
    for name, ev in METHODS.items():
        per_run = errors(ev, split).mean(axis=1)
        if split == "heldout":
            table[name] = per_run
        # the sample std over seeds, as in the results file (0 for a single seed)
        cells = [f"{per_run[n_of == n].mean():.4f} ± "
                 f"{per_run[n_of == n].std(ddof=1) if len(SEEDS) > 1 else 0.0:.4f}"
                 for n in MODES]
        print(f"{name:18s} " + " ".join(c.rjust(16) for c in cells))
    print()

# %%
fig, ax = plt.subplots(figsize=(9, 3.4))
width = 0.8 / len(table)
for i, (name, per_run) in enumerate(table.items()):
    x = np.arange(len(MODES)) + (i - (len(table) - 1) / 2) * width
    ax.bar(x, [per_run[n_of == n].mean() for n in MODES], width, label=name, color=f"C{i}",
           alpha=0.85)
    for j, n in enumerate(MODES):
        ax.plot(np.full((n_of == n).sum(), x[j]), per_run[n_of == n], "k.", ms=3)
ax.set_xticks(range(len(MODES)), [f"{n} modes" for n in MODES])
ax.set_ylabel("held-out MAD")
ax.set_title("error before and after pruning (dots: seeds)")
ax.legend(fontsize=7, ncol=2)
plt.show()

# %% [markdown]
# The unit of the main test is the *training run*: each (set, seed) pair gives one mean
# held-out error per model, so a comparison has (number of sets) × (number of seeds) pairs, and
# [Wilcoxon's signed-rank test](00s_statistics.ipynb#wilcoxon-signed-rank-test), two-sided, asks
# whether one model's runs are systematically worse than the other's. That counts the variation
# between trainings, which is what the question is about. The test-level version (each set's 60
# held-out tests, errors averaged over seeds: 300 pairs) is printed beside it; it ignores that
# variation and gives smaller p-values. The main comparison is rule 2's fine-tuned model against
# the oracle.

# %%
def paired(a_name, b_name):
    return ec.paired_comparison(errors(METHODS[a_name], "heldout"),
                                errors(METHODS[b_name], "heldout"), n_of, MODES)


PAIRS = (("CNEP-K8-merged-ft", "CNEP-oracle"), ("CNEP-K8-pruned-ft", "CNEP-oracle"),
         ("CNEP-K8", "CNEP-oracle"), ("CNEP-K8-ft", "CNEP-oracle"),
         ("CNEP-K8-merged-ft", "CNEP-K8-ft"), ("CNEP-K8-pruned-ft", "CNEP-K8-ft"),
         ("CNEP-K8-pruned", "CNEP-K8"), ("CNEP-K8-merged", "CNEP-K8"))
comparisons = {}
for a, b in PAIRS:
    comparisons[a, b] = c = paired(a, b)
    print(f"{a} vs {b}: MAD {c['mean_a']:.4f} vs {c['mean_b']:.4f} (ratio {c['ratio']:.2f}); "
          f"worse on {c['runs_worse']}/{c['n']} runs, Wilcoxon p = {c['p']:.3g} (runs); "
          f"lower on {100 * c['a_better']:.0f}%, higher on {100 * c['a_worse']:.0f}% of "
          f"{c['n_tests']} tests, p = {c['p_tests']:.3g} (tests)")

# %% [markdown]
# ## What the batch-entropy term does
#
# The same `K = 8` CNEP trained without the batch-entropy term (its weight set to 0; the
# individual-entropy term and the reconstruction stay), on the sets listed below: its gates,
# and what the two rules with the same $\tau$ and `tol` make of them.

# %%
var_measures = measures("variant")
var_n = true_k["variant"]
over_by = {(s["n_modes"], s["seed"]): i for i, s in enumerate(groups["over"])}
same = np.array([over_by[(s["n_modes"], s["seed"])] for s in groups["variant"]])
print(f"{'modes':>5} {'loss':>10} {'usage perpl.':>12} {'win perpl.':>10} {'rule 1 K':>8} "
      f"{'rule 2 K':>8} {'held-out MAD':>12} {'rule 2 + ft':>11}")
for n in sorted(set(var_n)):
    for role, ms, idx in (("over", over_measures, same[var_n == n]),
                          ("variant", var_measures, np.flatnonzero(var_n == n))):
        up = np.mean([ms[i]["usage_perplexity"] for i in idx])
        wp = np.mean([ms[i]["win_perplexity"] for i in idx])
        k1 = recovered["share", role][idx].mean()
        k2 = recovered["merge", role][idx].mean()
        mad = np.mean([evals[role][i]["heldout"]["mad"].mean() for i in idx])
        mad2 = np.mean([ft_eval["merge", role][i]["heldout"]["mad"].mean() for i in idx])
        label = "thesis" if role == "over" else "no batch H"
        print(f"{n:5d} {label:>10} {up:12.2f} {wp:10.2f} {k1:8.2f} {k2:8.2f} {mad:12.4f} "
              f"{mad2:11.4f}")
up_var = np.array([m["usage_perplexity"] for m in var_measures])
up_over = np.array([over_measures[i]["usage_perplexity"] for i in same])
var_hits = {rule: int((recovered[rule, "variant"] == var_n).sum()) for rule in ("share", "merge")}
over_hits = {rule: int((recovered[rule, "over"][same] == var_n).sum())
             for rule in ("share", "merge")}
print(f"exact recovery on these {len(var_n)} runs, rule 1 / rule 2: without batch entropy "
      f"{var_hits['share']} / {var_hits['merge']}, with it {over_hits['share']} / "
      f"{over_hits['merge']}")
print("check: without batch entropy the mean gate is less spread (lower usage perplexity) on "
      f"{int((up_var < up_over).sum())}/{len(up_var)} runs")
collapsed = np.array([len(ec.keep_by_share(m["win_shares"], 0.05)) == 1 for m in var_measures])
print("check: without batch entropy only one expert wins 5% or more of the held-out tests on "
      f"{int(collapsed.sum())}/{len(collapsed)} runs")

# %% [markdown]
# ## Verdict
#
# The checks below are computed from the runs above; under the `quick` profile there is one
# seed, under `full` three (the numbers in the reproduction report come from `full`).

# %%
main = comparisons["CNEP-K8-merged-ft", "CNEP-oracle"]
rule1 = comparisons["CNEP-K8-pruned-ft", "CNEP-oracle"]
cost1 = comparisons["CNEP-K8-pruned", "CNEP-K8"]
control = comparisons["CNEP-K8-merged-ft", "CNEP-K8-ft"]
checks = {
    "the usage perplexity does not rise with the number of modes (Spearman rho <= 0)":
        trend["usage_perplexity"][0] <= 0,
    "the win-share perplexity rises with the number of modes (rho > 0, p < 0.05)":
        trend["win_perplexity"][0] > 0 and trend["win_perplexity"][1] < 0.05,
    "rule 1 (win share) recovers the exact mode count more often than chance (p < 0.05)":
        bool(recovery["share"]["p"] < 0.05),
    "rule 2 (win share + merge) recovers it more often than chance (p < 0.05)":
        bool(recovery["merge"]["p"] < 0.05),
    "rule 2 is exact on more runs than rule 1":
        recovery["merge"]["hits"] > recovery["share"]["hits"],
    "rule 1 without fine-tune changes held-out MAD by less than 5%":
        abs(cost1["ratio"] - 1) < 0.05,
    "rule 2 + fine-tune is significantly worse than the oracle (p < 0.05, higher MAD)":
        bool(main["p"] < 0.05 and main["ratio"] > 1),
    "rule 2 + fine-tune is significantly better than the oracle (p < 0.05, lower MAD)":
        bool(main["p"] < 0.05 and main["ratio"] < 1),
    "rule 1 + fine-tune is significantly worse than the oracle (p < 0.05, higher MAD)":
        bool(rule1["p"] < 0.05 and rule1["ratio"] > 1),
    "rule 2 + fine-tune differs significantly from the unpruned fine-tuned K8 (p < 0.05)":
        bool(control["p"] < 0.05),
}
for text, value in checks.items():
    print(f"check: {text}: {value}")
print(f"rule 2: exact {recovery['merge']['hits']}/{recovery['merge']['n']}; rule 2 + ft vs "
      f"oracle: MAD ratio {main['ratio']:.2f}, p = {main['p']:.3g}")

# %% [markdown]
# The checks in order: whether the mean gate or the win shares follow the number of modes;
# whether the two rules find it; and whether the pruned models pay for it, against the
# unpruned model, the oracle and the unpruned model with the same fine-tune. The verdict
# below is assembled from the same numbers:

# %%
r1, r2 = recovery["share"], recovery["merge"]
ups = np.array([m["usage_perplexity"] for m in over_measures])
var_mad = np.mean([e["heldout"]["mad"].mean() for e in evals["variant"]])
thesis_mad = np.mean([evals["over"][i]["heldout"]["mad"].mean() for i in same])


print(f"Verdict ({PROFILE} profile, {len(SEEDS)} seed(s), {len(n_of)} runs of K = 8):")
usage_flat = trend["usage_perplexity"][0] <= 0
wins_follow = trend["win_perplexity"][0] > 0 and trend["win_perplexity"][1] < 0.05
print(f"* The mean gate {'does not' if usage_flat else 'may'} count modes: its perplexity lies "
      f"between {ups.min():.1f} and {ups.max():.1f} for {min(MODES)} to {max(MODES)} modes "
      f"(Spearman rho {trend['usage_perplexity'][0]:+.2f}). The win-share perplexity "
      f"{'rises' if wins_follow else 'does not rise significantly'} with the mode count (rho "
      f"{trend['win_perplexity'][0]:+.2f}, p = {trend['win_perplexity'][1]:.2g}).")
print(f"* Rule 1 (win share >= {TAU:.2f}) is exact on {r1['hits']}/{r1['n']} runs (binomial p "
      f"= {r1['p']:.2g} against a 1/8 guess), {r1['over']} over- and {r1['under']} "
      f"under-counts. Rule 2 (then merge, tol {TOL:g}) is exact on {r2['hits']}/{r2['n']} "
      f"(p = {r2['p']:.2g}; {r2['hits_out']}/{r2['n_out']} on the sets not used for tuning), "
      f"with {r2['over']} over- and {r2['under']} under-counts.")
print(f"* Accuracy: rule 2 + fine-tune vs the oracle: {ec.verdict(main)}; vs the unpruned K = 8 "
      f"model with the same fine-tune: {ec.verdict(control)}; the unpruned model without it vs "
      f"the oracle: {ec.verdict(comparisons['CNEP-K8', 'CNEP-oracle'])}.")
print(f"* Without the batch-entropy term a single expert takes (almost) every test on "
      f"{int(collapsed.sum())}/{len(collapsed)} runs, and the held-out MAD of those runs is "
      f"{var_mad:.3f} against {thesis_mad:.3f} with the term.")
useful = r2["p"] < 0.05 and r2["beats_constant"] and main["p"] >= 0.05
print("So: " + ("starting from K = 8 and pruning by win share and merging costs no detectable "
                "accuracy against knowing K, and finds the mode count more often than chance and "
                "than the best constant answer, "
                f"but it is exact on only {r2['hits']} of {r2['n']} runs; read the recovered K "
                "as an estimate, not a count." if useful else
                "on these runs the pruning rules do not give both a reliable mode count and "
                "oracle accuracy; see the checks above for which part fails."))
if PROFILE != "smoke":
    # held in every recorded quick run (one seed, five runs of K = 8 each): the win shares
    # follow the number of modes, and pruning with the fine-tune costs no significant accuracy
    # against the oracle; with five runs the recovery tests have too little power to assert
    assert trend["win_perplexity"][0] > 0, trend["win_perplexity"]
    assert not (main["p"] < 0.05 and main["ratio"] > 1), main
if PROFILE == "full":
    assert useful, "the verdict of record (rule 2 finds K and costs no accuracy) no longer holds"

# %%
if PROFILE == "full":
    from lfdbook.results import ExperimentResult, ResultRow

    rows = []
    for name, ev in METHODS.items():
        for n in MODES:
            sel = n_of == n
            for metric, split in (("heldout_mad", "heldout"), ("nearest_demo_mad", "train")):
                rows.append(ResultRow.over_seeds(name, f"modes_{n}", metric,
                                                 errors(ev, split)[sel].mean(axis=1)))
    for role, method in (("over", "CNEP-K8"), ("variant", "CNEP-K8-nobatch")):
        ms = over_measures if role == "over" else var_measures
        ns = true_k[role]
        for n in sorted(set(ns)):
            idx = np.flatnonzero(ns == n)
            values = {"usage_perplexity": [ms[i]["usage_perplexity"] for i in idx],
                      "effective_experts": [ms[i]["win_perplexity"] for i in idx],
                      "winners": [ms[i]["winners"] for i in idx],
                      "recovered_k_rule1": recovered["share", role][idx],
                      "recovered_k": recovered["merge", role][idx],
                      "exact_recovery": (recovered["merge", role] == ns)[idx]}
            if role == "variant":
                values["heldout_mad"] = [evals[role][i]["heldout"]["mad"].mean() for i in idx]
                values["heldout_mad_merged_ft"] = [ft_eval["merge", role][i]["heldout"]["mad"]
                                                   .mean() for i in idx]
            for metric, v in values.items():
                rows.append(ResultRow.over_seeds(method, f"modes_{n}", metric, v))
    single = ResultRow.single
    rows.append(single("rule 1", "all", "tau", TAU, statistic="parameter"))
    rows.append(single("rule 2", "all", "tol", TOL, statistic="parameter"))
    for rule, label in (("share", "rule 1"), ("merge", "rule 2")):
        r = recovery[rule]
        rows.append(single(label, "all", "exact_recovery_rate", r["hits"] / r["n"],
                           statistic="rate", n=r["n"]))
        rows.append(single(label, "all", "binomial_p_vs_chance", r["p"], statistic="p_value",
                           n=r["n"]))
        rows.append(single(label, "all", "recovered_k_abs_error", r["mae"], statistic="mean",
                           n=r["n"]))
        if r["n_out"]:
            rows.append(single(label, "untuned_sets", "exact_recovery_rate",
                               r["hits_out"] / r["n_out"], statistic="rate", n=r["n_out"]))
            rows.append(single(label, "untuned_sets", "binomial_p_vs_chance", r["p_out"],
                               statistic="p_value", n=r["n_out"]))
    rows.append(single("always K8", "all", "recovered_k_abs_error", mae_all8, statistic="mean",
                       n=len(n_of)))
    rows.append(single(f"always K{const['k']} (best constant)", "all", "exact_recovery_rate",
                       const["hits"] / len(n_of), statistic="rate", n=len(n_of)))
    rows.append(single(f"always K{const['k']} (best constant)", "all",
                       "recovered_k_abs_error", const["mae"], statistic="mean", n=len(n_of)))
    # the verdict of the report: rule 2 beats chance and costs no detectable accuracy
    rows.append(single("rule 2 (win share, then merge)", "all", "helped", useful,
                       statistic="claim"))
    for key, method in (("usage_perplexity", "usage perplexity"),
                        ("win_perplexity", "win-share perplexity"),
                        ("share", "rule 1"), ("merge", "rule 2")):
        if np.isfinite(trend[key][0]) and np.isfinite(trend[key][1]):
            rows.append(single(method, "all", "spearman_rho_vs_modes", trend[key][0],
                               statistic="test_statistic", n=len(n_of)))
            rows.append(single(method, "all", "spearman_p", trend[key][1], statistic="p_value",
                               n=len(n_of)))
    for (a, b), c in comparisons.items():
        rows.append(single(f"{a} vs {b}", "all", "wilcoxon_p", c["p"], statistic="p_value",
                           n=c["n"]))
        rows.append(single(f"{a} vs {b}", "all", "wilcoxon_p_tests", c["p_tests"],
                           statistic="p_value", n=c["n_tests"]))
        rows.append(single(f"{a} vs {b}", "all", "mad_ratio", c["ratio"], statistic="ratio",
                           n=c["n"]))
    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    wall = time.perf_counter() - notebook_start
    path = ExperimentResult("beyond_expert_count", PROFILE, list(SEEDS), rows, wall,
                            "make reproduce (notebooks/06d_expert_count.py)").save(out)
    print("wrote", path.name, f"({len(rows)} rows)")
print(f"notebook ran in {time.perf_counter() - notebook_start:.1f} s")

# %% [markdown]
# ## Summary
#
# * An over-complete CNEP (`K = 8`) trained with the thesis' loss spreads its *mean gate* over
#   most of its experts on every set: the batch-entropy term asks for exactly that, and the
#   perplexity of the usage does not follow the number of modes (first two checks).
# * The *winners* of the gate, the experts that actually answer under winner-take-all
#   prediction, do follow it. Keeping the experts that win at least a share $\tau$ of the
#   validation tests (rule 1) needs no labels and no retraining, and leaves every prediction
#   whose winner survives unchanged; then removing experts whose loss costs (almost) nothing on
#   the validation tests (rule 2) is meant to take out experts that duplicate another one.
#   On the larger sets it also removes experts that own a mode of their own (the models have
#   not separated those modes, so removing them costs little on validation), which is why it
#   under-counts there.
# * Compare each rule with the uniform guess, the best constant answer and "keep all 8" in
#   the checks above; neither is a reliable counter here: the verdict lists how often each is
#   exact and in which direction it errs. The tolerance of rule 2 is hardly tuned: the tuning
#   error is flat over most of its grid (printed where it is chosen). Where a trained model
#   has not separated the modes (the larger sets, at this training budget), there is nothing in
#   its gate to count, and the rules count what the model learned, not what the data hold.
# * Pruning is cheap in accuracy: compare the pruned and fine-tuned models with the oracle and
#   with the unpruned model given the same fine-tune, in the paired tests above.
# * The batch-entropy term is what makes a CNEP use more than one expert at all: without it the
#   gate collapses onto a single expert and the error rises. The same term is why the mean
#   gate is useless as a count; the win share sidesteps both.
#
# ## Exercises
#
# 1. **explore** The win share ignores how *confident* a win is. Replace it by each expert's win
#    share times its mean gate on the trajectories it wins, and re-tune $\tau$. Does rule 1 alone
#    then count the 3- and 5-mode sets right?
# 2. **explore** Rule 2 scores each removal on 40 validation tests. Halve and double that number:
#    how stable is the recovered `K`, and how wide is the range of good tolerances?
# 3. **research** Prune *during* training: every 1000 iterations apply rule 2 and continue training
#    the smaller model. Is the final count the same as pruning once at the end?
# 4. **research** Give the modes unequal sizes (say 64 trajectories of the first mode and 8 of the
#    last). A fixed win-share threshold must now separate a rare mode from a duplicate expert; which
#    rule copes?
# 5. **explore** Sweep the batch-entropy weight between 0 and the thesis' value on the 6-mode set
#    and plot the usage perplexity, the recovered `K` and the held-out error against it.
