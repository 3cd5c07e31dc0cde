"""Record a simulated drive deterministically in simulated time: the data of the test bags. No ROS.

The live simulated robot (sim.launch) is a chain of nodes; this module steps the same library
objects in one loop, in simulated time, so a drive is reproducible to the bit and needs no master:

- the operator: :class:`diffbot_nav_py.teleop.WaypointTour` (scripted_operator's logic) on the
  ground-truth pose (as sim.launch remaps scripted_operator's ``pose``), ``cmd_vel`` at its rate,
  optionally after a turn on the spot (``spin``);
- the Arduino: :class:`diffbot_base.firmware_model.FirmwareModel` (firmware_sim), which turns
  ``cmd_vel`` into wheel speeds and emits the encoder-measured ``rpm`` samples every loop;
- the world and body: :class:`.world.World` + :class:`.robot.SimulatedRobot` (sim_world) stepped at
  ``update_rate`` with the true wheel speeds, wheel slip optional; teleports by ``robot.reset``
  (kidnapping: the wheels and the odometry know nothing of it);
- the odometry: :class:`diffbot_base.odometry.WheelOdometry` (base_controller) on each ``rpm``
  sample;
- the sensor: :class:`.render.DepthCamera` + :func:`diffbot_nav_py.depth_to_scan.depth_to_scan`
  (kinect_sim -> depthimage_to_laserscan, through the 16UC1 millimetre image) or
  :class:`.render.Lidar` (lidar_sim), mounted where the URDF puts the sensor frame;
- a gyro (``gyro``, the yaw rate base_controller blends with ``use_imu``): the true yaw rate
  averaged over each ``1/gyro_rate`` period, plus optional noise (the live simulator has no IMU).

:func:`record` yields :class:`Event` objects in time order; ``tests/record_bags.py`` turns them into
ROS messages and writes the bags. With a ``driver`` (closed loop: a controller that reads the
events and commands the robot, :mod:`diffbot_nav_py.localization.battery`) the driver replaces the
operator.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field, replace
from typing import Callable, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from diffbot_base.geometry import homogeneous_matrix, matrix_to_yaw, pose2d_to_matrix, rpy_to_quaternion
from diffbot_base.firmware_model import FirmwareConfig, FirmwareModel
from diffbot_base.odometry import OdometryConfig, WheelOdometry
from diffbot_base.params import check_ranges, ranged

from ..depth_to_scan import DepthToScanConfig, depth_to_metres, depth_to_scan
from ..teleop import OperatorConfig, WaypointTour
from .render import DepthCamera, DepthCameraConfig, Lidar, LidarConfig, depth_to_16uc1
from .robot import RobotConfig, SimulatedRobot
from .world import Obstacle, World

SENSORS = ("kinect", "lidar", "none")
Pose = Tuple[float, float, float]


# URDF -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FixedJoint:
    """A fixed URDF joint: child's pose in the parent (translation [m], quaternion x, y, z, w)."""

    parent: str
    child: str
    xyz: Tuple[float, float, float]
    quaternion: Tuple[float, float, float, float]

    def matrix(self) -> np.ndarray:
        return homogeneous_matrix(self.xyz, self.quaternion)


def fixed_joints(urdf_path: str) -> List[FixedJoint]:
    """The fixed joints of a URDF: what robot_state_publisher sends on /tf_static."""
    root = ElementTree.parse(urdf_path).getroot()
    joints = []
    for joint in root.iter("joint"):
        if joint.get("type") != "fixed":
            continue
        origin = joint.find("origin")
        xyz = tuple(float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None
                                       else "0 0 0").split())
        rpy = tuple(float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None
                                       else "0 0 0").split())
        joints.append(FixedJoint(joint.find("parent").get("link"), joint.find("child").get("link"),
                                 xyz, rpy_to_quaternion(*rpy)))
    return joints


def frame_in_base(joints: Sequence[FixedJoint], base: str, frame: str) -> np.ndarray:
    """4x4 pose of ``frame`` in ``base`` through the joint tree (ValueError if not connected)."""
    parent_of: Dict[str, FixedJoint] = {j.child: j for j in joints}
    m = np.eye(4)
    current = frame
    while current != base:
        if current not in parent_of:
            raise ValueError(f"frame '{frame}' is not below '{base}' in the URDF")
        joint = parent_of[current]
        m = joint.matrix() @ m
        current = joint.parent
    return m


# the scenario -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Teleport:
    """At simulated ``time`` [s] the robot is lifted to ``pose`` (world frame); the operator
    then turns it on the spot by ``spin`` [rad] (looking around) before resuming the tour."""

    time: float
    pose: Pose
    spin: float = 0.0


@dataclass(frozen=True)
class ObstacleChange:
    """At ``time`` [s] an obstacle is placed (``obstacle``) or removed (``remove`` = its id)."""

    time: float
    obstacle: Optional[Obstacle] = None
    remove: str = ""


@dataclass(frozen=True)
class Scenario:
    """One recorded drive. Times in simulated seconds from the start of the recording."""

    name: str
    world: str                                # map_server yaml of the world
    urdf: str                                 # the robot's URDF (sensor mount, /tf_static)
    waypoints: Sequence[Sequence[float]] = ()  # the operator's tour [[x, y], ...] (world frame)
    start: Pose = (0.0, 0.0, 0.0)             # initial pose in the world
    sensor: str = ranged("kinect", choices=SENSORS)
    scan_rate: float = ranged(5.0, gt=0)      # scans per simulated second [Hz]
    spin: float = 0.0                         # turn on the spot by this angle first [rad]
    lead_in: float = ranged(1.0, ge=0)        # stand still before driving [s]
    lead_out: float = ranged(1.0, ge=0)       # stand still after the tour [s]
    max_duration: float = ranged(600.0, gt=0)  # stop here even if the tour is not done [s]
    teleports: Sequence[Teleport] = ()
    obstacles: Sequence[ObstacleChange] = ()
    operator: OperatorConfig = field(default_factory=lambda: OperatorConfig(waypoints=[[0.0, 0.0]]))
    robot: RobotConfig = RobotConfig()
    firmware: FirmwareConfig = FirmwareConfig()
    odometry: OdometryConfig = OdometryConfig()
    camera: DepthCameraConfig = DepthCameraConfig()
    depth_to_scan: DepthToScanConfig = DepthToScanConfig()
    lidar: LidarConfig = LidarConfig()
    camera_frame: str = "camera_depth_optical_frame"
    lidar_frame: str = "laser"
    base_frame: str = "base_link"
    update_rate: float = ranged(100.0, gt=0)  # sim_world steps per second [Hz]
    ground_truth_rate: float = ranged(10.0, gt=0)  # base_pose_ground_truth [Hz]
    gyro_rate: float = ranged(10.0, gt=0)     # gyro readings per second [Hz] (10: with the firmware loop)
    gyro_noise: float = ranged(0.0, ge=0)     # std of the gyro's yaw rate [rad/s]
    wall_height: float = 2.5
    seed: int = 0

    def __post_init__(self) -> None:
        check_ranges(self)
        if self.waypoints:
            # replace(), not __dict__: OperatorConfig also holds derived attributes (looks)
            object.__setattr__(self, "operator",
                               replace(self.operator, waypoints=[list(p) for p in self.waypoints]))


@dataclass(frozen=True)
class Event:
    """Something the live robot would publish at ``time`` [s]. ``topic`` and ``data``:

    - ``rpm``: (left [rpm], right [rpm], loop dt [s]), the firmware's measurement;
    - ``gyro``: yaw rate [rad/s];
    - ``odom``: dict x, y, yaw, v, omega, covariance (6 diagonal values) from base_controller's
      odometry (odom -> base_link);
    - ``ground_truth``: dict x, y, yaw, v, omega in the world frame;
    - ``scan``: dict ranges (float32), angle_min, angle_max, angle_increment, range_min, range_max,
      scan_time, frame;
    - ``teleport``: the new pose; ``obstacles``: the list of obstacles now in the world;
    - ``collision``: what the robot ran into (the recording goes on, the robot stands).
    """

    time: float
    topic: str
    data: object


def _sensor_mount(scenario: Scenario) -> Tuple[str, np.ndarray]:
    joints = fixed_joints(scenario.urdf)
    frame = scenario.camera_frame if scenario.sensor == "kinect" else scenario.lidar_frame
    return frame, frame_in_base(joints, scenario.base_frame, frame)


def record(scenario: Scenario, driver: Optional[Callable[[float], Tuple[float, float]]] = None
           ) -> Iterator[Event]:
    """Run the scenario; yields its events in time order (deterministic for a given seed), times
    rounded to the nanosecond (the firmware's and the simulator's clocks then agree exactly).

    ``driver`` (optional) closes the loop: at each operator command step after ``lead_in`` the
    recorder calls ``driver(t)`` -> (v [m/s], omega [rad/s]) instead of the tour and the spins
    (the scenario's ``spin``, a teleport's ``spin``); ``waypoints`` are ignored. The drive ends at
    ``max_duration``, or ``lead_out`` after the first command step at which ``driver.done``
    (an optional attribute, false if absent) is true, checked before and after the call; once
    done the driver is not called again and the robot is commanded to stand. As this is a
    generator, the consumer has seen every event up to ``t`` (odom, scan, ground_truth,
    collision, ...) before ``driver(t)`` is asked, so it can feed the driver from them.
    Without a driver the recording is exactly the operator's."""
    for event in _record(scenario, driver):
        yield Event(round(event.time, 9), event.topic, event.data)


def _record(scenario: Scenario, driver=None) -> Iterator[Event]:
    sc = scenario
    world = World.load(sc.world, sc.wall_height)
    robot = SimulatedRobot(world, sc.robot, sc.start, rng=np.random.default_rng(sc.seed))
    if robot.state.in_collision:
        raise ValueError(f"{sc.name}: the start pose {sc.start} overlaps a wall or obstacle")
    firmware = FirmwareModel(sc.firmware, time=0.0)
    odometry = WheelOdometry(sc.odometry)
    tour = WaypointTour(sc.operator)
    sensor_rng = np.random.default_rng(sc.seed + 1)
    gyro_rng = np.random.default_rng(sc.seed + 2)
    camera = DepthCamera(sc.camera, sensor_rng) if sc.sensor == "kinect" else None
    lidar = Lidar(sc.lidar, sensor_rng) if sc.sensor == "lidar" else None
    mount = _sensor_mount(sc)[1] if sc.sensor != "none" else None

    dt = 1.0 / sc.update_rate
    every = lambda rate: max(1, int(round(sc.update_rate / rate)))  # noqa: E731
    cmd_every, gt_every, scan_every = every(sc.operator.rate), every(sc.ground_truth_rate), \
        every(sc.scan_rate)
    gyro_every = every(sc.gyro_rate)
    teleports = sorted(sc.teleports, key=lambda t: t.time)
    changes = sorted(sc.obstacles, key=lambda c: c.time)
    spin_left, spin_sign = abs(sc.spin), math.copysign(1.0, sc.spin)
    yaw_travelled = 0.0            # integral of the true yaw rate since the last gyro reading
    done_time: Optional[float] = None
    step = 0
    # base_controller publishes its (zero) pose before the first rpm arrives
    yield Event(0.0, "odom", dict(x=0.0, y=0.0, yaw=0.0, v=0.0, omega=0.0,
                                  covariance=odometry.covariance_diagonal()))
    while True:
        t = step * dt
        # world changes due now
        while teleports and teleports[0].time <= t + 1e-9:
            teleport = teleports.pop(0)
            robot.reset(teleport.pose)
            spin_left, spin_sign = abs(teleport.spin), math.copysign(1.0, teleport.spin)
            yield Event(t, "teleport", tuple(teleport.pose))
        changed = False
        while changes and changes[0].time <= t + 1e-9:
            change = changes.pop(0)
            if change.obstacle is not None:
                world.add(change.obstacle)
            if change.remove:
                world.remove(change.remove)
            changed = True
        if changed:
            yield Event(t, "obstacles", list(world.obstacles.values()))
        s = robot.state
        # the firmware's loops up to now: rpm samples -> gyro and odometry
        # (a loop due at t counts as done at t despite float rounding of the firmware's clock)
        for sample in firmware.advance(t + 1e-9):
            # rosserial carries the firmware's floats as 32-bit (firmware_sim rounds them so)
            left, right, loop_dt = (float(np.float32(v)) for v in (sample.left, sample.right,
                                                                    sample.dt))
            yield Event(sample.time, "rpm", (left, right, loop_dt))
            o = odometry.update(left, right, loop_dt, sample.time)
            v, omega = odometry.twist(sample.time)
            yield Event(sample.time, "odom", dict(x=o.x, y=o.y, yaw=o.yaw, v=v, omega=omega,
                                                  covariance=odometry.covariance_diagonal()))
        if step % gyro_every == 0 and step > 0:
            rate = yaw_travelled / (gyro_every * dt)
            yaw_travelled = 0.0
            if sc.gyro_noise > 0:
                rate += sc.gyro_noise * float(gyro_rng.standard_normal())
            yield Event(t, "gyro", rate)
            odometry.set_gyro(rate, t)
        if step % gt_every == 0:
            yield Event(t, "ground_truth", dict(x=s.x, y=s.y, yaw=s.yaw, v=s.v, omega=s.omega))
        if mount is not None and step % scan_every == 0:
            yield Event(t, "scan", _scan(sc, world, s.x, s.y, s.yaw, mount, camera, lidar))
        # the operator
        if step % cmd_every == 0:
            if t < sc.lead_in or done_time is not None:
                v, omega = 0.0, 0.0
            elif driver is not None:
                v, omega = 0.0, 0.0
                if getattr(driver, "done", False):
                    done_time = t
                else:
                    v, omega = (float(c) for c in driver(t))
                    if getattr(driver, "done", False):
                        done_time = t
                        v, omega = 0.0, 0.0
            elif spin_left > 0:
                v, omega = 0.0, spin_sign * sc.operator.max_turn
                spin_left -= sc.operator.max_turn * cmd_every * dt
            else:
                v, omega = tour.command(s.x, s.y, s.yaw)
                if tour.done:
                    done_time = t
            firmware.set_cmd_vel(v, omega)
        if t >= sc.max_duration or (done_time is not None and t >= done_time + sc.lead_out):
            return
        left, right = firmware.true_rpm
        before = s.yaw
        collisions = robot.state.collisions
        robot.step(left, right, dt)
        if robot.state.collisions > collisions:
            yield Event(t + dt, "collision", robot.state.contact)
        yaw_travelled += math.remainder(robot.state.yaw - before, 2.0 * math.pi)
        step += 1


def _scan(sc: Scenario, world: World, x: float, y: float, yaw: float, mount: np.ndarray,
          camera: Optional[DepthCamera], lidar: Optional[Lidar]) -> dict:
    base = pose2d_to_matrix((x, y, yaw))
    pose = base @ mount
    if camera is not None:
        depth = camera.render(world, pose[:3, :3], pose[:3, 3])
        # as kinect_sim publishes it (16UC1 mm) and depthimage_to_laserscan reads it
        depth = depth_to_metres(depth_to_16uc1(depth), "16UC1")
        fx, _fy, cx, cy = sc.camera.intrinsics
        geometry, ranges = depth_to_scan(depth, fx, cx, cy, sc.depth_to_scan)
        cfg = sc.depth_to_scan
        return dict(ranges=ranges, angle_min=geometry.angle_min, angle_max=geometry.angle_max,
                    angle_increment=geometry.angle_increment, range_min=cfg.range_min,
                    range_max=cfg.range_max, scan_time=cfg.scan_time, frame=cfg.output_frame_id)
    cfg = sc.lidar
    laser_yaw = matrix_to_yaw(pose)
    ranges = lidar.scan(world, pose[0, 3], pose[1, 3], pose[2, 3], laser_yaw)
    increment = 2.0 * math.pi / cfg.beams
    return dict(ranges=ranges, angle_min=-math.pi, angle_max=-math.pi + (cfg.beams - 1) * increment,
                angle_increment=increment, range_min=cfg.range_min, range_max=cfg.range_max,
                scan_time=1.0 / sc.scan_rate, frame=sc.lidar_frame)
