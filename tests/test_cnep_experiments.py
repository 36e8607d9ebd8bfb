"""Bookkeeping of the Chapter 4 experiments (lfdbook.chapters.cnep_benchmarks): models, jobs,
tables."""

import json

import numpy as np
import pytest

from lfdbook.chapters import cnep_benchmarks as cx
from lfdbook.chapters import common
from lfdbook.evaluation import cnep_protocol
from lfdbook.models.cnep import CNEP
from lfdbook.models.cnp import CNMP
from lfdbook.models.sizing import n_params


@pytest.mark.parametrize("dataset, k", [("bimodal", 2), ("multimodal", 4), ("modes_6", 8),
                                        ("unimodal", 2)])
def test_cnmp_is_parameter_matched_to_its_cnep(dataset, k):
    cnep = cx.make_model("CNEP", dataset, k)
    cnmp = cx.make_model("CNMP", dataset, k)
    assert isinstance(cnep, CNEP) and isinstance(cnmp, CNMP)
    assert cnep.n_experts == k
    # one hidden unit of the CNMP is D + 3 = 147 parameters, so a match is within that
    assert abs(n_params(cnmp) - n_params(cnep)) <= 147


def test_thesis_sizes_without_the_encoding_give_the_authors_counts():
    # with raw time (1 input instead of 16) K = 2 is the author's ~51k and K = 4 ~85k
    for k, expected in ((2, 50_950), (4, 85_004)):
        model = CNEP(d_y=1, n_experts=k, encoder_widths=common.ENCODER_WIDTHS,
                     latent_dim=common.LATENT_DIM, decoder_widths=common.EXPERT_WIDTHS)
        assert n_params(model) == expected


def test_variants_set_the_documented_loss_weights():
    base = cx.make_model("CNEP", "bimodal").base_weights
    assert base.batch > 0 and base.ind > 0
    assert cx.make_model("CNEP-Uni", "bimodal").base_weights.batch == 0
    assert cx.make_model("CNEP-Uni", "bimodal").base_weights.ind == base.ind
    assert cx.make_model("CNEP-UnSpec", "bimodal").base_weights.ind == 0
    rec = cx.make_model("CNEP-Rec", "bimodal").base_weights
    assert rec.batch == 0 and rec.ind == 0 and rec.rec == base.rec


def test_bad_methods_jobs_and_profiles_are_rejected():
    with pytest.raises(ValueError, match="method"):
        cx.make_model("CNEP-XL", "bimodal")
    with pytest.raises(ValueError, match="unknown data set"):
        cx.make_model("CNEP", "trimodal")
    with pytest.raises(ValueError, match="lacks"):
        cx.check_job({"method": "CNEP", "dataset": "bimodal"})
    with pytest.raises(ValueError, match="unknown keys"):
        cx.check_job({"method": "CNEP", "dataset": "bimodal", "n_iters": 5, "seed": 0,
                      "lr": 1.0})
    with pytest.raises(TypeError):
        cx.check_job(["CNEP"])
    with pytest.raises(ValueError, match="n_iters"):
        cx.check_job({"method": "CNEP", "dataset": "bimodal", "n_iters": 0, "seed": 0})
    with pytest.raises(ValueError, match="PROFILE"):
        cx.table_jobs("4.1", "huge")
    with pytest.raises(ValueError, match="table"):
        cx.table_jobs("4.9", "quick")
    with pytest.raises(ValueError, match="sweep"):
        cx.classical_baselines("bimodal", sweep="tiny")
    with pytest.raises(ValueError, match="methods"):
        cx.classical_baselines("bimodal", methods=("DMP",))
    with pytest.raises(ValueError, match="empty"):
        cx.run_grid([])


def test_full_profile_has_every_training_once():
    jobs = cx.all_jobs("full")
    keys = [cx.job_name(j) for j in jobs]
    assert len(keys) == len(set(keys))
    # 3 seeds x (Table 4.1: 3 sets x 3 methods; 4.2: 3 sets x 3 ablations;
    # 4.3: 9 (set, K) pairs of which multimodal K = 4 is Table 4.1's CNEP)
    assert len(jobs) == 3 * (9 + 9 + 8)
    assert sum(j["method"] == "Stable MP" for j in jobs) == 9
    assert {j["seed"] for j in jobs} == {0, 1, 2}
    k6 = sorted(j.get("n_experts") for j in jobs if j["dataset"] == "modes_6" and j["seed"] == 0)
    assert k6 == [2, 4, 8]


def test_job_keys_are_stable_and_distinguish_jobs(monkeypatch):
    from lfdbook.cache import cache_key

    def key(j):
        return cache_key(**cx.job_cache_key(j))

    job = {"method": "CNEP", "dataset": "bimodal", "n_iters": 100, "seed": 0}
    assert key(job) == key(dict(reversed(list(job.items()))))
    assert key(job) != key(dict(job, seed=1))
    assert key(job) != key(dict(job, n_experts=4))
    # the network's sizes and the recipe are in the key, not only the job's fields
    parts = cx.job_cache_key(job)
    assert parts["config"]["n_experts"] == cx.make_model("CNEP", "bimodal").n_experts
    monkeypatch.setitem(cx.RECIPES, "default", {**cx.RECIPES["default"], "lr": 1.0})
    assert key(job) != cache_key(**parts)


def test_validation_tests_come_from_the_validation_split():
    _, val = cnep_protocol.cnep_dataset("multimodal")
    tests = cx.validation_tests("multimodal")
    assert len(tests) == cx.N_VAL_TESTS
    for tst in tests:
        assert tst.demo < val.n_demos
        np.testing.assert_allclose(tst.obs_y[:, 0], val.Y[tst.demo, [
            int(np.argmin(np.abs(val.t - t))) for t in tst.obs_t], 0])
        assert tst.obs_t[-1] == val.t[-1]


def test_a_grid_run_trains_scores_and_caches(tmp_path):
    job = {"method": "CNEP", "dataset": "bimodal", "n_iters": 20, "seed": 3}
    (run,) = cx.run_grid([job], processes=1, cache_dir=tmp_path, progress=False)
    assert len(run["mad"]) == len(run["mse"]) == len(run["moe_mad"]) == 50
    assert np.all(np.isfinite(run["mad"]))
    assert len(run["examples"]) == cx.N_EXAMPLES and len(run["examples"][0]) == 200
    assert sum(run["usage"]) == cnep_protocol.cnep_dataset("bimodal")[1].n_demos
    files = list(tmp_path.glob("*/result.json"))
    assert [f.parent.name.rsplit("-", 1)[0] for f in files] == [cx.job_name(job)]
    # a second call reads the cache: tamper with it and see the tampered value come back
    cached = json.loads(files[0].read_text())
    cached["wall_s"] = -1.0
    files[0].write_text(json.dumps(cached))
    (again,) = cx.run_grid([job], processes=1, cache_dir=tmp_path, progress=False)
    assert again["wall_s"] == -1.0
    # same seed, no cache: the same numbers
    (fresh,) = cx.run_grid([job], processes=1, cache_dir=None, progress=False)
    np.testing.assert_allclose(fresh["mad"], run["mad"])


def _fake(method, dataset, seed, mad, k=None):
    r = {"method": method, "dataset": dataset, "seed": seed, "mad": mad,
         "mse": [m**2 for m in mad], "moe_mad": [2 * m for m in mad],
         "moe_mse": [4 * m**2 for m in mad]}
    if k is not None:
        r["n_experts"] = k
    return r


def test_tables_summarise_over_seeds_and_compare_against_cnep():
    runs = []
    for seed, scale in ((0, 1.0), (1, 3.0)):
        for d in cx.TABLE_4_1_SETS:
            runs.append(_fake("CNEP", d, seed, [0.01 * scale, 0.03 * scale]))
            runs.append(_fake("CNMP", d, seed, [0.1 * scale, 0.1 * scale]))
            runs.append(_fake("Stable MP", d, seed, [0.05 * scale, 0.05]))
    classical = {d: {"ProMP": _fake("ProMP", d, 0, [0.2, 0.4])} for d in cx.TABLE_4_1_SETS}
    t = cx.table_4_1(runs, classical)
    row = {(r.method, r.dataset, r.metric): r for r in t["rows"]}
    cnep = row[("CNEP", "bimodal", "nearest_demo_mad")]
    # per-seed means 0.02 and 0.06: mean 0.04, sample std 0.0283, n = 2
    assert cnep.mean == pytest.approx(0.04) and cnep.n == 2
    assert cnep.std == pytest.approx(np.std([0.02, 0.06], ddof=1))
    assert (cnep.statistic, cnep.spread_kind) == ("mean", "std_over_seeds")
    # the thesis' ±: the spread over the tests of the seed-averaged errors (0.02 and 0.06)
    assert cnep.test_std == pytest.approx(0.02)
    mse = row[("CNEP", "bimodal", "nearest_demo_mse")]
    assert mse.mean == pytest.approx(np.mean([(0.01**2 + 0.03**2) / 2, (0.03**2 + 0.09**2) / 2]))
    assert row[("ProMP", "unimodal", "nearest_demo_mad")].std == 0.0
    entry = next(e for e in t["table"] if e["method"] == "ProMP" and e["dataset"] == "bimodal")
    assert entry["mad_test_std"] == pytest.approx(0.1)  # spread of 0.2 and 0.4
    assert row[("ProMP", "bimodal", "nearest_demo_mad")].test_std == pytest.approx(0.1)
    versus = t["tests"]["bimodal"]
    assert set(versus) == {"ProMP", "CNMP", "Stable MP"}
    assert versus["CNMP"]["ratio"] == pytest.approx(0.04 / 0.2)
    assert versus["CNMP"]["tests_won"] == 1.0
    # MoE is the CNEP runs read out as a mixture
    t2 = cx.table_4_2(runs)
    moe = {(r.method, r.dataset, r.metric): r for r in t2["rows"]}[
        ("CNEP-MoE", "multimodal", "nearest_demo_mad")]
    assert moe.mean == pytest.approx(0.08)


def test_table_4_3_picks_runs_by_expert_count():
    runs = [_fake("CNEP", "modes_6", 0, [0.3], 2), _fake("CNEP", "modes_6", 0, [0.1], 4),
            _fake("CNEP", "modes_6", 0, [0.2], 8), _fake("CNEP", "multimodal", 0, [0.05])]
    t = cx.table_4_3(runs)
    got = {(r.method, r.dataset): r.mean for r in t["rows"] if r.metric == "nearest_demo_mad"}
    assert got == {("CNEP-2", "6_modes"): 0.3, ("CNEP-4", "6_modes"): 0.1,
                   ("CNEP-8", "6_modes"): 0.2, ("CNEP-4", "4_modes"): 0.05}
    assert t["tests"]["6_modes"]["CNEP-4 vs CNEP-2"]["ratio"] == pytest.approx(1 / 3)


def test_table_text_and_lookup_by_hand():
    entry = {"method": "CNEP", "dataset": "bimodal", "mad": 0.01234, "mad_std": 0.002,
             "mad_test_std": 0.0051, "mse": 0.000321, "mse_std": 0.00001, "n": 3}
    res = {"ratio": 0.5, "tests_won": 0.8, "wilcoxon_p": 0.0012, "welch_p": None}
    table = {"rows": [], "table": [entry],
             "tests": {"bimodal": {"CNMP": res, "Stable MP": None},
                       "6_modes": {"CNEP-4 vs CNEP-2": dict(res, welch_p=0.031)}}}
    lines = cx.table_lines(table, "Table X")
    assert lines[0] == "Table X" and lines[1].startswith("method") and len(lines) == 3
    assert lines[2] == ("CNEP              bimodal       0.0123 ± 0.0020        0.0051    "
                        "0.00032 ± 0.00001   3")
    tests = cx.comparison_lines(table, "CNEP")
    assert len(tests) == 2  # the missing comparison is skipped
    assert tests[0].startswith("bimodal     CNEP vs CNMP") and "Welch over seeds p n/a" in tests[0]
    assert "CNEP-4 vs CNEP-2" in tests[1] and tests[1].endswith("p 0.031")
    assert "better on  80 % of tests" in tests[0] and "Wilcoxon p 0.0012" in tests[0]
    assert cx.comparison_lines(dict(table, tests={}), "CNEP") == []
    assert cx.table_mad(table, "CNEP", "bimodal") == 0.01234
    assert cx.table_mad(table, "CNMP", "bimodal") is None
    with pytest.raises(TypeError, match="result must be a table"):
        cx.table_lines([entry], "Table X")
