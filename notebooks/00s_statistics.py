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
# # A statistics primer: the tests behind the comparisons
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * choose between an unpaired test (Welch's t-test) and a paired one (Wilcoxon signed-rank,
#   McNemar) from how an experiment was run;
# * compute Welch's statistic, the Wilcoxon signed-rank statistic and McNemar's exact p-value
#   by hand and check the book's functions against them;
# * put a Wilson interval on a success rate and say why the normal interval fails for few
#   trials;
# * report an effect size (Hedges' g) next to a p-value, and correct a table of p-values for
#   multiple comparisons (Bonferroni, Holm).
#
# **Prerequisites**: the tour (00). Concepts: mean, standard deviation, a p-value as the
# probability, under a null hypothesis, of a result at least as extreme as the one observed.
#
# **Time**: `quick` under half a minute (17 s), measured on 2 cores with another job using
# both of them (`smoke` 17 s as well: most of it is starting the kernel). Nothing is trained.
# :::
#
# Every chapter of the book ends in a comparison: a CNP against a feed-forward network, CNEP
# against CNMP, PEMP against a contextual ProMP, one controller against another on the same
# scenes. The thesis compares with a t-test and a z-test at a confidence level of 0.95; the
# book adds paired tests, intervals and effect sizes. All of them live in
# `lfdbook.evaluation.stats`. This notebook explains each on a few made-up numbers, writes its
# formula, and checks the book's function against `scipy` or a computation by hand.
#
# The first question is always **how were the numbers produced?**
#
# | the samples are ... | values (errors, distances) | yes/no outcomes (success, collision) |
# |---|---|---|
# | independent (seeds, scenes) | Welch's t-test | two-proportion z-test, Wilson intervals |
# | paired (same tests, scenes) | Wilcoxon signed-rank test | McNemar's test |

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import math

import matplotlib.pyplot as plt
import numpy as np
from scipy import stats as sps

from lfdbook.evaluation import stats
from lfdbook.profiles import by_profile
from lfdbook.seeding import seed_everything

rng = seed_everything(SEED)
n_sim = by_profile(PROFILE, smoke=2_000, quick=20_000, full=100_000)
print(f"profile {PROFILE}: {n_sim} simulated experiments per check, seed {SEED}")

# %% [markdown]
# ## Welch's t-test
#
# **Question**: do two independent samples $a$ and $b$ (say the closest distance to a person
# in each of 40 episodes, for two controllers) have the same mean? Welch's test does not
# assume that the two spreads are equal, which is why the book prefers it to Student's
# t-test. With sample means $\bar a, \bar b$, sample variances $s_a^2, s_b^2$ and sizes
# $n_a, n_b$,
#
# $$
# t = \frac{\bar a - \bar b}{\sqrt{s_a^2/n_a + s_b^2/n_b}}, \qquad
# \nu = \frac{\left(s_a^2/n_a + s_b^2/n_b\right)^2}
#            {\frac{(s_a^2/n_a)^2}{n_a - 1} + \frac{(s_b^2/n_b)^2}{n_b - 1}},
# $$
#
# and the two-sided p-value is $2\,P(T_\nu > |t|)$ for a Student variable with $\nu$ (the
# Welch-Satterthwaite degrees of freedom, not an integer) degrees of freedom.
#
# **In the book**: path lengths of A\* + EB against the SFM (03a); closest distances of the
# global CNP against the FFNN (03b, Figure 3.9) and of the pipeline against A\* + EB (03e,
# Figure 3.13); per-seed mean errors of two models (04b, 05a-05d, 06e), where `compare_methods`
# runs it one-sided. Function: `stats.welch_t_test(a, b)`.

# %%
a = np.array([0.61, 0.72, 0.55, 0.80, 0.67, 0.74])  # closest distances (m), controller A
b = np.array([0.52, 0.49, 0.63, 0.45, 0.58, 0.41, 0.50, 0.56])  # controller B
res = stats.welch_t_test(a, b)
va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
t_hand = (a.mean() - b.mean()) / math.sqrt(va + vb)
nu_hand = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
p_hand = 2 * sps.t.sf(abs(t_hand), nu_hand)
print(f"t = {res.statistic:.3f} (hand {t_hand:.3f}), df = {res.df:.2f} (hand {nu_hand:.2f}), "
      f"p = {res.pvalue:.4f} (hand {p_hand:.4f})")
assert np.allclose([res.statistic, res.df, res.pvalue], [t_hand, nu_hand, p_hand])

# %% [markdown]
# Controller A keeps about 0.16 m more distance, and with six and eight episodes the test
# already calls that significant at the 0.05 level. The statistic, the fractional degrees of
# freedom and the p-value agree with the formulas above.
#
# Why not Student's t-test? It pools the two variances, and when the smaller sample has the
# larger spread it rejects a true null hypothesis far more often than the 5 % it promises.
# The cell below draws many experiments in which both means are equal (5 episodes with
# standard deviation 3 against 25 with standard deviation 1) and counts how often each test
# says "significant".

# %%
null_a = rng.normal(0.0, 3.0, size=(n_sim, 5))
null_b = rng.normal(0.0, 1.0, size=(n_sim, 25))
p_welch = sps.ttest_ind(null_a, null_b, axis=1, equal_var=False).pvalue
p_student = sps.ttest_ind(null_a, null_b, axis=1, equal_var=True).pvalue
fp_welch, fp_student = np.mean(p_welch < 0.05), np.mean(p_student < 0.05)
print(f"false positives at alpha = 0.05 over {n_sim} null experiments: "
      f"Welch {fp_welch:.3f}, Student {fp_student:.3f}")
assert p_welch.shape == p_student.shape == (n_sim,)
if PROFILE != "smoke":
    assert 0.035 < fp_welch < 0.075 and fp_student > 2 * fp_welch, (fp_welch, fp_student)

# %% [markdown]
# Welch's test keeps its promise of about 5 % false alarms; Student's test raises several
# times as many, because its pooled variance is dominated by the 25 quiet episodes. When the
# spreads are equal the two tests give nearly the same p-value, so nothing is lost by using
# Welch's.
#
# ## Hedges' g
#
# **Question**: *how large* is a difference, in units of the spread? A p-value shrinks with
# more episodes even when the difference stays the same; an effect size does not. Cohen's
# $d$ divides the difference of the means by the pooled standard deviation, and Hedges' $g$
# removes its small-sample bias:
#
# $$
# s_p^2 = \frac{(n_a - 1)\,s_a^2 + (n_b - 1)\,s_b^2}{n_a + n_b - 2}, \qquad
# d = \frac{\bar a - \bar b}{s_p}, \qquad
# g = \Big(1 - \frac{3}{4(n_a + n_b) - 9}\Big)\, d .
# $$
#
# As a rule of thumb $|g| \approx 0.2$ is small, $0.5$ medium and $0.8$ large.
#
# **In the book**: next to Welch's p-value for path lengths (03a) and closest distances
# (03b). Function: the `hedges_g` (and `cohen_d`) field of `stats.welch_t_test(a, b)`.

# %%
n_a, n_b = a.size, b.size
s_p = math.sqrt(((n_a - 1) * a.var(ddof=1) + (n_b - 1) * b.var(ddof=1)) / (n_a + n_b - 2))
g_hand = (1 - 3 / (4 * (n_a + n_b) - 9)) * (a.mean() - b.mean()) / s_p
print(f"Cohen's d = {res.cohen_d:.3f}, Hedges' g = {res.hedges_g:.3f} (hand {g_hand:.3f})")
assert math.isclose(res.hedges_g, g_hand) and abs(res.hedges_g) < abs(res.cohen_d)

# %% [markdown]
# The difference is about two pooled standard deviations: a large effect, not only a
# significant one. The correction shrinks $d$ by about 6 % here; with hundreds of episodes it
# is negligible.
#
# ## Wilcoxon signed-rank test
#
# **Question**: when both methods ran on the **same** tests (the same via points, scenes or
# starts), is one better than the other test by test? Pairing removes the variation between
# tests, which is often much larger than the difference between methods. The signed-rank test
# uses only the differences $d_i = a_i - b_i$: drop the zeros, rank the $|d_i|$ from 1 to $n$,
# and add the ranks of the positive and of the negative differences,
#
# $$
# W^+ = \sum_{i:\, d_i > 0} R_i, \qquad W^- = \sum_{i:\, d_i < 0} R_i, \qquad
# W = \min(W^+, W^-).
# $$
#
# Under the null hypothesis (the differences are symmetric around zero) every sign pattern of
# the ranks is equally likely, so for small $n$ the exact p-value is the share of the $2^n$
# patterns whose $W$ is at most the observed one. It needs no normal distribution, and one
# huge error cannot dominate it (only its rank counts).
#
# **In the book**: per-test errors of two models on the same tests (04b, 05a, 05c, 05d, 06a,
# 06d, 06e, through `compare_methods`), per-scene distances on the same scenes (03e, 03f, 06b,
# 06c). Function: `stats.paired_wilcoxon(a, b)`.

# %%
err_a = np.array([0.12, 0.30, 0.08, 0.22, 0.15, 0.41, 0.10, 0.19])  # model A, tests 0..7
err_b = np.array([0.18, 0.29, 0.17, 0.35, 0.22, 0.52, 0.26, 0.33])  # model B, same tests
res = stats.paired_wilcoxon(err_a, err_b)
d = err_a - err_b
ranks = sps.rankdata(np.abs(d))
signs = np.array(np.meshgrid(*[[-1, 1]] * d.size)).reshape(d.size, -1).T  # all 2^n patterns
w_all = np.minimum((signs > 0) @ ranks, (signs < 0) @ ranks)
w_obs = min(ranks[d > 0].sum(), ranks[d < 0].sum())
p_exact = np.mean(w_all <= w_obs)
print(f"W = {res.statistic:.0f} (hand {w_obs:.0f}), p = {res.pvalue:.4f} "
      f"(exact enumeration {p_exact:.4f}), median difference {res.median_diff:.3f}")
assert res.statistic == w_obs and math.isclose(res.pvalue, p_exact)

# %% [markdown]
# Model A is better on seven of the eight tests and worse on one by a hair (rank 1), so
# $W = 1$ and only 4 of the 256 sign patterns are as extreme: $p \approx 0.016$. An unpaired
# Welch test on the same numbers would see two overlapping clouds of errors and a much larger
# p-value, because the tests differ from each other more than the models do:

# %%
p_unpaired = stats.welch_t_test(err_a, err_b).pvalue
print(f"the same errors, unpaired: Welch p = {p_unpaired:.3f}")
assert p_unpaired > res.pvalue

# %% [markdown]
# Read unpaired, the same sixteen errors are not significant: the spread between the tests
# hides the difference that the pairing reveals. Pair whenever the experiment was paired.
#
# ## McNemar's test
#
# **Question**: two methods each either succeed or fail on the same $n$ tasks; does one
# succeed more often? Tasks both solve or both fail say nothing about the difference. Only
# the **discordant** pairs count: $n_{a}$ tasks where only $a$ had the event, $n_{b}$ where
# only $b$ had it. Under the null hypothesis each discordant task is a fair coin, so
# $n_a \sim \mathrm{Binomial}(n_a + n_b, \tfrac12)$, and the exact two-sided p-value is
#
# $$
# p = \min\Big(1,\; 2 \sum_{k=0}^{\min(n_a, n_b)} \binom{n_a + n_b}{k}\, 2^{-(n_a + n_b)}\Big).
# $$
#
# **In the book**: collisions of two controllers on the same tasks with walls (03f),
# collisions of the Baxter arm from the same starts (04c), successes of two global
# controllers on the same scenes (06b). Function: `stats.mcnemar_exact(a, b)`.

# %%
ok_a = np.array([1, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1, 0, 1, 1, 1, 1, 1], bool)
ok_b = np.array([1, 0, 1, 0, 0, 1, 0, 1, 0, 1, 1, 0, 0, 1, 1, 0, 1, 1, 0, 1], bool)
res = stats.mcnemar_exact(ok_a, ok_b)
lo = min(res.a_only, res.b_only)
p_hand = min(1.0, 2 * sum(math.comb(res.n_discordant, k) for k in range(lo + 1))
             / 2**res.n_discordant)
print(f"{res.n} tasks: only A {res.a_only}, only B {res.b_only}; p = {res.pvalue:.4f} "
      f"(hand {p_hand:.4f})")
assert (res.a_only, res.b_only) == (7, 1) and math.isclose(res.pvalue, p_hand)

# %% [markdown]
# A solves 17 of 20 tasks and B 11; the 12 tasks where they agree drop out, and 7 to 1 among
# the other 8 gives $p = 18/256 \approx 0.07$: suggestive, not significant at 0.05. Eight
# discordant tasks are too few to be sure, however large 17 against 12 looks.
#
# ## Wilson intervals
#
# **Question**: how precisely do $k$ successes in $n$ trials pin down the success rate? The
# normal (Wald) interval $\hat p \pm z\sqrt{\hat p(1-\hat p)/n}$, with $\hat p = k/n$ and
# $z = 1.96$ for 95 %, collapses to a single point at $k = 0$ or $k = n$ and leaves $[0, 1]$
# near the ends. The Wilson score interval inverts the score test instead:
#
# $$
# \frac{\hat p + \frac{z^2}{2n} \;\pm\; z\sqrt{\frac{\hat p(1-\hat p)}{n} + \frac{z^2}{4n^2}}}
#      {1 + z^2/n}.
# $$
#
# **In the book**: collision rates of the Baxter arm (04c). For two *independent* rates the
# book uses the pooled two-proportion z-test, `stats.two_proportion_z_test` (03a, 03e).
# Function: `stats.wilson_interval(k, n, confidence=0.95)`.

# %%
k, n = 0, 12  # no collision in 12 runs
low, high = stats.wilson_interval(k, n)
ref = sps.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
print(f"{k}/{n}: Wilson 95% interval [{low:.3f}, {high:.3f}] "
      f"(scipy [{ref.low:.3f}, {ref.high:.3f}]); normal interval [0, 0]")
assert np.allclose([low, high], [ref.low, ref.high])

# %% [markdown]
# No collision in 12 runs does not mean the rate is zero: it is compatible with anything up
# to about 24 %. The figure draws both intervals for every $k$ out of $n = 10$, and the
# *coverage* of each, i.e. how often the 95 % interval contains the true rate $p$, computed
# exactly from the binomial distribution for $n = 20$.

# %%
z = sps.norm.ppf(0.975)


def wald(k, n):
    p = k / n
    half = z * np.sqrt(p * (1 - p) / n)
    return np.clip(p - half, 0, 1), np.clip(p + half, 0, 1)


ks = np.arange(11)
wil = np.array([stats.wilson_interval(int(k), 10) for k in ks])
wal = np.stack(wald(ks, 10), axis=1)
p_true = np.linspace(0.01, 0.99, 197)
k20 = np.arange(21)
pmf = sps.binom.pmf(k20[None, :], 20, p_true[:, None])  # (p, k)
cov = {}
for name, bounds in (("Wilson", np.array([stats.wilson_interval(int(k), 20) for k in k20])),
                     ("normal", np.stack(wald(k20, 20), axis=1))):
    inside = (bounds[None, :, 0] <= p_true[:, None]) & (p_true[:, None] <= bounds[None, :, 1])
    cov[name] = (pmf * inside).sum(axis=1)

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.2))
ax1.vlines(ks - 0.12, wil[:, 0], wil[:, 1], color="C0", lw=3, label="Wilson")
ax1.vlines(ks + 0.12, wal[:, 0], wal[:, 1], color="C3", lw=3, label="normal (Wald)")
ax1.plot(ks, ks / 10, "k.", label=r"$\hat p = k/n$")
ax1.set(xlabel="successes $k$ out of $n = 10$", ylabel="95% interval", title="Intervals")
ax1.legend(loc="upper left", fontsize=8)
for (name, c), col in zip(cov.items(), ("C0", "C3"), strict=True):
    ax2.plot(p_true, c, color=col, label=name)
ax2.axhline(0.95, color="k", lw=0.8, ls="--")
ax2.set(xlabel="true rate $p$", ylabel="coverage", ylim=(0, 1.01),
        title="How often the 95% interval holds $p$ ($n = 20$)")
ax2.legend(loc="lower center", fontsize=8)
plt.tight_layout()
plt.show()
print(f"lowest coverage for n = 20: Wilson {cov['Wilson'].min():.2f}, "
      f"normal {cov['normal'].min():.2f}")
assert cov["Wilson"].min() > cov["normal"].min()

# %% [markdown]
# On the left, the normal interval shrinks to nothing at 0 and 10 successes and is
# symmetric where the data are not; the Wilson interval never has zero width and leans
# towards the middle. On the right, the normal interval covers rates near 0 or 1 far less
# often than the 95 % it claims, while the Wilson interval stays near 95 % for every rate (the
# lowest coverage of each is printed under the figure).
#
# ## Multiple comparisons
#
# **Question**: a table with $m$ tests at level $\alpha$ each will show false alarms even
# when no method differs: the chance of at least one is $1 - (1 - \alpha)^m$, already 40 %
# for ten tests. A correction controls this *family-wise error rate*. **Bonferroni** compares
# each p-value with $\alpha/m$ (equivalently multiplies it by $m$). **Holm** is uniformly more
# powerful and controls the same rate: sort the p-values $p_{(1)} \le \dots \le p_{(m)}$ and
# reject while $p_{(i)} \le \alpha/(m - i + 1)$; its adjusted p-values are
#
# $$
# \tilde p_{(i)} = \max_{j \le i} \min\big(1,\; (m - j + 1)\, p_{(j)}\big).
# $$
#
# **In the book**: 06c prints many tests for each arm of its comparison and asks which claims
# survive a Bonferroni correction over the whole table; wherever a notebook prints a column of
# p-values, read it with this in mind. The package has no function for it: five lines of
# numpy suffice.

# %%
pvals = np.array([0.001, 0.012, 0.021, 0.04, 0.30])
m = pvals.size
order = np.argsort(pvals)
holm = np.empty(m)
holm[order] = np.minimum(1, np.maximum.accumulate((m - np.arange(m)) * pvals[order]))
bonferroni = np.minimum(1, m * pvals)
print("p       ", pvals, "\nBonf.   ", bonferroni, "\nHolm    ", holm.round(3))
# the step-down rule by hand: reject the i-th smallest while p_(i) <= alpha / (m - i + 1)
reject = np.zeros(m, bool)
for i, j in enumerate(order):
    if pvals[j] > 0.05 / (m - i):
        break
    reject[j] = True
assert (reject == (holm <= 0.05)).all() and (holm <= bonferroni).all()
assert reject.sum() == 2 and (bonferroni <= 0.05).sum() == 1

# %% [markdown]
# Four of the five tests are below 0.05 before any correction. Bonferroni keeps only the
# first; Holm keeps two, because after rejecting the smallest it compares the next with
# $\alpha/4$, then $\alpha/3$, instead of $\alpha/5$ throughout. Both guarantee at most a 5 %
# chance of any false alarm in the table. The figure shows how fast that chance grows without a
# correction, checked by simulating tables of independent null tests.

# %%
ms = np.arange(1, 21)
null_p = rng.uniform(size=(n_sim, ms[-1]))  # p-values of true null hypotheses are uniform
fwer_sim = np.array([(null_p[:, :mm] < 0.05).any(axis=1).mean() for mm in ms])
fwer_bonf = np.array([(null_p[:, :mm] < 0.05 / mm).any(axis=1).mean() for mm in ms])
fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(ms, 1 - 0.95**ms, "k-", label=r"$1 - (1 - \alpha)^m$")
ax.plot(ms, fwer_sim, "C3o", ms=4, label="simulated, uncorrected")
ax.plot(ms, fwer_bonf, "C0s", ms=4, label="simulated, Bonferroni")
ax.axhline(0.05, color="0.5", lw=0.8, ls="--")
ax.set(xlabel="number of tests $m$", ylabel="P(at least one false alarm)",
       title=r"Family-wise error rate at $\alpha = 0.05$")
ax.legend(fontsize=8)
plt.show()
assert fwer_sim.shape == (ms.size,)
if PROFILE != "smoke":
    assert np.abs(fwer_sim - (1 - 0.95**ms)).max() < 0.02 and fwer_bonf.max() < 0.06

# %% [markdown]
# The simulated rate follows the formula: with twenty uncorrected tests, a false alarm is more
# likely than not. With the Bonferroni correction it stays at or below 5 % for every table
# size.
#
# ## Two cautions the book repeats
#
# * **What is a sample?** Every test above assumes independent units. Episodes that share one
#   trained network, or runs from the same few starts, are not independent of the training
#   seed: a p-value over 1000 test trajectories of one trained model says the model is better
#   on *these* tests, not that the *method* is better. That is why `compare_methods` reports
#   Welch's test over seeds (few samples, weak) next to the Wilcoxon test over tests (many
#   samples, conditional on the trained models), and why the chapters show bands over seeds.
# * **Significant is not large.** Always read the effect size (a difference of means, a ratio,
#   Hedges' g, a share of tests won) next to the p-value.
#
# ## Summary
#
# * Unpaired continuous values: **Welch's t-test**, with **Hedges' g** for the size of the
#   difference; it keeps its false-alarm rate when the spreads differ, where Student's does not.
# * Paired continuous values: the **Wilcoxon signed-rank test** on the differences; pairing
#   can turn an invisible difference into a clear one.
# * Paired yes/no outcomes: **McNemar's exact test**, which only looks at the discordant pairs.
# * One rate: the **Wilson interval**, which stays honest at 0 or $n$ successes.
# * Many tests: correct with **Holm** (or the simpler, more conservative **Bonferroni**).
#
# ## Exercises
#
# 1. **check** For the controllers $a$ and $b$ of the Welch section, compute Student's pooled
#    t-test (`scipy.stats.ttest_ind(a, b)`). Is its p-value larger or smaller than Welch's,
#    and why, given which sample has the larger variance? (CPU: none.)
# 2. **check** Compute by hand the exact McNemar p-value for 9 tasks solved only by A and 2
#    only by B, and check it with `stats.mcnemar_exact` on boolean arrays you build.
#    (CPU: none.)
# 3. **explore** Repeat the false-positive simulation with equal sample sizes (15 and 15) and
#    the same unequal spreads. How far is Student's test from 5 % now? (CPU: a second.)
# 4. **explore** Plot the width of the Wilson interval at $\hat p = 0.9$ against $n$ from 10 to
#    1000. How many Baxter runs would pin a 10 % collision rate down to $\pm 3$ points?
#    (CPU: none.)
# 5. **research** The per-test Wilcoxon p-values of 04b treat 1000 test trajectories of the
#    same few trained models as independent. Design a test whose unit is the training seed but
#    that still uses the pairing by test (for example a mixed model or a permutation over
#    seeds), and say how many seeds it would need to detect the CNEP-CNMP difference of 04b.
