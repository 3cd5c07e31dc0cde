"""Scan matcher: recovers known pose offsets on a synthetic map (within a cell)."""
import numpy as np
import pytest
from scipy import ndimage

from diffbot_nav_py.slam.maps import ParticleMaps
from diffbot_nav_py.slam.matcher import build_fields, hill_climb, log_likelihood, match, score
from diffbot_nav_py.slam.scan import Scan, prepare_scan
from diffbot_nav_py.slam.synthetic import room_world, simulate_scans


def _world_maps(count):
    """ParticleMaps whose every particle holds the room world's wall surfaces, as scans mark them."""
    world = room_world()
    # the wall cells a robot inside the room can see: occupied cells next to the room's free space
    labels, _ = ndimage.label(~world.occupied)
    inside = labels == labels[world.info.world_to_cell(5.0, 4.0)[::-1]]
    surface = world.occupied & ndimage.binary_dilation(inside)
    maps = ParticleMaps(count, world.info.resolution, world.info.origin_x, world.info.origin_y)
    info = world.info
    maps.ensure(info.origin_x, info.origin_y, info.origin_x + info.size_x - 1e-6,
                info.origin_y + info.size_y - 1e-6)
    assert maps.info.origin_x <= info.origin_x
    dc = int(round((info.origin_x - maps.info.origin_x) / info.resolution))
    dr = int(round((info.origin_y - maps.info.origin_y) / info.resolution))
    maps.visits[:, dr:dr + info.height, dc:dc + info.width] = 1
    maps.hits[:, dr:dr + info.height, dc:dc + info.width] = surface
    return world, maps


def _points(world, pose, angles, max_range=8.0):
    ranges = simulate_scans(world, np.asarray(pose)[None], angles, max_range)[0]
    return prepare_scan(Scan(angles, ranges), 0.0, max_range, max_range).hit_points


OFFSETS = np.array([[0.0, 0.0, 0.0], [0.08, 0.0, 0.0], [0.0, -0.08, 0.0], [0.0, 0.0, 0.05],
                    [0.06, 0.05, -0.04], [-0.07, 0.06, 0.03]])


@pytest.mark.parametrize("prior", [None, (1.0, 0.1, 0.1)])
@pytest.mark.parametrize("beams,fov", [(180, 2 * np.pi), (360, np.pi), (640, np.radians(57)),
                                       (60, np.radians(57))])
def test_hill_climb_recovers_known_offsets(beams, fov, prior):
    world, maps = _world_maps(len(OFFSETS))
    # the narrow (Kinect) views look into a corner with a pillar: a single wall would leave the
    # offset along it unobservable
    truth = np.array([4.3, 3.1, 0.4]) if fov > 3 else np.array([9.8, 4.9, 0.75])
    angles = np.linspace(-fov / 2, fov / 2, beams, endpoint=fov < 2 * np.pi)
    points = _points(world, truth, angles)
    start = truth + OFFSETS
    matched, scores, loglik = match(maps, start, points, 0.25, 1, 0.05, 0.075, 0.05, 0.05, 5, prior=prior)
    err_xy = np.hypot(*(matched[:, :2] - truth[:2]).T)
    err_yaw = np.abs(matched[:, 2] - truth[2])
    assert err_xy.max() < 0.05, err_xy          # within one cell
    assert err_yaw.max() < 0.02, err_yaw
    # at the truth every beam end lies on a wall: score near the beam count
    assert scores.min() > 0.85 * len(points)
    assert np.all(loglik > -0.1 * len(points))


def test_score_and_likelihood_peak_at_the_true_pose():
    world, maps = _world_maps(1)
    truth = np.array([8.0, 5.0, -2.0])
    points = _points(world, truth, np.linspace(-np.pi, np.pi, 120, endpoint=False))
    fields = build_fields(maps, 0.25, 1, 0.05, 0.075, (0, 0, 12, 8))
    shifts = np.linspace(-0.3, 0.3, 13)
    poses = np.array([[truth + [d, 0, 0] for d in shifts]])
    s = score(fields, poses, points)[0]
    assert np.argmax(s) == 6
    ll = log_likelihood(fields, np.array([truth, truth + [0.3, 0, 0]]), points)
    assert ll[0] > ll[1]


def test_hill_climb_leaves_the_pose_when_nothing_matches():
    world, maps = _world_maps(2)
    maps.hits[:] = 0     # an empty (all free) map: the score is flat zero
    points = _points(world, [4.0, 4.0, 0.0], np.linspace(-1, 1, 50))
    start = np.array([[4.0, 4.0, 0.0], [3.0, 2.0, 1.0]])
    fields = build_fields(maps, 0.25, 1, 0.05, 0.075, (0, 0, 12, 8))
    matched, scores = hill_climb(fields, start, points, 0.05, 0.05, 5)
    np.testing.assert_allclose(matched, start)
    assert np.all(scores == 0)


def test_prior_keeps_the_climb_from_sliding_along_a_single_wall():
    """A view of one straight wall says nothing about the position along it: with the prior the
    matcher corrects the distance to the wall and leaves the along-wall position alone."""
    world, maps = _world_maps(1)
    truth = np.array([3.0, 6.9, np.pi / 2])           # facing the top wall (y = 8) from 1.1 m
    angles = np.linspace(-0.35, 0.35, 80)
    points = _points(world, truth, angles)
    start = truth + np.array([[0.04, -0.06, 0.0]])
    fields = build_fields(maps, 0.25, 1, 0.05, 0.075, (0, 4, 6, 8.5))
    with_prior, _ = hill_climb(fields, start, points, 0.05, 0.05, 5, prior=(1.0, 0.05, 0.05))
    assert abs(with_prior[0, 1] - truth[1]) < 0.03          # distance to the wall corrected
    assert abs(with_prior[0, 0] - start[0, 0]) < 0.02       # no slide along it
