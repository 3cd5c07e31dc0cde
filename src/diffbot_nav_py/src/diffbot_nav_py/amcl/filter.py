"""The KLD-sampling particle filter with augmented-MCL recovery (amcl's pf.c), in numpy.

State: ``particles`` (N, 3) float64 [x, y, yaw] in the map frame and ``log_weights`` (N,),
normalised (logsumexp = 0). Randomness comes from the injected ``numpy.random.Generator``.

- Sensor update: log weights += the model's log factors, renormalised with log-sum-exp. The
  average weight w_avg = Σ w_i·p_i (prior weights normalised: the mean likelihood; upstream
  divides it by N once more, ``upstream_w_avg``) feeds the long/short-term averages w_slow,
  w_fast (kept as logarithms so tiny products cannot underflow).
- Resampling (every resample_interval updates, decided by the caller): low-variance
  (systematic) resampling of max_particles candidates, taken in random order (upstream draws
  them independently: ``multinomial_resampling``); each candidate is
  replaced by a uniform free-space pose with probability max(0, 1 − w_fast/w_slow) (augmented
  MCL); the set is cut at the first n for which n > KLD bound(k(n)), k(n) being the number of
  histogram bins occupied by the first n candidates — upstream's sequential KLD stopping rule.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

import numpy as np

from diffbot_base.geometry import wrap_angle

from .cluster import Bins, Estimate, estimate
from .motion import sample_motion
from .sensor import LaserData, LaserModelParams, MapModel, log_likelihood

CONVERGED_DISTANCE = 0.5  # [m] pf dist_threshold: every particle within this of the mean, per axis


def kld_limit(k, kld_err: float, kld_z: float, min_particles: int, max_particles: int):
    """KLD sample-count bound for k occupied bins (scalar or array), clamped to [min, max].

    n = ceil((k−1)/(2·err) · (1 − 2/(9(k−1)) + sqrt(2/(9(k−1)))·z)³); k <= 1 gives max.
    ``kld_z`` is used directly as z, as upstream does.
    """
    k_arr = np.asarray(k, dtype=float)
    km1 = np.maximum(k_arr - 1.0, 1.0)
    b = 2.0 / (9.0 * km1)
    x = 1.0 - b + np.sqrt(b) * kld_z
    n = np.ceil(km1 / (2.0 * kld_err) * x * x * x)
    n = np.minimum(np.maximum(n, min_particles), max_particles)  # (np.clip is slower)
    n = np.where(k_arr <= 1.0, max_particles, n).astype(np.int64)
    return int(n) if n.ndim == 0 else n


def low_variance_indices(weights: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Systematic resampling: ``count`` indices drawn with one random offset u.

    Position j = (u + j)/count picks the first particle whose cumulative weight exceeds it, so
    particle i is drawn c_i − c_(i−1) times with c_i = clip(ceil(cum_i·count − u), 0, count):
    one np.repeat instead of a binary search per draw.
    """
    cum = np.cumsum(weights)
    cum *= count / cum[-1]
    u = rng.random()
    cum -= u
    np.ceil(cum, out=cum)
    np.minimum(cum, count, out=cum)
    np.maximum(cum, 0, out=cum)
    c = cum.astype(np.int64)
    c[-1] = count
    counts = np.empty_like(c)
    counts[0] = c[0]
    np.subtract(c[1:], c[:-1], out=counts[1:])
    return np.repeat(np.arange(weights.size), counts)


def multinomial_indices(weights: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` independent draws (upstream pf_update_resample's "naive discrete event
    sampler": r = drand48(), the i with c_i <= r < c_(i+1))."""
    cum = np.cumsum(weights)
    cum /= cum[-1]
    idx = np.searchsorted(cum, rng.random(count), side="right")
    return np.minimum(idx, weights.size - 1, out=idx)


class ParticleFilter:
    """Particles, log weights and the recovery averages; one map and one set of parameters."""

    def __init__(self, mmap: MapModel, laser: LaserModelParams, rng: np.random.Generator,
                 min_particles: int = 100, max_particles: int = 5000, kld_err: float = 0.01,
                 kld_z: float = 0.99, alpha_slow: float = 0.001, alpha_fast: float = 0.1,
                 odom_model: str = "diff", alphas: Sequence[float] = (0.2,) * 5,
                 selective_resampling: bool = False) -> None:
        self.map = mmap
        self.laser = laser
        self.rng = rng
        self.min_particles = int(min_particles)
        self.max_particles = int(max(max_particles, min_particles))
        self.kld_err, self.kld_z = float(kld_err), float(kld_z)
        self.alpha_slow, self.alpha_fast = float(alpha_slow), float(alpha_fast)
        self.odom_model = odom_model
        self.alphas = tuple(float(a) for a in alphas)
        self.selective_resampling = bool(selective_resampling)
        self.particles = np.zeros((0, 3))
        self.log_weights = np.zeros(0)
        self.log_w_slow: Optional[float] = None
        self.log_w_fast: Optional[float] = None
        self.converged = False
        self.n_effective = 0.0
        # w_avg as upstream (sum of w_i p_i over N: shrinks with N) or as Prob. Rob. (the mean
        # likelihood, independent of N)
        self.upstream_w_avg = False
        # resampling draws: systematic (low variance, the default) or, as upstream,
        # independent (multinomial) draws
        self.multinomial_resampling = False
        # the histogram bins of the particles as resample() left them, reused by estimate();
        # dropped by _set and motion_update (whoever edits particles in place must drop it too)
        self._bins: Optional[Tuple[np.ndarray, Bins]] = None

    @classmethod
    def from_config(cls, mmap: MapModel, cfg, rng: np.random.Generator) -> "ParticleFilter":
        return cls(mmap, LaserModelParams.from_config(cfg), rng, cfg.min_particles,
                   cfg.max_particles, cfg.kld_err, cfg.kld_z, cfg.recovery_alpha_slow,
                   cfg.recovery_alpha_fast, cfg.odom_model_type, cfg.alphas,
                   cfg.selective_resampling)

    # ------------------------------------------------------------------ state
    @property
    def count(self) -> int:
        return self.particles.shape[0]

    @property
    def weights(self) -> np.ndarray:
        """Normalised weights (sum 1)."""
        return np.exp(self.log_weights)

    def _set(self, particles: np.ndarray, wrapped: bool = False, init: bool = False) -> None:
        """Install a new equally weighted set. ``init`` (a (re)initialisation): not converged,
        as upstream's pf_init / pf_init_model (pf_init_converged) — however tight the cloud, the
        filter counts as converged only from its first resampling on (pf_update_converged)."""
        if not wrapped:
            particles[:, 2] = wrap_angle(particles[:, 2])
        self.particles = particles
        self._bins = None
        self.log_weights = np.full(particles.shape[0], -math.log(particles.shape[0]))
        self.log_w_slow = self.log_w_fast = None
        self.n_effective = float(particles.shape[0])
        if init:
            self.converged = False
        else:
            self.update_converged()

    def init_gaussian(self, mean: Sequence[float], cov: np.ndarray) -> None:
        """max_particles poses drawn from N(mean, cov) (cov 3x3, x/y/yaw; not necessarily diagonal)."""
        cov = np.asarray(cov, dtype=float).reshape(3, 3)
        cov = 0.5 * (cov + cov.T)
        vals, vecs = np.linalg.eigh(cov)
        std = np.sqrt(np.clip(vals, 0.0, None))
        z = self.rng.standard_normal((self.max_particles, 3))
        self._set(np.asarray(mean, dtype=float)[None, :] + (z * std) @ vecs.T, init=True)

    def uniform_poses(self, n: int) -> np.ndarray:
        """n poses uniform over the free cells (uniform inside each cell) with uniform yaw."""
        info = self.map.info
        out = np.empty((n, 3))
        if self.map.free_cells.size == 0:
            out[:, 0] = info.origin_x + self.rng.random(n) * info.size_x
            out[:, 1] = info.origin_y + self.rng.random(n) * info.size_y
        else:
            cells = self.map.free_cells[self.rng.integers(0, self.map.free_cells.size, n)]
            row, col = np.divmod(cells, info.width)
            out[:, 0] = info.origin_x + (col + self.rng.random(n)) * info.resolution
            out[:, 1] = info.origin_y + (row + self.rng.random(n)) * info.resolution
        out[:, 2] = self.rng.uniform(-math.pi, math.pi, n)
        return out

    def init_uniform(self) -> None:
        """Global localisation: max_particles poses uniform over free space."""
        self._set(self.uniform_poses(self.max_particles), init=True)

    # ------------------------------------------------------------------ updates
    def motion_update(self, delta: Sequence[float], old_odom_yaw: float, noise_scale: float = 1.0) -> None:
        """Move every particle by the odometric delta (dx, dy, dyaw) measured from old_odom_yaw.

        ``noise_scale`` multiplies the motion noise standard deviations (1 = the alphas as given).
        """
        self._bins = None
        sample_motion(self.particles, delta, old_odom_yaw, self.odom_model, self.alphas, self.rng,
                      noise_scale)

    def sensor_update(self, scan: LaserData) -> float:
        """Weight the particles by a scan; returns w_avg (the mean unnormalised weight)."""
        loglik = log_likelihood(self.particles, scan, self.map, self.laser, self.converged)
        logw = self.log_weights + loglik
        top = float(np.max(logw))
        total = top + math.log(float(np.sum(np.exp(logw - top)))) if math.isfinite(top) else -math.inf
        if not math.isfinite(total):
            # every particle impossible (upstream: total == 0): keep them, uniform weights
            self.log_weights = np.full(self.count, -math.log(self.count))
            self.n_effective = float(self.count)
            return 0.0
        self.log_weights = logw - total
        self.n_effective = float(1.0 / np.sum(np.exp(2.0 * self.log_weights)))
        log_avg = total - (math.log(self.count) if self.upstream_w_avg else 0.0)
        self.log_w_slow = self._track(self.log_w_slow, log_avg, self.alpha_slow)
        self.log_w_fast = self._track(self.log_w_fast, log_avg, self.alpha_fast)
        return math.exp(log_avg)

    @staticmethod
    def _track(log_w: Optional[float], log_avg: float, alpha: float) -> float:
        """w += alpha·(w_avg − w) in log space; the first value is w_avg (as upstream's w == 0)."""
        if log_w is None:
            return log_avg
        if alpha <= 0.0:
            return log_w
        if alpha >= 1.0:
            return log_avg
        return float(np.logaddexp(math.log1p(-alpha) + log_w, math.log(alpha) + log_avg))

    @property
    def recovery_probability(self) -> float:
        """max(0, 1 − w_fast/w_slow): chance that a resampled particle is a random pose."""
        if self.log_w_slow is None or self.log_w_fast is None:
            return 0.0
        return max(0.0, 1.0 - math.exp(self.log_w_fast - self.log_w_slow))

    def resample(self) -> bool:
        """KLD-limited low-variance resampling with recovery injection; False if skipped.

        With selective_resampling the set is kept (weights too) while N_eff > N/2.
        """
        if self.count == 0:
            return False
        if self.selective_resampling and self.n_effective > 0.5 * self.count:
            return False
        m = self.max_particles
        w_diff = self.recovery_probability
        if self.multinomial_resampling:     # independent draws: already in random order
            candidates = np.take(self.particles, multinomial_indices(self.weights, m, self.rng), axis=0)
        else:
            idx = low_variance_indices(self.weights, m, self.rng)
            candidates = np.take(self.particles, idx[self.rng.permutation(m)], axis=0)
        if w_diff > 0.0:
            inject = self.rng.random(m) < w_diff
            if inject.any():
                candidates[inject] = self.uniform_poses(int(inject.sum()))
        # sequential KLD stopping: k(n) = bins occupied by the first n candidates
        bins = Bins.of(candidates)
        bins_so_far = np.cumsum(bins.first_occurrences())
        # the bound for every k once, then looked up per prefix length
        limits = kld_limit(np.arange(int(bins_so_far[-1]) + 1), self.kld_err, self.kld_z,
                           self.min_particles, m)[bins_so_far]
        over = np.flatnonzero(np.arange(1, m + 1) > limits)
        n = int(over[0]) + 1 if over.size else m
        slow, fast = self.log_w_slow, self.log_w_fast
        # candidates are copies of wrapped particles or uniform poses in [-pi, pi): no wrap
        self._set(candidates[:n].copy() if n < m else candidates, wrapped=True)
        self._bins = (self.particles, bins.prefix(n))
        if w_diff <= 0.0:  # upstream resets the averages only after an injection
            self.log_w_slow, self.log_w_fast = slow, fast
        return True

    def update_converged(self) -> bool:
        """Converged when every particle lies within 0.5 m of the mean in x and in y.

        Computed after every resampling (upstream: at the end of pf_update_resample); it only
        matters to likelihood_field_prob's beam skipping."""
        if self.count == 0:
            self.converged = False
            return False
        self.converged = True
        for axis in (0, 1):
            # |p - mean| <= d for every particle  <=>  max - mean <= d and mean - min <= d
            v = self.particles[:, axis]
            mean = v.mean()
            if not (v.max() - mean <= CONVERGED_DISTANCE and mean - v.min() <= CONVERGED_DISTANCE):
                self.converged = False
                break
        return self.converged

    def estimate(self) -> Estimate:
        """Heaviest-cluster mean and covariance (and whole-set statistics)."""
        bins = None
        if self._bins is not None and self._bins[0] is self.particles:
            bins = self._bins[1]
        return estimate(self.particles, self.weights, bins)
