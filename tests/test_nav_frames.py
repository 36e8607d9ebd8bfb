"""The one set of egocentric frame maps (lfdbook.nav.frames): hand cases, round trips, batches,
and bad input."""

import math

import numpy as np
import pytest

from lfdbook.nav import frames


def test_rotation_turns_the_task_onto_plus_x():
    rot = frames.rotation([1.0, 1.0], [1.0, 3.0])  # heading +y
    np.testing.assert_allclose(rot, [[0.0, 1.0], [-1.0, 0.0]], atol=1e-15)
    # the goal lands on +x at the task's length, a point to the left of the task on +y
    np.testing.assert_allclose(frames.to_frame([[1.0, 3.0], [0.0, 1.0]], [1.0, 1.0], rot),
                               [[2.0, 0.0], [0.0, 1.0]], atol=1e-15)
    # vectors are rotated, not shifted
    np.testing.assert_allclose(frames.to_frame([0.0, 1.0], [1.0, 1.0], rot, vectors=True),
                               [1.0, 0.0], atol=1e-15)


def test_round_trips_one_frame_and_a_batch():
    rng = np.random.default_rng(0)
    s, g = rng.normal(size=2), rng.normal(size=2) * 5
    pts = rng.normal(size=(4, 7, 2))  # any leading shape for one frame
    rot = frames.rotation(s, g)
    np.testing.assert_allclose(rot @ rot.T, np.eye(2), atol=1e-15)
    for vectors in (False, True):
        back = frames.from_frame(frames.to_frame(pts, s, rot, vectors=vectors), s, rot,
                                 vectors=vectors)
        np.testing.assert_allclose(back, pts, atol=1e-12)
    starts, goals = rng.normal(size=(5, 2)), rng.normal(size=(5, 2)) * 5
    rots = frames.rotation(starts, goals)
    assert rots.shape == (5, 2, 2)
    batch = rng.normal(size=(5, 9, 2))
    back = frames.from_frame(frames.to_frame(batch, starts, rots), starts, rots)
    np.testing.assert_allclose(back, batch, atol=1e-12)
    # a batch maps each task as its own frame does (to the last bit of the norm)
    for b in range(5):
        one = frames.rotation(starts[b], goals[b])
        np.testing.assert_allclose(rots[b], one, rtol=0, atol=1e-15)
        np.testing.assert_allclose(frames.to_frame(batch, starts, rots)[b],
                                   frames.to_frame(batch[b], starts[b], rots[b]), atol=1e-12)


def test_batch_rotation_keeps_the_numpy_norm():
    # one task: math.hypot; a batch: numpy.hypot (the arithmetic the cached sets were made with)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(200, 2)) * 10
    rots = frames.rotation(np.zeros((200, 2)), d)
    np.testing.assert_array_equal(rots[:, 0, 0], d[:, 0] / np.hypot(d[:, 0], d[:, 1]))
    for k in range(5):
        assert frames.rotation([0.0, 0.0], d[k])[0, 0] == d[k, 0] / math.hypot(*d[k])


def test_empty_point_sets_pass_through():
    rot = frames.rotation([0.0, 0.0], [1.0, 0.0])
    assert frames.to_frame(np.zeros((0, 2)), [0.0, 0.0], rot).shape == (0, 2)


def test_std_from_frame_is_the_rotated_marginal():
    rot = frames.rotation(np.zeros((1, 2)), np.array([[0.0, 2.0]]))  # heading +y
    std = np.array([[[0.1, 0.3]]])
    np.testing.assert_allclose(frames.std_from_frame(std, rot), [[[0.3, 0.1]]], atol=1e-15)
    np.testing.assert_allclose(frames.std_from_frame(std[0], rot[0]), [[0.3, 0.1]], atol=1e-15)
    with pytest.raises(ValueError, match="negative"):
        frames.std_from_frame(-std, rot)


def test_bad_input_is_named():
    rot = np.eye(2)
    with pytest.raises(ValueError, match="coincide"):
        frames.rotation([1.0, 1.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="coincide"):
        frames.rotation(np.zeros((2, 2)), np.array([[1.0, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="goal"):
        frames.rotation([0.0, 0.0], [[1.0, 0.0]])
    with pytest.raises(ValueError, match="start"):
        frames.rotation([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="NaN"):
        frames.to_frame([[np.nan, 0.0]], [0.0, 0.0], rot)
    with pytest.raises(ValueError, match="points"):
        frames.to_frame(np.zeros((3, 3)), [0.0, 0.0], rot)
    with pytest.raises(ValueError, match="rot"):
        frames.to_frame(np.zeros((3, 2)), [0.0, 0.0], np.eye(3))
    with pytest.raises(ValueError, match="origin"):
        frames.to_frame(np.zeros((2, 3, 2)), np.zeros((3, 2)), np.stack([rot, rot]))
    with pytest.raises(ValueError, match="points"):
        frames.from_frame(np.zeros((3, 2)), np.zeros((2, 2)), np.stack([rot, rot]))
    with pytest.raises(TypeError, match="vectors"):
        frames.to_frame(np.zeros((3, 2)), [0.0, 0.0], rot, vectors=1)
    with pytest.raises(TypeError, match="points"):
        frames.to_frame("ab", [0.0, 0.0], rot)
