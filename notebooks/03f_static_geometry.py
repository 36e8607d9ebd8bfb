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
# # Walls and doorways
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * measure how close a disc-shaped robot comes to wall segments and circular obstacles, and
#   use that one distance in a planner, a via-point check and a hand-over rule;
# * put walls into A\* (an occupancy grid grown by the robot's radius) and into the repulsion of
#   an Elastic Band;
# * see why a failure predictor that watches the local controller's input cannot notice a
#   wall, and what a geometric reach test adds;
# * compare controllers on the same tasks with paired tests ([exact
#   McNemar](00s_statistics.ipynb#mcnemars-test) on outcomes, Wilcoxon on distances).
#
# **Prerequisites**: notebooks 3a (the world, the SFM), 3d (failure prediction, the hand-over
# with a hysteresis) and 3e (the whole pipeline, A\* + Elastic Bands).
#
# **Time**: `quick` about 2.5 minutes (139 s) with the modules of 3e already trained, measured on
# an otherwise idle 2-core machine.
# :::
#
# The thesis' scenes hold people and nothing else, so none of its controllers ever had to keep
# off a wall. The world of this book has wall segments and circular obstacles, and a reader who
# builds a corridor meets the question at once. This notebook is this book's own: three suites
# with walls (saved in `data/nav/`), five controllers, and what each does with the walls.
#
# * **SFM**: walls are one of the forces of the Social Force Model (with a shorter wall range
#   than the people's, as the section on the SFM shows);
# * **A\* + EB**: A\* + Elastic Bands with the walls in its grid and in the band;
# * **no FP**: the pipeline of 3e with the RND only watching;
# * **RND**: the pipeline with RND failure prediction (the set-up of 3e);
# * **RND + reach**: the same with a geometric reach test that hands control to the SFM
#   while a wall is near.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np

import lfdbook
from lfdbook.chapters import static_geometry as sg
from lfdbook.nav import plots, scenarios
from lfdbook.nav.geometry import static_clearance
from lfdbook.nav.pipeline import path_is_clear, static_via_points
from lfdbook.nav.planners import OccupancyGrid
from lfdbook.nav.sfm import ROBOT_SFM, SFMController
from lfdbook.nav.world import SocialNavEnv, rollout
from lfdbook.profiles import by_profile, get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
t_start = time.perf_counter()
seeds = by_profile(PROFILE, smoke=[SEED], quick=[SEED], full=[0, 1, 2])
n_tasks = by_profile(PROFILE, smoke=3, quick=20, full=36)
suites = {name: scenarios.book_suite(f)[:n_tasks] for name, f in sg.SUITES.items()}
print(f"profile {PROFILE}: training seeds {seeds}; "
      + ", ".join(f"{len(s)} {name} tasks" for name, s in suites.items()))

# %% [markdown]
# ## The suites
#
# * **corridor** (`corridor_36.json`): the 13 m task of the thesis' suites inside a closed
#   corridor 1.6, 2.2 or 3.0 m wide, with one or two people walking towards the robot, sometimes
#   a slow one walking ahead of it (to be overtaken) and up to two standing against a wall;
# * **doorway** (`doorway_30.json`): two rooms joined by a door 1.2 to 1.6 m wide, the robot
#   going from one to the other while someone comes through the door the other way;
# * **L-hallway** (`l_hallway_30.json`): up one leg of an L 1.8 or 2.4 m wide, round the corner
#   and along the other leg, with people walking down the first leg and along the second.
#
# Every task is feasible: `scenarios.check_wall_suite` checks that the start, the goal and every
# person keep their radius plus 0.15 m from every wall, and the test file checks that the walls
# leave a way through for the robot.

# %%
fig, axes = plt.subplots(1, 3, figsize=(13, 4.6))
env = SocialNavEnv()
for ax, (name, suite) in zip(axes, suites.items(), strict=True):
    scenarios.check_wall_suite(suite)
    still = rollout(env, lambda obs, info: np.zeros(2), suite[0], max_steps=60)
    plots.plot_episode(still, ax=ax, colorbar=False, legend=False, title=name)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## One distance for everything
#
# A wall is a segment from $\mathbf a$ to $\mathbf b$ of zero thickness. The nearest point of it
# to a point $\mathbf p$ is $\mathbf a + s(\mathbf b - \mathbf a)$ with
#
# $$
# s = \operatorname{clip}\left(\frac{(\mathbf p - \mathbf a)\cdot(\mathbf b - \mathbf a)}
#     {\lVert \mathbf b - \mathbf a\rVert^2},\ 0,\ 1\right),
# $$
#
# and the *clearance* of the robot's disc of radius $r$ centred at $\mathbf p$ is
#
# $$
# c(\mathbf p) = \min\Big(\min_{\text{walls}} \lVert \mathbf p - \mathbf a - s(\mathbf b -
#   \mathbf a)\rVert,\ \min_{\text{circles}} (\lVert \mathbf p - \mathbf o\rVert - \rho)\Big) - r .
# $$
#
# $c < 0$ is a collision (the world's rule). `lfdbook.nav.geometry.static_clearance` computes it
# for many points at once; the grid of A\*, the band, the via points and the reach test all use
# it.

# %%
corridor = suites["corridor"][0]
pts = np.array([[0.0, 0.0], [0.5, 0.0], [corridor.walls[1, 0] - 0.2, 0.0]])
clr, kind = static_clearance(pts, corridor.obstacles, corridor.walls, env.robot_radius)
for p, c, k in zip(pts, clr, kind, strict=True):
    print(f"robot at ({p[0]:5.2f}, {p[1]:4.1f}): clearance {c:6.3f} m to the nearest {k}")
half = corridor.walls[1, 0]
assert np.isclose(clr[0], half - env.robot_radius) and clr[2] < 0

# %% [markdown]
# The corridor of the first task is 1.6 m wide: in its middle the robot's disc has
# $0.8 - 0.25 = 0.55$ m on each side, and 0.2 m from the wall it already overlaps it.
#
# ## A\* + Elastic Bands with walls
#
# A\* plans a point on a grid, so every obstacle is grown by the robot's radius plus a margin
# $m$ (0.2 m): a cell with centre $\mathbf x$ is occupied when $c(\mathbf x) + r \le r + m$,
# i.e. when its centre is within $r + m$ of a wall. The band's bubbles take their radius from
# the same clearance, and each wall within the influence distance $\delta$ (1 m) pushes a
# bubble away from its nearest point, with the repulsion of Quinlan and Khatib,
#
# $$
# \mathbf f_{\text{wall}} = k_r\,\big(\delta - c(\mathbf b_i)\big)_+\,
#   \frac{\mathbf b_i - \mathbf q_i}{\lVert \mathbf b_i - \mathbf q_i\rVert},
# $$
#
# $\mathbf q_i$ being the wall's point nearest to the bubble centre $\mathbf b_i$. The grid of
# the doorway task:

# %%
door = suites["doorway"][0]
(xmin, ymin), (xmax, ymax) = door.bounds
grid = OccupancyGrid.from_circles((xmin, xmax, ymin, ymax), 0.1, np.zeros((0, 2)), np.zeros(0),
                                  env.robot_radius + 0.2, walls=door.walls)
fig, ax = plt.subplots(figsize=(4.5, 5))
ax.imshow(grid.occupied.T, origin="lower", extent=(xmin, xmax, ymin, ymax), cmap="Greys",
          alpha=0.5)
for x0, y0, x1, y1 in door.walls:
    ax.plot([x0, x1], [y0, y1], "k", lw=2)
ax.plot(*door.start, "o", color="C0")
ax.plot(*door.goal, "*", color="C2", ms=12)
ax.set(title="A* grid: walls grown by r + 0.2 m", aspect="equal")
plt.show()
print(f"{grid.occupied.mean():.0%} of the cells are occupied; start free: "
      f"{grid.is_free(door.start)}, goal free: {grid.is_free(door.goal)}")
assert grid.is_free(door.start) and grid.is_free(door.goal)

# %% [markdown]
# The grey band round every wall is where the robot's centre may not go; the door stays open by
# its width less $2(r + m) = 0.9$ m.
#
# ## The pipeline among walls
#
# The learned pipeline knows no walls anywhere: the global CNP learned from scenes without any,
# the local CNP's input row holds the via point and the nearest person, and the RND scores that
# same row. A state next to a wall therefore *looks* familiar to the failure predictor, however
# unfamiliar it is to the controller. Two geometric pieces close the gap (both inactive in a
# scene without walls or obstacles, so the thesis' experiments of 3e are unchanged):
#
# 1. **via points clear of the walls**: every via point is pushed out to $r + m$ from the walls;
#    if the polyline from the robot through the via points still crosses a wall (the global CNP
#    plans straight through the corner of the L), the via points follow the static map's A\*
#    route instead; the people remain the local controller's business;
# 2. **the reach test** (`static_reach`, 0.4 m): while $c(\mathbf p) < 0.4$ m the SFM drives,
#    through a hysteresis like that of the failure predictor: on below 0.4 m, off after ten
#    steps (1 s) above 0.6 m. A robot at its top speed of 1 m/s needs $v^2 / 2a = 0.33$ m to
#    stop at its 1.5 m/s² limit; 0.4 m leaves a little more. With it comes a **braking
#    limit**: whoever drives, the commanded speed towards the nearest surface $\mathbf n$ is
#    capped,
#
#    $$
#    -\mathbf v \cdot \mathbf n \le 0.7 \sqrt{2 a\, c(\mathbf p)} ,
#    $$
#
#    the speed from which the robot can still stop before touching it (0.7 leaves room for the
#    control period). The SFM's wall force alone comes too late when the local CNP hands over
#    at speed, heading for the wall.
#
# The global CNP's plan for the L-hallway and the via points the pipeline drives to:

# %%
modules = sg.pipeline_modules(PROFILE, SEED)
hall = suites["L-hallway"][0]
plan = modules["planner"].plan(hall.start, hall.goal, hall.ped_pos).mean
path = np.vstack([hall.start, plan])
vias, routed = static_via_points(path, 1.5, hall.goal, hall.obstacles, hall.walls,
                                 env.robot_radius, 0.2)
fig, ax = plt.subplots(figsize=(5, 5))
for x0, y0, x1, y1 in hall.walls:
    ax.plot([x0, x1], [y0, y1], "k", lw=2)
ax.plot(path[:, 0], path[:, 1], "--", color="0.5", label="global CNP")
ax.plot(vias[:, 0], vias[:, 1], "o-", color="C0", label="via points")
ax.set(aspect="equal", title=f"L-hallway: routed on the static map: {routed}")
ax.legend(loc="lower right")
plt.show()
via_clear = path_is_clear(np.vstack([hall.start, vias]), hall.obstacles, hall.walls, 0.25)
print(f"CNP plan clear of the walls: {path_is_clear(path, hall.obstacles, hall.walls, 0.25)}; "
      f"via points clear: {via_clear}")
assert via_clear

# %% [markdown]
# ## The SFM's wall range
#
# The SFM pushes the robot off a wall with $A e^{-c/\lambda}$ ($A$ = 6.4 m/s², the people's
# $\lambda$ = 0.25 m, Table B.1) and pulls it towards its goal with at most $v_0 / \tau$ =
# 0.6 / 2.3 = 0.26 m/s². Heading straight at a wall the robot stops where the two balance,
#
# $$
# c^\ast = \lambda \ln \frac{A \tau}{v_0} ,
# $$
#
# 0.8 m with the people's range: the robot cannot even enter a corridor much narrower than 2 m,
# since the ends of the walls beside the entrance push it back. The book's robot SFM among walls
# (`sg.SFM_WALLS`) keeps everything of `ROBOT_SFM` but $\lambda$ = 0.1 m ($c^\ast$ = 0.32 m; at
# contact the wall still pushes with 6.4 m/s², more than the robot's 1.5 m/s² braking). It is
# the SFM controller below and the pipelines' fallback. Both ranges on the corridor suite:

# %%
corridor_tasks = suites["corridor"]
widths = np.array([2 * sc.walls[1, 0] for sc in corridor_tasks])
by_range = {}
for name, params in (("people's range 0.25 m", ROBOT_SFM), ("SFM_WALLS, 0.1 m", sg.SFM_WALLS)):
    ok = np.array([rollout(env, SFMController.for_env(env, params), sc).success
                   for sc in corridor_tasks])
    by_range[name] = {w: float(ok[widths == w].mean()) for w in np.unique(widths)}
    print(f"{name:22s} success by corridor width: "
          + ", ".join(f"{w:.1f} m {r:.2f}" for w, r in by_range[name].items()))
lambda_star = {lam: lam * np.log(6.4 * 2.3 / 0.6) for lam in (0.25, 0.1)}
print("balance distance c*: " + ", ".join(f"lambda {k} m -> {v:.2f} m"
                                          for k, v in lambda_star.items()))

# %% [markdown]
# On its own the SFM fails in the 1.6 m corridors with either range and in most of the 2.2 m
# ones: its failures there are face-offs with people coming the other way, where neither side
# gives way, and the shorter range does not help with those. What the shorter range is for is
# the fallback: near walls the pipeline hands control to the SFM, which must then go where the
# via points lead, and with the people's range it stops $c^\ast$ = 0.8 m short of anything in
# its way, door posts included (the middle of a 1.2 m door is 0.35 m from each post).
#
# ## Five controllers on the three suites
#
# `sg.run_grid` runs every controller on every task of every suite, the pipelines once per
# training seed (one job per method, seed and suite for `lfdbook.runner.run_jobs`, serial
# here). Per episode it keeps the metrics of 3e, how the episode ended (a collision with a
# person, a wall or an obstacle ends it), the smallest clearance to a wall, and for the
# pipelines the share of steps the SFM drove and the share it drove because of the reach test.

# %%
grid_runs = sg.run_grid(PROFILE, seeds, n_tasks)
summary = {m: {s: sg.summarise(grid_runs[m][s]) for s in suites} for m in sg.METHODS}
cols = ("success", "pedestrian_collision", "wall_collision", "obstacle_collision",
        "closest_distance", "static_clearance", "pzic")
head = ("success", "ped coll", "wall coll", "obst coll", "closest [m]", "wall clr [m]", "PZIC")
print(f"{'suite':10s}{'method':13s}{'runs':>5s}" + "".join(f"{h:>12s}" for h in head)
      + f"{'SFM share':>11s}{'by reach':>10s}")
for s in suites:
    for m in sg.METHODS:
        row = summary[m][s]
        share = (f"{row['fallback_fraction']:11.0%}{row['reach_fraction']:10.0%}"
                 if "fallback_fraction" in row else "")
        print(f"{s:10s}{m:13s}{row['n']:5d}" + "".join(f"{row[c]:12.2f}" for c in cols) + share)
print("success and collisions: share of runs; closest distance (to a person), smallest wall "
      "clearance and personal-zone entries: means per run; SFM share: steps the SFM drove, "
      "by reach: steps it drove because a wall was within reach")

# %% [markdown]
# What the table shows (our `quick` and `full` runs; the checks at the end test the main
# points):
#
# * **A\* + EB** never touches a wall and reaches every goal: the walls are in its grid, so its
#   path runs at least $r + m$ from them, and in the band, which keeps it off them while it
#   swerves round people. It passes people closer than the pipelines do, as in 3e.
# * **The pipeline without the reach test** (no FP and RND) hits a wall in most runs, and in
#   nearly every L-hallway run: the local CNP cuts the corners towards its via points and
#   swerves round people without regard to the walls. The RND does hand over to the SFM for
#   part of the steps (its SFM share), but for the people it sees, never for a wall: its input
#   row has none.
# * **With the reach test** (and its braking limit) no run hits a wall or a person; the SFM
#   drives most of each run in the corridors and the L, where a wall is nearly always within
#   reach. Its failures are all time-outs: no collision ends its runs.
# * **The SFM alone** never collides either, but it has no plan: it heads straight for its goal
#   and stands at the wall between, so it reaches no goal round the L's corner and only some of
#   those behind the door (the ones it happens to face through the door).
#
# ## Paired tests
#
# The same tasks for every controller, so the tests pair them: the exact McNemar test on "the
# run ended in a collision" (pairs: task and training seed; a deterministic controller's run is
# paired with each seed's), and the Wilcoxon signed-rank test on the smallest wall clearance per
# task (averaged over the seeds first, so that the tasks are the independent units, as in 3e).

# %%
pairs = (("RND + reach", "no FP"), ("RND + reach", "RND"), ("RND + reach", "A*+EB"),
         ("A*+EB", "SFM"))
tests = {}
print(f"{'suite':10s}{'a vs b':24s}{'coll a/b only':>14s}{'McNemar p':>11s}"
      f"{'clr a - b [m]':>14s}{'Wilcoxon p':>11s}")
for s in suites:
    for a, b in pairs:
        t = tests[(s, a, b)] = sg.paired_tests(grid_runs[a][s], grid_runs[b][s])
        c, w = t["collision"], t["static_clearance"]
        print(f"{s:10s}{a + ' vs ' + b:24s}{f'{c.a_only}/{c.b_only}':>14s}{c.pvalue:11.2g}"
              f"{w.mean_diff:14.3f}{w.pvalue:11.2g}")

# %% [markdown]
# "coll a/b only" counts the discordant pairs: runs in which only the first controller
# collided, and runs in which only the second did; McNemar's test looks at nothing else. With
# thirty-odd tasks a difference of a handful of collisions is not significant on its own; the
# clearance differences, which every task contributes to, are.
#
# ## Paths
#
# One task of each suite, every controller's path on it (people drawn for the first method,
# their paths in each method's colour, dotted):

# %%
fig, axes = plt.subplots(1, 3, figsize=(15, 6.5))
for ax, s in zip(axes, suites, strict=True):
    rows = {m: grid_runs[m][s][0] for m in sg.METHODS}
    pick = next((i for i in range(len(rows["no FP"]))
                 if rows["no FP"][i]["wall_collision"]), 0)
    plots.compare_paths({m: rows[m][pick]["episode"] for m in sg.METHODS}, ax=ax)
    ax.set_title(f"{s}, task {pick}")
plt.tight_layout()
plt.show()

# %% [markdown]
# The task shown is the first one on which the pipeline without the reach test hit a wall
# (task 0 otherwise). A\* + EB keeps its distance from the walls and cuts the L-hallway's
# corner at $r + m$; the pipeline with the reach test follows the same via points as the ones
# without, but where they run into a wall its SFM takes over and keeps off it; the SFM alone
# stops where a wall stands between it and its goal.
#
# ## Checks

# %%
def rate(m, key):
    return max(summary[m][s][key] for s in suites)


static_hits = {m: rate(m, "wall_collision") + rate(m, "obstacle_collision") for m in sg.METHODS}
claim_astar = static_hits["A*+EB"] == 0.0
claim_reach = static_hits["RND + reach"] == 0.0
print("largest wall + obstacle collision rate over the suites: "
      + ", ".join(f"{m} {v:.2f}" for m, v in static_hits.items()))
print(f"A* + EB never hits a wall: {claim_astar}; the pipeline with the reach test never hits a "
      f"wall: {claim_reach}")
assert set(summary) == set(sg.METHODS) and all(summary[m][s]["n"] == len(suites[s])
                                               * (len(seeds) if m in sg.LEARNED else 1)
                                               for m in sg.METHODS for s in suites)
if PROFILE != "smoke":
    assert claim_astar, "A* + EB hit a wall"
    assert claim_reach, "the pipeline with the reach test hit a wall"
    assert static_hits["no FP"] > 0, "the wall-blind pipeline no longer hits walls"
    assert all(summary["A*+EB"][s]["success"] >= 0.8 for s in suites)

# %%
if PROFILE == "full":
    from lfdbook.book.harness import RESULTS_DIR
    from lfdbook.results import ExperimentResult, ResultRow

    wall_time = time.perf_counter() - t_start
    rows_out = []
    for m in sg.METHODS:
        for s in suites:
            row = summary[m][s]
            for key in cols + ("collision",):
                if np.isfinite(row[key]):  # rates and means ± std over the pooled episodes
                    rows_out.append(ResultRow(
                        m, sg.SUITES[s][:-5], key, row[key], row[f"{key}_std"], row["n"],
                        statistic="rate" if key == "success" or key.endswith("collision")
                        else "mean", spread_kind="std_over_tests"))
    for m, ok in (("A*+EB", claim_astar), ("RND + reach", claim_reach)):
        rows_out.append(ResultRow.single(m, "wall_suites", "claim", ok, statistic="claim",
                                         n=len(seeds)))
    for (s, a, b), t in tests.items():
        rows_out.append(ResultRow.single(f"{a} vs {b}", sg.SUITES[s][:-5],
                                         "mcnemar_p_collision", t["collision"].pvalue,
                                         statistic="p_value", n=t["collision"].n))
        rows_out.append(ResultRow.single(f"{a} vs {b}", sg.SUITES[s][:-5],
                                         "wilcoxon_p_static_clearance",
                                         t["static_clearance"].pvalue, statistic="p_value",
                                         n=t["static_clearance"].n))
    ExperimentResult("static_geometry", PROFILE, seeds, rows_out, wall_time,
                     "make reproduce (notebooks/03f_static_geometry.py)").save(RESULTS_DIR)
    print("saved results/static_geometry.json")

# %% [markdown]
# ## Summary
#
# * One clearance, the distance from the robot's disc to the nearest wall segment or circle,
#   serves the A\* grid, the Elastic Band, the via points and the reach test.
# * A\* + Elastic Bands with walls in its grid and in its band keeps off the walls in corridors,
#   doorways and an L-hallway.
# * The learned pipeline's failure predictor cannot see walls: its input row holds the via point
#   and the nearest person. Via points kept clear of the walls (and routed on the static map
#   where the global CNP plans through one) and a geometric reach test that hands control to
#   the SFM near walls make it safe; without the reach test it hits walls.
# * The thesis' experiments have no walls, and both additions are inactive there: Figures 3.13
#   and 3.15 of notebook 3e are unchanged.
#
# ## Exercises
#
# 1. **check** Compute by hand the clearance of the robot at (0.3, 0) to a wall from (0.5, -1)
#    to (0.5, 1), and compare with `static_clearance`.
# 2. **explore** Halve and double `sg.STATIC_REACH`. How do the SFM's share of the steps and the
#    closest distance to people change in the 1.6 m corridors?
# 3. **explore** Give A\* + EB a margin of 0 (`AStarElasticBands(env, inflation=0.0)`). Where does
#    it first touch a wall, and why does the band alone not prevent it?
# 4. **research** Add the distance and direction of the nearest wall to the local CNP's input
#    row and train it on SFM demonstrations in corridors. Does the RND then flag the states
#    near walls by itself, so that the reach test becomes unnecessary?

# %%
print(f"notebook wall time {time.perf_counter() - t_start:.1f} s ({lfdbook.__version__})")
