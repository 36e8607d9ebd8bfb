"""Chapter 4c: the Baxter obstacle scene, its demonstrations, the rollout pipeline and the stats."""

import math

import numpy as np
import pytest

from lfdbook import baxter
from lfdbook import baxter_obstacle as bo
from lfdbook.cnp import Prediction


@pytest.fixture(scope="module")
def demos():
    return bo.demonstrations()


def test_demonstrations_are_collision_free_and_press_the_button(demos):
    assert demos.joints.shape == demos.poses.shape == (2, bo.N_STEPS, 7)
    assert demos.ik_position_error.max() < 1e-3
    for side, q in zip(demos.sides, demos.joints, strict=True):
        m = bo.measure(q)
        assert not m["collided"] and not m["table_contact"], side
        assert m["min_clearance"] > 0.03, (side, m["min_clearance"])
        assert m["reached"] and m["button_distance"] < 2e-3, side
        assert m["pressed"] and m["side"] == side  # the closed finger tips touch the button
    # the two starts are 4 cm apart, one on each side of the box's centre line
    assert np.allclose(demos.starts[:, 1] - bo.BOX_CENTRE[1], [0.02, -0.02], atol=1e-3)


def test_the_average_of_the_two_demonstrations_hits_the_box(demos):
    joint_avg = bo.measure(demos.joints.mean(axis=0))
    assert joint_avg["collided"] and joint_avg["side"] == "through"
    assert joint_avg["max_penetration"] > 0.03
    pose_avg = bo.align_quaternions(demos.poses.mean(axis=0))
    pose_avg[:, 3:] = baxter.quat_normalise(pose_avg[:, 3:])
    q = bo.scene().ik_path(pose_avg, demos.joints[:, 0].mean(axis=0)).q
    assert bo.measure(q)["collided"]


class _Replay:
    """A stand-in network that predicts a fixed (physical-unit) trajectory of one space."""

    def __init__(self, traj, space):
        self.y = bo.normaliser(space).transform(traj)

    def predict(self, obs_t, obs_y, query_t):
        assert np.shape(obs_y) == (1, 7) and np.allclose(obs_t, 0.0)
        return Prediction(self.y.copy(), np.full_like(self.y, 0.01))


@pytest.mark.parametrize("space", bo.SPACES)
def test_rollout_pipeline_passes_a_demonstration_and_crashes_the_average(demos, space):
    start = demos.midpoint
    values = demos.space(space)
    mean = values.mean(axis=0)
    if space == "cartesian":
        mean = bo.align_quaternions(mean)
        mean[:, 3:] = baxter.quat_normalise(mean[:, 3:])
    good = bo.rollout(_Replay(values[1], space), space, start)
    bad = bo.rollout(_Replay(mean, space), space, start)
    assert not good["collided"] and good["side"] == "right" and good["reached"]
    assert bad["collided"] and bad["side"] == "through" and bad["first_collision"] > 0
    # the PID step makes the executed path start at the conditioning point
    assert np.linalg.norm(good["path"][0] - start) < 2e-3
    assert good["joints"].shape == (bo.N_STEPS, 7)


def test_a_briefly_trained_cnep_runs_through_the_pipeline(demos):
    model = bo.train_model("CNEP", "joint", n_iters=3, seed=0, cache_dir=None)
    runs = bo.evaluate(model, "CNEP", "joint", bo.conditioning_starts(1, 0), seed=0)
    assert runs[0]["expert"] in (0, 1) and np.isclose(runs[0]["gate"].sum(), 1.0)
    s = bo.summarise(runs + [dict(runs[0], method="CNMP", collided=True)])
    assert s["tests"]["joint"]["mcnemar"]["b_only"] == int(not runs[0]["collided"])


def test_models_are_parameter_matched():
    n = {m: sum(p.numel() for p in bo.make_model(m).parameters()) for m in bo.METHODS}
    assert abs(n["CNMP"] - n["CNEP"]) / n["CNEP"] < 0.01


def test_statistics_match_hand_values():
    lo, hi = bo.wilson_interval(0, 20)
    assert lo == 0.0 and math.isclose(hi, 0.1611, abs_tol=1e-4)
    lo, hi = bo.wilson_interval(10, 20)
    assert math.isclose(lo + hi, 1.0, abs_tol=1e-12)
    res = bo.mcnemar_exact(np.zeros(10, bool), np.ones(10, bool))
    assert (res["b_only"], res["a_only"]) == (10, 0) and math.isclose(res["p"], 0.5**10)
    assert bo.mcnemar_exact([True, False], [True, False])["p"] == 1.0
    assert bo.fisher_one_sided(0, 20, 20, 20) < 1e-10
    assert bo.fisher_one_sided(5, 20, 5, 20) > 0.5


def test_claim_needs_both_spaces_and_a_significant_difference():
    def group(rate):
        return {"rate": rate}

    def test(p):
        return {"mcnemar": {"p": p}}

    good = {"groups": {("CNEP", s): group(0.0) for s in bo.SPACES},
            "tests": {s: test(1e-6) for s in bo.SPACES}}
    assert bo.claim_holds(good)
    weak = {"groups": good["groups"], "tests": dict(good["tests"], joint=test(0.2))}
    assert not bo.claim_holds(weak)
    crashing = {"groups": {**good["groups"], ("CNEP", "cartesian"): group(0.1)},
                "tests": good["tests"]}
    assert not bo.claim_holds(crashing)
    assert not bo.claim_holds({"groups": {}, "tests": {}})


def test_sides_and_quaternion_signs():
    x = np.linspace(0.5, 0.8, 50)
    cy = bo.BOX_CENTRE[1]
    assert bo.side_of(np.c_[x, np.full(50, cy + 0.2)]) == "left"
    assert bo.side_of(np.c_[x, np.full(50, cy - 0.2)]) == "right"
    assert bo.side_of(np.c_[x, np.full(50, cy)]) == "through"
    pose = np.r_[0.5, -0.4, -0.1, -baxter.QUAT_DOWN]
    assert np.allclose(bo.align_quaternions(pose)[3:], baxter.QUAT_DOWN)


def test_bad_inputs_raise_clear_errors(demos):
    with pytest.raises(ValueError, match="side"):
        bo.via_points("up")
    with pytest.raises(ValueError, match="space"):
        bo.normaliser("polar")
    with pytest.raises(ValueError, match="method"):
        bo.make_model("GMM")
    with pytest.raises(ValueError, match="space"):
        bo.train_model("CNEP", "task", n_iters=1)
    with pytest.raises(ValueError, match="n_iters"):
        bo.train_model("CNEP", "joint", n_iters=0)
    with pytest.raises(ValueError, match="radius"):
        bo.conditioning_starts(3, radius=0.05)
    with pytest.raises(ValueError, match="position"):
        bo.start_state([0.5, -0.4])
    with pytest.raises(ValueError, match="start_value"):
        bo.predict(bo.make_model("CNMP"), "joint", np.zeros(6))
    with pytest.raises(ValueError, match="starts"):
        bo.evaluate(bo.make_model("CNMP"), "CNMP", "joint", np.zeros((2, 2)))
    with pytest.raises(ValueError, match="k must"):
        bo.wilson_interval(5, 4)
    with pytest.raises(ValueError, match="equal-length"):
        bo.mcnemar_exact([True], [True, False])
    with pytest.raises(ValueError, match="path"):
        bo.side_of(np.zeros(5))
    with pytest.raises(ValueError, match="PROFILE"):
        bo.profile_settings("fast")
    with pytest.raises(ValueError, match="geom"):
        bo.clearance(demos.joints[0][:2], "no_such_geom")


def test_profiles_meet_the_protocol():
    full, quick = bo.profile_settings("full"), bo.profile_settings("quick", seed=4)
    assert len(full["seeds"]) == 3 and full["n_starts"] >= 20
    assert quick["seeds"] == (4,) and quick["n_starts"] >= 20
    starts = bo.conditioning_starts(20, 0)
    assert np.abs(starts - bo.demonstrations().midpoint).max() <= 0.01
    assert np.array_equal(starts, bo.conditioning_starts(20, 0))
