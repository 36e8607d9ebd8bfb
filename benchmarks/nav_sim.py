"""Speed of the social-navigation world (thesis Section 3): environment steps per second.

Measures ``SocialNavEnv.step`` with 1, 10 and 50 pedestrians (half static, half walking; they
react to the robot) in one process:

* ``raw``: the bare environment, no Gymnasium wrappers, actions drawn beforehand from a seeded
  generator so the timing is the world alone;
* ``raw+SFM``: the same, with the robot driven by :class:`lfdbook.nav.sfm.SFMController` (what
  recording a demonstration costs per step);
* ``make``: through ``gymnasium.make("lfdbook/SocialNav-v0")`` with its default wrappers
  (order enforcing and the passive environment checker), for reference.

Episodes that end are reset with the next seed (resets are included in the time).  The target is
at least 5,000 raw steps/s with 10 pedestrians.  Run::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/nav_sim.py [--seconds 2.0]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import gymnasium as gym
import numpy as np

import lfdbook.nav  # noqa: F401  (registers lfdbook/SocialNav-v0)
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import Scenario, ScenarioConfig, SocialNavEnv

PED_COUNTS = (1, 10, 50)
TARGET_STEPS_PER_S = 5_000  # with 10 pedestrians, raw


def crowd_scenario(num_peds: int, seed: int) -> Scenario:
    """A 20 m x 20 m crowd of ``num_peds`` (odd indices static); the robot crosses it diagonally."""
    rng = np.random.default_rng(seed)
    cells = int(np.ceil(np.sqrt(num_peds)))
    grid = np.stack(np.meshgrid(np.arange(cells), np.arange(cells)), -1).reshape(-1, 2)
    pos = -7.0 + grid[:num_peds] * (14.0 / max(cells - 1, 1)) + rng.uniform(-0.3, 0.3,
                                                                          (num_peds, 2))
    static = np.arange(num_peds) % 2 == 1
    goals = np.where(static[:, None], pos, -pos)
    return Scenario(start=(-9.0, -9.0), goal=(9.0, 9.0), ped_pos=pos, ped_goals=goals,
                    ped_static=static, ped_speed=rng.uniform(0.6, 1.2, num_peds),
                    bounds=((-10.0, -10.0), (10.0, 10.0)))


def steps_per_second(env, num_peds: int, seconds: float, controller=None) -> float:
    """Steps per second over about ``seconds`` of wall time (after a short warm-up)."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, (4096, 2)).astype(np.float32)
    seed = 0
    obs, info = env.reset(seed=seed, options={"scenario": crowd_scenario(num_peds, seed)})
    steps, t_end, t0 = 0, None, None
    while True:
        if steps == 200:  # warm-up done
            t0 = time.perf_counter()
            t_end = t0 + seconds
        action = actions[steps % 4096] if controller is None else controller(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        if terminated or truncated:
            seed += 1
            obs, info = env.reset(seed=seed,
                                  options={"scenario": crowd_scenario(num_peds, seed)})
        if t0 is not None and steps % 256 == 0 and time.perf_counter() >= t_end:
            return (steps - 200) / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="timing window per cell")
    args = parser.parse_args()
    cfg = ScenarioConfig(bounds=((-10.0, -10.0), (10.0, 10.0)))
    print(f"python {platform.python_version()}, numpy {np.__version__}, gymnasium "
          f"{gym.__version__}, OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    print("one process; steps/s (higher is better); resets included\n")
    header = f"{'pedestrians':>11}  {'raw':>9}  {'raw+SFM':>9}  {'make':>9}"
    print(header)
    print("-" * len(header))
    raw_10 = None
    for num in PED_COUNTS:
        raw = SocialNavEnv(max_steps=300, scenario_config=cfg)
        ctrl = SFMController.for_env(raw)
        made = gym.make("lfdbook/SocialNav-v0", max_steps=300, scenario_config=cfg)
        r = steps_per_second(raw, num, args.seconds)
        c = steps_per_second(raw, num, args.seconds, controller=ctrl)
        m = steps_per_second(made, num, args.seconds)
        made.close()
        raw_10 = r if num == 10 else raw_10
        print(f"{num:>11}  {r:>9,.0f}  {c:>9,.0f}  {m:>9,.0f}")
    verdict = "meets" if raw_10 >= TARGET_STEPS_PER_S else "MISSES"
    print(f"\nraw, 10 pedestrians: {raw_10:,.0f} steps/s {verdict} the target of "
          f"{TARGET_STEPS_PER_S:,} steps/s (timings on a shared machine are noisy)")


if __name__ == "__main__":
    main()
