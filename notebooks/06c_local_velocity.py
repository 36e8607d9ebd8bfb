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
# # Beyond the thesis: a local controller that sees how people move
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * add the nearest person's velocity (relative or ground) to the local controller's row;
# * train velocity-aware local CNPs with several seeds and the position-only recipe;
# * measure them against the position-only controller on the suites of Figures 3.10-3.12 and the
#   Table 3.1 tests;
# * explain why a relative velocity lets a learner copy its own state.
#
# **Prerequisites**: [03c](03c_local_controller.ipynb) (the local controller and its suites),
# [00s](00s_statistics.ipynb). Concepts: relative velocity in a robot-centred frame.
#
# **Time**: `quick` about 2.5 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# The local CNP of notebook 3c (thesis Section 3.2.2) knows where the nearest person is, but not
# where they are going. The thesis' conclusion (Section 3.4) lists this as a limitation of its
# system: neither the orientation nor the velocity of the pedestrians enters the model.
# Notebook 3c saw the consequence: a person one metre ahead who walks towards the robot and one
# who walks away give the CNP the same input, so in the training rows the two situations are
# mixed and the CNP can only learn their average.
#
# This notebook adds the missing input and nothing else. The row becomes
# $X = [d_{goal},\ d_{ped},\ \dot d_{ped},\ \text{mask}]$: the position-only row of notebook 3c
# with the nearest person's velocity beside their position, in the same robot-centred frame
# (`lfdbook.chapters.local_velocity`). The demonstrations (the same 1500 SFM runs, same stream
# seed), the rows kept, the network, the training recipe and the conditioning at control time
# are those of the position-only controller. Two velocity inputs are compared:
#
# * **CNP-velocity**: the *relative* velocity $v_{ped} - v_{robot}$, the `dvx, dvy` fields the
#   world's observation already carries (how fast the gap closes);
# * **CNP-ground-velocity**: the person's own velocity $v_{ped}$. The relative velocity also
#   contains the robot's own velocity (for a person standing still it is exactly
#   $-v_{robot}$), and the training target, the velocity over the next step, is almost the same
#   number; a learner that can copy its own state may lean on it instead of on the person. The
#   ground velocity carries the person's motion only.
#
# We then measure all three controllers, each trained with several seeds, on the suites of
# Figures 3.10 (a person walking at the robot), 3.11 (a person walking across) and 3.12 (a
# crowd of walkers), and on the Table 3.1 tests (one person standing; there the velocity says
# nothing new, so it should not hurt), with the Table 3.1 metrics, collisions and the closest
# distance. The thesis has no numbers for this study.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time
import warnings

import matplotlib.pyplot as plt
import numpy as np

from lfdbook.chapters import local_velocity as lv
from lfdbook.nav import local_controller as lc
from lfdbook.nav import plots
from lfdbook.nav.learning import sfm_demonstrations
from lfdbook.nav.scenarios import book_suite
from lfdbook.nav.world import SocialNavEnv, rollout
from lfdbook.profiles import by_profile, get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)
seed_everything(SEED)
warnings.filterwarnings("ignore", "Mean of empty slice")  # time to goal of failed runs
notebook_start = time.perf_counter()
DEMO_SEED = SEED  # one demonstration stream for every arm and training seed
train_seeds = [SEED + k for k in range(by_profile(PROFILE, smoke=1, quick=2, full=5))]
n_suite = by_profile(PROFILE, smoke=2, quick=None, full=None)  # None: the whole suite
n_crowd = by_profile(PROFILE, smoke=2, quick=20, full=None)
recipe = lc.RECIPES[PROFILE]
arms = list(lv.ARMS)
colour = {a: f"C{j}" for j, a in enumerate(arms)}
print(f"profile {PROFILE}: arms {arms}; training seeds {train_seeds} on demonstration "
      f"stream {DEMO_SEED}; {recipe.n_iters} iterations per CNP")


def suite(name, n=n_suite):
    tasks = book_suite(f"{name}.json")
    return tasks if n is None else tasks[:n]


suites = {"crossing_vertical": suite("crossing_vertical"),
          "crossing_horizontal": suite("crossing_horizontal"),
          "crowd_50": suite("crowd_50", n_crowd), "table_3_1": suite("table_3_1")}
figure_of = {"crossing_vertical": "Fig. 3.10", "crossing_horizontal": "Fig. 3.11",
             "crowd_50": "Fig. 3.12", "table_3_1": "Table 3.1"}
world = SocialNavEnv()
print({k: len(v) for k, v in suites.items()})

# %% [markdown]
# ## The velocity-aware row
#
# One world observation, turned into the row by `lv.velocity_row`. A hand case first: the
# robot at the origin driving at 0.6 m/s along $+x$, a person 2 m ahead walking at it at
# 1 m/s. Their relative position is $(2, 0)$; their relative velocity is
# $(-1, 0) - (0.6, 0) = (-1.6, 0)$, negative along the line to them because the gap closes;
# their ground velocity is $(-1, 0)$.

# %%
obs = np.zeros(8 + 5 * world.num_peds_observed, np.float32)
obs[2:4] = (0.6, 0.0)       # robot velocity
obs[4:8] = (8.0, 0.0, 8.0, 0.0)  # goal and goal - robot
obs[8:13] = (2.0, 0.0, -1.6, 0.0, 1.0)  # nearest slot: dx, dy, dvx, dvy, mask
for frame in lv.PED_VELOCITY_FRAMES:
    print(f"{frame:9s} row:", lv.velocity_row(obs, frame=frame))
print("position-only row:", lc.input_row(obs))

# %% [markdown]
# The training rows come from the same demonstrations as the position-only controller's, and
# row for row they are that controller's rows with two columns inserted. The cell checks this,
# then asks the question behind the study: does the demonstrator behave differently when the
# person in front walks towards it than when they walk away? If it does, a controller that
# sees positions only must average the two.

# %%
rows_pos = lc.local_training_set("sim", PROFILE, seed=DEMO_SEED)
rows_vel = {f: lv.velocity_training_set(PROFILE, seed=DEMO_SEED, frame=f)
            for f in lv.PED_VELOCITY_FRAMES}
same = all(np.array_equal(np.delete(r.X, [4, 5], axis=1), rows_pos.X) and
           np.array_equal(r.Y, rows_pos.Y) for r in rows_vel.values())
print(f"{len(rows_pos)} rows from {len(np.unique(rows_pos.episode))} runs; "
      f"check: velocity rows = position rows plus two columns: {same}")

X, Y = rows_vel["ground"].X, rows_vel["ground"].Y  # the person's own walk, not the gap's
goal_dir = X[:, 0:2] / np.linalg.norm(X[:, 0:2], axis=1, keepdims=True).clip(1e-9)
d = X[:, 2:4]
dist = np.hypot(d[:, 0], d[:, 1])
ahead = (X[:, 6] > 0) & (dist < 2.5) & (np.einsum("ij,ij->i", d, goal_dir) > 0.5 * dist)
walk_at = -np.einsum("ij,ij->i", d, X[:, 4:6]) / dist.clip(1e-9)  # > 0: walks at the robot
forward = np.einsum("ij,ij->i", Y, goal_dir)
towards, away = ahead & (walk_at > 0.3), ahead & (walk_at < -0.3)
print(f"rows with a person ahead within 2.5 m: {ahead.sum()} ({towards.sum()} walking at the "
      f"robot faster than 0.3 m/s, {away.sum()} walking away)")
if towards.any() and away.any():
    print(f"demonstrator's speed towards the goal: {forward[towards].mean():.2f} m/s when the "
          f"person walks at it, {forward[away].mean():.2f} m/s when they walk away")

# %% [markdown]
# ## Training
#
# Every arm is trained with the same recipe on the same rows (only the two columns differ),
# once per training seed; trainings are cached under `build/cache/nav`. The position-only arm
# with the first seed is the CNP-sim controller of notebook 3c.

# %%
start = time.perf_counter()
controllers = {s: {a: lv.study_controller(a, PROFILE, s, demo_seed=DEMO_SEED) for a in arms}
               for s in train_seeds}
print(f"trained (or loaded) {len(arms) * len(train_seeds)} CNPs in "
      f"{time.perf_counter() - start:.0f} s")

# %% [markdown]
# A first measure that needs no simulation: how well each CNP predicts the demonstrator's
# velocity on runs it never saw (the first runs of another SFM stream, same row filters).
# Scored per held-out run and averaged over the training seeds.

# %%
held = sfm_demonstrations(by_profile(PROFILE, smoke=10, quick=200, full=300), DEMO_SEED + 1)
held_rows = {"CNP-position": lc.rows_of(held, skip_start=lc.SIM_STARTUP_S),
             "CNP-velocity": lv.velocity_rows_of(held, lc.SIM_STARTUP_S, frame="relative"),
             "CNP-ground-velocity": lv.velocity_rows_of(held, lc.SIM_STARTUP_S, frame="ground")}
run_of = held_rows["CNP-position"].episode
runs = np.unique(run_of)


def held_out_rmse(arm, s):
    r = held_rows[arm]
    sq = np.sum((controllers[s][arm].predict_rows(r.X) - r.Y) ** 2, axis=1)
    return np.sqrt(np.array([sq[run_of == e].mean() for e in runs]))


rmse = {a: np.mean([held_out_rmse(a, s) for s in train_seeds], axis=0) for a in arms}
for a in arms:
    print(f"{a:20s} held-out one-step RMSE {rmse[a].mean():.3f} m/s (per run, "
          f"{len(runs)} runs)")
rmse_tests = {a: lv.paired_wilcoxon(rmse[a], rmse["CNP-position"]) for a in arms[1:]}
for a, t in rmse_tests.items():
    print(f"check: {a} predicts held-out runs better than CNP-position: "
          f"{t.mean_diff < 0 and t.significant()} (Wilcoxon W = {t.statistic:.0f}, "
          f"p = {t.pvalue:.2g})")

# %% [markdown]
# ## What the velocity input changes
#
# The probe: the robot at the origin on its way to a goal 8 m along $+x$, at 0.6 m/s, and one
# person somewhere in front of it, walking at 1 m/s straight at the robot or straight away
# from it (`lv.approach_probe`). For every place of the person we read the CNP's command: its
# speed towards the goal and its sideways speed. The position-only CNP gives one answer for
# both; the velocity-aware CNPs may not.

# %%
gx, gy = np.meshgrid(np.linspace(0.5, 3.3, 29), np.linspace(-2.0, 2.0, 33))
grid = np.stack([gx.ravel(), gy.ravel()], axis=1)
probes = {s: {a: lv.approach_probe(controllers[s][a], grid) for a in arms} for s in train_seeds}
probe = probes[train_seeds[0]]  # drawn below
gap = {a: np.array([np.mean(np.linalg.norm(probes[s][a]["towards"] - probes[s][a]["away"],
                                           axis=1)) for s in train_seeds]) for a in arms}
fwd = {(a, case): np.array([probes[s][a][case][:, 0].mean() for s in train_seeds])
       for a in arms for case in ("towards", "away")}
for a in arms:
    print(f"{a:20s} mean |command(towards) - command(away)| = {gap[a].mean():.3f} m/s; "
          f"forward speed {fwd[a, 'towards'].mean():.2f} (towards) vs "
          f"{fwd[a, 'away'].mean():.2f} m/s (away), means over {len(train_seeds)} seed(s)")
print("check: the position-only CNP cannot tell the two apart:",
      bool(np.all(gap["CNP-position"] == 0.0)))

fig, axes = plt.subplots(2, 5, figsize=(17, 6.5), sharex=True, sharey=True)
panels = [("CNP-position", "towards", "CNP-position (either)"),
          ("CNP-velocity", "towards", "CNP-velocity, walking at it"),
          ("CNP-velocity", "away", "CNP-velocity, walking away"),
          ("CNP-ground-velocity", "towards", "CNP-ground-velocity, at it"),
          ("CNP-ground-velocity", "away", "CNP-ground-velocity, away")]
for row, (comp, label, cmap, lim) in enumerate(((0, "speed towards the goal", "viridis",
                                                 (0.0, 1.0)),
                                                (1, "sideways speed", "coolwarm", (-0.8, 0.8)))):
    for col, (a, case, title) in enumerate(panels):
        ax = axes[row, col]
        im = ax.pcolormesh(gx, gy, probe[a][case][:, comp].reshape(gx.shape), cmap=cmap,
                           vmin=lim[0], vmax=lim[1], shading="auto")
        ax.plot(0, 0, "ks", ms=6)
        ax.set_aspect("equal")
        if row == 0:
            ax.set_title(title, fontsize=9)
        if col == 0:
            ax.set_ylabel(f"{label}\nperson's y [m]")
        if row == 1:
            ax.set_xlabel("person's x [m]")
    fig.colorbar(im, ax=axes[row].tolist(), shrink=0.85, label=f"{label} [m/s]")
fig.suptitle("Command of each CNP for a person at (x, y), robot at the black square heading +x")
plt.show()

# %% [markdown]
# ## The evasive-manoeuvre suites and the Table 3.1 metrics
#
# Every arm and seed drives every task of the four suites alone (the local controller only,
# straight towards the task's goal, as in notebook 3c). Per task and arm the metrics are
# averaged over the training seeds; the table gives the mean over tasks, ± the standard
# deviation over seeds of the per-seed means.

# %%
start = time.perf_counter()
episodes = {s: lv.evaluate_arms(controllers[s], suites, env=world) for s in train_seeds}
per_task = {(name, a): {k: np.stack([lv.per_task_metrics(episodes[s][name, a])[k]
                                     for s in train_seeds]) for k in lv.STUDY_METRICS}
            for name in suites for a in arms}  # (n_seeds, n_tasks) per metric
print(f"{len(train_seeds) * len(arms) * sum(map(len, suites.values()))} episodes in "
      f"{time.perf_counter() - start:.0f} s")
shown = ("success", "collisions", "closest_distance", "pzic", "izic", "ade", "path_length",
         "time_to_goal", "avg_acceleration")


def seed_means(name, a, key):
    v = per_task[name, a][key]
    return np.array([np.nanmean(x) if np.isfinite(x).any() else np.nan for x in v])


for name in suites:
    print(f"\n{name} ({figure_of[name]}, {len(suites[name])} tasks)")
    print(f"{'metric':18s}" + "".join(f"{a:>22s}" for a in arms))
    for key in shown:
        cells = []
        for a in arms:
            m = seed_means(name, a, key)
            sd = np.nanstd(m, ddof=1) if len(m) > 1 else 0.0
            cells.append(f"{np.nanmean(m):.2f} ± {sd:.2f}".rjust(22))
        print(f"{key:18s}" + "".join(cells))

# %% [markdown]
# ## Is the difference real?
#
# A paired test over the tasks: for every task the metric of each arm is averaged over the
# training seeds, and the [Wilcoxon signed-rank
# test](00s_statistics.ipynb#wilcoxon-signed-rank-test) asks whether the per-task differences
# (velocity-aware minus position-only) are centred on zero. The main comparison is the closest
# distance and the personal-zone entries on the two crossing suites of Figures 3.10 and 3.11
# pooled; every suite is also tested alone. Collisions are tested where any happened, and the
# crowd's success (time-outs are its failure mode, notebook 3c).

# %%
crossings = ("crossing_vertical", "crossing_horizontal")


def task_means(names, a, key):
    return np.concatenate([np.nanmean(per_task[n, a][key], axis=0)
                           if np.isfinite(per_task[n, a][key]).any() else
                           np.full(per_task[n, a][key].shape[1], np.nan) for n in names])


groups = {"crossings": crossings, **{n: (n,) for n in suites}}
tests = {}
for g, names in groups.items():
    for key in ("closest_distance", "pzic", "collisions", "success", "time_to_goal"):
        if key == "collisions" and not any(np.any(per_task[n, a][key]) for n in names
                                           for a in arms):
            continue
        for a in arms[1:]:
            pair = task_means(names, a, key), task_means(names, "CNP-position", key)
            if np.any(np.isfinite(pair[0]) & np.isfinite(pair[1])):  # ATG needs a success
                tests[g, key, a] = lv.paired_wilcoxon(*pair)
print(f"{'tasks':20s} {'metric':17s} {'arm':20s} {'n':>4s} {'mean diff':>10s} {'W':>7s} "
      f"{'p':>9s}")
for (g, key, a), t in tests.items():
    print(f"{g:20s} {key:17s} {a:20s} {t.n:4d} {t.mean_diff:+10.3f} {t.statistic:7.1f} "
          f"{t.pvalue:9.2g}")

# %% [markdown]
# How does each arm pass the person who walks across (Figure 3.11 suite)? At the moment of
# closest approach the robot is either *behind* the walker (the walker moves away from it) or
# in front of them (the walker still comes at it).

# %%
def passes_behind(ep):
    dist_t = np.linalg.norm(ep.peds[:, 0] - ep.robot, axis=1)
    k = int(np.argmin(dist_t))
    return float((ep.robot[k] - ep.peds[k, 0]) @ ep.ped_vel[k, 0] < 0)


behind = {a: np.mean([[passes_behind(ep) for ep in episodes[s]["crossing_horizontal", a]]
                      for s in train_seeds], axis=0) for a in arms}
for a in arms:
    print(f"{a:20s} passes behind the walker in {behind[a].mean():.0%} of the Fig. 3.11 runs")

# %% [markdown]
# ## One crossing, three controllers
#
# The head-on task (Figure 3.10 suite) on which the arms differ most in closest distance,
# driven by each arm's first-seed controller; the dotted lines are the person's walk in each
# run (the simulated people react to the robot).

# %%
s0 = train_seeds[0]
spread = np.ptp(np.stack([per_task["crossing_vertical", a]["closest_distance"][0]
                          for a in arms]), axis=0)
task = int(np.argmax(spread))
runs_shown = {a: rollout(world, controllers[s0][a], suites["crossing_vertical"][task])
              for a in arms}
fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
plots.compare_paths(runs_shown, ax=axes[0], colours=colour)
axes[0].set_title(f"crossing_vertical task {task}: paths")
for a, ep in runs_shown.items():
    gap_t = np.min(np.linalg.norm(ep.peds - ep.robot[:, None, :], axis=2), axis=1)
    axes[1].plot(np.arange(len(gap_t)) * ep.dt, gap_t, color=colour[a], label=a)
axes[1].axhline(1.0, color="grey", ls="--", lw=1, label="personal zone (1 m)")
axes[1].set(xlabel="time [s]", ylabel="distance to the person [m]",
            title="distance to the person over time")
axes[1].legend()
plt.tight_layout()
plt.show()
for a, ep in runs_shown.items():
    print(f"{a:20s} {ep.outcome}; closest distance "
          f"{per_task['crossing_vertical', a]['closest_distance'][0, task]:.2f} m")

# %% [markdown]
# The metrics as bars: the mean over tasks for each suite, with the spread over training seeds
# (one dot per seed).

# %%
bar_keys = (("closest_distance", "closest distance [m]"), ("pzic", "personal-zone entries"),
            ("success", "success rate"), ("time_to_goal", "time to goal [s]"))
fig, axes = plt.subplots(1, len(bar_keys), figsize=(17, 3.8))
width = 0.8 / len(arms)
names = list(suites)
for ax, (key, label) in zip(axes, bar_keys, strict=True):
    for j, a in enumerate(arms):
        means = np.array([seed_means(n, a, key) for n in names])  # (suites, seeds)
        x = np.arange(len(names)) + (j - (len(arms) - 1) / 2) * width
        ax.bar(x, np.nanmean(means, axis=1), width, label=a, color=colour[a], alpha=0.8)
        for k in range(means.shape[1]):
            ax.plot(x, means[:, k], "k.", ms=4)
    ax.set_xticks(np.arange(len(names)), [figure_of[n] for n in names], fontsize=8)
    ax.set_title(label)
axes[0].legend(fontsize=8)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Verdict
#
# The checks below state the study's claims, each a two-sided paired Wilcoxon test at the 5 %
# level in the stated direction, and print whether the data of this run support them. Under
# the `smoke` profile they run on two tasks per suite and a tiny network, so read them only
# under `quick` or `full`.

# %%
alpha = 0.05


def better(g, key, a, sign):
    t = tests.get((g, key, a))
    return t is not None and t.significant(alpha) and np.sign(t.mean_diff) == sign


def worse(g, key, a, sign):
    return better(g, key, a, -sign)


# The main comparison, fixed before the runs: the two crossing suites pooled. An arm "helped"
# when it is significantly better there on closest distance or on personal-zone entries and
# significantly worse on neither.
helped = {a: bool((better("crossings", "closest_distance", a, +1)
                   or better("crossings", "pzic", a, -1))
                  and not (worse("crossings", "closest_distance", a, +1)
                           or worse("crossings", "pzic", a, -1)))
          for a in arms[1:]}
for a in arms[1:]:
    print(f"--- {a} against CNP-position")
    print(f"check: helped on the main comparison (crossings pooled): {helped[a]}")
    print(f"check: keeps farther from the person in the crossings (Figs. 3.10-3.11): "
          f"{better('crossings', 'closest_distance', a, +1)}")
    print(f"check: fewer personal-zone entries in the crossings: "
          f"{better('crossings', 'pzic', a, -1)}")
    print(f"check: farther from the head-on walker (Fig. 3.10): "
          f"{better('crossing_vertical', 'closest_distance', a, +1)}")
    print(f"check: passes closer to the walker who crosses sideways (Fig. 3.11): "
          f"{better('crossing_horizontal', 'closest_distance', a, -1)}")
    print(f"check: reaches the goal in more crowds (Fig. 3.12): "
          f"{better('crowd_50', 'success', a, +1)}")
    print(f"check: more personal-zone entries in the crowds: "
          f"{better('crowd_50', 'pzic', a, +1)}")
    print(f"check: passes people closer in the crowds: "
          f"{better('crowd_50', 'closest_distance', a, -1)}")
    print(f"check: reaches the goal sooner past a standing person (Table 3.1): "
          f"{better('table_3_1', 'time_to_goal', a, -1)}")
    print(f"check: reaches the goal sooner in the head-on crossing (Fig. 3.10): "
          f"{better('crossing_vertical', 'time_to_goal', a, -1)}")
    print(f"check: its probe agrees with the demonstrator (slower when the person walks at "
          f"it, every seed): {bool(np.all(fwd[a, 'towards'] < fwd[a, 'away'] - 0.1))}")
    n_coll = {b: int(sum(np.sum(per_task[n, b]['collisions']) for n in suites))
              for b in ("CNP-position", a)}
    print(f"collisions over all suites and seeds: {n_coll}")
if PROFILE != "smoke":
    # held in every recorded quick run (results/robustness.json): both velocity inputs
    # predict the demonstrator
    # better on held-out runs (the premise); the crossing verdicts vary from seed to seed there
    assert all(t.mean_diff < 0 and t.significant() for t in rmse_tests.values()), rmse_tests
if PROFILE == "full":
    # the verdict of record: the pedestrian's own velocity helped on the main comparison
    assert helped["CNP-ground-velocity"], "CNP-ground-velocity no longer helps in the crossings"

# %% [markdown]
# **Discussion.** What follows describes the `full` profile (five training seeds, the whole
# suites; `results/beyond_local_velocity.json`); the checks above print whether the run in
# front of you agrees. The `quick` profile, with two seeds and part of the crowd suite, is too
# small for the crossing verdicts: which arm "helped" there changes with `SEED` (the relative
# arm's behaviour most, the ± column of its rows), so under `quick` the notebook asserts only
# the premise, the better held-out predictions, and under `full` the verdict.
#
# * **The premise holds.** In the demonstrations the SFM robot backs off or stops when the
#   person ahead walks at it and keeps driving when they walk away (the row statistics near
#   the top), so a position-only row mixes two different behaviours. Both velocity-aware CNPs
#   predict the demonstrator's velocity on held-out runs better than the position-only CNP,
#   the ground-velocity one most (the RMSE checks).
# * **The person's own velocity is what helps.** CNP-ground-velocity learned the
#   demonstrator's rule (the probe: slow for a person walking at it, faster for one walking
#   away, on every seed). Against a head-on walker (Figure 3.10) it keeps farther away and
#   enters the personal zone far less often, and it gets to the goal sooner. In the crowds
#   (Figure 3.12) it reaches the goal in many more runs, with no more personal-zone entries
#   and no smaller closest distance than the position-only CNP; that fits the probe (it keeps
#   driving when the person ahead walks away), though the crowd runs do not measure the cause
#   directly. Time to goal is averaged over the successful runs of each task, so where one arm
#   times out more often (the position-only CNP in the crowds) the two averages cover
#   different runs: read the time-to-goal tests in the crowds with that in mind. The price:
#   it passes a walker who crosses sideways (Figure 3.11) and a standing person (Table 3.1)
#   closer than before, though practically never
#   inside their personal zone, and it cuts in front of the sideways walker a little more
#   often (the "passes behind" line). Pooled over both crossing suites, the pre-declared main
#   comparison, its personal-zone entries drop while its closest distance does not change: the
#   head-on gain and the sideways loss cancel.
# * **The relative velocity of the observation mostly tells the CNP its own speed.** For a
#   standing person it is minus the robot's velocity, and the robot's velocity one step later
#   is the training target; the probe shows CNP-velocity reading the input this way (it
#   drives *faster* for a person walking at it, the opposite of its demonstrator). It is
#   faster and gets through more crowds, but there it enters personal zones about twice as
#   often and passes people closer, and against the head-on walker it gains nothing.
# * No arm collided in any suite or seed, so the collision column cannot separate them.
# * Many tests are printed; the claims above rest on the smallest p-values of the table, and
#   the weakest of the ground-velocity arm's main claims (fewer personal-zone entries with the
#   head-on walker, and in the crossings pooled) would not survive a Bonferroni correction over
#   every test in the table, while its closest-distance and crowd-success results would.
#
# The plain verdict: giving the local CNP the nearest pedestrian's **own** velocity fixes the
# limitation of Section 3.4 where it matters (a person coming at the robot) and makes the
# robot faster and less prone to time-outs, without more intrusions in crowds. Feeding the
# relative velocity that the observation already carries is not the same thing and is not a
# safe substitute.

# %% [markdown]
# ## Saving the results

# %%
if PROFILE == "full":
    from pathlib import Path

    import lfdbook
    from lfdbook.results import ExperimentResult, ResultRow

    result_rows = []
    for name in suites:
        for a in arms:
            for key in ("ade", "path_length", "time_to_goal", "avg_acceleration", "pzic",
                        "izic", "collisions", "closest_distance", "success"):
                m = seed_means(name, a, key)
                if np.isfinite(m).any():
                    result_rows.append(ResultRow.over_seeds(a, name, key, m[np.isfinite(m)]))
    for (g, key, a), t in tests.items():
        result_rows.append(ResultRow.single(f"{a} vs CNP-position", g, f"wilcoxon_p_{key}",
                                            t.pvalue, statistic="p_value", n=t.n))
        result_rows.append(ResultRow.single(f"{a} vs CNP-position", g, f"mean_diff_{key}",
                                            t.mean_diff, statistic="mean", n=t.n))
        result_rows.append(ResultRow.single(f"{a} vs CNP-position", g, f"wilcoxon_W_{key}",
                                            t.statistic, statistic="test_statistic", n=t.n))
    for a in arms:  # per held-out run (averaged over the seeds): mean ± std over the runs
        result_rows.append(ResultRow(a, "held_out_sfm", "one_step_rmse",
                                     float(rmse[a].mean()), float(rmse[a].std(ddof=1)),
                                     len(runs), statistic="mean",
                                     spread_kind="std_over_tests"))
        result_rows += [ResultRow.over_seeds(a, "approach_probe", f"forward_speed_{case}",
                                             fwd[a, case]) for case in ("towards", "away")]
        result_rows.append(ResultRow.over_seeds(a, "approach_probe", "towards_away_gap",
                                                gap[a]))
        result_rows.append(ResultRow.single(a, "crossing_horizontal", "passes_behind",
                                            behind[a].mean(), statistic="rate",
                                            n=len(behind[a])))
    result_rows += [ResultRow.single(a, "crossings", "helped", helped[a], statistic="claim")
                    for a in arms[1:]]
    for a in arms[1:]:
        t = rmse_tests[a]
        result_rows.append(ResultRow.single(f"{a} vs CNP-position", "held_out_sfm",
                                            "wilcoxon_p_one_step_rmse", t.pvalue,
                                            statistic="p_value", n=t.n))
        result_rows.append(ResultRow.single(f"{a} vs CNP-position", "held_out_sfm",
                                            "wilcoxon_W_one_step_rmse", t.statistic,
                                            statistic="test_statistic", n=t.n))
    if towards.any() and away.any():
        result_rows += [ResultRow("SFM-demonstrator", "sim_rows", f"forward_speed_{case}",
                                  float(forward[sel].mean()), float(forward[sel].std(ddof=1)),
                                  int(sel.sum()), statistic="mean",
                                  spread_kind="std_over_samples")
                        for case, sel in (("towards", towards), ("away", away))]
    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    wall = time.perf_counter() - notebook_start
    ExperimentResult("beyond_local_velocity", PROFILE, train_seeds, result_rows, wall,
                     "make reproduce (notebooks/06c_local_velocity.py)").save(out)
    print(f"saved results/beyond_local_velocity.json ({len(result_rows)} rows)")
print(f"notebook ran in {time.perf_counter() - notebook_start:.0f} s")

# %% [markdown]
# ## Summary
#
# * The velocity-aware local controller is the thesis' local CNP with two more inputs, the
#   nearest person's velocity in the robot's frame (`lfdbook.chapters.local_velocity`); data,
#   network, training and control loop are unchanged, so any difference comes from the input.
# * From positions alone, a person walking at the robot and one walking away look the same,
#   yet the demonstrator treats them very differently; a CNP that sees the person's own
#   velocity learns the difference (the probe) and predicts held-out demonstrations better.
# * In the full study (five training seeds, paired Wilcoxon tests over tasks) the
#   ground-velocity CNP keeps farther from a person walking at it, enters their personal zone
#   less often, is faster past one person, and times out in far fewer crowds without more
#   intrusions; it passes sideways walkers and standing people closer, but outside their
#   personal zone.
# * The relative velocity of the world's observation also encodes the robot's own velocity,
#   and the CNP trained on it learns mostly that: faster, but with more intrusions in crowds
#   and no gain against the head-on walker. Which velocity one feeds matters.
#
# ## Exercises
#
# 1. **explore** Train the velocity-aware CNP on the SCAND-like set (`lc.local_training_set("scand",
#    ...)` has no velocities; build the rows with `lv.velocity_rows_of` on `scand_like(...)`). Does
#    the SCAND-like CNP of notebook 3c stop colliding?
# 2. **explore** Replace the velocity by the person's heading only (a unit vector). How much of the
#    effect is the direction, how much the speed?
# 3. **check** Feed the robot's own velocity as a separate input to the position-only CNP. Does it
#    reproduce the relative-velocity arm? What does that say about where its gain comes from?
# 4. **explore** Give the velocity-aware CNP the two nearest people (`k_peds=2`) and rerun the crowd
#    suite.
#    Neither `lc.train_local_cnp` nor `lv.train_velocity_cnp` accepts rows with two pedestrian
#    slots: copy `lv.build_velocity_cnp` and `lv.train_velocity_cnp` with `d_gamma` set to the wider
#    row's number of columns, and give the controller that row at run time.
