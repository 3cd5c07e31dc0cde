"""Global pose search (localization/global_search.py): one search over a whole 20 x 20 m map.

Two synthetic maps at 0.05 m (400 x 400 cells, made below). The office: outer walls, a corridor
with pillars, nine rooms of a few sizes with doors at different places, desks and cabinets
placed by a seeded generator, one room never mapped (unknown inside); its look-alike rooms stop
the search early (8 candidates above 0.8 x best). The random hall: boxes, wall pieces and
pillars at random, nothing repeats, so the search goes all the way down to keep_ratio x best
(the expensive case). The points are a simulated
360 degree Kinect turn on the spot (57 degree, 160-beam scans every 0.06 rad of a 0.6 rad/s turn,
0.45-4 m, 1 cm range noise, NaN beyond range, a little odometry drift in the turn), stitched and
thinned to 5 cm voxels by stitch_scans (2.5 and 2 cm in the two dense rows), searched with the defaults (8 candidates, keep_ratio 0.5,
1 m / 45 degree separation, angular step resolution / farthest point). Times are CPU time of this
process (best of 3, bench/timing.py) for search() alone; the map's likelihood field and pyramid
are built once before timing (as the node does once per map). Ratio: the 1000 ms target.
"""
from __future__ import annotations

import math

import numpy as np

import amcl_fixtures as F
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.localization.global_search import GlobalSearch
from diffbot_nav_py.localization.scan_stitching import stitch_scans
from diffbot_nav_py.mapio import OccupancyMap
from timing import best_cpu_time

TARGET = 1.0          # [s] per search
RES = 0.05


def office_map(resolution: float = RES, seed: int = 3) -> OccupancyMap:
    """20 x 20 m office: corridor y in [9, 11], rooms south and north of it, furniture."""
    n = int(round(20.0 / resolution))
    info = GridInfo(resolution, n, n, 0.0, 0.0)
    c = (np.arange(n) + 0.5) * resolution
    x, y = np.meshgrid(c, c)
    data = np.zeros((n, n), dtype=np.int8)

    def box(x0, y0, x1, y1):
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)

    t = 0.1                                            # wall thickness
    walls = ~box(t, t, 20 - t, 20 - t)
    walls |= box(0, 9 - t, 20, 9) | box(0, 11, 20, 11 + t)          # corridor walls
    south = [0, 3.5, 8.0, 11.5, 16.0, 20]
    north = [0, 5.0, 9.5, 14.0, 20]
    for xs in south[1:-1]:
        walls |= box(xs, 0, xs + t, 9)
    for xs in north[1:-1]:
        walls |= box(xs, 11, xs + t, 20)
    walls |= box(16.0, 4.5, 20, 4.5 + t)               # the south-east room split in two
    walls |= box(5.0, 15.5, 9.5, 15.5 + t)             # and one northern room
    rng = np.random.default_rng(seed)
    doors = []
    for lo, hi in zip(south[:-1], south[1:]):          # doors into the corridor, varied places
        d = lo + 0.4 + rng.uniform(0, hi - lo - 1.7)
        doors.append(box(d, 8.7, d + 0.9, 9.3))
    for lo, hi in zip(north[:-1], north[1:]):
        d = lo + 0.4 + rng.uniform(0, hi - lo - 1.7)
        doors.append(box(d, 10.7, d + 0.9, 11.4))
    doors.append(box(17.0, 4.3, 17.9, 4.8))
    doors.append(box(6.0, 15.3, 6.9, 15.8))
    for d in doors:
        walls &= ~d
    data[walls] = 100
    # furniture: desks (1.2 x 0.6) and cabinets (0.4 x 1.0) against walls or free-standing
    rooms = [(lo + 0.3, 0.3, hi - 0.3, 8.6) for lo, hi in zip(south[:-1], south[1:])]
    rooms += [(lo + 0.3, 11.5, hi - 0.3, 19.7) for lo, hi in zip(north[:-1], north[1:])]
    for x0, y0, x1, y1 in rooms:
        for _ in range(rng.integers(2, 5)):
            w, h = (1.2, 0.6) if rng.random() < 0.6 else (0.4, 1.0)
            if rng.random() < 0.5:
                w, h = h, w
            bx = rng.uniform(x0, max(x0, x1 - w))
            by = rng.uniform(y0, max(y0, y1 - h))
            data[box(bx, by, bx + w, by + h)] = 100
    for px in (3.0, 8.5, 13.0, 17.5):                  # corridor pillars
        data[(x - px) ** 2 + (y - 10.0) ** 2 <= 0.15 ** 2] = 100
    data[box(14.0 + t + 0.01, 11.0 + t + 0.01, 20 - t - 0.01, 20 - t - 0.01) & (data == 0)] = -1
    return OccupancyMap(data, info)


def kinect_turn(occupancy: OccupancyMap, pose, seed: int = 0):
    """The scans of a full turn on the spot starting at ``pose``: ([(odom pose, beam headings,
    ranges)], the true map pose at the last scan)."""
    rng = np.random.default_rng(seed)
    angles = F.kinect_angles()
    lo, hi = F.KINECT_RANGE
    step = 0.06
    scans = []
    odom = np.zeros(3)
    truth = np.asarray(pose, dtype=float)
    for i in range(int(round(2 * math.pi / step))):
        if i:
            truth = truth + (0.0, 0.0, step)
            odom = odom + (rng.normal(0, 0.002), rng.normal(0, 0.002), step * (1 + rng.normal(0, 0.02)))
        r = F.simulate_scan(occupancy, tuple(truth), angles, hi + 1.0, rng)
        r[(r < lo) | (r > hi)] = np.nan
        scans.append((tuple(odom), angles, r))
    return scans, tuple(truth)


def hall_map(resolution: float = RES, seed: int = 1) -> OccupancyMap:
    """20 x 20 m hall with 40 boxes / wall pieces and 25 pillars placed at random: nothing
    repeats, so few poses score near the best and the search has to go down to keep_ratio x best
    (the expensive case; the office stops early at its 8th look-alike)."""
    n = int(round(20.0 / resolution))
    info = GridInfo(resolution, n, n, 0.0, 0.0)
    c = (np.arange(n) + 0.5) * resolution
    x, y = np.meshgrid(c, c)
    rng = np.random.default_rng(seed)
    data = np.zeros((n, n), dtype=np.int8)
    data[(x < 0.2) | (x > 19.8) | (y < 0.2) | (y > 19.8)] = 100
    for _ in range(40):
        w, h = rng.uniform(0.2, 3.0), rng.uniform(0.1, 0.6)
        if rng.random() < 0.5:
            w, h = h, w
        x0, y0 = rng.uniform(0, 20 - w), rng.uniform(0, 20 - h)
        data[(x >= x0) & (x <= x0 + w) & (y >= y0) & (y <= y0 + h)] = 100
    for _ in range(25):
        cx, cy, r = rng.uniform(1, 19), rng.uniform(1, 19), rng.uniform(0.1, 0.35)
        data[(x - cx) ** 2 + (y - cy) ** 2 <= r * r] = 100
    return OccupancyMap(data, info)


# (map, place, start pose of the turn, voxel of stitch_scans)
CASES = [("office", "room", (6.0, 4.0, 0.7), 0.05),
         ("office", "corridor", (12.0, 10.0, 2.0), 0.05),
         ("office", "corner of a small room", (18.9, 2.0, -2.5), 0.05),
         ("random hall", "A", (5.02, 5.03, 0.3), 0.05),
         ("random hall", "B", (12.3, 14.1, 2.0), 0.05),
         ("random hall", "B, 2.5 cm voxels", (12.3, 14.1, 2.0), 0.025),
         ("random hall", "B, 2 cm voxels", (12.3, 14.1, 2.0), 0.02)]


def case_points(occupancy: OccupancyMap, pose, seed: int = 0, voxel: float = 0.05):
    """(stitched points in the frame of the last scan's odom pose, true pose there)."""
    scans, truth = kinect_turn(occupancy, pose, seed)
    return stitch_scans(scans, scans[-1][0], voxel=voxel), truth


def rows():
    maps = {"office": office_map(), "random hall": hall_map()}
    searches = {name: GlobalSearch(m.occupied, m.free, m.info) for name, m in maps.items()}
    out = []
    for map_name, place, pose, voxel in CASES:
        search = searches[map_name]
        points, truth = case_points(maps[map_name], pose, voxel=voxel)
        result = {}

        def once():
            result["c"] = search.search(points)
        cpu = best_cpu_time(once, 2)
        stats = search.last_stats
        best = result["c"][0]
        error = math.hypot(best.x - truth[0], best.y - truth[1])
        found = "truth" if error < 0.1 else f"a look-alike {error:.0f} m off"
        out.append((f"global search 20x20 m @0.05 {map_name} ({place}): {len(points)} points, "
                    f"{stats['nodes'] / 1e3:.0f}k nodes, down to {stats['threshold']:.2f}, best = {found}",
                    cpu * 1e3, "ms", TARGET / cpu, "1000 ms target / measured"))
    return out


if __name__ == "__main__":
    for row in rows():
        print(row)
