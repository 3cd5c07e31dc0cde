"""Graph SLAM in the manner of open_karto's Mapper (Konolige et al. 2010), without ROS.

Per scan (:meth:`KartoSlam.process`, one scan in the base frame with the odometry pose at its
stamp):
1. *Gating.* A scan becomes a graph node only if the robot has moved ``minimum_travel_distance``
   or turned ``minimum_travel_heading`` (odometry) since the last node (the first scan always).
2. *Sequential matching* (``use_scan_matching``). The prediction (last node's pose moved by the
   odometry since) is matched (:class:`.matcher.CorrelativeMatcher`, window
   ``correlation_search_space_*``, ± ``coarse_search_angle_offset``) against the running submap:
   the hits of the last ``scan_buffer_size`` nodes, the oldest dropped while farther than
   ``scan_buffer_maximum_scan_distance`` from the prediction (open_karto's running scans).
   The match (pose, response-surface covariance) is fused with the prediction (odometry
   covariance ``odom_*_noise``) by their information matrices, so along a corridor, where the
   match's covariance is long, the odometry keeps the position and the scan the rest. A match
   whose squared Mahalanobis distance from the prediction (under both covariances) exceeds
   ``sequential_match_gate`` is not fused: the node keeps the prediction (a 57° view turning in
   place can fit a wall 10° off with a response of 0.9). The node
   gets that pose and a sequential edge from the previous node with the fused covariance.
3. *Loop closure* (``do_loop_closing``). Old nodes within ``loop_search_maximum_distance`` of
   the new one, except the run of recent nodes leading to it that stays within that distance
   (the robot's own trail), are split into chains of consecutive nodes; each chain of at least
   ``loop_match_minimum_chain_size`` nodes is a submap. The current submap (the hits of the nodes
   of the last ``loop_query_distance`` m of travel, in the new node's frame: a 57° scan alone
   holds too little to tell places apart; upstream matches the scan alone) is matched against it over
   ``loop_search_space_dimension`` (coarse, no odometry penalty); a coarse match is accepted if
   its response is >= ``loop_match_minimum_response_coarse`` and its positional variances are
   <= ``loop_match_maximum_variance_coarse`` (a look-alike corridor or a repeated door leaves the
   response flat or multi-peaked over the window: a large variance, refused), then refined with
   the sequential window and accepted if the response is >= ``loop_match_minimum_response_fine``.
   An accepted match adds a loop edge from the chain's node nearest to it and the graph is
   optimised (:class:`.graph.PoseGraph`: sparse least squares, gating and Huber loss).
4. *Map* (:meth:`KartoSlam.occupancy_map`): every node's scan ray-traced at its optimised pose
   (:class:`..maps.ParticleMaps` with one map); a cell is known after ``min_pass_through`` visits
   and occupied when hits / visits > ``occupancy_threshold`` (open_karto's OccupancyGrid rule).
map→odom is the last node's pose composed with the inverse of its odometry pose.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from diffbot_base.geometry import compose, inverse, relative, transform_points, wrap_angle

from ...mapio import OccupancyMap
from ..maps import ParticleMaps
from ..scan import PreparedScan, Scan, prepare_scan
from .config import KartoConfig
from .graph import PoseGraph
from .matcher import CorrelativeMatcher, Match

log = logging.getLogger(__name__)

MIN_STD_XY = 0.01      # m, floor of an odometry step's position std
MIN_STD_YAW = 0.005    # rad
YAW_PER_M = 0.01       # rad of heading std per m travelled
RESPONSE_POWER = 1     # a match's covariance is divided by its response to this power (see process)


@dataclass
class _Node:
    stamp: float
    odom: np.ndarray            # odometry pose at the scan
    scan: PreparedScan          # base frame
    points: np.ndarray          # (K, 2) hit points, base frame


def _rotate_cov(cov: np.ndarray, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return R @ cov @ R.T


class KartoSlam:
    """The mapper; ``process`` one scan at a time (see the module docstring)."""

    def __init__(self, config: KartoConfig = KartoConfig()) -> None:
        self.config = cfg = config
        self.graph = PoseGraph()
        self.nodes: List[_Node] = []
        self.max_range: Optional[float] = None
        self.scans_seen = 0
        self.loop_closures = 0
        self.last_odom: Optional[np.ndarray] = None
        self.last_match: Optional[Match] = None
        self.last_innovation = 0.0      # squared Mahalanobis distance of the last match from the prediction
        pen = dict(distance_variance_penalty=cfg.distance_variance_penalty,
                   angle_variance_penalty=cfg.angle_variance_penalty,
                   minimum_distance_penalty=cfg.minimum_distance_penalty,
                   minimum_angle_penalty=cfg.minimum_angle_penalty, fine_angle=cfg.fine_search_angle_offset)
        self.sequential = CorrelativeMatcher(cfg.correlation_search_space_dimension,
                                             cfg.correlation_search_space_resolution,
                                             cfg.correlation_search_space_smear_deviation,
                                             cfg.coarse_search_angle_offset, cfg.coarse_angle_resolution, **pen)
        self.loop = CorrelativeMatcher(cfg.loop_search_space_dimension, cfg.loop_search_space_resolution,
                                       cfg.loop_search_space_smear_deviation, cfg.coarse_search_angle_offset,
                                       cfg.coarse_angle_resolution, use_penalty=False, **pen)

    @property
    def updates(self) -> int:
        """Graph nodes so far (the counterpart of gmapping's filter updates)."""
        return len(self.nodes)

    # helpers ---------------------------------------------------------------------------
    def odom_covariance(self, step) -> np.ndarray:
        """Covariance (x, y, yaw) of an odometry step (in the frame it starts from)."""
        cfg = self.config
        d = float(np.hypot(step[0], step[1]))
        sxy = cfg.odom_translation_noise * d + MIN_STD_XY
        syaw = cfg.odom_rotation_noise * abs(float(step[2])) + YAW_PER_M * d + MIN_STD_YAW
        return np.diag([sxy * sxy, sxy * sxy, syaw * syaw])

    def _world_points(self, indices) -> np.ndarray:
        parts = [transform_points(self.nodes[k].points, self.graph.poses[k]) for k in indices
                 if len(self.nodes[k].points)]
        return np.concatenate(parts) if parts else np.zeros((0, 2))

    # processing ------------------------------------------------------------------------
    def process(self, scan: Scan, odom_pose, range_min: float = 0.0, range_max: float = np.inf) -> bool:
        """Feed one scan (base frame) with the base's odometry pose; True if it became a node."""
        odom = np.asarray(odom_pose, dtype=float).reshape(3)
        if not np.all(np.isfinite(odom)):
            raise ValueError(f"odometry pose is not finite: {odom.tolist()}")
        cfg = self.config
        self.scans_seen += 1
        if self.max_range is None:
            if not np.isfinite(range_max):
                range_max = cfg.range_threshold + 0.01
            self.max_range = float(range_max) - 0.01
        if self.nodes:
            last = self.nodes[-1]
            step = relative(last.odom, odom)
            if (np.hypot(step[0], step[1]) < cfg.minimum_travel_distance
                    and abs(step[2]) < cfg.minimum_travel_heading):
                return False
        prepared = prepare_scan(scan, range_min, self.max_range, min(cfg.range_threshold, self.max_range))
        points = prepared.hit_points
        if not self.nodes:
            self.nodes.append(_Node(scan.stamp, odom, prepared, points))
            self.graph.add_node(odom)
            return True
        prev = len(self.nodes) - 1
        prev_pose = self.graph.poses[prev]
        step = relative(self.nodes[prev].odom, odom)
        predicted = compose(prev_pose, step)
        cov_o = _rotate_cov(self.odom_covariance(step), prev_pose[2])     # map frame
        pose, cov = predicted, cov_o
        self.last_match = None
        if cfg.use_scan_matching and len(points):
            reference, rays = self._running_points(predicted)
            match = self.sequential.match_window(points, reference, rays, predicted)
            self.last_match = match
            if match is not None and match.response > 0:
                # the surface's covariance says how sharp the best fit is, not whether it is
                # right: a fit of few of the points (a turn into an unseen part of the room) is
                # trusted the less. Kinect lobby tour (bench/slam_worlds.py lobby, seed 1): RMSE
                # 1.12 m as the surface says, 0.72 m / response, 0.46 m / response²; the lidar
                # room loop of test_karto_mapper 0.092, 0.084, 0.1005 m (2026-12-25-karto-worlds.md)
                cov_m = match.covariance / max(match.response, 0.05) ** RESPONSE_POWER
                innovation = match.pose - predicted
                innovation[2] = wrap_angle(innovation[2])
                d2 = float(innovation @ np.linalg.solve(cov_o + cov_m, innovation))
                self.last_innovation = d2     # a match farther than the gate is not fused
                if d2 <= cfg.sequential_match_gate:
                    pose, cov = self._fuse(predicted, cov_o, match.pose, cov_m)
        index = self.graph.add_node(pose)
        self.nodes.append(_Node(scan.stamp, odom, prepared, points))
        self.graph.add_edge(prev, index, relative(prev_pose, pose), _rotate_cov(cov, -prev_pose[2]))
        if cfg.do_loop_closing and len(points):
            self._close_loops(index)
        return True

    def _running_points(self, around) -> np.ndarray:
        cfg = self.config
        # open_karto's running scans: the last scan_buffer_size nodes, dropping the oldest while
        # it lies farther than scan_buffer_maximum_scan_distance from the newest (a turn in place
        # adds nodes, not distance)
        n = len(self.nodes)
        first = max(0, n - cfg.scan_buffer_size)
        poses = self.graph.poses
        while first < n - 1 and np.hypot(*(poses[first, :2] - around[:2])) > cfg.scan_buffer_maximum_scan_distance:
            first += 1
        keep = range(first, n)
        origins, ends = [], []
        for k in keep:       # every 4th beam is enough to tell observed cells from unobserved
            scan, pose = self.nodes[k].scan, self.graph.poses[k]
            ends.append(transform_points(scan.points[::4], pose))
            origins.append(np.broadcast_to(transform_points(np.array([[scan.laser_x, scan.laser_y]]), pose),
                                           ends[-1].shape))
        rays = (np.concatenate(origins), np.concatenate(ends)) if ends else (np.zeros((0, 2)),) * 2
        return self._world_points(keep), rays

    @staticmethod
    def _fuse(x_p, cov_p, x_m, cov_m) -> Tuple[np.ndarray, np.ndarray]:
        """Information-weighted combination of the prediction and the match (map frame)."""
        info_p, info_m = np.linalg.inv(cov_p), np.linalg.inv(cov_m)
        cov = np.linalg.inv(info_p + info_m)
        delta = np.asarray(x_m, float) - x_p
        delta[2] = wrap_angle(delta[2])
        pose = x_p + cov @ info_m @ delta
        pose[2] = wrap_angle(pose[2])
        return pose, 0.5 * (cov + cov.T)

    # loop closure -----------------------------------------------------------------------
    def loop_chains(self, index: int) -> List[List[int]]:
        """Chains of old nodes near node ``index`` that are candidates for a loop closure."""
        cfg = self.config
        poses = self.graph.poses
        near = np.hypot(*(poses[:index, :2] - poses[index, :2]).T) <= cfg.loop_search_maximum_distance
        k = index - 1
        while k >= 0 and near[k]:          # the robot's own trail into this place
            near[k] = False
            k -= 1
        chains, current = [], []
        for k in np.flatnonzero(near):
            if current and k != current[-1] + 1:
                chains.append(current)
                current = []
            current.append(int(k))
        if current:
            chains.append(current)
        return [c for c in chains if len(c) >= cfg.loop_match_minimum_chain_size]

    def local_points(self, index: int) -> np.ndarray:
        """The current submap in node ``index``'s frame: the hits of the nodes of the last
        ``loop_query_distance`` m of travel (thinned to one point per loop-search cell)."""
        cfg = self.config
        poses = self.graph.poses
        members, travelled, k = [index], 0.0, index
        while k > 0 and travelled < cfg.loop_query_distance:
            travelled += float(np.hypot(*(poses[k, :2] - poses[k - 1, :2])))
            k -= 1
            members.append(k)
        world = self._world_points(members)
        if len(world) == 0:
            return world
        cell = cfg.loop_search_space_resolution
        _, first = np.unique(np.floor(world / cell).astype(np.int64), axis=0, return_index=True)
        return transform_points(world[np.sort(first)], inverse(poses[index]))

    def try_loop(self, index: int, chain: List[int]) -> Optional[Tuple[Match, str]]:
        """Match the current submap (:meth:`local_points`) against a chain; (match, verdict),
        verdict 'ok' if accepted."""
        cfg = self.config
        points = self.local_points(index)
        if len(points) == 0:
            return None
        reference = self._world_points(chain)
        pose = self.graph.poses[index]
        coarse = self.loop.match(points, reference, pose)
        if coarse is None:
            return None
        # the branch-and-bound leaf's response reads whole cells like karto's grid; the refined
        # one interpolates (lower by up to the smear at half a cell)
        if max(coarse.response, coarse.coarse_response) < cfg.loop_match_minimum_response_coarse:
            return coarse, "coarse response"
        if max(coarse.covariance[0, 0], coarse.covariance[1, 1]) > cfg.loop_match_maximum_variance_coarse:
            return coarse, "coarse variance"
        fine = self.sequential.match(points, reference, coarse.pose)
        if fine is None or fine.response < cfg.loop_match_minimum_response_fine:
            return (fine or coarse), "fine response"
        return fine, "ok"

    def _close_loops(self, index: int) -> None:
        closed = False
        for chain in self.loop_chains(index):
            result = self.try_loop(index, chain)
            if result is None or result[1] != "ok":
                continue
            match = result[0]
            anchor = min(chain, key=lambda k: np.hypot(*(self.graph.poses[k, :2] - match.pose[:2])))
            a_pose = self.graph.poses[anchor]
            self.graph.add_edge(anchor, index, relative(a_pose, match.pose),
                                _rotate_cov(match.covariance, -a_pose[2]), loop=True)
            closed = True
            log.debug("loop closed: node %d to %d (response %.2f)", index, anchor, match.response)
        if closed:
            summary = self.graph.optimize(gate=self.config.loop_edge_gate)
            self.loop_closures += 1
            log.debug("graph optimised: %s", summary)

    # read-out ---------------------------------------------------------------------------
    def map_to_odom(self) -> np.ndarray:
        """map→odom (x, y, yaw) from the last node (identity before the first)."""
        if not self.nodes:
            return np.zeros(3)
        return compose(self.graph.poses[-1], inverse(self.nodes[-1].odom))

    @property
    def pose(self) -> np.ndarray:
        """The last node's pose in the map frame."""
        return self.graph.poses[-1].copy() if self.nodes else np.zeros(3)

    def trajectory(self) -> Tuple[np.ndarray, np.ndarray]:
        """(stamps (K,), optimised poses (K, 3)) of the graph nodes."""
        return np.array([n.stamp for n in self.nodes]), self.graph.poses.copy()

    def occupancy_map(self, resolution: Optional[float] = None) -> OccupancyMap:
        """The map rendered from the optimised poses (see the module docstring)."""
        cfg = self.config
        res = cfg.map_resolution if resolution is None else float(resolution)
        maps = ParticleMaps(1, res, 0.0, 0.0)
        for node, pose in zip(self.nodes, self.graph.poses):
            maps.register(pose[None, :], node.scan)
        hits = maps.hits[0].astype(np.float32)
        visits = maps.visits[0]
        data = np.where(hits > cfg.occupancy_threshold * visits, 100, 0).astype(np.int8)
        data[visits < cfg.min_pass_through] = -1
        return OccupancyMap(data, maps.info)
