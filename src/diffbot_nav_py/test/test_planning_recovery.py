"""planning.recovery: the rotate recovery turns once round and stops on a collision."""
import math

import numpy as np

from diffbot_nav_py.planning.recovery import RecoveryContext, RotateConfig, RotateRecovery


def test_rotate_recovery_turns_once_and_stops_on_collision():
    rec = RotateRecovery("rotate_recovery", RotateConfig(acc_lim_theta=1.0, max_vel_theta=1.0,
                                                         min_in_place_vel_theta=0.4, yaw_goal_tolerance=0.1))
    yaw, turned, dt = 0.3, 0.0, 0.05
    ctx = RecoveryContext(local_pose=(0.0, 0.0, yaw), collides=lambda x, y, t: np.zeros(t.shape, bool))
    rec.start(ctx)
    for _ in range(1000):
        step = rec.step(ctx)
        if step.done:
            break
        assert 0.4 <= step.vtheta <= 1.0
        yaw += step.vtheta * dt
        turned += step.vtheta * dt
        ctx.local_pose = (0.0, 0.0, yaw)
    assert step.done and 2 * math.pi - 0.1 <= turned <= 2 * math.pi + 0.1
    ctx = RecoveryContext(local_pose=(0.0, 0.0, 0.0), collides=lambda x, y, t: t > 1.0)
    rec.start(ctx)
    step = rec.step(ctx)
    assert step.done and "collision" in step.message
