"""Bringup files of the simulator: URDF geometry and frames, launch files naming real nodes,
RViz configs with the displays and tools the thesis workflow needs, worlds that load."""
import glob
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from diffbot_nav_py.mapio import load_map

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
BRINGUP = os.path.join(ROOT, "src", "diffbot_bringup")
NODES = os.path.join(ROOT, "src", "diffbot_nav_py", "nodes")


def urdf():
    return ET.parse(os.path.join(BRINGUP, "urdf", "diffbot.urdf")).getroot()


def joint_chain(root, child):
    """Sum of fixed-joint translations (no rotation in the chain above the optical frames)."""
    joints = {j.find("child").get("link"): j for j in root.iter("joint")}
    xyz = np.zeros(3)
    while child in joints:
        j = joints[child]
        xyz += np.array([float(v) for v in j.find("origin").get("xyz").split()])
        child = j.find("parent").get("link")
    return child, xyz


def test_urdf_is_a_tree_rooted_at_base_link_with_the_kinect_frames():
    root = urdf()
    links = {link.get("name") for link in root.iter("link")}
    for frame in ("base_link", "camera_link", "camera_depth_frame", "camera_depth_optical_frame", "laser"):
        assert frame in links
    children = [j.find("child").get("link") for j in root.iter("joint")]
    assert len(children) == len(set(children)) == len(links) - 1
    top, cam = joint_chain(root, "camera_depth_frame")
    assert top == "base_link"
    plate = 0.0675 + 0.075 / 2                           # top of the chassis
    assert 0.25 <= cam[2] - plate <= 0.35                # SPEC: 25-35 cm above the top plate
    optical = [j for j in root.iter("joint") if j.find("child").get("link") == "camera_depth_optical_frame"][0]
    assert [float(v) for v in optical.find("origin").get("rpy").split()] == \
        pytest.approx([-math.pi / 2, 0.0, -math.pi / 2])


def test_urdf_dimensions_match_the_spec():
    root = urdf()
    shapes = {link.get("name"): link.find("visual/geometry")[0] for link in root.iter("link")
              if link.find("visual/geometry") is not None}
    assert shapes["chassis_link"].get("size").split() == ["0.30", "0.25", "0.075"]
    for wheel in ("left_wheel_link", "right_wheel_link"):
        assert float(shapes[wheel].get("radius")) == 0.05
    _, left = joint_chain(root, "left_wheel_link")
    _, right = joint_chain(root, "right_wheel_link")
    assert left[1] - right[1] == pytest.approx(0.23)
    assert left[2] == pytest.approx(0.05)                # axle at wheel radius: base_link on the floor


def test_launch_files_parse_and_name_existing_nodes():
    nodes = set(os.listdir(NODES))
    for path in glob.glob(os.path.join(BRINGUP, "launch", "*.launch")):
        root = ET.parse(path).getroot()
        for node in root.iter("node"):
            if node.get("pkg") == "diffbot_nav_py":
                assert node.get("type") in nodes, f"{path}: no node {node.get('type')}"
    sim = ET.parse(os.path.join(BRINGUP, "launch", "sim.launch")).getroot()
    types = {n.get("type") for n in sim.iter("node")}
    assert {"sim_world", "kinect_sim", "depthimage_to_laserscan", "robot_state_publisher",
            "lidar_sim"} <= types
    assert any(i.get("file", "").endswith("base.launch") for i in sim.iter("include"))


@pytest.mark.parametrize("name", ["mapping", "navigation"])
def test_rviz_configs_have_the_displays_and_tools(name):
    with open(os.path.join(BRINGUP, "rviz", name + ".rviz")) as f:
        cfg = yaml.safe_load(f)
    vm = cfg["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "map"
    classes = {d["Class"] for d in vm["Displays"]}
    topics = {d.get("Topic") or d.get("Marker Topic") for d in vm["Displays"]}
    assert {"rviz/RobotModel", "rviz/LaserScan", "rviz/Map"} <= classes
    assert {"/scan", "/map"} <= topics
    tools = {t["Class"]: t for t in vm["Tools"]}
    assert tools["rviz/SetInitialPose"]["Topic"] == "/initialpose"
    assert tools["rviz/SetGoal"]["Topic"] == "/move_base_simple/goal"
    if name == "navigation":
        assert {"/particlecloud", "/move_base/global_costmap/costmap",
                "/move_base/local_costmap/costmap", "/move_base/NavfnROS/plan"} <= topics


def test_every_world_loads_and_starts_free():
    # the worlds, not the maps the main job saves beside them (maps/<world>_slam.yaml)
    worlds = [w for w in glob.glob(os.path.join(ROOT, "maps", "*.yaml")) if not w.endswith("_slam.yaml")]
    names = {os.path.basename(w)[:-5] for w in worlds}
    assert {"lobby", "room_corridor", "office_loop", "open_hall"} <= names
    for path in worlds:
        m = load_map(path)
        col, row = m.info.world_to_cell(0.0, 0.0)
        # the start pose (0, 0) and the robot's footprint around it are free
        r = int(math.ceil(0.2 / m.info.resolution))
        assert (m.data[row - r:row + r + 1, col - r:col + r + 1] == 0).all(), path
