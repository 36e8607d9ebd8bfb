"""lfdbook.chapters.expert_count: effective-expert measures, pruning, data and one small
mechanism run."""

import numpy as np
import pytest
import torch

from lfdbook.chapters import expert_count as ec
from lfdbook.evaluation import cnep_protocol
from lfdbook.models.cnep import CNEP

# -- measures on hand-made gates ------------------------------------------------------------------
GATE = np.array([[0.60, 0.00, 0.20, 0.20],
                 [0.55, 0.05, 0.20, 0.20],
                 [0.00, 0.60, 0.20, 0.20],
                 [0.05, 0.55, 0.20, 0.20]])


def test_usage_and_perplexity_by_hand():
    np.testing.assert_allclose(ec.batch_usage(GATE), [0.3, 0.3, 0.2, 0.2])
    h = -(2 * 0.3 * np.log(0.3) + 2 * 0.2 * np.log(0.2))
    assert ec.usage_perplexity(ec.batch_usage(GATE)) == pytest.approx(np.exp(h))
    assert ec.usage_perplexity(np.full(5, 0.2)) == pytest.approx(5.0)
    assert ec.usage_perplexity([0.0, 1.0, 0.0]) == pytest.approx(1.0)
    assert ec.usage_perplexity([0.5, 0.5, 0.0, 0.0]) == pytest.approx(2.0)


def test_counts_shares_and_thresholds_by_hand():
    np.testing.assert_array_equal(ec.argmax_counts(GATE), [2, 2, 0, 0])
    np.testing.assert_allclose(ec.win_shares(GATE), [0.5, 0.5, 0, 0])
    assert ec.experts_above([0.3, 0.3, 0.2, 0.2], 0.25) == 2
    assert ec.experts_above([0.3, 0.3, 0.2, 0.2], 0.2) == 4  # "at least tau"
    m = ec.effective_experts(GATE, tau=0.1)
    assert (m["usage_above"], m["winners"], m["winners_above"]) == (4, 2, 2)
    assert m["win_perplexity"] == pytest.approx(2.0)
    one_hot = np.eye(3)[[0, 1, 1, 2]]
    assert ec.effective_experts(one_hot, 0.3)["ind_entropy"] == pytest.approx(0.0)
    assert ec.effective_experts(one_hot, 0.3)["winners_above"] == 1  # shares .25/.5/.25


def test_keep_by_share_and_choose_tau():
    np.testing.assert_array_equal(ec.keep_by_share([0.5, 0.02, 0.48], 0.05), [0, 2])
    np.testing.assert_array_equal(ec.keep_by_share([0.3, 0.4, 0.3], 0.9), [1])  # never empty
    shares = [np.array([0.5, 0.45, 0.05, 0.0]), np.array([0.6, 0.3, 0.08, 0.02])]
    tau, err = ec.choose_tau(shares, 2, grid=(0.01, 0.04, 0.06, 0.09, 0.2, 0.35, 0.5))
    # 2 kept for tau in (0.08, 0.3]: errors 0 at 0.09 and 0.2, median of those is 0.09
    np.testing.assert_allclose(err, [1.5, 1.0, 0.5, 0.0, 0.0, 0.5, 1.0])
    assert tau == 0.09


@pytest.mark.parametrize("bad,exc", [
    (np.array([0.5, 0.5]), ValueError),               # not (B, K)
    (np.array([[0.5, 0.6]]), ValueError),             # a row that does not sum to 1
    (np.array([[1.5, -0.5]]), ValueError),            # negative
    (np.array([[np.nan, 1.0]]), ValueError),
    (np.zeros((0, 3)), ValueError),
    ([["a", "b"]], TypeError),
])
def test_bad_gates(bad, exc):
    with pytest.raises(exc, match="gate"):
        ec.effective_experts(bad, 0.1)


def test_bad_usage_tau_keep_and_specs():
    with pytest.raises(ValueError, match="usage"):
        ec.usage_perplexity([0.5, 0.2])
    with pytest.raises(ValueError, match="tau"):
        ec.experts_above([0.5, 0.5], 0.0)
    with pytest.raises(ValueError, match="tau"):
        ec.keep_by_share([0.5, 0.5], 1.5)
    with pytest.raises(TypeError, match="tau"):
        ec.experts_above([0.5, 0.5], "0.1")
    with pytest.raises(ValueError, match="n_modes"):
        ec.mode_split(7)
    with pytest.raises(ValueError, match="split"):
        ec.mode_tests(2, "test")
    with pytest.raises(ValueError, match="unknown keys"):
        ec.check_spec({"n_modes": 2, "n_experts": 8, "seed": 0, "n_iters": 5,
                       "batch_scale": 1.0, "lr": 1})
    with pytest.raises(ValueError, match="both"):
        ec.check_spec({"n_modes": 2, "n_experts": 8, "seed": 0, "n_iters": 5,
                       "batch_scale": 1.0, "keep": [0]})
    with pytest.raises(TypeError, match="spec"):
        ec.check_spec([1, 2])
    with pytest.raises(ValueError, match="not in keep"):
        ec.keep_after_merge([0, 1, 2], [(5, 0.0)], 0.1)
    with pytest.raises(TypeError, match="rng"):
        ec.pair_tests(ec.heldout_demos(2), [[0.0]], 3, rng=None)


# -- pruning on a hand-set CNEP -------------------------------------------------------------------
def _small_cnep(k=3):
    torch.manual_seed(0)
    return CNEP(d_y=1, n_experts=k, encoder_widths=(16,), latent_dim=8,
                decoder_widths=(16,)).eval()


def test_pruning_removes_an_unused_expert_and_keeps_the_rest_unchanged():
    model = _small_cnep()
    with torch.no_grad():  # expert 1 is never chosen: a large negative gate bias
        model.gate.bias.copy_(torch.tensor([0.0, -20.0, 0.0]))
    rng = np.random.default_rng(0)
    obs_t = np.sort(rng.uniform(0, 1, (12, 3)), axis=1)
    obs_y = rng.normal(size=(12, 3, 1))
    query_t = np.tile(np.linspace(0, 1, 20), (12, 1))
    before = model.predict(obs_t, obs_y, query_t)
    keep = ec.keep_by_share(ec.batch_usage(before.gate), tau=0.05)
    np.testing.assert_array_equal(keep, [0, 2])
    pruned = ec.prune_experts(model, keep)
    assert pruned.n_experts == 2 and model.n_experts == 3  # the original is untouched
    after = pruned.predict(obs_t, obs_y, query_t)
    g = before.gate[:, keep]
    np.testing.assert_allclose(after.gate, g / g.sum(axis=1, keepdims=True), atol=1e-6)
    # the kept experts compute exactly what they computed before
    args = [torch.as_tensor(a, dtype=torch.float32) for a in
            (obs_t[..., None], obs_y, np.ones((12, 3), bool), query_t[..., None])]
    args[2] = args[2].bool()
    with torch.no_grad():
        mean0, std0, _ = model(*args)
        mean1, std1, _ = pruned(*args)
    torch.testing.assert_close(mean1, mean0[:, keep])
    torch.testing.assert_close(std1, std0[:, keep])
    # every winner survived, so the winner-take-all prediction is the same
    np.testing.assert_allclose(after.mean, before.mean, atol=1e-6)
    # the pruned model's loss weights are rescaled for its own K
    assert pruned.loss_weights == ec.prune_experts(model, [0, 1]).loss_weights
    assert pruned.loss_weights != model.loss_weights


def test_pruning_rejects_bad_keeps():
    model = _small_cnep()
    for keep, exc in (([], ValueError), ([0, 0], ValueError), ([3], ValueError),
                      ([0.5], TypeError), (1, TypeError)):
        with pytest.raises(exc, match="keep"):
            ec.prune_experts(model, keep)
    with pytest.raises(TypeError, match="CNEP"):
        ec.prune_experts(torch.nn.Linear(2, 2), [0])


def test_merge_rule_by_hand():
    path = [(2, -0.02), (4, 2.8), (0, 7.2)]
    assert ec.keep_after_merge([0, 1, 2, 4], path, 0.1) == [0, 1, 4]
    assert ec.keep_after_merge([0, 1, 2, 4], path, 3.0) == [0, 1]
    assert ec.keep_after_merge([0, 1, 2, 4], path, 0.0) == [0, 1, 4]  # a fall is no cost
    keeps = [[0, 1, 2, 4], [1, 3, 5]]
    paths = [path, [(5, 0.01), (1, 0.9)]]
    tol, err = ec.choose_tol(keeps, paths, 2, grid=(0.0, 0.05, 1.0, 3.0, 5.0))
    # kept: tol 0 -> 3, 3; 0.05 -> 3, 2; 1 -> 3, 1; 3 and 5 -> 2, 1
    np.testing.assert_allclose(err, [1.0, 0.5, 1.0, 0.5, 0.5])
    assert tol == 3.0  # the median of the best thresholds (0.05, 3, 5)
    with pytest.raises(ValueError, match="tol"):
        ec.keep_after_merge([0, 1], [(1, 0.0)], -1.0)


def test_merge_path_removes_a_duplicate_expert_for_free():
    model = _small_cnep()
    with torch.no_grad():  # expert 1 is a copy of expert 0, and wins where expert 0 would
        for w, b in zip(model.experts.weights, model.experts.biases, strict=True):
            w[1].copy_(w[0])
            b[1].copy_(b[0])
        model.gate.weight[1].copy_(model.gate.weight[0] + torch.randn(8))
        model.gate.bias.copy_(torch.tensor([0.0, 0.0, -30.0]))
    demos, tests = ec.split_demos(2, "val"), ec.mode_tests(2, "val")
    gate = ec.score(model, demos, tests)["gate"]
    with torch.no_grad():  # centre expert 1's logit so that each copy wins about half
        model.gate.bias[1] -= float(np.median(np.log(gate[:, 1] / gate[:, 0])))
    gate = ec.score(model, demos, tests)["gate"]
    assert ec.argmax_counts(gate)[:2].min() > 0  # both copies win somewhere
    path = ec.merge_path(model, [0, 1, 2], demos, tests)
    assert len(path) == 2
    assert path[0][1] == pytest.approx(0.0, abs=1e-6)
    assert path[1][1] == pytest.approx(0.0, abs=1e-6)  # expert 2 never wins either


# -- data -----------------------------------------------------------------------------------------
def test_mode_sets_extend_the_table_4_3_protocol():
    for n in (2, 4, 6):  # the registered sets: same split, and pair_tests draws the saved tests
        train, val = ec.mode_split(n)
        ref_train, _ = cnep_protocol.cnep_dataset(f"modes_{n}")
        np.testing.assert_array_equal(train.Y, ref_train.Y)
        spec = ec.mode_dataset(n)
        drawn = ec.pair_tests(train, spec.mode_means(train.t), 50,
                              rng=np.random.default_rng(spec.test_seed))
        assert cnep_protocol.tests_equal(drawn, ec.mode_tests(n))
    train3, val3 = ec.mode_split(3)
    assert (train3.n_demos, val3.n_demos) == (78, 18)
    assert cnep_protocol.tests_equal(ec.mode_tests(3), ec.mode_tests(3))  # seeded
    held = ec.heldout_demos(3)
    assert held.n_demos == 3 * ec.HELDOUT_PER_MODE
    # held-out draws are seeded apart from the training set (a different stream, not a copy)
    np.testing.assert_array_equal(held.Y, ec.heldout_demos(3).Y)
    assert not np.allclose(held.Y[: train3.n_demos], train3.Y[: held.n_demos])
    assert len(ec.mode_tests(5, "heldout")) == ec.N_HELDOUT_TESTS


def test_score_matches_the_protocol():
    from lfdbook.chapters import common
    from lfdbook.evaluation import protocols

    torch.manual_seed(0)
    model = CNEP(d_y=1, n_experts=2, encoder_widths=(8,), latent_dim=8, decoder_widths=(8,),
                 phase=common.phase_for(200)).eval()
    demos, tests = ec.split_demos(3, "val"), ec.mode_tests(3, "val")
    mine = ec.score(model, demos, tests)
    ref = protocols.evaluate_via_point_tests(lambda a, b, c: model.predict(a, b, c).mean,
                                             demos, tests)
    np.testing.assert_allclose(mine["mad"], ref["mad"], rtol=1e-6)
    np.testing.assert_allclose(mine["mse"], ref["mse"], rtol=1e-6)
    assert mine["gate"].shape == (len(tests), 2)


# -- mechanism: a short training routes two modes to two experts of four -------------------------
def test_short_training_concentrates_wins_on_as_many_experts_as_modes(tmp_path):
    spec = {"n_modes": 2, "n_experts": 4, "seed": 0, "n_iters": 600, "batch_scale": 1.0}
    model = ec.train_cnep(spec, cache_dir=tmp_path)
    val = ec.evaluate(model, 2)["val"]
    shares = ec.win_shares(val["gate"])
    keep = ec.keep_by_share(shares, 0.1)
    assert len(keep) == 2, shares
    # cached: a second call loads the same weights
    again = ec.train_cnep(spec, cache_dir=tmp_path)
    torch.testing.assert_close(again.gate.weight, model.gate.weight)


def test_cache_keys_tell_specs_and_settings_apart(monkeypatch, tmp_path):
    from lfdbook.cache import entry_path

    def key(spec):
        return entry_path(*ec.cache_entry(spec), sources=ec.SOURCES, cache_dir=tmp_path)

    base = {"n_modes": 2, "n_experts": 8, "seed": 0, "n_iters": 100, "batch_scale": 1.0}
    variants = [base, {**base, "batch_scale": 0.0}, {**base, "seed": 1},
                {**base, "keep": [0, 1], "finetune_iters": 10},
                {**base, "keep": [0, 2], "finetune_iters": 10}]
    assert len({key(s) for s in variants}) == 5
    assert len({ec.spec_id(s) for s in variants}) == 5
    before = key(base)
    monkeypatch.setattr(ec, "RECIPE", {**ec.RECIPE, "lr": 3e-4})
    assert key(base) != before  # a changed recipe retrains instead of loading


# -- paired comparison of two methods' errors -----------------------------------------------------
def test_paired_comparison_by_hand():
    # three runs: two of a 2-mode set (two seeds), one of a 3-mode set; two tests each
    a = np.array([[1.0, 2.0], [3.0, 4.0], [1.0, 1.0]])
    b = np.array([[2.0, 2.0], [2.0, 2.0], [2.0, 4.0]])
    c = ec.paired_comparison(a, b, [2, 2, 3], (2, 3))
    # tests pooled as the seed mean per set: a -> [2, 3, 1, 1], b -> [2, 2, 2, 4]
    assert np.isclose(c["mean_a"], 7 / 4) and np.isclose(c["mean_b"], 10 / 4)
    assert np.isclose(c["ratio"], 0.7) and c["n"] == 3 and c["n_tests"] == 4
    assert c["runs_worse"] == 1  # run means a [1.5, 3.5, 1] against b [2, 2, 3]
    assert np.isclose(c["a_better"], 0.5) and np.isclose(c["a_worse"], 0.25)
    assert 0.0 < c["p"] <= 1.0 and 0.0 < c["p_tests"] <= 1.0
    same = ec.paired_comparison(a, a, [2, 2, 3], (2, 3))
    assert same["p"] == 1.0 and same["p_tests"] == 1.0 and same["ratio"] == 1.0
    with pytest.raises(ValueError, match="errors_a and errors_b"):
        ec.paired_comparison(a, b[:2], [2, 2, 3], (2, 3))
    with pytest.raises(ValueError, match="n_of"):
        ec.paired_comparison(a, b, [2, 3], (2, 3))


def test_run_measures_recovered_lines_and_verdict_by_hand():
    specs = [{"n_modes": 2, "seed": 0}, {"n_modes": 3, "seed": 0}, {"n_modes": 2, "seed": 1}]
    evals = [{"heldout": {"gate": GATE}} for _ in specs]
    ms = ec.run_measures(specs, evals)
    assert [(m["n_modes"], m["seed"]) for m in ms] == [(2, 0), (3, 0), (2, 1)]
    assert ms[0]["winners"] == ec.effective_experts(GATE, 0.1)["winners"]
    with pytest.raises(ValueError, match="pair up"):
        ec.run_measures(specs[:2], evals)
    with pytest.raises(ValueError, match="split"):
        ec.run_measures(specs, evals, split="test")
    lines = ec.recovered_lines([[0, 1], [0, 1, 2], [1]], [2, 3, 2], (0, 1), (2, 3), "rule 1")
    assert lines == ["modes seed 0 seed 1   (recovered K, rule 1)",
                     "    2      2      1",
                     "    3      3"]
    with pytest.raises(ValueError, match="keeps and n_of"):
        ec.recovered_lines([[0]], [2, 3], (0,), (2, 3), "rule 1")
    assert ec.verdict({"ratio": 1.234, "p": 0.2}) == ("no significant difference "
                                                      "(MAD ratio 1.23, p = 0.2)")
    assert ec.verdict({"ratio": 1.5, "p": 0.01}) == "worse (MAD ratio 1.50, p = 0.01)"
    assert ec.verdict({"ratio": 0.5, "p": 0.001}) == "better (MAD ratio 0.50, p = 0.001)"
