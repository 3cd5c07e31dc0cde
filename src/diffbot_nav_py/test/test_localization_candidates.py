"""localization.candidates: the candidates' covariance (the width of the score peak) and the API."""
import math

import numpy as np
import pytest


from diffbot_nav_py.localization.candidates import Candidate
from search_fixtures import grid_of, heading_error, pairwise_distinct, scan_points, searcher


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

def test_candidate_api():
    c = Candidate(1.0, 2.0, 0.5, 0.9, np.eye(3))
    assert c.pose == (1.0, 2.0, 0.5)
    with pytest.raises(Exception):
        c.x = 3.0
