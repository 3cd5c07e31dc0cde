"""The experiments' report is written from recorded data, with computed (not typed) figures."""
import math
import os

import numpy as np

from diffbot_nav_py.experiments.report import (GoalOutcome, MappingRun, NavigationRun, Track,
                                               write_report)
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.mapio import OccupancyMap


def world():
    data = np.zeros((60, 80), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    return OccupancyMap(data, GridInfo(0.05, 80, 60))


def test_report_numbers_come_from_the_data(tmp_path):
    t = np.linspace(0, 20, 201)
    truth = Track("ground truth", t, np.stack([1 + 0.1 * t, np.full_like(t, 1.5), np.zeros_like(t)], 1))
    odom = Track("odometry", t, truth.poses + np.array([0.3, 0.4, 0.0]))      # 0.5 m off everywhere
    slam = Track("SLAM", t, truth.poses.copy())
    saved = world()
    saved.data[-1, :] = -1                    # the top wall never seen
    mapping = MappingRun("box", world(), saved, "maps/box_slam.yaml", truth, [odom, slam], 20.0)
    rng = np.random.default_rng(0)
    nav = NavigationRun("box", world(), world(), truth, [odom], [(0.0, rng.uniform(0, 3, (500, 3))),
                                                                  (5.0, rng.normal(1.5, 0.05, (100, 3)))],
                        4.5, [GoalOutcome("g1", (3.0, 1.5, 0.0), "reached", 12.3, 2.0, 0.08),
                              GoalOutcome("g2", (0.5, 0.5, math.pi), "aborted", 30.0, 0.4, 1.2, note="blocked")],
                        obstacle=(2.0, 1.5, 0.2),
                        localize_messages=["gave up after 91 s: a look-alike place fits nearly as well",
                                           "localised: (1.00, 1.50, 0 deg) scores 0.71, the next place 0.42 of it"],
                        localize_error="0.05 m / 2 deg from the truth")
    path = write_report(str(tmp_path), [mapping], [nav], {"/amcl": (5.0, 50.0), "/move_base": (20.0, 50.0)})
    text = open(path).read()
    assert "| odometry | 0.500 | 0.500 | 0.0 |" in text       # RMSE computed from the tracks
    assert "| SLAM | 0.000 | 0.000 | 0.0 |" in text
    assert "precision **1.000**" in text
    assert "localised after 4.5 s; refused first: gave up after 91 s" in text
    assert "the next place 0.42 of it; amcl then 0.05 m / 2 deg from the truth" in text
    assert "1 of 2 goals reached." in text
    assert "| /move_base | 20.0 | 50.0 | 40.0 |" in text
    assert text.index("/move_base") < text.index("/amcl")     # sorted by CPU use
    for png in ("mapping_box.png", "navigation_box.png", "cloud_box.png", "localisation_error_box.png"):
        assert os.path.getsize(tmp_path / png) > 5000


def test_convergence_details_when_every_attempt_was_refused():
    from diffbot_nav_py.experiments.report import _convergence_details
    truth = Track("ground truth", np.array([0.0, 1.0]), np.zeros((2, 3)))
    run = NavigationRun("box", world(), world(), truth, [], [], None, [], localize_messages=["gave up A", "gave up B"])
    text = _convergence_details(run)
    assert text == "; refused first: gave up A; refused first: gave up B"
    assert _convergence_details(NavigationRun("box", world(), world(), truth, [], [], 3.0, [])) == ""
