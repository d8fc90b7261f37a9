"""Per-episode noise streams: uniform, independent, keyed by (seed, episode, step) only."""

import numpy as np

from softarm.streams import counter_normal, counter_uniform, draw, episode_keys


def test_noise_streams_are_uniform_independent_and_keyed_by_episode():
    keys = episode_keys(3, np.arange(2000))
    u = counter_uniform(keys, np.zeros(2000, dtype=np.int64), 50)
    assert ((u > 0) & (u < 1)).all()
    assert abs(u.mean() - 0.5) < 0.005 and abs(u.var() - 1 / 12) < 0.002
    assert abs(np.corrcoef(u[:, 0], u[:, 1])[0, 1]) < 0.05
    z = counter_normal(keys, np.full(2000, 7), 50)
    assert abs(z.mean()) < 0.02 and abs(z.std() - 1) < 0.02
    # A row's stream depends on (seed, episode, step) only.
    again = counter_uniform(episode_keys(3, np.array([1999, 5])), np.array([0, 0]), 50)
    np.testing.assert_array_equal(again, u[[1999, 5]])
    assert not np.array_equal(counter_uniform(keys[:1], np.array([1]), 50), u[:1])
    assert not np.array_equal(counter_uniform(episode_keys(4, np.array([0])), np.array([0]), 50), u[:1])


def test_draw_gives_the_noise_a_controller_asks_for():
    keys, steps = episode_keys(0, np.arange(3)), np.array([0, 4, 9])
    np.testing.assert_array_equal(draw("uniform", keys, steps, 6), counter_uniform(keys, steps, 6))
    np.testing.assert_array_equal(draw("normal", keys, steps, 6), counter_normal(keys, steps, 6))
    assert draw(None, keys, steps, 6) is None
