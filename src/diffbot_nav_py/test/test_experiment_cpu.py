"""The main job's CPU table grouped per side of the robot (diffbot_nav_py.experiments.cpu) and
its section in the report."""
import pytest

from diffbot_nav_py.experiments.cpu import clock_cost, side_loads, side_of, split_runs
from diffbot_nav_py.experiments.report import cpu_side_lines


def test_nodes_fall_on_their_side_whatever_the_namespace():
    assert side_of("/serial_node") == "robot"
    assert side_of("/robot1/collision_monitor") == "robot"
    assert side_of("amcl") == "laptop"
    assert side_of("/move_base/") == "laptop"
    assert side_of("/kinect_sim") == "simulator"
    assert side_of("/robot_state_publisher") == "other"
    assert side_of("/amcl_test") == "other"          # a whole name, not a prefix


def test_side_sums_and_net_of_the_idle_node():
    wall = 100.0
    cpu = {"/serial_node": (2.0, wall), "/base_controller": (3.0, wall), "/collision_monitor": (5.0, wall),
           "/amcl": (20.0, wall), "/move_base": (10.0, wall), "/map_server": (1.0, wall),
           "/sim_world": (15.0, wall), "/rosout": (0.5, wall)}
    assert clock_cost(cpu) == pytest.approx(1.0)
    loads = side_loads(cpu)
    assert loads["robot"].percent == pytest.approx(10.0) and loads["robot"].nodes == 3
    assert loads["robot"].net == pytest.approx(7.0)          # 3 nodes x 1 % of /clock
    assert loads["laptop"].percent == pytest.approx(30.0) and loads["laptop"].net == pytest.approx(28.0)
    assert loads["simulator"].percent == pytest.approx(15.0)
    assert loads["other"].percent == pytest.approx(1.5)       # map_server and rosout


def test_without_an_idle_node_there_is_no_net_figure():
    loads = side_loads({"/slam_gmapping": (30.0, 60.0)})
    assert loads["laptop"].percent == pytest.approx(50.0)
    assert loads["laptop"].net is None and loads["robot"].nodes == 0


def test_report_section_has_one_row_per_run():
    cpu = {"mapping lobby: /slam_gmapping": (30.0, 100.0), "mapping lobby: /serial_node": (2.0, 100.0),
           "navigation lobby: /amcl": (10.0, 50.0), "navigation lobby: /map_server": (0.5, 50.0)}
    runs = split_runs(cpu)
    assert sorted(runs) == ["mapping lobby", "navigation lobby"]
    rows = [line for line in cpu_side_lines(cpu) if line.startswith("| mapping") or line.startswith("| navigation")]
    assert rows[0] == "| mapping lobby | 2.0 | – | 30.0 | – | 0.0 | 0.0 | – |"
    assert rows[1] == "| navigation lobby | 0.0 | 0.0 | 20.0 | 19.0 | 0.0 | 1.0 | 1.0 |"
