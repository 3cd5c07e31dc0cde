"""localization.global_search: stitching scans, the branch-and-bound global pose search, scoring."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from amcl_fixtures import room_map, simulate_scan
from diffbot_base.kinematics import wrap_angle  # noqa: E402
from diffbot_nav_py.grid import GridInfo  # noqa: E402
from diffbot_nav_py.localization.global_search import Candidate, GlobalSearch, stitch_scans  # noqa: E402
from diffbot_nav_py.mapio import OccupancyMap  # noqa: E402
from diffbot_nav_py.slam.pose import compose  # noqa: E402


def grid_of(cells: np.ndarray, resolution: float, origin=(0.0, 0.0)) -> OccupancyMap:
    """OccupancyMap from a char grid: '#' wall, '.' free, '?' unknown (row 0 = first string)."""
    data = np.zeros(cells.shape, dtype=np.int8)
    data[cells == "#"] = 100
    data[cells == "?"] = -1
    return OccupancyMap(data, GridInfo(resolution, cells.shape[1], cells.shape[0], *origin))


def scan_points(occupancy: OccupancyMap, pose, beams=360, max_range=4.0, rng=None, noise=0.01,
                outliers=0):
    """A 360 degree scan at ``pose`` (grid.raycast through amcl_fixtures.simulate_scan) as points
    in the robot frame, thinned to the map's cells; ranges beyond max_range dropped."""
    angles = np.linspace(-math.pi, math.pi, beams, endpoint=False)
    r = simulate_scan(occupancy, pose, angles, max_range, rng, sigma=noise)
    if outliers:
        idx = rng.choice(beams, outliers, replace=False)
        r[idx] = rng.uniform(0.3, 1.0, outliers)          # people / clutter in front of the walls
    return stitch_scans([((0.0, 0.0, 0.0), angles, r)], (0.0, 0.0, 0.0), voxel=occupancy.info.resolution)


def searcher(occupancy: OccupancyMap, **kw) -> GlobalSearch:
    return GlobalSearch(occupancy.occupied, occupancy.free, occupancy.info, **kw)


def heading_error(a, b):
    return abs(float(wrap_angle(a - b)))


def pairwise_distinct(cands, sep, ang):
    for i in range(len(cands)):
        for j in range(i):
            close = math.hypot(cands[i].x - cands[j].x, cands[i].y - cands[j].y) <= sep
            aligned = heading_error(cands[i].yaw, cands[j].yaw) <= ang
            assert not (close and aligned), (cands[i], cands[j])


# --- recovering a pose -------------------------------------------------------------------------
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


# --- exactness against brute force -----------------------------------------------------------
def tiny_map() -> OccupancyMap:
    rows = [
        "##########################",
        "#........................#",
        "#...##...................#",
        "#...##..........#........#",
        "#...............#........#",
        "#...............#####....#",
        "#........................#",
        "#..........#.............#",
        "#..........#.........##..#",
        "#...#......#.........##..#",
        "#...#....................#",
        "#...#######..............#",
        "#........................#",
        "#........................#",
        "##########################",
    ]
    return grid_of(np.array([list(r) for r in rows[::-1]]), 0.1, origin=(-0.5, -0.3))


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


@pytest.mark.parametrize("seed,random_points", [(0, True), (1, True), (2, False)])
def test_every_node_bound_covers_the_leaves_below_it(seed, random_points):
    # the invariant the exactness rests on, checked node by node at every level (internal API)
    occupancy = tiny_map()
    rng = np.random.default_rng(seed)
    if random_points:
        # random "walls": 6 segments anywhere within 2.1 m, a point every 3 cm, plus strays
        ends = rng.uniform(-2.1, 2.1, (6, 2, 2))
        t = np.linspace(0, 1, 40)[:, None]
        points = np.concatenate([e[0] + t * (e[1] - e[0]) for e in ends] + [rng.uniform(-2.1, 2.1, (20, 2))])
    else:
        pose = (rng.uniform(0.5, 1.8), rng.uniform(0.4, 0.9), rng.uniform(-math.pi, math.pi))
        points = scan_points(occupancy, pose, beams=200, rng=rng, noise=0.02, outliers=5)
    search = searcher(occupancy, levels=5)
    prep = search._prepare(points, None)
    H, W = occupancy.info.shape
    nh = prep.nh
    # level 0 is the exact score of the pose (cell centre, heading h * step)
    h, r, c = rng.integers(0, nh, 300), rng.integers(0, H, 300), rng.integers(0, W, 300)
    x, y = occupancy.info.cell_to_world(c, r)
    assert_allclose(prep.evaluate(0, h, r, c), search.score(points, np.stack([x, y, h * prep.step], -1)),
                    atol=1e-6)
    assert prep.G[-1] >= 4 and any(w is not None for w in prep.weights)   # groups and merging in use
    for k in range(1, len(prep.G)):
        B, G = 1 << k, prep.G[k]
        a, rr, cc = (v.ravel() for v in np.meshgrid(np.arange(prep.ngroups[k]), np.arange(0, H, B),
                                                     np.arange(0, W, B), indexing="ij"))
        bound = prep.evaluate(k, a, rr, cc)
        dh, dr, dc = (v.ravel() for v in np.meshgrid(np.arange(G), np.arange(B), np.arange(B), indexing="ij"))
        lh, lr, lc = a[:, None] * G + dh, rr[:, None] + dr, cc[:, None] + dc
        ok = (lh < nh) & (lr < H) & (lc < W)
        leaves = np.full(ok.shape, -np.inf)
        leaves[ok] = prep.evaluate(0, lh[ok], lr[ok], lc[ok])
        assert (bound >= leaves.max(axis=1) - 1e-6).all(), k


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


def test_merged_ranges_cover_their_members():
    from diffbot_nav_py.localization.global_search import _merge_ranges
    rng = np.random.default_rng(5)
    lo_r, lo_c = rng.integers(-30, 30, (7, 200)), rng.integers(-30, 30, (7, 200))
    hi_r, hi_c = lo_r + rng.integers(0, 4, lo_r.shape), lo_c + rng.integers(0, 4, lo_c.shape)
    for b in (2, 4):
        mlr, mhr, mlc, mhc, w = _merge_ranges(lo_r, hi_r, lo_c, hi_c, b)
        assert_allclose(w.sum(axis=1), 200)
        assert w.shape[1] < 200
        for g in range(7):
            real = w[g] > 0
            keys = {(a // b, c // b): i for i, (a, c) in enumerate(zip(mlr[g], mlc[g])) if real[i]}
            assert len(keys) == real.sum()                         # one entry per block
            for p in range(200):
                i = keys[(lo_r[g, p] // b, lo_c[g, p] // b)]
                assert mlr[g, i] <= lo_r[g, p] and mhr[g, i] >= hi_r[g, p]
                assert mlc[g, i] <= lo_c[g, p] and mhc[g, i] >= hi_c[g, p]
            members = [(lo_r[g, p] // b, lo_c[g, p] // b) for p in range(200)]
            assert all(w[g, i] == members.count(key) for key, i in keys.items())


# --- ambiguity --------------------------------------------------------------------------------
def twin_rooms(unknown_in_b=False) -> OccupancyMap:
    """Two identical 3 x 2.5 m rooms (each with an L-shaped block, no symmetry of its own) side by
    side, separated by a 0.5 m wall; room B's inside unknown on request."""
    res = 0.05
    w, h = int(7.5 / res), int(3.5 / res)
    info = GridInfo(res, w, h, 0.0, 0.0)
    x, y = info.cell_to_world(*np.meshgrid(np.arange(w), np.arange(h)))
    data = np.full((h, w), 100, dtype=np.int8)
    for x0 in (0.5, 4.0):
        inside = (x > x0) & (x < x0 + 3.0) & (y > 0.5) & (y < 3.0)
        data[inside] = -1 if (unknown_in_b and x0 == 4.0) else 0
        block = ((x > x0 + 0.5) & (x < x0 + 1.3) & (y > 1.8) & (y < 2.1)) | \
                ((x > x0 + 1.0) & (x < x0 + 1.3) & (y > 1.2) & (y < 2.1)) | \
                ((x - x0 - 2.4) ** 2 + (y - 0.9) ** 2 < 0.12 ** 2)
        data[block] = 100
    return OccupancyMap(data, info)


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


def test_a_featureless_corridor_is_uncertain_along_not_across():
    cells = np.full((32, 240), ".")                  # 12 x 1.6 m, nothing in it
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = "#"
    occupancy = grid_of(cells, 0.05)
    points = scan_points(occupancy, (6.01, 0.81, 0.2), beams=360, rng=np.random.default_rng(1))
    search = searcher(occupancy)
    cands = search.search(points, max_candidates=6)
    # the 4 m of wall in view fit anywhere along it (but for points off the map near its ends):
    # nearly equal scores 1 m apart, all heading 0.2 or (the corridor is symmetric) 0.2 - pi
    assert len(cands) == 6
    assert max(c.score for c in cands) - min(c.score for c in cands) < 0.05
    assert all(abs(c.y - 0.81) < 0.1 and heading_error(2 * c.yaw, 0.4) < 0.06 for c in cands)
    pairwise_distinct(cands, 1.0, math.radians(45))
    sx, sy, syaw = np.sqrt(np.diag(cands[0].covariance))
    assert sx > 0.15 and sy < 0.07 and syaw < 0.05


# --- scoring -------------------------------------------------------------------------------------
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


# --- stitching -------------------------------------------------------------------------------------
def test_stitch_drops_nan_inf_and_far_readings():
    headings = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    ranges = np.array([1.0, np.nan, np.inf, -np.inf, 3.5, 2.0])
    pts = stitch_scans([((0.0, 0.0, 0.0), headings, ranges)], (0.0, 0.0, 0.0), voxel=None)
    expected = np.array([[math.cos(h) * r, math.sin(h) * r] for h, r in ((0.0, 1.0), (2.0, 3.5), (2.5, 2.0))])
    assert_allclose(pts, expected)
    pts = stitch_scans([((0.0, 0.0, 0.0), headings, ranges)], (0.0, 0.0, 0.0), voxel=None, max_range=3.0)
    assert_allclose(pts, expected[[0, 2]])
    assert stitch_scans([((0, 0, 0), headings, np.full(6, np.nan))], (0, 0, 0)).shape == (0, 2)
    assert stitch_scans([], (0, 0, 0)).shape == (0, 2)
    with pytest.raises(ValueError):
        stitch_scans([((0, 0, 0), headings, ranges[:3])], (0, 0, 0))


def test_stitch_composes_frames():
    world_point = np.array([2.0, 1.0])
    odom_a, odom_b = (0.3, -0.2, 0.4), (1.1, 0.5, 2.0)
    reference = (0.7, 0.1, -1.0)
    scans = []
    for odom in (odom_a, odom_b):
        # the point as this base pose sees it: heading and range in the base frame
        c, s = math.cos(odom[2]), math.sin(odom[2])
        dx, dy = world_point - odom[:2]
        local = (c * dx + s * dy, -s * dx + c * dy)
        scans.append((odom, np.array([math.atan2(local[1], local[0])]), np.array([math.hypot(*local)])))
    pts = stitch_scans(scans, reference, voxel=None)
    assert pts.shape == (2, 2)
    assert_allclose(pts[0], pts[1], atol=1e-12)
    # and it is the world point in the reference frame: reference o p == world point
    assert_allclose(compose(reference, (pts[0][0], pts[0][1], 0.0))[:2], world_point, atol=1e-12)


def test_stitch_voxel_thinning():
    rng = np.random.default_rng(0)
    headings = rng.uniform(-math.pi, math.pi, 4000)
    ranges = rng.uniform(0.5, 2.0, 4000)
    scans = [((0.0, 0.0, 0.0), headings, ranges)]
    raw = stitch_scans(scans, (0.0, 0.0, 0.0), voxel=None)
    thin = stitch_scans(scans, (0.0, 0.0, 0.0), voxel=0.1)
    keys = np.floor(thin / 0.1).astype(int)
    assert len(np.unique(keys, axis=0)) == len(thin)                        # one per voxel
    assert len(thin) == len(np.unique(np.floor(raw / 0.1).astype(int), axis=0))   # every voxel kept
    assert len(thin) < len(raw) / 2
    assert_allclose(stitch_scans(scans, (0.0, 0.0, 0.0), voxel=0.1), thin)  # deterministic
    # each kept point is the mean of the raw points of its voxel
    k0 = keys[0]
    members = raw[(np.floor(raw / 0.1).astype(int) == k0).all(axis=1)]
    assert_allclose(thin[0], members.mean(axis=0))


def test_candidate_api():
    c = Candidate(1.0, 2.0, 0.5, 0.9, np.eye(3))
    assert c.pose == (1.0, 2.0, 0.5)
    with pytest.raises(Exception):
        c.x = 3.0
