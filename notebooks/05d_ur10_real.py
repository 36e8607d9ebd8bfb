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
# # PEMP on the real UR10's recordings
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * find the periodic part of a real recording from the data: where the other joints hold
#   and wrist 3 moves, and how many twists it makes;
# * draw Figure 5.8 from the real recordings and train CNMP, PEMP and the contextual ProMP on
#   them with the turn count as context;
# * measure held-out error over several training seeds and test whether the difference between
#   PEMP and CNMP is larger than the spread between seeds;
# * check a simulator's kinematics against a real robot's logs, and replay real and generated
#   turning phases in simulation.
#
# **Prerequisites**: notebooks 05a (PEMP, the contextual ProMP) and 05c (the simulated UR10,
# the beta-NLL); the Gaussian NLL of a conditional neural process (notebook 02); forward
# kinematics and unit quaternions.
#
# **Time**: `quick` about 2 minutes (134 s), measured on an otherwise idle 2-core machine
# (`smoke` 13 s; `full` 27 minutes with other jobs sharing the machine).
# :::
#
# Notebook 05c built the bottle-opening task of thesis Section 5.3.3 in simulation. This one
# works on the thesis author's own recordings: 24 runs of a real UR10 arm with a three-finger
# gripper that grasps the cap of a thermos and twists it open with wrist 3, 3 to 6 twists per
# run. They are public under the Apache License 2.0, and the book ships a compact copy
# (`data/ur10_real/`, with the licence and a note on what was derived from the original CSV
# files).

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
import torch

import lfdbook
from lfdbook.chapters import common
from lfdbook.chapters import ur10_real as ur
from lfdbook.data import ur10_real
from lfdbook.profiles import get_profile
from lfdbook.seeding import seed_everything

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
torch.set_num_threads(1)
cfg = ur.PROFILES[PROFILE]
train_seeds = [SEED + s for s in cfg["seeds"]]
print(f"profile {PROFILE}: {cfg['n_steps']} steps, {cfg['n_iters']} iterations per network "
      f"({cfg['size']} size), training seeds {train_seeds}")
notebook_start = time.perf_counter()

# %% [markdown]
# ## The recordings
#
# Each CSV row of the original files is one sample: a ROS time stamp, the end-effector pose
# (position and unit quaternion), the gripper command (0 open, 255 closed) and the six joint
# angles. `ur10_real.load_recordings()` reads the committed `.npz` (the same numbers, rounded to
# float32) into `Recording` objects with named columns and time in seconds from the first
# sample, and checks every array: a missing column, a NaN, a time stamp that does not increase
# or a recording that is too short stops with a `ValueError` that names it.

# %%
recordings = ur10_real.load_recordings()
steps = np.concatenate([np.diff(r.time) for r in recordings])
print(f"{len(recordings)} recordings, {sum(map(len, recordings))} samples, "
      f"{min(map(len, recordings))}-{max(map(len, recordings))} per recording, "
      f"{min(r.duration for r in recordings):.1f}-{max(r.duration for r in recordings):.1f} s")
print(f"sample interval: median {np.median(steps) * 1e3:.1f} ms, mean {steps.mean() * 1e3:.1f} ms "
      f"({1 / steps.mean():.1f} Hz on average), longest gap {steps.max():.2f} s")
rec = recordings[0]
fig, ax = plt.subplots(figsize=(10, 3.2))
for j, name in enumerate(ur10_real.JOINTS):
    ax.plot(rec.time, rec.joints[:, j], lw=1, label=name)
ax.plot(rec.time, rec.gripper, "k--", lw=1, label="gripper (1 closed)")
ax.set_xlabel("time (s)")
ax.set_ylabel("rad")
ax.set_title(f"recording {rec.name}: approach, grasp, turning, retreat")
ax.legend(fontsize=7, ncol=4, loc="lower right")
plt.show()

# %% [markdown]
# The samples come at 62 Hz most of the time, but every recording has pauses of up to a second
# in its log, which brings the average rate down to about 54 Hz; that is why everything below
# uses the time stamps, never the row numbers. The plot shows the four parts of a run: the arm
# moves from its upright start to the cap (all joints move), the gripper closes, wrist 3 twists
# the cap with the gripper closed and turns back with it open, a number of times, and the arm
# retreats.
#
# ## The turning phase and the turn count
#
# The thesis trains on the turning only. We find it from the joint speeds
# $\dot q_j(t_k) \approx$ the finite differences of the joint angles over the time stamps: the
# five joints other than wrist 3 *hold* at sample $k$ when
#
# $$\max_{j \neq 5} |\dot q_j(t_k)| < 0.05\ \text{rad/s},$$
#
# the turning phase is the longest run of holding samples, trimmed to its first and last sample
# where $|\dot q_5| > 0.05$ rad/s. The approach and retreat move at about 0.3 rad/s, the held
# joints' readings wobble at below 0.015 rad/s, so the thresholds have a wide margin.
#
# The turn count $c$ is the number of strokes of wrist 3 from the top of its range
# $[q_{lo}, q_{hi}]$ to the bottom, counted with hysteresis: a stroke counts when wrist 3 falls
# below $q_{lo} + (q_{hi} - q_{lo})/4$ after it was above $q_{hi} - (q_{hi} - q_{lo})/4$.

# %%
phases = [ur10_real.turning_phase(r) for r in recordings]
counts = np.array([ur10_real.turn_count(r, p) for r, p in zip(recordings, phases, strict=True)])
amplitude = np.array([np.ptp(r.joints[a:b, ur10_real.WRIST3])
                      for r, (a, b) in zip(recordings, phases, strict=True)])
held = max(np.ptp(r.joints[a:b, :5], axis=0).max() for r, (a, b) in zip(recordings, phases,
                                                                           strict=True))
print(f"{'c':>2s} {'recordings':>10s} {'stroke (rad)':>13s} {'c x stroke':>11s} "
      f"{'phase length (s)':>17s}")
for c in np.unique(counts):
    m = counts == c
    length = [recordings[i].time[phases[i][1] - 1] - recordings[i].time[phases[i][0]]
              for i in np.flatnonzero(m)]
    print(f"{c:2d} {m.sum():10d} {amplitude[m].mean():13.3f} {c * amplitude[m].mean():11.3f} "
          f"{np.mean(length):17.1f}")
print(f"largest spread of a held joint within a turning phase: {held * 1e3:.2f} mrad")
assert set(counts) <= {3, 4, 5, 6} and len(set(counts)) == 4
assert np.allclose(counts * amplitude, 2 * np.pi, rtol=0.02)
assert held < 2e-3

# %% [markdown]
# Six recordings twist three times, six four times, five five times and seven six times. The
# third column says how the controller chose the motion: each stroke turns wrist 3 by
# $2\pi / c$, so every run turns the cap by one full revolution in total, in $c$ strokes. The
# phase lengths depend on $c$ alone (to a tenth of a second): the context $g = c/6$ fixes both
# the shape and the duration. The held joints stay within a fraction of a milliradian.
#
# ## Figure 5.8
#
# Wrist 3 of every recording over time, the turning phase drawn thick, coloured by $c$. The
# thesis' figure shows the same signals after cropping.

# %%
data = ur.real_dataset(cfg["n_steps"], split_seed=SEED)
ur.figure_5_8(recordings, data)
plt.show()
print(f"{data.demos!r}; held out (two per turn count): recordings {data.test_idx.tolist()} "
      f"with c = {data.demos.labels[data.test_idx].tolist()}")

# %% [markdown]
# `ur.real_dataset` resamples each turning phase to a fixed number of evenly spaced times
# (linear interpolation in the time stamps), so that a trajectory's normalised time
# $t \in [0, 1]$ runs from the first twist to the end of the last return. Two recordings of
# each turn count are held out (16 train, 8 test), drawn with the seed.
#
# The networks see the columns normalised with the training set's mean and standard deviation,
# with one exception: a column that spreads by less than `ur.MIN_SCALE` = 0.01 rad is only
# centred. The five held joints spread by about $10^{-4}$ rad over the training set (sensor
# noise, and the grasp differing by fractions of a milliradian between runs); divided by that,
# the noise would become targets as large as wrist 3's strokes. Notebook 05c's held joints are
# exactly constant and are treated the same way.

# %%
spread = data.demos.Y[data.train_idx].reshape(-1, 7).std(axis=0)
print("std of each column over the training set (rad; the gripper in [0, 1]):",
      [f"{v:.1e}" for v in spread])
print("normaliser scale:", [f"{v:.2g}" for v in data.normaliser.scale])
assert np.all(data.normaliser.scale[:5] == 1.0) and np.all(data.normaliser.scale[5:] < 1.0)
#
# ## The thesis' recipe, and ours
#
# **The thesis** (Section 5.3.3): 20 recordings of 8 dimensions ("7-dimensional joints and
# 1-dimensional gripper values"), normalised; one CNMP and one PEMP trained simultaneously;
# Figure 5.9 shows two tests during training, and the claim is that PEMP reaches much lower
# loss and models the rhythmic wrist 3 better. The author's code resampled the turning phase to
# 2500 steps and trained three layers of 512 units at a learning rate of 7e-5 on a GPU.
#
# **Ours**, every deviation listed:
#
# 1. All 24 public recordings, split 16/8 stratified by turn count (the thesis does not say
#    what it tested on).
# 2. Seven columns: a UR10 has six joints, and the eighth "dimension" is the gripper; we use its
#    position command (0/1). The recordings' gripper-force column is -1 throughout and is left
#    out.
# 3. The turning phase is found from the joint speeds (above) and resampled to
#    `cfg["n_steps"]` steps (400 in `quick` and `full`), not 2500, to keep the trainings short.
# 4. The networks of notebook 05c: two hidden layers (64, 128 or 256 units by profile; 256 in
#    `full`), Adam at 1e-3 with a cosine decay, the same batches and seed for both networks;
#    only the phase input differs ($t$ for CNMP, the 27-dimensional positional encoding of the
#    step index with the author's scale 0.2 for PEMP).
# 5. The loss is the beta-NLL with $\beta = 1$ (Seitzer et al. 2022), not the plain Gaussian
#    NLL: five of the seven columns hardly change, and notebook 05c shows that the plain NLL
#    then keeps the networks from learning wrist 3.
# 6. Both networks, and the contextual ProMP of notebook 05a that we add, are conditioned on
#    the start point of a held-out recording and its $g = c/6$, and predict all steps.
# 7. The normaliser only centres the held joints (above); the section "Unit-variance
#    normalisation against centring" at the end measures what scaling them would do.
# 8. Three training seeds in `quick` and `full` (the thesis trained one of each), held-out
#    mean squared error in radians², and a significance test over the seeds.

# %% [markdown]
# ## Training CNMP and PEMP
#
# Both networks are trained on every seed through `lfdbook.runner.run_jobs`
# (`common.train_periodic_grid`, the code of notebook 05c). While they train, each records its
# predictions for two held-out recordings (one with three twists, one with six) at a quarter,
# half and the end of training: the material of Figure 5.9.

# %%
labels_test = data.test.labels
shown = [int(np.flatnonzero(labels_test == labels_test.min())[0]),
         int(np.flatnonzero(labels_test == labels_test.max())[0])]
every = cfg["n_iters"] // 4
grid = common.train_periodic_grid(data.train, ("CNMP", "PEMP"), train_seeds,
                                  n_iters=cfg["n_iters"], size=cfg["size"],
                                  snapshot=ur.snapshot_fn(data, shown), snapshot_every=every,
                                  **cfg["recipe"])
for (seed, kind), run in grid.items():
    run["pred"] = ur.network_predictions(run["model"], data)
    h = run["history"]
    print(f"seed {seed} {kind}: {run['n_params']} parameters, {cfg['n_iters']} iterations in "
          f"{run['wall_s']:.1f} s; final beta-NLL {np.mean(h.loss[-20:]):.4f}, plain NLL "
          f"{np.mean(h.parts['nll'][-20:]):.3f}")

fig, ax = plt.subplots(figsize=(8, 2.8))
for kind, style in (("CNMP", "C1"), ("PEMP", "C0")):
    h = grid[(SEED, kind)]["history"]
    ax.plot(h.iters, h.parts["nll"], lw=0.8, color=style, label=f"{kind} (seed {SEED})")
ax.set_xlabel("iteration")
ax.set_ylabel("training NLL (plain)")
ax.legend()
plt.show()

# %% [markdown]
# The curves are the plain Gaussian NLL of the training batches (logged beside the beta-NLL
# that drives the updates), the quantity whose fall the thesis compares.
#
# ## The contextual ProMP
#
# The ProMP of notebook 05a: 30 normalised radial basis functions per column, the weights of
# each training recording, and a Gaussian mixture over $[g, w]$ with one component per turn
# count. For a held-out recording the mixture is conditioned on its $g$, which gives a Gaussian
# over the weights, and that Gaussian is conditioned on the start point,
#
# $$\mu_w' = \mu_w + \Sigma_w \Phi_0^\top (\Phi_0 \Sigma_w \Phi_0^\top + R)^{-1}
#   (y_0 - \Phi_0 \mu_w),$$
#
# with $\Phi_0$ the basis at $t = 0$ and $R$ the fit residual per column; the prediction is
# $\Phi(t)\mu_w'$. Its fit is deterministic, so it has one "seed".

# %%
promp = ur.fit_promp(data, ur.PROMP_WEIGHTS, seed=SEED)
promp_pred = ur.promp_predictions(promp, data)

# %% [markdown]
# ## Held-out error
#
# For each held-out recording $i$ and method, the wrist-3 error is
# $\frac{1}{T}\sum_k (\hat q_{5}(t_k) - q_{i,5}(t_k))^2$ over the $T$ steps, and the all-joint
# error averages the same over the six joints (the gripper command is left out). The table
# gives the mean over the eight held-out recordings for each training seed.

# %%
errors = {kind: [ur.heldout_errors(grid[(s, kind)]["pred"], data) for s in train_seeds]
          for kind in ("CNMP", "PEMP")}
errors["ProMP"] = [ur.heldout_errors(promp_pred, data)]
flat = data.test.Y[..., ur.WRIST3].var(axis=1).mean()
print(f"{'method':6s} {'wrist 3 per seed (rad^2)':>40s} {'mean':>8s}   {'all joints':>10s}")
for kind, per in errors.items():
    w3 = [e["wrist3"].mean() for e in per]
    print(f"{kind:6s} {' '.join(f'{v:9.5f}' for v in w3):>40s} {np.mean(w3):8.5f}   "
          f"{np.mean([e['joints'].mean() for e in per]):10.6f}")
print(f"holding each recording's mean wrist-3 angle would score {flat:.4f} rad^2")
tests = {other: common.compare_over_seeds({kind: [e["wrist3"] for e in per]
                                           for kind, per in errors.items()}, "PEMP", other)
         for other in ("CNMP", "ProMP")}
for other, t in tests.items():
    welch = "n/a" if t["welch_p"] is None else f"{t['welch_p']:.2g}"
    print(f"PEMP vs {other}: ratio of mean wrist-3 errors {t['ratio']:.3f}; one-sided Welch p "
          f"over seeds {welch}; one-sided Wilcoxon p over the {len(data.test_idx)} held-out "
          f"recordings {t['wilcoxon_p']:.3g}; recordings where PEMP is better "
          f"{t['tests_won']:.0%}")

# %% [markdown]
# The flat prediction (the line before the tests) is the yardstick: a method near it has not
# learned the strokes at all. In our `quick` and `full` runs PEMP's error was a small fraction
# of it on every seed, while CNMP's stayed close to it: with linear time and the same budget,
# CNMP predicts little more than each recording's mean angle and smooths the strokes away.
# The two tests compare PEMP with the others:
# [Welch's t-test](00s_statistics.ipynb#welchs-t-test) over
# the per-seed means asks whether the gap is larger than the spread between training seeds,
# the Wilcoxon signed-rank test over the eight held-out recordings (each averaged over seeds)
# whether PEMP wins recording by recording. The contextual ProMP is a strong baseline here: the
# real recordings are nearly identical within a turn count (one scripted controller), so a
# ProMP with one mixture component per count only has to reproduce each count's mean shape,
# which 30 basis functions per column can. In the `quick` run (1800 iterations of the medium
# networks) it was the most accurate of the three; in the `full` run (6000 iterations of the
# thesis-size networks) PEMP's error fell below the ProMP's on all eight held-out recordings,
# about 0.0004 against 0.0006 rad², while CNMP's stayed at 0.16-0.23.

# %% [markdown]
# ## Figure 5.9
#
# The two held-out recordings of the figure, wrist 3, at a quarter, half and the end of
# training (seed `SEED`), both networks conditioned on the start point and $g$.

# %%
iterations = sorted(grid[(SEED, "PEMP")]["snapshots"])  # a quarter, half, 3/4 and the end
show_iters = [iterations[0], iterations[1], iterations[-1]] if len(iterations) >= 3 else iterations
ur.figure_5_9({kind: grid[(SEED, kind)] for kind in ("CNMP", "PEMP")}, data, shown, show_iters)
plt.show()

# %% [markdown]
# ## Simulation against reality: forward kinematics
#
# The simulated UR10 of notebook 05c is the URDF of `example-robot-data`. If its kinematics
# are the real arm's, its forward kinematics at the recorded joint angles must give the
# recorded end-effector poses. `ur.fk_check` computes, for every sample of every recording,
# the position of the URDF's `tool0` frame (in the `base_link` frame, which is the MuJoCo world
# frame) and its orientation, against the recorded pose: the position error
# $\|p_{FK} - p_{rec}\|$ in mm and the angle of the relative rotation
# $2 \arccos |\langle q_{FK}, q_{rec}\rangle|$ in degrees. No transform between the frames is
# estimated: none is needed.

# %%
fk = ur.fk_check(recordings)
print(f"{'':22s} {'mean':>8s} {'median':>8s} {'95 %':>8s} {'max':>8s} {'samples':>8s}")
for key, s in fk["summary"].items():
    unit = "mm" if key.startswith("pos") else "deg"
    part = "all samples" if key.endswith("all") else "arm still"
    print(f"{unit + ', ' + part:22s} {s['mean']:8.4f} {s['median']:8.4f} {s['p95']:8.4f} "
          f"{s['max']:8.4f} {s['n']:8d}")
ur.figure_fk(fk)
plt.show()
assert fk["summary"]["pos_mm_still"]["max"] < 1.0 and fk["summary"]["rot_deg_still"]["max"] < 0.1

# %% [markdown]
# While the arm stands still the model and the robot agree to hundredths of a millimetre and
# thousandths of a degree: the URDF's `tool0` is the frame the robot reported, in the same base
# frame. The larger errors all come from moving samples: a joint reading and a pose message
# are not stamped at the same instant, and at the arm's 0.3 rad/s a few milliseconds of skew are
# a few millimetres at the tool (the orientation error during the turning, about 0.14°, is
# wrist 3 turning for 8 ms). The kinematics agree, so the replay below is meaningful.
#
# ## Replaying turning phases in the simulated bottle scene
#
# The simulated thermos stands where the grasp pose of notebook 05c (`ur10.Q_GRASP`) puts the
# gripper, not where the real thermos stood, so `ur.sim_targets` sets the five held joints to
# that pose and keeps wrist 3 and the gripper command as they are; the held joints do not move
# during the turning anyway. `ur10.execute` grasps at the first row and follows the targets
# for the phase's duration. A cap that never slips turns by the wrist-3 travel with the gripper
# closed, $2\pi$ for every real recording; we report the cap's turn over that travel. The
# networks' trajectories get the duration of their turn count's training recordings.

# %%
n_replay = min(cfg["n_replay"], len(data.test_idx))
replays = {"recorded": [], "PEMP": [], "CNMP": []}
for k in range(n_replay):
    i = int(data.test_idx[k])
    c = int(data.demos.labels[i])
    replays["recorded"].append(ur.replay(data.demos.Y[i], data.durations[i]))
    for kind in ("PEMP", "CNMP"):
        replays[kind].append(ur.replay(grid[(SEED, kind)]["pred"][k], data.duration_for(c)))
print(f"{'source':9s} {'cap turn (rad)':>16s} {'closed travel (rad)':>20s} {'turn / travel':>14s}")
cap_fraction = {}
for src, rs in replays.items():
    turn = np.array([r["turn"] for r in rs])
    travel = np.array([r["travel"] for r in rs])
    cap_fraction[src] = turn / np.maximum(travel, 1e-9)
    print(f"{src:9s} {turn.mean():16.3f} {travel.mean():20.3f} {cap_fraction[src].mean():14.3f}")
print(f"({n_replay} held-out recordings, c = "
      f"{data.demos.labels[data.test_idx[:n_replay]].tolist()})")
assert cap_fraction["recorded"].min() > 0.9, cap_fraction

# %% [markdown]
# The recorded turning phases open the simulated bottle: the cap follows wrist 3 while the
# fingers are closed and stays put while they are open, so it turns by nearly the full closed
# travel. A generated trajectory turns it as far as its gripper command is closed while its
# wrist 3 strokes; blurred strokes or a gripper command that hovers near one half lose turn.

# %%
fig, axes = plt.subplots(1, 3, figsize=(12, 2.8), sharey=True)
for ax, src in zip(axes, replays, strict=True):
    roll = replays[src][0]["rollout"]
    ax.plot(roll.times, roll.targets[:, ur.WRIST3], lw=1, label="wrist 3 target")
    ax.plot(roll.times, roll.targets[:, 6], lw=1, label="gripper command")
    ax.plot(roll.times, -roll.cap_angle if roll.total_turn < 0 else roll.cap_angle, lw=2,
            label="cap turn")
    ax.set_title(f"{src}, c = {int(data.demos.labels[data.test_idx[0]])}")
    ax.set_xlabel("time (s)")
axes[0].set_ylabel("rad")
axes[0].legend(fontsize=7)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## The claims
#
# The thesis' claim for Figure 5.9: PEMP models the rhythmic wrist-3 data better than CNMP. We
# state it as: PEMP's held-out wrist-3 error, averaged over the training seeds, is lower than
# CNMP's, with a one-sided Welch p-value below 0.05 over the seeds. The check prints the
# outcome whichever way it comes out; under `quick` and `full` the notebook asserts what held
# for every seed we tried: PEMP's and the ProMP's errors are well below the flat prediction,
# and PEMP's is below CNMP's.

# %%
w3_mean = {kind: float(np.mean([e["wrist3"].mean() for e in per]))
           for kind, per in errors.items()}
welch = tests["CNMP"]["welch_p"]
claim = bool(w3_mean["PEMP"] < w3_mean["CNMP"] and welch is not None and welch < 0.05)
print(f"PEMP {w3_mean['PEMP']:.5f} vs CNMP {w3_mean['CNMP']:.5f} rad^2 (Welch p {welch}); "
      f"ProMP {w3_mean['ProMP']:.5f}: the thesis' claim holds here: {claim}")
if PROFILE != "smoke":
    assert w3_mean["PEMP"] < 0.25 * flat and w3_mean["ProMP"] < 0.1 * flat, (w3_mean, flat)
    assert w3_mean["PEMP"] < w3_mean["CNMP"], w3_mean

# %% [markdown]
# ## Unit-variance normalisation against centring (`full` profile)
#
# Why the held joints are only centred: PEMP trained exactly as above (same size, seed and
# loss) for a quarter of the iterations, once on the data normalised to unit variance in every
# column (`min_scale=1e-8`, as notebook 05a normalises) and once as above.

# %%
if PROFILE == "full":
    n_short = cfg["n_iters"] // 4
    evidence = {}
    for label, scale in (("unit variance", 1e-8), ("held joints centred", ur.MIN_SCALE)):
        d_b = ur.real_dataset(cfg["n_steps"], split_seed=SEED, recordings=recordings,
                              min_scale=scale)
        run_b = common.train_periodic("PEMP", d_b.train, n_iters=n_short, size=cfg["size"],
                                      seed=SEED, **cfg["recipe"])
        evidence[label] = ur.heldout_errors(ur.network_predictions(run_b["model"], d_b),
                                            d_b)["wrist3"]
        print(f"PEMP, {label}, {n_short} iterations: held-out wrist-3 MSE "
              f"{evidence[label].mean():.4f} rad^2")
    print(f"flat prediction {flat:.4f} rad^2; unit variance / centred: "
          f"{evidence['unit variance'].mean() / evidence['held joints centred'].mean():.1f}")
    assert evidence["held joints centred"].mean() < evidence["unit variance"].mean(), evidence

# %% [markdown]
# ## Saving the results (`full` profile)

# %% tags=["remove-input"]
if PROFILE == "full":
    from pathlib import Path

    from lfdbook.results import ExperimentResult, ResultRow

    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    rows = []
    for kind, per in errors.items():
        for metric, key in (("heldout_wrist3_mse", "wrist3"), ("heldout_joints_mse", "joints")):
            rows.append(ResultRow.over_seeds(kind, ur.DATASET, metric,
                                             [e[key].mean() for e in per]))
    for other, t in tests.items():
        if t["welch_p"] is not None:  # None against the one-"seed" ProMP
            rows.append(ResultRow.single(f"PEMP vs {other}", ur.DATASET, "wrist3_welch_p",
                                         t["welch_p"], statistic="p_value",
                                         n=len(train_seeds)))
        rows.append(ResultRow.single(f"PEMP vs {other}", ur.DATASET, "wrist3_wilcoxon_p",
                                     t["wilcoxon_p"], statistic="p_value",
                                     n=len(data.test_idx)))
    for key, s in fk["summary"].items():
        rows.append(ResultRow.single("MuJoCo UR10 FK", ur.DATASET, f"fk_{key}_mean", s["mean"],
                                     statistic="mean", n=s["n"]))
        rows.append(ResultRow.single("MuJoCo UR10 FK", ur.DATASET, f"fk_{key}_max", s["max"],
                                     statistic="max", n=s["n"]))
    for src, frac in cap_fraction.items():  # one fraction per held-out recording
        rows.append(ResultRow.over_tests(f"replay {src}", ur.DATASET, "cap_turn_fraction",
                                         frac.tolist()))
    for label, e in evidence.items():
        rows.append(ResultRow.single(f"PEMP ({label}, {n_short} iterations)", ur.DATASET,
                                     "heldout_wrist3_mse", e.mean(), statistic="mean",
                                     n=int(e.size)))
    rows.append(ResultRow.single("PEMP vs CNMP", ur.DATASET, "claim", claim, statistic="claim",
                                 n=len(train_seeds)))
    command = "make reproduce (notebooks/05d_ur10_real.py, PROFILE=full)"
    path = ExperimentResult("ur10_real", PROFILE, train_seeds, rows,
                            time.perf_counter() - notebook_start, command).save(out)
    print("wrote", path.name, "with", len(rows), "rows")

# %% [markdown]
# ## Summary
#
# * The real recordings have a clear structure that the data reveal without labels: the
#   turning phase is where five joints hold and wrist 3 moves, and the turn count is the
#   number of wrist-3 strokes; each stroke is $2\pi/c$, so every run turns the cap once.
# * Given the turn count and the start point, PEMP reproduces held-out wrist 3 closely on
#   every training seed, while CNMP with linear time stays near a flat prediction with the same
#   networks, data and budget: the thesis' claim for Figure 5.9 holds on its own data, and the
#   gap is far larger than the spread between seeds (the tests above).
# * The recordings of one turn count are nearly identical, so the contextual ProMP, with one
#   mixture component per count, is a strong baseline; PEMP needs the `full` budget to pass it.
# * The held joints' normalisation matters as much as the loss did in notebook 05c: scaled to
#   unit variance, their sub-milliradian noise keeps PEMP from learning wrist 3.
# * The MuJoCo UR10 of `example-robot-data` has the real arm's kinematics: at rest its `tool0`
#   frame is within hundredths of a millimetre of the recorded pose; the larger errors while
#   moving are the skew between joint and pose time stamps.
# * Replayed in the simulated bottle scene, the recorded turning phases turn the cap by almost
#   their full closed-gripper travel, and the generated ones as far as their strokes and
#   gripper commands allow.
#
# ## Exercises
#
# 1. **check** Change the hold threshold of `ur10_real.turning_phase` to 0.01 and to 0.2 rad/s.
#    Which recordings change their phase, and does any turn count change?
# 2. **check** Condition the networks on the start point *and* the middle of each held-out
#    recording (`common.start_predictions(model, data.test, data.normaliser, obs_steps=[0,
#    199])`). Which method gains most?
# 3. **explore** Train on turn counts 3, 4 and 6 only and test on the five-twist recordings.
#    Does any method interpolate the shape (stroke $2\pi/5$) and the duration from $g$?
# 4. **explore** Fit the ProMP with 15, 30 and 60 basis functions per column. Where does it
#    start to lose the corners of the strokes?
# 5. **research** The real recordings vary little within a turn count. Add the variation the
#    thesis' controller did not have (random stroke amplitudes, pauses) to the simulated
#    expert of notebook 05c, and find where PEMP's advantage over the contextual ProMP appears.
