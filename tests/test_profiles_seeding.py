import numpy as np
import pytest

from lfdbook.profiles import DEFAULT_PROFILE, PROFILES, by_profile, get_profile
from lfdbook.seeding import check_seed, seed_everything


def test_profiles_and_budgets():
    assert DEFAULT_PROFILE == "quick"
    assert [PROFILES[n].budget_s for n in ("smoke", "quick", "full")] == [60, 300, 1800]
    assert get_profile("smoke").name == "smoke"
    assert by_profile("full", smoke=1, quick=2, full=3) == 3


@pytest.mark.parametrize("bad", ["Quick", "fast", "", "smoke "])
def test_unknown_profile_is_a_clear_value_error(bad):
    with pytest.raises(ValueError, match="unknown PROFILE .* expected one of 'smoke', 'quick'"):
        get_profile(bad)
    with pytest.raises(ValueError):
        by_profile(bad, smoke=1, quick=2, full=3)


@pytest.mark.parametrize("bad", [None, 1, ["quick"]])
def test_non_string_profile_is_a_type_error(bad):
    with pytest.raises(TypeError, match="PROFILE must be a string"):
        get_profile(bad)


def test_same_seed_same_numbers():
    import torch

    # the legacy global state is seeded too: third-party code (e.g. gmr) still reads it
    a = seed_everything(7).standard_normal(5), np.random.rand(3), torch.randn(4)  # noqa: NPY002
    b = seed_everything(7).standard_normal(5), np.random.rand(3), torch.randn(4)  # noqa: NPY002
    c = seed_everything(8).standard_normal(5)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert torch.equal(a[2], b[2])
    assert not np.allclose(a[0], c)


@pytest.mark.parametrize("bad,exc", [(-1, ValueError), (2**32, ValueError), (1.5, TypeError),
                                     ("3", TypeError), (True, TypeError)])
def test_bad_seed(bad, exc):
    with pytest.raises(exc, match="seed"):
        check_seed(bad)


def test_shifted_seeds_keep_seed_zero_and_move_the_others():
    from lfdbook.seeding import shifted_seeds

    assert shifted_seeds((0, 1, 2), 0) == (0, 1, 2)
    assert shifted_seeds((0, 1, 2), 2) == (2, 3, 4)
    assert shifted_seeds([0], 5) == (5,)
    with pytest.raises(TypeError, match="seeds"):
        shifted_seeds(3, 1)
    with pytest.raises(ValueError):
        shifted_seeds((0,), -1)


def test_chapter_settings_follow_the_notebook_seed():
    from lfdbook.chapters import adroit_hammer, cnep_benchmarks, expert_count, pemp_from_scratch

    for module in (adroit_hammer, cnep_benchmarks, expert_count, pemp_from_scratch):
        zero, one = module.profile_settings("quick"), module.profile_settings("quick", 1)
        assert one["seeds"] == tuple(s + 1 for s in zero["seeds"]), module.__name__
    assert {j["seed"] for j in cnep_benchmarks.all_jobs("quick", 2)} == {
        s + 2 for s in cnep_benchmarks.profile_settings("quick")["seeds"]}
    assert {j["seed"] for j in pemp_from_scratch.periodic_jobs("quick", seed=1)} == set(
        pemp_from_scratch.profile_settings("quick", 1)["seeds"])
    assert {s["seed"] for s in expert_count.profile_specs("quick", 1)["over"]} == set(
        expert_count.profile_settings("quick", 1)["seeds"])
