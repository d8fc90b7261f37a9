"""softarm.report.physical: the rod snapshots and the settling time."""

from softarm.report.data import final_episodes
from softarm.report.physical import settling_time


def test_settling_time_shares_on_a_fixed_percent_scale(synthetic_lake, drawn, tmp_path):

    settling_time(final_episodes(synthetic_lake["lake"]), 0.01, tmp_path / "s.png")
    [fig] = drawn
    time, share = fig.axes
    assert share.get_ylim() == (-3, 103)  # seconds and % are two quantities: two y-axes
    assert not time.get_shared_y_axes().joined(time, share)


def test_settling_time_does_not_depend_on_the_order_of_the_seeds(synthetic_lake, tmp_path):
    """The bootstrap draws seeds by position: they enter it in seed order, whatever the frame's."""
    episodes = final_episodes(synthetic_lake["lake"])
    settling_time(episodes, 0.01, tmp_path / "a.png")
    settling_time(episodes.sort("seed", descending=True, maintain_order=True), 0.01, tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
