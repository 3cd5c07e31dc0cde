"""localization.decision: the decision rule (ratio and margin) and the candidates dropped or
re-ranked before it; the search's field of the walls' surfaces (auto_localizer.map_search), which
tells a place from a twin that lays readings inside the wall mass."""

import math

import numpy as np
import pytest


from diffbot_base.geometry import compose
from diffbot_nav_py.localization.auto_localizer import AutoLocalizer, AutoLocalizerConfig, map_search
from diffbot_nav_py.localization.global_search import GlobalSearch
from diffbot_nav_py.localization.candidates import Candidate
from diffbot_nav_py.localization.decision import decide
from diffbot_nav_py.localization.localizer_map import LocalizerMap, wall_surface
from diffbot_nav_py.localization.scan_stitching import stitch_scans
from localizer_fixtures import asymmetric_room, recess_hall, turn_scans


def test_decide_accepts_only_a_clear_winner():
    c = lambda s, x=0.0: Candidate(x, 0.0, 0.0, s, np.eye(3) * 1e-3)   # noqa: E731
    rule = dict(accept_ratio=0.95, min_margin=20.0, min_score=0.5)
    assert decide([c(0.8), c(0.4, 3.0)], 300, **rule).accept
    assert decide([c(0.8)], 300, **rule).accept
    look_alike = decide([c(0.8), c(0.78, 3.0)], 300, **rule)          # ratio 0.975
    assert not look_alike.accept and "look-alike" in look_alike.reason and look_alike.ratio == pytest.approx(0.975)
    # the same ratio 0.9 is enough over 400 readings (32 more explained), not over 100 (8)
    assert decide([c(0.8), c(0.72, 3.0)], 400, **rule).accept
    few = decide([c(0.8), c(0.72, 3.0)], 100, **rule)
    assert not few.accept and few.margin == pytest.approx(8.0)
    assert not decide([c(0.4)], 300, **rule).accept           # fits too poorly, even alone
    assert not decide([], 300, **rule).accept
    # a search stopped by its work budget: places below its last threshold (0.78) were not
    # decided, so the lone candidate is not unique
    unfinished = decide([c(0.8)], 300, **rule, unseen_bound=0.78)
    assert not unfinished.accept and "did not finish" in unfinished.reason
    assert decide([c(0.8)], 300, **rule, unseen_bound=0.5).accept

def test_a_candidate_with_the_robot_inside_a_wall_is_no_place():
    omap = asymmetric_room()
    loc = AutoLocalizer(omap)
    loc.reference = (0.0, 0.0, 0.0)
    ok = Candidate(1.5, 1.5, 0.0, 0.9, np.eye(3))
    in_pillar = Candidate(2.25, 3.25, 0.0, 0.95, np.eye(3))      # the pillar's middle
    at_wall = Candidate(0.52, 2.0, 0.0, 0.95, np.eye(3))         # 2 cm from the west wall
    kept = loc._rescore([in_pillar, ok, at_wall], np.zeros((0, 2)), [])
    assert kept == [ok]

def test_the_wall_surface_is_the_occupied_cells_beside_open_ones():
    omap = recess_hall()
    surface = wall_surface(omap.occupied)
    info = omap.info

    def at(x, y):
        col, row = info.world_to_cell(x, y)
        return bool(surface[row, col])

    assert at(3.0, 4.52) and at(3.0, 0.48) and at(0.48, 2.0)    # the walls' faces
    assert at(4.5, 4.92) and at(3.98, 4.7)                      # the recess's back and side
    assert at(2.02, 3.02) and not at(2.25, 3.25)                # a pillar's edge, not its middle
    assert not at(3.0, 0.38) and not at(3.0, 4.7)               # inside the mass
    assert not at(0.02, 0.02) and not at(6.98, 2.5)             # solid to the map's edge: no face there
    assert not at(3.0, 2.5)                                     # free
    assert not (surface & ~omap.occupied).any()

def _search_and_rank(omap, scans, search):
    loc = AutoLocalizer(omap, search=search)
    cfg = loc.config
    loc.reference = scans[-1][0]
    points = stitch_scans(scans, loc.reference, voxel=cfg.voxel, max_range=cfg.max_range)
    found = loc.search.search(points, max_candidates=cfg.search_candidates, min_separation=cfg.min_separation,
                              min_angle_separation=cfg.min_angle_separation)
    ranked = loc._rescore(found, points, scans)
    return ranked, decide(ranked, len(points), cfg.accept_ratio, cfg.min_margin, cfg.min_score), len(points)

def _near(c, xy, tol=0.15):
    return math.hypot(c.x - xy[0], c.y - xy[1]) < tol

def test_readings_inside_the_wall_mass_tell_a_place_from_its_half_turn_twin():
    # near the recess, the twin (the half turn about the room's centre (3.5, 2.5)) puts the
    # recess's readings 0.4 m inside the south wall. A likelihood field of every occupied cell
    # scores them as a perfect fit: the two tie and the decision refuses. The field of the
    # walls' surfaces (the localiser's own search) scores them by their depth: it accepts.
    omap = recess_hall()
    cfg = AutoLocalizerConfig()
    true = (5.5, 3.8, 2.0)
    twin = (7.0 - true[0], 5.0 - true[1])
    scans = turn_scans(omap, true, np.random.default_rng(0))
    solid = GlobalSearch(omap.occupied, omap.free, omap.info, sigma=cfg.sigma, max_dist=cfg.max_dist)
    ranked0, plain, n = _search_and_rank(omap, scans, solid)
    assert _near(ranked0[0], true) and _near(ranked0[1], twin)
    assert not plain.accept and plain.margin < cfg.min_margin
    ranked1, surface, _ = _search_and_rank(omap, scans, map_search(omap, cfg))
    assert surface.accept, surface.reason
    assert _near(ranked1[0], true)
    assert abs(math.remainder(ranked1[0].yaw - scans[-1][0][2], 2 * math.pi)) < 0.05
    # the true place keeps its score; the twin loses more than the margin's worth of readings
    assert ranked1[0].score == pytest.approx(ranked0[0].score, abs=0.01)
    twin1 = next(c for c in ranked1 if _near(c, twin))
    assert (ranked0[1].score - twin1.score) * n > cfg.min_margin

def test_no_candidate_puts_the_scans_inside_the_mass_behind_a_wall():
    # walls of solid mass: a robot cell at a wall with its turn's readings laid into the mass
    # behind it scores a perfect fit in every occupied cell's field. Such poses must not crowd
    # the true place out of the candidates.
    omap = recess_hall()
    cfg = AutoLocalizerConfig()
    true = (1.2, 1.3, 0.3)
    scans = turn_scans(omap, true, np.random.default_rng(1))
    points = stitch_scans(scans, scans[-1][0], voxel=cfg.voxel, max_range=cfg.max_range)
    depth = LocalizerMap(omap).wall_depth()

    def candidates_and_share_inside(search):
        found = search.search(points, max_candidates=cfg.search_candidates, min_separation=cfg.min_separation,
                              min_angle_separation=cfg.min_angle_separation)
        shares = []
        for c in found:
            world = compose((c.x, c.y, c.yaw), np.column_stack([points, np.zeros(len(points))]))
            col, row = omap.info.world_to_cell(world[:, 0], world[:, 1])
            ok = omap.info.in_bounds(col, row)
            deep = np.zeros(len(points), dtype=bool)
            deep[ok] = depth[row[ok], col[ok]] > 0.15           # 3 cells or more inside the mass
            shares.append(float(deep.mean()))
        return found, shares

    solid = GlobalSearch(omap.occupied, omap.free, omap.info, sigma=cfg.sigma, max_dist=cfg.max_dist)
    found0, inside0 = candidates_and_share_inside(solid)
    found1, inside1 = candidates_and_share_inside(map_search(omap, cfg))
    # every occupied cell's field: candidates with most readings deep in the mass, scoring
    # nearly as well as the best
    assert any(f > 0.5 and c.score > 0.8 * found0[0].score for c, f in zip(found0, inside0))
    # the surface field: none among those within half the best's score; the best is the true place
    assert all(f < 0.2 for c, f in zip(found1, inside1) if c.score > 0.5 * found1[0].score)
    assert _near(found1[0], true)
