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
# # Beyond the thesis: a CNEP as the navigation global planner
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * build navigation demonstrations whose passing side is a coin flip, independent of the scene;
# * state what a CNEP's loss predicts before training it;
# * train a global CNP and a global CNEP on the same data and compare them with the Figure 3.9
#   protocol and paired tests;
# * read what a CNEP's gate routes on, and what changes when the planner is told a side.
#
# **Prerequisites**: [03b](03b_global_controller.ipynb) (the global controller, the Figure 3.9
# protocol), [04a](04a_cnep_from_scratch.ipynb) (CNEP), [00s](00s_statistics.ipynb) (paired tests).
#
# **Time**: `quick` about 3 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# Chapter 3's global controller is a CNP conditioned on the scene. Notebook 03b found that
# some of its plans run straight through a pedestrian, and that part of those failures are
# **mode averaging**: where demonstrations pass the same kind of scene on different sides, a
# regression on the scene returns their average, which goes through the middle. Chapter 4's
# answer to multimodal demonstrations is the CNEP, a CNP whose decoder is split into experts
# chosen by a gate; Section 6.2 notes that how well it models navigation is still open, and
# the thesis never tries it. This notebook does.
#
# The SFM demonstrations of 03b are a weak test: the demonstrator's side is nearly a function of
# the scene (it flips with the sign of the pedestrian's lateral offset), so there is little
# genuine bimodality to resolve. We therefore build a set where there is nothing *but*
# bimodality: a scripted demonstrator drives round the pedestrians in its way on a side chosen
# by a coin flip, independent of the scene. Then
#
# 1. we train the global CNP (thesis Table B.2) and a global CNEP with two experts (and, in
#    the full profile, four) on the same demonstrations and budget; since the CNEPs draw their
#    observation times per batch and the CNP per sample, a control CNP that draws them per
#    batch too ("CNP-shared") separates the sampler from the experts;
# 2. we state what the CNEP's loss lets us expect *before* looking;
# 3. we score both with the Figure 3.9 protocol on the same 1000 static scenes as 03b, and on
#    held-out scenes of the bimodal distribution itself, with paired tests;
# 4. we look at what the gate does, and at what changes when the planner is told a side.
#
# The code is in `lfdbook.chapters.global_cnep`.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

import lfdbook
from lfdbook.chapters import global_cnep as gcnep
from lfdbook.nav import global_controller as gc
from lfdbook.nav import metrics, scenarios
from lfdbook.nav.demonstrations import global_context
from lfdbook.profiles import get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
cfg = gcnep.GLOBAL_CNEP_PROFILES[PROFILE]
seeds = [SEED + s for s in cfg["seeds"]]
endpoint_seeds = [SEED + s for s in cfg["endpoint_seeds"]]
k4_seeds = [SEED + s for s in cfg["k4_seeds"]]
print(f"profile {PROFILE}: {cfg['n_demos']} demonstrations, {cfg['iters']} iterations per "
      f"network, training seeds {seeds}, {cfg['n_eval']} static test scenes, "
      f"{cfg['n_heldout']} held-out bimodal scenes")
notebook_start = time.perf_counter()

# %% [markdown]
# ## Demonstrations that pass on either side
#
# The scenes are drawn exactly like the Figure 3.9 suite (`random_static_suite`: start and goal
# at least 6 m apart in a 12 m arena, one to five standing pedestrians near the straight line),
# from their own random stream. For each scene the scripted demonstrator
# (`gcnep.detour_path`) works in the task's egocentric frame ($+x$ towards the goal): every
# pedestrian the path would pass closer than a clearance $c$ gets a smooth raised-cosine
# bump that carries the path $c$ metres past its centre **on the chosen side**, and bumps are
# added until no pedestrian is in the way. The side is $+1$ (left, the pedestrian on the
# robot's right) or $-1$ with probability 1/2; $c$ and the bump's half-width are drawn per
# demonstration (`CLEARANCE_RANGE`, `HALF_WIDTH_RANGE`). The path is driven at constant speed,
# i.e. resampled by arc length onto 100 normalised times.
#
# Each demonstration becomes one trajectory in the layout of `gc.global_training_set`: Y in the
# egocentric frame, and the context $\gamma$ = start, goal and five pedestrian slots. For every
# scene we also keep the path of the *other* side: on held-out scenes it lets us ask how far a
# plan is from the nearer of the two demonstrated modes.

# %%
t0 = time.perf_counter()
train_set = gcnep.bimodal_demonstrations(cfg["n_demos"], cfg["demo_seed"])
heldout = gcnep.bimodal_demonstrations(cfg["n_heldout"], cfg["heldout_seed"])
demo_scores = gc.score_plans(train_set.paths, train_set.scenes)
demo_side, _ = gcnep.passing_side(train_set.paths, train_set.scenes)
separation = gcnep.mode_separation(train_set.modes)
print(f"{len(train_set)} training and {len(heldout)} held-out demonstrations in "
      f"{time.perf_counter() - t0:.1f} s; Y {train_set.demos.Y.shape}, context "
      f"{train_set.demos.context.shape}")
print(f"demonstrated side: left {np.mean(train_set.side > 0):.1%}, right "
      f"{np.mean(train_set.side < 0):.1%}")
print(f"the two modes of a scene lie {separation.mean():.2f} m apart on average "
      f"(median {np.median(separation):.2f} m)")
print(f"demonstrations: closest distance {demo_scores['closest_distance'].mean():.3f} m "
      f"(minimum {demo_scores['closest_distance'].min():.3f} m), through a pedestrian "
      f"{demo_scores['through_ped'].mean():.3f}, passing the key pedestrian on the "
      f"demonstrated side {np.mean(demo_side == train_set.side):.1%}")
print("check: both sides are demonstrated, each in 40-60 % of the scenes:",
      bool(0.4 < np.mean(train_set.side > 0) < 0.6))

# %%
fig, axes = plt.subplots(1, 4, figsize=(15, 4))
for ax, i in zip(axes, range(4), strict=True):
    sc = train_set.scenes[i]
    for s, colour in ((0, "tab:orange"), (1, "tab:green")):
        lw = 2.0 if (train_set.side[i] > 0) == s else 0.8
        ax.plot(*train_set.modes[i, s].T, color=colour, lw=lw,
                label=("left" if s else "right") + (" (shown)" if lw > 1 else ""))
    for p in sc.ped_pos:
        ax.add_patch(plt.Circle(p, 0.18, color="0.3"))
        ax.add_patch(plt.Circle(p, metrics.THESIS_ZONES[1], fill=False, ls=":", color="0.6"))
    ax.plot(*sc.start, "ko", ms=5)
    ax.plot(*sc.goal, "k*", ms=10)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(fontsize=7)
fig.suptitle("training scenes: both modes of the demonstrator, the demonstrated one thick")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## The two planners
#
# | | CNP (Table B.2) | CNEP (Chapter 4) |
# |---|---|---|
# | encoder | 256-256-256, latent 256 | the same |
# | decoder | one query network 256-256-256 | K = 2 experts of that shape, linear gate |
# | loss | Gaussian NLL (Eq. 3.1) | Eq. 4.2 with the author's coefficients |
# | training | `fit`, Adam 1e-3 with cosine decay, batch 32 | the same, times drawn per batch |
# | planning | conditioned on start (t = 0) and goal (t = 1) | the same, winner-take-all |
#
# **The recipe** is the thesis': each sample is conditioned on 1 to 10 random points of its
# demonstration and scored on 1 to 10 others. As in Chapter 4 (`lfdbook.chapters.cnp_from_scratch`),
# the CNEP draws one set of observation times per batch (`shared_times`), which its gate needs in
# order to route by the observed values rather than by where the observations sit; the CNP draws
# them per sample, its better setting. Same demonstrations, iterations and seeds for both. A
# secondary check trains both with the conditioning the planner uses, exactly the start and the goal
# (`recipe="endpoints"`).
#
# The CNEP carries a second query network, so it has more parameters than the CNP (printed
# below). We keep the CNP at the size of Table B.2 instead of widening it; the exercises ask
# whether a wider CNP closes any gap (it cannot resolve the side by capacity alone: the
# argument below does not depend on size).

# %%
t0 = time.perf_counter()
planners = {m: [gcnep.trained_planner(m, PROFILE, s) for s in seeds]
            for m in ("CNP", "CNEP", "CNP-shared")}
if k4_seeds:
    planners["CNEP-4"] = [gcnep.trained_planner("CNEP-4", PROFILE, s) for s in k4_seeds]
endpoint_planners = {m: [gcnep.trained_planner(m, PROFILE, s, recipe="endpoints")
                         for s in endpoint_seeds] for m in ("CNP", "CNEP")}
train_wall = time.perf_counter() - t0
print(f"trained (or loaded) {sum(map(len, planners.values()))} + "
      f"{sum(map(len, endpoint_planners.values()))} networks in {train_wall:.0f} s")
for name, ps in planners.items():
    n_par = sum(p.numel() for p in ps[0].model.parameters())
    print(f"  {name:7s} {n_par:9,d} parameters, seeds {seeds[:len(ps)]}")

# %% [markdown]
# ## What the gate can and cannot see
#
# The CNEP's reconstruction loss is $\sum_k g_k(r)\,\mathrm{NLL}_k$, where the gate $g(r)$ is a
# function of the latent $r$ of the *observations*. Two consequences pull in opposite
# directions.
#
# * Where the observations reveal the side (a point of the path beside the pedestrian), the
#   gate can send left and right demonstrations to different experts, and each expert can
#   specialise on one side. The thesis recipe shows the model many such contexts (1 to 10
#   random points of the path), and drawing one set of times per batch leaves the gate only
#   the observed values to split on.
# * Where they do not (the start and the goal: exactly what the planner has), two
#   demonstrations of the same scene on opposite sides give the same $r$ and the same gate
#   weights, so whichever expert is chosen is pulled towards the mean of the two sides. Unlike
#   a mixture likelihood $-\log \sum_k g_k \mathcal N_k$, this loss has no term that rewards
#   splitting modes that the observations cannot tell apart.
#
# At planning time the winning expert is therefore one that has learned mostly one side, asked
# about a side-blind context. How much of its side it keeps is an empirical question, and it is
# what the Figure 3.9 protocol below measures. Trained with start-and-goal observations only
# (the secondary recipe), every context is side-blind, and the argument predicts plain
# averaging.
#
# A two-line check of the second point: one input, targets +1 and -1 with equal probability;
# each expert's part of the gate-weighted squared error is smallest at 0, whatever the gate.

# %%
targets = np.array([1.0, -1.0])
grid = np.linspace(-1.5, 1.5, 301)
for gate in ((0.5, 0.5), (0.9, 0.1)):
    # each expert k minimises gate_k * mean((m_k - y)^2) over its own mean m_k
    best = [grid[np.argmin(g * ((grid[:, None] - targets) ** 2).mean(axis=1))] for g in gate]
    print(f"gate {gate}: best expert means {np.round(best, 3).tolist()}")

# %% [markdown]
# ## Figure 3.9 protocol on the 1000 static scenes
#
# `book_suite("random_static_1000.json")`, the scenes of notebook 03b. Each plan is driven at
# 0.6 m/s and sampled every 0.1 s (`gc.score_plans`): closest distance, intrusions into the
# intimate (0.5 m) and personal (1.0 m) zones, and whether the plan passes within 0.43 m of a
# pedestrian's centre (**through a pedestrian**, the bodies overlap). We add the side on which
# each plan passes the pedestrian nearest to the straight line (`gcnep.passing_side`) and, for
# the CNEP, which expert won the gate.
#
# Tests, paired over the scenes: the [Wilcoxon signed-rank
# test](00s_statistics.ipynb#wilcoxon-signed-rank-test) on the closest distances, the exact
# McNemar test on the through-a-pedestrian indicator (only scenes where exactly one planner goes
# through count).

# %%
t0 = time.perf_counter()
suite = scenarios.book_suite("random_static_1000.json")[:cfg["n_eval"]]
line_scores = gc.score_plans(gc.straight_line_plans(suite), suite)


def evaluate_all(planner_sets, scenes, modes=None, hint=None):
    """Per-scene scores (and the CNEP's gate outputs) of every planner of every seed."""
    results = {}
    for name, ps in planner_sets.items():
        results[name] = []
        for p in ps:
            out = gcnep.plan_suite(p, scenes, hint)
            results[name].append({**out, "scores": gcnep.evaluate_plans(out["plans"], scenes,
                                                                        modes)})
    return results


static = evaluate_all(planners, suite)
eval_wall = time.perf_counter() - t0
keys = ["closest_distance", "through_ped", "intimate_count", "personal_count",
        "intimate_duration", "personal_duration", "goal_error"]


def seed_values(results, name, key):
    return [r["scores"][key].mean() for r in results[name]]


def print_table(results, extra=None, title=""):
    names = list(results)
    print(f"{title:20s}" + "".join(f"{n:>18s}" for n in names) + (
        f"{'line':>12s}" if extra is not None else ""))
    for key in keys:
        row = f"{key:20s}"
        for n in names:
            v = seed_values(results, n, key)
            sd = np.std(v, ddof=1) if len(v) > 1 else 0.0
            row += f"{np.mean(v):11.3f} ± {sd:5.3f}"
        if extra is not None:
            row += f"{extra[key].mean():12.3f}"
        print(row)


print(f"scored in {eval_wall:.0f} s; mean per scene, mean ± std over seeds {seeds}")
print_table(static, line_scores, f"static, {len(suite)}")

# %%
alpha = 0.05  # significance level of every check below


def paired_rows(results, a="CNEP", b="CNP"):
    rows = [gcnep.paired_tests(ra["scores"], rb["scores"])
            for ra, rb in zip(results[a], results[b], strict=False)]
    for s, r in zip(seeds, rows, strict=False):
        cd, tp = r["closest_distance"], r["through_ped"]
        extra = ""
        if "nearest_mode_error" in r:
            nm = r["nearest_mode_error"]
            extra = f"; nearest-mode error {nm['effect']:+.3f} m, p = {nm['pvalue']:.1e}"
        print(f"seed {s}: closest distance {a} - {b} {cd['effect']:+.3f} m (Wilcoxon p = "
              f"{cd['pvalue']:.1e}); through a pedestrian {tp['a']:.3f} vs {tp['b']:.3f} "
              f"(discordant {tp['discordant']}, McNemar p = {tp['pvalue']:.1e}){extra}")
    return rows


def pooled_test(results, key, a="CNEP", b="CNP"):
    """Wilcoxon over the scenes on each scene's value averaged over the seeds."""
    xa = np.mean([r["scores"][key] for r in results[a]], axis=0)
    xb = np.mean([r["scores"][key][: len(xa)] for r in results[b][: len(results[a])]], axis=0)
    p = 1.0 if np.all(xa == xb) else float(stats.wilcoxon(xa, xb).pvalue)
    return float(np.mean(xa - xb)), p


static_tests = paired_rows(static)
print("the control: the CNP with the CNEP's sampler (times drawn per batch) against the CNP:")
control_tests = paired_rows(static, a="CNP-shared")
print("the CNEP against that control:")
shared_tests = paired_rows(static, b="CNP-shared")
k4_tests, k4_shared_tests = [], []
if "CNEP-4" in static:
    print("the 4-expert CNEP against the CNP:")
    k4_tests = paired_rows(static, a="CNEP-4")
    print("the 4-expert CNEP against the control CNP-shared:")
    k4_shared_tests = paired_rows(static, a="CNEP-4", b="CNP-shared")
pooled_static = {k: pooled_test(static, k) for k in ("closest_distance", "through_ped")}
for k, (eff, p) in pooled_static.items():
    print(f"pooled over seeds, {k}: CNEP - CNP {eff:+.3f}, Wilcoxon p = {p:.1e}")

# %% [markdown]
# Which side do the plans take, and which expert wins? A planner that had resolved the
# ambiguity would pass the key pedestrian clearly on one side, with a lateral gap near the
# demonstrated clearance; an average passes with a gap near zero. Averaging matters most where
# the key pedestrian stands on the line, so the last table splits the through-a-pedestrian
# rate by the pedestrian's lateral offset.

# %%
cnep0 = static["CNEP"][0]
usage = np.bincount(cnep0["expert"], minlength=cnep0["gate"].shape[1]) / len(suite)
print(f"CNEP (seed {seeds[0]}) expert usage on the static scenes: {np.round(usage, 3)}; "
      f"mean winning gate probability {cnep0['gate'].max(axis=1).mean():.3f}")
wta_side = cnep0["scores"]["side"]
for k in range(cnep0["gate"].shape[1]):
    ek = gcnep.evaluate_plans(cnep0["experts"][:, k], suite)
    won = cnep0["expert"] == k
    print(f"  expert {k}, asked about every scene: passes left {np.mean(ek['side'] > 0):.2f}, "
          f"through a pedestrian {ek['through_ped'].mean():.3f}, closest "
          f"{ek['closest_distance'].mean():.3f} m; where it wins ({won.sum()} scenes) the plan "
          f"passes left {np.mean(wta_side[won] > 0) if won.any() else float('nan'):.2f}")
for name in static:
    sc0 = static[name][0]["scores"]
    print(f"{name:7s} passes left {np.mean(sc0['side'] > 0):.2f}; median |lateral gap| to the "
          f"key pedestrian {np.median(np.abs(sc0['gap'])):.2f} m")
demo_gap = gcnep.passing_side(train_set.paths, train_set.scenes)[1]
print(f"demonstrations: median |lateral gap| {np.median(np.abs(demo_gap)):.2f} m")


def key_offset(scenes):
    """Signed lateral offset [m] of each scene's key pedestrian from the start-goal line."""
    return np.array([global_context(s.start, s.goal, s.ped_pos, k_peds=1,
                                    frame="egocentric")[5] for s in scenes])


# mode averaging bites where the key pedestrian stands on the line: both detours are long
offset = np.abs(key_offset(suite))
bands = ((0.0, 0.3), (0.3, 0.7), (0.7, np.inf))
print("through a pedestrian by |offset| of the key pedestrian from the line (seed "
      f"{seeds[0]}):")
print(f"{'':9s}" + "".join(f"{f'{lo}-{hi} m' if np.isfinite(hi) else f'> {lo} m':>14s}"
                           for lo, hi in bands))
print(f"{'scenes':9s}" + "".join(f"{np.sum((offset >= lo) & (offset < hi)):14d}"
                                 for lo, hi in bands))
for name, tp in [(n, static[n][0]["scores"]["through_ped"]) for n in static] + [
        ("line", line_scores["through_ped"])]:
    print(f"{name:9s}" + "".join(f"{tp[(offset >= lo) & (offset < hi)].mean():14.3f}"
                                 for lo, hi in bands))

fig, ax = plt.subplots(figsize=(8, 3.8))
gap_bins = np.linspace(-2.0, 2.0, 61)
ax.hist(np.clip(demo_gap, -2, 2), bins=gap_bins, histtype="stepfilled", color="0.85",
        density=True, label="demonstrations (training scenes)")
for name in static:
    ax.hist(np.clip(static[name][0]["scores"]["gap"], -2, 2), bins=gap_bins, histtype="step",
            lw=1.5, color={"CNP": "tab:red", "CNEP": "tab:blue", "CNEP-4": "tab:purple",
             "CNP-shared": "tab:brown"}[name],
            density=True, label=name)
ax.axvspan(-gc.THROUGH_PED_DISTANCE, gc.THROUGH_PED_DISTANCE, color="k", alpha=0.08)
ax.set_xlabel("lateral gap to the key pedestrian [m] (+: passes on its left)")
ax.set_ylabel("density")
ax.set_title("where the plans pass the key pedestrian (shaded: bodies overlap)")
ax.legend(fontsize=8)
plt.show()

# %%
fig, axes = plt.subplots(2, 4, figsize=(15, 7.5))
colours = {"CNP": "tab:red", "CNEP": "tab:blue", "CNEP-4": "tab:purple",
             "CNP-shared": "tab:brown"}
show = [i for i in range(len(suite)) if suite[i].num_peds <= 2][:8]
for ax, i in zip(axes.ravel(), show, strict=False):
    sc = suite[i]
    ax.plot(*static["CNP"][0]["plans"][i].T, color=colours["CNP"], lw=2, label="CNP")
    for k in range(cnep0["experts"].shape[1]):
        won = k == cnep0["expert"][i]
        ax.plot(*cnep0["experts"][i, k].T, color="tab:blue", lw=2 if won else 0.8,
                ls="-" if won else "--", label=f"CNEP expert {k}" + (" (wins)" if won else ""))
    if "CNEP-4" in static:
        ax.plot(*static["CNEP-4"][0]["plans"][i].T, color=colours["CNEP-4"], lw=1.5,
                label="CNEP-4 (winner)")
    for p in sc.ped_pos:
        ax.add_patch(plt.Circle(p, 0.18, color="0.3"))
    ax.plot(*sc.start, "ko", ms=5)
    ax.plot(*sc.goal, "k*", ms=10)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(fontsize=6)
fig.suptitle("static test scenes: the CNP's plan and both CNEP experts (solid: the winner); "
             "start: dot, goal: star")
plt.tight_layout()
plt.show()

# %%
fig, ax = plt.subplots(figsize=(8, 4.2))
bins = np.linspace(0, 1.6, 41)
for name, res in static.items():
    ax.hist(np.minimum(res[0]["scores"]["closest_distance"], 1.6), bins=bins,
            histtype="step", lw=1.5, color=colours[name], label=name)
ax.hist(np.minimum(line_scores["closest_distance"], 1.6), bins=bins, histtype="step",
        color="0.6", label="straight line")
ax.axvline(gc.THROUGH_PED_DISTANCE, color="k", ls=":", lw=0.8)
ax.text(gc.THROUGH_PED_DISTANCE, ax.get_ylim()[1] * 0.95, " bodies touch", fontsize=7,
        va="top")
ax.set_xlabel("closest distance to a pedestrian [m] (clipped at 1.6)")
ax.set_ylabel("scenes")
ax.set_title(f"closest distances on the static scenes, seed {seeds[0]}")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## Held-out scenes of the bimodal distribution
#
# On scenes drawn like the training set we know both demonstrated modes, so we can also
# measure the **nearest-mode error**: the mean distance between a plan and the nearer of the
# scene's two demonstrated paths. Following either side scores close to 0; averaging them
# scores about half their separation.

# %%
held = evaluate_all(planners, heldout.scenes, heldout.modes)
held_line = gcnep.evaluate_plans(gc.straight_line_plans(heldout.scenes), heldout.scenes,
                                 heldout.modes)
keys.append("nearest_mode_error")
print(f"mean per scene over {len(heldout)} held-out scenes, mean ± std over seeds")
print_table(held, held_line, "held-out bimodal")
print(f"half the mean separation of the two modes: "
      f"{gcnep.mode_separation(heldout.modes).mean() / 2:.3f} m")
held_tests = paired_rows(held)
pooled_held = {k: pooled_test(held, k) for k in ("closest_distance", "through_ped",
                                                "nearest_mode_error")}
for k, (eff, p) in pooled_held.items():
    print(f"pooled over seeds, {k}: CNEP - CNP {eff:+.3f}, Wilcoxon p = {p:.1e}")
keys.pop()

# %%
fig, ax = plt.subplots(figsize=(7, 4))
names = list(planners)
for j, (label, res) in enumerate((("static 1000", static), ("held-out bimodal", held))):
    vals = [seed_values(res, n, "through_ped") for n in names]
    x = np.arange(len(names)) + 0.4 * j
    ax.bar(x, [np.mean(v) for v in vals], 0.38,
           yerr=[np.std(v, ddof=1) if len(v) > 1 else 0.0 for v in vals], capsize=4,
           color=[colours[n] for n in names], alpha=0.5 + 0.5 * j, label=label)
ax.axhline(line_scores["through_ped"].mean(), color="0.5", ls="--", lw=1,
           label="straight line (static)")
ax.set_xticks(np.arange(len(names)) + 0.2, names)
ax.set_ylabel("share of plans through a pedestrian")
ax.set_title("through-a-pedestrian rate, mean ± std over seeds (light: static, dark: held-out)")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## Telling the planner a side
#
# If the argument above is right, the CNEP should split the modes as soon as its observations
# reveal the side. We give both planners one more observation, a point of a detour on a side
# chosen by a coin flip, next to the key pedestrian, at its normalised time
# (`gcnep.side_hint`; on the held-out scenes the point comes from the demonstrated path of
# that side). Does each planner then pass on the hinted side, does it clear the pedestrian,
# and does the CNEP's gate now pick its expert by side?

# %%
hint_rng = np.random.default_rng(SEED + 7)
hinted = {}
for label, scenes, modes in (("static", suite, None),
                             ("held-out", heldout.scenes, heldout.modes)):
    side = np.where(hint_rng.random(len(scenes)) < 0.5, 1, -1)
    hint = gcnep.side_hint(scenes, side, modes=modes)
    res = evaluate_all(planners, scenes, modes, hint)
    has_ped = np.array([len(s.ped_pos) > 0 for s in scenes])
    hinted[label] = {"res": res, "side": side}
    plain = static if label == "static" else held
    one_ped = np.array([len(s.ped_pos) == 1 for s in scenes])
    for name in res:
        match = [np.mean(r["scores"]["side"][has_ped] == side[has_ped]) for r in res[name]]
        through = seed_values(res, name, "through_ped")
        single = np.mean([r["scores"]["through_ped"][one_ped].mean() for r in res[name]])
        single_plain = np.mean([r["scores"]["through_ped"][one_ped].mean()
                                for r in plain[name]])
        line = (f"{label:8s} {name:7s} with a side hint: passes on the hinted side "
                f"{np.mean(match):.3f}, through a pedestrian {np.mean(through):.3f} (without "
                f"the hint {np.mean(seed_values(plain, name, 'through_ped')):.3f}; in the "
                f"{one_ped.sum()} one-pedestrian scenes {single:.3f}, without {single_plain:.3f})")
        gap = np.median(np.abs(np.concatenate([r["scores"]["gap"] for r in res[name]])))
        line += f"; median |lateral gap| {gap:.2f} m"
        if modes is not None:
            nme = np.mean(seed_values(res, name, "nearest_mode_error"))
            line += f", nearest-mode error {nme:.3f} m"
        print(line)
    e = res["CNEP"][0]["expert"]
    print(f"{label:8s} CNEP gate (seed {seeds[0]}): P(expert 1 | hint left) "
          f"{np.mean(e[side > 0] == 1):.2f}, P(expert 1 | hint right) "
          f"{np.mean(e[side < 0] == 1):.2f}")

# %% [markdown]
# Read the lines above in three steps. How often a plan passes on the hinted side says whether
# the extra observation is obeyed; the CNEP's two conditional probabilities say whether its
# gate now routes by side (far apart: yes). The through-a-pedestrian rate then says whether
# obeying is enough. Two things limit it, and the printed numbers separate them: the hint
# concerns one pedestrian, so scenes with several pedestrians can still fail on another (compare
# the one-pedestrian scenes), and the networks bend less than the demonstrations (compare the
# lateral gaps with the demonstrations' above), so a plan can take the right side and still
# pass too close. A coin-flip side is also often the long way round a pedestrian who stands off
# the line; a planner's own choice without a hint need not be.

# %% [markdown]
# ## Does the routing by side last? Half the training budget
#
# Whether the gate learns to route by side need not be settled once and for all: the same
# network, seed and batches, trained for half as many iterations (the cosine decay then
# shortened to match), can end in a different split. Both planners are retrained at half the
# profile's iterations (in the full profile these are the quick profile's networks, loaded
# from the cache), and for each seed we print how strongly the CNEP's gate routes by a hinted
# side on the held-out scenes (0 for no routing, 1 for perfect routing; see `gate_routing`)
# and both planners' through-a-pedestrian rates on the static scenes, with the paired McNemar
# test. The 4-expert CNEP's routing at the profile's budget is printed as well.

# %%
half_iters = max(cfg["iters"] // 2, 1)
route_side = np.where(np.random.default_rng(SEED + 11).random(len(heldout)) < 0.5, 1, -1)
route_hint = gcnep.side_hint(heldout.scenes, route_side, modes=heldout.modes)


def gate_routing(planner):
    """How purely the gate's choice follows the hinted side on the held-out scenes.

    The purity (each expert's share of the scenes times the share of its majority side, summed
    over the experts) is at least the overall majority share ``m`` of the hinted sides, which a
    side-blind gate reaches, and 1 for a gate that routes by side; we print
    ``(purity - m) / (1 - m)`` (0: no routing, 1: perfect).
    """
    e = gcnep.plan_suite(planner, heldout.scenes, route_hint)["expert"]
    purity = sum(max(np.sum(route_side[e == k] > 0), np.sum(route_side[e == k] < 0))
                 for k in np.unique(e)) / len(e)
    m = max(np.mean(route_side > 0), np.mean(route_side < 0))
    return float((purity - m) / (1 - m))


budget = {}
for iters in (half_iters, cfg["iters"]):
    if iters == cfg["iters"]:
        sets, res = planners, static
    else:
        sets = {m: [gcnep.trained_planner(m, PROFILE, s, n_iters=iters) for s in seeds]
                for m in ("CNP", "CNEP")}
        res = evaluate_all(sets, suite)
    routes = [gate_routing(p) for p in sets["CNEP"]]
    tests = [gcnep.paired_tests(a["scores"], b["scores"])["through_ped"]
             for a, b in zip(res["CNEP"], res["CNP"], strict=False)]
    budget[iters] = {"routing": routes, "tests": tests}
    for s, r, t in zip(seeds, routes, tests, strict=False):
        print(f"{iters:5d} iterations, seed {s}: gate routing by side {r:.2f}; through a "
              f"pedestrian CNEP {t['a']:.3f} vs CNP {t['b']:.3f} (McNemar p = {t['pvalue']:.1e})")
k4_routing = [gate_routing(p) for p in planners.get("CNEP-4", [])]
if k4_routing:
    print(f"{cfg['iters']:5d} iterations, 4-expert CNEP: gate routing by side "
          f"{np.round(k4_routing, 2).tolist()} (seeds {k4_seeds})")
    print("check: the 4-expert CNEP's gate routes by side (> 0.5) in every seed:",
          bool(min(k4_routing) > 0.5))
for iters, b in budget.items():
    print(f"check: at {iters} iterations the gate routes by side (> 0.5) in "
          f"{sum(r > 0.5 for r in b['routing'])} of {len(b['routing'])} seeds, and the CNEP "
          f"goes through pedestrians significantly less often in "
          f"{sum(t['effect'] < 0 and t['pvalue'] < alpha for t in b['tests'])} of "
          f"{len(b['tests'])} (p < {alpha})")

# %% [markdown]
# When the gate does route by side, the winning expert for a side-blind context is one that
# learned one side, and the CNEP's plans commit to a side. The lines above pair each
# training's routing with its through-a-pedestrian rate, so the reader can see whether the
# gains come only with strong routing: in our full run they do not. Two-expert trainings
# whose gate did not route by side still went through pedestrians less often than the CNP in
# some seeds, so part of the gain has another source; the control CNP-shared (same sampler,
# no experts) in the verdict below measures how much of it the sampler alone gives.

# %% [markdown]
# ## Secondary check: trained with the planner's conditioning
#
# Notebook 03b found that a CNP conditioned in training exactly as when it plans (start and
# goal only) avoids pedestrians better on the SFM demonstrations. On the bimodal set the
# argument above says this cannot help either model: every training context is then
# side-blind, so the gate can split the demonstrations only by scene, never by side.

# %%
endpoint_static = evaluate_all(endpoint_planners, suite)
print_table(endpoint_static, line_scores, "start+goal recipe")
endpoint_tests = [gcnep.paired_tests(ra["scores"], rb["scores"]) for ra, rb in
                  zip(endpoint_static["CNEP"], endpoint_static["CNP"], strict=True)]
for s, r in zip(endpoint_seeds, endpoint_tests, strict=True):
    print(f"seed {s}: closest CNEP - CNP {r['closest_distance']['effect']:+.3f} m "
          f"(p = {r['closest_distance']['pvalue']:.1e}); through {r['through_ped']['a']:.3f} "
          f"vs {r['through_ped']['b']:.3f} (McNemar p = {r['through_ped']['pvalue']:.1e})")

# %% [markdown]
# ## Verdict
#
# The checks below are computed from the tables above. A planner "still averages the modes"
# when it goes through a pedestrian at least half as often as the straight line does; the main
# comparison is the CNEP against the CNP under the thesis recipe, paired over the 1000 static
# scenes, in every training seed.

# %%
line_rate = line_scores["through_ped"].mean()
cnp_rate = np.mean(seed_values(static, "CNP", "through_ped"))
cnep_rate = np.mean(seed_values(static, "CNEP", "through_ped"))
p_through = [r["through_ped"]["pvalue"] for r in static_tests]
p_closest = [r["closest_distance"]["pvalue"] for r in static_tests]
def fewer_every_seed(tests):
    """Significantly fewer plans through a pedestrian (McNemar p < alpha) in every seed."""
    return bool(tests) and all(r["through_ped"]["effect"] < 0
                               and r["through_ped"]["pvalue"] < alpha for r in tests)


cnep_fewer = fewer_every_seed(static_tests)
control_fewer = fewer_every_seed(control_tests)
cnep_helped = cnep_fewer and fewer_every_seed(shared_tests)
cnep_farther = all(r["closest_distance"]["effect"] > 0 and r["closest_distance"]["pvalue"] < alpha
                   for r in static_tests)
held_closer = all(r["nearest_mode_error"]["effect"] < 0 and r["nearest_mode_error"]["pvalue"]
                  < alpha for r in held_tests)
ep_rates = {n: np.mean(seed_values(endpoint_static, n, "through_ped")) for n in endpoint_static}
ep_same = all(r["through_ped"]["pvalue"] >= alpha or abs(r["through_ped"]["effect"]) < 0.05
              for r in endpoint_tests)
routing = budget[cfg["iters"]]["routing"]
goal_err = {n: np.mean(seed_values(static, n, "goal_error")) for n in ("CNP", "CNEP")}
print(f"mean distance from the end of a plan to the goal: CNP {goal_err['CNP']:.3f} m, CNEP "
      f"{goal_err['CNEP']:.3f} m")
print(f"through a pedestrian, static scenes: line {line_rate:.3f}, CNP {cnp_rate:.3f}, "
      f"CNEP {cnep_rate:.3f}; start+goal recipe: CNP {ep_rates['CNP']:.3f}, "
      f"CNEP {ep_rates['CNEP']:.3f}")
print("check: the CNP still averages the modes:", bool(cnp_rate >= 0.5 * line_rate))
print(f"check (main): the CNEP goes through pedestrians less often than the CNP, McNemar "
      f"p < {alpha} in every seed: {cnep_fewer}  (p = {[float(f'{p:.2g}') for p in p_through]})")
print(f"check: the control CNP-shared alone goes through pedestrians less often than the CNP "
      f"in every seed (the sampler's share of any gain): {control_fewer}")
print(f"check (main, fair): the CNEP also beats the control CNP-shared in every seed: "
      f"{fewer_every_seed(shared_tests)}; so the experts helped: {cnep_helped}")
print(f"check: the CNEP keeps a larger closest distance, Wilcoxon p < {alpha} in every seed: "
      f"{cnep_farther}  (p = {[float(f'{p:.2g}') for p in p_closest]})")
print(f"check: on held-out bimodal scenes the CNEP's plans are nearer a demonstrated mode, "
      f"Wilcoxon p < {alpha} in every seed: {held_closer}")
print("check: the CNEP still averages the modes too:", bool(cnep_rate >= 0.5 * line_rate))
k4_fewer = False
if k4_tests:
    k4_rate = np.mean(seed_values(static, "CNEP-4", "through_ped"))
    k4_fewer = fewer_every_seed(k4_tests)
    p_k4 = [float(f"{r['through_ped']['pvalue']:.2g}") for r in k4_tests]
    print(f"check: the 4-expert CNEP goes through pedestrians less often than the CNP, McNemar "
          f"p < {alpha} in every seed: {k4_fewer}  (p = {p_k4}; rate {k4_rate:.3f})")
    print("check: the 4-expert CNEP still averages the modes:", bool(k4_rate >= 0.5 * line_rate))
k4_helped = k4_fewer and fewer_every_seed(k4_shared_tests)
if k4_tests:
    print(f"check: the 4-expert CNEP also beats the control CNP-shared in every seed: "
          f"{fewer_every_seed(k4_shared_tests)}; so the four experts helped: {k4_helped}")
print(f"check: the CNEP at least halves the CNP's through rate: {bool(cnep_rate < 0.5 * cnp_rate)}")
print(f"check: the two-expert CNEP's gate routes by side (> 0.5) in every seed: "
      f"{bool(min(routing) > 0.5)}  (routing {np.round(routing, 2).tolist()})")
print("check: trained on start and goal only, the CNEP is no better than the CNP (through "
      f"rates not significantly different, or within 0.05): {ep_same}")
if PROFILE != "smoke":
    # what held in every recorded quick run (results/robustness.json): the CNP averages the
    # modes, and so, at this budget, does the two-expert CNEP (its gains over the CNP come and
    # go with the seed: SEED = 0 / 1 / 2 gave McNemar p = 0.0003 / 0.48 / 0.76 on the through
    # rate and Wilcoxon p = 1e-16 / 0.003 / 0.07 on the closest distance)
    assert cnp_rate >= 0.5 * line_rate and cnep_rate >= 0.5 * line_rate, (cnp_rate, cnep_rate,
                                                                           line_rate)
if PROFILE == "full":
    # the verdict of record: the four-expert CNEP helped (every seed, against both the CNP and
    # the control with its own sampler)
    assert k4_helped, "the four-expert CNEP no longer helps in every seed"

# %% [markdown]
# How to read the checks. The main check asks for a significant reduction of the plans through
# a pedestrian in *every* seed, the usual bar for "the idea helped". If it fails while the
# pooled test above is significant, the CNEP helps a little on average but not reliably. The
# experts count as having helped only if the CNEP also beats the control CNP-shared, which
# trains with the CNEP's sampler, in every seed. If a planner "still averages the modes",
# whatever gain there is leaves most of the averaging in place. The half-budget section pairs
# the gains with the gate's routing by side; the offset table shows where they come from
# (scenes whose key pedestrian stands off the line). The start-and-goal recipe isolates the
# second force of the argument: with every training context side-blind the gate has nothing
# to route by, and the CNEP plans like the CNP.
#
# Under `quick` (one seed, fewer iterations) the two-expert CNEP's gains depend on the seed:
# with `SEED = 0` it went through pedestrians significantly less often than the CNP, with 1 and
# 2 it did not, and its larger closest distance was significant for seeds 0 and 1 only. What
# every seed showed is the averaging itself, in both planners; the notebook asserts that.
#
# In the full profile the main check, for the two-expert CNEP, did not hold: against the
# thesis-recipe CNP it went through pedestrians significantly less often in two of three
# seeds, though against the control with its own sampler it did in all three; as a drop-in
# replacement it does not reliably reduce mode averaging, and its gate did not route by side.
# The four-expert CNEP did better: its gate routed by side in every seed, and it went through
# pedestrians significantly less often than both the CNP and the control in every seed. Its
# check "still averages the modes" says how much of the problem that solves; in our full run,
# far from all of it. With the side hint, the CNP
# followed the hinted side more faithfully than either CNEP (compare the hint lines), so the
# experts do not help there.
#
# Ways to make the global planner commit to a mode, left as exercises: train with a true
# mixture likelihood ($-\log \sum_k g_k \mathcal N_k$, a mixture density network), so that the
# experts can split without the gate knowing the side; or let a higher layer (or the robot)
# choose a side and pass it in as an observation, as the hint does.

# %% [markdown]
# ## Results file

# %%
total_wall = time.perf_counter() - notebook_start
print(f"notebook wall time {total_wall:.0f} s (training {train_wall:.0f} s)")
if PROFILE == "full":
    from pathlib import Path

    from lfdbook.results import ExperimentResult, ResultRow

    rows = []
    metric_keys = keys + ["nearest_mode_error"]
    for dataset, res in (("random_static_1000", static), ("bimodal_heldout", held)):
        for name in res:
            for key in metric_keys:
                if key not in res[name][0]["scores"]:
                    continue
                metric = "through_ped_rate" if key == "through_ped" else key
                rows.append(ResultRow.over_seeds(name, dataset, metric,
                                                 seed_values(res, name, key)))
            rows.append(ResultRow.over_seeds(name, dataset, "passes_left_rate",
                                             [np.mean(r["scores"]["side"] > 0)
                                              for r in res[name]]))
    for label, res in (("static", hinted["static"]), ("held-out", hinted["held-out"])):
        dataset = "random_static_1000" if label == "static" else "bimodal_heldout"
        for name in res["res"]:
            rows.append(ResultRow.over_seeds(f"{name}+side-hint", dataset, "through_ped_rate",
                                             seed_values(res["res"], name, "through_ped")))
    for name in endpoint_static:
        for key in ("closest_distance", "through_ped"):
            metric = "through_ped_rate" if key == "through_ped" else key
            rows.append(ResultRow.over_seeds(f"{name}-endpoints", "random_static_1000", metric,
                                             seed_values(endpoint_static, name, key)))
    for iters, b in budget.items():
        rows.append(ResultRow.over_seeds(f"CNEP-{iters}-iterations", "bimodal_heldout",
                                         "gate_side_routing", b["routing"]))
        for method, field in (("CNEP", "a"), ("CNP", "b")):
            rows.append(ResultRow.over_seeds(f"{method}-{iters}-iterations", "random_static_1000",
                                             "through_ped_rate", [t[field] for t in b["tests"]]))
        rows.append(ResultRow.over_seeds(f"CNEP-vs-CNP-{iters}-iterations", "random_static_1000",
                                         "through_ped_p", [t["pvalue"] for t in b["tests"]]))
    for key in ("through_ped", "closest_distance"):  # one deterministic plan per test
        rows.append(ResultRow.single("straight-line", "random_static_1000",
                                     "through_ped_rate" if key == "through_ped" else key,
                                     line_scores[key].mean(), statistic="mean",
                                     n=int(np.size(line_scores[key]))))
    for dataset, tests in (("random_static_1000", static_tests), ("bimodal_heldout",
                                                                 held_tests)):
        for metric in tests[0]:
            rows.append(ResultRow.over_seeds("CNEP-vs-CNP", dataset, f"{metric}_diff",
                                             [t[metric]["effect"] for t in tests]))
            rows.append(ResultRow.over_seeds("CNEP-vs-CNP", dataset, f"{metric}_p",
                                             [t[metric]["pvalue"] for t in tests]))
    for metric in ("closest_distance", "through_ped"):
        for field in ("effect", "pvalue"):
            if k4_tests:
                rows.append(ResultRow.over_seeds(
                    "CNEP-4-vs-CNP", "random_static_1000",
                    f"{metric}_{'diff' if field == 'effect' else 'p'}",
                    [t[metric][field] for t in k4_tests]))
    for dataset, pooled in (("random_static_1000", pooled_static), ("bimodal_heldout",
                                                                   pooled_held)):
        for metric, (_, p) in pooled.items():
            rows.append(ResultRow.single("CNEP-vs-CNP", dataset, f"{metric}_pooled_p", p,
                                         statistic="p_value", n=len(seeds)))
    # the study's main test (McNemar on the through-pedestrian plans, every seed, p < 0.05)
    rows.append(ResultRow.single("CNEP", "random_static_1000", "helped", cnep_helped,
                                 statistic="claim", n=len(seeds)))
    for name, tests in (("CNP-shared-vs-CNP", control_tests), ("CNEP-vs-CNP-shared", shared_tests),
                        ("CNEP-4-vs-CNP-shared", k4_shared_tests)):
        if tests:
            rows.append(ResultRow.over_seeds(name, "random_static_1000", "through_ped_diff",
                                             [t["through_ped"]["effect"] for t in tests]))
            rows.append(ResultRow.over_seeds(name, "random_static_1000", "through_ped_p",
                                             [t["through_ped"]["pvalue"] for t in tests]))
    if k4_tests:  # the same test for the 4-expert CNEP
        rows.append(ResultRow.single("CNEP-4", "random_static_1000", "helped", k4_helped,
                                     statistic="claim", n=len(k4_tests)))
        rows.append(ResultRow.over_seeds("CNEP-4", "bimodal_heldout", "gate_side_routing",
                                         k4_routing))
    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    path = ExperimentResult("beyond_global_cnep", PROFILE, seeds, rows, total_wall,
                            "make reproduce (notebooks/06b_global_cnep.py)").save(out)
    print(f"wrote {path}")

# %% [markdown]
# ## Summary
#
# * A scripted demonstrator that passes pedestrians on a coin-flip side makes the global
#   planner's task genuinely bimodal: the same scene has two equally good answers, and the
#   CNP of Chapter 3, conditioned on the start and the goal, answers with their average, which
#   runs through the pedestrian about as often as a straight line.
# * A CNEP with the same encoder, experts of the decoder's shape and the same thesis recipe
#   does best when its gate splits the demonstrations by side; then its winning expert keeps
#   to one side even when shown only the start and the goal. With two experts the gate did not
#   find that split in the full profile, and the gain, mostly on scenes whose pedestrian stands
#   off the line, was small and not significant in every seed against the thesis-recipe CNP:
#   the idea did not reliably help.
#   With four experts the gate routed by side in every seed and the gain was significant in
#   every seed, but most plans through a pedestrian remained (the verdict's checks).
# * The limit is in the loss: the gate is a function of the observations, and the start and
#   the goal carry nothing about the side, so a side-blind context pulls the chosen expert
#   towards the average. Trained on start-and-goal contexts alone, the CNEP has nothing to
#   route by and plans like the CNP.
# * Telling a planner the side with one more observation makes it pass on that side most of
#   the time. In our full run that helped the CNP far more than the CNEP, most of all in the
#   scenes with a single pedestrian (the hint lines); with several pedestrians one hint is not
#   enough. Choosing the side, and saying it to the network, is the real planning problem.
#
# ## Exercises
#
# 1. **research** Replace the CNEP's reconstruction loss by the mixture likelihood
#    $-\log \sum_k g_k \mathcal N_k$ (with the gate still on $r$). Do the two experts now take
#    opposite sides on the same scene, and does the best of them avoid the pedestrians?
# 2. **explore** Make the side depend on the scene: left with probability
#    $\sigma(y_{\text{ped}} / 0.3)$ instead of 1/2 (`p_left` is a constant here; write the
#    scene-dependent version). How fast does the CNP's through rate fall as the side becomes
#    predictable?
# 3. **research** Sample plans: draw several observation sets from a CNP's own predictive band and
#    plan again from each. Are the resulting plans more diverse than the experts of the CNEP?
# 4. **check** Use the side hint as a policy: always pass on the side away from the pedestrian's
#    offset. How do the closest distances compare with the demonstrations'?
# 5. **check** Train the CNEP with `shared_times=False`. Does its gate still route by the hinted
#    side?
# 6. **explore** Give the CNP the CNEP's parameter count (a wider query network) and repeat the main
#    comparison.
