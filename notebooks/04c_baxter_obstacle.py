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
# # 4c · CNEP on a simulated Baxter: obstacle avoidance
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * build a MuJoCo scene around the Baxter model and record scripted demonstrations through inverse
#   kinematics;
# * train a CNMP and a CNEP with equal parameter counts in joint space and in task space;
# * condition on many starts, execute each prediction with a PID via-point controller and let
#   MuJoCo's collision detection judge it;
# * report a collision rate with a Wilson interval and compare two models with a paired test
#   (McNemar).
#
# **Prerequisites**: [02](02_cnp_from_scratch.ipynb) (the PID via point),
# [04a](04a_cnep_from_scratch.ipynb) (CNEP), [00s](00s_statistics.ipynb) (Wilson intervals,
# McNemar's test). Concepts: forward and inverse kinematics.
#
# **Time**: `quick` about 2 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# Notebooks 04a and 04b showed on toy curves that a CNMP, asked for a trajectory where two
# modes of the data are equally plausible, answers with something between them, while CNEP's
# gate commits to one expert and so to one mode. Thesis Section 4.4.5.1 shows why this matters
# on a robot. An expert guides a Baxter arm twice from nearly the same start to a button on the
# table, once round the left side of a box and once round the right. Both networks are then
# conditioned on a start half-way between the two demonstrated starts. The CNMP's answer runs
# into the box; the CNEP's goes round it (Figures 4.11 and 4.12).
#
# We have no Baxter, so this notebook rebuilds the experiment in MuJoCo and measures it:
#
# 1. the scene: the Baxter model that ships with the `robosuite` wheel, a table, a box and a
#    button (`lfdbook.sim.baxter`, `lfdbook.chapters.baxter_obstacle`);
# 2. two scripted, smooth demonstrations, executed through inverse kinematics and recorded as
#    the 7 joint angles and the 7-D end-effector pose;
# 3. a CNMP and a CNEP with two experts, with equal parameter counts, trained in each of the
#    two spaces;
# 4. many conditioned starts around the midpoint, each prediction passed through the PID
#    via-point controller and executed, and MuJoCo's collision detection deciding whether the
#    arm touched the box.
#
# The thesis shows one conditioned start per model and space. Here every model is
# conditioned on many starts, so a collision *rate* with a confidence interval replaces the
# single picture, and a paired test compares the two models.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import display

import lfdbook
from lfdbook.chapters import baxter_obstacle as bo
from lfdbook.control import pid
from lfdbook.profiles import get_profile
from lfdbook.seeding import seed_everything
from lfdbook.sim import baxter, meshcat_scene

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
torch.set_num_threads(1)
cfg = bo.profile_settings(PROFILE, SEED)
print(f"profile {PROFILE}: {cfg['n_iters']} iterations per network, training seeds "
      f"{list(cfg['seeds'])}, {cfg['n_starts']} conditioned starts per model and space")
notebook_start = time.perf_counter()

# %% [markdown]
# ## The scene
#
# `bo.scene()` compiles `baxter.base_spec()` (the robot, the Rethink gripper on its right
# hand, a floor and a table) with two objects added through `mujoco.MjSpec`:
#
# * a grey **box**, geom `"obstacle"`, standing on the table between the start region and the
#   target. It is tall enough that going over it would be a detour, so the natural ways are
#   round its left (+y) or its right (−y) side;
# * a red **button**, geom `"button"`, a short cylinder behind the box.
#
# Both take part in collisions (`contype = conaffinity = 1`) and sit in geom group 2, which the
# 3-D scenes below draw together with the robot's collision shapes (group 0).

# %%
b, compile_s = bo.timed(bo.scene)
print(f"compiled in {compile_s:.1f} s: {b.model.ngeom} geoms, {b.model.nq} joint positions; "
      f"table top at z = {baxter.TABLE_TOP} m")
print(f"box centre (x, y) = {bo.BOX_CENTRE}, half sizes {bo.BOX_HALF} m: its top is "
      f"{2 * bo.BOX_HALF[2]:.2f} m above the table")
print(f"button centre {bo.BUTTON_CENTRE}, radius {bo.BUTTON_RADIUS} m, top at "
      f"z = {bo.BUTTON_TOP:.3f} m; a press ends with the grip site at z = {bo.PRESS_Z:.4f} m")

# %% [markdown]
# ## Two demonstrations
#
# The thesis' demonstrations were kinesthetic: a person moved the arm. Ours are scripted
# (`bo.cartesian_path`): the grip site, the point between the finger tips, follows a clamped
# cubic spline through six via points, with $t \in [0, 1]$ in 200 steps. The spline is twice
# continuously differentiable and starts and ends at rest. It reaches the press at
# $t = 0.92$, and the press is held until $t = 1$: the closed finger tips sit 8 mm deep in the
# button's top, its travel. The gripper stays closed and points straight down. The two
# demonstrations mirror each other about the box's centre line: they start 4 cm apart, swing
# out to one side, pass the box, come back to the button and descend onto it.
#
# Each path of poses goes through inverse kinematics (`b.ik_path`, the `mink` solver, one warm
# start per pose). The recorded demonstration is the joint path the IK returned, plus the
# forward kinematics of those joints as the 7-D pose (position and quaternion). So, as on the
# real robot, the two recordings describe one and the same motion.
#
# `bo.measure` replays a joint path in MuJoCo and reports what it did. The check below
# confirms that neither demonstration touches the box or the table and that both end on the
# button. It also tests the premise of the chapter: the plain average of the two
# demonstrations runs into the box. We average once in joint space and once in Cartesian space
# (the average pose, executed through IK).

# %%
demos, demo_s = bo.timed(bo.demonstrations)
print(f"recorded in {demo_s:.1f} s; largest IK position error per demonstration "
      f"{np.round(demos.ik_position_error * 1000, 3).tolist()} mm")
print(f"starts {np.round(demos.starts, 3).tolist()}, midpoint {np.round(demos.midpoint, 3)}")
demo_measures = [bo.measure(q) for q in demos.joints]
for side, m in zip(demos.sides, demo_measures, strict=True):
    print(f"{side:5s}: box contact {m['collided']}, table contact {m['table_contact']}, "
          f"closest to the box {m['min_clearance'] * 100:.1f} cm, passes {m['side']}, "
          f"ends {m['button_distance'] * 1000:.2f} mm from the press target")
mean_pose = bo.align_quaternions(demos.poses.mean(axis=0))
mean_pose[:, 3:] = baxter.quat_normalise(mean_pose[:, 3:])
averages = {"joint": bo.measure(demos.joints.mean(axis=0)),
            "cartesian": bo.measure(b.ik_path(mean_pose, demos.joints[:, 0].mean(axis=0)).q)}
for space, m in averages.items():
    print(f"average of the demonstrations ({space}): box contact {m['collided']} in "
          f"{m['collision_frames']} frames, deepest penetration "
          f"{m['max_penetration'] * 100:.1f} cm")
print("check: both demonstrations are collision-free:",
      not any(m["collided"] or m["table_contact"] for m in demo_measures))
print("check: both demonstrations reach the button:", all(m["reached"] for m in demo_measures))
print("check: the average of the two collides in both spaces:",
      all(m["collided"] for m in averages.values()))
assert not any(m["collided"] or m["table_contact"] for m in demo_measures)
assert all(m["reached"] for m in demo_measures)
assert all(m["collided"] for m in averages.values())

# %%
fig, axes = plt.subplots(1, 2, figsize=(12, 4.4), width_ratios=(1.3, 1))
bo.draw_table_top(axes[0])
for i in range(len(demos.sides)):
    axes[0].plot(demos.poses[i, :, 0], demos.poses[i, :, 1], "k--", lw=1.2,
                 label="demonstrations" if i == 0 else None)
    axes[0].plot(*demos.starts[i, :2], "ko", ms=4)
axes[0].plot(averages["joint"]["path"][:, 0], averages["joint"]["path"][:, 1], color="C3",
             label="average (joint space, FK)")
axes[0].plot(*demos.midpoint[:2], "k*", ms=9, label="midpoint of the starts")
axes[0].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5))
axes[0].set_title("top view")
axes[1].plot(demos.t, demos.poses[0, :, 2], "k--", label="both demonstrations")
axes[1].axhline(baxter.TABLE_TOP + 2 * bo.BOX_HALF[2], color="0.55", label="box top")
axes[1].axhline(bo.BUTTON_TOP, color="crimson", lw=0.8, label="button top")
axes[1].set_xlabel("t")
axes[1].set_ylabel("grip-site height z (m)")
axes[1].legend(fontsize=8)
axes[1].set_title("height: the gripper stays below the box top, then presses")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Why a CNMP averages, and what the gate changes
#
# A CNMP maps its observations to one representation $r$ and decodes $r$ and a time $t$ into
# one Gaussian over the value at $t$. It is trained by maximum likelihood on random subsets of
# the demonstrations. Suppose a context does not say which demonstration it came from, or
# says so only faintly, like a start that lies between the two. Then the Gaussian that explains
# both demonstrations best is centred between them, with a wide spread: the mean, which is what
# the robot executes, is the average of the two ways round. That average runs through the box.
#
# CNEP (Section 4.2.3) keeps the encoder but decodes with $K = 2$ experts and a **gate**,
# $\mathrm{softmax}(W r)$, which gives each expert a probability. Training weights each
# expert's likelihood by its gate probability and adds two entropy terms. One keeps both
# experts in use across a batch; the other makes each trajectory's gate confident. The experts
# therefore specialise: each one explains *one* of the demonstrations. At prediction time
# the expert with the larger gate probability answers alone ("winner takes all"), so the answer
# is one of the two modes, never their blend. Near the midpoint either side may win, and which
# one wins more often depends on the trained network (the side counts below show a
# seed-dependent bias); either side is fine, as long as the answer does not fall between them.
#
# ## Training
#
# Both networks have Chapter 4's synthetic sizes (`lfdbook.chapters.cnep_benchmarks`): one hidden
# layer of 128 units in the encoder, a latent of 128, the 16-feature positional encoding of
# the time, and one hidden layer of 128 in each CNEP expert. The CNMP's query network is
# widened until the two models have the same number of parameters. CNEP uses the author's
# loss coefficients. Each model trains on the two demonstrations of one space (7 pose values
# or 7 joint angles per step), normalised per dimension. Nearly constant dimensions, such as
# the quaternion of a gripper that always points down, keep a floor on their scale
# (`bo.SCALE_FLOOR`), so IK noise is not inflated into a signal. The recipe is the author's
# synthetic one (batches of 32, up to 10 observations and 10 targets), with Adam at 1e-3
# instead of 3e-4.
# CNEP draws one set of context times per batch, CNMP one per sample (04a explains why).
# The learning rate decays along a half cosine to `bo.LR_FINAL_FRACTION` of its start.
# Trainings run in one-thread worker processes and are cached under
# `build/cache/baxter_obstacle`, keyed by a hash of everything that determines them: the
# demonstrations, the normalisation floors, the network's configuration (sizes, phase, expert
# count, CNEP's loss weights), the recipe, the schedule, the iterations and the seed.

# %%
models, train_s = bo.timed(bo.train_models, cfg["seeds"], n_iters=cfg["n_iters"],
                          processes=cfg["processes"])
n_par = {m: sum(p.numel() for p in models[m, "joint", cfg["seeds"][0]].parameters())
         for m in bo.METHODS}
print(f"parameters: CNMP {n_par['CNMP']} (query width {bo.matched_cnmp_width()}), "
      f"CNEP {n_par['CNEP']}")
print(f"learning rate {bo.RECIPE['lr']} decaying to {bo.LR_FINAL_FRACTION:.0%} of it")
print(f"{len(models)} networks trained or loaded in {train_s:.1f} s "
      f"({cfg['processes']} worker process(es))")
print("check: parameter counts within 1 %:",
      abs(n_par["CNMP"] - n_par["CNEP"]) / n_par["CNEP"] < 0.01)

# %% [markdown]
# ## Conditioning, the PID step and execution
#
# Each model is conditioned on a single observation: the start, the full 7-D value of its space
# at $t = 0$. The joints come from IK at the start position (gripper down); the pose is the
# forward kinematics of those joints, with its quaternion sign matching the demonstrations'
# ($q$ and $-q$ are the same rotation, but a network sees different numbers). The model
# predicts all 200 steps; for CNEP that is the argmax expert's prediction.
#
# A prediction is a distribution's mean, and it need not start exactly where the robot is.
# Section 4.2.3.3 therefore runs it through a PID controller whose error is the gap to the
# conditioning point, with a decay so that the correction fades out. `lfdbook.control.pid` does this
# in two steps. First, the offset at the via point is added to the prediction with a triangular
# weight that falls to zero within `decay_steps` steps. Second, a feed-forward PID follower tracks
# the bent reference from the robot's actual start. Here the robot starts exactly at the
# conditioning point, which is also where the bent reference starts, so the follower's error is zero
# throughout and it reproduces the reference (the check below prints the largest difference): only
# the via-point blend changes the prediction. The follower matters when the robot starts elsewhere.
# Afterwards a Cartesian trajectory becomes joints through IK, warm-started at the start joints; a
# joint trajectory is executed as it is (clipped to the joint limits).
#
# The figure shows one such step for the first start below: the prediction's lateral
# coordinate, the executed one, and the start they must pass through.

# %%
starts = bo.conditioning_starts(cfg["n_starts"], SEED)
print(f"{len(starts)} starts: the midpoint plus offsets drawn uniformly within +-1 cm per axis "
      f"(seed {SEED}); y offsets from {(starts[:, 1] - demos.midpoint[1]).min() * 100:.2f} to "
      f"{(starts[:, 1] - demos.midpoint[1]).max() * 100:.2f} cm")
example = bo.rollout(models["CNEP", "cartesian", cfg["seeds"][0]], "cartesian", starts[0])
executed = example["path"]
print(f"PID settings {bo.PID}; the executed path starts "
      f"{np.linalg.norm(executed[0] - starts[0]) * 1000:.2f} mm from the start, the raw "
      f"prediction {np.linalg.norm(example['prediction'][0, :3] - starts[0]) * 1000:.2f} mm")
_, pose0 = bo.start_state(starts[0])
bent = pid.via_point_reference(example["prediction"], demos.t, [0.0], pose0[None],
                               bo.PID["decay_steps"])
followed = pid.pid_via_points(example["prediction"], demos.t, [0.0], pose0[None], x0=pose0,
                              **bo.PID)
print(f"check: the PID follower reproduces the bent reference (largest difference "
      f"{np.abs(followed - bent).max():.1e}):", np.abs(followed - bent).max() < 1e-9)
print(f"largest IK position error along this executed path: {example['ik_error'] * 1000:.3f} mm")
fig, ax = plt.subplots(figsize=(8, 2.8))
ax.plot(demos.t, example["prediction"][:, 1], label="CNEP prediction (y)")
ax.plot(demos.t, executed[:, 1], "--", label="after PID and IK (FK of the executed joints)")
ax.plot(0, starts[0, 1], "ko", label="start (via point)")
ax.set_xlabel("t")
ax.set_ylabel("y (m)")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## How a collision is detected
#
# `b.contacts` replays a joint path frame by frame. It sets MuJoCo's joint positions, runs
# `mj_forward`, and scans the contact list that MuJoCo's collision detection produced for pairs
# of one arm or gripper collision geom and the box. A frame's value is the deepest penetration
# of such a pair, 0 if there is none. A rollout **collides** when any frame has a contact with
# the box. Contacts with the table are counted separately. The clearance
# (`bo.clearance`) is MuJoCo's signed distance between the arm's collision geoms and the box
# (`mj_geomDistance`): negative while they overlap. A rollout **presses the button** when
# the gripper touches it in its last 20 frames. It **reaches** it when its final grip-site
# position lies within 3 cm of the press target (the button's radius is 3.5 cm). Its **side**
# is where it passes while its x lies within the box's extent.
#
# The arm is replayed kinematically: nothing stops it at the box. A rollout that drives
# through the box carries on and may still press the button afterwards, which a real arm
# could not. So the press counts of a model that collides (the CNMP, in the table below)
# overstate what it would achieve; they are only meaningful together with the collision
# counts.
#
# ## Many starts, both spaces, both models
#
# The table pools every training seed and start of a model and space. The
# [Wilson intervals](00s_statistics.ipynb#wilson-intervals)
# and the McNemar test treat these runs as independent, but they come from a few trained
# networks (one per seed) conditioned on the same starts: the intervals and p-values are
# conditional on those networks and say nothing about the spread between training runs. The
# per-seed rates printed after the table show that spread.

# %%
eval_start = time.perf_counter()
runs = []
for (method, space, seed), model in models.items():
    runs += bo.evaluate(model, method, space, starts, seed=seed)
summary = bo.summarise(runs)
print(f"{len(runs)} rollouts executed and measured in {time.perf_counter() - eval_start:.1f} s")
print(f"{'space':9s} {'model':5s} {'collided':>9s} {'rate':>6s} {'Wilson 95% CI':>15s} "
      f"{'worst clear cm':>14s} {'table':>5s} {'button mm':>9s} {'reached':>8s} {'pressed':>8s}"
      f"  sides L/R/through")
for (method, space), g in summary["groups"].items():
    lo, hi = g["wilson"]
    print(f"{space:9s} {method:5s} {g['collisions']:4d}/{g['n']:<4d} {g['rate']:6.2f} "
          f"[{lo:5.2f}, {hi:5.2f}]   {g['worst_clearance'] * 100:14.1f} "
          f"{g['table_contacts']:5d} {g['button_distance'] * 1000:9.1f} "
          f"{g['reached']:4d}/{g['n']:<3d} {g['pressed']:4d}/{g['n']:<3d}  "
          f"{g['sides']['left']}/{g['sides']['right']}/{g['sides']['through']}")
print("(pressed counts of colliding rollouts: the replay is kinematic, see above)")
print("per training seed", list(cfg["seeds"]), "(collision rate; reached; pressed; share left):")
for (method, space), g in summary["groups"].items():
    print(f"  {space:9s} {method:5s} {np.round(g['per_seed_rate'], 2).tolist()}; "
          f"{np.round(g['per_seed_reached'], 2).tolist()}; "
          f"{np.round(g['per_seed_pressed'], 2).tolist()}; "
          f"{np.round(g['per_seed_left'], 2).tolist()}")
for space, test in summary["tests"].items():
    mc = test["mcnemar"]
    print(f"{space}: {mc['n_pairs']} pairs (seed, start): CNMP-only collisions "
          f"{mc['cnmp_only']}, CNEP-only {mc['cnep_only']}; exact McNemar one-sided "
          f"p = {mc['p']:.2g}")
max_ik = max(g["max_ik_error"] for (_, space), g in summary["groups"].items()
             if space == "cartesian")
print(f"largest IK position error over all executed Cartesian paths: {max_ik * 1000:.2f} mm")

# %% [markdown]
# Which expert goes which way? For every CNEP, the table below counts its runs by the
# expert that answered (rows) and the side it passed (columns). Two rollouts from the two
# demonstrated starts are added to the evaluation runs, so that both experts get a chance to
# answer. If each expert has learned one way round, every expert row has a single non-zero
# entry, the two rows different sides, and nothing passes through.

# %%
demo_start_runs = [r for (method, space, seed), model in models.items() if method == "CNEP"
                   for r in bo.evaluate(model, method, space, demos.starts, seed=seed)]
tables = bo.expert_side_table(runs + demo_start_runs)
one_to_one = {key: bo.one_expert_per_side(t) for key, t in tables.items()}
for (space, seed), t in sorted(tables.items()):
    print(f"{space:9s} seed {seed}: " + "; ".join(
        f"expert {k}: L {row[0]:2d} R {row[1]:2d} through {row[2]:2d}"
        for k, row in enumerate(t)) + f"  -> one to one: {one_to_one[space, seed]}")
print("check: every CNEP pairs its two experts with the two sides one to one:",
      all(one_to_one.values()))
if PROFILE == "full":
    assert all(one_to_one.values())

# %% [markdown]
# ## Figure 4.11, measured
#
# Top views of the executed grip-site paths (in joint space through forward kinematics), for
# the first training seed: the demonstrations dashed, CNMP in blue, CNEP in orange, the starts
# as black dots, and a red × where a path first touches the box.

# %%
seed0 = cfg["seeds"][0]
fig, axes = plt.subplots(1, 2, figsize=(13, 5))
for ax, space in zip(axes, bo.SPACES, strict=True):
    bo.draw_table_top(ax)
    for i in range(2):
        ax.plot(demos.poses[i, :, 0], demos.poses[i, :, 1], "k--", lw=1,
                label="demonstrations" if i == 0 else None)
    for method, colour in (("CNMP", "C0"), ("CNEP", "C1")):
        group = [r for r in runs if r["method"] == method and r["space"] == space
                 and r["seed"] == seed0]
        for j, r in enumerate(group):
            ax.plot(r["path"][:, 0], r["path"][:, 1], color=colour, lw=0.8, alpha=0.7,
                    label=method if j == 0 else None)
            if r["collided"]:
                ax.plot(*r["path"][r["first_collision"], :2], "rx", ms=7, mew=1.5)
    ax.plot(starts[:, 0], starts[:, 1], "k.", ms=4, label="conditioned starts")
    g = {m: summary["groups"][m, space] for m in bo.METHODS}
    ax.set_title(f"{space} space: CNMP collides in {g['CNMP']['rate']:.0%}, CNEP in "
                 f"{g['CNEP']['rate']:.0%} (all seeds)", fontsize=10)
    ax.legend(fontsize=7, loc="upper right")
plt.tight_layout()
plt.show()

# %% [markdown]
# Collision rates with their Wilson 95 % intervals (over all seeds and starts, treated as
# independent runs, so conditional on the trained networks):

# %%
fig, ax = plt.subplots(figsize=(7, 3))
labels, rates, errs, colours = [], [], [], []
for space in bo.SPACES:
    for method, colour in (("CNMP", "C0"), ("CNEP", "C1")):
        g = summary["groups"][method, space]
        labels.append(f"{method}\n{space}")
        rates.append(g["rate"])
        errs.append([g["rate"] - g["wilson"][0], g["wilson"][1] - g["rate"]])
        colours.append(colour)
ax.bar(labels, rates, yerr=np.array(errs).T, color=colours, capsize=4)
ax.set_ylabel("collision rate")
ax.set_ylim(0, 1.05)
plt.show()

# %% [markdown]
# ## What the gate sees
#
# The gate probability of CNEP's expert 0 as the start slides along y through the
# midpoint, from 3 cm on one side to 3 cm on the other. The demonstrated starts lie at ±2 cm
# (dotted). A confident gate jumps from one expert to the other; a gate near 0.5 leaves the
# winner-take-all choice to small differences.

# %%
n_offsets = 5 if PROFILE == "smoke" else 25
offsets = np.linspace(-0.03, 0.03, n_offsets)
fig, ax = plt.subplots(figsize=(7, 3))
for space in bo.SPACES:
    model = models["CNEP", space, seed0]
    gates = []
    for dy in offsets:
        q0, pose0 = bo.start_state(demos.midpoint + [0.0, dy, 0.0])
        gates.append(bo.predict(model, space, pose0 if space == "cartesian" else q0)["gate"][0])
    ax.plot(offsets * 100, gates, "o-", ms=3, label=f"CNEP, {space} space")
for s in demos.starts[:, 1] - demos.midpoint[1]:
    ax.axvline(s * 100, color="k", ls=":", lw=0.8)
ax.set_xlabel("start's y offset from the midpoint (cm)")
ax.set_ylabel("gate probability of expert 0")
ax.set_ylim(-0.02, 1.02)
ax.legend(fontsize=8)
plt.show()
print(f"{n_offsets} offsets evaluated for seed {seed0}")

# %% [markdown]
# ## In 3-D
#
# Two executed Cartesian-space rollouts of the first seed from the same start: the start
# from which the CNMP goes deepest into the box, first the CNMP's rollout, then the CNEP's.
# The scenes show
# the robot's collision shapes, the very geoms that MuJoCo checks against the box (drag to
# orbit, scroll to zoom; *Controls → Animations* replays).

# %%
def cartesian_runs(method):
    return {r["start_index"]: r for r in runs if r["method"] == method
            and r["space"] == "cartesian" and r["seed"] == seed0}


cnmp_runs, cnep_runs = cartesian_runs("CNMP"), cartesian_runs("CNEP")
worst = max(cnmp_runs, key=lambda i: cnmp_runs[i]["max_penetration"])
shown = {"CNMP": cnmp_runs[worst], "CNEP": cnep_runs[worst]}
for method, r in shown.items():
    frames = b.qpos_path(r["joints"], bo.GRIPPER)[::4]
    outcome = (f"hits the box ({r['max_penetration'] * 100:.1f} cm deep)" if r["collided"]
               else f"passes {r['side']} ({r['min_clearance'] * 100:.1f} cm clearance)")
    scene = meshcat_scene.scene_from_mujoco(
        b.model, frames, fps=12.5, geom_groups=(0, 2), camera_position=(2.2, -1.9, 1.3),
        title=f"Baxter: {method} from start {r['start_index']} {outcome}")
    print(f"{method}: start {r['start_index']}, {outcome}; {scene.n_frames} frames")
    display(scene)

# %% [markdown]
# ## The claims
#
# Thesis Figures 4.11 and 4.12 claim that, conditioned between the two demonstrations, CNMP
# trajectories collide with the obstacle while CNEP trajectories avoid it, in Cartesian and
# in joint space. We measure it as follows, in each space, on the runs pooled over training
# seeds and starts. CNEP must be collision-free in at least 95 % of them (`bo.FREE_RATE`). It
# must also get to the button: press it in at least 90 % of the runs (`bo.PRESS_RATE`), so
# that a CNEP which avoids the box by going nowhere near the button does not pass. CNMP must
# collide significantly more often: an exact one-sided McNemar test, paired over (training
# seed, start), with p < 0.05. The stricter reach criterion (final grip site within 3 cm of
# the press target) is printed next to it but not required: a joint-space prediction that
# is slightly off in each joint ends a centimetre or two from the target and may still press
# the button. The pooled rates can hide a weaker seed; the per-seed rates printed above show
# whether one misses a threshold. The smoke profile trains for a few dozen iterations only,
# so there the claim is not expected to hold. The quick profile trains one seed for half the
# full profile's iterations; a joint-space CNEP trained that briefly may still clip the box or
# end short of the button, so there the notebook asserts the part of the claim that held in
# every recorded `quick` run (the seed-robustness table of the reproduction report): the whole
# claim in Cartesian space, and in joint space that CNMP collides significantly more often.
# The `full` profile asserts the whole claim.

# %%
claim = bo.claim_holds(summary)
for space in bo.SPACES:
    cnep, cnmp = summary["groups"]["CNEP", space], summary["groups"]["CNMP", space]
    p = summary["tests"][space]["mcnemar"]["p"]
    free, pressed, reached = (1 - cnep["rate"], cnep["pressed"] / cnep["n"],
                              cnep["reached"] / cnep["n"])
    print(f"check ({space}): CNEP collision-free in >= {bo.FREE_RATE:.0%} of the pooled runs: "
          f"{free >= bo.FREE_RATE} ({free:.1%}; per seed "
          f"{[f'{1 - r:.0%}' for r in cnep['per_seed_rate']]})")
    print(f"check ({space}): CNEP presses the button in >= {bo.PRESS_RATE:.0%} of the pooled "
          f"runs: {pressed >= bo.PRESS_RATE} ({cnep['pressed']}/{cnep['n']}; per seed "
          f"{[f'{r:.0%}' for r in cnep['per_seed_pressed']]})")
    print(f"check ({space}): CNMP collides more often, McNemar p < {bo.ALPHA}: {p < bo.ALPHA} "
          f"(CNMP {cnmp['rate']:.0%}, p = {p:.2g})")
    print(f"not required ({space}): CNEP ends within {bo.REACH_TOLERANCE * 100:.0f} cm of the "
          f"press target in {cnep['reached']}/{cnep['n']} runs ({reached:.0%}, >= "
          f"{bo.PRESS_RATE:.0%}: {reached >= bo.PRESS_RATE}); CNMP {cnmp['reached']}/"
          f"{cnmp['n']}; CNEP passed left {cnep['sides']['left']}, right "
          f"{cnep['sides']['right']}, through {cnep['sides']['through']}")
print("check: the thesis' claim holds (both spaces):", claim)
quick_claim = (bo.claim_holds(summary, spaces=("cartesian",))
               and summary["tests"]["joint"]["mcnemar"]["p"] < bo.ALPHA)
print("check: the Cartesian claim holds and CNMP collides more often in joint space:",
      quick_claim)
if PROFILE == "full":
    assert claim, "the thesis' claim does not hold in the full run"
elif PROFILE == "quick":
    assert quick_claim, "the quick run's part of the claim does not hold"

# %% [markdown]
# ## Saving the results (`full` profile)

# %%
if PROFILE == "full":
    from pathlib import Path

    from lfdbook.results import ExperimentResult, ResultRow

    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    # rows averaged over training seeds: mean and std of the per-seed values, n = seeds;
    # extremes over all runs: the value itself, n = runs
    rows = []
    for (method, space), g in summary["groups"].items():
        for metric, values in (("collision_rate", g["per_seed_rate"]),
                               ("reached_rate", g["per_seed_reached"]),
                               ("pressed_rate", g["per_seed_pressed"]),
                               ("left_share", g["per_seed_left"]),
                               ("button_distance", g["per_seed_button_distance"])):
            rows.append(ResultRow.over_seeds(method, space, metric, values))
        rows.append(ResultRow.single(method, space, "worst_seed_collision_rate",
                                     max(g["per_seed_rate"]), statistic="max",
                                     n=len(g["seeds"])))
        rows.append(ResultRow.single(method, space, "worst_clearance", g["worst_clearance"],
                                     statistic="min", n=g["n"]))
    for space, test in summary["tests"].items():
        rows.append(ResultRow.single("CNMP vs CNEP", space, "mcnemar_p", test["mcnemar"]["p"],
                                     statistic="p_value", n=test["mcnemar"]["n_pairs"]))
    rows.append(ResultRow.single("CNEP", "obstacle_midpoint_starts", "experts_one_to_one_sides",
                                 all(one_to_one.values()), statistic="claim",
                                 n=len(one_to_one)))
    rows.append(ResultRow.single("CNMP vs CNEP", "obstacle_midpoint_starts", "claim", claim,
                                 statistic="claim"))
    wall = time.perf_counter() - notebook_start
    path = ExperimentResult("baxter_obstacle", PROFILE, list(cfg["seeds"]), rows, wall,
                            "make reproduce (notebooks/04c_baxter_obstacle.py, PROFILE=full)"
                            ).save(out)
    print("wrote", path.name)

# %%
print(f"notebook wall time {time.perf_counter() - notebook_start:.1f} s (profile {PROFILE})")

# %% [markdown]
# ## Summary
#
# * A MuJoCo Baxter with a box and a button replaces the thesis' lab. Two scripted, smooth
#   demonstrations pass the box on either side and press the button; both are collision-free,
#   while their average, in joint or in Cartesian space, drives into the box.
# * Conditioned on a start between the two demonstrated starts, a CNMP can only hedge: its
#   mean lies between the modes. CNEP's gate hands the answer to one expert. Whether each
#   expert has learned one way round is checked by the expert-by-side table (asserted in the
#   full profile).
# * Every prediction goes through the PID via-point controller, so that it starts where the
#   robot is. It is then executed (through IK for Cartesian predictions), and MuJoCo's own
#   collision detection decides whether the arm touched the box.
# * The printed table gives the measured collision rates with Wilson intervals, the sides CNEP
#   chose, how close the gripper came to the box, and how close it ended to the button, pooled
#   over seeds and then per seed. The paired McNemar test compares the two models on the same
#   starts and seeds; like the intervals, it is conditional on the few trained networks. The
#   last check says whether the thesis' claim (collision-free and pressing the button, CNMP
#   colliding more often) holds in this profile.
#
# ## Exercises
#
# 1. **check** Condition on more than the start: add the demonstrated value at $t = 0.5$ of one side
#    as a second observation. Does the CNMP then pass that side? Does it still average when the
#    second observation lies on the box's centre line?
# 2. **explore** Move the two starts further apart or closer together, retrain, and redraw the gate
#    figure. How does the gate's transition from one expert to the other change? The starts
#    come from the first via point, which `bo.VIA_XYZ` fixed at import time, and the scene and
#    the demonstrations are cached per process. So set, e.g.,
#    `bo.START_HALF_GAP = 0.03; bo.VIA_XYZ = ((bo.START_X, 0.03, bo.START_Z),) + bo.VIA_XYZ[1:]`
#    and then call `bo.scene.cache_clear(); bo.demonstrations.cache_clear()` before re-running
#    the cells from "Two demonstrations" on (the training cache key includes the via points,
#    so the networks are retrained).
# 3. **check** Read CNEP out as a mixture (`model.predict(..., mode="moe")`) instead of the argmax
#    expert. What happens to the collision rate, and why?
# 4. **explore** Set `bo.PID["decay_steps"]` to 2 and to 80. Where do the executed paths differ from
#    the predictions, and can the PID step itself cause a collision?
# 5. **explore** Make the box lower than the gripper's path height: set, e.g.,
#    `bo.BOX_HALF = (0.05, 0.07, 0.05)`, call `bo.scene.cache_clear();
#    bo.demonstrations.cache_clear()` and re-run from "The scene" on. Which of the two models
#    now produces collision-free motions, and is the CNMP's answer then a sensible one?
