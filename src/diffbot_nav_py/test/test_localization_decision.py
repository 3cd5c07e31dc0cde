"""localization.decision: the decision rule (ratio and margin) and the candidates dropped or
re-ranked before it."""

import math
from dataclasses import replace

import numpy as np
import pytest


from diffbot_nav_py.localization.auto_localizer import AutoLocalizer, AutoLocalizerConfig
from diffbot_nav_py.localization.candidates import Candidate
from diffbot_nav_py.localization.decision import decide
from diffbot_nav_py.localization.localizer_map import LocalizerMap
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

def test_inside_loss_is_zero_on_surfaces_and_grows_with_depth():
    omap = recess_hall()
    lmap = LocalizerMap(omap)
    loss = lmap.inside_loss(0.1, 0.5)
    info = omap.info

    def at(x, y):
        col, row = info.world_to_cell(x, y)
        return float(loss[row, col])

    assert at(3.0, 2.5) == 0.0                        # free space
    assert at(3.0, 4.52) == 0.0                       # the north wall's surface cell
    assert at(3.0, 0.48) == 0.0                       # the south wall's
    # the second cell inside the south wall (centre 0.1 m from the free cell): 0.05 m beyond
    # its surface cell, 1 - exp(-0.05^2 / 2 0.1^2)
    assert at(3.0, 0.43) == pytest.approx(1.0 - math.exp(-0.125), abs=1e-6)
    assert 0.9 < at(3.0, 0.13) < 1.0                  # 0.35 m in: nearly no fit
    assert at(3.2, 4.52) == 0.0 and at(4.5, 4.92) == 0.0  # the recess's walls are surfaces
    assert loss.max() <= 1.0 and loss.min() >= 0.0

def test_readings_inside_the_wall_mass_tell_a_place_from_its_half_turn_twin():
    # near the recess, the twin (the half turn about the room's centre (3.5, 2.5)) puts the
    # recess's readings 0.4 m inside the south wall, which the likelihood field scores as a
    # perfect fit: without the inside term the two tie and the decision refuses
    omap = recess_hall()
    true = (5.5, 3.8, 2.0)
    scans = turn_scans(omap, true, np.random.default_rng(0))
    reference = scans[-1][0]
    results = {}
    for weight in (0.0, 1.0):
        cfg = replace(AutoLocalizerConfig(), inside_weight=weight)
        loc = AutoLocalizer(omap, cfg)
        loc.reference = reference
        points = stitch_scans(scans, reference, voxel=cfg.voxel, max_range=cfg.max_range)
        found = loc.search.search(points, max_candidates=cfg.search_candidates, min_separation=cfg.min_separation,
                                  min_angle_separation=cfg.min_angle_separation)
        ranked = loc._rescore(found, points, scans)
        results[weight] = (ranked, decide(ranked, len(points), cfg.accept_ratio, cfg.min_margin, cfg.min_score))
    n = len(points)
    ranked0, plain = results[0.0]
    ranked1, inside = results[1.0]
    twin = (7.0 - true[0], 5.0 - true[1])

    def near(c, xy):
        return math.hypot(c.x - xy[0], c.y - xy[1]) < 0.15

    assert near(ranked0[0], true) and near(ranked0[1], twin)
    assert not plain.accept and plain.margin < 20.0
    assert inside.accept, inside.reason
    assert near(ranked1[0], true) and abs(math.remainder(ranked1[0].yaw - reference[2], 2 * math.pi)) < 0.05
    # the true place loses (almost) nothing; the twin loses the recess's readings
    assert ranked1[0].score == pytest.approx(ranked0[0].score, abs=0.01)
    twin1 = next(c for c in ranked1 if near(c, twin))
    assert (ranked0[1].score - twin1.score) * n > 20.0
