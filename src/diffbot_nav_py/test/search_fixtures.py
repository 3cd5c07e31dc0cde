"""Maps and scans shared by the global search's tests (test_global_search.py, test_localization_*.py)."""
import math

import numpy as np

from amcl_fixtures import simulate_scan
from diffbot_base.geometry import wrap_angle
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.localization.global_search import GlobalSearch
from diffbot_nav_py.localization.scan_stitching import stitch_scans
from diffbot_nav_py.mapio import OccupancyMap


def grid_of(cells: np.ndarray, resolution: float, origin=(0.0, 0.0)) -> OccupancyMap:
    """OccupancyMap from a char grid: '#' wall, '.' free, '?' unknown (row 0 = first string)."""
    data = np.zeros(cells.shape, dtype=np.int8)
    data[cells == "#"] = 100
    data[cells == "?"] = -1
    return OccupancyMap(data, GridInfo(resolution, cells.shape[1], cells.shape[0], *origin))

def scan_points(occupancy: OccupancyMap, pose, beams=360, max_range=4.0, rng=None, noise=0.01,
                outliers=0):
    """A 360 degree scan at ``pose`` (grid.raycast through amcl_fixtures.simulate_scan) as points
    in the robot frame, thinned to the map's cells; ranges beyond max_range dropped."""
    angles = np.linspace(-math.pi, math.pi, beams, endpoint=False)
    r = simulate_scan(occupancy, pose, angles, max_range, rng, sigma=noise)
    if outliers:
        idx = rng.choice(beams, outliers, replace=False)
        r[idx] = rng.uniform(0.3, 1.0, outliers)          # people / clutter in front of the walls
    return stitch_scans([((0.0, 0.0, 0.0), angles, r)], (0.0, 0.0, 0.0), voxel=occupancy.info.resolution)

def searcher(occupancy: OccupancyMap, **kw) -> GlobalSearch:
    return GlobalSearch(occupancy.occupied, occupancy.free, occupancy.info, **kw)

def heading_error(a, b):
    return abs(float(wrap_angle(a - b)))

def pairwise_distinct(cands, sep, ang):
    for i in range(len(cands)):
        for j in range(i):
            close = math.hypot(cands[i].x - cands[j].x, cands[i].y - cands[j].y) <= sep
            aligned = heading_error(cands[i].yaw, cands[j].yaw) <= ang
            assert not (close and aligned), (cands[i], cands[j])

def tiny_map() -> OccupancyMap:
    rows = [
        "##########################",
        "#........................#",
        "#...##...................#",
        "#...##..........#........#",
        "#...............#........#",
        "#...............#####....#",
        "#........................#",
        "#..........#.............#",
        "#..........#.........##..#",
        "#...#......#.........##..#",
        "#...#....................#",
        "#...#######..............#",
        "#........................#",
        "#........................#",
        "##########################",
    ]
    return grid_of(np.array([list(r) for r in rows[::-1]]), 0.1, origin=(-0.5, -0.3))

def twin_rooms(unknown_in_b=False) -> OccupancyMap:
    """Two identical 3 x 2.5 m rooms (each with an L-shaped block, no symmetry of its own) side by
    side, separated by a 0.5 m wall; room B's inside unknown on request."""
    res = 0.05
    w, h = int(7.5 / res), int(3.5 / res)
    info = GridInfo(res, w, h, 0.0, 0.0)
    x, y = info.cell_to_world(*np.meshgrid(np.arange(w), np.arange(h)))
    data = np.full((h, w), 100, dtype=np.int8)
    for x0 in (0.5, 4.0):
        inside = (x > x0) & (x < x0 + 3.0) & (y > 0.5) & (y < 3.0)
        data[inside] = -1 if (unknown_in_b and x0 == 4.0) else 0
        block = ((x > x0 + 0.5) & (x < x0 + 1.3) & (y > 1.8) & (y < 2.1)) | \
                ((x > x0 + 1.0) & (x < x0 + 1.3) & (y > 1.2) & (y < 2.1)) | \
                ((x - x0 - 2.4) ** 2 + (y - 0.9) ** 2 < 0.12 ** 2)
        data[block] = 100
    return OccupancyMap(data, info)
