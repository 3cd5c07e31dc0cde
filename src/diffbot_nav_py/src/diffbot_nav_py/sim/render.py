"""Simulated range sensors by vectorised ray casting in a World: Kinect depth camera, 2-D lidar.

No ROS. Rays are cast in 3-D: the floor (z = 0), the map's walls (full ``wall_height`` prisms
over the occupied cells, found with :func:`diffbot_nav_py.grid.raycast` along each ray's
horizontal bearing; grid.raycast_from, one pass per sensor origin), and each obstacle analytically (vertical cylinder with its top cap, or an
oriented box by the slab test). A ray that meets nothing (it passes over the walls; there is no
ceiling) within ``max_range`` has no return.

Depth camera model (the thesis's Kinect, §3.2, as freenect publishes): pinhole, ``width`` x
``height`` pixels over ``hfov`` x ``vfov`` (57° x 43.5°), fx = (width/2)/tan(hfov/2),
fy = (height/2)/tan(vfov/2), centre ((width-1)/2, (height-1)/2), no distortion. A pixel's value
is its depth z along the optical axis [m]; Gaussian noise with the standard deviation of
Nguyen et al. (2012), ``sigma(z) = noise_a + noise_b·(z - 0.4)²`` (1.2 mm at 0.4 m, 3 cm at 4 m);
depth outside ``[min_range, max_range]``, no return, and random dropout pixels are invalid:
NaN in metres, 0 in the 16UC1 millimetre image.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from diffbot_base.params import check_ranges, param_error, ranged

from ..grid import raycast_from
from .world import World


def cast_rays(world: World, origins: np.ndarray, directions: np.ndarray,
              max_range: float) -> np.ndarray:
    """Distance [m] along unit ``directions`` (N, 3) from ``origins`` (N, 3) to the first
    surface; ``inf`` where nothing is met within ``max_range``."""
    o = np.asarray(origins, dtype=float).reshape(-1, 3)
    d = np.asarray(directions, dtype=float).reshape(-1, 3)
    single_origin = o.shape[0] == 1
    o = np.broadcast_to(o, d.shape) if single_origin else o
    n = d.shape[0]
    best = np.full(n, np.inf)
    # floor
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(d[:, 2] < 0, -o[:, 2] / d[:, 2], np.inf)
    best = np.minimum(best, np.where(t_floor >= 0, t_floor, np.inf))
    # walls: 2-D cast along the horizontal bearing, per origin, once per distinct bearing
    horizontal = np.hypot(d[:, 0], d[:, 1])
    sideways = horizontal > 1e-9
    if sideways.any():
        idx = np.flatnonzero(sideways)
        bearing = np.arctan2(d[idx, 1], d[idx, 0])
        reach = max_range * float(horizontal[idx].max()) + world.info.resolution
        dist = np.empty(idx.size)
        if single_origin:
            origins, which = o[:1, :2], np.zeros(idx.size, dtype=np.int64)
        else:
            origins, which = np.unique(np.round(o[idx, :2], 9), axis=0, return_inverse=True)
            which = which.ravel()
        for k, (ox, oy) in enumerate(origins):
            mine = np.flatnonzero(which == k) if len(origins) > 1 else np.arange(idx.size)
            unique, inverse = np.unique(np.round(bearing[mine], 12), return_inverse=True)
            dist[mine] = raycast_from(world.walls, world.info, ox, oy, unique, reach,
                                      edge_hits=True)[inverse.ravel()]
        t_wall = dist / horizontal[idx]
        z_wall = o[idx, 2] + t_wall * d[idx, 2]
        ok = (dist < reach) & (z_wall >= 0.0) & (z_wall <= world.wall_height)
        best[idx] = np.minimum(best[idx], np.where(ok, t_wall, np.inf))
    for obstacle in world.obstacles.values():
        best = np.minimum(best, _hit_obstacle(obstacle, o, d))
    best[best > max_range] = np.inf
    return best


def _hit_obstacle(ob, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    if ob.shape == "cylinder":
        ox, oy = o[:, 0] - ob.x, o[:, 1] - ob.y
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = 2.0 * (ox * d[:, 0] + oy * d[:, 1])
        c = ox * ox + oy * oy - ob.radius ** 2
        disc = b * b - 4.0 * a * c
        with np.errstate(divide="ignore", invalid="ignore"):
            t_side = (-b - np.sqrt(disc)) / (2.0 * a)
            z_side = o[:, 2] + t_side * d[:, 2]
            side = (disc >= 0) & (a > 1e-12) & (t_side >= 0) & (z_side >= 0) & (z_side <= ob.height)
            t_top = (ob.height - o[:, 2]) / d[:, 2]
            tx, ty = ox + t_top * d[:, 0], oy + t_top * d[:, 1]
            top = (d[:, 2] < 0) & (o[:, 2] > ob.height) & (tx * tx + ty * ty <= ob.radius ** 2)
        return np.minimum(np.where(side, t_side, np.inf), np.where(top, t_top, np.inf))
    # oriented box: slab test in the box frame
    cy, sy = math.cos(ob.yaw), math.sin(ob.yaw)
    rel_x, rel_y = o[:, 0] - ob.x, o[:, 1] - ob.y
    lo = np.column_stack([cy * rel_x + sy * rel_y, -sy * rel_x + cy * rel_y, o[:, 2]])
    ld = np.column_stack([cy * d[:, 0] + sy * d[:, 1], -sy * d[:, 0] + cy * d[:, 1], d[:, 2]])
    low = np.array([-0.5 * ob.size_x, -0.5 * ob.size_y, 0.0])
    high = np.array([0.5 * ob.size_x, 0.5 * ob.size_y, ob.height])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (low - lo) / ld
        t2 = (high - lo) / ld
    # a ray parallel to a slab is inside it for all t, or never
    parallel = ld == 0
    inside = (lo >= low) & (lo <= high)
    t_lo = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    t_hi = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    near, far = t_lo.max(axis=1), t_hi.min(axis=1)
    hit = (near <= far) & (far >= 0)
    return np.where(hit, np.maximum(near, 0.0), np.inf)


@dataclass(frozen=True)
class DepthCameraConfig:
    """The simulated Kinect (the thesis's, §3.2). Private parameters of ``kinect_sim``."""

    width: int = ranged(160, ge=2, le=4096)  # image columns [px] (Kinect 640; down-sampled by default)
    height: int = ranged(120, ge=2, le=4096)  # image rows [px] (Kinect 480)
    hfov: float = ranged(math.radians(57.0), gt=0, lt=math.pi)  # horizontal field of view [rad]
    vfov: float = ranged(math.radians(43.5), gt=0, lt=math.pi)  # vertical field of view [rad]
    min_range: float = ranged(0.45, ge=0)  # nearest valid depth [m] (0.8 m datasheet, ~0.45 m freenect)
    max_range: float = 5.0           # farthest valid depth [m] (useful to about 5 m), > min_range
    noise_a: float = ranged(0.0012, ge=0)  # depth noise sigma at 0.4 m [m]
    noise_b: float = ranged(0.0019, ge=0)  # quadratic growth of the sigma [1/m]
    dropout: float = ranged(0.0, ge=0, lt=1)  # probability of a random invalid pixel

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.max_range > self.min_range:
            raise param_error("max_range", "> 'min_range'", self.max_range)

    @property
    def intrinsics(self) -> Tuple[float, float, float, float]:
        """(fx, fy, cx, cy) [px]."""
        fx = 0.5 * self.width / math.tan(0.5 * self.hfov)
        fy = 0.5 * self.height / math.tan(0.5 * self.vfov)
        return fx, fy, 0.5 * (self.width - 1), 0.5 * (self.height - 1)


class DepthCamera:
    """Renders depth images [m] of a World from a camera pose (optical frame: z forward,
    x right, y down)."""

    def __init__(self, config: DepthCameraConfig = DepthCameraConfig(),
                 rng: Optional[np.random.Generator] = None) -> None:
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng(0)
        fx, fy, cx, cy = config.intrinsics
        u, v = np.meshgrid(np.arange(config.width), np.arange(config.height))
        rays = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones(u.shape)], axis=-1).reshape(-1, 3)
        self.ray_length = np.linalg.norm(rays, axis=1)       # depth = distance / ray_length
        self.rays_optical = rays / self.ray_length[:, None]

    def true_depth(self, world: World, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
        """Noise-free depth [m] (inf: no return) for the optical frame's pose in the world:
        rotation (3, 3) and translation (3,)."""
        cfg = self.config
        directions = self.rays_optical @ np.asarray(rotation, float).T
        reach = cfg.max_range * float(self.ray_length.max()) + 1e-6
        dist = cast_rays(world, np.asarray(translation, float)[None], directions, reach)
        return (dist / self.ray_length).reshape(cfg.height, cfg.width)

    def render(self, world: World, rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
        """Depth image [m] as the Kinect reports it: noisy, NaN where invalid."""
        cfg = self.config
        depth = self.true_depth(world, rotation, translation)
        finite = np.isfinite(depth)
        sigma = cfg.noise_a + cfg.noise_b * (np.where(finite, depth, 0.0) - 0.4) ** 2
        noisy = depth + sigma * self.rng.standard_normal(depth.shape)
        valid = finite & (noisy >= cfg.min_range) & (noisy <= cfg.max_range)
        if cfg.dropout > 0:
            valid &= self.rng.random(depth.shape) >= cfg.dropout
        return np.where(valid, noisy, np.nan)


def depth_to_16uc1(depth: np.ndarray) -> np.ndarray:
    """Depth [m] (NaN invalid) -> uint16 millimetres (0 invalid), as the Kinect's image_raw."""
    mm = np.where(np.isfinite(depth), np.rint(depth * 1000.0), 0.0)
    return np.clip(mm, 0, 65535).astype(np.uint16)


@dataclass(frozen=True)
class LidarConfig:
    """The optional 360° laser (the thesis's future-work sensor). Private params of kinect_sim
    with ``sensor: lidar``."""

    beams: int = ranged(360, ge=2)       # beams over the full turn
    range_min: float = ranged(0.12, ge=0)  # [m]
    range_max: float = 8.0               # [m], > range_min
    noise: float = ranged(0.01, ge=0)    # range sigma [m]

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.range_max > self.range_min:
            raise param_error("range_max", "> 'range_min'", self.range_max)

    @property
    def angles(self) -> np.ndarray:
        """Beam angles [rad] in the laser frame: -pi .. pi - increment."""
        return -math.pi + (2.0 * math.pi / self.beams) * np.arange(self.beams)


class Lidar:
    """A planar 360° laser: ranges [m], +inf where nothing is within range_max."""

    def __init__(self, config: LidarConfig = LidarConfig(),
                 rng: Optional[np.random.Generator] = None) -> None:
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng(0)

    def scan(self, world: World, x: float, y: float, z: float, yaw: float) -> np.ndarray:
        cfg = self.config
        a = cfg.angles + yaw
        directions = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
        dist = cast_rays(world, np.array([[x, y, z]]), directions, cfg.range_max)
        noisy = dist + cfg.noise * self.rng.standard_normal(dist.shape)
        out = np.where(np.isfinite(dist), noisy, np.inf)
        out[np.isfinite(out) & (out < cfg.range_min)] = -np.inf
        out[np.isfinite(out) & (out > cfg.range_max)] = np.inf
        return out.astype(np.float32)
