"""The runner's frame alignment and its reading of a recorded stage (no ROS)."""
import json
import math

import numpy as np
from numpy.testing import assert_allclose

from diffbot_base.geometry import compose, inverse
from diffbot_nav_py.experiments.runner import anchor, load_mapping, to_world
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.mapio import OccupancyMap, save_map


def circle_truth(n=100):
    t = np.linspace(0.0, 10.0, n)
    return np.column_stack([t, np.cos(t / 3), np.sin(t / 3), t / 3 + math.pi / 2])


def test_anchor_recovers_the_frame_of_a_track():
    truth = circle_truth()
    start = (0.7, -0.2, 0.4)                            # where the track's frame sits in the world
    local = truth.copy()
    local[:, 1:] = compose(inverse(start), truth[:, 1:])
    frame = anchor(truth, local)
    assert_allclose(frame, start, atol=1e-9)
    assert_allclose(to_world(frame, local)[:, 1:3], truth[:, 1:3], atol=1e-9)


def test_load_mapping_from_a_recording(tmp_path):
    world = np.zeros((40, 40), np.int8)
    world[0, :] = world[-1, :] = world[:, 0] = world[:, -1] = 100
    save_map(OccupancyMap(world, GridInfo(0.05, 40, 40, -1.0, -1.0)), str(tmp_path / "box"))
    save_map(OccupancyMap(world, GridInfo(0.05, 40, 40, -1.0, -1.0)), str(tmp_path / "box_slam"))
    truth = circle_truth()
    odom = truth.copy()
    odom[:, 1] += 0.1 * truth[:, 0] / 10                  # odometry drifts 10 cm over the run
    rec = {"stage": "mapping", "truth": truth.tolist(), "odom": odom.tolist(), "estimate": truth.tolist(),
           "map_yaml": str(tmp_path / "box_slam.yaml"), "duration": 10.0, "collisions": 1, "notes": [],
           "cpu": {"/slam_gmapping": [3.0, 12.0]}}
    path = tmp_path / "mapping_box.json"
    path.write_text(json.dumps(rec))
    run = load_mapping("box", str(path), str(tmp_path))
    assert run.score().precision == 1.0 and run.score().recall == 1.0
    names = [t.name for t in run.estimates]
    assert names == ["odometry", "SLAM"]
    drift = np.hypot(*(run.estimates[0].poses[-1, :2] - truth[-1, 1:3]))
    assert 0.05 < drift < 0.15
    assert "1 collision(s)" in " ".join(run.notes)
