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
# # PEMP on a UR10 that opens a bottle
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * build a UR10 scene in MuJoCo with a three-finger gripper and a cap that turns by friction;
# * script an expert that twists a cap open and record demonstrations from it;
# * train CNMP and PEMP with the beta-NLL and compare their held-out error on wrist 3 (Figures 5.8
#   and 5.9);
# * execute generated trajectories on the simulated robot and measure how far they turn the cap.
#
# **Prerequisites**: [05a](05a_pemp_from_scratch.ipynb) (PEMP) and [02](02_cnp_from_scratch.ipynb)
# (the Gaussian NLL of a CNP). Concepts: position servos, friction.
#
# **Time**: `quick` about 3.5 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# Thesis Section 5.3.3 takes PEMP to a real robot: a UR10 arm with a three-finger gripper
# grasps the cap of a thermos and twists it open (Figure 5.7). Only wrist 3, the last joint,
# turns; the other joints hold still. A scripted controller, whose frequency was drawn between
# 3 and 6 twists, recorded the demonstrations; wrist 3's values are Figure 5.8. One CNMP and one
# PEMP were trained on them, and Figure 5.9 shows that PEMP follows the rhythm of held-out
# demonstrations where CNMP does not. The author's recordings (from the published code): 24
# demonstrations at about 54 Hz, cropped to the turning, resampled to 2500 steps, with six
# joints and a seventh column that held a constant gripper force.
#
# We have no UR10, so this notebook builds the task in **MuJoCo** and closes the loop the thesis
# leaves open: the networks' trajectories are *executed*, and we measure how far they turn the
# cap.
#
# 1. the scene: the UR10 of `example-robot-data`, a three-finger gripper, a thermos whose cap
#    turns on a hinge only when the fingers drag it round by friction (`lfdbook.sim.ur10`);
# 2. a scripted expert that twists, lets go, turns back and grasps again, 3 to 6 times;
# 3. Figure 5.8 from 20 such demonstrations, a CNMP and a PEMP trained with identical settings
#    on all seven columns (six joints and the gripper), the held-out error on wrist 3, and
#    Figure 5.9;
# 4. the generated trajectories run on the simulated robot, and what they do to the cap.
#
# Two changes to the thesis' recipe. The networks train on the **beta-NLL** of Seitzer et al.
# (2022) instead of the plain Gaussian negative log-likelihood the thesis uses: five of our seven
# columns are exactly constant, and with the plain NLL PEMP then hardly learns wrist 3 (its
# error stays near that of a flat prediction); the section "Plain NLL against beta-NLL" at the
# end shows it. And the optimiser is Adam at 1e-3 with a cosine decay, in batches of 16
# trajectories, instead of the author's constant 3e-4, so that the networks learn in CPU minutes
# (notebook 05a explains the learning rate).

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
from lfdbook.chapters import ur10_bottle as ux
from lfdbook.profiles import get_profile
from lfdbook.seeding import seed_everything
from lfdbook.sim import meshcat_scene, ur10

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
torch.set_num_threads(1)
cfg = ux.UR10_PROFILES[PROFILE]
print(f"profile {PROFILE}: {cfg['n_demos']} demonstrations of {cfg['n_steps']} steps, "
      f"{cfg['n_iters']} iterations per network ({cfg['size']} size), seed {SEED}")
notebook_start = time.perf_counter()

# %% [markdown]
# ## The scene
#
# `ur10.model_xml()` reads the UR10 URDF that the Python package `example-robot-data` installs
# (nothing is downloaded), points its `package://` paths at the installed STL meshes (MuJoCo
# cannot read the `.dae` visuals, so the collision meshes are drawn), and edits the result with
# `mujoco.MjSpec`:
#
# * six **position servos** (stiffness 4000 N m/rad, damping and rotor armature per joint, a
#   2 ms implicit step) with gravity compensation, as the real arm's controller has;
# * a **gripper** on the flange: three fingers on radial slides, 120° apart, with rubber-like
#   pads (friction 2); one command $u \in [0, 1]$ drives all three (0 open, 1 closed, which
#   aims the pads 12 mm inside the cap so that they squeeze it);
# * a table and a **thermos**. Its cap is a body of its own on a hinge about the bottle axis,
#   with dry friction and damping in the hinge: it turns only when the closed pads drag it round
#   by contact friction, and it stays where it is when they let go. There are no welds and no
#   scripted cap motion.
#
# The grasp pose `Q_GRASP` is chosen so that wrist 3's axis points straight down (shoulder
# lift + elbow + wrist 1 $= -\pi/2$, wrist 2 $= -\pi/2$); the thermos is then placed from the
# forward kinematics of that pose, so the cap axis and wrist 3's axis coincide and no inverse
# kinematics is needed.

# %%
model = ur10.load_model()
centre, axis = ur10.tool_pose(ur10.Q_GRASP)
print(f"{model.njnt} joints: {[model.joint(i).name for i in range(model.njnt)]}")
print(f"{model.nu} actuators; tool axis at the grasp pose {np.round(axis, 6)}; "
      f"gripper centre {np.round(centre, 4)} m, cap centre {np.round(ur10.cap_position(), 4)} m")
fig, axes = plt.subplots(1, 2, figsize=(11, 4))
axes[0].imshow(ur10.render_image(width=560, height=420))
cap = ur10.cap_position()
axes[1].imshow(ur10.render_image(width=560, height=420,
                                 camera=(cap + [0, 0, 0.05], 0.45, 120.0, -15.0)))
for a, title in zip(axes, ("the UR10, the table and the thermos",
                           "the gripper around the cap (red stripe: the cap's angle)"),
                    strict=True):
    a.set_title(title)
    a.axis("off")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## A scripted demonstration
#
# `ur10.demonstrate(c, rng)` descends from a pre-grasp pose 12 cm above the cap, closes the
# gripper, and then repeats $c$ times: twist wrist 3 by $A \approx 1$ rad (57°) with the gripper
# closed, open it, turn wrist 3 back, close it again. Every move is a minimum-jerk ramp; one
# cycle lasts 2 s. Each demonstration varies a little: $A$ by ±4 %, wrist 3's start angle by
# ±0.05 rad and the share of a cycle spent twisting by ±0.03. What is recorded, resampled to a
# fixed number of steps, is the periodic part only (the thesis cropped its recordings to the
# turning as well): the seven targets (six joints, the gripper command) and the cap angle.

# %%
demo = ur10.demonstrate(4, np.random.default_rng(SEED), n_steps=cfg["n_steps"])
twist = np.ptp(demo.targets[:, 5])
print(f"c = 4 twists of {twist:.3f} rad: the cap turned {demo.total_turn:.3f} rad "
      f"({demo.total_turn / (4 * twist):.1%} of 4 x twist); largest wrist-3 tracking error "
      f"{np.abs(demo.wrist3 - demo.targets[:, 5]).max():.4f} rad")
released = np.flatnonzero(demo.targets[:, 6] < 0.05)  # steps with the gripper open
intervals = np.split(released, np.flatnonzero(np.diff(released) > 1) + 1)
held = max(np.ptp(demo.cap_angle[r]) for r in intervals)
print(f"while the gripper is open ({len(intervals)} intervals) the cap moves by at most "
      f"{held:.4f} rad, while wrist 3 turns back by {twist:.3f} rad")
open_hand = ur10.execute(np.c_[demo.targets[:, :6], np.zeros(len(demo.times))], 8.0)
print(f"the same wrist motion with the gripper kept open turns it by {open_hand.total_turn:.4f} "
      "rad: only friction at the pads turns the cap")
assert 0.97 < demo.total_turn / (4 * twist) < 1.01
assert abs(open_hand.total_turn) < 0.01 and held < 0.01

fig, ax = plt.subplots(figsize=(10, 3))
ax.plot(demo.times, demo.targets[:, 5], label="wrist 3 target (rad)")
ax.plot(demo.times, demo.wrist3, "--", label="wrist 3 measured (rad)")
ax.plot(demo.times, demo.targets[:, 6], label="gripper command (0 open, 1 closed)")
ax.plot(demo.times, demo.cap_angle, lw=2, label="cap angle (rad)")
ax.set_xlabel("time (s)")
ax.legend(fontsize=8, ncol=2)
ax.set_title("one demonstration with c = 4: the cap advances only while the gripper is closed")
plt.show()

# %% [markdown]
# The same demonstration in 3-D (drag to orbit, scroll to zoom; *Controls → Animations*
# replays it). The recording starts at the pre-grasp pose.

# %%
scene = meshcat_scene.scene_from_mujoco(model, demo.qpos, fps=demo.fps,
                                        camera_position=(1.5, -0.9, 0.8),
                                        title="UR10: a scripted bottle-opening demonstration")
print(f"{len(scene.object_paths)} objects, {scene.n_frames} frames")
display(scene)

# %% [markdown]
# ## The demonstrations (Figure 5.8)
#
# `ux.ur10_dataset` records 20 demonstrations, five for each $c \in \{3, 4, 5, 6\}$, each with
# its own seeded variation, and gives each the task parameter $g = c / 6$. One demonstration of
# each $c$ is held out (16 train, 4 test); the split is fixed by the seed. The networks see the
# trajectories normalised per column with the training set's mean and standard deviation.

# %%
data = ux.ur10_dataset(cfg["n_demos"], cfg["n_steps"], data_seed=SEED)
print(f"{data.demos!r} recorded in {data.wall_s:.1f} s; held out: demonstrations "
      f"{data.test_idx.tolist()} with c = {data.demos.labels[data.test_idx].tolist()}")
print(f"recorded cap turn per demonstration: {np.round(data.cap_angle[:, -1], 2).tolist()} rad")
ux.figure_5_8(data)
plt.show()

# %% [markdown]
# Five of the seven columns, the joints that hold still, are one and the same constant in every
# demonstration: our expert holds them exactly, where a real robot's readings would wobble a
# little. The normaliser maps such a column to 0 (its scale is set to 1).

# %%
spread = data.demos.Y[data.train_idx].reshape(-1, 7).std(axis=0)
print("std of each column over the training set:", [f"{v:.1e}" for v in spread])
print("constant columns (std < 1e-9 rad):", np.flatnonzero(spread < 1e-9).tolist(),
      "(0-4 = the held joints; 5 = wrist 3, 6 = gripper)")

# %% [markdown]
# ## Training CNMP and PEMP
#
# Both networks output all seven columns and have the same encoder and decoder (two hidden
# layers each, the widths of the profile), the same sampler (16 trajectories a batch, 1 to 20
# observations and 1 to 100 targets each), Adam at 1e-3 with a cosine decay, the same seed and
# the same number of iterations. Only the phase input differs: CNMP gets $t$, PEMP the
# 27-dimensional encoding of the step index with the author's scale 0.2. Both receive $g$ with
# every observation and query. (The author trained three layers of 512 at 7e-5 for far longer
# on a GPU; see notebook 05a for why we train at 1e-3.)
#
# **The loss.** The thesis trains on the Gaussian negative log-likelihood of the targets,
# $\log\sigma + (y - \mu)^2 / 2\sigma^2$ per target and output. Its gradient with respect to the
# mean is $(\mu - y)/\sigma^2$. On a column that never changes the network soon predicts a
# $\sigma$ at the floor, so that column's gradients are huge, and with Adam's per-weight
# normalisation they set the step size of every shared weight: the varying columns barely
# move. We therefore use the **beta-NLL** of Seitzer et al. (2022, "On the Pitfalls of
# Heteroscedastic Uncertainty Estimation with Probabilistic Neural Networks", ICLR): each
# target's NLL is multiplied by $\sigma^{2\beta}$ with $\sigma$ held fixed (no gradient through
# the weight). With $\beta = 1$ the mean's gradient is $(\mu - y)$, that of the squared error, for
# every target, and the optimal $\sigma$ of each target is still its error's spread
# (`lfdbook.models.cnp.beta_nll`; `nll_beta=1` in `ux.train_ur10`, the default here). The curves
# below are the plain NLL of the batches, logged alongside.

# %%
train_seeds = [SEED + s for s in cfg["seeds"]]
grid = ux.train_grid(data, ("CNMP", "PEMP"), train_seeds, n_iters=cfg["n_iters"],
                     size=cfg["size"], **cfg["recipe"])
for run in grid.values():
    run["pred"] = ux.heldout_predictions(run["model"], data)
runs = {kind: grid[(SEED, kind)] for kind in ("CNMP", "PEMP")}  # the figures show seed SEED
print(f"training seeds {train_seeds}; the curves and figures below are those of seed {SEED}")
for kind, run in runs.items():
    h = run["history"]
    print(f"{kind}: {run['n_params']} parameters, {cfg['n_iters']} iterations in "
          f"{run['wall_s']:.1f} s; final beta-NLL (beta = {run['model'].nll_beta:g}) "
          f"{np.mean(h.loss[-20:]):.4f}, plain NLL {np.mean(h.parts['nll'][-20:]):.3f}")

fig, ax = plt.subplots(figsize=(8, 2.8))
for kind, run in runs.items():
    ax.plot(run["history"].iters, run["history"].parts["nll"], lw=0.8, label=kind)
ax.set_xlabel("iteration")
ax.set_ylabel("training NLL (plain)")
ax.legend()
plt.show()

# %% [markdown]
# ## Held-out error on wrist 3 and Figure 5.9
#
# Each network is conditioned on the **start point** of a held-out demonstration (its first
# row) and on its $g$, and predicts all steps. The error is the mean over the steps of the
# squared difference between the predicted mean and the demonstration's wrist-3 target
# (rad²), averaged over the four held-out demonstrations.

# %%
for run in runs.values():
    run["execution"] = ux.execute_predictions(run["pred"], data)
table = ux.results_table(runs, data)
print(f"{'method':6s} {'wrist-3 MSE (rad^2)':>20s}   per test (c = "
      f"{data.test.labels.tolist()})")
for row in table:
    print(f"{row['method']:6s} {row['heldout_wrist3_mse']:20.4f}   {row['mse_per_test']}")
mse = {row["method"]: row["heldout_wrist3_mse"] for row in table}
print(f"PEMP / CNMP: {mse['PEMP'] / mse['CNMP']:.2f}")
ux.figure_5_9(runs, data)
plt.show()

# %% [markdown]
# ## Executing the generated trajectories
#
# Each predicted trajectory (de-normalised, all seven columns as predicted, the held joints
# included) is played on the simulated robot by `ur10.execute`: the arm grasps the cap at the
# trajectory's first row as the expert did, then follows the targets for $c \times 2$ s, the
# duration that $g$ fixes. The cap turn is
# compared with the held-out demonstration's for the same context.

# %%
for row in table:
    print(f"{row['method']}: cap turn / demonstrated turn per test {row['fraction_per_test']}, "
          f"mean {row['cap_turn_fraction']:.2f}, lowest {row['min_turn_fraction']:.2f}")
for kind, run in runs.items():
    ex = run["execution"]
    drift = np.abs(run["pred"][..., :5] - ur10.Q_GRASP[:5]).max()
    print(f"{kind} turned the caps by {np.round(ex['turn'], 2).tolist()} rad; the "
          f"demonstrations by {np.round(ex['demo_turn'], 2).tolist()} rad; its predicted held "
          f"joints stray from the grasp pose by at most {drift:.4f} rad")
ux.figure_cap_angles(runs, data)
plt.show()

# %% [markdown]
# The rollouts of one held-out test in 3-D: CNMP's first, then PEMP's.

# %%
k_show = int(np.argmax(data.test.labels))  # the held-out demonstration with the most twists
for kind in ("CNMP", "PEMP"):
    roll = runs[kind]["execution"]["rollouts"][k_show]
    display(meshcat_scene.scene_from_mujoco(
        model, roll.qpos, fps=roll.fps, camera_position=(1.5, -0.9, 0.8),
        title=f"UR10: {kind}'s trajectory for c = {int(data.test.labels[k_show])}"))
    print(f"{kind}: cap turned {roll.total_turn:.2f} rad of the demonstration's "
          f"{runs[kind]['execution']['demo_turn'][k_show]:.2f} rad")

# %% [markdown]
# ## The claims
#
# The thesis' Figure 5.9 claims that PEMP models the rhythmic wrist-3 data better than CNMP;
# executed on the robot, its trajectories should also open the bottle. We check: PEMP's held-out
# wrist-3 error is lower than CNMP's, and its executed trajectories turn the cap through at
# least 80 % of the demonstrated angle on average (smoke runs are too short for either).

# %%
frac = {row["method"]: row["cap_turn_fraction"] for row in table}
claim = mse["PEMP"] < mse["CNMP"] and frac["PEMP"] >= 0.8
print(f"PEMP wrist-3 MSE {mse['PEMP']:.4f} < CNMP {mse['CNMP']:.4f}: "
      f"{mse['PEMP'] < mse['CNMP']}; PEMP cap turn {frac['PEMP']:.0%} >= 80 %: "
      f"{frac['PEMP'] >= 0.8}; CNMP's cap turn {frac['CNMP']:.0%}")
if PROFILE != "smoke":
    assert mse["PEMP"] < mse["CNMP"], mse
    assert frac["PEMP"] >= 0.8, frac
    assert frac["PEMP"] > frac["CNMP"], frac

# %% [markdown]
# ## Over training seeds
#
# One training run is one draw: the weights' initialisation and the batches depend on the seed.
# The `full` profile trains both networks on three seeds (the same data and split) and tests
# whether PEMP's held-out wrist-3 error is lower: a one-sided [Welch's
# t-test](00s_statistics.ipynb#welchs-t-test) on the per-seed means (three against three, so it
# needs a large effect) and a one-sided Wilcoxon signed-rank test over the four held-out
# demonstrations, each averaged over the seeds (`lfdbook.evaluation.stats.compare_methods`). The
# other profiles train one seed, and the test needs more than one.

# %%
per_seed = {kind: [ux.heldout_wrist3_mse(grid[(s, kind)]["pred"], data) for s in train_seeds]
            for kind in ("CNMP", "PEMP")}
seed_fraction = {kind: [float(ux.execute_predictions(grid[(s, kind)]["pred"], data)
                              ["fraction"].mean()) if s != SEED else
                        float(runs[kind]["execution"]["fraction"].mean()) for s in train_seeds]
                 for kind in ("CNMP", "PEMP")}
seed_test = ux.over_seeds(per_seed)
print(f"{'method':6s} " + " ".join(f"{'seed ' + str(s):>10s}" for s in train_seeds)
      + f" {'mean':>8s}   cap-turn fraction per seed")
for kind in ("CNMP", "PEMP"):
    print(f"{kind:6s} " + " ".join(f"{v:10.4f}" for v in seed_test["per_seed"][kind])
          + f" {np.mean(seed_test['per_seed'][kind]):8.4f}   "
          + str([round(f, 3) for f in seed_fraction[kind]]))
print(f"PEMP / CNMP {seed_test['ratio']:.3f}; Welch p (one-sided) {seed_test['welch_p']}; "
      f"Wilcoxon p over the {len(data.test_idx)} held-out tests "
      f"{seed_test['wilcoxon_p']:.4f}; tests won by PEMP {seed_test['tests_won']:.0%}")
if len(train_seeds) > 1:
    assert max(seed_test["per_seed"]["PEMP"]) < min(seed_test["per_seed"]["CNMP"]), seed_test

# %% [markdown]
# The table gives each seed's mean wrist-3 error (rad²) and cap-turn fraction. In the `full`
# run PEMP's error was 0.0017-0.0023 rad² on the three seeds and CNMP's 0.062 on all three
# (Welch's p below 1e-9), and PEMP's executed trajectories turned the cap by 95-99 % of the
# demonstrated angle against CNMP's 60-64 %: the seeds barely move either network. Welch's test
# over the per-seed means is the evidence the results file records; the Wilcoxon test can go no
# lower than $1/16 = 0.0625$ with four held-out demonstrations, so it cannot be significant at
# 5 % however large the effect.

# %% [markdown]
# ## Plain NLL against beta-NLL (`full` profile)
#
# Why the networks above do not train on the thesis' loss: the same PEMP on all seven columns,
# trained once with the plain Gaussian NLL (`nll_beta=0`) and once with the beta-NLL
# (`nll_beta=1`), with the same size (medium), seed and number of iterations (a quarter of the
# profile's, to keep the run short). For scale, a prediction that ignores the rhythm and holds
# each held-out demonstration's mean wrist-3 angle would score its variance.

# %%
if PROFILE == "full":
    n_short = cfg["n_iters"] // 4
    flat_mse = data.test.Y[..., ux.WRIST3].var(axis=1).mean()
    evidence = {}
    for beta in (0.0, 1.0):
        run_b = ux.train_ur10("PEMP", data, n_iters=n_short, size="medium", seed=SEED,
                              nll_beta=beta)
        evidence[beta] = ux.heldout_wrist3_mse(ux.heldout_predictions(run_b["model"], data),
                                               data)
        print(f"PEMP, all 7 columns, nll_beta = {beta:g}, {n_short} iterations: held-out "
              f"wrist-3 MSE {evidence[beta].mean():.4f} rad^2 (per test "
              f"{evidence[beta].round(4).tolist()})")
    print(f"holding the mean wrist-3 angle: {flat_mse:.4f} rad^2; plain / beta-NLL: "
          f"{evidence[0.0].mean() / evidence[1.0].mean():.1f}")
    assert evidence[1.0].mean() < evidence[0.0].mean(), evidence

# %% [markdown]
# ## Saving the results (`full` profile)

# %%
if PROFILE == "full":
    from pathlib import Path

    from lfdbook.results import ExperimentResult, ResultRow

    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    rows = []
    for kind in ("CNMP", "PEMP"):  # one number per training seed
        rows.append(ResultRow.over_seeds(kind, ux.DATASET, "heldout_wrist3_mse",
                                         seed_test["per_seed"][kind]))
        rows.append(ResultRow.over_seeds(kind, ux.DATASET, "cap_turn_fraction",
                                         seed_fraction[kind]))
    rows.append(ResultRow.single("PEMP vs CNMP", ux.DATASET, "wrist3_welch_p",
                                 seed_test["welch_p"], statistic="p_value", n=len(train_seeds)))
    rows.append(ResultRow.single("PEMP vs CNMP", ux.DATASET, "wrist3_wilcoxon_p",
                                 seed_test["wilcoxon_p"], statistic="p_value",
                                 n=len(data.test_idx)))
    claim = claim and seed_test["welch_p"] < 0.05
    rows.append(ResultRow.single("PEMP vs CNMP", ux.DATASET, "claim", claim, statistic="claim",
                                 n=len(train_seeds)))
    wall = time.perf_counter() - notebook_start
    path = ExperimentResult("ur10_bottle", PROFILE, train_seeds, rows, wall,
                            "make reproduce (notebooks/05c_ur10_bottle.py, PROFILE=full)").save(out)
    print("wrote", path.name)

# %% [markdown]
# ## Summary
#
# * The UR10 of `example-robot-data` loads in MuJoCo once its `package://` paths point at the
#   installed STL meshes; `MjSpec` adds servos, a three-finger gripper, a table and a thermos
#   whose cap turns only by friction from the closed pads and holds its angle when released.
# * A scripted expert twists the cap 3 to 6 times; placing the thermos from the forward
#   kinematics of a chosen grasp pose keeps wrist 3 and the cap coaxial without any inverse
#   kinematics.
# * With everything but the phase input equal, PEMP's held-out wrist-3 error is far lower
#   than CNMP's (the printed ratio above), as in the thesis' Figure 5.9; CNMP smooths the
#   cycles away.
# * Executed on the simulated robot, PEMP's trajectories open the bottle (the printed cap-turn
#   fractions); CNMP's blurred gripper and wrist signals turn the cap much less.
# * Both networks model all seven columns, six joints and the gripper. Five columns are exactly
#   constant, and on those the thesis' plain Gaussian NLL drives $\sigma$ to its floor and its
#   mean gradients $(\mu - y)/\sigma^2$ swamp the shared weights: PEMP then does not learn
#   wrist 3 (the `full` run's comparison above). The beta-NLL of Seitzer et al. (2022) with
#   $\beta = 1$, which weights each target's NLL by its detached $\sigma^2$, fixes it. With the
#   optimiser's settings (Adam at 1e-3, cosine decay, for a CPU budget) it is one of the two
#   changes to the thesis' recipe.
#
# ## Exercises
#
# 1. **explore** Condition the networks on five evenly spaced points of each held-out demonstration
#    (`ux.heldout_predictions(model, data, obs_steps=[0, 99, 199, 299, 399])`) instead of the
#    start point alone. Which model gains more, and why?
# 2. **check** Train on $c \in \{3, 4, 6\}$ only and test on $c = 5$. Does PEMP interpolate the
#    frequency from $g$?
# 3. **explore** Lower `ur10.PAD_FRICTION` (rebuild the model after clearing
#    `ur10.model_xml.cache_clear()`) until the demonstrations slip. At which friction does the cap
#    stop following wrist 3, and how does the slip show in the cap-angle curve?
# 4. **explore** Give the five held joints a little sensor noise (e.g. 1e-4 rad) and train with the
#    plain NLL (`nll_beta=0`). Does PEMP then learn wrist 3? Try an intermediate `nll_beta=0.5` too.
