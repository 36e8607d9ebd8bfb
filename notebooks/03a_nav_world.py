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
# # The social-navigation world
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * run the social-navigation world through the Gymnasium interface and read its observation;
# * say which forces of the Social Force Model move the pedestrians and the SFM robot;
# * compute the chapter's metrics (success, closest distance, zone intrusions, speed changes) for an
#   episode;
# * compare the SFM controller with A\* + Elastic Bands on random scenes, with a significance test;
# * generate the simulated SFM and the SCAND-like demonstrations.
#
# **Prerequisites**: the tour ([00](00_tour.ipynb)) and the statistics primer
# ([00s](00s_statistics.ipynb)). Concepts: a holonomic robot, forces integrated step by step,
# Gymnasium's `reset`/`step`.
#
# **Time**: `quick` about 4 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# Chapter 3 of the thesis teaches a mobile robot to move among people the way people do, from
# demonstrations. The thesis ran its experiments in CoppeliaSim with a Robotino robot. This book
# replaces that simulator by a small, seeded 2-D world that runs anywhere in milliseconds:
#
# * a holonomic disc robot with speed and acceleration limits, pedestrians moved by the **Social
#   Force Model** (SFM, Helbing & Molnár 1995), optional obstacles, a goal — as a Gymnasium
#   environment (`lfdbook/SocialNav-v0`);
# * the **metrics** every comparison in the chapter uses, each defined once
#   (`lfdbook.nav.metrics`);
# * the two **classical controllers** the learned ones are measured against: the SFM itself, as a
#   hand-crafted reactive controller, and **A\* + Elastic Bands**;
# * the **demonstrations**: simulated SFM runs (thesis Appendix A.2) and a SCAND-like set that
#   imitates the traits of the real human-driven data (Appendix A.1).
#
# The learned CNP controllers come in the next notebook.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import lfdbook.nav  # noqa: F401  (registers lfdbook/SocialNav-v0)
from lfdbook.evaluation import stats
from lfdbook.nav import demonstrations, local_controller, metrics, plots, scand, scenarios, view3d
from lfdbook.nav.baselines import AStarElasticBands
from lfdbook.nav.sfm import PEDESTRIAN_SFM, ROBOT_SFM, SFMController, social_forces
from lfdbook.nav.world import Scenario, observation_layout, rollout
from lfdbook.profiles import by_profile
from lfdbook.seeding import seed_everything

rng = seed_everything(SEED)
n_random = by_profile(PROFILE, smoke=30, quick=1000, full=1000)
n_demos = by_profile(PROFILE, smoke=40, quick=300, full=1500)
print(f"profile {PROFILE}: {n_random} random static scenes, {n_demos} SFM demonstrations")

# %% [markdown]
# ## The world
#
# `gymnasium.make("lfdbook/SocialNav-v0")` gives the world behind the standard Gymnasium
# interface. The action is a desired velocity; the world clips it to the robot's speed limit and
# limits its change per step by the acceleration limit. The observation holds the robot's
# position, velocity and goal and the $K$ nearest pedestrians relative to the robot, padded with a
# mask; `info` carries the full state, which is what the metrics need.

# %%
env = gym.make("lfdbook/SocialNav-v0")
obs, info = env.reset(seed=SEED)
world = env.unwrapped
print(f"dt = {world.dt} s, speed limit {world.max_speed} m/s, acceleration limit "
      f"{world.max_accel} m/s², robot radius {world.robot_radius} m, pedestrian radius "
      f"{world.ped_radius} m")
print("observation layout:", {k: (s.start, s.stop) for k, s in observation_layout().items()})
print(f"this scenario: start {info['robot_pos']}, goal {info['goal']}, "
      f"{len(info['ped_pos'])} pedestrians ({int(info['ped_static'].sum())} standing)")

# %% [markdown]
# ## The Social Force Model
#
# Each agent is pulled towards its goal (its velocity relaxes to the desired velocity within the
# relaxation time $\tau$) and pushed away from every other agent by a force that decays
# exponentially with the distance between their bodies, $A\,e^{(r_i + r_j - d_{ij})/B}$. The
# thesis' Table B.1 fixes $\tau = 2.3$ s, $A = 6.40$, $B = 0.25$ m and a top speed of 2.5 m/s;
# `lfdbook.nav.sfm.SFMParams` documents every other value and who chose it.
#
# The plot shows the force field an agent walking to the right would feel around two people.

# %%
xs, ys = np.meshgrid(np.linspace(-3, 3, 25), np.linspace(-2, 2, 17))
probe = np.stack([xs.ravel(), ys.ravel()], axis=1)
people = np.array([[0.0, 0.4], [1.2, -0.6]])
force = social_forces(probe, np.zeros_like(probe), probe + [10.0, 0.0], PEDESTRIAN_SFM,
                      others_pos=people)
# the probes are agents too and repel each other; forces add up, so the difference between the
# call with the two people and the call without them is the people's repulsion alone
force -= social_forces(probe, np.zeros_like(probe), probe + [10.0, 0.0], PEDESTRIAN_SFM)
fig, ax = plt.subplots(figsize=(7, 4))
mag = np.linalg.norm(force, axis=1)
ax.quiver(probe[:, 0], probe[:, 1], force[:, 0], force[:, 1], mag, cmap="viridis")
for p in people:
    ax.add_patch(plt.Circle(p, PEDESTRIAN_SFM.radius, color="C3"))
ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]",
       title="repulsion from two standing people (arrows: force, colour: magnitude)")
plt.show()

# %% [markdown]
# ### The SFM as the robot's controller
#
# The same model drives the robot when it serves as the hand-crafted reactive controller (and as
# the demonstrator of Appendix A.2). With only the Table B.1 terms, a pedestrian walking straight
# at the robot just pushes it backwards; the robot's version therefore adds two documented extras,
# anticipation of the closest approach and a keep-right bias (`ROBOT_SFM`). A head-on encounter:

# %%
controller_sfm = SFMController.for_env(world)
head_on = Scenario(start=(-5.0, 0.0), goal=(5.0, 0.0), ped_pos=[(5.0, 0.05)],
                   ped_goals=[(-5.0, 0.0)], ped_static=[False])
ep_head_on = rollout(world, controller_sfm, head_on)
d_head_on = metrics.nearest_pedestrian_distance(ep_head_on.robot, ep_head_on.peds)
print(f"robot SFM: desired speed {ROBOT_SFM.desired_speed} m/s, anticipation "
      f"{ROBOT_SFM.anticipation_time} s, side bias {ROBOT_SFM.side_bias}")
print(f"success {ep_head_on.success}, closest centre distance {d_head_on.min():.2f} m "
      f"(bodies touch at {world.robot_radius + world.ped_radius:.2f} m)")
assert ep_head_on.success and d_head_on.min() > world.robot_radius + world.ped_radius

# %%
fig, axes = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [1.4, 1]})
plots.plot_episode(ep_head_on, ax=axes[0], show_zones_at="closest")
plots.plot_distance_to_people(ep_head_on, ax=axes[1])
plt.show()

# %% [markdown]
# ## Metrics
#
# Every number in this chapter comes from `lfdbook.nav.metrics`, which fixes one convention per
# metric (the thesis names them but gives no formulas): path length (PL), time to goal (ATG),
# average acceleration (AA) as a magnitude *and* as the signed mean the thesis' negative values
# suggest, jerk, the deviation from the straight start–goal line (ADE, at equal fractions of the
# path), the closest centre distance, and the counts and durations of intrusions into the
# intimate and personal zones (entries, i.e. rising edges, into $d_t < R$). The zone radii are a
# parameter: the thesis' 0.5 / 1.0 m by default, Hall's 0.45 / 1.2 m on request.

# %%
for name, zones in (("thesis 0.5 / 1.0 m", metrics.THESIS_ZONES),
                    ("Hall 0.45 / 1.2 m", metrics.HALL_ZONES)):
    m = metrics.metrics_of_episode(ep_head_on, zones=zones).as_dict()
    print(f"{name:18s} " + ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}"
                                      for k, v in m.items()))

# %% [markdown]
# ## Scenario suites
#
# Each experiment of the chapter runs on a fixed, seeded suite of tasks, saved as JSON under
# `data/nav/` so that every controller faces exactly the same scenes (`lfdbook.nav.scenarios`):
# 1000 random scenes among standing people (Figure 3.9), the 25 tests of Table 3.1, 50 cluttered
# scenes (Figure 3.15), crowds (Figure 3.12) and people crossing the robot's path vertically and
# horizontally (Figures 3.10, 3.11). The thesis leaves most of their details open; the module's
# docstrings state what this book chose.

# %%
suites = {name: scenarios.book_suite(f"{name}.json") for name in (
    "random_static_1000", "table_3_1", "cluttered_50", "crowd_50", "crossing_vertical",
    "crossing_horizontal")}
for name, suite in suites.items():
    peds = [sc.num_peds for sc in suite]
    print(f"{name:20s} {len(suite):5d} tasks, {min(peds)}-{max(peds)} pedestrians")

examples = {name: rollout(world, controller_sfm, suite[0]) for name, suite in suites.items()}
fig = plots.plot_episodes(examples, ncols=3)
plt.show()

# %% [markdown]
# ## The classical controllers on 1000 random scenes
#
# The SFM controller reacts to the forces of the moment. **A\* + Elastic Bands** plans: A\* finds a
# shortest path on an occupancy grid in which every pedestrian is inflated by the robot's radius
# and a margin, and an elastic band (Quinlan & Khatib 1993) — a chain of free-space bubbles —
# keeps deforming that path away from the people and contracting it, while the robot follows it.
# Both drive the same world and are scored with the same metrics. (A\* + EB drives at the world's
# speed limit of 1 m/s; the SFM robot's desired speed is 0.6 m/s, close to the thesis' SFM row of
# Table 3.1, so compare their times to goal with that in mind.) The success rates are compared
# with a two-proportion z-test, the path lengths with
# [Welch's t-test](00s_statistics.ipynb#welchs-t-test) and Hedges' g.

# %%
random_suite = suites["random_static_1000"][:n_random]
controllers = {"SFM": controller_sfm, "A* + EB": AStarElasticBands(world)}
results = {}
for name, controller in controllers.items():
    start = time.perf_counter()
    episodes = [rollout(world, controller, sc) for sc in random_suite]
    results[name] = episodes
    summary = metrics.aggregate([metrics.metrics_of_episode(ep) for ep in episodes])
    print(f"{name:8s} {summary.n_success}/{summary.n_episodes} reached the goal "
          f"({summary.success_rate:.1%}), {sum(ep.collision for ep in episodes)} collisions, "
          f"time to goal {summary['time_to_goal']}, PL {summary['path_length']}, "
          f"PZIC {summary['pzic']}  [{time.perf_counter() - start:.0f} s]")

n = len(random_suite)
successes = {k: sum(ep.success for ep in v) for k, v in results.items()}
z = stats.two_proportion_z_test(successes["A* + EB"], n, successes["SFM"], n)
print(f"success A* + EB vs SFM: z = {z.z:.2f}, p = {z.pvalue:.3g}")
both = [i for i in range(n) if results["SFM"][i].success and results["A* + EB"][i].success]
pl = {k: [metrics.path_length(v[i].robot) for i in both] for k, v in results.items()}
t = stats.welch_t_test(pl["A* + EB"], pl["SFM"])
print(f"path length on the {len(both)} scenes both solved: A* + EB {np.mean(pl['A* + EB']):.2f} m,"
      f" SFM {np.mean(pl['SFM']):.2f} m (Welch p = {t.pvalue:.3g}, Hedges' g = {t.hedges_g:.2f})")
astar_ok = sum(ep.success and not ep.collision for ep in results["A* + EB"])
if PROFILE != "smoke":
    assert astar_ok >= 0.95 * n, astar_ok  # >= 95 % of tasks reached, no collision

# %%
i = next(i for i in range(n) if results["SFM"][i].success)
plots.compare_paths({k: v[i] for k, v in results.items()})
plt.show()

# %% [markdown]
# ## Table 3.1, the SFM row
#
# Table 3.1 of the thesis compares the local controllers on 25 tests, each a 13 m walk past one
# standing person. The SFM is its first row; the learned controllers join it in the next
# notebook. The thesis does not define AA: we report the magnitude convention
# (`avg_acceleration`) and the signed one next to it.

# %%
table_suite = suites["table_3_1"]
table = local_controller.table_3_1({"SFM": controller_sfm}, table_suite, env=world)
table_eps, table_summary = table.episodes["SFM"], table.summaries["SFM"]
thesis_sfm = {k: v[0] for k, v in local_controller.THESIS_TABLE_3_1["SFM"].items()}
print(f"SFM on the {len(table_eps)} Table 3.1 tests: {table_summary.n_success} reached the goal "
      f"[{table.wall_s:.1f} s]")
print(f"{'metric':26s} {'this book':>16s} {'thesis':>8s}")
for key in ["ade", "path_length", "time_to_goal", "avg_acceleration",
            "signed_avg_acceleration", "pzic", "izic", "closest_distance"]:
    print(f"{key:26s} {str(table_summary[key]):>16s} {thesis_sfm.get(key, ''):>8}")

# %% [markdown]
# The whole of Table 3.1, with the learned controllers beside this row, is computed (and saved
# to `results/table_3_1.json`) by notebook 03c.

# %% [markdown]
# ## Demonstrations
#
# ### Simulated (Appendix A.2)
#
# The thesis recorded 1500 runs of the SFM controller with random starts, goals and one or
# several standing or walking pedestrians. `simulate_sfm_demonstrations` does the same in this
# world and keeps only successful runs (a run that times out is replaced by a new scene, so the
# set stays deterministic under the seed). Two datasets come out of it: the **global
# controller's** (normalised time → position, given start, goal and pedestrians as the context)
# and the **local controller's** (relative goal and nearest pedestrians → velocity, one sample per
# time step).

# %%
start = time.perf_counter()
sfm_demos = demonstrations.simulate_sfm_demonstrations(n_demos, seed=SEED)
gen_s = time.perf_counter() - start
discarded = sfm_demos.info["discarded_timeout"] + sfm_demos.info["discarded_collision"]
print(f"{len(sfm_demos.robot)} demonstrations in {gen_s:.1f} s ({discarded} failed runs "
      f"replaced: {sfm_demos.info['discarded_timeout']} time-outs, "
      f"{sfm_demos.info['discarded_collision']} collisions)")
global_set = demonstrations.global_dataset(sfm_demos)
local_set = demonstrations.local_dataset(sfm_demos)
print(f"global dataset: Y {global_set.Y.shape}, context {global_set.context.shape}")
print(f"local dataset: X {local_set.X.shape}, Y {local_set.Y.shape}")
print(local_set.describe())

fig, ax = plt.subplots(figsize=(5, 5))
for k in range(min(40, len(global_set.Y))):
    ax.plot(global_set.Y[k, :, 0], global_set.Y[k, :, 1], lw=0.8)
ax.set(aspect="equal", title="40 demonstrations in the start frame", xlabel="x [m]",
       ylabel="y [m]")
plt.show()

# %% [markdown]
# ### SCAND-like (Appendix A.1)
#
# The thesis also trained on 30 encounters cut from SCAND, a dataset of a teleoperated robot on a
# university campus: annotated sparsely by hand, interpolated, turned into the robot's frame and
# augmented by rotations. SCAND's recordings are far too large to ship or download here, so the
# book generates a **synthetic, SCAND-like** set whose demonstrator behaves as the thesis
# describes the human driver — slower near people, an early and gradual swerve, few speed
# changes — and passes it through the same processing (sparse noisy annotation, interpolation,
# egocentric frame, rotations). `lfdbook.nav.scand.load_scand_csv` reads real SCAND-derived
# trajectories in a documented CSV format instead, for readers who have them.
#
# The traits below are measured on both sets with the same definitions.

# %%
scand_set = scand.scand_like_set(30, seed=SEED)
sfm_30 = sfm_demos.subset(range(min(30, len(sfm_demos.robot))))
traits = {"SFM": scand.set_traits(sfm_30), "SCAND-like": scand.set_traits(scand_set)}
keys = ["mean_speed_near", "mean_speed_far", "speed_changes", "divergence_onset_distance",
        "max_lateral_deviation", "closest_distance"]
print(f"{'trait':28s} {'SFM':>14s} {'SCAND-like':>14s}")
for key in keys:
    a, b = (np.nanmean(traits[s][key]) for s in traits)
    sa, sb = (np.nanstd(traits[s][key]) for s in traits)
    print(f"{key:28s} {a:8.3f} ± {sa:4.2f} {b:8.3f} ± {sb:4.2f}")

fig, axes = plt.subplots(1, 3, figsize=(12, 3))
for ax, key, label in zip(axes, ["mean_speed_near", "speed_changes", "divergence_onset_distance"],
                          ["speed within 2 m of people [m/s]", "speed changes per run",
                           "distance when the swerve starts [m]"], strict=True):
    ax.boxplot([traits["SFM"][key], traits["SCAND-like"][key]])
    ax.set_xticks([1, 2], ["SFM", "SCAND-like"])
    ax.set_title(label, fontsize=9)
plt.show()

near = {s: np.nanmean(traits[s]["mean_speed_near"]) for s in traits}
changes = {s: np.nanmean(traits[s]["speed_changes"]) for s in traits}
if PROFILE != "smoke":
    # the thesis' observations (Section 3.3.3): the human-driven data is slower near people and
    # changes speed less often than the SFM; margins from real runs (seeds 0-4)
    assert near["SFM"] - near["SCAND-like"] > 0.05, near
    assert changes["SFM"] - changes["SCAND-like"] > 1.0, changes

# %% [markdown]
# ## An episode in 3-D
#
# The same recorded head-on encounter as an animated meshcat scene (drag to orbit; the page works
# offline).

# %%
scene = view3d.episode_scene(ep_head_on, title="head-on encounter, SFM controller")
scene

# %% [markdown]
# ## Summary
#
# * `lfdbook/SocialNav-v0` is a seeded 2-D world with an SFM crowd; `rollout` records an episode
#   that `lfdbook.nav.metrics` scores with one documented convention per metric.
# * The SFM with the thesis' Table B.1 parameters needs two extras (anticipation and a side bias)
#   before it can pass a person walking straight at the robot.
# * A\* + Elastic Bands plans around standing people and solves the random static scenes; it is the
#   planner the learned global controller is compared with in the next notebook.
# * The simulated SFM demonstrations and the SCAND-like set differ the way the thesis reports:
#   the human-like driver is slower near people and changes speed less often.
#
# ## Exercises
#
# 1. **explore** Set `peds_react_to_robot=False` in `SocialNavEnv` and rerun the head-on encounter.
#    What happens to the closest distance, and why is that the harder test for a robot?
# 2. **check** Compute the personal-zone intrusions of the 1000 random runs with
#    `zones=metrics.HALL_ZONES`. Which controller's ranking changes, if any?
# 3. **explore** Raise the A\* inflation margin (`AStarElasticBands(world, inflation=0.5)`). How do
#    success, path length and closest distance trade off?
# 4. **check** The SFM robot slows down near people too. Which term of the model does that, and why
#    does the SCAND-like driver still differ from it in the number of speed changes?
