"""Teleoperation logic, no ROS: keyboard bindings (teleop_twist_keyboard), Linux joystick
events (joy), axes -> Twist with a dead-man button (teleop_twist_joy), and a scripted operator
that drives a waypoint tour (headless runs of the thesis experiments).

Twists are plain tuples ``(linear_x, linear_y, linear_z, angular_z)`` [m/s, rad/s].
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

from diffbot_base.geometry import wrap_angle
from diffbot_base.params import check_ranges, param_error, ranged

Twist4 = Tuple[float, float, float, float]
ZERO: Twist4 = (0.0, 0.0, 0.0, 0.0)

# ---------------------------------------------------------------------------------------------
# keyboard (teleop_twist_keyboard's bindings: direction of x, y, z, yaw)
MOVE_BINDINGS: Dict[str, Tuple[int, int, int, int]] = {
    "i": (1, 0, 0, 0), "o": (1, 0, 0, -1), "j": (0, 0, 0, 1), "l": (0, 0, 0, -1),
    "u": (1, 0, 0, 1), ",": (-1, 0, 0, 0), ".": (-1, 0, 0, 1), "m": (-1, 0, 0, -1),
    "O": (1, -1, 0, 0), "I": (1, 0, 0, 0), "J": (0, 1, 0, 0), "L": (0, -1, 0, 0),
    "U": (1, 1, 0, 0), "<": (-1, 0, 0, 0), ">": (-1, -1, 0, 0), "M": (-1, 1, 0, 0),
    "t": (0, 0, 1, 0), "b": (0, 0, -1, 0),
}
SPEED_BINDINGS: Dict[str, Tuple[float, float]] = {
    "q": (1.1, 1.1), "z": (0.9, 0.9), "w": (1.1, 1.0), "x": (0.9, 1.0), "e": (1.0, 1.1), "c": (1.0, 0.9),
}
KEYBOARD_HELP = """
Reading from the keyboard and publishing to cmd_vel (Twist)
---------------------------
Moving around:        For holonomic mode (strafing), hold down the shift key:
   u    i    o           U    I    O
   j    k    l           J    K    L
   m    ,    .           M    <    >
t : up (+z)   b : down (-z)   anything else : stop
q/z : increase/decrease max speeds by 10%
w/x : increase/decrease only linear speed by 10%
e/c : increase/decrease only angular speed by 10%
CTRL-C to quit
"""


@dataclass(frozen=True)
class KeyboardConfig:
    """Private parameters of teleop_twist_keyboard (upstream names and defaults)."""

    speed: float = ranged(0.5, gt=0)           # linear speed [m/s]
    turn: float = ranged(1.0, gt=0)            # angular speed [rad/s]
    speed_limit: float = ranged(1000.0, gt=0)  # cap on speed when raised with q/w
    turn_limit: float = ranged(1000.0, gt=0)   # cap on turn when raised with q/e
    repeat_rate: float = ranged(0.0, ge=0)     # republish the last command at this rate [Hz] (0: on change)
    key_timeout: float = ranged(0.0, ge=0)     # no key for this long -> stop [s] (0: never, upstream default)
    stamped: bool = False          # publish geometry_msgs/TwistStamped
    frame_id: str = ""             # TwistStamped frame

    def __post_init__(self) -> None:
        check_ranges(self)


class KeyboardTeleop:
    """State of the keyboard teleop: ``key(k)`` returns the new twist, or None when nothing
    changes (a timeout while already stopped). A key of '' means the key timeout expired."""

    def __init__(self, config: KeyboardConfig = KeyboardConfig()) -> None:
        self.config = config
        self.speed = min(config.speed, config.speed_limit)
        self.turn = min(config.turn, config.turn_limit)
        self.direction = (0, 0, 0, 0)

    @property
    def twist(self) -> Twist4:
        x, y, z, th = self.direction
        return (x * self.speed, y * self.speed, z * self.speed, th * self.turn)

    def key(self, k: str) -> Optional[Twist4]:
        if k in MOVE_BINDINGS:
            self.direction = MOVE_BINDINGS[k]
        elif k in SPEED_BINDINGS:
            fs, ft = SPEED_BINDINGS[k]
            self.speed = min(self.config.speed_limit, self.speed * fs)
            self.turn = min(self.config.turn_limit, self.turn * ft)
        else:
            if k == "" and self.direction == (0, 0, 0, 0):
                return None
            self.direction = (0, 0, 0, 0)
        return self.twist


# ---------------------------------------------------------------------------------------------
# Linux joystick API (linux/joystick.h): struct js_event {u32 time; s16 value; u8 type; u8 number}
JS_EVENT = struct.Struct("<IhBB")
JS_EVENT_BUTTON, JS_EVENT_AXIS, JS_EVENT_INIT = 0x01, 0x02, 0x80


@dataclass(frozen=True)
class JoyConfig:
    """Private parameters of joy_node (upstream names and defaults)."""

    dev: str = "/dev/input/js0"     # joystick device
    deadzone: float = ranged(0.05, ge=0, le=0.9)   # fraction of the axis range around 0 that reads 0
    autorepeat_rate: float = ranged(0.0, ge=0)     # republish the state at this rate while idle [Hz] (0: off)
    coalesce_interval: float = ranged(0.001, ge=0)  # merge events closer than this [s]

    def __post_init__(self) -> None:
        check_ranges(self)


class JoystickState:
    """Axes and buttons built from js_event records, scaled as joy_node does: the axis value
    is negated (up/left positive, REP-103 style), the dead zone reads 0 and the rest is
    stretched back to [-1, 1]."""

    def __init__(self, deadzone: float = 0.05) -> None:
        self.unscaled_deadzone = 32767.0 * deadzone
        self.scale = -1.0 / (1.0 - deadzone) / 32767.0
        self.axes: List[float] = []
        self.buttons: List[int] = []

    def feed(self, data: bytes) -> int:
        """Apply every whole event in ``data``; returns the number of bytes used."""
        used = 0
        for used in range(0, len(data) - JS_EVENT.size + 1, JS_EVENT.size):
            _t, value, kind, number = JS_EVENT.unpack_from(data, used)
            self.apply(value, kind, number)
        return (len(data) // JS_EVENT.size) * JS_EVENT.size

    def apply(self, value: int, kind: int, number: int) -> None:
        kind &= ~JS_EVENT_INIT
        if kind == JS_EVENT_AXIS:
            while len(self.axes) <= number:
                self.axes.append(0.0)
            v = float(value)
            if v > self.unscaled_deadzone:
                v -= self.unscaled_deadzone
            elif v < -self.unscaled_deadzone:
                v += self.unscaled_deadzone
            else:
                v = 0.0
            self.axes[number] = max(-1.0, min(1.0, v * self.scale))
        elif kind == JS_EVENT_BUTTON:
            while len(self.buttons) <= number:
                self.buttons.append(0)
            self.buttons[number] = 1 if value else 0


@dataclass(frozen=True)
class JoyTeleopConfig:
    """Private parameters of teleop_twist_joy (upstream names and defaults; the axis maps may
    also be given as a bare number, the pre-Kinetic form)."""

    enable_button: int = 0               # dead-man: hold to drive
    enable_turbo_button: int = -1        # hold for the turbo scales (-1: none)
    require_enable_button: bool = True
    axis_linear: object = field(default_factory=lambda: {"x": 1})
    scale_linear: object = field(default_factory=lambda: {"x": 0.5})
    scale_linear_turbo: object = field(default_factory=lambda: {"x": 1.0})
    axis_angular: object = field(default_factory=lambda: {"yaw": 0})
    scale_angular: object = field(default_factory=lambda: {"yaw": 0.5})
    scale_angular_turbo: object = field(default_factory=lambda: {"yaw": 1.0})
    joy_timeout: float = ranged(0.0, ge=0)  # extra: no joy for this long while driving -> zero (0: off)

    def __post_init__(self) -> None:
        check_ranges(self)
        for name, key in (("axis_linear", "x"), ("scale_linear", "x"), ("scale_linear_turbo", "x"),
                          ("axis_angular", "yaw"), ("scale_angular", "yaw"),
                          ("scale_angular_turbo", "yaw")):
            value = getattr(self, name)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                value = {key: value}
            if not isinstance(value, dict):
                raise param_error(name, f"a map like {{{key}: ...}} or a number", value)
            object.__setattr__(self, name, dict(value))


def _axis(axes: Sequence[float], index) -> float:
    return float(axes[int(index)]) if 0 <= int(index) < len(axes) else 0.0


def _pressed(buttons: Sequence[int], index: int) -> bool:
    return 0 <= index < len(buttons) and bool(buttons[index])


def joy_to_twist(axes: Sequence[float], buttons: Sequence[int],
                 config: JoyTeleopConfig) -> Optional[Twist4]:
    """The twist for a joystick state, or None when the dead-man is not held (the caller sends
    one zero twist when it is released)."""
    if _pressed(buttons, config.enable_turbo_button):
        lin, ang = config.scale_linear_turbo, config.scale_angular_turbo
    elif _pressed(buttons, config.enable_button) or not config.require_enable_button:
        lin, ang = config.scale_linear, config.scale_angular
    else:
        return None

    def get(axis_map, scale_map, key):
        return _axis(axes, axis_map[key]) * float(scale_map.get(key, 0.0)) if key in axis_map else 0.0

    return (get(config.axis_linear, lin, "x"), get(config.axis_linear, lin, "y"),
            get(config.axis_linear, lin, "z"), get(config.axis_angular, ang, "yaw"))


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OperatorConfig:
    """Private parameters of scripted_operator."""

    waypoints: object = field(default_factory=list)  # [[x, y], ...] in the pose topic's frame [m];
    #   [x, y, look] turns in place by ``look`` [rad] on reaching that waypoint (looking around;
    #   > 0 counter-clockwise, < 0 clockwise) and on, the same way, until it faces the next one
    #   (no reversal of the turn: pick the sign of the turn towards the next waypoint)
    tour_file: str = ""               # or: a yaml like config/experiments.yaml (mapping.WORLD.tour)
    tour_world: str = ""              # the WORLD whose tour is read from tour_file
    max_speed: float = ranged(0.15, gt=0)         # [m/s] (the thesis planner's max_vel_x)
    max_turn: float = ranged(0.5, gt=0)           # [rad/s]
    goal_tolerance: float = ranged(0.15, gt=0)    # reached within this distance [m]
    heading_tolerance: float = ranged(0.5, gt=0)  # turn in place above this heading error [rad]
    gain_turn: float = ranged(1.5, gt=0)          # yaw rate per rad of heading error [1/s]
    rate: float = ranged(10.0, gt=0)              # cmd_vel rate [Hz]
    pose_timeout: float = ranged(1.0, gt=0)       # no pose for this long -> stop [s]
    loop: bool = False                # start the tour again at the end
    look_around: float = 0.0          # [rad] turned in place at every waypoint without its own look
    exit_when_done: bool = True       # shut the node down after the tour

    def __post_init__(self) -> None:
        check_ranges(self)
        waypoints = self.waypoints
        if not waypoints and self.tour_file:
            waypoints = tour_from_file(self.tour_file, self.tour_world)
        try:
            points = [tuple(float(v) for v in p[:2]) for p in waypoints]
            looks = [float(p[2]) if len(p) > 2 else float(self.look_around) for p in waypoints]
        except (TypeError, ValueError) as err:
            raise param_error("waypoints", "a list of [x, y] or [x, y, look]", waypoints) from err
        if not points:
            raise param_error("waypoints", "a list of at least one [x, y]", waypoints)
        if not all(math.isfinite(v) for p in points for v in p) or \
                not all(math.isfinite(v) for v in looks):
            raise param_error("waypoints", "finite (positions and look angles)", waypoints)
        object.__setattr__(self, "waypoints", points)
        object.__setattr__(self, "looks", looks)


def tour_from_file(path: str, world: str) -> list:
    """The waypoints of ``mapping.<world>.tour`` in a yaml shaped like config/experiments.yaml
    (raises ValueError naming the file and the missing key)."""
    import yaml
    try:
        with open(path) as stream:
            doc = yaml.safe_load(stream) or {}
    except (OSError, yaml.YAMLError) as err:
        raise ValueError(f"parameter 'tour_file': cannot read {path!r}: {err}") from err
    try:
        return list(doc["mapping"][world]["tour"])
    except (KeyError, TypeError) as err:
        raise ValueError(f"parameter 'tour_file': {path!r} has no mapping.{world}.tour "
                         f"(parameter 'tour_world')") from err


class WaypointTour:
    """Drives through the waypoints in order: turn towards the next one, then go, slowing on
    the last. ``command(x, y, yaw)`` returns (v, omega); ``done`` once the last is reached."""

    def __init__(self, config: OperatorConfig) -> None:
        self.config = config
        self.index = 0
        self.done = False
        self.laps = 0
        self.looking = 0.0            # [rad] still to turn in place (looking around), >= 0
        self.look_sign = 1.0          # its direction: +1 counter-clockwise, -1 clockwise
        self.last_yaw: Optional[float] = None

    @property
    def target(self) -> Tuple[float, float]:
        return self.config.waypoints[self.index]

    def command(self, x: float, y: float, yaw: float) -> Tuple[float, float]:
        cfg = self.config
        if self.looking > 0.0:
            # turning in place to look around: count the turn made since the last call
            turned = wrap_angle(yaw - self.last_yaw)
            self.looking -= max(self.look_sign * turned, 0.0)
            self.last_yaw = yaw
            if self.looking > 0.0:
                return 0.0, self.look_sign * min(cfg.max_turn, max(0.1, cfg.gain_turn * self.looking))
        while not self.done:
            tx, ty = self.target
            dist = math.hypot(tx - x, ty - y)
            if dist > cfg.goal_tolerance:
                break
            look = cfg.looks[self.index]
            self.index += 1
            if look != 0.0 and not (self.index == len(cfg.waypoints) and not cfg.loop):
                sign = math.copysign(1.0, look)
                nx, ny = cfg.waypoints[self.index % len(cfg.waypoints)]
                # keep turning the same way after the look until facing the next waypoint
                rest = (sign * (math.atan2(ny - y, nx - x) - yaw - look)) % (2.0 * math.pi)
                if rest > 2.0 * math.pi - cfg.heading_tolerance:
                    rest -= 2.0 * math.pi          # (nearly) facing it already: no extra turn
                self.looking, self.look_sign, self.last_yaw = max(abs(look) + rest, 0.0), sign, yaw
                return 0.0, self.look_sign * min(cfg.max_turn, max(0.1, cfg.gain_turn * self.looking))
            if self.index == len(cfg.waypoints):
                self.laps += 1
                if cfg.loop:
                    self.index = 0
                else:
                    self.done = True
        if self.done:
            return 0.0, 0.0
        error = math.atan2(ty - y, tx - x) - yaw
        error = wrap_angle(error)
        omega = max(-cfg.max_turn, min(cfg.max_turn, cfg.gain_turn * error))
        if abs(error) > cfg.heading_tolerance:
            return 0.0, omega
        last = self.index == len(cfg.waypoints) - 1 and not cfg.loop
        v = cfg.max_speed * math.cos(error)
        if last:
            v = min(v, max(0.05, dist))        # ease into the final waypoint
        return v, omega
