"""amcl odometry motion models: sample moments against the alphas (closed forms, not the code)."""
import math

import numpy as np
from numpy.testing import assert_allclose

from diffbot_nav_py.amcl.motion import odometry_delta, sample_motion

N = 200_000


def run(model, delta, alphas, old_yaw=0.0, start=(0.0, 0.0, 0.0), seed=0):
    particles = np.tile(np.asarray(start, dtype=float), (N, 1))
    sample_motion(particles, delta, old_yaw, model, alphas, np.random.default_rng(seed))
    return particles


def test_zero_alphas_move_exactly():
    # odometry turned by 0.3 rad and moved 0.5 m along its heading 0.2; the particle starts at
    # yaw 1.0, so it must move 0.5 m along 1.0 and end at yaw 1.3
    old = (1.0, 2.0, 0.2)
    new = (1.0 + 0.5 * math.cos(0.2), 2.0 + 0.5 * math.sin(0.2), 0.5)
    for model in ("diff", "diff-corrected", "omni", "omni-corrected"):
        p = run(model, odometry_delta(old, new), (0,) * 5, old_yaw=0.2, start=(3.0, 4.0, 1.0))
        assert_allclose(p[0], [3.0 + 0.5 * math.cos(1.0), 4.0 + 0.5 * math.sin(1.0), 1.3], atol=1e-12)


def test_diff_corrected_straight_line_moments():
    a1, a2, a3, a4 = 0.02, 0.01, 0.03, 0.04
    t = 1.0
    p = run("diff-corrected", (t, 0.0, 0.0), (a1, a2, a3, a4, 0.0))
    # rot1, rot2 ~ N(0, a2 t^2) each, trans ~ N(t, a3 t^2): small-angle moments
    # E[t cos(rot1)] = t exp(-var/2) for a Gaussian rot1
    assert_allclose(p[:, 0].mean(), t * math.exp(-a2 * t * t / 2), atol=2e-3)
    assert_allclose(p[:, 0].var(), a3 * t * t, rtol=0.03)
    assert_allclose(p[:, 1].var(), t * t * a2 * t * t, rtol=0.05)
    assert_allclose(p[:, 2].var(), 2 * a2 * t * t, rtol=0.03)


def test_diff_legacy_passes_variance_as_std():
    a3 = 0.2
    t = 0.5
    p = run("diff", (t, 0.0, 0.0), (0.0, 0.0, a3, 0.0, 0.0))
    assert_allclose(p[:, 0].std(), a3 * t * t, rtol=0.02)   # std = alpha3 * t^2 (upstream's units)
    assert_allclose(p[:, 2].std(), 0.0, atol=1e-12)


def test_diff_corrected_rotation_in_place():
    a1, a4 = 0.05, 0.02
    p = run("diff-corrected", (0.0, 0.0, 1.0), (a1, 0.0, 0.0, a4, 0.0))
    # trans < 1 cm: rot1 = 0, rot2 = 1 rad; yaw var a1 * 1^2, translation var a4 * 1^2
    assert_allclose(p[:, 2].mean(), 1.0, atol=2e-3)
    assert_allclose(p[:, 2].var(), a1, rtol=0.03)
    assert_allclose(p[:, 0].var() + p[:, 1].var(), a4, rtol=0.03)


def test_backward_motion_is_as_noisy_as_forward():
    alphas = (0.02, 0.01, 0.03, 0.04, 0.0)
    fwd = run("diff-corrected", (1.0, 0.0, 0.0), alphas)
    back = run("diff-corrected", (-1.0, 0.0, 0.0), alphas, seed=1)
    assert_allclose(back[:, 0].mean(), -math.exp(-0.01 / 2), atol=2e-3)
    assert_allclose(back[:, 0].var(), fwd[:, 0].var(), rtol=0.03)
    assert_allclose(back[:, 1].var(), fwd[:, 1].var(), rtol=0.05)
    # folded rotations: no alpha1 / alpha4 noise from the apparent half turn
    assert_allclose(back[:, 2].var(), 2 * 0.01, rtol=0.03)


def test_omni_corrected_moments():
    a1, a2, a3, a4, a5 = 0.01, 0.02, 0.03, 0.04, 0.05
    p = run("omni-corrected", (1.0, 0.0, 0.0), (a1, a2, a3, a4, a5))
    assert_allclose(p[:, 0].var(), a3, rtol=0.03)
    assert_allclose(p[:, 1].var(), a5, rtol=0.03)
    assert_allclose(p[:, 2].var(), a2, rtol=0.03)


def test_motion_is_applied_in_each_particle_frame():
    # odometry moved 1 m forward while facing +y (old yaw pi/2); a particle facing -x moves along -x
    p = run("diff", (0.0, 1.0, 0.0), (0,) * 5, old_yaw=math.pi / 2, start=(0.0, 0.0, math.pi))
    assert_allclose(p[0, :2], [-1.0, 0.0], atol=1e-12)


def test_yaw_is_wrapped():
    p = run("diff", (0.0, 0.0, 0.5), (0,) * 5, start=(0.0, 0.0, 3.0))
    assert -math.pi <= p[0, 2] < math.pi
    assert_allclose(p[0, 2], 3.5 - 2 * math.pi, atol=1e-12)


def test_noise_scale_multiplies_every_standard_deviation():
    # diffbot extension (use_odom_covariance): k times the std, the mean unchanged
    for model, delta in (("diff-corrected", (0.5, 0.0, 0.2)), ("diff", (0.5, 0.0, 0.2)),
                         ("omni-corrected", (0.5, 0.1, 0.2))):
        alphas = (0.01, 0.01, 0.02, 0.01, 0.01)
        base = run(model, delta, alphas)
        particles = np.tile(np.zeros(3), (N, 1))
        sample_motion(particles, delta, 0.0, model, alphas, np.random.default_rng(1), noise_scale=3.0)
        assert_allclose(particles[:, 2].std(), 3.0 * base[:, 2].std(), rtol=0.02)
        assert_allclose(particles[:, 2].mean(), base[:, 2].mean(), atol=3e-3)
        # x: translation noise (plus a second-order heading term)
        assert_allclose(particles[:, 0].std(), 3.0 * base[:, 0].std(), rtol=0.1)
