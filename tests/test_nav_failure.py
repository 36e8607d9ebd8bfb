"""Failure Prediction Module: detectors, ROC AUC, SafeController (thesis 3.2.3-4); the hysteresis
itself is tested in test_nav_arbiter.py."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from lfdbook.nav import failure as fl
from lfdbook.nav.arbiter import Hysteresis, count_switches
from lfdbook.nav.demonstrations import local_features_from_observation
from lfdbook.nav.sfm import SFMController
from lfdbook.nav.world import Scenario, SocialNavEnv, rollout


def goal_rows(n, rng, shift=(0.0, 0.0)):
    """Toy rows: the goal varies (2-D Gaussian), the pedestrian stays put."""
    x = np.zeros((n, 5))
    x[:, 0:2] = rng.normal(size=(n, 2)) + shift
    x[:, 2:4] = (1.0, 0.5)
    x[:, 4] = 1.0
    return x


def two_mode_rows(n, rng, gap=False):
    """Toy rows: the pedestrian in one of two clusters at dx = +-3 m (or in the gap between)."""
    x = np.zeros((n, 5))
    x[:, 0:2] = (3.0, 1.0)
    x[:, 2] = rng.uniform(-1, 1, n) if gap else rng.choice([-3.0, 3.0], n) + 0.3 * rng.normal(
        size=n)
    x[:, 3] = 0.3 * rng.normal(size=n)
    x[:, 4] = 1.0
    return x


def small_rnd(seed=0, **kw):
    return fl.RNDDetector(inputs="raw", hidden=(64, 64, 64), out_dim=16, lr=1e-3, seed=seed,
                          **kw)


@pytest.fixture(scope="module")
def toy_rnd():
    rng = np.random.default_rng(0)
    det = small_rnd()
    near, far = goal_rows(500, rng), goal_rows(500, rng, (6.0, 0.0))
    before = det.score(near).mean(), det.score(far).mean()
    det.fit(goal_rows(4000, rng), 300, progress=False, calibration_rows=goal_rows(2000, rng))
    return det, near, far, before


# -- ROC AUC ----------------------------------------------------------------------------------

def test_roc_auc_hand_cases():
    assert fl.roc_auc([0, 1, 2], [3, 4]) == 1.0
    assert fl.roc_auc([3, 4], [0, 1, 2]) == 0.0
    assert fl.roc_auc([1, 1, 1], [1, 1]) == 0.5
    # one tie out of four pairs: (1 + 1 + 0.5 + 0) / 4
    assert fl.roc_auc([0, 2], [2, 3]) == pytest.approx(0.875)
    assert fl.roc_auc([0.0, 1.0], [np.inf]) == 1.0


def test_roc_curve_trapezoid_matches_rank_auc():
    rng = np.random.default_rng(3)
    a = rng.integers(0, 6, 300).astype(float)  # many ties
    b = rng.integers(2, 9, 200).astype(float)
    fpr, tpr, thr = fl.roc_curve(a, b)
    assert fpr[0] == tpr[0] == 0 and fpr[-1] == tpr[-1] == 1
    assert np.all(np.diff(fpr) >= 0) and np.all(np.diff(tpr) >= 0)
    area = float(np.sum(np.diff(fpr) * (tpr[1:] + tpr[:-1]) / 2))
    assert area == pytest.approx(fl.roc_auc(a, b), abs=1e-12)
    # brute force over all pairs
    diff = b[None, :] - a[:, None]
    assert fl.roc_auc(a, b) == pytest.approx(((diff > 0) + 0.5 * (diff == 0)).mean())


def test_roc_auc_bad_inputs():
    with pytest.raises(ValueError, match="scores_in"):
        fl.roc_auc([], [1.0])
    with pytest.raises(ValueError, match="scores_out"):
        fl.roc_auc([1.0], [np.nan])
    with pytest.raises(TypeError, match="scores_in"):
        fl.roc_auc(["a"], [1.0])


# -- detectors --------------------------------------------------------------------------------

def test_rnd_novelty_falls_with_training_and_grows_away_from_data(toy_rnd):
    det, near, far, (near0, far0) = toy_rnd
    near1 = det.score(near).mean()
    assert near1 < 0.01 * near0  # real run: 5.5e-6 from 3.1e-2
    assert det.history["loss"][-1] < 0.2 * det.history["loss"][0]
    assert det.score(far).mean() > 50 * near1  # real run: ~450x
    assert fl.roc_auc(det.score(near), det.score(far)) > 0.99
    # calibrated: about 1 % of fresh in-distribution rows raise an alarm
    fresh = goal_rows(4000, np.random.default_rng(9))
    assert 0.002 < det.is_ood(fresh).mean() < 0.03


def test_rnd_scores_single_row_like_batch(toy_rnd):
    det, near, _, _ = toy_rnd
    batch = det.score(near[:5])
    one = det.score(near[2])
    assert isinstance(one, float) and one == pytest.approx(batch[2], rel=1e-5)
    assert isinstance(det.is_ood(near[0]), bool)
    assert det.is_ood(near[:3]).shape == (3,)


def test_rnd_empty_slot_is_out_of_distribution_when_never_seen(toy_rnd):
    det, near, _, _ = toy_rnd
    empty = near[:20].copy()
    empty[:, 2:] = 0.0
    assert det.score(empty).min() > 1e3 * det.threshold


def test_gan_discriminator_separates_a_toy_gap():
    # the generator maps one Gaussian onto two clusters and has to cross the gap between them,
    # so the discriminator learns that the gap is fake (seed 0: AUC 1.0; the GAN is unstable
    # and some seeds do far worse, which is the thesis' reason to prefer RND)
    rng = np.random.default_rng(0)
    det = fl.GANDetector(hidden=(64, 64), noise_dim=8, lr=3e-4, seed=0)
    det.fit(two_mode_rows(4000, rng), 1500, progress=False)
    auc = fl.roc_auc(det.score(two_mode_rows(500, rng)), det.score(two_mode_rows(500, rng, True)))
    assert auc > 0.9
    assert det.empty_slot_score == math.inf  # no empty rows in training
    p = det.discriminator_probability(two_mode_rows(10, rng))
    assert p.shape == (10,) and np.all((p > 0) & (p < 1))
    assert det.sample(7).shape == (7, 2)


def test_gan_empty_rows_score_zero_when_seen_in_training():
    rng = np.random.default_rng(1)
    rows = two_mode_rows(600, rng)
    rows[:100, 2:] = 0.0  # nobody within sensor range
    det = fl.GANDetector(hidden=(16, 16), noise_dim=4, seed=0).fit(rows, 20, progress=False)
    assert det.empty_slot_score == 0.0
    s = det.score(rows[:150])
    assert np.all(s[:100] == 0.0) and np.all(np.isfinite(s[100:]))


def test_polar_inputs_and_feature_names():
    rows = np.array([[1.0, 2.0, 0.0, 2.0, 1.0], [1.0, 2.0, 0.0, 0.0, 0.0]])
    f = fl._features(rows, "goal+ped", "polar")
    assert fl.feature_names("goal+ped", "polar") == ["goal_dx", "goal_dy", "cos_bearing",
                                                     "sin_bearing", "log_r", "ped_mask"]
    np.testing.assert_allclose(f[0], [1, 2, 0, 1, math.log(2), 1])
    np.testing.assert_allclose(f[1], [1, 2, 0, 0, 0, 0])
    assert fl._features(rows[:1], "ped", "raw").tolist() == [[0.0, 2.0]]


def test_determinism_same_seed_same_scores():
    rng = np.random.default_rng(0)
    rows, probe = goal_rows(1000, rng), goal_rows(50, rng, (2.0, 0.0))
    s = [small_rnd(seed).fit(rows, 30, progress=False).score(probe) for seed in (0, 0, 1)]
    np.testing.assert_array_equal(s[0], s[1])
    assert not np.allclose(s[0], s[2])
    g = [fl.GANDetector(hidden=(16, 16), seed=0).fit(rows, 30, progress=False).score(probe)
         for _ in range(2)]
    np.testing.assert_array_equal(g[0], g[1])


# -- persistence ------------------------------------------------------------------------------

def test_save_load_round_trip(tmp_path, toy_rnd):
    det, near, _, _ = toy_rnd
    pt = fl.save_detector(tmp_path / "rnd", det)
    assert pt.name == "rnd.pt" and (tmp_path / "rnd.json").exists()
    back = fl.load_detector(tmp_path / "rnd")
    assert isinstance(back, fl.RNDDetector) and back.threshold == det.threshold
    np.testing.assert_allclose(back.score(near), det.score(near), rtol=1e-6)
    gan = fl.GANDetector(hidden=(16, 16), seed=2).fit(near, 10, progress=False)
    fl.save_detector(tmp_path / "gan.pt", gan)
    back = fl.load_detector(tmp_path / "gan.json")
    np.testing.assert_array_equal(back.score(near), gan.score(near))
    assert back.config() == gan.config()


def test_load_errors(tmp_path, toy_rnd):
    det = toy_rnd[0]
    with pytest.raises(FileNotFoundError):
        fl.load_detector(tmp_path / "missing")
    fl.save_detector(tmp_path / "a", det)
    (tmp_path / "a.pt").write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="corrupt"):
        fl.load_detector(tmp_path / "a")
    fl.save_detector(tmp_path / "b", det)
    meta = json.loads((tmp_path / "b.json").read_text())
    meta["config"]["hidden"] = [32, 32, 32]
    (tmp_path / "b.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="do not match"):
        fl.load_detector(tmp_path / "b")
    (tmp_path / "b.json").write_text("{")
    with pytest.raises(ValueError, match="corrupt"):
        fl.load_detector(tmp_path / "b")
    with pytest.raises(TypeError, match="detector"):
        fl.save_detector(tmp_path / "c", object())


def test_trained_detector_caches(tmp_path):
    rows = goal_rows(2000, np.random.default_rng(0))
    a = fl.trained_detector("gan", "smoke", seed=0, rows=rows, cache_dir=tmp_path,
                            progress=False, hidden=(16, 16))
    (entry,) = tmp_path.iterdir()
    assert entry.name.startswith("failure-gan-")
    assert sorted(p.name for p in entry.iterdir()) == ["detector.json", "detector.pt",
                                                        "key.json"]
    b = fl.trained_detector("gan", "smoke", seed=0, rows=rows, cache_dir=tmp_path,
                            progress=False, hidden=(16, 16))
    np.testing.assert_array_equal(a.score(rows[:20]), b.score(rows[:20]))
    assert a.threshold == b.threshold and math.isfinite(a.threshold)
    assert fl.train_settings("rnd", "full")["n_iters"] > fl.train_settings("rnd", "quick")[
        "n_iters"]


# -- arbitration ------------------------------------------------------------------------------

class NearDetector:
    """Hand-made detector: a pedestrian within 1.5 m is out of distribution."""

    threshold = 0.5

    def score(self, row):
        return float(row[4] > 0 and math.hypot(row[2], row[3]) < 1.5)


def test_safe_controller_switches_to_fallback_near_people():
    env = SocialNavEnv()
    sc = Scenario(start=(0.0, -4.0), goal=(0.0, 4.0), ped_pos=[(0.1, 0.0)], ped_goals=[(0.1, 0.0)],
                  ped_static=[True], ped_speed=[0.0])
    straight = rollout(env, fl.StraightLineController(), sc)
    assert straight.collision  # the primary alone runs into the person
    safe = fl.SafeController(fl.StraightLineController(), SFMController.for_env(env),
                             NearDetector(), hysteresis=Hysteresis(0.5, 0.5, hold_steps=5))
    ep = rollout(env, safe, sc)
    assert not ep.collision and ep.success
    assert 0 < safe.fallback_steps < ep.num_steps
    assert safe.switches >= 2 and safe.switches % 2 == 0  # handed over and back
    d = np.hypot(*(ep.peds[:-1, 0] - ep.robot[:-1]).T)
    near = d < 1.5
    # the fallback drives on every step within 1.5 m, and otherwise only during the 5 calm
    # steps that follow one
    first = int(np.argmax(near))
    assert safe.active[first] and not safe.active[:first].any()
    assert np.all(safe.active[near])
    recent = np.array([near[max(0, t - 5):t + 1].any() for t in range(near.size)])
    assert np.all(recent[safe.active])
    assert len(safe.log) == ep.num_steps and safe.scores.shape == (ep.num_steps,)
    # the arbiter's record of hand-overs is the one count
    assert safe.switches == count_switches(safe.active) == len(safe.arbiter.switch_steps)
    assert safe.arbiter.switch_steps[0] == first
    safe.reset()
    assert safe.log == [] and safe.fallback_steps == 0 and safe.switches == 0


def test_safe_controller_default_features_and_bad_arguments():
    env = SocialNavEnv()
    obs, _ = env.reset(seed=0)
    row = fl.row_from_observation(obs)
    want = local_features_from_observation(obs, 1, include_ped_velocity=False)
    if math.hypot(want[2], want[3]) > fl.SENSOR_RANGE:
        want[2:] = 0.0
    np.testing.assert_array_equal(row, want)
    default = fl.SafeController(SFMController(), SFMController(), NearDetector())
    assert (default.hysteresis.on, default.hysteresis.off, default.hysteresis.hold_steps) == (
        0.5, 0.25, 10)
    assert default.hysteresis is default.arbiter.hysteresis
    assert default.features is fl.row_from_observation
    with pytest.raises(TypeError, match="primary"):
        fl.SafeController(3, SFMController(), NearDetector())
    with pytest.raises(TypeError, match="detector"):
        fl.SafeController(SFMController(), SFMController(), object())
    with pytest.raises(TypeError, match="hysteresis"):
        fl.SafeController(SFMController(), SFMController(), NearDetector(), hysteresis=1.0)
    with pytest.raises(ValueError, match="obs"):
        fl.row_from_observation(np.zeros(10))


def test_sensor_range_matches_local_controller():
    lc = pytest.importorskip("lfdbook.nav.local_controller")
    assert lc.SENSOR_RANGE == fl.SENSOR_RANGE


# -- evaluation sets --------------------------------------------------------------------------

def test_ood_sets_are_where_they_claim():
    ref = goal_rows(200, np.random.default_rng(0))
    close = fl.close_pedestrian_rows(ref, 300, seed=1)
    r = np.hypot(close[:, 2], close[:, 3])
    assert r.min() >= fl.COLLISION_DISTANCE and r.max() <= 0.6 and np.all(close[:, 4] == 1)
    far = fl.far_goal_rows(ref, 300, seed=1)
    g = np.hypot(far[:, 0], far[:, 1])
    assert g.min() >= 15 and g.max() <= 25
    np.testing.assert_array_equal(far[:, 2:], ref[:1, 2:].repeat(300, 0))
    np.testing.assert_array_equal(fl.close_pedestrian_rows(ref, 10, seed=4),
                                  fl.close_pedestrian_rows(ref, 10, seed=4))
    sc = Scenario(start=(0.0, -4.0), goal=(0.0, 4.0), ped_pos=[(0.1, 0.0)], ped_goals=[(0.1, 0.0)],
                  ped_static=[True], ped_speed=[0.0])
    rows, eps = fl.cluttered_rows(fl.StraightLineController(0.5), [sc])
    assert rows.shape[0] >= 1 and len(eps) == 1
    assert np.all(np.hypot(rows[:, 2], rows[:, 3]) < 0.5)


def test_bad_inputs_name_the_argument(toy_rnd):
    det = toy_rnd[0]
    with pytest.raises(ValueError, match="rows"):
        det.score(np.zeros((3, 4)))
    with pytest.raises(TypeError, match="rows"):
        det.score([["a"] * 5])
    with pytest.raises(ValueError, match="rows"):
        det.score(np.full(5, np.nan))
    with pytest.raises(ValueError, match="false_alarm"):
        det.calibrate(toy_rnd[1], false_alarm=1.5)
    with pytest.raises(ValueError, match="kind"):
        fl.trained_detector("svm", "smoke")
    with pytest.raises(TypeError, match="kind"):
        fl.build_detector(3)
    with pytest.raises(ValueError, match="inputs"):
        fl.build_detector("rnd", inputs="cartesian")
    with pytest.raises(ValueError, match="PROFILE"):
        fl.trained_detector("rnd", "fast")
    with pytest.raises(TypeError, match="n_iters"):
        small_rnd().fit(toy_rnd[1], 2.5)
    with pytest.raises(ValueError, match="distance"):
        fl.close_pedestrian_rows(toy_rnd[1], distance=(0.6, 0.4))
    with pytest.raises(ValueError, match="seed"):
        fl.held_out_rows(seed=0)
    with pytest.raises(TypeError, match="controller"):
        fl.cluttered_rows(None, [])
