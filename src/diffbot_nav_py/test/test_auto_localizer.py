"""AutoLocalizer: the closed loop on a kinematic robot (localizer_fixtures.run) and the config.

The closed loop here is the library alone: a robot that moves exactly as commanded, a 57 deg
depth camera ray-cast on the map (0.45-4 m, NaN too near, +Inf beyond), and odometry that is the
truth seen from an unknown odom frame. The simulator battery (localization/battery.py) does the
same with the simulated Kinect, firmware and wheel odometry.
"""
import math

import numpy as np
import pytest

from diffbot_base.geometry import wrap_angle
from diffbot_nav_py.grid import distance_field
from diffbot_nav_py.localization.auto_localizer import FAILED, LOCALIZED, AutoLocalizerConfig
from localizer_fixtures import RES, asymmetric_room, run, symmetric_room, twin_room_corridor


@pytest.mark.parametrize("start", [(1.5, 1.5, 0.3), (4.5, 3.5, -2.0), (3.5, 1.2, 2.5)])
def test_localises_in_an_asymmetric_room(start):
    omap = asymmetric_room()
    loc, truth, odom, _ = run(omap, start)
    assert loc.status == LOCALIZED, loc.message
    x, y, yaw = loc.pose_in_map(odom)
    assert math.hypot(x - truth[0], y - truth[1]) < 0.15
    assert abs(wrap_angle(yaw - truth[2])) < math.radians(5)
    assert loc.covariance.shape == (3, 3) and np.all(np.linalg.eigvalsh(loc.covariance) > 0)

def test_never_accepts_a_look_alike_place_and_gives_up_clearly():
    """In a room whose every pose has a 180 deg twin no drive can tell them apart: the localiser
    must drive legs, then refuse with a message naming both places - never accept one."""
    omap = symmetric_room()
    cfg = AutoLocalizerConfig(timeout=80.0)
    loc, truth, odom, _ = run(omap, (1.6, 1.4, 0.5), cfg, seconds=100.0)
    assert loc.status == FAILED
    assert "gave up" in loc.message and "look-alike" in loc.message
    assert loc.legs >= 1                             # it tried to tell them apart first
    assert loc.map_odom is None
    # and the two best places it kept are the twins: about 180 deg apart
    a, b = loc.candidates[:2]
    assert abs(abs(wrap_angle(a.yaw - b.yaw)) - math.pi) < math.radians(10)

def test_legs_stay_clear_of_what_the_turn_saw():
    omap = asymmetric_room()
    # min_score 0.99: it never accepts, so it keeps driving legs; the robot's centre must have
    # kept more than its half width (0.125 m) from every wall and the furniture all the way (the
    # kinematic robot goes wherever it is told)
    loc, truth, _, path = run(omap, (1.2, 1.2, 0.0), AutoLocalizerConfig(min_score=0.99, timeout=60.0),
                              seconds=70.0)
    assert loc.legs >= 2
    assert np.ptp(path[:, 0]) + np.ptp(path[:, 1]) > 1.0          # it did drive
    clearance = distance_field(omap.occupied, RES)
    col, row = omap.info.world_to_cell(path[:, 0], path[:, 1])
    assert clearance[row, col].min() > 0.125

def test_leaves_a_room_that_only_the_corridor_tells_apart_and_localises():
    """Inside either room every reading fits both: the localiser must plan a route out through
    the door (free under both rooms' hypotheses), see a corridor end and then accept the right
    room."""
    omap = twin_room_corridor()
    start = (2.6, 3.4, 0.7)                          # in the west room, the door behind it
    loc, truth, odom, path = run(omap, start, AutoLocalizerConfig(timeout=110.0), seconds=115.0)
    assert loc.status == LOCALIZED, loc.message
    x, y, yaw = loc.pose_in_map(odom)
    assert math.hypot(x - truth[0], y - truth[1]) < 0.2
    assert abs(wrap_angle(yaw - truth[2])) < math.radians(6)
    assert path[:, 1].min() < 2.1                    # it went out into the corridor
    assert any("route" in line for line in loc.log)
    clearance = distance_field(omap.occupied, RES)
    col, row = omap.info.world_to_cell(path[:, 0], path[:, 1])
    assert clearance[row, col].min() > 0.125         # and touched nothing on the way

def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="accept_ratio"):
        AutoLocalizerConfig(accept_ratio=1.2)
    with pytest.raises(ValueError, match="min_margin"):
        AutoLocalizerConfig(min_margin=-1.0)
    with pytest.raises(ValueError, match="turn_rate"):
        AutoLocalizerConfig(turn_rate=0.0)
