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
# # The Data-Driven Local Controller
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * build the local controller's rows $[d_{goal}, d_{ped}, \text{mask}]$ and velocity targets from
#   demonstrations;
# * train a local CNP on simulated and on SCAND-like data and draw the velocities it commands around
#   a person;
# * measure success, collision and intrusion rates on the evasive-manoeuvre suites;
# * reproduce Table 3.1 and the data-size study of Table 3.2.
#
# **Prerequisites**: [02](02_cnp_from_scratch.ipynb), [03a](03a_nav_world.ipynb) and
# [03b](03b_global_controller.ipynb). Concepts: velocity control, robot-centred coordinates.
#
# **Time**: `quick` about 8.5 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# The global controller of the thesis plans a whole path; the **local controller** (thesis
# Section 3.2.2) turns the moment's situation into a velocity command, ten times a second. It
# is a Conditional Neural Process whose input is where the current goal is, relative to the
# robot ($d_{goal}$), whose task parameter is where the nearest pedestrian is ($d_{ped}$), and
# whose output is the velocity $(v_x, v_y)$. Trained on demonstrations, it should steer around
# people the way the demonstrator did.
#
# This notebook
#
# 1. builds its training rows from the simulated SFM demonstrations and from the SCAND-like set,
#    and compares the two;
# 2. trains one CNP on each (`lfdbook.nav.local_controller`) and draws what they command around
#    a standing person;
# 3. shows the evasive manoeuvres of Section 3.3.2 — a person walking at the robot (Figure
#    3.10), across its path (Figure 3.11), a crowd (Figure 3.12) — with success, collision and
#    intrusion rates over whole suites;
# 4. reproduces Table 3.1 (SFM, CNP on simulation, CNP on SCAND-like data, Section 3.3.3) and
#    Table 3.2 (the local CNP trained on 50 to 1500 demonstrations, Section 3.3.6).

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import dataclasses
import time

import matplotlib.pyplot as plt
import numpy as np

from lfdbook.nav import local_controller as lc
from lfdbook.nav import metrics, plots, view3d
from lfdbook.nav.learning import CACHE_DIR
from lfdbook.nav.scenarios import book_suite
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import SocialNavEnv
from lfdbook.profiles import by_profile, get_profile
from lfdbook.seeding import seed_everything
from lfdbook.training import cached_model

get_profile(PROFILE)
seed_everything(SEED)
notebook_start = time.perf_counter()
recipe = lc.RECIPES[PROFILE]
n_suite = by_profile(PROFILE, smoke=3, quick=None, full=None)  # None: the whole suite
sizes = by_profile(PROFILE, smoke=(20, 40), quick=(50, 250, 500, 1000, 1500),
                   full=(50, 250, 500, 1000, 1500))
print(f"profile {PROFILE}: {recipe.n_iters} training iterations per CNP, Table 3.2 sizes "
      f"{sizes}, {'whole suites' if n_suite is None else f'{n_suite} tasks per suite'}")


def suite(name):
    tasks = book_suite(f"{name}.json")
    return tasks if n_suite is None else tasks[:n_suite]


world = SocialNavEnv()
sfm = SFMController.for_env(world)

# %% [markdown]
# ## The training rows
#
# Every time step of a demonstration gives one row
# $X = [d_{goal}, d_{ped}, \text{mask}] = [g_x - p_x,\ g_y - p_y,\ q_x - p_x,\ q_y - p_y,\ m]$
# and its target, the velocity the robot realised over the next step
# (`lfdbook.nav.demonstrations.local_dataset` with one pedestrian slot and positions only, as
# in the thesis). Two choices of ours, both in the module docstring:
#
# * $d_{goal}$ points at the **task's goal**, not at a via point a few seconds ahead on the
#   demonstrated path. A via point taken from the demonstration already bends around the
#   pedestrian, so a model trained on it would learn to chase the via point and hardly look at
#   $d_{ped}$; in Table 3.1 and Figures 3.10–3.12 the local controller drives alone towards a
#   goal 13 m away, and it must evade because of $d_{ped}$.
# * The pedestrian slot is filled only within 4 m (mask 0 beyond), in training and at control
#   time. Every simulated demonstration has a pedestrian somewhere, so without a range the
#   "nobody around" row would never be seen; the SFM demonstrator's push is negligible at
#   4 m (its force range is 0.25 m).
# * The first 4 s of every simulated run are left out (`lc.SIM_STARTUP_S`). Each SFM run starts
#   at rest and the SFM robot, with its 2.3 s relaxation time, needs several seconds to reach its
#   0.6 m/s. That is the demonstrator's inertia, not a social trait, and a controller that sees
#   only positions cannot know how long it has been moving: from those rows it learns to crawl
#   whenever the goal is far. (The world's acceleration limit still makes the robot start
#   smoothly.) The SCAND-like clips are cut from continuous driving and keep all their rows.
#   The effect of this choice is measured below.
#
# The simulated set is the 1500 SFM runs of Appendix A.2 (`lfdbook.nav.learning`); the
# SCAND-like set is 30 synthetic encounter clips, each with 12 rotated copies (Appendix A.1
# describes the same augmentation of the real clips).

# %%
rows = {data: lc.local_training_set(data, PROFILE, seed=SEED) for data in lc.LOCAL_DATA}
label = {"sim": "SFM simulation", "scand": "SCAND-like"}


def speed_by(rows_, column, edges):
    speed = np.linalg.norm(rows_.Y, axis=1)
    return np.array([speed[(column >= a) & (column < b)].mean()
                     if np.any((column >= a) & (column < b)) else np.nan
                     for a, b in zip(edges[:-1], edges[1:], strict=True)])


ped_edges = np.array([0.0, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, np.inf])
goal_edges = np.array([0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0])
traits = {}
for data, r in rows.items():
    d_ped = np.where(r.X[:, 4] > 0, np.hypot(r.X[:, 2], r.X[:, 3]), np.inf)
    d_goal = np.hypot(r.X[:, 0], r.X[:, 1])
    traits[data] = {"ped": speed_by(r, d_ped, ped_edges), "goal": speed_by(r, d_goal, goal_edges),
                    "d_goal_max": d_goal.max(), "no_ped": float(np.mean(r.X[:, 4] == 0))}
    print(f"{label[data]:15s} {len(np.unique(r.episode)):5d} runs, {len(r):7d} rows; mean speed "
          f"{np.linalg.norm(r.Y, axis=1).mean():.2f} m/s; rows without a pedestrian in range "
          f"{traits[data]['no_ped']:.0%}; largest goal distance {traits[data]['d_goal_max']:.1f} m")

fig, axes = plt.subplots(1, 2, figsize=(11, 3.5))
centres = [0.5, 1.25, 1.75, 2.25, 2.75, 3.25, 3.75, 4.5]
for data in rows:
    axes[0].plot(centres, traits[data]["ped"], "o-", label=label[data])
    axes[1].plot(0.5 * (goal_edges[:-1] + goal_edges[1:]), traits[data]["goal"], "o-",
                 label=label[data])
axes[0].set_xticks(centres, [*[f"{c:g}" for c in centres[:-1]], "none\nin range"])
axes[0].set(xlabel="distance to the nearest pedestrian [m]", ylabel="mean speed [m/s]",
            title="speed near people")
axes[1].set(xlabel="distance to the goal [m]", ylabel="mean speed [m/s]",
            title="speed along the task")
axes[0].legend()
plt.tight_layout()
plt.show()

# %% [markdown]
# The two demonstrators differ the way Section 3.3.3 describes the SCAND drivers: the
# SCAND-like driver slows down much more near people. But it also *cruises faster* away from
# them (0.6–0.85 m/s against the SFM robot's 0.6 m/s), and the SFM robot is slowed by someone
# within 4 m in most of its rows (up to five people share its arena). Keep both traits in mind
# for Table 3.1. Note also that no SFM row is as far as 13 m from its goal (the corridor tasks
# of Table 3.1 start there), since the demonstrations live in a 12 m × 12 m arena.

# %%
if PROFILE != "smoke":
    near = {data: traits[data]["ped"][1:3].mean() for data in rows}  # 1-2 m from a person
    assert near["scand"] < near["sim"] - 0.05, near

# %% [markdown]
# ## Training, and how the CNP is conditioned at control time
#
# The model is `lfdbook.models.cnp.CNMP(d_y=2, d_gamma=5, phase=NoPhase())`: an observation is a row
# with its velocity, a query is a row. The thesis' Table B.3 network (encoder 256, 384, 512;
# query network 512, 384, 256; at most 20 observations; Adam at 1e-4) costs six times longer
# per iteration on our CPU than the 128-unit network we use, with Adam at 1e-3 decaying along a
# cosine (`lc.RECIPES`); $n_{max} = 20$ as in the thesis.
#
# At control time the author's code conditioned the CNP on a single observation, "at the goal
# with zero velocity", and queried it with the current row. We do the same: the latent of
# that observation is computed once, so a control step is one pass through the query network.
# That only works if the CNP's prediction does not depend on which run its context came from.
# Trained the usual way — context and targets from the same demonstration — it does: the
# latent learns to recognise the run (the other pedestrians, the walkers' motion, how long the
# robot has been accelerating), and a context that belongs to no run, such as the goal
# observation, gives poor commands. We therefore train on **pooled** blocks: the rows of all
# runs shuffled and cut into pseudo-demonstrations of 60 rows (`lc.pooled_rows`). The CNP then
# learns the velocity as a function of the row alone, and the conditioning observation no
# longer matters. The cell below trains both variants on the simulated rows and scores them on
# 3000 training rows.

# %%
start = time.perf_counter()
controllers = {data: lc.trained_local_controller(data, PROFILE, seed=SEED)
               for data in lc.LOCAL_DATA}
grouped_recipe = dataclasses.replace(recipe, pooled=False)
grouped_model = cached_model(
    "local-cnp-sim-grouped", {"profile": PROFILE, "seed": SEED, **grouped_recipe.spec()},
    lambda: lc.train_local_cnp(rows["sim"], grouped_recipe, SEED),
    sources=["lfdbook.nav.local_controller"], cache_dir=CACHE_DIR)
print(f"trained (or loaded) three CNPs in {time.perf_counter() - start:.0f} s")

r_sim = rows["sim"]
probe = np.random.default_rng(SEED).choice(len(r_sim), min(3000, len(r_sim)), replace=False)


def rmse(controller, idx):
    return float(np.sqrt(np.mean((controller.predict_rows(r_sim.X[idx]) - r_sim.Y[idx]) ** 2)))


def own_run_rmse(model, runs):
    errs = []
    for e in runs:  # condition on 20 rows of the same run, predict all of its rows
        idx = np.flatnonzero(r_sim.episode == e)
        ctx = idx[np.linspace(0, len(idx) - 1, 20).astype(int)]
        c = lc.LocalCNPController(model, condition=(r_sim.X[ctx], r_sim.Y[ctx]))
        errs.append(np.mean((c.predict_rows(r_sim.X[idx]) - r_sim.Y[idx]) ** 2))
    return float(np.sqrt(np.mean(errs)))


runs = np.unique(r_sim.episode)[:40]  # (rows of the first 4 s left out, as in training)
scores = {"trained per run": (rmse(lc.LocalCNPController(grouped_model), probe),
                              own_run_rmse(grouped_model, runs)),
          "trained on pooled rows": (rmse(controllers["sim"], probe),
                                     own_run_rmse(controllers["sim"].model, runs))}
print("velocity RMSE [m/s] on training rows    goal observation    20 rows of the same run")
for name, (goal_obs, own) in scores.items():
    print(f"{name:32s} {goal_obs:16.3f} {own:22.3f}")
print(f"(a constant prediction: {np.sqrt(np.mean((r_sim.Y - r_sim.Y.mean(0)) ** 2)):.3f})")

# %%
if PROFILE != "smoke":
    # conditioned on the goal observation, the per-run model is clearly worse than the pooled one
    assert scores["trained per run"][0] > scores["trained on pooled rows"][0] + 0.02, scores

# %% [markdown]
# With its own run as context the per-run model predicts well, but the controller never has
# that context; with the goal observation the pooled model is far better, and it loses little
# against the per-run model's best case. Everything below uses the pooled models.
#
# The second choice, leaving out the first 4 s of every simulated run: the same recipe trained
# on all rows, on the Table 3.1 tests.

# %%
full_rows = lc.local_training_set("sim", PROFILE, seed=SEED, skip_start=0.0)
all_rows_model = cached_model(
    "local-cnp-sim-all-rows", {"profile": PROFILE, "seed": SEED, "n": len(full_rows),
                               **recipe.spec()},
    lambda: lc.train_local_cnp(full_rows, recipe, SEED),
    sources=["lfdbook.nav.local_controller"], cache_dir=CACHE_DIR)
startup_check = {}
for name, c in (("all rows", lc.LocalCNPController(all_rows_model)),
                ("first 4 s left out", controllers["sim"])):
    eps, s = lc.evaluate(c, suite("table_3_1"), env=world)
    startup_check[name] = s
    print(f"{name:20s} reached the goal {s.n_success}/{s.n_episodes}, time to goal "
          f"{s['time_to_goal']} s; command 13 m from the goal, nobody near: "
          f"{np.linalg.norm(c.velocity(np.array([0.0, 13.0, 0.0, 0.0, 0.0]))):.2f} m/s")
#
# ### Speed of one control step
#
# `LocalCNPController.velocity(row)` is one batch-1 pass of the query network with the latent
# cached (its share of the first layer folded into the bias), under `torch.inference_mode`.

# %%
ctrl = controllers["sim"]
row = ctrl.features(world.reset(options={"scenario": suite("table_3_1")[0]})[0])
for _ in range(200):
    ctrl.velocity(row)
times = []
for _ in range(by_profile(PROFILE, smoke=200, quick=2000, full=5000)):
    t0 = time.perf_counter()
    ctrl.velocity(row)
    times.append(time.perf_counter() - t0)
batched = ctrl.predict_rows(row[None])[0]
print(f"velocity(): median {np.median(times) * 1e3:.3f} ms, 95th percentile "
      f"{np.percentile(times, 95) * 1e3:.3f} ms per step; "
      f"equal to the batched prediction to {np.abs(ctrl.velocity(row) - batched).max():.1e} m/s")

# %% [markdown]
# ## What the CNPs command around a standing person
#
# A velocity field: for robot positions on a grid around a person standing at the origin, with
# the goal 8 m up the page, the arrows are the commanded velocities (colour: speed).

# %%
xs, ys = np.meshgrid(np.linspace(-2.5, 2.5, 15), np.linspace(-4.0, 3.0, 19))
pos = np.stack([xs.ravel(), ys.ravel()], axis=1)
goal = np.array([0.0, 8.0])
ped = np.zeros(2)
rel = ped - pos
seen = np.hypot(rel[:, 0], rel[:, 1]) <= lc.SENSOR_RANGE
grid_rows = np.concatenate([goal - pos, rel * seen[:, None], seen[:, None]], axis=1)
fig, axes = plt.subplots(1, 2, figsize=(10, 5))
for ax, data in zip(axes, lc.LOCAL_DATA, strict=True):
    v = controllers[data].predict_rows(grid_rows)
    speed = np.linalg.norm(v, axis=1)
    q = ax.quiver(pos[:, 0], pos[:, 1], v[:, 0], v[:, 1], speed, cmap="viridis", clim=(0, 0.8))
    ax.add_patch(plt.Circle(ped, world.ped_radius, color="C3"))
    for radius, style in zip(metrics.THESIS_ZONES, (":", "--"), strict=True):
        ax.add_patch(plt.Circle(ped, radius, fill=False, ls=style, color="C3"))
    ax.set(aspect="equal", title=f"CNP trained on {label[data]}", xlabel="x [m]")
axes[0].set_ylabel("y [m] (goal at y = 8 m)")
fig.colorbar(q, ax=axes, label="speed [m/s]", shrink=0.8)
plt.show()

lateral = {}
for data in lc.LOCAL_DATA:  # the person 1.5 m ahead, 0.2 m to the right of the robot's line
    v = controllers[data].velocity(np.array([0.0, 8.0, 0.2, 1.5, 1.0]))
    lateral[data] = v
    print(f"{label[data]:15s} person 1.5 m ahead, 0.2 m right: command ({v[0]:+.2f}, {v[1]:+.2f}) "
          "m/s")

# %% [markdown]
# The simulation-trained CNP learned the SFM's detour (its keep-right bias shows as a
# consistent side); the SCAND-like CNP slows down near the person, but its sideways command is
# weak. That is what position-only inputs make of the SCAND-like clips: when a person *crosses*
# the robot's path, the driver drifts towards the side the person came from (to pass behind
# them), so the same relative position is sometimes followed by a move towards the person and
# sometimes away from it, and the CNP's mean averages the two. The thesis names the missing
# pedestrian velocities as a limitation (Section 3.4); here it has a visible cost.
#
# ## Evasive manoeuvres (Section 3.3.2, Figures 3.10–3.12)
#
# The thesis shows single runs; we show one run of each kind and rates over the whole suites
# (`data/nav/`): 20 people walking at the robot (`crossing_vertical`), 20 walking across
# (`crossing_horizontal`) and 50 crowds of 6–10 walkers (`crowd_50`; the CNP sees only the
# nearest one). None of these situations is in the training data's single-pedestrian rows as
# such, and the simulated demonstrations had walkers while the thesis' had none. Rates: success
# (goal reached, no collision), collisions, and the mean numbers of intimate (0.5 m) and personal
# (1 m) zone entries per run.

# %%
evasive = {}
for suite_name in ("crossing_vertical", "crossing_horizontal", "crowd_50"):
    tasks = suite(suite_name)
    for name, c in (("SFM", sfm), ("CNP-sim", controllers["sim"]),
                    ("CNP-SCAND-like", controllers["scand"])):
        eps, s = lc.evaluate(c, tasks, env=world)
        evasive[suite_name, name] = (eps, s)
        print(f"{suite_name:20s} {name:15s} success {s.success_rate:5.0%}  collisions "
              f"{sum(e.collision for e in eps):2d}/{len(eps)}  IZIC {s['izic'].mean:.2f}  "
              f"PZIC {s['pzic'].mean:.2f}  closest {s['closest_distance'].mean:.2f} m")


def first_interesting(eps):
    # a successful run that came within 2 m of someone, else the first one
    for ep in eps:
        if ep.success and metrics.closest_distance(ep.robot, ep.peds) < 2.0:
            return ep
    return eps[0]


fig, axes = plt.subplots(1, 3, figsize=(15, 5.5))
for ax, (suite_name, figure) in zip(axes, (("crossing_vertical", "3.10"),
                                           ("crossing_horizontal", "3.11"),
                                           ("crowd_50", "3.12")), strict=True):
    ep = first_interesting(evasive[suite_name, "CNP-sim"][0])
    plots.plot_episode(ep, ax=ax, show_zones_at="closest", colorbar=False, legend=False,
                       title=f"Figure {figure}: {suite_name}, CNP-sim\n{ep.outcome}")
plt.tight_layout()
plt.show()

# %% [markdown]
# The Figure 3.11 run in 3-D (drag to orbit): the robot steers round the person walking
# across its path.

# %%
view3d.episode_scene(first_interesting(evasive["crossing_horizontal", "CNP-sim"][0]),
                     title="Figure 3.11: CNP-sim and a person walking across")

# %% [markdown]
# ## Table 3.1: comparison of the local controllers (Section 3.3.3)
#
# The 25 tests of `table_3_1.json`: a 13 m walk past one standing person. ADE is the deviation
# from the straight start–goal line, PL the path length, ATG the time to goal (over successful
# runs), AA the average acceleration — the thesis does not define it, so we give its magnitude
# (`avg_acceleration`) and the signed mean (`signed_avg_acceleration`) its negative SCAND value
# suggests — and PZIC the personal-zone entries (all from `lfdbook.nav.metrics`). The thesis'
# numbers in brackets.

# %%
t31 = lc.table_3_1({"SFM": sfm, "CNP-sim": controllers["sim"],
                    "CNP-SCAND-like": controllers["scand"]}, suite("table_3_1"), env=world)
print(t31.format(lc.THESIS_TABLE_3_1))
for name, s in t31.summaries.items():
    print(f"{name:15s} reached the goal {s.n_success}/{s.n_episodes}, collisions "
          f"{sum(e.collision for e in t31.episodes[name])}")

# %% [markdown]
# Where does the time go? The speed of each controller against its distance to the person, over
# the 25 runs, and the time spent within 2 m of the person against the rest of the run.

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
split = {}
for name, eps in t31.episodes.items():
    d = np.concatenate([metrics.nearest_pedestrian_distance(e.robot, e.peds) for e in eps])
    v = np.concatenate([np.linalg.norm(e.robot_vel, axis=1) for e in eps])
    edges = np.arange(0.0, 8.5, 0.5)
    mean_v = [v[(d >= a) & (d < a + 0.5)].mean() if np.any((d >= a) & (d < a + 0.5))
              else np.nan for a in edges]
    ax.plot(edges + 0.25, mean_v, "o-", ms=3, label=name)
    ok = [e for e in eps if e.success]
    near_t = [np.sum(metrics.nearest_pedestrian_distance(e.robot, e.peds) < 2.0) * e.dt
              for e in ok]
    split[name] = (np.mean(near_t) if ok else np.nan,
                   np.mean([e.num_steps * e.dt for e in ok]) - np.mean(near_t) if ok else np.nan)
ax.set(xlabel="distance to the person [m]", ylabel="mean speed [m/s]",
       title="Table 3.1 runs: speed against distance to the person")
ax.legend()
plt.show()
for name, (near_t, far_t) in split.items():
    print(f"{name:15s} successful runs: {near_t:5.1f} s within 2 m of the person, "
          f"{far_t:5.1f} s elsewhere")

# %% [markdown]
# The time to goal is averaged over the runs that reached the goal, and the SCAND-like CNP fails
# exactly the hard tests (the person close to the line), so the next cell also compares the
# controllers on the tests all three solved.

# %%
paired = [i for i in range(len(t31.episodes["SFM"]))
          if all(eps[i].success for eps in t31.episodes.values())]
atg_paired = {k: float(np.mean([eps[i].num_steps * eps[i].dt for i in paired])) if paired
              else np.nan for k, eps in t31.episodes.items()}
near_time = {k: v[0] for k, v in split.items()}
atg = {k: s["time_to_goal"].mean for k, s in t31.summaries.items()}
pzic = {k: s["pzic"].mean for k, s in t31.summaries.items()}
print("ATG over each controller's successful runs: "
      + ", ".join(f"{k} {v:.1f} s" for k, v in atg.items()))
print(f"ATG over the {len(paired)} tests all three solved: "
      + ", ".join(f"{k} {v:.1f} s" for k, v in atg_paired.items()))
print("time within 2 m of the person: " + ", ".join(f"{k} {v:.1f} s" for k, v in near_time.items()))
if PROFILE != "smoke":
    # both learned controllers are slower than SFM (quick, SEED = 1 / 2: CNP-sim by 2.7 / 5.6 s,
    # CNP-SCAND-like by 11.6 / 9.4 s; an earlier book run with SEED = 0: 8.3 and 6.1 s)
    assert atg["CNP-sim"] > atg["SFM"] + 1, atg
    assert atg["CNP-SCAND-like"] > atg["SFM"] + 1, atg
    # the human-like demonstrations: more time spent near the person, more personal-zone entries
    assert near_time["CNP-SCAND-like"] > near_time["CNP-sim"] + 2, near_time
    assert pzic["CNP-SCAND-like"] > pzic["CNP-sim"] + 0.3, pzic

# %% [markdown]
# What carries over from the thesis, and what does not:
#
# * Both CNPs take longer than the SFM, as in the thesis (34.8 and 69.9 s against 22.8 s).
# * The SCAND-like CNP lingers near the person — it spends clearly more time within 2 m of them
#   than the simulation CNP — and makes more personal-zone intrusions than the others, as the
#   thesis reports for its SCAND controller. But in our world it also **collides** in several
#   tests, where the thesis reports none: the velocity field above shows why (a weak sideways
#   command when the person stands close to the line).
# * The thesis' largest gap, the SCAND controller's ATG of twice the simulation one, does
#   **not** appear. Our SCAND-like CNP loses its time near the person but cruises faster
#   everywhere else (the synthetic driver of `lfdbook.nav.scand` cruises at 0.6–0.85 m/s and is
#   slow *only* near people; the thesis' SCAND drivers were apparently slow throughout), while
#   the simulation CNP is held back far from the person: its demonstrator, the SFM robot, had
#   someone within 4 m in nearly all of its rows, and the 13 m start lies beyond every SFM row's
#   goal distance. The checks above test the parts of the claim the data supports.
# * AA: the thesis' values (5.24, 6.51, −0.06) are far from anything a 1.5 m/s² robot can show
#   as a mean magnitude; its SCAND value is negative, so it was probably a signed mean. Our
#   signed means are close to zero for all three (every run starts at rest and ends near full
#   speed, so the signed mean is the final speed over the duration).

# %% [markdown]
# ## Table 3.2: how many demonstrations the local controller needs (Section 3.3.6)
#
# The thesis trained the local CNP on $D$ = 50, 250, 500, 1000 and 1500 demonstrations and
# counted collisions and zone intrusions in "simulated tests" it does not describe further. We
# use the 50 crowds of `crowd_50`: one standing person (Table 3.1) is too easy to separate the
# sizes, and crowds of walkers are where collisions and intrusions actually happen. The sets
# are nested (the first $D$ runs of one stream), every size gets the same training budget, and
# $D = 1500$ is the CNP-sim model above. Collisions are counted per suite (an episode ends at its
# first one), IZIC and PZIC are mean entries per run, ADE the mean deviation from the straight
# line.

# %%
t32 = lc.table_3_2(PROFILE, sizes, suite=suite("crowd_50"), seed=SEED, env=world)
collision_count = t32.extra["collision_count"]
print(f"{'D':>6s} {'collisions':>11s} {'ADE':>12s} {'IZIC':>6s} {'PZIC':>6s} {'success':>8s}"
      f" {'speed':>6s}   thesis: collisions, ADE, IZIC, PZIC")
for d in sizes:
    name = f"CNP-D{d}"
    s = t32.summaries[name]
    ref = lc.THESIS_TABLE_3_2.get(d)
    ref_text = (f"{ref['collisions']}, {ref['ade'][0]:.2f}, {ref['izic']}, {ref['pzic']}"
                if ref else "")
    speed = np.mean([metrics.path_length(e.robot) / (e.num_steps * e.dt)
                     for e in t32.episodes[name]])
    print(f"{d:6d} {collision_count[name]:11d} {str(s['ade']):>12s} {s['izic'].mean:6.2f} "
          f"{s['pzic'].mean:6.2f} {s.success_rate:8.0%} {speed:6.2f}   {ref_text}")

fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(sizes, [collision_count[f"CNP-D{d}"] for d in sizes], "o-", label="collisions")
ax.plot(sizes, [t32.summaries[f"CNP-D{d}"]["izic"].mean * len(t32.episodes[f"CNP-D{d}"])
                for d in sizes], "s--", label="intimate-zone entries (total)")
ax.set(xlabel="demonstrations D", ylabel=f"count over {len(suite('crowd_50'))} crowds",
       xscale="log", title="Table 3.2: more demonstrations, fewer collisions?")
ax.legend()
plt.show()

# %%
if PROFILE != "smoke":
    first, last = collision_count[f"CNP-D{sizes[0]}"], collision_count[f"CNP-D{sizes[-1]}"]
    assert last <= first, collision_count  # collisions do not rise with D
    pzic_d = {d: t32.summaries[f"CNP-D{d}"]["pzic"].mean for d in sizes}
    assert pzic_d[sizes[-1]] < pzic_d[sizes[0]] - 0.5, pzic_d  # fewer intrusions with more data

# %% [markdown]
# The thesis' trend — collisions at $D \le 250$, none from $D = 500$ on, fewer intrusions as $D$
# grows — is only partly visible here. The personal-zone intrusions drop from $D = 50$ to the
# larger sets, as in the thesis. Collisions do not rise with $D$, but in our runs the local
# CNP hardly ever collides in the crowds at any size: when people come close it slows down
# (the SFM demonstrations it learned from do the same), so its failures are **time-outs**
# (the world's 60 s limit), not collisions. The success rate and the mean speed (path length
# over duration) change with $D$ too, but not monotonically: the small-set CNPs are bolder,
# with more intrusions.
# ADE is large where runs time out, since a robot that wanders for 60 s strays far from the
# line. The thesis' ADE column also jumps up and down (1.12 at $D = 500$, 0.25 at 1000), so
# neither table supports a trend in ADE.

# %% [markdown]
# ### The same study in clutter
#
# The crowds never push the local CNP into a collision, so they cannot show the thesis'
# collision column. The cluttered suite of notebook 3d (`cluttered_50`: 8 to 14 people standing
# on the way, dense enough that the CNP meets states it never saw) can: here every controller
# drives straight at the task's goal, with no global plan and no failure prediction.

# %%
t32c = lc.table_3_2(PROFILE, sizes, suite=suite("cluttered_50"), seed=SEED, env=world,
                    dataset="cluttered_50")
count_c = t32c.extra["collision_count"]
print(f"{'D':>6s} {'collisions':>11s} {'IZIC':>6s} {'PZIC':>6s} {'success':>8s}"
      f"   thesis: collisions, IZIC, PZIC")
for d in sizes:
    s = t32c.summaries[f"CNP-D{d}"]
    ref = lc.THESIS_TABLE_3_2.get(d)
    ref_text = f"{ref['collisions']}, {ref['izic']}, {ref['pzic']}" if ref else ""
    print(f"{d:6d} {count_c[f'CNP-D{d}']:11d} {s['izic'].mean:6.2f} {s['pzic'].mean:6.2f} "
          f"{s.success_rate:8.0%}   {ref_text}")
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.plot(sizes, [count_c[f"CNP-D{d}"] for d in sizes], "o-", label="collisions")
ax.plot(sizes, [t32c.summaries[f"CNP-D{d}"]["pzic"].mean for d in sizes], "s--",
        label="personal-zone entries per test")
ax.set(xlabel="demonstrations D", xscale="log",
       title=f"Table 3.2 in clutter ({len(suite('cluttered_50'))} tests)")
ax.legend()
plt.show()

# %%
if PROFILE != "smoke":
    first, last = count_c[f"CNP-D{sizes[0]}"], count_c[f"CNP-D{sizes[-1]}"]
    assert last <= first, count_c  # collisions do not rise with D

# %% [markdown]
# In clutter the small set shows the thesis' failure: trained on 50 demonstrations, the CNP
# walks into people, while the larger sets stop short of them instead (few collisions, but
# many time-outs; the success column). Personal-zone entries fall as $D$ grows, as in the
# thesis. Notebook 3d measures how the failure predictor catches the states behind these
# collisions, and 3e how the whole pipeline fares in the same scenes.

# %% [markdown]
# ## Saving the tables

# %%
if PROFILE == "full":
    from pathlib import Path

    import lfdbook
    from lfdbook.results import ExperimentResult

    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    wall = time.perf_counter() - notebook_start
    ExperimentResult("table_3_1", PROFILE, [SEED], t31.rows, t31.wall_s,
                     "make reproduce (notebooks/03c_local_controller.py)").save(out)
    ExperimentResult("table_3_2", PROFILE, [SEED], t32.rows + t32c.rows,
                     t32.wall_s + t32c.wall_s,
                     "make reproduce (notebooks/03c_local_controller.py)").save(out)
    print(f"saved results/table_3_1.json and results/table_3_2.json ({wall:.0f} s so far)")
print(f"notebook ran in {time.perf_counter() - notebook_start:.0f} s")

# %% [markdown]
# ## Summary
#
# * The local controller is a CNP from the relative goal and the nearest pedestrian's relative
#   position to a velocity (`lfdbook.nav.local_controller.LocalCNPController`); one control step
#   is a single pass of its query network.
# * Conditioning it at control time on the author's single "at the goal, at rest" observation
#   works only if the CNP is trained on rows pooled across runs; trained per run, its latent
#   recognises the run and a foreign context gives poor commands.
# * The simulation-trained CNP passes a standing or a crossing person without intrusions and
#   evades with the SFM's side preference; in crowds it slows down rather than collides, and
#   some of its runs time out. Both CNPs are slower than the SFM, as in Table 3.1.
# * The SCAND-like CNP slows down near people and intrudes more, as the thesis reports; with
#   positions only it cannot tell a person it should pass behind from one it should avoid, and
#   it collides in some tests. The thesis' doubled time to goal does not carry over, because the
#   SCAND-like driver is slow only near people.
# * Table 3.2: with more demonstrations the personal-zone intrusions in crowds drop and the
#   collisions do not rise; the failures that remain are time-outs of a cautious controller.
#
# ## Exercises
#
# 1. **explore** Train the local CNP with `include_ped_velocity=True` rows (change `rows_of` in a
#    copy) and compare the SCAND-like CNP's collisions: is the missing velocity the reason it fails?
#    `lc.train_local_cnp` trains only the five-column rows; build the velocity rows with
#    `velocity_rows_of` and train them with `train_velocity_cnp` of
#    `lfdbook.chapters.local_velocity`, as [notebook 06c](06c_local_velocity.ipynb) does, which
#    answers the question for the simulated demonstrations.
# 2. **explore** Use `goal_horizon=2.0` (a via point two seconds ahead on the demonstrated path) and
#    feed the task's goal at test time. What happens to the evasive manoeuvres, and why?
# 3. **check** Condition the pooled CNP on 20 rows of one slow SCAND-like clip instead of the goal
#    observation. Does its speed change? What does that say about what the latent carries?
# 4. **explore** Give the CNP the two nearest pedestrians (`k_peds=2`) and rerun the crowd suite.
#    `lc.train_local_cnp` accepts only rows with one pedestrian slot: copy it and
#    `lc.build_local_cnp` with `d_gamma` set to the wider row's number of columns, and give the
#    controller that row at run time.
