"""localization.decision: the decision rule (ratio and margin) and the candidates dropped or
re-ranked before it."""

import numpy as np
import pytest


from diffbot_nav_py.localization.auto_localizer import AutoLocalizer
from diffbot_nav_py.localization.candidates import Candidate
from diffbot_nav_py.localization.decision import decide
from localizer_fixtures import asymmetric_room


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
