"""localization.leg_safety: the free-leg check keeps the robot's width clear and never drives blind."""
import math

import numpy as np
import pytest

from diffbot_nav_py.localization.leg_safety import free_leg_lengths


def test_free_leg_lengths_keep_the_robot_width_clear_and_never_drive_blind():
    # a wall 2 m ahead (x = 2), a post 1 m ahead 0.3 m to the left (just outside the corridor),
    # another 1 m to the left
    wall = np.column_stack([np.full(41, 2.0), np.linspace(-1.0, 1.0, 41)])
    posts = np.array([[1.0, 0.3], [0.1, 1.0]])
    pts = np.vstack([wall, posts])
    headings = np.array([0.0, math.pi / 2, math.pi])
    free = free_leg_lengths(pts, headings, np.array([True, True, False]), half_width=0.225, max_length=3.0)
    assert free[0] == pytest.approx(2.0)             # the post at 0.3 m aside does not block
    assert free[1] == pytest.approx(1.0)             # to the left the second post is in the way
    assert free[2] == 0.0                            # behind: never seen, never driven
    wide = free_leg_lengths(pts, headings[:1], np.array([True]), half_width=0.35, max_length=3.0)
    assert wide[0] == pytest.approx(1.0)             # a wider robot meets the post
