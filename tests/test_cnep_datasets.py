"""Chapter 4's synthetic data sets and their saved via-point tests (thesis Section 4.4)."""

import itertools
import json

import numpy as np
import pytest

from lfdbook.chapters.cnp_from_scratch import bimodal_setup
from lfdbook.data import synthetic
from lfdbook.evaluation import cnep_protocol as cp
from lfdbook.evaluation.protocols import ViaPointTest, close_mode_steps


def rng(seed=0):
    return np.random.default_rng(seed)


# -- generators ---------------------------------------------------------------------------------
def test_unimodal_promp_toy_formula_sizes_and_seeding():
    d = synthetic.unimodal_promp_toy(rng=rng())
    assert (d.n_demos, d.n_steps, d.d_y) == (30, 100, 1)
    np.testing.assert_allclose(d.t, np.linspace(0, 1, 100))
    assert d.labels.tolist() == [0] * 30
    clean = synthetic.unimodal_promp_toy(3, 100, rng=rng(), weight_std=0.0)
    mean = synthetic.unimodal_promp_toy_mode_means(clean.t)
    assert mean.shape == (1, 100)
    np.testing.assert_allclose(clean.Y[:, :, 0], np.repeat(mean, 3, axis=0))
    # hand-computed ends: x = 0 gives -(-0.05); x = 0.99 gives -(0.2 sin 4.95 + 0.2 x^2 + 0.01 x
    # - 0.05)
    assert mean[0, 0] == pytest.approx(0.05)
    x = 0.99
    assert mean[0, -1] == pytest.approx(-(0.2 * np.sin(5 * x) + 0.2 * x**2 + 0.01 * x - 0.05))
    # the draw: one (n, 4) standard normal, scaled by 0.02, on the four features
    eps = rng(5).standard_normal((30, 4))
    x = 0.99 * d.t
    feats = np.stack([np.sin(5 * x), x**2, x, np.ones_like(x)])
    expected = -(np.array(synthetic.PROMP_TOY_WEIGHTS) + 0.02 * eps) @ feats
    np.testing.assert_allclose(synthetic.unimodal_promp_toy(rng=rng(5)).Y[:, :, 0], expected)
    np.testing.assert_array_equal(synthetic.unimodal_promp_toy(rng=rng()).Y, d.Y)
    assert not np.allclose(synthetic.unimodal_promp_toy(rng=rng(1)).Y, d.Y)


@pytest.mark.parametrize("n_modes", [1, 2, 4, 6])
def test_multimodal_shapes_labels_and_clean_modes(n_modes):
    d = synthetic.multimodal_sinusoids(n_modes, 3, 50, rng=rng(), offset_std=0.0)
    assert (d.n_demos, d.n_steps, d.d_y) == (3 * n_modes, 50, 1)
    assert d.labels.tolist() == list(range(n_modes)) * 3
    means = synthetic.multimodal_mode_means(d.t, n_modes)
    assert means.shape == (n_modes, 50)
    np.testing.assert_allclose(d.Y[:, :, 0], means[d.labels])
    cycles, ends = np.array(synthetic.MULTIMODAL_MODES[:n_modes]).T
    np.testing.assert_allclose(means[:, -1], ends, atol=1e-12)  # each ends at its own value
    np.testing.assert_allclose(means[:, 0], (-1.0) ** (2 * cycles) * ends, atol=1e-12)
    np.testing.assert_allclose(cycles, 1 + np.arange(n_modes) / 2)


def test_multimodal_family_is_nested_and_offsets_are_constant():
    t = np.linspace(0, 1, 200)
    np.testing.assert_array_equal(synthetic.multimodal_mode_means(t, 2),
                                  synthetic.multimodal_mode_means(t, 6)[:2])
    np.testing.assert_allclose(synthetic.multimodal_mode_means(t, 1)[0], np.sin(
        2 * np.pi * (t - 1) + np.arcsin(0.9)))
    d = synthetic.multimodal_sinusoids(rng=rng(3))
    assert (d.n_demos, d.n_steps) == (128, 200)
    offset = d.Y[:, :, 0] - synthetic.multimodal_mode_means(d.t, 4)[d.labels]
    np.testing.assert_allclose(offset, offset[:, :1].repeat(200, axis=1), atol=1e-12)
    np.testing.assert_allclose(offset[:, 0], 0.05 * rng(3).standard_normal(128))
    np.testing.assert_array_equal(synthetic.multimodal_sinusoids(rng=rng(3)).Y, d.Y)
    assert not np.allclose(synthetic.multimodal_sinusoids(rng=rng(4)).Y, d.Y)


def test_intersecting_trajectories_cross_each_other():
    d = synthetic.intersecting_trajectories(rng=rng())
    assert (d.n_demos, d.n_steps, d.d_y) == (4, 200, 1) and d.labels.tolist() == [0, 1, 2, 3]
    np.testing.assert_allclose(d.Y[:, 0, 0], [-1, 1, 0.6, -0.6])
    np.testing.assert_allclose(d.Y[:, -1, 0], [1, -1, 0.6, -0.6])
    np.testing.assert_allclose(d.Y[:, :, 0], synthetic.intersecting_mode_means(d.t))
    means = synthetic.intersecting_mode_means(np.array([0.25, 0.5, 0.75]))
    np.testing.assert_allclose(means[0, 1], means[1, 1])  # the ramps cross at t = 0.5
    np.testing.assert_allclose(means[2, [0, 2]], means[3, [0, 2]], atol=1e-12)  # waves
    inner = (d.t > 0.05) & (d.t < 0.95)
    for a, b in itertools.combinations(range(4), 2):
        gap = (d.Y[a, inner, 0] - d.Y[b, inner, 0])
        assert np.any(np.diff(np.sign(gap)) != 0), (a, b)  # every pair crosses inside
    noisy = synthetic.intersecting_trajectories(3, 50, rng=rng(1), offset_std=0.1)
    assert noisy.n_demos == 12
    np.testing.assert_array_equal(
        noisy.Y, synthetic.intersecting_trajectories(3, 50, rng=rng(1), offset_std=0.1).Y)
    assert not np.allclose(
        noisy.Y, synthetic.intersecting_trajectories(3, 50, rng=rng(2), offset_std=0.1).Y)


def test_two_demo_bimodal_is_one_above_one_below():
    d = synthetic.two_demo_bimodal()
    assert (d.n_demos, d.n_steps, d.d_y) == (2, 200, 1) and d.labels.tolist() == [0, 1]
    y = d.Y[:, :, 0]
    np.testing.assert_allclose(y[0], -y[1])  # mirror images: their mean is the line y = 0
    np.testing.assert_allclose(y[:, 0], [0.25, -0.25])
    np.testing.assert_allclose(y[:, -1], [0, 0], atol=1e-12)
    assert synthetic.two_demo_bimodal_mode_means([0.5])[0, 0] == pytest.approx(1.125)
    assert np.all(y[0, 1:-1] > 0) and np.all(y[1, 1:-1] < 0)
    np.testing.assert_allclose(y, synthetic.two_demo_bimodal_mode_means(d.t))


def test_every_pair_of_modes_comes_close_in_the_interior():
    t = np.linspace(0, 1, 200)
    for n_modes in range(2, 7):
        means = synthetic.multimodal_mode_means(t, n_modes)
        assert cp.close_mode_pairs(means, t) == list(itertools.combinations(range(n_modes), 2))
    assert cp.close_mode_pairs(synthetic.bimodal_mode_means(t), t) == [(0, 1)]
    assert len(cp.close_mode_pairs(synthetic.intersecting_mode_means(t), t)) == 6
    for name in ("bimodal", "multimodal", "modes_2", "modes_4", "modes_6"):
        train, _ = cp.cnep_dataset(name)
        steps = close_mode_steps(cp.CNEP_DATASETS[name].mode_means(train.t), train.t, 0.2)
        assert len(steps) > 0 and np.all((train.t[steps] > 0.05) & (train.t[steps] < 0.95))
    # far-apart modes are not a pair
    assert cp.close_mode_pairs(np.stack([np.zeros(10), np.ones(10), np.zeros(10) + 0.1]),
                               np.linspace(0, 1, 10)) == [(0, 2)]


@pytest.mark.parametrize("call", [
    lambda: synthetic.multimodal_sinusoids(0, rng=rng()),
    lambda: synthetic.multimodal_sinusoids(7, rng=rng()),
    lambda: synthetic.multimodal_mode_means(np.linspace(0, 1, 5), 7),
    lambda: synthetic.multimodal_sinusoids(2, rng=rng(), offset_std=-0.1),
    lambda: synthetic.unimodal_promp_toy(0, rng=rng()),
    lambda: synthetic.unimodal_promp_toy(rng=rng(), weight_std=float("nan")),
    lambda: synthetic.intersecting_trajectories(0, rng=rng()),
    lambda: synthetic.two_demo_bimodal(1),
    lambda: synthetic.intersecting_mode_means([0.1, float("nan")]),
    lambda: synthetic.two_demo_bimodal_mode_means(np.zeros((2, 2))),
    lambda: synthetic.unimodal_promp_toy_mode_means([]),
])
def test_bad_values_raise_value_error(call):
    with pytest.raises(ValueError):
        call()


@pytest.mark.parametrize("call", [
    lambda: synthetic.multimodal_sinusoids(rng=0),
    lambda: synthetic.multimodal_sinusoids(rng=np.random.RandomState(0)),  # noqa: NPY002
    lambda: synthetic.unimodal_promp_toy(rng=None),
    lambda: synthetic.intersecting_trajectories(rng=42),
    lambda: synthetic.multimodal_sinusoids(2.0, rng=rng()),
    lambda: synthetic.multimodal_mode_means([0.5], n_modes=True),
    lambda: synthetic.two_demo_bimodal("200"),
    lambda: synthetic.intersecting_mode_means(["a", "b"]),
])
def test_bad_types_raise_type_error(call):
    with pytest.raises(TypeError):
        call()


def test_rng_error_names_the_argument():
    with pytest.raises(TypeError, match="rng must be a numpy.random.Generator"):
        synthetic.multimodal_sinusoids(rng=0)
    with pytest.raises(ValueError, match="n_modes must be at most 6"):
        synthetic.multimodal_sinusoids(7, rng=rng())


# -- the protocol -------------------------------------------------------------------------------
SIZES = {"unimodal": (24, 6, 100), "bimodal": (128, 32, 200), "multimodal": (104, 24, 200),
         "modes_2": (52, 12, 200), "modes_4": (104, 24, 200), "modes_6": (156, 36, 200)}


def test_dataset_names_sizes_and_seeded_splits():
    assert set(cp.CNEP_DATASETS) == set(SIZES)
    for name, (n_train, n_val, n_steps) in SIZES.items():
        train, val = cp.cnep_dataset(name)
        assert (len(train), len(val), train.n_steps) == (n_train, n_val, n_steps), name
        assert np.bincount(val.labels).tolist() == [n_val // len(np.unique(train.labels))] * len(
            np.unique(train.labels))
        again, _ = cp.cnep_dataset(name)
        np.testing.assert_array_equal(again.Y, train.Y)
    np.testing.assert_array_equal(cp.cnep_dataset("multimodal")[0].Y,
                                  cp.cnep_dataset("modes_4")[0].Y)
    with pytest.raises(ValueError, match="unknown data set"):
        cp.cnep_dataset("trimodal")


def test_bimodal_tests_match_the_core_chapter_setup():
    train, val, tests = bimodal_setup()
    ours_train, ours_val = cp.cnep_dataset("bimodal")
    np.testing.assert_array_equal(ours_train.Y, train.Y)
    np.testing.assert_array_equal(ours_val.Y, val.Y)
    assert cp.tests_equal(cp.tests_for("bimodal"), tests, atol=0)


@pytest.mark.parametrize("name", sorted(SIZES))
def test_saved_tests_equal_regenerated_and_lie_on_the_training_set(name):
    assert cp.check_saved_tests(name) == cp.DATA_DIR / f"{name}_tests.json"
    tests = cp.tests_for(name)
    assert len(tests) == 50 and cp.tests_equal(tests, cp.make_tests(name))
    train, _ = cp.cnep_dataset(name)
    means = cp.CNEP_DATASETS[name].mode_means(train.t)
    for test in tests:
        idx = np.searchsorted(train.t, test.obs_t)
        np.testing.assert_array_equal(train.t[idx], test.obs_t)
        # on a demonstration (to rounding: numpy's sin may differ by an ulp between CPUs)
        np.testing.assert_allclose(train.Y[test.demo, idx], test.obs_y, rtol=0, atol=1e-12)
        assert idx[1] == train.n_steps - 1 and 0.05 < test.obs_t[0] < 0.95
        if len(means) > 1:  # its own mode is within the threshold of another one there
            own = train.labels[test.demo]
            gaps = np.abs(np.delete(means, own, axis=0)[:, idx[0]] - means[own, idx[0]])
            assert gaps.min() < cp.CLOSE_THRESHOLD


def test_make_tests_seeding_and_arguments():
    a = cp.make_tests("modes_4", 10, seed=2)
    assert cp.tests_equal(a, cp.make_tests("modes_4", 10, seed=2), atol=0)
    assert not cp.tests_equal(a, cp.make_tests("modes_4", 10, seed=3))
    assert cp.tests_equal(cp.make_tests("unimodal", 5), cp.tests_for("unimodal")[:5], atol=0)
    with pytest.raises(ValueError, match="n_tests"):
        cp.make_tests("bimodal", 0)
    with pytest.raises(TypeError, match="seed"):
        cp.make_tests("bimodal", seed=1.5)


# -- the files ----------------------------------------------------------------------------------
def test_save_load_round_trip_is_exact(tmp_path):
    tests = cp.make_tests("modes_6", 7)
    path = cp.save_tests(tests, tmp_path / "sub" / "t.json", dataset="modes_6", seed=1)
    assert cp.tests_equal(cp.load_tests(path), tests, atol=0)
    with pytest.raises(TypeError, match="ViaPointTest"):
        cp.save_tests([{"demo": 0}], tmp_path / "x.json")
    with pytest.raises(TypeError, match="ViaPointTest"):
        cp.save_tests([], tmp_path / "x.json")


def _valid(tmp_path):
    path = cp.save_tests(cp.make_tests("bimodal", 3), tmp_path / "ok.json", dataset="bimodal",
                         seed=1)
    return json.loads(path.read_text())


def _corrupt_cases():
    def set_test(key, value, i=0):
        def edit(data):
            data["tests"][i][key] = value
        return edit

    def set_head(key, value):
        def edit(data):
            data[key] = value
        return edit

    def drop_test(data):
        data["tests"].pop()

    return {
        "wrong format": set_head("format", "something-else"),
        "wrong version": set_head("format_version", 99),
        "n mismatch": drop_test,
        "no tests": set_head("tests", []),
        "negative demo": set_test("demo", -1),
        "float demo": set_test("demo", 1.5),
        "text times": set_test("obs_t", ["a", "b"]),
        "nan value": set_test("obs_y", [[float("nan")], [0.0]]),
        "ragged values": set_test("obs_y", [[0.1, 0.2], [0.3]]),
        "flat values": set_test("obs_y", [0.1, 0.2]),
        "length mismatch": set_test("obs_y", [[0.1]]),
        "times outside [0, 1]": set_test("obs_t", [0.5, 2.0]),
        "decreasing times": set_test("obs_t", [1.0, 0.5]),
        "extra key": set_test("extra", 1),
    }


@pytest.mark.parametrize("case", sorted(_corrupt_cases()))
def test_corrupt_files_raise_value_error_naming_the_file(tmp_path, case):
    data = _valid(tmp_path)
    _corrupt_cases()[case](data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="bad.json"):
        cp.load_tests(path)


def test_unreadable_and_drifted_files_are_caught(tmp_path):
    garbage = tmp_path / "garbage.json"
    garbage.write_text('{"format": "lfdbook-via-point-tests", "tests": [')
    with pytest.raises(ValueError, match="garbage.json"):
        cp.load_tests(garbage)
    with pytest.raises(FileNotFoundError, match="missing.json"):
        cp.load_tests(tmp_path / "missing.json")
    # a file that loads but no longer matches the generator
    tests = cp.make_tests("modes_2")
    moved = [ViaPointTest(s.demo, s.obs_t, s.obs_y + (i == 7) * 1e-6)
             for i, s in enumerate(tests)]
    cp.save_tests(moved, cp.tests_path("modes_2", tmp_path), dataset="modes_2", seed=1)
    with pytest.raises(ValueError, match="differ"):
        cp.check_saved_tests("modes_2", tmp_path)
    cp.save_tests(tests, cp.tests_path("modes_2", tmp_path), dataset="modes_2", seed=9)
    with pytest.raises(ValueError, match="header"):
        cp.check_saved_tests("modes_2", tmp_path)
    cp.save_tests(tests, cp.tests_path("modes_2", tmp_path), dataset="modes_2", seed=1)
    assert cp.check_saved_tests("modes_2", tmp_path) == tmp_path / "modes_2_tests.json"
