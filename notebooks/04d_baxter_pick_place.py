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
# # 4d · CNEP on a simulated Baxter: pick-and-place with expert switching
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * set up a pick-and-place task with four scenarios, a top camera and a kinematic grasp in MuJoCo;
# * turn rendered camera images into a few features (principal components of two crops);
# * train a CNEP on features, pose and gripper state and read which expert answers which scenario;
# * run the CNEP as an online controller and measure its success when the scene changes during a
#   run.
#
# **Prerequisites**: [04a](04a_cnep_from_scratch.ipynb) (CNEP) and [04c](04c_baxter_obstacle.ipynb)
# (the Baxter scene, inverse kinematics). Concepts: principal component analysis, unit quaternions.
#
# **Time**: `quick` about 4 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# The last Baxter experiment of the thesis (Section 4.4.5.2, Figures 4.13-4.16) asks more of
# CNEP than a trajectory: it has to read a camera. Baxter takes a wine glass from the table and
# puts it on a dish rack. It can hold the glass at the **rim** and hang it, right side up, on
# one of two hooks on the side of the rack (*Hang #1*, *Hang #2*), or hold it at the **stem**,
# turn it over and put it upside down on top (*Put #1*, *Put #2*). What the demonstrator did
# depended on which places were already taken. A CNEP with four experts learned from 40
# demonstrations in which every time step carried the image features of a top camera, the
# gripper's pose and whether it was closed. At run time it was conditioned on what the robot
# saw at that moment, and when the experimenters changed the rack twice during a run, the gate
# handed the task to another expert and the glass still ended in a free place.
#
# We rebuild that in MuJoCo (`lfdbook.chapters.baxter_pick_place`, on the Baxter of
# `lfdbook.sim.baxter`) and measure it:
#
# 1. the scene, its four scenarios and the top camera;
# 2. the kinematic grasp: how a glass is "held" without a contact simulation;
# 3. 40 scripted demonstrations, executed through inverse kinematics;
# 4. camera features: a substitute for MobileNet-v2;
# 5. CNEP trained on $SM(t)$ = [features, pose, gripper]; which expert answers which scenario;
# 6. CNEP as an online controller: single scenarios, then runs with two scene changes each
#    (the Figure 4.16 experiment, randomised and repeated);
# 7. a switching run in 3-D.
#
# What differs from the thesis, in short: the robot, the glass and the camera are simulated;
# grasping is kinematic (no friction, the glass is attached when the gripper closes in the
# right place); the image features are principal components of two crops of the rendered
# images rather than a pretrained network's; the demonstrations are scripted, and checked
# for collisions; a glass let go just above the rack drops onto it; the experts are also told
# where the glass stood in the first camera frame (task parameters $\gamma$); and the
# controller limits how far one command may move the gripper. Each point is explained where
# it comes up.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
import torch
from IPython.display import display

from lfdbook.chapters import baxter_pick_place as pp
from lfdbook.profiles import by_profile, get_profile
from lfdbook.seeding import seed_everything
from lfdbook.sim import meshcat_scene
from lfdbook.sim.baxter import quat_angle

get_profile(PROFILE)  # a clear error for an unknown profile
rng = seed_everything(SEED)
CFG = by_profile(
    PROFILE,
    smoke={"n_per_scenario": 2, "n_steps": 40, "n_components": 8, "n_iters": 30,
           "seeds": [SEED], "n_single": 1, "n_switch": 1},
    quick={"n_per_scenario": 10, "n_steps": 100, "n_components": 16, "n_iters": 20_000,
           "seeds": [SEED], "n_single": 5, "n_switch": 6},
    full={"n_per_scenario": 10, "n_steps": 100, "n_components": 16, "n_iters": 20_000,
          "seeds": [SEED, SEED + 1, SEED + 2], "n_single": 5, "n_switch": 10},
)
print(f"profile {PROFILE}: {4 * CFG['n_per_scenario']} demonstrations of {CFG['n_steps']} "
      f"steps, {CFG['n_components']} image features, {CFG['n_iters']} iterations per CNEP, "
      f"training seeds {CFG['seeds']}; {CFG['n_single']} single run(s) per scenario and "
      f"{CFG['n_switch']} switching run(s) per seed")
notebook_start = time.perf_counter()

# %% [markdown]
# ## The scene
#
# `pp.scene_spec()` starts from `lfdbook.sim.baxter.base_spec()` (Baxter, its right gripper and a
# table) and adds:
#
# * the **glass**: a foot, a stem and a bowl, three cylinders on one body with a free joint, so
#   that its pose is part of `qpos` (and of the 3-D animation). Nothing is ever integrated with
#   `mj_step`: the arm follows its IK solutions and the glass is moved by the grasp logic below;
# * the **rack**: a box on the table with two hooks on the face towards the robot (the hang
#   places) and two marked spots on top (the put places);
# * three orange **occupier** glasses, also on free joints. Occupying a place means moving one
#   onto it; a free occupier waits inside the table, where no camera sees it. The scene
#   therefore changes without recompiling the model;
# * a fixed **top camera** looking down on the table and the rack.
#
# The four scenarios and the behaviour taught for each (the first three are the thesis'; the
# fourth is our choice, so that each expert has its own scenario):

# %%
s = pp.scene()
for k, sc in enumerate(pp.SCENARIOS):
    print(f"scenario {k}: {sc.name:31s} occupied {list(sc.occupied)!s:34s} -> grasp at the "
          f"{sc.grasp}, place on {sc.place}")
g_nominal = pp.glass_start()
print("\ninverse kinematics of the grip-site poses that matter (error in mm / degrees):")
for name, pose in [("home", pp.HOME), ("rim grasp", pp.grasp_point(g_nominal, "rim")),
                   ("stem grasp", pp.grasp_point(g_nominal, "stem"))] + [
        (p, pp.pose_mul(pp.place_pose(p), pp.GRASPS["rim" if p.startswith("Hang") else "stem"]))
        for p in pp.PLACES]:
    _, perr, rerr = s.b.ik(pose, pp.home_q())
    print(f"  {name:10s} at {np.round(pose[:3], 3)}: {1000 * perr:.2f} mm, "
          f"{np.degrees(rerr):.3f} deg")
rim, stem = pp.grasp_point(g_nominal, "rim"), pp.grasp_point(g_nominal, "stem")
print(f"rim and stem grasps differ by {np.degrees(quat_angle(rim[3:], stem[3:])):.0f} degrees "
      "in orientation (from above vs from the side)")

# %%
q_home = pp.home_q()
fig, axes = plt.subplots(1, 5, figsize=(16, 3.4))
view = s.full_qpos(q_home[None], [1.0], g_nominal[None], pp.SCENARIOS[2].occupied)[0]
axes[0].imshow(s.b.render(view, width=400, height=300))
axes[0].set_title("the scene (scenario 2)", fontsize=9)
for k, sc in enumerate(pp.SCENARIOS):
    qp = s.full_qpos(q_home[None], [1.0], g_nominal[None], sc.occupied)[0]
    axes[k + 1].imshow(s.render(qp, width=320, height=240))
    axes[k + 1].set_title(f"top camera, scenario {k}\n{sc.name}", fontsize=9)
for a in axes:
    a.axis("off")
plt.tight_layout()
plt.show()
print(f"the features use the same camera at {pp.IMAGE_W} x {pp.IMAGE_H} pixels, with geom "
      f"groups {pp.CAMERA_HIDE} (the robot) hidden, and only two crops of it: the table "
      f"around the glass (rows, columns {pp.CROP_GLASS}) and the rack {pp.CROP_RACK}")
view = pp.camera_view(s.render(s.full_qpos(q_home[None], [1.0], g_nominal[None],
                                           pp.SCENARIOS[3].occupied)[0]))
plt.figure(figsize=(3, 3))
plt.imshow(view)
plt.title("feature view, scenario 3:\nglass crop | rack crop", fontsize=9)
plt.axis("off")
plt.show()

# %% [markdown]
# The top-camera images hide the robot (its collision primitives, group 0, and its meshes,
# group 1). The arm's pose is already part of $SM(t)$, and from above the arm would cover the
# rack for much of a run; without it the image describes the scene: the glass, the rack and
# which places are taken. (In the camera image the robot's base is on the right, the far end
# of the table on the left.)
#
# ## The kinematic grasp
#
# There is no contact simulation of fingers on glass. `pp.GlassSim` decides what the glass
# does from the grip site's pose and the gripper opening (1 open, 0 closed):
#
# * when the gripper **closes** (its opening falls below 0.5) within
#   `GRASP_TOL_POS` of the rim's or the stem's grasp point, with the gripper turned within
#   `GRASP_TOL_ROT` of that grasp's orientation, the glass's pose relative to the gripper at
#   that instant is stored, and from then on the glass pose is the gripper pose times that
#   offset: it moves rigidly with the hand;
# * when the gripper **opens** the glass stays where it is, with one exception: a glass
#   upside down over the rack top and at most `SETTLE_MAX` above it drops straight down onto
#   it (`pp.settle`). The demonstrator lets go of a glass it puts `RELEASE_DROP` above the
#   rack, as a person does. Lowered kinematically all the way, a glass held a few
#   millimetres off its demonstrated grip would be pushed into the rack, where a real arm
#   (Baxter's joints are compliant) would give way or the glass would slip in the fingers;
#   the penetration check below would call that a collision;
# * a run **succeeds** when the glass ends released within `PLACE_TOL_POS` of the target
#   place and with its axis within `PLACE_TOL_ROT` of the place's (right side up on a hook,
#   upside down on top), and that place was free.
#
# A hand-made check of each rule:

# %%
print(f"grasp tolerance {1000 * pp.GRASP_TOL_POS:.0f} mm / "
      f"{np.degrees(pp.GRASP_TOL_ROT):.0f} deg; placement tolerance "
      f"{1000 * pp.PLACE_TOL_POS:.0f} mm / {np.degrees(pp.PLACE_TOL_ROT):.0f} deg")
sim = pp.GlassSim(g_nominal)
sim.step(rim, 1.0)
sim.step(rim, 0.0)
carried = pp.pose_mul(pp.place_pose("Hang #1"), pp.GRASPS["rim"])
end_pose = sim.step(carried, 0.0)
sim.step(carried, 1.0)
print("closed at the rim -> held:", sim.grasp, "; carried to the hook and opened ->",
      pp.placement(end_pose), "; success:",
      pp.placement_success(sim.pose, not sim.held, "Hang #1", ()))
print("the same but Hang #1 occupied -> success:",
      pp.placement_success(sim.pose, not sim.held, "Hang #1", ("Hang #1",)))
miss = pp.GlassSim(g_nominal)
above = rim.copy()
above[2] += 0.03
miss.step(above, 1.0)
miss.step(above, 0.0)
print("closed 3 cm above the rim -> held:", miss.held)
put = pp.GlassSim(g_nominal)
put.step(stem, 1.0)
put.step(stem, 0.0)
above_put = pp.place_pose("Put #1")
above_put[2] += pp.RELEASE_DROP
put.step(pp.pose_mul(above_put, pp.GRASPS["stem"]), 0.0)
put.step(pp.pose_mul(above_put, pp.GRASPS["stem"]), 1.0)
print(f"let go {1000 * pp.RELEASE_DROP:.0f} mm above Put #1 -> rests "
      f"{1000 * (put.pose[2] - pp.place_pose('Put #1')[2]):.1f} mm above its place, on",
      pp.placement(put.pose))
assert sim.grasp == "rim" and pp.placement(end_pose) == "Hang #1" and not miss.held
assert put.grasp == "stem" and abs(put.pose[2] - pp.place_pose("Put #1")[2]) < 1e-12

# %% [markdown]
# ## Demonstrations
#
# `pp.demonstrate(scenario, rng)` scripts what a demonstrator would do: from the start pose,
# approach the grasp point along the gripper's axis (from above for the rim, from the side for
# the stem), close, lift, carry (for a put, rolling the wrist by 180° on the way so that the
# glass arrives upside down), lower onto the place (for a put, to `RELEASE_DROP` above the
# rack top), open and back off. The via points are
# joined by minimum-jerk segments in position and spherical interpolation in orientation; the
# gripper opening is interpolated the same way. Each demonstration draws the glass position
# (±3.5 cm around the nominal spot) and the demonstrator's variation (start ±1.5 cm, via-point
# timing ±1.5 % of the run, approach distance ±1 cm, the pre-grasp point up to
# `PRE_JITTER` = 3 cm off the line of approach, lift height ±2 cm, carry and pre-place offsets
# ±1 cm). The pre-grasp jitter matters: without it, near the grasp the gripper's own pose
# tells where the glass is in every demonstration, and a network trained on them can follow
# its pose instead of the camera, and then closes near the nominal grasp point wherever the
# glass stands. The 10 glass positions of a
# scenario are stratified: nine on a 3 × 3 grid over the square (jittered a little), one at
# random, so that the corners are taught too. The carry
# goes in front of the rack (the glass's centre at `CARRY_X`) to the target's side and only
# then towards the rack, so that the glass never sweeps through a hanging glass; the stem is
# taken from the side, tilted down by `STEM_TILT` so that the wrist stays above the table.
# The poses are executed with `b.ik_path` and the **executed** grip-site poses (forward
# kinematics of the IK solutions) are recorded; the glass is simulated along them and every
# demonstration is checked to succeed.
#
# **Collisions.** A success also requires that nothing passed through anything:
# `pp.penetrations` runs MuJoCo's collision detection on every frame (`mj_forward`; glass,
# occupiers, table, rack and hooks are collision geoms) and records the deepest penetration of
# the arm and gripper and of the glass into the table, the rack, the hooks and the occupier
# glasses. Up to `CONTACT_TOL` counts as touching (a foot resting on the table has distance 0 up
# to round-off; the kinematic fingers may press a little). One contact is not checked: the hook
# inside the bowl of the glass being hung on it — the bowl is a solid cylinder here, while a
# real one is hollow and hangs on the hook by its rim. The fingers holding the glass are not
# checked either (the grasp is kinematic).
#
# A trajectory is the 7-D pose (position and quaternion) and the gripper opening at `n_steps`
# steps, $t \in [0, 1]$ for a 10 s run.

# %%
data = pp.pick_place_dataset(CFG["n_per_scenario"], CFG["n_steps"], CFG["n_components"],
                             data_seed=SEED)
eps = data.episodes
print(f"{len(eps)} demonstrations ({CFG['n_per_scenario']} per scenario) recorded and "
      f"rendered in {data.wall_s:.1f} s; SM array {data.sm.shape}")
print("all demonstrations succeed:", all(ep.success for ep in eps),
      "; largest IK position error:", f"{1000 * max(ep.ik_error for ep in eps):.2f} mm")
for k in range(len(pp.SCENARIOS)):
    mine = [ep for ep in eps if ep.scenario == k]
    print(f"  scenario {k}: grasps {sorted({ep.grasp for ep in mine})}, places "
          f"{sorted({ep.final_place for ep in mine})}, deepest penetration "
          f"{max(ep.info['penetration_mm'] for ep in mine):.2f} mm")
pen_demo = max(ep.info["penetration_mm"] for ep in eps)
print(f"check: every demonstration collision-free (<= {1000 * pp.CONTACT_TOL:.0f} mm):",
      pen_demo <= 1000 * pp.CONTACT_TOL, f"(deepest {pen_demo:.2f} mm)")
demo_step = max(np.linalg.norm(np.diff(ep.pose[:, :3], axis=0), axis=1).max() for ep in eps)
demo_rot = max(np.degrees(quat_angle(ep.pose[1:, 3:], ep.pose[:-1, 3:])).max() for ep in eps)
print(f"largest step of a demonstration: {1000 * demo_step:.0f} mm and {demo_rot:.1f} deg")
assert all(ep.success for ep in eps)

# %%
colours = ["tab:blue", "tab:orange", "tab:green", "tab:red"]


def draw_paths(ax_xy, ax_z, episodes, style="-", lw=0.8, label=True):
    for ep in episodes:
        c = colours[ep.scenario]
        lab = f"scenario {ep.scenario}" if label else None
        ax_xy.plot(ep.pose[:, 1], ep.pose[:, 0], style, color=c, lw=lw, label=lab)
        ax_z.plot(ep.t, ep.pose[:, 2], style, color=c, lw=lw, label=lab)


fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15, 4))
seen = set()
for ep in eps:
    draw_paths(ax1, ax2, [ep], label=ep.scenario not in seen)
    seen.add(ep.scenario)
    ax3.plot(ep.t, ep.gripper, color=colours[ep.scenario], lw=0.8)
for p in pp.PLACES:
    pose = pp.place_pose(p)
    ax1.plot(pose[1], pose[0], "k^" if p.startswith("Hang") else "ks", ms=6)
    ax1.annotate(p, (pose[1], pose[0]), fontsize=7, xytext=(3, 3), textcoords="offset points")
ax1.set_xlabel("y (m)")
ax1.set_ylabel("x (m)")
ax1.set_title("grip-site paths seen from above (places: black)")
ax1.legend(fontsize=7)
ax2.set_xlabel("t")
ax2.set_ylabel("z (m)")
ax2.set_title("grip-site height")
ax3.set_xlabel("t")
ax3.set_ylabel("gripper (1 open, 0 closed)")
ax3.set_title("gripper")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Camera features: a substitute for MobileNet-v2
#
# The thesis passed 640 × 480 images through a MobileNet-v2 pretrained on ImageNet, without its
# classification layer, and used the 1280 numbers that came out. Those weights cannot be
# downloaded here, and nothing trained on photographs is needed for a rendered scene with a
# handful of objects. We use **principal component analysis** (PCA) of the top-camera images
# instead: every step of every training demonstration is rendered, two crops are cut out
# (the table around the glass's start and the rack, `pp.camera_view`), and each crop is
# described by its coordinates along the 8 directions in which it varies most
# (`pp.PCAFeatures` with one region per crop, a seeded randomised SVD; the views are cached
# under `build/cache/baxter_pick_place`). Why not the whole 96 × 72 image? There the glass
# covers a few pixels, the PCA spent its components on the glass's flight
# across the table, and the grasp did not follow the glass well enough; the crops make where
# the glass stands and which places are taken what the features describe. This keeps what
# the thesis needs from its features: a vector that changes with where the glass is and with
# which places are occupied, computed from pixels alone. What it gives up is generality: PCA
# only knows these images.
#
# So $SM(t)$ = [features(t), pose(t), gripper(t)] has `n_components` + 7 + 1 dimensions here,
# where the thesis had 1280 + 7 + 1.

# %%
feats = data.features
print(f"{feats.n_components} components explain {feats.explained.sum():.1%} of the variance "
      f"of the two crops (first five: {[round(float(v), 3) for v in feats.explained[:5]]})")
# localisation: how well does a linear read-out of the glass crop's features give the glass's
# x, y at t = 0?  Leave-one-demonstration-out least squares.
n_glass = pp.glass_feature_count(feats.n_components)  # the glass crop comes first
xy_demo = np.array([ep.info["glass_xy"] for ep in eps])
A = np.c_[data.sm[:, 0, :n_glass], np.ones(len(eps))]
loo = []
for i in range(len(eps)):
    keep = np.arange(len(eps)) != i
    w, *_ = np.linalg.lstsq(A[keep], xy_demo[keep], rcond=None)
    loo.append(np.linalg.norm(A[i] @ w - xy_demo[i]))
loo = np.array(loo)
blind_xy = np.linalg.norm(xy_demo - np.asarray(pp.GLASS_XY), axis=1)
print(f"linear read-out of the glass position from the {n_glass} glass-crop features "
      f"(leave one out): rms error {1000 * np.sqrt((loo**2).mean()):.1f} mm, largest "
      f"{1000 * loo.max():.1f} mm; guessing the nominal spot: rms "
      f"{1000 * np.sqrt((blind_xy**2).mean()):.1f} mm")
f0 = data.sm[:, 0, :feats.n_components]  # the features at t = 0 of every demonstration
centres = np.stack([f0[data.labels == k].mean(axis=0) for k in range(4)])
within = max(np.linalg.norm(f0[data.labels == k] - centres[k], axis=1).max() for k in range(4))
between = min(np.linalg.norm(centres[i] - centres[j]) for i in range(4) for j in range(i + 1, 4))
print(f"at t = 0: largest distance of a demonstration to its scenario's mean {within:.2f}, "
      f"smallest distance between two scenario means {between:.2f}")
nearest = np.argmin(((f0[:, None] - centres[None]) ** 2).sum(-1), axis=1)
print("check: nearest scenario mean recovers every demonstration's scenario at t = 0:",
      bool((nearest == data.labels).all()))

fig, axes = plt.subplots(1, 2, figsize=(11, 4))
for k in range(4):
    sel = data.labels == k
    axes[0].scatter(f0[sel, 0], f0[sel, 1], color=colours[k], s=18, label=f"scenario {k}")
    ep = eps[int(np.flatnonzero(sel)[0])]
    axes[1].plot(ep.t, data.sm[int(np.flatnonzero(sel)[0]), :, 0], color=colours[k])
axes[0].set_xlabel("feature 1")
axes[0].set_ylabel("feature 2")
axes[0].set_title("features at t = 0 (one point per demonstration)")
axes[0].legend(fontsize=7)
axes[1].set_xlabel("t")
axes[1].set_ylabel("feature 1")
axes[1].set_title("feature 1 along one demonstration per scenario")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Training CNEP
#
# One CNEP with four experts (`pp.build_cnep`: encoder and experts of two hidden layers of 128,
# a 128-D representation, the thesis author's loss coefficients rescaled for four experts as in
# notebook 04b) learns the normalised $SM(t)$ of all 40 demonstrations. Each training sample
# conditions on 1 to `n_max` observations of one demonstration and predicts up to ten others;
# Adam at 1e-3 with a cosine decay, 32 trajectories a batch, one draw of times per batch
# (`shared_times`, as in 04b). Trainings are cached under `build/cache/baxter_pick_place`.
# Four choices of ours, each made after the thesis' plain recipe, or our previous step, fell
# short during development (those trial runs are not part of this notebook; Exercise 3
# repeats them):
#
# * **The time input.** These trajectories change pace abruptly (the gripper closes within
#   0.6 s, the arm stops at the grasp). A network with the plain time $t$ as its only time
#   input learns them too smoothly and closes the gripper short of the glass (Exercise 3 lets
#   you see it). We give the CNEP the positional
#   encoding of Chapter 5 next to $t$ (`phase="linear+pe"`); the gate, the experts and the loss
#   are unchanged.
# * **The weight of the image.** Every dimension of $SM$ is standardised, so the 16 features
#   and the 8 pose and gripper values enter the encoder on the same scale. Pose and gripper
#   change most with the *phase* of a run (approach, carry, place), the features most with the
#   *scene*. At equal weights the gate can split the two stem scenarios by phase (one expert
#   before the wrist roll, one after) instead of by scene (Exercise 3). The features are
#   therefore scaled by `feature_gain` = 3 after
#   standardising, so that what the camera sees weighs more in the representation that the
#   gate reads. (In the thesis, 1280 feature dimensions stood against 8.)
# * **Where the glass is, given to the experts directly.** With only the latent, the experts
#   learn each scenario's path but not where to grasp: the closing error is then about as
#   large as a blind controller's (the chapter page's notes give the numbers). The glass-crop
#   features of
#   the run's **first** camera frame (where the glass stood when the run began) now also
#   enter the encoder and every expert as task parameters $\gamma$ (`gamma="glass"`; the
#   CNEP's `d_gamma`, as the CNP of Chapter 3 takes its task parameters). The current frame
#   still reaches the gate through $SM(t)$ at every step, so the expert switching stays online;
#   what $\gamma$ adds is a memory of one picture taken at the start. Exercise 3 trains with
#   `gamma="none"`.
# * **Restarts when the gate splits badly.** A mixture of experts can settle early into a poor
#   split: e.g. scenarios 1 and 2 on the same expert and scenario 3 shared between two experts
#   by phase (one for about the first half of the run, one for the rest), a split that more
#   iterations do not undo (the chapter page's notes). Such
#   a gate shows without labels: `lfdbook.models.cnep.gate_information` is the mutual information
#   between the demonstration and the expert the gate picks at one of its steps, divided by $\log
#   K$. It is 1 when every expert answers an equal share of the demonstrations and each
#   demonstration keeps its expert at every step; an expert left unused, or a demonstration split
#   between two, lowers it. `restarts=3` trains a candidate for 1/8 of the iterations, keeps it if
#   this score reaches `pp.MIN_GATE_INFORMATION` (0.95), and otherwise tries the next seed (`seed +
#   1000 c`), at most three; the kept candidate then continues exactly where it stopped (its
#   optimiser and sampler are resumed). A training seed whose first candidate passes gives the same
#   network as training without restarts. The threshold lies between what we measured in development
#   after 2,500 iterations: 0.85 for the split above, 0.98 to 0.995 for the clean ones. The thesis
#   trains once; Exercise 3 trains without restarts.
#
# Which expert answers which scenario is read off the trained gate: conditioned on every single
# step of a scenario's demonstrations, the gate's argmax votes, and the majority names the
# scenario's expert. Nothing tells the network the scenario; if two scenarios end up with the
# same expert, the map is not one-to-one, and we say so.

# %%
print("training recipe:", pp.RECIPE)
nets, maps = {}, {}
for seed in CFG["seeds"]:
    nets[seed] = pp.train_cnep(data, n_iters=CFG["n_iters"], seed=seed, **pp.RECIPE)
    maps[seed] = pp.expert_map(nets[seed], data)
    em = maps[seed]
    print(f"seed {seed}: trained (or loaded) in {nets[seed].wall_s:.1f} s; expert of scenario "
          f"0..3 = {em['expert_of']}, majority shares {np.round(em['share'], 2).tolist()}, "
          f"one-to-one: {em['one_to_one']}")
    print("   votes (rows: scenario, columns: expert):", em["counts"].tolist())
    sel = nets[seed].selection
    if sel is not None:
        print(f"   gate information after {sel['check_iters']} iterations, per candidate seed: "
              + ", ".join(f"{c['seed']}: {c['information']:.3f}" for c in sel["candidates"])
              + f"; continued: seed {sel['chosen']}")

# %% [markdown]
# ## CNEP as an online controller
#
# `pp.run_online` closes the loop. At control step $k$ (0.1 s apart):
#
# 1. render the top camera with the scene as it is now (glass wherever it is, occupiers where
#    the experimenter put them) and compute its features;
# 2. condition the CNEP on that **one** observation $(t_k, SM(t_k))$ and ask for
#    $SM(t_{k+1})$; the argmax expert answers (and is recorded with the gate);
# 3. send the predicted pose through IK from the current joints, and the predicted gripper
#    value to the gripper; the glass follows the grasp rules above.
#
# One addition: a command may move the grip site by at most `MAX_STEP_POS` and turn it by at
# most `MAX_STEP_ROT` per step, as a real arm's controller limits its speed. The limits are set
# above the demonstrations' largest step (printed above and checked below), so that they only
# act after a switch between experts whose trajectories are far apart: there the limit turns a
# jump into a short fast move.
#
# A run succeeds when the glass ends released on the target place, that place was free when
# the glass was let go, and nothing penetrated deeper than `CONTACT_TOL` (as for the
# demonstrations). For the grasp we also print the **closing error**: the distance from the
# grip site, when the gripper closes, to the grasp point of the glass where it actually stands,
# and to the grasp point of a glass at the nominal spot (a "blind" controller that ignored
# the camera would close there). At run time $\gamma$ is computed from the features of the
# run's first frame.
#
# First, each scenario on its own, glass at a new random position, no changes:

# %%
print(f"rate limit {1000 * pp.MAX_STEP_POS:.0f} mm and {np.degrees(pp.MAX_STEP_ROT):.0f} deg "
      "per step; check: above the demonstrations' largest step:",
      pp.MAX_STEP_POS > demo_step and np.degrees(pp.MAX_STEP_ROT) > demo_rot)

run_rng = np.random.default_rng(SEED + 1000)
single = {k: [] for k in range(4)}
for seed, net in nets.items():
    for k in range(4):
        for _ in range(CFG["n_single"]):
            ep = pp.run_online(net, feats, [(0, k)], pp.random_glass_xy(run_rng),
                               n_steps=CFG["n_steps"])
            single[k].append(ep)
            err_true, err_nom, _ = pp.closing_error(ep, pp.SCENARIOS[k].grasp)
            print(f"seed {seed}, scenario {k}: closed {err_true:.0f} mm from the grasp point "
                  f"({err_nom:.0f} mm from the nominal one), grasped at the {ep.grasp}, ended "
                  f"on {ep.final_place} (target {ep.target}), penetration "
                  f"{ep.info['penetration_mm']:.1f} mm -> {pp.failure_cause(ep)}; experts "
                  f"{pp.expert_segments(ep.experts)}")
single_rate = {k: float(np.mean([ep.success for ep in v])) for k, v in single.items()}
print("success per scenario:", {k: f"{sum(ep.success for ep in v)}/{len(v)}"
                                for k, v in single.items()})
causes = {}
for v in single.values():
    for ep in v:
        causes[pp.failure_cause(ep)] = causes.get(pp.failure_cause(ep), 0) + 1
print("outcomes of all single runs:", dict(sorted(causes.items(), key=lambda kv: -kv[1])))
close_err = np.array([pp.closing_error(ep, pp.SCENARIOS[k].grasp) for k, v in single.items()
                      for ep in v])
closed = close_err[np.isfinite(close_err[:, 0])]
if len(closed):
    print(f"closing error over the {len(closed)} of {len(close_err)} single runs that closed: "
          f"median {np.median(closed[:, 0]):.1f} mm to the true grasp point, "
          f"{np.median(closed[:, 1]):.1f} mm to the nominal one; largest "
          f"{closed[:, 0].max():.1f} mm; grasp tolerance {1000 * pp.GRASP_TOL_POS:.0f} mm")
else:
    print("no single run closed the gripper")
print(f"a blind controller closing at the nominal grasp point: median "
      f"{np.median(close_err[:, 2]):.1f} mm, largest {close_err[:, 2].max():.1f} mm, within "
      f"the tolerance in {np.mean(close_err[:, 2] < 1000 * pp.GRASP_TOL_POS):.0%} of these runs")
print("runs that penetrated beyond the tolerance:",
      sum(not ep.info["collision_free"] for v in single.values() for ep in v))
if len(closed):
    print("check: the controller closes nearer the nominal grasp point than the true one "
          "(medians):", bool(np.median(closed[:, 1]) < np.median(closed[:, 0])))

for k in (1, 3):  # the two puts: the glass goes on the rack top upside down
    tl = [x for x in map(pp.release_tilt, (ep for ep in single[k] if ep.grasp)) if x is not None]
    demo_tl = [pp.release_tilt(ep) for ep in eps if ep.scenario == k]
    print(f"scenario {k} ({pp.SCENARIOS[k].place}): tilt of the held glass against its place "
          f"when the gripper opens: median {np.median(tl) if tl else np.nan:.1f} deg, largest "
          f"{np.max(tl) if tl else np.nan:.1f} deg over {len(tl)} runs; demonstrations: "
          f"largest {max(demo_tl):.1f} deg; placement tolerance "
          f"{np.degrees(pp.PLACE_TOL_ROT):.0f} deg")

# %% [markdown]
# **Reading the closing errors.** The glass-crop features locate the glass to a few millimetres
# (the linear read-out above), so the information is in $SM(t)$. Whether the CNEP uses it shows
# in the closing error: a controller that follows the glass closes near the true grasp point,
# one that ignores the camera closes near the nominal one, as the blind baseline does. The
# next cell looks closer, without the feedback loop: a scripted demonstration with the glass
# at a corner of the square (3 cm from the nominal spot in x and y), and the network
# conditioned on its true observation (and $\gamma$ from its first frame) a few steps before
# the gripper closes. We print how far the one-step prediction lands from the demonstration's
# next pose, how much it moves when the glass-crop features (in $SM(t)$ and in $\gamma$) are
# replaced by those of a glass at the nominal spot, and how far apart the two demonstrations'
# next poses are (what the prediction would have to follow).

# %%
net0 = nets[CFG["seeds"][0]]
corner = np.asarray(pp.GLASS_XY) + 0.9 * pp.GLASS_JITTER

follow = []
nf = net0.n_features
for k in (0, 1):
    ep_c = pp.demonstrate(k, glass_xy=corner, n_steps=CFG["n_steps"])
    ep_n = pp.demonstrate(k, glass_xy=np.asarray(pp.GLASS_XY), n_steps=CFG["n_steps"])
    f_c = feats.transform(pp.episode_images(ep_c))
    f_n = feats.transform(pp.episode_images(ep_n))
    kc = int(np.argmax(ep_c.gripper < 0.5))
    first_swapped = f_c[0].copy()
    first_swapped[:n_glass] = f_n[0, :n_glass]
    for j in (kc - 8, kc - 4, kc - 1):
        swapped = f_c[j].copy()
        swapped[:n_glass] = f_n[j, :n_glass]
        a = pp.one_step_prediction(net0, pp.sm_vector(f_c[j], ep_c.pose[j], ep_c.gripper[j]),
                                   ep_c.t[j], ep_c.t[j + 1], f_c[0])
        b = pp.one_step_prediction(net0, pp.sm_vector(swapped, ep_c.pose[j], ep_c.gripper[j]),
                                   ep_c.t[j], ep_c.t[j + 1], first_swapped)
        follow.append([1000 * np.linalg.norm(a[nf:nf + 3] - ep_c.pose[j + 1, :3]),
                       1000 * np.linalg.norm(a[nf:nf + 3] - b[nf:nf + 3]),
                       1000 * np.linalg.norm(ep_c.pose[j + 1, :3] - ep_n.pose[j + 1, :3])])
        print(f"scenario {k}, step {j} (closes at {kc}): prediction {follow[-1][0]:.1f} mm from "
              f"the next pose; nominal glass features move it {follow[-1][1]:.1f} mm; the two "
              f"demonstrations differ by {follow[-1][2]:.1f} mm")
follow = np.array(follow)
follows_glass = bool(np.median(follow[:, 1]) >= 0.5 * np.median(follow[:, 2]))
print("check: the prediction moves at least half as much as the demonstrations differ when "
      "the glass is moved (medians):", follows_glass)

# %% [markdown]
# Where that check is True, the prediction follows the glass: moving the glass features to
# those of the nominal spot moves the predicted next pose by about as much as the two
# demonstrations differ, and the one-step error is a fraction of that. Without $\gamma$
# (`gamma="none"`), the same check comes out the other way (the prediction
# moved by 1-10 mm where the demonstrations differed by 40): the glass position is a small part
# of the variation of $SM(t)$ (a few centimetres against half a metre of motion over a run),
# and through the averaged latent alone the network learned each scenario's path and the gate
# but not the fine dependence on where the glass stands.
#
# What is left after the grasp is carried into the hand: the glass keeps the pose it had in
# the gripper when the fingers closed, so a glass taken 8 mm or 10 degrees off its
# demonstrated grip arrives that far off at the rack. The outcome counts above say where the
# failed single runs end: no grasp (closed beyond `GRASP_TOL_POS` or `GRASP_TOL_ROT`), released
# too far from the target place or too tilted for it (`PLACE_TOL_POS`, `PLACE_TOL_ROT`), or a
# contact. The next cell separates the network from the loop for the gripper's
# **orientation**: the error of the one-step prediction when the network is shown the
# demonstrations' own observations before the grasp (teacher forcing), against the
# orientation error at the moment the closed-loop runs above closed the gripper.

# %%
nf = net0.n_features
idx = np.arange(20 * CFG["n_steps"] // 100, np.argmax(eps[0].gripper < 0.5))
tf_err = {"rim": [], "stem": []}
with torch.no_grad():
    for i, ep_i in enumerate(eps):
        y = torch.tensor(net0.normaliser.transform(data.sm[i, idx]), dtype=torch.float32)
        ctx = net0.context(data.sm[i, 0, :nf])
        g = None if ctx is None else torch.tensor(ctx, dtype=torch.float32).expand(
            len(idx), 1, -1)
        mean, _, gate = net0.model(torch.tensor(ep_i.t[idx], dtype=torch.float32)[:, None, None],
                                   y[:, None], torch.ones(len(idx), 1, dtype=torch.bool),
                                   torch.tensor(ep_i.t[idx + 1],
                                                dtype=torch.float32)[:, None, None], g, g)
        best = mean[torch.arange(len(idx)), gate.argmax(dim=1), 0].numpy().astype(float)
        q_pred = net0.normaliser.inverse(best)[:, nf + 3:nf + 7]
        q_pred /= np.linalg.norm(q_pred, axis=1, keepdims=True)
        tf_err[pp.SCENARIOS[ep_i.scenario].grasp] += np.degrees(
            quat_angle(q_pred, ep_i.pose[idx + 1, 3:])).tolist()
seed0_runs = {k: v[:CFG["n_single"]] for k, v in single.items()}  # the first seed's runs
for grasp in ("rim", "stem"):
    cl = [np.degrees(quat_angle(ep.pose[ep.info["close_step"], 3:],
                                pp.grasp_point(pp.glass_start(ep.info["glass_xy"]), grasp)[3:]))
          for k, v in seed0_runs.items() if pp.SCENARIOS[k].grasp == grasp for ep in v
          if ep.info["close_step"] is not None]
    print(f"{grasp} grasp, seed {CFG['seeds'][0]}: teacher-forced one-step orientation error "
          f"before the grasp median {np.median(tf_err[grasp]):.2f} deg, largest "
          f"{np.max(tf_err[grasp]):.2f} deg, above 5 deg in "
          f"{np.mean(np.array(tf_err[grasp]) > 5):.0%} of the steps; closed loop, at closing: "
          f"median "
          f"{np.median(cl) if cl else np.nan:.1f} deg, largest {np.max(cl) if cl else np.nan:.1f}"
          f" deg over {len(cl)} runs")

# %% [markdown]
# In our full run (and in quick, which trains the same seed 0) the teacher-forced errors stay
# below a degree for both grasps, and the closed-loop error at closing is a fraction of a
# degree for the rim but up to tens of degrees for the stem. (Before the restarts, seed 0's
# shared expert also gave teacher-forced errors of 65-76 degrees on some stem demonstrations:
# a bad gate shows up here too.) Where the network is right on the demonstrations and still
# drifts on its own, it has learned the demonstrations but not how to get back to them: its
# small errors take the arm to states the 40 demonstrations never visited (other glass
# positions, other wrist angles on the way), and the stem approach, which turns the wrist by
# about 70 degrees, drifts from there. The tilt printed above for the two puts shows the same
# on the way to the rack: the demonstrations let go of the glass level with its place, the
# controller lets go of it tilted, and beyond 20 degrees the glass does not land on its
# place. In a development check of seed 2's runs onto Put #2, the last 25 steps of every
# demonstration share one orientation, while the controller's orientation stayed 3 to 22
# degrees from it until it let go: nothing in the data shows the network how to turn back.
# This is the compounding error of behaviour cloning, not something the camera features
# cause; the usual remedies (noise on the demonstrations' states during training, or
# corrective demonstrations) go beyond what the thesis did, and we leave them to Exercise 6.

# %% [markdown]
# ## Changing the scene twice during a run (Figure 4.16)
#
# Each run draws a sequence of three scenarios from `pp.SWITCH_SEQUENCES` and two change
# times: the first between 8 % and 20 % of the run, before the grasp; the second between 52 %
# and 62 %, after the glass has been grasped and lifted. The last two scenarios of a sequence
# use the same grasp, since the glass is already in the hand by then. The thesis' run is the
# sequence 1 → 0 → 2: it starts with Hang #1 taken (stem, Put #1), Hang #1 is freed before the
# grasp (rim, Hang #1), and after the rim grasp Hang #1 and Put #1 are taken (rim, Hang #2).
#
# A run counts as a success when the glass ends released, collision-free, on the final
# scenario's place and the gate followed both changes. A change counts as **followed** when
# the argmax expert becomes the new scenario's expert (by the map above, which must differ
# from the old scenario's) and then holds: it wins in at least `HOLD_SHARE` of the steps up to
# the next change or the end, so that a one-step flicker does not count. The **latency** is the
# number of control steps from the change until then. The gate has no memory (it reads only the
# current observation), so the latency is the number of frames after the change that it still
# reads as the old scene. The scene changes between two control steps; a latency of $n$ steps
# means the switch happened at most $(n + 1) \cdot 0.1$ s after the change (an upper bound).

# %%
switch_runs = []
for seed, net in nets.items():
    for i in range(CFG["n_switch"]):
        if i == 0:  # the thesis' own sequence first
            last = CFG["n_steps"] - 1
            sched = [(0, 1), (round(0.15 * last), 0), (round(0.57 * last), 2)]
        else:
            sched = pp.random_switch_schedule(run_rng, CFG["n_steps"])
        ep = pp.run_online(net, feats, sched, pp.random_glass_xy(run_rng), n_steps=CFG["n_steps"])
        lat = pp.switch_latencies(ep, maps[seed]["expert_of"])
        switch_runs.append({"seed": seed, "schedule": sched, "episode": ep, "latency": lat})
        print(f"seed {seed} run {i}: scenarios {[c for _, c in sched]} changed at steps "
              f"{[k for k, _ in sched[1:]]}; experts {pp.expert_segments(ep.experts)}; "
              f"latency {lat} steps; grasp {ep.grasp}, ended on {ep.final_place} "
              f"(target {ep.target}) -> {pp.failure_cause(ep)}")
dt = pp.DURATION / (CFG["n_steps"] - 1)
switched = [lat for r in switch_runs for lat in r["latency"]]
ok_switch = [lat is not None for lat in switched]
switch_success = float(np.mean([pp.switched_and_placed(r) for r in switch_runs]))
n_switch_ok = sum(pp.switched_and_placed(r) for r in switch_runs)
lat_steps = np.array([lat for lat in switched if lat is not None], float)
print(f"\n{len(switch_runs)} switching runs: success (switched to the right expert at both "
      f"changes and placed the glass) {n_switch_ok}/{len(switch_runs)} = {switch_success:.0%}; "
      f"placed correctly "
      f"{np.mean([r['episode'].success for r in switch_runs]):.0%}; changes followed by the "
      f"right expert {np.mean(ok_switch):.0%}")
if len(lat_steps):
    print(f"switching latency over {len(lat_steps)} followed changes: mean {lat_steps.mean():.2f}"
          f" steps, max {lat_steps.max():.0f} steps; upper bound (latency + 1) x {dt:.2f} s: "
          f"mean {(lat_steps.mean() + 1) * dt:.2f} s, max {(lat_steps.max() + 1) * dt:.2f} s")
else:
    print("no change was followed: no switching latency to report")

# %%
show = switch_runs[0]
ep = show["episode"]
fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
for e in range(pp.N_EXPERTS):
    axes[0].plot(ep.t, ep.gates[:, e], lw=1.5, label=f"expert {e}")
for k, _ in show["schedule"][1:]:
    for a in axes:
        a.axvline(ep.t[k], color="k", ls="--", lw=1)
axes[0].set_ylabel("gate probability")
axes[0].legend(fontsize=8, ncol=4)
axes[0].set_title(f"gate during a switching run: scenarios "
                  f"{[c for _, c in show['schedule']]} (dashed: scene changes)")
axes[1].plot(ep.t, ep.scenarios, "k-", drawstyle="steps-post", label="scene (scenario)")
mapped = np.array([maps[show["seed"]]["expert_of"].index(e)
                   if e in maps[show["seed"]]["expert_of"] else -1 for e in ep.experts])
axes[1].plot(ep.t, mapped, "o", ms=3, color="tab:purple",
             label="scenario of the argmax expert")
axes[1].plot(ep.t, ep.gripper * 3, color="tab:gray", lw=1, label="gripper x 3")
axes[1].set_xlabel("t")
axes[1].set_ylabel("scenario")
axes[1].legend(fontsize=8)
plt.tight_layout()
plt.show()

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4))
for k in range(4):
    draw_paths(ax1, ax2, [e for e in eps if e.scenario == k][:1], style=":", lw=1.0)
ax1.plot(ep.pose[:, 1], ep.pose[:, 0], "k-", lw=2, label="switching run")
ax2.plot(ep.t, ep.pose[:, 2], "k-", lw=2, label="switching run")
for k, _ in show["schedule"][1:]:
    ax1.plot(ep.pose[k, 1], ep.pose[k, 0], "kx", ms=10)
    ax2.axvline(ep.t[k], color="k", ls="--", lw=1)
ax1.set_xlabel("y (m)")
ax1.set_ylabel("x (m)")
ax1.set_title("the switching run (black, x: changes) and one demonstration per scenario")
ax2.set_xlabel("t")
ax2.set_ylabel("z (m)")
ax1.legend(fontsize=7)
plt.tight_layout()
plt.show()

# %% [markdown]
# The same run in 3-D (drag to orbit; *Controls → Animations* replays it). The collision
# primitives of the robot are drawn, with the glass, the rack and the occupiers.

# %%
frames = np.unique(np.linspace(0, len(ep.t) - 1, min(50, len(ep.t))).round().astype(int))
qpos = ep.qpos()[frames]
anim = meshcat_scene.scene_from_mujoco(
    s.b.model, qpos, fps=len(frames) / pp.DURATION, geom_groups=(0, 2),
    camera_position=(1.9, 0.6, 0.9),
    title=f"Baxter: CNEP pick-and-place, scenes {[c for _, c in show['schedule']]}")
print(f"{anim.n_frames} frames")
display(anim)

# %% [markdown]
# ## The claim
#
# The thesis claims that CNEP with four experts completes the scenarios and switches experts
# online when the scene changes. We count it as reproduced when (thresholds fixed before the
# runs) every scenario succeeds in at least 80 % of its single runs, at least 80 % of the
# switching runs both follow each change with the right expert and place the glass,
# collision-free, on the final scenario's place, and every training seed's expert map is
# one-to-one (otherwise "the right expert" is not defined for every change).

# %%
all_single = all(v >= 0.8 for v in single_rate.values())
all_one_to_one = all(maps[sd]["one_to_one"] for sd in nets)
claim = all_single and switch_success >= 0.8 and all_one_to_one
print(f"every scenario succeeds in >= 80 % of its single runs: {all_single} ({single_rate}); "
      f"switching success "
      f"{switch_success:.0%} >= 80 %: {switch_success >= 0.8}; one-to-one expert maps: "
      f"{[maps[sd]['one_to_one'] for sd in nets]}")
print("check: claim holds:", claim)
if PROFILE != "smoke":  # what the restarts and the camera must give at the real sizes
    assert all(ep.success for ep in eps)
    assert all_one_to_one, "a training seed's gate gives two scenarios the same expert"
    assert np.mean(ok_switch) >= 0.75, "fewer than 3/4 of the scene changes were followed"

# %% [markdown]
# ## Saving the results (`full` profile)

# %%
if PROFILE == "full":
    from lfdbook.paths import RESULTS_DIR
    from lfdbook.results import ExperimentResult

    rows = pp.result_rows(single, switch_runs, close_err,
                          [maps[sd]["one_to_one"] for sd in nets], list(nets), dt=dt,
                          claim=claim)
    wall = time.perf_counter() - notebook_start
    path = ExperimentResult("baxter_pick_place", PROFILE, list(nets), rows, wall,
                            "make reproduce (notebooks/04d_baxter_pick_place.py, "
                            "PROFILE=full)").save(RESULTS_DIR)
    print("wrote", path.name)
print(f"wall time {time.perf_counter() - notebook_start:.1f} s")

# %% [markdown]
# ## Summary
#
# * The scene adds a glass, a rack with two hooks and two put places, three occupier glasses
#   and a top camera to the simulated Baxter; everything is kinematic, and the occupiers
#   change the scene by moving, not by recompiling.
# * A glass is held when the gripper closes within a tolerance of its rim or stem; it then
#   moves rigidly with the hand and stays where it is released. Success means released on the
#   right, free place, right side up on a hook or upside down on top; a glass let go just
#   above the rack top drops onto it, level.
# * 40 scripted demonstrations, executed through IK, all succeed; the rim grasp comes from
#   above and the stem grasp from the side, and putting a glass upside down means rolling the
#   wrist by half a turn on the way.
# * Principal components of the rendered top-camera images stand in for MobileNet-v2: they
#   tell the four scenarios apart and move with the glass.
# * Every run, demonstration or controller, is checked with MuJoCo's collision detection:
#   arm, gripper and glass may not penetrate the table, the rack, the hooks or another glass
#   by more than `CONTACT_TOL` (the hook inside the hung glass's solid bowl excepted).
# * Features from two crops of the image (the glass's corner of the table, the rack) give a
#   linear read-out of the glass position to a few millimetres (printed above); the closing
#   error of the controller, against the true and the nominal grasp point, shows how much of
#   that the CNEP uses.
# * CNEP with four experts, conditioned at every step on the current observation (and, through
#   $\gamma$, on where the glass stood in the first frame), runs as an online controller. A
#   gate that splits the demonstrations badly shows without labels (its gate information);
#   up to three short restarts per training seed avoid it.
#   The printed tables above give, for this profile, how each scenario fares alone (with
#   counts and the cause of each failure), whether the gate's experts map one-to-one onto the
#   scenarios, how often a run with two scene changes follows both changes and places the
#   glass, and after how many steps the new expert takes over.
#
# ## Exercises
#
# 1. **explore** Show the robot to the camera (`pp.CAMERA_HIDE = ()`, then rebuild the data set: the
#    image cache is keyed on the hidden groups). Does the expert map change? Do the features still
#    separate the scenarios while the arm covers the rack?
# 2. **explore** Shrink the features to 4 principal components, or go back to the whole image
#    (`regions=None` in `pp.pick_place_dataset`). Which fails first: telling the scenarios
#    apart, or grasping the glass at its random position? Print the linear read-out of the
#    glass position for each.
# 3. **explore** Train seed 0 with `restarts=1` (the first candidate only) and print its expert map
#    and the votes: which scenarios share an expert, and which scenario is split by phase? Then
#    train with `feature_gain=1` (the features on the same scale as the pose) and print the expert
#    map. Which scenarios share an expert, and at which step of their demonstrations does the gate
#    change its mind? Then try `phase="linear"`: where do the runs fail? Finally `gamma="none"` (the
#    glass only through the latent) and `gamma_to_encoder=False` ($\gamma$ for the experts only, the
#    gate blind to it): print the closing errors and the expert maps of both.
# 4. **research** Change the scene a third time, after the glass is on its place. What should a
#    controller do then, and what does this one do?
# 5. **explore** Remove the rate limit (`pp.MAX_STEP_POS = pp.MAX_STEP_ROT = np.inf`). Where in a
#    switching run does the commanded pose jump, and does the run still succeed?
# 6. **research** Make the controller robust to its own drift: record extra demonstrations that
#    start from perturbed states along the stem approach (a scripted demonstrator can start
#    anywhere), or add noise to the observed pose during training (`pose_noise=(0.03, 0.1)` in
#    `pp.train_cnep`: standard deviations on the normalised position and quaternion; the targets
#    stay clean), and compare the closing orientation error of the stem runs, the success per
#    scenario and the expert maps with the ones printed above. The Chapter 4 page's notes give
#    the numbers of a first try; why noise can break the rim grasp of scenario 0 is open.
