"""Chapter 4c: the Baxter obstacle scene, its demonstrations, the rollout pipeline, the summary
and the committed full-profile results."""

import json
from pathlib import Path

import numpy as np
import pytest

from lfdbook.chapters import baxter_obstacle as bo
from lfdbook.models.cnp import Prediction
from lfdbook.sim import baxter

RESULTS = Path(__file__).resolve().parents[1] / "results" / "baxter_obstacle.json"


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
    # the IK error of an executed Cartesian path is kept (joint space has no IK)
    if space == "cartesian":
        assert 0.0 <= good["ik_error"] < 1e-3
    else:
        assert np.isnan(good["ik_error"])


def test_a_briefly_trained_cnep_runs_through_the_pipeline(demos):
    model = bo.train_model("CNEP", "joint", n_iters=3, seed=0, cache_dir=None)
    runs = bo.evaluate(model, "CNEP", "joint", bo.conditioning_starts(1, 0), seed=0)
    assert runs[0]["expert"] in (0, 1) and np.isclose(runs[0]["gate"].sum(), 1.0)
    s = bo.summarise(runs + [dict(runs[0], method="CNMP", collided=True)])
    mc = s["tests"]["joint"]["mcnemar"]
    assert mc["cnmp_only"] == int(not runs[0]["collided"]) and mc["cnep_only"] == 0
    assert mc["n_pairs"] == 1
    g = s["groups"]["CNEP", "joint"]
    assert g["n"] == 1 and g["per_seed_rate"] == [float(runs[0]["collided"])]
    assert g["reached"] == int(runs[0]["reached"]) and np.isnan(g["max_ik_error"])


def test_the_cache_key_covers_the_network_and_the_normalisation(demos, monkeypatch):
    from lfdbook.cache import cache_key

    spec = bo.training_spec("CNEP", "joint", n_iters=100, seed=0)
    assert spec["model"] == bo.make_model("CNEP").config()
    assert spec["model"]["n_experts"] == bo.N_EXPERTS and "loss_weights" in spec["model"]
    assert spec["schedule"] == {"cosine": bo.LR_FINAL_FRACTION}
    key = cache_key(**spec)
    monkeypatch.setitem(bo.SCALE_FLOOR, "joint", np.full(7, 0.03))
    assert cache_key(**bo.training_spec("CNEP", "joint", n_iters=100, seed=0)) != key
    monkeypatch.setattr(bo, "N_EXPERTS", 3)
    assert bo.training_spec("CNEP", "joint", n_iters=100, seed=0)["model"]["n_experts"] == 3
    monkeypatch.setattr(bo, "LR_FINAL_FRACTION", 0.1)
    assert bo.training_spec("CNMP", "joint", n_iters=100, seed=0)["schedule"]["cosine"] == 0.1


def test_models_are_parameter_matched():
    n = {m: sum(p.numel() for p in bo.make_model(m).parameters()) for m in bo.METHODS}
    assert abs(n["CNMP"] - n["CNEP"]) / n["CNEP"] < 0.01


def _run(method, seed, start, collided, *, expert=0, side="left", pressed=True):
    return {"method": method, "space": "joint", "seed": seed, "start_index": start,
            "collided": collided, "max_penetration": 0.01 * collided, "min_clearance": 0.02,
            "table_contact": False, "button_distance": 0.01, "reached": pressed,
            "pressed": pressed, "side": side, "ik_error": float("nan"), "expert": expert}


def test_summary_pairs_runs_by_seed_and_start_and_counts_per_seed():
    # seed 0: CNMP collides on starts 0-2, CNEP on start 2; seed 1: CNMP on 0-3, CNEP never
    runs = [_run("CNMP", s, i, i < 3 + s) for s in (0, 1) for i in range(5)]
    runs += [_run("CNEP", s, i, s == 0 and i == 2, pressed=i > 0) for s in (0, 1)
             for i in range(5)]
    out = bo.summarise(runs)
    mc = out["tests"]["joint"]["mcnemar"]
    assert (mc["cnmp_only"], mc["cnep_only"], mc["n_pairs"]) == (6, 0, 10)
    assert np.isclose(mc["p"], 0.5 ** 6)
    g = out["groups"]["CNEP", "joint"]
    assert g["per_seed_rate"] == [0.2, 0.0] and g["collisions"] == 1 and g["rate"] == 0.1
    assert g["pressed"] == 8 and g["per_seed_pressed"] == [0.8, 0.8]
    assert g["worst_clearance"] == 0.02 and g["seeds"] == [0, 1]
    assert out["groups"]["CNMP", "joint"]["per_seed_rate"] == [0.6, 0.8]
    with pytest.raises(ValueError, match="runs"):
        bo.summarise([])


def test_claim_needs_collision_free_pressing_cnep_and_a_significant_difference():
    def group(rate, pressed=20):
        return {"rate": rate, "pressed": pressed, "n": 20}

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
    # a CNEP that avoids the box but does not get to the button (17/20 < 90 %) fails
    lost = {"groups": {**good["groups"], ("CNEP", "joint"): group(0.0, pressed=17)},
            "tests": good["tests"]}
    assert not bo.claim_holds(lost)
    assert bo.claim_holds({**lost, "groups": {**lost["groups"],
                                              ("CNEP", "joint"): group(0.0, pressed=18)}})
    assert not bo.claim_holds({"groups": {}, "tests": {}})


def test_expert_side_table_and_the_one_to_one_check():
    runs = [_run("CNEP", 0, i, False, expert=i % 2, side=("left", "right")[i % 2])
            for i in range(6)] + [_run("CNMP", 0, 0, True, side="through")]
    table = bo.expert_side_table(runs)[("joint", 0)]
    assert table.tolist() == [[3, 0, 0], [0, 3, 0]]
    assert bo.one_expert_per_side(table)
    assert not bo.one_expert_per_side([[3, 0, 0], [1, 3, 0]])  # expert 1 goes both ways
    assert not bo.one_expert_per_side([[3, 0, 0], [2, 0, 0]])  # both experts go left
    assert not bo.one_expert_per_side([[3, 0, 0], [0, 0, 0]])  # expert 1 never answers
    assert not bo.one_expert_per_side([[3, 0, 1], [0, 3, 0]])  # a run passes through
    with pytest.raises(ValueError, match="table"):
        bo.one_expert_per_side(np.zeros(3))


def test_committed_full_results_show_the_effect():
    """The committed full-profile run (3 seeds x 20 starts per model and space) reproduces the
    claim: CNEP collides in at most 5 % of the runs in each space, and on every seed in at
    most 10 %; CNMP in at least half of them; the claim row is 1."""
    data = json.loads(RESULTS.read_text())
    assert data["experiment"] == "baxter_obstacle" and data["profile"] == "full"
    rows = {(r["method"], r["dataset"], r["metric"]): r for r in data["rows"]}
    assert rows["CNMP vs CNEP", "obstacle_midpoint_starts", "claim"]["mean"] == 1.0
    for space in bo.SPACES:
        cnep = rows["CNEP", space, "collision_rate"]
        assert cnep["n"] == len(data["seeds"]) == 3
        assert cnep["mean"] <= 0.05
        assert rows["CNEP", space, "worst_seed_collision_rate"]["mean"] <= 0.10
        assert rows["CNEP", space, "pressed_rate"]["mean"] >= bo.PRESS_RATE
        assert rows["CNMP", space, "collision_rate"]["mean"] >= 0.5
        assert rows["CNMP vs CNEP", space, "mcnemar_p"]["mean"] < bo.ALPHA
        assert rows["CNMP", space, "worst_clearance"]["mean"] < 0
    assert rows["CNEP", "obstacle_midpoint_starts", "experts_one_to_one_sides"]["mean"] == 1.0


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
    with pytest.raises(TypeError, match="CNEP model"):
        bo.evaluate(bo.make_model("CNMP"), "CNEP", "joint", np.zeros((2, 3)))
    with pytest.raises(ValueError, match="method"):
        bo.evaluate(bo.make_model("CNMP"), "GMM", "joint", np.zeros((2, 3)))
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


#: The effect regression: Cartesian space only, one seed, 3000 instead of 12000 iterations,
#: 10 starts.  Measured on this 2-core machine with seeds 0, 1 and 2 at this budget: CNEP
#: collided in 0/10 runs for every seed (passing left or right, never through), CNMP in 10/10
#: for every seed (always through); about 20 s for both trainings and the 20 rollouts.
EFFECT_ITERS, EFFECT_SEED, EFFECT_STARTS = 3000, 0, 10


def test_effect_cnep_passes_the_box_where_cnmp_hits_it():
    starts = bo.conditioning_starts(EFFECT_STARTS, 0)
    runs = []
    for method in bo.METHODS:
        model = bo.train_model(method, "cartesian", n_iters=EFFECT_ITERS, seed=EFFECT_SEED,
                               cache_dir=None)
        runs += bo.evaluate(model, method, "cartesian", starts, seed=EFFECT_SEED)
    s = bo.summarise(runs)
    cnep, cnmp = s["groups"]["CNEP", "cartesian"], s["groups"]["CNMP", "cartesian"]
    assert cnep["collisions"] <= 1, cnep["collisions"]
    assert cnep["sides"]["through"] == 0, cnep["sides"]
    assert cnmp["collisions"] >= 8, cnmp["collisions"]
    assert s["tests"]["cartesian"]["mcnemar"]["p"] < 0.05


def test_draw_table_top_draws_the_box_and_the_button():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    bo.draw_table_top(ax)
    labels = sorted(p.get_label() for p in ax.patches)
    assert labels == ["box", "button"]
    assert ax.get_xlim() == (0.42, 0.9) and ax.get_aspect() == 1.0
    box = next(p for p in ax.patches if p.get_label() == "box")
    assert np.allclose(box.get_xy(), np.array(bo.BOX_CENTRE[:2]) - np.array(bo.BOX_HALF[:2]))
    plt.close(fig)
    with pytest.raises(TypeError, match="ax must be a matplotlib Axes"):
        bo.draw_table_top(None)
