"""The one hand-over logic of the navigation layer: hysteresis, switch counting, bad input."""

import math

import numpy as np
import pytest

from lfdbook.nav.arbiter import (
    HOLD_STEPS,
    Arbiter,
    Hysteresis,
    count_switches,
    default_hysteresis,
    switch_steps,
)


class Given:
    """A detector that returns the scores it is handed (the row is the score)."""

    threshold = 1.0

    def score(self, row):
        return row


def test_hysteresis_state_machine():
    h = Hysteresis(on=1.0, off=0.5, hold_steps=3)
    scores = [0, 2, 0.8, 0.4, 0.4, 0.6, 0.4, 0.4, 0.4, 0.4, 1.5, 0, np.nan]
    want = [0, 1, 1, 1, 1, 1, 1, 1, 0, 0, 1, 1, 1]
    assert [int(h.update(s)) for s in scores] == want
    h.reset()
    assert not h.active
    # no chatter: a score wobbling around the on-threshold switches once
    wobble = [0.9, 1.1] * 20
    states = [h.update(s) for s in wobble]
    assert sum(a != b for a, b in zip(states[:-1], states[1:], strict=True)) == 1


def test_plain_threshold_is_a_hysteresis_without_memory():
    h = Hysteresis(1.0, 1.0, 1)
    scores = [0.5, 1.5, 0.9, 2.0, 3.0, 0.1, np.nan, 0.2]
    assert [h.update(s) for s in scores] == [not s <= 1.0 for s in scores]


def test_hysteresis_bad_arguments():
    with pytest.raises(ValueError, match="off"):
        Hysteresis(on=0.5, off=1.0)
    with pytest.raises(TypeError, match="on"):
        Hysteresis(on="high", off=0.1)
    with pytest.raises(TypeError, match="off"):
        Hysteresis(on=1.0, off=math.nan)
    with pytest.raises(TypeError, match="on"):
        Hysteresis(on=True, off=0.1)
    with pytest.raises(ValueError, match="hold_steps"):
        Hysteresis(on=1.0, off=0.5, hold_steps=0)


def test_default_hysteresis():
    h = default_hysteresis(0.8)
    assert (h.on, h.off, h.hold_steps) == (0.8, 0.4, HOLD_STEPS) == (0.8, 0.4, 10)
    assert (default_hysteresis(-2.0).on, default_hysteresis(-2.0).off) == (-2.0, -2.0)
    assert default_hysteresis(0.0).off == 0.0
    assert default_hysteresis(np.float32(0.5)).off == 0.25
    with pytest.raises(TypeError, match="threshold"):
        default_hysteresis("0.5")
    with pytest.raises(TypeError, match="threshold"):
        default_hysteresis(None)
    with pytest.raises(TypeError, match="on"):
        default_hysteresis(math.nan)


def test_switch_counting_hand_cases():
    assert count_switches([]) == 0
    assert count_switches([False] * 5) == 0
    assert switch_steps([False, True, True, False]).tolist() == [1, 3]
    # the learned controller holds control before the first step
    assert switch_steps([True, True, False]).tolist() == [0, 2]
    assert count_switches([True]) == 1
    assert count_switches(np.array([1, 0, 1, 0])) == 4 and count_switches([0, 1, 0, 1]) == 3
    # even exactly when the learned controller drives at the end
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.random(30) < 0.3
        assert count_switches(a) % 2 == int(a[-1])


def test_switch_counting_bad_input():
    with pytest.raises(ValueError, match="1-D"):
        count_switches(np.zeros((2, 2), bool))
    with pytest.raises(ValueError, match="booleans"):
        switch_steps([0, 2, 1])


def test_arbiter_records_scores_flags_and_switches():
    arb = Arbiter(Given(), Hysteresis(1.0, 0.5, 2))
    scores = [0.0, 2.0, 0.4, 0.4, 0.2, 3.0, np.nan, 0.1, 0.1]
    drove = [arb.decide(s) for s in scores]
    assert drove == [False, True, True, False, False, True, True, True, False]
    assert arb.fallback == drove and arb.flagged == drove
    np.testing.assert_array_equal(arb.scores, scores)
    assert arb.switch_steps == [1, 3, 5, 8] and arb.switches == 4 == count_switches(drove)
    assert arb.fallback_steps == 5
    arb.reset()
    assert arb.scores == [] and arb.switch_steps == [] and not arb.hysteresis.active
    # the first step already in the fallback's hands is a switch at step 0
    assert arb.decide(5.0) and arb.switch_steps == [0]


def test_arbiter_monitor_only_flags_but_never_hands_over():
    arb = Arbiter(Given(), monitor_only=True)
    for s in (0.0, 2.0, 2.0, 0.0):
        assert not arb.decide(s)
    assert arb.flagged == [False, True, True, True] and arb.switches == 0
    assert arb.fallback_steps == 0


def test_arbiter_default_and_bad_input():
    arb = Arbiter(Given())
    assert (arb.hysteresis.on, arb.hysteresis.off, arb.hysteresis.hold_steps) == (1.0, 0.5, 10)
    assert "Given" in repr(arb)

    class NoThreshold:
        def score(self, row):
            return 0.0

    with pytest.raises(TypeError, match="detector"):
        Arbiter(object())
    with pytest.raises(ValueError, match="threshold"):
        Arbiter(NoThreshold())
    with pytest.raises(TypeError, match="hysteresis"):
        Arbiter(Given(), hysteresis=0.5)
    with pytest.raises(TypeError, match="monitor_only"):
        Arbiter(Given(), monitor_only="yes")
    Arbiter(NoThreshold(), Hysteresis(1.0, 1.0, 1))  # a hysteresis of its own needs no threshold


def test_arbiter_needs_no_torch():
    import subprocess
    import sys

    code = ("import sys, lfdbook.nav.arbiter, lfdbook.nav.frames; "
            "sys.exit(int('torch' in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
