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
# # The whole navigation system
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * wire a global controller, via points, a local controller and a failure predictor into one
#   navigation controller;
# * run that pipeline against A\* + Elastic Bands among walking people (Figure 3.13);
# * compare the pipeline without failure prediction, with the GAN and with RND in cluttered scenes
#   (Figure 3.15), with paired tests;
# * say which part of the pipeline a metric's difference comes from.
#
# **Prerequisites**: [03a](03a_nav_world.ipynb) to [03d](03d_failure_prediction.ipynb), whose
# trained modules this notebook reuses; [00s](00s_statistics.ipynb) (the Wilcoxon signed-rank test).
#
# **Time**: `quick` about 2 minutes with the modules of 03b-03d already trained, measured with two
# notebooks running at once on 2 cores.
# :::
#
# The three notebooks before this one built the parts of thesis Section 3 one at a time: the
# global CNP that draws a path through a scene (3b), the local CNP that turns the next point of
# that path and the nearest person into a velocity (3c), and the detectors that notice when the
# local CNP is asked about a situation it never saw (3d). Figure 3.1 of the thesis wires them
# into one controller, with a Social Force Model (SFM) as the hand-crafted fallback:
#
# 1. the **global controller** generates a whole path from the start to the goal, given where the
#    people are;
# 2. **via points** are taken along that path, every 1.5 m here;
# 3. the **local controller** drives to the current via point and moves on to the next as soon as
#    it is within 0.6 m;
# 4. at every step the **failure predictor** (RND) scores the local controller's input; above a
#    threshold the SFM drives, and control returns once the score has stayed low for a moment
#    (a hysteresis, so that control does not flip back and forth every step);
# 5. when the robot stops making progress, or a person stands on its via point, the global
#    controller is **called again** from where the robot is.
#
# `lfdbook.nav.pipeline.NavigationPipeline` is that controller; this notebook runs it and
# measures the two experiments of the thesis that need the whole system:
#
# * **Figure 3.13**: the pipeline against A* + Elastic Bands among walking people;
# * **Figure 3.15**: the pipeline without failure prediction, with the GAN and with RND, in the
#   cluttered scenes where the local CNP has to extrapolate.
#
# The trained modules come from the earlier notebooks' functions; they are cached under
# `build/cache/nav`, so after running 3b–3d this notebook only loads them.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np

import lfdbook
from lfdbook.chapters import pipeline as px
from lfdbook.nav import plots, scenarios, view3d
from lfdbook.nav.arbiter import Hysteresis
from lfdbook.nav.baselines import AStarElasticBands
from lfdbook.nav.failure import trained_detector
from lfdbook.nav.global_controller import trained_global_planner
from lfdbook.nav.local_controller import trained_local_controller
from lfdbook.nav.pipeline import NavigationPipeline
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import SocialNavEnv, rollout
from lfdbook.profiles import by_profile, get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
t_start = time.perf_counter()
seeds = by_profile(PROFILE, smoke=[SEED], quick=[SEED], full=[0, 1, 2])
n_tasks = by_profile(PROFILE, smoke=6, quick=50, full=50)
crowd = scenarios.book_suite("crowd_50.json")[:n_tasks]
cluttered = scenarios.book_suite("cluttered_50.json")[:n_tasks]
print(f"profile {PROFILE}: training seeds {seeds}, {len(crowd)} crowd tasks, "
      f"{len(cluttered)} cluttered tasks")

# %% [markdown]
# ## The modules
#
# Each `trained_*` call trains its module with this profile's budget, or loads it if an earlier
# notebook already did. The detectors' thresholds were set in 3d on held-out demonstration
# states (a fixed false-alarm rate); the hysteresis switches to the SFM when the score exceeds
# that threshold and back when it has stayed below half of it for 10 steps (1 s), the setting
# of notebook 3d.


# %%
def modules(seed):
    return {"planner": trained_global_planner("cnp", PROFILE, seed=seed),
            "local": trained_local_controller("sim", PROFILE, seed=seed),
            "rnd": trained_detector("rnd", PROFILE, seed=seed),
            "gan": trained_detector("gan", PROFILE, seed=seed)}


trained = {s: modules(s) for s in seeds}
print(f"modules ready after {time.perf_counter() - t_start:.1f} s")


def make_pipeline(seed, detector="rnd", monitor_only=False):
    """A factory env -> pipeline, for `run_suite` (a fresh pipeline per task)."""
    m = trained[seed]

    def make(env):
        det = None if detector is None else m[detector]
        hyst = None if det is None else Hysteresis(det.threshold, 0.5 * det.threshold, 10)
        return NavigationPipeline(m["planner"], m["local"], detector=det,
                                  fallback=SFMController.for_env(env), hysteresis=hyst,
                                  monitor_only=monitor_only, dt=env.dt)

    return make


# %% [markdown]
# ## One run, step by step
#
# A crowd task: the global plan (dashed) with its via points, the path the robot drove coloured
# by who was driving, and any re-plans.

# %%
env = SocialNavEnv()
pipe = make_pipeline(SEED)(env)
episode = rollout(env, pipe, crowd[0])
log = pipe.log
print(f"{episode.outcome}; {log.replans} re-plans, fallback drove {log.fallback_fraction:.0%} "
      f"of the steps, {log.switches} hand-overs")

fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1.2, 1]})
plots.plot_episode(episode, ax=ax)
for k, (plan, vias) in enumerate(zip(log.plans, log.vias, strict=True)):
    ax.plot(plan[:, 0], plan[:, 1], "--", color="0.3" if k == 0 else "C4", lw=1,
            label="first plan" if k == 0 else ("re-plan" if k == 1 else None))
    ax.plot(vias[:, 0], vias[:, 1], "x", color="0.3" if k == 0 else "C4", ms=5)
fb = np.array(log.mode) == "fallback"
if fb.any():
    ax.plot(episode.robot[:-1][fb, 0], episode.robot[:-1][fb, 1], ".", color="C3", ms=4,
            label="SFM fallback drove")
ax.legend(loc="upper left", fontsize=8)
ax.set_title("global plan, via points and the driven path")
score = np.array(log.score)
ax2.plot(episode.times[:-1], score, label="RND score")
ax2.axhline(trained[SEED]["rnd"].threshold, color="C3", ls="--", label="switch to SFM")
ax2.axhline(0.5 * trained[SEED]["rnd"].threshold, color="C2", ls=":", label="switch back")
ax2.fill_between(episode.times[:-1], 0, score.max() * 1.05, where=fb, color="C3", alpha=0.15,
                 step="post", label="SFM drives")
ax2.set(xlabel="time [s]", ylabel="novelty", title="failure prediction during the run")
ax2.legend(fontsize=8)
plt.tight_layout()
plt.show()

# %% [markdown]
# The same run in 3-D (drag to orbit):

# %%
view3d.episode_scene(episode, title="the whole pipeline among walking people")

# %% [markdown]
# ## Figure 3.13: the pipeline against A* + Elastic Bands
#
# Thesis Section 3.3.4 places people at random in the scene of Figure 3.12 and compares the
# executed paths of the pipeline and of a classical planner, A* on an occupancy grid with the
# people inflated, followed by Elastic Bands. Our tasks are the crowd suite (6 to 10 walking
# people around a 13 m corridor, `data/nav/crowd_50.json`); the baseline is
# `lfdbook.nav.baselines.AStarElasticBands`, re-planned from scratch at every step with the
# people's current positions. Both run on the same 50 tasks. Per task we measure the closest
# centre distance to anyone, the number of entries into the intimate (0.5 m) and personal (1 m)
# zones (the thesis' radii, Figure 3.8) and the time spent inside them. The tests pair the two
# controllers task by task: a paired t-test and the
# [Wilcoxon signed-rank test](00s_statistics.ipynb#wilcoxon-signed-rank-test).

# %%
# A* + EB is deterministic and runs once; the same tasks for both, so the tests pair them
# (each task's pipeline value averaged over the seeds)
fig313 = px.figure_3_13([make_pipeline(s) for s in seeds], lambda env: AStarElasticBands(env),
                        crowd)
pipe_rows = [r for rows in fig313["rows"]["pipeline"] for r in rows]
astar_rows = fig313["rows"]["A*+EB"]
paired313 = fig313["paired"]
labels = {"closest_distance": "closest distance [m]", "izic": "intimate entries",
          "pzic": "personal entries", "intimate_duration": "time in intimate zone [s]",
          "personal_duration": "time in personal zone [s]"}
print(f"{'':28s}{'pipeline':>18s}{'A* + EB':>18s}{'paired t p':>12s}{'Wilcoxon p':>12s}")
for key, name in labels.items():
    a, b = px.summarise(pipe_rows)[key], px.summarise(astar_rows)[key]
    print(f"{name:28s}{a[0]:10.3f} ± {a[1]:5.3f}{b[0]:10.3f} ± {b[1]:5.3f}"
          f"{paired313[key]['t_pvalue']:12.2g}{paired313[key]['wilcoxon_pvalue']:12.2g}")
# the thesis' unpaired tests, on one seed's runs: Welch's t-test and the z-test on "at least
# one entry into the zone"
tests313 = fig313["tests"]
for key in ("izic", "pzic"):
    z = tests313["z"][key]
    print(f"seed {seeds[0]}, tasks with an entry into the "
          f"{'intimate' if key == 'izic' else 'personal'} zone: pipeline {z.p_a:.2f}, "
          f"A* + EB {z.p_b:.2f} (z-test p = {z.pvalue:.2g})")
print(f"seed {seeds[0]}, closest distance: Welch p = "
      f"{tests313['welch']['closest_distance'].pvalue:.2g}")
for name, rows in (("pipeline", pipe_rows), ("A* + EB", astar_rows)):
    s = px.summarise(rows)
    print(f"{name}: success {s['success'][0]:.2f}, collisions {s['collision'][0]:.2f} per task")

# %%
fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
axes[0].boxplot([px.values(pipe_rows, "closest_distance"),
                 px.values(astar_rows, "closest_distance")], tick_labels=["pipeline", "A* + EB"])
axes[0].set(ylabel="m", title="(a) closest distance to a person")
width = 0.38
for j, (keys, title, unit) in enumerate(((("izic", "pzic"), "(b) zone entries per task", ""),
                                         (("intimate_duration", "personal_duration"),
                                          "(c) time inside the zones per task", "s"))):
    ax = axes[j + 1]
    for i, (name, rows) in enumerate((("pipeline", pipe_rows), ("A* + EB", astar_rows))):
        means = [px.summarise(rows)[k][0] for k in keys]
        ax.bar(np.arange(2) + (i - 0.5) * width, means, width, label=name)
    ax.set_xticks(range(2), ["intimate", "personal"])
    ax.set(title=title, ylabel=unit)
    ax.legend()
plt.tight_layout()
plt.show()

# %% [markdown]
# In our `quick` and `full` runs the thesis' pattern holds (the checks at the end of the
# notebook test it): the pipeline keeps more room and spends less time in people's personal
# zones than A\* + Elastic Bands on the same tasks, and reaches its goal as often. The reason is
# visible in the plots of 3a and 3c: the planner inflates each person by a fixed margin and then
# takes the shortest way along that margin, while the learned controllers copy the SFM
# demonstrator, which starts to give way earlier. Where the intimate-zone rows are zero for both
# methods (as in those runs), their tests say nothing (`nan`). In `full` the pipeline's
# rows hold three training seeds on the same 50 tasks (A\* + EB is deterministic), so the
# tests first average each task over the seeds and then pair the tasks: the 50 tasks, not the
# 150 runs, are the independent units.
#
# ## Figure 3.15: what failure prediction buys in clutter
#
# Thesis Section 3.3.5 runs 50 tests among randomly placed people, dense enough that the local
# CNP meets configurations outside its training data. Without failure prediction 14 of them
# ended in a collision; with RND all but one were caught and handed to the SFM in time, and the
# zone intrusions *rose*, because runs that used to stop at a collision now went on to the goal
# (past people).
#
# Our cluttered suite has 8 to 14 standing people in a 5 m × 9 m area on the robot's way
# (`data/nav/cluttered_50.json`). Three variants of the same pipeline: no failure prediction
# (the RND still *watches*, `monitor_only=True`, so we can count the tests in which the local
# controller extrapolated), the GAN discriminator, and RND.

# %%
variants = {"no FP": dict(detector="rnd", monitor_only=True), "GAN": dict(detector="gan"),
            "RND": dict(detector="rnd")}
fig315 = {s: px.figure_3_15({k: make_pipeline(s, **v) for k, v in variants.items()}, cluttered)
          for s in seeds}
print(f"{'':8s}{'collisions':>11s}{'warned':>8s}{'flagged':>9s}{'success':>9s}"
      f"{'IZIC':>7s}{'PZIC':>7s}{'t intimate':>11s}{'t personal':>11s}")


def seed_mean(name, key):
    return np.mean([fig315[s][name]["summary"][key] for s in seeds])


summary315 = {}
for name in variants:
    rows = [r for s in seeds for r in fig315[s][name]["rows"]]
    sm = summary315[name] = px.summarise(rows)
    print(f"{name:8s}{seed_mean(name, 'collisions'):11.1f}"
          f"{seed_mean(name, 'warned_collisions'):8.1f}"
          f"{seed_mean(name, 'extrapolated'):9.1f}{sm['success'][0]:9.2f}{sm['izic'][0]:7.2f}"
          f"{sm['pzic'][0]:7.2f}{sm['intimate_duration'][0]:11.2f}{sm['personal_duration'][0]:11.2f}")
print("collisions, warned (collisions the detector had been flagging without a break for at "
      "least 1 s when they happened) and flagged (tests with any flagged state): tests per seed; "
      "the rest: means per test")
fallback_share = {n: np.mean([r["fallback_fraction"] for s in seeds
                              for r in fig315[s][n]["rows"]]) for n in ("GAN", "RND")}
print(f"share of steps driven by the SFM: GAN {fallback_share['GAN']:.1%}, "
      f"RND {fallback_share['RND']:.1%}")

# %%
fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
names = list(variants)
for ax, (key, title) in zip(axes, (("collisions", "(a) tests ending in a collision"),
                                   ("pzic", "(b) personal-zone entries per test"),
                                   ("personal_duration", "(c) time in personal zone per test [s]")),
                            strict=True):
    if key == "collisions":
        vals = [[fig315[s][n]["summary"]["collisions"] for s in seeds] for n in names]
    else:
        vals = [[fig315[s][n]["summary"][key][0] for s in seeds] for n in names]
    ax.bar(names, [np.mean(v) for v in vals], yerr=[np.std(v) for v in vals] if len(seeds) > 1
           else None, color=["0.6", "C1", "C0"])
    ax.set_title(title)
plt.tight_layout()
plt.show()

# %% [markdown]
# One cluttered test side by side: without failure prediction, and with RND (red dots: the SFM
# drove).

# %%
idx = next((i for i, r in enumerate(fig315[SEED]["no FP"]["rows"]) if r["collision"]), 0)
fig, axes = plt.subplots(1, 2, figsize=(11, 5))
for ax, name in zip(axes, ("no FP", "RND"), strict=True):
    row = fig315[SEED][name]["rows"][idx]
    plots.plot_episode(row["episode"], ax=ax)
    fb = np.array(row["log"].mode) == "fallback"
    if fb.any():
        ax.plot(row["episode"].robot[:-1][fb, 0], row["episode"].robot[:-1][fb, 1], ".",
                color="C3", ms=4)
    ax.set_title(f"{name}: {row['episode'].outcome}")
plt.tight_layout()
plt.show()

# %% [markdown]
# What the table shows, against the thesis (the statements below describe our `quick` and
# `full` runs; the checks after this cell test the main ones):
#
# * **Without failure prediction** some cluttered tests end in a collision (the thesis: 14 of
#   50). The watching RND had been flagging the states before most of them for a second or more
#   when they happened (the *warned* column): they are states the local CNP never saw.
# * **With RND** the SFM takes over in those states and the collisions are gone, as in the
#   thesis ("avoiding collisions altogether"). Personal-zone *entries* rise, the effect the
#   thesis explains: runs that used to stop at a collision now go on past people, and the
#   hand-overs add entries. The time spent in personal zones falls, because the SFM keeps its
#   distance once it drives.
# * **With the GAN** the SFM hardly ever drives (see the share printed above) and the
#   collisions stay: its discriminator separates these states only weakly (ROC AUC about
#   0.6–0.7 in 3d), and at a threshold with a 1 % false-alarm rate it rarely fires where it
#   matters. The thesis, too, preferred RND for its stability.
# * "Flagged" counts every test with at least one flagged state; at a per-step false-alarm rate
#   of 1 %, a run of several hundred steps almost always has one, so this column is not the
#   thesis' "14 tests extrapolated". The *warned* column is the meaningful one.
# * Why the local CNP collides inside the pipeline more often than when it drives straight to
#   the goal (Table 3.2 in clutter, notebook 3c): it learned from the SFM's whole runs, where a
#   goal 1.5 m away means "arriving", and people rarely stand there. The pipeline's via points
#   are always that close, so the CNP reacts less to people than on its own; failure prediction
#   is what makes this combination safe.
#
# ## How the numbers compare with the thesis
#
# The checks below state the thesis' claims as tests on this run.

# %%
pt = paired313
success = {k: px.summarise(v)["success"][0] for k, v in (("pipeline", pipe_rows),
                                                          ("A*+EB", astar_rows))}
claim_313 = bool(
    pt["closest_distance"]["mean_a"] > pt["closest_distance"]["mean_b"]
    and all(pt[k]["mean_a"] < pt[k]["mean_b"] for k in ("pzic", "personal_duration"))
    and all(pt[k]["t_pvalue"] < 0.05 for k in ("closest_distance", "pzic", "personal_duration"))
    and success["pipeline"] >= 0.9 * success["A*+EB"])
col = {n: seed_mean(n, "collisions") for n in variants}
entries_rise = bool(summary315["RND"]["pzic"][0] > summary315["no FP"]["pzic"][0])
claim_315 = bool(col["RND"] < col["no FP"] and col["RND"] <= 1 and entries_rise)
print(f"Figure 3.13 pipeline farther from people and fewer, shorter personal intrusions than "
      f"A* + EB, reaching the goal about as often (success {success['pipeline']:.2f} against "
      f"{success['A*+EB']:.2f}): {claim_313}")
print(f"Figure 3.15 fewer collisions with RND than without failure prediction (at most one "
      f"per seed), and more personal-zone entries: {claim_315} ({col['no FP']:.1f} -> "
      f"{col['RND']:.1f} collisions; entries rise: {entries_rise})")
if PROFILE != "smoke":
    assert claim_313, "the pipeline no longer keeps more distance than A* + EB"
    assert claim_315, "failure prediction no longer reduces collisions in clutter"

# %%
if PROFILE == "full":
    from lfdbook.book.harness import RESULTS_DIR
    from lfdbook.results import ExperimentResult, ResultRow

    def episode_row(method, dataset, key, mean, std, n):
        """A mean (a rate for success and collision) ± the std over the episodes."""
        spread = bool(np.isfinite(std))
        return ResultRow(method, dataset, key, mean, std if spread else 0.0, n,
                         statistic="rate" if key in ("success", "collision") else "mean",
                         spread_kind="std_over_tests" if spread else "none")

    wall = time.perf_counter() - t_start
    rows_313 = []
    for name, rows in (("pipeline", pipe_rows), ("A*+EB", astar_rows)):
        for key, (mean, std, n) in px.summarise(rows).items():
            rows_313.append(episode_row(name, "crowd_50", key, mean, std, n))
    rows_313.append(ResultRow.single("pipeline vs A*+EB", "crowd_50", "claim", claim_313,
                                     statistic="claim", n=len(seeds)))
    for key in labels:
        p = paired313[key]["t_pvalue"]
        if np.isfinite(p):  # nan when both methods never enter a zone
            rows_313.append(ResultRow.single("pipeline vs A*+EB", "crowd_50",
                                             f"paired_t_p_{key}", p, statistic="p_value",
                                             n=paired313[key]["n"]))
    ExperimentResult("figure_3_13", PROFILE, seeds, rows_313, wall,
                     "make reproduce (notebooks/03e_pipeline.py)").save(RESULTS_DIR)
    rows_315 = []
    for name in variants:
        by_seed = {k: [fig315[s][name]["summary"][k] for s in seeds]
                   for k in ("collisions", "warned_collisions", "extrapolated",
                             "extrapolated_and_collided")}
        for k, v in by_seed.items():  # counts over the 50 tests, mean ± std over the seeds
            rows_315.append(ResultRow.over_seeds(name, "cluttered_50", k, v))
        rows = [r for s in seeds for r in fig315[s][name]["rows"]]
        for key, (mean, std, n) in px.summarise(rows).items():
            if key != "collision" and np.isfinite(mean):
                rows_315.append(episode_row(name, "cluttered_50", key, mean, std, n))
    rows_315.append(ResultRow.single("failure prediction", "cluttered_50", "claim", claim_315,
                                     statistic="claim", n=len(seeds)))
    ExperimentResult("figure_3_15", PROFILE, seeds, rows_315, wall,
                     "make reproduce (notebooks/03e_pipeline.py)").save(RESULTS_DIR)
    print("saved results/figure_3_13.json and results/figure_3_15.json")

# %% [markdown]
# ## Real time?
#
# `benchmarks/nav_latency.py` times one control step at batch 1 (the local CNP's input row, the
# RND score, the hysteresis and the local CNP's velocity) and one global plan, against the
# general `predict` API measured in the same run. Run it with
# `OMP_NUM_THREADS=1 .venv/bin/python benchmarks/nav_latency.py`.
#
# ## Summary
#
# * The pipeline of thesis Figure 3.1 is one world controller: global CNP → via points → local
#   CNP, RND watching every input row, the SFM taking over above a threshold and handing back
#   after a hysteresis, and re-planning when blocked.
# * Figure 3.13 reproduces: among walking people the pipeline keeps larger distances and makes
#   fewer, shorter personal-zone intrusions than A\* + Elastic Bands on the same tasks (paired
#   t-tests over the tasks, p < 0.05; the thesis' unpaired tests are printed for one seed).
# * Figure 3.15 reproduces with RND: the collisions of the unguarded pipeline in clutter are
#   flagged in advance and avoided, and intrusion counts rise as the thesis explains. The GAN
#   detector does not help here.
# * One control step takes well under a millisecond (`benchmarks/nav_latency.py`); the report
#   page puts these numbers beside the thesis.
#
# ## Exercises
#
# 1. **check** Set the hysteresis' switch-back level equal to the threshold (no hysteresis) and
#    count the hand-overs per test in the cluttered suite. What does chattering do to the path?
# 2. **explore** Halve and double `via_spacing`. Which metric of Figure 3.13 is most sensitive, and
#    why?
# 3. **explore** Replace the global CNP by a straight line (a planner whose `plan` returns the
#    segment from start to goal). How much of the pipeline's distance from people comes from the
#    global controller, and how much from the local one?
# 4. **check** Make the pedestrians ignore the robot (`SocialNavEnv(peds_react_to_robot=False)`) and
#    rerun Figure 3.13. Which method suffers more?

# %%
print(f"notebook wall time {time.perf_counter() - t_start:.1f} s ({lfdbook.__version__})")
