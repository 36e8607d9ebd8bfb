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
# # Failure prediction: knowing when the learned controller is guessing
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * say which input rows a failure predictor should flag, from where the training data ends;
# * train a Random Network Distillation and a GAN detector on the local controller's rows;
# * measure how well a detector separates novel rows from ordinary ones (ROC AUC, false alarms at a
#   threshold);
# * hand control to a fallback controller with a hysteresis and count the hand-overs.
#
# **Prerequisites**: [03a](03a_nav_world.ipynb) and [03c](03c_local_controller.ipynb) (the local
# controller). Concepts: a ROC curve, a GAN's discriminator.
#
# **Time**: `quick` about 3.5 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# A CNP trained on demonstrations answers every query, also those far from anything it was shown,
# and there its velocity command is an extrapolation nobody checked. Thesis Sections 3.2.3 and
# 3.2.4 put a watchman next to the Data-Driven Local Controller: a **Failure Prediction Module**
# scores every input row for "how unlike the training rows is this?", and while the answer is
# "very", the **Hand-Crafted Reactive Controller** (the Social Force Model) drives instead. The
# thesis tries two detectors:
#
# * a **GAN** (Eq. 3.2, Table B.5) trained on the pedestrian part of the rows, whose
#   discriminator output serves as "probability that this row looks like training data";
# * **Random Network Distillation** (RND, Burda et al. 2018; Table B.6): a fixed, randomly
#   initialised network and a second network trained to imitate it on the training rows; where
#   the imitation is poor, the row is new. The thesis keeps RND because the GAN is unstable.
#
# This notebook builds both on the local controller's rows (`lfdbook.nav.failure`), defines the
# states that should alarm them, measures how well each one separates those from ordinary rows
# (ROC AUC, false alarms at the threshold), and shows the hand-over with hysteresis in a
# cluttered scene.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import time

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

import lfdbook
from lfdbook.nav import failure as fl
from lfdbook.nav import plots
from lfdbook.nav.arbiter import Hysteresis
from lfdbook.nav.local_controller import default_n_demos, trained_local_controller
from lfdbook.nav.metrics import THESIS_ZONES
from lfdbook.nav.scenarios import book_suite
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import SocialNavEnv, rollout
from lfdbook.profiles import by_profile
from lfdbook.seeding import seed_everything

notebook_start = time.perf_counter()
rng = seed_everything(SEED)
seeds = by_profile(PROFILE, smoke=[SEED], quick=[SEED], full=[SEED, SEED + 1, SEED + 2])
n_heldout_demos = by_profile(PROFILE, smoke=30, quick=300, full=300)
n_ood = by_profile(PROFILE, smoke=1000, quick=5000, full=5000)
n_clutter = by_profile(PROFILE, smoke=10, quick=50, full=50)
grid_n = by_profile(PROFILE, smoke=41, quick=121, full=121)
print(f"profile {PROFILE}: detector seeds {seeds}, {default_n_demos('sim', PROFILE)} training "
      f"demonstrations, RND {fl.train_settings('rnd', PROFILE)['n_iters']} and GAN "
      f"{fl.train_settings('gan', PROFILE)['n_iters']} iterations")

# %% [markdown]
# ## What the local controller has seen
#
# The detectors watch the local controller's input row
# `[goal_dx, goal_dy, ped_dx, ped_dy, mask]`: goal and nearest pedestrian relative to the robot,
# the slot empty (mask 0) when nobody is within the controller's 4 m sensor range. The training
# rows are those of the SFM demonstrations the CNP learned from (Appendix A.2, stream 0).
#
# The distribution of the nearest pedestrian's distance tells where the data ends: the SFM
# demonstrator keeps its distance, so **no training row has a pedestrian closer than about
# 0.74 m**. A robot that finds a person at 0.5 m asks the CNP something it was never shown.

# %%
train_rows = fl.default_training_rows(PROFILE)
held_in = fl.held_out_rows(n_heldout_demos, seed=1, max_rows=by_profile(
    PROFILE, smoke=3000, quick=20000, full=20000))
has_ped = train_rows[:, 4] > 0.5
ped_d = np.hypot(train_rows[has_ped, 2], train_rows[has_ped, 3])
goal_d = np.hypot(train_rows[:, 0], train_rows[:, 1])
print(f"{len(train_rows)} training rows, {100 * (~has_ped).mean():.1f} % with nobody in range; "
      f"{len(held_in)} held-out rows (demonstrations of stream 1)")
print(f"nearest pedestrian: closest {ped_d.min():.2f} m, 0.1 % quantile "
      f"{np.quantile(ped_d, 0.001):.2f} m; goal distance at most {goal_d.max():.1f} m")

fig, axes = plt.subplots(1, 2, figsize=(10, 3.2), layout="constrained")
axes[0].hist(ped_d, bins=np.linspace(0, 4, 81), color="0.5")
axes[0].axvspan(fl.COLLISION_DISTANCE, 0.6, color="tab:red", alpha=0.3,
                label="close-pedestrian OOD set")
axes[0].axvline(THESIS_ZONES[0], color="tab:red", ls="--", label="intimate zone (0.5 m)")
axes[0].set(xlabel="nearest pedestrian distance [m]", ylabel="training rows")
axes[0].legend(fontsize=8)
axes[1].hist(goal_d, bins=np.linspace(0, 26, 105), color="0.5")
axes[1].axvspan(15, 25, color="tab:purple", alpha=0.3, label="far-goal OOD set")
axes[1].set(xlabel="goal distance [m]", ylabel="training rows")
axes[1].legend(fontsize=8)
plt.show()

# %% [markdown]
# ## The states that should raise an alarm
#
# Out-of-distribution (OOD) rows the robot can really meet and the CNP never saw, each
# (except the cluttered set) built from held-out rows with one part moved outside the data:
#
# * **close pedestrian**: the goal of a held-out row, the pedestrian at a distance uniform between
#   touching (0.43 m, the two radii) and 0.6 m, at any bearing. These are the states just
#   before a collision; a wrong command here is a wrong command at contact range.
# * **cluttered, intimate zone**: the 50 cluttered corridor scenes of the thesis' ablation
#   (`cluttered_50.json`, 8-14 standing people) driven by a robot that heads straight for the goal
#   at 0.5 m/s and ignores everyone (`StraightLineController`, a stand-in for a controller that
#   has lost its avoidance); kept are the steps whose nearest person is inside the intimate zone
#   (< 0.5 m). These are the states of Figure 3.14(a), when the data-driven robot runs into
#   people.
# * **far goal**: a held-out row whose goal vector is stretched to 15-25 m (the demonstrations'
#   tasks are at most ~12.6 m). A global controller that hands over a distant via-point produces
#   these rows, and so does a local controller sent straight to the end of the thesis' 13 m
#   corridor; the CNP's output there has no data behind it either.
#
# The in-distribution side is the held-out rows: other demonstrations of the same simulator and
# demonstrator. (The CNP itself never comes that close to anybody in the cluttered scenes: it
# slows down and gets stuck instead. Its rows there are unusual too, as the arbitration below
# shows, but there is no ground truth for "unusual" other than this kind of construction.)

# %%
clutter_suite = list(book_suite("cluttered_50.json"))[:n_clutter]
clutter_rows, clutter_eps = fl.cluttered_rows(fl.StraightLineController(0.5), clutter_suite)
ood = {"close_pedestrian": fl.close_pedestrian_rows(held_in, n_ood, seed=SEED),
       "cluttered_intimate": clutter_rows,
       "far_goal": fl.far_goal_rows(held_in, n_ood, seed=SEED)}
ood["all_ood"] = np.concatenate(list(ood.values()))
n_coll = sum(e.collision for e in clutter_eps)
print(f"straight-line robot in {len(clutter_suite)} cluttered scenes: {n_coll} collisions, "
      f"{len(clutter_rows)} steps inside the intimate zone")
for name, rows in ood.items():
    print(f"  {name:20s} {len(rows):6d} rows")

# %% [markdown]
# ## RND
#
# Target and predictor are MLPs with three hidden layers of 512 and ELU (Table B.6), 64
# outputs; the predictor is trained with Adam to reproduce the target on the training rows, and
# the novelty of a row is the mean squared difference of their outputs. The inputs are
# standardised with the training rows' mean and spread, stored with the detector.
#
# **One departure, and why.** The thesis feeds `[d_goal, d_ped]` as Cartesian vectors. With
# those, a pedestrian at 0.5 m lies *inside* the cloud of training rows (around the origin of
# `ped_dx, ped_dy`, whose spread is 1.7 m), in a small hole the data leaves, and a smooth
# network fills such a hole: the novelty hardly rises there (the comparison below). The book's
# RND sees the pedestrian in polar form, `cos`, `sin` of the bearing and `log r`, where the
# hole becomes the low end of `log r`, an edge the predictor has no data beyond. The mask is one
# more input (the pedestrian features are zero when the slot is empty), so rows with nobody in
# range are judged by their goal. The threshold is the 99 % quantile of the novelty on the last
# 10 % of the training demonstrations, which the predictor does not train on: a per-step false
# alarm rate of 1 % on in-distribution rows.

# %%
t0 = time.perf_counter()
rnd = {s: fl.trained_detector("rnd", PROFILE, seed=s) for s in seeds}
rnd_raw = fl.trained_detector("rnd", PROFILE, seed=SEED, inputs="raw")
print(f"RND detectors ready [{time.perf_counter() - t0:.0f} s]; seed {SEED}: threshold "
      f"{rnd[SEED].threshold:.3g}")

fig, ax = plt.subplots(figsize=(5, 3), layout="constrained")
ax.semilogy(rnd[SEED].history["iters"], rnd[SEED].history["loss"], label="polar inputs")
ax.semilogy(rnd_raw.history["iters"], rnd_raw.history["loss"], label="raw inputs (thesis)")
ax.set(xlabel="iteration", ylabel="predictor loss", title="RND training")
ax.legend()
plt.show()

# %% [markdown]
# ## GAN
#
# Generator and discriminator have two hidden layers of 128 with ReLU, the generator draws 64-D
# standard Gaussian noise, both use Adam with learning rate 1e-4 (Table B.5; `betas=(0.5,
# 0.999)`, the usual GAN choice, since the thesis gives none). The GAN sees `[d_ped]` only, raw,
# as the thesis says, so it cannot notice a far goal by construction. The loss is Eq. 3.2 with
# the generator's non-saturating form (`-log D(G(z))` instead of `log(1 - D(G(z)))`, same fixed
# point, stronger gradients early on). The OOD score is `-log D(x)`; the threshold is set as for
# RND. Rows with nobody in range score 0 (the training rows contain such rows, so they are
# ordinary).

# %%
t0 = time.perf_counter()
gan = {s: fl.trained_detector("gan", PROFILE, seed=s) for s in seeds}
print(f"GAN detectors ready [{time.perf_counter() - t0:.0f} s]; seed {SEED}: threshold "
      f"{gan[SEED].threshold:.3g}")
h = gan[SEED].history
fig, ax = plt.subplots(figsize=(5, 3), layout="constrained")
ax.plot(h["iters"], h["loss"], label="discriminator")
ax.plot(h["iters"], h["loss_g"], label="generator")
ax.axhline(2 * np.log(2), color="0.5", ls=":", label="equilibrium, D = 1/2")
ax.set(xlabel="iteration", ylabel="loss", title="GAN training")
ax.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## Where each detector says "unknown"
#
# Score maps over the pedestrian's position relative to the robot, for a goal 6 m ahead
# (`goal_rel = (6, 0)`), drawn as `log10(score / threshold)`: red is above the threshold (the
# fallback would drive). Grey dots are the pedestrian positions of training rows with a goal
# near `(6, 0)`. The third panel moves the goal instead, with a pedestrian 2 m to the robot's
# left.

# %%
lim = 5.0
axis = np.linspace(-lim, lim, grid_n)
gx, gy = np.meshgrid(axis, axis)
ped_grid = np.zeros((gx.size, 5))
ped_grid[:, 0], ped_grid[:, 2], ped_grid[:, 3], ped_grid[:, 4] = 6.0, gx.ravel(), gy.ravel(), 1
goal_axis = np.linspace(-25, 25, grid_n)
ggx, ggy = np.meshgrid(goal_axis, goal_axis)
goal_grid = np.zeros((ggx.size, 5))
goal_grid[:, 0], goal_grid[:, 1], goal_grid[:, 3], goal_grid[:, 4] = ggx.ravel(), ggy.ravel(), 2, 1
near_goal = (np.hypot(train_rows[:, 0] - 6, train_rows[:, 1]) < 1) & has_ped

maps = [("RND", rnd[SEED], ped_grid, axis, "pedestrian"),
        ("GAN", gan[SEED], ped_grid, axis, "pedestrian"),
        ("RND", rnd[SEED], goal_grid, goal_axis, "goal")]
fig, axes = plt.subplots(1, 3, figsize=(14, 4.4), layout="constrained")
for ax, (name, det, grid, ax_vals, what) in zip(axes, maps, strict=True):
    z = np.log10(np.maximum(det.score(grid), 1e-12) / det.threshold).reshape(grid_n, grid_n)
    im = ax.pcolormesh(ax_vals, ax_vals, z, cmap="RdBu_r", vmin=-3, vmax=3, shading="auto")
    ax.contour(ax_vals, ax_vals, z, levels=[0], colors="k", linewidths=1)
    if what == "pedestrian":
        pts = train_rows[near_goal][::7]
        ax.plot(pts[:, 2], pts[:, 3], ".", color="0.4", ms=1, alpha=0.5)
        ax.add_patch(plt.Circle((0, 0), THESIS_ZONES[0], fill=False, color="k", ls="--"))
        ax.set(title=f"{name}: pedestrian at (x, y), goal at (6, 0)")
    else:
        ax.add_patch(plt.Circle((0, 0), goal_d.max(), fill=False, color="k", ls="--"))
        ax.set(title=f"{name}: goal at (x, y), pedestrian at (0, 2)")
    ax.plot(0, 0, "o", color="tab:blue")
    ax.set(aspect="equal", xlabel="x relative to the robot [m]", ylabel="y [m]")
fig.colorbar(im, ax=axes, label="log10(score / threshold)", shrink=0.8)
plt.show()

# %% [markdown]
# RND draws the boundary where the data ends: a disc of "unknown" around the robot (nobody was
# ever that close), and goals beyond the range the demonstrations cover well (dashed: the
# longest one). Its outer "unknown" ring at about 4 m is the controller's sensor range: beyond
# it the training rows have an empty slot, so a *filled* slot out there is new as well (the
# controller's own rows never contain one, it empties the slot). The GAN's map bears little
# relation to the data: its discriminator only has to tell training rows from the generator's
# samples, and what it says about places neither of them visits is arbitrary.

# %% [markdown]
# ## Detection quality
#
# Score histograms of held-out in-distribution rows against each OOD set (seed 0), and the ROC
# curves: the fraction of OOD rows caught against the fraction of ordinary rows flagged, as the
# threshold moves. The dot on each curve is the calibrated threshold.

# %%
def rates(det, rows_in, rows_out):
    """(false-alarm rate, detection rate) at the detector's threshold."""
    return float(det.is_ood(rows_in).mean()), float(det.is_ood(rows_out).mean())


sets = ["close_pedestrian", "cluttered_intimate", "far_goal"]
colours = {"close_pedestrian": "tab:red", "cluttered_intimate": "tab:orange",
           "far_goal": "tab:purple"}
fig, axes = plt.subplots(2, 2, figsize=(11, 7), layout="constrained")
for col, (name, det) in enumerate([("RND", rnd[SEED]), ("GAN", gan[SEED])]):
    s_in = det.score(held_in)
    ax = axes[0, col]
    finite = s_in[np.isfinite(s_in) & (s_in > 0)]
    bins = np.linspace(np.log10(finite.min()), np.log10(finite.max()) + 3, 80)
    ax.hist(np.log10(np.maximum(s_in, 1e-12)), bins=bins, density=True, color="0.5", alpha=0.6,
            label="held-out (in)")
    for s in sets:
        ax.hist(np.log10(np.maximum(det.score(ood[s]), 1e-12)), bins=bins, density=True,
                histtype="step", color=colours[s], label=s)
    ax.axvline(np.log10(det.threshold), color="k", ls="--", label="threshold")
    ax.set(xlabel="log10 score", ylabel="density", title=f"{name} scores")
    ax.legend(fontsize=7)
    ax = axes[1, col]
    for s in sets:
        fpr, tpr, _ = fl.roc_curve(s_in, det.score(ood[s]))
        auc = fl.roc_auc(s_in, det.score(ood[s]))
        ax.plot(fpr, tpr, color=colours[s], label=f"{s}: AUC {auc:.3f}")
        ax.plot(*rates(det, held_in, ood[s]), "o", color=colours[s])
    ax.plot([0, 1], [0, 1], ":", color="0.5")
    ax.set_xscale("symlog", linthresh=1e-3)
    ax.set(xlabel="false-alarm rate (linear below 0.001)", ylabel="detection rate",
           title=f"{name} ROC", xlim=(0, 1))
    ax.legend(fontsize=7, loc="lower right")
plt.show()

# %% [markdown]
# ROC AUC on each set for every detector seed, and the false-alarm rate at the threshold on the
# held-out rows (the threshold was calibrated on the last 10 % of the *training* demonstrations,
# so this is a fresh check of the documented 1 %). The raw-input RND (the thesis' inputs,
# seed 0 only) shows why the book changed them.

# %%
detectors = {"RND": rnd, "GAN": gan, "RND-raw-inputs": {SEED: rnd_raw}}
auc = {m: {s: [] for s in ood} for m in detectors}
false_alarm = {m: [] for m in detectors}
for method, by_seed in detectors.items():
    for det in by_seed.values():
        s_in = det.score(held_in)
        for s in ood:
            auc[method][s].append(fl.roc_auc(s_in, det.score(ood[s])))
        false_alarm[method].append(float((s_in > det.threshold).mean()))

print(f"{'method':16s}" + "".join(f"{s:>21s}" for s in ood) + f"{'false alarms':>15s}")
for method in detectors:
    cells = "".join(f"{np.mean(v):13.3f} ± {np.std(v, ddof=1) if len(v) > 1 else 0:.3f}"
                    for v in auc[method].values())
    print(f"{method:16s}{cells}{100 * np.mean(false_alarm[method]):13.2f} %")

if PROFILE != "smoke":
    # the detector's target (ROC AUC >= 0.95 on the OOD states) and the documented false-alarm rate;
    # margins from real runs (quick, seed 0: AUC >= 0.9999 on every set, 1.4 % false alarms)
    for s in ood:
        assert np.mean(auc["RND"][s]) >= 0.95, (s, auc["RND"][s])
    assert 0.003 < np.mean(false_alarm["RND"]) < 0.03, false_alarm["RND"]
    # raw inputs miss the close pedestrian (real runs: 0.60-0.74)
    assert auc["RND-raw-inputs"]["close_pedestrian"][0] < 0.9, auc["RND-raw-inputs"]
    # the GAN never sees the goal: a far goal is invisible to it
    assert abs(np.mean(auc["GAN"]["far_goal"]) - 0.5) < 0.1, auc["GAN"]["far_goal"]

# %% [markdown]
# ## Why the thesis prefers RND: the GAN's detection quality wanders
#
# The discriminator is a moving target: every generator step changes what it has to tell
# apart. Following the ROC AUC on the close-pedestrian set during one GAN training run (the same
# settings and seed as above) shows how much the detector one gets depends on when training
# stops. The RND's novelty, by contrast, only falls on the training rows as the predictor learns.

# %%
probe_in = held_in[rng.choice(len(held_in), min(3000, len(held_in)), replace=False)]
probe_out = ood["close_pedestrian"][:3000]
trace = {"iters": [], "auc": []}


def follow(iteration, det):
    trace["iters"].append(iteration)
    trace["auc"].append(fl.roc_auc(det.score(probe_in), det.score(probe_out)))


t0 = time.perf_counter()
gan_traced = fl.build_detector("gan", seed=SEED)
settings = fl.train_settings("gan", PROFILE)
gan_traced.fit(train_rows, settings["n_iters"], batch_size=settings["batch_size"],
               log_every=max(settings["n_iters"] // 40, 1), callback=follow, progress=False)
print(f"traced GAN training [{time.perf_counter() - t0:.0f} s]: close-pedestrian AUC between "
      f"{min(trace['auc']):.2f} and {max(trace['auc']):.2f} over training")
fig, ax = plt.subplots(figsize=(6, 3), layout="constrained")
ax.plot(trace["iters"], trace["auc"], ".-", label="GAN")
ax.axhline(np.mean(auc["RND"]["close_pedestrian"]), color="tab:green", ls="--",
           label="RND after training")
ax.set(xlabel="GAN iteration", ylabel="ROC AUC, close pedestrian", ylim=(0, 1.02))
ax.legend()
plt.show()

# %% [markdown]
# ## Handing over and back: hysteresis
#
# A threshold alone would chatter: a score that hovers around it switches controllers at every
# step, and each switch is a jump in the commanded velocity. `Hysteresis(on, off, hold_steps)`
# switches to the fallback as soon as the score exceeds `on`, and back only after `hold_steps`
# consecutive scores below `off <= on`. The book uses `on` = the calibrated threshold, `off` =
# half of it and 10 steps (1 s at 10 Hz). `SafeController` wraps the local controller (the CNP
# of notebook 03c), the SFM fallback and the detector into one world controller and records,
# per step, the score and who drove. The decision is made by `lfdbook.nav.arbiter.Arbiter`, the
# same one the complete pipeline of notebook 03e uses; it counts a hand-over at every step where
# a different controller drives than at the step before.
#
# The local controller does not drive to the final goal directly: the global controller hands
# it via-points. Here a stand-in does that job, a point 4 m ahead on the straight line to the
# goal (`ViaPoint` below). This matters for the detector: the corridor task is 13 m long, just
# beyond the longest demonstration (12.6 m), so a row with the final goal would be a far-goal
# row from the first step and the fallback would never hand back.
#
# Scenes are taken from the cluttered suite; shown is the first one where the CNP, unwatched,
# runs into a person and, watched, does not. The same scene is driven by the straight-line robot
# as well.

# %%
world = SocialNavEnv()
sfm = SFMController.for_env(world)


class ViaPoint:
    """Drive ``primary`` towards a via-point ``lookahead`` metres ahead on the line to the goal."""

    def __init__(self, primary, lookahead=4.0):
        self.primary, self.lookahead = primary, lookahead

    def _via(self, obs):
        pos, to_goal = np.asarray(obs[0:2], float), np.asarray(obs[6:8], float)
        return pos + to_goal * min(1.0, self.lookahead / max(np.hypot(*to_goal), 1e-9))

    def reset(self):
        if callable(getattr(self.primary, "reset", None)):
            self.primary.reset()

    def features(self, obs):  # the row the detector scores: goal_rel is the via-point
        row = fl.row_from_observation(obs)
        row[0:2] = self._via(obs) - np.asarray(obs[0:2], float)
        return row

    def __call__(self, obs, info):
        via = self._via(obs)
        if callable(getattr(self.primary, "set_goal", None)):  # the CNP
            self.primary.set_goal(via)
            return self.primary(obs, info)
        d = via - info["robot_pos"]  # the straight-line robot
        return d * (min(self.primary.speed, np.hypot(*d) / world.dt) / max(np.hypot(*d), 1e-9))


def safe(primary, det):
    return fl.SafeController(primary, sfm, det,
                             hysteresis=Hysteresis(det.threshold, det.threshold / 2, 10))


cnp = trained_local_controller("sim", PROFILE)  # notebook 3c's local CNP
primaries = {"straight line": ViaPoint(fl.StraightLineController(1.0)), "CNP": ViaPoint(cnp)}
lead = primaries["CNP"]
scene, n_scan = clutter_suite[0], by_profile(PROFILE, smoke=2, quick=15, full=15)
for sc in clutter_suite[:n_scan]:
    if rollout(world, lead, sc).collision and not rollout(world, safe(lead, rnd[SEED]),
                                                            sc).collision:
        scene = sc
        break
runs = {}
for name, primary in primaries.items():
    alone = rollout(world, primary, scene)
    watched = safe(primary, rnd[SEED])
    ep = rollout(world, watched, scene)
    runs[name] = (alone, ep, watched)
    print(f"{name:14s} alone: {alone.outcome:24s} with the RND watchman: {ep.outcome:24s} "
          f"fallback drove {watched.fallback_steps}/{ep.num_steps} steps, "
          f"{watched.switches} hand-overs")


# %%
def path_by_controller(ax, ep, active, title):
    plots.plot_episode(ep, ax, time_colour=False, colorbar=False, legend=False, title=title)
    seg = np.stack([ep.robot[:-1], ep.robot[1:]], axis=1)
    colours_ = np.where(active[:, None], np.array([[0.84, 0.15, 0.16, 1]]),
                        np.array([[0.12, 0.47, 0.71, 1]]))
    ax.add_collection(LineCollection(seg, colors=colours_, linewidths=3, zorder=5))
    ax.plot([], [], color="tab:blue", lw=3, label="primary drives")
    ax.plot([], [], color="tab:red", lw=3, label="SFM fallback drives")


fig, axes = plt.subplots(len(runs), 2, figsize=(12, 5 * len(runs)), layout="constrained",
                         squeeze=False, gridspec_kw={"width_ratios": [1, 1.6]})
for row, (name, (alone, ep, watched)) in enumerate(runs.items()):
    path_by_controller(axes[row, 0], ep, watched.active, f"{name} + RND: {ep.outcome}")
    axes[row, 0].plot(*alone.robot.T, ":", color="k", lw=1.5,
                      label=f"{name} alone: {alone.outcome}")
    axes[row, 0].legend(fontsize=7, loc="lower left")
    ax = axes[row, 1]
    t = np.arange(len(watched.scores)) * world.dt
    ax.semilogy(t, watched.scores, color="k", lw=1, label="RND score")
    ax.axhline(watched.hysteresis.on, color="tab:red", ls="--", label="on")
    ax.axhline(watched.hysteresis.off, color="tab:green", ls="--", label="off")
    ax.fill_between(t, 0, 1, where=watched.active, color="tab:red", alpha=0.15,
                    transform=ax.get_xaxis_transform(), label="fallback drives")
    d = np.min(np.hypot(*(ep.peds[:-1] - ep.robot[:-1, None]).transpose(2, 0, 1)), axis=1)
    ax2 = ax.twinx()
    ax2.plot(t, d, color="tab:blue", lw=1, alpha=0.7)
    ax2.set_ylabel("nearest person [m]", color="tab:blue")
    ax.set(xlabel="time [s]", ylabel="score", title=f"{name}: score, thresholds, controller")
    ax.legend(fontsize=7, loc="upper right")
plt.show()

# %% [markdown]
# The fallback takes over as people come close in configurations the demonstrations never showed
# and hands back once the score has stayed below `off` for a second; the colours of the paths
# show who drove where. The scheme has a limit, visible whenever the primary, given control
# back, steers into the same situation again: the straight-line robot always does, and the CNP
# can get stuck in front of a person the same way (it does in the full profile's run). Then the
# two controllers take turns in a cycle: the watchman prevents the collision but cannot make the
# primary find the way. The thesis saw the same trade in its too-cluttered scenes: collisions
# turned into time spent close to people (Section 3.3.5).
#
# Below: the same scene with a plain threshold (`off = on`, release after one calm step). The
# hysteresis matters where the score hovers near the threshold, as the CNP's does: there a plain
# threshold hands control back and forth many times.

# %%
crossings = {name: int(np.count_nonzero(np.diff((w.scores > w.hysteresis.on).astype(int))))
             for name, (_, _, w) in runs.items()}
plain = {}
for name, primary in primaries.items():
    on = rnd[SEED].threshold
    watched_plain = fl.SafeController(primary, sfm, rnd[SEED], hysteresis=Hysteresis(on, on, 1))
    plain[name] = (rollout(world, watched_plain, scene), watched_plain)
for name, (_, ep, watched) in runs.items():
    ep_plain, w_plain = plain[name]
    print(f"{name}: {watched.switches} hand-overs for {crossings[name]} crossings of `on` "
          f"({ep.outcome}); a plain threshold (off = on, no hold): {w_plain.switches} hand-overs "
          f"({ep_plain.outcome})")
if PROFILE != "smoke":
    for name, (_, ep, watched) in runs.items():
        assert watched.switches <= crossings[name], (name, watched.switches, crossings[name])
        assert 0 < watched.fallback_steps < ep.num_steps, name
    alone, ep, _ = runs["straight line"]
    assert alone.collision and not ep.collision, (alone.outcome, ep.outcome)
    alone, ep, watched = runs["CNP"]  # the scan found a scene where the watchman helps
    assert alone.collision and not ep.collision, (alone.outcome, ep.outcome)
    # real runs: 2 hand-overs with hysteresis, 74 with a plain threshold (quick); 12 and 46
    # (full)
    assert plain["CNP"][1].switches > 2 * watched.switches, (plain["CNP"][1].switches,
                                                             watched.switches)

# %% [markdown]
# ## Speed
#
# The module scores one row per control step, so the batch-1 cost matters: the RND is two
# 3 x 512 networks, the GAN's discriminator a 2 x 128 one. At batch 1 the RND is bound by memory
# traffic (4.5 MB of weights per call, more than a core's L2 cache), so it is the slower one; an
# RND of 3 x 256 (untrained, for timing only) reads a quarter of that. Either way, a 10 Hz
# control step has 100 ms.

# %%
row = held_in[0]
for name, det in [("RND", rnd[SEED]), ("GAN", gan[SEED]),
                  ("RND 3 x 256", fl.RNDDetector(hidden=(256, 256, 256)).eval())]:
    reps = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(300):
            det.score(row)
        reps.append((time.perf_counter() - t0) / 300 * 1e3)
    print(f"{name}: {min(reps):.3f} ms per row (best of 5 x 300 calls, this machine)")

# %%
if PROFILE == "full":
    from pathlib import Path

    from lfdbook.results import ExperimentResult, ResultRow

    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    rows = []
    for method in detectors:
        for s in ood:
            rows.append(ResultRow.over_seeds(method, s, "roc_auc", auc[method][s]))
        rows.append(ResultRow.over_seeds(method, "held_out_sim", "false_alarm_rate",
                                         false_alarm[method]))
    wall = time.perf_counter() - notebook_start
    path = ExperimentResult("failure_detection", PROFILE, seeds, rows, wall,
                            "make reproduce (notebooks/03d_failure_prediction.py, "
                            "PROFILE=full)").save(out)
    print("wrote", path.name)

# %% [markdown]
# ## Summary
#
# * The Failure Prediction Module scores every input row of the local controller; the fallback
#   (the SFM) drives while the score is high, with hysteresis so that control changes hands
#   seldom (`lfdbook.nav.failure`: `trained_detector`, `SafeController`; the hand-over itself,
#   `Hysteresis` and the count of hand-overs, is `lfdbook.nav.arbiter`'s).
# * The states that matter are those the demonstrations never contained and the robot can meet:
#   a person closer than the SFM demonstrator ever let anyone come (0.74 m), the moments before
#   a collision in a cluttered scene, a goal beyond the training range.
# * RND separates all three from held-out demonstrations almost perfectly, at a 1 % per-step
#   false-alarm rate, once the pedestrian enters in polar form; with the thesis' raw Cartesian
#   inputs the close pedestrian sits in a hole of the data that the network papers over.
# * The GAN, on the pedestrian alone as in the thesis, detects close pedestrians only
#   sometimes, depending on the seed and on when its training stops, and cannot see the goal:
#   the instability the thesis gives as its reason to prefer RND.
#
# ## Exercises
#
# 1. **explore** Train the RND with `inputs="raw"` and 10 times the iterations (`rnd.fit(rows,
#    ...)`). Does the close-pedestrian AUC improve, and what does the score map show?
# 2. **explore** Change `out_dim` of the RND to 8 and to 512. How do the threshold, the AUCs and the
#    batch-1 time change?
# 3. **check** Set `hold_steps=1` in the hysteresis and rerun the cluttered scene. Count the
#    hand-overs.
# 4. **explore** The false alarms of the threshold are correlated in time. Measure, on held-out
#    demonstrations run through a `SafeController` with the SFM as primary, how many seconds
#    per minute the fallback drives in ordinary scenes.
# 5. **explore** Give the GAN polar inputs (`build_detector("gan", inputs="polar")`). Is it more
#    stable?
