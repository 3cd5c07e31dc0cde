"""amcl particle filter: KLD bound and counts, resampling, clusters, circular statistics, convergence."""
import math

import numpy as np
from numpy.testing import assert_allclose

from amcl_fixtures import room_map, simulate_scan

from diffbot_base.geometry import wrap_angle
from diffbot_nav_py.amcl import cluster
from diffbot_nav_py.amcl.cluster import (BIN_XY, BIN_YAW, Bins, bin_keys, circular_mean,
                                         cluster_labels, count_bins, estimate, weighted_stats)
from diffbot_nav_py.amcl.filter import ParticleFilter, kld_limit, low_variance_indices
from diffbot_nav_py.amcl.sensor import LaserModelParams, MapModel, prepare_scan


def kld_by_hand(k, err, z):
    # Fox 2003 with the Wilson-Hilferty chi-square quantile, z used as given
    return math.ceil((k - 1) / (2 * err) * (1 - 2 / (9 * (k - 1)) + math.sqrt(2 / (9 * (k - 1))) * z) ** 3)


def make_filter(seed=0, **kw):
    mm = MapModel.from_map(room_map(), 2.0)
    return ParticleFilter(mm, LaserModelParams(max_beams=kw.pop("max_beams", 30)),
                          np.random.default_rng(seed), **kw)


def test_kld_limit_formula_and_clamping():
    for k in (2, 5, 50, 300):
        n = kld_by_hand(k, 0.05, 0.99)
        assert kld_limit(k, 0.05, 0.99, 1, 10 ** 9) == n
    assert kld_limit(1, 0.01, 0.99, 100, 5000) == 5000      # k <= 1 gives max
    assert kld_limit(0, 0.01, 0.99, 100, 5000) == 5000
    assert kld_limit(2, 0.01, 0.99, 100, 5000) == 100       # clamped up to min
    assert kld_limit(10_000, 0.01, 0.99, 100, 5000) == 5000  # clamped down to max
    assert kld_limit(np.array([1, 2, 50]), 0.01, 0.99, 100, 5000).tolist() == [5000, 100, kld_by_hand(50, 0.01, 0.99)]


def test_resample_count_follows_the_kld_bound_of_the_occupied_bins():
    pf = make_filter(min_particles=100, max_particles=5000)
    # 50 particles at the centres of 50 distinct bins (a 10 x 5 block), equal weights
    cols, rows = np.meshgrid(np.arange(10), np.arange(5))
    centres = np.column_stack([(cols.ravel() + 0.5) * BIN_XY + 1.0, (rows.ravel() + 0.5) * BIN_XY + 1.0,
                               np.full(50, 0.5 * BIN_YAW)])
    pf.particles = centres.copy()
    pf.log_weights = np.full(50, -math.log(50))
    assert pf.resample()
    limit = kld_by_hand(50, 0.01, 0.99)
    assert pf.count == limit + 1              # upstream stops at the first n > limit(k)
    assert count_bins(pf.particles) == 50
    assert_allclose(pf.weights.sum(), 1.0)


def test_resample_of_a_tight_cloud_keeps_min_particles_and_of_one_bin_keeps_max():
    pf = make_filter(min_particles=100, max_particles=2000)
    pts = np.array([[1.2, 1.2, 0.05], [1.3, 1.2, 0.05], [1.7, 1.2, 0.05]])  # two bins
    pf.particles, pf.log_weights = pts.copy(), np.log(np.full(3, 1 / 3))
    pf.resample()
    assert pf.count == 101
    pf.particles, pf.log_weights = pts[:2].copy(), np.log(np.full(2, 0.5))  # one bin
    pf.resample()
    assert pf.count == 2000


def test_low_variance_resampling_reproduces_the_weights():
    rng = np.random.default_rng(3)
    w = np.array([0.5, 0.25, 0.125, 0.125])
    idx = low_variance_indices(w, 800, rng)
    # systematic resampling is exact to one draw per particle
    assert np.all(np.abs(np.bincount(idx, minlength=4) - 800 * w) <= 1)


def test_sensor_update_normalises_in_log_space_without_underflow():
    pf = make_filter(max_particles=1000)
    pf.init_gaussian((3.0, 2.2, 0.0), np.diag([0.5, 0.5, 0.5]))
    # 2000 beams of the product model: the products underflow in linear space
    angles = np.linspace(-math.pi, math.pi, 2000, endpoint=False)
    r = simulate_scan(room_map(), (3.0, 2.2, 0.0), angles, 8.0)
    pf.laser = LaserModelParams(model="likelihood_field_prob", max_beams=2000)
    pf.sensor_update(prepare_scan(r, angles, 0.05, 8.0))
    assert np.all(np.isfinite(pf.log_weights))
    assert_allclose(pf.weights.sum(), 1.0)
    assert 1.0 <= pf.n_effective < 1000


def test_circular_mean_across_pi():
    angles = np.array([math.pi - 0.1, -math.pi + 0.1, math.pi - 0.05, -math.pi + 0.05])
    m = circular_mean(angles)
    assert abs(abs(m) - math.pi) < 1e-9
    poses = np.column_stack([np.zeros(4), np.zeros(4), angles])
    mean, cov = weighted_stats(poses, np.full(4, 0.25))
    assert abs(abs(mean[2]) - math.pi) < 1e-9
    # -2 ln R with R = mean(cos(0.1), cos(0.1), cos(0.05), cos(0.05))
    r = (2 * math.cos(0.1) + 2 * math.cos(0.05)) / 4
    assert_allclose(cov[2, 2], -2 * math.log(r), rtol=1e-9)
    assert cov[2, 2] < 0.01      # a linear mean/variance would give ~pi^2
    weighted = circular_mean(np.array([0.1, 0.5]), np.array([3.0, 1.0]))
    assert_allclose(weighted, math.atan2(3 * math.sin(0.1) + math.sin(0.5), 3 * math.cos(0.1) + math.cos(0.5)))


def test_a_cloud_straddling_pi_is_one_cluster():
    rng = np.random.default_rng(0)
    yaw = np.angle(np.exp(1j * (math.pi + 0.1 * rng.standard_normal(500))))
    poses = np.column_stack([2.0 + 0.05 * rng.standard_normal(500), 3.0 + 0.05 * rng.standard_normal(500), yaw])
    labels, count = cluster_labels(poses)
    assert count == 1
    est = estimate(poses, np.full(500, 1 / 500))
    assert est.clusters == 1 and abs(abs(est.mean[2]) - math.pi) < 0.02
    assert_allclose(est.weight, 1.0)


def test_heaviest_cluster_wins_and_cov_is_its_own():
    rng = np.random.default_rng(1)
    a = np.column_stack([1.0 + 0.05 * rng.standard_normal(300), 1.0 + 0.05 * rng.standard_normal(300), np.zeros(300)])
    b = np.column_stack([6.0 + 0.1 * rng.standard_normal(100), 4.0 + 0.1 * rng.standard_normal(100), np.ones(100)])
    poses = np.vstack([a, b])
    w = np.concatenate([np.full(300, 0.1 / 300), np.full(100, 0.9 / 100)])   # b is heavier
    est = estimate(poses, w)
    assert est.clusters == 2
    assert_allclose(est.weight, 0.9)
    assert_allclose(est.mean, [b[:, 0].mean(), b[:, 1].mean(), 1.0], atol=1e-9)
    assert_allclose(est.cov[0, 0], b[:, 0].var(), rtol=1e-6)
    # the whole set spans both clusters: weighted variance of a two-point mixture 0.1/0.9, 5 m apart
    assert_allclose(est.set_cov[0, 0], 0.1 * 0.9 * 25.0, rtol=0.02)
    # a sparse (huge bounding box) layout labels the same way as the dense one
    far = poses.copy()
    far[300:, 0] += 1000.0
    assert cluster_labels(far)[1] == 2


def same_partition(a, b):
    """True when two labelings group the poses identically (label numbers may differ)."""
    pairs = np.unique(np.column_stack([a, b]), axis=0)
    return len(pairs) == len(np.unique(a)) == len(np.unique(b))


def test_every_labelling_path_groups_the_bins_identically():
    # blobs at random places and headings (some straddling ±pi, some spread over every heading):
    # the rotated dense grid, the dense grid merged across the wrap and the sparse graph agree
    rng = np.random.default_rng(4)
    for trial in range(40):
        parts = []
        for _ in range(rng.integers(1, 6)):
            m = int(rng.integers(20, 400))
            spread = rng.choice([0.05, 0.3, 1.0])
            yaw_spread = rng.choice([0.05, 0.4, 4.0])
            parts.append(np.column_stack([rng.uniform(0, 8) + spread * rng.standard_normal(m),
                                          rng.uniform(0, 6) + spread * rng.standard_normal(m),
                                          rng.uniform(-math.pi, math.pi) + yaw_spread * rng.standard_normal(m)]))
        poses = np.vstack(parts)
        poses[:, 2] = np.angle(np.exp(1j * poses[:, 2]))
        bins = Bins.of(poses)
        labels, count = cluster_labels(poses, bins)
        sparse, sparse_count = cluster._sparse_labels(bins.kx, bins.ky, bins.kt)
        merged, merged_count = cluster._dense_labels(bins.kx - bins.x0, bins.ky - bins.y0, bins.kt, bins.nx, bins.ny)
        assert count == sparse_count == merged_count, trial
        assert same_partition(labels, sparse) and same_partition(labels, merged), trial
        # the estimate with precomputed bins equals the one without
        w = rng.random(len(poses))
        a, b = estimate(poses, w, bins), estimate(poses, w)
        assert_allclose(a.mean, b.mean)
        assert_allclose(a.cov, b.cov)


def test_first_occurrences_mark_the_first_pose_of_each_bin():
    rng = np.random.default_rng(5)
    for scale in (0.5, 3.0, 400.0):        # radix-sorted dense box, large dense box, sparse box
        poses = np.column_stack([scale * rng.standard_normal(3000), scale * rng.standard_normal(3000),
                                 rng.uniform(-math.pi, math.pi, 3000)])
        _, first = np.unique(bin_keys(poses), return_index=True)
        expected = np.zeros(3000, dtype=bool)
        expected[first] = True
        assert np.array_equal(Bins.of(poses).first_occurrences(), expected)
        assert np.array_equal(Bins.of(poses).prefix(1000).first_occurrences(), expected[:1000])


def drive(pf, start, steps, rng, angles, rmax=8.0, turn=0.25, step=0.1):
    """Drive a circle of small steps from ``start``; odometry = true motion plus 2 % noise."""
    m = room_map()
    pose = np.array(start, dtype=float)
    for i in range(steps):
        r = simulate_scan(m, pose, angles, rmax, rng)
        pf.sensor_update(prepare_scan(r, angles, 0.05, rmax))
        pf.resample()
        # true motion in the robot frame: forward `step`, turn `turn`
        new = pose + [step * math.cos(pose[2]), step * math.sin(pose[2]), turn]
        noisy = (step * (1 + 0.02 * rng.standard_normal()), turn * (1 + 0.02 * rng.standard_normal()))
        # odometry frame = map frame rotated by 0.7 rad: the model must not care
        yaw_o = pose[2] + 0.7
        delta = (noisy[0] * math.cos(yaw_o), noisy[0] * math.sin(yaw_o), noisy[1])
        pf.motion_update(delta, yaw_o)
        pose = new
    r = simulate_scan(m, pose, angles, rmax, rng)
    pf.sensor_update(prepare_scan(r, angles, 0.05, rmax))
    return pf.estimate(), pose


def pose_error(est, pose):
    return (math.hypot(est.mean[0] - pose[0], est.mean[1] - pose[1]),
            abs(wrap_angle(est.mean[2] - pose[2])))


def test_cloud_converges_on_a_known_pose_from_a_gaussian():
    rng = np.random.default_rng(7)
    pf = make_filter(seed=7, max_particles=2000, odom_model="diff-corrected",
                     alphas=(0.05, 0.05, 0.05, 0.05, 0.0), max_beams=60)
    start = (5.2, 3.1, 2.5)
    pf.init_gaussian((5.6, 2.8, 2.3), np.diag([0.25, 0.25, 0.07]))
    angles = np.linspace(-2.0, 2.0, 181)
    est, pose = drive(pf, start, 15, rng, angles)
    d, a = pose_error(est, pose)
    assert d < 0.1 and a < 0.05, (d, a)
    assert pf.count < 2000                     # KLD shrank the converged set


def test_global_localisation_in_the_room():
    rng = np.random.default_rng(11)
    pf = make_filter(seed=11, max_particles=5000, odom_model="diff-corrected",
                     alphas=(0.05, 0.05, 0.05, 0.05, 0.0), max_beams=60)
    pf.init_uniform()
    assert pf.count == 5000 and np.all(pf.map.is_free(pf.particles[:, 0], pf.particles[:, 1]))
    angles = np.linspace(-math.pi * 0.75, math.pi * 0.75, 271)
    # the likelihood field is deliberately flat (1 + sum pz^3): global convergence takes ~25 scans
    est, pose = drive(pf, (7.5, 6.0, -1.0), 30, rng, angles)
    d, a = pose_error(est, pose)
    assert d < 0.1 and a < 0.05, (d, a)


def test_recovery_injects_random_poses_when_the_fit_drops():
    pf = make_filter(seed=2, max_particles=1000, alpha_slow=0.001, alpha_fast=0.1)
    pf.log_w_slow, pf.log_w_fast = math.log(1.0), math.log(0.5)
    assert_allclose(pf.recovery_probability, 0.5)
    pf.particles = np.tile([2.0, 2.0, 0.0], (1000, 1))
    pf.log_weights = np.full(1000, -math.log(1000))
    pf.resample()
    away = np.hypot(pf.particles[:, 0] - 2.0, pf.particles[:, 1] - 2.0) > 1e-9
    # about half of the drawn set is random; the averages are reset after an injection
    assert 0.3 < away.mean() < 0.7
    assert pf.log_w_slow is None and pf.log_w_fast is None
    # no drop, no injection
    pf.log_w_slow = pf.log_w_fast = math.log(2.0)
    assert pf.recovery_probability == 0.0


def test_w_slow_and_w_fast_follow_upstream_averages():
    pf = make_filter(alpha_slow=0.1, alpha_fast=0.5)
    pf.log_w_slow = pf.log_w_fast = None
    seq = [2.0, 1.0, 4.0]
    slow = fast = None
    for w_avg in seq:
        pf.log_w_slow = pf._track(pf.log_w_slow, math.log(w_avg), pf.alpha_slow)
        pf.log_w_fast = pf._track(pf.log_w_fast, math.log(w_avg), pf.alpha_fast)
        slow = w_avg if slow is None else slow + 0.1 * (w_avg - slow)
        fast = w_avg if fast is None else fast + 0.5 * (w_avg - fast)
    assert_allclose(math.exp(pf.log_w_slow), slow)
    assert_allclose(math.exp(pf.log_w_fast), fast)


def test_selective_resampling_keeps_a_healthy_set():
    pf = make_filter(max_particles=500, selective_resampling=True)
    pf.init_gaussian((3.0, 2.0, 0.0), np.diag([0.1, 0.1, 0.1]))
    before = pf.particles.copy()
    assert not pf.resample()          # uniform weights: N_eff = N
    assert np.array_equal(pf.particles, before)
    pf.n_effective = 10.0
    assert pf.resample()


def test_gaussian_init_has_the_requested_moments():
    pf = make_filter(max_particles=50_000)
    cov = np.array([[0.2, 0.05, 0.0], [0.05, 0.1, 0.0], [0.0, 0.0, 0.04]])
    pf.init_gaussian((3.0, 2.0, 0.5), cov)
    assert_allclose(pf.particles.mean(axis=0), [3.0, 2.0, 0.5], atol=0.01)
    assert_allclose(np.cov(pf.particles.T), cov, atol=0.006)
