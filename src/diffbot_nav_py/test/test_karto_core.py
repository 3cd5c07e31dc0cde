"""Graph SLAM building blocks: correlative matcher, pose-graph optimiser, loop detector."""
import math

import numpy as np
import pytest

from diffbot_base.geometry import compose, relative, transform_points, wrap_angle
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.slam.karto import CorrelativeMatcher, KartoConfig, KartoSlam, PoseGraph
from diffbot_nav_py.slam.scan import Scan, laser_geometry, prepare_scan
from diffbot_nav_py.slam.synthetic import World, room_world, simulate_scans

KINECT = laser_geometry((0.08, -0.02, 0.43), (0, 0, 0, 1), -math.radians(28.5), math.radians(57) / 159, 160)
LIDAR = laser_geometry((0.0, 0.0, 0.3), (0, 0, 0, 1), -math.pi, 2 * math.pi / 360, 360)


def scan_points(world, pose, geometry, max_range=4.0, rng=None):
    ranges = simulate_scans(world, np.array([pose]), geometry.angles, max_range, (geometry.x, geometry.y),
                            0.005, rng or np.random.default_rng(0))[0]
    prep = prepare_scan(Scan.from_geometry(geometry, ranges), 0.1, max_range - 0.01, max_range - 0.01)
    return prep


def rays_of(prep, pose):
    ends = transform_points(prep.points, pose)
    origin = transform_points(np.array([[prep.laser_x, prep.laser_y]]), pose)
    return np.broadcast_to(origin, ends.shape), ends


def corridor_world(length=30.0, width=2.0, res=0.05):
    info = GridInfo(res, int(length / res), int((width + 1.0) / res), -1.0, -width / 2 - 0.5)
    x, y = info.cell_to_world(np.arange(info.width), np.arange(info.height))
    X, Y = np.meshgrid(x, y)
    occ = (np.abs(np.abs(Y) - width / 2) < 0.08) & (X > -0.5)
    occ |= np.abs(X + 0.5) < 0.08            # the far end (behind the start)
    return World(occ, info)


# matcher ---------------------------------------------------------------------------------
@pytest.mark.parametrize("geometry", [KINECT, LIDAR], ids=["kinect", "lidar"])
@pytest.mark.parametrize("offset", [(0.08, -0.05, 0.04), (-0.1, 0.07, -0.06), (0.0, 0.0, 0.0)])
def test_window_match_recovers_offset(geometry, offset):
    world = room_world()
    ref_pose = np.array([4.0, 4.0, 0.3])
    ref = scan_points(world, ref_pose, geometry)
    true = compose(ref_pose, [0.15, 0.05, 0.05])
    query = scan_points(world, true, geometry, rng=np.random.default_rng(1))
    prior = true + np.array(offset)
    m = CorrelativeMatcher(0.3, 0.02, 0.03, math.radians(20), math.radians(2))
    match = m.match_window(query.hit_points, transform_points(ref.hit_points, ref_pose), rays_of(ref, ref_pose),
                           prior)
    assert match is not None and match.response > 0.8
    assert np.hypot(*(match.pose[:2] - true[:2])) < 0.03
    assert abs(wrap_angle(match.pose[2] - true[2])) < 0.015


def test_branch_and_bound_match_recovers_a_large_offset():
    world = room_world()
    true = np.array([7.5, 4.0, 0.2])
    ref = scan_points(world, true, LIDAR, max_range=6.0)
    query = scan_points(world, true, LIDAR, max_range=6.0, rng=np.random.default_rng(3))
    m = CorrelativeMatcher(4.0, 0.05, 0.03, math.radians(20), math.radians(2), use_penalty=False)
    match = m.match(query.hit_points, transform_points(ref.hit_points, true), true + [1.2, -0.9, 0.15])
    assert np.hypot(*(match.pose[:2] - true[:2])) < 0.05
    assert abs(wrap_angle(match.pose[2] - true[2])) < 0.02
    assert match.response > 0.5     # interpolated at 5 cm cells with a 3 cm smear


def test_covariance_is_long_along_a_corridor():
    world = corridor_world()
    pose = np.array([10.0, 0.0, 0.0])
    ref = scan_points(world, pose, LIDAR)
    query = scan_points(world, pose, LIDAR, rng=np.random.default_rng(2))
    m = CorrelativeMatcher(0.3, 0.02, 0.03, math.radians(20), math.radians(2))
    match = m.match_window(query.hit_points, transform_points(ref.hit_points, pose), rays_of(ref, pose), pose)
    assert match.covariance[0, 0] > 10 * match.covariance[1, 1]
    # in the room both directions are pinned
    room = room_world()
    pose = np.array([4.0, 4.0, 0.3])
    ref = scan_points(room, pose, LIDAR)
    match = m.match_window(scan_points(room, pose, LIDAR, rng=np.random.default_rng(2)).hit_points,
                           transform_points(ref.hit_points, pose), rays_of(ref, pose), pose)
    assert match.covariance[0, 0] < 4 * 0.02 ** 2
    assert match.covariance[1, 1] < 4 * 0.02 ** 2


def test_nothing_to_match_gives_none():
    m = CorrelativeMatcher(0.3, 0.02, 0.03, math.radians(20), math.radians(2))
    assert m.match_window(np.zeros((0, 2)), np.zeros((5, 2)), (np.zeros((0, 2)), np.zeros((0, 2))), np.zeros(3)) is None
    assert m.match(np.array([[1.0, 0.0]]), np.zeros((0, 2)), np.zeros(3)) is None


# optimiser -------------------------------------------------------------------------------
def square_loop(drift=0.01):
    truth = []
    for side, (base, d) in enumerate(zip([[0, 0], [4, 0], [4, 4], [0, 4]], [[1, 0], [0, 1], [-1, 0], [0, -1]])):
        for k in range(8):
            truth.append([base[0] + d[0] * 0.5 * k, base[1] + d[1] * 0.5 * k, side * math.pi / 2])
    truth = np.array(truth)
    graph = PoseGraph()
    cov = np.diag([0.01 ** 2, 0.01 ** 2, 0.01 ** 2])
    pose = truth[0].copy()
    graph.add_node(pose)
    for a, b in zip(truth[:-1], truth[1:]):
        z = relative(a, b) + [0.0, 0.0, drift]
        pose = compose(pose, z)
        graph.add_node(pose)
        graph.add_edge(len(graph) - 2, len(graph) - 1, z, cov)
    return truth, graph, cov


def test_square_loop_with_drift_closes():
    truth, graph, cov = square_loop()
    before = np.abs(graph.poses[:, :2] - truth[:, :2]).max()
    graph.add_edge(len(graph) - 1, 0, relative(truth[-1], truth[0]), cov, loop=True)
    graph.optimize()
    after = np.abs(graph.poses[:, :2] - truth[:, :2]).max()
    assert before > 0.5
    assert after < 0.1 * before
    assert np.allclose(graph.poses[0], truth[0])          # the first node anchors the map


def test_a_wrong_loop_edge_is_dropped():
    truth, graph, cov = square_loop()
    good = graph.add_edge(len(graph) - 1, 0, relative(truth[-1], truth[0]), cov, loop=True)
    wrong = graph.add_edge(20, 4, relative(truth[20], truth[4]) + [1.0, 0.5, 0.3], cov, loop=True)
    plain = PoseGraph()
    plain.poses = graph.poses.copy()
    plain.edges = [e for e in graph.edges]
    graph.optimize()
    assert good.active and not wrong.active
    err = np.abs(graph.poses[:, :2] - truth[:, :2]).max()
    assert err < 0.05
    # without the gate the wrong edge bends the square
    for e in plain.edges:
        e.active = True
    plain.optimize(huber=None, gate=1e9)
    assert np.abs(plain.poses[:, :2] - truth[:, :2]).max() > 5 * err


def test_bad_edges_are_refused():
    graph = PoseGraph()
    graph.add_node([0, 0, 0])
    with pytest.raises(ValueError):
        graph.add_edge(0, 1, [1, 0, 0], np.eye(3))
    graph.add_node([1, 0, 0])
    with pytest.raises(ValueError):
        graph.add_edge(0, 1, [1, 0, 0], np.full((3, 3), np.nan))


# loop detector ---------------------------------------------------------------------------
def build_chain(world, poses, geometry, config):
    slam = KartoSlam(config)
    rng = np.random.default_rng(5)
    for k, pose in enumerate(poses):
        ranges = simulate_scans(world, np.array([pose]), geometry.angles, 4.0, (geometry.x, geometry.y), 0.005, rng)[0]
        assert slam.process(Scan.from_geometry(geometry, ranges, float(k)), pose, 0.1, 4.0)
    return slam


def test_loop_detector_refuses_a_look_alike_corridor():
    world = corridor_world()
    cfg = KartoConfig(use_scan_matching=False, do_loop_closing=False, minimum_travel_distance=0.2,
                      loop_query_distance=2.0)
    poses = [[x, 0.0, 0.0] for x in np.arange(0.0, 16.0, 0.25)]
    # the robot comes back down the corridor, its estimate 1.5 m off along it
    back = [[x, 0.0, math.pi] for x in np.arange(14.0, 9.9, -0.25)]
    slam = build_chain(world, poses + back, LIDAR, cfg)
    index = len(slam.nodes) - 1
    slam.graph.poses[len(poses):, 0] += 1.5
    chains = slam.loop_chains(index)
    assert chains, "the old pass must be a candidate"
    verdicts = [slam.try_loop(index, chain)[1] for chain in chains]
    assert "ok" not in verdicts
    assert "coarse variance" in verdicts


def test_loop_detector_accepts_a_true_loop_and_corrects_it():
    world = room_world()
    cfg = KartoConfig(use_scan_matching=False, do_loop_closing=False, loop_query_distance=2.0)
    # through the door and back: the far part of the trail is beyond loop_search_maximum_distance
    first = [[x, 4.0, 0.0] for x in np.arange(1.5, 10.51, 0.25)]
    back = [[x, 4.0, math.pi] for x in np.arange(10.5, 1.99, -0.25)]
    slam = build_chain(world, first + back, LIDAR, cfg)
    index = len(slam.nodes) - 1
    true = np.array(back[-1])
    # the way back drifted: the estimate is the truth moved rigidly by 0.3, -0.2 m, 0.08 rad
    slam.graph.poses[len(first):] = compose(np.array([0.3, -0.2, 0.08]), slam.graph.poses[len(first):])
    chains = slam.loop_chains(index)
    assert chains
    match, verdict = slam.try_loop(index, chains[0])
    assert verdict == "ok"
    assert np.hypot(*(match.pose[:2] - true[:2])) < 0.05
    assert abs(wrap_angle(match.pose[2] - true[2])) < 0.02


def test_chain_excludes_the_own_trail_and_short_chains():
    world = room_world()
    cfg = KartoConfig(use_scan_matching=False, do_loop_closing=False, loop_match_minimum_chain_size=10)
    slam = build_chain(world, [[x, 4.0, 0.0] for x in np.arange(1.5, 5.0, 0.25)], LIDAR, cfg)
    assert slam.loop_chains(len(slam.nodes) - 1) == []


def test_covariance_floor_keeps_a_diagonal_ridge_invertible():
    """Best cells on a diagonal line (a wall at 45°) give a rank-one moment matrix; the floor
    lifts its short axis to (resolution / 2)² and keeps the long one."""
    from diffbot_nav_py.slam.karto.matcher import _floored
    a = 0.01
    cov = _floored(np.array([[a, a, 0.0], [a, a, 0.0], [0.0, 0.0, 0.0]]), 0.02, 0.04)
    w = np.linalg.eigvalsh(cov[:2, :2])
    assert np.isclose(w[0], 0.01 ** 2) and np.isclose(w[1], 2 * a)
    assert np.isclose(cov[2, 2], 0.02 ** 2)
    np.linalg.inv(cov)                         # the fusion inverts it


# mapper: running buffer and the match gate ------------------------------------------------
def test_running_buffer_keeps_a_turn_in_place_and_drops_by_distance():
    cfg = KartoConfig(use_scan_matching=False, do_loop_closing=False, scan_buffer_size=70,
                      scan_buffer_maximum_scan_distance=5.1)
    scan = Scan(LIDAR.angles, np.full(360, 2.0))
    slam = KartoSlam(cfg)
    for k in range(40):                                   # a full turn and more: 40 nodes at 10°
        assert slam.process(scan, [0.0, 0.0, wrap_angle(k * math.radians(10.5))], 0.1, 6.0)
    points, _ = slam._running_points(slam.graph.poses[-1])
    assert len(points) == 40 * 360                         # every node of the turn is still there
    for k in range(1, 31):                                 # then 7.5 m straight on
        assert slam.process(scan, compose(slam.nodes[-1].odom, [0.25, 0.0, 0.0]), 0.1, 6.0)
    points, _ = slam._running_points(slam.graph.poses[-1])
    # the oldest kept node lies within 5.1 m of the newest (at 2.5 m): the turn's nodes are dropped
    assert len(points) == 21 * 360


def test_a_match_far_from_the_prediction_is_not_fused():
    world = room_world()
    start = np.array([4.0, 4.0, 0.3])
    true = compose(start, [0.2, 0.0, math.radians(12)])   # a slip: the wheels report no turn
    odom = compose(start, [0.2, 0.0, 0.0])
    rng = np.random.default_rng(7)
    ranges = simulate_scans(world, np.array([start, true]), LIDAR.angles, 6.0, (LIDAR.x, LIDAR.y), 0.005, rng)
    poses = {}
    for gate in (KartoConfig().sequential_match_gate, 1e9):
        slam = KartoSlam(KartoConfig(do_loop_closing=False, sequential_match_gate=gate))
        slam.process(Scan.from_geometry(LIDAR, ranges[0], 0.0), start, 0.1, 6.0)
        slam.process(Scan.from_geometry(LIDAR, ranges[1], 0.1), odom, 0.1, 6.0)
        assert slam.last_match is not None and abs(wrap_angle(slam.last_match.pose[2] - true[2])) < 0.02
        poses[gate] = slam.pose
        assert slam.last_innovation > KartoConfig().sequential_match_gate
    gated, fused = poses[KartoConfig().sequential_match_gate], poses[1e9]
    assert np.allclose(gated, odom)                        # the prediction is kept
    assert abs(wrap_angle(fused[2] - true[2])) < abs(wrap_angle(fused[2] - odom[2]))
