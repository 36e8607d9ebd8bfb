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
# # The Data-Driven Global Controller
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * turn navigation demonstrations into a training set whose task parameter $\gamma$ holds the
#   start, the goal and the pedestrians;
# * train a global CNP and a feed-forward network on it and draw a plan with its band;
# * score plans on 1000 static scenes with the social metrics and test the differences (Welch's
#   t-test);
# * test a proposed explanation of a result (mode averaging) with a targeted check.
#
# **Prerequisites**: [02](02_cnp_from_scratch.ipynb) (the CNP), [03a](03a_nav_world.ipynb) (the
# world, the metrics, the demonstrations), [00s](00s_statistics.ipynb) (Welch's t-test).
#
# **Time**: `quick` about 9 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# The navigation system of thesis Chapter 3 plans in two layers. The upper one, the
# **Data-Driven Global Controller** (Section 3.2.1), is a CNP over time: it reads the scene,
# that is the robot's start, its goal and where the pedestrians stand, and returns a Gaussian
# over the robot's position at any normalised time $t \in [0, 1]$. Querying it on a grid of
# times gives a whole path with a band of uncertainty around it (thesis Figure 3.4), from which
# the local controller of the next notebook takes its via-points.
#
# Section 3.3.1 compares this CNP with a plain feed-forward network (FFNN) that maps
# $(t, C)$ to a position, on 1000 random scenes with standing pedestrians. Its Figure 3.9 reports
# that the CNP's paths keep a larger closest distance to the pedestrians and intrude less often
# and less long on their intimate and personal zones, significantly at the 0.95 level. The
# thesis explains the gap by the FFNN averaging demonstrations that pass a pedestrian on
# different sides.
#
# This notebook
#
# 1. builds the training set from the simulated SFM demonstrations of notebook 03a;
# 2. trains the CNP of Table B.2, the FFNN of Table B.4, and, as a fairness check, the same FFNN
#    with the CNP's optimiser;
# 3. draws a single plan with its band (Figure 3.4) and a grid of scenes (Figure 3.7);
# 4. scores all plans on the book's 1000 static scenes (Figure 3.9), with significance tests;
# 5. asks why the result comes out as it does.
#
# Everything learned here lives in `lfdbook.nav.global_controller`; the pipeline notebook
# reuses the trained planners through `trained_global_planner(kind, profile, seed)`.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np

import lfdbook
from lfdbook.nav import demonstrations, frames, metrics, scenarios
from lfdbook.nav import global_controller as gc
from lfdbook.nav.learning import sfm_demonstrations
from lfdbook.profiles import by_profile, get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
rng = seed_everything(SEED)
cfg = gc.GLOBAL_PROFILES[PROFILE]
seeds = [SEED + s for s in cfg["seeds"]]
n_eval = by_profile(PROFILE, smoke=60, quick=1000, full=1000)
n_reference = by_profile(PROFILE, smoke=20, quick=300, full=1000)
frame_ablation = PROFILE == "full"
print(f"profile {PROFILE}: {cfg['n_demos']} demonstrations, {cfg['iters']} training iterations "
      f"per network, training seeds {seeds}, {n_eval} test scenes")
notebook_start = time.perf_counter()

# %% [markdown]
# ## The training set
#
# Each demonstration of notebook 03a (the SFM controller driving the robot among one to five
# pedestrians, half of them walking; thesis Appendix A.2) becomes one training trajectory:
#
# * **Y**: the robot's path resampled onto 100 evenly spaced normalised times (the timing of a
#   demonstration is lost, as the thesis' Section 3.4 notes);
# * **the configuration** $C$, the task parameter $\gamma$: the start, the goal and five
#   pedestrian slots $(x, y, \text{mask})$ taken at the first sample; the five pedestrians
#   nearest to the straight start-goal segment fill them, empty slots are zero with mask 0
#   (`demonstrations.global_context`). As in the thesis, positions only: a walking pedestrian
#   enters with the place where it started.
#
# **Which frame?** `global_dataset` can express everything from the start with the world's
# axes (`"start"`) or in the task's own frame, $+x$ towards the goal (`"egocentric"`). The book's
# world has no walls and the SFM treats every direction alike, so the demonstrator's path
# depends only on where the goal and the pedestrians are *relative to the start and the
# heading*. In the egocentric frame every goal lies on the $+x$ axis and a pedestrian in the
# way always sits near that axis: the 1500 demonstrations then cover one family of situations
# densely, instead of spreading the same situations over all rotations. We use the egocentric
# frame; the ablation at the end (full profile) trains the CNP in the start frame as well.

# %%
t0 = time.perf_counter()
episodes = sfm_demonstrations(cfg["n_demos"], cfg["demo_seed"])
demos = gc.global_training_set(cfg["n_demos"], demo_seed=cfg["demo_seed"])
demos_start = gc.global_training_set(cfg["n_demos"], demo_seed=cfg["demo_seed"], frame="start")
layout = demonstrations.global_context_layout(gc.K_PEDS)
print(f"{episodes} ({time.perf_counter() - t0:.1f} s, cached under build/cache/nav)")
print(f"Y {demos.Y.shape}, context {demos.context.shape}: "
      f"{ {k: (s.start, s.stop) for k, s in layout.items()} }")

fig, axes = plt.subplots(1, 2, figsize=(11, 4.6))
show = np.arange(min(60, demos.n_demos))
for ax, d, title in ((axes[0], demos_start, "start frame (world axes)"),
                     (axes[1], demos, "egocentric frame (+x towards the goal)")):
    for i in show:
        ax.plot(d.Y[i, :, 0], d.Y[i, :, 1], lw=0.8, alpha=0.7)
        ped = d.context[i, layout["peds"]].reshape(gc.K_PEDS, 3)
        ped = ped[ped[:, 2] > 0]
        ax.plot(ped[:, 0], ped[:, 1], "k.", ms=3)
    ax.set_aspect("equal")
    ax.set_title(f"{len(show)} demonstrations, {title}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## The two networks
#
# | | CNP (Table B.2) | FFNN (Table B.4) | FFNN-Adam (ours) |
# |---|---|---|---|
# | input | observations $(t, C, y)$, query $(t_q, C)$ | $(t, C)$ | $(t, C)$ |
# | hidden layers | encoder 256-256-256, query 256-256-256 | 256-512-1024 | 256-512-1024 |
# | output | mean and std of $(x, y)$ | $(x, y)$ | $(x, y)$ |
# | loss | Gaussian NLL (Eq. 3.1) | MSE | MSE |
# | optimiser | Adam, 1e-3 with cosine decay | SGD, 1e-3 | Adam, 1e-3 with cosine decay |
#
# Each iteration shows every network 32 demonstrations. The CNP draws 1 to 10 observations and
# 1 to 10 targets from each ($n_{max} = 10$; 5.5 targets on average), the FFNNs 5 targets, so
# the FFNNs see no more data per iteration than the CNP (the thesis does not say how its FFNN
# was batched).
#
# **Departure:** Table B.2 trains the CNP with Adam at 1e-4; in our trials that was far too slow
# for this book's budget (after 2000 iterations the plans still ended about a metre from the
# goal), so the CNP trains at 1e-3 and decays along a half cosine. The FFNN keeps the thesis'
# plain SGD at 1e-3. Since that difference alone could decide the comparison, a third network,
# **FFNN-Adam**, is the same FFNN trained with the CNP's recipe. No iteration counts are given in
# the thesis; ours are the profile's (printed above), the same for all three networks.
#
# **Querying the CNP.** Before a path is planned the robot knows two of its points: the start
# at $t = 0$ and the goal at $t = 1$. The CNP is conditioned on these two observations (each
# with the scene's $C$) and queried at 100 times. They are also the two ends of every training
# path, so the model has seen such observations (a demonstration stops within the world's
# 0.3 m goal radius, so its last sample is near, not at, the goal).
#
# `trained_global_planner` trains once per profile and seed and keeps the checkpoint in
# `build/cache/nav`, so the pipeline notebook reuses these very networks.

# %%
t0 = time.perf_counter()
trained = {name: [gc.trained_global_planner(kind, PROFILE, s) for s in seeds]
           for kind, name in gc.KIND_NAMES.items()}
train_wall = time.perf_counter() - t0
cnp, ffnn, ffnn_adam = (trained[k][0] for k in ("CNP", "FFNN", "FFNN-Adam"))
print(f"trained (or loaded) {sum(map(len, trained.values()))} networks in {train_wall:.0f} s")
for name, ps in trained.items():
    n_par = sum(p.numel() for p in ps[0].model.parameters())
    print(f"  {name:10s} {n_par:9,d} parameters, seeds {seeds[:len(ps)]}")

# %% [markdown]
# ## One plan (Figure 3.4)
#
# The CNP's mean path and a band of $\pm 2\sigma$ of each coordinate, next to the path the SFM
# demonstrator drives in the same scene. The band is narrow along most of the path and widens
# where the demonstrations disagree, around the pedestrians.

# %%
suite = scenarios.book_suite("random_static_1000.json")[:n_eval]
sc = suite[3]
plan = cnp.plan(sc.start, sc.goal, sc.ped_pos)
sfm_path = gc.demonstrator_plans([sc])[0]
fig, ax = plt.subplots(figsize=(6.5, 6))
ax.fill_between(plan.mean[:, 0], plan.mean[:, 1] - 2 * plan.std[:, 1],
                plan.mean[:, 1] + 2 * plan.std[:, 1], color="tab:red", alpha=0.15,
                label="CNP mean ± 2σ (y)")
for k in range(0, gc.N_STEPS, 3):
    ax.add_patch(plt.Circle(plan.mean[k], 2 * np.hypot(*plan.std[k]) / np.sqrt(2),
                            color="tab:red", alpha=0.04))
ax.plot(*plan.mean.T, color="tab:red", lw=2, label="CNP mean")
ax.plot(*ffnn.plan(sc.start, sc.goal, sc.ped_pos).mean.T, color="tab:blue", lw=1.5,
        label="FFNN")
ax.plot(*sfm_path.T, "k--", lw=1, label="SFM demonstrator")
for p in sc.ped_pos:
    ax.add_patch(plt.Circle(p, 0.18, color="0.4"))
    ax.add_patch(plt.Circle(p, metrics.THESIS_ZONES[1], fill=False, ls=":", color="0.5"))
ax.plot(*sc.start, "go", ms=8, label="start")
ax.plot(*sc.goal, "g*", ms=14, label="goal")
ax.set_aspect("equal")
ax.set_title("one scene: grey discs are pedestrians (dotted: 1 m personal zone)")
ax.legend(loc="best", fontsize=8)
plt.show()
print(f"largest CNP std along this plan: {plan.std.max():.2f} m; end of the mean "
      f"{np.linalg.norm(plan.mean[-1] - sc.goal):.2f} m from the goal")

# %% [markdown]
# ## A grid of scenes (Figure 3.7)
#
# Twelve test scenes, with the CNP, the FFNN, the FFNN-Adam and the demonstrator.

# %%
grid = suite[:12]
starts = np.stack([s.start for s in grid])
goals = np.stack([s.goal for s in grid])
peds = [s.ped_pos for s in grid]
grid_plans = {name: trained[name][0].plan_batch(starts, goals, peds)[0]
              for name in ("CNP", "FFNN", "FFNN-Adam")}
grid_plans["SFM"] = gc.demonstrator_plans(grid)
colours = {"CNP": "tab:red", "FFNN": "tab:blue", "FFNN-Adam": "tab:purple", "SFM": "k"}
fig, axes = plt.subplots(3, 4, figsize=(13, 10))
for i, ax in enumerate(axes.ravel()):
    for name, paths in grid_plans.items():
        ax.plot(*paths[i].T, color=colours[name], lw=1.2, ls="--" if name == "SFM" else "-",
                label=name)
    for p in grid[i].ped_pos:
        ax.add_patch(plt.Circle(p, 0.18, color="0.3"))
    ax.plot(*grid[i].start, "go", ms=5)
    ax.plot(*grid[i].goal, "g*", ms=9)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
axes[0, 0].legend(fontsize=7, loc="best")
fig.suptitle("test scenes: pedestrians (grey), start (circle), goal (star)")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Figure 3.9: closest distances and zone intrusions on the static scenes
#
# The test set is `book_suite("random_static_1000.json")`: 1000 tasks drawn like the
# demonstrations (start and goal at least 6 m apart in a 12 m arena), with one to five
# **standing** pedestrians near the straight line.
#
# **Putting a clock on a plan.** A plan is a path in normalised time, but zone-intrusion
# *durations* need seconds. We drive every plan along its mean at the robot's nominal speed,
# 0.6 m/s (the SFM controller's desired speed, `scenarios.NOMINAL_ROBOT_SPEED`), and sample it
# every 0.1 s (the world's step), that is every 6 cm of arc length (`gc.timed_path`). On those
# samples `lfdbook.nav.metrics` gives the closest centre-to-centre distance, the entries into
# the intimate (0.5 m) and personal (1.0 m) zones of the thesis' Figure 3.8 (and Hall's 0.45 /
# 1.2 m), and the time spent inside. A plan whose mean passes closer than 0.43 m to a
# pedestrian's centre (the two bodies' radii summed) goes *through* that pedestrian.
#
# Two references are scored the same way: the **straight line** from start to goal (ignores
# everybody) and the **SFM demonstrator**'s driven path (what the networks try to imitate; on
# the first `n_reference` scenes, since it has to be simulated).
#
# Tests (thesis: "t-test and z-test at 0.95"): [Welch's
# t-test](00s_statistics.ipynb#welchs-t-test) on the per-scene closest distances, intrusion
# counts and durations (effect: Hedges' $g$, CNP minus FFNN), and the two-proportion z-test on
# the share of scenes with at least one intimate / personal intrusion and with a plan through a
# pedestrian (effect: difference of the shares).

# %%
t0 = time.perf_counter()
line = gc.straight_line_plans(suite)
reference = gc.demonstrator_plans(suite[:n_reference])
ref_scores = gc.score_plans(reference, suite[:n_reference])
per_seed, per_seed_adam = [], []
for k in range(len(seeds)):
    methods = {name: trained[name][k] for name in ("CNP", "FFNN", "FFNN-Adam")}
    per_seed.append(gc.figure_3_9({**methods, "line": line}, suite))
    plans_k = per_seed[-1]["plans"]
    per_seed_adam.append(gc.figure_3_9({"CNP": plans_k["CNP"], "FFNN-Adam": plans_k["FFNN-Adam"]},
                                       suite, compare=("CNP", "FFNN-Adam")))
fig39 = per_seed[0]
eval_wall = time.perf_counter() - t0
print(f"scored {len(seeds)} seed(s) on {len(suite)} scenes and the demonstrator on "
      f"{n_reference} in {eval_wall:.0f} s")
print(f"the demonstrator ends within 0.5 m of the goal in "
      f"{np.mean(ref_scores['goal_error'] < 0.5):.0%} of its {n_reference} scenes (the rest are "
      f"collisions or time-outs, whose paths stop early)")

keys = ["closest_distance", "intimate_count", "personal_count", "intimate_duration",
        "personal_duration", "through_ped", "hall_intimate_count", "hall_personal_count",
        "goal_error"]
scores = dict(fig39["per_scene"])
scores[f"SFM (first {n_reference})"] = ref_scores
head = f"mean per scene (seed {seeds[0]})"
print(f"{head:26s}" + "".join(f"{m:>18s}" for m in scores))
for key in keys:
    print(f"{key:26s}" + "".join(f"{v[key].mean():18.3f}" for v in scores.values()))

# %%
names = ["CNP", "FFNN", "FFNN-Adam", "line"]
cols = {"CNP": "tab:red", "FFNN": "tab:blue", "FFNN-Adam": "tab:purple", "line": "0.6"}
ps = fig39["per_scene"]
fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
bins = np.linspace(0, 2.0, 41)
for name in names:
    axes[0].hist(np.minimum(ps[name]["closest_distance"], 2.0), bins=bins, histtype="step",
                 lw=1.5, color=cols[name], label=name)
axes[0].hist(np.minimum(ref_scores["closest_distance"], 2.0), bins=bins, histtype="step",
             ls="--", color="k", label=f"SFM ({n_reference} scenes)")
for r, lab in ((gc.THROUGH_PED_DISTANCE, "bodies touch"), (metrics.THESIS_ZONES[0],
                                                           "intimate"),
               (metrics.THESIS_ZONES[1], "personal")):
    axes[0].axvline(r, color="0.7", lw=0.8, ls=":")
    axes[0].text(r, axes[0].get_ylim()[1] * 0.95, lab, rotation=90, fontsize=7, va="top")
axes[0].set_xlabel("closest distance to a pedestrian [m] (clipped at 2)")
axes[0].set_ylabel("scenes")
axes[0].set_title("(a) closest distances")
axes[0].legend(fontsize=7)
x = np.arange(2)
w = 0.8 / len(names)
for j, name in enumerate(names):
    axes[1].bar(x + j * w, [ps[name]["intimate_count"].sum(), ps[name]["personal_count"].sum()],
                w, color=cols[name], label=name)
    axes[2].bar(x + j * w, [ps[name]["intimate_duration"].mean(),
                            ps[name]["personal_duration"].mean()], w, color=cols[name],
                label=name)
for ax, title, ylab in ((axes[1], "(b) intrusion counts", f"entries over {len(suite)} scenes"),
                        (axes[2], "(c) intrusion durations", "seconds per scene")):
    ax.set_xticks(x + 0.4 - w / 2, ["intimate (0.5 m)", "personal (1.0 m)"])
    ax.set_title(title)
    ax.set_ylabel(ylab)
    ax.legend(fontsize=7)
plt.tight_layout()
plt.show()

print(f"CNP against FFNN (seed {seeds[0]}), {fig39['n']} scenes")
print(f"{'metric':18s} {'test':17s} {'CNP':>8s} {'FFNN':>8s} {'effect':>8s} {'p':>10s}")
for r in fig39["tests"]:
    print(f"{r['metric']:18s} {r['test']:17s} {r['a']:8.3f} {r['b']:8.3f} {r['effect']:8.3f} "
          f"{r['pvalue']:10.2e}")
print("thesis claim (CNP larger closest distance, fewer intimate and personal intrusions, "
      f"p < 0.05): {fig39['claim']['holds']}  {fig39['claim']['parts']}")
adam_vs = per_seed_adam[0]
print("CNP against FFNN-Adam:", {r["metric"]: (round(r["effect"], 3), f"{r['pvalue']:.1e}")
                                 for r in adam_vs["tests"]})

# %% [markdown]
# ### Across training seeds

# %%
claims = [r["claim"]["holds"] for r in per_seed]
seed_table = {}
for name in ("CNP", "FFNN", "FFNN-Adam"):
    for key in ("closest_distance", "intimate_count", "personal_count", "intimate_duration",
                "personal_duration", "through_ped", "goal_error"):
        vals = [r["per_scene"][name][key].mean() for r in per_seed]
        seed_table[name, key] = vals
for key in ("closest_distance", "intimate_count", "personal_count", "through_ped"):
    print(f"{key:18s}" + "".join(
        f"  {name} {np.mean(seed_table[name, key]):.3f} ± "
        f"{np.std(seed_table[name, key], ddof=1 if len(seeds) > 1 else 0):.3f}"
        for name in ("CNP", "FFNN", "FFNN-Adam")))
print(f"thesis claim holds in {sum(claims)} of {len(claims)} seed(s)")

# %% [markdown]
# ## Comparing with the thesis
#
# The verdict below is computed from the tables above; read it with three questions.
#
# * **Do the networks avoid pedestrians at all?** Both learned planners keep more distance than
#   the straight line, but far less than the demonstrator they learned from, which hardly ever
#   enters a personal zone on these scenes. A learned plan is a regression of the demonstrated
#   paths on the scene, and it keeps only part of the evasive manoeuvre.
# * **CNP against the thesis' FFNN (SGD).** This is the comparison of Figure 3.9. Note the
#   FFNN's `goal_error`: with plain SGD at 1e-3 the FFNN is far from converged, and its plans
#   end well short of the goal.
# * **The optimiser check.** The same FFNN trained with the CNP's Adam recipe. If the thesis'
#   gap came from the CNP's latent representation, this FFNN should still lose to the CNP.

# %%
g_sgd = {r["metric"]: r for r in fig39["tests"]}["closest_distance"]
g_adam = {r["metric"]: r for r in adam_vs["tests"]}["closest_distance"]
print(f"closest distance, CNP minus FFNN (SGD):  {g_sgd['a'] - g_sgd['b']:+.3f} m, "
      f"g = {g_sgd['effect']:+.2f}, p = {g_sgd['pvalue']:.1e}")
print(f"closest distance, CNP minus FFNN-Adam:   {g_adam['a'] - g_adam['b']:+.3f} m, "
      f"g = {g_adam['effect']:+.2f}, p = {g_adam['pvalue']:.1e}")
print(f"the thesis' claim against the SGD FFNN holds in {sum(claims)} of {len(claims)} seed(s); "
      f"against the Adam FFNN: {adam_vs['claim']['holds']}")
print("the optimiser changes the FFNN's closest distance by "
      f"{g_adam['b'] - g_sgd['b']:+.3f} m, the model family (CNP vs SGD FFNN) by "
      f"{g_sgd['a'] - g_sgd['b']:+.3f} m")

# %% [markdown]
# In our runs the thesis' direction does show against the SGD-trained FFNN, but the gap is
# small (an effect size of at most about a tenth of a standard deviation, at the edge of
# significance with 1000 scenes, so it can come out either way for a given training seed).
# Give the FFNN the CNP's optimiser and the picture turns round: the Adam FFNN keeps a much
# larger closest distance and intrudes far less than the CNP, with tiny p-values. What the
# thesis' Figure 3.9 measured is, in this reproduction, mostly the difference between a
# network trained with Adam and one trained with plain SGD, and the CNP is not the better
# path generator when both are trained alike. What the CNP does keep over the FFNN is that its
# plans start and end where they should (it is conditioned on both ends) and that it comes
# with a band of uncertainty.
#
# Caveats: our world, our demonstrator and our budget are not the thesis'; the thesis gives
# no iteration counts, and its FFNN may have been trained far longer than ours. The checks
# below look for reasons inside our own setting.

# %% [markdown]
# ## Why? Four checks
#
# ### 1. Mode averaging
#
# The SFM picks a side: a pedestrian a few centimetres left of the line sends the
# demonstrator round its right, one a few centimetres to the right round its left, so the
# demonstrated path is a discontinuous function of the pedestrian's lateral offset. A network
# conditioned only on the scene can return only an average of the paths it saw for similar
# scenes, and near offset 0 that average runs through the pedestrian. The thesis makes this
# argument against the FFNN; it applies to the CNP just as much when the CNP is conditioned on
# the start and the goal alone, because its latent representation is then a deterministic
# function of the same scene. If mode averaging were the main failure, the plans through a
# pedestrian would concentrate at small offsets. The scatter and the rates below say whether
# they do.

# %%
def nearest_offset(scenes):
    """Signed lateral offset [m] of the pedestrian nearest to each start-goal segment."""
    out = []
    for s in scenes:
        ctx = demonstrations.global_context(s.start, s.goal, s.ped_pos, frame="egocentric")
        out.append(ctx[layout["peds"]][1])  # y of the first slot (nearest to the segment)
    return np.array(out)


offset = nearest_offset(suite)
fig, ax = plt.subplots(figsize=(9, 4.5))
for name in ("CNP", "FFNN-Adam"):
    ax.plot(offset, ps[name]["closest_distance"], ".", ms=3, color=cols[name], alpha=0.6,
            label=name)
ax.plot(offset[:n_reference], ref_scores["closest_distance"], "k.", ms=3, label="SFM")
ax.axhline(gc.THROUGH_PED_DISTANCE, color="0.5", ls=":", lw=0.8)
ax.set_xlabel("lateral offset of the pedestrian nearest to the line [m]")
ax.set_ylabel("closest distance [m]")
ax.set_xlim(-1.5, 1.5)
ax.legend(fontsize=8)
ax.set_title("plans fail where the demonstrator's side flips (offset near 0)")
plt.show()
central = np.abs(offset) < 0.15
for name in ("CNP", "FFNN", "FFNN-Adam"):
    tp = ps[name]["through_ped"]
    print(f"{name:10s} through a pedestrian: {tp[central].mean():.2f} of the {central.sum()} "
          f"scenes with |offset| < 0.15 m, {tp[~central].mean():.2f} of the others; "
          f"{tp[central].sum() / max(tp.sum(), 1):.0%} of its plans through a pedestrian are "
          "at small offsets")

# %% [markdown]
# Plans through a pedestrian are at most a little more frequent where the demonstrator's side
# flips, and most of them happen away from it: the learned plans bend too little
# *everywhere*. Mode averaging exists, but the main shortfall is that a regression of whole
# paths on the scene underfits the evasive bump: a lateral swerve of about a metre on paths
# 6-17 m long, whose along-track position in normalised time varies about as much, because
# the demonstrator slows down near people. The exercises suggest remedies.

# %% [markdown]
# What the CNP *can* do and the FFNN cannot is to take more observations. One extra
# observation, a point 1.2 m to one side of the nearest pedestrian at the time the demonstrator
# passes it, selects a side: the CNP then plans round that side, and its band tightens. The
# FFNN has no input for it. This is the multimodality the thesis credits the CNP with; it needs
# someone (a higher layer, or the robot's own choice of side) to pick the mode.

# %%
sc = max(suite[:200], key=lambda s: -abs(nearest_offset([s])[0]) if s.num_peds == 1 else -9)
ped = sc.ped_pos[0]
heading = (sc.goal - sc.start) / np.linalg.norm(sc.goal - sc.start)
normal = np.array([-heading[1], heading[0]])
t_ped = float((ped - sc.start) @ heading / np.linalg.norm(sc.goal - sc.start))
fig, ax = plt.subplots(figsize=(7, 5))
for side, colour in ((+1, "tab:green"), (-1, "tab:orange")):
    via = ped + side * 1.2 * normal
    obs_t = np.array([0.0, 1.0, t_ped])
    obs_w = np.stack([sc.start, sc.goal, via])
    rot = frames.rotation(sc.start[None], sc.goal[None])
    obs_f = cnp.to_frame(obs_w[None], sc.start[None], rot)[0]
    ctx = demonstrations.global_context(sc.start, sc.goal, sc.ped_pos, frame="egocentric")
    pred = cnp.model.predict(obs_t, obs_f, cnp.t, context=ctx)
    mean_w = cnp.from_frame(pred.mean[None], sc.start[None], rot)[0]
    side_name = "left" if side > 0 else "right"
    ax.plot(*mean_w.T, color=colour, lw=2, label=f"CNP + via-point {side_name}")
    ax.plot(*via, "x", color=colour, ms=9)
ax.plot(*cnp.plan(sc.start, sc.goal, sc.ped_pos).mean.T, color="tab:red", lw=1.5,
        label="CNP, start and goal only")
ax.plot(*ffnn_adam.plan(sc.start, sc.goal, sc.ped_pos).mean.T, color="tab:purple", lw=1.5,
        label="FFNN-Adam")
ax.add_patch(plt.Circle(ped, 0.18, color="0.3"))
ax.plot(*sc.start, "go")
ax.plot(*sc.goal, "g*", ms=12)
ax.set_aspect("equal")
ax.legend(fontsize=8)
ax.set_title(f"a pedestrian {nearest_offset([sc])[0]:+.2f} m off the line")
plt.show()

# %% [markdown]
# ### 2. Conditioning
#
# Is the CNP held back by what it is conditioned on? The same network queried with the start
# only, and with the start and the goal (our default). Pinning the goal makes the plans end
# at the goal; it also pulls them towards the straight line.

# %%
starts_all = np.stack([s.start for s in suite])
goals_all = np.stack([s.goal for s in suite])
peds_all = [s.ped_pos for s in suite]
rot_all = frames.rotation(starts_all, goals_all)
ctx_all = np.stack([demonstrations.global_context(s.start, s.goal, s.ped_pos,
                                                  frame="egocentric") for s in suite])
pred = cnp.model.predict(np.zeros((len(suite), 1)), np.zeros((len(suite), 1, 2)),
                         np.tile(cnp.t, (len(suite), 1)), context=ctx_all)
start_only = cnp.from_frame(pred.mean, starts_all, rot_all)
cond = gc.figure_3_9({"CNP start+goal": fig39["plans"]["CNP"], "CNP start only": start_only},
                     suite, compare=("CNP start+goal", "CNP start only"))
for name, s in cond["per_scene"].items():
    print(f"{name:16s} closest {s['closest_distance'].mean():.3f} m, through a pedestrian "
          f"{s['through_ped'].mean():.3f}, goal error {s['goal_error'].mean():.3f} m")

# %% [markdown]
# ### 3. Training budget
#
# Would more iterations change the picture? In development runs we scored the networks every
# few thousand iterations up to 12000 (four times the quick budget) on 300 scenes: the CNP's
# mean closest distance rose by a few centimetres and then stayed flat, the Adam FFNN stayed
# well ahead throughout, and the SGD FFNN crept up slowly while its plans kept ending more
# than a metre from the goal. The profile's own numbers, for the record:

# %%
for name in ("CNP", "FFNN", "FFNN-Adam"):
    s = ps[name]
    print(f"{name:10s} closest {s['closest_distance'].mean():.3f} m, through "
          f"{s['through_ped'].mean():.3f}, goal error {s['goal_error'].mean():.3f} m after "
          f"{cfg['iters']} iterations")

# %% [markdown]
# ### 4. Frame (full profile)
#
# The same CNP trained on the start-frame set (world axes). In our full run the frame made
# no significant difference to the closest distance; the egocentric plans ended nearer the
# goal. The egocentric frame is kept for that and for the reason given at the top (one
# family of situations instead of all its rotations), not because it avoids people better.

# %%
if frame_ablation:
    cnp_start = gc.trained_variant_planner("cnp", PROFILE, seeds[0], frame="start")
    fr = gc.figure_3_9({"egocentric": cnp, "start frame": cnp_start}, suite,
                       compare=("egocentric", "start frame"))
    for name, s in fr["per_scene"].items():
        print(f"CNP, {name:11s} closest {s['closest_distance'].mean():.3f} m, through "
              f"{s['through_ped'].mean():.3f}, goal error {s['goal_error'].mean():.3f} m")
    frame_effect = {r["metric"]: r for r in fr["tests"]}["closest_distance"]
    print(f"egocentric minus start frame, closest distance: g = {frame_effect['effect']:.2f}, "
          f"p = {frame_effect['pvalue']:.1e}")
else:
    print("the frame ablation runs in the full profile only")

# %% [markdown]
# ### 5. The training recipe: which observations, which loss
#
# Two things separate the CNP's training from the way it plans. In training it is conditioned on
# 1 to 10 random points of the demonstrated path, which tell it how that path bends; when it
# plans it only has the start and the goal. And its loss is the Gaussian negative
# log-likelihood of Eq. 3.1, which can account for a hard stretch of a path (the bend around a
# person) with a larger predicted spread instead of a better mean; the FFNN's squared error
# cannot. `train_cnp_variant` changes one or both: observations fixed to the start and the goal,
# and the mean trained with the squared error. A reduced setting (300 demonstrations, 600
# iterations, the first 200 scenes; also `benchmarks/global_cnp_probe.py`):

# %%
if PROFILE != "smoke":
    small = gc.global_training_set(300)
    probe = {"FFNN-Adam": gc.GlobalPlanner(gc.train_ffnn(small, n_iters=600, seed=0,
                                                         optimizer="adam", cosine=True), "ffnn")}
    for endpoints in (False, True):
        for mse in (False, True):
            name = (f"CNP, {'start+goal' if endpoints else 'random 1-10'} obs., "
                    f"{'MSE' if mse else 'NLL'}")
            probe[name] = gc.GlobalPlanner(gc.train_cnp_variant(
                small, endpoints=endpoints, mse=mse, n_iters=600, seed=0), "cnp")
    recipe = gc.figure_3_9(probe, suite[:200], compare=("FFNN-Adam", "FFNN-Adam"))
    print(f"{'':30s}{'closest [m]':>12s}{'through':>9s}{'goal error [m]':>16s}")
    for name, s in recipe["per_scene"].items():
        print(f"{name:30s}{s['closest_distance'].mean():12.3f}{s['through_ped'].mean():9.3f}"
              f"{s['goal_error'].mean():16.3f}")
    both = recipe["per_scene"]["CNP, start+goal obs., MSE"]["closest_distance"].mean()
    thesis_recipe = recipe["per_scene"]["CNP, random 1-10 obs., NLL"]["closest_distance"].mean()
    assert both > thesis_recipe + 0.1, (both, thesis_recipe)
else:
    print("the recipe study runs in the quick and full profiles")

# %% [markdown]
# Either change alone helps little; together they close the gap: the CNP conditioned in
# training exactly as it is when it plans, and trained on its mean, keeps as much distance as
# the Adam-trained FFNN (in our quick and full runs, about 0.75 against 0.73 m, from about 0.53
# m with the thesis' recipe). So the reversal of Figure 3.9 comes from how the thesis trains its
# CNP for this use, not from the CNP's architecture: with random observations the model learns
# to read the bend from the points it is shown, and with the NLL it may widen its spread where
# it cannot, and at planning time it is shown neither. The CNP then is, in effect, the FFNN; its
# one extra ability, picking a side from one more observation (check 1), remains.

# %% [markdown]
# ## Checks on the effect

# %%
ps = fig39["per_scene"]
if PROFILE in ("quick", "full"):
    # both networks keep more distance than the straight line, far less than the demonstrator
    for name in ("CNP", "FFNN-Adam"):
        assert ps[name]["closest_distance"].mean() > ps["line"]["closest_distance"].mean()
        assert ps[name]["closest_distance"].mean() < ref_scores["closest_distance"].mean() - 0.3
    # the CNP reaches the goal: its plans end far closer to it than the thesis' SGD FFNN's
    assert ps["CNP"]["goal_error"].mean() < 0.5 * ps["FFNN"]["goal_error"].mean()
    # the optimiser check: the Adam FFNN keeps a larger closest distance than the CNP and
    # intrudes less, significantly
    ta = {r["metric"]: r for r in adam_vs["tests"]}
    assert ta["closest_distance"]["effect"] < -0.3 and ta["closest_distance"]["pvalue"] < 1e-3
    assert ta["any_intimate"]["effect"] > 0 and ta["any_intimate"]["pvalue"] < 1e-3, ta
    # ... an effect several times larger than the CNP's edge over the SGD FFNN
    assert abs(g_sgd["effect"]) < 0.5 * abs(g_adam["effect"]), (g_sgd, g_adam)

# %% [markdown]
# ## Results file

# %%
total_wall = time.perf_counter() - notebook_start
print(f"notebook wall time {total_wall:.0f} s (training {train_wall:.0f} s)")
if PROFILE == "full":
    from pathlib import Path

    from lfdbook.results import ExperimentResult, ResultRow

    rows = []
    for name in ("CNP", "FFNN", "FFNN-Adam"):
        for key in ("closest_distance", "intimate_count", "personal_count", "intimate_duration",
                    "personal_duration", "through_ped", "goal_error"):
            metric = "through_ped_rate" if key == "through_ped" else key
            rows.append(ResultRow.over_seeds(name, "random_static_1000", metric,
                                             seed_table[name, key]))
    for key in ("closest_distance", "intimate_count", "personal_count", "intimate_duration",
                "personal_duration", "through_ped"):
        metric = "through_ped_rate" if key == "through_ped" else key
        rows.append(ResultRow("SFM-demonstrator", "random_static_1000", metric,
                              float(ref_scores[key].mean()), 0.0, int(np.size(ref_scores[key])),
                              statistic="mean"))
        rows.append(ResultRow("straight-line", "random_static_1000", metric,
                              float(ps["line"][key].mean()), 0.0, int(np.size(ps["line"][key])),
                              statistic="mean"))
    rows.append(ResultRow("CNP", "random_static_1000", "claim", float(all(claims)), 0.0,
                          len(claims), statistic="claim"))
    # the tests, one value per seed: CNP minus FFNN and CNP minus FFNN-Adam
    for label, results in (("CNP-vs-FFNN", per_seed), ("CNP-vs-FFNN-Adam", per_seed_adam)):
        per_metric = [{r["metric"]: r for r in res["tests"]} for res in results]
        for metric, field, name in (("closest_distance", "effect", "closest_distance_hedges_g"),
                                    ("closest_distance", "pvalue", "closest_distance_p"),
                                    ("any_intimate", "effect", "any_intimate_diff"),
                                    ("any_intimate", "pvalue", "any_intimate_p"),
                                    ("any_personal", "effect", "any_personal_diff"),
                                    ("any_personal", "pvalue", "any_personal_p")):
            rows.append(ResultRow.over_seeds(label, "random_static_1000", name,
                                             [pm[metric][field] for pm in per_metric]))
    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    path = ExperimentResult("figure_3_9", PROFILE, seeds, rows, total_wall,
                            "make reproduce (notebooks/03b_global_controller.py)").save(out)
    print(f"wrote {path}")

# %% [markdown]
# ## Summary
#
# * The Data-Driven Global Controller is a CNMP over normalised time whose task parameter is
#   the scene (start, goal, five pedestrian slots), trained on 1500 SFM demonstrations in the
#   task's egocentric frame and conditioned on the start and the goal when it plans. It gives a
#   whole path in one forward pass, with a band that widens where demonstrations disagree.
# * On the 1000 static scenes both learned planners avoid pedestrians better than a straight
#   line but much worse than their demonstrator: their plans are averages of demonstrations
#   that pass on different sides, and near a pedestrian on the line the average goes through
#   it.
# * Against the thesis' SGD-trained FFNN the CNP's plans keep slightly larger distances and
#   intrude slightly less (Figure 3.9's direction, but a small effect at the edge of
#   significance), and they end at the goal where the SGD FFNN's do not. Trained with the same
#   Adam recipe, the FFNN keeps clearly larger distances than the CNP: in this reproduction the
#   thesis' gap is an optimiser effect, not a property of the CNP. The CNP's real extra ability,
#   further observations that select a mode (a side to pass on), is unused when it is
#   conditioned on the start and the goal alone.
#
# ## Exercises
#
# 1. **check** Give the context the pedestrians' velocities (`include_ped_velocity=True` in
#    `global_dataset`) and train only on the demonstrations whose pedestrians all stand. Which
#    helps the static test scenes more?
# 2. **explore** Normalise the targets per dimension (`lfdbook.data.demonstrations.Normaliser`) so
#    that the lateral swerve weighs as much in the loss as the along-track progress. Do the plans
#    bend more?
# 3. **explore** Let the planner pick a side: condition the CNP on a via-point 1.2 m left or right
#    of the nearest pedestrian (as in check 1), chosen opposite to the pedestrian's offset. How do
#    the closest distances and the through-pedestrian rate change?
# 4. **explore** Replace the CNP by a CNEP (Chapter 4) with two experts: does its gate separate left
#    and right passes, and does its best expert avoid the pedestrians better?
#    [Notebook 06b](06b_global_cnep.ipynb) does this, on demonstrations built so that the passing
#    side is a coin flip.
# 5. **explore** The time axis put on a plan assumes a constant 0.6 m/s. Time the plans with the SFM
#    demonstrator's own speed profile instead and recompute the durations.
