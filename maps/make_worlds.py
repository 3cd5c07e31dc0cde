#!/usr/bin/python3
"""Generate the simulation worlds in maps/ (map_server yaml + pgm) from their layouts below.

Run from anywhere after ``source scripts/env.sh``: ``/usr/bin/python3 maps/make_worlds.py``
(rewrites maps/<world>.{pgm,yaml}).
Each world is drawn in metres in the map frame: everything starts solid, free areas are carved
out, furniture is drawn solid again. The robot's default start pose (0, 0, 0) is free in every
world, facing +x. Resolution 0.05 m (the thesis costmap resolution).
"""
from __future__ import annotations

import os

import numpy as np

from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.mapio import OccupancyMap, save_map

HERE = os.path.dirname(os.path.abspath(__file__))

RES = 0.05


class Canvas:
    def __init__(self, x0: float, y0: float, x1: float, y1: float) -> None:
        self.info = GridInfo(RES, int(round((x1 - x0) / RES)), int(round((y1 - y0) / RES)), x0, y0)
        self.data = np.full(self.info.shape, 100, dtype=np.int8)
        xs, ys = self.info.cell_to_world(np.arange(self.info.width), np.arange(self.info.height))
        self.x, self.y = np.meshgrid(xs, ys)

    def rect(self, x0, y0, x1, y1, value):
        m = (self.x >= min(x0, x1)) & (self.x <= max(x0, x1)) & (self.y >= min(y0, y1)) & (self.y <= max(y0, y1))
        self.data[m] = value

    def free(self, x0, y0, x1, y1):
        self.rect(x0, y0, x1, y1, 0)

    def solid(self, x0, y0, x1, y1):
        self.rect(x0, y0, x1, y1, 100)

    def disc(self, cx, cy, r, value=100):
        self.data[(self.x - cx) ** 2 + (self.y - cy) ** 2 <= r * r] = value

    def box(self, cx, cy, sx, sy):
        self.solid(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)

    def save(self, name):
        assert self.data[self.info.world_to_cell(0.0, 0.0)[::-1]] == 0, f"{name}: start not free"
        return save_map(OccupancyMap(self.data, self.info), os.path.join(HERE, name))


def lobby():
    """Thesis environment 1: a simple elevator lobby, 10 x 7 m, three elevator doors recessed
    in the north wall, two pillars, a bench, a corridor leaving east."""
    c = Canvas(-3.0, -3.5, 11.0, 5.5)
    c.free(-2.0, -2.5, 8.0, 4.5)                    # the lobby
    for x in (0.0, 2.5, 5.0):                       # elevator recesses 1.2 m wide, 0.3 m deep
        c.free(x, 4.5, x + 1.2, 4.8)
    c.free(8.0, 0.0, 10.5, 2.0)                     # corridor stub east (2 m wide)
    c.box(1.5, 1.0, 0.5, 0.5)                       # pillars
    c.box(5.0, 1.0, 0.5, 0.5)
    c.box(3.0, -2.2, 2.0, 0.45)                     # bench along the south wall
    c.box(-1.6, 3.9, 0.5, 0.9)                      # plant stand in the corner
    return c.save("lobby")


def room_corridor():
    """Thesis environment 2: a cluttered room (7 x 5 m: tables, chairs, shelves) whose door
    opens onto a 2 m corridor 16 m long."""
    c = Canvas(-2.5, -5.5, 15.5, 4.0)
    c.free(-1.5, -1.5, 5.5, 3.5)                    # the room
    c.free(2.0, -2.0, 3.0, -1.5)                    # door (1 m) in the south wall
    c.free(-1.5, -4.5, 14.5, -2.0)                  # the corridor, 2.5 m wide
    c.box(1.5, 2.0, 1.6, 0.8)                       # tables
    c.box(4.0, 2.3, 1.2, 0.8)
    c.box(4.2, 0.0, 0.8, 1.6)
    for cx, cy in ((1.0, 1.3), (2.0, 1.3), (1.0, 2.75), (2.0, 2.75), (3.6, 1.6), (4.4, 1.6),
                   (3.5, 0.0), (4.9, -0.5)):
        c.box(cx, cy, 0.4, 0.4)                     # chairs
    c.solid(-1.5, 1.0, -1.1, 3.5)                   # shelves on the west wall
    c.solid(5.1, 3.1, 5.5, 3.5)                     # bin in the corner
    c.box(0.0, -1.25, 1.0, 0.5)                     # cabinet by the south wall
    c.box(7.0, -4.3, 1.0, 0.4)                      # benches along the corridor
    c.box(11.0, -2.2, 0.6, 0.4)
    c.disc(13.5, -3.2, 0.3)                         # a pot plant
    return c.save("room_corridor")


def office_loop():
    """An office floor: a corridor loop (1.8 m wide) round a central block, four rooms off it
    through doors; for loop closure in SLAM and for long navigation goals."""
    c = Canvas(-2.0, -2.0, 18.0, 14.0)
    c.free(-1.0, -1.0, 17.0, 13.0)                  # everything, then the walls back in
    c.solid(0.8, 0.8, 15.2, 11.2)                   # the central block
    c.free(2.0, 2.0, 7.5, 5.5)                      # four rooms inside the block
    c.free(8.5, 2.0, 14.0, 5.5)
    c.free(2.0, 6.5, 7.5, 10.0)
    c.free(8.5, 6.5, 14.0, 10.0)
    c.free(4.0, 0.8, 5.0, 2.0)                      # doors 1 m wide onto the loop
    c.free(11.0, 0.8, 12.0, 2.0)
    c.free(4.0, 10.0, 5.0, 11.2)
    c.free(14.0, 7.5, 15.2, 8.5)
    c.box(4.75, 3.75, 1.5, 0.8)                     # furniture in the rooms
    c.box(11.25, 3.5, 0.8, 2.0)
    c.box(3.0, 9.0, 1.2, 0.6)
    c.box(12.0, 8.0, 1.5, 1.5)
    c.box(8.0, -0.6, 1.2, 0.6)                      # a copier in the south corridor
    return c.save("office_loop")


def open_hall():
    """A 20 x 14 m hall with a few pillars and crates: most walls lie beyond the Kinect's
    ~5 m, which starves AMCL (the thesis's reported limitation) and favours the lidar preset."""
    c = Canvas(-3.0, -8.0, 19.0, 8.0)
    c.free(-2.0, -7.0, 18.0, 7.0)
    for x in (3.0, 9.0, 15.0):
        for y in (-3.5, 3.5):
            c.box(x, y, 0.6, 0.6)                   # pillars
    c.box(6.0, 0.0, 1.2, 1.2)                       # crates
    c.box(12.5, -1.0, 1.0, 2.0)
    return c.save("open_hall")


def test_room():
    """A 6 x 4 m room with one pillar: the small world of the rostests."""
    c = Canvas(-2.5, -2.5, 5.5, 2.5)
    c.free(-2.0, -2.0, 4.0, 2.0)
    c.box(2.5, 1.0, 0.5, 0.5)
    return c.save("test_room")


# look-alike worlds for global localisation (bench/global_localization_battery.py): each has
# places that look alike to a 57 deg Kinect with a 4 m range, and something a robot can reach
# by driving a couple of metres that tells them apart (a perfectly symmetric world cannot be
# localised by anyone).
def twin_rooms():
    """A 14 x 2 m corridor with two identical rooms off its north side (4.5 x 4.5 m each, the
    same 1 m door 1.75 m from the room's west wall, the same table, cabinet and chair), 6 m
    apart: from inside either room everything in sight is the same. The corridor's ends
    differ: the west end has a niche (1.2 m wide, 0.6 m deep) in its end wall and a bench
    against the south wall; the east end is a plain wall. Each door is within 4-5 m of an end."""
    c = Canvas(-2.5, -2.0, 13.5, 6.5)
    c.free(-1.5, -1.0, 12.5, 1.0)                   # the corridor, 2 m wide
    c.free(-2.1, -0.6, -1.5, 0.6)                   # niche in the west end wall
    c.box(0.0, -0.8, 1.2, 0.4)                      # bench along the south wall, west end
    for x0 in (0.5, 6.5):                           # the twin rooms (west edge x0), 0.2 m walls
        c.free(x0, 1.2, x0 + 4.5, 5.7)
        c.free(x0 + 1.75, 1.0, x0 + 2.75, 1.2)      # door, 1 m
        c.box(x0 + 1.5, 3.6, 1.2, 0.8)              # table
        c.box(x0 + 4.1, 5.0, 0.5, 0.9)              # cabinet in the north-east corner
        c.box(x0 + 3.0, 2.2, 0.4, 0.4)              # chair
    return c.save("twin_rooms")


def symmetric_hall():
    """A 10 x 8 m hall whose four pillars (0.5 m) stand 180 deg-symmetrically about its centre
    (2.5, 1.5), (-2.5, -1.5), (-1, 2.5), (1, -2.5): every place looks like the one opposite it
    under a half turn, except near one small feature, a 1.2 m door recess 0.4 m deep in the north
    wall at x 2.8..4.0 (its twin spot on the south wall is flat)."""
    c = Canvas(-6.0, -5.0, 6.0, 5.0)
    c.free(-5.0, -4.0, 5.0, 4.0)                    # the hall
    for x, y in ((2.5, 1.5), (-1.0, 2.5)):          # pillars and their half-turn twins
        c.box(x, y, 0.5, 0.5)
        c.box(-x, -y, 0.5, 0.5)
    c.free(2.8, 4.0, 4.0, 4.4)                      # the one asymmetric feature: a door recess
    return c.save("symmetric_hall")


def long_corridor():
    """A 19 x 2 m corridor (x -1..18), flat walls for most of its length with three recesses of
    different sizes (north 1.0 m at x 1.5, south 1.5 m at x 5, north 0.8 m at x 12; widths and
    depths differ so no two look alike) and different ends: the west end a plain wall, the
    east end a bench across its north half. Between x 6.5 and 12 (5.5 m) the walls are bare:
    a robot there sees two parallel walls and must drive to a recess to know where it is."""
    c = Canvas(-1.5, -2.0, 18.5, 2.0)
    c.free(-1.0, -1.0, 18.0, 1.0)                   # the corridor
    c.free(1.5, 1.0, 2.5, 1.3)                      # recesses: north 1.0 x 0.3 m
    c.free(5.0, -1.5, 6.5, -1.0)                    # south 1.5 x 0.5 m
    c.free(12.0, 1.0, 12.8, 1.4)                    # north 0.8 x 0.4 m
    c.box(17.6, 0.45, 0.8, 1.1)                     # bench at the east end, north half
    return c.save("long_corridor")


if __name__ == "__main__":
    for make in (lobby, room_corridor, office_loop, open_hall, test_room, twin_rooms,
                 symmetric_hall, long_corridor):
        print(*make())
