"""The complete system's experiments: Figure 3.13 and Figure 3.15 of thesis Section 3.3.

* :func:`run_suite` drives one controller through a suite of scenarios and records, per task,
  the episode, its metrics (:func:`lfdbook.nav.metrics.metrics_of_episode`) and, for a
  :class:`~lfdbook.nav.pipeline.NavigationPipeline`, what the pipeline did (fallback share,
  switches, re-plans, whether the detector flagged a state).
* :func:`compare_methods` turns two such runs into the tests of Figures 3.9/3.13: Welch's t-test
  on the per-episode values and a two-proportion z-test on "the episode had at least one
  intrusion" (the thesis: "t-test and z-test with a confidence level of 0.95").
* :func:`figure_3_13` (the pipeline against A* + Elastic Bands among walking pedestrians) and
  :func:`figure_3_15` (the pipeline without failure prediction, with the GAN and with RND, on
  the cluttered tests) return tidy results used by notebook ``03e``, its tests and the report.

Each episode stops at a collision (the world terminates it), as the thesis' tests did; so a
method that collides early has less time to intrude on anyone, which the thesis points out
for Figure 3.15 and which the notebook shows too.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from lfdbook.evaluation.stats import two_proportion_z_test, welch_t_test
from lfdbook.nav.metrics import THESIS_ZONES, metrics_of_episode
from lfdbook.nav.world import SocialNavEnv, rollout
from lfdbook.validation import check_bool

__all__ = ["COMPARED", "compare_methods", "final_flagged_run", "figure_3_13", "figure_3_15",
           "paired_by_task", "pipeline_factory", "run_suite", "summarise", "values"]

#: The per-episode metrics of Figures 3.13 and 3.15 (closest distance, zone counts, durations).
COMPARED = ("closest_distance", "izic", "pzic", "intimate_duration", "personal_duration")


def pipeline_factory(planner, local_model, *, detector=None,
                     monitor_only: bool = False) -> Callable[[SocialNavEnv], object]:
    """A factory ``env -> NavigationPipeline`` (a fresh pipeline per task), as notebook 03e
    builds one: ``planner`` plans the via points, a
    :class:`~lfdbook.nav.local_controller.LocalCNPController` of the trained ``local_model``
    drives to them and, with a ``detector``, the SFM takes over
    while the score stays above its threshold (back below half of it for 10 steps, notebook 3d's
    hysteresis; ``monitor_only`` records the hand-overs without making them).
    """
    from lfdbook.nav.arbiter import Hysteresis
    from lfdbook.nav.local_controller import LocalCNPController
    from lfdbook.nav.pipeline import NavigationPipeline
    from lfdbook.nav.sfm import SFMController

    check_bool("monitor_only", monitor_only)
    if detector is not None and not hasattr(detector, "threshold"):
        raise TypeError(f"detector must be a calibrated detector (with a threshold) or None, "
                        f"got {type(detector).__name__}")

    def make(env: SocialNavEnv):
        hysteresis = (None if detector is None
                      else Hysteresis(detector.threshold, 0.5 * detector.threshold, 10))
        return NavigationPipeline(planner, LocalCNPController.for_env(env, local_model),
                                  detector=detector, fallback=SFMController.for_env(env),
                                  hysteresis=hysteresis, monitor_only=monitor_only, dt=env.dt)

    return make


def run_suite(make_controller: Callable[[SocialNavEnv], object], suite: Sequence, *,
              env_kwargs: Mapping | None = None, zones=THESIS_ZONES,
              max_steps: int | None = None) -> list[dict]:
    """Run a fresh controller from ``make_controller(env)`` on every scenario of ``suite``.

    Returns one dict per scenario: the metrics of :class:`~lfdbook.nav.metrics.EpisodeMetrics`,
    ``collision`` (bool), ``steps``, the ``episode`` itself and, when the controller has a
    pipeline ``log``: ``fallback_fraction``, ``switches``, ``replans``, ``extrapolated`` and
    ``warning_time`` (:func:`final_flagged_run` in seconds: how long the detector had been
    flagging without a break when the episode ended, e.g. in a collision).
    """
    if not callable(make_controller):
        raise TypeError("make_controller must be a callable env -> controller")
    if len(suite) == 0:
        raise ValueError("suite is empty")
    env = SocialNavEnv(**dict(env_kwargs or {}))
    rows = []
    for scenario in suite:
        controller = make_controller(env)
        episode = rollout(env, controller, scenario, max_steps=max_steps)
        row = metrics_of_episode(episode, zones=zones).as_dict()
        row.update(collision=bool(episode.collision), steps=int(episode.num_steps),
                   episode=episode)
        log = getattr(controller, "log", None)
        if log is not None and hasattr(log, "fallback_fraction"):
            row.update(fallback_fraction=log.fallback_fraction, switches=log.switches,
                       replans=log.replans, extrapolated=log.extrapolated,
                       warning_time=final_flagged_run(log.flagged) * episode.dt, log=log)
        rows.append(row)
    return rows


def final_flagged_run(flagged) -> int:
    """Steps in the unbroken run of flagged states that reaches the end of ``flagged``.

    0 when the last step is not flagged: a false alarm long before a collision is not a
    warning of it.
    """
    f = np.asarray(flagged, dtype=bool)
    if f.ndim != 1:
        raise ValueError(f"flagged must be 1-D, got shape {f.shape}")
    if not f.size or not f[-1]:
        return 0
    calm = np.flatnonzero(~f)
    return int(f.size - (calm[-1] + 1 if calm.size else 0))


def values(rows: Sequence[Mapping], key: str) -> np.ndarray:
    """One metric of every episode of a run, as a float array."""
    return np.array([float(r[key]) for r in rows], dtype=np.float64)


def summarise(rows: Sequence[Mapping], keys=COMPARED + ("success", "collision")) -> dict:
    """``{key: (mean, std, n)}`` over episodes (non-finite values left out, e.g. no pedestrian)."""
    out = {}
    for key in keys:
        v = values(rows, key)
        v = v[np.isfinite(v)]
        out[key] = (float(v.mean()) if v.size else float("nan"),
                    float(v.std(ddof=1)) if v.size > 1 else float("nan"), int(v.size))
    return out


def compare_methods(rows_a: Sequence[Mapping], rows_b: Sequence[Mapping],
                    keys=COMPARED) -> dict:
    """Welch's t-test per metric and a z-test on "at least one intrusion" per zone.

    Returns ``{"welch": {key: WelchTTest}, "z": {"izic": ..., "pzic": ...}}``, ``a`` first (its
    mean is ``mean_a``).
    """
    if len(rows_a) < 2 or len(rows_b) < 2:
        raise ValueError("compare_methods needs at least 2 episodes per method")
    welch = {}
    for key in keys:
        a, b = values(rows_a, key), values(rows_b, key)
        a, b = a[np.isfinite(a)], b[np.isfinite(b)]
        welch[key] = welch_t_test(a, b)
    z = {}
    for key in ("izic", "pzic"):
        a, b = values(rows_a, key) > 0, values(rows_b, key) > 0
        z[key] = two_proportion_z_test(int(a.sum()), a.size, int(b.sum()), b.size)
    return {"welch": welch, "z": z}


def paired_by_task(rows_by_seed: Sequence[Sequence[Mapping]], baseline: Sequence[Mapping],
                   keys=COMPARED) -> dict:
    """Paired tests of a method run with several seeds against a baseline on the same tasks.

    Each task's value is first averaged over the seeds (``rows_by_seed[s][i]`` is task ``i``
    with seed ``s``), so the tasks, not the runs, are the independent units; then a paired
    t-test and a Wilcoxon signed-rank test on the per-task differences (tasks where either side
    is not finite, e.g. nobody in sight, are left out).  Returns ``{key: {"mean_a", "mean_b",
    "n", "t_pvalue", "wilcoxon_pvalue"}}``; the p-values are two-sided and ``nan`` when every
    difference is zero.
    """
    from scipy import stats

    if not rows_by_seed or any(len(r) != len(baseline) for r in rows_by_seed):
        raise ValueError("rows_by_seed must hold, per seed, one row per task of the baseline")
    out = {}
    for key in keys:
        a = np.mean([values(rows, key) for rows in rows_by_seed], axis=0)
        b = values(baseline, key)
        keep = np.isfinite(a) & np.isfinite(b)
        a, b = a[keep], b[keep]
        d = a - b
        if d.size < 2 or np.all(d == 0):
            t_p = w_p = float("nan")
        else:
            t_p = float(stats.ttest_rel(a, b).pvalue)
            w_p = float(stats.wilcoxon(a, b).pvalue)
        out[key] = {"mean_a": float(a.mean()) if a.size else float("nan"),
                    "mean_b": float(b.mean()) if b.size else float("nan"), "n": int(d.size),
                    "t_pvalue": t_p, "wilcoxon_pvalue": w_p}
    return out


def figure_3_13(make_pipelines: Sequence[Callable], make_baseline: Callable, suite: Sequence,
                *, env_kwargs: Mapping | None = None) -> dict:
    """The complete system against A* + Elastic Bands on the same tasks (thesis Fig. 3.13).

    ``make_pipelines``: one pipeline factory per training seed; the baseline is deterministic
    and runs once.  Returns ``{"rows": {"pipeline": [rows of seed 0, rows of seed 1, ...],
    "A*+EB": rows}, "paired": paired_by_task(...), "tests": compare_methods(first seed,
    baseline)}`` (the thesis' unpaired tests, on the first seed's runs).
    """
    if callable(make_pipelines) or not make_pipelines:
        raise TypeError("make_pipelines must be a non-empty sequence of factories (one per seed)")
    per_seed = [run_suite(make, suite, env_kwargs=env_kwargs) for make in make_pipelines]
    baseline = run_suite(make_baseline, suite, env_kwargs=env_kwargs)
    return {"rows": {"pipeline": per_seed, "A*+EB": baseline},
            "paired": paired_by_task(per_seed, baseline),
            "tests": compare_methods(per_seed[0], baseline)}


def figure_3_15(make_by_variant: Mapping[str, Callable], suite: Sequence, *,
                env_kwargs: Mapping | None = None, warn_time: float = 1.0) -> dict:
    """The pipeline with and without failure prediction on the cluttered tests (Fig. 3.15).

    ``make_by_variant`` maps a name (e.g. ``"no FP"``, ``"GAN"``, ``"RND"``) to a controller
    factory.  Returns, per variant, the rows and a summary with ``collisions`` (episodes that
    ended in a collision), ``extrapolated`` (episodes in which the detector flagged a state,
    also for a monitor-only pipeline), ``warned_collisions`` (collisions that the detector
    flagged at least ``warn_time`` seconds before they happened: time enough to hand over), the
    intrusion counts and durations, and the success rate.
    """
    if not make_by_variant:
        raise ValueError("make_by_variant is empty")
    out = {}
    for name, make in make_by_variant.items():
        rows = run_suite(make, suite, env_kwargs=env_kwargs)
        summary = summarise(rows)
        summary["collisions"] = int(sum(r["collision"] for r in rows))
        summary["extrapolated"] = int(sum(bool(r.get("extrapolated", False)) for r in rows))
        summary["extrapolated_and_collided"] = int(sum(
            bool(r.get("extrapolated", False)) and r["collision"] for r in rows))
        summary["warned_collisions"] = int(sum(
            r["collision"] and r.get("warning_time", 0.0) >= warn_time for r in rows))
        out[name] = {"rows": rows, "summary": summary}
    return out
