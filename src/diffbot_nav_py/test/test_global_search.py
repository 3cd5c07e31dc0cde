"""localization.global_search: the branch-and-bound global pose search against brute force, look-alike
places, scoring."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from amcl_fixtures import room_map
from diffbot_base.geometry import wrap_angle
from diffbot_nav_py.localization.global_search import GlobalSearch
from diffbot_nav_py.mapio import OccupancyMap
from search_fixtures import (grid_of, heading_error, pairwise_distinct, scan_points, searcher,
                             tiny_map, twin_rooms)


@pytest.mark.parametrize("pose", [(3.03, 2.21, 0.3), (7.46, 5.52, -2.2), (0.71, 3.38, 1.9)])
def test_recovers_a_known_pose_in_a_non_symmetric_room(pose):
    occupancy = room_map()
    rng = np.random.default_rng(7)
    points = scan_points(occupancy, pose, beams=720, rng=rng, outliers=20)
    search = searcher(occupancy)
    cands = search.search(points)
    best = cands[0]
    res = occupancy.info.resolution
    step = search.last_stats["angular_step"]
    assert math.hypot(best.x - pose[0], best.y - pose[1]) <= 2 * res
    assert heading_error(best.yaw, pose[2]) <= 2 * step
    assert best.score > 0.7
    assert all(c.score <= best.score + 1e-9 for c in cands)
    assert [c.score for c in cands] == sorted((c.score for c in cands), reverse=True)
    assert all(c.score >= 0.5 * best.score - 1e-9 for c in cands)
    pairwise_distinct(cands, 1.0, math.radians(45))
    # the reported score is the score of the reported pose
    assert_allclose(search.score(points, [best.pose])[0], best.score, rtol=0, atol=1e-12)
    # covariance: symmetric, positive definite, at least the floor
    cov = best.covariance
    assert_allclose(cov, cov.T)
    floor = np.diag([res ** 2, res ** 2, step ** 2])
    assert np.linalg.eigvalsh(cov - floor).min() >= -1e-12
    assert np.linalg.eigvalsh(cov).min() > 0

def brute_force(search: GlobalSearch, occupancy: OccupancyMap, points, nh):
    """Scores of every free cell x every heading h * 2 pi / nh, with score() (no bounds)."""
    rows, cols = np.nonzero(occupancy.free)
    x, y = occupancy.info.cell_to_world(cols, rows)
    th = np.arange(nh) * 2 * math.pi / nh
    poses = np.stack([np.repeat(x, nh), np.repeat(y, nh), np.tile(th, x.size)], axis=-1)
    return poses, search.score(points, poses)

def greedy_nms(poses, scores, max_candidates, sep, ang, keep_ratio):
    """Greedy non-maximum suppression over all poses in decreasing score order."""
    alive = scores >= keep_ratio * scores.max() - 1e-9
    out = []
    while alive.any() and len(out) < max_candidates:
        i = np.flatnonzero(alive)[np.argmax(scores[alive])]
        p = poses[i]
        out.append(p)
        near = np.hypot(poses[:, 0] - p[0], poses[:, 1] - p[1]) <= sep + 1e-9
        aligned = np.abs(wrap_angle(poses[:, 2] - p[2])) <= ang + 1e-9
        alive &= ~(near & aligned)
    return np.array(out)

@pytest.mark.parametrize("seed,levels,random_points,step_deg", [
    (0, 3, False, 7.5), (1, 4, False, 7.5), (2, 5, True, None), (3, 6, True, None), (4, 5, False, None)])
@pytest.mark.parametrize("many", [False, True])
def test_branch_and_bound_equals_brute_force(seed, levels, random_points, step_deg, many):
    occupancy = tiny_map()
    rng = np.random.default_rng(seed)
    if random_points:
        # not from the map at all: points anywhere within 3 m, the bounds must hold for any set
        points = rng.uniform(-2.1, 2.1, (40, 2))
    else:
        pose = (rng.uniform(0.5, 1.8), rng.uniform(0.4, 0.9), rng.uniform(-math.pi, math.pi))
        points = scan_points(occupancy, pose, beams=120, rng=rng, noise=0.02, outliers=5)
    search = searcher(occupancy, levels=levels)
    # the default step (resolution / farthest point, ~2 deg here) makes heading groups of up to 8
    step = None if step_deg is None else math.radians(step_deg)
    # many: a low threshold and small zones, so that thousands of leaves are decided
    sep, ang, keep, most = (0.15, math.radians(10), 0.3, 300) if many else (0.3, math.radians(40), 0.5, 10)
    cands = search.search(points, max_candidates=most, min_separation=sep, min_angle_separation=ang,
                          keep_ratio=keep, angular_step=step)
    nh = search.last_stats["headings"]
    assert search.last_stats["complete"]
    assert nh == (48 if step_deg else math.ceil(2 * math.pi / (0.1 / np.hypot(*points.T).max())))
    poses, scores = brute_force(search, occupancy, points, nh)
    # the best candidate is the exact optimum over the discretised space
    assert cands[0].score == pytest.approx(scores.max(), abs=1e-6)
    got = np.array([c.pose for c in cands])
    assert_allclose([c.score for c in cands], search.score(points, got), atol=1e-12)
    assert all(a.score >= b.score - 1e-6 for a, b in zip(cands, cands[1:]))
    pairwise_distinct(cands, sep, ang)
    # complete: every pose above the cut is within the zone of a candidate scoring at least as much
    # (else greedy NMS would have taken it); the cut is keep_ratio x best, or the last candidate's
    # score when the list is full
    cut = keep * scores.max() if len(cands) < most else cands[-1].score
    above = np.flatnonzero(scores > cut + 1e-6)
    p, sp = poses[above][:, None, :], scores[above][:, None]
    near = np.hypot(got[None, :, 0] - p[..., 0], got[None, :, 1] - p[..., 1]) <= sep + 1e-9
    aligned = np.abs(wrap_angle(got[None, :, 2] - p[..., 2])) <= ang + 1e-9
    higher = np.array([c.score for c in cands])[None, :] >= sp - 1e-6
    covered = (near & aligned & higher).any(axis=1)
    assert covered.all(), (poses[above][~covered], scores[above][~covered])
    if not many:
        # and with few candidates the whole list is greedy NMS over all the poses (tie-free here)
        expected = greedy_nms(poses, scores, most, sep, ang, keep)
        assert len(cands) == len(expected)
        assert_allclose([c.score for c in cands], search.score(points, expected), atol=1e-6)
    # B&B did prune (at keep_ratio 0.5): it evaluated fewer nodes than the brute force has leaves
    if not many:
        assert search.last_stats["nodes"] < scores.size

def test_region_search_and_work_budget_against_brute_force():
    occupancy = tiny_map()
    rng = np.random.default_rng(11)
    pose = (1.3, 0.6, 2.0)
    points = scan_points(occupancy, pose, beams=150, rng=rng, noise=0.02)
    search = searcher(occupancy, levels=4)
    cands = search.search(points, max_candidates=3, min_separation=0.3)
    nh = search.last_stats["headings"]
    poses, scores = brute_force(search, occupancy, points, nh)
    # a window around a pose that is not the best: the best of the window, its scores
    centre = (0.2, 0.75, -1.0)
    region = search.search(points, region=(*centre, 0.4, 0.5), max_candidates=1)
    inside = (np.abs(poses[:, 0] - centre[0]) <= 0.4 + 1e-9) & (np.abs(poses[:, 1] - centre[1]) <= 0.4 + 1e-9) \
        & (np.abs(wrap_angle(poses[:, 2] - centre[2])) <= 0.5 + 1e-9)
    assert region[0].score == pytest.approx(scores[inside].max(), abs=1e-6)
    assert region[0].score < cands[0].score
    # a budget of one lookup: the best is still exact, the rest is flagged as cut short
    starved = GlobalSearch(occupancy.occupied, occupancy.free, occupancy.info, levels=4, max_lookups=1)
    few = starved.search(points, max_candidates=3, min_separation=0.3)
    assert few[0].score == pytest.approx(scores.max(), abs=1e-6)
    assert not starved.last_stats["complete"]
    assert all(c.score >= starved.last_stats["threshold"] - 1e-6 for c in few)
    assert [c.pose for c in few] == [c.pose for c in cands[:len(few)]]

def test_two_identical_rooms_give_two_candidates_of_equal_score():
    occupancy = twin_rooms()
    rng = np.random.default_rng(3)
    pose = (1.21, 1.04, 0.6)
    points = scan_points(occupancy, pose, beams=540, rng=rng)
    search = searcher(occupancy)
    cands = search.search(points, max_candidates=5)
    assert len(cands) >= 2
    a, b = sorted(cands[:2], key=lambda c: c.x)
    res = occupancy.info.resolution
    assert math.hypot(a.x - pose[0], a.y - pose[1]) <= 2 * res
    assert math.hypot(b.x - (pose[0] + 3.5), b.y - pose[1]) <= 2 * res
    assert heading_error(a.yaw, pose[2]) < 0.05 and heading_error(b.yaw, pose[2]) < 0.05
    assert abs(a.score - b.score) < 0.03
    assert all(c.score < min(a.score, b.score) - 0.03 for c in cands[2:])   # then a clear gap
    pairwise_distinct(cands, 1.0, math.radians(45))
    # a region search near B re-scores B alone, with the same score definition
    again = search.search(points, region=(b.x, b.y, b.yaw, 0.3, 0.2))
    assert again[0].pose == pytest.approx(b.pose) and again[0].score == pytest.approx(b.score)
    assert all(abs(c.x - b.x) <= 0.3 + 1e-9 and heading_error(c.yaw, b.yaw) <= 0.2 + 1e-9 for c in again)

def test_a_symmetric_rectangle_gives_the_pose_and_its_half_turn():
    res = 0.05
    cells = np.full((50, 80), ".")                   # 4 x 2.5 m rectangle, empty
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = "#"
    occupancy = grid_of(cells, res)
    pose = (1.13, 0.86, 0.4)
    points = scan_points(occupancy, pose, beams=360, rng=np.random.default_rng(0), noise=0.005)
    cands = searcher(occupancy).search(points, max_candidates=4, min_angle_separation=math.radians(30))
    cx, cy = 2.0, 1.25
    twin = (2 * cx - pose[0], 2 * cy - pose[1], pose[2] + math.pi)
    found = []
    for target in (pose, twin):
        d = [math.hypot(c.x - target[0], c.y - target[1]) + heading_error(c.yaw, target[2]) for c in cands[:2]]
        found.append(int(np.argmin(d)))
        assert min(d) < 0.15
    assert sorted(found) == [0, 1]
    assert abs(cands[0].score - cands[1].score) < 0.02
    pairwise_distinct(cands, 1.0, math.radians(30))

def test_poses_in_walls_or_unknown_space_are_never_returned():
    occupancy = twin_rooms(unknown_in_b=True)
    rng = np.random.default_rng(4)
    truth = twin_rooms()
    pose_b = (1.21 + 3.5, 1.04, 0.6)              # the robot is really in room B (unknown inside)
    points = scan_points(truth, pose_b, beams=540, rng=rng)
    search = searcher(occupancy)
    cands = search.search(points, max_candidates=8, keep_ratio=0.2)
    assert cands
    info = occupancy.info
    for c in cands:
        col, row = info.world_to_cell(c.x, c.y)
        assert occupancy.free[row, col], c
    # the look-alike in room A wins; scoring the true pose shows B would have fitted as well
    best = cands[0]
    assert math.hypot(best.x - 1.21, best.y - 1.04) <= 0.1
    assert search.score(points, [pose_b])[0] == pytest.approx(best.score, abs=0.05)
    # no walls at all: no pose explains anything, nothing comes back (without enumerating)
    empty = GlobalSearch(np.zeros_like(occupancy.free), occupancy.free | occupancy.occupied, info)
    assert empty.search(points) == [] and empty.last_stats["nodes"] < 1000
    # nowhere free at all: nothing
    nothing = GlobalSearch(occupancy.occupied, np.zeros_like(occupancy.free), info)
    assert nothing.search(points) == []

def test_score_is_mean_likelihood_and_zero_off_the_map():
    occupancy = twin_rooms()
    search = searcher(occupancy, sigma=0.1, max_dist=0.5)
    info = occupancy.info
    wall = info.cell_to_world(20, 5)           # an occupied cell centre (in the outer wall band)
    assert occupancy.occupied[5, 20] and occupancy.occupied[5, 21]
    pts = np.array([[0.0, 0.0], [0.05, 0.0], [100.0, 0.0]])
    s = search.score(pts, [(wall[0], wall[1], 0.0), (-50.0, -50.0, 1.0)])
    # one point in a wall cell (L = 1), one a cell further (in the wall too: 1), one off the map: 0
    assert s[0] == pytest.approx(2.0 / 3.0)
    assert s[1] == 0.0
    # L = exp(-d^2 / 2 sigma^2): a free cell 0.15 m from the nearest wall centre
    room = (1.5, 0.5 + 0.025 + 0.15)           # wall cells end at y = 0.5; first free centre 0.525
    col, row = info.world_to_cell(*room)
    d = room[1] - info.cell_to_world(col, row - 4)[1]
    assert occupancy.occupied[row - 4, col] and not occupancy.occupied[row - 3, col]
    assert search.score([[0.0, 0.0]], [(room[0], room[1], 0.0)])[0] == pytest.approx(
        math.exp(-d * d / (2 * 0.01)), rel=1e-6)
    # beyond max_dist: 0
    far = searcher(occupancy, sigma=0.1, max_dist=0.1)
    assert far.score([[0.0, 0.0]], [(room[0], room[1], 0.0)])[0] == 0.0

def test_empty_or_bad_points_raise():
    search = searcher(twin_rooms())
    with pytest.raises(ValueError, match="no points"):
        search.search(np.zeros((0, 2)))
    with pytest.raises(ValueError, match="no points"):
        search.score(np.zeros((0, 2)), [(1.0, 1.0, 0.0)])
    with pytest.raises(ValueError, match="finite"):
        search.search(np.array([[1.0, np.nan]]))
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        search.search(np.zeros((5, 3)))
