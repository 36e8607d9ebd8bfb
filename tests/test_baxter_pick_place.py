"""Chapter 4d: the pick-and-place scene, the kinematic grasp, the demonstrations, the camera
features and the switching bookkeeping (lfdbook.chapters.baxter_pick_place)."""

import importlib.util

import numpy as np
import pytest

pytest.importorskip("mink")
if importlib.util.find_spec("robosuite") is None:  # only its asset files are used
    pytest.skip("the robosuite wheel (Baxter's model files) is not installed",
                allow_module_level=True)

from lfdbook.chapters import baxter_pick_place as pp  # noqa: E402


@pytest.mark.parametrize("scenario", range(4))
def test_scripted_demo_succeeds(scenario):
    ep = pp.demonstrate(scenario, np.random.default_rng(scenario))
    sc = pp.SCENARIOS[scenario]
    assert ep.success and ep.final_place == sc.place and ep.grasp == sc.grasp
    assert ep.info["collision_free"] and ep.info["penetration_mm"] <= 1000 * pp.CONTACT_TOL
    assert ep.ik_error < 1e-3
    assert ep.pose.shape == (pp.N_STEPS, 7) and ep.gripper.shape == (pp.N_STEPS,)
    assert np.allclose(np.linalg.norm(ep.pose[:, 3:], axis=1), 1.0)


def test_rim_and_stem_grasps_differ_in_orientation():
    g = pp.glass_start()
    rim, stem = pp.grasp_point(g, "rim"), pp.grasp_point(g, "stem")
    from lfdbook.sim.baxter import quat_angle

    assert quat_angle(rim[3:], stem[3:]) > np.deg2rad(60)


def test_kinematic_grasp_follows_and_releases():
    g0 = pp.glass_start()
    grip = pp.grasp_point(g0, "rim")
    sim = pp.GlassSim(g0)
    sim.step(grip, 1.0)
    sim.step(grip, 0.0)  # closes at the rim: grasped
    assert sim.held and sim.grasp == "rim"
    moved = grip.copy()
    moved[:3] += [0.1, 0.05, 0.2]
    pose = sim.step(moved, 0.0)
    assert np.allclose(pose[:3], g0[:3] + [0.1, 0.05, 0.2], atol=1e-9)
    left = sim.step(moved, 1.0)  # opens: stays
    again = moved.copy()
    again[:3] += [0.3, 0.0, 0.0]
    assert np.allclose(sim.step(again, 1.0), left) and not sim.held


def test_a_glass_let_go_just_above_the_rack_settles_onto_it():
    put = pp.place_pose("Put #2")
    for drop in (pp.RELEASE_DROP, pp.SETTLE_MAX):
        above = put.copy()
        above[2] += drop
        assert np.allclose(pp.settle(above), put, atol=1e-12)
    tilted = put.copy()
    tilted[2] += pp.RELEASE_DROP
    tilted[3:] = pp.quat_mul(pp.axis_angle_quat([0.6, 0.8, 0.0], np.deg2rad(12.0)), put[3:])
    assert np.allclose(pp.settle(tilted), put, atol=1e-9)  # lands on its rim, level
    tilted[3:] = pp.quat_mul(pp.axis_angle_quat([1.0, 0.0, 0.0], np.deg2rad(30.0)), put[3:])
    assert np.allclose(pp.settle(tilted), tilted)  # beyond PLACE_TOL_ROT: not settled
    too_high = put.copy()
    too_high[2] += pp.SETTLE_MAX + 0.005
    assert np.allclose(pp.settle(too_high), too_high)  # too high: stays (and misses the place)
    upright = too_high.copy()
    upright[2] = put[2] - pp.GLASS_H + 0.01
    upright[3:] = pp.QUAT_UP
    assert np.allclose(pp.settle(upright), upright)  # right side up: not a put
    beside = put.copy()
    beside[:3] += [0.0, 2 * pp.RACK_HALF[1], 0.01]
    assert np.allclose(pp.settle(beside), beside)  # not over the rack
    assert np.allclose(pp.settle(pp.place_pose("Hang #1")), pp.place_pose("Hang #1"))
    # through the kinematic grasp: closed at the stem, opened above Put #2
    g0 = pp.glass_start()
    sim = pp.GlassSim(g0)
    sim.step(pp.grasp_point(g0, "stem"), 0.0)
    above = put.copy()
    above[2] += pp.RELEASE_DROP
    grip = pp.pose_mul(above, pp.GRASPS["stem"])
    assert np.allclose(sim.step(grip, 0.0), above, atol=1e-9)
    assert np.allclose(sim.step(grip, 1.0), put, atol=1e-9) and pp.placement(sim.pose) == "Put #2"


def test_closing_away_from_the_glass_grasps_nothing():
    g0 = pp.glass_start()
    grip = pp.grasp_point(g0, "stem")
    grip[:3] += [0.0, 0.0, 0.05]  # 5 cm above the stem grasp point
    sim = pp.GlassSim(g0)
    sim.step(grip, 1.0)
    sim.step(grip, 0.0)
    assert not sim.held and sim.events == [("close", None)]
    wrong = pp.grasp_point(g0, "rim")
    wrong[3:] = pp.grasp_point(g0, "stem")[3:]  # rim position, side orientation
    assert pp.which_grasp(g0, wrong) is None


def test_placement_success_and_failures():
    hang = pp.place_pose("Hang #1")
    assert pp.placement(hang) == "Hang #1"
    assert pp.placement_success(hang, True, "Hang #1", ())
    assert not pp.placement_success(hang, True, "Hang #1", ("Hang #1",))  # occupied
    assert not pp.placement_success(hang, False, "Hang #1", ())  # still held
    off = hang.copy()
    off[:3] += [0.0, 0.05, 0.0]
    assert pp.placement(off) is None
    flipped = np.r_[hang[:3], pp.QUAT_FLIP]  # upside down on a hook
    assert pp.placement(flipped) is None
    put = pp.place_pose("Put #2")
    assert pp.placement(put) == "Put #2" and pp.placement(np.r_[put[:3], pp.QUAT_UP]) is None


def test_features_separate_the_scenarios():
    s = pp.scene()
    rng = np.random.default_rng(0)
    q = pp.home_q()
    imgs, labels = [], []
    for _ in range(4):
        g = pp.glass_start(pp.random_glass_xy(rng))
        for sc in range(4):
            imgs.append(s.render(s.full_qpos(q[None], [1.0], g[None],
                                             pp.SCENARIOS[sc].occupied)[0]))
            labels.append(sc)
    imgs, labels = np.array(imgs), np.array(labels)
    feats = pp.PCAFeatures(6, seed=0).fit(imgs[:12])
    f = feats.transform(imgs)
    centres = np.stack([f[:12][labels[:12] == k].mean(axis=0) for k in range(4)])
    pred = np.argmin(((f[12:, None] - centres[None]) ** 2).sum(-1), axis=1)
    assert (pred == labels[12:]).all()  # held-out glass position, nearest centroid


def _fake_run(experts, scenarios):
    n = len(experts)
    return pp.Episode(2, np.linspace(0, 1, n), np.zeros((n, 7)), np.zeros((n, 7)), np.ones(n),
                      np.zeros((n, 7)), [()] * n, "Hang #2", None, None, False,
                      experts=np.array(experts), scenarios=np.array(scenarios))


def test_switch_latencies_and_segments():
    ep = _fake_run([1, 1, 1, 3, 3, 3, 2, 2], [1, 1, 0, 0, 0, 2, 2, 2])
    expert_of = [3, 1, 2, 0]
    assert pp.switch_latencies(ep, expert_of) == [1, 1]
    assert pp.expert_segments(ep.experts) == [(1, 3), (3, 3), (2, 2)]
    # a one-step flicker does not count: the new expert must hold afterwards
    flicker = _fake_run([1, 1, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1], [1, 1] + [0] * 10)
    assert pp.switch_latencies(flicker, expert_of) == [None]
    late = _fake_run([1, 1, 3, 1, 1, 3, 3, 3, 3, 3, 3, 3], [1, 1] + [0] * 10)
    assert pp.switch_latencies(late, expert_of) == [3]
    # two scenarios on one expert: nothing shows a switch
    assert pp.switch_latencies(ep, [3, 3, 2, 0]) == [None, 1]


def test_penetrations_catch_a_glass_through_an_occupier():
    ep = pp.demonstrate(2, np.random.default_rng(1))
    ep.glass[10] = pp.place_pose("Hang #1")  # the glass put inside the occupier on Hang #1
    pen = pp.penetrations(ep)
    assert pen["glass"][10] > 0.02 and pen["worst"]["glass"]["step"] == 10
    assert pen["worst"]["glass"]["pair"][1].startswith("occupier")
    assert pen["glass"][:10].max() <= pp.CONTACT_TOL


def test_pca_is_deterministic_and_regions_share_the_variance():
    rng = np.random.default_rng(0)
    imgs = rng.integers(0, 255, (30, 12, 16, 3), dtype=np.uint8)
    a = pp.PCAFeatures(4, seed=3).fit(imgs).transform(imgs)
    b = pp.PCAFeatures(4, seed=3).fit(imgs).transform(imgs)
    assert np.array_equal(a, b)
    for kw in ({"tiles": (2, 2)}, {"regions": ((0, 6, 0, 8), (0, 12, 8, 16))}):
        f = pp.PCAFeatures(8, seed=0, **kw).fit(imgs)
        assert f.transform(imgs).shape == (30, 8)
        assert 0 < f.explained.sum() <= 1.0  # fractions of the total over all regions
    full = pp.PCAFeatures(29, seed=0).fit(imgs)  # all components of 30 images: everything
    assert np.isclose(full.explained.sum(), 1.0, atol=1e-3)


def test_camera_view_crops():
    img = np.zeros((pp.IMAGE_H, pp.IMAGE_W, 3), np.uint8)
    r0, r1, c0, c1 = pp.CROP_RACK
    img[r0, c0] = 200
    v = pp.camera_view(img)
    (g, r) = pp.view_regions()
    assert v[r[0], r[2], 0] == 200 and v.shape == (max(g[1], r[1]), r[3], 3)
    with pytest.raises(ValueError, match="images"):
        pp.camera_view(np.zeros((10, 10, 3)))


def test_bad_inputs():
    with pytest.raises(ValueError, match="scenario"):
        pp.check_scenario(4)
    with pytest.raises(TypeError, match="scenario"):
        pp.check_scenario(True)
    with pytest.raises(ValueError, match="place"):
        pp.place_pose("Hang #3")
    with pytest.raises(ValueError, match="grasp"):
        pp.grasp_point(pp.glass_start(), "handle")
    with pytest.raises(ValueError, match="glass_pose"):
        pp.GlassSim(np.zeros(7))
    with pytest.raises(ValueError, match="images"):
        pp.PCAFeatures(4).fit(np.zeros((10, 4, 4)))
    with pytest.raises(ValueError, match="n_components"):
        pp.PCAFeatures(0)
    with pytest.raises(ValueError, match="multiple"):
        pp.PCAFeatures(5, tiles=(2, 1))
    with pytest.raises(ValueError, match="schedule"):
        pp.check_schedule([(5, 0)], 100)
    with pytest.raises(ValueError, match="schedule"):
        pp.check_schedule([(0, 0), (120, 1)], 100)
    with pytest.raises(ValueError, match="occupied"):
        pp.scene().occupier_poses(("Hang #1", "Hang #1"))
    with pytest.raises(ValueError, match="n_steps"):
        pp.demonstrate(0, n_steps=5)


class _StandStill:
    """A stand-in model: every expert predicts the observation itself with the gripper open."""

    def __call__(self, obs_t, obs_y, mask, q_t, obs_gamma=None, query_gamma=None):
        import torch

        mean = obs_y[:, None].repeat(1, pp.N_EXPERTS, 1, 1).clone()
        mean[..., -1] = 10.0  # normalised gripper far above "open"
        gate = torch.full((1, pp.N_EXPERTS), 1.0 / pp.N_EXPERTS)
        return mean, None, gate


def test_online_controller_runs_and_records_the_gate(tmp_path):
    data = pp.pick_place_dataset(1, 20, 4, data_seed=3, cache_dir=tmp_path)
    assert data.sm.shape == (4, 20, 4 + 8) and sorted(data.labels.tolist()) == [0, 1, 2, 3]
    net = pp.train_cnep(data, n_iters=3, seed=0, width=16, feature_gain=3.0, n_max=2,
                        cache_dir=tmp_path)
    plain = pp.train_cnep(data, n_iters=3, seed=0, width=16, n_max=2, cache_dir=None)
    assert np.allclose(net.normaliser.scale[:4] * 3.0, plain.normaliser.scale[:4])
    assert np.allclose(net.normaliser.scale[4:], plain.normaliser.scale[4:])
    em = pp.expert_map(net, data)
    assert len(em["expert_of"]) == 4 and em["counts"].sum() == 4 * 20
    ep = pp.run_online(net, data.features, [(0, 1), (8, 0)], n_steps=20)
    assert ep.gates.shape == (20, pp.N_EXPERTS) and np.allclose(ep.gates.sum(axis=1), 1.0)
    assert ep.scenarios.tolist() == [1] * 8 + [0] * 12 and ep.target == "Hang #1"
    assert len(pp.switch_latencies(ep, em["expert_of"])) == 1
    with pytest.raises(TypeError, match="net"):
        pp.run_online(object(), data.features, [(0, 0)], n_steps=20)
    with pytest.raises(ValueError, match="glass_xy"):
        pp.run_online(net, data.features, [(0, 0)], glass_xy=[np.nan, 0.0], n_steps=20)
    flat = data.images.reshape(-1, *data.images.shape[2:])
    other = pp.PCAFeatures(4, seed=1, tiles=(1, 2)).fit(flat)
    with pytest.raises(ValueError, match="features"):
        pp.run_online(net, other, [(0, 0)], n_steps=20)
    # the image drives the switch: same pose, gripper and time, the scene swapped
    import torch

    s = pp.scene()
    q, g = pp.home_q(), pp.glass_start()
    obs = []
    for sc in (0, 3):
        img = pp.camera_view(s.render(s.full_qpos(q[None], [1.0], g[None],
                                                  pp.SCENARIOS[sc].occupied)[0]))
        y = net.normaliser.transform(pp.sm_vector(data.features.transform(img), s.b.fk(q), 1.0))
        obs.append(torch.tensor(y, dtype=torch.float32).reshape(1, 1, -1))
    assert not torch.allclose(obs[0][..., :4], obs[1][..., :4])
    assert torch.allclose(obs[0][..., 4:], obs[1][..., 4:])
    t0, mask = torch.zeros(1, 1, 1), torch.ones(1, 1, dtype=torch.bool)
    with torch.no_grad():
        gates = [torch.softmax(net.model.gate(net.model.encode(t0, o, mask)), -1) for o in obs]
    assert not torch.allclose(gates[0], gates[1])
    # a controller that never closes the gripper fails
    still = pp.TrainedCNEP(_StandStill(), net.normaliser, net.n_features, 0.0, 0, 0)
    fail = pp.run_online(still, data.features, [(0, 0)], n_steps=20)
    assert not fail.success and fail.grasp is None and fail.info["close_step"] is None
    with pytest.raises(ValueError, match="feature_gain"):
        pp.train_cnep(data, n_iters=1, feature_gain=0.0, cache_dir=None)
    with pytest.raises(ValueError, match="gamma"):
        pp.train_cnep(data, n_iters=1, gamma="rack", cache_dir=None)


def test_glass_task_parameters_come_from_the_first_frame(tmp_path):
    import torch

    data = pp.pick_place_dataset(1, 20, 4, data_seed=3, cache_dir=tmp_path)
    net = pp.train_cnep(data, n_iters=3, seed=0, width=16, n_max=2, gamma="glass",
                        cache_dir=tmp_path)
    assert net.gamma == "glass" and net.model.d_gamma == pp.glass_feature_count(4) == 2
    ctx = net.context(data.sm[:, 0, :4])
    assert ctx.shape == (4, 2) and np.allclose(ctx.mean(axis=0), 0.0, atol=1e-9)
    assert np.allclose(ctx, pp.first_frame_context(data) / net.gamma_norm.scale
                       - net.gamma_norm.mean / net.gamma_norm.scale)
    with pytest.raises(ValueError, match="first_features"):
        net.context(np.zeros(3))
    # a pair of gains scales the glass crop's and the rack crop's features separately
    pair = pp.train_cnep(data, n_iters=1, width=16, n_max=2, feature_gain=(1.0, 4.0),
                         cache_dir=None)
    plain = pp.train_cnep(data, n_iters=1, width=16, n_max=2, cache_dir=None)
    assert np.allclose(pair.normaliser.scale[:2], plain.normaliser.scale[:2])
    assert np.allclose(pair.normaliser.scale[2:4] * 4.0, plain.normaliser.scale[2:4])
    for bad in ((1.0,), (1.0, 0.0), (1.0, np.inf)):
        with pytest.raises(ValueError, match="feature_gain"):
            pp.train_cnep(data, n_iters=1, feature_gain=bad, cache_dir=None)
    # noise on the observed pose during training: a different network, the same interface
    noisy = pp.train_cnep(data, n_iters=2, width=16, n_max=2, pose_noise=(0.03, 0.1),
                          cache_dir=None)
    quiet = pp.train_cnep(data, n_iters=2, width=16, n_max=2, cache_dir=None)
    assert not all(torch.equal(a, b) for a, b in zip(noisy.model.parameters(),
                                                    quiet.model.parameters(), strict=True))
    for bad in (-0.1, (0.1,), (0.1, np.inf)):
        with pytest.raises(ValueError, match="pose_noise"):
            pp.train_cnep(data, n_iters=1, pose_noise=bad, cache_dir=None)
    with pytest.raises(TypeError, match="pose_noise"):
        pp.train_cnep(data, n_iters=1, pose_noise=True, cache_dir=None)
    assert pp.train_cnep(data, n_iters=3, seed=0, width=16, n_max=2,
                         cache_dir=tmp_path).context(data.sm[0, 0, :4]) is None
    # gamma reaches the experts: two glass positions, the same observation otherwise
    y = torch.tensor(net.normaliser.transform(data.sm[0, 5]), dtype=torch.float32)
    t0, t1 = torch.full((1, 1, 1), 0.25), torch.full((1, 1, 1), 0.3)
    mask = torch.ones(1, 1, dtype=torch.bool)
    outs = []
    with torch.no_grad():
        for c in ctx[:2]:
            g = torch.tensor(c, dtype=torch.float32).reshape(1, 1, -1)
            outs.append(net.model(t0, y.reshape(1, 1, -1), mask, t1, g, g)[0])
    assert not torch.allclose(outs[0], outs[1])
    ep = pp.run_online(net, data.features, [(0, 2)], n_steps=20)
    assert ep.gates.shape == (20, pp.N_EXPERTS)
    gates = pp.gate_on_demos(net, data)
    assert gates.shape == (4, 20, pp.N_EXPERTS) and np.allclose(gates.sum(-1), 1.0)


def test_restarts_keep_the_first_clean_candidate_and_resume_it_exactly(tmp_path, monkeypatch):
    import torch

    data = pp.pick_place_dataset(1, 20, 4, data_seed=3, cache_dir=tmp_path)
    kw = dict(n_iters=8, seed=2, width=16, n_max=2, gamma="glass")
    once = pp.train_cnep(data, **kw, cache_dir=None)
    assert once.selection is None
    # every candidate passes: the first is kept, and resuming it gives the one-go network
    monkeypatch.setattr(pp, "MIN_GATE_INFORMATION", 0.0)
    kept = pp.train_cnep(data, **kw, restarts=3, check_iters=3, cache_dir=tmp_path)
    assert kept.selection["chosen"] == 2 and len(kept.selection["candidates"]) == 1
    assert kept.selection["check_iters"] == 3
    assert all(torch.equal(a, b) for a, b in zip(kept.model.parameters(),
                                                once.model.parameters(), strict=True))
    # none passes: all three are tried and the one with the highest score continues
    monkeypatch.setattr(pp, "MIN_GATE_INFORMATION", 1.5)
    best = pp.train_cnep(data, **kw, restarts=3, check_iters=3, cache_dir=tmp_path)
    cands = best.selection["candidates"]
    assert [c["seed"] for c in cands] == [2, 2 + pp.RESTART_STRIDE, 2 + 2 * pp.RESTART_STRIDE]
    assert all(0.0 <= c["information"] <= 1.0 for c in cands)
    assert best.selection["chosen"] == max(cands, key=lambda c: c["information"])["seed"]
    # the record comes back with the cached network
    again = pp.train_cnep(data, **kw, restarts=3, check_iters=3, cache_dir=tmp_path)
    assert again.selection == best.selection
    with pytest.raises(ValueError, match="check_iters"):
        pp.train_cnep(data, **kw, restarts=2, check_iters=8, cache_dir=None)
    with pytest.raises(ValueError, match="restarts"):
        pp.train_cnep(data, **kw, restarts=0, cache_dir=None)


def test_committed_full_results_match_the_chapter():
    """The committed full-profile run (3 seeds; 20 single and 10 switching runs per seed): the
    controller closes the gripper at most half as far from the glass as a blind one would, at
    least 3/4 of the switching runs succeed, at least 95 % of the scene changes are followed
    within two frames, every seed's expert map is one-to-one (the restarts), and the claim row
    agrees with its own rule (every scenario >= 80 %, switching >= 80 %, every expert map
    one-to-one)."""
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "results" / "baxter_pick_place.json"
    data = json.loads(path.read_text())
    assert data["experiment"] == "baxter_pick_place" and data["profile"] == "full"
    assert data["seeds"] == [0, 1, 2]
    rows = {(r["method"], r["dataset"], r["metric"]): r for r in data["rows"]}
    close = rows["CNEP-4", "single_runs", "closing_error_mm"]["mean"]
    blind = rows["blind (nominal grasp point)", "single_runs", "closing_error_mm"]["mean"]
    assert close <= 0.5 * blind and close < 1000 * pp.GRASP_TOL_POS
    switch = rows["CNEP-4", "switching_runs", "success_rate"]["mean"]
    assert 0.75 <= switch <= 1.0
    assert rows["CNEP-4", "switching_runs", "switched_fraction"]["mean"] >= 0.95
    assert rows["CNEP-4", "switching_runs", "switch_latency_s"]["mean"] <= 2 * pp.DURATION / 99
    scen = [rows["CNEP-4", f"scenario_{k}", "success_rate"]["mean"] for k in range(4)]
    one_to_one = rows["CNEP-4", "expert_map", "one_to_one"]["mean"]
    assert one_to_one == 1.0
    rule = min(scen) >= 0.8 and switch >= 0.8 and one_to_one == 1.0
    assert rows["CNEP-4", "pick_and_place", "claim"]["mean"] == float(rule)


# ----------------------------------------------------------------------------- run analysis
def _record(n=6, gripper=None, glass=None, pose=None, success=False, grasp="rim",
            target="Hang #1", final_place=None, info=None):
    """A tiny hand-built run record (no simulation)."""
    return pp.Episode(0, np.linspace(0, 1, n), np.zeros((n, 7)),
                      np.zeros((n, 7)) if pose is None else pose,
                      np.ones(n) if gripper is None else np.asarray(gripper, float),
                      np.zeros((n, 7)) if glass is None else glass, [()] * n, target, grasp,
                      final_place, success, info={} if info is None else info)


def test_closing_error_measures_against_the_true_and_the_nominal_grasp_point():
    xy = np.asarray(pp.GLASS_XY) + [0.03, -0.04]
    true = pp.grasp_point(pp.glass_start(xy), "rim")
    nominal = pp.grasp_point(pp.glass_start(), "rim")
    pose = np.tile(true, (6, 1))
    pose[3, :3] += [0.0, 0.0, 0.002]  # closes 2 mm above the true grasp point
    ep = _record(pose=pose, info={"glass_xy": xy.tolist(), "close_step": 3})
    to_true, to_nominal, blind = pp.closing_error(ep, "rim")
    assert np.isclose(to_true, 2.0)
    assert np.isclose(blind, 50.0)  # the 3-4-5 offset of the glass, in mm
    assert np.isclose(to_nominal, 1000 * np.linalg.norm(pose[3, :3] - nominal[:3]))
    never = _record(info={"glass_xy": xy.tolist(), "close_step": None})
    a, b, c = pp.closing_error(never, "rim")
    assert np.isnan(a) and np.isnan(b) and np.isclose(c, 50.0)
    with pytest.raises(TypeError, match="ep must be an Episode"):
        pp.closing_error({"info": {}}, "rim")
    with pytest.raises(ValueError, match="not an online run"):
        pp.closing_error(_record(), "rim")
    with pytest.raises(ValueError, match="grasp"):
        pp.closing_error(ep, "handle")


def test_failure_cause_names_the_first_reason():
    assert pp.failure_cause(_record(success=True)) == "success"
    assert pp.failure_cause(_record(grasp=None)) == "no grasp"
    worst = {"arm": {"depth": 0.001, "step": 2, "pair": ("r_gripper", "hook1")},
             "glass": {"depth": 0.02, "step": 4, "pair": ("glass_bowl", "occupier1_foot")}}
    hit = _record(info={"collision_free": False, "penetration_worst": worst})
    assert pp.failure_cause(hit) == "glass into occupier"
    worst["arm"]["depth"] = 0.05
    assert pp.failure_cause(hit) == "arm into hook"
    worst["arm"]["pair"] = ("r_gripper", "rack")
    assert pp.failure_cause(hit) == "arm into rack"
    clean = {"collision_free": True}
    assert pp.failure_cause(_record(final_place="Put #1", info=clean)) == "not on the target"
    assert pp.failure_cause(_record(final_place="Hang #1", info=clean)) == "other"
    with pytest.raises(TypeError, match="ep"):
        pp.failure_cause(None)
    with pytest.raises(ValueError, match="penetration_worst"):
        pp.failure_cause(_record(info={"collision_free": False}))


def test_release_tilt_reads_the_glass_just_before_the_gripper_opens():
    place = pp.place_pose("Put #1")  # upside down
    glass = np.tile(pp.glass_start(), (6, 1))
    tilted = pp.pose_mul(place, np.r_[0.0, 0.0, 0.0, pp.axis_angle_quat([1, 0, 0],
                                                                        np.deg2rad(12.0))])
    glass[3] = tilted  # the last held step
    ep = _record(gripper=[1, 0, 0, 0, 1, 1], glass=glass, target="Put #1")
    assert np.isclose(pp.release_tilt(ep), 12.0)
    assert pp.release_tilt(_record(gripper=np.ones(6))) is None  # never closed
    assert pp.release_tilt(_record(gripper=[1, 0, 0, 0, 0, 0])) is None  # never opened again
    with pytest.raises(TypeError, match="ep"):
        pp.release_tilt("run")


class _TwoExperts:
    """A stand-in model: expert e predicts ``obs + e``; the gate picks expert 1."""

    def __call__(self, obs_t, obs_y, mask, q_t, obs_gamma=None, query_gamma=None):
        import torch

        mean = torch.stack([obs_y, obs_y + 1.0], dim=1)[:, :, :1]
        self.seen = (float(obs_t), float(q_t))
        return mean, None, torch.tensor([[0.2, 0.8]])


class _Scale:
    def transform(self, y):
        return np.asarray(y, float) / 2.0

    def inverse(self, z):
        return np.asarray(z, float) * 2.0


def test_one_step_prediction_takes_the_argmax_expert_in_original_units():
    model = _TwoExperts()
    net = pp.TrainedCNEP(model, _Scale(), 2, 0.0, 0, 0)
    out = pp.one_step_prediction(net, [4.0, 6.0, 1.0], 0.25, 0.5, np.zeros(2))
    assert np.allclose(out, [6.0, 8.0, 3.0])  # (y / 2 + 1) * 2
    assert np.allclose(model.seen, (0.25, 0.5))
    with pytest.raises(TypeError, match="net must be a TrainedCNEP"):
        pp.one_step_prediction(model, [4.0], 0.0, 0.1, np.zeros(2))


def test_switched_and_placed_and_the_result_rows():
    ok, bad = _record(success=True), _record(success=False)
    runs = [{"seed": 0, "episode": ok, "latency": [2, 3]},
            {"seed": 0, "episode": ok, "latency": [None, 1]},
            {"seed": 1, "episode": bad, "latency": [1, 1]},
            {"seed": 1, "episode": ok, "latency": [4, 0]}]
    assert [pp.switched_and_placed(r) for r in runs] == [True, False, False, True]
    with pytest.raises(TypeError, match="run"):
        pp.switched_and_placed([ok, [1]])
    with pytest.raises(ValueError, match="latency"):
        pp.switched_and_placed({"episode": ok})
    single = {k: [ok, bad, ok, ok] for k in range(4)}  # two runs per seed, seeds 0 and 1
    close_err = np.array([[2.0, 30.0, 31.0], [np.nan, np.nan, 20.0], [4.0, 10.0, 12.0]])
    rows = pp.result_rows(single, runs, close_err, [True, False], [0, 1], dt=0.1, claim=False)
    by = {(r.method, r.dataset, r.metric): r for r in rows}
    assert np.isclose(by["CNEP-4", "switching_runs", "success_rate"].mean, 0.5)
    lat = np.array([2, 3, 1, 1, 1, 4, 0], float)
    row = by["CNEP-4", "switching_runs", "switch_latency_s"]
    assert np.isclose(row.mean, (lat.mean() + 1) * 0.1) and row.n == 7
    assert (row.statistic, row.spread_kind, row.std) == ("bound", "none", 0.0)
    frac = by["CNEP-4", "switching_runs", "switched_fraction"]
    assert np.isclose(frac.mean, 7 / 8) and frac.statistic == "rate"
    assert np.isclose(by["CNEP-4", "scenario_0", "success_rate"].mean, 0.75)
    close = by["CNEP-4", "single_runs", "closing_error_mm"]
    # a median with its interquartile range (not a std around the mean)
    assert np.isclose(close.mean, 3.0) and (close.statistic, close.spread_kind) == ("median",
                                                                                  "iqr")
    assert np.isclose(close.std, 3.5 - 2.5)
    blind = by["blind (nominal grasp point)", "single_runs", "closing_error_mm"]
    assert blind.n == 3 and np.isclose(blind.mean, 20.0) and np.isclose(blind.std, 25.5 - 16)
    assert np.isclose(by["CNEP-4", "expert_map", "one_to_one"].mean, 0.5)
    assert by["CNEP-4", "pick_and_place", "claim"].mean == 0.0
    never = [{"seed": 0, "episode": ok, "latency": [None]}]
    names = [r.metric for r in pp.result_rows(single, never, close_err, [True], [0], dt=0.1,
                                              claim=True)]
    assert "switch_latency_s" not in names
    with pytest.raises(ValueError, match="seeds"):
        pp.result_rows(single, runs, close_err, [], [], dt=0.1, claim=False)
    with pytest.raises(ValueError, match="close_err"):
        pp.result_rows(single, runs, close_err[:, :2], [True], [0], dt=0.1, claim=False)
    with pytest.raises(ValueError, match="block"):
        pp.result_rows(single, runs, close_err, [True] * 3, [0, 1, 2], dt=0.1, claim=False)
