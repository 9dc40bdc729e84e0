"""Tests of the follower registry: every controller has a follower kind."""

from hip_reflex.control.followers import FOLLOWERS
from hip_reflex.control.replanner import CONTROLLERS


def test_every_controller_has_a_follower_kind():
    assert set(FOLLOWERS) == set(CONTROLLERS)


def test_only_the_replanner_followers_are_closed_loop():
    closed = {name for name, kind in FOLLOWERS.items() if kind.closed_loop}
    assert closed == {'closed_loop', 'tracking', 'replan'}
    assert FOLLOWERS['lqr'].make is None
