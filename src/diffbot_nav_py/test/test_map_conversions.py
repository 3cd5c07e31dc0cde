"""OccupancyGrid <-> OccupancyMap (ROS message classes, no master)."""
import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from diffbot_nav_py.conversions import msg_to_occupancy_map, occupancy_map_to_msg
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.mapio import OccupancyMap


def test_round_trip_and_layout():
    data = np.arange(12, dtype=np.int8).reshape(3, 4)
    m = OccupancyMap(data, GridInfo(0.1, 4, 3, 1.0, -2.0, 0.5))
    msg = occupancy_map_to_msg(m, "/map")
    assert msg.header.frame_id == "map"
    assert msg.info.width == 4 and msg.info.height == 3
    assert list(msg.data[:5]) == [0, 1, 2, 3, 4]       # row 0 first, x fastest
    assert math.isclose(msg.info.origin.orientation.z, math.sin(0.25))
    back = msg_to_occupancy_map(msg)
    assert_array_equal(back.data, data)
    assert back.info.width == 4 and math.isclose(back.info.origin_yaw, 0.5)


def test_size_mismatch_is_an_error():
    msg = occupancy_map_to_msg(OccupancyMap(np.zeros((2, 2), np.int8), GridInfo(1.0, 2, 2)))
    msg.data = msg.data[:3]
    with pytest.raises(ValueError, match="3 cells"):
        msg_to_occupancy_map(msg)


def test_occupancy_grid_array_serialises_as_genpy_does():
    """The costmap publisher's message: int8 numpy data gives genpy's wire bytes for the list."""
    import io

    import genpy
    from nav_msgs.msg import OccupancyGrid

    from diffbot_nav_py.conversions import OccupancyGridArray, grid_info_to_metadata
    rng = np.random.default_rng(3)
    values = rng.integers(-1, 101, (7, 9)).astype(np.int8)
    listed = OccupancyGrid()
    listed.header.frame_id, listed.header.stamp, listed.header.seq = "odom", genpy.Time(12, 345), 7
    listed.info = grid_info_to_metadata(GridInfo(0.05, 9, 7, -1.5, 2.25, 0.3), genpy.Time(3, 4))
    listed.data = values.ravel().tolist()
    fast = OccupancyGridArray(header=listed.header, info=listed.info, data=values)
    a, b = io.BytesIO(), io.BytesIO()
    listed.serialize(a)
    fast.serialize(b)
    assert b.getvalue() == a.getvalue()
    back = OccupancyGrid()
    back.deserialize(b.getvalue())
    assert list(back.data) == values.ravel().tolist() and back.info.width == 9
    fast.data = [1, 2, 3]                   # a list still goes through genpy
    c = io.BytesIO()
    fast.serialize(c)
    back.deserialize(c.getvalue())
    assert list(back.data) == [1, 2, 3]
