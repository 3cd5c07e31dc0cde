"""planning.config: move_base's namespace (planners, costmap radius, recoveries) without a ROS master."""
import pytest

from diffbot_nav_py.planning.config import load_move_base
from diffbot_nav_py.planning.move_base import MoveBaseConfig
from diffbot_nav_py.planning.navfn import NavfnConfig
from diffbot_nav_py.planning.recovery import CLEAR_TYPE, ROTATE_TYPE, ClearCostmapConfig, RotateConfig
from diffbot_nav_py.planning.trajectory_config import TrajectoryPlannerConfig

DEFAULT_RECOVERIES = ["conservative_reset", "rotate_recovery", "aggressive_reset", "rotate_recovery"]


def names(p):
    return [r.name for r in p.recoveries]


def test_empty_namespace_gives_the_dataclass_defaults_and_upstreams_recoveries():
    p = load_move_base({})
    assert p.move_base == MoveBaseConfig() and p.navfn == NavfnConfig()
    assert p.local_planner == TrajectoryPlannerConfig()
    assert (p.global_planner_ns, p.local_planner_ns) == ("NavfnROS", "TrajectoryPlannerROS")
    assert p.circumscribed_radius == 0.46 and p.clearing_radius == 0.46
    assert names(p) == DEFAULT_RECOVERIES
    assert [r.type for r in p.recoveries] == [CLEAR_TYPE, ROTATE_TYPE, CLEAR_TYPE, ROTATE_TYPE]
    assert p.recoveries[1] is p.recoveries[3]                     # one rotate behaviour, run twice
    assert p.recoveries[0].config == ClearCostmapConfig(reset_distance=3.0)
    assert p.recoveries[2].config == ClearCostmapConfig(reset_distance=4 * 0.46)
    assert p.recoveries[1].config == RotateConfig()
    assert p.warnings() == ["TrajectoryPlannerROS/holonomic_robot is true (the default): strafing samples "
                            "are used; set it false for a differential drive"]
    assert p.errors() == []


def test_controller_frequency_is_shared_unless_the_planner_sets_its_own():
    p = load_move_base({"controller_frequency": 10.0})
    assert p.move_base.controller_frequency == 10.0 and p.local_planner.controller_frequency == 10.0
    p = load_move_base({"controller_frequency": 10.0, "TrajectoryPlannerROS": {"controller_frequency": 5.0}})
    assert p.move_base.controller_frequency == 10.0 and p.local_planner.controller_frequency == 5.0


def test_planner_namespaces_follow_the_planner_names():
    p = load_move_base({"base_global_planner": "global_planner/GlobalPlanner",
                        "base_local_planner": "dwa_local_planner/DWAPlannerROS",
                        "GlobalPlanner": {"use_dijkstra": False}, "NavfnROS": {"use_dijkstra": True},
                        "DWAPlannerROS": {"max_vel_x": 0.3}, "TrajectoryPlannerROS": {"max_vel_x": 0.1}})
    assert (p.global_planner_ns, p.local_planner_ns) == ("GlobalPlanner", "DWAPlannerROS")
    assert p.navfn.use_dijkstra is False
    assert p.local_planner.dwa is True and p.local_planner.max_vel_x == 0.3


def test_unknown_keys_are_warned_about_with_their_namespace():
    p = load_move_base({"publish_rte": 1.0, "NavfnROS": {"orientation_mode": 1},
                        "TrajectoryPlannerROS": {"holonomic_robot": False, "max_vel_xx": 0.2},
                        "conservative_reset": {"reset_distanc": 2.0},
                        "local_costmap": {"width": 3.0}, "global_costmap": {"width": 30.0}})
    assert p.warnings() == ["unknown parameter '~publish_rte' ignored",
                            "unknown parameter '~TrajectoryPlannerROS/max_vel_xx' ignored",
                            "unknown parameter '~conservative_reset/reset_distanc' ignored"]


@pytest.mark.parametrize("params, text", [
    ({"controller_frequency": "fast"}, "parameter 'controller_frequency' must be a number"),
    ({"controller_frequency": 0.0}, "parameter 'controller_frequency' must be > 0"),
    ({"TrajectoryPlannerROS": {"max_vel_x": "fast"}}, "TrajectoryPlannerROS: parameter 'max_vel_x'"),
    ({"NavfnROS": {"default_tolerance": -1.0}}, "NavfnROS: parameter 'default_tolerance' must be >= 0"),
    ({"local_costmap": {"circumscribed_radius": "big"}}, "local_costmap: parameter 'circumscribed_radius'"),
    ({"aggressive_reset": {"affected_maps": "none"}}, "aggressive_reset: parameter 'affected_maps'"),
])
def test_a_bad_value_names_its_namespace(params, text):
    with pytest.raises(ValueError) as err:
        load_move_base(params)
    assert str(err.value).startswith(text), str(err.value)


def test_rotate_recovery_reads_its_limits_in_the_local_planners_namespace():
    p = load_move_base({"TrajectoryPlannerROS": {"acc_lim_th": 2.0, "max_vel_theta": 0.5,
                                                 "max_rotational_vel": 9.0, "min_in_place_rotational_vel": 0.3},
                        "rotate_recovery": {"frequency": 10.0, "acc_lim_theta": 9.0}})
    # the new name wins over the deprecated one; the recovery's own namespace gives only its own keys;
    # yaw_goal_tolerance is rotate_recovery's default (0.10), not the local planner's (0.05)
    assert p.recoveries[1].config == RotateConfig(acc_lim_theta=2.0, max_vel_theta=0.5, min_in_place_vel_theta=0.3,
                                                  frequency=10.0)


def test_recovery_behaviors_list_and_radii():
    p = load_move_base({"recovery_behaviors": [{"name": "clear", "type": "clear_costmap_recovery::ClearCostmapRecovery"},
                                               {"name": "spin", "type": ROTATE_TYPE}],
                        "clear": {"layer_names": "obstacles2", "reset_distance": 1.0},
                        "spin": {"sim_granularity": 0.05},
                        "local_costmap": {"circumscribed_radius": 0.3}, "clearing_radius": 0.5})
    assert names(p) == ["clear", "spin"] and p.errors() == []
    assert p.recoveries[0].config == ClearCostmapConfig(reset_distance=1.0, layer_names=("obstacles2",))
    assert p.recoveries[1].config == RotateConfig(sim_granularity=0.05)
    assert p.circumscribed_radius == 0.3 and p.clearing_radius == 0.5
    p = load_move_base({"local_costmap": {"circumscribed_radius": 0.3}, "clearing_rotation_allowed": False})
    assert names(p) == ["conservative_reset", "aggressive_reset"] and p.clearing_radius == 0.3
    assert p.recoveries[1].config.reset_distance == pytest.approx(1.2)


@pytest.mark.parametrize("spec, text", [
    ("clear", "recovery_behaviors must be a list of {name, type}; using the default list"),
    ([{"name": "clear"}], "recovery_behaviors entry {'name': 'clear'} needs name and type; using the default list"),
    ([{"name": "clear", "type": CLEAR_TYPE}, {"name": "move", "type": "move_slow_and_clear/MoveSlowAndClear"}],
     "recovery behavior type 'move_slow_and_clear/MoveSlowAndClear' is not available "
     f"({CLEAR_TYPE}, {ROTATE_TYPE}); using the default list"),
])
def test_an_unusable_recovery_list_falls_back_to_the_default(spec, text):
    p = load_move_base({"recovery_behaviors": spec})
    assert p.errors() == [text] and names(p) == DEFAULT_RECOVERIES
