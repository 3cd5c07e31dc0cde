"""Laser models of amcl (amcl_laser.cpp): beam, likelihood_field and likelihood_field_prob.

Every model returns the *log* of the factor by which it multiplies each particle's weight, for
all N particles at once (the filter adds it to its log weights):

- ``likelihood_field``: log(1 + Σ_k pz_k³), pz = z_hit·exp(−d²/2σ²) + z_rand/range_max, with d
  the distance from the beam end point to the nearest occupied cell (capped at
  laser_likelihood_max_dist; off the map counts as the cap). Max-range and NaN readings skipped
  — unless ``laser_free_space_weight`` > 0 (our extension): then each max-range reading adds
  weight·pz³ with pz = z_hit + z_rand/range_max if the particle's ray is free for the whole range
  the sensor saw free (sample points every FREE_SPACE_STEP from range_min on, none within half a
  step of an occupied cell, so no wall is stepped over), else z_rand/range_max. A 57° depth
  camera looking down a hall reads mostly max range: without this term those beams say nothing,
  and global localisation in the lobby settled on look-alike places metres away.
- ``likelihood_field_prob``: Σ_k log pz_k (a true product of the beam likelihoods), with
  optional beam skipping: once the filter has converged, beams whose end point lies within
  beam_skip_distance of an obstacle for at most beam_skip_threshold of the particles are left
  out — unless at least beam_skip_error_threshold of the beams would be, in which case all are
  used (the filter has probably converged to a wrong pose).
- ``beam``: log(1 + Σ_k pz_k³) with the four-part mixture z_hit, z_short, z_max, z_rand over
  the expected range ray-cast in the map (unknown cells and the map edge block, as upstream).

Because pz depends on the end point's cell only, the likelihood-field models precompute pz³ (or
log pz) for every map cell once per (map, range_max); a beam then costs one table look-up. The
end points come from rotating the scan's end points (base frame, relative to the laser's position)
by each particle's heading, so trigonometry is per particle, not per beam. The (N, B) work runs
in float32.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from ..grid import GridInfo, distance_field, raycast
from ..mapio import OccupancyMap

MAX_SANE_RANGE = 1.0e6  # [m] finite stand-in for an infinite range_max


@dataclass
class LaserData:
    """One scan ready for the sensor models (amcl's AMCLLaserData after preprocessing).

    ranges: (R,) [m]; readings at or below the minimum range are already replaced by range_max
        (amcl has no notion of a minimum range); NaN marks an erroneous reading.
    bearings: (R,) beam directions in the base frame [rad].
    range_max: [m] the maximum range in use (the scan's, or laser_max_range if smaller).
    laser_pose: (x, y, yaw) of the laser in the base frame [m, m, rad]. Only x and y are used:
        the laser's yaw is already in the base-frame bearings (upstream likewise sets its laser
        pose's yaw to 0, "laser mounting angle gets computed later").
    range_min: [m] the minimum range in use.
    saw_free: (R,) bool, True where the reading itself was at or beyond range_max (+Inf: nothing
        within range), not a reading below range_min replaced by it (laser_free_space_weight).
    """

    ranges: np.ndarray
    bearings: np.ndarray
    range_max: float
    laser_pose: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    range_min: float = 0.0
    saw_free: Optional[np.ndarray] = None


def prepare_scan(ranges: Sequence[float], bearings: Sequence[float], range_min: float,
                 range_max: float, laser_min_range: float = -1.0, laser_max_range: float = -1.0,
                 laser_pose: Tuple[float, float, float] = (0.0, 0.0, 0.0)) -> LaserData:
    """Apply amcl's range thresholds to a scan (amcl_node laserReceived).

    ``laser_max_range`` > 0 lowers the scan's range_max, ``laser_min_range`` > 0 raises its
    range_min; readings <= range_min become range_max. +Inf (REP-117: no return) stays above
    range_max, so every model treats it as a max-range reading; NaN is kept (skipped later).
    """
    r = np.asarray(ranges, dtype=float).copy()
    b = np.asarray(bearings, dtype=float)
    if r.shape != b.shape:
        raise ValueError(f"{r.size} ranges but {b.size} bearings")
    rmax = float(range_max)
    if laser_max_range > 0.0:
        rmax = min(rmax, float(laser_max_range))
    if not rmax > 0.0:
        raise ValueError(f"scan range_max {range_max!r} is not > 0")
    rmax = min(rmax, MAX_SANE_RANGE)  # an infinite range_max would make z_rand/range_max 0
    rmin = float(range_min)
    if laser_min_range > 0.0:
        rmin = max(rmin, float(laser_min_range))
    with np.errstate(invalid="ignore"):
        saw_free = r >= rmax
        r[r <= rmin] = rmax
    return LaserData(r, b, rmax, tuple(float(v) for v in laser_pose), max(rmin, 0.0), saw_free)


def beam_bearings(angle_min: float, angle_increment: float, count: int,
                  laser_rotation: Optional[np.ndarray] = None) -> np.ndarray:
    """Base-frame bearings [rad] of ``count`` beams at angle_min + i·angle_increment.

    ``laser_rotation`` is the 3x3 rotation of the laser frame in the base frame (identity if
    None); each beam direction is rotated and projected onto the base's xy plane, so an
    upside-down or yawed laser is handled exactly.
    """
    angles = angle_min + angle_increment * np.arange(count, dtype=float)
    if laser_rotation is None:
        return angles
    rot = np.asarray(laser_rotation, dtype=float)
    dirs = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)])
    base = rot @ dirs
    return np.arctan2(base[1], base[0])


def subsample_indices(count: int, max_beams: int, prob_stride: bool = False) -> np.ndarray:
    """Indices of the beams used: every step-th from the first, step at least 1.

    As upstream's models: beam and likelihood_field step = (count - 1) // (max_beams - 1);
    likelihood_field_prob (``prob_stride``) step = ceil(count / max_beams).
    """
    if prob_stride:
        step = max(1, -(-count // max(1, max_beams)))
    else:
        step = max(1, (count - 1) // max(1, max_beams - 1))
    return np.arange(0, count, step)


@dataclass(frozen=True)
class LaserModelParams:
    """The laser_* parameters the models use (see AmclConfig)."""

    model: str = "likelihood_field"
    max_beams: int = 30
    z_hit: float = 0.95
    z_short: float = 0.1
    z_max: float = 0.05
    z_rand: float = 0.05
    sigma_hit: float = 0.2
    lambda_short: float = 0.1
    max_dist: float = 2.0
    do_beamskip: bool = False
    beam_skip_distance: float = 0.5
    beam_skip_threshold: float = 0.3
    beam_skip_error_threshold: float = 0.9
    log_scale: float = 1.0   # factor on the log-likelihood (a "squash" exponent; 1 = upstream)
    free_space_weight: float = 0.0   # likelihood_field: weight of the max-range beams (0 = upstream)

    @classmethod
    def from_config(cls, cfg) -> "LaserModelParams":
        return cls(cfg.laser_model_type, cfg.laser_max_beams, cfg.laser_z_hit, cfg.laser_z_short,
                   cfg.laser_z_max, cfg.laser_z_rand, cfg.laser_sigma_hit, cfg.laser_lambda_short,
                   cfg.laser_likelihood_max_dist, cfg.do_beamskip, cfg.beam_skip_distance,
                   cfg.beam_skip_threshold, cfg.beam_skip_error_threshold,
                   cfg.laser_likelihood_exponent, cfg.laser_free_space_weight)


@dataclass
class MapModel:
    """What the filter needs from a map: free cells, blocking cells, the distance field.

    As upstream amcl: a cell is free iff its value is exactly 0, occupied iff exactly 100,
    anything else is unknown; ray casting (beam model) stops at occupied or unknown cells.
    """

    info: GridInfo
    free: np.ndarray            # bool (H, W)
    occupied: np.ndarray        # bool (H, W)
    distance: np.ndarray        # float (H, W) [m], capped at max_dist
    max_dist: float
    free_cells: np.ndarray = field(init=False)  # flat indices of the free cells
    _tables: Dict[tuple, np.ndarray] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        self.free_cells = np.flatnonzero(self.free.ravel())

    @classmethod
    def from_map(cls, occupancy_map: OccupancyMap, max_dist: float = 2.0) -> "MapModel":
        data = np.asarray(occupancy_map.data)
        occupied = data == 100
        info = occupancy_map.info
        return cls(info, data == 0, occupied, distance_field(occupied, info.resolution, max_dist),
                   float(max_dist))

    @property
    def blocking(self) -> np.ndarray:
        """Cells that stop a ray in the beam model (occupied or unknown)."""
        return ~self.free

    def contains(self, x, y) -> np.ndarray:
        """True where world point(s) lie on the map."""
        col, row = self.info.world_to_cell(x, y)
        return self.info.in_bounds(col, row)

    def is_free(self, x, y) -> np.ndarray:
        """True where world point(s) lie in a free cell."""
        col, row = self.info.world_to_cell(x, y)
        inside = self.info.in_bounds(col, row)
        out = np.zeros(np.shape(col), dtype=bool)
        out[inside] = self.free[row[inside], col[inside]]
        return out

    def padded_table(self, kind: str, params: LaserModelParams, range_max: float) -> np.ndarray:
        """Per-cell table, padded by one off-map cell on each side (shape (H+2, W+2)).

        kind 'cube': pz³ (likelihood_field); 'log': log pz (likelihood_field_prob);
        'near': distance < beam_skip_distance (as float 0/1; off-map 0).
        """
        key = (kind, params.z_hit, params.z_rand, params.sigma_hit, params.beam_skip_distance,
               float(range_max))
        table = self._tables.get(key)
        if table is not None:
            return table
        h, w = self.info.shape
        d = np.full((h + 2, w + 2), self.max_dist)
        d[1:-1, 1:-1] = self.distance
        if kind == "near":
            table = (d < params.beam_skip_distance).astype(np.float32)
            table[0, :] = table[-1, :] = table[:, 0] = table[:, -1] = 0.0
        elif kind == "wall_near":      # free-space samples: a wall within half a step
            table = d <= 0.5 * FREE_SPACE_STEP
            table[0, :] = table[-1, :] = table[:, 0] = table[:, -1] = False
        else:
            pz = params.z_hit * np.exp(-(d * d) / (2.0 * params.sigma_hit ** 2)) + params.z_rand / range_max
            with np.errstate(divide="ignore"):
                table = pz ** 3 if kind == "cube" else np.log(pz)
            table = table.astype(np.float32)
        if len(self._tables) > 8:
            self._tables.clear()
        self._tables[key] = table
        return table


def _used_beams(scan: LaserData, params: LaserModelParams, skip_max: bool):
    idx = subsample_indices(scan.ranges.size, params.max_beams,
                            params.model == "likelihood_field_prob")
    r = scan.ranges[idx]
    b = scan.bearings[idx]
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(r) & (r < scan.range_max) if skip_max else ~np.isnan(r)
    return r[ok], b[ok], ok.size


def _laser_poses(particles: np.ndarray, laser_pose) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Laser positions of all particles, with the *base* heading: the bearings are base-frame
    already (the laser's yaw is in them), so the yaw of ``laser_pose`` is not added again —
    upstream sets its laser pose's yaw to 0 for the same reason."""
    lx, ly = laser_pose[0], laser_pose[1]
    c, s = np.cos(particles[:, 2]), np.sin(particles[:, 2])
    return (particles[:, 0] + c * lx - s * ly, particles[:, 1] + s * lx + c * ly,
            particles[:, 2])


class _Workspace:
    """Reused (B, N) buffers: fresh large arrays cost a page fault per 4 KiB on first write."""

    def __init__(self) -> None:
        self._buffers: Dict[Tuple[str, tuple, str], np.ndarray] = {}

    def get(self, name: str, shape: tuple, dtype) -> np.ndarray:
        key = (name, shape, np.dtype(dtype).str)
        buf = self._buffers.get(key)
        if buf is None:
            if len(self._buffers) > 16:
                self._buffers.clear()
            buf = self._buffers[key] = np.empty(shape, dtype=dtype)
        return buf


_WORKSPACE = _Workspace()


def endpoint_cells(particles: np.ndarray, scan_r: np.ndarray, scan_b: np.ndarray, laser_pose,
                   info: GridInfo, out: Optional[np.ndarray] = None) -> np.ndarray:
    """Flat indices, shape (B, N), into the padded (H+2, W+2) table of every beam end point.

    The layout is beams x particles so that every numpy loop runs along the N particles. In
    cell units, beam k of particle i ends at column cx_i + ex_k·c_i − ey_k·s_i and row
    cy_i + ey_k·c_i + ex_k·s_i (c, s: cosine and sine of the particle's heading; ex, ey: the
    end point relative to the laser in base-frame axes — the bearings are base-frame): both
    for all beams are one float32 (2B, 4) @ (4, N) product.
    Cell coordinates are offset by +1 for the padding, so truncation to int is the floor for
    every cell that matters; anything left of or below the map (negative, read as a huge
    unsigned number) and anything right of or above it is clamped onto the off-map border by
    one np.minimum. Scratch buffers are reused between calls (the result too, unless ``out``).
    """
    h, w = info.shape
    n, b = particles.shape[0], scan_r.size
    lx, ly = laser_pose[0], laser_pose[1]   # its yaw is in the base-frame bearings already
    inv = 1.0 / info.resolution
    ws = _WORKSPACE
    basis = ws.get("basis", (4, n), np.float32)    # rows: c, s, cx, cy per particle
    c, s = basis[0], basis[1]
    # the heading in its own buffer: numpy's SIMD sin/cos are ~10x slower when input and
    # output are rows of one array (its overlap check then takes the slow path)
    yaw32 = ws.get("yaw", (n,), np.float32)
    np.copyto(yaw32, particles[:, 2], casting="same_kind")
    np.cos(yaw32, out=c)
    np.sin(yaw32, out=s)
    cx = (particles[:, 0] - info.origin_x) * inv + 1.0
    cy = (particles[:, 1] - info.origin_y) * inv + 1.0
    if lx != 0.0 or ly != 0.0:                    # the laser's position: base pose ⊕ offset
        cx += c * np.float32(lx * inv) - s * np.float32(ly * inv)
        cy += s * np.float32(lx * inv) + c * np.float32(ly * inv)
    basis[2] = cx
    basis[3] = cy
    ex = scan_r * np.cos(scan_b) * inv
    ey = scan_r * np.sin(scan_b) * inv
    coeff = np.zeros((2 * b, 4), dtype=np.float32)
    coeff[:b, 0], coeff[:b, 1], coeff[:b, 2] = ex, -ey, 1.0    # column
    coeff[b:, 0], coeff[b:, 1], coeff[b:, 3] = ey, ex, 1.0     # row
    coords = ws.get("coords", (2 * b, n), np.float32)
    np.matmul(coeff, basis, out=coords)
    cells = ws.get("cells", (2 * b, n), np.int32)
    np.copyto(cells, coords, casting="unsafe")
    cu = cells.view(np.uint32)
    bound = np.empty((2 * b, 1), dtype=np.uint32)   # (an array bound is faster than a scalar)
    bound[:b], bound[b:] = w + 1, h + 1
    np.minimum(cu, bound, out=cu)
    result = (ws.get("result", (b, n), np.int32) if out is None else out).view(np.uint32)
    np.multiply(cu[b:], np.uint32(w + 2), out=result)
    np.add(result, cu[:b], out=result)
    return result


def _lookup(table: np.ndarray, cells: np.ndarray, name: str) -> np.ndarray:
    buf = _WORKSPACE.get(name, cells.shape, table.dtype)
    return np.take(table, cells, out=buf)


FREE_SPACE_STEP = 0.2    # [m] sample spacing along a max-range ray (laser_free_space_weight)


def free_space_sum(particles: np.ndarray, scan: LaserData, mmap: MapModel,
                   params: LaserModelParams) -> Optional[np.ndarray]:
    """weight·Σ pz³ over the max-range beams (see the module docstring), or None without any."""
    if scan.saw_free is None:
        return None
    idx = subsample_indices(scan.ranges.size, params.max_beams)
    at_max, b = scan.saw_free[idx], scan.bearings[idx]
    start = max(float(scan.range_min), FREE_SPACE_STEP)
    steps = np.arange(start, scan.range_max + 1e-9, FREE_SPACE_STEP)
    if not at_max.any() or steps.size == 0:
        return None
    bearings = b[at_max]
    cells = endpoint_cells(particles, np.tile(steps, bearings.size), np.repeat(bearings, steps.size),
                           scan.laser_pose, mmap.info, out=np.empty((bearings.size * steps.size,
                                                                      particles.shape[0]), np.int32))
    near = mmap.padded_table("wall_near", params, scan.range_max).ravel()
    blocked = np.take(near, cells).reshape(bearings.size, steps.size, -1).any(axis=1)
    low = params.z_rand / scan.range_max
    free, hit = low ** 3, (params.z_hit + low) ** 3
    return params.free_space_weight * np.where(blocked, free, hit).sum(axis=0)


def likelihood_field(particles: np.ndarray, scan: LaserData, mmap: MapModel,
                     params: LaserModelParams) -> np.ndarray:
    """log(1 + Σ pz³) per particle (upstream LikelihoodFieldModel; + the max-range beams with
    ``free_space_weight`` > 0)."""
    r, b, _ = _used_beams(scan, params, skip_max=True)
    extra = free_space_sum(particles, scan, mmap, params) if params.free_space_weight > 0 else None
    if r.size == 0:
        return np.zeros(particles.shape[0]) if extra is None else np.log1p(extra)
    table = mmap.padded_table("cube", params, scan.range_max).ravel()
    cells = endpoint_cells(particles, r, b, scan.laser_pose, mmap.info)
    # float32 sum of at most a few hundred terms in [0, 1]: ~1e-7 relative, far below the noise
    p = _lookup(table, cells, "values").sum(axis=0).astype(np.float64)
    if extra is not None:
        p += extra
    return np.log1p(p)


def likelihood_field_prob(particles: np.ndarray, scan: LaserData, mmap: MapModel,
                          params: LaserModelParams, converged: bool = False) -> np.ndarray:
    """Σ log pz per particle, with beam skipping when enabled and converged (LikelihoodFieldModelProb)."""
    r, b, _ = _used_beams(scan, params, skip_max=True)
    n = particles.shape[0]
    if r.size == 0:
        return np.zeros(n)
    table = mmap.padded_table("log", params, scan.range_max).ravel()
    cells = endpoint_cells(particles, r, b, scan.laser_pose, mmap.info)
    logpz = _lookup(table, cells, "values")
    if params.do_beamskip and converged:
        near = _lookup(mmap.padded_table("near", params, scan.range_max).ravel(), cells, "near")
        agree = near.sum(axis=1) / float(n)          # share of particles agreeing, per beam
        use = agree > params.beam_skip_threshold
        skipped = int(np.count_nonzero(~use))
        if skipped < params.beam_skip_error_threshold * use.size:
            logpz = logpz[use, :]
    return logpz.sum(axis=0, dtype=np.float64)


def beam_model(particles: np.ndarray, scan: LaserData, mmap: MapModel,
               params: LaserModelParams) -> np.ndarray:
    """log(1 + Σ pz³) per particle with the four-part beam mixture (upstream BeamModel)."""
    r, b, _ = _used_beams(scan, params, skip_max=False)
    n = particles.shape[0]
    if r.size == 0:
        return np.zeros(n)
    rmax = scan.range_max
    r = np.minimum(r, rmax)  # +Inf / beyond range: a max-range reading
    x, y, yaw = _laser_poses(particles, scan.laser_pose)
    expected = raycast(mmap.blocking, mmap.info, x[:, None], y[:, None], yaw[:, None] + b[None, :],
                       rmax, edge_hits=True)
    z = r[None, :] - expected
    pz = params.z_hit * np.exp(-(z * z) / (2.0 * params.sigma_hit ** 2))
    pz += np.where(z < 0, params.z_short * params.lambda_short * np.exp(-params.lambda_short * r), 0.0)
    at_max = r >= rmax
    pz += np.where(at_max, params.z_max, params.z_rand / rmax)[None, :]
    return np.log1p((pz * pz * pz).sum(axis=1))


def log_likelihood(particles: np.ndarray, scan: LaserData, mmap: MapModel,
                   params: LaserModelParams, converged: bool = False) -> np.ndarray:
    """Dispatch on ``params.model``; (N,) log weight factors, times ``params.log_scale``."""
    if params.model == "likelihood_field":
        out = likelihood_field(particles, scan, mmap, params)
    elif params.model == "likelihood_field_prob":
        out = likelihood_field_prob(particles, scan, mmap, params, converged)
    elif params.model == "beam":
        out = beam_model(particles, scan, mmap, params)
    else:
        raise ValueError(f"unknown laser_model_type {params.model!r}")
    if params.log_scale != 1.0:
        out *= params.log_scale
    return out
