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
# # Movement primitives: DMP, ProMP and GMM-GMR
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * fit a DMP to one demonstration and explain why it reaches its goal whatever its weights;
# * fit a ProMP to many demonstrations and condition it on via points by Gaussian conditioning;
# * fit GMM-GMR and read the regression $\mathbb E[y \mid t]$ and the density $p(y \mid t)$ off it;
# * show on a bimodal set that a model with one Gaussian per time step averages the modes.
#
# **Prerequisites**: the tour ([00](00_tour.ipynb)). Concepts: basis-function regression,
# conditioning a multivariate Gaussian, a Gaussian mixture.
#
# **Time**: `quick` under half a minute (22 s), measured with two notebooks running at once on 2
# cores.
# :::
#
# A **movement primitive** turns demonstrations of one skill into a model that can produce new
# executions of it: reach a different goal, start somewhere else, pass through a via point. The
# neural primitives of this book (CNMP, CNEP, PEMP) are measured against three classical ones,
# and this notebook introduces them on a one-dimensional toy, with the libraries the later
# chapters use as baselines:
#
# * the **Dynamic Movement Primitive** (DMP, Ijspeert et al. 2013): one demonstration becomes a
#   spring-damper system pulled to a goal plus a learned forcing term
#   (`movement_primitives.dmp.DMP`);
# * the **Probabilistic Movement Primitive** (ProMP, Paraschos et al. 2013): a Gaussian over the
#   basis-function weights of many demonstrations, conditioned on via points by Gaussian
#   conditioning (`movement_primitives.promp.ProMP`);
# * **Gaussian Mixture Regression** (GMM-GMR, Calinon et al. 2007): a mixture of Gaussians over
#   $(t, y)$ and the regression $\mathbb E[y \mid t]$ it implies (`gmr.GMM`).
#
# The last part trains ProMP and GMR on demonstrations of *two* different ways of doing the same
# task and shows what the thesis' CNEP (Chapter 4) is built to avoid: a model with one Gaussian
# per time step answers with the average of the modes, a path no demonstration took.

# %% tags=["parameters"]
PROFILE = "quick"
SEED = 0

# %%
import matplotlib.pyplot as plt
import numpy as np
from gmr import GMM, plot_error_ellipses
from movement_primitives.dmp import DMP
from movement_primitives.promp import ProMP
from scipy.special import logsumexp

from lfdbook.data.demonstrations import Demonstrations
from lfdbook.data.synthetic import bimodal_mode_means, bimodal_sinusoids
from lfdbook.profiles import by_profile
from lfdbook.seeding import seed_everything

rng = seed_everything(SEED)
n_demos = by_profile(PROFILE, smoke=10, quick=20, full=30)
n_per_mode = by_profile(PROFILE, smoke=20, quick=80, full=80)
n_steps_bimodal = by_profile(PROFILE, smoke=100, quick=200, full=200)
n_samples = by_profile(PROFILE, smoke=100, quick=500, full=1000)
print(f"profile {PROFILE}: {n_demos} unimodal demonstrations, {2 * n_per_mode} bimodal ones "
      f"of {n_steps_bimodal} steps, {n_samples} ProMP samples, seed {SEED}")

# %% [markdown]
# ## 1. Demonstrations of a one-dimensional skill
#
# A reach from $y = 0$ to a goal $g$ that bulges on the way, as if lifting over an edge. Each
# demonstration has its own goal and bulge,
#
# $$y_i(t) = g_i\, s(t) + h_i \sin(\pi t), \qquad s(t) = 10t^3 - 15t^4 + 6t^5,$$
#
# where $s$ is the minimum-jerk profile from 0 to 1, $g_i \sim U(0.8, 1.2)$ and
# $h_i \sim U(0.2, 0.5)$ (drawn in that order from the notebook's generator). Time is normalised to
# $[0, 1]$ in 101 steps. Two numbers per demonstration describe the whole set, which will make
# the ProMP's behaviour easy to read.

# %%
t = np.linspace(0.0, 1.0, 101)
goals = rng.uniform(0.8, 1.2, size=(n_demos, 1))
bulges = rng.uniform(0.2, 0.5, size=(n_demos, 1))
min_jerk = 10 * t**3 - 15 * t**4 + 6 * t**5
reach = Demonstrations((goals * min_jerk + bulges * np.sin(np.pi * t))[:, :, None], t)
Y = reach.Y[:, :, 0]  # (n_demos, n_steps): the toy is one-dimensional
print(reach)

fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(t, Y.T, color="0.6", lw=1)
ax.set(xlabel="time $t$", ylabel="$y$", title=f"{n_demos} demonstrations of a reach")
plt.show()

# %% [markdown]
# ## 2. Dynamic Movement Primitives
#
# A DMP replays **one** demonstration as a dynamical system. A critically damped spring pulls the
# state $y$ towards the goal $g$, and a forcing term $f$ bends the path into the demonstrated
# shape (the form `movement_primitives` implements, with execution time $\tau$):
#
# $$\tau^2 \ddot y = \alpha_y\big(\beta_y (g - y) - \tau \dot y\big) + f(z), \qquad
# f(z) = z\,\frac{\sum_i \psi_i(z)\, w_i}{\sum_i \psi_i(z)}.$$
#
# The phase $z$ decays from 1 to 0.01 along the movement (the canonical system,
# $\tau \dot z = -\alpha_z z$), and the $\psi_i$ are Gaussian bumps along $z$. Because $f$ carries
# the factor $z$, it fades out and only the spring is left at the end: the DMP always converges to
# its goal, whatever the weights. `imitate` computes the force the demonstration needed at each
# step, $f_{\text{target}} = \tau^2\ddot y - \alpha_y(\beta_y (g - y) - \tau \dot y)$, and fits the
# weights $w_i$ to it by least squares.

# %%
demo = reach.Y[0]  # (n_steps, 1)
dmp = DMP(n_dims=1, execution_time=1.0, dt=t[1] - t[0], n_weights_per_dim=20)
dmp.imitate(t, demo)
t_dmp, y_dmp = dmp.open_loop()
imitation_error = np.abs(y_dmp[:, 0] - demo[:, 0]).max()
print(f"DMP with {dmp.n_weights_per_dim} weights: largest imitation error {imitation_error:.4f} "
      f"(the demonstration rises to {demo.max():.2f})")

# the same DMP with new goals, and with new starts (configure changes only the attractor)
new_goals = [round(float(demo[-1, 0]) + step, 2) for step in (-0.5, 0.5)]
new_starts = [-0.3, 0.4]
# smooth_scaling (Pastor et al. 2009) is the variant discussed below the figure
dmp_smooth = DMP(n_dims=1, execution_time=1.0, dt=t[1] - t[0], n_weights_per_dim=20,
                 smooth_scaling=True)
dmp_smooth.imitate(t, demo)
with_goal = {"plain": [], "smooth": []}
for name, primitive in (("plain", dmp), ("smooth", dmp_smooth)):
    for g in new_goals:
        primitive.configure(start_y=demo[0], goal_y=np.array([g]))
        with_goal[name].append(primitive.open_loop()[1][:, 0])
with_start = []
for y0 in new_starts:
    dmp.configure(start_y=np.array([y0]), goal_y=demo[-1])
    with_start.append(dmp.open_loop()[1][:, 0])
dmp.configure(start_y=demo[0], goal_y=demo[-1])

fig, axes = plt.subplots(1, 3, figsize=(14, 3), sharey=True)
for ax, name, title in ((axes[0], "plain", "new goals"),
                        (axes[1], "smooth", "new goals, smooth_scaling=True")):
    ax.plot(t, demo[:, 0], color="0.5", lw=3, label="demonstration")
    for g, y in zip(new_goals, with_goal[name], strict=True):
        ax.plot(t_dmp, y, lw=1.5, label=f"goal {g}")
    ax.set(xlabel="time $t$", title=title)
    ax.legend(fontsize=8)
axes[0].plot(t_dmp, y_dmp[:, 0], "k--", lw=1, label="DMP, demonstrated goal")
axes[0].legend(fontsize=8)
axes[0].set_ylabel("$y$")
axes[2].plot(t, demo[:, 0], color="0.5", lw=3, label="demonstration")
for y0, y in zip(new_starts, with_start, strict=True):
    axes[2].plot(t_dmp, y, lw=1.5, label=f"start {y0}")
axes[2].set(xlabel="time $t$", title="new starts")
axes[2].legend(fontsize=8)
plt.show()

goal_errors = {name: [float(y[-1] - g) for g, y in zip(new_goals, runs, strict=True)]
               for name, runs in with_goal.items()}
print("end point minus goal:", {k: np.round(v, 4).tolist() for k, v in goal_errors.items()})
print("first point of the new-start runs:", [float(y[0]) for y in with_start])
dips = {name: float(runs[0].min() - demo[0, 0]) for name, runs in with_goal.items()}
print(f"lowest point relative to the start, goal {new_goals[0]}: "
      + ", ".join(f"{k} {v:.3f}" for k, v in dips.items()))

# %% [markdown]
# Every run ends at its goal and starts where it was told, but the plain DMP bends the early part
# of a new-goal run: the forcing term was fitted to cancel the spring's pull towards the *old*
# goal, and it keeps cancelling that much, so a lower goal first dips below the start and a
# higher one rushes ahead. (Ijspeert et al. multiply $f$ by $g - y_0$ instead, which scales the
# shape with the goal but mirrors it when the goal crosses the start.) `smooth_scaling=True`
# subtracts $\beta_y (g - y_0) z$ inside the spring term, so the pull towards a new goal grows
# only as the phase fades, and the demonstrated shape carries over.
#
# The forcing term of the plain DMP, and the force the demonstration asked for: large and
# negative at first, where it holds back the spring, and fading with the phase.

# %%
dt = t[1] - t[0]
velocity = np.gradient(demo[:, 0], dt)
velocity[-1] = 0.0  # imitate() assumes the demonstration ends at rest
acceleration = np.gradient(velocity, dt)
acceleration[-1] = 0.0
tau, alpha_y, beta_y = 1.0, dmp.alpha_y[0], dmp.beta_y[0]
target_force = tau**2 * acceleration - alpha_y * (beta_y * (demo[-1, 0] - demo[:, 0])
                                                  - tau * velocity)
learned_force = dmp.forcing_term(t)[0]
phase = dmp.forcing_term.phase(t)

fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(t, target_force, color="0.5", lw=3, label="$f_{target}$ from the demonstration")
ax.plot(t, learned_force, "C0--", label="learned $f(z(t))$")
ax.set(xlabel="time $t$", ylabel="force")
ax2 = ax.twinx()
ax2.plot(t, phase, "C2:", label="phase $z$")
ax2.set_ylabel("phase $z$", color="C2")
ax.legend(loc="lower right", fontsize=8)
plt.show()
print(f"phase: z(0) = {phase[0]:.2f}, z(1) = {phase[-1]:.3f}; |f| at the end "
      f"{abs(learned_force[-1]):.2f}, largest |f| {np.abs(learned_force).max():.1f}")

if PROFILE != "smoke":
    # measured on seeds 0-4: imitation error 0.016-0.035, end-point error < 0.004 (plain) and
    # < 0.02 (smooth scaling, whose phase term has not quite died out at t = 1); the plain
    # DMP dips 0.08-0.19 below its start for the lower goal, the smooth one not at all
    assert imitation_error < 0.05, imitation_error
    assert max(abs(e) for e in goal_errors["plain"]) < 0.01, goal_errors
    assert max(abs(e) for e in goal_errors["smooth"]) < 0.03, goal_errors
    assert all(abs(y[0] - y0) < 1e-12 for y0, y in zip(new_starts, with_start, strict=True))
    assert abs(learned_force[-1]) < 0.05 * np.abs(learned_force).max()
    assert dips["plain"] < -0.05 and dips["smooth"] > -0.02, dips

# %% [markdown]
# A DMP generalises to new goals and starts with stability built in, but it holds a single
# demonstration: it knows nothing of how the demonstrations vary, so it cannot say which paths
# are typical or pass through a via point in a way the demonstrations would.

# %% [markdown]
# ## 3. Probabilistic Movement Primitives
#
# A ProMP writes each trajectory as a weighted sum of $B$ normalised radial basis functions,
# $y(t) = \boldsymbol\phi(t)^\top \mathbf w$, so one demonstration becomes one weight vector
# (a least-squares fit, `ProMP.weights`). Because the bases are normalised bumps, the weights
# look like a coarse copy of the trajectory, one value per basis centre:

# %%
n_weights = 10
promp = ProMP(n_dims=1, n_weights_per_dim=n_weights)
weights = np.stack([promp.weights(t, reach.Y[i]) for i in range(n_demos)])  # (n_demos, B)
refit = np.stack([promp.trajectory_from_weights(t, w)[:, 0] for w in weights])
print(f"{n_demos} weight vectors of {n_weights}; largest refit error {np.abs(refit - Y).max():.4f}")

fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(t, Y.T, color="0.8", lw=1)
ax.plot(promp.centers, weights.T, "o-", color="C0", ms=3, lw=0.6, alpha=0.6)
ax.set(xlabel="time $t$ / basis centre", ylabel="$y$ / weight",
       title="demonstrations (grey) and their weights (blue)")
plt.show()

# %% [markdown]
# The model of the skill is a Gaussian over these weights,
# $\mathbf w \sim \mathcal N(\boldsymbol\mu_w, \boldsymbol\Sigma_w)$. `ProMP.imitate` estimates it
# by expectation-maximisation (with a little regularisation); it lands close to the plain sample
# mean and covariance of the fitted weights. The trajectory is then Gaussian at every time, with
# mean $\boldsymbol\phi(t)^\top\boldsymbol\mu_w$ and variance
# $\boldsymbol\phi(t)^\top\boldsymbol\Sigma_w\boldsymbol\phi(t)$, and samples of $\mathbf w$ are
# new, plausible trajectories. The covariance matters as much as the mean: neighbouring weights
# move together, and every weight is tied to the goal.

# %%
promp.imitate(np.tile(t, (n_demos, 1)), reach.Y)
print(f"imitate vs sample statistics of the weights: mean differs by at most "
      f"{np.abs(promp.weight_mean - weights.mean(0)).max():.4f}, covariance by "
      f"{np.abs(promp.weight_cov - np.cov(weights.T)).max():.4f} "
      f"(largest variance {np.diag(promp.weight_cov).max():.4f})")
prior_mean = promp.mean_trajectory(t)[:, 0]
prior_std = np.sqrt(promp.var_trajectory(t)[:, 0])
samples = promp.sample_trajectories(t, 5, rng)[:, :, 0]

std_w = np.sqrt(np.diag(promp.weight_cov))
correlation = promp.weight_cov / np.outer(std_w, std_w)
fig, axes = plt.subplots(1, 2, figsize=(11, 3.2), gridspec_kw={"width_ratios": [1.6, 1]})
axes[0].plot(t, Y.T, color="0.8", lw=1)
axes[0].fill_between(t, prior_mean - 2 * prior_std, prior_mean + 2 * prior_std, color="C0",
                     alpha=0.2, label="mean ± 2 std")
axes[0].plot(t, prior_mean, "C0", lw=2)
axes[0].plot(t, samples.T, "C1", lw=0.8)
axes[0].plot([], [], "C1", lw=0.8, label="5 samples")
axes[0].set(xlabel="time $t$", ylabel="$y$", title="ProMP")
axes[0].legend(loc="upper left", fontsize=8)
im = axes[1].imshow(correlation, cmap="RdBu_r", vmin=-1, vmax=1)
axes[1].set(title="correlation of the weights", xlabel="basis", ylabel="basis")
fig.colorbar(im, ax=axes[1])
plt.show()

data_std = Y.std(axis=0)
print(f"ProMP std vs the demonstrations' std: at t = 0.5 {prior_std[50]:.4f} vs "
      f"{data_std[50]:.4f}, at t = 1 {prior_std[-1]:.4f} vs {data_std[-1]:.4f}")

# %% [markdown]
# ### Conditioning on a via point
#
# Suppose the robot must pass through $y^* = 1.2$ at $t^* = 0.6$, higher than most demonstrations
# did. Observing $y(t^*) = y^* + \epsilon$, with $\epsilon \sim \mathcal N(0, \sigma_y^2)$, is a
# linear Gaussian observation of the weights, so the posterior is Gaussian again
# (Paraschos et al. 2013, Eqs. 5–6):
#
# $$\boldsymbol\mu_w' = \boldsymbol\mu_w + \mathbf K\,(y^* - \boldsymbol\phi_*^\top
# \boldsymbol\mu_w), \qquad \boldsymbol\Sigma_w' = \boldsymbol\Sigma_w - \mathbf K
# \boldsymbol\phi_*^\top \boldsymbol\Sigma_w, \qquad \mathbf K = \boldsymbol\Sigma_w
# \boldsymbol\phi_* \big(\sigma_y^2 + \boldsymbol\phi_*^\top \boldsymbol\Sigma_w
# \boldsymbol\phi_*\big)^{-1}.$$
#
# `condition_position` *returns* the conditioned ProMP and leaves `promp` as it was: keep the
# return value. The band collapses at the via point; elsewhere it shrinks only as far as the
# demonstrations tie those times to $y(t^*)$.

# %%
t_via, y_via = 0.6, 1.2
i_via = int(np.argmin(np.abs(t - t_via)))
conditioned = promp.condition_position(np.array([y_via]), y_cov=np.eye(1) * 1e-6, t=t_via)
cond_mean = conditioned.mean_trajectory(t)[:, 0]
cond_std = np.sqrt(conditioned.var_trajectory(t)[:, 0])
cond_samples = conditioned.sample_trajectories(t, 5, rng)[:, :, 0]

fig, axes = plt.subplots(1, 2, figsize=(11, 3), gridspec_kw={"width_ratios": [1.6, 1]})
axes[0].plot(t, Y.T, color="0.85", lw=1)
axes[0].fill_between(t, prior_mean - 2 * prior_std, prior_mean + 2 * prior_std, color="C0",
                     alpha=0.15)
axes[0].plot(t, prior_mean, "C0", lw=1.5, label="prior mean ± 2 std")
axes[0].fill_between(t, cond_mean - 2 * cond_std, cond_mean + 2 * cond_std, color="C1",
                     alpha=0.3)
axes[0].plot(t, cond_mean, "C1", lw=2, label="conditioned mean ± 2 std")
axes[0].plot(t, cond_samples.T, "C1", lw=0.6)
axes[0].plot([t_via], [y_via], "kx", ms=10, mew=2, label="via point")
axes[0].set(xlabel="time $t$", ylabel="$y$", title="conditioning on a via point")
axes[0].legend(loc="upper left", fontsize=8)
axes[1].plot(t, prior_std, "C0", label="prior")
axes[1].plot(t, cond_std, "C1", label="conditioned")
axes[1].axvline(t_via, color="k", lw=0.5)
axes[1].set(xlabel="time $t$", ylabel="std", title="the band")
axes[1].legend(fontsize=8)
plt.show()

shrink_at_end = cond_std[-1] / prior_std[-1]
print(f"mean at t* {cond_mean[i_via]:.4f} (asked for {y_via}); std at t*: prior "
      f"{prior_std[i_via]:.4f} -> {cond_std[i_via]:.4f}; at t = 1: {prior_std[-1]:.4f} -> "
      f"{cond_std[-1]:.4f} ({shrink_at_end:.0%} left)")
assert np.allclose(promp.mean_trajectory(t)[:, 0], prior_mean)  # the original is unchanged
if PROFILE != "smoke":
    # measured on seeds 0-4: |mean - y*| < 1e-4, std at t* about 1% of the prior's,
    # 67-84% of the prior std left at t = 1
    assert abs(cond_mean[i_via] - y_via) < 0.01
    assert cond_std[i_via] < 0.05 * prior_std[i_via]
    assert 0.3 < shrink_at_end < 0.95, shrink_at_end

# %% [markdown]
# Two numbers ($g_i$, $h_i$) generate every demonstration, so one via point fixes one
# combination of them and leaves the other free: the band at the goal narrows but stays open.
# A second via point, or one at $t = 1$, would close it.

# %% [markdown]
# ## 4. Gaussian Mixture Regression
#
# GMM-GMR models the points $(t, y)$ of all demonstrations together with a mixture of $K$
# Gaussians fitted by EM (`GMM.from_samples`). Conditioning each component on $t$ gives a line
# $\mu_k(t) = m_{y,k} + \frac{\Sigma_{ty,k}}{\Sigma_{tt,k}}(t - m_{t,k})$ with variance
# $v_k = \Sigma_{yy,k} - \Sigma_{ty,k}^2 / \Sigma_{tt,k}$, and a responsibility
# $h_k(t) \propto \pi_k\, \mathcal N(t; m_{t,k}, \Sigma_{tt,k})$. The conditional
# $p(y \mid t) = \sum_k h_k(t)\, \mathcal N(y; \mu_k(t), v_k)$ is again a mixture;
# the regression reports its mean and variance,
#
# $$\hat y(t) = \sum_k h_k(t)\, \mu_k(t), \qquad
# \hat\sigma^2(t) = \sum_k h_k(t)\,\big(v_k + \mu_k(t)^2\big) - \hat y(t)^2 .$$
#
# `GMM.predict` gives the mean; the few lines below give both at every time at once, and are
# checked against `gmr` (`condition(...).to_mvn()` collapses the conditional mixture into those
# two moments).

# %%
def gmr_moments(gmm, t_query):
    """Mean and variance of p(y | t) for a GMM over (t, y), at every time in t_query."""
    m_t, m_y = gmm.means[:, 0], gmm.means[:, 1]
    s_tt, s_ty, s_yy = (gmm.covariances[:, i, j] for i, j in ((0, 0), (0, 1), (1, 1)))
    dt_k = t_query[:, None] - m_t[None, :]  # (T, K)
    mu_k = m_y + s_ty / s_tt * dt_k
    v_k = s_yy - s_ty**2 / s_tt
    log_h = np.log(gmm.priors) - 0.5 * (np.log(2 * np.pi * s_tt) + dt_k**2 / s_tt)
    h = np.exp(log_h - logsumexp(log_h, axis=1, keepdims=True))  # responsibilities, rows sum to 1
    mean = (h * mu_k).sum(1)
    return mean, (h * (v_k + mu_k**2)).sum(1) - mean**2


n_components = 5
points = np.column_stack([np.tile(t, n_demos), Y.ravel()])  # (n_demos * n_steps, 2)
gmm = GMM(n_components, random_state=SEED).from_samples(points, init_params="kmeans++")
gmr_mean, gmr_var = gmr_moments(gmm, t)
gmr_std = np.sqrt(gmr_var)

check_t = t[::25]
reference = [gmm.condition([0], [tq]).to_mvn() for tq in check_t]
gap_mean = max(np.abs(gmr_mean - gmm.predict([0], t[:, None])[:, 0]).max(),
               max(abs(r.mean[0] - m) for r, m in zip(reference, gmr_mean[::25], strict=True)))
gap_var = max(abs(r.covariance[0, 0] - v) for r, v in zip(reference, gmr_var[::25], strict=True))
print(f"our GMR vs gmr: mean {gap_mean:.1e}, variance {gap_var:.1e}")
assert gap_mean < 1e-8 and gap_var < 1e-8

fig, ax = plt.subplots(figsize=(6, 3.2))
ax.plot(t, Y.T, color="0.8", lw=1)
plot_error_ellipses(ax, gmm, colors=["C2"], alpha=0.12, factors=np.array([1.0, 2.0]))
ax.fill_between(t, gmr_mean - 2 * gmr_std, gmr_mean + 2 * gmr_std, color="C3", alpha=0.2)
ax.plot(t, gmr_mean, "C3", lw=2, label="GMR mean ± 2 std")
ax.plot(t, prior_mean, "C0--", lw=1, label="ProMP mean")
ax.set(xlabel="time $t$", ylabel="$y$", xlim=(-0.05, 1.05),
       title=f"GMM-GMR, {n_components} components (green: 1 and 2 std)")
ax.legend(loc="upper left", fontsize=8)
plt.show()

gmr_vs_promp = np.abs(gmr_mean - prior_mean).max()
print(f"GMR mean vs ProMP mean: largest gap {gmr_vs_promp:.4f}; GMR std at t = 0.5 "
      f"{gmr_std[50]:.4f} (demonstrations {data_std[50]:.4f})")
if PROFILE != "smoke":
    # measured on seeds 0-4: 0.016-0.043, against a spread of the demonstrations of about 0.1
    assert gmr_vs_promp < 0.08, gmr_vs_promp

# %% [markdown]
# On one mode the two models agree. But the GMM only knows the *cloud* of $(t, y)$ points: it
# has no idea which points came from the same demonstration. So observing $y(t^*)$ tells it
# nothing about $y$ at any other time, and it cannot be conditioned on a via point the way the
# ProMP was. (The thesis' GMM baseline therefore models whole trajectory vectors instead; we meet
# that variant in Section 5.)

# %% [markdown]
# ## 5. Two modes
#
# Now the demonstrations show two different ways of doing the task. The thesis' bimodal set
# (`lfdbook.data.synthetic.bimodal_sinusoids`, Section 4.4.3) alternates between
# $1.5\sin(2\pi t)$ and $\cos(5\pi t)$, each demonstration with a small constant offset
# $c \sim 0.05\,\mathcal N(0, 1)$. We fit a ProMP (20 weights, enough for the faster mode) and
# GMM-GMR (16 components) to it exactly as before.

# %%
bimodal = bimodal_sinusoids(n_per_mode, n_steps_bimodal, rng=rng)
tb, Yb = bimodal.t, bimodal.Y[:, :, 0]
promp_bi = ProMP(n_dims=1, n_weights_per_dim=20)
promp_bi.imitate(np.tile(tb, (bimodal.n_demos, 1)), bimodal.Y)
promp_bi_mean = promp_bi.mean_trajectory(tb)[:, 0]
promp_bi_std = np.sqrt(promp_bi.var_trajectory(tb)[:, 0])

# every second time step is plenty for 16 components and halves the EM time
every = 2
points_bi = np.column_stack([np.tile(tb[::every], bimodal.n_demos), Yb[:, ::every].ravel()])
gmm_bi = GMM(16, random_state=SEED).from_samples(points_bi, init_params="kmeans++")
gmr_bi_mean, gmr_bi_var = gmr_moments(gmm_bi, tb)
gmr_bi_std = np.sqrt(gmr_bi_var)

fig, axes = plt.subplots(1, 2, figsize=(12, 3.2), sharey=True)
for ax, name, mean, std, colour in ((axes[0], "ProMP", promp_bi_mean, promp_bi_std, "C0"),
                                    (axes[1], "GMM-GMR", gmr_bi_mean, gmr_bi_std, "C3")):
    for mode, grey in ((0, "0.75"), (1, "0.55")):
        ax.plot(tb, Yb[bimodal.labels == mode][:20].T, color=grey, lw=0.5)
    ax.fill_between(tb, mean - 2 * std, mean + 2 * std, color=colour, alpha=0.2)
    ax.plot(tb, mean, colour, lw=2, label=f"{name} mean ± 2 std")
    ax.set(xlabel="time $t$", title=f"{name} on two modes")
    ax.legend(loc="lower left", fontsize=8)
axes[0].set_ylabel("$y$")
plt.show()

# %% [markdown]
# Both means run between the two families, through places no demonstration visited, and both
# bands stretch over the two modes. To put a number on "no demonstration went there", compare
# each curve with the demonstration nearest to it, by the mean absolute deviation over time
# (MAD, the thesis' Table 4.1 metric). A demonstration's own yardstick is its distance to the
# nearest *other* demonstration.

# %%
def nearest_demo_mad(curves, demos, exclude_self=False):
    """MAD of each curve (n, T) to its nearest row of demos (N, T); optionally skip row i."""
    mad = np.abs(curves[:, None, :] - demos[None, :, :]).mean(-1)  # (n, N)
    if exclude_self:
        np.fill_diagonal(mad, np.inf)
    return mad.min(1)


demo_to_demo = nearest_demo_mad(Yb, Yb, exclude_self=True)
promp_gap, gmr_gap = nearest_demo_mad(np.stack([promp_bi_mean, gmr_bi_mean]), Yb)
mode_means = bimodal_mode_means(tb)
half_gap = 0.5 * np.abs(mode_means[0] - mode_means[1]).mean()
print(f"{'curve':34s} {'MAD to the nearest demonstration':>34s}")
print(f"{'a demonstration (median, largest)':34s} {np.median(demo_to_demo):>22.4f}, "
      f"{demo_to_demo.max():.4f}")
print(f"{'ProMP mean':34s} {promp_gap:>34.4f}")
print(f"{'GMR mean':34s} {gmr_gap:>34.4f}")
print(f"{'half the distance between the modes':34s} {half_gap:>34.4f}")

# %% [markdown]
# The means sit about halfway between the modes, tens of times farther from every demonstration
# than the demonstrations are from each other. The ProMP's *samples* are no better: the Gaussian
# over weights stretches along the line that joins the two families, so most draws are blends of
# the two.

# %%
samples_bi = promp_bi.sample_trajectories(tb, n_samples, rng)[:, :, 0]
sample_gaps = nearest_demo_mad(samples_bi, Yb)
far = 0.1
share_far = (sample_gaps > far).mean()
print(f"{share_far:.0%} of {n_samples} ProMP samples lie farther than {far} (MAD) from every "
      f"demonstration; of the demonstrations themselves, {(demo_to_demo > far).mean():.0%}")

# %% [markdown]
# GMR's failure is subtler. Its conditional density $p(y \mid t)$ *does* have one peak per mode
# — the mixture saw both families — but the regression reports the mixture's mean, which falls
# in the valley between the peaks, where the model itself says the motion almost never is.

# %%
t_look = 0.25
y_grid = np.linspace(-2.0, 2.0, 801)
density = gmm_bi.condition([0], [t_look]).to_probability_density(y_grid[:, None])
k_look = int(np.argmin(np.abs(tb - t_look)))
density_at_mean = np.interp(gmr_bi_mean[k_look], y_grid, density)
peaks = y_grid[1:-1][(density[1:-1] > density[:-2]) & (density[1:-1] > density[2:])
                     & (density[1:-1] > 0.1 * density.max())]

fig, ax = plt.subplots(figsize=(6, 2.8))
ax.plot(y_grid, density, "C3", label=f"GMR: $p(y \\mid t = {t_look})$")
ax.axvline(gmr_bi_mean[k_look], color="C3", ls="--", label="GMR mean")
ax.plot(Yb[:, k_look], np.zeros(bimodal.n_demos), "k|", ms=12, label="demonstrations")
ax.set(xlabel="$y$", ylabel="density")
ax.legend(fontsize=8)
plt.show()
print(f"at t = {tb[k_look]:.3f}: the modes are at {np.round(mode_means[:, k_look], 3)}, the "
      f"density peaks at {np.round(peaks, 3)}, the GMR mean is {gmr_bi_mean[k_look]:.3f}, where "
      f"the density is {density_at_mean / density.max():.1e} times its peak")

if PROFILE != "smoke":
    # measured on seeds 0-4: demonstrations within 0.05 of another one (median 0.001), ProMP
    # mean 0.52, GMR mean 0.51-0.52, 81-83% of the ProMP samples farther than 0.1, density at
    # the GMR mean below 1% of the peak
    assert promp_gap > 0.3 and promp_gap > 5 * demo_to_demo.max(), (promp_gap, demo_to_demo)
    assert gmr_gap > 0.3 and gmr_gap > 5 * demo_to_demo.max(), (gmr_gap, demo_to_demo)
    assert share_far > 0.6, share_far
    assert len(peaks) >= 2 and density_at_mean < 0.05 * density.max()

# %% [markdown]
# ### Conditioning on a via point near one mode
#
# A via point is evidence about which mode the robot is in. We take it from one demonstration of
# the first mode, at two times: $t = 0.25$, where the modes are far apart ($1.5$ against
# $-0.71$), and a time near $t = 0.38$ where they nearly meet (within about $0.05$, the size of
# the offsets). The observation noise is $\sigma_y = 0.01$.
#
# For comparison we fit the variant the thesis uses as its GMM baseline: a mixture over **whole
# trajectories** (here 21 time steps of each demonstration, one 21-dimensional point per
# demonstration, two components). Conditioning it on one coordinate gives a mixture again, whose
# weights (*responsibilities*) say how much each component believes the via point.

# %%
via_steps = [int(np.argmin(np.abs(tb - tv))) for tv in (0.25, 0.38)]
probe_demo = int(np.flatnonzero(bimodal.labels == 0)[0])
grid_steps = np.unique(np.r_[np.linspace(0, bimodal.n_steps - 1, 21).round().astype(int),
                             via_steps])
traj_gmm = GMM(2, random_state=SEED).from_samples(Yb[:, grid_steps], init_params="kmeans++")

fig, axes = plt.subplots(1, 2, figsize=(12, 3.2), sharey=True)
via_results = []
for ax, k in zip(axes, via_steps, strict=True):
    y_star = Yb[probe_demo, k]
    cond = promp_bi.condition_position(np.array([y_star]), y_cov=np.eye(1) * 1e-4, t=tb[k])
    c_mean = cond.mean_trajectory(tb)[:, 0]
    c_std = np.sqrt(cond.var_trajectory(tb)[:, 0])
    # the trajectory mixture, conditioned on its coordinate at step k
    j = int(np.flatnonzero(grid_steps == k)[0])
    mixture = traj_gmm.condition([j], [y_star])
    rest = np.delete(grid_steps, j)
    best = int(np.argmax(mixture.priors))
    via_results.append({
        "t": tb[k], "gap": abs(mode_means[0, k] - mode_means[1, k]),
        "promp": nearest_demo_mad(c_mean[None], Yb)[0],
        "responsibility": mixture.priors[best],
        "mixture_mode": int(np.abs(mixture.means[best] - mode_means[:, rest]).mean(1).argmin()),
        "mixture": nearest_demo_mad(mixture.means[best][None], Yb[:, rest])[0],
    })
    for mode, grey in ((0, "0.75"), (1, "0.55")):
        ax.plot(tb, Yb[bimodal.labels == mode][:20].T, color=grey, lw=0.5)
    ax.fill_between(tb, c_mean - 2 * c_std, c_mean + 2 * c_std, color="C0", alpha=0.2)
    ax.plot(tb, c_mean, "C0", lw=2, label="conditioned ProMP ± 2 std")
    ax.plot(tb[rest], mixture.means[best], "C2o", ms=4,
            label=f"trajectory GMM, component {best} (weight {mixture.priors[best]:.2f})")
    ax.plot(tb[k], y_star, "kx", ms=10, mew=2)
    ax.set(xlabel="time $t$",
           title=f"via point at t = {tb[k]:.2f} (modes {via_results[-1]['gap']:.2f} apart)")
    ax.legend(loc="lower left", fontsize=8)
axes[0].set_ylabel("$y$")
plt.show()

print("MAD to the nearest demonstration; the via points lie on a mode-0 demonstration")
print(f"{'via point':>9s} {'mode gap':>9s} {'ProMP MAD':>10s} {'GMM weight':>11s} "
      f"{'GMM mode':>9s} {'GMM MAD':>8s}")
for r in via_results:
    print(f"{r['t']:9.3f} {r['gap']:9.3f} {r['promp']:10.4f} {r['responsibility']:11.3f} "
          f"{r['mixture_mode']:9d} {r['mixture']:8.4f}")

# %% [markdown]
# Where the modes are far apart, the single Gaussian recovers the right family: the weight
# vectors of this set lie on two parallel lines (one per family, shifted by the offsets), and
# conditioning moves the mean across the plane they span to the point that fits the via point.
# Where the modes nearly meet, the same evidence is too weak to pick a side: the ProMP mean stays
# a blend, far from both families, and its band widens over both — it says "somewhere in here",
# not "one of these two". The trajectory mixture cannot be sure either: its weights stay well
# below 1, and it favours the wrong family about as often as the right one. But it keeps the two
# answers apart: each component is a demonstrated family and the responsibilities weigh them, so
# its most responsible component is a path that was demonstrated, right or wrong. (Its
# moment-matched mean, `mixture.to_mvn().mean`, would be the blend again.)

# %%
if PROFILE != "smoke":
    apart, close = via_results
    # measured on seeds 0-4: ProMP MAD 0.015-0.03 at t = 0.25 and 0.34-0.49 near t = 0.38;
    # the mixture's chosen component within 0.01 of a demonstration in both cases
    assert apart["promp"] < 0.05, apart
    assert close["promp"] > 0.15 and close["promp"] > 5 * apart["promp"], close
    assert apart["responsibility"] > 0.99 and apart["mixture_mode"] == 0, apart
    assert apart["mixture"] < 0.05 and close["mixture"] < 0.05, (apart, close)

# %% [markdown]
# ## 6. Where the book goes next
#
# A primitive for multimodal skills has to do what the trajectory mixture did, and more: keep the
# modes apart, decide between them from whatever points it is given (any number, at any times),
# and stay cheap when the trajectories have hundreds of steps and many dimensions, where a
# mixture over whole trajectory vectors runs out of data to estimate its covariances.
#
# * **Chapter 2** builds the Conditional Neural Movement Primitive (CNMP): an encoder turns any
#   set of observed points into one latent summary and a decoder predicts a Gaussian at every
#   queried time. It conditions on via points the way the ProMP did, without a basis or a weight
#   covariance, but it is still one Gaussian per time step and averages the modes.
# * **Chapter 4** builds CNEP, which gives the decoder several *experts* and a *gate* that, like
#   the responsibilities above, decides from the observations which expert answers. Its Table 4.1
#   benchmark scores ProMP, GMM-GMR, CNMP and CNEP on this bimodal set with the protocol of
#   `lfdbook.evaluation.protocols` (a point where two modes come close, plus the end point).

# %% [markdown]
# ## Summary
#
# * A DMP turns one demonstration into a stable spring-damper system with a learned forcing term
#   that fades with the phase; it reaches new goals from new starts but holds no variation.
# * A ProMP fits one weight vector per demonstration and a Gaussian over them; its mean ± 2 std
#   band describes the demonstrations, and conditioning on a via point is Gaussian conditioning
#   of the weights (`condition_position` returns the new ProMP). The band collapses at the via
#   point and elsewhere only as far as the demonstrations tie the times together.
# * GMM-GMR fits a mixture over $(t, y)$ and regresses $\mathbb E[y \mid t]$ and its variance;
#   it knows nothing of which points belong together, so it cannot take a via point.
# * On two demonstrated modes, both regress to the average: their means lie halfway between the
#   families, far from every demonstration, and most ProMP samples are blends. GMR's own
#   conditional density has a peak per mode, and its mean sits in the valley between them.
# * Conditioning the ProMP recovers the mode where the modes are far apart and leaves a blend
#   where they nearly meet; a mixture over whole trajectories keeps the modes apart and weighs
#   them, the idea that CNEP's gate and experts scale up.
#
# ## Exercises
#
# 1. **check** Refit the DMP with `n_weights_per_dim=5` and `50`. How does the imitation error
#    change, and does the DMP still reach its goal in both cases? Why?
# 2. **explore** Condition the unimodal ProMP on a second via point at $t = 1$ (call
#    `condition_position` on the conditioned ProMP). What happens to the band everywhere, and why
#    are two points enough for this toy?
# 3. **explore** Put the unimodal via point at $y^* = 2$, far above every demonstration. Is the
#    conditioned ProMP still a plausible reach? What does its band claim?
# 4. **check** Fit GMM-GMR to the bimodal set with 2, 4 and 20 components. For which $K$ does
#    $p(y \mid t = 0.25)$ have two peaks, and does the GMR *mean* ever leave the valley?
# 5. **explore** Repeat the via-point experiment at $t = 0.5$, where both modes pass through 0. What
#    do the ProMP and the trajectory mixture answer, and what should a good multimodal model answer?
