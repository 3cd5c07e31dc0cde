"""planning.simulation: the vectorised rollouts against upstream's step-by-step loop."""
import math

import numpy as np
import pytest

from diffbot_nav_py.planning.simulation import simulate
from diffbot_nav_py.planning.trajectory_config import TrajectoryPlannerConfig

from planning_fixtures import THESIS


def loop_simulate(config, pose, vel, samples, steps):
    """The previous step-by-step rollout loop (upstream's order): the oracle for simulate()."""
    c = config
    S = int(steps.max())
    dt = c.sim_time / steps
    K = len(samples)
    acc = np.array([c.acc_lim_x, c.acc_lim_y, c.acc_lim_theta])
    poses = np.empty((K, S, 3))
    x, y, th = np.full(K, float(pose[0])), np.full(K, float(pose[1])), np.full(K, float(pose[2]))
    v = np.tile(np.asarray(vel, dtype=float), (K, 1))
    for i in range(S):
        poses[:, i, 0], poses[:, i, 1], poses[:, i, 2] = x, y, th
        active = i < steps
        dv = samples - v
        lim = acc[None, :] * dt[:, None]
        v = np.where(np.abs(dv) < lim, samples, v + np.sign(dv) * lim)
        nx = x + (v[:, 0] * np.cos(th) + v[:, 1] * np.cos(math.pi / 2 + th)) * dt
        ny = y + (v[:, 0] * np.sin(th) + v[:, 1] * np.sin(math.pi / 2 + th)) * dt
        nth = th + v[:, 2] * dt
        x, y, th = np.where(active, nx, x), np.where(active, ny, y), np.where(active, nth, th)
    return poses


@pytest.mark.parametrize("seed", range(6))
def test_vectorised_rollouts_equal_the_step_loop(seed):
    rng = np.random.default_rng(seed)
    config = THESIS if seed % 2 == 0 else TrajectoryPlannerConfig(acc_lim_y=float(seed > 2), holonomic_robot=True)
    samples = np.column_stack([rng.uniform(-0.6, 0.6, 300), rng.choice([0.0, 0.1, -0.3], 300),
                               rng.uniform(-1.2, 1.2, 300)])
    samples[:20] = [0.0, 0.0, 0.0]                 # no motion, and samples equal to the velocity
    vel = (float(rng.uniform(-0.2, 0.2)), 0.1 if seed > 2 else 0.0, float(rng.uniform(-0.3, 0.3)))
    samples[20:30] = vel
    pose = tuple(rng.uniform(-5, 5, 3))
    poses, steps, dt = simulate(config, pose, vel, samples)
    # the same arithmetic in the same order; numpy's SIMD sin/cos may still round the last bit
    # differently for differently laid-out arrays on some processors (AVX-512: 1e-15 seen), so
    # equal to within 1e-12 m / rad, not to the bit
    np.testing.assert_allclose(poses, loop_simulate(config, pose, vel, samples, steps), rtol=0.0, atol=1e-12)
