"""experiment_stage's parameters and the geometry of its unknown-obstacle experiment (no ROS)."""
import math

import numpy as np
import pytest

from diffbot_base.params import config_from_params
from diffbot_nav_py.experiments.stage import StageConfig, closest_approach, obstacle_spot

GOAL = {"name": "east corridor", "x": 9.0, "y": 1.0, "yaw": 0.0}


def load(params):
    return config_from_params(StageConfig, params)


def test_what_the_runner_and_the_soak_write_is_all_known():
    mapping, unknown = load({"stage": "mapping", "output": "/tmp/m.json", "map_name": "/tmp/m",
                             "tour_timeout": 900.0})
    assert unknown == [] and mapping.tour_timeout == 900.0
    nav, unknown = load({"stage": "navigation", "output": "/tmp/n.json", "map_in_world": [1, 2.0, 0.5],
                         "goals": [GOAL], "obstacle_goal": {}, "goal_timeout": 300, "localize_attempts": 2})
    assert unknown == [] and nav.map_in_world == (1.0, 2.0, 0.5) and nav.goal_timeout == 300.0
    soak, unknown = load({"stage": "soak", "output": "/tmp/s.json", "world_map": "/tmp/w.yaml", "seed": 3,
                          "duration": 60.0, "goal_timeout": 300.0})
    assert unknown == [] and soak.seed == 3


def test_defaults_are_the_documented_ones():
    cfg, _ = load({"stage": "navigation", "output": "/tmp/n.json"})
    assert (cfg.plan_topic, cfg.tour_timeout, cfg.goal_timeout, cfg.localize, cfg.localize_attempts) == \
        ("move_base/NavfnROS/plan", 900.0, 400.0, "auto", 2)
    assert (cfg.obstacle_ahead, cfg.obstacle_radius, cfg.obstacle_after, cfg.obstacle_bearing) == \
        (1.2, 0.2, 0.3, 20.0)
    assert (cfg.duration, cfg.seed, cfg.goal_clearance) == (1800.0, 1, 0.45)
    assert cfg.goals == [] and cfg.obstacle_goal == {} and cfg.map_in_world == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("params, name", [
    ({"output": "/tmp/x.json"}, "stage"),
    ({"stage": "driving", "output": "/tmp/x.json"}, "stage"),
    ({"stage": "navigation"}, "output"),
    ({"stage": "mapping", "output": "/tmp/x.json"}, "map_name"),
    ({"stage": "soak", "output": "/tmp/x.json"}, "world_map"),
    ({"stage": "navigation", "output": "/tmp/x.json", "localize": "amcl"}, "localize"),
    ({"stage": "navigation", "output": "/tmp/x.json", "goal_timeout": 0.0}, "goal_timeout"),
    ({"stage": "navigation", "output": "/tmp/x.json", "map_in_world": [1.0, 2.0]}, "map_in_world"),
    ({"stage": "navigation", "output": "/tmp/x.json", "goals": [{"name": "a", "x": 1.0}]}, "goals"),
    ({"stage": "navigation", "output": "/tmp/x.json", "obstacle_goal": {"x": 1.0}}, "obstacle_goal"),
])
def test_a_bad_value_names_its_parameter(params, name):
    with pytest.raises(ValueError, match=f"'{name}'"):
        load(params)


def straight_plan(length=5.0, step=0.05):
    x = np.arange(0.0, length + step / 2, step)
    return np.column_stack([x, np.zeros_like(x)])


def test_the_person_steps_onto_the_plan_ahead_of_the_robot():
    spot = obstacle_spot(straight_plan(), (1.0, 0.05, 0.0), 1.2, math.radians(20))
    assert spot == pytest.approx((2.2, 0.0), abs=0.051)


def test_no_person_near_the_goal_or_behind_the_robot():
    assert obstacle_spot(straight_plan(2.0), (0.5, 0.0, 0.0), 1.2, math.radians(20)) is None
    assert obstacle_spot(straight_plan(), (1.0, 0.0, math.pi), 1.2, math.radians(20)) is None
    # heading west, just past -pi from the bearing to the spot: still in front
    assert obstacle_spot(-straight_plan(), (-1.0, 0.0, -math.pi + 0.01), 1.2,
                         math.radians(20)) is not None


def test_closest_approach_counts_from_when_the_person_stood_there():
    truth = np.array([(0.0, 2.0, 0.0, 0.0), (1.0, 1.0, 0.0, 0.0), (2.0, 1.0, 0.5, 0.0)])
    assert closest_approach(truth, 2.0, 0.0, 0.2, 1.0) == pytest.approx(1.0 - 0.2)
    assert closest_approach(truth, 2.0, 0.0, 0.2, 5.0) == pytest.approx(-0.2)   # none after: all rows
