"""Walls and doorways: the controllers of thesis Section 3.3 among static geometry (notebook 03f).

The thesis' scenes have people and nothing else; this module runs the same controllers in the
book's suites with walls (:func:`lfdbook.nav.scenarios.corridor_suite`, ``doorway_suite``,
``l_hallway_suite``):

* ``"SFM"`` -- the Social Force Model controller (walls are one of its forces), with the wall
  range of :data:`SFM_WALLS`, which is also the pipelines' fallback;
* ``"A*+EB"`` -- A* + Elastic Bands with the walls in its grid and in the band's repulsion;
* ``"no FP"`` -- the pipeline of notebook 03e with the RND only watching;
* ``"RND"`` -- the pipeline with RND failure prediction (the 03e set-up);
* ``"RND + reach"`` -- the same with the pipeline's reach test
  (:class:`lfdbook.nav.pipeline.NavigationPipeline` ``static_reach``): the SFM drives while a
  wall or obstacle is within :data:`STATIC_REACH` of the robot.

All three pipelines keep their via points clear of the walls
(:func:`lfdbook.nav.pipeline.static_via_points`).  :func:`run_grid` runs every (method, training
seed, suite) as one job of :func:`lfdbook.runner.run_jobs`; :func:`episode_row` is what is kept of
each episode; :func:`summarise` and :func:`paired_tests` make the notebook's tables.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from lfdbook.evaluation.stats import mcnemar_exact, paired_wilcoxon
from lfdbook.nav import scenarios
from lfdbook.nav.arbiter import Hysteresis
from lfdbook.nav.baselines import AStarElasticBands
from lfdbook.nav.geometry import static_clearance
from lfdbook.nav.metrics import metrics_of_episode
from lfdbook.nav.pipeline import NavigationPipeline
from lfdbook.nav.sfm import ROBOT_SFM, SFMController
from lfdbook.nav.world import SocialNavEnv, rollout
from lfdbook.runner import run_jobs
from lfdbook.validation import check_choice

__all__ = ["COLLISION_KINDS", "LEARNED", "METHODS", "SFM_WALLS", "STATIC_REACH", "SUITES",
           "episode_row",
           "make_controller", "paired_tests", "pipeline_modules", "run_grid", "run_job",
           "summarise"]

#: The suites of the notebook: name -> file of :data:`lfdbook.nav.scenarios.SUITE_FILES`.
SUITES = {"corridor": "corridor_36.json", "doorway": "doorway_30.json",
          "L-hallway": "l_hallway_30.json"}
#: The compared controllers; the learned ones run once per training seed.
METHODS = ("SFM", "A*+EB", "no FP", "RND", "RND + reach")
LEARNED = ("no FP", "RND", "RND + reach")
#: [m] The reach test's distance: a robot at its top speed of 1 m/s needs 0.33 m to stop at
#: its 1.5 m/s^2 limit; 0.4 m leaves a little more.
STATIC_REACH = 0.4
#: The robot's SFM among walls: :data:`lfdbook.nav.sfm.ROBOT_SFM` with a wall range of 0.1 m
#: instead of 0.25 m.  The robot's goal pulls with at most ``0.6 / 2.3 = 0.26`` m/s^2, which
#: balances the 6.4 m/s^2 wall force of range 0.25 m at 0.8 m from a wall: with the people's
#: range the robot cannot enter a corridor much narrower than 2 m (the notebook measures it).
#: With 0.1 m the balance is at 0.32 m, and 6.4 m/s^2 at contact still exceeds the robot's
#: 1.5 m/s^2 braking.
SFM_WALLS = replace(ROBOT_SFM, obstacle_range=0.1)
#: What an episode can end on.
COLLISION_KINDS = ("pedestrian", "wall", "obstacle")


def pipeline_modules(profile: str, seed: int) -> dict:
    """The 03e pipeline's trained modules for ``profile`` and training ``seed`` (cached)."""
    from lfdbook.nav.failure import trained_detector
    from lfdbook.nav.global_controller import trained_global_planner
    from lfdbook.nav.local_controller import trained_local_controller

    return {"planner": trained_global_planner("cnp", profile, seed=seed),
            "local": trained_local_controller("sim", profile, seed=seed),
            "rnd": trained_detector("rnd", profile, seed=seed, progress=False)}


def make_controller(method: str, env: SocialNavEnv, modules: Mapping | None = None,
                    static_reach: float = STATIC_REACH):
    """A fresh controller of ``method`` (:data:`METHODS`) for ``env``.

    The pipelines need ``modules`` (:func:`pipeline_modules`: ``planner``, ``local``,
    ``rnd``); their hysteresis is 03e's (on above the RND threshold, off after 10 steps below
    half of it).
    """
    check_choice("method", method, METHODS)
    if method == "SFM":
        return SFMController.for_env(env, SFM_WALLS)
    if method == "A*+EB":
        return AStarElasticBands(env)
    if modules is None:
        raise ValueError(f"method {method!r} needs the trained modules")
    det = modules["rnd"]
    return NavigationPipeline(
        modules["planner"], modules["local"], detector=det,
        fallback=SFMController.for_env(env, SFM_WALLS),
        hysteresis=Hysteresis(det.threshold, 0.5 * det.threshold, 10),
        monitor_only=method == "no FP", dt=env.dt, robot_radius=env.robot_radius,
        static_reach=static_reach if method == "RND + reach" else None)


def episode_row(episode, log=None) -> dict:
    """What the notebook keeps of one episode.

    The metrics of :func:`lfdbook.nav.metrics.metrics_of_episode` (the people), ``success``
    (the world's: the goal reached without any collision), ``collision`` and one flag per
    :data:`COLLISION_KINDS` (``wall_collision``...), ``static_clearance`` (the smallest gap
    between the robot's disc and a wall or obstacle over the run), and for a pipeline the
    share of steps the SFM drove (``fallback_fraction``), the share it drove because of the
    reach test (``reach_fraction``) and whether a plan was routed on the static map.
    """
    sc = episode.scenario
    row = metrics_of_episode(episode).as_dict()
    row["success"] = bool(episode.success)
    row["collision"] = bool(episode.collision)
    for kind in COLLISION_KINDS:
        row[f"{kind}_collision"] = episode.collision_with == kind
    clr = static_clearance(episode.robot, sc.obstacles, sc.walls, episode.robot_radius)[0]
    row["static_clearance"] = float(clr.min())
    if log is not None:
        row["fallback_fraction"] = log.fallback_fraction
        near = np.asarray(log.near_static, bool)
        row["reach_fraction"] = float(near.mean()) if near.size else 0.0
        row["routed"] = bool(any(log.routed))
    row["episode"] = episode
    return row


def run_job(job: Mapping) -> list[dict]:
    """One job of :func:`run_grid`: ``{"method", "seed", "suite", "profile", "n_tasks"}``."""
    modules = (pipeline_modules(job["profile"], job["seed"]) if job["method"] in LEARNED
               else None)
    suite = scenarios.book_suite(SUITES[job["suite"]])[:job["n_tasks"]]
    env = SocialNavEnv()
    rows = []
    for scenario in suite:
        controller = make_controller(job["method"], env, modules)
        episode = rollout(env, controller, scenario)
        rows.append(episode_row(episode, getattr(controller, "log", None)))
    return rows


def run_grid(profile: str, seeds: Sequence[int], n_tasks: int, *, methods=METHODS,
             suites=tuple(SUITES), processes: int = 1) -> dict:
    """Every method on every suite: ``{method: {suite: [rows of seed 0, rows of seed 1...]}}``.

    The deterministic controllers (SFM, A* + EB) run once and have one list; the pipelines one
    per training seed.  Serial by default (``processes=1``).
    """
    jobs = []
    for method in methods:
        check_choice("method", method, METHODS)
        for seed in (seeds if method in LEARNED else seeds[:1]):
            for suite in suites:
                jobs.append({"method": method, "seed": int(seed), "suite": suite,
                             "profile": profile, "n_tasks": int(n_tasks)})
    results = run_jobs(run_job, jobs, processes=processes, desc="static geometry",
                       progress=False)
    out: dict = {m: {s: [] for s in suites} for m in methods}
    for job, rows in zip(jobs, results, strict=True):
        out[job["method"]][job["suite"]].append(rows)
    return out


def _flat(runs: Sequence[Sequence[Mapping]]) -> list[Mapping]:
    return [r for rows in runs for r in rows]


def summarise(runs: Sequence[Sequence[Mapping]]) -> dict:
    """Rates and means over every episode of ``runs`` (one list of rows per seed).

    ``n`` episodes; ``success``, ``<kind>_collision`` and ``collision`` as rates;
    ``closest_distance`` (to a person; episodes with nobody in sight left out),
    ``static_clearance``, ``pzic``, ``personal_duration`` as means, with ``<key>_std``; and
    ``fallback_fraction`` / ``reach_fraction`` for the pipelines.
    """
    rows = _flat(runs)
    if not rows:
        raise ValueError("runs holds no episode")
    out: dict = {"n": len(rows)}
    keys = ["success", "collision", *(f"{k}_collision" for k in COLLISION_KINDS),
            "closest_distance", "static_clearance", "pzic", "personal_duration"]
    keys += [k for k in ("fallback_fraction", "reach_fraction") if k in rows[0]]
    for key in keys:
        v = np.array([float(r[key]) for r in rows])
        v = v[np.isfinite(v)]
        out[key] = float(v.mean()) if v.size else float("nan")
        out[f"{key}_std"] = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return out


def paired_tests(runs_a: Sequence[Sequence[Mapping]], runs_b: Sequence[Sequence[Mapping]]
                 ) -> dict:
    """Paired tests of method ``a`` against ``b`` on the same tasks.

    ``runs_a`` / ``runs_b`` hold one list of rows per training seed (one list for a
    deterministic method, which is then paired with every seed of the other).  Returns the
    exact McNemar tests (:func:`lfdbook.evaluation.stats.mcnemar_exact`) on "the run ended in a
    collision" and on "the run succeeded", pairing (task, seed), and Wilcoxon signed-rank tests
    (:func:`~lfdbook.evaluation.stats.paired_wilcoxon`) on the per-task closest distance to a
    person and the smallest static clearance, each first averaged over the seeds (the tasks are
    the independent units, as in 03e).
    """
    n_seeds = max(len(runs_a), len(runs_b))
    a = list(runs_a) * (n_seeds // len(runs_a))
    b = list(runs_b) * (n_seeds // len(runs_b))
    if len(a) != n_seeds or len(b) != n_seeds or any(
            len(x) != len(y) for x, y in zip(a, b, strict=True)):
        raise ValueError("runs_a and runs_b must hold the same tasks (and 1 or the same number "
                         "of seeds)")
    fa, fb = _flat(a), _flat(b)
    out = {key: mcnemar_exact([r[key] for r in fa], [r[key] for r in fb])
           for key in ("collision", "success")}
    for key in ("closest_distance", "static_clearance"):
        va = np.mean([[float(r[key]) for r in rows] for rows in runs_a], axis=0)
        vb = np.mean([[float(r[key]) for r in rows] for rows in runs_b], axis=0)
        ok = np.isfinite(va) & np.isfinite(vb)
        out[key] = paired_wilcoxon(va[ok], vb[ok]) if ok.any() else None
    return out
