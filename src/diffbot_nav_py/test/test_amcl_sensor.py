"""amcl laser models on a hand-made map: weights computed by hand from the upstream formulas."""
import math

import numpy as np
from numpy.testing import assert_allclose

from diffbot_nav_py.amcl.sensor import (LaserModelParams, MapModel, beam_bearings, beam_model,
                                        likelihood_field, likelihood_field_prob, prepare_scan,
                                        subsample_indices)
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.mapio import OccupancyMap

Z_HIT, Z_RAND, SIGMA, RMAX = 0.95, 0.05, 0.2, 4.0


def wall_map():
    """2 m x 2 m at 0.1 m, free, with an occupied column at col 15 (x in [1.5, 1.6))."""
    data = np.zeros((20, 20), dtype=np.int8)
    data[:, 15] = 100
    return OccupancyMap(data, GridInfo(0.1, 20, 20, 0.0, 0.0))


def pz(d):
    return Z_HIT * math.exp(-d * d / (2 * SIGMA ** 2)) + Z_RAND / RMAX


def scan_of(ranges, bearings, laser_pose=(0.0, 0.0, 0.0)):
    return prepare_scan(np.asarray(ranges, float), np.asarray(bearings, float), 0.05, RMAX,
                        laser_pose=laser_pose)


def test_map_model_classifies_cells_like_amcl():
    data = np.array([[0, 100, -1, 50]], dtype=np.int8)
    mm = MapModel.from_map(OccupancyMap(data, GridInfo(1.0, 4, 1)), 2.0)
    assert mm.free.tolist() == [[True, False, False, False]]
    assert mm.occupied.tolist() == [[False, True, False, False]]
    assert_allclose(mm.distance, [[1.0, 0.0, 1.0, 2.0]])
    assert mm.free_cells.tolist() == [0]


def test_likelihood_field_hand_computed():
    mm = MapModel.from_map(wall_map(), 2.0)
    params = LaserModelParams(max_beams=30)
    # robot at x = 0.55 (cell 5 centre) facing +x: a 1.0 m beam ends at x = 1.55, in the wall;
    # a 0.7 m beam ends in cell 12 (centre 1.25), 0.3 m from the wall cell centre 1.55
    particles = np.array([[0.55, 1.05, 0.0]])
    scan = scan_of([1.0, 0.7], [0.0, 0.0])
    expected = math.log(1.0 + pz(0.0) ** 3 + pz(0.3) ** 3)
    assert_allclose(likelihood_field(particles, scan, mm, params), [expected], rtol=1e-5)


def test_likelihood_field_skips_max_range_nan_and_counts_off_map_as_max_dist():
    mm = MapModel.from_map(wall_map(), 2.0)
    params = LaserModelParams(max_beams=30)
    particles = np.array([[0.55, 1.05, 0.0]])
    # beams: max-range (skipped), NaN (skipped), +inf (skipped), one ending off the map (facing -x)
    scan = scan_of([RMAX, np.nan, np.inf, 1.0], [0.0, 0.0, 0.0, math.pi])
    expected = math.log(1.0 + pz(2.0) ** 3)
    assert_allclose(likelihood_field(particles, scan, mm, params), [expected], rtol=1e-5)


def test_short_readings_become_max_range_and_laser_offset_is_applied():
    mm = MapModel.from_map(wall_map(), 2.0)
    params = LaserModelParams(max_beams=30)
    # the laser sits 0.5 m ahead of the base: base at 0.05 -> laser at 0.55, as above
    particles = np.array([[0.05, 1.05, 0.0]])
    scan = scan_of([1.0, 0.01], [0.0, 0.0], laser_pose=(0.5, 0.0, 0.0))
    assert scan.ranges[1] == RMAX
    assert_allclose(likelihood_field(particles, scan, mm, params), [math.log(1.0 + pz(0.0) ** 3)],
                    rtol=1e-5)


def test_likelihood_field_prefers_the_true_pose():
    mm = MapModel.from_map(wall_map(), 2.0)
    params = LaserModelParams(max_beams=30)
    particles = np.array([[0.55, 1.05, 0.0], [0.85, 1.05, 0.0], [0.55, 1.05, 0.4]])
    bearings = np.linspace(-0.4, 0.4, 9)
    scan = scan_of(1.0 / np.cos(bearings), bearings)     # the flat wall 1 m ahead
    w = likelihood_field(particles, scan, mm, params)
    assert w[0] > w[1] and w[0] > w[2]


def test_likelihood_field_prob_is_a_product():
    mm = MapModel.from_map(wall_map(), 2.0)
    params = LaserModelParams(model="likelihood_field_prob", max_beams=30)
    particles = np.array([[0.55, 1.05, 0.0]])
    scan = scan_of([1.0, 0.7, RMAX], [0.0, 0.0, 0.0])
    expected = math.log(pz(0.0)) + math.log(pz(0.3))
    assert_allclose(likelihood_field_prob(particles, scan, mm, params), [expected], rtol=1e-5)


def test_beam_skipping_drops_beams_most_particles_disagree_with():
    mm = MapModel.from_map(wall_map(), 2.0)
    params = LaserModelParams(model="likelihood_field_prob", max_beams=30, do_beamskip=True)
    particles = np.tile([0.55, 1.05, 0.0], (10, 1))
    # beam 0 agrees with the map (ends in the wall); beam 1 sees an unmapped obstacle 0.5 m
    # before the wall for every particle (d = 0.5 >= beam_skip_distance): skipped once converged
    scan = scan_of([1.0, 0.5], [0.0, 0.0])
    all_beams = math.log(pz(0.0)) + math.log(pz(0.5))
    assert_allclose(likelihood_field_prob(particles, scan, mm, params, converged=False)[0],
                    all_beams, rtol=1e-5)
    assert_allclose(likelihood_field_prob(particles, scan, mm, params, converged=True)[0],
                    math.log(pz(0.0)), rtol=1e-5)
    # when (almost) every beam disagrees the filter is probably lost: all beams are used
    scan = scan_of([0.5, 0.5], [0.0, 0.0])
    assert_allclose(likelihood_field_prob(particles, scan, mm, params, converged=True)[0],
                    2 * math.log(pz(0.5)), rtol=1e-5)


def test_beam_model_hand_computed():
    mm = MapModel.from_map(wall_map(), 2.0)
    z_hit, z_short, z_max, z_rand, lam = 0.95, 0.1, 0.05, 0.05, 0.1
    params = LaserModelParams(model="beam", max_beams=30)
    particles = np.array([[0.55, 1.05, 0.0]])
    # the ray from x = 0.55 enters the wall cell at x = 1.5: expected range 0.95
    scan = scan_of([0.95, 0.45, np.inf], [0.0, 0.0, 0.0])

    def g(z):
        return z_hit * math.exp(-z * z / (2 * SIGMA ** 2))

    p_hit = g(0.0) + z_rand / RMAX
    p_short = g(-0.5) + z_short * lam * math.exp(-lam * 0.45) + z_rand / RMAX
    p_max = g(RMAX - 0.95) + z_max
    expected = math.log(1.0 + p_hit ** 3 + p_short ** 3 + p_max ** 3)
    assert_allclose(beam_model(particles, scan, mm, params), [expected], rtol=1e-6)


def test_subsampling_step_like_upstream():
    assert subsample_indices(640, 30).tolist() == list(range(0, 640, 22))
    assert subsample_indices(10, 30).tolist() == list(range(10))
    assert subsample_indices(1, 30).tolist() == [0]


def test_bearings_of_an_upside_down_laser_are_mirrored():
    flip = np.diag([1.0, -1.0, -1.0])     # roll = pi
    assert_allclose(beam_bearings(-0.5, 0.25, 5, flip), [0.5, 0.25, 0.0, -0.25, -0.5], atol=1e-12)
    yawed = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # yaw = pi/2
    assert_allclose(beam_bearings(0.0, 0.1, 3, yawed), [math.pi / 2, math.pi / 2 + 0.1,
                                                       math.pi / 2 + 0.2], atol=1e-12)


def test_laser_max_and_min_range_overrides():
    scan = prepare_scan([0.3, 2.0, 5.0], [0.0, 0.1, 0.2], 0.1, 8.0, laser_min_range=0.5,
                        laser_max_range=4.0)
    assert scan.range_max == 4.0
    assert_allclose(scan.ranges, [4.0, 2.0, 5.0])


def test_free_space_weight_counts_max_range_beams_by_their_free_ray():
    # a robot facing the wall (x = 1.5) reads +inf straight ahead: a particle whose ray would
    # cross the wall within the 4 m range is unlikely, one facing away (-x) rays off the map
    # (the border does not block) and counts as free; readings below range_min replaced by
    # range_max and NaN are not free-space evidence; weight 0 is upstream (beams skipped)
    mm = MapModel.from_map(wall_map(), 2.0)
    particles = np.array([[0.55, 1.05, 0.0], [0.55, 1.05, math.pi]])
    low = Z_RAND / RMAX
    params = LaserModelParams(max_beams=30, free_space_weight=2.0)
    got = likelihood_field(particles, scan_of([np.inf, RMAX + 1.0], [0.0, 0.0]), mm, params)
    assert_allclose(got, [math.log(1.0 + 2 * 2.0 * low ** 3),
                          math.log(1.0 + 2 * 2.0 * (Z_HIT + low) ** 3)], rtol=1e-5)
    # a too-close reading (0.01 < range_min 0.05) and NaN: nothing, as upstream
    assert_allclose(likelihood_field(particles, scan_of([0.01, np.nan], [0.0, 0.0]), mm, params),
                    [0.0, 0.0], atol=1e-12)
    upstream = LaserModelParams(max_beams=30)
    assert_allclose(likelihood_field(particles, scan_of([np.inf], [0.0]), mm, upstream), [0.0, 0.0])
    # with a hit beam too, both terms add up inside the log
    got = likelihood_field(particles[:1], scan_of([1.0, np.inf], [0.0, math.pi / 2]), mm, params)
    # the +pi/2 ray from (0.55, 1.05) runs up to y = 5.05, off the 2 m map: free
    assert_allclose(got, [math.log(1.0 + pz(0.0) ** 3 + 2.0 * (Z_HIT + low) ** 3)], rtol=1e-5)
