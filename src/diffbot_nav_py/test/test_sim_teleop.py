"""teleop: keyboard bindings, joystick event parsing and scaling, dead-man, waypoint tour."""
import math
import struct

import pytest
from numpy.testing import assert_allclose

from diffbot_base.kinematics import integrate_arc
from diffbot_nav_py.teleop import (JS_EVENT_AXIS, JS_EVENT_BUTTON, JS_EVENT_INIT, JoyTeleopConfig,
                                   JoystickState, KeyboardConfig, KeyboardTeleop, OperatorConfig,
                                   WaypointTour, joy_to_twist)


def test_keyboard_moves_stops_and_scales():
    assert KeyboardConfig().key_timeout == 0.0          # upstream: no timeout unless asked
    k = KeyboardTeleop(KeyboardConfig(speed=0.2, turn=0.5, key_timeout=0.5))
    assert k.key("i") == (0.2, 0.0, 0.0, 0.0)
    assert k.key("u") == (0.2, 0.0, 0.0, 0.5)
    assert k.key(",") == (-0.2, 0.0, 0.0, 0.0)
    assert k.key("k") == (0.0, 0.0, 0.0, 0.0)         # any other key stops
    assert k.key("") is None                         # timeout while stopped: nothing to send
    k.key("l")
    assert k.key("") == (0.0, 0.0, 0.0, 0.0)         # timeout while moving: stop
    k.key("q")                                        # +10 % both
    assert (k.speed, k.turn) == pytest.approx((0.22, 0.55))
    k.key("x")                                        # -10 % linear only
    assert (k.speed, k.turn) == pytest.approx((0.198, 0.55))
    assert k.key("J") == pytest.approx((0.0, 0.198, 0.0, 0.0))


def test_keyboard_limits_cap_the_speed():
    k = KeyboardTeleop(KeyboardConfig(speed=0.5, turn=1.0, speed_limit=0.6, turn_limit=1.05))
    for _ in range(10):
        k.key("q")
    assert (k.speed, k.turn) == (0.6, 1.05)
    with pytest.raises(ValueError, match="speed"):
        KeyboardConfig(speed=-1.0)


def js(value, kind, number, t=0):
    return struct.pack("<IhBB", t, value, kind, number)


def test_joystick_events_are_scaled_like_joy_node():
    s = JoystickState(deadzone=0.05)
    data = (js(0, JS_EVENT_AXIS | JS_EVENT_INIT, 0) + js(0, JS_EVENT_AXIS | JS_EVENT_INIT, 1)
            + js(0, JS_EVENT_BUTTON | JS_EVENT_INIT, 3))
    assert s.feed(data + b"\x01\x02") == len(data)     # a partial event is left for later
    assert s.axes == [0.0, 0.0] and s.buttons == [0, 0, 0, 0]
    s.feed(js(-32767, JS_EVENT_AXIS, 1) + js(1000, JS_EVENT_AXIS, 0) + js(1, JS_EVENT_BUTTON, 3))
    assert s.axes[1] == pytest.approx(1.0)           # stick pushed up (negative raw) -> +1
    assert s.axes[0] == 0.0                           # inside the 5 % dead zone
    assert s.buttons[3] == 1
    s.feed(js(16384, JS_EVENT_AXIS, 0))
    dz = 0.05 * 32767
    assert s.axes[0] == pytest.approx(-(16384 - dz) / (32767 - dz))


def test_joy_to_twist_needs_the_dead_man_and_uses_turbo():
    cfg = JoyTeleopConfig(enable_button=4, enable_turbo_button=5)
    axes, idle = [0.5, -1.0], [0, 0, 0, 0, 0, 0]
    assert joy_to_twist(axes, idle, cfg) is None
    held = [0, 0, 0, 0, 1, 0]
    assert joy_to_twist(axes, held, cfg) == pytest.approx((-0.5, 0.0, 0.0, 0.25))
    turbo = [0, 0, 0, 0, 0, 1]
    assert joy_to_twist(axes, turbo, cfg) == pytest.approx((-1.0, 0.0, 0.0, 0.5))
    # bare-number form of the axis maps, and no dead-man required
    cfg = JoyTeleopConfig(axis_linear=0, scale_linear=0.2, axis_angular=3, require_enable_button=False)
    assert joy_to_twist([1.0], [], cfg) == pytest.approx((0.2, 0.0, 0.0, 0.0))  # axis 3 absent: 0
    with pytest.raises(ValueError, match="axis_linear"):
        JoyTeleopConfig(axis_linear="x")


def simulate(tour, pose, dt=0.1, steps=2000):
    x, y, yaw = pose
    path = []
    for _ in range(steps):
        v, w = tour.command(x, y, yaw)
        if tour.done:
            break
        x, y, yaw = integrate_arc(x, y, yaw, v * dt, w * dt)
        path.append((x, y))
    return (x, y, yaw), path


def test_waypoint_tour_visits_every_waypoint_in_order():
    cfg = OperatorConfig(waypoints=[[2.0, 0.0], [2.0, 2.0], [0.0, 2.0]], goal_tolerance=0.1)
    tour = WaypointTour(cfg)
    (x, y, _), path = simulate(tour, (0.0, 0.0, 0.0))
    assert tour.done and tour.laps == 1
    assert math.hypot(x - 0.0, y - 2.0) <= 0.1
    for wx, wy in cfg.waypoints:
        assert min(math.hypot(px - wx, py - wy) for px, py in path) <= 0.1
    # speed limits hold
    assert tour.command(5.0, 5.0, 0.0) == (0.0, 0.0)


def test_waypoint_tour_turns_in_place_first_and_respects_limits():
    tour = WaypointTour(OperatorConfig(waypoints=[[-1.0, 0.0]], max_turn=0.3, max_speed=0.1))
    v, w = tour.command(0.0, 0.0, 0.0)                  # target behind: spin, no advance
    assert v == 0.0 and abs(w) == pytest.approx(0.3)
    v, w = tour.command(0.0, 0.0, math.pi)              # facing it
    assert 0.0 < v <= 0.1 and w == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="waypoints"):
        OperatorConfig(waypoints=[])
    with pytest.raises(ValueError, match="waypoints"):
        OperatorConfig(waypoints=[["a", 1]])


def test_looping_tour_keeps_going():
    tour = WaypointTour(OperatorConfig(waypoints=[[1.0, 0.0], [0.0, 0.0]], loop=True))
    simulate(tour, (0.0, 0.0, 0.0), steps=1500)
    assert not tour.done and tour.laps >= 2


def test_tour_read_from_the_experiments_file(tmp_path):
    import os
    here = os.path.dirname(os.path.abspath(__file__))
    experiments = os.path.join(here, "..", "..", "diffbot_bringup", "config", "experiments.yaml")
    import yaml
    tour = yaml.safe_load(open(experiments))["mapping"]["lobby"]["tour"]
    cfg = OperatorConfig(tour_file=experiments, tour_world="lobby")
    assert cfg.waypoints == [tuple(p[:2]) for p in tour]
    assert cfg.looks == [p[2] if len(p) > 2 else 0.0 for p in tour]
    # explicit waypoints win over the file
    assert OperatorConfig(waypoints=[[1, 2]], tour_file=experiments, tour_world="lobby").waypoints == [(1.0, 2.0)]
    with pytest.raises(ValueError, match="mapping.nowhere.tour"):
        OperatorConfig(tour_file=experiments, tour_world="nowhere")
    with pytest.raises(ValueError, match="tour_file"):
        OperatorConfig(tour_file=str(tmp_path / "missing.yaml"), tour_world="lobby")


def test_tour_looks_around_at_waypoints():
    """[x, y, look] (or look_around for all): a turn in place of `look` rad on arrival, then on."""
    def spin_at_first(cfg, dt=0.1):
        tour, (x, y, yaw) = WaypointTour(cfg), (0.0, 0.0, 0.0)
        turned, steps = 0.0, 0
        for _ in range(3000):
            v, w = tour.command(x, y, yaw)
            if tour.done:
                break
            if tour.index == 1 and v == 0.0 and math.hypot(x - 1.0, y) < 0.2:
                turned += abs(w) * dt
            x, y, yaw = integrate_arc(x, y, yaw, v * dt, w * dt)
            steps += 1
        return tour, turned, (x, y)

    tour, turned, end = spin_at_first(OperatorConfig(waypoints=[[1.0, 0.0, 2 * math.pi], [1.0, 1.0]],
                                                     goal_tolerance=0.1))
    assert tour.done and math.hypot(end[0] - 1.0, end[1] - 1.0) < 0.1
    # a full turn, plus the quarter turn on towards (1, 1)
    assert 2 * math.pi + math.pi / 2 - 0.3 < turned < 2 * math.pi + math.pi / 2 + 0.3
    _, plain, _ = spin_at_first(OperatorConfig(waypoints=[[1.0, 0.0], [1.0, 1.0]], goal_tolerance=0.1))
    assert plain < math.pi / 2 + 0.2
    _, everywhere, _ = spin_at_first(OperatorConfig(waypoints=[[1.0, 0.0], [1.0, 1.0]], goal_tolerance=0.1,
                                                    look_around=math.pi))
    # half a turn counter-clockwise, then on counter-clockwise to face (1, 1): 2.5 pi in all
    assert 2.5 * math.pi - 0.3 < everywhere < 2.5 * math.pi + 0.3
    # clockwise: a quarter turn right, then on clockwise (no reversal) until facing (1, 1)
    _, right, _ = spin_at_first(OperatorConfig(waypoints=[[1.0, 0.0, -math.pi / 2], [1.0, 1.0]],
                                               goal_tolerance=0.1))
    assert 1.5 * math.pi - 0.3 < right < 1.5 * math.pi + 0.3      # right all the way round to (1, 1)
    with pytest.raises(ValueError, match="look"):
        OperatorConfig(waypoints=[[1.0, 0.0, float("nan")]])
