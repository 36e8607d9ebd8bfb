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
# # Hammering a nail: PEMP in Adroit Hammer
#
# :::{admonition} In this notebook
# :class: tip
# **Learning objectives**: after it you can
# * write a scripted expert for Adroit Hammer and measure how often it succeeds;
# * record demonstrations with the nail height as context and train ProMP, CNMP and PEMP on 26-D
#   action trajectories;
# * execute conditioned trajectories open loop in many episodes and measure nail depth, success,
#   strikes and grasp;
# * compare the models' nail depths with one-sided Welch t-tests, over all rollouts and per
#   training seed.
#
# **Prerequisites**: [05a](05a_pemp_from_scratch.ipynb) (PEMP, the contextual ProMP) and
# [00s](00s_statistics.ipynb) (Welch's t-test). Concepts: joint-position control of a
# simulated hand.
#
# **Time**: `quick` about 5.5 minutes, measured with two notebooks running at once on 2 cores.
# :::
#
# Thesis Section 5.3.2 takes PEMP from one-dimensional sinusoids to a 26-joint robot hand. In
# the `AdroitHandHammer-v1` environment of gymnasium-robotics the hand has to pick a hammer up
# from a table and drive a nail into a board whose height changes from episode to episode. The
# thesis trained a contextual ProMP, a CNMP and a PEMP on expert trajectories, conditioned each
# on the first step and ran it in the simulator. It reports that PEMP drove the nail deepest,
# that CNMP held the hammer but did not swing rhythmically, and that ProMP struck once and then
# lost the hammer.
#
# This notebook
#
# 1. writes a scripted expert (the thesis' "expert demonstrations" came from a reinforcement
#    learning policy that cannot be installed here) and measures how often it succeeds;
# 2. records demonstrations with 3 to 6 strikes and the nail height as context;
# 3. trains the three models on the 26-D action trajectories;
# 4. conditions each on the first action and a new episode's context, executes it open loop in
#    at least 50 episodes and measures nail depth, success, strikes and grasp in the simulator;
# 5. shows one rollout of each model in 3-D.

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
from lfdbook.chapters import adroit_hammer as ax
from lfdbook.profiles import get_profile
from lfdbook.seeding import seed_everything
from lfdbook.sim import adroit
from lfdbook.sim.meshcat_scene import scene_from_mujoco

get_profile(PROFILE)  # a clear error for an unknown profile
seed_everything(SEED)
cfg = ax.profile_settings(PROFILE, SEED)
print(f"profile {PROFILE}: {cfg['n_per_count']} demonstrations per strike count, "
      f"{cfg['n_iters']} iterations per network, training seeds {cfg['seeds']}, "
      f"{cfg['n_rollouts']} test episodes per model and seed")
notebook_start = time.perf_counter()
env = adroit.make_env()

# %% [markdown]
# ## The task
#
# The action is 26 joint-position targets in $[-1, 1]$: two arm joints (pitch and yaw at the
# forearm's base), two wrist joints and the 22 joints of the fingers and thumb. One step is
# 0.01 s; an episode has 200 steps. `reset(seed)` draws the board height uniformly between
# 0.10 and 0.25 m; nothing else changes. The nail slides on a joint (`qpos[26]`) from 0 to
# about 8.5 cm; the environment counts an episode as a success when the nail head ends within
# 1 cm of its goal, about 8 cm in. Its dense reward has a wrong-signed term (the library warns
# about it), so this chapter measures depth and success only.

# %%
import mujoco

renderer = mujoco.Renderer(env.unwrapped.model, 360, 480)
camera = mujoco.MjvCamera()
camera.lookat[:] = (-0.05, -0.12, 0.15)
camera.distance, camera.elevation = 0.75, -22


def frame(azimuth=-60):
    camera.azimuth = azimuth
    renderer.update_scene(env.unwrapped.data, camera)
    return renderer.render()


adroit.reset(env, 0)
fig, axes = plt.subplots(1, 2, figsize=(11, 4))
for a, az in zip(axes, (-60, 200), strict=True):
    a.imshow(frame(az))
    a.axis("off")
axes[0].set_title("after reset (seed 0): hammer on the table, nail in the board")
axes[1].set_title("the same scene from behind the board")
plt.tight_layout()
plt.show()

# %% [markdown]
# ## A scripted expert
#
# `lfdbook.sim.adroit.expert_targets` plans all 200 targets at once from two numbers, the nail
# height seen after reset and the number of strikes:
#
# * steps 0-54: the hand opens, pitches down over the handle and closes (fingers and thumb
#   jump to fixed targets; their servos take a few steps to follow);
# * steps 55-89: a raised-cosine lift to an arm pitch that depends linearly on the nail height,
#   with the wrist flexed back;
# * steps 90-199: `n_strikes` cycles of a raised cosine on the wrist swing and the arm yaw,
#   which carry the hammer head into the nail and back.
#
# The grasp and swing settings came from a random search followed by a cross-entropy search
# on a few seeds. The fingers must close in one step: when tuning, closing them over 3-7 steps
# made the hand drop the hammer in 30-100 % of episodes. The plan below is drawn for one nail
# height and two strike counts.

# %%
p = adroit.ExpertParams()
k = np.arange(adroit.N_STEPS)
fig, axes = plt.subplots(1, 3, figsize=(13, 3), sharex=True)
for n, style in ((3, "-"), (6, "--")):
    q = adroit.expert_targets(0.18, n)
    axes[0].plot(k, q[:, 0], style, label=f"arm pitch, {n} strikes")
    axes[1].plot(k, q[:, 2], style, label=f"wrist swing, {n} strikes")
    axes[1].plot(k, q[:, 1], style, label=f"arm yaw, {n} strikes")
    axes[2].plot(k, q[:, 5], style, label=f"index finger J2, {n} strikes")
for a, title in zip(axes, ("lower and lift", "the swing", "the grasp"), strict=True):
    a.axvline(p.swing_start, color="0.7", lw=0.8)
    a.set_title(title)
    a.set_xlabel("step")
    a.legend(fontsize=7)
axes[0].set_ylabel("joint target (rad)")
plt.tight_layout()
plt.show()

# %% [markdown]
# How good is it? Held-out episodes (seeds the tuning never saw), every strike count:

# %%
n_check = 4 if PROFILE == "smoke" else 25
expert_check = {n: [adroit.expert_rollout(env, 90_000 + i, n) for i in range(n_check)]
                for n in adroit.STRIKES}
print("strikes  success  nail depth (cm)  strikes measured   holds the hammer")
for n, runs in expert_check.items():
    depth = np.array([r.final_depth for r in runs]) * 100
    measured = np.array([r.strikes for r in runs])
    print(f"{n:7d}  {np.mean([r.success for r in runs]):7.2f}  {depth.mean():6.2f} ± "
          f"{depth.std():4.2f}     {measured.min()}-{measured.max()} (mean {measured.mean():.1f})"
          f"   {np.mean([r.held for r in runs]):6.2f}")
expert_success = float(np.mean([r.success for runs in expert_check.values() for r in runs]))
print(f"expert success over {n_check * len(adroit.STRIKES)} held-out episodes: "
      f"{expert_success:.2f}")

# %% [markdown]
# A strike is counted when the hammer head comes into contact with the nail after having been
# apart from it (MuJoCo's contact list, step by step). Now and then the head bounces and one
# swing counts twice, so the measured count can exceed the planned one by one.
#
# In this environment one well-aimed swing drives almost the whole nail: the first strike
# pushes it 5-8 cm, and the later ones tap the head that is already home. The expert depth over
# time shows it.

# %%
fig, a = plt.subplots(figsize=(7, 3))
for n, runs in expert_check.items():
    a.plot(runs[0].depth * 100, label=f"{n} strikes (seed {runs[0].seed})")
    a.plot(runs[0].strike_steps, runs[0].depth[runs[0].strike_steps] * 100, "k|", ms=10)
a.axvline(p.swing_start, color="0.7", lw=0.8)
a.set_xlabel("step")
a.set_ylabel("nail depth (cm)")
a.set_title("expert rollouts; | marks the start of each strike")
a.legend(fontsize=8)
plt.show()

# %% [markdown]
# ## Demonstrations
#
# `record_demonstrations` runs the expert `n_per_count` times for each strike count 3-6, each
# time on a new seed (so a new board height) and with the swing amplitude, the yaw amplitude and
# the pitch offset jittered by up to ±3 %. It keeps the 200 actions, the 201 observations and
# the measurements. The models' context is the strike count and the nail height, each scaled
# to $[0, 1]$. A second, smaller set (other seeds) is for validation: it chooses the ProMP's
# basis count.

# %%
demo_set = adroit.record_demonstrations(cfg["n_per_count"], seed=SEED, env=env)
val_set = adroit.record_demonstrations(cfg["n_val_per_count"], seed=SEED + 100, env=env)
train = ax.demonstrations_of(demo_set)
val = ax.demonstrations_of(val_set)
measured = np.array([r.strikes for r in demo_set.rollouts])
print(f"{train.n_demos} demonstrations, actions {demo_set.actions.shape}, context "
      f"{demo_set.context.shape}; expert success {demo_set.success_rate:.2f}; planned strikes "
      f"{sorted(set(demo_set.strikes_planned.tolist()))}, measured {measured.min()}-"
      f"{measured.max()}; nail heights {demo_set.nail_height.min():.3f}-"
      f"{demo_set.nail_height.max():.3f} m")

fig, axes = plt.subplots(1, 2, figsize=(12, 3), sharex=True)
for n in adroit.STRIKES:
    i = int(np.flatnonzero(demo_set.strikes_planned == n)[0])
    axes[0].plot(k, demo_set.actions[i, :, 2], label=f"{n} strikes")
    axes[1].plot(k, demo_set.observations[i, 1:, 2], label=f"{n} strikes")
axes[0].set_title("demonstrated action: wrist swing (scaled to [-1, 1])")
axes[1].set_title("the wrist angle that followed (rad)")
for a in axes:
    a.set_xlabel("step")
    a.legend(fontsize=7)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Three models
#
# All three learn $a(t) \in [-1, 1]^{26}$ over the 200 steps with the context
# $\gamma = (\text{strike count}, \text{nail height})$:
#
# * **Contextual ProMP**: ProMP weights for each demonstration, a Gaussian mixture over
#   $[\gamma, w]$ with one component per strike count, conditioned on $\gamma$ and then on the
#   observed first action (the thesis author's test forgot the second step, see notebook 05a).
#   Its basis count per joint is chosen on the validation demonstrations.
# * **CNMP**: the package's CNMP with linear time $t$.
# * **PEMP**: the same network with the 27-D positional encoding of the step index.
#
# The networks share sizes (two hidden layers of 256 in encoder and decoder), Adam at 1e-3
# with a cosine decay, batches of 32 trajectories with up to 5 observations and 100 targets
# each, and the number of iterations. Two settings differ from notebook 05a, for reasons
# measured here (the `full` profile repeats the measurements at the end of the notebook):
#
# * **The loss.** Most of the 26 joints hold one value for long stretches (the grasp phase,
#   the fingers during the swing). With the plain Gaussian NLL the network soon predicts those
#   targets with a tiny $\sigma$, and since a target's gradient on the mean is
#   $(\mu - y)/\sigma^2$, they drown out the swing: in a 3000-iteration probe PEMP's swing
#   stayed flat (RMSE 0.45 in action units, the swing's own spread is 0.47). Both networks
#   therefore train on the $\beta$-NLL of Seitzer et al. (2022),
#   $\operatorname{sg}(\sigma)^{2\beta}\,\mathrm{NLL}$ with $\beta = 1$, which gives every target
#   the squared error's gradient on the mean and still fits $\sigma$ (`lfdbook.models.cnp.beta_nll`;
#   RMSE 0.05 in the same probe). The thesis used the plain NLL.
# * **PEMP's frequency scale.** The author encoded the step index times 0.2, which suits
#   1200-step trajectories with at most 5 cycles. Here a 6-strike swing repeats every 18 steps,
#   faster than that encoding's fastest column (a period of 31 steps), so the step index is
#   scaled by 1.0 (fastest period 6 steps). The `full` run measures both: with 0.2 PEMP learns
#   the swing almost as well, but holds the hammer to the end in about half as many episodes.

# %%
promp_fit = ax.fit_promp(train, val, cfg["counts"], seed=SEED)
print("ProMP basis counts", promp_fit["counts"], "validation MSE",
      np.round(promp_fit["val_mse"], 4), "-> chosen", promp_fit["n_weights"])

torch.set_num_threads(max(1, min(2, torch.get_num_threads())))
trained = {seed: {kind: ax.train_network(kind, train, n_iters=cfg["n_iters"], seed=seed)
                  for kind in ("CNMP", "PEMP")} for seed in cfg["seeds"]}
for seed, runs in trained.items():
    for kind, r in runs.items():
        nll = np.asarray(r["history"].parts["nll"])  # the plain NLL, logged beside the loss
        print(f"seed {seed} {kind}: {r['n_iters']} iterations in {r['wall_s']:.0f} s, "
              f"training NLL {nll[:5].mean():.2f} -> {nll[-5:].mean():.2f}")

fig, a = plt.subplots(figsize=(7, 3))
for kind, r in trained[cfg["seeds"][0]].items():
    a.plot(r["history"].iters, r["history"].parts["nll"], label=kind, lw=0.8)
a.set_xlabel("iteration")
a.set_ylabel("training NLL (per target and joint)")
a.legend()
plt.show()

# %% [markdown]
# ## Conditioned on the start
#
# Each model receives the first action ($t = 0$; it is the same in every demonstration, the
# open hand) and the context of a validation demonstration, and predicts all 200 steps. The
# error is the mean squared difference to that demonstration over all steps and joints, in
# action units.


# %%
def planners_for(seed):
    nets = trained[seed]
    return {"ProMP": lambda a0, c: ax.promp_plan(promp_fit["model"], a0, c),
            "CNMP": lambda a0, c: ax.network_plan(nets["CNMP"]["model"], a0, c),
            "PEMP": lambda a0, c: ax.network_plan(nets["PEMP"]["model"], a0, c)}


first_action = train.Y[0, 0]
val_mse = {}
for seed in cfg["seeds"]:
    for name, plan in planners_for(seed).items():
        err = [np.mean((plan(y[0], c) - y) ** 2) for y, c in zip(val.Y, val.context,
                                                                strict=True)]
        val_mse.setdefault(name, []).append(float(np.mean(err)))
for name, v in val_mse.items():
    print(f"{name:6s} validation action MSE {np.mean(v):.2e}  (per seed "
          f"{', '.join(f'{x:.2e}' for x in v)})")

i = int(np.argmax(val.labels))  # a 6-strike validation demonstration
fig, axes = plt.subplots(1, 2, figsize=(12, 3), sharex=True)
for j, a, title in ((2, axes[0], "wrist swing"), (5, axes[1], "index finger J2")):
    a.plot(k, val.Y[i, :, j], "k", lw=2, label="demonstration")
    for name, plan in planners_for(cfg["seeds"][0]).items():
        a.plot(k, plan(val.Y[i, 0], val.context[i])[:, j], label=name, lw=1)
    a.set_title(f"{title}, {val.labels[i]} strikes")
    a.set_xlabel("step")
    a.legend(fontsize=7)
plt.tight_layout()
plt.show()

# %% [markdown]
# ## Executed in the simulator
#
# Every model is now run open loop on test episodes it has never seen: new seeds (so new
# board heights), strike counts cycling through 3-6, conditioned on the first action and that
# context. The expert runs the same episodes as a reference. Every number below comes from the
# simulator: the nail joint, MuJoCo's contacts, and where the hammer is relative to the palm.

# %%
start = time.perf_counter()
episodes = {seed: ax.test_episodes(cfg["n_rollouts"], seed=seed, env=env)
            for seed in cfg["seeds"]}
rollouts = {seed: ax.evaluate_models(planners_for(seed), episodes[seed], first_action, env)
            for seed in cfg["seeds"]}
summaries = [{name: ax.summarise(runs, episodes[seed]["strikes"])
              for name, runs in rollouts[seed].items()} for seed in cfg["seeds"]]
n_eval = sum(len(v) for r in rollouts.values() for v in r.values())
print(f"{n_eval} rollouts in {time.perf_counter() - start:.0f} s")


def pooled(name, metric):
    return np.concatenate([s[name][metric] for s in summaries])


names = (*ax.METHODS, "expert")
print(f"{'':7s} {'nail depth (cm)':>16s} {'success':>8s} {'strikes':>8s} "
      f"{'|strikes - planned|':>20s} {'holds at end':>13s} {'held during swing':>18s}")
for name in names:
    d = pooled(name, "depth") * 100
    print(f"{name:7s} {d.mean():8.2f} ± {d.std():5.2f} {pooled(name, 'success').mean():8.2f} "
          f"{pooled(name, 'strikes').mean():8.2f} {pooled(name, 'strike_error').mean():20.2f} "
          f"{pooled(name, 'held').mean():13.2f} {pooled(name, 'held_fraction').mean():18.2f}")

# %% [markdown]
# Does PEMP drive the nail deeper? One-sided [Welch t-tests](00s_statistics.ipynb#welchs-t-test)
# on the mean final depth over all rollouts, and per training seed. A rank test (Mann-Whitney U)
# is printed beside it: when both models drive the nail home, sub-millimetre differences in
# where it stops decide every rank, so a tiny rank p-value can sit next to a *lower* mean depth.

# %%
tests = {}
for other in ("CNMP", "ProMP"):
    t = ax.depth_test(pooled("PEMP", "depth"), pooled(other, "depth"))
    per_seed = [ax.depth_test(s["PEMP"]["depth"], s[other]["depth"])["welch_p"]
                for s in summaries]
    tests[other] = t["welch_p"]
    print(f"PEMP deeper than {other}? mean {pooled('PEMP', 'depth').mean() * 100:.2f} vs "
          f"{pooled(other, 'depth').mean() * 100:.2f} cm over {len(pooled('PEMP', 'depth'))} "
          f"rollouts: Welch p = {t['welch_p']:.2g} (per seed {np.round(per_seed, 4)}); "
          f"Mann-Whitney p = {t['mannwhitney_p']:.2g}")

fig, axes = plt.subplots(1, 2, figsize=(12, 3.5))
axes[0].boxplot([pooled(n, "depth") * 100 for n in names], tick_labels=names)
axes[0].set_ylabel("final nail depth (cm)")
axes[0].set_title("Figure 5.6: nail depth over all test rollouts")
for name in names:
    runs = [r for seed in cfg["seeds"] for r in rollouts[seed][name]]
    axes[1].plot(np.mean([r.depth for r in runs], axis=0) * 100, label=name)
axes[1].set_xlabel("step")
axes[1].set_ylabel("mean nail depth (cm)")
axes[1].legend()
plt.tight_layout()
plt.show()

# %% [markdown]
# ## The thesis' qualitative failures, checked
#
# The thesis describes ProMP as striking once and losing the hammer, and CNMP as holding it
# without swinging rhythmically. Both are checked here from the rollouts rather than from
# pictures: how often the hand holds the hammer at the end, and how many separate strikes a
# rollout makes against the planned count. Two properties of the plans help to explain what
# the rollouts do: how many steps a plan takes to close the index finger (the expert: one;
# a closure spread over 3-7 steps made the expert itself drop the hammer), and how far its
# swing (wrist swing and arm yaw, steps 90-199) is from the expert's plan for the same
# episode.

# %%
seed0 = cfg["seeds"][0]
plans0 = {name: [plan(first_action, c) for c in episodes[seed0]["context"]]
          for name, plan in planners_for(seed0).items()}
print(f"{'':6s} {'finger closure (steps)':>23s} {'swing RMSE: wrist':>18s} {'arm yaw':>8s}")
for name, plans in plans0.items():
    rise = np.median([ax.closure_rise_steps(q) for q in plans])
    rmse = ax.swing_rmse(env, plans, episodes[seed0])
    print(f"{name:6s} {rise:23.0f} {rmse[2]:18.3f} {rmse[1]:8.3f}")

claims = {
    "ProMP loses the grasp": float(1 - pooled("ProMP", "held").mean()),
    "CNMP holds the hammer": float(pooled("CNMP", "held").mean()),
    "CNMP strike-count error": float(pooled("CNMP", "strike_error").mean()),
    "PEMP strike-count error": float(pooled("PEMP", "strike_error").mean()),
    "PEMP holds the hammer": float(pooled("PEMP", "held").mean()),
}
for text, value in claims.items():
    print(f"{text:26s} {value:.2f}")

# the thesis' sentence, part by part (each part must hold for the report's claim row)
claim_parts = {
    "PEMP drives the nail deeper than CNMP (p < 0.05)": tests["CNMP"] < 0.05,
    "PEMP drives the nail deeper than ProMP (p < 0.05)": tests["ProMP"] < 0.05,
    "ProMP loses the grasp in most rollouts": claims["ProMP loses the grasp"] > 0.5,
    "CNMP holds the hammer in most rollouts": claims["CNMP holds the hammer"] > 0.5,
    "CNMP misses the rhythm more than PEMP":
        claims["CNMP strike-count error"] > claims["PEMP strike-count error"],
}
for text, ok in claim_parts.items():
    print(f"{'holds' if ok else 'fails'}: {text}")

# %% [markdown]
# What the `full` run (three training seeds, 60 test episodes each) found, in words; the
# numbers are printed above whenever the notebook runs:
#
# * **PEMP** drives the nail home in about nine episodes out of ten and still holds the hammer
#   at the end in about four out of five; its strike count follows the planned one to within
#   about one. Its finger closure takes one step, like the expert's.
# * **CNMP** keeps the hammer in about 70 % of the episodes but never finishes the nail (about
#   6 cm on average): its swing is nearly flat, and instead of striking it presses against the
#   nail head and chatters (about 11 contacts per episode against 4-5 planned). That is the
#   thesis' CNMP.
# * **ProMP** drives the nail home in every episode and has lost the hammer at the end of every
#   one, as in the thesis. Its basis functions smooth the one-step finger closure into a ramp
#   of about 7 steps, the kind of closure that made the expert itself drop the hammer.
# * **"PEMP drives the nail deepest" does not hold against ProMP here.** In this environment
#   the first strike drives the nail almost all the way (the expert's depth curve above), so
#   ProMP's one strike is enough and its mean depth is a little higher than PEMP's (about 8.2
#   against 8.0 cm; PEMP's shortfall is its few failed episodes). PEMP beats ProMP on keeping the
#   hammer and on the rhythm, not on depth. The thesis' nail stopped at about 4 cm, so there
#   the later strikes mattered; its demonstrations were snippets of a learned policy, ours a
#   scripted expert whose first swing already pushes the nail home.

# %% [markdown]
# ## In 3-D (Figure 5.5)
#
# One test episode (the first with 5 strikes) for each model, animated in meshcat from the
# recorded joint positions (every fourth step, in real time). Drag to orbit;
# *Controls → Animations* replays.

# %%
pick = int(np.flatnonzero(episodes[seed0]["strikes"] == 5)[0]) \
    if np.any(episodes[seed0]["strikes"] == 5) else 0
for name in names:
    r = rollouts[seed0][name][pick]
    print(f"{name}: seed {r.seed}, depth {r.final_depth * 100:.1f} cm, {r.strikes} strikes, "
          f"{'holds' if r.held else 'has lost'} the hammer at the end")
for name in ax.METHODS:  # each page is ~1.8 MB (the hand's meshes), so the expert is left out
    r = rollouts[seed0][name][pick]
    scene = scene_from_mujoco(env.unwrapped.model, r.qpos[::4], fps=25,
                              camera_position=(0.45, -0.9, 0.55),
                              title=f"Adroit Hammer: {name} rollout")
    display(scene)

# %% [markdown]
# ## The two departures, measured (`full` profile)
#
# PEMP trained exactly as above but with the thesis' plain NLL, and with the author's
# frequency scale 0.2, each on the first training seed and rolled out on the same test
# episodes.

# %%
if PROFILE == "full":
    variants = {"PEMP, plain NLL": {"nll_beta": 0.0},
                "PEMP, frequency scale 0.2": {"pe_freq_scale": ax.AUTHOR_PE_FREQ_SCALE}}
    print(f"{'':28s} {'swing RMSE':>10s} {'depth (cm)':>10s} {'holds':>6s}")
    for label, change in {"PEMP (this chapter)": {}, **variants}.items():
        net = (trained[seed0]["PEMP"] if not change else
               ax.train_network("PEMP", train, n_iters=cfg["n_iters"], seed=seed0, **change))
        plans = [ax.network_plan(net["model"], first_action, c)
                 for c in episodes[seed0]["context"]]
        s = ax.summarise(ax.run_plans(env, plans, episodes[seed0]), episodes[seed0]["strikes"])
        rmse = ax.swing_rmse(env, plans, episodes[seed0])[2]
        print(f"{label:28s} {rmse:10.3f} {s['depth'].mean() * 100:10.2f} {s['held'].mean():6.2f}")

# %% [markdown]
# ## What the numbers say (`quick` and `full`)

# %%
if PROFILE != "smoke":
    # the expert: at least 80 % of held-out seeds, and 3-6 strikes in the demonstrations
    assert expert_success >= 0.8, expert_success
    assert measured.min() >= 2 and measured.max() >= 6, (measured.min(), measured.max())
    report = {name: {m: float(pooled(name, m).mean()) for m in ax.METRICS} for name in names}
    print({n: round(v["depth"], 4) for n, v in report.items()})
    # effects that held in both the quick and the full run (quick: depth 6.8 vs 0.0 cm, p 8e-24;
    # full: 8.0 vs 5.8 cm, p 4e-41; ProMP lost the hammer in every rollout of both)
    assert tests["CNMP"] < 1e-3, tests
    assert claims["ProMP loses the grasp"] > 0.8, claims
    assert claims["PEMP strike-count error"] < claims["CNMP strike-count error"], claims

# %% [markdown]
# ## Saving the results (`full` profile)

# %%
if PROFILE == "full":
    from pathlib import Path

    from lfdbook.results import ExperimentResult, ResultRow

    out = Path(lfdbook.__file__).resolve().parent.parent / "results"
    rows = ax.table_rows(summaries)
    rows.append(ResultRow.single("expert", adroit.ENV_ID, "heldout_success", expert_success,
                                 statistic="rate", n=n_check * len(adroit.STRIKES)))
    for other in ("CNMP", "ProMP"):
        rows.append(ResultRow.single(f"PEMP vs {other}", adroit.ENV_ID, "depth_welch_p",
                                     tests[other], statistic="p_value",
                                     n=len(pooled("PEMP", "depth"))))
    # the mean over the rollouts of every seed (the thesis reports one number)
    rows.append(ResultRow.single("PEMP", adroit.ENV_ID, "max_nail_depth",
                                 pooled("PEMP", "max_depth").mean(), statistic="mean",
                                 n=len(pooled("PEMP", "depth"))))
    for text, value in claims.items():  # rates and mean errors over the pooled rollouts
        rows.append(ResultRow.single("check", adroit.ENV_ID, text.replace(" ", "_"), value,
                                     statistic="mean", n=len(pooled("PEMP", "depth"))))
    rows.append(ResultRow.single("PEMP vs CNMP vs ProMP", adroit.ENV_ID, "claim",
                                 all(claim_parts.values()), statistic="claim"))
    command = "make reproduce (notebooks/05b_adroit_hammer.py, PROFILE=full)"
    ExperimentResult("adroit_hammer", PROFILE, list(cfg["seeds"]), rows,
                     time.perf_counter() - notebook_start, command).save(out)
    print("wrote results/adroit_hammer.json with", len(rows), "rows")

# %% [markdown]
# ## Summary
#
# * A 26-joint hand can be scripted to hammer: a one-step grasp, a lift to the nail's height
#   and a cosine swing of wrist and arm yaw succeed on held-out seeds for every strike count.
#   In this environment the first strike does most of the work.
# * The three models see the same demonstrations and the same context and are executed the
#   same way, and every measure comes from the simulator. PEMP is the only one that both
#   drives the nail and keeps the hammer in most episodes; CNMP keeps the hammer but does not
#   swing; ProMP drives the nail with its first strike and then loses the hammer.
# * Two changes to the thesis' model and loss were needed and are measured in the `full`
#   profile: the $\beta$-NLL instead of the plain NLL (joints that hold still drown the swing
#   otherwise), and a faster positional encoding for 200-step episodes. The optimiser's settings
#   differ too: Adam at 1e-3 with a cosine decay (the author: a constant 3e-4), in batches of 32
#   episodes with up to 5 observed points, so that training takes CPU minutes.
#
# ## Exercises
#
# 1. **explore** Condition the models on more than the first action: add the actions of the first 55
#    steps (the grasp) as observations. Which model gains most?
# 2. **explore** Close the fingers over 5 steps instead of one (`adroit.ExpertParams(ramp=5)`),
#    re-record the demonstrations and retrain. What happens to the expert and to each model?
# 3. **explore** Give PEMP only the strike count as context (drop the nail height). How does the
#    depth change with the board height?
