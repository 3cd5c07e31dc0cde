"""Firmware model: set-points, signed rpm, bounded PID, clamps, watchdog, encoder."""
import math

import pytest

from diffbot_base.firmware_model import (FirmwareConfig, FirmwareModel, Wheel, WheelPid,
                                         twist_to_setpoints)
from diffbot_base.odometry import WheelOdometry

CFG = FirmwareConfig()


def drive(model, v, omega, until, cmd_rate=10.0, stop_cmds_at=None, dt=0.02):
    """Commands at cmd_rate until stop_cmds_at (then one zero command, as a teleop releases)."""
    samples, t, next_cmd = [], model.time, model.time
    stopped = False
    while t < until - 1e-9:
        t = round(t + dt, 9)
        if stop_cmds_at is not None and t > stop_cmds_at and not stopped:
            samples += model.advance(t)
            model.set_cmd_vel(0.0, 0.0)
            stopped = True
        if t >= next_cmd - 1e-9 and (stop_cmds_at is None or t <= stop_cmds_at):
            samples += model.advance(t)
            model.set_cmd_vel(v, omega)
            next_cmd += 1.0 / cmd_rate
        samples += model.advance(t)
    return samples


def test_setpoints_follow_the_thesis_formula():
    left, right = twist_to_setpoints(0.1, 0.2, CFG)
    assert left == pytest.approx(0.1 * 60 / (math.pi * 0.1) - 0.2 * 0.23 * 60 / (2 * math.pi * 0.1))
    assert right == pytest.approx(0.1 * 60 / (math.pi * 0.1) + 0.2 * 0.23 * 60 / (2 * math.pi * 0.1))
    # beyond max_rpm both are scaled together (the arc's curvature is kept)
    left, right = twist_to_setpoints(1.0, 1.0, CFG)
    assert max(abs(left), abs(right)) == pytest.approx(120.0)
    assert right / left == pytest.approx((1.0 * 60 / (math.pi * 0.1) + 1.0 * 0.23 * 60 / (2 * math.pi * 0.1))
                                         / (1.0 * 60 / (math.pi * 0.1) - 1.0 * 0.23 * 60 / (2 * math.pi * 0.1)))
    assert twist_to_setpoints(float("nan"), 0.0, CFG) == (0.0, 0.0)


def test_tracks_forward_and_reverse_with_signed_rpm():
    for v in (0.2, -0.2):
        model = FirmwareModel()
        samples = drive(model, v, 0.0, 6.0)   # the thesis PID settles in ~4 s
        target = v * 60 / (math.pi * 0.1)
        tail = samples[-10:]
        for side in ("left", "right"):
            values = [getattr(s, side) for s in tail]
            assert sum(values) / len(values) == pytest.approx(target, abs=0.8)
            assert all(abs(x - target) < 2.5 for x in values)  # encoder step is 0.78 rpm
        assert all(s.dt == pytest.approx(0.1) for s in tail)
        assert math.copysign(1, tail[-1].left) == math.copysign(1, v)


def test_turning_in_place_gives_opposite_wheels():
    model = FirmwareModel()
    samples = drive(model, 0.0, 1.0, 3.0)
    s = samples[-1]
    assert s.left < 0 < s.right and s.left == pytest.approx(-s.right, abs=1.6)


def test_arc_odometry_within_five_percent():
    model = FirmwareModel()
    odom = WheelOdometry()
    for s in drive(model, 0.1, 0.2, 7.0, stop_cmds_at=5.0 - 1e-6):
        odom.update(s.left, s.right, s.dt, s.time)
    st = odom.state
    expect = (0.5 * math.sin(1.0), 0.5 * (1 - math.cos(1.0)))
    assert math.hypot(st.x - expect[0], st.y - expect[1]) < 0.05 * 0.5
    assert st.yaw == pytest.approx(1.0, rel=0.05)


def test_watchdog_stops_the_motors_half_a_second_after_the_last_command():
    model = FirmwareModel()
    drive(model, 0.2, 0.0, 2.0)
    last_cmd = model.last_cmd_time
    model.advance(last_cmd + 0.45)
    assert model.setpoints != (0.0, 0.0) and all(w.duty != 0 for w in model.wheels)
    model.advance(last_cmd + 0.65)
    assert model.setpoints == (0.0, 0.0) and all(w.duty == 0 for w in model.wheels)
    model.advance(last_cmd + 2.0)
    assert all(abs(r) < 1e-3 for r in model.true_rpm)


def test_pid_output_clamped_and_integral_bounded():
    pid = WheelPid(CFG.kp, CFG.ki, CFG.kd, integral_limit=40.0)
    for _ in range(200):
        out = pid.update(120.0, 0.0)     # a stalled wheel: error never shrinks
        assert -255 <= out <= 255
        assert abs(pid.integral) <= 40.0
    assert out == 255
    for _ in range(200):
        out = pid.update(-120.0, 0.0)
    assert out == -255 and pid.integral == -40.0
    assert pid.update(0.0, 50.0) == 0 and pid.integral == 0.0


def test_both_wheels_reach_full_duty():
    model = FirmwareModel()
    model.set_load(0.9, 0.9)            # heavy load: the PID must drive both to 255
    drive(model, 0.5, 0.0, 3.0)
    assert [w.duty for w in model.wheels] == [255, 255]


def test_encoder_counts_are_signed_and_quantised():
    wheel = Wheel(duty=255)
    wheel.advance(1.0, CFG)
    turns = wheel.motor_turns
    assert wheel.counts(CFG) == math.floor(turns * 12)
    back = Wheel(duty=-255)
    back.advance(1.0, CFG)
    assert back.counts(CFG) < 0
    assert back.rpm == pytest.approx(-CFG.motor_no_load_rpm / 64, rel=1e-6)


def test_noise_is_seeded():
    a = drive(FirmwareModel(FirmwareConfig(motor_noise=0.05, encoder_noise=1.0, seed=3)), 0.2, 0, 2)
    b = drive(FirmwareModel(FirmwareConfig(motor_noise=0.05, encoder_noise=1.0, seed=3)), 0.2, 0, 2)
    c = drive(FirmwareModel(), 0.2, 0.0, 2.0)
    assert [(s.left, s.right) for s in a] == [(s.left, s.right) for s in b]
    assert [(s.left, s.right) for s in a] != [(s.left, s.right) for s in c]


def test_config_validation():
    with pytest.raises(ValueError, match="loop_time"):
        FirmwareConfig(loop_time=0.0)
    with pytest.raises(ValueError, match="motor_noise"):
        FirmwareConfig(motor_noise=-1.0)


def test_reset_restarts_counters_and_loop_without_an_rpm_spike():
    model = FirmwareModel()
    drive(model, 0.3, 0.0, 3.0)
    assert all(w.motor_turns > 10 for w in model.wheels)   # the counters are far from zero
    t_reset = model.time
    model.reset(t_reset)
    assert model.setpoints == (0.0, 0.0) and model.last_cmd_time is None
    assert all(w.duty == 0 and w.counts(model.config) == 0 for w in model.wheels)
    coasting = model.true_rpm
    assert all(r > 10 for r in coasting)                  # physics goes on: the wheels coast
    samples = model.advance(t_reset + 1.0)
    assert 9 <= len(samples) <= 10
    assert samples[0].dt == pytest.approx(model.config.loop_time)
    # the first loop measures what the wheel did since the reset: no jump from the old counts
    for s in samples:
        assert 0.0 <= s.left <= coasting[0] + 2.0 and 0.0 <= s.right <= coasting[1] + 2.0
    assert all(abs(r) < 1.0 for r in model.true_rpm)      # motors off: the wheels stop
    # a command after the reboot drives again
    samples = drive(model, 0.2, 0.0, t_reset + 2.0)
    assert samples[-1].left > 10 and samples[-1].right > 10
