"""amcl against upstream's source at its default parameters (docs/amcl.md, "Conformance").

Each test is named after the upstream behaviour it checks (amcl_node.cpp laserReceived,
amcl_laser.cpp, pf.c); the expected values are computed by hand from upstream's formulas.
"""
import math

import numpy as np
from numpy.testing import assert_allclose

from amcl_fixtures import room_map

from diffbot_nav_py.amcl.config import AmclConfig
from diffbot_nav_py.amcl.filter import ParticleFilter
from diffbot_nav_py.amcl.localizer import Localizer
from diffbot_nav_py.amcl.sensor import (LaserModelParams, MapModel, beam_bearings,
                                        beam_model, free_space_sum, likelihood_field,
                                        likelihood_field_prob, prepare_scan, subsample_indices)
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.mapio import OccupancyMap

Z_HIT, Z_RAND, SIGMA, RMAX = 0.95, 0.05, 0.2, 4.0
YAW90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])   # laser yawed +90°


def pz(d):
    return Z_HIT * math.exp(-d * d / (2 * SIGMA ** 2)) + Z_RAND / RMAX


def row_wall_map():
    """2 m x 2 m at 0.1 m, free, with an occupied row at row 15 (y in [1.5, 1.6))."""
    data = np.zeros((20, 20), dtype=np.int8)
    data[15, :] = 100
    return OccupancyMap(data, GridInfo(0.1, 20, 20, 0.0, 0.0))


def yawed_laser_scan(ranges):
    """A scan as amcl_node prepares it for a laser yawed +90° in the base frame: bearings
    rotated into the base frame, and the laser's pose (x, y, yaw) from tf."""
    bearings = beam_bearings(0.0, 0.0, len(ranges), YAW90)          # every beam along laser x
    return prepare_scan(np.asarray(ranges, float), bearings, 0.05, RMAX,
                        laser_pose=(0.0, 0.0, math.pi / 2))


def test_laser_pose_yaw_is_not_added_to_base_frame_bearings():
    # amcl_node: "laser mounting angle gets computed later -> set to 0 here!": the bearings
    # are transformed into the base frame, the laser pose keeps x and y only. A base at
    # (1.05, 0.55) facing +x with the laser looking left (+y): a 1.0 m beam ends at y = 1.55,
    # in the wall row. Adding the laser's yaw a second time would point it at -x (off the wall).
    mm = MapModel.from_map(row_wall_map(), 2.0)
    particles = np.array([[1.05, 0.55, 0.0]])
    scan = yawed_laser_scan([1.0])
    assert_allclose(scan.bearings, [math.pi / 2], atol=1e-12)
    expected = math.log(1.0 + pz(0.0) ** 3)
    for model in ("likelihood_field", "beam"):
        params = LaserModelParams(model=model, max_beams=30)
        fn = likelihood_field if model == "likelihood_field" else beam_model
        got = fn(particles, scan, mm, params)
        if model == "likelihood_field":
            assert_allclose(got, [expected], rtol=1e-5)
        else:  # the expected range is 0.95 m (ray from y = 0.55 to the wall's edge at 1.5)
            z = 1.0 - 0.95
            p = Z_HIT * math.exp(-z * z / (2 * SIGMA ** 2)) + Z_RAND / RMAX
            assert_allclose(got, [math.log(1.0 + p ** 3)], rtol=1e-6)
    prob = likelihood_field_prob(particles, scan, mm, LaserModelParams(model="likelihood_field_prob"))
    assert_allclose(prob, [math.log(pz(0.0))], rtol=1e-5)


def test_free_space_rays_use_base_frame_bearings_of_a_yawed_laser():
    # the free-space extension walks the same base-frame bearing: looking left (+y) from
    # (1.05, 0.2) the wall row is 1.3 m away, so a max-range reading is contradicted
    mm = MapModel.from_map(row_wall_map(), 2.0)
    scan = yawed_laser_scan([np.inf])
    params = LaserModelParams(max_beams=30, free_space_weight=1.0)
    blocked = free_space_sum(np.array([[1.05, 0.2, 0.0]]), scan, mm, params)
    assert_allclose(blocked, [(Z_RAND / RMAX) ** 3], rtol=1e-5)
    # facing -y the laser looks at -x: free over the map (its border does not block)
    free = free_space_sum(np.array([[1.95, 0.2, -math.pi / 2]]), scan, mm, params)
    assert_allclose(free, [(Z_HIT + Z_RAND / RMAX) ** 3], rtol=1e-5)


def test_likelihood_field_prob_beam_stride_is_ceil_count_over_max_beams():
    # amcl_laser.cpp LikelihoodFieldModelProb: step = ceil(range_count / max_beams), while
    # LikelihoodFieldModel and BeamModel use (range_count - 1) / (max_beams - 1)
    assert subsample_indices(100, 30, prob_stride=True).tolist() == list(range(0, 100, 4))
    assert subsample_indices(100, 30).tolist() == list(range(0, 100, 3))
    assert subsample_indices(10, 30, prob_stride=True).tolist() == list(range(10))
    # the model uses it: 100 beams, every one ending in the wall; only every 4th counts
    mm = MapModel.from_map(row_wall_map(), 2.0)
    particles = np.array([[1.05, 0.55, math.pi / 2]])
    scan = prepare_scan(np.full(100, 1.0), np.zeros(100), 0.05, RMAX)
    got = likelihood_field_prob(particles, scan, mm, LaserModelParams(model="likelihood_field_prob"))
    assert_allclose(got, [25 * math.log(pz(0.0))], rtol=1e-5)
    field = likelihood_field(particles, scan, mm, LaserModelParams())
    assert_allclose(field, [math.log(1.0 + 34 * pz(0.0) ** 3)], rtol=1e-5)


def test_initialisation_is_not_converged_until_the_first_resampling():
    # pf.c: pf_init / pf_init_model end with pf_init_converged (converged = 0); only
    # pf_update_resample calls pf_update_converged. A tight initial pose is therefore not
    # "converged" (no beam skipping) before the first resampling.
    pf = ParticleFilter(MapModel.from_map(room_map(), 2.0), LaserModelParams(), np.random.default_rng(0),
                        min_particles=200, max_particles=200)
    pf.init_gaussian((0.0, 0.0, 0.0), np.diag([1e-4, 1e-4, 1e-4]))
    assert not pf.converged
    assert pf.resample()
    assert pf.converged                               # every particle within 0.5 m of the mean
    pf.init_uniform()
    assert not pf.converged
    pf.init_gaussian((0.0, 0.0, 0.0), np.diag([1e-4, 1e-4, 1e-4]))
    assert not pf.converged


def test_first_scan_after_initial_pose_updates_without_recomputing_convergence():
    # laserReceived: the first scan after (re)initialisation runs a sensor update and a forced
    # publication, but no resampling (resample_count_ = 1), so pf->converged stays 0; the
    # second update (resample_interval 2) resamples and computes it.
    loc = Localizer(AmclConfig(seed=1, min_particles=300, max_particles=300,
                               recovery_alpha_slow=0.0, recovery_alpha_fast=0.0))  # no injection
    loc.set_map(room_map())
    ok, _ = loc.set_initial_pose((0.0, 0.0, 0.0), np.diag([1e-4, 1e-4, 1e-4]))
    assert ok
    ranges = np.full(30, 1.5)
    scan = prepare_scan(ranges, np.linspace(-0.5, 0.5, 30), 0.05, RMAX)
    out = loc.process_scan((0.0, 0.0, 0.0), scan)
    assert out.updated and out.publish_pose and not out.resampled
    assert not loc.filter.converged
    out = loc.process_scan((0.3, 0.0, 0.0), scan)
    assert out.resampled and loc.filter.converged


def test_multinomial_resampling_draws_independently_like_upstream():
    # pf_update_resample draws every sample independently (r = drand48()): the copies of a
    # particle of weight w among m draws are Binomial(m, w); the default systematic resampler
    # gives floor or ceil of m·w (variance < 1)
    from diffbot_nav_py.amcl.filter import low_variance_indices, multinomial_indices
    w = np.array([0.5, 0.3, 0.15, 0.05])
    m, trials = 200, 400
    rng = np.random.default_rng(3)
    multi = np.array([np.bincount(multinomial_indices(w, m, rng), minlength=4) for _ in range(trials)])
    system = np.array([np.bincount(low_variance_indices(w, m, rng), minlength=4) for _ in range(trials)])
    assert_allclose(multi.mean(axis=0), m * w, rtol=0.05)
    assert_allclose(multi.var(axis=0), m * w * (1 - w), rtol=0.25)
    assert system.var(axis=0).max() < 1.0
    # the filter uses it when asked (and only then): the set after one resampling of 300
    # particles of which one carries all the weight but a little
    pf = ParticleFilter(MapModel.from_map(room_map(), 2.0), LaserModelParams(), np.random.default_rng(4),
                        min_particles=300, max_particles=300, alpha_slow=0.0, alpha_fast=0.0)
    pf.multinomial_resampling = True
    pf.init_uniform()
    logw = np.full(300, math.log(0.5 / 299))
    logw[7] = math.log(0.5)
    pf.log_weights = logw
    heavy = pf.particles[7].copy()
    assert pf.resample()
    copies = int(np.sum(np.all(pf.particles == heavy, axis=1)))
    assert 120 <= copies <= 180 and copies != 150     # Binomial(300, 0.5): not exactly m·w
