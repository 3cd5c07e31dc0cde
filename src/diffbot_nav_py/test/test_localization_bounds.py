"""localization.bounds: every node's bound covers the leaves below it; merged point ranges cover
their members."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose


from diffbot_nav_py.localization.bounds import merge_ranges
from search_fixtures import scan_points, searcher, tiny_map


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

def test_merged_ranges_cover_their_members():
    rng = np.random.default_rng(5)
    lo_r, lo_c = rng.integers(-30, 30, (7, 200)), rng.integers(-30, 30, (7, 200))
    hi_r, hi_c = lo_r + rng.integers(0, 4, lo_r.shape), lo_c + rng.integers(0, 4, lo_c.shape)
    for b in (2, 4):
        mlr, mhr, mlc, mhc, w = merge_ranges(lo_r, hi_r, lo_c, hi_c, b)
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
