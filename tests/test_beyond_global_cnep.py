"""A CNEP as the navigation global planner (notebook 06b, lfdbook.chapters.global_cnep)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lfdbook.chapters import global_cnep as gcnep
from lfdbook.models.cnep import CNEP, gate_weighted_nll
from lfdbook.models.cnp import CNMP
from lfdbook.nav import frames
from lfdbook.nav import global_controller as gc
from lfdbook.nav.world import Scenario


def _scene(peds, start=(0.0, 0.0), goal=(10.0, 0.0)):
    return Scenario(start=np.array(start, float), goal=np.array(goal, float),
                    ped_pos=np.reshape(np.array(peds, float), (-1, 2)))


@pytest.fixture(scope="module")
def bimodal():
    return gcnep.bimodal_demonstrations(80, seed=3)


# -- the demonstrations ------------------------------------------------------------------------

def test_bimodal_set_shapes_and_both_sides(bimodal):
    assert len(bimodal) == 80
    assert bimodal.demos.Y.shape == (80, gc.N_STEPS, 2)
    assert bimodal.demos.context.shape == (80, 4 + 3 * gc.K_PEDS)
    assert bimodal.modes.shape == (80, 2, gc.N_STEPS, 2)
    assert set(np.unique(bimodal.side)) == {-1, 1}
    assert 0.3 < np.mean(bimodal.side > 0) < 0.7
    # every path runs from its start to its goal; Y is in the egocentric frame
    starts = np.stack([s.start for s in bimodal.scenes])
    goals = np.stack([s.goal for s in bimodal.scenes])
    np.testing.assert_allclose(bimodal.modes[:, :, 0], np.stack([starts] * 2, 1), atol=1e-9)
    np.testing.assert_allclose(bimodal.modes[:, :, -1], np.stack([goals] * 2, 1), atol=1e-9)
    np.testing.assert_allclose(bimodal.demos.Y[:, 0], 0.0, atol=1e-9)
    np.testing.assert_allclose(bimodal.demos.Y[:, -1, 0], np.linalg.norm(goals - starts, axis=1))


def test_bimodal_set_is_genuinely_bimodal(bimodal):
    # the two modes of a scene pass its key pedestrian on opposite sides, well apart ...
    right, _ = gcnep.passing_side(bimodal.modes[:, 0], bimodal.scenes)
    left, _ = gcnep.passing_side(bimodal.modes[:, 1], bimodal.scenes)
    in_way = gcnep.mode_separation(bimodal.modes) > 0.5
    assert in_way.mean() > 0.6
    assert np.all(right[in_way] == -1) and np.all(left[in_way] == 1)
    # ... and neither goes through a pedestrian
    scores = gc.score_plans(bimodal.paths, bimodal.scenes)
    assert scores["through_ped"].sum() == 0


def test_bimodal_set_is_seeded(bimodal):
    again = gcnep.bimodal_demonstrations(80, seed=3)
    np.testing.assert_array_equal(again.demos.Y, bimodal.demos.Y)
    np.testing.assert_array_equal(again.side, bimodal.side)
    other = gcnep.bimodal_demonstrations(80, seed=4)
    assert not np.allclose(other.demos.Y, bimodal.demos.Y)
    # a prefix: the first scenes of a larger set are the scenes of a smaller one
    small = gcnep.bimodal_demonstrations(20, seed=3)
    np.testing.assert_array_equal(small.scenes[5].ped_pos, bimodal.scenes[5].ped_pos)


def test_detour_path_hand_case():
    start, goal, ped = np.zeros(2), np.array([10.0, 0.0]), np.array([[5.0, 0.2]])
    up = gcnep.detour_path(start, goal, ped, +1, clearance=1.0, half_width=2.0, n_steps=401)
    down = gcnep.detour_path(start, goal, ped, -1, clearance=1.0, half_width=2.0, n_steps=401)
    assert up[:, 1].max() == pytest.approx(1.2, abs=0.01)   # 0.2 + 1.0 above the line
    assert down[:, 1].min() == pytest.approx(-0.8, abs=0.01)  # 0.2 - 1.0 below it
    assert up[np.argmax(up[:, 1]), 0] == pytest.approx(5.0, abs=0.05)
    np.testing.assert_allclose(up[[0, -1]], [start, goal], atol=1e-9)
    # constant speed: equal arc length between samples
    steps = np.linalg.norm(np.diff(up, axis=0), axis=1)
    assert steps.std() < 1e-2 * steps.mean()
    # no pedestrian in the way: the straight line
    far = gcnep.detour_path(start, goal, [[5.0, 3.0]], +1, clearance=1.0)
    np.testing.assert_allclose(far[:, 1], 0.0, atol=1e-12)


def test_detour_path_rotated_task_is_the_same_manoeuvre():
    start, goal = np.array([1.0, 2.0]), np.array([1.0, 12.0])  # heading +y: left is -x
    path = gcnep.detour_path(start, goal, [[1.2, 7.0]], +1, clearance=1.0)
    # the pedestrian is 0.2 m to the right (+x); passing 1.0 m to its left reaches x = 0.2
    assert path[:, 0].min() == pytest.approx(0.2, abs=0.02)
    np.testing.assert_allclose(path[[0, -1]], [start, goal], atol=1e-9)


@pytest.mark.parametrize("kwargs,exc,word", [
    ({"side": 0}, ValueError, "side"),
    ({"side": True}, ValueError, "side"),
    ({"clearance": -1.0}, ValueError, "clearance"),
    ({"half_width": 0.0}, ValueError, "half_width"),
    ({"n_steps": 1}, ValueError, "n_steps"),
    ({"goal": [0.0, 0.0]}, ValueError, "coincide"),
    ({"ped_pos": [[1.0, 2.0, 3.0]]}, ValueError, "ped_pos"),
])
def test_detour_path_rejects_bad_input(kwargs, exc, word):
    args = {"start": [0.0, 0.0], "goal": [8.0, 0.0], "ped_pos": [[4.0, 0.0]], "side": 1}
    args.update(kwargs)
    side = args.pop("side")
    with pytest.raises(exc, match=word):
        gcnep.detour_path(args.pop("start"), args.pop("goal"), args.pop("ped_pos"), side, **args)


def test_bimodal_demonstrations_rejects_bad_input():
    with pytest.raises(ValueError, match="n"):
        gcnep.bimodal_demonstrations(0)
    with pytest.raises(TypeError, match="seed"):
        gcnep.bimodal_demonstrations(5, seed=1.5)
    with pytest.raises(ValueError, match="p_left"):
        gcnep.bimodal_demonstrations(5, p_left=1.5)


# -- the metrics -------------------------------------------------------------------------------

def test_passing_side_and_through_pedestrian_hand_cases():
    line = np.stack([np.linspace(0, 10, 101), np.zeros(101)], axis=-1)
    scenes = [_scene([[5.0, 0.5]]), _scene([[5.0, -0.3]]), _scene([[5.0, 0.2], [3.0, 4.0]]),
              _scene(np.zeros((0, 2)))]
    side, gap = gcnep.passing_side(np.stack([line] * 4), scenes)
    np.testing.assert_array_equal(side, [-1, 1, -1, 0])
    np.testing.assert_allclose(gap, [-0.5, 0.3, -0.2, 0.0], atol=1e-9)
    scores = gcnep.evaluate_plans(np.stack([line] * 4), scenes)
    # through a pedestrian: closer than the summed radii (0.43 m) to a centre
    np.testing.assert_array_equal(scores["through_ped"], [0.0, 1.0, 1.0, 0.0][:3] + [0.0])
    assert gc.THROUGH_PED_DISTANCE == pytest.approx(0.43)


def test_passing_side_rejects_bad_input():
    line = np.zeros((1, 5, 2))
    with pytest.raises(ValueError, match="suite"):
        gcnep.passing_side(line, [_scene([[1.0, 1.0]]), _scene([[1.0, 1.0]])])
    with pytest.raises(TypeError, match="suite"):
        gcnep.passing_side(line, ["not a scene"])
    with pytest.raises(ValueError, match="paths"):
        gcnep.passing_side(np.zeros((1, 5, 3)), [_scene([[1.0, 1.0]])])


def test_nearest_mode_error_hand_case():
    t = np.linspace(0, 1, 11)
    modes = np.stack([np.stack([t, np.full(11, s)], -1) for s in (-1.0, 1.0)])[None]
    middle = np.stack([t, np.zeros(11)], -1)[None]
    on_left = modes[:, 1]
    np.testing.assert_allclose(gcnep.nearest_mode_error(middle, modes), [1.0])
    np.testing.assert_allclose(gcnep.nearest_mode_error(on_left, modes), [0.0])
    np.testing.assert_allclose(gcnep.mode_separation(modes), [2.0])
    with pytest.raises(ValueError, match="modes"):
        gcnep.nearest_mode_error(middle, modes[:, :, :5])


def test_paired_tests_hand_case():
    a = {"closest_distance": np.array([0.5, 0.6, 0.7, 0.8, 0.9, 1.0]),
         "through_ped": np.array([1.0, 0, 0, 0, 0, 0])}
    b = {"closest_distance": a["closest_distance"] - 0.1,
         "through_ped": np.array([1.0, 1, 1, 0, 0, 0])}
    r = gcnep.paired_tests(a, b)
    assert r["closest_distance"]["effect"] == pytest.approx(0.1)
    assert r["closest_distance"]["test"] == "wilcoxon"
    assert r["closest_distance"]["pvalue"] < 0.05  # 6 of 6 positive differences: p = 1/32
    assert r["through_ped"]["discordant"] == (0, 2)
    assert r["through_ped"]["pvalue"] == pytest.approx(0.5)  # binomial(0 of 2)
    assert r["through_ped"]["effect"] == pytest.approx(-2 / 6)
    same = gcnep.paired_tests(a, a)
    assert same["closest_distance"]["pvalue"] == 1.0 and same["through_ped"]["pvalue"] == 1.0
    with pytest.raises(TypeError, match="mappings"):
        gcnep.paired_tests([1], a)


# -- the planners ------------------------------------------------------------------------------

def _tiny_cnep(k=2, d_gamma=4 + 3 * gc.K_PEDS):
    torch.manual_seed(0)
    return CNEP(d_y=2, d_gamma=d_gamma, n_experts=k, encoder_widths=(16,), latent_dim=16,
                decoder_widths=(16,))


def test_cnep_planner_shapes_and_winner_take_all():
    planner = gcnep.CNEPPlanner(_tiny_cnep(k=3))
    scenes = [_scene([[5.0, 0.3]]), _scene([[2.0, 1.0], [4.0, -1.0]], goal=(0.0, 8.0))]
    out = gcnep.plan_suite(planner, scenes)
    assert out["plans"].shape == (2, gc.N_STEPS, 2)
    assert out["experts"].shape == (2, 3, gc.N_STEPS, 2) and out["gate"].shape == (2, 3)
    np.testing.assert_allclose(out["gate"].sum(axis=1), 1.0, atol=1e-6)
    np.testing.assert_array_equal(out["expert"], out["gate"].argmax(axis=1))
    np.testing.assert_allclose(out["plans"], out["experts"][[0, 1], out["expert"]])
    # the same plans through the batch API, and with a hint (one more observation)
    starts = np.stack([s.start for s in scenes])
    goals = np.stack([s.goal for s in scenes])
    plans, chosen = planner.plan_batch(starts, goals, [s.ped_pos for s in scenes])
    np.testing.assert_allclose(plans, out["plans"])
    hint = gcnep.side_hint(scenes, np.array([1, -1]))
    assert hint[0].shape == (2,) and hint[1].shape == (2, 2)
    hinted = gcnep.plan_suite(planner, scenes, hint)
    assert hinted["plans"].shape == (2, gc.N_STEPS, 2)
    assert not np.allclose(hinted["plans"], out["plans"])


def test_cnp_planner_takes_the_hint_as_a_third_observation():
    torch.manual_seed(0)
    model = CNMP(d_y=2, d_gamma=4 + 3 * gc.K_PEDS, encoder_widths=(16,), latent_dim=16,
                 decoder_widths=(16,))
    planner = gc.GlobalPlanner(model, "cnp")
    scenes = [_scene([[5.0, 0.3]])]
    plain = gcnep.plan_suite(planner, scenes)["plans"]
    hint = (np.array([0.0]), np.array(scenes[0].start)[None])  # a repeat of the start
    assert plain.shape == (1, gc.N_STEPS, 2)
    hinted = gcnep.plan_suite(planner, scenes, hint)["plans"]
    assert hinted.shape == plain.shape and np.all(np.isfinite(hinted))
    # a repeated start changes the mean over the observations, so the hint reaches the model
    assert not np.allclose(hinted, plain)


def test_planners_reject_bad_input():
    with pytest.raises(TypeError, match="CNEP"):
        gcnep.CNEPPlanner(CNMP(d_y=2, d_gamma=19))
    with pytest.raises(ValueError, match="context"):
        gcnep.CNEPPlanner(_tiny_cnep(d_gamma=7))
    with pytest.raises(ValueError, match="name"):
        gcnep.CNEPPlanner(_tiny_cnep(), name="")
    planner = gcnep.CNEPPlanner(_tiny_cnep())
    with pytest.raises(TypeError, match="planner"):
        gcnep.plan_suite("not a planner", [_scene([[5.0, 0.3]])])
    with pytest.raises(ValueError, match="hint"):
        gcnep.plan_suite(planner, [_scene([[5.0, 0.3]])], (np.array([2.0]), np.zeros((1, 2))))
    with pytest.raises(ValueError, match="side"):
        gcnep.side_hint([_scene([[5.0, 0.3]])], np.array([0]))
    with pytest.raises(ValueError, match="method"):
        gcnep.trained_planner("GP", "smoke")
    with pytest.raises(ValueError, match="profile"):
        gcnep.trained_planner("CNP", "huge")
    with pytest.raises(ValueError, match="recipe"):
        gcnep.trained_planner("CNP", "smoke", recipe="oracle")


def test_train_global_model_rejects_bad_input(bimodal):
    with pytest.raises(ValueError, match="kind"):
        gcnep.train_global_model(bimodal.demos, kind="gp", n_iters=1)
    with pytest.raises(ValueError, match="recipe"):
        gcnep.train_global_model(bimodal.demos, kind="cnp", recipe="x", n_iters=1)
    with pytest.raises(TypeError, match="context"):
        gcnep.train_global_model("demos", kind="cnp", n_iters=1)
    with pytest.raises(ValueError, match="n_iters"):
        gcnep.train_global_model(bimodal.demos, kind="cnp", n_iters=0)


# -- the mechanism -----------------------------------------------------------------------------

def test_gate_weighted_loss_pulls_every_expert_to_the_average_of_blind_modes():
    """Two demonstrations with the same observations (same gate) and opposite targets: the
    gradient of the CNEP's reconstruction loss vanishes with every expert at their average,
    whatever the gate, so nothing pushes the experts apart (the argument of notebook 06b)."""
    for g in ((0.5, 0.5), (0.9, 0.1)):
        mean = torch.zeros(1, 2, 1, 1, requires_grad=True)  # one input -> shared prediction
        gate = torch.tensor([g, g])
        y = torch.tensor([[[1.0]], [[-1.0]]])
        loss = gate_weighted_nll(mean.expand(2, -1, -1, -1), torch.ones(2, 2, 1, 1), y,
                                 torch.ones(2, 1, dtype=torch.bool), gate)
        loss.backward()
        np.testing.assert_allclose(mean.grad.numpy(), 0.0, atol=1e-7)


def test_cnep_trained_blind_plans_the_average_of_two_sides(bimodal):
    """The mechanism on a tiny set, with the real trainer and planner.

    Two scenes, each demonstrated once on either side (identical contexts), and a small CNEP
    trained with the planner's conditioning (start and goal): the plan lies about halfway
    between the two modes (nearest-mode error near half their separation).  The control, the
    same scenes demonstrated on the left only, trains to a plan near that mode.  In our runs
    (seed 0, 800 iterations) the error was 0.98 of half the separation for the bimodal set
    and 0.38 for the control (0.2-0.65 in exploratory runs with other scenes and learning
    rates); the bands below sit between the two.
    """
    from lfdbook.data.demonstrations import Demonstrations

    idx = np.argsort(-gcnep.mode_separation(bimodal.modes))[:2]
    scenes, modes = [bimodal.scenes[i] for i in idx], bimodal.modes[idx]
    starts = np.stack([s.start for s in scenes])
    rot = frames.rotation(starts, np.stack([s.goal for s in scenes]))
    half = gcnep.mode_separation(modes).mean() / 2

    def error(sides):
        Y = [(modes[j, int(s > 0)] - starts[j]) @ rot[j].T for j in range(2) for s in sides]
        ctx = np.repeat(bimodal.demos.context[idx], len(sides), axis=0)
        model = gcnep.train_global_model(
            Demonstrations(np.array(Y), bimodal.demos.t, ctx), kind="cnep", recipe="endpoints",
            n_iters=800, seed=0, lr=1e-2, batch_size=8, encoder_widths=(64, 64), latent_dim=64,
            decoder_widths=(64, 64))
        plans = gcnep.plan_suite(gcnep.CNEPPlanner(model), scenes)["plans"]
        return gcnep.nearest_mode_error(plans, modes).mean()

    both, left_only = error((-1, 1)), error((1, 1))
    assert both > 0.8 * half, (both, half)
    assert left_only < 0.7 * half, (left_only, half)


def test_predict_experts_holds_every_expert_and_matches_predict():
    torch.manual_seed(0)
    model = CNEP(d_y=2, d_gamma=3, n_experts=3, encoder_widths=(8,), latent_dim=4,
                 decoder_widths=(8,))
    obs_t, obs_y = np.array([[0.0, 1.0]] * 2), np.zeros((2, 2, 2))
    q_t, ctx = np.tile(np.linspace(0, 1, 5), (2, 1)), np.ones((2, 3))
    every = model.predict_experts(obs_t, obs_y, q_t, context=ctx)
    wta = model.predict(obs_t, obs_y, q_t, context=ctx)
    assert every.mean.shape == every.std.shape == (2, 3, 5, 2)
    np.testing.assert_array_equal(every.gate, wta.gate)
    np.testing.assert_array_equal(every.mean[np.arange(2), wta.expert], wta.mean)
    one = model.predict_experts(obs_t[0], obs_y[0], q_t[0], context=ctx[0])
    assert one.mean.shape == (3, 5, 2) and isinstance(one.expert, int)


def test_cnep_planner_is_a_planning_frame():
    torch.manual_seed(0)
    model = CNEP(d_y=2, d_gamma=4 + 3 * gc.K_PEDS, n_experts=2, encoder_widths=(8,),
                 latent_dim=4, decoder_widths=(8,))
    planner = gcnep.CNEPPlanner(model)
    assert isinstance(planner, gc.PlanningFrame) and planner.frame == gc.FRAME
    with pytest.raises(ValueError, match="ped_pos"):
        planner.experts(np.zeros((1, 2)), np.ones((1, 2)), [])
    means, gate = planner.experts(np.zeros((1, 2)), np.array([[4.0, 0.0]]), [np.zeros((0, 2))])
    assert means.shape == (1, 2, gc.N_STEPS, 2) and gate.shape == (1, 2)
