#!/usr/bin/python3
"""rostest client: move_base's costmaps on a bag recorded from the simulator, against the truth.

The test plays the bag itself (rosbag Python API, ``/clock`` from the bag's times), paced: at
most ``~rate`` × real time, and it waits (wall time, up to ``~catch_up_timeout``) whenever the
local costmap's last publication lags the bag by more than a second, so a loaded machine slows
the replay down instead of dropping scans. Replayed: ``/tf_static``, ``/tf`` (odom -> base_link),
``/odom``, ``/scan`` and, as a perfect localisation in place of amcl, ``map -> odom`` =
ground truth ∘ odometry⁻¹ at each ground-truth stamp. The world's obstacles come from the bag's
``/sim/obstacles`` (what sim_world had placed; none is in the static map).

Snapshots (``~snapshots``: name, bag time from the start [s]): the first local and global
costmap published at or after that time. Ground truth at a snapshot, from the simulator's
geometry alone (not from the scans): the walls and each obstacle's footprint rasterised at
1 cm; for every scan so far, rays from the true sensor pose (ground truth ∘ the URDF mount)
cast against the walls and the obstacles standing at that moment: one per beam (the scan's
angles) up to ``raytrace_range`` gives the floor *seen free*, four per beam (over the beam's
width) give the *seen outline*, the obstacle cells hit within [range_min, ``obstacle_range``).

Asserted (the thresholds are parameters):

- lethal cells (100) near the obstacles: precision (share within 1 cell of a true footprint)
  and recall (share of the seen outline with a lethal cell within 1 cell), in the local costmap
  (odom frame: the truth is moved there by map -> odom) and in the global costmap (lethal cells
  next to the static map's walls left out: they are the static layer's);
- clearing: no lethal cell on the floor seen free (farther than 1.5 cells from the obstacles
  standing); a removed obstacle (the person walked away) leaves no lethal cell within 1 cell of
  where it stood, where it had more than 5 before;
- inflation: every known cell equals upstream's value for its distance to the nearest lethal
  cell of the same grid: 254 at 0, 253 up to the inscribed radius, else
  floor(252·exp(-cost_scaling_factor·(d - inscribed_radius))) within ceil(inflation_radius /
  resolution) cells, else 0; translated to OccupancyGrid values as Costmap2DPublisher does
  (0 -> 0, 1..252 -> 1 + 97·(c - 1) / 251, 253 -> 99, 254 -> 100, 255 -> -1);
- inflation against the truth: cells seen free within the inflation radius of the seen outlines
  (and far from walls) hold a value between those for their true distance ± 1 cell; cells
  whose nearest seen outline point lies within a cell of the outline's unseen part (the ends of
  the visible arc, where a beam's exact angle decides) are left out;
- the global costmap has the static map's walls lethal; the local rolling window moved.

Inscribed radius: of the footprint padded by ``footprint_padding`` (default 0.01 m) as
costmap_2d pads it. ``~dump``: a .npz path to save the snapshot grids for a look offline.
"""
import math
import threading
import time
import unittest

import numpy as np
import rosbag
import rospy
import rostest
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Clock
from scipy import ndimage
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

from diffbot_base.conversions import quaternion_to_yaw, yaw_to_quaternion
from diffbot_base.geometry import compose, inverse, matrix_to_yaw, strip_frame, transform_points
from diffbot_base.ros.tf import transform_to_matrix
from diffbot_nav_py import grid
from diffbot_nav_py.conversions import msg_to_occupancy_map
from diffbot_nav_py.evaluation import map_precision_recall
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.mapio import load_map
from diffbot_nav_py.ros.sim_markers import array_to_obstacles

FINE = 0.01                      # resolution of the ground-truth rasters [m]
LOCAL, GLOBAL = "local_costmap", "global_costmap"


def pose_of(p):
    return (p.position.x, p.position.y, quaternion_to_yaw(p.orientation))


# -- upstream's cost function and value translation, written out from costmap_2d ----------------
def upstream_cost(d, inscribed, factor, radius, resolution):
    """InflationLayer::computeCost for distances d [m] (array), 0 beyond the cell radius."""
    d = np.asarray(d, dtype=float)
    cell_radius = max(0.0, math.ceil(radius / resolution)) * resolution   # cellDistance()
    cost = np.floor(252.0 * np.exp(-factor * (d - inscribed)))
    cost = np.where(d <= inscribed, 253, cost)
    cost = np.where(d <= 0.0, 254, cost)
    cost = np.where(d > cell_radius + 1e-9, 0, cost)
    return cost.astype(np.int64)


def translate(cost):
    """Costmap2DPublisher's cost_translation_table_."""
    cost = np.asarray(cost, dtype=np.int64)
    out = 1 + (97 * (cost - 1)) // 251
    out = np.where(cost == 0, 0, out)
    out = np.where(cost == 253, 99, out)
    out = np.where(cost == 254, 100, out)
    return np.where(cost == 255, -1, out)


def inscribed_radius(footprint):
    """Smallest distance from the robot's centre to the footprint's edges (costmap_2d)."""
    fp = np.asarray(footprint, dtype=float)
    best = math.inf
    for a, b in zip(fp, np.roll(fp, -1, axis=0)):
        ab = b - a
        t = np.clip(-a.dot(ab) / max(ab.dot(ab), 1e-12), 0.0, 1.0)
        best = min(best, float(np.hypot(*(a + t * ab))))
    return best


# -- ground truth -----------------------------------------------------------------------------------
def obstacle_raster(obstacles, info):
    """Bool grid (fine) of the cells whose centres lie inside any obstacle."""
    cx, cy = info.cell_to_world(np.arange(info.width), np.arange(info.height))
    xx, yy = np.meshgrid(cx, cy)
    out = np.zeros(info.shape, dtype=bool)
    for o in obstacles:
        out |= o.contains(xx, yy)
    return out


def cells_world(info, frame_in_world):
    """World (x, y) of every cell centre of a grid whose frame sits at ``frame_in_world``."""
    cx, cy = info.cell_to_world(np.arange(info.width), np.arange(info.height))
    xx, yy = np.meshgrid(cx, cy)
    world = transform_points(np.column_stack([xx.ravel(), yy.ravel()]), frame_in_world)
    return world[:, 0].reshape(xx.shape), world[:, 1].reshape(xx.shape)


def lookup(dist, info, x, y, outside=np.inf):
    c, r = info.world_to_cell(x, y)
    ok = info.in_bounds(c, r)
    out = np.full(np.shape(x), outside, dtype=float)
    out[ok] = dist[r[ok], c[ok]]
    return out


class Replay:
    """Plays the bag paced on the costmaps and keeps the snapshots."""

    def __init__(self):
        self.bag_path = rospy.get_param("~bag")
        self.rate = float(rospy.get_param("~rate", 1.0))
        self.catch_up_timeout = float(rospy.get_param("~catch_up_timeout", 30.0))
        self.snapshot_times = dict(rospy.get_param("~snapshots"))
        self.lock = threading.Lock()
        self.last_stamp = {LOCAL: None, GLOBAL: None}
        self.snapshots = {}          # (name, costmap) -> OccupancyGrid
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
        self.tf_static_pub = rospy.Publisher("/tf_static", TFMessage, queue_size=10, latch=True)
        self.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=20)
        self.odom_pub = rospy.Publisher("odom", Odometry, queue_size=20)
        for name in (LOCAL, GLOBAL):
            rospy.Subscriber(f"move_base/{name}/costmap", OccupancyGrid, self.on_costmap,
                             callback_args=name, queue_size=5)
        # the truth the asserts need, gathered while playing
        self.static = []             # TransformStamped of /tf_static
        self.map_to_odom = []        # (t, pose)
        self.truth = []              # (t, pose of base_link in the world)
        self.scans = []              # (t, LaserScan)
        self.obstacle_sets = []      # (t, [Obstacle])
        self.start = None
        self.played = 0

    def on_costmap(self, msg, name):
        t = msg.header.stamp.to_sec()
        with self.lock:
            self.last_stamp[name] = t
            for snap, rel in self.snapshot_times.items():
                if (snap, name) not in self.snapshots and t >= self.start + rel - 1e-6:
                    self.snapshots[(snap, name)] = msg

    def wait(self, condition, timeout, what):
        deadline = time.time() + timeout
        while not condition():
            if rospy.is_shutdown() or time.time() > deadline:
                rospy.logwarn("check_costmap_bag: gave up waiting (%.0f s) for %s", timeout, what)
                return False
            time.sleep(0.02)
        return True

    def publish_clock(self, t):
        self.clock_pub.publish(Clock(clock=rospy.Time.from_sec(t)))

    def play(self):
        with rosbag.Bag(self.bag_path) as bag:
            messages = [(topic, msg, t.to_sec()) for topic, msg, t in bag.read_messages()]
        self.start = messages[0][2]
        # move_base up: the costmaps subscribe the scan (one connection per node), the clock
        self.wait(lambda: self.scan_pub.get_num_connections() >= 1
                  and self.clock_pub.get_num_connections() >= 1, 60.0, "move_base's subscriptions")
        self.publish_clock(self.start)
        wall0, sim_t, last_odom = time.time(), self.start, None
        last_gate = self.start
        for topic, msg, t in messages:
            # the clock up to this message, in 20 ms steps, at most `rate` x real time
            while sim_t < t - 1e-9 and not rospy.is_shutdown():
                sim_t = min(t, sim_t + 0.02)
                delay = wall0 + (sim_t - self.start) / self.rate - time.time()
                if delay > 0:
                    time.sleep(delay)
                self.publish_clock(sim_t)
                if sim_t - last_gate >= 0.5:
                    last_gate = sim_t
                    if not self.gate(sim_t):
                        wall0 = time.time() - (sim_t - self.start) / self.rate
            if topic == "/tf_static":
                self.static.extend(msg.transforms)
                self.tf_static_pub.publish(msg)
            elif topic == "/tf":
                self.tf_pub.publish(msg)
            elif topic == "/odom":
                last_odom = msg
                self.odom_pub.publish(msg)
            elif topic == "/scan":
                self.scans.append((t, msg))
                self.scan_pub.publish(msg)
            elif topic == "/sim/obstacles":
                self.obstacle_sets.append((t, array_to_obstacles(msg)))
            elif topic == "/base_pose_ground_truth":
                truth = pose_of(msg.pose.pose)
                self.truth.append((t, truth))
                if last_odom is not None:
                    # perfect localisation: map -> odom so that map -> base_link is the truth
                    m2o = compose(truth, inverse(pose_of(last_odom.pose.pose)))
                    self.map_to_odom.append((t, m2o))
                    tf = TransformStamped()
                    tf.header.stamp = msg.header.stamp
                    tf.header.frame_id, tf.child_frame_id = "map", "odom"
                    tf.transform.translation.x, tf.transform.translation.y = m2o[0], m2o[1]
                    tf.transform.rotation = yaw_to_quaternion(m2o[2])
                    self.tf_pub.publish(TFMessage([tf]))
            self.played += 1
        # the last snapshots: keep the clock going a little (no new data) until they are in
        end = sim_t
        while not self.all_snapshots() and sim_t < end + 3.0 and not rospy.is_shutdown():
            sim_t += 0.02
            time.sleep(0.02 / self.rate)
            self.publish_clock(sim_t)
        self.wait(self.all_snapshots, 10.0, "the last snapshots")

    def all_snapshots(self):
        with self.lock:
            return len(self.snapshots) == 2 * len(self.snapshot_times)

    def gate(self, sim_t):
        """Hold the bag while the local costmap lags more than 1 s or a due snapshot is missing."""
        def caught_up():
            with self.lock:
                last = self.last_stamp[LOCAL]
                due = [s for s, rel in self.snapshot_times.items() if sim_t >= self.start + rel + 1.5
                       and not all((s, n) in self.snapshots for n in (LOCAL, GLOBAL))]
            return last is not None and last >= sim_t - 1.0 and not due
        if caught_up():
            return True
        # the clock is held: a lagging costmap timer fires late, stamped with the held time
        deadline = time.time() + self.catch_up_timeout
        while not caught_up() and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.05)
        if not caught_up():
            rospy.logwarn("check_costmap_bag: the costmaps lag the bag at %.1f s", sim_t - self.start)
        return False


class CostmapBagTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("check_costmap_bag")
        cls.replay = Replay()
        wall = time.time()
        cls.replay.play()
        rospy.loginfo("check_costmap_bag: played %d messages in %.1f s of wall time; snapshots %s",
                      cls.replay.played, time.time() - wall, sorted(cls.replay.snapshots))
        cls.world = load_map(rospy.get_param("~world"))
        ns = "/move_base/local_costmap/"
        cls.obstacle_range = float(rospy.get_param(ns + "obstacle_range"))
        cls.raytrace_range = float(rospy.get_param(ns + "raytrace_range"))
        cls.inflation_radius = float(rospy.get_param(ns + "inflation_radius"))
        cls.cost_scaling_factor = float(rospy.get_param(ns + "cost_scaling_factor"))
        # costmap_2d pads the footprint by footprint_padding (default 0.01 m) along x and y
        padding = float(rospy.get_param(ns + "footprint_padding", 0.01))
        footprint = np.asarray(rospy.get_param(ns + "footprint"), dtype=float)
        cls.inscribed = inscribed_radius(footprint + padding * np.sign(footprint))
        cls.min_precision = rospy.get_param("~min_precision", 0.9)
        cls.min_recall = rospy.get_param("~min_recall", 0.9)
        cls.min_inflation_match = rospy.get_param("~min_inflation_match", 0.95)
        cls.figures = {}
        cls.truth_cache = {}
        dump = rospy.get_param("~dump", "")
        if dump:   # the snapshots, for a look offline
            np.savez_compressed(dump, **{f"{s}_{n}": msg_to_occupancy_map(m).data
                                         for (s, n), m in cls.replay.snapshots.items()},
                                **{f"{s}_{n}_info": np.array([m.info.resolution, m.info.width, m.info.height,
                                                                m.info.origin.position.x,
                                                                m.info.origin.position.y])
                                   for (s, n), m in cls.replay.snapshots.items()})
        # the sensor in base_link (the URDF's fixed joints, from the bag's /tf_static)
        cls.mount = cls.sensor_mount(cls.replay.static, "base_link", cls.replay.scans[0][1].header.frame_id)
        cls.cast_truth_rays()

    @classmethod
    def tearDownClass(cls):
        for key in sorted(cls.figures):
            rospy.loginfo("check_costmap_bag: %s: %s", key, cls.figures[key])

    @staticmethod
    def sensor_mount(transforms, base, frame):
        parent = {strip_frame(t.child_frame_id): t for t in transforms}
        m = np.eye(4)
        while frame != base:
            t = parent[frame]
            m = transform_to_matrix(t) @ m
            frame = strip_frame(t.header.frame_id)
        return m

    # -- truth at a snapshot -------------------------------------------------------------------
    @classmethod
    def obstacles_at(cls, t):
        current = []
        for ts, obstacles in cls.replay.obstacle_sets:
            if ts <= t + 1e-6:
                current = obstacles
        return current

    @staticmethod
    def pose_at(series, t):
        times = np.array([ts for ts, _ in series])
        return series[int(np.clip(np.searchsorted(times, t + 1e-6) - 1, 0, len(series) - 1))][1]

    def truth_at(self, snap):
        if snap not in self.truth_cache:
            self.truth_cache[snap] = self._truth_at(snap)
        return self.truth_cache[snap]

    @classmethod
    def cast_truth_rays(cls):
        """One ray per beam of every scan, from the true sensor pose, against the walls and the
        obstacles standing at that moment (1 cm rasters): per scan the time, the sensor position,
        the ray ends (the hit, or raytrace_range) and the id of the obstacle hit ('' for none or
        a wall) where the hit is within [range_min, obstacle_range)."""
        w = cls.world.info      # the whole world at 1 cm (the rays start from the sensor)
        k = int(round(w.resolution / FINE))
        info = GridInfo(FINE, w.width * k, w.height * k, w.origin_x, w.origin_y)
        walls = np.kron(cls.world.occupied, np.ones((k, k), dtype=bool))
        ever = {o.id: o for _, obs in cls.replay.obstacle_sets for o in obs}
        ids = sorted(ever)
        labels = np.zeros(info.shape, dtype=np.int16)      # 1 + index into ids
        for i, oid in enumerate(ids):
            labels[obstacle_raster([ever[oid]], info)] = i + 1
        cls.fine_info, cls.ever = info, ever
        rays = []
        for ts, scan in cls.replay.scans:
            standing = {o.id for o in cls.obstacles_at(ts)}
            blocked = walls | np.isin(labels, [ids.index(o) + 1 for o in standing])
            base = cls.pose_at(cls.replay.truth, ts)
            mount = (cls.mount[0, 3], cls.mount[1, 3], matrix_to_yaw(cls.mount))
            x, y, yaw = compose(base, mount)
            n = len(scan.ranges)
            # the beams for the free floor; 4 rays per beam for what of the obstacles is visible
            # (a beam's hit lies anywhere in its pixel column's width)
            a = yaw + scan.angle_min + scan.angle_increment * np.arange(n)
            dense = yaw + scan.angle_min + scan.angle_increment * (np.arange(4 * n) / 4.0 - 0.375)
            r = grid.raycast(blocked, info, x, y, np.concatenate([a, dense]), cls.raytrace_range)
            # the cell a ray hits: 1/10 of a cell past where it enters
            aa = np.concatenate([a, dense])
            hx, hy = x + (r + 0.1 * FINE) * np.cos(aa), y + (r + 0.1 * FINE) * np.sin(aa)
            hc, hr = info.world_to_cell(hx, hy)
            ok = info.in_bounds(hc, hr) & (r < cls.raytrace_range)
            label = np.zeros(r.size, dtype=np.int16)
            label[ok] = labels[hr[ok], hc[ok]] * ~walls[hr[ok], hc[ok]]
            marked = (label > 0) & (r >= scan.range_min) & (r < cls.obstacle_range)
            hit_id = np.array(ids + [""], dtype=object)[np.where(marked, label - 1, len(ids))]
            rb = r[:n]
            rays.append((ts, x, y, x + rb * np.cos(a), y + rb * np.sin(a), hx[n:], hy[n:], hit_id[n:],
                         rb >= scan.range_min))
        cls.rays = rays

    def _truth_at(self, snap):
        """At a snapshot: the fine grid, the footprints of the obstacles standing, the outline
        cells of those the Kinect saw, the removed obstacles' footprints and the list of them, and
        the free segments the rays crossed so far ((x0, y0, x1, y1) arrays, world frame)."""
        t = self.replay.start + self.replay.snapshot_times[snap]
        info = self.fine_info
        present = self.obstacles_at(t)
        present_ids = {o.id for o in present}
        removed = [o for oid, o in self.ever.items() if oid not in present_ids]
        seen = np.zeros(info.shape, dtype=bool)
        free = []
        for ts, x, y, ex, ey, hx, hy, hit_id, valid in self.rays:
            if ts > t + 1e-6:
                break
            mine = np.isin(hit_id, list(present_ids))
            c, r = info.world_to_cell(hx[mine], hy[mine])
            ok = info.in_bounds(c, r)
            seen[r[ok], c[ok]] = True
            free.append((np.full(valid.sum(), x), np.full(valid.sum(), y), ex[valid], ey[valid]))
        free = tuple(np.concatenate(parts) for parts in zip(*free))
        occupied = obstacle_raster(present, info)
        return info, occupied, seen & occupied, obstacle_raster(removed, info), removed, free

    def free_cells(self, cm_info, frame_in_world, free, footprints):
        """Bool grid of the costmap's cells the truth rays crossed (the end cells excluded),
        farther than 1.5 cells from the obstacles standing (``footprints``, fine raster)."""
        inv = inverse(frame_in_world)
        x0, y0, x1, y1 = free
        fx0, fy0 = transform_points(np.column_stack([x0, y0]), inv).T
        fx1, fy1 = transform_points(np.column_stack([x1, y1]), inv).T
        cols, rows, _ = grid.trace_rays(cm_info, fx0, fy0, fx1, fy1)
        mask = np.zeros(cm_info.shape, dtype=bool)
        mask[rows, cols] = True
        x, y = cells_world(cm_info, frame_in_world)
        near = lookup(grid.distance_field(footprints, FINE), self.fine_info, x, y) <= 1.5 * cm_info.resolution
        return mask & ~near

    def costmap(self, snap, name):
        msg = self.replay.snapshots.get((snap, name))
        self.assertIsNotNone(msg, f"no {name} published after snapshot '{snap}'")
        grid_map = msg_to_occupancy_map(msg)
        if name == LOCAL:
            frame_in_world = self.pose_at(self.replay.map_to_odom, msg.header.stamp.to_sec())
        else:
            frame_in_world = (0.0, 0.0, 0.0)
        return grid_map, frame_in_world

    def wall_distance(self, info, frame_in_world):
        """Distance [m] from each cell of a costmap to the static map's walls."""
        walls = grid.distance_field(self.world.occupied, self.world.info.resolution)
        x, y = cells_world(info, frame_in_world)
        return lookup(walls, self.world.info, x, y)

    # -- the checks ------------------------------------------------------------------------------
    def check_lethal(self, snap, name):
        fine, occupied, seen, removed_raster, removed, free = self.truth_at(snap)
        cm, frame = self.costmap(snap, name)
        lethal = cm.data == 100
        near_wall = self.wall_distance(cm.info, frame) <= 2.5 * cm.info.resolution
        lethal &= ~near_wall
        # clearing: no lethal cell where the rays saw free floor
        free_cells = self.free_cells(cm.info, frame, free, occupied) & ~near_wall
        wrong = int((free_cells & (cm.data == 100)).sum())
        self.figures[f"{snap} {name} free"] = (f"{wrong} lethal of {int(free_cells.sum())} cells the "
                                               "rays crossed (> 1.5 cells from the obstacles standing)")
        self.assertGreater(free_cells.sum(), 500)
        self.assertEqual(wrong, 0, self.figures[f"{snap} {name} free"])
        self.assertGreater(seen.sum(), 20, f"{snap}: the Kinect saw no obstacle (truth)")
        p = map_precision_recall(lethal, cm.info, occupied, fine, 1.0, map_in_truth=frame)
        r = map_precision_recall(lethal, cm.info, seen, fine, 1.0, map_in_truth=frame)
        self.figures[f"{snap} {name} lethal"] = (f"precision {p.precision:.3f} of {p.map_cells} lethal "
                                                 f"cells, recall {r.recall:.3f} of {r.truth_cells} "
                                                 f"seen outline cells (1 cm)")
        self.assertGreaterEqual(p.precision, self.min_precision, self.figures[f"{snap} {name} lethal"])
        self.assertGreaterEqual(r.recall, self.min_recall, self.figures[f"{snap} {name} lethal"])
        return cm, frame, fine, seen, removed_raster, removed

    def check_removed(self, snap, name, expect_lethal_before):
        cm, frame, fine, _seen, removed_raster, removed = self.check_lethal(snap, name)
        if not removed:
            return
        # lethal cells within 1 cell of where the removed obstacles stood
        x, y = cells_world(cm.info, frame)
        to_removed = lookup(grid.distance_field(removed_raster, FINE), fine, x, y)
        stale = int(((cm.data == 100) & (to_removed <= cm.info.resolution)).sum())
        self.figures[f"{snap} {name} removed"] = f"{stale} lethal cells where {[o.id for o in removed]} stood"
        self.assertEqual(stale, 0, self.figures[f"{snap} {name} removed"])
        before, _ = self.costmap(expect_lethal_before, name)
        bx, by = cells_world(before.info, self.costmap(expect_lethal_before, name)[1])
        was = int(((before.data == 100) & (lookup(grid.distance_field(removed_raster, FINE), fine, bx, by)
                                           <= before.info.resolution)).sum())
        self.assertGreater(was, 5, f"{snap}: the removed obstacle was never lethal in the {name}")

    def check_inflation(self, snap, name):
        cm, frame = self.costmap(snap, name)
        res = cm.info.resolution
        args = (self.inscribed, self.cost_scaling_factor, self.inflation_radius, res)
        # 1. every known cell against the lethal cells of the same grid
        lethal = cm.data == 100
        d = ndimage.distance_transform_edt(~lethal) * res
        expected = translate(upstream_cost(d, *args))
        known = cm.data != -1
        same = float((cm.data[known] == expected[known]).mean())
        # 2. around the obstacles against the true distance to their seen outlines, +- 1 cell
        #    (asserted on the floor the Kinect saw in front of them; the whole ring is reported)
        fine, occupied, seen, _rr, _removed, free = self.truth_at(snap)
        x, y = cells_world(cm.info, frame)
        d_true = lookup(grid.distance_field(seen, FINE), fine, x, y)
        walls = self.wall_distance(cm.info, frame)
        # cells whose nearest seen outline point lies within a cell of the outline's unseen part
        # (the ends of the visible arc, where a beam's exact angle decides) are left out
        outline = occupied & ~ndimage.binary_erosion(occupied)
        unseen = outline & ~seen
        arc_end = seen & (grid.distance_field(unseen, FINE) <= res)
        _, (near_r, near_c) = ndimage.distance_transform_edt(~seen, return_indices=True)
        fc, fr = fine.world_to_cell(x, y)
        inside = fine.in_bounds(fc, fr)
        at_end = np.ones(x.shape, dtype=bool)
        at_end[inside] = arc_end[near_r[fr[inside], fc[inside]], near_c[fr[inside], fc[inside]]]
        ring = (d_true > res) & (d_true <= self.inflation_radius) & \
               (walls > self.inflation_radius + 2 * res) & known & ~at_end
        in_front = ring & self.free_cells(cm.info, frame, free, occupied)

        def share(region):
            hi = translate(upstream_cost(np.maximum(d_true[region] - res, 0.0), *args))
            lo = translate(upstream_cost(d_true[region] + res, *args))
            v = cm.data[region].astype(np.int64)
            return float(((v >= lo) & (v <= hi)).mean()) if region.any() else 0.0
        within, within_ring = share(in_front), share(ring)
        self.figures[f"{snap} {name} inflation"] = (
            f"{same:.4f} of {int(known.sum())} known cells equal upstream's value for their distance to "
            f"the grid's lethal cells; {within:.3f} of {int(in_front.sum())} cells seen free within the "
            f"inflation radius of the obstacles hold the value for the true distance +- 1 cell "
            f"({within_ring:.3f} of the whole ring of {int(ring.sum())} cells)")
        self.assertGreaterEqual(same, 0.999, self.figures[f"{snap} {name} inflation"])
        self.assertGreater(in_front.sum(), 40)
        self.assertGreaterEqual(within, self.min_inflation_match, self.figures[f"{snap} {name} inflation"])

    # -- tests -------------------------------------------------------------------------------------
    def test_1_obstacles_lethal_where_seen(self):
        for name in (LOCAL, GLOBAL):
            self.check_lethal("obstacles", name)

    def test_2_removed_obstacle_cleared(self):
        for name in (LOCAL, GLOBAL):
            self.check_removed("removed", name, "obstacles")

    def test_3_after_driving(self):
        for name in (LOCAL, GLOBAL):
            self.check_removed("driven", name, "obstacles")
        local, _ = self.costmap("driven", LOCAL)
        first, _ = self.costmap("obstacles", LOCAL)
        self.assertNotEqual(local.info.origin_x, first.info.origin_x, "the rolling window did not move")

    def test_4_inflation(self):
        for snap in ("obstacles", "removed", "driven"):
            for name in (LOCAL, GLOBAL):
                self.check_inflation(snap, name)

    def test_5_static_walls_in_global(self):
        cm, frame = self.costmap("obstacles", GLOBAL)
        walls = self.world.occupied
        self.assertEqual(cm.info.shape, self.world.info.shape)
        self.assertTrue((cm.data[walls] == 100).all(), "the static map's walls are not lethal")


if __name__ == "__main__":
    rostest.rosrun("diffbot_tests", "check_costmap_bag", CostmapBagTest)
