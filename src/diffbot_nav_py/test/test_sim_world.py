"""sim.world and sim.robot: obstacles, footprint collisions, traction and slip, on a hand-made room."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_base.kinematics import speed_to_rpm
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.mapio import OccupancyMap, save_map
from diffbot_nav_py.sim.robot import RobotConfig, SimulatedRobot, footprint_samples
from diffbot_nav_py.sim.world import Obstacle, World

RES = 0.05


def room(size=4.0):
    """A square room size x size m, 1-cell walls, origin at its lower-left corner (-2, -2)."""
    n = int(round(size / RES))
    walls = np.zeros((n, n), bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    return World(walls, GridInfo(RES, n, n, -size / 2, -size / 2))


def test_world_loads_a_map_file_and_outside_is_wall(tmp_path):
    data = np.zeros((20, 30), np.int8)
    data[5, 7] = 100
    data[0, 0] = -1
    base = str(tmp_path / "w")
    _, yaml_path = save_map(OccupancyMap(data, GridInfo(0.1, 30, 20, 1.0, 2.0)), base)
    world = World.load(yaml_path)
    assert world.walls.sum() == 2                       # the occupied and the unknown cell
    x, y = world.info.cell_to_world(7, 5)
    assert world.wall_at(np.array([x]), np.array([y]))[0]
    assert world.wall_at(np.array([0.5, 1.55]), np.array([2.5, 2.15])).tolist() == [True, False]
    assert World.load(yaml_path, unknown_is_wall=False).walls.sum() == 1


def test_obstacles_contain_points_and_are_replaced_by_id():
    world = room()
    world.add(Obstacle("person", "cylinder", 1.0, 0.0, size_x=0.4))
    world.add(Obstacle("box", "box", -1.0, 0.0, yaw=math.pi / 4, size_x=0.4, size_y=0.2, height=0.3))
    assert world.blocked(np.array([1.15, 1.25]), np.array([0.0, 0.0])).tolist() == [True, False]
    # the box is turned 45°: along world x its 0.2 m width limits it to 0.1/cos45 = 0.1414 m
    assert world.obstacle_at(np.array([-1.0 + 0.13]), np.array([0.0])) == "box"
    assert world.obstacle_at(np.array([-1.0 + 0.15]), np.array([0.0])) is None
    v = world.version
    world.add(Obstacle("person", "cylinder", 0.0, 1.0))
    assert world.version == v + 1 and len(world.obstacles) == 2
    assert world.remove("person").y == 1.0 and world.remove("nobody") is None
    world.clear()
    assert not world.obstacles
    with pytest.raises(ValueError, match="shape"):
        Obstacle("x", "cone")


def test_footprint_samples_cover_the_thesis_rectangle():
    pts = footprint_samples(RobotConfig().footprint, 0.02)
    assert_allclose(pts.min(axis=0), [-0.15, -0.125])
    assert_allclose(pts.max(axis=0), [0.15, 0.125], atol=0.02)
    assert ((np.abs(pts[:, 0]) <= 0.15 + 1e-9) & (np.abs(pts[:, 1]) <= 0.125 + 1e-9)).all()
    # every 2 cm square of the body holds a sample
    gx, gy = np.meshgrid(np.arange(-0.14, 0.14, 0.02), np.arange(-0.115, 0.115, 0.02))
    d = np.hypot(pts[:, :1, None] - gx.ravel(), pts[:, 1:, None] - gy.ravel()).min(axis=0)
    assert d.max() < 0.02


def test_straight_drive_without_slip_follows_the_wheels_after_the_acceleration_ramp():
    robot = SimulatedRobot(room(), RobotConfig(max_accel=1.0))
    rpm = speed_to_rpm(0.2)
    for _ in range(100):                                # 2 s at 50 Hz
        robot.step(rpm, rpm, 0.02)
    s = robot.state
    # ramp 0 -> 0.2 m/s at 1 m/s² takes 0.2 s (covers 0.02 m), then 1.8 s at 0.2 m/s
    assert_allclose([s.x, s.y, s.yaw], [0.02 + 0.36 + 0.002, 0.0, 0.0], atol=1e-9)
    assert_allclose(s.v, 0.2)
    assert not s.in_collision and s.collisions == 0


def test_acceleration_limit_bounds_the_ground_speed_change():
    robot = SimulatedRobot(room(), RobotConfig(max_accel=0.5))
    robot.step(speed_to_rpm(0.4), speed_to_rpm(0.4), 0.1)
    assert robot.state.v == pytest.approx(0.05)
    robot.step(-speed_to_rpm(0.4), -speed_to_rpm(0.4), 0.1)
    assert robot.state.v == pytest.approx(0.0, abs=1e-12)


def test_spin_in_place_turns_exactly():
    robot = SimulatedRobot(room(), RobotConfig(max_accel=100.0))
    rim = 0.5 * 0.23 * 1.0                               # 1 rad/s
    for _ in range(50):
        robot.step(-speed_to_rpm(rim), speed_to_rpm(rim), 0.02)
    assert_allclose([robot.state.x, robot.state.y, robot.state.yaw], [0, 0, 1.0], atol=1e-9)


def test_wall_collision_stops_the_robot_and_is_counted_once():
    robot = SimulatedRobot(room(), RobotConfig(max_accel=100.0))
    rpm = speed_to_rpm(0.3)
    for _ in range(500):                                 # 10 s towards the wall at x = 1.95
        robot.step(rpm, rpm, 0.02)
    s = robot.state
    assert s.in_collision and s.collisions == 1 and s.contact == "wall"
    # stopped at the contact: the front (x + 0.15) is within one step of the wall face
    assert 1.95 - 0.15 - 0.3 * 0.02 - 1e-9 <= s.x < 1.95 - 0.15
    assert s.v == 0.0
    stopped_x = s.x
    # backing off frees it
    for _ in range(10):
        robot.step(-rpm, -rpm, 0.02)
    assert not robot.state.in_collision and robot.state.x < stopped_x - 0.01


def test_obstacle_collision_is_reported_with_its_id():
    world = room()
    world.add(Obstacle("person", "cylinder", 0.8, 0.0, size_x=0.4))
    robot = SimulatedRobot(world, RobotConfig(max_accel=100.0))
    for _ in range(200):
        robot.step(speed_to_rpm(0.2), speed_to_rpm(0.2), 0.02)
    assert robot.state.contact == "person" and robot.state.collisions == 1
    assert robot.state.x == pytest.approx(0.8 - 0.2 - 0.15, abs=0.2 * 0.02 + 1e-9)


def test_a_robot_overlapping_a_new_obstacle_may_drive_out():
    world = room()
    robot = SimulatedRobot(world, RobotConfig(max_accel=100.0))
    world.add(Obstacle("dropped", "box", 0.1, 0.0, size_x=0.2, size_y=0.2))
    for _ in range(50):
        robot.step(-speed_to_rpm(0.3), -speed_to_rpm(0.3), 0.02)
    assert robot.state.x < -0.25 and not robot.state.in_collision


def test_slip_makes_ground_truth_fall_behind_the_wheels_reproducibly():
    def drive(seed):
        robot = SimulatedRobot(room(8.0), RobotConfig(slip=True, slip_mean=0.05, slip_std=0.03),
                               rng=np.random.default_rng(seed))
        for _ in range(250):                             # 5 s at 0.2 m/s of wheel speed
            robot.step(speed_to_rpm(0.2), speed_to_rpm(0.2), 0.02)
        return robot.state
    a, b, c = drive(3), drive(3), drive(4)
    wheel_travel = 0.2 * 5.0 - 0.5 * 0.2 * 0.2          # minus the acceleration ramp
    assert (a.x, a.y, a.yaw) == (b.x, b.y, b.yaw)        # seeded
    assert (a.x, a.y) != (c.x, c.y)
    for s in (a, c):
        assert 0.85 * wheel_travel < s.x < 0.99 * wheel_travel
        assert abs(s.yaw) > 1e-4                         # unequal slip turns the robot


def test_bad_inputs_are_refused():
    robot = SimulatedRobot(room())
    with pytest.raises(ValueError):
        robot.step(float("nan"), 0.0, 0.02)
    with pytest.raises(ValueError):
        robot.step(0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="slip_mean"):
        RobotConfig(slip_mean=1.5)


def test_simulator_holds_wheel_speeds_until_the_timeout():
    from diffbot_nav_py.sim.simulator import SimWorldConfig, Simulator
    cfg = SimWorldConfig(world="unused.yaml", update_rate=100.0, wheel_rpm_timeout=0.5,
                         initial_pose_x=-1.0, start_time=2.0)
    sim = Simulator(room(), RobotConfig(max_accel=100.0), cfg)
    assert sim.state.x == -1.0 and sim.time == 2.0
    sim.set_wheel_rpm(speed_to_rpm(0.2), speed_to_rpm(0.2))
    for _ in range(100):                                  # 1 s, the command only lasts 0.5 s
        sim.tick()
    assert sim.time == pytest.approx(3.0)
    assert sim.state.x == pytest.approx(-1.0 + 0.2 * 0.51, abs=0.2 * 0.02)
    assert sim.state.v == 0.0 and sim.wheel_rpm_stale()
    with pytest.raises(ValueError, match="world"):
        SimWorldConfig()
    with pytest.raises(ValueError, match="finite"):
        sim.set_wheel_rpm(float("inf"), 0.0)


def test_simulator_clock_waits_for_wheel_speeds_older_than_wheel_sync():
    from diffbot_nav_py.sim.simulator import SimWorldConfig, Simulator
    cfg = SimWorldConfig(world="unused.yaml", update_rate=100.0, wheel_sync=0.1)
    sim = Simulator(room(), RobotConfig(), cfg)
    assert not sim.wheels_behind()              # no wheel speeds yet: the clock must start
    sim.set_wheel_rpm(10.0, 10.0, now=0.0)
    ticks = 0
    while not sim.wheels_behind():
        sim.tick()
        ticks += 1
    assert ticks == 10 and sim.time == pytest.approx(0.1)   # runs to 0.1 s past them, then waits
    sim.set_wheel_rpm(10.0, 10.0, now=sim.time - 0.02)    # a newer report, stamped in the past
    assert not sim.wheels_behind()
    off = Simulator(room(), RobotConfig(),
                    SimWorldConfig(world="unused.yaml", wheel_sync=0.0))
    off.set_wheel_rpm(10.0, 10.0, now=0.0)
    for _ in range(100):
        off.tick()
    assert not off.wheels_behind()              # wheel_sync 0: the clock never waits
    with pytest.raises(ValueError, match="wheel_sync"):
        SimWorldConfig(world="unused.yaml", wheel_sync=-0.1)


def test_forced_slip_on_one_wheel_turns_the_robot_then_the_model_returns():
    robot = SimulatedRobot(room(8.0), RobotConfig(max_accel=10.0))
    rpm = speed_to_rpm(0.2)
    robot.set_slip(0.5, 0.0)                           # the left wheel spins on a wet patch
    for _ in range(50):                                # 1 s
        robot.step(rpm, rpm, 0.02)
    s = robot.state
    # ground speeds 0.1 and 0.2 m/s: a turn to the left at 0.1 / 0.23 rad/s, 0.15 m/s forward
    assert s.omega == pytest.approx(0.1 / 0.23, rel=1e-6)
    assert s.v == pytest.approx(0.15, rel=1e-6)
    assert s.yaw == pytest.approx(0.1 / 0.23, rel=0.05)
    robot.set_slip(None)                               # off the patch: no slip (slip=False)
    robot.step(rpm, rpm, 0.02)
    assert robot.state.slip_left == robot.state.slip_right == 0.0
    assert robot.state.omega == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError):
        robot.set_slip(1.5, 0.0)
    with pytest.raises(ValueError):
        robot.set_slip(float("nan"))
