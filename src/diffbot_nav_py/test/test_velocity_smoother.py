"""Velocity smoother: limits on velocity, acceleration, jerk; deadband; timeout to zero."""
import numpy as np
import pytest

from diffbot_nav_py.safety.velocity_smoother import VelocitySmoother, VelocitySmootherConfig
from diffbot_base.params import config_from_params

DT = 0.05


def run(smoother, target, steps, t0=0.0, keep_commanding=True):
    out = []
    for i in range(steps):
        now = t0 + i * DT
        if keep_commanding:
            smoother.set_target(*target, now)
        out.append(smoother.step(DT, now))
    return np.array(out)


def test_step_response_respects_accel_and_jerk_without_overshoot():
    cfg = VelocitySmootherConfig()
    s = VelocitySmoother(cfg)
    out = run(s, (0.5, 0.0), 60)
    v = out[:, 0]
    assert v[-1] == 0.5                      # arrives exactly
    assert v.max() <= 0.5 + 1e-12            # no overshoot
    accel = np.diff(np.concatenate([[0.0], v])) / DT
    assert accel.max() <= 1.0 + 1e-9
    jerk = np.diff(np.concatenate([[0.0], accel])) / DT
    assert np.abs(jerk).max() <= 5.0 + 1e-6
    # with these limits 0.5 m/s cannot be reached in under 0.5 s (a_max 1 m/s²)
    assert v[int(0.45 / DT)] < 0.5


def test_velocity_limits_and_deadband():
    s = VelocitySmoother(VelocitySmootherConfig(deadband_velocity=[0.01, 0.05]))
    out = run(s, (3.0, -9.0), 200)
    assert out[-1, 0] == 0.5 and out[-1, 1] == -2.0
    s = VelocitySmoother(VelocitySmootherConfig(deadband_velocity=[0.01, 0.05]))
    out = run(s, (0.005, 0.04), 20)
    assert (out == 0).all()


def test_stop_uses_decel_limit_and_reversal_passes_zero():
    cfg = VelocitySmootherConfig(max_decel=[-2.0, -3.0], max_jerk=[0.0, 0.0])
    s = VelocitySmoother(cfg)
    run(s, (0.5, 0.0), 40)
    out = run(s, (0.0, 0.0), 20)
    dv = np.diff(np.concatenate([[0.5], out[:, 0]]))
    assert dv.min() >= -2.0 * DT - 1e-12
    assert out[-1, 0] == 0.0
    s = VelocitySmoother(cfg)
    run(s, (0.5, 0.0), 40)
    out = run(s, (-0.5, 0.0), 40)[:, 0]
    assert out[-1] == -0.5
    assert np.all(np.diff(out) <= 1e-12)       # monotone through zero


def test_timeout_brings_the_robot_to_rest():
    s = VelocitySmoother(VelocitySmootherConfig(velocity_timeout=0.5))
    run(s, (0.4, 1.0), 40)
    assert s.velocity[0] == 0.4
    # no more commands: after 0.5 s the target is zero
    out = run(s, (0, 0), 60, t0=40 * DT, keep_commanding=False)
    assert out[5, 0] > 0.3                    # still moving within the timeout
    assert (out[-1] == 0).all()


def test_non_finite_command_stops():
    s = VelocitySmoother(VelocitySmootherConfig(max_jerk=[0.0, 0.0]))
    run(s, (0.3, 0.0), 40)
    out = run(s, (float("nan"), 0.0), 40, t0=2.0)
    assert out[-1, 0] == 0.0


def test_config_validation_and_params():
    cfg, unknown = config_from_params(VelocitySmootherConfig, {"max_velocity": [0.3, 1.0], "typo": 1})
    assert cfg.max_velocity == [0.3, 1.0] and unknown == ["typo"]
    with pytest.raises(ValueError, match="max_velocity"):
        VelocitySmootherConfig(max_velocity=[0.5])
    with pytest.raises(ValueError, match="max_decel"):
        VelocitySmootherConfig(max_decel=[1.0, -1.0])
