"""Data-Driven Global Controller (thesis Section 3.2.1): planner API, frames, metrics, checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from lfdbook.models.cnp import CNMP, FFNN
from lfdbook.nav import frames, metrics
from lfdbook.nav import global_controller as gc
from lfdbook.nav.demonstrations import from_global_frame, global_context, to_global_frame
from lfdbook.nav.world import Scenario


@pytest.fixture(scope="module")
def tiny():
    """A CNP and an FFNN trained briefly on 40 demonstrations (a few seconds)."""
    demos = gc.global_training_set(40)
    cnp = gc.train_cnp(demos, n_iters=400, seed=0, lr=1e-3)
    ffnn = gc.train_ffnn(demos, n_iters=200, seed=0, optimizer="adam", lr=1e-3)
    return demos, gc.GlobalPlanner(cnp, "cnp"), gc.GlobalPlanner(ffnn, "ffnn")


def _task():
    # a rotated task (heading about 120 degrees) with three standing pedestrians
    start, goal = np.array([2.0, -3.0]), np.array([-2.0, 4.0])
    peds = np.array([[0.1, 0.6], [1.5, -1.2], [-1.2, 2.2]])
    return start, goal, peds


def test_plan_shapes_and_world_frame(tiny):
    _, cnp, ffnn = tiny
    start, goal, peds = _task()
    plan = cnp.plan(start, goal, peds)
    assert isinstance(plan, gc.GlobalPlan)
    assert plan.mean.shape == (cnp.n_steps, 2) and plan.std.shape == (cnp.n_steps, 2)
    assert np.all(plan.std > 0)
    np.testing.assert_allclose(plan.t, np.linspace(0, 1, cnp.n_steps))
    # world frame: the plan leaves from the start and heads for the goal of this rotated 8.1 m
    # task (measured after 400 iterations on 40 demonstrations: the CNP starts 0.12 m from the
    # start and ends 1.14 m from the goal, 88 % of the way along the task's direction; the FFNN,
    # 200 iterations, starts 0.61 m off and ends 81 % of the way)
    length = np.linalg.norm(goal - start)
    heading = (goal - start) / length
    assert np.linalg.norm(plan.mean[0] - start) < 0.5
    assert np.linalg.norm(plan.mean[-1] - goal) < 0.2 * length
    assert (plan.mean[-1] - start) @ heading > 0.75 * length
    fplan = ffnn.plan(start, goal, peds)
    assert fplan.std is None and fplan.mean.shape == (ffnn.n_steps, 2)
    assert np.linalg.norm(fplan.mean[0] - start) < 0.2 * length
    assert (fplan.mean[-1] - start) @ heading > 0.5 * length
    assert cnp.kind == "cnp" and ffnn.kind == "ffnn"


def test_no_pedestrians_and_many_pedestrians(tiny):
    _, cnp, _ = tiny
    start, goal, peds = _task()
    empty = cnp.plan(start, goal, np.zeros((0, 2)))
    assert np.isfinite(empty.mean).all()
    # beyond k_peds pedestrians the context keeps the ones global_context keeps
    far = np.array([[10.0, 10.0], [12.0, 12.0], [40.0, 40.0]])  # 13, 16, 56 m off the task
    many = np.concatenate([peds, far])
    assert many.shape[0] > gc.K_PEDS
    a = cnp.plan(start, goal, many).mean
    kept = global_context(start, goal, many, k_peds=gc.K_PEDS, frame=gc.FRAME)
    ref = global_context(start, goal, np.concatenate([peds, far[:2]]), k_peds=gc.K_PEDS,
                         frame=gc.FRAME)
    np.testing.assert_array_equal(kept, ref)
    np.testing.assert_allclose(a, cnp.plan(start, goal, np.concatenate([peds, far[:2]])).mean)


def test_batch_equals_single(tiny):
    _, cnp, ffnn = tiny
    rng = np.random.default_rng(3)
    starts = rng.uniform(-5, 5, (4, 2))
    goals = starts + rng.uniform(4, 8, (4, 2)) * rng.choice([-1, 1], (4, 2))
    peds = [rng.uniform(-5, 5, (k, 2)) for k in (0, 1, 3, 7)]
    for planner in (cnp, ffnn):
        means, stds = planner.plan_batch(starts, goals, peds)
        assert means.shape == (4, planner.n_steps, 2)
        for i in range(4):
            one = planner.plan(starts[i], goals[i], peds[i])
            np.testing.assert_allclose(means[i], one.mean, atol=1e-5)
            if stds is not None:
                np.testing.assert_allclose(stds[i], one.std, atol=1e-6)


def test_frame_conversion_matches_demonstrations(tiny):
    _, cnp, _ = tiny
    start, goal, _ = _task()
    pts = np.random.default_rng(0).normal(size=(1, 6, 2))
    rot = frames.rotation(start[None], goal[None])
    back = cnp.from_frame(pts, start[None], rot)[0]
    np.testing.assert_allclose(back, from_global_frame(pts[0], start, goal, "egocentric"))
    np.testing.assert_allclose(cnp.to_frame(back[None], start[None], rot)[0], pts[0],
                               atol=1e-12)
    np.testing.assert_allclose(to_global_frame(back, start, goal, "egocentric"), pts[0],
                               atol=1e-12)


def test_world_std_is_rotated_marginal(tiny):
    # an egocentric std of (a, b) on a task heading along +y becomes (b, a) in the world
    _, cnp, _ = tiny
    start, goal = np.zeros(2), np.array([0.0, 7.0])
    plan = cnp.plan(start, goal, [[0.3, 3.0]])
    ego = cnp.model.predict(np.array([0.0, 1.0]), np.array([[0.0, 0.0], [7.0, 0.0]]),
                            cnp.t, context=global_context(start, goal, [[0.3, 3.0]],
                                                          frame="egocentric"))
    np.testing.assert_allclose(plan.std, ego.std[:, ::-1], rtol=1e-5)


def test_bad_inputs(tiny):
    _, cnp, ffnn = tiny
    start, goal, peds = _task()
    with pytest.raises(ValueError, match="kind"):
        gc.trained_global_planner("gp", "quick")
    with pytest.raises(ValueError, match="profile"):
        gc.trained_global_planner("cnp", "huge")
    with pytest.raises(ValueError, match="kind"):
        gc.GlobalPlanner(cnp.model, "rnn")
    with pytest.raises(TypeError, match="model"):
        gc.GlobalPlanner(ffnn.model, "cnp")
    with pytest.raises(ValueError, match="start"):
        cnp.plan([0.0, 1.0, 2.0], goal, peds)
    with pytest.raises(ValueError, match="ped_pos"):
        cnp.plan(start, goal, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="goals"):
        cnp.plan_batch(np.zeros((2, 2)), np.ones((3, 2)), [peds, peds])
    with pytest.raises(TypeError, match="ped_pos"):
        cnp.plan_batch(np.zeros((1, 2)), np.ones((1, 2)), np.zeros((1, 2, 2)))
    with pytest.raises(ValueError, match="ped_pos"):
        cnp.plan_batch(np.zeros((2, 2)), np.ones((2, 2)), [peds])
    with pytest.raises(ValueError, match="coincide"):
        cnp.plan(start, start, peds)
    with pytest.raises(ValueError, match="frame"):
        gc.global_training_set(10, frame="world")
    with pytest.raises(ValueError, match="optimizer"):
        gc.train_ffnn(tiny[0], n_iters=1, optimizer="lbfgs")
    with pytest.raises(TypeError, match="demos"):
        gc.train_cnp(np.zeros((3, 10, 2)), n_iters=1)
    with pytest.raises(ValueError, match="speed"):
        gc.timed_path(np.zeros((3, 2)), speed=0.0)
    with pytest.raises(ValueError, match="compare"):
        gc.figure_3_9({"CNP": cnp}, [], compare=("CNP", "FFNN"))


def test_time_axis_and_metrics_hand_case():
    # straight 6 m path along x at 0.6 m/s sampled every 0.1 s: a sample every 6 cm
    path = np.stack([np.linspace(0, 6, 100), np.zeros(100)], axis=1)
    timed = gc.timed_path(path, speed=0.6, dt=0.1)
    assert timed.shape == (101, 2)
    np.testing.assert_allclose(np.diff(timed[:, 0]), 0.06, atol=1e-9)
    # a path whose length is not a multiple of v dt keeps its end point
    short = gc.timed_path(np.array([[0.0, 0.0], [0.1, 0.0]]), speed=0.6, dt=0.1)
    np.testing.assert_allclose(short, [[0.0, 0.0], [0.06, 0.0], [0.1, 0.0]])
    # one pedestrian 0.3 m off the path at x = 3: inside the intimate zone (0.5 m) while
    # |x - 3| < 0.4, i.e. x = 2.64 ... 3.36: 13 samples = 1.3 s (the exact time is 0.8/0.6 s)
    sc = Scenario(start=np.zeros(2), goal=np.array([6.0, 0.0]), ped_pos=np.array([[3.0, 0.3]]),
                  ped_goals=np.array([[3.0, 0.3]]), ped_static=np.array([True]),
                  ped_speed=np.array([1.0]))
    s = gc.score_plans(path[None], [sc])
    assert s["closest_distance"][0] == pytest.approx(0.3)
    assert s["intimate_count"][0] == 1 and s["personal_count"][0] == 1
    assert s["intimate_duration"][0] == pytest.approx(1.3)
    # personal (1.0 m): |x - 3| < sqrt(0.91) = 0.954, x = 2.10 ... 3.90: 31 samples
    assert s["personal_duration"][0] == pytest.approx(3.1)
    assert abs(s["personal_duration"][0] - 2 * math.sqrt(0.91) / 0.6) < 0.1
    # Hall's personal zone (1.2 m): |x - 3| < sqrt(1.35) = 1.162: x = 1.86 ... 4.14: 39 samples
    assert s["hall_personal_duration"][0] == pytest.approx(3.9)
    assert s["through_ped"][0] == 1.0 and s["goal_error"][0] == pytest.approx(0.0)
    assert s["path_length"][0] == pytest.approx(6.0)
    # the same numbers as lfdbook.nav.metrics on the timed samples
    peds = np.broadcast_to(sc.ped_pos, (len(timed), 1, 2))
    assert s["intimate_count"][0] == metrics.zone_intrusions(timed, peds, 0.5, 0.1).count
    d = gc.plan_distance_series(path, sc.ped_pos)
    assert d.min() == pytest.approx(0.3)


@pytest.mark.filterwarnings("ignore:Precision loss:RuntimeWarning")
def test_figure_3_9_rows_and_claim():
    # two fixed "methods": one passes 1.5 m from every pedestrian, the other through them
    rng = np.random.default_rng(0)
    suite, near, far = [], [], []
    for _ in range(40):
        y = rng.uniform(-0.2, 0.2)
        sc = Scenario(start=np.zeros(2), goal=np.array([8.0, 0.0]),
                      ped_pos=np.array([[4.0, y]]), ped_goals=np.array([[4.0, y]]),
                      ped_static=np.array([True]), ped_speed=np.array([1.0]))
        suite.append(sc)
        x = np.linspace(0, 8, 50)
        near.append(np.stack([x, np.zeros(50)], 1))
        far.append(np.stack([x, 1.5 * np.sin(np.pi * x / 8) + y], 1))
    res = gc.figure_3_9({"A": np.array(far), "B": np.array(near)}, suite, compare=("A", "B"))
    assert res["claim"]["holds"]
    rows = {(r["method"], r["metric"]): r for r in res["summary"]}
    assert rows["B", "through_ped"]["mean"] == 1.0 and rows["A", "through_ped"]["mean"] == 0.0
    tests = {r["metric"]: r for r in res["tests"]}
    assert tests["closest_distance"]["effect"] > 0 and tests["closest_distance"]["pvalue"] < 1e-6
    res2 = gc.figure_3_9({"A": np.array(near), "B": np.array(near)}, suite, compare=("A", "B"))
    assert not res2["claim"]["holds"]


def test_training_is_deterministic():
    demos = gc.global_training_set(20)
    a = gc.train_cnp(demos, n_iters=30, seed=5, lr=1e-3)
    b = gc.train_cnp(demos, n_iters=30, seed=5, lr=1e-3)
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)
    f1 = gc.train_ffnn(demos, n_iters=30, seed=5)
    f2 = gc.train_ffnn(demos, n_iters=30, seed=5)
    start, goal, peds = _task()
    p1 = gc.GlobalPlanner(f1, "ffnn").plan(start, goal, peds).mean
    p2 = gc.GlobalPlanner(f2, "ffnn").plan(start, goal, peds).mean
    np.testing.assert_array_equal(p1, p2)
    assert isinstance(a, CNMP) and isinstance(f1, FFNN)


def test_trained_global_planner_is_cached():
    p = gc.trained_global_planner("cnp", "smoke", seed=0)
    assert p is gc.trained_global_planner("cnp", "smoke", seed=0)
    assert p.kind == "cnp" and p.n_steps == gc.N_STEPS
    f = gc.trained_global_planner("ffnn", "smoke", seed=0)
    assert f.kind == "ffnn" and f.name == "FFNN"


def test_cnp_variant_trains_deterministically_and_checks_its_input():
    demos = gc.global_training_set(20)
    runs = [gc.train_cnp_variant(demos, endpoints=e, mse=m, n_iters=20, seed=3)
            for e, m in ((True, True), (True, True), (False, False))]
    for pa, pb in zip(runs[0].parameters(), runs[1].parameters(), strict=True):
        assert torch.equal(pa, pb)
    # a different recipe gives different weights from the same start
    assert not all(torch.equal(pa, pb) for pa, pb in zip(runs[0].parameters(),
                                                         runs[2].parameters(), strict=True))
    start, goal, peds = _task()
    plan = gc.GlobalPlanner(runs[0], "cnp").plan(start, goal, peds)
    assert plan.mean.shape == (gc.N_STEPS, 2) and np.all(np.isfinite(plan.mean))
    with pytest.raises(TypeError, match="demos"):
        gc.train_cnp_variant(np.zeros((3, 10, 2)), endpoints=True, mse=True, n_iters=5)
    with pytest.raises(ValueError, match="n_iters"):
        gc.train_cnp_variant(demos, endpoints=True, mse=True, n_iters=0)


def test_planning_frame_start_frame_and_bad_input():
    pf = gc.PlanningFrame(frame="start", k_peds=2)
    starts, goals = np.array([[1.0, 2.0]]), np.array([[1.0, 5.0]])
    s, g, rot, ctx = pf.inputs(starts, goals, [np.array([[1.0, 3.0]])])
    assert rot.shape == (1, 2, 2) and ctx.shape == (1, 4 + 3 * 2)
    pts = np.array([[[1.0, 3.0], [2.0, 2.0]]])
    np.testing.assert_array_equal(pf.to_frame(pts, s, rot), pts - starts[:, None])  # no rotation
    np.testing.assert_array_equal(pf.from_frame(pf.to_frame(pts, s, rot), s, rot), pts)
    ego = gc.PlanningFrame(k_peds=2)
    np.testing.assert_allclose(ego.to_frame(pts, s, rot)[0], [[1.0, 0.0], [0.0, -1.0]],
                               atol=1e-15)
    with pytest.raises(ValueError, match="frame"):
        gc.PlanningFrame(frame="world")
    with pytest.raises(ValueError, match="k_peds"):
        gc.PlanningFrame(k_peds=0)
    with pytest.raises(ValueError, match="coincide"):
        pf.inputs(starts, starts, [np.zeros((0, 2))])
