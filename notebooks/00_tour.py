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
# # A tour: from demonstrations to a moving robot
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * generate noisy one-dimensional demonstrations and fit a ProMP to them;
# * read a ProMP's prior band and condition it on a via point;
# * hand a conditioned trajectory to a simulated MuJoCo arm and measure how well it is tracked;
# * choose a notebook's `PROFILE` (`smoke`, `quick`, `full`) and say what each one runs.
#
# **Prerequisites**: none. Concepts: NumPy arrays, a Gaussian distribution (mean and variance).
#
# **Time**: `quick` under half a minute (9 s), measured with two notebooks running at once on 2
# cores.
# :::
#
# *Learning from demonstration* (LfD) turns a handful of recorded motions into a model that can
# produce new ones: start somewhere else, pass through a point the demonstrator never visited,
# react to what the robot sees. A **movement primitive** is such a model for one skill. This book
# rebuilds the primitives of the thesis — Conditional Neural Processes for social navigation
# (Chapter 3), Conditional Neural Expert Processes for multimodal skills (Chapter 4) and
# Positional-Encoding Movement Primitives for periodic skills (Chapter 5) — and measures each
# against the numbers the thesis reports.
#
# This first notebook walks the whole path once, with the simplest primitive there is:
#
# 1. generate a few one-dimensional demonstrations,
# 2. fit a **Probabilistic Movement Primitive** (ProMP) to them and look at its uncertainty,
# 3. *condition* it on a via point the demonstrations did not pass,
# 4. hand the result to a small simulated arm in MuJoCo, and
# 5. watch the motion in a 3-D meshcat scene that lives inside this page.
#
# Every notebook in the book has a `PROFILE` parameter: `smoke` (seconds; what the tests run),
# `quick` (the default; a few minutes at most) and `full` (the numbers of the reproduction
# report). Change it in the next cell, or let `make book` / `make test` set it for you.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display
from movement_primitives.promp import ProMP

from lfdbook.data import toy_data
from lfdbook.profiles import by_profile
from lfdbook.seeding import seed_everything
from lfdbook.sim import arm, meshcat_scene

rng = seed_everything(SEED)
n_demos = by_profile(PROFILE, smoke=8, quick=16, full=32)
n_steps = by_profile(PROFILE, smoke=50, quick=100, full=200)
print(f"profile {PROFILE}: {n_demos} demonstrations of {n_steps} steps, seed {SEED}")

# %% [markdown]
# ## Demonstrations
#
# Imagine a gripper that has to lift over an obstacle on its way from left to right. We record
# only its height $y(t)$ over normalised time $t \in [0, 1]$. Each demonstration is a smooth bump
# with its own start, end and amplitude, plus a little sensor noise
# (`lfdbook.data.toy_data.lift_demonstrations` documents the formula). Arrays in this book are
# always shaped `(n_demos, n_steps, n_dims)`.

# %%
t, Y = toy_data.lift_demonstrations(n_demos, n_steps, rng)
print("t:", t.shape, " Y:", Y.shape)

fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(t, Y[:, :, 0].T, color="0.6", lw=1)
ax.set(xlabel="time $t$", ylabel="height $y$ (m)", title="Demonstrations")
plt.show()

# %% [markdown]
# ## A Probabilistic Movement Primitive
#
# A ProMP writes a trajectory as a weighted sum of $B$ radial basis functions,
# $y(t) = \boldsymbol\phi(t)^\top \mathbf w + \epsilon$, and models the weights of the
# demonstrations as a Gaussian, $\mathbf w \sim \mathcal N(\boldsymbol\mu_w, \boldsymbol\Sigma_w)$.
# The trajectory distribution is then Gaussian at every time step, with mean
# $\boldsymbol\phi(t)^\top \boldsymbol\mu_w$ and variance
# $\boldsymbol\phi(t)^\top \boldsymbol\Sigma_w \boldsymbol\phi(t)$. We use the implementation of
# the `movement_primitives` library.

# %%
n_weights = 10
promp = ProMP(n_dims=1, n_weights_per_dim=n_weights)
promp.imitate(np.tile(t, (n_demos, 1)), Y)
mean = promp.mean_trajectory(t)[:, 0]
std = np.sqrt(promp.var_trajectory(t)[:, 0])

fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(t, Y[:, :, 0].T, color="0.75", lw=1)
ax.fill_between(t, mean - 2 * std, mean + 2 * std, color="C0", alpha=0.25, label="mean ± 2 std")
ax.plot(t, mean, color="C0", lw=2, label="ProMP mean")
ax.set(xlabel="time $t$", ylabel="height $y$ (m)", title="ProMP fitted to the demonstrations")
ax.legend(loc="lower center")
plt.show()

# The model should explain the demonstrations: its mean stays close to their average.
gap = np.abs(mean - Y[:, :, 0].mean(axis=0)).max()
print(f"largest gap between ProMP mean and demonstration average: {gap:.4f} m")
assert gap < 0.02, gap

# %% [markdown]
# ## Conditioning on a via point
#
# The point of a primitive is to generalise. Suppose the obstacle is taller today: the gripper
# must be at height $y^* = 0.62$ m half-way, $t^* = 0.5$. Conditioning the Gaussian over weights on
# $y(t^*) = y^*$ (with a tiny observation variance) gives a new ProMP whose whole trajectory bends
# smoothly through the via point. Note that `condition_position` *returns* the conditioned
# primitive; it does not change `promp` in place.

# %%
t_via, y_via = 0.5, 0.62
conditioned = promp.condition_position(np.array([y_via]), y_cov=np.eye(1) * 1e-6, t=t_via,
                                       t_max=1.0)
c_mean = conditioned.mean_trajectory(t)[:, 0]
c_std = np.sqrt(conditioned.var_trajectory(t)[:, 0])

fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(t, Y[:, :, 0].T, color="0.8", lw=1)
ax.fill_between(t, mean - 2 * std, mean + 2 * std, color="C0", alpha=0.15)
ax.plot(t, mean, color="C0", lw=1.5, label="prior mean")
ax.fill_between(t, c_mean - 2 * c_std, c_mean + 2 * c_std, color="C1", alpha=0.3)
ax.plot(t, c_mean, color="C1", lw=2, label="conditioned mean ± 2 std")
ax.plot([t_via], [y_via], "kx", ms=10, mew=2, label="via point")
ax.set(xlabel="time $t$", ylabel="height $y$ (m)", title="Conditioning on a via point")
ax.legend(loc="lower center")
plt.show()

i_via = int(np.argmin(np.abs(t - t_via)))
print(f"conditioned mean at t*: {np.interp(t_via, t, c_mean):.4f} m (asked for {y_via})")
print(f"std at t*: prior {std[i_via]:.4f} m -> conditioned {c_std[i_via]:.4f} m")
assert abs(np.interp(t_via, t, c_mean) - y_via) < 5e-3
assert c_std[i_via] < 0.2 * std[i_via]

# %% [markdown]
# ## Replaying the motion on a simulated arm
#
# `lfdbook.sim.arm` holds a two-link planar arm in MuJoCo: a shoulder and an elbow hinge, position
# actuators, and a fingertip. We let the fingertip travel from $x = 0.15$ m to $x = 0.45$ m while
# its height follows the conditioned ProMP, turn that path into joint angles with the arm's
# closed-form inverse kinematics, and let MuJoCo's position controllers track them. MuJoCo's own
# kinematics then tells us where the fingertip really went.

# %%
model = arm.planar_arm_model()
duration = 3.0  # seconds for the whole motion
n_frames = by_profile(PROFILE, smoke=40, quick=120, full=200)
control_dt = duration / n_frames
t_play = np.linspace(0.0, 1.0, n_frames)
path = np.stack([0.15 + 0.30 * t_play, np.interp(t_play, t, c_mean)], axis=1)
q_ref = arm.inverse_kinematics(path)
qpos, tip = arm.track_joint_trajectory(model, q_ref, control_dt=control_dt)

err = np.linalg.norm(tip - path, axis=1)
print(f"tracking error: rms {1000 * np.sqrt(np.mean(err**2)):.1f} mm, "
      f"max {1000 * err.max():.1f} mm over {n_frames} control steps")
assert np.sqrt(np.mean(err**2)) < 0.02

fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(path[:, 0], path[:, 1], "C1", lw=2, label="commanded (conditioned ProMP)")
ax.plot(tip[:, 0], tip[:, 1], "k--", lw=1, label="simulated fingertip")
ax.plot([0.15 + 0.30 * t_via], [y_via], "kx", ms=10, mew=2)
ax.set(xlabel="$x$ (m)", ylabel="height $z$ (m)", aspect="equal", title="Fingertip path")
ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
plt.show()

# %% [markdown]
# ## The motion in 3-D
#
# `lfdbook.sim.meshcat_scene.scene_from_mujoco` turns the model and the recorded joint positions
# into a self-contained meshcat page: every geom (the floor plane, the box base, the cylinder joint
# housings, the capsule links, the sphere fingertip and the green mesh marker) with its colour,
# animated frame by frame. No server runs; drag to orbit, scroll to zoom, and open *Controls →
# Animations* to replay.

# %%
scene = meshcat_scene.scene_from_mujoco(
    model, qpos, fps=1 / control_dt, camera_position=(0.3, -1.0, 0.65),
    title="Tour: conditioned ProMP on a planar arm",
)
print(f"{len(scene.object_paths)} objects, {scene.n_frames} frames")
display(scene)  # shown through its HTML representation: an <iframe> holding the page

# %% [markdown]
# ## Summary
#
# * Demonstrations are arrays `(n_demos, n_steps, n_dims)` over normalised time $t \in [0, 1]$.
# * A ProMP is a Gaussian over basis-function weights; its mean and variance give a trajectory
#   with an uncertainty band, and conditioning on a via point is Gaussian conditioning of the
#   weights.
# * The package turns a trajectory into joint targets, simulates it in MuJoCo and exports the
#   rollout as a meshcat scene; later chapters reuse exactly this path for the Baxter, the Adroit
#   hand and the UR10.
# * A ProMP is one Gaussian: with demonstrations of two *different* ways of doing a task it would
#   average them. That limitation is where Chapter 4 (CNEP) begins.
#
# ## Exercises
#
# 1. **explore** Move the via point to $y^* = 0.8$ m, far above every demonstration. What happens to
#    the conditioned band, and to the arm's tracking error? Why?
# 2. **check** Refit with `n_weights = 4` and with `n_weights = 30`. Which one over-fits the noise,
#    and how can you see it in the prior band?
# 3. **check** Condition on two via points (call `condition_position` twice) and check that the band
#    pinches at both.
# 4. **explore** Add half of the demonstrations with a *negative* bump (passing under the obstacle)
#    and refit. Where does the ProMP mean go, and would a robot following it be safe?
