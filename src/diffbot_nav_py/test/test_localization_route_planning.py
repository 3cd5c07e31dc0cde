"""localization.route_planning: a planned route stays free under every hypothesis and leads to
where they differ."""
import math

import numpy as np


from diffbot_base.geometry import compose, inverse
from diffbot_nav_py.grid import distance_field
from diffbot_nav_py.localization.auto_localizer import AutoLocalizer
from diffbot_nav_py.localization.candidates import Candidate
from localizer_fixtures import RES, twin_room_corridor


def test_a_planned_route_stays_free_under_every_hypothesis():
    omap = twin_room_corridor()
    loc = AutoLocalizer(omap)
    cfg = loc.config
    loc._odom = loc.reference = (0.4, -0.2, 0.3)       # some odom frame
    # the robot in the west room, its twin in the east one, and a third fit 5 cm and 5 deg off
    hyps = [(2.6, 3.4, 0.7), (8.1, 3.4, 0.7), (2.6, 3.35, 0.7 + math.radians(5))]
    loc.candidates = [Candidate(*h, 0.9 - 0.01 * i, np.eye(3) * 1e-3) for i, h in enumerate(hyps)]
    route, readings = loc.plan_route()
    assert readings >= cfg.min_view_readings
    way = np.vstack([loc._odom[:2], np.asarray(route)])
    # every point of every straight segment, seen from each hypothesis
    pts = np.vstack([a + t * (b - a) for a, b in zip(way[:-1], way[1:]) for t in np.linspace(0, 1, 50)])
    rel = compose(inverse(loc._odom), np.column_stack([pts, np.zeros(len(pts))]))
    clearance = distance_field(~omap.free, RES)
    for h in hyps:
        world = compose(h, rel)
        col, row = omap.info.world_to_cell(world[:, 0], world[:, 1])
        assert omap.info.in_bounds(col, row).all()
        far = np.hypot(rel[:, 0], rel[:, 1]) > 0.5     # near the robot a little less is allowed
        assert clearance[row, col][far].min() >= cfg.half_width + cfg.plan_margin - 1e-9
        assert clearance[row, col].min() >= cfg.plan_clearance
    # and it leads out of the room: under the first hypothesis the goal is in the corridor
    goal = compose(hyps[0], rel[-1])
    assert goal[1] < 2.1
