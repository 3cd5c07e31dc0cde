"""The thesis's two-machine split (issue 8): launch files place the robot's nodes on the
Raspberry Pi and the heavy ones on the laptop through launch/machines.launch, and its env-loader
sets up this workspace. Loads the launch trees with roslaunch's own loader (nothing is started)."""
import os
import subprocess
import sys

import pytest

roslaunch_config = pytest.importorskip("roslaunch.config")

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
LAUNCH = os.path.join(ROOT, "src", "diffbot_bringup", "launch")
PI = "192.0.2.10"            # TEST-NET-1: never a real host

ON_PI = {"serial_node", "base_controller", "kinect_freenect", "depthimage_to_laserscan",
         "robot_state_publisher", "velocity_smoother", "collision_monitor"}
ON_LAPTOP = {"slam_gmapping", "map_server", "amcl", "move_base", "auto_localizer", "rviz"}


def placement(launch_file, args, monkeypatch):
    monkeypatch.setenv("DIFFBOT_ROBOT_HOST", PI)
    monkeypatch.setenv("DIFFBOT_ROBOT_USER", "pi")
    monkeypatch.setattr(sys, "argv", ["roslaunch"] + args)
    config = roslaunch_config.load_config_default([os.path.join(LAUNCH, launch_file)], None,
                                                  verbose=False)
    config.assign_machines()
    return config, {n.name: n.machine for n in config.nodes}


@pytest.mark.parametrize("launch_file, args", [
    ("navigation.launch", []), ("navigation.launch", ["rviz:=true"]),
    ("mapping.launch", ["rviz:=true"]), ("robot.launch", [])])
def test_real_robot_nodes_go_to_the_pi_and_the_heavy_ones_to_the_laptop(launch_file, args, monkeypatch):
    config, nodes = placement(launch_file, args, monkeypatch)
    assert set(nodes) & ON_PI, nodes
    for name, machine in nodes.items():
        if name in ON_PI:
            assert (machine.address, machine.user) == (PI, "pi"), name
        else:
            assert name in ON_LAPTOP, f"{name} has no place in the split"
            assert machine.address == "localhost", name
    loader = config.machines["robot"].env_loader
    assert loader.endswith("scripts/env_loader.sh") and os.access(loader, os.X_OK)


def test_the_simulator_and_its_stack_stay_local_by_default(monkeypatch):
    monkeypatch.delenv("DIFFBOT_ROBOT_HOST", raising=False)
    monkeypatch.setattr(sys, "argv", ["roslaunch", "sim:=true"])
    config = roslaunch_config.load_config_default([os.path.join(LAUNCH, "navigation.launch")], None,
                                                  verbose=False)
    config.assign_machines()
    assert {n.machine.address for n in config.nodes} == {"localhost"}
    assert {"serial_node", "firmware_sim", "amcl", "move_base", "sim_world"} <= {n.name for n in config.nodes}


def test_env_loader_sets_up_the_workspace_from_a_bare_environment():
    loader = os.path.join(ROOT, "src", "diffbot_bringup", "scripts", "env_loader.sh")
    if not os.path.exists(os.path.join(ROOT, "devel", "setup.bash")):
        pytest.skip("workspace not built")
    bare = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp")}
    out = subprocess.run([loader, "/usr/bin/python3", "-c",
                          "import os, rospkg; print(rospkg.RosPack().get_path('diffbot_base'))"],
                         env=bare, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("diffbot_base")
