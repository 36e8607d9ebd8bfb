"""Latency of the learned navigation system (thesis Section 3.2): is it real-time at 10 Hz?

Measures, at batch 1 on this machine, in one process:

* ``control step``: what the pipeline does every 0.1 s once a plan exists -- the local CNP's
  input row from the observation, the RND score of that row, the hysteresis update and the
  local CNP's velocity (:meth:`LocalCNPController.velocity`, the conditioning latent cached);
* ``pipeline __call__``: the whole :class:`~lfdbook.nav.pipeline.NavigationPipeline` step as
  :func:`~lfdbook.nav.world.rollout` calls it (via-point bookkeeping and the blocked test too),
  replayed from a reset pass after pass; re-plans on the way are included, the first plan of a
  pass is not;
* ``global plan``: one whole trajectory from the global CNP (:meth:`GlobalPlanner.plan`);
* the **baseline** measured in the same run: the same velocity through the general conditioning
  API, ``CNMP.predict`` (input validation, re-encoding the conditioning observation each call),
  and the RND score through its two networks called as plain modules -- the way a first
  implementation would query them.  The ratio says what the fast path buys.

Observations are replayed from a recorded pipeline episode on the crowd suite, so the inputs
are the ones the controller meets.  The target of the issue: a control step under 1 ms median
(100x inside the 100 ms period of 10 Hz).  The networks are the smoke-profile ones (same sizes
as every profile: latency does not depend on how long they trained).  Run::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/nav_latency.py [--repeats 2000]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import torch

from lfdbook.nav.arbiter import Hysteresis
from lfdbook.nav.failure import trained_detector
from lfdbook.nav.global_controller import trained_global_planner
from lfdbook.nav.local_controller import trained_local_controller
from lfdbook.nav.pipeline import NavigationPipeline
from lfdbook.nav.scenarios import book_suite
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import SocialNavEnv

TARGET_MEDIAN_MS = 1.0
PERIOD_MS = 100.0  # 10 Hz


def timings(fn, args_list, repeats: int) -> np.ndarray:
    """Per-call wall times [ms] of ``fn(*args)`` cycling through ``args_list``."""
    for a in args_list[:50]:  # warm-up
        fn(*a)
    out = np.empty(repeats)
    n = len(args_list)
    for i in range(repeats):
        a = args_list[i % n]
        t0 = time.perf_counter()
        fn(*a)
        out[i] = time.perf_counter() - t0
    return out * 1e3


def record_inputs(env, pipe, scenario, max_steps: int = 400):
    """(obs, info) pairs of one pipeline episode, for replay."""
    obs, info = env.reset(options={"scenario": scenario})
    pipe.reset()
    pairs = []
    for _ in range(max_steps):
        pairs.append((obs, info))
        obs, _, term, trunc, info = env.step(pipe(obs, info))
        if term or trunc:
            break
    return pairs


def line(name: str, ms: np.ndarray, extra: str = "") -> str:
    med, p99 = np.median(ms), np.percentile(ms, 99)
    return f"{name:<34s} median {med:8.3f} ms   p99 {p99:8.3f} ms {extra}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=2000)
    args = parser.parse_args(argv)
    torch.manual_seed(0)
    print(f"python {platform.python_version()}, torch {torch.__version__}, "
          f"threads {torch.get_num_threads()} (OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')})"
          f", {platform.processor() or platform.machine()}")
    planner = trained_global_planner("cnp", "smoke")
    local = trained_local_controller("sim", "smoke")
    rnd = trained_detector("rnd", "smoke")
    env = SocialNavEnv()
    hyst = Hysteresis(rnd.threshold, 0.5 * rnd.threshold, 10)
    pipe = NavigationPipeline(planner, local, detector=rnd, fallback=SFMController.for_env(env),
                              hysteresis=hyst)
    scenario = book_suite("crowd_50.json")[0]
    pairs = record_inputs(env, pipe, scenario)
    print(f"replaying {len(pairs)} observations of one crowd-suite episode, "
          f"{args.repeats} calls each\n")

    goal = np.asarray(scenario.goal, float)
    rows = []
    for obs, _ in pairs:
        local.set_goal(goal)
        rows.append(local.features(obs))

    def control_step(obs):
        local.set_goal(goal)
        row = local.features(obs)
        hyst.update(rnd.score(row))
        return local.velocity(row)

    fast = timings(control_step, [(o,) for o, _ in pairs], args.repeats)

    # baseline: the general APIs, as a first implementation would call them
    model, cond = local.model, local.conditioning()

    def rnd_plain(row):
        # the RND's two networks called as plain modules (no cached transposed weights)
        with torch.no_grad():
            x = rnd._standardised(row[None])
            return float((rnd.predictor(x) - rnd.target(x)).square().mean())

    def control_step_baseline(obs):
        local.set_goal(goal)
        row = local.features(obs)
        hyst.update(rnd_plain(row))
        return model.predict(cond["obs_t"], cond["obs_y"], [0.0],
                             obs_context=cond["obs_context"], query_context=row[None])

    base = timings(control_step_baseline, [(o,) for o, _ in pairs], args.repeats)

    # the whole pipeline step, replayed pass by pass from a reset (its first call of each pass
    # makes the global plan, which is timed separately below, so it is left out here)
    whole = []
    while len(whole) < args.repeats:
        pipe.reset()
        pipe(*pairs[0])
        for obs, info in pairs[1:]:
            t0 = time.perf_counter()
            pipe(obs, info)
            whole.append(time.perf_counter() - t0)
    whole = np.array(whole[:args.repeats]) * 1e3

    start = np.asarray(scenario.start, float)
    peds = np.asarray(scenario.ped_pos, float)
    plan = timings(planner.plan, [(start, goal, peds)], max(args.repeats // 4, 100))

    med = float(np.median(fast))
    print(line("control step (features+RND+CNP)", fast,
               f"  {PERIOD_MS / med:7.0f}x inside 10 Hz"))
    print(line("baseline (predict + plain RND)", base,
               f"  fast path {np.median(base) / med:5.1f}x faster"))
    print(line("pipeline __call__", whole))
    print(line("global plan (CNP, one path)", plan))
    ok = med < TARGET_MEDIAN_MS
    print(f"\ncontrol step median {med:.3f} ms: {'meets' if ok else 'MISSES'} the "
          f"{TARGET_MEDIAN_MS:.0f} ms target")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
