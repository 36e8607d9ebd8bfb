"""The navigation pipeline (thesis Section 3.2) with stand-in modules: via points, hand-over,
re-planning, the experiment helpers, and bad input."""

from types import SimpleNamespace

import numpy as np
import pytest

from lfdbook.chapters import pipeline as px
from lfdbook.nav.arbiter import Hysteresis, count_switches, default_hysteresis
from lfdbook.nav.pipeline import NavigationPipeline, via_points
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import Scenario, SocialNavEnv, rollout


class StraightPlanner:
    """A straight line start -> goal (what a planner that ignores people would give)."""

    def __init__(self):
        self.calls = 0

    def plan(self, start, goal, ped_pos):
        self.calls += 1
        t = np.linspace(0.0, 1.0, 30)[:, None]
        return SimpleNamespace(mean=start + (goal - start) * t, std=None)


class GoStraight:
    """A local controller that drives at 0.8 m/s straight at its via point."""

    def __init__(self):
        self.goal = None
        self.resets = 0

    def reset(self):
        self.resets += 1

    def set_goal(self, xy):
        self.goal = np.asarray(xy, float)

    def features(self, obs):
        return np.r_[self.goal - obs[:2], obs[8:10], obs[12]].astype(float)

    def velocity(self, row):
        v = row[:2]
        n = float(np.hypot(*v))
        return v / max(n, 1e-9) * min(0.8, n)


class NearPed:
    """Flags a state when a pedestrian is seen within 1.2 m (a hand-made detector)."""

    threshold = 0.5

    def score(self, row):
        return 1.0 if row[4] > 0 and np.hypot(row[2], row[3]) < 1.2 else 0.0


def plain():
    """A plain threshold at NearPed's 0.5: the fallback drives exactly while a person is near."""
    return Hysteresis(0.5, 0.5, 1)


def corridor(peds=()):
    peds = np.asarray(peds, float).reshape(-1, 2)
    n = peds.shape[0]
    return Scenario(start=np.array([0.0, -4.0]), goal=np.array([0.0, 4.0]), ped_pos=peds,
                    ped_goals=peds, ped_static=np.ones(n, bool), ped_speed=np.zeros(n))


def test_via_points_hand_case():
    vias = via_points(np.array([[0.0, 0.0], [0.0, 5.0]]), 1.5)
    np.testing.assert_allclose(vias, [[0, 1.5], [0, 3.0], [0, 5.0]])
    # the last mark (4.5) is within half a spacing of the goal and dropped; goal override
    vias = via_points(np.array([[0.0, 0.0], [4.6, 0.0]]), 1.5, goal=[5.0, 0.0])
    np.testing.assert_allclose(vias, [[1.5, 0], [3.0, 0], [5.0, 0]])
    # an L-shaped path is measured along its arc
    vias = via_points(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]), 0.6)
    np.testing.assert_allclose(vias, [[0.6, 0], [1.0, 0.2], [1.0, 1.0]], atol=1e-12)


@pytest.mark.parametrize("path,match", [
    (np.zeros((1, 2)), "path"), (np.zeros((5, 3)), "path"),
    (np.array([[0.0, 0.0], [np.nan, 1.0]]), "NaN"),
])
def test_via_points_bad_paths(path, match):
    with pytest.raises(ValueError, match=match):
        via_points(path, 1.0)


def test_via_points_bad_spacing():
    with pytest.raises(ValueError, match="spacing"):
        via_points(np.zeros((3, 2)) + np.arange(3)[:, None], 0.0)


def test_pipeline_reaches_goal_through_via_points_without_people():
    env = SocialNavEnv(max_steps=200)
    planner, local = StraightPlanner(), GoStraight()
    pipe = NavigationPipeline(planner, local)
    ep = rollout(env, pipe, corridor())
    assert ep.success
    assert planner.calls == 1 and pipe.log.replans == 0
    assert pipe.log.via[0] == 0 and pipe.log.via[-1] == len(pipe.log.vias[0]) - 1
    assert np.all(np.diff(pipe.log.via) >= 0)  # via points only advance
    assert pipe.log.fallback_steps == 0 and np.all(np.isnan(pipe.log.score))


def test_detector_hands_control_to_fallback_and_back():
    env = SocialNavEnv(max_steps=300)
    ped = [0.1, 0.0]
    # without failure prediction the straight local controller walks into the person
    bare = rollout(env, NavigationPipeline(StraightPlanner(), GoStraight()), corridor([ped]))
    assert bare.collision
    pipe = NavigationPipeline(StraightPlanner(), GoStraight(), detector=NearPed(),
                              fallback=SFMController.for_env(env), hysteresis=plain())
    ep = rollout(env, pipe, corridor([ped]))
    assert not ep.collision and ep.success
    modes = pipe.log.mode
    assert modes[0] == "local" and modes[-1] == "local" and "fallback" in modes
    assert pipe.log.extrapolated and pipe.log.switches >= 2
    # the plain threshold: the fallback drove exactly on the flagged steps
    assert [m == "fallback" for m in modes] == [s > 0.5 for s in pipe.log.score]
    # one count of hand-overs, the arbiter's
    assert pipe.log.switches == pipe.arbiter.switches == count_switches(
        [m == "fallback" for m in modes])
    # monitor-only: the same states are flagged, but the local controller keeps driving
    mon = NavigationPipeline(StraightPlanner(), GoStraight(), detector=NearPed(),
                             monitor_only=True, hysteresis=plain())
    ep = rollout(env, mon, corridor([ped]))
    assert ep.collision and mon.log.extrapolated and mon.log.fallback_steps == 0
    assert mon.log.switches == 0 and mon.arbiter.switches == 0


def test_default_hysteresis_is_the_arbiters():
    env = SocialNavEnv(max_steps=300)
    pipe = NavigationPipeline(StraightPlanner(), GoStraight(), detector=NearPed(),
                              fallback=SFMController.for_env(env))
    h, want = pipe.arbiter.hysteresis, default_hysteresis(NearPed.threshold)
    assert (h.on, h.off, h.hold_steps) == (want.on, want.off, want.hold_steps) == (0.5, 0.25, 10)
    ep = rollout(env, pipe, corridor([[0.1, 0.0]]))
    fallback = np.array([m == "fallback" for m in pipe.log.mode])
    flagged = np.array(pipe.log.score) > 0.5
    # the hold keeps the fallback driving for 9 calm steps after a flagged one: released at
    # the 10th
    assert not ep.collision and np.all(fallback[flagged])
    last = int(np.flatnonzero(flagged)[-1])
    assert fallback[last:last + 10].tolist() == [True] * 10 and not fallback[last + 10]


class Flicker:
    """A hysteresis stand-in that counts its calls and always says 'fallback'."""

    def __init__(self):
        self.n = 0

    def update(self, score):
        self.n += 1
        return True

    def reset(self):
        self.n = 0


def test_hysteresis_object_decides_not_the_threshold():
    env = SocialNavEnv(max_steps=30)
    h = Flicker()
    pipe = NavigationPipeline(StraightPlanner(), GoStraight(), detector=NearPed(),
                              fallback=SFMController.for_env(env), hysteresis=h)
    rollout(env, pipe, corridor(), max_steps=10)
    assert h.n == 10 and pipe.log.fallback_steps == 10


class Stuck:
    """A local controller that never moves: the pipeline must re-plan, within its limits."""

    def reset(self):
        pass

    def set_goal(self, xy):
        pass

    def features(self, obs):
        return np.zeros(5)

    def velocity(self, row):
        return np.zeros(2)


def test_replans_when_stalled_with_cooldown_and_cap():
    env = SocialNavEnv(max_steps=200)
    planner = StraightPlanner()
    pipe = NavigationPipeline(planner, Stuck(), stall_time=1.0, replan_cooldown=2.0,
                              max_replans=3)
    rollout(env, pipe, corridor(), max_steps=200)
    assert pipe.log.replans == 3 == planner.calls - 1
    gaps = np.diff(pipe.log.plan_steps)
    assert np.all(gaps >= 20)  # the 2 s cooldown at 10 Hz
    pipe.reset()
    assert pipe.log.replans == 0 and pipe.log.mode == []


def test_bad_components_are_named():
    with pytest.raises(TypeError, match="planner"):
        NavigationPipeline(object(), GoStraight())
    with pytest.raises(TypeError, match="local"):
        NavigationPipeline(StraightPlanner(), object())
    with pytest.raises(TypeError, match="detector"):
        NavigationPipeline(StraightPlanner(), GoStraight(), detector=object())
    with pytest.raises(ValueError, match="fallback"):
        NavigationPipeline(StraightPlanner(), GoStraight(), detector=NearPed())
    with pytest.raises(ValueError, match="via_spacing"):
        NavigationPipeline(StraightPlanner(), GoStraight(), via_spacing=-1.0)
    with pytest.raises(ValueError, match="max_replans"):
        NavigationPipeline(StraightPlanner(), GoStraight(), max_replans=-1)


def _row(d, izic, pzic, di, dp, collision=False):
    return {"closest_distance": d, "izic": izic, "pzic": pzic, "intimate_duration": di,
            "personal_duration": dp, "success": not collision, "collision": collision}


def test_compare_methods_and_summary_hand_case():
    a = [_row(1.0, 0, 0, 0.0, 0.0), _row(1.2, 0, 1, 0.0, 0.5), _row(1.4, 0, 0, 0.0, 0.0)]
    b = [_row(0.3, 1, 1, 0.4, 1.0), _row(0.5, 1, 1, 0.2, 0.8), _row(0.4, 0, 1, 0.0, 0.9)]
    s = px.summarise(a)
    assert s["closest_distance"] == pytest.approx((1.2, 0.2, 3))
    assert s["success"][0] == 1.0
    tests = px.compare_methods(a, b)
    w = tests["welch"]["closest_distance"]
    assert w.mean_a == pytest.approx(1.2) and w.mean_b == pytest.approx(0.4)
    assert w.pvalue < 0.01
    z = tests["z"]["pzic"]
    assert z.p_a == pytest.approx(1 / 3) and z.p_b == pytest.approx(1.0)
    with pytest.raises(ValueError, match="at least 2"):
        px.compare_methods(a[:1], b)


def test_run_suite_records_pipeline_facts():
    env_kwargs = {"max_steps": 150}
    suite = [corridor([[0.1, 0.0]]), corridor()]

    def make(env):
        return NavigationPipeline(StraightPlanner(), GoStraight(), detector=NearPed(),
                                  fallback=SFMController.for_env(env), hysteresis=plain())

    rows = px.run_suite(make, suite, env_kwargs=env_kwargs)
    assert [r["extrapolated"] for r in rows] == [True, False]
    assert rows[1]["fallback_fraction"] == 0.0 and rows[1]["success"]
    assert np.isinf(rows[1]["closest_distance"])
    fig = px.figure_3_15({"RND-like": make}, suite, env_kwargs=env_kwargs)
    assert fig["RND-like"]["summary"]["collisions"] == 0
    assert fig["RND-like"]["summary"]["extrapolated"] == 1
    with pytest.raises(ValueError, match="empty"):
        px.run_suite(make, [])


def test_final_flagged_run_counts_only_the_run_that_reaches_the_end():
    assert px.final_flagged_run([True] + [False] * 99) == 0  # an early false alarm is no warning
    assert px.final_flagged_run([False] * 90 + [True] * 10) == 10
    assert px.final_flagged_run([True] * 5 + [False] + [True] * 3) == 3
    assert px.final_flagged_run([True] * 4) == 4
    assert px.final_flagged_run([]) == 0
    with pytest.raises(ValueError, match="flagged"):
        px.final_flagged_run(np.zeros((2, 2)))


def test_paired_by_task_averages_seeds_before_pairing():
    base = [_row(0.5, 0, 1, 0.0, 1.0), _row(0.6, 0, 1, 0.0, 1.2), _row(0.4, 0, 2, 0.0, 1.4),
            _row(0.7, 0, 1, 0.0, 0.9)]
    seed0 = [_row(0.9, 0, 0, 0.0, 0.1), _row(1.1, 0, 0, 0.0, 0.0), _row(0.8, 0, 1, 0.0, 0.3),
             _row(1.0, 0, 0, 0.0, 0.2)]
    seed1 = [_row(1.1, 0, 0, 0.0, 0.3), _row(0.9, 0, 0, 0.0, 0.2), _row(1.0, 0, 1, 0.0, 0.1),
             _row(1.2, 0, 0, 0.0, 0.0)]
    res = px.paired_by_task([seed0, seed1], base)
    cd = res["closest_distance"]
    assert cd["n"] == 4
    assert cd["mean_a"] == pytest.approx(1.0) and cd["mean_b"] == pytest.approx(0.55)
    from scipy import stats
    a = np.array([1.0, 1.0, 0.9, 1.1])
    assert cd["t_pvalue"] == pytest.approx(stats.ttest_rel(a, [0.5, 0.6, 0.4, 0.7]).pvalue)
    assert np.isnan(res["izic"]["t_pvalue"])  # every difference is zero
    with pytest.raises(ValueError, match="one row per task"):
        px.paired_by_task([seed0[:3]], base)


class NaNDetector:
    threshold = 1.0

    def score(self, row):
        return float("nan")


def test_nan_scores_hand_over_and_uncalibrated_detectors_are_refused():
    env = SocialNavEnv(max_steps=5)
    for hysteresis in (None, Hysteresis(1.0, 1.0, 1)):  # the default and a plain threshold
        pipe = NavigationPipeline(StraightPlanner(), GoStraight(), detector=NaNDetector(),
                                  fallback=SFMController.for_env(env), hysteresis=hysteresis)
        rollout(env, pipe, corridor(), max_steps=5)
        assert pipe.log.fallback_steps == 5
        # the fallback drives from the first step: one hand-over, at step 0
        assert pipe.log.switches == 1 and pipe.arbiter.switch_steps == [0]

    class Uncalibrated(NearPed):
        threshold = float("inf")

    with pytest.raises(ValueError, match="calibrate"):
        NavigationPipeline(StraightPlanner(), GoStraight(), detector=Uncalibrated(),
                           fallback=SFMController.for_env(env))


def test_local_speed_cap_is_respected():
    class Fast(GoStraight):
        max_speed = 0.3

        def velocity(self, row):
            return np.array([0.0, 5.0])

    env = SocialNavEnv(max_steps=5)
    pipe = NavigationPipeline(StraightPlanner(), Fast())
    obs, info = env.reset(options={"scenario": corridor()})
    assert np.hypot(*pipe(obs, info)) == pytest.approx(0.3)


def test_figure_3_13_runs_the_baseline_once_and_pairs_the_tasks():
    calls = []

    class StraightController:
        def __call__(self, obs, info):
            v = info["goal"] - info["robot_pos"]
            return 0.8 * v / max(np.hypot(*v), 1e-9)

    def make(env):
        return NavigationPipeline(StraightPlanner(), GoStraight())

    suite = [corridor([[1.5, 0.0]]), corridor([[-1.0, 1.0]])]
    fig = px.figure_3_13([make, make], lambda env: (calls.append(1), StraightController())[1],
                         suite, env_kwargs={"max_steps": 150})
    assert len(calls) == 2  # one baseline run per task, not per seed
    assert len(fig["rows"]["pipeline"]) == 2 and fig["paired"]["closest_distance"]["n"] == 2
    with pytest.raises(TypeError, match="sequence"):
        px.figure_3_13(make, make, suite)


def test_pipeline_factory_checks_its_arguments():
    with pytest.raises(TypeError, match="monitor_only"):
        px.pipeline_factory(object(), object(), monitor_only="yes")
    with pytest.raises(TypeError, match="detector"):
        px.pipeline_factory(object(), object(), detector=object())
    assert callable(px.pipeline_factory(object(), object()))
